// The forward pass of SPEC section 1, top to bottom:
//   z_long, logits = LongTermEncoder(X[0 .. long_frames))            once per forecast
//   window         = X[seed_length - window .. seed_length)
//   repeat H times:
//     z_short = ShortTermEncoder(window)
//     h       = leaky_relu(fc1(concat(z_long, z_short)))
//     x_hat   = fc2(h) + window[last]                                 residual
//     window  = window[1..] + x_hat
#include <algorithm>
#include <cmath>
#include <cstring>
#include <thread>

#include "model_impl.hpp"

namespace convmotion {

using kernels::ConvShape;

struct Forecaster::Scratch {
  int max_batch = 0;
  int threads = 1;
  std::vector<float> seed;    // max_batch x seed_length x D, normalized
  std::vector<float> window;  // max_batch x window x D, normalized
  std::vector<float> col;     // im2col patches of the largest layer
  std::vector<float> act[2];  // conv activations, ping-pong
  std::vector<float> z_long;  // max_batch x (hidden + classes)
  std::vector<float> z_short; // max_batch x hidden
  std::vector<float> decoder_base;  // max_batch x decoder_hidden: z_long part of fc1 + bias
  std::vector<float> decoder_h;     // max_batch x decoder_hidden
  std::vector<float> x_hat;         // max_batch x D

