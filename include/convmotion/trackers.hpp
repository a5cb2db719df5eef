// Forecasts from what real trackers send: a tracker's own joint set (a named one, a subset of
// the model's joints, or a user's map in JSON), its units and up axis, missing joints and
// per-joint confidence, fitted to the model's skeleton in the least-squares sense with the
// model's prior (its training poses' covariance where the file carries one, as the shipped
// CMU model does: what the joints leave open goes where the training poses put it given the
// rest), and the forecast given back in the tracker's joints, frame and units.
//
//   auto model = convmotion::Model::load("cmu.safetensors");
//   convmotion::TrackerForecaster t(model, convmotion::joint_set("h36m17"),
//                                   {convmotion::Units::kMetres, convmotion::Up::kZ});
//   for (each tracker frame, frame_ms apart) t.push(xyz, confidence);  // NaN or 0: missing
//   if (t.ready()) std::vector<float> future = t.forecast(25);         // 25 x 17 x 3, metres, z-up
//
// docs/API.md ("Tracker joint sets") lists every built-in set and where each of its joints
// sits on the model's skeleton.
//
// With a positions model (Config::representation == kPositions) nothing is fitted: each frame
// is put in the pelvis's own frame (a rigid fit of the training mean's pelvis and lower torso,
// the model's frames being root-relative with the root's rotation removed), the model's joints
// the tracker does not give are carried rigidly by the segment above them, a noisy tracker's
// frames are smoothed over time at the noise measured in them (a clean one's are not), and
// the forecast is put back at the last frame's pelvis, moved on over the floor at its recent
// velocity (docs/API.md, "With a positions model"). Everything below holds for it, except where a
// comment says "positions model".
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "convmotion/convmotion.hpp"
#include "convmotion/export.h"
#include "convmotion/kinematics.hpp"

namespace convmotion {

// A tracker's joints, in the order it sends them, each placed on the model's skeleton by a
// landmark: a joint, a weighted mean of joints (a pelvis centre, a point along a bone), or a
// point carried rigidly by one joint (a nose on the head, a heel on the foot) whose offset is
// learned from the data and which does not take part in the fit.
struct JointSet {
  std::string name;
  std::vector<std::string> joints;
  // Per joint, its landmark: a name of kLandmarks below, a model joint's name, or
  // "attach:<landmark or joint>" for a rigidly carried point.
  std::vector<std::string> landmarks;
};

// Built-in sets: "h36m17" (the 17 joints of 3-D pose estimators trained on Human3.6M),
// "coco17" (COCO keypoints lifted to 3-D), "blazepose33" (MediaPipe BlazePose world
// landmarks), "azure_kinect32", "kinect_v2_25"; or the path of a JSON file (a name ending in
// .json): {"name": "...", "joints": [["tracker joint", "landmark"], ...]}. Throws Error
// naming an unknown set (and the known ones), or the file, and the entry, that is wrong.
CONVMOTION_API JointSet joint_set(const std::string& name_or_json_path);
// The built-in sets' names, in the order above.
CONVMOTION_API const std::vector<std::string>& joint_set_names();
// A subset of the model skeleton's own joints, by name (positions_csv_header's names).
CONVMOTION_API JointSet model_joint_subset(const Skeleton& skeleton, const std::vector<std::string>& joints);
// The landmark names a set may use (skeleton-independent): "pelvis", "l_hip", ...
CONVMOTION_API const std::vector<std::string>& landmark_names();

enum class Units { kMillimetres, kMetres };
// kY: the datasets' axes (x the person's left at rest, y up, z forward); kZ: ROS REP 103
// (x forward, y left, z up).
enum class Up { kY, kZ };
struct TrackerFrame {
  Units units = Units::kMillimetres;
  Up up = Up::kY;
};

// What solving one tracker frame found.
struct TrackerFit {
  int given = 0;  // joints that took part (finite, confidence > 0, not attached)
  // Weighted RMS distance between the given joints and the fitted pose. Positions model: between
  // the given pelvis and torso points and the training mean's, placed by the pelvis's frame.
  double rms_mm = 0;
  double scale = 1;  // the person's size estimate so far (bone lengths / the skeleton's)
  // Plausibility, reported and never refused. Tracker joints one bone apart (a thigh, a
  // forearm) more than 30 % off the person's length for that bone, as "LHip-LKnee":
  std::vector<std::string> bones_off;
  // The frame sat much nearer the previous fit with its left and right joints exchanged (a
  // tracker's identity swap): it was fitted exchanged back.
  bool left_right_swapped = false;
};

using Milliseconds = std::chrono::duration<double, std::milli>;

// What a timed push did: grid frames fitted (0 when the frame fell before the next grid
// time), whether a gap reset the frames first, and the last grid frame's fit.
struct TimedFit {
  int frames = 0;
  bool reset = false;
  TrackerFit last;
};

// Tracker frames, one per model frame (config().frame_ms apart) or timed at any rate, fitted
// to the model's raw poses; forecasts in the tracker's joint set, frame and units, with the
// person's own bone lengths. The person may stand anywhere, facing any way: the model sees
// the seed with its heading and position as in the training data, and the forecast is put
// back, so a rigid motion of the input about the vertical moves the forecast with it.
class CONVMOTION_API TrackerForecaster {
 public:
  TrackerForecaster(std::shared_ptr<const Model> model, JointSet set, TrackerFrame frame = {});
  ~TrackerForecaster();
  TrackerForecaster(TrackerForecaster&&) noexcept;
  TrackerForecaster& operator=(TrackerForecaster&&) noexcept;

