#include "engine/engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace convmotion {
namespace {

// GEMM rows (output positions) one call may take: enough to keep both cores busy and the
// weights reused, while the row tables stay small (4096 x kernel_t pointers).
constexpr int kGemmRowsPerCall = 4096;
// Bytes of new conv rows a group of sequences may write before the next layer reads them.
constexpr size_t kSequenceGroupBytes = size_t{512} << 10;

int64_t ring_index(int64_t key, int capacity) {
  const int64_t r = key % capacity;
  return r < 0 ? r + capacity : r;
}

}  // namespace

EncoderPlan make_encoder_plan(const ConvEncoder& enc) {
  EncoderPlan p;
  for (int l = 0; l < 3; ++l) {
    const kernels::ConvShape& s = enc.conv[l];
    std::vector<RowPlan>& rows = p.layers[l];
    rows.resize(static_cast<size_t>(s.out_t));
    for (int r = 0; r < s.out_t; ++r) {
      RowPlan& row = rows[r];
      row.interior = true;
      row.rf_end = -1;
      for (int j = 0; j < s.kernel_t; ++j) {
        const int t = r * s.stride_t - s.pad_t + j;
        const bool inside = t >= 0 && t < s.in_t;
        row.inputs.push_back(inside ? t : -1);
        if (!inside) {
          row.interior = false;
          continue;
        }
        if (l == 0) {
          row.rf_end = std::max(row.rf_end, t);
        } else {
          const RowPlan& below = p.layers[l - 1][t];
          row.interior = row.interior && below.interior;
          row.rf_end = std::max(row.rf_end, below.rf_end);
        }
      }
      if (row.interior) row.offset = (l == 0) ? row.inputs[0] : p.layers[l - 1][row.inputs[0]].offset;
    }
    p.period[l] = (l == 0 ? 1 : p.period[l - 1]) * s.stride_t;
  }
  // Only rows that reach the fully connected layer are needed (with `valid` padding the last
  // rows of a layer may be dropped by the next one).
  for (RowPlan& row : p.layers[2]) row.needed = true;
  for (int l = 2; l > 0; --l)
    for (const RowPlan& row : p.layers[l])
      if (row.needed)
        for (int t : row.inputs)
          if (t >= 0) p.layers[l - 1][t].needed = true;
  for (int l = 0; l < 3; ++l) {
    p.min_offset[l] = 1 << 30;
    p.max_offset[l] = 0;
    for (RowPlan& row : p.layers[l]) {
      if (!row.needed) continue;
      if (row.interior) {
        p.span[l] = row.rf_end - row.offset;  // the same for every interior row of a layer
        p.min_offset[l] = std::min(p.min_offset[l], row.offset);
        p.max_offset[l] = std::max(p.max_offset[l], row.offset);
      } else {
        row.edge_index = p.edge_rows[l]++;
      }
    }
    if (p.min_offset[l] > p.max_offset[l]) p.min_offset[l] = p.max_offset[l] = 0;
  }
  p.last_frame_read = 0;
  for (const RowPlan& row : p.layers[2]) p.last_frame_read = std::max(p.last_frame_read, row.rf_end);
  return p;
}

RowPadding row_padding(const kernels::ConvShape& s) {
  const int last = (s.out_w - 1) * s.stride_w - s.pad_w + s.kernel_w;  // one past the last column read
  return {s.pad_w, std::max(0, last - s.in_w)};
}

// ---------------------------------------------------------------------------------------

// The padding columns are zeroed here and never written: frames are stored dim floats at a time.
FrameStore::FrameStore(int dim, RowPadding pad, int max_batch, int observed_capacity, int predicted_capacity)
    : dim_(dim),
      lead_(pad.before),
      stride_(pad.before + dim + pad.after),
      max_batch_(max_batch),
      observed_cap_(observed_capacity),
      predicted_cap_(predicted_capacity),
      observed_data_(static_cast<size_t>(observed_capacity) * max_batch * stride_),
      predicted_data_(static_cast<size_t>(predicted_capacity) * max_batch * stride_) {}

