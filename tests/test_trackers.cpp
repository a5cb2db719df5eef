// Forecasts from what real trackers send (TrackerForecaster): joint sets mapped onto the
// model's skeleton, missing joints, noise and another person's size fitted, units and up
// axes, and a forecast that follows the caller's rigid motion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>

#include "convmotion/convmotion.h"
#include "convmotion/convmotion.hpp"
#include "convmotion/kinematics.hpp"
#include "convmotion/trackers.hpp"
#include "counting_allocator.hpp"
#include "kinematics/joint_sets.hpp"
#include "kinematics/rotations.hpp"
#include "testing.hpp"
#include "tracker_stream.hpp"

namespace convmotion {
namespace {

const std::string kRepo = std::string(CONVMOTION_FIXTURES_DIR) + "/../..";

std::shared_ptr<const Model> cmu() {
  static const std::shared_ptr<const Model> m = Model::load(kRepo + "/weights/cmu.safetensors");
  return m;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// The walking sample's world positions (mm, y-up), every 2nd row: frames x 38 x 3.
std::vector<float> walking_positions(int* frames) {
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  const PoseFile f = read_pose_file(kRepo + "/data/samples/walking_1.txt", sk.raw_dim, 2);
  std::vector<float> xyz(static_cast<size_t>(f.frames) * 3 * sk.joints);
  world_positions(sk, f.values.data(), f.frames, 40, xyz.data());
  *frames = f.frames;
  return xyz;
}

// A tracker's view of the walking sample's positions (frames x set's joints x 3).
std::vector<float> walking_seen_by(const JointSet& set, int* frames) {
  const std::vector<float> xyz = walking_positions(frames);
  return testing::tracker_view(skeleton(SkeletonKind::kCmu), set, xyz, *frames);
}

// Tracker frames [first, first + count) pushed into a fresh forecaster.
TrackerForecaster pushed(const JointSet& set, const std::vector<float>& frames, int first, int count,
                         TrackerFrame frame = {}) {
  TrackerForecaster t(cmu(), set, frame);
  const size_t stride = set.joints.size() * 3;
  for (int f = first; f < first + count; ++f) t.push(frames.data() + f * stride);
  return t;
}

TEST(JointSets, EveryBuiltinSetResolvesOnBothSkeletons) {
  EXPECT_EQ(joint_set_names(),
            (std::vector<std::string>{"h36m17", "coco17", "blazepose33", "azure_kinect32", "kinect_v2_25"}));
  for (const std::string& name : joint_set_names()) {
    const JointSet set = joint_set(name);
    for (SkeletonKind kind : {SkeletonKind::kCmu, SkeletonKind::kH36m}) {
      const std::vector<ResolvedJoint> r = resolve_joint_set(skeleton(kind), set);
      EXPECT_EQ(r.size(), set.joints.size()) << name;
    }
  }
  EXPECT_EQ(joint_set("h36m17").joints.size(), 17u);
  EXPECT_EQ(joint_set("coco17").joints.size(), 17u);
  EXPECT_EQ(joint_set("blazepose33").joints.size(), 33u);
  EXPECT_EQ(joint_set("azure_kinect32").joints.size(), 32u);
  EXPECT_EQ(joint_set("kinect_v2_25").joints.size(), 25u);
}

TEST(JointSets, UnknownSetsAndLandmarksAreNamed) {
  EXPECT_NE(error_of([] { joint_set("openpose25"); }).find("\"openpose25\" is not known (known: h36m17"),
            std::string::npos);
  JointSet bad{"mine", {"a", "b"}, {"pelvis", "l_elbw"}};
  EXPECT_NE(error_of([&] {
              resolve_joint_set(skeleton(SkeletonKind::kCmu), bad);
            }).find("joint set \"mine\", joint \"b\": landmark \"l_elbw\""),
            std::string::npos);
  JointSet twice{"mine", {"a", "a"}, {"pelvis", "l_elbow"}};
  EXPECT_NE(error_of([&] { resolve_joint_set(skeleton(SkeletonKind::kCmu), twice); }).find("named twice"),
            std::string::npos);
}

TEST(JointSets, AUserMapFromJson) {
  const std::string path = ::testing::TempDir() + "/my_tracker.json";
  {
    FILE* f = std::fopen(path.c_str(), "w");
    std::fputs(R"({"name": "mine", "joints": [["hips", "pelvis"], ["lk", "ltibia"], ["nose", "attach:head"]]})", f);
    std::fclose(f);
  }
  const JointSet set = joint_set(path);
  EXPECT_EQ(set.name, "mine");
  const std::vector<ResolvedJoint> r = resolve_joint_set(skeleton(SkeletonKind::kCmu), set);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[1].weights.front().first, joint_index(skeleton(SkeletonKind::kCmu), "ltibia"));
  EXPECT_TRUE(r[2].attached);
}

TEST(Rotations, LogMapInvertsRodriguesAndSlerpEndsAtItsInputs) {
  const float r[3] = {0.3f, -1.2f, 2.5f};
  double R[9];
  expmap_to_rotation(r, R);
  Mat3 row;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) row(i, j) = R[3 * i + j];
  float back[3];
  rotation_to_expmap(row, r, back);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(back[c], r[c], 1e-5);
  const float b[3] = {0.1f, 0.2f, -0.4f};
  float s0[3], s1[3];
  slerp_expmap(r, b, 0.0, s0);
  slerp_expmap(r, b, 1.0, s1);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(s0[c], r[c], 1e-5);
    EXPECT_NEAR(s1[c], b[c], 1e-5);
  }
}

