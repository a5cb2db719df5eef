// A 25 Hz control loop over a recorded motion file: one frame arrives per tick, and once the
// stream holds a full seed every tick forecasts the next 400 ms. Prints each tick's latency
// and, once the frames it forecast have arrived, the error of that forecast.
//
//   stream_loop <model.safetensors> <motion.txt> [--every N] [--horizon-ms MS] [--realtime]
//
// motion.txt: one raw pose a line, raw_dim comma-separated numbers (a CMU/H3.6M test file).
// --every N      keep every N-th row (default 2: the dataset files are recorded at twice the
//                model's frame rate)
// --horizon-ms   forecast length in ms (default 400; frames = horizon-ms / frame_ms)
// --realtime     sleep so ticks come every frame_ms (default: as fast as possible, which
//                still measures each tick's latency)
//
// Output, one line per tick:
//   tick <t> latency_ms <push + forecast> [err_mean <e> err_final <f>]
// err_*: mean absolute raw error of the forecast made `frames` ticks ago against the frames
// that have since arrived; err_mean over all its frames, err_final of its last (400 ms) frame.
// A summary (latency percentiles, mean errors) follows on the last lines.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <convmotion/convmotion.hpp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  std::string model, motion;
  int every = 2;
  int horizon_ms = 400;
  bool realtime = false;
};

int positive(const char* flag, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < 1 || v > 1000000)
    throw convmotion::Error(std::string(flag) + ": '" + text + "' is not a positive integer");
  return static_cast<int>(v);
}

Options parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--every" || a == "--horizon-ms") && i + 1 < argc) {
      (a == "--every" ? o.every : o.horizon_ms) = positive(argv[i], argv[i + 1]);
      ++i;
    } else if (a == "--realtime") {
      o.realtime = true;
    } else if (!a.empty() && a[0] == '-') {
      throw convmotion::Error("unknown option " + a);
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 2) throw convmotion::Error("expected <model.safetensors> <motion.txt>");
  o.model = positional[0];
  o.motion = positional[1];
  return o;
}

// Every `every`-th row of a pose file, rows x cols row-major.
std::vector<float> read_frames(const std::string& path, int cols, int every, int* rows) {
  std::ifstream in(path);
  if (!in) throw convmotion::Error(path + ": cannot open");
  std::vector<float> values;
  std::string line, field;
  int kept = 0;
  for (int number = 1, data_row = 0; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (data_row++ % every != 0) continue;
    std::stringstream fields(line);
    int n = 0;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      const float v = std::strtof(field.c_str(), &end);
      if (end == field.c_str() || *end != '\0' || !std::isfinite(v))
        throw convmotion::Error(path + ":" + std::to_string(number) + ": '" + field + "' is not a finite number");
      values.push_back(v);
      ++n;
    }
    if (n != cols)
      throw convmotion::Error(path + ":" + std::to_string(number) + ": " + std::to_string(n) +
                              " values, the model wants raw_dim " + std::to_string(cols));
    ++kept;
  }
  *rows = kept;
  return values;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

void run(const Options& o) {
  const auto model = convmotion::Model::load(o.model);
  const convmotion::Config& cfg = model->config();
  if (cfg.frame_ms < 1) throw convmotion::Error(o.model + ": config.frame_ms is " + std::to_string(cfg.frame_ms));
  const int horizon = std::max(1, o.horizon_ms / cfg.frame_ms);
  const int raw = cfg.raw_dim;
  int rows = 0;
  const std::vector<float> frames = read_frames(o.motion, raw, o.every, &rows);
  if (rows < cfg.seed_length)
    throw convmotion::Error(o.motion + ": " + std::to_string(rows) + " frames after --every " +
                            std::to_string(o.every) + ", the stream needs " + std::to_string(cfg.seed_length));
  std::printf("# %s: %d frames (every %d rows), %d ms/frame (%.1f Hz); forecasting %d frames = %d ms each tick\n",
              o.motion.c_str(), rows, o.every, cfg.frame_ms, 1000.0 / cfg.frame_ms, horizon, horizon * cfg.frame_ms);

  // Everything the loop touches is allocated here: the forecasts of the last horizon + 1
  // ticks (a forecast made at tick t is scored at tick t + horizon) and the statistics.
  convmotion::StreamingForecaster stream(model);
  std::vector<float> forecasts(static_cast<size_t>(horizon + 1) * horizon * raw);
  std::vector<double> latency_ms, err_mean, err_final;
  latency_ms.reserve(static_cast<size_t>(rows));
  err_mean.reserve(static_cast<size_t>(rows));
  err_final.reserve(static_cast<size_t>(rows));

  const auto period = std::chrono::milliseconds(cfg.frame_ms);
  auto next_tick = Clock::now();
  for (int t = 0; t < rows; ++t) {
    const float* frame = frames.data() + static_cast<size_t>(t) * raw;
    const auto start = Clock::now();
    stream.push(frame);
    float* mine = forecasts.data() + static_cast<size_t>(t % (horizon + 1)) * horizon * raw;
    const bool forecast = stream.ready();
    if (forecast) stream.forecast(horizon, mine);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();

    std::printf("tick %d latency_ms %.3f", t, ms);
    if (forecast) latency_ms.push_back(ms);
    // The forecast made at tick t - horizon covered frames t - horizon + 1 .. t: all here now.
    const int made = t - horizon;
    if (made >= cfg.seed_length - 1) {
      const float* f = forecasts.data() + static_cast<size_t>(made % (horizon + 1)) * horizon * raw;
      const float* truth = frames.data() + static_cast<size_t>(made + 1) * raw;
      double sum = 0.0, last = 0.0;
      for (int k = 0; k < horizon; ++k)
        for (int d = 0; d < raw; ++d) {
          const double e = std::abs(f[static_cast<size_t>(k) * raw + d] - truth[static_cast<size_t>(k) * raw + d]);
          sum += e;
          if (k == horizon - 1) last += e;
        }
      err_mean.push_back(sum / (static_cast<double>(horizon) * raw));
      err_final.push_back(last / raw);
      std::printf(" err_mean %.4f err_final %.4f", err_mean.back(), err_final.back());
    }
    std::printf("\n");
    if (o.realtime) {
      next_tick += period;
      std::this_thread::sleep_until(next_tick);
    }
  }

  auto mean = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  std::printf("# %zu forecasting ticks: latency_ms p50 %.3f p90 %.3f p99 %.3f max %.3f (budget %d)\n",
              latency_ms.size(), percentile(latency_ms, 0.5), percentile(latency_ms, 0.9), percentile(latency_ms, 0.99),
              latency_ms.empty() ? 0.0 : *std::max_element(latency_ms.begin(), latency_ms.end()), cfg.frame_ms);
  std::printf("# %zu scored forecasts: mean abs raw error %.4f over %d ms, %.4f at %d ms\n", err_mean.size(),
              mean(err_mean), horizon * cfg.frame_ms, mean(err_final), horizon * cfg.frame_ms);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    run(parse(argc, argv));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stream_loop: %s\n", e.what());
    return 1;
  }
}
