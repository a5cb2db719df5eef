// The Python extension: libconvmotion's Model, Forecaster, StreamingForecaster and
// TrackerForecaster, the pose file reader, kinematics (forward, world positions, the
// positions solver) and the paper's evaluation, over NumPy arrays. It binds only the public
// headers (include/convmotion/) and the evaluation's (src/eval/evaluation.hpp); io/csv.hpp
// for the text `motionpred` writes. The package's Python layer (convmotion/__init__.py,
// trackers.py) is the public API: it turns whatever the caller passes into C-contiguous
// float32 once and checks shapes; this file trusts those shapes only as far as it re-checks
// them, so a direct call cannot overrun.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "convmotion/convmotion.hpp"
#include "convmotion/kinematics.hpp"
#include "convmotion/trackers.hpp"
#include "eval/evaluation.hpp"
#include "io/csv.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using Floats = nb::ndarray<const float, nb::c_contig, nb::device::cpu>;
using Doubles = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using OutArray = nb::ndarray<nb::numpy, float>;

// A NumPy array of `shape` that owns `data` (moved in).
template <typename T>
nb::ndarray<nb::numpy, T> to_numpy(std::vector<T>&& data, std::vector<size_t> shape) {
  auto* owned = new std::vector<T>(std::move(data));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T>(owned->data(), shape.size(), shape.data(), owner);
}

[[noreturn]] void fail(const std::string& what) { throw convmotion::Error(what); }

nb::dict config_dict(const convmotion::Config& c) {
  nb::dict d;
  d["raw_dim"] = c.raw_dim;
  d["input_dim"] = c.input_dim;
  d["seed_length"] = c.seed_length;
  d["long_frames"] = c.long_frames;
  d["window"] = c.window;
  d["channels"] = c.channels;
  d["kernel"] = std::vector<int>{c.kernel_t, c.kernel_d};
  d["stride"] = std::vector<int>{c.stride_t, c.stride_d};
  d["padding"] = c.padding == convmotion::Padding::kSame ? "same" : "valid";
  d["leaky_slope"] = c.leaky_slope;
  d["hidden"] = c.hidden;
  d["decoder_hidden"] = c.decoder_hidden;
  d["classes"] = c.classes;
  d["frame_ms"] = c.frame_ms;
  d["dataset"] = c.dataset;
  // What a frame holds (docs/FORMAT.md): a positions model's joints, units and coordinates;
  // an angles model has none of them (empty list, None).
  const bool positions = c.representation == convmotion::Representation::kPositions;
  d["representation"] = positions ? "positions" : "angles";
  d["joints"] = c.joints;
  d["units"] = positions ? nb::object(nb::str("mm")) : nb::none();
  d["coordinates"] = positions ? nb::object(nb::str("root")) : nb::none();
  return d;
}

// seeds: (batch, seed_length, raw_dim) float32, as __init__.py makes it.
int check_seeds(const convmotion::Config& c, const Floats& seeds) {
  if (seeds.ndim() != 3 || seeds.shape(1) != static_cast<size_t>(c.seed_length) ||
      seeds.shape(2) != static_cast<size_t>(c.raw_dim))
    fail("seeds: expected (batch, " + std::to_string(c.seed_length) + ", " + std::to_string(c.raw_dim) + ") float32");
  if (seeds.shape(0) < 1) fail("seeds: an empty batch");
  return static_cast<int>(seeds.shape(0));
}

// One Forecaster per object, its calls one at a time: the engine's scratch is not shared
// between threads, and the GIL is released while it runs.
class PyForecaster {
 public:
  PyForecaster(std::shared_ptr<const convmotion::Model> model, int max_batch, int threads)
      : model_(std::move(model)), f_(model_, max_batch, threads) {}

