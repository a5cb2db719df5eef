#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "convmotion/kinematics.hpp"
#include "engine/forecast_engine.hpp"
#include "engine/model_impl.hpp"
#include "io/json_checked.hpp"
#include "io/safetensors.hpp"
#include "kernels/gemm_f64.hpp"

namespace convmotion {
namespace {

using nlohmann::json;

// Upper bounds on config values: far above any real model, low enough that every size
// product below fits comfortably in 64 bits.
constexpr int kMaxDim = 1 << 16;                // raw_dim, input_dim, channels, hidden sizes
constexpr int kMaxFrames = 1 << 16;             // seed_length, window, long_frames
constexpr int kMaxClasses = 1024;               // entries of config.classes
constexpr size_t kMaxClassName = 256;           // bytes of one class name
constexpr size_t kMaxConfigBytes = 256u << 10;  // the config JSON text (a real one is < 1 KiB)
// Forecast scratch memory of one sequence, bounded from the config at load time twice: each
// size a forward pass over whole maps would hold (check_scratch: activations, im2col patches,
// windows; 0.96 MiB for the CMU model), then all of the engine's buffers
// (ForecastEngine::bytes_for at max_batch 1: 2.8 MB for the CMU model). A config far beyond
// this is refused here instead of failing, or exhausting memory, when a Forecaster is built.
constexpr int64_t kMaxScratchBytesPerSequence = int64_t{64} << 20;

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw Error(path + ": " + what); }

const json& require(const std::string& path, const json& cfg, const char* key) {
  if (!cfg.contains(key)) fail(path, std::string("config is missing key '") + key + "'");
  return cfg[key];
}

int require_int(const std::string& path, const json& cfg, const char* key, int lo, int hi) {
  const json& v = require(path, cfg, key);
  if (!v.is_number_integer())
    fail(path, std::string("config.") + key + " must be an integer, got " + printable(v.dump()));
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(hi))
    fail(path, std::string("config.") + key + " = " + v.dump() + " is out of range [" + std::to_string(lo) + ", " +
                   std::to_string(hi) + "]");
  const int64_t x = v.get<int64_t>();
  if (x < lo || x > hi)
    fail(path, std::string("config.") + key + " = " + std::to_string(x) + " is out of range [" + std::to_string(lo) +
                   ", " + std::to_string(hi) + "]");
  return static_cast<int>(x);
}

std::vector<int> require_int_array(const std::string& path, const json& cfg, const char* key, size_t n, int lo,
                                   int hi) {
  const json& v = require(path, cfg, key);
  if (!v.is_array() || v.size() != n)
    fail(path, std::string("config.") + key + " must be an array of " + std::to_string(n) + " integers, got " +
                   printable(v.dump()));
  std::vector<int> out;
  for (const json& e : v) {
    if (!e.is_number_integer() || (e.is_number_unsigned() && e.get<uint64_t>() > static_cast<uint64_t>(hi)) ||
        e.get<int64_t>() < lo || e.get<int64_t>() > hi)
      fail(path, std::string("config.") + key + " entries must be integers in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got " + printable(v.dump()));
    out.push_back(static_cast<int>(e.get<int64_t>()));
  }
  return out;
}

std::string require_string(const std::string& path, const json& cfg, const char* key) {
  const json& v = require(path, cfg, key);
  if (!v.is_string()) fail(path, std::string("config.") + key + " must be a string, got " + printable(v.dump()));
  return v.get<std::string>();
}

// What a frame holds (docs/FORMAT.md, "What a frame holds"): absent or "angles", or
// "positions" with all of joints, units and coordinates, each with the one value defined.
void parse_representation(const std::string& path, const json& j, Config* c) {
  const char* const positions_keys[] = {"joints", "units", "coordinates"};
  std::string representation = "angles";
  if (j.contains("representation")) representation = require_string(path, j, "representation");
  if (representation == "angles") {
    for (const char* key : positions_keys)
      if (j.contains(key))
        fail(path, std::string("config.") + key + " = " + printable(j[key].dump()) +
                       " is for a positions model, config.representation is \"angles\"");
    return;
  }
  if (representation != "positions")
    fail(path, "config.representation is \"" + printable(representation) + "\", expected \"angles\" or \"positions\"");
  c->representation = Representation::kPositions;
  for (const char* key : positions_keys)
    if (!j.contains(key))
      fail(path, std::string("config is missing key '") + key + "' (config.representation is \"positions\")");
  const std::string units = require_string(path, j, "units");
  if (units != "mm") fail(path, "config.units is \"" + printable(units) + "\", expected \"mm\"");
  const std::string coordinates = require_string(path, j, "coordinates");
  if (coordinates != "root") fail(path, "config.coordinates is \"" + printable(coordinates) + "\", expected \"root\"");
  const Skeleton* skeleton = find_skeleton(c->dataset);
  if (!skeleton)
    fail(path, "config.dataset \"" + printable(c->dataset) +
                   "\" has no skeleton to name a positions model's joints (\"cmu\" or \"h36m\")");
  const json& joints = j["joints"];
  if (!joints.is_array() || joints.empty())
    fail(path, "config.joints must be a non-empty array of joint names, got " + printable(joints.dump()));
  for (const json& name : joints) {
    const std::string at = "config.joints[" + std::to_string(c->joints.size()) + "]";
    if (!name.is_string()) fail(path, at + " must be a joint name, got " + printable(name.dump()));
    const std::string& n = name.get_ref<const std::string&>();
    const auto& known = skeleton->joint_names;
    if (std::find(known.begin(), known.end(), n) == known.end())
      fail(path, at + " \"" + printable(n) + "\" is not a joint of the " + skeleton->name + " skeleton");
    const auto same = std::find(c->joints.begin(), c->joints.end(), n);
    if (same != c->joints.end())
      fail(path,
           at + " \"" + printable(n) + "\" repeats config.joints[" + std::to_string(same - c->joints.begin()) + "]");
    c->joints.push_back(n);
  }
  if (c->raw_dim != 3 * static_cast<int>(c->joints.size()))
    fail(path, "config.raw_dim = " + std::to_string(c->raw_dim) + " is not 3 x the " +
                   std::to_string(c->joints.size()) + " joints of config.joints");
}

