// Forecasts the motion that follows a seed CSV with an installed convmotion (C++ API).
//
//   forecast_csv <model.safetensors> <seed.csv> [horizon] [every]
//
// seed.csv: one raw pose a line, raw_dim comma-separated numbers (the dataset files'
// format); every `every`-th row is kept (the CMU/H3.6M files want 2) and the last
// seed_length kept rows are the seed. Prints the model, the recognized action and the
// forecast's movement on stderr, the forecast (horizon rows) as CSV on stdout.
#include <cmath>
#include <convmotion/convmotion.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

// Rows of comma-separated numbers; throws convmotion::Error naming file and line.
std::vector<std::vector<float>> read_csv(const std::string& path, int cols) {
  std::ifstream in(path);
  if (!in) throw convmotion::Error(path + ": cannot open");
  std::vector<std::vector<float>> rows;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<float> row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      const float v = std::strtof(field.c_str(), &end);
      if (end == field.c_str() || *end != '\0' || !std::isfinite(v))
        throw convmotion::Error(path + ":" + std::to_string(number) + ": '" + field + "' is not a finite number");
      row.push_back(v);
    }
    if (static_cast<int>(row.size()) != cols)
      throw convmotion::Error(path + ":" + std::to_string(number) + ": " + std::to_string(row.size()) +
                              " values, the model wants raw_dim " + std::to_string(cols));
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 5) {
    std::fprintf(stderr, "usage: %s <model.safetensors> <seed.csv> [horizon=25] [every=1]\n", argv[0]);
    return 2;
  }
  try {
    const int horizon = argc > 3 ? std::atoi(argv[3]) : 25;
    const int every = argc > 4 ? std::atoi(argv[4]) : 1;
    if (horizon < 1 || every < 1) throw convmotion::Error("horizon and every must be positive integers");

    const std::shared_ptr<const convmotion::Model> model = convmotion::Model::load(argv[1]);
    const convmotion::Config& cfg = model->config();
    std::fprintf(stderr, "model %s: dataset %s, raw_dim %d, seed %d frames at %d ms, %lld parameters\n", argv[1],
                 cfg.dataset.c_str(), cfg.raw_dim, cfg.seed_length, cfg.frame_ms,
                 static_cast<long long>(model->parameter_count()));

    const std::vector<std::vector<float>> rows = read_csv(argv[2], cfg.raw_dim);
    const int kept = (static_cast<int>(rows.size()) + every - 1) / every;
    if (kept < cfg.seed_length)
      throw convmotion::Error(std::string(argv[2]) + ": " + std::to_string(kept) + " frames, the model needs " +
                              std::to_string(cfg.seed_length));
    std::vector<float> seed;
    for (int k = kept - cfg.seed_length; k < kept; ++k)
      seed.insert(seed.end(), rows[static_cast<size_t>(k) * every].begin(), rows[static_cast<size_t>(k) * every].end());

    convmotion::Forecaster forecaster(model, /*max_batch=*/1, /*threads=*/1);
    const std::vector<float> future = forecaster.forecast(seed, 1, horizon);

    if (!cfg.classes.empty()) {
      std::vector<float> p(cfg.classes.size());
      forecaster.classify(seed.data(), 1, p.data());
      size_t best = 0;
      for (size_t k = 1; k < p.size(); ++k)
        if (p[k] > p[best]) best = k;
      std::fprintf(stderr, "recognized action: %s (p = %.2f)\n", cfg.classes[best].c_str(), p[best]);
    }
    // How far the pose moves over the forecast: mean |last forecast frame - last seed frame|.
    const float* last_seed = seed.data() + static_cast<size_t>(cfg.seed_length - 1) * cfg.raw_dim;
    const float* last_out = future.data() + static_cast<size_t>(horizon - 1) * cfg.raw_dim;
    double moved = 0.0;
    for (int d = 0; d < cfg.raw_dim; ++d) moved += std::abs(last_out[d] - last_seed[d]);
    std::fprintf(stderr, "forecast: %d frames (%d ms), mean |change| over the forecast %.4f raw units\n", horizon,
                 horizon * cfg.frame_ms, moved / cfg.raw_dim);

    for (int t = 0; t < horizon; ++t)
      for (int d = 0; d < cfg.raw_dim; ++d)
        std::printf("%.9g%c", future[static_cast<size_t>(t) * cfg.raw_dim + d], d + 1 < cfg.raw_dim ? ',' : '\n');
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "forecast_csv: %s\n", e.what());
    return 1;
  }
}