  OutArray forecast(const Floats& seeds, int horizon) {
    const convmotion::Config& c = model_->config();
    const int batch = check_seeds(c, seeds);
    if (horizon < 1) fail("horizon " + std::to_string(horizon) + ": must be at least 1");
    const size_t n = static_cast<size_t>(batch) * static_cast<size_t>(horizon) * static_cast<size_t>(c.raw_dim);
    if (n / static_cast<size_t>(horizon) != static_cast<size_t>(batch) * c.raw_dim || n > (size_t{1} << 31))
      fail("horizon " + std::to_string(horizon) + ": the forecast would hold " + std::to_string(n) +
           " floats, more than 2^31");
    std::vector<float> out(n);
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(busy_);
      f_.forecast(seeds.data(), batch, horizon, out.data());
    }
    return to_numpy(std::move(out),
                    {static_cast<size_t>(batch), static_cast<size_t>(horizon), static_cast<size_t>(c.raw_dim)});
  }

  OutArray classify(const Floats& seeds) {
    const convmotion::Config& c = model_->config();
    const int batch = check_seeds(c, seeds);
    if (c.classes.empty()) fail("classify: the model has no classes (its config lists none)");
    std::vector<float> p(static_cast<size_t>(batch) * c.classes.size());
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(busy_);
      f_.classify(seeds.data(), batch, p.data());
    }
    return to_numpy(std::move(p), {static_cast<size_t>(batch), c.classes.size()});
  }

  int max_batch() const { return f_.max_batch(); }
  int threads() const { return f_.threads(); }

 private:
  std::shared_ptr<const convmotion::Model> model_;
  convmotion::Forecaster f_;
  std::mutex busy_;
};

class PyStreaming {
 public:
  explicit PyStreaming(std::shared_ptr<const convmotion::Model> model) : model_(std::move(model)), s_(model_) {}

  void push(const Floats& frame) {
    if (frame.ndim() != 1 || frame.shape(0) != static_cast<size_t>(model_->config().raw_dim))
      fail("frame: expected " + std::to_string(model_->config().raw_dim) + " float32 values");
    std::lock_guard<std::mutex> lock(busy_);
    s_.push(frame.data());
  }

  OutArray forecast(int horizon) {
    const int raw_dim = model_->config().raw_dim;
    if (horizon < 1) fail("horizon " + std::to_string(horizon) + ": must be at least 1");
    if (static_cast<int64_t>(horizon) * raw_dim > (int64_t{1} << 31))
      fail("horizon " + std::to_string(horizon) + ": the forecast would hold more than 2^31 floats");
    std::vector<float> out(static_cast<size_t>(horizon) * static_cast<size_t>(raw_dim));
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(busy_);
      s_.forecast(horizon, out.data());
    }
    return to_numpy(std::move(out), {static_cast<size_t>(horizon), static_cast<size_t>(raw_dim)});
  }

  bool ready() {
    std::lock_guard<std::mutex> lock(busy_);
    return s_.ready();
  }
  int64_t frames_pushed() {
    std::lock_guard<std::mutex> lock(busy_);
    return s_.frames_pushed();
  }
  void reset() {
    std::lock_guard<std::mutex> lock(busy_);
    s_.reset();
  }

 private:
  std::shared_ptr<const convmotion::Model> model_;
  convmotion::StreamingForecaster s_;
  std::mutex busy_;
};

// Every `every`-th row of a pose file (plain or gzip-compressed text), as `motionpred
// predict --every` takes them; raw_dim < 0 takes the width of the first line. -> (frames,
// lines): the values and each kept frame's 1-based line in the file.
nb::tuple read_pose_file(const std::string& path, int every, int raw_dim) {
  if (every < 1) fail("every " + std::to_string(every) + ": must be at least 1");
  convmotion::PoseFile t;
  {
    nb::gil_scoped_release release;
    t = convmotion::read_pose_file(path, raw_dim, every);
  }
  const size_t rows = static_cast<size_t>(t.frames), cols = static_cast<size_t>(t.width);
  std::vector<int32_t> lines(t.lines.begin(), t.lines.end());
  return nb::make_tuple(to_numpy(std::move(t.values), {rows, cols}), to_numpy(std::move(lines), {rows}));
}

// Pose text already in memory (a Ray datasource's stream): as read_pose_file reads a file,
// every `every`-th frame, errors naming `source`, line and column.
OutArray parse_pose_text(const nb::bytes& text, const std::string& source, int every, int raw_dim) {
  if (every < 1) fail("every " + std::to_string(every) + ": must be at least 1");
  convmotion::PoseFile t;
  {
    const std::string_view view(text.c_str(), text.size());
    nb::gil_scoped_release release;
    t = convmotion::parse_pose_csv(view, source, raw_dim);
  }
  t = convmotion::every_nth_frame(t, every);
  const size_t rows = static_cast<size_t>(t.frames), cols = static_cast<size_t>(t.width);
  return to_numpy(std::move(t.values), {rows, cols});
}

