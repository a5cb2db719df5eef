// TrackerForecaster (include/convmotion/trackers.hpp): tracker frames fitted to the model's
// skeleton, a weighted least-squares fit with the model's prior (Levenberg-Marquardt, each
// frame warm-started from the one before), the seed put in the training data's heading and
// floor position, the forecast put back in the tracker's joints, frame and units.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "convmotion/trackers.hpp"
#include "kinematics/joint_sets.hpp"
#include "kinematics/kinematics_internal.hpp"
#include "kinematics/rotations.hpp"
#include "kinematics/smoothing.hpp"
#include "kinematics/tracker_positions.hpp"

namespace convmotion {
namespace {

// How far a given joint may sit from the fit before it costs as much as one spread of the
// prior: the fit trusts positions to about this, a tracker's typical noise, or to the noise
// the fit measures where that is more (kNoiseFromRms).
constexpr double kNoiseMm = 10.0;
// Weight of the prior (squared spreads from the training mean) against the positions.
constexpr double kPriorWeight = 0.05;
// The same with the training poses' full covariance (Model::pose_covariance): a Mahalanobis
// distance, larger than the diagonal's for the same pose, so weighted on its own. Chosen with
// the shipped CMU model's covariance by bench/tracker_targets --split train --windows 4
// (h36m17 at 80 / 400 / 1000 ms): clean, 0.05, 0.1, 0.2 and 0.5 give 1.56 / 1.68 / 1.91,
// 1.42 / 1.59 / 1.76, 1.40 / 1.56 / 1.74 and 1.41 / 1.56 / 1.74 (the diagonal prior: 1.60 /
// 1.84 / 2.06); with 20 mm noise 1.97 / 1.71 / 1.89, 1.95 / 1.70 / 1.90, 1.98 / 1.72 / 1.92
// and 2.20 / 1.82 / 2.04: 0.1, good for both. The smoothing and noise settings below, swept
// again with it, stay where they were.
constexpr double kCovariancePriorWeight = 0.1;
// Added to the covariance's diagonal (rad^2) before it is inverted: a few rotations are
// nearly collinear in the training data (the spine's joints bend together).
constexpr double kCovarianceRidge = 1e-4;
// Weight of staying near the previous frame's rotation (squared radians), which settles what
// neither the positions nor the prior decide.
constexpr double kSmoothWeight = 1.0;
// The prior's weight was chosen by bench/tracker_targets on clean input: 0.02, 0.05, 0.1 and
// 0.5 give 1.41, 1.35, 1.36 and 1.42 of the true angles' error at 80 ms.
//
// Noise. The fit's running RMS between the given joints and their fit, times kNoiseFromRms,
// is the tracker's noise (the fit absorbs part of it: 20 mm per coordinate, 35 mm in 3-D,
// leaves 24 mm of RMS): the positions are weighted by that noise instead of kNoiseMm once it
// is larger, so that the prior and the previous frame count for more as the positions count
// for less (a MAP fit at the measured noise). And above kCleanRmsMm the fits are smoothed
// over time (smooth_frames), one frame either side per kMmPerSmoothingFrame of RMS, at most
// kMaxSmoothingFrames (smoothing.hpp). Chosen on CMU training windows (tracker_targets
// --split train, 20 mm noise; docs/DECISIONS.md), clean input unchanged.
constexpr double kNoiseFromRms = 1.5, kCleanRmsMm = 2.0, kMmPerSmoothingFrame = 4.0;
constexpr int kMaxIterations = 12;
// A body this far from the skeleton's size is not in the units named.
constexpr double kMinScale = 0.2, kMaxScale = 5.0;

using Params = Eigen::VectorXd;  // raw layout; [0:3] the root's world position (mm),
                                 // [3:6] its world rotation's exp-map (row form, as raw)

// Column form of a raw exp-map's row-form rotation (expmap_to_rotation, transposed).
Mat3 column_rotation(const double* e) {
  const Vec3 v(e[0], e[1], e[2]);
  const double t = v.norm();
  return t < 1e-15 ? Mat3::Identity() : Mat3(Eigen::AngleAxisd(-t, v / t).toRotationMatrix());
}

// World pose of every joint for parameters x and size s (millimetres, the datasets' axes).
struct Pose {
  std::array<Mat3, kMaxJoints> rotation;
  std::array<Vec3, kMaxJoints> position;
};

void pose_of(const Skeleton& sk, double s, const double* x, Pose& pose) {
  pose.rotation[0] = column_rotation(x + 3);
  pose.position[0] = Vec3(x[0], x[1], x[2]);
  const double unit = s * sk.offset_mm;
  for (int j = 1; j < sk.joints; ++j) {
    const int q = sk.parents[j];
    const Vec3 o(sk.offset[3 * j], sk.offset[3 * j + 1], sk.offset[3 * j + 2]);
    pose.position[j] = pose.rotation[q] * (unit * o) + pose.position[q];
    pose.rotation[j] = pose.rotation[q] * column_rotation(x + 3 + 3 * j);
  }
}

Vec3 landmark(const ResolvedJoint& r, const Pose& pose) {
  Vec3 p = Vec3::Zero();
  for (const auto& [j, w] : r.weights) p += w * pose.position[j];
  return p;
}

// Heading of a column-form root rotation: the angle about +y of its forward (+z) axis.
double heading(const Mat3& root) {
  const Vec3 f = root * Vec3::UnitZ();
  return std::atan2(f.x(), f.z());
}

// x with the free parameters moved by `step`: the root's rotation turned in its own frame
// (so that a fit of a turned input is the same fit turned), the others added.
void moved(const Params& x, const std::vector<int>& free, const Eigen::VectorXd& step, Params& y) {
  y = x;
  Vec3 turn = Vec3::Zero();
  for (size_t i = 0; i < free.size(); ++i) {
    const int d = free[i];
    if (d >= 3 && d < 6)
      turn(d - 3) = step[static_cast<Eigen::Index>(i)];
    else
      y[d] += step[static_cast<Eigen::Index>(i)];
  }
  const double angle = turn.norm();
  if (angle > 0) {
    const Mat3 m = column_rotation(x.data() + 3) * Eigen::AngleAxisd(angle, turn / angle).toRotationMatrix();
    const Eigen::AngleAxisd aa(Mat3(m.transpose()));
    for (int c = 0; c < 3; ++c) y[3 + c] = aa.angle() * aa.axis()(c);
  }
}

Mat3 about_vertical(double angle) { return Eigen::AngleAxisd(angle, Vec3::UnitY()).toRotationMatrix(); }

// The last fits, oldest first, in slots allocated once: pushing onto a full ring overwrites
// its oldest.
class FitRing {
 public:
  FitRing(size_t capacity, Eigen::Index dim) : slots_(capacity, Params::Zero(dim)) {}
  size_t size() const { return count_; }
  bool empty() const { return count_ == 0; }
  const Params& operator[](size_t i) const { return slots_[(first_ + i) % slots_.size()]; }
  const Params& back() const { return (*this)[count_ - 1]; }
  void clear() { first_ = count_ = 0; }
  void push(const Params& x) {
    if (count_ == slots_.size()) {
      slots_[first_] = x;
      first_ = (first_ + 1) % slots_.size();
    } else {
      slots_[(first_ + count_++) % slots_.size()] = x;
    }
  }

