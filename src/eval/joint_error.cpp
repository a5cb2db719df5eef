#include "eval/joint_error.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace convmotion::eval {
namespace {

class JointPositionMetric final : public Metric {
 public:
  explicit JointPositionMetric(const Skeleton& s) : sk_(s) {}

  std::string name() const override { return "mpjpe"; }
  std::string description() const override {
    return "mean per-joint position error (" + sk_.name +
           " skeleton units, about mm; root position and rotation removed)";
  }
  void prepare(int raw_dim, int window_frames, int horizon) override {
    if (raw_dim != sk_.raw_dim)
      throw Error("mpjpe: raw_dim " + std::to_string(raw_dim) + " is not the " + sk_.name + " skeleton's " +
                  std::to_string(sk_.raw_dim));
    raw_dim_ = raw_dim;
    window_frames_ = window_frames;
    horizon_ = horizon;
    const size_t joints3 = static_cast<size_t>(sk_.joints) * 3;
    frame_.assign(static_cast<size_t>(raw_dim), 0.f);
    truth_.assign(static_cast<size_t>(horizon) * joints3, 0.f);
    pred_.assign(joints3, 0.f);
  }
  void set_ground_truth(const double* gt) override {
    const size_t joints3 = static_cast<size_t>(sk_.joints) * 3;
    for (int f = 0; f < horizon_; ++f)
      joints(gt + static_cast<size_t>(window_frames_ - horizon_ + f) * raw_dim_, truth_.data() + f * joints3);
  }
  void errors(const double* pred, double* out) override {
    const size_t joints3 = static_cast<size_t>(sk_.joints) * 3;
    for (int f = 0; f < horizon_; ++f) {
      joints(pred + static_cast<size_t>(f) * raw_dim_, pred_.data());
      const float* t = truth_.data() + f * joints3;
      double sum = 0.0;
      for (int j = 0; j < sk_.joints; ++j) {
        double d2 = 0.0;
        for (int c = 0; c < 3; ++c) {
          const double d = static_cast<double>(pred_[3 * j + c]) - t[3 * j + c];
          d2 += d * d;
        }
        sum += std::sqrt(d2);
      }
      out[f] = sum / sk_.joints;
    }
  }

 private:
  // Root position and rotation zeroed, as the Euler metric zeroes dims 0..5.
  void joints(const double* raw, float* xyz) {
    for (int i = 0; i < raw_dim_; ++i) frame_[i] = i < 6 ? 0.f : static_cast<float>(raw[i]);
    forward_kinematics(sk_, frame_.data(), xyz);
  }

  const Skeleton& sk_;
  int raw_dim_ = 0, window_frames_ = 0, horizon_ = 0;
  std::vector<float> frame_, truth_, pred_;
};

}  // namespace

std::unique_ptr<Metric> make_joint_position_metric(const Skeleton& skeleton) {
  return std::make_unique<JointPositionMetric>(skeleton);
}

}  // namespace convmotion::eval