// Per frame, the largest |(x - mean) / std| over the dims the network reads (+inf for a
// non-finite value): how far poses lie from the training data.
OutArray normalized_extent(const convmotion::Model& model, const Floats& raw) {
  const int raw_dim = model.config().raw_dim;
  if (raw.ndim() != 2 || raw.shape(1) != static_cast<size_t>(raw_dim))
    fail("poses: expected (frames, " + std::to_string(raw_dim) + ") float32");
  std::vector<float> extent(raw.shape(0));
  model.normalized_extent(raw.data(), static_cast<int>(raw.shape(0)), extent.data());
  return to_numpy(std::move(extent), {raw.shape(0)});
}

// `what`: the angle-only function asking, named in the error a positions model gets.
const convmotion::Skeleton& skeleton_of(const convmotion::Model& model, const char* what) {
  const convmotion::Config& c = model.config();
  if (c.representation == convmotion::Representation::kPositions)
    fail(std::string(what) + ": the model is a positions model (its frames hold x, y, z in mm of its " +
         std::to_string(c.joints.size()) + " joints, root-relative; its forecast is already positions), " + what +
         " is for an angles model");
  const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(model.config().dataset);
  if (sk.raw_dim != model.config().raw_dim)
    fail("model: raw_dim " + std::to_string(model.config().raw_dim) + " is not the " + sk.name + " skeleton's " +
         std::to_string(sk.raw_dim));
  return sk;
}

void check_root(const Doubles& rotation, const Doubles& translation) {
  if (rotation.ndim() != 2 || rotation.shape(0) != 3 || rotation.shape(1) != 3)
    fail("root: the rotation must be a 3 x 3 float64 array");
  if (translation.ndim() != 1 || translation.shape(0) != 3) fail("root: the translation must be 3 float64 values");
}

convmotion::RootState root_state(const Doubles& rotation, const Doubles& translation) {
  check_root(rotation, translation);
  convmotion::RootState r;
  std::copy(rotation.data(), rotation.data() + 9, r.rotation);
  std::copy(translation.data(), translation.data() + 3, r.translation);
  return r;
}

// Joint positions (mm) in the world frame of `frames` consecutive raw poses; the root starts
// at (rotation, translation), the pose a PositionsSolver left it at, or the identity.
OutArray world_positions(const convmotion::Model& model, const Floats& raw, const Doubles& rotation,
                         const Doubles& translation) {
  const convmotion::Skeleton& sk = skeleton_of(model, "world_positions");
  if (raw.ndim() != 2 || raw.shape(1) != static_cast<size_t>(sk.raw_dim))
    fail("poses: expected (frames, " + std::to_string(sk.raw_dim) + ") float32");
  convmotion::RootState root = root_state(rotation, translation);
  const size_t n = raw.shape(0), J = static_cast<size_t>(sk.joints);
  std::vector<float> xyz(n * J * 3);
  convmotion::world_positions(sk, raw.data(), static_cast<int>(n), model.config().frame_ms, xyz.data(), &root);
  return to_numpy(std::move(xyz), {n, J, 3});
}

// A forecast's positions (mm) in the world frame of its seed (the seed's root integrated first).
OutArray forecast_positions(const convmotion::Model& model, const Floats& seed, const Floats& forecast) {
  const convmotion::Skeleton& sk = skeleton_of(model, "world_positions");
  const size_t d = static_cast<size_t>(sk.raw_dim);
  if (seed.ndim() != 2 || seed.shape(1) != d || forecast.ndim() != 2 || forecast.shape(1) != d)
    fail("poses: expected (frames, " + std::to_string(sk.raw_dim) + ") float32 seed and forecast");
  std::vector<float> xyz =
      convmotion::forecast_positions(sk, seed.data(), static_cast<int>(seed.shape(0)), forecast.data(),
                                     static_cast<int>(forecast.shape(0)), model.config().frame_ms);
  return to_numpy(std::move(xyz), {forecast.shape(0), static_cast<size_t>(sk.joints), 3});
}

// The library's positions solver (convmotion::raw_from_positions) with the state it carries
// from call to call, started from a model's mean pose and training statistics, as `motionpred
// predict --input-format positions` starts it.
class PyPositionsSolver {
 public:
  explicit PyPositionsSolver(std::shared_ptr<const convmotion::Model> model)
      : model_(std::move(model)),
        skeleton_(&skeleton_of(*model_, "PositionsSolver")),
        state_(convmotion::positions_in_state(*model_)) {}

