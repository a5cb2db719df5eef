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
  kernels::use_single_threaded_blas();
  state_ = std::make_unique<State>(model_->impl());
}

StreamingForecaster::~StreamingForecaster() = default;
StreamingForecaster::StreamingForecaster(StreamingForecaster&&) noexcept = default;
StreamingForecaster& StreamingForecaster::operator=(StreamingForecaster&&) noexcept = default;

void StreamingForecaster::push(const float* raw_frame) {
  if (!raw_frame) throw Error("push: frame is null");
  const Config& c = model_->config();
  for (int i = 0; i < c.raw_dim; ++i)
    if (!std::isfinite(raw_frame[i]))
      throw Error("push: frame " + std::to_string(state_->engine.pushed() + 1) + ", value " + std::to_string(i + 1) +
                  " is not finite");
  state_->engine.push(raw_frame);
}

void StreamingForecaster::reset() { state_->engine.reset(); }
bool StreamingForecaster::ready() const { return state_->engine.pushed() >= model_->config().seed_length; }
int64_t StreamingForecaster::frames_pushed() const { return state_->engine.pushed(); }

void StreamingForecaster::forecast(int horizon, float* out) {
  const Config& c = model_->config();
  if (!ready())
    throw Error("forecast: " + std::to_string(state_->engine.pushed()) + " frames pushed, the model needs " +
                std::to_string(c.seed_length));
  if (horizon < 1) throw Error("forecast: horizon must be >= 1, got " + std::to_string(horizon));
  if (!out) throw Error("forecast: out must not be null");
  state_->engine.forecast_stream(horizon, out);
}

std::vector<float> StreamingForecaster::forecast(int horizon) {
  std::vector<float> out(static_cast<size_t>(std::max(horizon, 0)) * model_->config().raw_dim);
  forecast(horizon, out.data());
  return out;
}

}  // namespace convmotion