TEST(TrackerForecaster, CleanModelJointsFitWithinAFewMillimetres) {
  int frames = 0;
  const std::vector<float> xyz = walking_positions(&frames);
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  const JointSet all = model_joint_subset(sk, sk.joint_names);
  TrackerForecaster t(cmu(), all);
  double worst = 0;
  for (int f = 0; f < 60; ++f) worst = std::max(worst, t.push(xyz.data() + f * 3 * sk.joints).rms_mm);
  EXPECT_LT(worst, 15.0);
  EXPECT_NEAR(t.scale(), 1.0, 0.02);
}

// The seed the model reads is the fits smoothed over time where the fit measures noise, and
// the fits themselves where it does not: the joints' rotations (dims 6 on, not turned) of
// solved_seed against fitted_raw's, their roughness the squared second differences.
TEST(TrackerForecaster, NoisyFitsAreSmoothedOverTimeCleanOnesAreNot) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> clean = walking_seen_by(set, &frames);
  std::vector<float> noisy = clean;
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.f, 20.f);
  for (float& v : noisy) v += noise(rng);
  const int dim = skeleton(SkeletonKind::kCmu).raw_dim, seed = cmu()->config().seed_length;
  const auto roughness = [&](const std::vector<float>& raw) {
    double r = 0;
    for (int f = 1; f + 1 < seed; ++f)
      for (int d = 6; d < dim; ++d) {
        const double a = raw[(f - 1) * dim + d] - 2 * raw[f * dim + d] + raw[(f + 1) * dim + d];
        r += a * a;
      }
    return r;
  };
  const auto rotations = [&](std::vector<float> raw) {
    for (int f = 0; f < seed; ++f) std::fill(raw.begin() + f * dim, raw.begin() + f * dim + 6, 0.f);
    return raw;
  };
  TrackerForecaster c = pushed(set, clean, 0, seed), n = pushed(set, noisy, 0, seed);
  EXPECT_EQ(rotations(c.solved_seed()), rotations(c.fitted_raw(seed)));
  EXPECT_LT(roughness(n.solved_seed()), 0.5 * roughness(n.fitted_raw(seed)));
}

