#include "locoman/calibration/segment_lengths.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace locoman::calibration {
namespace {

using mocap::Joint;
using mocap::Segment;

constexpr size_t seg(Segment s) { return static_cast<size_t>(s); }

// r = (p_c - p_p - R_p o) / sigma; dr/do = -R_p / sigma.
class OffsetCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  OffsetCost(const Eigen::Vector3d& d, const Eigen::Matrix3d& R, double sigma) : d_(d), R_(R), inv_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> o(p[0]);
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = inv_ * (d_ - R_ * o);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[0]);
      J = -inv_ * R_;
    }
    return true;
  }

 private:
  Eigen::Vector3d d_;
  Eigen::Matrix3d R_;
  double inv_;
};

// Soft mirror prior: r = (o_left - M o_right) / sigma, M = diag(1, -1, 1).
class MirrorCost final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  explicit MirrorCost(double sigma) : inv_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    residuals[0] = inv_ * (p[0][0] - p[1][0]);
    residuals[1] = inv_ * (p[0][1] + p[1][1]);
    residuals[2] = inv_ * (p[0][2] - p[1][2]);
    if (jacobians != nullptr) {
      if (jacobians[0] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[0]);
        J = inv_ * Eigen::Matrix3d::Identity();
      }
      if (jacobians[1] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
        J = inv_ * Eigen::Vector3d(-1.0, 1.0, -1.0).asDiagonal().toDenseMatrix();
      }
    }
    return true;
  }

 private:
  double inv_;
};

bool posesFinite(const mocap::HumanSample& s) {
  if (!s.has_segment_poses) return false;
  for (int i = 0; i < mocap::kNumSegments; ++i) {
    if (!s.segment_position[static_cast<size_t>(i)].allFinite() ||
        !s.segment_orientation[static_cast<size_t>(i)].coeffs().allFinite()) {
      return false;
    }
  }
  return true;
}

// Left/right mirror pairs of MVN joints (right, left).
constexpr std::array<std::pair<Joint, Joint>, 8> kMirrorPairs = {{
    {Joint::kRightT4Shoulder, Joint::kLeftT4Shoulder},
    {Joint::kRightShoulder, Joint::kLeftShoulder},
    {Joint::kRightElbow, Joint::kLeftElbow},
    {Joint::kRightWrist, Joint::kLeftWrist},
    {Joint::kRightHip, Joint::kLeftHip},
    {Joint::kRightKnee, Joint::kLeftKnee},
    {Joint::kRightAnkle, Joint::kLeftAnkle},
    {Joint::kRightBallFoot, Joint::kLeftBallFoot},
}};

}  // namespace

void SegmentLengthSettings::validate() const {
  auto positive = [](double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("segment lengths: ") + field + ": expected a finite number > 0, got " +
                                  std::to_string(v));
    }
  };
  positive(position_sigma, "position_sigma");
  positive(huber, "huber");
  positive(integrity_rms, "integrity_rms");
  positive(reference_window, "reference_window");
  if (!(symmetry_sigma >= 0.0) || !std::isfinite(symmetry_sigma)) {
    throw std::invalid_argument("segment lengths: symmetry_sigma: expected a finite number >= 0, got " +
                                std::to_string(symmetry_sigma));
  }
  if (max_frames < 10) {
    throw std::invalid_argument("segment lengths: max_frames: expected an integer >= 10, got " +
                                std::to_string(max_frames));
  }
}

