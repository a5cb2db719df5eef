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
    c["classes"] = {"basketball", "basketball_signal", "directing_traffic", "jumping",
                    "running",    "soccer",            "walking",           "washwindow"};
    c["dataset"] = "cmu-random";
    convmotion::testing::TensorFileSpec spec = convmotion::testing::random_model(c, 7);
    // PyTorch's default init range (+-1/sqrt(fan_in)) keeps autoregressive forecasts finite
    // at full width; random_model's fixed ranges are meant for tiny layers.
    uint32_t seed = 100;
    for (auto& [name, t] : spec.tensors) {
      if (name.rfind("norm.", 0) == 0 || t.shape.size() < 2) continue;
      size_t n = 1, fan_in = 1;
      for (size_t i = 0; i < t.shape.size(); ++i) {
        n *= static_cast<size_t>(t.shape[i]);
        if (i > 0) fan_in *= static_cast<size_t>(t.shape[i]);
      }
      const float a = 1.f / std::sqrt(static_cast<float>(fan_in));
      t = convmotion::testing::f32_tensor(t.shape, convmotion::testing::random_floats(n, ++seed, -a, a));
    }
    convmotion::testing::write_bytes(argv[1], convmotion::testing::serialize(spec));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "convmotion_make_cmu_model: %s\n", e.what());
    return 1;
  }
  return 0;
}