  // xyz: (frames, joints, 3) mm -> (raw (frames, raw_dim), fit (frames,) mm, rotations
  // (frames, 3, 3), translations (frames, 3)): each frame's root world pose after it.
  nb::tuple solve(const Floats& xyz, double frame_ms) {
    const size_t J = static_cast<size_t>(skeleton_->joints), d = static_cast<size_t>(skeleton_->raw_dim);
    if (xyz.ndim() != 3 || xyz.shape(1) != J || xyz.shape(2) != 3)
      fail("positions: expected (frames, " + std::to_string(J) + ", 3) float32 for the " + skeleton_->name +
           " skeleton");
    const size_t n = xyz.shape(0);
    std::vector<float> raw(n * d), fit(n);
    std::vector<double> rotations(n * 9), translations(n * 3);
    {
      std::lock_guard<std::mutex> lock(busy_);
      convmotion::PositionsInState next = state_;  // the state changes only when every frame solves
      for (size_t f = 0; f < n; ++f) {
        try {
          convmotion::raw_from_positions(*skeleton_, xyz.data() + f * J * 3, 1, frame_ms, raw.data() + f * d,
                                         fit.data() + f, &next);
        } catch (const convmotion::Error& e) {
          // The solver counts frames within its call, here always 0: name the frame of this call.
          const std::string what = e.what();
          const size_t at = what.find("frame 0");
          fail("positions: " + (at == std::string::npos
                                    ? what
                                    : what.substr(0, at) + "frame " + std::to_string(f) + what.substr(at + 7)));
        }
        std::copy(next.root.rotation, next.root.rotation + 9, rotations.begin() + static_cast<ptrdiff_t>(f * 9));
        std::copy(next.root.translation, next.root.translation + 3,
                  translations.begin() + static_cast<ptrdiff_t>(f * 3));
      }
      state_ = std::move(next);
    }
    return nb::make_tuple(to_numpy(std::move(raw), {n, d}), to_numpy(std::move(fit), {n}),
                          to_numpy(std::move(rotations), {n, 3, 3}), to_numpy(std::move(translations), {n, 3}));
  }

  int64_t frames_solved() {
    std::lock_guard<std::mutex> lock(busy_);
    return state_.frames;
  }
  void reset() {
    std::lock_guard<std::mutex> lock(busy_);
    state_ = convmotion::positions_in_state(*model_);
  }

 private:
  std::shared_ptr<const convmotion::Model> model_;
  const convmotion::Skeleton* skeleton_;
  convmotion::PositionsInState state_;
  std::mutex busy_;
};

// A joint set as the plain data it is: {"name", "joints", "landmarks"}.
nb::dict joint_set_dict(const convmotion::JointSet& set) {
  nb::dict d;
  d["name"] = set.name;
  d["joints"] = set.joints;
  d["landmarks"] = set.landmarks;
  return d;
}

// convmotion::TrackerForecaster over NumPy: one call at a time (a mutex), the GIL released
// while it fits or forecasts. Times cross in seconds (double), as the C API's.
class PyTracker {
 public:
  PyTracker(std::shared_ptr<const convmotion::Model> model, convmotion::JointSet set, convmotion::TrackerFrame frame)
      : model_(std::move(model)), t_(model_, std::move(set), frame), joints_(t_.joint_set().joints.size()) {}

