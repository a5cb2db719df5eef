// motionpred predict: seed CSV(s) in, forecast CSV(s) out.
#include <sys/stat.h>

#include <cmath>
#include <iostream>
#include <set>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"
#include "csv.hpp"

namespace motionpred {
namespace {

struct PredictOptions {
  std::string model;
  std::vector<std::string> inputs;
  std::string output;
  int horizon = 25;
  int every = 1;
  bool quiet = false;
};

bool is_directory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string stem(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  const size_t dot = name.find_last_of('.');
  return (dot == std::string::npos || dot == 0) ? name : name.substr(0, dot);
}

// The seed of one input: every `every`-th row from the first, then the last seed_length.
std::vector<float> read_seed(const std::string& path, const convmotion::Config& cfg, int every) {
  const convmotion::PoseTable t = convmotion::read_pose_csv(path, cfg.raw_dim);
  const int kept = (t.rows + every - 1) / every;
  if (kept < cfg.seed_length)
    throw convmotion::Error(path + ": " + std::to_string(t.rows) + " frames" +
                            (every > 1 ? " give " + std::to_string(kept) + " after --every " + std::to_string(every)
                                       : std::string()) +
                            ", the model needs a seed of " + std::to_string(cfg.seed_length));
  std::vector<float> seed;
  seed.reserve(static_cast<size_t>(cfg.seed_length) * cfg.raw_dim);
  for (int k = kept - cfg.seed_length; k < kept; ++k) {
    const float* row = t.values.data() + static_cast<size_t>(k) * every * cfg.raw_dim;
    seed.insert(seed.end(), row, row + cfg.raw_dim);
  }
  return seed;
}

void run_predict(const PredictOptions& o) {
  const auto model = convmotion::Model::load(o.model);
  const convmotion::Config& cfg = model->config();
  const int batch = static_cast<int>(o.inputs.size());

  // Where each forecast goes, decided (and checked) before any work is done.
  std::vector<std::string> outputs;
  if (batch == 1) {
    if (is_directory(o.output)) throw convmotion::Error(o.output + ": is a directory (give a file name or -)");
    outputs.push_back(o.output);
  } else {
    if (o.output == "-") throw convmotion::Error("--output -: several inputs need an output directory");
    if (!is_directory(o.output))
      throw convmotion::Error(o.output + ": with several inputs, --output must be an existing directory");
    std::set<std::string> seen;
    for (const std::string& in : o.inputs) {
      const std::string out = o.output + "/" + stem(in) + ".forecast.csv";
      if (!seen.insert(out).second) throw convmotion::Error(in + ": another input also writes " + out);
      outputs.push_back(out);
    }
  }

  std::vector<float> seeds;
  for (const std::string& in : o.inputs) {
    const std::vector<float> s = read_seed(in, cfg, o.every);
    seeds.insert(seeds.end(), s.begin(), s.end());
  }

  convmotion::Forecaster forecaster(model, batch);
  const std::vector<float> future = forecaster.forecast(seeds, batch, o.horizon);
  const size_t per_seq = static_cast<size_t>(o.horizon) * cfg.raw_dim;
  std::vector<std::pair<std::string, std::string>> files;
  for (int b = 0; b < batch; ++b) {
    const float* f = future.data() + b * per_seq;
    for (size_t i = 0; i < per_seq; ++i)
      if (!std::isfinite(f[i]))
        throw convmotion::Error(o.inputs[b] + ": the forecast diverged: frame " +
                                std::to_string(i / cfg.raw_dim + 1) + ", value " +
                                std::to_string(i % cfg.raw_dim + 1) + " is not finite; nothing was written");
    files.emplace_back(outputs[b], convmotion::format_pose_csv(f, o.horizon, cfg.raw_dim));
  }

  if (!cfg.classes.empty() && !o.quiet) {
    std::vector<float> p(static_cast<size_t>(batch) * cfg.classes.size());
    forecaster.classify(seeds.data(), batch, p.data());
    for (int b = 0; b < batch; ++b) {
      const float* pb = p.data() + b * cfg.classes.size();
      const size_t best = static_cast<size_t>(std::max_element(pb, pb + cfg.classes.size()) - pb);
      char prob[16];
      std::snprintf(prob, sizeof prob, "%.2f", pb[best]);
      std::cerr << o.inputs[b] << ": recognized action " << cfg.classes[best] << " (p = " << prob << ")\n";
    }
  }
  write_files_atomic(files);
}

}  // namespace

Run add_predict(CLI::App& app) {
  auto o = std::make_shared<PredictOptions>();
  CLI::App* sub = app.add_subcommand("predict", "forecast the frames that follow each seed file");
  sub->add_option("-m,--model", o->model, "format-v1 weights file")->required();
  sub->add_option("-i,--input", o->inputs,
                  "seed CSV: raw pose vectors, one frame a line; several run as one batch")
      ->required();
  sub->add_option("-o,--output", o->output,
                  "forecast CSV (- for stdout); with several inputs a directory receiving <input stem>.forecast.csv")
      ->required();
  sub->add_option("-H,--horizon", o->horizon, "frames to forecast")->check(CLI::Range(1, 1 << 20))->capture_default_str();
  sub->add_option("--every", o->every, "take every N-th input row (the dataset files want 2)")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  sub->add_flag("-q,--quiet", o->quiet, "do not report the recognized action on stderr");
  return [o] { run_predict(*o); };
}

}  // namespace motionpred