Config parse_config(const std::string& path, const std::map<std::string, std::string>& metadata) {
  auto fmt = metadata.find("format");
  if (fmt == metadata.end()) fail(path, "__metadata__ has no 'format' (expected \"convmotion\")");
  if (fmt->second != "convmotion")
    fail(path, "__metadata__.format is \"" + printable(fmt->second) + "\", expected \"convmotion\"");
  auto ver = metadata.find("format_version");
  if (ver == metadata.end()) fail(path, "__metadata__ has no 'format_version' (expected \"1\")");
  if (ver->second != "1")
    fail(path, "unknown format_version \"" + printable(ver->second) + "\" (this engine reads version \"1\")");
  auto text = metadata.find("config");
  if (text == metadata.end()) fail(path, "__metadata__ has no 'config'");
  if (text->second.size() > kMaxConfigBytes)
    fail(path, "__metadata__.config is " + std::to_string(text->second.size()) + " bytes, over the limit of " +
                   std::to_string(kMaxConfigBytes));
  // Unknown keys are allowed and may nest, so depth is generous; arrays fit kMaxClasses.
  const JsonShapeLimits limits{8, 256, 4096};
  const json j = parse_checked_json(text->second.data(), text->second.data() + text->second.size(), limits,
                                    path + ": __metadata__.config");
  if (!j.is_object()) fail(path, "__metadata__.config must be a JSON object, got " + std::string(j.type_name()));

  Config c;
  c.raw_dim = require_int(path, j, "raw_dim", 1, kMaxDim);
  c.input_dim = require_int(path, j, "input_dim", 1, kMaxDim);
  c.seed_length = require_int(path, j, "seed_length", 1, kMaxFrames);
  c.long_frames = require_int(path, j, "long_frames", 1, kMaxFrames);
  c.window = require_int(path, j, "window", 1, kMaxFrames);
  c.channels = require_int_array(path, j, "channels", 3, 1, kMaxDim);
  const std::vector<int> kernel = require_int_array(path, j, "kernel", 2, 1, kernels::kMaxKernelExtent);
  const std::vector<int> stride = require_int_array(path, j, "stride", 2, 1, kernels::kMaxKernelExtent);
  c.kernel_t = kernel[0];
  c.kernel_d = kernel[1];
  c.stride_t = stride[0];
  c.stride_d = stride[1];
  const std::string padding = require_string(path, j, "padding");
  if (padding == "valid") {
    c.padding = Padding::kValid;
  } else if (padding == "same") {
    c.padding = Padding::kSame;
  } else {
    fail(path, "config.padding is \"" + printable(padding) + "\", expected \"valid\" or \"same\"");
  }
  const json& slope = require(path, j, "leaky_slope");
  // Bounded before the conversion to float, which is undefined for doubles beyond its range.
  if (!slope.is_number() || !(slope.get<double>() >= 0.0 && slope.get<double>() <= 1.0))
    fail(path, "config.leaky_slope must be a number in [0, 1], got " + printable(slope.dump()));
  c.leaky_slope = static_cast<float>(slope.get<double>());
  c.hidden = require_int(path, j, "hidden", 1, kMaxDim);
  c.decoder_hidden = require_int(path, j, "decoder_hidden", 1, kMaxDim);
  const json& classes = require(path, j, "classes");
  if (!classes.is_array()) fail(path, "config.classes must be an array of strings, got " + printable(classes.dump()));
  if (classes.size() > static_cast<size_t>(kMaxClasses))
    fail(path, "config.classes has " + std::to_string(classes.size()) + " entries, over the limit of " +
                   std::to_string(kMaxClasses));
  for (const json& name : classes) {
    if (!name.is_string()) fail(path, "config.classes must hold strings, got " + printable(name.dump()));
    const std::string& n = name.get_ref<const std::string&>();
    // Class names end up on the CLI's one-line messages.
    if (n.size() > kMaxClassName || has_control_byte(n))
      fail(path, "config.classes entry \"" + printable(n) + "\" must be at most " + std::to_string(kMaxClassName) +
                     " bytes without control characters");
    // A class is reported by its name: an empty or repeated one would name nothing.
    if (n.empty()) fail(path, "config.classes[" + std::to_string(c.classes.size()) + "] is an empty name");
    const auto same = std::find(c.classes.begin(), c.classes.end(), n);
    if (same != c.classes.end())
      fail(path, "config.classes[" + std::to_string(c.classes.size()) + "] \"" + printable(n) + "\" repeats classes[" +
                     std::to_string(same - c.classes.begin()) + "]");
    c.classes.push_back(n);
  }
  c.frame_ms = require_int(path, j, "frame_ms", 1, 1 << 20);
  c.dataset = require_string(path, j, "dataset");
  // Printed by motionpred info and quoted in eval's and render's one-line errors.
  if (c.dataset.size() > kMaxClassName || has_control_byte(c.dataset))
    fail(path, "config.dataset \"" + printable(c.dataset) + "\" must be at most " + std::to_string(kMaxClassName) +
                   " bytes without control characters");
  parse_representation(path, j, &c);

  if (c.input_dim > c.raw_dim)
    fail(path, "config.input_dim = " + std::to_string(c.input_dim) +
                   " exceeds config.raw_dim = " + std::to_string(c.raw_dim));
  if (c.window > c.seed_length)
    fail(path, "config.window = " + std::to_string(c.window) +
                   " exceeds config.seed_length = " + std::to_string(c.seed_length));
  if (c.long_frames > c.seed_length)
    fail(path, "config.long_frames = " + std::to_string(c.long_frames) +
                   " exceeds config.seed_length = " + std::to_string(c.seed_length));
  return c;
}

