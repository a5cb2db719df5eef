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

EncoderCacheLayout EncoderCacheLayout::of(const ConvEncoder& enc, const EncoderPlan& plan, int max_batch,
                                          int max_windows) {
  EncoderCacheLayout L;
  const int64_t batch = max_batch, windows = max_windows;
  L.max_batch = batch;
  int64_t widest = 1;
  for (int l = 0; l < 3; ++l) {
    const kernels::ConvShape& s = enc.conv[l];
    const RowPadding pad = l < 2 ? row_padding(enc.conv[l + 1]) : RowPadding{};
    L.row_lead[l] = int64_t{pad.before} * s.out_c;
    L.row_floats[l] = (int64_t{pad.before} + s.out_w + pad.after) * s.out_c;
    // Persistent rows must survive until the window has slid past them (frames + a period);
    // ephemeral ones only across one block.
    L.persistent_rows[l] = int64_t{enc.frames} + 2 * int64_t{plan.period[l]} + windows + 1;
    L.ephemeral_rows[l] = int64_t{plan.max_offset[l]} - plan.min_offset[l] + 1 + windows + 1;
    L.edge_floats[l] = windows * plan.edge_rows[l] * batch * L.row_floats[l];
    L.work = std::max(L.work, windows * s.out_t);
    const RowPadding in_pad = row_padding(s);
    L.zeros = std::max(L.zeros, (int64_t{in_pad.before} + s.in_w + in_pad.after) * s.in_c);
    L.kernel_t = std::max<int64_t>(L.kernel_t, s.kernel_t);
    widest = std::max<int64_t>(widest, s.out_w);
    L.table_rows = std::max(L.table_rows, std::min<int64_t>(kGemmRowsPerCall, windows * s.out_t * batch * s.out_w));
  }
  L.table_rows = std::max(L.table_rows, widest);  // one (row, sequence) pair always fits
  L.feature_rows = windows * batch * enc.conv[2].out_t;
  return L;
}

// Row data, the rings' keys, the work lists, the GEMM row tables.
int64_t EncoderCacheLayout::bytes() const {
  int64_t floats = zeros, keys = 0;
  for (int l = 0; l < 3; ++l) {
    floats += (persistent_rows[l] + ephemeral_rows[l]) * max_batch * row_floats[l] + edge_floats[l];
    keys += persistent_rows[l] + ephemeral_rows[l];
  }
  const int64_t pointers = table_rows * kernel_t + table_rows + feature_rows;
  constexpr int64_t kWorkBytes = sizeof(int) * 2 + sizeof(float*);  // EncoderCache::Work
  return floats * static_cast<int64_t>(sizeof(float)) + pointers * static_cast<int64_t>(sizeof(float*)) +
         keys * static_cast<int64_t>(sizeof(int64_t)) + 3 * work * kWorkBytes;
}

EncoderCache::EncoderCache(const ConvEncoder& enc, float slope, int max_batch, int max_windows, WorkerPool* team)
    : enc_(enc),
      team_(team),
      plan_(make_encoder_plan(enc)),
      layout_(EncoderCacheLayout::of(enc, plan_, max_batch, max_windows)),
      slope_(slope),
      max_batch_(max_batch) {
  static_assert(sizeof(Work) == sizeof(int) * 2 + sizeof(float*), "EncoderCacheLayout::bytes counts Work so");
  const EncoderCacheLayout& L = layout_;
  for (int l = 0; l < 3; ++l) {
    row_floats_[l] = static_cast<int>(L.row_floats[l]);
    row_lead_[l] = static_cast<int>(L.row_lead[l]);
    persistent_[l].capacity = static_cast<int>(L.persistent_rows[l]);
    ephemeral_[l].capacity = static_cast<int>(L.ephemeral_rows[l]);
    for (Ring* ring : {&persistent_[l], &ephemeral_[l]}) {
      ring->data.resize(static_cast<size_t>(ring->capacity) * max_batch * row_floats_[l]);
      ring->key.assign(static_cast<size_t>(ring->capacity), -1);
    }
    edges_[l].resize(static_cast<size_t>(L.edge_floats[l]));
    work_[l].reserve(static_cast<size_t>(L.work));
  }
  table_rows_ = static_cast<int>(L.table_rows);
  zeros_.assign(static_cast<size_t>(L.zeros), 0.f);
  a_table_.resize(static_cast<size_t>(L.table_rows * L.kernel_t));
  c_table_.resize(static_cast<size_t>(L.table_rows));
  fc_table_.resize(static_cast<size_t>(L.feature_rows));
}

