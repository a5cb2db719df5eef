// Forward kinematics: raw exp-map poses (the format the models read and write) -> 3D joint
// positions, for the two skeletons of the paper's datasets.
//
//   const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(model->config().dataset);
//   std::vector<float> xyz(sk.joints * 3);
//   convmotion::forward_kinematics(sk, raw_frame, xyz.data());
//
// The skeleton facts (parents, bone offsets, bones to draw) are the authors' visualisation
// data, compiled into the library from data/skeletons.json. forward_kinematics gives positions
// in the skeleton's offset units; world_positions gives millimetres in the world frame, root
// translation included (docs/API.md says how each dataset's units were established). In the
// rest frame (a zero pose) the body stands along +y with the toes pointing +z, so the
// person's left is +x.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "convmotion/convmotion.hpp"  // convmotion::Error, which these functions throw
#include "convmotion/export.h"

namespace convmotion {

enum class SkeletonKind { kCmu, kH36m };
enum class Side { kLeft, kRight, kCentre };

struct Bone {
  int from = 0, to = 0;  // joint indices (H3.6M draws some across coinciding joints: 13 -> 17)
  Side side = Side::kCentre;
};

// How raw[0:6] (root position, root rotation) is to be read.
enum class RootEncoding {
  kAbsolute,  // CMU: the root's position and rotation in the world frame
  // Human3.6M as Martinez et al. prepared it: raw[0:3] is the displacement over one capture
  // frame (root_delta_ms) in the previous frame's root frame, raw[3:6] the rotation relative
  // to the previous frame's (their revert_coordinate_space integrates them).
  kDelta,
};

struct Skeleton {
  SkeletonKind kind = SkeletonKind::kCmu;
  std::string name;           // "cmu" or "h36m"
  int joints = 0;             // 38 (CMU) or 32 (H3.6M)
  int raw_dim = 0;            // 3 + 3 * joints: root position, then one exp-map per joint
  std::vector<int> parents;   // parents[i] < i; -1 for the root (joint 0)
  std::vector<float> offset;  // joints x 3: joint i's bone vector in its parent's frame
  std::vector<Bone> bones;    // the bones to draw (the authors' figure choice)
  std::vector<Side> side;     // per joint: which side of the body it belongs to
  // Per joint, unique: CMU's ASF bone names (an end site: <bone>_end), Human3.6M's skeleton
  // names (its repeated "Site" ends: <parent>_Site).
  std::vector<std::string> joint_names;
  double offset_mm = 1.0;  // millimetres per unit of `offset`
  double root_mm = 1.0;    // millimetres per unit of raw[0:3]
  RootEncoding root_encoding = RootEncoding::kAbsolute;
  int root_delta_ms = 0;  // kDelta: the capture interval the displacements are measured over
};

// Index of the joint called `name` (exact, case-sensitive); throws Error naming the skeleton
// and the unknown name (and a joint whose name differs only in case, if there is one).
CONVMOTION_API int joint_index(const Skeleton& skeleton, const std::string& name);
// "<joint>.x,<joint>.y,<joint>.z,..." for every joint in order, no newline: the header row of
// a positions CSV.
CONVMOTION_API std::string positions_csv_header(const Skeleton& skeleton);

// Built once, on first use, from the embedded data; safe to call from any thread.
CONVMOTION_API const Skeleton& skeleton(SkeletonKind kind);
// The skeleton of a model config's `dataset` ("cmu", "h36m"; case-insensitive, "h3.6m" and
// "human3.6m" accepted too), or nullptr when the name is not one of them.
CONVMOTION_API const Skeleton* find_skeleton(const std::string& dataset);
// As find_skeleton, but throws Error naming the dataset and the known names.
CONVMOTION_API const Skeleton& skeleton_for_dataset(const std::string& dataset);

// Whether raw[0:3], the root position, is added to every joint. The default leaves it out:
// in the CMU files it is not in the bone offsets' units (walking_1.txt's hips travel ~68
// units in 7 s; the feet rest ~1140 units below the hips), so adding it mixes scales.
enum class RootPosition { kIgnore, kApply };

// raw_pose: skeleton.raw_dim floats. xyz: skeleton.joints x 3 floats, written.
// Row vectors, as the authors' code: root R_0 = rot(raw[3:6]), p_0 = offset_0 (+ raw[0:3]);
// joint i with parent q: p_i = offset_i R_q + p_q, R_i = rot(raw[3+3i : 6+3i]) R_q, where rot
// is the exp-map -> rotation of docs/EVALUATION.md (Rodrigues). Allocates nothing. Throws Error
// for a skeleton of more than 64 joints, sizes that disagree with `joints`, or a parent
// that is not an earlier joint.
CONVMOTION_API void forward_kinematics(const Skeleton& skeleton, const float* raw_pose, float* xyz,
                                       RootPosition root = RootPosition::kIgnore);

// The root's world pose carried from frame to frame for a kDelta skeleton (ignored by kAbsolute
// ones): a row-vector rotation, as forward_kinematics uses, and a translation in millimetres.
// The default is the identity at the origin: the world frame is then the first frame's root
// frame.
struct RootState {
  double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double translation[3] = {0, 0, 0};
};

// World-frame joint positions in millimetres, root translation included, of `frames`
// consecutive raw poses `frame_ms` apart (frame_ms > 0; a model's config().frame_ms).
// xyz_mm: frames x joints x 3 floats, written. kAbsolute: each frame on its own. kDelta:
// frame t's root = state before it advanced by its displacement and turned by its relative
// rotation, both scaled by s = frame_ms / root_delta_ms (one delta stands for every capture
// frame the model's frame spans: s v, and R_diff^s = the exp-map s r); `state` (nullptr:
// start at the identity) is read and left at the last frame, so consecutive calls continue
// one trajectory. Throws Error as
// forward_kinematics does, and for frames < 0 or frame_ms <= 0.
CONVMOTION_API void world_positions(const Skeleton& skeleton, const float* raw, int frames, int frame_ms, float* xyz_mm,
                                    RootState* state = nullptr);

// Positions of a forecast in the world frame of its seed: the seed's root is integrated
// first (kDelta), so the forecast's frames continue where the seed left off. seed:
// seed_frames x raw_dim, forecast: horizon x raw_dim; returns horizon x joints x 3 mm.
CONVMOTION_API std::vector<float> forecast_positions(const Skeleton& skeleton, const float* seed, int seed_frames,
                                                     const float* forecast, int horizon, int frame_ms);

// What raw_from_positions carries from one frame to the next, and from one call to the
// next: solving a tracker's frames one call at a time gives what one call over all of them
// gives. A default-constructed state has seen no frame.
struct PositionsInState {
  int64_t frames = 0;  // frames solved so far
  // The last solved raw pose. Before the first frame it may be set to a typical pose (a
  // model's Model::mean_pose()): what positions cannot show starts from it instead of from
  // the zero pose. Empty: the zero pose.
  std::vector<float> previous;
  // Optional, raw_dim floats each: the training data's mean pose and, per dim, 1 / variance,
  // or +infinity for a dim held at the mean (one a model does not read: its forecasts keep
  // it at the mean). Given, a twist that positions cannot show is chosen where the joint's
  // rotation (and its child's) lies nearest that data, instead of being carried from the
  // previous frame, and a held dim is set to the mean with the joints below solved from
  // there: a model forecasts better from poses like those it was trained on.
  // positions_in_state(model) fills both and `previous`.
  std::vector<float> prior_mean, prior_weight;
  RootState root;  // kDelta: the root's world pose at the last solved frame
};

// A fresh state for solving positions into `model`'s raw poses: its mean pose as the start
// and its training statistics as the prior.
CONVMOTION_API PositionsInState positions_in_state(const Model& model);

// Inverse of world_positions: world-frame joint positions (mm) of `frames` consecutive
// frames `frame_ms` apart (a tracker's own interval may be fractional) -> raw poses. Each joint's rotation is solved
// from its bones' directions: the swing that takes the rest bone to the observed one, plus the twist about the bone
// that positions cannot show, chosen as small as possible when the joint has one child (and, when it has several,
// fitted to all of them); over time the twist (and any rotation of a joint with no bone to show it) is carried from the
// previous frame, so the result is continuous; how a turn is shared by a joint and a child that sits on it (Human3.6M's
// hips and spine, 0.1 mm apart) is kept as it was too. kDelta (Human3.6M): the root's displacement and rotation are
// taken relative to the previous frame's root; the very first frame (a fresh `state`, or none) is its own reference, so
// its raw[0:6] are zero, as at the start of a Human3.6M file. raw: frames x raw_dim, written. fit (optional): frames
// floats, the largest distance (mm) between a joint's given position and where the solved pose puts it. state
// (optional): read and left at the last frame. Throws Error for frames < 0, frame_ms <= 0, a non-finite value, or a
// bone whose observed length is under half or over twice its skeleton length (positions no rotation can reach), naming
// frame and joint; `state` is then unchanged.
CONVMOTION_API void raw_from_positions(const Skeleton& skeleton, const float* xyz_mm, int frames, double frame_ms,
                                       float* raw, float* fit = nullptr, PositionsInState* state = nullptr);

// Joint positions of the zero pose (every rotation the identity): the accumulated offsets.
CONVMOTION_API std::vector<float> rest_pose(const Skeleton& skeleton);

CONVMOTION_API const char* side_name(Side side);  // "left", "right", "centre"

}  // namespace convmotion