void expect_tensor(const SafetensorsFile& f, const std::string& name, const std::string& dtype,
                   const std::vector<int64_t>& shape) {
  const SafetensorsEntry& e = f.entry(name);
  if (e.dtype != dtype) fail(f.path(), "tensor '" + name + "': dtype " + dtype + " expected, got " + e.dtype);
  if (e.shape != shape)
    fail(f.path(), "tensor '" + name + "': shape " + shape_string(shape) + " expected from the config, got " +
                       shape_string(e.shape));
}

std::string float_text(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

std::vector<float> finite_f32(const SafetensorsFile& f, const std::string& name) {
  std::vector<float> v = f.f32(name);
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      fail(f.path(),
           "tensor '" + name + "': element " + std::to_string(i) + " is not finite (" + float_text(v[i]) + ")");
  return v;
}

// The optional pose prior (docs/FORMAT.md, tools/pose_prior.py): a covariance, so finite,
// symmetric (to float rounding) and with no negative variance; nothing when absent.
void load_pose_covariance(const SafetensorsFile& f, const Config& cfg, std::vector<float>* out) {
  const std::string name = "prior.pose_covariance";
  if (f.entries().count(name) == 0) return;
  if (cfg.representation != Representation::kAngles)
    fail(f.path(), "tensor '" + name + "': a pose prior is over joint rotations; a positions model has none");
  expect_tensor(f, name, "F32", {cfg.raw_dim, cfg.raw_dim});
  std::vector<float> c = finite_f32(f, name);
  const size_t n = static_cast<size_t>(cfg.raw_dim);
  for (size_t i = 0; i < n; ++i) {
    const float v = c[i * n + i];
    if (!(v >= 0))
      fail(f.path(), "tensor '" + name + "': variance [" + std::to_string(i) + ", " + std::to_string(i) +
                         "] is negative (" + float_text(v) + ")");
    for (size_t j = 0; j < i; ++j) {
      const float a = c[i * n + j], b = c[j * n + i];
      if (std::abs(a - b) > 1e-6f * (1.f + std::abs(a)))
        fail(f.path(), "tensor '" + name + "': not symmetric: [" + std::to_string(i) + ", " + std::to_string(j) +
                           "] = " + float_text(a) + " but [" + std::to_string(j) + ", " + std::to_string(i) +
                           "] = " + float_text(b));
    }
  }
  *out = std::move(c);
}

// The network weights of docs/FORMAT.md (norm.* excluded), the only tensors parameter_count() counts.
bool is_network_tensor(const std::string& name) {
  for (const char* prefix : {"long.", "short."})
    for (const char* layer : {"conv1.weight", "conv2.weight", "conv3.weight", "fc.weight", "fc.bias"})
      if (name == std::string(prefix) + layer) return true;
  for (const char* layer : {"fc1.weight", "fc1.bias", "fc2.weight", "fc2.bias"})
    if (name == std::string("decoder.") + layer) return true;
  return false;
}

// The sizes of one sequence's maps, in int64 with every product checked, before any code
// multiplies them in `int` (ConvShape::positions(), patch(), the fc input width, GEMM sizes):
// each below the limit keeps all of those products far from overflowing. The engine holds
// rows, not whole maps, but its row arithmetic is the same; the buffers named are those of
// the plain forward pass (tests/oracle), which the errors quote.
void check_scratch(const std::string& path, const Config& cfg, const ConvEncoder& long_enc,
                   const ConvEncoder& short_enc) {
  constexpr int64_t kLimit = kMaxScratchBytesPerSequence / static_cast<int64_t>(sizeof(float));
  auto size = [&](const std::string& what, std::initializer_list<int64_t> factors) {
    int64_t n = 1;
    bool overflow = false;
    for (int64_t f : factors) {
      if (f != 0 && n > std::numeric_limits<int64_t>::max() / f) overflow = true;
      if (!overflow) n *= f;
    }
    if (overflow || n > kLimit)
      fail(path, "config: the " + what + " of one sequence would take " +
                     (overflow ? std::string("more than 2^63") : std::to_string(n)) + " floats, over the limit of " +
                     std::to_string(kLimit) + " (" + std::to_string(kMaxScratchBytesPerSequence >> 20) + " MiB)");
    return n;
  };
  int64_t col = 0, act = 0;
  for (const auto* enc : {&long_enc, &short_enc})
    for (int l = 0; l < 3; ++l) {
      const kernels::ConvShape& sh = enc->conv[l];
      const std::string layer = std::string(enc == &long_enc ? "long" : "short") + "-term conv" + std::to_string(l + 1);
      col = std::max(col,
                     size("im2col patches of the " + layer, {sh.out_t, sh.out_w, sh.kernel_t, sh.kernel_w, sh.in_c}));
      act = std::max(act, size("activations of the " + layer, {sh.out_t, sh.out_w, sh.out_c}));
    }
  const int64_t total =
      size("normalized seed", {cfg.seed_length, cfg.input_dim}) + size("raw seed", {cfg.seed_length, cfg.raw_dim}) +
      size("short-term window", {cfg.window, cfg.input_dim}) + col + 2 * act +
      size("encoder outputs", {2 * static_cast<int64_t>(cfg.hidden) + static_cast<int64_t>(cfg.classes.size())}) +
      size("decoder activations", {2, cfg.decoder_hidden}) + cfg.input_dim;
  if (total > kLimit)
    fail(path, "config: forecast scratch memory of one sequence would take " + std::to_string(total) +
                   " floats, over the limit of " + std::to_string(kLimit) + " (" +
                   std::to_string(kMaxScratchBytesPerSequence >> 20) + " MiB)");
}

// PyTorch linear [out, in] -> [in, out], with the input index optionally remapped.
DenseLayer pack_dense(const std::vector<float>& w, const std::vector<float>& bias, int out, int in, int in_offset = 0,
                      int in_count = -1) {
  if (in_count < 0) in_count = in;
  DenseLayer d;
  d.in = in_count;
  d.out = out;
  std::vector<float> t(static_cast<size_t>(in_count) * out);
  for (int o = 0; o < out; ++o)
    for (int i = 0; i < in_count; ++i)
      t[static_cast<size_t>(i) * out + o] = w[static_cast<size_t>(o) * in + in_offset + i];
  d.weight = kernels::pack_b(t.data(), in_count, out);
  d.bias = bias;
  return d;
}

void load_encoder(const SafetensorsFile& f, const Config& cfg, const std::string& prefix, int fc_out,
                  ConvEncoder* enc) {
  for (int l = 0; l < 3; ++l) {
    kernels::ConvShape& s = enc->conv[l];
    const std::string name = prefix + ".conv" + std::to_string(l + 1) + ".weight";
    expect_tensor(f, name, "F32", {s.out_c, s.in_c, s.kernel_t, s.kernel_w});
  }
  const kernels::ConvShape& last = enc->conv[2];
  const int features = last.out_t * last.out_w * last.out_c;
  expect_tensor(f, prefix + ".fc.weight", "F32", {fc_out, features});
  expect_tensor(f, prefix + ".fc.bias", "F32", {fc_out});
  (void)cfg;
}

void pack_encoder(const SafetensorsFile& f, const std::string& prefix, int fc_out, ConvEncoder* enc) {
  for (int l = 0; l < 3; ++l) {
    const kernels::ConvShape& s = enc->conv[l];
    const std::vector<float> w = finite_f32(f, prefix + ".conv" + std::to_string(l + 1) + ".weight");
    std::vector<float> b(static_cast<size_t>(s.patch()) * s.out_c);
    kernels::pack_conv_weight(s, w.data(), b.data());
    enc->conv_weight[l] = kernels::pack_b(b.data(), s.patch(), s.out_c);
  }
  // fc rows: PyTorch flattens (c, t, w); the engine's activations are (t, w, c).
  const kernels::ConvShape& s = enc->conv[2];
  const int features = s.out_t * s.out_w * s.out_c;
  const std::vector<float> w = finite_f32(f, prefix + ".fc.weight");
  enc->fc.in = features;
  enc->fc.out = fc_out;
  std::vector<float> b(static_cast<size_t>(features) * fc_out);
  for (int c = 0; c < s.out_c; ++c)
    for (int t = 0; t < s.out_t; ++t)
      for (int x = 0; x < s.out_w; ++x) {
        const size_t torch_in = (static_cast<size_t>(c) * s.out_t + t) * s.out_w + x;
        const size_t engine_in = (static_cast<size_t>(t) * s.out_w + x) * s.out_c + c;
        for (int o = 0; o < fc_out; ++o) b[engine_in * fc_out + o] = w[static_cast<size_t>(o) * features + torch_in];
      }
  enc->fc.weight = kernels::pack_b(b.data(), features, fc_out);
  enc->fc.bias = finite_f32(f, prefix + ".fc.bias");
}

// Load time stays bounded for any file: a fold costs features x hidden x decoder_hidden
// multiply-adds (CMU: 0.27 G short, 0.81 G long; H3.6M: 0.70 G, 1.64 G).
constexpr int64_t kMaxFoldMultiplyAdds = int64_t{4} << 30;

// The first `cols` columns of the packed `fc` (features x fc.out) times `half` (cols x dec,
// row-major), in double and rounded once: a features x dec row-major matrix. A block of
// feature rows at a time, read in place from the packed layer, so the temporaries of
// `fc`'s side stay at 2 x 256 rows (whole-matrix double copies would add tens of MiB to the
// loader's peak memory).
std::vector<float> fold_columns(const kernels::PackedMatrix& fc, int64_t cols, const std::vector<double>& half,
                                int64_t dec) {
  const int64_t features = fc.k;
  const auto w = [&fc](int64_t k, int64_t n) {
    return fc.values[(n / kernels::kPanel * fc.k + k) * kernels::kPanel + n % kernels::kPanel];
  };
  std::vector<float> folded(static_cast<size_t>(features * dec));
  const int64_t kRows = std::min<int64_t>(256, features);
  std::vector<double> a(static_cast<size_t>(kRows * cols)), product(static_cast<size_t>(kRows * dec));
  for (int64_t i0 = 0; i0 < features; i0 += kRows) {
    const int64_t rows = std::min(kRows, features - i0);
    for (int64_t i = 0; i < rows; ++i)
      for (int64_t j = 0; j < cols; ++j) a[static_cast<size_t>(i * cols + j)] = w(i0 + i, j);
    kernels::gemm_f64(static_cast<int>(rows), static_cast<int>(dec), static_cast<int>(cols), a.data(), half.data(),
                      product.data());
    for (int64_t i = 0; i < rows * dec; ++i)
      folded[static_cast<size_t>(i0 * dec + i)] = static_cast<float>(product[static_cast<size_t>(i)]);
  }
  return folded;
}

std::vector<double> unpack_f64(const kernels::PackedMatrix& p) {
  const std::vector<float> f = kernels::unpack_b(p);
  return {f.begin(), f.end()};
}

// short.fc then fc1's z_short half, as one features x decoder_hidden matrix, when that is
// fewer multiply-adds per step than the two (always, unless decoder_hidden is far above
// hidden).
void fold_short_fc_into_fc1(Model::Impl* m) {
  const DenseLayer& fc = m->short_encoder.fc;
  const DenseLayer& half = m->decoder_fc1_short;
  const int64_t features = fc.in, hidden = fc.out, dec = half.out;
  if (features * dec >= features * hidden + hidden * dec) return;
  if (features * hidden > kMaxFoldMultiplyAdds / dec) return;
  const std::vector<double> b = unpack_f64(half.weight);
  m->short_fc1.in = fc.in;
  m->short_fc1.out = half.out;
  m->short_fc1.weight = kernels::pack_b(fold_columns(fc.weight, hidden, b, dec).data(), fc.in, half.out);
  m->fc1_folded_bias.resize(static_cast<size_t>(dec));
  for (int64_t o = 0; o < dec; ++o) {
    double sum = m->decoder_fc1_long.bias[static_cast<size_t>(o)];
    for (int64_t j = 0; j < hidden; ++j)
      sum += static_cast<double>(fc.bias[static_cast<size_t>(j)]) * b[static_cast<size_t>(j * dec + o)];
    m->fc1_folded_bias[static_cast<size_t>(o)] = static_cast<float>(sum);
  }
}

// long.fc's z_long columns then fc1's z_long half, likewise (Model::Impl::long_fc1), with
// every bias of fc1's pre-activation in its own: fc1's, long.fc's, and short.fc's where
// fold_short_fc_into_fc1 (which runs first) took short.fc in. The class logits' columns
// are left out: a forecast never reads them (classification runs them alone, long_classes).
void fold_long_fc_into_fc1(Model::Impl* m) {
  const DenseLayer& fc = m->long_encoder.fc;
  const DenseLayer& half = m->decoder_fc1_long;
  const int64_t features = fc.in, hidden = half.in, dec = half.out;
  if (features * dec >= features * fc.out + hidden * dec) return;
  if (features * hidden > kMaxFoldMultiplyAdds / dec) return;
  const std::vector<double> b = unpack_f64(half.weight);
  DenseLayer& f = m->long_fc1;
  f.in = fc.in;
  f.out = static_cast<int>(dec);
  f.weight = kernels::pack_b(fold_columns(fc.weight, hidden, b, dec).data(), f.in, f.out);
  // Summed in double and rounded once.
  std::vector<double> bias(half.bias.begin(), half.bias.end());
  const auto add_product = [&bias, dec](const std::vector<float>& x, const std::vector<double>& w) {
    for (size_t j = 0; j < x.size(); ++j)
      for (int64_t o = 0; o < dec; ++o) bias[static_cast<size_t>(o)] += static_cast<double>(x[j]) * w[j * dec + o];
  };
  add_product(std::vector<float>(fc.bias.begin(), fc.bias.begin() + hidden), b);
  if (m->short_fc1.in > 0) add_product(m->short_encoder.fc.bias, unpack_f64(m->decoder_fc1_short.weight));
  f.bias.assign(bias.begin(), bias.end());
}

// Columns [first, first + count) of a packed layer, with their biases, as a layer of their own.
DenseLayer columns_of(const DenseLayer& d, int first, int count) {
  std::vector<float> b(static_cast<size_t>(d.in) * count);
  for (int k = 0; k < d.in; ++k)
    for (int j = 0; j < count; ++j) {
      const int n = first + j;
      b[static_cast<size_t>(k) * count + j] =
          d.weight
              .values[(static_cast<size_t>(n / kernels::kPanel) * d.in + k) * kernels::kPanel + n % kernels::kPanel];
    }
  DenseLayer out;
  out.in = d.in;
  out.out = count;
  out.weight = kernels::pack_b(b.data(), d.in, count);
  out.bias.assign(d.bias.begin() + first, d.bias.begin() + first + count);
  return out;
}

// The steps of the forward pass, now that folding is decided (ForwardPlan).
ForwardPlan resolve_forward_plan(const Model::Impl& m) {
  const auto step = [](const DenseLayer& d, const std::vector<float>& bias, Rows in, Rows out, bool fc1 = false) {
    // fc1's steps add onto h (which starts as fc1's z_long part) and end in its leaky ReLU.
    return DenseStep{&d.weight, bias.empty() ? nullptr : bias.data(), in, out, fc1, fc1};
  };
  const bool short_folded = m.short_fc1.in > 0;
  ForwardPlan p;
  if (m.long_fc1.in > 0) {  // long.fc x fc1's z_long half
    p.long_term = {step(m.long_fc1, m.long_fc1.bias, Rows::long_features, Rows::decoder_base)};
  } else {  // z_long (and the class logits past `hidden`, which fc1 does not read), then fc1's half
    p.long_term = {step(m.long_encoder.fc, m.long_encoder.fc.bias, Rows::long_features, Rows::z),
                   step(m.decoder_fc1_long, short_folded ? m.fc1_folded_bias : m.decoder_fc1_long.bias, Rows::z,
                        Rows::decoder_base)};
  }
  if (short_folded) {  // short.fc x fc1's z_short half
    p.short_term = {step(m.short_fc1, {}, Rows::short_features, Rows::h, /*fc1=*/true)};
  } else {  // z_short, then fc1's half
    p.short_term = {step(m.short_encoder.fc, m.short_encoder.fc.bias, Rows::short_features, Rows::z),
                    step(m.decoder_fc1_short, {}, Rows::z, Rows::h, /*fc1=*/true)};
  }
  p.short_term.push_back(step(m.decoder_fc2, m.decoder_fc2.bias, Rows::h, Rows::x_hat));
  const DenseLayer& classes = m.long_classes.in > 0 ? m.long_classes : m.long_encoder.fc;
  p.classes = step(classes, classes.bias, Rows::long_features, Rows::z);
  return p;
}

// Multiply-adds of an encoder over its whole input, its fc (to `fc_out` values) included.
int64_t encoder_macs(const ConvEncoder& e, int fc_out) {
  int64_t macs = 0;
  for (const auto& s : e.conv) macs += static_cast<int64_t>(s.positions()) * s.patch() * s.out_c;
  return macs + static_cast<int64_t>(e.conv[2].positions()) * e.conv[2].out_c * fc_out;
}

}  // namespace