  // xyz: (joints, 3); confidence: None or (joints,); time_s: NaN for an untimed push (one
  // model frame after the previous). -> (grid frames fitted, reset, given, rms_mm, scale,
  // bones_off, left_right_swapped).
  nb::tuple push(const Floats& xyz, double time_s, const Floats& confidence) {
    if (xyz.ndim() != 2 || xyz.shape(0) != joints_ || xyz.shape(1) != 3)
      fail("positions: expected (" + std::to_string(joints_) + ", 3) float32, the joints of \"" + t_.joint_set().name +
           "\"");
    const bool weighted = confidence.is_valid();
    if (weighted && (confidence.ndim() != 1 || confidence.shape(0) != joints_))
      fail("confidence: expected " + std::to_string(joints_) + " float32 values, one a joint of \"" +
           t_.joint_set().name + "\"");
    const float* c = weighted ? confidence.data() : nullptr;
    convmotion::TimedFit fit;
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(busy_);
      if (std::isnan(time_s)) {
        fit.last = t_.push(xyz.data(), c);
        fit.frames = 1;
      } else {
        fit = t_.push(std::chrono::duration<double>(time_s), xyz.data(), c);
      }
    }
    return nb::make_tuple(fit.frames, fit.reset, fit.last.given, fit.last.rms_mm, fit.last.scale, fit.last.bones_off,
                          fit.last.left_right_swapped);
  }

  // -> (horizon x joints x 3 in the tracker's units and axes, the first frame's time in seconds).
  nb::tuple forecast(int horizon) {
    if (horizon < 1) fail("horizon " + std::to_string(horizon) + ": must be at least 1");
    if (static_cast<int64_t>(horizon) * static_cast<int64_t>(joints_) * 3 > (int64_t{1} << 31))
      fail("horizon " + std::to_string(horizon) + ": the forecast would hold more than 2^31 floats");
    std::vector<float> out;
    double first_ms = 0;
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(busy_);
      out = t_.forecast(horizon);
      first_ms = t_.next_frame_time().count();
    }
    return nb::make_tuple(to_numpy(std::move(out), {static_cast<size_t>(horizon), joints_, 3}), first_ms / 1000.0);
  }

  OutArray solved_seed() {
    std::lock_guard<std::mutex> lock(busy_);
    std::vector<float> seed = t_.solved_seed();
    const size_t d = static_cast<size_t>(model_->config().raw_dim);
    const size_t frames = seed.size() / d;
    return to_numpy(std::move(seed), {frames, d});
  }

  bool ready() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.ready();
  }
  bool warming() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.warming();
  }
  int64_t frames_pushed() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.frames_pushed();
  }
  double scale() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.scale();
  }
  double next_frame_time_s() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.next_frame_time().count() / 1000.0;
  }
  double max_gap_s() {
    std::lock_guard<std::mutex> lock(busy_);
    return t_.max_gap().count() / 1000.0;
  }
  void set_max_gap_s(double seconds) {
    std::lock_guard<std::mutex> lock(busy_);
    t_.set_max_gap(std::chrono::duration<double>(seconds));
  }
  void reset() {
    std::lock_guard<std::mutex> lock(busy_);
    t_.reset();
  }
  nb::dict joint_set() const { return joint_set_dict(t_.joint_set()); }  // immutable after construction

 private:
  std::shared_ptr<const convmotion::Model> model_;
  convmotion::TrackerForecaster t_;
  size_t joints_;
  std::mutex busy_;
};

// convmotion::eval::evaluate, as `motionpred eval --json` runs it: -> the same JSON text.
std::string evaluate(const std::shared_ptr<convmotion::Model>& model, const std::string& model_path,
                     const std::string& protocol, const std::string& data_dir, int windows, const std::string& sampling,
                     const std::string& metric, int threads, bool from_positions, bool per_window) {
  namespace ev = convmotion::eval;
  if (!model) fail("model: None is not a Model");
  ev::Options o;
  if (protocol == "cmu")
    o.protocol = ev::Protocol::kCmu;
  else if (protocol == "h36m")
    o.protocol = ev::Protocol::kH36m;
  else
    fail("protocol '" + protocol + "': not cmu or h36m");
  o.data_dir = data_dir;
  o.windows = windows;
  // The window protocols `motionpred eval --windows` names (docs/EVALUATION.md).
  if (sampling == "srnn")
    o.sampling = ev::WindowProtocol::kSrnn;
  else if (sampling == "256")
    o.sampling = ev::WindowProtocol::k256;
  else if (sampling == "all")
    o.sampling = ev::WindowProtocol::kAll;
  else if (!sampling.empty())
    fail("windows '" + sampling + "': not a count, srnn, 256 or all");
  if (o.sampling != ev::WindowProtocol::kDraws && o.protocol != ev::Protocol::kH36m)
    fail("windows '" + sampling + "': a Human3.6M protocol; the CMU protocol takes a count");
  if (!metric.empty()) o.metrics = {metric};
  o.threads = threads;
  o.from_positions = from_positions;
  nb::gil_scoped_release release;
  return ev::format_json(ev::evaluate(model, model_path, o), per_window);
}