SegmentLengths estimateSegmentLengths(const std::vector<mocap::HumanSample>& samples,
                                      const SegmentLengthSettings& settings, int first) {
  settings.validate();
  const auto t_start = std::chrono::steady_clock::now();
  std::vector<size_t> valid;
  for (size_t i = static_cast<size_t>(std::max(0, first)); i < samples.size(); ++i) {
    if (posesFinite(samples[i])) valid.push_back(i);
  }
  if (valid.size() < 10) {
    throw std::invalid_argument("segment lengths: " + std::to_string(valid.size()) +
                                " samples have finite segment positions and orientations; expected at least 10 (does "
                                "the recording have a pos/ stream?)");
  }
  // Evenly spread frames.
  std::vector<size_t> frames;
  const size_t n = std::min(valid.size(), static_cast<size_t>(settings.max_frames));
  for (size_t k = 0; k < n; ++k) frames.push_back(valid[(k * (valid.size() - 1)) / std::max<size_t>(1, n - 1)]);
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());

  SegmentLengths out;
  out.frames_used = static_cast<int>(frames.size());
  std::array<Eigen::Vector3d, mocap::kNumJoints> offset;
  // Initial value: the mean offset (exact on rigid data).
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const size_t i : frames) {
      const auto& s = samples[i];
      sum += s.segment_orientation[seg(js.parent)].toRotationMatrix().transpose() *
             (s.segment_position[seg(js.child)] - s.segment_position[seg(js.parent)]);
    }
    offset[static_cast<size_t>(j)] = sum / static_cast<double>(frames.size());
  }

  // One small problem per joint (the offsets are independent but for the soft mirror prior, which couples each
  // left/right pair: those pairs are solved together).
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.check_gradients = settings.check_gradients;
  so.gradient_check_relative_precision = 1e-6;
  std::array<int, mocap::kNumJoints> partner{};
  std::array<bool, mocap::kNumJoints> is_left{};
  partner.fill(-1);
  if (settings.symmetry_sigma > 0.0) {
    for (const auto& [right, left] : kMirrorPairs) {
      partner[static_cast<size_t>(right)] = static_cast<int>(left);
      partner[static_cast<size_t>(left)] = static_cast<int>(right);
      is_left[static_cast<size_t>(left)] = true;
    }
  }
  std::array<bool, mocap::kNumJoints> done{};
  for (int j0 = 0; j0 < mocap::kNumJoints; ++j0) {
    if (done[static_cast<size_t>(j0)]) continue;
    std::vector<int> group = {j0};
    if (partner[static_cast<size_t>(j0)] >= 0) group.push_back(partner[static_cast<size_t>(j0)]);
    ceres::Problem problem;
    for (const int j : group) {
      done[static_cast<size_t>(j)] = true;
      const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
      double* o = offset[static_cast<size_t>(j)].data();
      for (const size_t i : frames) {
        const auto& s = samples[i];
        problem.AddResidualBlock(
            new OffsetCost(s.segment_position[seg(js.child)] - s.segment_position[seg(js.parent)],
                           s.segment_orientation[seg(js.parent)].toRotationMatrix(), settings.position_sigma),
            new ceres::HuberLoss(settings.huber), o);
      }
    }
    if (group.size() == 2) {
      // Mirror prior: the left offset against the right one.
      const int left = is_left[static_cast<size_t>(group[0])] ? group[0] : group[1];
      const int right = left == group[0] ? group[1] : group[0];
      problem.AddResidualBlock(new MirrorCost(settings.symmetry_sigma), nullptr,
                               offset[static_cast<size_t>(left)].data(), offset[static_cast<size_t>(right)].data());
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    out.iterations = std::max(out.iterations, static_cast<int>(summary.iterations.size()));
    if (summary.termination_type != ceres::CONVERGENCE && out.converged) {
      out.converged = false;
      out.solver_message = std::string(mocap::kJointNames[static_cast<size_t>(j0)]) + ": " + summary.message;
    }
  }

  std::ostringstream bad;
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
    JointOffset& jo = out.joints[static_cast<size_t>(j)];
    jo.joint = static_cast<Joint>(j);
    jo.offset = offset[static_cast<size_t>(j)];
    jo.length = jo.offset.norm();
    double sq = 0.0, dsum = 0.0, dsq = 0.0;
    for (const size_t i : frames) {
      const auto& s = samples[i];
      const Eigen::Vector3d d = s.segment_position[seg(js.child)] - s.segment_position[seg(js.parent)];
      sq += (d - s.segment_orientation[seg(js.parent)].toRotationMatrix() * jo.offset).squaredNorm();
      dsum += d.norm();
      dsq += d.squaredNorm();
    }
    const double nf = static_cast<double>(frames.size());
    jo.residual_rms = std::sqrt(sq / nf);
    jo.length_sigma = jo.residual_rms / std::sqrt(nf);
    const double mean = dsum / nf;
    jo.distance_spread = std::sqrt(std::max(0.0, dsq / nf - mean * mean));
    out.worst_residual_rms = std::max(out.worst_residual_rms, jo.residual_rms);
    if (jo.residual_rms > settings.integrity_rms) {
      out.rigid = false;
      bad << (bad.tellp() > 0 ? ", " : "") << mocap::kJointNames[static_cast<size_t>(j)] << " "
          << 1000.0 * jo.residual_rms << " mm";
    }
  }
  if (!out.rigid) {
    out.message = "the segment offsets are not constant (residual RMS above " +
                  std::to_string(1000.0 * settings.integrity_rms) + " mm: " + bad.str() +
                  "): the stream is not MVN-rigid (corrupted, mis-aligned streams, or an optical/BVH source)";
  }

  // Reference pose: the mean over the first reference_window seconds.
  const double t0 = samples[valid.front()].t;
  double waist_z = 0.0, ankle_l = 0.0, ankle_r = 0.0;
  int nref = 0;
  for (const size_t i : valid) {
    const auto& s = samples[i];
    if (s.t - t0 > settings.reference_window && nref > 0) break;
    waist_z += 0.5 * (s.segment_position[seg(Segment::kPelvis)].z() + s.segment_position[seg(Segment::kL5)].z());
    ankle_l += s.segment_position[seg(Segment::kLeftFoot)].z();
    ankle_r += s.segment_position[seg(Segment::kRightFoot)].z();
    ++nref;
  }
  waist_z /= nref;
  out.ankle_height_left = ankle_l / nref;
  out.ankle_height_right = ankle_r / nref;
  auto len = [&](Joint j) { return out.joints[static_cast<size_t>(j)].length; };
  out.chain_length[static_cast<size_t>(index(Chain::kHead))] = 0.5 * len(Joint::kL5S1) + len(Joint::kL4L3) +
                                                               len(Joint::kL1T12) + len(Joint::kT9T8) +
                                                               len(Joint::kT1C7) + len(Joint::kC1Head);
  out.chain_length[static_cast<size_t>(index(Chain::kLeftArm))] = len(Joint::kLeftElbow) + len(Joint::kLeftWrist);
  out.chain_length[static_cast<size_t>(index(Chain::kRightArm))] = len(Joint::kRightElbow) + len(Joint::kRightWrist);
  out.chain_length[static_cast<size_t>(index(Chain::kLeftLeg))] =
      len(Joint::kLeftKnee) + len(Joint::kLeftAnkle);
  out.chain_length[static_cast<size_t>(index(Chain::kRightLeg))] =
      len(Joint::kRightKnee) + len(Joint::kRightAnkle);
  out.chain_length[static_cast<size_t>(index(Chain::kPelvisHeight))] = waist_z;
  out.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