  // xyz: joints x 3 in the tracker's units and axes; a NaN coordinate marks a missing joint.
  // confidence: nullptr, or joints weights >= 0 (0: missing). Throws Error, and adds nothing,
  // for an infinite value, a negative or non-finite confidence, fewer given joints than the
  // root and one limb need, or a body whose size says the units are not the ones named.
  TrackerFit push(const float* xyz, const float* confidence = nullptr);

  // A frame at the tracker's own time, in any std::chrono duration of the caller's clock, at
  // any rate: resampled onto the model's grid (frame_ms apart from the first frame's time),
  // each joint linearly between the frames around a grid time (a joint missing in one of
  // them: the nearer frame's, or missing). A time not after the previous frame's, or an
  // interval under 0.5 ms (seconds counted as milliseconds?), is an Error that adds nothing;
  // a gap over max_gap() resets the frames first (TimedFit::reset). Two intervals in a row
  // over kSlowestIntervalMs are an Error too (microseconds or nanoseconds counted as seconds?):
  // no tracker is that slow, and a stream reset at every frame would never forecast.
  template <class Rep, class Period>
  TimedFit push(std::chrono::duration<Rep, Period> time, const float* xyz, const float* confidence = nullptr) {
    return push_at(std::chrono::duration_cast<Milliseconds>(time), xyz, confidence);
  }
  TimedFit push_at(Milliseconds time, const float* xyz, const float* confidence = nullptr);
  static constexpr double kSlowestIntervalMs = 10000;
  void set_max_gap(Milliseconds gap);  // default 200 ms
  Milliseconds max_gap() const;
  // The caller's time of a forecast's first frame (its frames follow frame_ms apart); for
  // untimed pushes, counted from 0 at the first frame.
  Milliseconds next_frame_time() const;

  // Grid frames fitted since construction or reset(): ready at kWarmFrames. Until seed_length,
  // the forecast is warming(): its seed is the frames so far, the start padded with the
  // first (docs/API.md measures what that costs).
  static constexpr int kWarmFrames = 10;
  bool ready() const;
  bool warming() const;
  // Forgets the frames (after a long gap); keeps what was learnt of the person (size, the
  // attached points). A new person wants a new TrackerForecaster.
  void reset();
  int64_t frames_pushed() const;
  // horizon x joints x 3: the forecast frames after the last pushed one, frame_ms apart.
  // Once the seed is full and a first forecast made, a push and a forecast into the caller's
  // buffer allocate nothing (nor does a push that flags no bone as off).
  std::vector<float> forecast(int horizon);
  void forecast(int horizon, float* out);  // out: horizon x joints x 3
  // The seed as the model reads it: seed_length raw poses, oldest first (the start padded
  // while warming), turned and moved into the training data's heading and position. Positions
  // model: seed_length of its frames (root-relative positions at the training data's size).
  std::vector<float> solved_seed() const;
  // The last `frames` grid frames' fits (at most seed_length + 1), oldest first, as the model's
  // raw poses in the datasets' axes and millimetres, the world the tracker's frame maps to
  // (not turned: motionpred convert --joints). The person's size is not in a raw pose.
  // Positions model: its frames as solved_seed's, not padded, and before the smoothing over
  // time (for clean input, none: the same).
  std::vector<float> fitted_raw(int frames) const;
  const JointSet& joint_set() const;
  double scale() const;  // the person's size estimate (1: the skeleton's)

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace convmotion
