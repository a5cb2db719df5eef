// Writes a format-v1 model with the CMU shapes (raw_dim 117, D 70, channels 64/128/128,
// hidden 512, 8 classes) and random weights, for scripts/test-install.sh when no trained
// weights/cmu.safetensors is present. Its forecasts are meaningless; it exercises the
// engine at full size. Usage: convmotion_make_cmu_model <out.safetensors>
#include <cmath>
#include <cstdio>
#include <exception>

#include "testing.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: convmotion_make_cmu_model <out.safetensors>\n");
    return 2;
  }
  try {
    nlohmann::json c = convmotion::testing::small_config(false);
    c["raw_dim"] = 117;
    c["input_dim"] = 70;
    c["channels"] = {64, 128, 128};
    c["hidden"] = 512;
    c["decoder_hidden"] = 512;
    c["classes"] = {"basketball", "basketball_signal", "directing_traffic", "jumping", "running",
                    "soccer",     "walking",           "washwindow"};
    c["dataset"] = "cmu-random";
    convmotion::testing::TensorFileSpec spec = convmotion::testing::random_model(c, 7);
    convmotion::testing::rescale_to_fan_in(spec, 100);
    convmotion::testing::write_bytes(argv[1], convmotion::testing::serialize(spec));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "convmotion_make_cmu_model: %s\n", e.what());
    return 1;
  }
  return 0;
}