std::array<double, kNumChains> robotChainLengths(const model::RobotModel& model, const model::RobotFrames& frames,
                                                 const Eigen::VectorXd& q_home,
                                                 const std::array<std::vector<std::string>, kNumChains - 1>& chain_frames) {
  std::array<double, kNumChains> out{};
  model::KinematicsData data(model);
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model.nv());
  data.update(model, model.zeroConfiguration(), v0);
  for (int c = 0; c < kNumChains - 1; ++c) {
    const auto& list = chain_frames[static_cast<size_t>(c)];
    if (list.size() < 2) {
      throw std::invalid_argument("robot chain lengths: chain '" + std::string(kChainNames[static_cast<size_t>(c)]) +
                                  "' needs at least 2 frames, got " + std::to_string(list.size()));
    }
    double sum = 0.0;
    Eigen::Vector3d prev = data.framePose(model, model.frameId(list.front())).translation();
    for (size_t k = 1; k < list.size(); ++k) {
      const Eigen::Vector3d p = data.framePose(model, model.frameId(list[k])).translation();
      sum += (p - prev).norm();
      prev = p;
    }
    out[static_cast<size_t>(c)] = sum;
  }
  if (q_home.size() != model.nq()) {
    throw std::invalid_argument("robot chain lengths: q_home has " + std::to_string(q_home.size()) +
                                " entries, expected nq = " + std::to_string(model.nq()));
  }
  data.update(model, q_home, v0);
  const double waist = data.framePose(model, model.frameId(frames.waist)).translation().z();
  const double lsole = data.framePose(model, model.frameId(frames.left_sole)).translation().z();
  const double rsole = data.framePose(model, model.frameId(frames.right_sole)).translation().z();
  out[static_cast<size_t>(index(Chain::kPelvisHeight))] = waist - std::min(lsole, rsole);
  return out;
}

}  // namespace locoman::calibration