// The shipped CMU model carries its training poses' covariance (prior.pose_covariance), and
// TrackerForecaster fits 17 joints with it: the rotations they leave open (twists, the
// spine's share of a bend, hands, toes, the head) go where the training poses put them given
// the rest. Its forecasts of the walking sample lie nearer the forecast from the true angles
// than the same weights' without the covariance (the tensor renamed: an ignored extra).
TEST(TrackerForecaster, ThePoseCovarianceBringsSeventeenJointForecastsNearerTheTrueAngles) {
  ASSERT_FALSE(cmu()->pose_covariance().empty());
  std::string bytes = testing::read_text(kRepo + "/weights/cmu.safetensors");
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  std::string header = bytes.substr(8, n);
  const size_t at = header.find("\"prior.pose_covariance\"");
  ASSERT_NE(at, std::string::npos);
  header.replace(at, 23, "\"prior.not_read_here__\"");  // same length: offsets unchanged
  testing::TempDir dir;
  testing::write_text(dir.path("diagonal.safetensors"), bytes.substr(0, 8) + header + bytes.substr(8 + n));
  const auto diagonal = Model::load(dir.path("diagonal.safetensors"));
  ASSERT_TRUE(diagonal->pose_covariance().empty());

  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  const JointSet set = joint_set("h36m17");
  int frames = 0;
  const std::vector<float> tracked = walking_seen_by(set, &frames);
  const PoseFile truth = read_pose_file(kRepo + "/data/samples/walking_1.txt", sk.raw_dim, 2);
  Forecaster from_angles(cmu());
  double with = 0, without = 0;
  for (int first = 0; first + 75 <= frames; first += 25) {
    std::vector<float> raw(25 * static_cast<size_t>(sk.raw_dim));
    from_angles.forecast(truth.values.data() + first * sk.raw_dim, 1, 25, raw.data());
    std::vector<float> xyz(25 * 3 * static_cast<size_t>(sk.joints));
    world_positions(sk, raw.data(), 25, 40, xyz.data());
    const std::vector<float> reference = testing::tracker_view(sk, set, xyz, 25);
    for (const auto& model : {cmu(), diagonal}) {
      TrackerForecaster t(model, set);
      for (int f = first; f < first + 50; ++f) t.push(tracked.data() + f * 17 * 3);
      const std::vector<float> future = t.forecast(25);
      double e = 0;
      for (size_t k = 0; k < future.size(); k += 3)
        e += std::hypot(future[k] - reference[k], future[k + 1] - reference[k + 1], future[k + 2] - reference[k + 2]);
      (model == diagonal ? without : with) += e;
    }
  }
  EXPECT_LT(with, 0.9 * without) << with << " against " << without;
}

TEST(TrackerForecaster, MissingJointsAreSolvedFromTheRest) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  std::vector<float> tracked = walking_seen_by(set, &frames);
  for (int f = 0; f < frames; f += 3) tracked[(f * 17 + 13) * 3] = NAN;  // LWrist lost every third frame
  TrackerForecaster t = pushed(set, tracked, 0, 50);
  ASSERT_TRUE(t.ready());
  const std::vector<float> future = t.forecast(10);
  ASSERT_EQ(future.size(), 10u * 17 * 3);
  for (float v : future) ASSERT_TRUE(std::isfinite(v));
}

TEST(TrackerForecaster, APersonTenPercentSmallerIsMeasuredAndForecastAtTheirSize) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  std::vector<float> tracked = walking_seen_by(set, &frames);
  // Shrink about the pelvis of each frame: bones 0.9 times the skeleton's.
  for (int f = 0; f < frames; ++f)
    for (int j = 1; j < 17; ++j)
      for (int c = 0; c < 3; ++c) {
        float& v = tracked[(f * 17 + j) * 3 + c];
        v = tracked[(f * 17) * 3 + c] + 0.9f * (v - tracked[(f * 17) * 3 + c]);
      }
  TrackerForecaster t = pushed(set, tracked, 0, 50);
  EXPECT_NEAR(t.scale(), 0.9, 0.01);
  const std::vector<float> future = t.forecast(1);
  // The forecast's thigh (LHip -> LKnee) has the person's length, not the skeleton's.
  const auto len = [](const float* a, const float* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
  };
  const float seen = len(&tracked[(49 * 17 + 4) * 3], &tracked[(49 * 17 + 5) * 3]);
  EXPECT_NEAR(len(&future[4 * 3], &future[5 * 3]), seen, 0.03 * seen);
}

