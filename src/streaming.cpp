#include <cmath>
#include <cstring>

#include "model_impl.hpp"

namespace convmotion {

// The last seed_length frames in a ring; forecast() lays them out in order for the
// Forecaster.
struct StreamingForecaster::State {
  Forecaster forecaster;
  std::vector<float> ring;  // seed_length x raw_dim
  std::vector<float> seed;  // seed_length x raw_dim, oldest first
  int64_t pushed = 0;
  explicit State(std::shared_ptr<const Model> m) : forecaster(std::move(m), 1, 1) {}
};

StreamingForecaster::StreamingForecaster(std::shared_ptr<const Model> model) : model_(std::move(model)) {
  if (!model_) throw Error("StreamingForecaster: model is null");
  state_ = std::make_unique<State>(model_);
  const Config& c = model_->config();
  state_->ring.resize(static_cast<size_t>(c.seed_length) * c.raw_dim);
  state_->seed.resize(state_->ring.size());
}

StreamingForecaster::~StreamingForecaster() = default;
StreamingForecaster::StreamingForecaster(StreamingForecaster&&) noexcept = default;
StreamingForecaster& StreamingForecaster::operator=(StreamingForecaster&&) noexcept = default;

void StreamingForecaster::push(const float* raw_frame) {
  const Config& c = model_->config();
  for (int i = 0; i < c.raw_dim; ++i)
    if (!std::isfinite(raw_frame[i]))
      throw Error("push: frame " + std::to_string(state_->pushed + 1) + ", value " + std::to_string(i + 1) +
                  " is not finite");
  const size_t slot = static_cast<size_t>(state_->pushed % c.seed_length);
  std::memcpy(state_->ring.data() + slot * c.raw_dim, raw_frame, sizeof(float) * c.raw_dim);
  ++state_->pushed;
}

void StreamingForecaster::reset() { state_->pushed = 0; }
bool StreamingForecaster::ready() const { return state_->pushed >= model_->config().seed_length; }
int64_t StreamingForecaster::frames_pushed() const { return state_->pushed; }

void StreamingForecaster::forecast(int horizon, float* out) {
  const Config& c = model_->config();
  if (!ready())
    throw Error("forecast: " + std::to_string(state_->pushed) + " frames pushed, the model needs " +
                std::to_string(c.seed_length));
  const size_t frame = static_cast<size_t>(c.raw_dim);
  for (int k = 0; k < c.seed_length; ++k) {
    const size_t slot = static_cast<size_t>((state_->pushed + k) % c.seed_length);
    std::memcpy(state_->seed.data() + k * frame, state_->ring.data() + slot * frame, sizeof(float) * frame);
  }
  state_->forecaster.forecast(state_->seed.data(), 1, horizon, out);
}

std::vector<float> StreamingForecaster::forecast(int horizon) {
  std::vector<float> out(static_cast<size_t>(std::max(horizon, 0)) * model_->config().raw_dim);
  forecast(horizon, out.data());
  return out;
}

}  // namespace convmotion
