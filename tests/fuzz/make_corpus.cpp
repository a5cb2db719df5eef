// Writes the fuzzers' seed corpus (tests/fuzz/corpus/) from the test helpers and fixtures:
// small valid models of several geometries, the fixtures' headers and a few pose CSVs.
// Deterministic; rerun after changing the format and commit the result.
// Usage: fuzz_make_corpus <tests/fuzz/corpus> <tests/fixtures> <a dataset .txt file>
#include <cstdio>
#include <exception>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "testing.hpp"

namespace t = convmotion::testing;

namespace {

void model(const std::string& dir, const std::string& name, const nlohmann::json& config) {
  t::write_bytes(dir + "/model/" + name + ".safetensors", t::serialize(t::random_model(config, 11)));
}

// The first byte of a CSV fuzz input picks the expected width: '0' none, '1' + k: k - 1 columns.
void csv(const std::string& dir, const std::string& name, char control, const std::string& text) {
  t::write_text(dir + "/csv/" + name, std::string(1, control) + text);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: fuzz_make_corpus <corpus dir> <fixtures dir> <dataset .txt>\n");
    return 2;
  }
  try {
    const std::string out = argv[1], fixtures = argv[2];
    nlohmann::json tiny = t::small_config();
    tiny["raw_dim"] = 2;
    tiny["input_dim"] = 1;
    tiny["seed_length"] = 2;
    tiny["long_frames"] = 1;
    tiny["window"] = 1;
    tiny["channels"] = {1, 1, 1};
    tiny["kernel"] = {1, 1};
    tiny["stride"] = {1, 1};
    tiny["hidden"] = 1;
    tiny["decoder_hidden"] = 1;
    tiny["classes"] = nlohmann::json::array();
    model(out, "tiny_1x1", tiny);
    nlohmann::json same = tiny;
    same["raw_dim"] = 5;
    same["input_dim"] = 4;
    same["seed_length"] = 6;
    same["long_frames"] = 5;
    same["window"] = 3;
    same["channels"] = {2, 2, 2};
    same["kernel"] = {2, 3};
    same["stride"] = {2, 2};
    same["padding"] = "same";
    same["hidden"] = 2;
    same["decoder_hidden"] = 2;
    same["classes"] = {"x", "y"};
    model(out, "small_same", same);
    model(out, "small_valid", t::small_config());

    for (const char* name : {"valid_d45", "same_d24", "same_odd", "valid_odd"}) {
      const std::string bytes = t::read_text(fixtures + "/" + name + ".safetensors");
      uint64_t n = 0;
      for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[static_cast<size_t>(i)]);
      t::write_text(out + "/model/" + name + ".header", bytes.substr(0, 8 + n));
    }

    csv(out, "plain.csv", '4', "1,2,3\n4,5,6\n");
    csv(out, "crlf_no_final_newline.csv", '3', "0.5,-1e-3\r\n+2,.25\r\n-0,7.");
    csv(out, "bom_header.csv", '0', "\xEF\xBB\xBFroot_x,root_y,\"q\"\n1,2,3\n\n\n");
    csv(out, "spaces_exponents.csv", '0', " 1.5e+2 ,\t-3E-7, 1e-50\n2,3,4\n");
    csv(out, "bad_field.csv", '0', "1,2\n3,1.2.3\n");
    csv(out, "nan_inf.csv", '3', "1,nan\ninf,-inf\n");
    csv(out, "ragged_blank.csv", '0', "1,2,3\n\n4,5\n");
    // Three frames of a real dataset file: 117 columns.
    std::ifstream data(argv[3]);
    std::string line, three;
    for (int i = 0; i < 3 && std::getline(data, line); ++i) three += line + "\n";
    if (three.empty()) throw std::runtime_error(std::string("cannot read ") + argv[3]);
    csv(out, "cmu_three_frames.csv", '0', three);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_make_corpus: %s\n", e.what());
    return 1;
  }
  return 0;
}
