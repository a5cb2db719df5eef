// Issue 30's targets for forecasts from tracker positions, measured on the CMU test windows:
// forecast positions in the caller's frame, MPJPE over the tracker's joints at 80 / 400 /
// 1000 ms, as a ratio to the forecast from the dataset's true angles put in the same frame
// (docs/API.md, "Forecasts from tracker positions: measured"). Run:
//   build/bench/tracker_targets [--data ../shared/data] [--model weights/cmu.safetensors]
// (--model weights/h36m.safetensors: the Human3.6M S5 windows; --subject S11 another subject's;
// --model weights/h36m-xyz.safetensors: a positions model, its reference the forecast from the
// true root-relative positions put where the seed's last root stood; --split train: CMU
// training windows, where the fit's settings are tuned; --only TEXT: the conditions whose name
// holds it; --windows N: CMU windows a file, 16 by default: 160 windows)
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "convmotion/convmotion.hpp"
#include "convmotion/kinematics.hpp"
#include "convmotion/trackers.hpp"
#include "eval/evaluation.hpp"
#include "kinematics/joint_sets.hpp"
#include "tracker_stream.hpp"

namespace {

using convmotion::JointSet;
using convmotion::Skeleton;

// The first file of each CMU test action and the first five of walking_extra.
const char* const kFiles[] = {"basketball/basketball_1.txt",  "jumping/jumping_1.txt",
                              "running/running_1.txt",        "soccer/soccer_1.txt",
                              "walking/walking_1.txt",        "walking_extra/walking_10.txt",
                              "walking_extra/walking_11.txt", "walking_extra/walking_12.txt",
                              "walking_extra/walking_13.txt", "walking_extra/walking_14.txt"};
// For tuning (--split train): training files, one per action, none of them test files.
const char* const kTuneFiles[] = {"basketball/basketball_5.txt",
                                  "basketball_signal/basketball_signal_5.txt",
                                  "directing_traffic/directing_traffic_4.txt",
                                  "jumping/jumping_5.txt",
                                  "running/running_5.txt",
                                  "soccer/soccer_5.txt",
                                  "walking/walking_5.txt",
                                  "walking_extra/walking_50.txt",
                                  "walking_extra/walking_51.txt",
                                  "walking_extra/walking_52.txt"};
constexpr int kSeed = 50, kHorizon = 25;
constexpr int kReport[] = {1, 9, 24};  // 80, 400, 1000 ms at 40 ms a frame

struct Condition {
  const char* name;
  const char* set;
  double noise_mm = 0, size = 1;
  bool moved = false;  // z-up, metres, turned 90 deg about the vertical, 5 m away
  bool hz30 = false;   // 30 Hz, +-5 ms jitter, one frame dropped, timed in seconds
  bool warm = false;   // only the seed's last TrackerForecaster::kWarmFrames frames
  // No tracker: the true angles, with the joints whose rotation moves none of the set's
  // landmarks (the hands' and feet's ends, the head's, for h36m17) at the training mean, as
  // the fit holds them: what the set cannot show costs this much.
  bool unseen_at_mean = false;
  // The same, with those rotations at their mean given the true shown ones (the linear
  // regression of the model file's pose covariance, the prior TrackerForecaster fits with):
  // what that prior could at best recover of them. Models with a pose prior only.
  bool unseen_conditional = false;
};

// The model file's pose prior (Model::pose_covariance, about its mean pose): what
// TrackerForecaster's fit reads.
struct PoseCovariance {
  Eigen::VectorXd mean;
  Eigen::MatrixXd cov;
};

PoseCovariance model_pose_covariance(const convmotion::Model& model, int dim) {
  PoseCovariance pc;
  pc.mean = Eigen::Map<const Eigen::VectorXf>(model.mean_pose().data(), dim).cast<double>();
  pc.cov = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
               model.pose_covariance().data(), dim, dim)
               .cast<double>();
  return pc;
}