float* FrameStore::observed_frame(int64_t abs, int b) {
  return observed_data_.data() + (ring_index(abs, observed_cap_) * max_batch_ + b) * stride_ + lead_;
}

float* FrameStore::predicted_frame(int64_t abs, int b) {
  return predicted_data_.data() + (ring_index(abs, predicted_cap_) * max_batch_ + b) * stride_ + lead_;
}

const float* FrameStore::frame(int64_t abs, int b) const {
  if (abs < observed_)
    return observed_data_.data() + (ring_index(abs, observed_cap_) * max_batch_ + b) * stride_ + lead_;
  return predicted_data_.data() + (ring_index(abs, predicted_cap_) * max_batch_ + b) * stride_ + lead_;
}

// ---------------------------------------------------------------------------------------

EncoderCache::EncoderCache(const ConvEncoder& enc, float slope, int max_batch, int max_windows, WorkerPool* team)
    : enc_(enc),
      team_(team),
      plan_(make_encoder_plan(enc)),
      slope_(slope),
      max_batch_(max_batch),
      max_windows_(max_windows) {
  size_t work = 0, zeros = 0;
  int kernel_t = 1, widest = 1;
  for (int l = 0; l < 3; ++l) {
    const kernels::ConvShape& s = enc.conv[l];
    const RowPadding pad = l < 2 ? row_padding(enc.conv[l + 1]) : RowPadding{};
    row_lead_[l] = pad.before * s.out_c;
    row_floats_[l] = (pad.before + s.out_w + pad.after) * s.out_c;
    const int range = plan_.max_offset[l] - plan_.min_offset[l] + 1;
    // Persistent rows must survive until the window has slid past them (frames + a period);
    // ephemeral ones only across one block.
    persistent_[l].capacity = enc.frames + 2 * plan_.period[l] + max_windows + 1;
    ephemeral_[l].capacity = range + max_windows + 1;
    for (Ring* ring : {&persistent_[l], &ephemeral_[l]}) {
      ring->data.resize(static_cast<size_t>(ring->capacity) * max_batch * row_floats_[l]);
      ring->key.assign(static_cast<size_t>(ring->capacity), -1);
    }
    edges_[l].resize(static_cast<size_t>(max_windows) * plan_.edge_rows[l] * max_batch * row_floats_[l]);
    work = std::max(work, static_cast<size_t>(max_windows) * s.out_t);
    const RowPadding in_pad = row_padding(s);
    zeros = std::max(zeros, static_cast<size_t>(in_pad.before + s.in_w + in_pad.after) * s.in_c);
    kernel_t = std::max(kernel_t, s.kernel_t);
    widest = std::max(widest, s.out_w);
    table_rows_ = std::max(table_rows_, static_cast<int>(std::min<int64_t>(
                                            kGemmRowsPerCall, int64_t{max_windows} * s.out_t * max_batch * s.out_w)));
  }
  table_rows_ = std::max(table_rows_, widest);  // one (row, sequence) pair always fits
  zeros_.assign(zeros, 0.f);
  a_table_.resize(static_cast<size_t>(table_rows_) * kernel_t);
  c_table_.resize(static_cast<size_t>(table_rows_));
  const size_t windows_rows = static_cast<size_t>(max_windows) * max_batch;
  fc_table_.resize(windows_rows * enc.conv[2].out_t);
  out_table_.resize(windows_rows);
  for (auto& w : work_) w.reserve(work);
}