// frames: (n, raw_dim) float32 -> (n, joints, 3).
OutArray forward_kinematics(const Floats& frames, const std::string& dataset, bool with_root) {
  const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(dataset);
  if (frames.ndim() != 2 || frames.shape(1) != static_cast<size_t>(sk.raw_dim))
    fail("frames: expected (frames, " + std::to_string(sk.raw_dim) + ") float32 for the " + sk.name + " skeleton");
  const size_t n = frames.shape(0), J = static_cast<size_t>(sk.joints);
  std::vector<float> xyz(n * J * 3);
  const auto root = with_root ? convmotion::RootPosition::kApply : convmotion::RootPosition::kIgnore;
  for (size_t f = 0; f < n; ++f)
    convmotion::forward_kinematics(sk, frames.data() + f * static_cast<size_t>(sk.raw_dim), xyz.data() + f * J * 3,
                                   root);
  return to_numpy(std::move(xyz), {n, J, 3});
}

// The text `motionpred predict` writes: each float's shortest round-trip decimal.
std::string format_pose_csv(const Floats& frames) {
  if (frames.ndim() != 2) fail("frames: expected (frames, values) float32");
  return convmotion::format_pose_csv(frames.data(), static_cast<int>(frames.shape(0)),
                                     static_cast<int>(frames.shape(1)));
}

nb::dict skeleton_dict(const std::string& dataset) {
  const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(dataset);
  nb::dict d;
  d["name"] = sk.name;
  d["joints"] = sk.joints;
  d["raw_dim"] = sk.raw_dim;
  d["parents"] = sk.parents;
  d["joint_names"] = sk.joint_names;
  std::vector<std::vector<int>> bones;
  for (const convmotion::Bone& b : sk.bones) bones.push_back({b.from, b.to});
  d["bones"] = bones;
  std::vector<std::string> sides;
  for (convmotion::Side s : sk.side) sides.emplace_back(convmotion::side_name(s));
  d["sides"] = sides;
  return d;
}

}  // namespace

