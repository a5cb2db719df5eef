// convmotion: CPU inference for the convolutional sequence-to-sequence model of human
// motion (Li et al., CVPR 2018).
//
//   auto model = convmotion::Model::load("weights/cmu.safetensors");  // validate + pack once
//   convmotion::Forecaster forecaster(model);                           // owns scratch memory
//   std::vector<float> future = forecaster.forecast(seed, /*batch=*/1, /*horizon=*/25);
//
// Poses are raw vectors (the dataset files' format: `raw_dim` floats a frame, root position
// then exponential maps; a positions model's frame is its joints' x, y, z instead, see
// Representation); normalization both ways happens inside. Every size comes from the
// weights file's config.
//
// Threading: a loaded Model is immutable; share one `std::shared_ptr<const Model>` between
// any number of threads. A Forecaster owns mutable scratch memory: use one per thread.
// Errors: every function reports failure by throwing convmotion::Error (std::bad_alloc
// only when the system runs out of memory); the library never prints and never exits.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "convmotion/export.h"

namespace convmotion {

// One-line, human-readable description of what went wrong and where
// (file, tensor or config field; expected and actual value).
class CONVMOTION_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Padding { kValid, kSame };  // `same` follows TensorFlow (extra zeros at the end)

// What a frame of a model holds (docs/FORMAT.md, "What a frame holds"). kAngles: the raw pose
// of the dataset's skeleton (root position, one exponential map per joint). kPositions: x, y,
// z of each of Config::joints, in millimetres, relative to the skeleton's root in its frame.
enum class Representation { kAngles, kPositions };

// The `config` object of a format-v1 file (docs/FORMAT.md), checked against the tensors.
struct Config {
  int raw_dim = 0;                 // numbers per raw pose vector (117 CMU, 99 H3.6M)
  int input_dim = 0;               // D: normalized dims the network sees (len of norm.dims_to_use)
  int seed_length = 0;             // frames a forecast needs (50)
  int long_frames = 0;             // first frames of the seed seen by the long-term encoder (49)
  int window = 0;                  // frames seen by the short-term encoder (20)
  std::vector<int> channels;       // output channels of the three convolutions (64, 128, 128)
  int kernel_t = 0, kernel_d = 0;  // convolution kernel (2 x 7)
  int stride_t = 0, stride_d = 0;  // convolution stride (2 x 2)
  Padding padding = Padding::kValid;
  float leaky_slope = 0.f;           // 0.2
  int hidden = 0;                    // z_long / z_short size (512)
  int decoder_hidden = 0;            // decoder fc1 width (512)
  std::vector<std::string> classes;  // action names of the class logits, may be empty
  int frame_ms = 0;                  // milliseconds between frames (40)
  std::string dataset;               // "cmu", "h36m" or free text
  Representation representation = Representation::kAngles;
  // kPositions: the joints of a frame, in order, names of the dataset's skeleton (raw_dim = 3
  // x their count); empty for kAngles.
  std::vector<std::string> joints;
};

struct TensorInfo {
  std::string name;
  std::string dtype;  // as in the file: "F32" or "I64" for the tensors the engine reads
  std::vector<int64_t> shape;
  int64_t bytes = 0;
};

// A model's one conversion between raw poses and what its network sees, from the weights
// file's norm.* tensors: x[j] = (raw[dims[j]] - mean[dims[j]]) / std[dims[j]], and back, where
// the raw dims the network does not see come back as the training mean. The engine runs it
// in float; the evaluation's ground truth in double (T), with the same operations.
struct Normalizer {
  std::vector<float> mean, std;            // raw_dim
  std::vector<int> dims;                   // input_dim indices into the raw vector, increasing
  std::vector<float> used_mean, used_std;  // mean and std at dims, in order: read contiguously

  // Normalized dim j of a raw pose.
  float normalized(const float* raw, size_t j) const { return (raw[dims[j]] - used_mean[j]) / used_std[j]; }

  // raw: raw_dim floats; x: input_dim values.
  template <class T>
  void normalize(const float* raw, T* x) const {
    // Gathered first, then one contiguous pass the compiler can vectorize.
    for (size_t j = 0; j < dims.size(); ++j) x[j] = static_cast<T>(raw[dims[j]]);
    for (size_t j = 0; j < dims.size(); ++j) x[j] = (x[j] - static_cast<T>(used_mean[j])) / static_cast<T>(used_std[j]);
  }