// Rotating the input about the vertical and moving it rotates and moves the forecast.
TEST(TrackerForecaster, ForecastFollowsTheCallersRigidMotionZUpMetres) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> base = walking_seen_by(set, &frames);
  const double none[3] = {0, 0, 0}, moved[3] = {3.0, -4.0, 0.5};
  const double yaw = 2.1;
  const TrackerFrame frame{Units::kMetres, Up::kZ};
  TrackerForecaster a = pushed(set, testing::rep103_metres(base, 0, none), 0, 50, frame);
  TrackerForecaster b = pushed(set, testing::rep103_metres(base, yaw, moved), 0, 50, frame);
  const std::vector<float> fa = a.forecast(25), fb = b.forecast(25);
  const double worst = testing::rigid_motion_mismatch(fa, fb, yaw, moved);
  EXPECT_LT(worst * 1000.0, 1e-3) << "mm";
  std::printf("rigid motion: worst %g mm\n", worst * 1000.0);
  // And the same motion in the datasets' own frame and units forecasts the same.
  TrackerForecaster c = pushed(set, base, 0, 50);
  const std::vector<float> fc = c.forecast(25);
  double off = 0;
  for (size_t i = 0; i < fa.size(); i += 3)
    off = std::max({off, std::abs(fa[i] * 1000.0 - fc[i + 2]), std::abs(fa[i + 1] * 1000.0 - fc[i]),
                    std::abs(fa[i + 2] * 1000.0 - fc[i + 1])});
  EXPECT_LT(off, 0.05) << "mm";
}

TEST(TrackerForecaster, WhatNoFitCanMeanIsAnErrorThatAddsNothing) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  std::vector<float> tracked = walking_seen_by(set, &frames);
  TrackerForecaster t(cmu(), set);
  std::vector<float> frame(tracked.begin(), tracked.begin() + 17 * 3);
  frame[5 * 3 + 1] = INFINITY;
  EXPECT_NE(error_of([&] { t.push(frame.data()); }).find("joint \"LKnee\" (5): value inf is not finite"),
            std::string::npos);
  std::vector<float> few(17 * 3, NAN);
  for (int k = 0; k < 9; ++k) few[k] = frame[k];
  EXPECT_NE(error_of([&] { t.push(few.data()); }).find("3 of 17 joints of \"h36m17\" given"), std::string::npos);
  std::vector<float> metres(tracked.begin(), tracked.begin() + 17 * 3);
  for (float& v : metres) v /= 1000.f;
  EXPECT_NE(error_of([&] { t.push(metres.data()); }).find("positions in metres read as millimetres"),
            std::string::npos);
  std::vector<float> confidence(17, 1.f);
  confidence[2] = -1.f;
  EXPECT_NE(error_of([&] { t.push(tracked.data(), confidence.data()); }).find("confidence -1"), std::string::npos);
  EXPECT_EQ(t.frames_pushed(), 0);
}

