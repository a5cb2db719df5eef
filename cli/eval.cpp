// motionpred eval: the paper's evaluation protocol (docs/EVALUATION.md) on a dataset folder.
#include <algorithm>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"
#include "eval/evaluation.hpp"
#include "render/figure.hpp"
#include "render/plot.hpp"

namespace motionpred {
namespace {

struct EvalOptions {
  std::string model;
  std::string data;
  std::string protocol;  // empty: the model's config "dataset" when it names one
  int windows = 8;
  int threads = 0;
  bool json = false;
  bool per_window = false;
  bool from_positions = false;
  std::string plot;                   // error plot file (.png or .svg), empty: none
  std::string plot_metric = "euler";  // which metric the plot draws
};

void write_plot(const convmotion::eval::Report& report, const EvalOptions& o) {
  const auto m = std::find(report.metrics.begin(), report.metrics.end(), o.plot_metric);
  if (m == report.metrics.end())
    throw convmotion::Error("--plot-metric " + o.plot_metric + ": not among this evaluation's metrics");
  write_file_atomic(o.plot, convmotion::render::figure_file(
                                convmotion::render::error_plot(report, static_cast<size_t>(m - report.metrics.begin())),
                                convmotion::render::figure_format(o.plot, false)));
}

void run_eval(const EvalOptions& o) {
  if (!o.plot.empty()) {  // a bad name or folder fails before the work
    convmotion::render::figure_format(o.plot, false);
    check_output_location(o.plot, {o.model});
  }
  const auto model = convmotion::Model::load(o.model);
  std::string protocol = o.protocol;
  if (protocol.empty()) {
    protocol = model->config().dataset;
    if (protocol != "cmu" && protocol != "h36m")
      throw convmotion::Error(o.model + ": config dataset is '" + protocol +
                              "', not cmu or h36m: give --protocol cmu or --protocol h36m");
  }
  convmotion::eval::Options opt;
  opt.protocol = protocol == "cmu" ? convmotion::eval::Protocol::kCmu : convmotion::eval::Protocol::kH36m;
  opt.data_dir = o.data;
  opt.windows = o.windows;
  opt.threads = o.threads;
  opt.from_positions = o.from_positions;
  const convmotion::eval::Report report = convmotion::eval::evaluate(model, o.model, opt);
  if (!o.plot.empty()) write_plot(report, o);
  // Nothing is printed until every action is done, so a failure leaves no partial table.
  std::cout << (o.json ? convmotion::eval::format_json(report, o.per_window)
                       : convmotion::eval::format_table(report, o.per_window));
  std::cout.flush();
}

}  // namespace

Run add_eval(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* sub = app.add_subcommand(
      "eval", "run the paper's evaluation protocol (Euler angle error at 80..1000 ms, and zero-velocity)");
  sub->add_option("-m,--model", o->model, "format-v1 weights file")->required();
  sub->add_option("-d,--data", o->data,
                  "dataset root: cmu_mocap (holding test/<action>/<action>_1.txt) or the H3.6M folder holding S5/")
      ->required();
  sub->add_option("--protocol", o->protocol, "cmu or h36m (default: the model's config dataset)")
      ->check(CLI::IsMember({"cmu", "h36m"}));
  sub->add_option("--windows", o->windows,
                  "windows per action (the protocol draws 8; more continue the same random stream and add a 95% "
                  "confidence interval)")
      ->check(IntRange(1, convmotion::eval::kMaxEvalWindows))
      ->capture_default_str();
  sub->add_option("--threads", o->threads, "forecast threads (0: one per hardware thread)")
      ->check(IntRange(0, 1024))
      ->capture_default_str();
  sub->add_option("--plot", o->plot,
                  "also draw error against horizon per action, zero-velocity dashed, into this .png or .svg");
  sub->add_option("--plot-metric", o->plot_metric, "the metric --plot draws")
      ->check(CLI::IsMember({"euler", "mpjpe"}))
      ->capture_default_str();
  sub->add_flag("--from-positions", o->from_positions,
                "also forecast from each seed as a tracker would give it: world-frame joint positions solved back "
                "into raw poses (predictor 'from positions')");
  sub->add_flag("--json", o->json, "print one JSON object instead of the table");
  sub->add_flag("--per-window", o->per_window,
                "also print every window's own errors (its start, model and zero-velocity), after each action's mean");
  return [o] { run_eval(*o); };
}

}  // namespace motionpred
