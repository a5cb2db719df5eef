// A tracker-to-planner loop: reads timestamped 3D joint positions (a tracker's output, at
// its own uneven rate), feeds them to a StreamingForecaster and writes, for every input
// frame once the seed is full, the predicted positions of every joint `horizon_ms` ahead.
//
//   robot_loop [model] tracked.csv [horizon_ms]
//
// tracked.csv: a header row `time_ms,<joint>.x,<joint>.y,<joint>.z,...` (the model's joints,
// in order), then one frame a line: time in milliseconds, positions in millimetres in the
// world frame. model defaults to the installed cmu.safetensors (convmotion::data_dir()).
// stdout: `time_ms,ahead_ms,<joint>.x,...` for each forecast frame of each tick.
// stderr: a summary, and a warning when a forecast leaves the training data's range.
#include <algorithm>
#include <convmotion/convmotion.hpp>
#include <convmotion/kinematics.hpp>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::cerr << "usage: robot_loop [model.safetensors] tracked.csv [horizon_ms]\n";
    return 2;
  }
  try {
    const bool has_model = argc >= 3 && std::string(argv[1]).find(".safetensors") != std::string::npos;
    const std::string model_path = has_model ? argv[1] : convmotion::data_dir() + "/cmu.safetensors";
    const std::string input = argv[has_model ? 2 : 1];
    const int horizon_ms = argc > (has_model ? 3 : 2) ? std::stoi(argv[has_model ? 3 : 2]) : 400;
    const auto model = convmotion::Model::load(model_path);
    const convmotion::Config& cfg = model->config();
    const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(cfg.dataset);
    const int horizon = std::max(1, horizon_ms / cfg.frame_ms);
    const int width = 1 + 3 * sk.joints;
    const convmotion::PoseFile tracked = convmotion::read_pose_file(input, width);

    convmotion::StreamingForecaster stream(model);
    std::vector<float> raw(static_cast<size_t>(cfg.raw_dim)), future;
    std::cout << "time_ms,ahead_ms," << convmotion::positions_csv_header(sk) << "\n";
    int ticks = 0, resets = 0, diverged = 0;
    // Carries the solver from frame to frame: the twists positions cannot show, and (for the
    // Human3.6M model, whose raw poses hold the root's motion, not its place) the root's pose.
    convmotion::PositionsInState solver = convmotion::positions_in_state(*model);
    double previous_ms = 0;
    for (int f = 0; f < tracked.frames; ++f) {
      const float* row = tracked.values.data() + static_cast<size_t>(f) * width;
      // One frame at a time, as a loop would: positions -> the model's raw pose, over the
      // tracker's own interval since the previous frame.
      const double interval_ms = f > 0 && row[0] > previous_ms ? row[0] - previous_ms : cfg.frame_ms;
      previous_ms = row[0];
      convmotion::raw_from_positions(sk, row + 1, 1, interval_ms, raw.data(), nullptr, &solver);
      const convmotion::StreamingForecaster::TimedPush pushed = stream.push(row[0], raw.data());
      resets += pushed.reset;
      if (!stream.ready() || pushed.frames == 0) continue;
      future = stream.forecast(horizon);
      if (model->first_diverged_frame(future.data(), horizon) >= 0) ++diverged;
      // The forecast continues from the root where the tracker saw it last.
      std::vector<float> xyz(static_cast<size_t>(horizon) * 3 * sk.joints);
      convmotion::RootState root = solver.root;
      convmotion::world_positions(sk, future.data(), horizon, cfg.frame_ms, xyz.data(), &root);
      for (int h = 0; h < horizon; ++h) {
        std::cout << row[0] << "," << (h + 1) * cfg.frame_ms;
        for (int k = 0; k < 3 * sk.joints; ++k) std::cout << "," << xyz[static_cast<size_t>(h) * 3 * sk.joints + k];
        std::cout << "\n";
      }
      ++ticks;
    }
    std::fprintf(stderr, "# %s: %d tracked frames, %d forecasting ticks, %d resets, %d diverged forecasts\n",
                 input.c_str(), tracked.frames, ticks, resets, diverged);
  } catch (const std::exception& e) {
    std::cerr << "robot_loop: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