// The C API's positions solver is the C++ one with the model's prior: the same raw poses.
TEST(CApiPositionsSolver, SolvesAsTheCppSolverWithTheModelsPrior) {
  int frames = 0;
  const std::vector<float> xyz = walking_positions(&frames);
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  const int n = 20;
  std::vector<float> cpp(static_cast<size_t>(n) * sk.raw_dim), c(cpp.size());
  PositionsInState st = positions_in_state(*cmu());
  raw_from_positions(sk, xyz.data(), n, 40.0, cpp.data(), nullptr, &st);
  convmotion_model* model = nullptr;
  ASSERT_EQ(convmotion_model_load((kRepo + "/weights/cmu.safetensors").c_str(), &model), CONVMOTION_OK);
  convmotion_positions_solver* solver = nullptr;
  ASSERT_EQ(convmotion_positions_solver_create(model, &solver), CONVMOTION_OK);
  ASSERT_EQ(convmotion_positions_solver_solve(solver, xyz.data(), static_cast<size_t>(n) * 3 * sk.joints, n, 40.0,
                                              c.data(), c.size(), nullptr, 0),
            CONVMOTION_OK);
  convmotion_positions_solver_free(solver);
  convmotion_model_free(model);
  EXPECT_EQ(c, cpp);
}

// A 30 Hz stream with jitter, timed in seconds: resampled onto the 40 ms grid, each grid
// frame where the positions were at that time; the forecast's first frame's time follows.
TEST(TrackerForecasterTime, ThirtyHertzSecondsWithJitterLandOnTheGrid) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> tracked = walking_seen_by(set, &frames);  // 40 ms apart
  TrackerForecaster t(cmu(), set);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.005, 0.005);
  const double start = 100.0;  // seconds, the tracker's clock
  int grid = 0;
  double last_s = 0;
  std::vector<float> frame(17 * 3);
  for (int k = 0; k < 90; ++k) {
    const double ms = k * (1000.0 / 30) + (k > 0 ? 1000 * jitter(rng) : 0.0);
    // The positions at that time, from the 40 ms frames around it.
    const int i = static_cast<int>(ms / 40);
    const double a = ms / 40 - i;
    for (int c = 0; c < 17 * 3; ++c)
      frame[c] = static_cast<float>((1 - a) * tracked[i * 17 * 3 + c] + a * tracked[(i + 1) * 17 * 3 + c]);
    last_s = start + ms / 1000;
    grid += t.push(std::chrono::duration<double>(last_s), frame.data()).frames;
  }
  EXPECT_EQ(grid, t.frames_pushed());
  EXPECT_NEAR(t.next_frame_time().count(), start * 1000 + grid * 40.0, 1e-6);
  EXPECT_FALSE(t.warming());
  EXPECT_NE(error_of([&] {
              t.push(std::chrono::duration<double>(last_s + 0.0002), frame.data());
            }).find("seconds counted as milliseconds?"),
            std::string::npos);
  EXPECT_NE(error_of([&] { t.push(std::chrono::duration<double>(start), frame.data()); }).find("is not after"),
            std::string::npos);
}

TEST(TrackerForecasterTime, AfterAGapItForecastsAgainFromTenFramesFlaggedWarming) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> tracked = walking_seen_by(set, &frames);
  TrackerForecaster t(cmu(), set);
  for (int f = 0; f < 60; ++f) t.push(std::chrono::milliseconds(40 * f), tracked.data() + f * 17 * 3);
  EXPECT_TRUE(t.ready());
  const TimedFit after_gap = t.push(std::chrono::milliseconds(40 * 59 + 500), tracked.data() + 60 * 17 * 3);
  EXPECT_TRUE(after_gap.reset);
  EXPECT_FALSE(t.ready());
  for (int f = 1; f < TrackerForecaster::kWarmFrames; ++f)
    t.push(std::chrono::milliseconds(40 * 59 + 500 + 40 * f), tracked.data() + (60 + f) * 17 * 3);
  EXPECT_TRUE(t.ready());
  EXPECT_TRUE(t.warming());
  for (float v : t.forecast(5)) ASSERT_TRUE(std::isfinite(v));
}