ConvEncoder make_encoder_geometry(const std::string& path, const Config& cfg, const char* name, int frames) {
  ConvEncoder enc;
  enc.frames = frames;
  const bool same = cfg.padding == Padding::kSame;
  int t = frames, w = cfg.input_dim, c = 1;
  for (int l = 0; l < 3; ++l) {
    kernels::ConvShape& s = enc.conv[l];
    s.in_t = t;
    s.in_w = w;
    s.in_c = c;
    s.out_c = cfg.channels[l];
    s.kernel_t = cfg.kernel_t;
    s.kernel_w = cfg.kernel_d;
    s.stride_t = cfg.stride_t;
    s.stride_w = cfg.stride_d;
    if (!kernels::conv_axis(t, s.kernel_t, s.stride_t, same, &s.out_t, &s.pad_t))
      fail(path, std::string("config: the ") + name + "-term encoder's input of " + std::to_string(frames) +
                     " frames is too short: conv" + std::to_string(l + 1) + " gets " + std::to_string(t) +
                     " rows, fewer than the kernel's " + std::to_string(s.kernel_t) + " with " +
                     (same ? "same" : "valid") + " padding");
    if (!kernels::conv_axis(w, s.kernel_w, s.stride_w, same, &s.out_w, &s.pad_w))
      fail(path, std::string("config: input_dim = ") + std::to_string(cfg.input_dim) + " is too small for the " + name +
                     "-term encoder: conv" + std::to_string(l + 1) + " gets " + std::to_string(w) +
                     " columns, fewer than the kernel's " + std::to_string(s.kernel_w) + " with " +
                     (same ? "same" : "valid") + " padding");
    t = s.out_t;
    w = s.out_w;
    c = s.out_c;
  }
  return enc;
}

