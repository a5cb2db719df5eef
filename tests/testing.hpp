// Helpers shared by the tests: writing safetensors files (valid or deliberately broken),
// a small random model, temporary folders and running the CLI.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace convmotion::testing {

struct RawTensor {
  std::string dtype;  // "F32", "I64", ...
  std::vector<int64_t> shape;
  std::vector<char> bytes;
};

struct TensorFileSpec {
  std::map<std::string, RawTensor> tensors;
  std::map<std::string, std::string> metadata;
  nlohmann::json config;  // serialized into metadata["config"] by serialize()
};

RawTensor f32_tensor(std::vector<int64_t> shape, const std::vector<float>& values);
RawTensor i64_tensor(std::vector<int64_t> shape, const std::vector<int64_t>& values);

// The config of a small valid model (valid padding unless `same`).
nlohmann::json small_config(bool same = false);
// small_config with one raw dim, kernel 1 x 1 and time strides of 64: the incremental
// engine's row rings are then 2 x 64^3 rows long, rows of the last layer `last_channels`
// floats (the other layers one), so the scratch size is set by the channels alone.
nlohmann::json strided_rings_config(int last_channels);
// A complete, valid format-v1 model for `config` with random weights (deterministic in `seed`).
// Weights are uniform in +-(a per-layer scale) x `gain`; gain 1 keeps a forecast of a few
// dozen frames bounded for small channel counts, wider models want less.
TensorFileSpec random_model(const nlohmann::json& config, uint32_t seed = 1, float gain = 1.f);
// Redraws every weight matrix (rank >= 2, norm.* excluded) uniform in +-1/sqrt(fan_in),
// PyTorch's default init range: keeps autoregressive forecasts of full-width models finite,
// which random_model's fixed ranges (meant for tiny layers) do not. Deterministic in `seed`.
void rescale_to_fan_in(TensorFileSpec& spec, uint32_t seed);
// Bytes of a safetensors file; header offsets laid out contiguously in map order.
std::vector<char> serialize(const TensorFileSpec& spec);
void write_bytes(const std::string& path, const std::vector<char>& bytes);
void write_text(const std::string& path, const std::string& text);
std::string read_text(const std::string& path);
bool file_exists(const std::string& path);

// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs `args` (already shell-quoted where needed) through /bin/sh.
CommandResult run_command(const std::string& command_line);
std::string motionpred_path();

std::vector<float> random_floats(size_t n, uint32_t seed, float lo = -1.f, float hi = 1.f);

}  // namespace convmotion::testing