TEST(TrackerPlausibility, ALeftRightSwapIsFlaggedAndFittedBack) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> clean = walking_seen_by(set, &frames);
  std::vector<float> swapped = clean;
  // Frame 49, the seed's last: every left joint's position given as its right's and back.
  const int pairs[][2] = {{1, 4}, {2, 5}, {3, 6}, {11, 14}, {12, 15}, {13, 16}};
  for (const auto& p : pairs)
    for (int c = 0; c < 3; ++c) std::swap(swapped[(49 * 17 + p[0]) * 3 + c], swapped[(49 * 17 + p[1]) * 3 + c]);
  TrackerForecaster a(cmu(), set), b(cmu(), set);
  TrackerFit last;
  for (int f = 0; f < 50; ++f) {
    a.push(clean.data() + f * 17 * 3);
    last = b.push(swapped.data() + f * 17 * 3);
  }
  EXPECT_TRUE(last.left_right_swapped);
  const std::vector<float> fa = a.forecast(10), fb = b.forecast(10);
  double worst = 0;
  for (size_t i = 0; i < fa.size(); ++i) worst = std::max(worst, double(std::abs(fa[i] - fb[i])));
  EXPECT_LT(worst, 1.0) << "mm";
}

TEST(TrackerPlausibility, ABoneFarFromThePersonsLengthIsFlaggedNotRefused) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  std::vector<float> tracked = walking_seen_by(set, &frames);
  TrackerForecaster t(cmu(), set);
  for (int f = 0; f < 20; ++f) EXPECT_TRUE(t.push(tracked.data() + f * 17 * 3).bones_off.empty()) << f;
  // The left wrist (13) half as far again from the elbow (12).
  float* frame = tracked.data() + 20 * 17 * 3;
  for (int c = 0; c < 3; ++c) frame[13 * 3 + c] = frame[12 * 3 + c] + 1.5f * (frame[13 * 3 + c] - frame[12 * 3 + c]);
  const TrackerFit fit = t.push(frame);
  ASSERT_EQ(fit.bones_off.size(), 1u);
  EXPECT_EQ(fit.bones_off[0], "LElbow-LWrist");
}

// The C API's tracker of the h36m17 set (millimetres, y-up) on the CMU model, freed with it;
// c is null where a step failed (convmotion_last_error says why).
struct CApiH36m17Tracker {
  convmotion_model* model = nullptr;
  convmotion_tracker* c = nullptr;
  CApiH36m17Tracker() {
    if (convmotion_model_load((kRepo + "/weights/cmu.safetensors").c_str(), &model) == CONVMOTION_OK &&
        convmotion_tracker_create(model, "h36m17", 0, 0, &c) != CONVMOTION_OK)
      c = nullptr;
  }
  ~CApiH36m17Tracker() {
    convmotion_tracker_free(c);
    convmotion_model_free(model);
  }
  CApiH36m17Tracker(const CApiH36m17Tracker&) = delete;
  CApiH36m17Tracker& operator=(const CApiH36m17Tracker&) = delete;
};

// The C API's tracker is the C++ TrackerForecaster: the same forecast, bit for bit, and the
// same first frame time (seconds there, milliseconds here).
TEST(CApiTracker, ForecastsAsTheCppTrackerForecaster) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> tracked = walking_seen_by(set, &frames);
  TrackerForecaster cpp(cmu(), set);
  const CApiH36m17Tracker tracker;
  ASSERT_NE(tracker.c, nullptr) << convmotion_last_error();
  convmotion_tracker* c = tracker.c;
  EXPECT_EQ(convmotion_tracker_joints(c), 17);
  std::vector<float> out(5 * 17 * 3);
  EXPECT_EQ(convmotion_tracker_forecast(c, 5, out.data(), out.size(), nullptr), CONVMOTION_ERROR_NOT_READY);
  for (int f = 0; f < 55; ++f) {
    const float* xyz = tracked.data() + f * 17 * 3;
    cpp.push(std::chrono::duration<double>(2.0 + 0.04 * f), xyz);
    int grid = -1;
    ASSERT_EQ(convmotion_tracker_push(c, 2.0 + 0.04 * f, xyz, 17 * 3, nullptr, 0, &grid, nullptr), CONVMOTION_OK);
    EXPECT_EQ(grid, 1);
  }
  int warming = -1;
  EXPECT_EQ(convmotion_tracker_ready(c, &warming), 1);
  EXPECT_EQ(warming, 0);
  double first = 0;
  ASSERT_EQ(convmotion_tracker_forecast(c, 5, out.data(), out.size(), &first), CONVMOTION_OK);
  EXPECT_EQ(out, cpp.forecast(5));
  EXPECT_DOUBLE_EQ(first * 1000, cpp.next_frame_time().count());
  std::vector<float> inf_frame(tracked.begin(), tracked.begin() + 17 * 3);
  inf_frame[4] = INFINITY;
  EXPECT_EQ(convmotion_tracker_push(c, 9.0, inf_frame.data(), 17 * 3, nullptr, 0, nullptr, nullptr),
            CONVMOTION_ERROR_FAILED);
  EXPECT_NE(std::string(convmotion_last_error()).find("is not finite"), std::string::npos);
}