int64_t EncoderCache::bytes_for(const ConvEncoder& enc, int max_batch, int max_windows) {
  // The constructor's sizes, in the same order.
  const EncoderPlan plan = make_encoder_plan(enc);
  const int64_t batch = max_batch, windows = max_windows;
  int64_t floats = 0, zeros = 0, table_rows = 0, keys = 0, work = 0;
  int kernel_t = 1, widest = 1;
  for (int l = 0; l < 3; ++l) {
    const kernels::ConvShape& s = enc.conv[l];
    const RowPadding pad = l < 2 ? row_padding(enc.conv[l + 1]) : RowPadding{};
    const int64_t row_floats = int64_t{pad.before + s.out_w + pad.after} * s.out_c;
    const int64_t persistent = int64_t{enc.frames} + 2 * int64_t{plan.period[l]} + windows + 1;
    const int64_t ephemeral = int64_t{plan.max_offset[l]} - plan.min_offset[l] + 1 + windows + 1;
    floats += (persistent + ephemeral) * batch * row_floats + windows * plan.edge_rows[l] * batch * row_floats;
    keys += persistent + ephemeral;
    work = std::max(work, windows * s.out_t);
    const RowPadding in_pad = row_padding(s);
    zeros = std::max(zeros, int64_t{in_pad.before + s.in_w + in_pad.after} * s.in_c);
    kernel_t = std::max(kernel_t, s.kernel_t);
    widest = std::max(widest, s.out_w);
    table_rows = std::max(table_rows, std::min<int64_t>(kGemmRowsPerCall, windows * s.out_t * batch * s.out_w));
  }
  table_rows = std::max<int64_t>(table_rows, widest);
  const int64_t tables = table_rows * kernel_t + table_rows + windows * batch * enc.conv[2].out_t + windows * batch;
  return (floats + zeros) * static_cast<int64_t>(sizeof(float)) + tables * static_cast<int64_t>(sizeof(float*)) +
         keys * static_cast<int64_t>(sizeof(int64_t)) + 3 * work * static_cast<int64_t>(sizeof(Work));
}

void EncoderCache::forget_all() {
  for (int l = 0; l < 3; ++l) {
    std::fill(persistent_[l].key.begin(), persistent_[l].key.end(), -1);
    std::fill(ephemeral_[l].key.begin(), ephemeral_[l].key.end(), -1);
  }
}

void EncoderCache::forget_predictions() {
  for (int l = 0; l < 3; ++l) std::fill(ephemeral_[l].key.begin(), ephemeral_[l].key.end(), -1);
}

// Every buffer the constructor allocates: row data, the rings' keys, the work lists, the
// GEMM row tables (what bytes_for counts from the config alone).
size_t EncoderCache::bytes() const {
  size_t n = zeros_.size(), keys = 0, work = 0;
  for (int l = 0; l < 3; ++l) {
    n += persistent_[l].data.size() + ephemeral_[l].data.size() + edges_[l].size();
    keys += persistent_[l].key.size() + ephemeral_[l].key.size();
    work += work_[l].capacity();
  }
  const size_t tables = a_table_.size() + c_table_.size() + fc_table_.size() + out_table_.size();
  return n * sizeof(float) + tables * sizeof(float*) + keys * sizeof(int64_t) + work * sizeof(Work);
}

const float* EncoderCache::row_of(int layer, const int64_t* starts, int window, int row, int b) const {
  const RowPlan& p = plan_.layers[layer][row];
  if (!p.interior)
    return edges_[layer].data() +
           ((static_cast<size_t>(window) * plan_.edge_rows[layer] + p.edge_index) * max_batch_ + b) *
               row_floats_[layer] +
           row_lead_[layer];
  const int64_t key = starts[window] + p.offset;
  const Ring& ring = (key + plan_.span[layer] < observed_) ? persistent_[layer] : ephemeral_[layer];
  return ring.data.data() + (ring_index(key, ring.capacity) * max_batch_ + b) * row_floats_[layer] + row_lead_[layer];
}