// Sets the rotations of the joints not in `shown` (and that move in the training data) to
// their conditional mean given every shown rotation and the root's rotation, frame by frame.
void fill_unshown_conditionally(const PoseCovariance& pc, const std::vector<char>& shown, int dim, int frames,
                                std::vector<float>& seed) {
  std::vector<int> o, u;
  for (int d = 3; d < dim; ++d) {
    if (pc.cov(d, d) < 1e-12) continue;  // never moves: the mean already
    (d < 6 || shown[static_cast<size_t>(d / 3 - 1)] ? o : u).push_back(d);
  }
  Eigen::MatrixXd soo(o.size(), o.size()), suo(u.size(), o.size());
  for (size_t i = 0; i < o.size(); ++i) {
    for (size_t j = 0; j < o.size(); ++j) soo(i, j) = pc.cov(o[i], o[j]);
    soo(i, i) += 1e-4;  // a ridge: a few shown dims are nearly collinear
    for (size_t k = 0; k < u.size(); ++k) suo(k, i) = pc.cov(u[k], o[i]);
  }
  const Eigen::MatrixXd gain = soo.ldlt().solve(suo.transpose()).transpose();
  for (int f = 0; f < frames; ++f) {
    float* pose = seed.data() + static_cast<size_t>(f) * dim;
    Eigen::VectorXd xo(o.size());
    for (size_t i = 0; i < o.size(); ++i) xo[i] = pose[o[i]] - pc.mean[o[i]];
    const Eigen::VectorXd xu = gain * xo;
    for (size_t k = 0; k < u.size(); ++k) pose[u[k]] = static_cast<float>(pc.mean[u[k]] + xu[k]);
  }
}

// The tracker frames (seed x joints x 3, 40 ms apart from 0) as a 30 Hz tracker sees them:
// at k * 33.3 ms +- 5 ms (the last exactly at the seed's last frame), the 20th dropped.
std::vector<float> at_30hz(const std::vector<float>& tracked, size_t joints, std::mt19937& rng,
                           std::vector<double>* times_ms) {
  std::uniform_real_distribution<double> jitter(-5.0, 5.0);
  const double end = (kSeed - 1) * 40.0;
  std::vector<float> out;
  const size_t stride = joints * 3;
  for (int k = 0;; ++k) {
    double ms = k * (1000.0 / 30) + (k > 0 ? jitter(rng) : 0.0);
    if (ms >= end - 5) ms = end;
    if (k != 20) {
      const int i = std::min(static_cast<int>(ms / 40), kSeed - 2);
      const double a = ms / 40 - i;
      for (size_t c = 0; c < stride; ++c)
        out.push_back(static_cast<float>((1 - a) * tracked[i * stride + c] + a * tracked[(i + 1) * stride + c]));
      times_ms->push_back(ms);
    }
    if (ms == end) return out;
  }
}

// The datasets' y-up mm -> REP 103 metres, turned 90 deg about z and moved 5 m; and back.
void to_moved(float* p) {
  const double x = p[2] / 1000.0, y = p[0] / 1000.0, z = p[1] / 1000.0;
  p[0] = static_cast<float>(-y + 3.0), p[1] = static_cast<float>(x + 4.0), p[2] = static_cast<float>(z);
}
void from_moved(float* p) {
  const double y = -(p[0] - 3.0), x = p[1] - 4.0, z = p[2];
  p[0] = static_cast<float>(y * 1000.0), p[1] = static_cast<float>(z * 1000.0), p[2] = static_cast<float>(x * 1000.0);
}