// A control loop's tick after warm-up (the seed full, one forecast made): a tracker frame
// pushed at its time, fitted, added to the seed, and a forecast made into the caller's
// buffer. Counted with the counting allocator (malloc too, where no sanitizer replaces it).
TEST(TrackerAllocations, AfterWarmUpATickAllocatesNothing) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  std::vector<float> tracked = walking_seen_by(set, &frames);
  for (int f = 0; f < frames; f += 3) tracked[(f * 17 + 13) * 3] = NAN;  // a joint missing now and then
  TrackerForecaster t(cmu(), set);
  std::vector<float> future(25 * 17 * 3);
  const auto tick = [&](int f) {
    t.push(std::chrono::duration<double>(1.0 + 0.04 * f), tracked.data() + f * 17 * 3);
    t.forecast(25, future.data());
  };
  for (int f = 0; f < 55; ++f) t.push(std::chrono::duration<double>(1.0 + 0.04 * f), tracked.data() + f * 17 * 3);
  tick(55);  // warm-up: the first forecast sizes its buffer
  ASSERT_LT(70, frames);
  const testing::Allocations timed = testing::count_allocations([&] {
    for (int f = 56; f < 70; ++f) tick(f);
  });
  EXPECT_EQ(timed.calls, 0) << timed.total << " bytes; malloc counted: " << testing::counts_malloc();
  // Frames one per model frame (push without a time), the same.
  TrackerForecaster v(cmu(), set);
  for (int f = 0; f < 56; ++f) v.push(tracked.data() + f * 17 * 3);
  v.forecast(25, future.data());
  const testing::Allocations per_frame = testing::count_allocations([&] {
    for (int f = 56; f < 70; ++f) {
      v.push(tracked.data() + f * 17 * 3);
      v.forecast(25, future.data());
    }
  });
  EXPECT_EQ(per_frame.calls, 0) << per_frame.total << " bytes";
  // And the result is the vector overload's, which allocates it: the counter sees that, and
  // (outside sanitizer builds) a malloc of Eigen's.
  EXPECT_EQ(v.forecast(25), (v.forecast(25, future.data()), future));
  EXPECT_EQ(testing::count_allocations([&] { (void)v.forecast(25); }).calls, 1);
  if (testing::counts_malloc()) {
    const testing::Allocations eigen = testing::count_allocations([] {
      Eigen::MatrixXd m(40, 40);
      asm volatile("" : : "g"(m.data()) : "memory");  // kept, not optimised away
    });
    EXPECT_EQ(eigen.calls, 1);
  }
}