  // x: input_dim values; raw: raw_dim values, written.
  template <class T>
  void denormalize(const T* x, T* raw) const {
    std::copy(mean.begin(), mean.end(), raw);
    for (size_t j = 0; j < dims.size(); ++j) {
      const int d = dims[j];
      raw[d] = x[j] * static_cast<T>(std[d]) + static_cast<T>(mean[d]);
    }
  }
};

class CONVMOTION_API Model {
 public:
  // Reads, validates (every tensor against the config, before using any data) and packs a
  // format-v1 weights file. Throws Error naming the file and what is wrong.
  static std::shared_ptr<const Model> load(const std::string& path);

  const Config& config() const;
  const std::vector<TensorInfo>& tensors() const;  // as stored in the file
  int64_t parameter_count() const;                 // network weights, without norm.*
  // Multiply-adds of one forecast of `horizon` frames at batch 1, counted naively (every
  // short-term window encoded from scratch), as docs/MODEL.md counts them. horizon >= 1.
  int64_t multiply_adds(int horizon) const;

  // How far poses lie from the data the model was trained on: per frame, the largest
  // |(x - mean) / std| over the dims the network sees (norm.dims_to_use), +inf for a
  // non-finite value. raw: frames x raw_dim; extent: frames floats, written.
  void normalized_extent(const float* raw, int frames, float* extent) const;
  // No frame of the CMU training or test data reaches 32.5 with the shipped model (docs/API.md):
  // above this a forecast has left what the model knows, and its values mean nothing.
  static constexpr float kDivergenceThreshold = 50.f;
  // The first frame (0-based) whose normalized_extent exceeds `threshold`, or -1 when none does.
  int first_diverged_frame(const float* raw, int frames, float threshold = kDivergenceThreshold) const;
  // The training data's mean raw pose (norm.mean, raw_dim floats): a typical pose, for
  // filling what an input cannot show (PositionsInState::previous).
  const std::vector<float>& mean_pose() const;
  // The covariance of those training poses (raw_dim x raw_dim, row-major), when the file
  // carries one (the optional tensor prior.pose_covariance, tools/pose_prior.py); empty
  // otherwise. TrackerForecaster fits with it as a prior over the joints' rotations.
  const std::vector<float>& pose_covariance() const;
  // The normalization both ways, as the engine applies it (read-only, like the model).
  const Normalizer& normalizer() const;

  ~Model();

  // What load() packed, opaque here: only the engine reads it (src/engine/model_impl.hpp).
  struct Impl;

 private:
  friend const Impl& model_impl(const Model& model);
  explicit Model(std::unique_ptr<Impl> impl);
  std::unique_ptr<const Impl> impl_;
};

// A pose file: one frame a line, comma-separated finite numbers (the datasets' format; a
// gzip-compressed file is read as the text it holds; an optional first line of column names is
// skipped). Strict: errors name the file, line and column.
struct PoseFile {
  int frames = 0, width = 0;
  std::vector<float> values;  // frames x width, row-major
  std::vector<int> lines;     // 1-based line of each frame in the file
};
// width: numbers a line (a model's raw_dim), or -1 to take the first line's. every >= 1: keep
// frames 0, every, 2 * every, ... (the CMU and Human3.6M files want 2).
CONVMOTION_API PoseFile read_pose_file(const std::string& path, int width = -1, int every = 1);

// The installed data folder, share/convmotion (the shipped models, e.g. data_dir() +
// "/cmu.safetensors", and skeletons.json): $CONVMOTION_DATA_DIR when set, else
// ../share/convmotion beside the library or program holding this code (so a relocated install
// still finds its own), else the install prefix configured at build time. Throws Error naming
// every place tried when none is a directory.
CONVMOTION_API std::string data_dir();

// Runs forecasts. All scratch memory is allocated by the constructor; forecast() allocates
// nothing (larger batches run in chunks of max_batch, and each worker forecasts its share 8
// sequences at a time, which keeps the working set in cache and the scratch small).
// A batch is split over `threads` worker threads owned by this object (0: one per hardware
// thread); with max_batch 1 they share each layer's output columns instead. Results are
// bit-identical whatever the batch size or thread count. Not safe to call from two threads
// at once: give each thread its own Forecaster over the shared Model. A moved-from
// Forecaster (or StreamingForecaster) throws Error from every member.
class CONVMOTION_API Forecaster {
 public:
  // The constructor throws Error when its workers would need more scratch than this.
  static constexpr size_t kMaxForecasterScratchBytes = size_t{16} << 30;
  static constexpr int kMaxThreads = 1024;  // the constructor throws Error above this
  explicit Forecaster(std::shared_ptr<const Model> model, int max_batch = 1, int threads = 0);
  ~Forecaster();
  Forecaster(Forecaster&&) noexcept;
  Forecaster& operator=(Forecaster&&) noexcept;