const float* EncoderCache::input_row(const FrameStore& frames, int layer, const int64_t* starts, int window, int t,
                                     int b) const {
  if (t < 0) return zeros_.data();
  const kernels::ConvShape& s = enc_.conv[layer];
  const float* row = layer == 0 ? frames.frame(starts[window] + t, b) : row_of(layer - 1, starts, window, t, b);
  return row - static_cast<size_t>(s.pad_w) * s.in_c;
}

void EncoderCache::plan_layer(int layer, const int64_t* starts, int n, int batch) {
  const kernels::ConvShape& s = enc_.conv[layer];
  const std::vector<RowPlan>& rows = plan_.layers[layer];
  const size_t rf = static_cast<size_t>(row_floats_[layer]);
  // Which rows of these windows are not cached yet. A key is claimed as soon as it is
  // listed, so a row shared by two windows of the block is computed once.
  std::vector<Work>& work = work_[layer];
  work.clear();
  for (int i = 0; i < n; ++i)
    for (int r = 0; r < s.out_t; ++r) {
      const RowPlan& p = rows[r];
      if (!p.needed) continue;
      if (!p.interior) {
        const size_t slot = (static_cast<size_t>(i) * plan_.edge_rows[layer] + p.edge_index) * max_batch_;
        work.push_back({i, r, edges_[layer].data() + slot * rf});
        continue;
      }
      const int64_t key = starts[i] + p.offset;
      Ring& ring = (key + plan_.span[layer] < observed_) ? persistent_[layer] : ephemeral_[layer];
      const int64_t idx = ring_index(key, ring.capacity);
      if (ring.key[idx] == key) continue;
      ring.key[idx] = key;
      work.push_back({i, r, ring.data.data() + idx * max_batch_ * rf});
    }
  rows_computed_ += static_cast<int64_t>(work.size());
  macs_ += static_cast<int64_t>(work.size()) * batch * s.out_w * s.patch() * s.out_c;
}

void EncoderCache::run_layer(const FrameStore& frames, int layer, const int64_t* starts, int batch_begin,
                             int batch_end) {
  const kernels::ConvShape& s = enc_.conv[layer];
  const std::vector<RowPlan>& rows = plan_.layers[layer];
  const std::vector<Work>& work = work_[layer];
  const size_t rf = static_cast<size_t>(row_floats_[layer]);
  const int batch = batch_end - batch_begin;
  // Each output position's patch is kernel_t pieces, one per input row, read where the rows
  // are kept; results go straight into the rows' slots. In calls of at most table_rows_
  // positions, whole (row, sequence) pairs at a time.
  const size_t in_step = static_cast<size_t>(s.stride_w) * s.in_c;  // floats between positions' patches
  const size_t total = work.size() * batch;
  const size_t per_call = std::max<size_t>(1, static_cast<size_t>(table_rows_) / s.out_w);
  const float* in_rows[kernels::kMaxKernelExtent];
  for (size_t first = 0; first < total; first += per_call) {
    const size_t last = std::min(total, first + per_call);
    const float** a = a_table_.data();
    float** c = c_table_.data();
    for (size_t q = first; q < last; ++q) {
      const Work& w = work[q / batch];
      const int b = batch_begin + static_cast<int>(q % batch);
      const RowPlan& p = rows[w.row];
      for (int j = 0; j < s.kernel_t; ++j) in_rows[j] = input_row(frames, layer, starts, w.window, p.inputs[j], b);
      float* dest = w.dest + b * rf + row_lead_[layer];
      for (int ow = 0; ow < s.out_w; ++ow) {
        for (int j = 0; j < s.kernel_t; ++j) *a++ = in_rows[j] + ow * in_step;
        *c++ = dest + static_cast<size_t>(ow) * s.out_c;
      }
    }
    const int m = static_cast<int>((last - first) * s.out_w);
    parallel_packed_gemm_rows(team_, m, a_table_.data(), s.kernel_t, enc_.conv_weight[layer], c_table_.data(), false,
                              {nullptr, true, slope_});
  }
}