int64_t EncoderCache::bytes_for(const ConvEncoder& enc, int max_batch, int max_windows) {
  return EncoderCacheLayout::of(enc, make_encoder_plan(enc), max_batch, max_windows).bytes();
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

// What the constructor allocated, measured (bytes_for() counts the same from the layout).
size_t EncoderCache::bytes() const {
  size_t n = zeros_.size(), keys = 0, work = 0;
  for (int l = 0; l < 3; ++l) {
    n += persistent_[l].data.size() + ephemeral_[l].data.size() + edges_[l].size();
    keys += persistent_[l].key.size() + ephemeral_[l].key.size();
    work += work_[l].capacity();
  }
  const size_t tables = a_table_.size() + c_table_.size() + fc_table_.size();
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

// ---------------------------------------------------------------------------------------

namespace {

// Both encoders' conv1 read the same frames.
RowPadding frame_padding(const Model::Impl& m) {
  const RowPadding a = row_padding(m.long_encoder.conv[0]), b = row_padding(m.short_encoder.conv[0]);
  return {std::max(a.before, b.before), std::max(a.after, b.after)};
}

}  // namespace

ForecastEngine::Layout ForecastEngine::Layout::of(const Model::Impl& m, int max_batch) {
  const Config& c = m.config;
  const EncoderPlan short_plan = make_encoder_plan(m.short_encoder);
  Layout L;
  // Windows encoded together: z_short of window s reads frames up to last_frame_read of the
  // window, so the next `window - last_frame_read` windows only need frames already known.
  L.block = std::max(1, c.window - short_plan.last_frame_read);
  L.dim = c.input_dim;
  L.frame_pad = frame_padding(m);
  L.observed_frames = c.seed_length;
  L.predicted_frames = c.window + L.block + 1;
  const int64_t batch = max_batch;
  L.rows = L.block * batch;
  // A head's intermediate rows (the encoder's fc where it is not folded) or z_long and the
  // class logits (classify): the wider of the two.
  L.z = std::max(batch * m.long_encoder.fc.out, L.rows * c.hidden);
  L.base = batch * c.decoder_hidden;
  L.h = L.rows * c.decoder_hidden;
  L.x = L.rows * c.input_dim;
  L.long_cache = EncoderCacheLayout::of(m.long_encoder, make_encoder_plan(m.long_encoder), max_batch, 1);
  L.short_cache = EncoderCacheLayout::of(m.short_encoder, short_plan, max_batch, L.block);
  return L;
}

// The frame store, the two caches, the decoder's vectors and their row tables.
int64_t ForecastEngine::Layout::bytes() const {
  const int64_t batch = long_cache.max_batch;
  const int64_t frame_floats =
      (int64_t{observed_frames} + predicted_frames) * batch * (int64_t{frame_pad.before} + dim + frame_pad.after);
  const int64_t floats = frame_floats + z + base + h + x;
  const int64_t pointers = rows + batch + rows + rows;  // z_rows_, base_rows_, h_rows_, x_rows_
  return floats * static_cast<int64_t>(sizeof(float)) + pointers * static_cast<int64_t>(sizeof(float*)) +
         block * static_cast<int64_t>(sizeof(int64_t)) + long_cache.bytes() + short_cache.bytes();
}

ForecastEngine::ForecastEngine(const Model::Impl& model, int max_batch, WorkerPool* team)
    : m_(model),
      team_(team),
      max_batch_(max_batch),
      layout_(Layout::of(model, max_batch)),
      frames_(model.config.input_dim, layout_.frame_pad, max_batch, layout_.observed_frames, layout_.predicted_frames),
      long_(model.long_encoder, model.config.leaky_slope, max_batch, 1, team),
      short_(model.short_encoder, model.config.leaky_slope, max_batch, layout_.block, team) {
  const Config& c = m_.config;
  z_.resize(static_cast<size_t>(layout_.z));
  decoder_base_.resize(static_cast<size_t>(layout_.base));
  decoder_h_.resize(static_cast<size_t>(layout_.h));
  x_hat_.resize(static_cast<size_t>(layout_.x));
  const size_t rows = static_cast<size_t>(layout_.rows);
  z_rows_.resize(rows);  // set per call: their stride is the step's width
  base_rows_.resize(static_cast<size_t>(max_batch));
  for (size_t b = 0; b < base_rows_.size(); ++b) base_rows_[b] = decoder_base_.data() + b * c.decoder_hidden;
  h_rows_.resize(rows);
  x_rows_.resize(rows);
  for (size_t i = 0; i < rows; ++i) {
    h_rows_[i] = decoder_h_.data() + i * c.decoder_hidden;
    x_rows_[i] = x_hat_.data() + i * c.input_dim;
  }
  starts_.resize(static_cast<size_t>(layout_.block));
}

size_t ForecastEngine::bytes() const {
  const size_t floats = z_.size() + decoder_base_.size() + decoder_h_.size() + x_hat_.size();
  const size_t pointers = z_rows_.capacity() + base_rows_.capacity() + h_rows_.capacity() + x_rows_.capacity();
  return frames_.bytes() + long_.bytes() + short_.bytes() + floats * sizeof(float) + pointers * sizeof(float*) +
         starts_.capacity() * sizeof(int64_t);
}

int64_t ForecastEngine::bytes_for(const Model::Impl& model, int max_batch) {
  return Layout::of(model, max_batch).bytes();
}

void ForecastEngine::dense(const DenseStep& step, RowPieces in, int rows, float* const* out, bool accumulate,
                           bool leaky) {
  dense_macs_ += static_cast<int64_t>(rows) * step.weight->k * step.weight->n;
  parallel_packed_gemm_rows(team_, rows, in.pieces, in.segments, *step.weight, out, accumulate,
                            {step.bias, leaky, m_.config.leaky_slope});
}

void ForecastEngine::run_head(const std::vector<DenseStep>& head, RowPieces features, int rows, float* const* out,
                              bool accumulate, bool leaky) {
  RowPieces in = features;
  if (head.size() == 2) {
    const size_t width = static_cast<size_t>(head[0].weight->n);
    for (int r = 0; r < rows; ++r) z_rows_[r] = z_.data() + r * width;
    dense(head[0], in, rows, z_rows_.data(), false, false);
    in = {z_rows_.data(), 1};  // the next step reads the first weight.k floats of each row
  }
  dense(head.back(), in, rows, out, accumulate, leaky);
}

// The forward pass of docs/MODEL.md for `batch` sequences whose seed starts at absolute frame
// `first_frame` (its frames in frames_), horizon frames out.
void ForecastEngine::run(int64_t first_frame, int batch, int horizon, float* raw_out) {
  const Config& c = m_.config;
  const ForwardPlan& plan = m_.plan;
  const int D = c.input_dim;

  // Long-term encoder, once: fc1's z_long part of every step's pre-activation, biases included.
  starts_[0] = first_frame;
  run_head(plan.long_head, long_.features(frames_, starts_.data(), 1, batch), batch, base_rows_.data(), false, false);

  const int64_t first_window = first_frame + c.seed_length - c.window;
  const int64_t first_predicted = first_frame + c.seed_length;
  const size_t out_stride = static_cast<size_t>(horizon) * c.raw_dim;
  for (int step = 0; step < horizon;) {
    // A block of n windows, each one frame later than the one before.
    const int n = std::min(layout_.block, horizon - step);
    const int rows = n * batch;
    for (int i = 0; i < n; ++i) starts_[i] = first_window + step + i;

    // Short-term encoder and decoder: h = leaky_relu(fc1(concat(z_long, z_short))), x_hat = fc2(h).
    const RowPieces features = short_.features(frames_, starts_.data(), n, batch);
    for (int i = 0; i < n; ++i)
      std::memcpy(h_rows_[static_cast<size_t>(i) * batch], decoder_base_.data(),
                  sizeof(float) * batch * c.decoder_hidden);
    run_head(plan.short_head, features, rows, h_rows_.data(), /*accumulate=*/true, /*leaky=*/true);
    dense(plan.fc2, {h_rows_.data(), 1}, rows, x_rows_.data(), false, false);

    // Residual: frame t = x_hat(t) + frame t-1, in order through the block.
    for (int i = 0; i < n; ++i) {
      const int64_t abs = first_predicted + step + i;
      for (int b = 0; b < batch; ++b) {
        float* x = x_rows_[static_cast<size_t>(i) * batch + b];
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
  // z_long and the class logits past `hidden`, one row per sequence.
  const size_t width = static_cast<size_t>(m_.plan.classes.weight->n);
  for (int b = 0; b < batch; ++b) z_rows_[b] = z_.data() + b * width;
  dense(m_.plan.classes, long_.features(frames_, starts_.data(), 1, batch), batch, z_rows_.data(), false, false);
  for (int b = 0; b < batch; ++b) {
    const float* logits = z_rows_[b] + c.hidden;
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