double mean_distance(const float* a, const float* b, size_t joints) {
  double s = 0;
  for (size_t j = 0; j < joints; ++j) {
    const double dx = a[3 * j] - b[3 * j], dy = a[3 * j + 1] - b[3 * j + 1], dz = a[3 * j + 2] - b[3 * j + 2];
    s += std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return s / static_cast<double>(joints);
}

// A positions model's frames from raw poses: its joints relative to the root, in the root's
// own frame (raw[0:6] zero before forward kinematics, docs/FORMAT.md).
std::vector<float> model_frames(const Skeleton& sk, const convmotion::Config& cfg, const std::vector<float>& raw,
                                int frames) {
  std::vector<float> out, pose(static_cast<size_t>(sk.raw_dim)), xyz(static_cast<size_t>(sk.joints) * 3);
  for (int f = 0; f < frames; ++f) {
    std::copy(raw.begin() + f * sk.raw_dim, raw.begin() + (f + 1) * sk.raw_dim, pose.begin());
    std::fill(pose.begin(), pose.begin() + 6, 0.f);
    convmotion::forward_kinematics(sk, pose.data(), xyz.data());
    for (const std::string& name : cfg.joints) {
      const int j = convmotion::joint_index(sk, name);
      out.insert(out.end(), xyz.begin() + 3 * j, xyz.begin() + 3 * j + 3);
    }
  }
  return out;
}

// The root's travel a frame over the floor, as TrackerForecaster puts a positions forecast's:
// the least-squares slope of its last 10 positions (seed: frames x joints x 3, root joint 0).
std::array<double, 3> floor_travel(const std::vector<float>& seed, int frames, int joints) {
  constexpr int k = 10;
  std::array<double, 3> travel = {0, 0, 0};
  double den = 0;
  for (int i = 0; i < k; ++i) {
    const double u = i - (k - 1) / 2.0;
    for (int c = 0; c < 3; c += 2) travel[c] += u * seed[static_cast<size_t>(frames - k + i) * joints * 3 + c];
    den += u * u;
  }
  for (double& v : travel) v /= den;
  return travel;
}

// A positions forecast (frames x model joints x 3, root frame) as every skeleton joint in the
// world, `size` times the skeleton, where `root` (the seed's last root) stands, moving on at
// `travel` a frame: a joint the
// model does not give is carried by the root (the hips), or sits where its parent is (a zero
// offset) or a sibling with its offset is (Human3.6M's Spine, shoulders, thumbs and ends).
void place_at_root(const Skeleton& sk, double size, const convmotion::Config& cfg, const std::vector<float>& forecast,
                   int frames, const convmotion::RootState& root, const std::array<double, 3>& travel,
                   std::vector<float>& xyz) {
  const int n = sk.joints;
  std::vector<int> model_index(static_cast<size_t>(n), -1), place(static_cast<size_t>(n), -1);
  for (size_t k = 0; k < cfg.joints.size(); ++k)
    model_index[static_cast<size_t>(convmotion::joint_index(sk, cfg.joints[k]))] = static_cast<int>(k);
  const auto same_offset = [&](int a, int b) {
    return std::equal(sk.offset.begin() + 3 * a, sk.offset.begin() + 3 * a + 3, sk.offset.begin() + 3 * b);
  };
  for (int j = 1; j < n; ++j) {
    const int q = sk.parents[j];
    if (model_index[j] >= 0 || q == 0) continue;
    place[j] = q;
    for (int k = 1; k < n; ++k)
      if (k != j && sk.parents[k] == q && model_index[k] >= 0 && same_offset(j, k)) place[j] = k;
  }
  std::vector<double> p(static_cast<size_t>(n) * 3);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < n; ++j)
      for (int c = 0; c < 3; ++c)
        p[3 * j + c] = model_index[j] >= 0 ? size * forecast[(f * cfg.joints.size() + model_index[j]) * 3 + c]
                       : j == 0            ? 0.0
                       : place[j] < 0      ? size * sk.offset_mm * sk.offset[3 * j + c]  // carried by the root
                                           : p[3 * place[j] + c];
    for (int j = 0; j < n; ++j)
      for (int c = 0; c < 3; ++c) {
        double v = root.translation[c] + (f + 1) * travel[c];
        for (int r = 0; r < 3; ++r) v += p[3 * j + r] * root.rotation[3 * r + c];
        xyz[(static_cast<size_t>(f) * n + j) * 3 + c] = static_cast<float>(v);
      }
  }
}

// One window's error and reference at the reported horizons (frames x joints x 3 each).
void record(std::vector<std::array<double, 6>>& per_window, const std::vector<float>& future,
            const std::vector<float>& reference, const std::vector<float>& truth, size_t joints) {
  std::array<double, 6> w{};
  for (int k = 0; k < 3; ++k) {
    const size_t at = static_cast<size_t>(kReport[k]) * joints * 3;
    w[static_cast<size_t>(k)] = mean_distance(future.data() + at, truth.data() + at, joints);
    w[static_cast<size_t>(3 + k)] = mean_distance(reference.data() + at, truth.data() + at, joints);
  }
  per_window.push_back(w);
}