RowPieces EncoderCache::features(const FrameStore& frames, const int64_t* starts, int n, int batch) {
  observed_ = frames.observed();
  for (int l = 0; l < 3; ++l) plan_layer(l, starts, n, batch);
  // A few sequences at a time through all three layers: the rows one layer writes are still
  // in L2 when the next reads them (a whole batch's rows would go out to L3 and back).
  // Sequences are independent, so this changes no result.
  size_t bytes_per_sequence = 0;
  for (int l = 0; l < 3; ++l) bytes_per_sequence += work_[l].size() * row_floats_[l] * sizeof(float);
  const int group = static_cast<int>(
      std::clamp<size_t>(kSequenceGroupBytes / std::max<size_t>(1, bytes_per_sequence), 1, static_cast<size_t>(batch)));
  for (int b0 = 0; b0 < batch; b0 += group)
    for (int l = 0; l < 3; ++l) run_layer(frames, l, starts, b0, std::min(batch, b0 + group));
  // Flattened in (time, dim, channel) order, as the packed FC weights expect: the last
  // layer's rows side by side.
  const int rows = enc_.conv[2].out_t;
  const float** t = fc_table_.data();
  for (int i = 0; i < n; ++i)
    for (int b = 0; b < batch; ++b)
      for (int r = 0; r < rows; ++r) *t++ = row_of(2, starts, i, r, b);
  return {fc_table_.data(), rows};
}

void EncoderCache::encode(const FrameStore& frames, const int64_t* starts, int n, int batch, float* out) {
  encode(frames, starts, n, batch, enc_.fc, out);
}

void EncoderCache::encode(const FrameStore& frames, const int64_t* starts, int n, int batch, const DenseLayer& fc,
                          float* out) {
  const RowPieces in = features(frames, starts, n, batch);
  macs_ += static_cast<int64_t>(n) * batch * fc.in * fc.out;
  for (int i = 0; i < n * batch; ++i) out_table_[i] = out + static_cast<size_t>(i) * fc.out;
  parallel_packed_gemm_rows(team_, n * batch, in.pieces, in.segments, fc.weight, out_table_.data(), false,
                            {fc.bias.data(), false, 0.f});
}

// ---------------------------------------------------------------------------------------

namespace {

// Windows encoded together: z_short of window s reads frames up to last_frame_read of the
// window, so the next `window - last_frame_read` windows only need frames already known.
int block_size(const Model::Impl& m) {
  return std::max(1, m.config.window - make_encoder_plan(m.short_encoder).last_frame_read);
}

// Both encoders' conv1 read the same frames.
RowPadding frame_padding(const Model::Impl& m) {
  const RowPadding a = row_padding(m.long_encoder.conv[0]), b = row_padding(m.short_encoder.conv[0]);
  return {std::max(a.before, b.before), std::max(a.after, b.after)};
}

}  // namespace

ForecastEngine::ForecastEngine(const Model::Impl& model, int max_batch, WorkerPool* team)
    : m_(model),
      team_(team),
      max_batch_(max_batch),
      block_(block_size(model)),
      frames_(model.config.input_dim, frame_padding(model), max_batch, model.config.seed_length,
              model.config.window + block_ + 1),
      long_(model.long_encoder, model.config.leaky_slope, max_batch, 1, team),
      short_(model.short_encoder, model.config.leaky_slope, max_batch, block_, team) {
  const Config& c = m_.config;
  const size_t b = static_cast<size_t>(max_batch);
  z_long_.resize(b * m_.long_encoder.fc.out);
  z_short_.resize(block_ * b * c.hidden);
  decoder_base_.resize(b * c.decoder_hidden);
  decoder_h_.resize(block_ * b * c.decoder_hidden);
  x_hat_.resize(block_ * b * c.input_dim);
  decoder_h_rows_.reserve(block_ * b);  // exactly: bytes_for counts this many
  for (size_t i = 0; i < block_ * b; ++i) decoder_h_rows_.push_back(decoder_h_.data() + i * c.decoder_hidden);
  starts_.resize(static_cast<size_t>(block_));
}