  size_t bytes() const {
    size_t n = seed.size() + window.size() + col.size() + act[0].size() + act[1].size() + z_long.size() +
               z_short.size() + decoder_base.size() + decoder_h.size() + x_hat.size();
    return n * sizeof(float);
  }
};

namespace {

size_t largest_col(const ConvEncoder& e) {
  size_t n = 0;
  for (const ConvShape& s : e.conv) n = std::max(n, static_cast<size_t>(s.positions()) * s.patch());
  return n;
}

size_t largest_act(const ConvEncoder& e) {
  size_t n = 0;
  for (const ConvShape& s : e.conv) n = std::max(n, static_cast<size_t>(s.positions()) * s.out_c);
  return n;
}

// CEM forward for `batch` sequences; sequence b starts at x + b * x_stride and its first
// enc.frames frames are encoded. Writes batch x enc.fc.out to `out`.
void run_encoder(const ConvEncoder& enc, float slope, const float* x, size_t x_stride, int batch,
                 std::vector<float>& col, std::vector<float>* act, float* out) {
  const float* in = x;
  size_t in_stride = x_stride;
  for (int l = 0; l < 3; ++l) {
    const ConvShape& s = enc.conv[l];
    const size_t patch_rows = static_cast<size_t>(s.positions());
    for (int b = 0; b < batch; ++b)
      kernels::im2col(s, in + b * in_stride, 0, s.out_t, col.data() + b * patch_rows * s.patch());
    float* y = act[l % 2].data();
    kernels::gemm(batch * s.positions(), s.out_c, s.patch(), col.data(), enc.conv_weight[l].data(), y);
    kernels::bias_leaky_relu(y, batch * s.positions(), s.out_c, nullptr, slope);
    in = y;
    in_stride = patch_rows * s.out_c;
  }
  kernels::gemm(batch, enc.fc.out, enc.fc.in, in, enc.fc.weight.data(), out);
  kernels::add_bias(out, batch, enc.fc.out, enc.fc.bias.data());
}

}  // namespace

Forecaster::Forecaster(std::shared_ptr<const Model> model, int max_batch, int threads) : model_(std::move(model)) {
  if (!model_) throw Error("Forecaster: model is null");
  if (max_batch < 1) throw Error("Forecaster: max_batch must be >= 1, got " + std::to_string(max_batch));
  if (threads < 0) throw Error("Forecaster: threads must be >= 0 (0: one per hardware thread), got " + std::to_string(threads));
  const Model::Impl& m = model_->impl();
  const Config& c = m.config;
  const size_t b = static_cast<size_t>(max_batch);
  scratch_ = std::make_unique<Scratch>();
  Scratch& s = *scratch_;
  s.max_batch = max_batch;
  s.threads = threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : threads;
  s.seed.resize(b * c.seed_length * c.input_dim);
  s.window.resize(b * c.window * c.input_dim);
  s.col.resize(b * std::max(largest_col(m.long_encoder), largest_col(m.short_encoder)));
  const size_t act = b * std::max(largest_act(m.long_encoder), largest_act(m.short_encoder));
  s.act[0].resize(act);
  s.act[1].resize(act);
  s.z_long.resize(b * m.long_encoder.fc.out);
  s.z_short.resize(b * c.hidden);
  s.decoder_base.resize(b * c.decoder_hidden);
  s.decoder_h.resize(b * c.decoder_hidden);
  s.x_hat.resize(b * c.input_dim);
}

Forecaster::~Forecaster() = default;
Forecaster::Forecaster(Forecaster&&) noexcept = default;
Forecaster& Forecaster::operator=(Forecaster&&) noexcept = default;

int Forecaster::max_batch() const { return scratch_->max_batch; }
int Forecaster::threads() const { return scratch_->threads; }
size_t Forecaster::scratch_bytes() const { return scratch_->bytes(); }

namespace {

void normalize_seeds(const Model::Impl& m, const float* raw, int batch, float* out) {
  const Config& c = m.config;
  const Normalizer& n = m.norm;
  for (int64_t f = 0; f < static_cast<int64_t>(batch) * c.seed_length; ++f) {
    const float* r = raw + f * c.raw_dim;
    float* o = out + f * c.input_dim;
    for (int j = 0; j < c.input_dim; ++j) {
      const int d = n.dims[j];
      o[j] = (r[d] - n.mean[d]) / n.std[d];
    }
  }
}

void denormalize_frame(const Model::Impl& m, const float* x, float* raw) {
  const Normalizer& n = m.norm;
  std::copy(n.mean.begin(), n.mean.end(), raw);
  for (size_t j = 0; j < n.dims.size(); ++j) {
    const int d = n.dims[j];
    raw[d] = x[j] * n.std[d] + n.mean[d];
  }
}

}  // namespace

void Forecaster::forecast(const float* seeds, int batch, int horizon, float* out) {
  if (batch < 1) throw Error("forecast: batch must be >= 1, got " + std::to_string(batch));
  if (horizon < 1) throw Error("forecast: horizon must be >= 1, got " + std::to_string(horizon));
  const Model::Impl& m = model_->impl();
  const Config& c = m.config;
  Scratch& s = *scratch_;
  const int D = c.input_dim;
  const size_t seed_stride = static_cast<size_t>(c.seed_length) * c.raw_dim;
  const size_t out_stride = static_cast<size_t>(horizon) * c.raw_dim;

  for (int first = 0; first < batch; first += s.max_batch) {
    const int n = std::min(s.max_batch, batch - first);
    normalize_seeds(m, seeds + first * seed_stride, n, s.seed.data());
    const size_t seed_norm_stride = static_cast<size_t>(c.seed_length) * D;

    // Long-term encoder, once: z_long and, past `hidden`, the class logits.
    run_encoder(m.long_encoder, c.leaky_slope, s.seed.data(), seed_norm_stride, n, s.col, s.act,
                s.z_long.data());
    // fc1's z_long half and bias are the same for every step of this forecast.
    const int zl = m.long_encoder.fc.out;
    for (int b = 0; b < n; ++b)
      kernels::gemm(1, c.decoder_hidden, c.hidden, s.z_long.data() + static_cast<size_t>(b) * zl,
                    m.decoder_fc1_long.weight.data(), s.decoder_base.data() + static_cast<size_t>(b) * c.decoder_hidden);
    kernels::add_bias(s.decoder_base.data(), n, c.decoder_hidden, m.decoder_fc1_long.bias.data());

    // The first window: the last `window` seed frames.
    const size_t window_stride = static_cast<size_t>(c.window) * D;
    for (int b = 0; b < n; ++b)
      std::memcpy(s.window.data() + b * window_stride,
                  s.seed.data() + b * seed_norm_stride + static_cast<size_t>(c.seed_length - c.window) * D,
                  window_stride * sizeof(float));

    for (int step = 0; step < horizon; ++step) {
      run_encoder(m.short_encoder, c.leaky_slope, s.window.data(), window_stride, n, s.col, s.act,
                  s.z_short.data());
      std::memcpy(s.decoder_h.data(), s.decoder_base.data(), sizeof(float) * n * c.decoder_hidden);
      kernels::gemm(n, c.decoder_hidden, c.hidden, s.z_short.data(), m.decoder_fc1_short.weight.data(),
                    s.decoder_h.data(), /*accumulate=*/true);
      kernels::bias_leaky_relu(s.decoder_h.data(), n, c.decoder_hidden, nullptr, c.leaky_slope);
      kernels::gemm(n, D, c.decoder_hidden, s.decoder_h.data(), m.decoder_fc2.weight.data(), s.x_hat.data());
      kernels::add_bias(s.x_hat.data(), n, D, m.decoder_fc2.bias.data());
      for (int b = 0; b < n; ++b) {
        float* win = s.window.data() + b * window_stride;
        float* x = s.x_hat.data() + static_cast<size_t>(b) * D;
        const float* last = win + window_stride - D;
        for (int j = 0; j < D; ++j) x[j] += last[j];  // residual connection
        std::memmove(win, win + D, (window_stride - D) * sizeof(float));
        std::memcpy(win + window_stride - D, x, D * sizeof(float));
        denormalize_frame(m, x, out + (first + b) * out_stride + static_cast<size_t>(step) * c.raw_dim);
      }
    }
  }
}

std::vector<float> Forecaster::forecast(const std::vector<float>& seeds, int batch, int horizon) {
  const Config& c = model_->config();
  const size_t need = static_cast<size_t>(std::max(batch, 0)) * c.seed_length * c.raw_dim;
  if (seeds.size() != need)
    throw Error("forecast: seeds holds " + std::to_string(seeds.size()) + " floats, expected batch " +
                std::to_string(batch) + " x seed_length " + std::to_string(c.seed_length) + " x raw_dim " +
                std::to_string(c.raw_dim) + " = " + std::to_string(need));
  std::vector<float> out(static_cast<size_t>(std::max(batch, 0)) * std::max(horizon, 0) * c.raw_dim);
  forecast(seeds.data(), batch, horizon, out.data());
  return out;
}

void Forecaster::classify(const float* seeds, int batch, float* probabilities) {
  const Model::Impl& m = model_->impl();
  const Config& c = m.config;
  const int k = static_cast<int>(c.classes.size());
  if (k == 0) throw Error(m.path + ": the model has no classes (config.classes is empty)");
  if (batch < 1) throw Error("classify: batch must be >= 1, got " + std::to_string(batch));
  Scratch& s = *scratch_;
  const size_t seed_stride = static_cast<size_t>(c.seed_length) * c.raw_dim;
  for (int first = 0; first < batch; first += s.max_batch) {
    const int n = std::min(s.max_batch, batch - first);
    normalize_seeds(m, seeds + first * seed_stride, n, s.seed.data());
    run_encoder(m.long_encoder, c.leaky_slope, s.seed.data(), static_cast<size_t>(c.seed_length) * c.input_dim, n,
                s.col, s.act, s.z_long.data());
    for (int b = 0; b < n; ++b) {
      const float* logits = s.z_long.data() + static_cast<size_t>(b) * m.long_encoder.fc.out + c.hidden;
      float* p = probabilities + static_cast<size_t>(first + b) * k;
      const float top = *std::max_element(logits, logits + k);
      double sum = 0.0;
      for (int i = 0; i < k; ++i) sum += (p[i] = std::exp(logits[i] - top));
      for (int i = 0; i < k; ++i) p[i] = static_cast<float>(p[i] / sum);
    }
  }
}

}  // namespace convmotion
