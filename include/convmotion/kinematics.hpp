// Forward kinematics: raw exp-map poses (the format the models read and write) -> 3D joint
// positions, for the two skeletons of the paper's datasets.
//
//   const convmotion::Skeleton& sk = convmotion::skeleton_for_dataset(model->config().dataset);
//   std::vector<float> xyz(sk.joints * 3);
//   convmotion::forward_kinematics(sk, raw_frame, xyz.data());
//
// The skeleton facts (parents, bone offsets, bones to draw) are the authors' visualisation
// data, compiled into the library from data/skeletons.json. Positions are in the skeleton's
// units (about millimetres for both). In the rest frame (a zero pose) the body stands along
// +y with the toes pointing +z, so the person's left is +x.
#pragma once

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

struct Skeleton {
  SkeletonKind kind = SkeletonKind::kCmu;
  std::string name;           // "cmu" or "h36m"
  int joints = 0;             // 38 (CMU) or 32 (H3.6M)
  int raw_dim = 0;            // 3 + 3 * joints: root position, then one exp-map per joint
  std::vector<int> parents;   // parents[i] < i; -1 for the root (joint 0)
  std::vector<float> offset;  // joints x 3: joint i's bone vector in its parent's frame
  std::vector<Bone> bones;    // the bones to draw (the authors' figure choice)
  std::vector<Side> side;     // per joint: which side of the body it belongs to
};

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

// Joint positions of the zero pose (every rotation the identity): the accumulated offsets.
CONVMOTION_API std::vector<float> rest_pose(const Skeleton& skeleton);

CONVMOTION_API const char* side_name(Side side);  // "left", "right", "centre"

}  // namespace convmotion