size_t ForecastEngine::bytes() const {
  return frames_.bytes() + long_.bytes() + short_.bytes() +
         (z_long_.size() + z_short_.size() + decoder_base_.size() + decoder_h_.size() + x_hat_.size()) * sizeof(float) +
         decoder_h_rows_.capacity() * sizeof(float*) + starts_.capacity() * sizeof(int64_t);
}

int64_t ForecastEngine::bytes_for(const Model::Impl& model, int max_batch) {
  // The constructor's sizes: frame store, the two caches, the decoder's vectors.
  const Config& c = model.config;
  const int64_t block = block_size(model), batch = max_batch;
  const RowPadding pad = frame_padding(model);
  const int64_t frames =
      (int64_t{c.seed_length} + c.window + block + 1) * batch * (int64_t{pad.before} + c.input_dim + pad.after);
  // z_long holds the long-term FC's outputs: hidden + the class logits.
  const int64_t vectors = batch * (int64_t{c.hidden} + static_cast<int64_t>(c.classes.size())) +
                          block * batch * c.hidden + batch * c.decoder_hidden + block * batch * c.decoder_hidden +
                          block * batch * c.input_dim;
  return (frames + vectors) * static_cast<int64_t>(sizeof(float)) +
         block * batch * static_cast<int64_t>(sizeof(float*)) + block * static_cast<int64_t>(sizeof(int64_t)) +
         EncoderCache::bytes_for(model.long_encoder, max_batch, 1) +
         EncoderCache::bytes_for(model.short_encoder, max_batch, static_cast<int>(block));
}

void ForecastEngine::run(int64_t first_frame, int batch, int horizon, float* raw_out) {
  const Config& c = m_.config;
  const int D = c.input_dim, H = c.hidden, dec = c.decoder_hidden;

  // fc1's z_long part and bias, the same for every step, once per forecast.
  starts_[0] = first_frame;
  const bool folded = m_.short_fc1.in > 0;
  if (m_.long_fc1.in > 0) {  // straight from the long encoder's features (z_long is never formed)
    long_.encode(frames_, starts_.data(), 1, batch, m_.long_fc1, decoder_base_.data());
  } else {  // z_long (and the class logits past `hidden`), then fc1's z_long half
    long_.encode(frames_, starts_.data(), 1, batch, z_long_.data());
    const int zl = m_.long_encoder.fc.out;
    decoder_macs_ += static_cast<int64_t>(batch) * H * dec;
    parallel_packed_gemm(team_, batch, z_long_.data(), zl, m_.decoder_fc1_long.weight, decoder_base_.data(), dec, false,
                         {folded ? m_.fc1_folded_bias.data() : m_.decoder_fc1_long.bias.data(), false, 0.f});
  }

  const int64_t first_window = first_frame + c.seed_length - c.window;
  const int64_t first_predicted = first_frame + c.seed_length;
  const size_t out_stride = static_cast<size_t>(horizon) * c.raw_dim;
  for (int step = 0; step < horizon;) {
    const int n = std::min(block_, horizon - step);
    for (int i = 0; i < n; ++i) starts_[i] = first_window + step + i;
    // h = leaky_relu(fc1(concat(z_long, z_short))), x_hat = fc2(h) + last frame.
    for (int i = 0; i < n; ++i)
      std::memcpy(decoder_h_.data() + static_cast<size_t>(i) * batch * dec, decoder_base_.data(),
                  sizeof(float) * batch * dec);
    const kernels::Epilogue leaky{nullptr, true, c.leaky_slope};
    if (folded) {  // z_short is never formed: features * (short.fc * fc1's z_short half)
      const RowPieces features = short_.features(frames_, starts_.data(), n, batch);
      decoder_macs_ += static_cast<int64_t>(n) * batch * m_.short_fc1.in * dec;
      parallel_packed_gemm_rows(team_, n * batch, features.pieces, features.segments, m_.short_fc1.weight,
                                decoder_h_rows_.data(), /*accumulate=*/true, leaky);
    } else {
      short_.encode(frames_, starts_.data(), n, batch, z_short_.data());
      decoder_macs_ += static_cast<int64_t>(n) * batch * H * dec;
      parallel_packed_gemm(team_, n * batch, z_short_.data(), H, m_.decoder_fc1_short.weight, decoder_h_.data(), dec,
                           /*accumulate=*/true, leaky);
    }
    decoder_macs_ += static_cast<int64_t>(n) * batch * dec * D;
    parallel_packed_gemm(team_, n * batch, decoder_h_.data(), dec, m_.decoder_fc2.weight, x_hat_.data(), D, false,
                         {m_.decoder_fc2.bias.data(), false, 0.f});
    // The residual chains the block's frames in order: frame t = decoder(t) + frame t-1.
    for (int i = 0; i < n; ++i) {
      const int64_t abs = first_predicted + step + i;
      for (int b = 0; b < batch; ++b) {
        float* x = x_hat_.data() + (static_cast<size_t>(i) * batch + b) * D;
        const float* last = frames_.frame(abs - 1, b);
        for (int j = 0; j < D; ++j) x[j] += last[j];
        std::memcpy(frames_.predicted_frame(abs, b), x, sizeof(float) * D);
        m_.norm.denormalize(x, raw_out + b * out_stride + static_cast<size_t>(step + i) * c.raw_dim);
      }
    }
    step += n;
  }
}