Model::Model(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
  if (!impl_) throw Error("Model: built without weights (use Model::load)");
}
Model::~Model() = default;

const Config& Model::config() const { return impl_->config; }
const std::vector<TensorInfo>& Model::tensors() const { return impl_->tensors; }
int64_t Model::parameter_count() const { return impl_->parameter_count; }

int64_t Model::multiply_adds(int horizon) const {
  if (horizon < 1) throw Error("multiply_adds: horizon must be >= 1, got " + std::to_string(horizon));
  const Impl& m = *impl_;
  const Config& c = m.config;
  const int64_t decoder = 2 * int64_t{c.hidden} * c.decoder_hidden + int64_t{c.decoder_hidden} * c.input_dim;
  return encoder_macs(m.long_encoder, c.hidden + static_cast<int>(c.classes.size())) +
         horizon * (encoder_macs(m.short_encoder, c.hidden) + decoder);
}

const std::vector<float>& Model::mean_pose() const { return impl_->norm.mean; }
const std::vector<float>& Model::pose_covariance() const { return impl_->pose_covariance; }
const Normalizer& Model::normalizer() const { return impl_->norm; }

void Model::normalized_extent(const float* raw, int frames, float* extent) const {
  if (frames < 0) throw Error("normalized_extent: frames must be >= 0, got " + std::to_string(frames));
  if (frames > 0 && (!raw || !extent)) throw Error("normalized_extent: raw and extent must not be null");
  const Normalizer& n = impl_->norm;
  const size_t dim = static_cast<size_t>(impl_->config.raw_dim);
  for (int f = 0; f < frames; ++f) {
    const float* x = raw + f * dim;
    float worst = 0.f;
    // A non-finite value in any dim (one the network ignores included) makes the pose unusable.
    for (size_t k = 0; k < dim; ++k)
      if (!std::isfinite(x[k])) worst = std::numeric_limits<float>::infinity();
    for (size_t k = 0; k < n.dims.size(); ++k) {
      const float z = std::abs(n.normalized(x, k));
      // A NaN compares false: it is made +inf so that no test against it can pass.
      worst = std::isnan(z) ? std::numeric_limits<float>::infinity() : std::max(worst, z);
      if (std::isinf(worst)) break;
    }
    extent[f] = worst;
  }
}