  // seeds: batch x seed_length x raw_dim raw poses, row-major, all finite (Error otherwise,
  // naming the sequence, frame and dim).
  // out:   batch x horizon x raw_dim raw poses, row-major. horizon >= 1.
  // Sequence i of a batch gets exactly the result of forecasting it alone.
  void forecast(const float* seeds, int batch, int horizon, float* out);
  std::vector<float> forecast(const std::vector<float>& seeds, int batch, int horizon);

  // Class probabilities (softmax of the long-term encoder's logits), batch x classes().size().
  // Throws Error if the model has no classes.
  void classify(const float* seeds, int batch, float* probabilities);

  const Model& model() const;
  int max_batch() const;
  // Threads a forecast runs on, the caller's included: the `threads` asked for (or the
  // hardware's), but at most max_batch unless max_batch is 1.
  int threads() const;
  size_t scratch_bytes() const;  // memory this object owns, for sizing budgets
  // Multiply-adds this object has executed so far, all threads together. With conv rows
  // reused between windows this is well below Model::multiply_adds(horizon) per sequence.
  int64_t executed_multiply_adds() const;

 private:
  struct Scratch;
  Scratch& live() const;  // throws Error on a moved-from object
  std::shared_ptr<const Model> model_;
  std::unique_ptr<Scratch> scratch_;
};

// Frames arrive one at a time (a control loop at 1000 / frame_ms Hz); forecast() may be
// called whenever at least seed_length frames have been pushed and forecasts from the last
// seed_length frames. Work already done for earlier frames is reused, so a tick costs only
// what the new frame adds. The result equals Forecaster::forecast over the same frames.
// A frame is what the model's frames hold (Config::representation): a raw angle pose, or a
// positions model's joints (x, y, z mm, root-relative, Config::joints order), raw_dim floats.
class CONVMOTION_API StreamingForecaster {
 public:
  explicit StreamingForecaster(std::shared_ptr<const Model> model);
  ~StreamingForecaster();
  StreamingForecaster(StreamingForecaster&&) noexcept;
  StreamingForecaster& operator=(StreamingForecaster&&) noexcept;

  void push(const float* raw_frame);  // raw_dim floats; throws Error on a non-finite value
  // As push(raw_frame), but the frame's length is checked: Error unless it is raw_dim.
  void push(const std::vector<float>& raw_frame);

  // Timestamped frames from a source with its own, uneven rate (a tracker), resampled onto
  // the model's grid of frame_ms steps. The first timed frame starts the grid (it is pushed
  // as is, at time_ms); every later one pushes each grid frame up to its time, interpolated
  // from it and the frame before it: the root position linearly, each joint's exp-map
  // rotation on the sphere (quaternion slerp, the shorter way; the result is the exp-map
  // nearest the linear blend of the two, so it stays in the inputs' range of angles). A
  // positions model's frame (Representation::kPositions) is interpolated linearly, every
  // coordinate of every joint. A frame exactly on a grid time is pushed bit for bit.
  //  - A gap longer than max_gap_ms() since the previous frame is not bridged: the history is
  //    reset (as reset()), the grid restarts at this frame, and `reset` says so.
  //  - A time_ms before or equal to the previous frame's is an Error (a duplicate too: two
  //    different poses cannot both be the truth at one instant); nothing is changed.
  //  - A non-finite time_ms or value is an Error; nothing is changed.
  // A plain push() in between ends the timed sequence: the next timed frame starts a new grid
  // (the frames pushed so far are kept).
  struct TimedPush {
    int frames = 0;      // grid frames pushed by this call (0 when the frame falls between two)
    bool reset = false;  // the gap was too long: the history was dropped first
  };
  TimedPush push(double time_ms, const float* raw_frame);
  static constexpr double kDefaultMaxGapMs = 200.0;  // 5 frames at 40 ms
  void set_max_gap_ms(double ms);                    // > 0; Error otherwise
  double max_gap_ms() const;

  void reset();        // forget every frame pushed (and the timed grid)
  bool ready() const;  // at least seed_length frames pushed
  int64_t frames_pushed() const;
  // horizon x raw_dim raw poses; throws Error when not ready().
  void forecast(int horizon, float* out);
  std::vector<float> forecast(int horizon);

  const Model& model() const;

 private:
  struct State;
  State& live() const;  // throws Error on a moved-from object
  std::shared_ptr<const Model> model_;
  std::unique_ptr<State> state_;
};

}  // namespace convmotion