 private:
  std::vector<Params> slots_;
  size_t first_ = 0, count_ = 0;
};

}  // namespace

struct TrackerForecaster::State {
  std::shared_ptr<const Model> model;
  const Skeleton& sk;
  JointSet set;
  TrackerFrame frame;
  std::vector<ResolvedJoint> resolved;
  Forecaster forecaster;
  PositionsInState prior;     // the model's mean and weights
  std::vector<int> free;      // parameters the fit moves; the rest are held at the prior's mean
  std::vector<char> affects;  // per joint: whether its rotation moves a fitted joint
  // With the model's pose covariance: the prior over the free rotations (free[6:]) is
  // |whiten (x_f - mean_f)|^2, their Mahalanobis distance from the training mean (whiten =
  // L^-1, L L^T their covariance), and the rotations no given joint shows (`held`) are
  // placed at their mean given the free ones, mean_h + follow (x_f - mean_f): a twist or a
  // hand goes where the training poses put it with the rest of the body, not at its average.
  bool covariance = false;
  std::vector<int> held;
  Eigen::MatrixXd whiten, follow;
  void use_pose_covariance(const std::vector<float>& c);
  void place_held(Params& x) const;
  // The person: size (running least squares over the frames) and attached points' offsets
  // in their carrier's frame (running weighted means).
  double scale_num = 0, scale_den = 0, scale = 1;
  // How far the given joints sit from the fits so far (a running mean of the RMS), and the
  // noise the positions are weighted by.
  double rms_mean = 0, noise_mm = kNoiseMm;
  // Weight of the root's acceleration: only for a delta root, whose model reads the root's
  // motion (bench/tracker_targets, Human3.6M, 20 mm noise: 4.55 / 3.33 / 2.57 -> 3.85 / 2.71
  // / 1.97, clean unchanged; on CMU's absolute root it costs: 2.17 -> 3.66).
  double root_smooth = 0;
  std::vector<Vec3> attach_sum;
  std::vector<double> attach_weight;
  // Pairs of tracker joints one bone apart on the skeleton (a thigh, a forearm): their
  // distance is that bone's length whatever the pose, so it measures the person's size.
  struct BonePair {
    size_t a, b;
    double rest_mm;
  };
  std::vector<BonePair> bone_pairs;
  // The last seed_length + 1 fits, world form (one more than the seed: a delta root's first
  // seed frame is measured from the one before).
  FitRing frames;
  // The same frames smoothed over time (smooth_frames), what the model reads.
  FitRing smoothed;
  int64_t pushed = 0;
  // A positions model's path (tracker_positions.cpp): the frames are its, not `frames`.
  std::unique_ptr<PositionsTracker> positions;
  size_t fitted() const { return positions ? positions->frames() : frames.size(); }
  // This frame's input, in mm and the datasets' axes.
  std::vector<Vec3> observed;
  std::vector<double> weight;
  // Workspace, sized here once so that a tick allocates nothing: the fit's parameters and
  // residuals, Levenberg-Marquardt's normal equations, the timed push's frames either side
  // of a grid time, the seed and the forecast's raw frames.
  struct Workspace {
    Params x, previous, probe, trial, pose_params;
    Eigen::VectorXd r, r_probe, r_trial, unit, g, step;
    Eigen::MatrixXd jac, a, damped;
    Eigen::LDLT<Eigen::MatrixXd> ldlt;
    // J^T J by the kernel `jac.transpose() * jac` runs, with the same blocking (so the same
    // bits), its packing buffers allocated once: the expression allocates them at every call
    // once they pass Eigen's 128 KB stack limit (a 38-joint set: 6 allocations a frame).
    using GemmBlocking = Eigen::internal::gemm_blocking_space<Eigen::ColMajor, double, double, Eigen::Dynamic,
                                                              Eigen::Dynamic, Eigen::Dynamic>;
    std::unique_ptr<GemmBlocking> blocking;
    std::vector<Vec3> before, now, offsets;
    std::vector<double> before_weight, now_weight;
    std::vector<float> seed, future;
  } work;

  State(std::shared_ptr<const Model> m, JointSet js, TrackerFrame f)
      : model(std::move(m)),
        sk(skeleton_for_dataset(model->config().dataset)),
        set(std::move(js)),
        frame(f),
        resolved(resolve_joint_set(sk, set)),
        forecaster(model, 1, 1),
        prior(positions_in_state(*model)),
        root_smooth(sk.root_encoding == RootEncoding::kDelta ? 100.0 : 0.0),
        frames(static_cast<size_t>(model->config().seed_length) + 1, sk.raw_dim),
        smoothed(static_cast<size_t>(model->config().seed_length) + 1, sk.raw_dim) {
    if (model->config().representation == Representation::kPositions)
      positions = std::make_unique<PositionsTracker>(model, sk, set, resolved);
    affects.assign(static_cast<size_t>(sk.joints), 0);
    for (const ResolvedJoint& r : resolved) {
      if (r.attached) continue;
      for (const auto& jw : r.weights)
        for (int z = sk.parents[jw.first]; z >= 0; z = sk.parents[z]) affects[static_cast<size_t>(z)] = 1;
    }
    for (int d = 0; d < 6; ++d) free.push_back(d);
    for (int j = 1; j < sk.joints && !positions; ++j)  // (a positions model has no angle prior)
      for (int c = 0; c < 3; ++c)
        if (affects[static_cast<size_t>(j)] && std::isfinite(prior.prior_weight[3 + 3 * j + c]))
          free.push_back(3 + 3 * j + c);
    if (!positions && !model->pose_covariance().empty()) use_pose_covariance(model->pose_covariance());
    find_bone_pairs();
    find_mirrors();
    attach_sum.assign(resolved.size(), Vec3::Zero());
    attach_weight.assign(resolved.size(), 0.0);
    observed.resize(resolved.size());
    weight.resize(resolved.size());
    size_workspace();
  }