NB_MODULE(_convmotion, m) {
  m.doc() = "libconvmotion over NumPy (the convmotion package wraps this module)";
  // A bad value passed in, above all: a ValueError, so `except ValueError` catches it too.
  nb::exception<convmotion::Error>(m, "Error", PyExc_ValueError);

  nb::class_<convmotion::Model>(m, "Model")
      .def_static(
          "load",
          [](const std::string& path) {
            nb::gil_scoped_release release;
            return std::const_pointer_cast<convmotion::Model>(convmotion::Model::load(path));
          },
          "path"_a)
      .def_prop_ro("config", [](const convmotion::Model& mo) { return config_dict(mo.config()); })
      .def_prop_ro("classes", [](const convmotion::Model& mo) { return mo.config().classes; })
      .def_prop_ro("parameter_count", &convmotion::Model::parameter_count)
      // A method, not a property: a property's reference_internal policy cannot hand out an
      // array that owns its memory.
      .def("mean_pose",
           [](const convmotion::Model& mo) {
             std::vector<float> mean = mo.mean_pose();
             const size_t n = mean.size();
             return to_numpy(std::move(mean), {n});
           })
      .def("pose_covariance",
           [](const convmotion::Model& mo) -> nb::object {
             if (mo.pose_covariance().empty()) return nb::none();
             std::vector<float> c = mo.pose_covariance();
             const size_t n = mo.mean_pose().size();
             return nb::cast(to_numpy(std::move(c), {n, n}));
           })
      .def("multiply_adds", &convmotion::Model::multiply_adds, "horizon"_a)
      .def("normalized_extent", &normalized_extent, "poses"_a);
  m.attr("DIVERGENCE_THRESHOLD") = convmotion::Model::kDivergenceThreshold;

  nb::class_<PyForecaster>(m, "Forecaster")
      .def(
          "__init__",
          [](PyForecaster* self, std::shared_ptr<convmotion::Model> model, int max_batch, int threads) {
            if (!model) fail("model: None is not a Model");
            new (self) PyForecaster(std::move(model), max_batch, threads);
          },
          "model"_a, "max_batch"_a, "threads"_a)
      .def("forecast", &PyForecaster::forecast, "seeds"_a, "horizon"_a)
      .def("classify", &PyForecaster::classify, "seeds"_a)
      .def_prop_ro("max_batch", &PyForecaster::max_batch)
      .def_prop_ro("threads", &PyForecaster::threads);

  nb::class_<PyStreaming>(m, "StreamingForecaster")
      .def(
          "__init__",
          [](PyStreaming* self, std::shared_ptr<convmotion::Model> model) {
            if (!model) fail("model: None is not a Model");
            new (self) PyStreaming(std::move(model));
          },
          "model"_a)
      .def("push", &PyStreaming::push, "frame"_a)
      .def("forecast", &PyStreaming::forecast, "horizon"_a)
      .def("reset", &PyStreaming::reset)
      .def_prop_ro("ready", &PyStreaming::ready)
      .def_prop_ro("frames_pushed", &PyStreaming::frames_pushed);

  nb::class_<PyPositionsSolver>(m, "PositionsSolver")
      .def(
          "__init__",
          [](PyPositionsSolver* self, std::shared_ptr<convmotion::Model> model) {
            if (!model) fail("model: None is not a Model");
            new (self) PyPositionsSolver(std::move(model));
          },
          "model"_a)
      .def("solve", &PyPositionsSolver::solve, "positions"_a, "frame_ms"_a)
      .def("reset", &PyPositionsSolver::reset)
      .def_prop_ro("frames_solved", &PyPositionsSolver::frames_solved);

  nb::class_<PyTracker>(m, "TrackerForecaster")
      .def(
          "__init__",
          [](PyTracker* self, std::shared_ptr<convmotion::Model> model, const std::string& name,
             const std::vector<std::string>& joints, const std::vector<std::string>& landmarks, bool metres,
             bool z_up) {
            if (!model) fail("model: None is not a Model");
            const convmotion::TrackerFrame frame{metres ? convmotion::Units::kMetres : convmotion::Units::kMillimetres,
                                                 z_up ? convmotion::Up::kZ : convmotion::Up::kY};
            new (self) PyTracker(std::move(model), convmotion::JointSet{name, joints, landmarks}, frame);
          },
          "model"_a, "name"_a, "joints"_a, "landmarks"_a, "metres"_a, "z_up"_a)
      .def("push", &PyTracker::push, "positions"_a, "time_s"_a, "confidence"_a.none())
      .def("forecast", &PyTracker::forecast, "horizon"_a)
      .def("solved_seed", &PyTracker::solved_seed)
      .def("reset", &PyTracker::reset)
      .def_prop_ro("ready", &PyTracker::ready)
      .def_prop_ro("warming", &PyTracker::warming)
      .def_prop_ro("frames_pushed", &PyTracker::frames_pushed)
      .def_prop_ro("scale", &PyTracker::scale)
      .def_prop_ro("next_frame_time_s", &PyTracker::next_frame_time_s)
      .def_prop_rw("max_gap_s", &PyTracker::max_gap_s, &PyTracker::set_max_gap_s)
      .def_prop_ro("joint_set", &PyTracker::joint_set);
  m.attr("TRACKER_WARM_FRAMES") = convmotion::TrackerForecaster::kWarmFrames;
  m.def(
      "joint_set", [](const std::string& name) { return joint_set_dict(convmotion::joint_set(name)); }, "name"_a);
  m.def(
      "model_joint_subset",
      [](const std::string& dataset, const std::vector<std::string>& joints) {
        return joint_set_dict(convmotion::model_joint_subset(convmotion::skeleton_for_dataset(dataset), joints));
      },
      "dataset"_a, "joints"_a);
  m.def("landmark_names", &convmotion::landmark_names);
  m.def("joint_set_names", &convmotion::joint_set_names);

  m.def("read_pose_file", &read_pose_file, "path"_a, "every"_a, "raw_dim"_a);
  m.def("parse_pose_text", &parse_pose_text, "text"_a, "source"_a, "every"_a, "raw_dim"_a);
  m.def("forward_kinematics", &forward_kinematics, "frames"_a, "dataset"_a, "with_root"_a);
  m.def("world_positions", &world_positions, "model"_a, "poses"_a, "rotation"_a, "translation"_a);
  m.def("forecast_positions", &forecast_positions, "model"_a, "seed"_a, "forecast"_a);
  m.def("skeleton", &skeleton_dict, "dataset"_a);
  m.def("format_pose_csv", &format_pose_csv, "frames"_a);
  m.def("evaluate", &evaluate, "model"_a, "model_path"_a, "protocol"_a, "data_dir"_a, "windows"_a, "sampling"_a,
        "metric"_a, "threads"_a, "from_positions"_a, "per_window"_a);
  m.attr("__version__") = CONVMOTION_VERSION;
}