// Every model joint (38 for CMU): a Jacobian whose product's packing passes Eigen's stack
// limit, which allocated 6 times a frame before its buffers were kept.
TEST(TrackerAllocations, AfterWarmUpEveryModelJointAllocatesNothing) {
  int frames = 0;
  const std::vector<float> xyz = walking_positions(&frames);
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  TrackerForecaster t(cmu(), model_joint_subset(sk, sk.joint_names));
  const size_t n = 3 * static_cast<size_t>(sk.joints);
  std::vector<float> future(25 * n);
  for (int f = 0; f < 56; ++f) t.push(std::chrono::duration<double>(1.0 + 0.04 * f), xyz.data() + f * n);
  t.forecast(25, future.data());
  ASSERT_LT(70, frames);
  const testing::Allocations a = testing::count_allocations([&] {
    for (int f = 56; f < 70; ++f) {
      t.push(std::chrono::duration<double>(1.0 + 0.04 * f), xyz.data() + f * n);
      t.forecast(25, future.data());
    }
  });
  EXPECT_EQ(a.calls, 0) << a.total << " bytes";
}

TEST(TrackerAllocations, AfterWarmUpACApiTickAllocatesNothing) {
  int frames = 0;
  const std::vector<float> tracked = walking_seen_by(joint_set("h36m17"), &frames);
  const CApiH36m17Tracker tracker;
  ASSERT_NE(tracker.c, nullptr) << convmotion_last_error();
  convmotion_tracker* c = tracker.c;
  std::vector<float> out(25 * 17 * 3);
  int status = CONVMOTION_OK;
  const auto tick = [&](int f) {
    status |=
        convmotion_tracker_push(c, 1.0 + 0.04 * f, tracked.data() + f * 17 * 3, 17 * 3, nullptr, 0, nullptr, nullptr);
    double first = 0;
    if (f >= 55) status |= convmotion_tracker_forecast(c, 25, out.data(), out.size(), &first);
  };
  for (int f = 0; f < 56; ++f) tick(f);
  ASSERT_LT(70, frames);
  const testing::Allocations a = testing::count_allocations([&] {
    for (int f = 56; f < 70; ++f) tick(f);
  });
  EXPECT_EQ(status, CONVMOTION_OK);
  EXPECT_EQ(a.calls, 0) << a.total << " bytes; malloc counted: " << testing::counts_malloc();
}

// A 30 Hz clock in microseconds or nanoseconds given as seconds: one long pause resets the
// frames, the second in a row is an Error naming the unit, and adds nothing; one long pause
// between normal intervals is not.
TEST(TrackerForecasterTime, TwoIntervalsInARowOverTenSecondsNameTheUnit) {
  int frames = 0;
  const JointSet set = joint_set("h36m17");
  const std::vector<float> tracked = walking_seen_by(set, &frames);
  for (const auto& [tick_s, unit] :
       {std::pair<double, std::string>{33333, "microseconds"}, {33333333, "nanoseconds"}}) {
    TrackerForecaster t(cmu(), set);
    t.push(std::chrono::duration<double>(0), tracked.data());
    EXPECT_TRUE(t.push(std::chrono::duration<double>(tick_s), tracked.data() + 51).reset);
    const std::string e = error_of([&] { t.push(std::chrono::duration<double>(2 * tick_s), tracked.data() + 102); });
    EXPECT_NE(e.find("push: two intervals in a row over 10 s (the last " + std::to_string(int64_t(tick_s)) + " s)"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("(" + unit + " counted as seconds?)"), std::string::npos) << e;
    EXPECT_EQ(t.frames_pushed(), 1);
  }
  TrackerForecaster paused(cmu(), set);
  for (int f = 0; f < 5; ++f) paused.push(std::chrono::milliseconds(40 * f), tracked.data() + f * 51);
  EXPECT_TRUE(paused.push(std::chrono::seconds(60), tracked.data() + 5 * 51).reset);
  for (int f = 6; f < 10; ++f) paused.push(std::chrono::milliseconds(60000 + 40 * (f - 5)), tracked.data() + f * 51);
  EXPECT_EQ(paused.frames_pushed(), 5);
}

}  // namespace
}  // namespace convmotion