int Model::first_diverged_frame(const float* raw, int frames, float threshold) const {
  if (frames < 0) throw Error("first_diverged_frame: frames must be >= 0, got " + std::to_string(frames));
  if (frames > 0 && !raw) throw Error("first_diverged_frame: raw must not be null");
  float extent = 0.f;
  const size_t dim = static_cast<size_t>(impl_->config.raw_dim);
  for (int f = 0; f < frames; ++f) {
    normalized_extent(raw + f * dim, 1, &extent);
    if (!(extent <= threshold)) return f;
  }
  return -1;
}

std::shared_ptr<const Model> Model::load(const std::string& path) {
  const SafetensorsFile f = SafetensorsFile::read(path);
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  Config& cfg = impl->config;
  cfg = parse_config(path, f.metadata());
  const int n_classes = static_cast<int>(cfg.classes.size());

  // 1. Geometry and every tensor's dtype and shape, before reading any data.
  impl->long_encoder = make_encoder_geometry(path, cfg, "long", cfg.long_frames);
  impl->short_encoder = make_encoder_geometry(path, cfg, "short", cfg.window);
  check_scratch(path, cfg, impl->long_encoder, impl->short_encoder);
  load_encoder(f, cfg, "long", cfg.hidden + n_classes, &impl->long_encoder);
  load_encoder(f, cfg, "short", cfg.hidden, &impl->short_encoder);
  // The engine keeps each conv layer's rows in rings as long as the frames a
  // window spans plus two periods (the product of the time strides so far), which the
  // per-buffer sizes above do not bound: a few-KB file could otherwise ask for gigabytes.
  const int64_t engine_bytes = ForecastEngine::bytes_for(*impl, 1);
  if (engine_bytes > kMaxScratchBytesPerSequence)
    fail(path, "config: forecasting one sequence would need " + std::to_string(engine_bytes >> 20) +
                   " MiB of scratch (the incremental engine's conv row caches), over the limit of " +
                   std::to_string(kMaxScratchBytesPerSequence >> 20) + " MiB");
  expect_tensor(f, "decoder.fc1.weight", "F32", {cfg.decoder_hidden, 2 * cfg.hidden});
  expect_tensor(f, "decoder.fc1.bias", "F32", {cfg.decoder_hidden});
  expect_tensor(f, "decoder.fc2.weight", "F32", {cfg.input_dim, cfg.decoder_hidden});
  expect_tensor(f, "decoder.fc2.bias", "F32", {cfg.input_dim});
  expect_tensor(f, "norm.mean", "F32", {cfg.raw_dim});
  expect_tensor(f, "norm.std", "F32", {cfg.raw_dim});
  expect_tensor(f, "norm.dims_to_use", "I64", {cfg.input_dim});

  for (const auto& [name, e] : f.entries()) {
    TensorInfo info{name, e.dtype, e.shape, static_cast<int64_t>(e.end - e.begin)};
    // Extra tensors are allowed and ignored (docs/SECURITY.md); they are listed, not counted.
    if (is_network_tensor(name)) impl->parameter_count += e.elements();
    impl->tensors.push_back(std::move(info));
  }

  // 2. Data: finite values, then pack.
  pack_encoder(f, "long", cfg.hidden + n_classes, &impl->long_encoder);
  pack_encoder(f, "short", cfg.hidden, &impl->short_encoder);
  const std::vector<float> fc1_w = finite_f32(f, "decoder.fc1.weight");
  const std::vector<float> fc1_b = finite_f32(f, "decoder.fc1.bias");
  impl->decoder_fc1_long = pack_dense(fc1_w, fc1_b, cfg.decoder_hidden, 2 * cfg.hidden, 0, cfg.hidden);
  impl->decoder_fc1_short = pack_dense(fc1_w, {}, cfg.decoder_hidden, 2 * cfg.hidden, cfg.hidden, cfg.hidden);
  impl->decoder_fc2 = pack_dense(finite_f32(f, "decoder.fc2.weight"), finite_f32(f, "decoder.fc2.bias"), cfg.input_dim,
                                 cfg.decoder_hidden);
  fold_short_fc_into_fc1(impl.get());
  fold_long_fc_into_fc1(impl.get());
  // What a fold took in is read by nothing now: dropped, but for long.fc's class-logit
  // columns, which classification reads (docs/PERF-LOG.md: 10 MiB less for the CMU model).
  ConvEncoder &lo = impl->long_encoder, &sh = impl->short_encoder;
  if (impl->short_fc1.in > 0) {
    sh.fc = {};
    impl->decoder_fc1_short = {};
  }
  if (impl->long_fc1.in > 0) {
    if (n_classes > 0) impl->long_classes = columns_of(lo.fc, cfg.hidden, n_classes);
    lo.fc = {};
    impl->decoder_fc1_long = {};
  }
  // One block, in the order a forecast reads them (classification's last). An empty layer
  // takes no room.
  kernels::gather_packed({&sh.conv_weight[0], &sh.conv_weight[1], &sh.conv_weight[2], &impl->short_fc1.weight,
                          &sh.fc.weight, &impl->decoder_fc1_short.weight, &impl->decoder_fc2.weight, &lo.conv_weight[0],
                          &lo.conv_weight[1], &lo.conv_weight[2], &impl->long_fc1.weight, &lo.fc.weight,
                          &impl->decoder_fc1_long.weight, &impl->long_classes.weight});

  impl->plan = resolve_forward_plan(*impl);

  Normalizer& norm = impl->norm;
  norm.mean = finite_f32(f, "norm.mean");
  norm.std = finite_f32(f, "norm.std");
  const std::vector<int64_t> dims = f.i64("norm.dims_to_use");
  for (size_t i = 0; i < dims.size(); ++i) {
    if (dims[i] < 0 || dims[i] >= cfg.raw_dim)
      fail(path, "tensor 'norm.dims_to_use': element " + std::to_string(i) + " = " + std::to_string(dims[i]) +
                     " is outside [0, raw_dim = " + std::to_string(cfg.raw_dim) + ")");
    if (i > 0 && dims[i] <= dims[i - 1])
      fail(path, "tensor 'norm.dims_to_use': must be strictly increasing, element " + std::to_string(i) + " = " +
                     std::to_string(dims[i]) + " follows " + std::to_string(dims[i - 1]));
    const float s = norm.std[static_cast<size_t>(dims[i])];
    // Normalization divides by it: zero, negative or subnormal would give Inf or garbage.
    if (!(s >= std::numeric_limits<float>::min()))
      fail(path, "tensor 'norm.std': element " + std::to_string(dims[i]) +
                     " (a used dim) must be a positive normal float, got " + float_text(s));
    norm.dims.push_back(static_cast<int>(dims[i]));
    norm.used_mean.push_back(norm.mean[static_cast<size_t>(dims[i])]);
    norm.used_std.push_back(s);
  }
  load_pose_covariance(f, cfg, &impl->pose_covariance);
  return std::shared_ptr<const Model>(new Model(std::move(impl)));
}

}  // namespace convmotion