  void size_workspace() {
    const Eigen::Index dim = sk.raw_dim, p = static_cast<Eigen::Index>(free.size());
    const Eigen::Index rows = static_cast<Eigen::Index>(3 * resolved.size() + 2 * free.size() + 6);
    for (Params* v : {&work.x, &work.previous, &work.probe, &work.trial, &work.pose_params}) v->setZero(dim);
    for (Eigen::VectorXd* v : {&work.r, &work.r_probe, &work.r_trial}) v->setZero(rows);
    for (Eigen::VectorXd* v : {&work.unit, &work.g, &work.step}) v->setZero(p);
    work.jac.setZero(rows, p);
    work.a.setZero(p, p);
    work.damped.setZero(p, p);
    // A first decomposition sizes the solver's storage (later ones of the same size reuse it)
    // and sets its state: LDLT(p) leaves its `info` unset, and assigning one copies that
    // indeterminate enum (UBSan reports it).
    work.ldlt.compute(Eigen::MatrixXd::Identity(p, p));
    work.blocking = std::make_unique<Workspace::GemmBlocking>(p, p, rows, 1, true);
    work.blocking->allocateAll();
    for (std::vector<Vec3>* v : {&work.before, &work.now, &work.offsets}) v->assign(resolved.size(), Vec3::Zero());
    for (std::vector<double>* v : {&work.before_weight, &work.now_weight}) v->assign(resolved.size(), 0.0);
    work.seed.assign(static_cast<size_t>(model->config().seed_length) * static_cast<size_t>(dim), 0.f);
  }

  Vec3 to_model(const float* p) const {
    const double u = frame.units == Units::kMetres ? 1000.0 : 1.0;
    return frame.up == Up::kZ ? Vec3(u * p[1], u * p[2], u * p[0]) : Vec3(u * p[0], u * p[1], u * p[2]);
  }
  void to_caller(const Vec3& v, float* p) const {
    const double u = frame.units == Units::kMetres ? 1e-3 : 1.0;
    const Vec3 c = frame.up == Up::kZ ? Vec3(v.z(), v.x(), v.y()) : v;
    for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(u * c(k));
  }

