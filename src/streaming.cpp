#include <cmath>

#include "incremental.hpp"
#include "kernels/kernels.hpp"

namespace convmotion {

struct StreamingForecaster::State {
  ForecastEngine engine;
  explicit State(const Model::Impl& m) : engine(m, 1) {}
};

StreamingForecaster::StreamingForecaster(std::shared_ptr<const Model> model) : model_(std::move(model)) {
  if (!model_) throw Error("StreamingForecaster: model is null");
  state_ = std::make_unique<State>(model_->impl());
}

StreamingForecaster::~StreamingForecaster() = default;
StreamingForecaster::StreamingForecaster(StreamingForecaster&&) noexcept = default;
StreamingForecaster& StreamingForecaster::operator=(StreamingForecaster&&) noexcept = default;

StreamingForecaster::State& StreamingForecaster::live() const {
  if (!state_) throw Error("StreamingForecaster: used after it was moved from");
  return *state_;
}

const Model& StreamingForecaster::model() const { return (live(), *model_); }

void StreamingForecaster::push(const float* raw_frame) {
  if (!raw_frame) throw Error("push: frame is null");
  const Config& c = model().config();
  for (int i = 0; i < c.raw_dim; ++i)
    if (!std::isfinite(raw_frame[i]))
      throw Error("push: value " + std::to_string(raw_frame[i]) + " is not finite at frame " +
                  std::to_string(live().engine.pushed()) + ", dim " + std::to_string(i) +
                  " (0-based, frames counted since construction or reset; the frame was not added)");
  live().engine.push(raw_frame);
}

void StreamingForecaster::reset() { live().engine.reset(); }
bool StreamingForecaster::ready() const { return live().engine.pushed() >= model().config().seed_length; }
int64_t StreamingForecaster::frames_pushed() const { return live().engine.pushed(); }

void StreamingForecaster::forecast(int horizon, float* out) {
  const Config& c = model().config();
  if (!ready())
    throw Error("forecast: " + std::to_string(live().engine.pushed()) + " frames pushed, the model needs " +
                std::to_string(c.seed_length));
  if (horizon < 1) throw Error("forecast: horizon must be >= 1, got " + std::to_string(horizon));
  if (!out) throw Error("forecast: out must not be null");
  live().engine.forecast_stream(horizon, out);
}

std::vector<float> StreamingForecaster::forecast(int horizon) {
  std::vector<float> out(static_cast<size_t>(std::max(horizon, 0)) * model().config().raw_dim);
  forecast(horizon, out.data());
  return out;
}

}  // namespace convmotion
