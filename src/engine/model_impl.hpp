// The loaded model: configuration plus weights packed once into the layouts the kernels
// read. Immutable after Model::load, so it may be shared between threads.
#pragma once

#include <array>
#include <vector>

#include "convmotion/convmotion.hpp"
#include "kernels/conv_geometry.hpp"
#include "kernels/packed_gemm.hpp"

namespace convmotion {

// A fully connected layer packed for y[N x out] = x[N x in] * weight[in x out] + bias.
struct DenseLayer {
  int in = 0, out = 0;
  kernels::PackedMatrix weight;  // in x out, in 16-column panels
  std::vector<float> bias;       // out, empty when the layer has none
};

// A convolutional encoding module (CEM): three strided convolutions with leaky ReLU, then
// a fully connected layer whose input rows were permuted at load time from PyTorch's
// (channel, time, dim) flatten order to the engine's (time, dim, channel) layout.
struct ConvEncoder {
  int frames = 0;
  std::array<kernels::ConvShape, 3> conv;
  std::array<kernels::PackedMatrix, 3> conv_weight;  // patch() x out_c, in 16-column panels
  DenseLayer fc;
};

// The buffers of ForecastEngine that a dense step reads its input rows from and writes its
// output rows to.
enum class Rows {
  long_features,   // the long-term encoder's conv features, one row per sequence
  short_features,  // the short-term encoder's, one row per window and sequence
  z,               // an encoder's fc output (z_long with the class logits, or z_short)
  decoder_base,    // fc1's z_long part with every bias of its pre-activation, one row per sequence
  h,               // fc1's output, one row per window and sequence
  x_hat,           // fc2's output: the next frame minus the last one
};

// A fully connected layer as one step of the forward plan: out = in * weight (+ bias), in
// being the first weight->k floats of each input row; with `accumulate`, added to what out
// holds; with `leaky`, through the leaky ReLU last.
struct DenseStep {
  const kernels::PackedMatrix* weight = nullptr;
  const float* bias = nullptr;  // or none
  Rows in = Rows::z, out = Rows::z;
  bool accumulate = false, leaky = false;
};

// The forward pass's dense layers as the engine runs them, resolved by Model::load once it
// has decided which of them to multiply together (short_fc1 and long_fc1 below): each step
// says what it reads and writes, so the engine runs them in order whatever was folded.
struct ForwardPlan {
  // Once per forecast: long features -> decoder_base. Folded: long_fc1. Otherwise long.fc
  // into z, then fc1's z_long half with every bias of fc1's pre-activation.
  std::vector<DenseStep> long_term;
  // Every block of windows: short features -> h, added onto decoder_base (h starts as a
  // copy of it) and through the leaky ReLU; folded: short_fc1, otherwise short.fc into z,
  // then fc1's z_short half. Last, fc2: h -> x_hat.
  std::vector<DenseStep> short_term;
  DenseStep classes;  // long features -> z, the class logits last in each row (classify)
};

struct Model::Impl {
  Impl() = default;
  Impl(const Impl&) = delete;  // plan points into the members
  Impl& operator=(const Impl&) = delete;

  std::string path;
  Config config;
  std::vector<TensorInfo> tensors;
  int64_t parameter_count = 0;

  // What the plan reads, and only that: Model::load drops the layers it folded into others
  // (the test oracle reads the weights file itself).
  ConvEncoder long_encoder;   // over seed frames [0, long_frames): z_long and class logits; no fc where folded
  ConvEncoder short_encoder;  // over the sliding window of `window` frames: z_short; no fc where folded
  // Decoder fc1 split by input half: fc1(concat(z_long, z_short)) =
  // z_long * decoder_fc1_long + decoder_fc1.bias + z_short * decoder_fc1_short.
  DenseLayer decoder_fc1_long;   // hidden x decoder_hidden, with fc1's bias; none where long_fc1 is
  DenseLayer decoder_fc1_short;  // hidden x decoder_hidden, no bias; none where short_fc1 is
  DenseLayer decoder_fc2;        // decoder_hidden x input_dim
  // Nothing nonlinear lies between short.fc and fc1's z_short half, so where it saves work
  // the engine multiplies the short encoder's features by their product instead:
  // fc1(z_long, z_short) = z_long * decoder_fc1_long + fc1_folded_bias + features * short_fc1.
  // Folded in double at load time; empty (short_fc1.in == 0) when folding would cost more.
  DenseLayer short_fc1;                // short features x decoder_hidden, no bias
  std::vector<float> fc1_folded_bias;  // fc1.bias + short.fc.bias * fc1's z_short half
  // The same on the long side, once per forecast: long.fc's z_long columns times fc1's z_long
  // half, with every bias of fc1's pre-activation folded in (fc1's, long.fc's, and short.fc's
  // where that is folded), so one GEMM over the long encoder's features gives fc1's z_long
  // part and z_long itself is never formed. No class-logit columns: classification runs
  // long_classes. Empty (long_fc1.in == 0) when folding would cost more.
  DenseLayer long_fc1;  // long features x decoder_hidden
  // Where long_fc1 is folded, long.fc's class-logit columns, for classification; empty
  // otherwise (classification then runs long_encoder.fc).
  DenseLayer long_classes;  // long features x classes
  ForwardPlan plan;
  Normalizer norm;
  std::vector<float> pose_covariance;  // raw_dim x raw_dim, or empty (prior.pose_covariance)
};

// The loaded model's internals, for the engine's own code (and its white-box tests).
inline const Model::Impl& model_impl(const Model& model) { return *model.impl_; }

// Builds the three conv shapes of an encoder over `frames` x input_dim; throws Error naming
// the encoder and layer when a window is too short for the padding mode.
ConvEncoder make_encoder_geometry(const std::string& path, const Config& cfg, const char* name, int frames);

}  // namespace convmotion
