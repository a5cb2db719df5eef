// motionpred convert: a pose file between the model's raw vectors and world-frame joint
// positions.
#include <cmath>
#include <string>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"
#include "convmotion/kinematics.hpp"
#include "io/csv.hpp"

namespace motionpred {
namespace {

struct ConvertOptions {
  std::string model, input, output, to;
  int every = 1;
  double frame_ms = 0;  // between the rows kept; 0: the model's frame_ms
};

void run_convert(const ConvertOptions& o) {
  const auto model = convmotion::Model::load(o.model);
  const convmotion::Config& cfg = model->config();
  const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(cfg.dataset);
  check_output_location(o.output, {o.input, o.model});
  // Only a delta root (Human3.6M) needs it: its displacements are rates over the interval.
  const double frame_ms = o.frame_ms > 0 ? o.frame_ms : cfg.frame_ms;
  if (o.to == "raw") {
    // Joint positions (mm, world frame) -> raw poses: the inverse of --to positions.
    const convmotion::PoseFile in = convmotion::read_pose_file(o.input, 3 * sk.joints, o.every);
    std::vector<float> raw(static_cast<size_t>(in.frames) * sk.raw_dim);
    // The exact inverse (every joint back within 1e-3 mm), without the model's prior: that
    // holds the dims the model does not read at their mean, for forecasts (predict
    // --input-format positions), at the cost of placing some joints a little off.
    try {
      convmotion::raw_from_positions(sk, in.values.data(), in.frames, frame_ms, raw.data());
    } catch (const convmotion::Error& e) {
      throw convmotion::Error(o.input + ": " + e.what());
    }
    write_file_atomic(o.output, convmotion::format_pose_csv(raw.data(), in.frames, sk.raw_dim));
    return;
  }
  const convmotion::PoseFile in = convmotion::read_pose_file(o.input, cfg.raw_dim, o.every);
  std::vector<float> xyz(static_cast<size_t>(in.frames) * 3 * sk.joints);
  if (frame_ms != std::round(frame_ms))
    throw convmotion::Error("--frame-ms " + std::to_string(frame_ms) + ": --to positions needs whole milliseconds");
  convmotion::world_positions(sk, in.values.data(), in.frames, static_cast<int>(frame_ms), xyz.data());
  write_file_atomic(o.output, convmotion::positions_csv_header(sk) + "\n" +
                                  convmotion::format_pose_csv(xyz.data(), in.frames, 3 * sk.joints));
}

}  // namespace

Run add_convert(CLI::App& app) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* sub =
      app.add_subcommand("convert", "turn raw poses into joint positions (millimetres, world frame) or back");
  sub->add_option("-m,--model", o->model, "format-v1 weights file: its dataset picks the skeleton")->required();
  sub->add_option("-i,--input", o->input,
                  "pose CSV, one frame a line: raw pose vectors (--to positions) or joint positions in millimetres "
                  "(--to raw)")
      ->required();
  sub->add_option("-o,--output", o->output, "output CSV (- for stdout)")->required();
  sub->add_option(
         "--to", o->to,
         "positions: a header row of <joint>.x,<joint>.y,<joint>.z, then one frame a line; raw: the model's pose "
         "vectors, solved from joint positions")
      ->required()
      ->check(CLI::IsMember({"positions", "raw"}));
  sub->add_option("--every", o->every, "take every N-th input row (the dataset files want 2)")
      ->check(IntRange(1, 1 << 20))
      ->capture_default_str();
  sub->add_option("--frame-ms", o->frame_ms,
                  "milliseconds between the rows kept (after --every): how a Human3.6M root's per-frame "
                  "displacements are scaled; default: the model's frame_ms, right for a dataset file read with "
                  "--every 2")
      ->check(CLI::Range(0.001, 1e6));
  return [o] { run_convert(*o); };
}

}  // namespace motionpred