void ForecastEngine::forecast(const float* raw_seeds, int batch, int horizon, float* raw_out) {
  const Config& c = m_.config;
  frames_.set_observed(c.seed_length);
  for (int b = 0; b < batch; ++b)
    for (int t = 0; t < c.seed_length; ++t)
      m_.norm.normalize(raw_seeds + (static_cast<size_t>(b) * c.seed_length + t) * c.raw_dim,
                        frames_.observed_frame(t, b));
  long_.forget_all();
  short_.forget_all();
  run(0, batch, horizon, raw_out);
}

void ForecastEngine::classify(const float* raw_seeds, int batch, float* probabilities) {
  const Config& c = m_.config;
  const int k = static_cast<int>(c.classes.size());
  frames_.set_observed(c.seed_length);
  for (int b = 0; b < batch; ++b)
    for (int t = 0; t < c.long_frames; ++t)
      m_.norm.normalize(raw_seeds + (static_cast<size_t>(b) * c.seed_length + t) * c.raw_dim,
                        frames_.observed_frame(t, b));
  long_.forget_all();
  starts_[0] = 0;
  long_.encode(frames_, starts_.data(), 1, batch, z_long_.data());
  for (int b = 0; b < batch; ++b) {
    const float* logits = z_long_.data() + static_cast<size_t>(b) * m_.long_encoder.fc.out + c.hidden;
    float* p = probabilities + static_cast<size_t>(b) * k;
    const float top = *std::max_element(logits, logits + k);
    double sum = 0.0;
    for (int i = 0; i < k; ++i) sum += (p[i] = std::exp(logits[i] - top));
    for (int i = 0; i < k; ++i) p[i] = static_cast<float>(p[i] / sum);
  }
}

void ForecastEngine::push(const float* raw_frame) {
  const int64_t abs = frames_.observed();
  m_.norm.normalize(raw_frame, frames_.observed_frame(abs, 0));
  frames_.set_observed(abs + 1);
}

void ForecastEngine::reset() {
  frames_.set_observed(0);
  long_.forget_all();
  short_.forget_all();
}

void ForecastEngine::forecast_stream(int horizon, float* raw_out) {
  long_.forget_predictions();
  short_.forget_predictions();
  run(frames_.observed() - m_.config.seed_length, 1, horizon, raw_out);
}

}  // namespace convmotion