// The 95 % percentile interval of each horizon's ratio (summed error over summed reference)
// over 2,000 resamplings of the windows with replacement (paired: a window's error and
// reference together), a fixed seed: how far the ratio could move on other windows like these.
std::array<std::pair<double, double>, 3> ratio_intervals(const std::vector<std::array<double, 6>>& per_window) {
  constexpr int kResamples = 2000;
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> pick(0, per_window.size() - 1);
  std::array<std::vector<double>, 3> ratios;
  for (int b = 0; b < kResamples; ++b) {
    std::array<double, 6> sum{};
    for (size_t i = 0; i < per_window.size(); ++i) {
      const std::array<double, 6>& w = per_window[pick(rng)];
      for (size_t k = 0; k < 6; ++k) sum[k] += w[k];
    }
    for (size_t k = 0; k < 3; ++k) ratios[k].push_back(sum[k] / sum[3 + k]);
  }
  std::array<std::pair<double, double>, 3> out;
  for (size_t k = 0; k < 3; ++k) {
    std::sort(ratios[k].begin(), ratios[k].end());
    out[k] = {ratios[k][kResamples * 25 / 1000], ratios[k][kResamples * 975 / 1000 - 1]};
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data", model_path = "weights/cmu.safetensors", subject = "S5", split = "test", only;
  int windows_per_file = 16;  // CMU: cmu_window_starts per file
  for (int i = 1; i < argc; i += 2) {
    const char* usage =
        "usage: tracker_targets [--data DIR] [--model FILE] [--subject S5] [--split test|train] "
        "[--only ROW] [--windows N]";
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf("%s\n", usage);
      return 0;
    }
    if (i + 1 == argc) {
      std::fprintf(stderr, "tracker_targets: %s needs a value (%s)\n", argv[i], usage);
      return 2;
    }
    if (!std::strcmp(argv[i], "--data"))
      data = argv[i + 1];
    else if (!std::strcmp(argv[i], "--model"))
      model_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--subject"))
      subject = argv[i + 1];
    else if (!std::strcmp(argv[i], "--split"))
      split = argv[i + 1];
    else if (!std::strcmp(argv[i], "--only"))
      only = argv[i + 1];
    else if (!std::strcmp(argv[i], "--windows")) {
      char* end = nullptr;
      windows_per_file = static_cast<int>(std::strtol(argv[i + 1], &end, 10));
      if (*end != '\0' || windows_per_file < 1 || windows_per_file > 64) {
        std::fprintf(stderr, "tracker_targets: --windows must be a whole number from 1 to 64, got %s\n", argv[i + 1]);
        return 2;
      }
    } else {
      std::fprintf(
          stderr,
          "tracker_targets: unknown option %s (options: --data, --model, --subject, --split, --only, --windows)\n",
          argv[i]);
      return 2;
    }
  }
  if (split != "test" && split != "train") {
    std::fprintf(stderr, "tracker_targets: --split must be test or train, got %s\n", split.c_str());
    return 2;
  }
  try {
    const auto model = convmotion::Model::load(model_path);
    const Skeleton& sk = convmotion::skeleton_for_dataset(model->config().dataset);
    const int dim = sk.raw_dim;
    const bool positions = model->config().representation == convmotion::Representation::kPositions;
    const convmotion::PositionsInState prior =
        positions ? convmotion::PositionsInState{} : convmotion::positions_in_state(*model);
    struct Window {
      std::vector<float> seed, truth, reference;
    };
    std::vector<Window> windows;
    convmotion::Forecaster forecaster(model);
    const auto add_window = [&](const float* first) {
      Window w;
      w.seed.assign(first, first + kSeed * dim);
      w.truth.assign(first + kSeed * dim, first + (kSeed + kHorizon) * dim);
      w.reference = positions ? forecaster.forecast(model_frames(sk, model->config(), w.seed, kSeed), 1, kHorizon)
                              : forecaster.forecast(w.seed, 1, kHorizon);
      windows.push_back(std::move(w));
    };
    std::string source;
    if (sk.kind == convmotion::SkeletonKind::kCmu) {
      const bool train = split == "train";
      for (const char* file : train ? std::vector<const char*>(std::begin(kTuneFiles), std::end(kTuneFiles))
                                    : std::vector<const char*>(std::begin(kFiles), std::end(kFiles))) {
        const convmotion::PoseFile f = convmotion::read_pose_file(data + "/cmu_mocap/" + split + "/" + file, dim, 2);
        for (int64_t start : convmotion::eval::cmu_window_starts(f.frames, kSeed + kHorizon, windows_per_file))
          add_window(f.values.data() + start * dim);
      }
      source = std::string(train ? "CMU training windows (for tuning): " : "CMU test windows: ") +
               std::to_string(windows_per_file) + " from each of 10 files";
    } else {  // Human3.6M (S5 unless --subject): the protocol's first 2 windows of each action
      int actions = 0;
      for (const std::string& action : convmotion::eval::protocol_actions(convmotion::eval::Protocol::kH36m)) {
        const std::string stem = data + "/h36m/" + subject + "/" + action;
        if (!std::ifstream(stem + "_1.txt.gz") || !std::ifstream(stem + "_2.txt.gz")) continue;  // absent here
        ++actions;
        const convmotion::PoseFile a = convmotion::read_pose_file(stem + "_1.txt.gz", dim, 2),
                                   b = convmotion::read_pose_file(stem + "_2.txt.gz", dim, 2);
        const std::vector<convmotion::eval::H36mWindow> drawn = convmotion::eval::h36m_windows(a.frames, b.frames, 2);
        for (const convmotion::eval::H36mWindow& hw : drawn)
          add_window((hw.subaction == 1 ? a : b).values.data() + hw.first_frame * dim);
      }
      source = "Human3.6M " + subject + " windows: the protocol's first 2 of each of the " + std::to_string(actions) +
               " actions with both files";
    }
    const Condition conditions[] = {
        {"h36m17, clean", "h36m17"},
        {"coco17, clean", "coco17"},
        {"every joint of the model's skeleton, clean", "model"},
        {"h36m17, 20 mm noise per coordinate", "h36m17", 20.0},
        {"h36m17, bone lengths x0.9", "h36m17", 0, 0.9},
        {"h36m17, bone lengths x1.1", "h36m17", 0, 1.1},
        {"h36m17, z-up, metres, 90 deg, 5 m away", "h36m17", 0, 1, true},
        {"h36m17, 30 Hz, +-5 ms jitter, one frame dropped", "h36m17", 0, 1, false, true},
        {"h36m17, all at once: 20 mm noise, x1.1, z-up metres 5 m away, 30 Hz jitter and a drop", "h36m17", 20.0, 1.1,
         true, true},
        {"h36m17, warm start: 10 frames after a reset", "h36m17", 0, 1, false, false, true},
        {"(cause) true angles, the rotations h36m17 does not show at the training mean", "h36m17", 0, 1, false, false,
         false, true},
        {"(bound) the same, those rotations at their mean given the true shown ones (the file's pose covariance)",
         "h36m17", 0, 1, false, false, false, true, true},
    };
    PoseCovariance covariance;
    std::printf("%s: %zu; %s model %s\n\n", source.c_str(), windows.size(), positions ? "positions" : "angles",
                model_path.c_str());
    std::printf(
        "| what the tracker sends | ratio at 80 / 400 / 1000 ms | its 95 %% interval (windows resampled) | MPJPE mm "
        "(reference) | frames refused |\n");
    std::printf("|---|---|---|---|---|\n");
    for (const Condition& c : conditions) {
      if (std::string(c.name).find(only) == std::string::npos) continue;
      if (positions && c.unseen_at_mean) continue;  // a positions model has no rotations to hold
      if (c.unseen_conditional && model->pose_covariance().empty()) continue;  // the file has no pose prior
      if (c.unseen_conditional && covariance.mean.size() == 0) covariance = model_pose_covariance(*model, dim);
      const JointSet set = std::string(c.set) == "model" ? convmotion::model_joint_subset(sk, sk.joint_names)
                                                         : convmotion::joint_set(c.set);
      const std::vector<convmotion::ResolvedJoint> r = convmotion::resolve_joint_set(sk, set);
      // Joints whose rotation moves one of the set's (not attached) landmarks: their ancestors.
      std::vector<char> shown(static_cast<size_t>(sk.joints), 0);
      for (const convmotion::ResolvedJoint& rj : r)
        for (const auto& jw : rj.weights)
          for (int z = rj.attached ? -1 : sk.parents[jw.first]; z >= 0; z = sk.parents[z])
            shown[static_cast<size_t>(z)] = 1;
      Skeleton person = sk;
      person.offset_mm *= c.size;
      std::mt19937 rng(7);
      std::normal_distribution<double> noise(0.0, c.noise_mm > 0 ? c.noise_mm : 1.0);
      std::vector<std::array<double, 6>> per_window;  // this row's error and reference at the 3 horizons
      int refused = 0, pushes = 0;
      for (const Window& w : windows) {
        std::vector<float> seed_xyz(static_cast<size_t>(kSeed) * 3 * sk.joints), truth_xyz(kHorizon * 3 * sk.joints),
            ref_xyz(kHorizon * 3 * sk.joints);
        // A delta root (Human3.6M) continues from the seed's last frame, truth and reference alike.
        convmotion::RootState after_seed;
        convmotion::world_positions(person, w.seed.data(), kSeed, 40, seed_xyz.data(), &after_seed);
        convmotion::RootState for_truth = after_seed, for_reference = after_seed;
        convmotion::world_positions(person, w.truth.data(), kHorizon, 40, truth_xyz.data(), &for_truth);
        if (positions)
          place_at_root(sk, c.size, model->config(), w.reference, kHorizon, after_seed,
                        floor_travel(seed_xyz, kSeed, sk.joints), ref_xyz);
        else
          convmotion::world_positions(person, w.reference.data(), kHorizon, 40, ref_xyz.data(), &for_reference);
        const std::vector<float> truth = convmotion::testing::tracker_view(sk, set, truth_xyz, kHorizon),
                                 reference = convmotion::testing::tracker_view(sk, set, ref_xyz, kHorizon);
        if (c.unseen_at_mean) {  // an angle model's seed with the unshown rotations at the prior's mean
          std::vector<float> seed = w.seed, future_xyz(kHorizon * 3 * sk.joints);
          for (int f = 0; f < kSeed; ++f)
            for (int d = 6; d < dim; ++d)
              if (!shown[static_cast<size_t>(d / 3 - 1)])
                seed[static_cast<size_t>(f * dim + d)] = prior.prior_mean[static_cast<size_t>(d)];
          if (c.unseen_conditional) {
            seed = w.seed;
            fill_unshown_conditionally(covariance, shown, dim, kSeed, seed);
          }
          const std::vector<float> raw = forecaster.forecast(seed, 1, kHorizon);
          convmotion::RootState for_future = after_seed;
          convmotion::world_positions(person, raw.data(), kHorizon, 40, future_xyz.data(), &for_future);
          const std::vector<float> future = convmotion::testing::tracker_view(sk, set, future_xyz, kHorizon);
          record(per_window, future, reference, truth, r.size());
          continue;
        }
        std::vector<float> tracked = convmotion::testing::tracker_view(sk, set, seed_xyz, kSeed);
        std::vector<double> times_ms;
        if (c.hz30) tracked = at_30hz(tracked, r.size(), rng, &times_ms);
        if (c.noise_mm > 0)
          for (float& v : tracked) v = static_cast<float>(v + noise(rng));
        if (c.moved)
          for (size_t i = 0; i < tracked.size(); i += 3) to_moved(&tracked[i]);
        convmotion::TrackerForecaster t(model, set,
                                        {c.moved ? convmotion::Units::kMetres : convmotion::Units::kMillimetres,
                                         c.moved ? convmotion::Up::kZ : convmotion::Up::kY});
        const int given = static_cast<int>(tracked.size() / (r.size() * 3));
        for (int f = c.warm ? given - convmotion::TrackerForecaster::kWarmFrames : 0; f < given; ++f) {
          ++pushes;
          try {
            const float* frame = tracked.data() + static_cast<size_t>(f) * r.size() * 3;
            if (c.hz30)
              t.push(std::chrono::duration<double>(times_ms[static_cast<size_t>(f)] / 1000), frame);
            else
              t.push(frame);
          } catch (const convmotion::Error&) {
            ++refused;
          }
        }
        std::vector<float> future = t.forecast(kHorizon);
        if (c.moved)
          for (size_t i = 0; i < future.size(); i += 3) from_moved(&future[i]);
        record(per_window, future, reference, truth, r.size());
      }
      double err[3] = {0, 0, 0}, ref[3] = {0, 0, 0};  // summed over the windows, in order
      for (const std::array<double, 6>& w : per_window)
        for (size_t k = 0; k < 3; ++k) {
          err[k] += w[k];
          ref[k] += w[3 + k];
        }
      const std::array<std::pair<double, double>, 3> ci = ratio_intervals(per_window);
      std::printf(
          "| %s | %.2f / %.2f / %.2f | %.2f-%.2f / %.2f-%.2f / %.2f-%.2f | %.1f / %.1f / %.1f (%.1f / %.1f / %.1f) | "
          "%d "
          "of %d |\n",
          c.name, err[0] / ref[0], err[1] / ref[1], err[2] / ref[2], ci[0].first, ci[0].second, ci[1].first,
          ci[1].second, ci[2].first, ci[2].second, err[0] / windows.size(), err[1] / windows.size(),
          err[2] / windows.size(), ref[0] / windows.size(), ref[1] / windows.size(), ref[2] / windows.size(), refused,
          pushes);
      std::fflush(stdout);
    }
  } catch (const convmotion::Error& e) {
    std::fprintf(stderr, "tracker_targets: %s\n", e.what());
    return 1;
  }
  return 0;
}
