// motionpred eval: the paper's evaluation protocol (SPEC section 4) on a dataset folder.
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"
#include "evaluation.hpp"

namespace motionpred {
namespace {

struct EvalOptions {
  std::string model;
  std::string data;
  std::string protocol;  // empty: the model's config "dataset" when it names one
  int windows = 8;
  int threads = 0;
  bool json = false;
};

void run_eval(const EvalOptions& o) {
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
  const convmotion::eval::Report report = convmotion::eval::evaluate(model, o.model, opt);
  // Nothing is printed until every action is done, so a failure leaves no partial table.
  std::cout << (o.json ? convmotion::eval::format_json(report) : convmotion::eval::format_table(report));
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
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  sub->add_option("--threads", o->threads, "forecast threads (0: one per hardware thread)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  sub->add_flag("--json", o->json, "print one JSON object instead of the table");
  return [o] { run_eval(*o); };
}

}  // namespace motionpred