  void find_bone_pairs();
  void find_mirrors();
  bool undo_left_right_swap();
  std::vector<int> mirror;  // per tracker joint, its left/right counterpart, or -1
  void read_input(const float* xyz, const float* confidence);
  void initial_guess(Params& x) const;
  void residuals(const Params& x, const Params* previous, Eigen::VectorXd& r) const;
  void fit(Params& x, const Params* previous);
  void learn_person(const Params& x);
  void seed_raw(Mat3& g, Vec3& shift, float* raw) const;
  void raw_frames(const FitRing& ring, size_t skip, size_t count, const Mat3& g, const Vec3& shift, float* raw) const;
  void smooth_frames();
  TrackerFit fit_frame();
  // Timed pushes: the last frame's time, the last grid frame's, the gap that resets.
  bool timed = false;
  bool slow_before = false;  // the last interval was over kSlowestIntervalMs
  double last_ms = 0, last_grid_ms = 0, max_gap_ms = 200;
};

void TrackerForecaster::State::read_input(const float* xyz, const float* confidence) {
  if (!xyz) throw Error("push: xyz must not be null");
  int given = 0;
  for (size_t t = 0; t < resolved.size(); ++t) {
    const float* p = xyz + 3 * t;
    // (Built only for a message: a tick allocates nothing.)
    const auto at = [&] { return "push: joint \"" + set.joints[t] + "\" (" + std::to_string(t) + ")"; };
    bool missing = false;
    for (int k = 0; k < 3; ++k) {
      if (std::isnan(p[k]))
        missing = true;
      else if (!std::isfinite(p[k]))
        throw Error(at() + ": value " + std::to_string(p[k]) +
                    " is not finite (mark a missing joint with NaN or confidence 0; the frame was not added)");
    }
    double c = 1;
    if (confidence) {
      c = confidence[t];
      if (!(c >= 0) || !std::isfinite(c))
        throw Error(at() + ": confidence " + std::to_string(c) +
                    " is not a finite weight >= 0 (the frame was not added)");
    }
    weight[t] = missing ? 0.0 : c;
    observed[t] = missing ? Vec3::Zero() : to_model(p);
    if (weight[t] > 0 && !resolved[t].attached) ++given;
  }
  if (given < 4)
    throw Error("push: " + std::to_string(given) + " of " + std::to_string(resolved.size()) + " joints of \"" +
                set.name +
                "\" given (finite, confidence > 0, not attached); the root and one limb need at least 4 "
                "(the frame was not added)");
}

// The first frame's start: the prior's mean pose, turned and placed onto the given joints
// (Kabsch), at the size the given joints' spread says.
void TrackerForecaster::State::initial_guess(Params& x) const {
  x = Eigen::Map<const Eigen::VectorXf>(prior.prior_mean.data(), sk.raw_dim).cast<double>();
  x.head<6>().setZero();
  Pose pose;
  pose_of(sk, 1.0, x.data(), pose);
  Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
  double total = 0;
  for (size_t t = 0; t < resolved.size(); ++t)
    if (weight[t] > 0 && !resolved[t].attached) {
      ca += weight[t] * landmark(resolved[t], pose), cb += weight[t] * observed[t], total += weight[t];
    }
  ca /= total, cb /= total;
  Mat3 h = Mat3::Zero();
  double spread_a = 0, spread_b = 0;
  for (size_t t = 0; t < resolved.size(); ++t)
    if (weight[t] > 0 && !resolved[t].attached) {
      const Vec3 a = landmark(resolved[t], pose) - ca, b = observed[t] - cb;
      h += weight[t] * b * a.transpose();
      spread_a += weight[t] * a.squaredNorm(), spread_b += weight[t] * b.squaredNorm();
    }
  const double size = std::sqrt(spread_b / std::max(spread_a, 1e-12));
  if (!(size >= kMinScale && size <= kMaxScale)) {
    const bool metres_as_mm = size < kMinScale;
    throw Error("push: the given joints span " + std::to_string(size) + " times the skeleton's size: " +
                (metres_as_mm ? "positions in metres read as millimetres? (say Units::kMetres / --units m)"
                              : "positions in millimetres read as metres? (say Units::kMillimetres / --units mm)") +
                " (the frame was not added)");
  }
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Mat3 turn = svd.matrixU() * d * svd.matrixV().transpose();
  float e[3];
  const float zero[3] = {0, 0, 0};
  rotation_to_expmap(turn.transpose(), zero, e);
  for (int c = 0; c < 3; ++c) x[3 + c] = e[c];
  x.head<3>() = cb - turn * ca;
}

void TrackerForecaster::State::residuals(const Params& x, const Params* previous, Eigen::VectorXd& r) const {
  Pose pose;
  pose_of(sk, scale, x.data(), pose);
  r.setZero();
  size_t k = 0;
  for (size_t t = 0; t < resolved.size(); ++t, k += 3)
    if (weight[t] > 0 && !resolved[t].attached)
      r.segment<3>(static_cast<Eigen::Index>(k)) =
          std::sqrt(weight[t]) / noise_mm * (landmark(resolved[t], pose) - observed[t]);
  // The prior and the previous frame bear on the joints' rotations, never on the root's
  // pose: where the person stands and faces is theirs.
  const auto off_mean = [&](size_t i) { return x[free[i]] - prior.prior_mean[static_cast<size_t>(free[i])]; };
  for (size_t i = 6; i < free.size(); ++i) {
    const int d = free[i];
    const Eigen::Index row = static_cast<Eigen::Index>(k + 2 * i);
    if (covariance) {  // row i - 6 of whiten (lower triangular) times x_f - mean_f
      double z = 0;
      for (size_t j = 6; j <= i; ++j)
        z += whiten(static_cast<Eigen::Index>(i - 6), static_cast<Eigen::Index>(j - 6)) * off_mean(j);
      r[row] = std::sqrt(kCovariancePriorWeight) * z;
    } else {
      r[row] = std::sqrt(kPriorWeight * prior.prior_weight[static_cast<size_t>(d)]) * off_mean(i);
    }
    if (previous) r[row + 1] = std::sqrt(kSmoothWeight) * (x[d] - (*previous)[d]);
  }
  k += 2 * free.size();
  // The root's acceleration: its motion since the previous frame against the previous
  // frame's own, each in the root's frame of its start (so the same for a turned input).
  // Human3.6M's model reads the root's motion, where a tracker's noise is at its loudest.
  if (previous && frames.size() >= 2 && root_smooth > 0) {
    const Params& before = frames[frames.size() - 2];
    const Mat3 m2 = column_rotation(before.data() + 3), m1 = column_rotation(previous->data() + 3),
               m0 = column_rotation(x.data() + 3);
    const Eigen::AngleAxisd change(Mat3((m2.transpose() * m1).transpose() * (m1.transpose() * m0)));
    const Vec3 v1 =
        m2.transpose() * Vec3((*previous)[0] - before[0], (*previous)[1] - before[1], (*previous)[2] - before[2]);
    const Vec3 v0 = m1.transpose() * Vec3(x[0] - (*previous)[0], x[1] - (*previous)[1], x[2] - (*previous)[2]);
    const double w = std::sqrt(root_smooth * kSmoothWeight);
    r.segment<3>(static_cast<Eigen::Index>(k)) = w * change.angle() * change.axis();
    r.segment<3>(static_cast<Eigen::Index>(k + 3)) = w * 1e-2 * (v0 - v1);
  }
}

void TrackerForecaster::State::use_pose_covariance(const std::vector<float>& c) {
  const int dim = sk.raw_dim;
  const auto cov = [&](int a, int b) { return static_cast<double>(c[static_cast<size_t>(a) * dim + b]); };
  const std::vector<int> shown(free.begin() + 6, free.end());
  if (shown.empty()) return;  // (no rotation to fit: nothing for a prior to do)
  for (int d = 6; d < dim; ++d)
    if (std::isfinite(prior.prior_weight[static_cast<size_t>(d)]) && cov(d, d) > 0 &&
        std::find(shown.begin(), shown.end(), d) == shown.end())
      held.push_back(d);
  const Eigen::Index p = static_cast<Eigen::Index>(shown.size()), h = static_cast<Eigen::Index>(held.size());
  Eigen::MatrixXd ss(p, p), sh(p, h);
  for (Eigen::Index i = 0; i < p; ++i) {
    for (Eigen::Index j = 0; j < p; ++j) ss(i, j) = cov(shown[i], shown[j]);
    ss(i, i) += kCovarianceRidge;
    for (Eigen::Index j = 0; j < h; ++j) sh(i, j) = cov(shown[i], held[j]);
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(ss);
  if (llt.info() != Eigen::Success) return;  // (not positive definite even with the ridge: the diagonal prior)
  whiten = llt.matrixL().solve(Eigen::MatrixXd::Identity(p, p));
  // (Every rotation shown, as for the model's own joints: nothing to follow. Eigen's solve
  // with no right-hand side binds a reference to its null data, which UBSan reports.)
  if (h > 0) follow = llt.solve(sh).transpose();
  covariance = true;
}

void TrackerForecaster::State::place_held(Params& x) const {
  if (!covariance) return;
  for (size_t k = 0; k < held.size(); ++k) {
    double v = prior.prior_mean[static_cast<size_t>(held[k])];
    for (size_t i = 6; i < free.size(); ++i)
      v += follow(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(i - 6)) *
           (x[free[i]] - prior.prior_mean[static_cast<size_t>(free[i])]);
    x[held[k]] = v;
  }
}

// Levenberg-Marquardt on the free parameters, the Jacobian by forward differences.
void TrackerForecaster::State::fit(Params& x, const Params* previous) {
  const Eigen::Index p = static_cast<Eigen::Index>(free.size());
  Eigen::VectorXd& r = work.r;
  residuals(x, previous, r);
  double cost = r.squaredNorm(), damping = 1e-3;
  for (int it = 0; it < kMaxIterations; ++it) {
    for (Eigen::Index i = 0; i < p; ++i) {
      const int d = free[static_cast<size_t>(i)];
      const double h = d < 3 ? 1e-3 : 1e-6;
      work.unit.setZero();
      work.unit[i] = h;
      moved(x, free, work.unit, work.probe);
      residuals(work.probe, previous, work.r_probe);
      work.jac.col(i) = (work.r_probe - r) / h;
    }
    work.a.setZero();
    Eigen::internal::general_matrix_matrix_product<Eigen::Index, double, Eigen::RowMajor, false, double,
                                                   Eigen::ColMajor, false, Eigen::ColMajor,
                                                   1>::run(p, p, work.jac.rows(), work.jac.data(),
                                                           work.jac.outerStride(), work.jac.data(),
                                                           work.jac.outerStride(), work.a.data(), 1,
                                                           work.a.outerStride(), 1.0, *work.blocking);
    work.g.noalias() = work.jac.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      work.damped = work.a;
      work.damped.diagonal().array() += damping * (work.a.diagonal().array() + 1e-9);
      work.ldlt.compute(work.damped);
      work.step = work.ldlt.solve(-work.g);
      moved(x, free, work.step, work.trial);
      residuals(work.trial, previous, work.r_trial);
      const double trial_cost = work.r_trial.squaredNorm();
      if (trial_cost < cost) {
        const double gain = cost - trial_cost;
        x = work.trial, r = work.r_trial, cost = trial_cost, damping = std::max(damping / 3, 1e-9), improved = true;
        if (gain < 1e-10 * (1 + cost)) return;
      } else {
        damping *= 4;
      }
    }
    if (!improved) return;
  }
}

void TrackerForecaster::State::find_bone_pairs() {
  const auto single = [&](size_t t) {
    return !resolved[t].attached && resolved[t].weights.size() == 1 ? resolved[t].weights[0].first : -1;
  };
  for (size_t a = 0; a < resolved.size(); ++a)
    for (size_t b = 0; b < resolved.size(); ++b) {
      const int ja = single(a), jb = single(b);
      if (ja < 0 || jb < 0 || ja == jb) continue;
      int bones = 0, bone = -1, z = jb;
      for (; z > 0 && z != ja; z = sk.parents[z])
        if (sk.offset[3 * z] != 0 || sk.offset[3 * z + 1] != 0 || sk.offset[3 * z + 2] != 0) ++bones, bone = z;
      if (z != ja || bones != 1) continue;
      const Vec3 o(sk.offset[3 * bone], sk.offset[3 * bone + 1], sk.offset[3 * bone + 2]);
      bone_pairs.push_back({a, b, o.norm() * sk.offset_mm});
    }
}

// Left/right counterparts by landmark name: l_knee / r_knee, and the skeletons' own joint
// names (lfemur / rfemur, LeftLeg / RightLeg, L_Wrist_End / R_Wrist_End).
void TrackerForecaster::State::find_mirrors() {
  const auto other_side = [](const std::string& n) {
    for (const auto& [l, r] :
         {std::pair<std::string, std::string>{"l_", "r_"}, {"Left", "Right"}, {"L_", "R_"}, {"l", "r"}}) {
      if (n.rfind(l, 0) == 0) return r + n.substr(l.size());
      if (n.rfind(r, 0) == 0) return l + n.substr(r.size());
    }
    return std::string();
  };
  mirror.assign(resolved.size(), -1);
  for (size_t a = 0; a < resolved.size(); ++a) {
    if (resolved[a].attached) continue;
    const std::string want = other_side(set.landmarks[a]);
    for (size_t b = 0; b < resolved.size() && !want.empty(); ++b)
      if (b != a && set.landmarks[b] == want && !resolved[b].attached) mirror[a] = static_cast<int>(b);
  }
}

// Whether the frame fits the previous one far better with left and right exchanged; if so,
// exchanges them back.
bool TrackerForecaster::State::undo_left_right_swap() {
  if (frames.empty()) return false;
  // Where the previous fits say each joint is now: the last, moved on at its last velocity.
  Pose pose, before_last;
  pose_of(sk, scale, frames.back().data(), pose);
  if (frames.size() >= 2) {
    pose_of(sk, scale, frames[frames.size() - 2].data(), before_last);
    for (int j = 0; j < sk.joints; ++j) pose.position[j] = 2 * pose.position[j] - before_last.position[j];
  }
  double same = 0, swapped = 0;
  int pairs = 0;
  for (size_t t = 0; t < resolved.size(); ++t) {
    const int m = mirror[t];
    if (m < 0 || weight[t] <= 0 || weight[static_cast<size_t>(m)] <= 0) continue;
    const Vec3 before = landmark(resolved[t], pose);  // (the landmark is linear in the positions)
    same += (observed[t] - before).squaredNorm();
    swapped += (observed[static_cast<size_t>(m)] - before).squaredNorm();
    ++pairs;
  }
  // Far better, and the unswapped frame well off (over 50 mm a joint): not two nearby limbs.
  if (pairs < 2 || !(swapped < 0.25 * same) || same < pairs * 2500.0) return false;
  for (size_t t = 0; t < resolved.size(); ++t) {
    const int m = mirror[t];
    if (m > static_cast<int>(t)) {
      std::swap(observed[t], observed[static_cast<size_t>(m)]);
      std::swap(weight[t], weight[static_cast<size_t>(m)]);
    }
  }
  return true;
}

// The person's size and the attached points' offsets, from this frame's fit.
void TrackerForecaster::State::learn_person(const Params& x) {
  Pose pose;
  if (!bone_pairs.empty()) {  // the bones the tracker shows whole measure the size directly
    for (const BonePair& p : bone_pairs) {
      const double c = std::min(weight[p.a], weight[p.b]);
      scale_num += c * (observed[p.a] - observed[p.b]).norm();
      scale_den += c * p.rest_mm;
    }
  } else {  // else the size that places the fitted pose best: positions = root + s b
    pose_of(sk, 1.0, x.data(), pose);
    Vec3 cb = Vec3::Zero(), cy = Vec3::Zero();
    double total = 0;
    std::vector<Vec3>& b = work.offsets;
    for (size_t t = 0; t < resolved.size(); ++t) {
      if (weight[t] <= 0 || resolved[t].attached) continue;
      b[t] = landmark(resolved[t], pose) - pose.position[0];
      cb += weight[t] * b[t], cy += weight[t] * observed[t], total += weight[t];
    }
    cb /= total, cy /= total;
    for (size_t t = 0; t < resolved.size(); ++t) {
      if (weight[t] <= 0 || resolved[t].attached) continue;
      scale_num += weight[t] * (b[t] - cb).dot(observed[t] - cy);
      scale_den += weight[t] * (b[t] - cb).squaredNorm();
    }
  }
  if (scale_den > 0) scale = std::clamp(scale_num / scale_den, kMinScale, kMaxScale);
  pose_of(sk, scale, x.data(), pose);
  for (size_t t = 0; t < resolved.size(); ++t) {
    if (weight[t] <= 0 || !resolved[t].attached) continue;
    const int c = resolved[t].weights.front().first;
    attach_sum[t] += weight[t] * pose.rotation[c].transpose() * (observed[t] - pose.position[c]) / scale;
    attach_weight[t] += weight[t];
  }
}

TrackerForecaster::TrackerForecaster(std::shared_ptr<const Model> model, JointSet set, TrackerFrame frame) {
  if (!model) throw Error("TrackerForecaster: model is null");
  state_ = std::make_unique<State>(std::move(model), std::move(set), frame);
}
TrackerForecaster::~TrackerForecaster() = default;
TrackerForecaster::TrackerForecaster(TrackerForecaster&&) noexcept = default;
TrackerForecaster& TrackerForecaster::operator=(TrackerForecaster&&) noexcept = default;

TrackerFit TrackerForecaster::push(const float* xyz, const float* confidence) {
  if (!state_) throw Error("TrackerForecaster: used after it was moved from");
  state_->read_input(xyz, confidence);
  state_->timed = false;
  state_->last_grid_ms += state_->frames.empty() ? 0.0 : state_->model->config().frame_ms;
  return state_->fit_frame();
}

TimedFit TrackerForecaster::push_at(Milliseconds time, const float* xyz, const float* confidence) {
  if (!state_) throw Error("TrackerForecaster: used after it was moved from");
  State& s = *state_;
  const double t = time.count(), frame_ms = s.model->config().frame_ms;
  if (!std::isfinite(t)) throw Error("push: time " + std::to_string(t) + " ms is not finite (the frame was not added)");
  if (s.timed && t <= s.last_ms)
    throw Error("push: time " + std::to_string(t) + " ms is not after the previous frame's " +
                std::to_string(s.last_ms) + " ms (the frame was not added)");
  if (s.timed && t - s.last_ms < 0.5)
    throw Error("push: " + std::to_string(t - s.last_ms) +
                " ms since the previous frame: no tracker runs that fast (seconds counted as milliseconds?); the "
                "frame was not added");
  // One long pause is a tracker that lost the person; two in a row are a clock in another unit
  // (30 Hz in microseconds read as seconds: 33,333 s apart).
  const double interval_s = s.timed ? (t - s.last_ms) / 1000 : 0.0;
  const bool slow = s.timed && t - s.last_ms > kSlowestIntervalMs;
  if (slow && s.slow_before)
    throw Error("push: two intervals in a row over " + std::to_string(static_cast<int>(kSlowestIntervalMs / 1000)) +
                " s (the last " + std::to_string(static_cast<int64_t>(interval_s)) + " s): no tracker is that slow (" +
                (interval_s > 1e6   ? "nanoseconds"
                 : interval_s > 1e3 ? "microseconds"
                                    : "milliseconds") +
                " counted as seconds?); the frame was not added");
  std::vector<Vec3>& before = s.work.before;
  std::vector<double>& before_weight = s.work.before_weight;
  before = s.observed, before_weight = s.weight;  // (same sizes: copied, not allocated)
  s.read_input(xyz, confidence);                  // validates before anything changes
  TimedFit result;
  if (s.timed && t - s.last_ms > s.max_gap_ms) reset(), result.reset = true;
  if (!s.timed) {
    s.last_grid_ms = t;
    result.last = s.fit_frame();
    result.frames = 1;
    s.timed = true;
  } else {
    std::vector<Vec3>& now = s.work.now;
    std::vector<double>& now_weight = s.work.now_weight;
    now = s.observed, now_weight = s.weight;
    // A grid time within a microsecond of the frame's is the frame's: times in seconds (2.0 +
    // 0.04 f) land a rounding error either side of the grid.
    for (double g = s.last_grid_ms + frame_ms; g <= t + 1e-3; g += frame_ms, ++result.frames) {
      const double a = std::min((g - s.last_ms) / (t - s.last_ms), 1.0);
      for (size_t j = 0; j < now.size(); ++j) {
        if (before_weight[j] > 0 && now_weight[j] > 0) {
          s.observed[j] = (1 - a) * before[j] + a * now[j];
          s.weight[j] = (1 - a) * before_weight[j] + a * now_weight[j];
        } else {
          const bool nearer_before = a < 0.5;
          s.observed[j] = nearer_before ? before[j] : now[j];
          s.weight[j] = nearer_before ? before_weight[j] : now_weight[j];
        }
      }
      s.last_grid_ms = g;
      result.last = s.fit_frame();
    }
    s.observed = now, s.weight = now_weight;
  }
  s.last_ms = t;
  s.slow_before = slow;
  return result;
}

void TrackerForecaster::set_max_gap(Milliseconds gap) {
  if (!(gap.count() > 0) || !std::isfinite(gap.count()))
    throw Error("set_max_gap: must be > 0 and finite, got " + std::to_string(gap.count()) + " ms");
  state_->max_gap_ms = gap.count();
}
Milliseconds TrackerForecaster::max_gap() const { return Milliseconds(state_->max_gap_ms); }
Milliseconds TrackerForecaster::next_frame_time() const {
  return Milliseconds(state_->last_grid_ms + state_->model->config().frame_ms);
}

// Fits the frame in `observed` and `weight` and adds it to the seed.
TrackerFit TrackerForecaster::State::fit_frame() {
  State& s = *this;
  if (s.positions) {
    TrackerFit fit = s.positions->fit_frame(s.observed, s.weight);
    ++s.pushed;
    return fit;
  }
  const bool first = s.frames.empty();
  const bool swapped = s.undo_left_right_swap();
  Params& x = s.work.x;
  if (first)
    s.initial_guess(x);
  else
    x = s.frames.back();
  s.work.previous = x;
  s.fit(x, first ? nullptr : &s.work.previous);
  s.learn_person(x);
  if (first) s.fit(x, nullptr);  // again at the size the first frame showed
  TrackerFit result;
  Pose pose;
  pose_of(s.sk, s.scale, x.data(), pose);
  double sum = 0, total = 0;
  for (size_t t = 0; t < s.resolved.size(); ++t) {
    if (s.weight[t] <= 0 || s.resolved[t].attached) continue;
    sum += s.weight[t] * (landmark(s.resolved[t], pose) - s.observed[t]).squaredNorm();
    total += s.weight[t];
    ++result.given;
  }
  result.rms_mm = std::sqrt(sum / total);
  s.rms_mean = first ? result.rms_mm : 0.9 * s.rms_mean + 0.1 * result.rms_mm;
  s.noise_mm = std::max(kNoiseMm, kNoiseFromRms * s.rms_mean);
  result.scale = s.scale;
  result.left_right_swapped = swapped;
  for (const BonePair& p : s.bone_pairs) {
    if (s.weight[p.a] <= 0 || s.weight[p.b] <= 0) continue;
    const double ratio = (s.observed[p.a] - s.observed[p.b]).norm() / (s.scale * p.rest_mm);
    if (ratio < 0.7 || ratio > 1.3) result.bones_off.push_back(s.set.joints[p.a] + "-" + s.set.joints[p.b]);
  }
  s.place_held(x);
  s.frames.push(x);
  s.smooth_frames();
  ++s.pushed;
  return result;
}

bool TrackerForecaster::ready() const { return static_cast<int>(state_->fitted()) >= kWarmFrames; }
bool TrackerForecaster::warming() const {
  return static_cast<int>(state_->fitted()) < state_->model->config().seed_length;
}
int64_t TrackerForecaster::frames_pushed() const { return state_->pushed; }
const JointSet& TrackerForecaster::joint_set() const { return state_->set; }
double TrackerForecaster::scale() const { return state_->positions ? state_->positions->scale() : state_->scale; }

void TrackerForecaster::reset() {
  State& s = *state_;
  s.frames.clear();
  s.smoothed.clear();
  if (s.positions) s.positions->reset();
  s.pushed = 0;
  s.timed = false;
  s.last_grid_ms = 0;
}

// The fits smoothed over time (smoothing.hpp), at a half-width from the fit's running RMS:
// none for clean positions, more as the RMS says the tracker is noisier. Joint rotations are
// smoothed as their exp-maps (continuous: each fit starts from the last), the root's rotation
// as exp-maps relative to the frame's own (so a turned input smooths turned), its position as
// it is.
void TrackerForecaster::State::smooth_frames() {
  const int n = static_cast<int>(frames.size());
  const int h = std::min(smoothing_half_width(rms_mean, kCleanRmsMm, kMmPerSmoothingFrame), (n - 1) / 2);
  smoothed.clear();
  if (h == 0) {
    for (int i = 0; i < n; ++i) smoothed.push(frames[static_cast<size_t>(i)]);
    return;
  }
  Params& y = work.probe;  // (free here: the fit is done)
  std::array<double, 2 * kMaxSmoothingFrames + 1> weights;
  for (int i = 0; i < n; ++i) {
    const int first = local_polynomial_weights(i, n, h, weights.data());
    const Params& centre = frames[static_cast<size_t>(i)];
    const Mat3 m = column_rotation(centre.data() + 3);
    y.setZero();
    Vec3 turn = Vec3::Zero();
    for (int k = first; k <= first + 2 * h; ++k) {
      const double w = weights[static_cast<size_t>(k - first)];
      const Params& xk = frames[static_cast<size_t>(k)];
      y += w * xk;
      const Eigen::AngleAxisd rel(Mat3(m.transpose() * column_rotation(xk.data() + 3)));
      turn += w * rel.angle() * rel.axis();
    }
    const double angle = turn.norm();
    const Mat3 root = angle > 0 ? Mat3(m * Eigen::AngleAxisd(angle, turn / angle).toRotationMatrix()) : m;
    const Eigen::AngleAxisd aa(Mat3(root.transpose()));
    for (int d = 0; d < 3; ++d) y[3 + d] = aa.angle() * aa.axis()(d);
    smoothed.push(y);
  }
}

// The seed as the model reads it. An absolute root (CMU) is turned about the vertical so
// that the last frame faces the training data's mean heading (0), and moved so that its root
// is at the training data's mean position, height included: a tracker's origin is wherever
// its camera is, not on the floor. g and shift put the model's frame back into the world:
// world = g model + shift. A delta root (Human3.6M) is already free of both: its first frame
// is its own reference.
void TrackerForecaster::State::seed_raw(Mat3& g, Vec3& shift, float* raw) const {
  const int dim = sk.raw_dim;
  const size_t seed = static_cast<size_t>(model->config().seed_length);
  const size_t count = std::min(frames.size(), seed);
  const size_t skip = frames.size() - count;  // a frame before the seed, when there is one
  // Warming: fewer frames than the seed; the first is repeated before them (not moving).
  const size_t pad = seed - count;
  const bool delta = sk.root_encoding == RootEncoding::kDelta;
  const Params& last = smoothed.back();
  const Mat3 to_model = about_vertical(-heading(column_rotation(last.data() + 3)));
  const Vec3 mean_floor(prior.prior_mean[0] * sk.root_mm, prior.prior_mean[1] * sk.root_mm,
                        prior.prior_mean[2] * sk.root_mm);
  const Vec3 last_floor(last[0], last[1], last[2]);
  g = delta ? Mat3::Identity() : Mat3(to_model.transpose());
  shift = delta ? Vec3::Zero() : Vec3(last_floor - g * mean_floor);
  raw_frames(smoothed, skip, count, g, shift, raw + pad * static_cast<size_t>(dim));
  for (size_t f = 0; f < pad; ++f) {
    float* out = raw + f * static_cast<size_t>(dim);
    std::copy(raw + pad * dim, raw + (pad + 1) * dim, out);
    if (delta) std::fill(out, out + 6, 0.f);  // standing still
  }
}

// Fits [skip, skip + count) as raw poses, world = g model + shift.
void TrackerForecaster::State::raw_frames(const FitRing& ring, size_t skip, size_t count, const Mat3& g,
                                          const Vec3& shift, float* raw) const {
  const int dim = sk.raw_dim;
  const bool delta = sk.root_encoding == RootEncoding::kDelta;
  const double steps = delta ? static_cast<double>(model->config().frame_ms) / sk.root_delta_ms : 1.0;
  for (size_t f = 0; f < count; ++f) {
    const Params& x = ring[skip + f];
    float* out = raw + f * static_cast<size_t>(dim);
    for (int d = 6; d < dim; ++d) out[d] = static_cast<float>(x[d]);
    const Mat3 root = column_rotation(x.data() + 3);
    const Vec3 t(x[0], x[1], x[2]);
    if (!delta) {
      const Vec3 tm = g.transpose() * (t - shift);
      for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(tm(c) / sk.root_mm);
      const float* near = f > 0 ? out - dim + 3 : out + 3;
      const float zero[3] = {0, 0, 0};
      rotation_to_expmap((g.transpose() * root).transpose(), f > 0 ? near : zero, out + 3);
      continue;
    }
    if (skip + f == 0) {  // its own reference
      std::fill(out, out + 6, 0.f);
      continue;
    }
    const Params& before = ring[skip + f - 1];
    const Mat3 prev_root = column_rotation(before.data() + 3);
    const Vec3 v = prev_root.transpose() * (t - Vec3(before[0], before[1], before[2])) / (steps * sk.root_mm);
    for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(v(c));
    // Row form: R = D R_prev, so D = R R_prev^T; column form: m_diff = prev^T root.
    const float* near = f > 0 ? out - dim + 3 : out + 3;  // (out + 3: zeros, not yet written)
    const float near_turn[3] = {static_cast<float>(steps * near[0]), static_cast<float>(steps * near[1]),
                                static_cast<float>(steps * near[2])};
    rotation_to_expmap((prev_root.transpose() * root).transpose(), near_turn, out + 3);
    for (int c = 3; c < 6; ++c) out[c] = static_cast<float>(out[c] / steps);
  }
}

std::vector<float> TrackerForecaster::forecast(int horizon) {
  std::vector<float> out(static_cast<size_t>(std::max(horizon, 0)) * state_->resolved.size() * 3);
  forecast(horizon, out.data());
  return out;
}

void TrackerForecaster::forecast(int horizon, float* out) {
  State& s = *state_;
  const Config& cfg = s.model->config();
  if (!ready())
    throw Error("forecast: " + std::to_string(s.fitted()) + " frames pushed, a forecast needs " +
                std::to_string(kWarmFrames) + " (and " + std::to_string(cfg.seed_length) + " to be past warming)");
  if (horizon < 1) throw Error("forecast: horizon must be >= 1, got " + std::to_string(horizon));
  if (s.positions) {
    const std::vector<Vec3>& world = s.positions->forecast(horizon);
    for (size_t i = 0; i < static_cast<size_t>(horizon) * s.resolved.size(); ++i) s.to_caller(world[i], out + 3 * i);
    return;
  }
  Mat3 g;
  Vec3 shift;
  s.seed_raw(g, shift, s.work.seed.data());
  // The longest horizon asked so far: a control loop's fixed one allocates once.
  std::vector<float>& future = s.work.future;
  if (future.size() < static_cast<size_t>(horizon) * cfg.raw_dim)
    future.resize(static_cast<size_t>(horizon) * cfg.raw_dim);
  s.forecaster.forecast(s.work.seed.data(), 1, horizon, future.data());
  const bool delta = s.sk.root_encoding == RootEncoding::kDelta;
  const double steps = delta ? static_cast<double>(cfg.frame_ms) / s.sk.root_delta_ms : 1.0;
  Mat3 root = column_rotation(s.smoothed.back().data() + 3);
  Vec3 t(s.smoothed.back()[0], s.smoothed.back()[1], s.smoothed.back()[2]);
  Params& x = s.work.pose_params;
  Pose pose;
  for (int f = 0; f < horizon; ++f) {
    const float* r = future.data() + static_cast<size_t>(f) * cfg.raw_dim;
    for (int d = 0; d < cfg.raw_dim; ++d) x[d] = r[d];
    if (delta) {  // world_positions' integration, column form
      const double turn[3] = {steps * r[3], steps * r[4], steps * r[5]};
      t += steps * s.sk.root_mm * (root * Vec3(r[0], r[1], r[2]));
      root = root * column_rotation(turn);
    } else {
      root = g * column_rotation(x.data() + 3);
      t = g * (s.sk.root_mm * Vec3(r[0], r[1], r[2])) + shift;
    }
    Eigen::AngleAxisd aa(Mat3(root.transpose()));
    const Vec3 e = aa.angle() * aa.axis();
    for (int c = 0; c < 3; ++c) x[c] = t(c), x[3 + c] = e(c);
    pose_of(s.sk, s.scale, x.data(), pose);
    for (size_t j = 0; j < s.resolved.size(); ++j) {
      float* o = out + (static_cast<size_t>(f) * s.resolved.size() + j) * 3;
      const ResolvedJoint& rj = s.resolved[j];
      if (!rj.attached) {
        s.to_caller(landmark(rj, pose), o);
      } else if (s.attach_weight[j] > 0) {
        const int c = rj.weights.front().first;
        s.to_caller(pose.position[c] + s.scale * pose.rotation[c] * (s.attach_sum[j] / s.attach_weight[j]), o);
      } else {
        std::fill(o, o + 3, std::numeric_limits<float>::quiet_NaN());  // never seen: nothing to carry
      }
    }
  }
}

std::vector<float> TrackerForecaster::fitted_raw(int frames) const {
  const State& s = *state_;
  if (s.positions) {
    if (frames < 0 || static_cast<size_t>(frames) > s.positions->frames())
      throw Error("fitted_raw: " + std::to_string(frames) + " frames asked, " + std::to_string(s.positions->frames()) +
                  " kept");
    std::vector<float> kept(static_cast<size_t>(frames) * static_cast<size_t>(s.model->config().raw_dim));
    s.positions->model_frames(static_cast<size_t>(frames), kept.data());
    return kept;
  }
  if (frames < 0 || static_cast<size_t>(frames) > s.frames.size())
    throw Error("fitted_raw: " + std::to_string(frames) + " frames asked, " + std::to_string(s.frames.size()) +
                " kept");
  std::vector<float> raw(static_cast<size_t>(frames) * static_cast<size_t>(s.sk.raw_dim));
  s.raw_frames(s.frames, s.frames.size() - static_cast<size_t>(frames), static_cast<size_t>(frames), Mat3::Identity(),
               Vec3::Zero(), raw.data());
  return raw;
}

std::vector<float> TrackerForecaster::solved_seed() const {
  if (state_->positions) {
    if (state_->positions->frames() == 0) return {};
    const Config& cfg = state_->model->config();
    std::vector<float> seed(static_cast<size_t>(cfg.seed_length) * static_cast<size_t>(cfg.raw_dim));
    state_->positions->seed(seed.data());
    return seed;
  }
  if (state_->frames.empty()) return {};
  Mat3 g;
  Vec3 shift;
  std::vector<float> raw(state_->work.seed.size());
  state_->seed_raw(g, shift, raw.data());
  return raw;
}

}  // namespace convmotion
