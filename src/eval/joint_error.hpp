// The evaluation's 3D metric: mean per-joint position error (MPJPE) of the forecast, by
// forward kinematics of prediction and ground truth. Library-internal, beside the Euler
// metric of evaluation.hpp.
#pragma once

#include <memory>

#include "convmotion/kinematics.hpp"
#include "eval/evaluation.hpp"

namespace convmotion::eval {

// Per frame: the mean over every joint of the skeleton of |p_pred - p_true|, in the
// skeleton's units (its offsets': about millimetres). The global root position and rotation
// are removed as the Euler metric removes them: raw dims 0..5 are zeroed before forward
// kinematics, for prediction and truth alike. Named "mpjpe" (JSON keys model_mpjpe,
// zero_velocity_mpjpe). prepare() throws Error when raw_dim is not the skeleton's.
std::unique_ptr<Metric> make_joint_position_metric(const Skeleton& skeleton);

}  // namespace convmotion::eval
