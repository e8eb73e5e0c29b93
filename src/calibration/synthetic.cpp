#include "locoman/calibration/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace locoman::calibration {
namespace {

using mocap::Joint;
using mocap::Segment;
using Angles = std::array<Eigen::Vector3d, mocap::kNumJoints>;

constexpr double kPi = 3.14159265358979323846;

double minJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

bool usable(const mocap::HumanSample& s) {
  if (!s.has_joint_angles || !s.has_segment_poses) return false;
  for (const auto& a : s.joint_angles) {
    if (!a.allFinite()) return false;
  }
  return s.segment_orientation[static_cast<size_t>(Segment::kPelvis)].coeffs().allFinite();
}

// A source motion: times from 0, joint angles, pelvis attitude with the first sample's heading removed.
struct Source {
  std::vector<double> t;
  std::vector<Angles> theta;
  std::vector<Eigen::Quaterniond> pelvis;
  [[nodiscard]] double duration() const { return t.empty() ? 0.0 : t.back(); }
  void at(double tau, Angles& th, Eigen::Quaterniond& q) const {
    if (tau <= 0.0 || t.size() == 1) {
      th = theta.front();
      q = pelvis.front();
      return;
    }
    if (tau >= t.back()) {
      th = theta.back();
      q = pelvis.back();
      return;
    }
    const auto it = std::upper_bound(t.begin(), t.end(), tau);
    const size_t k = static_cast<size_t>(it - t.begin()) - 1;
    const double w = (tau - t[k]) / (t[k + 1] - t[k]);
    for (size_t j = 0; j < th.size(); ++j) th[j] = (1.0 - w) * theta[k][j] + w * theta[k + 1][j];
    q = pelvis[k].slerp(w, pelvis[k + 1]);
  }
};

Source makeSource(const std::vector<mocap::HumanSample>& rec) {
  Source s;
  double t0 = 0.0, yaw0 = 0.0;
  for (const auto& x : rec) {
    if (!usable(x)) continue;
    const Eigen::Quaterniond q = x.segment_orientation[static_cast<size_t>(Segment::kPelvis)].normalized();
    if (s.t.empty()) {
      t0 = x.t;
      const Eigen::Vector3d fwd = q.toRotationMatrix().col(0);
      yaw0 = std::atan2(fwd.y(), fwd.x());
    }
    if (!s.t.empty() && !(x.t - t0 > s.t.back())) continue;
    s.t.push_back(x.t - t0);
    s.theta.push_back(x.joint_angles);
    s.pelvis.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(-yaw0, Eigen::Vector3d::UnitZ())) * q);
  }
  if (s.t.size() < 2) throw std::invalid_argument("synthesize: a source recording has fewer than 2 usable samples");
  return s;
}

// Excited components: joint, component (x 0, y 1, z 2), bias, amplitude (rad). The motion is
// bias + amplitude * m(t), m in [-1, 1], added to the N-pose.
struct Excitation {
  Joint joint;
  int component;
  double bias;
  double amplitude;
};
const std::vector<Excitation>& excitations() {
  static const std::vector<Excitation> e = {
      {Joint::kRightShoulder, 2, 0.6, 0.6},  {Joint::kRightShoulder, 0, 0.5, 0.45}, {Joint::kRightShoulder, 1, 0.0, 0.4},
      {Joint::kLeftShoulder, 2, 0.6, 0.6},   {Joint::kLeftShoulder, 0, 0.5, 0.45},  {Joint::kLeftShoulder, 1, 0.0, 0.4},
      {Joint::kRightElbow, 2, 0.7, 0.6},     {Joint::kLeftElbow, 2, 0.7, 0.6},
      {Joint::kRightWrist, 0, 0.0, 0.3},     {Joint::kRightWrist, 1, 0.0, 0.3},     {Joint::kRightWrist, 2, 0.0, 0.3},
      {Joint::kLeftWrist, 0, 0.0, 0.3},      {Joint::kLeftWrist, 1, 0.0, 0.3},      {Joint::kLeftWrist, 2, 0.0, 0.3},
      {Joint::kL5S1, 2, 0.0, 0.05},          {Joint::kL4L3, 2, 0.15, 0.15},         {Joint::kL1T12, 2, 0.15, 0.15},
      {Joint::kT9T8, 2, 0.15, 0.15},         {Joint::kL4L3, 0, 0.0, 0.15},          {Joint::kL1T12, 0, 0.0, 0.15},
      {Joint::kT9T8, 0, 0.0, 0.15},          {Joint::kL4L3, 1, 0.0, 0.2},           {Joint::kL1T12, 1, 0.0, 0.2},
      {Joint::kT9T8, 1, 0.0, 0.2},          {Joint::kT1C7, 2, 0.0, 0.1},           {Joint::kC1Head, 2, 0.0, 0.35},
      {Joint::kC1Head, 0, 0.0, 0.25},        {Joint::kC1Head, 1, 0.0, 0.5},
      {Joint::kRightHip, 2, 0.3, 0.3},       {Joint::kRightHip, 0, 0.0, 0.15},      {Joint::kRightHip, 1, 0.0, 0.15},
      {Joint::kLeftHip, 2, 0.3, 0.3},        {Joint::kLeftHip, 0, 0.0, 0.15},       {Joint::kLeftHip, 1, 0.0, 0.15},
      {Joint::kRightKnee, 2, 0.45, 0.45},    {Joint::kLeftKnee, 2, 0.45, 0.45},
      {Joint::kRightAnkle, 2, 0.0, 0.2},     {Joint::kRightAnkle, 0, 0.0, 0.1},
      {Joint::kLeftAnkle, 2, 0.0, 0.2},      {Joint::kLeftAnkle, 0, 0.0, 0.1},
  };
  return e;
}

// Joints each chain's `frozen` flag holds at the N-pose.
std::vector<Joint> chainJoints(Chain c) {
  switch (c) {
    case Chain::kHead:
      return {Joint::kL5S1, Joint::kL4L3, Joint::kL1T12, Joint::kT9T8, Joint::kT1C7, Joint::kC1Head};
    case Chain::kLeftArm:
      return {Joint::kLeftT4Shoulder, Joint::kLeftShoulder, Joint::kLeftElbow, Joint::kLeftWrist};
    case Chain::kRightArm:
      return {Joint::kRightT4Shoulder, Joint::kRightShoulder, Joint::kRightElbow, Joint::kRightWrist};
    case Chain::kLeftLeg:
      return {Joint::kLeftHip, Joint::kLeftKnee, Joint::kLeftAnkle, Joint::kLeftBallFoot};
    case Chain::kRightLeg:
      return {Joint::kRightHip, Joint::kRightKnee, Joint::kRightAnkle, Joint::kRightBallFoot};
    case Chain::kPelvisHeight:
      return {};
  }
  return {};
}

}  // namespace

std::array<Eigen::Vector3d, mocap::kNumJoints> referencePoseFromRobot(const retarget::JointMap& map,
                                                                    const std::vector<std::string>& joint_names,
                                                                    const Eigen::VectorXd& q,
                                                                    std::array<Eigen::Vector3d, mocap::kNumJoints> nominal) {
  for (const auto& e : map.entries) {
    const auto it = std::find(joint_names.begin(), joint_names.end(), e.robot_joint);
    if (it == joint_names.end() || e.terms.empty()) continue;
    const double v = q[it - joint_names.begin()];
    for (const auto& t : e.terms) {
      nominal[static_cast<size_t>(t.joint)][t.component] = t.sign * v / static_cast<double>(e.terms.size());
    }
  }
  return nominal;
}

std::array<std::array<bool, 3>, mocap::kNumJoints> mappedComponents(const retarget::JointMap& map) {
  std::array<std::array<bool, 3>, mocap::kNumJoints> m{};
  for (const auto& e : map.entries) {
    for (const auto& t : e.terms) m[static_cast<size_t>(t.joint)][static_cast<size_t>(t.component)] = true;
  }
  return m;
}

MvnSkeleton subjectSkeleton(const MvnSkeleton& source, const SyntheticSubject& subject) {
  if (!(subject.height > 0.5) || !(subject.height < 3.0)) {
    throw std::invalid_argument("synthesize: subject height " + std::to_string(subject.height) +
                                " m, expected 0.5 .. 3 m");
  }
  MvnSkeleton s = source.scaled(subject.height / source.height);
  MvnJointModel& wrist = s.joints[static_cast<size_t>(Joint::kLeftWrist)];
  wrist.offset += subject.left_forearm_extra * wrist.offset.normalized();
  return s;
}

SyntheticRecording synthesize(const MvnSkeleton& skeleton, const SyntheticSubject& subject,
                              const SyntheticMotion& motion, const SyntheticCorruption& corruption,
                              const std::vector<std::vector<mocap::HumanSample>>& sources) {
  if (!(motion.rate > 0.0) || !(motion.duration > 0.0) || !(motion.npose >= 0.0) || !(motion.tpose >= 0.0)) {
    throw std::invalid_argument("synthesize: rate and duration must be > 0, npose and tpose >= 0");
  }
  std::vector<Source> src;
  for (const auto& r : sources) src.push_back(makeSource(r));
  if (motion.use_sources && src.empty()) throw std::invalid_argument("synthesize: use_sources needs a source");

  SyntheticRecording out;
  out.skeleton = subjectSkeleton(skeleton, subject);
  const MvnSkeleton& sk = out.skeleton;

  // N-pose: the first source's first sample (else MVN's zero), T-pose: arms abducted to 80 degrees, elbows straight.
  Angles theta_n{};
  for (auto& a : theta_n) a.setZero();
  Eigen::Quaterniond q_n = Eigen::Quaterniond::Identity();
  if (!src.empty()) {
    theta_n = src.front().theta.front();
    q_n = src.front().pelvis.front();
  }
  if (motion.reference) theta_n = *motion.reference;
  Angles theta_t = theta_n;
  theta_t[static_cast<size_t>(Joint::kLeftShoulder)].x() = 80.0 * kPi / 180.0;
  theta_t[static_cast<size_t>(Joint::kRightShoulder)].x() = 80.0 * kPi / 180.0;
  theta_t[static_cast<size_t>(Joint::kLeftElbow)].z() = 0.0;
  theta_t[static_cast<size_t>(Joint::kRightElbow)].z() = 0.0;

  // Multi-sine: per excited component three sines of random frequency (0.08-0.35 Hz) and phase.
  std::mt19937_64 rng(motion.seed * 7919 + 17);
  std::uniform_real_distribution<double> freq(0.08, 0.35), phase(0.0, 2.0 * kPi);
  struct Sines {
    std::array<double, 3> f, p;
  };
  std::vector<Sines> sines;
  for (size_t k = 0; k < excitations().size(); ++k) {
    Sines s{};
    for (int m = 0; m < 3; ++m) {
      s.f[static_cast<size_t>(m)] = freq(rng);
      s.p[static_cast<size_t>(m)] = phase(rng);
    }
    sines.push_back(s);
  }
  // The sources' timeline: each source's motion relative to its own first sample (joint-angle deltas, pelvis
  // attitude change), played in turn with 1 s min-jerk blends back to zero between them, looped, and added to the
  // reference pose (the delta retargeting sees only these changes).
  auto sourceAt = [&](double tau, Angles& th, Eigen::Quaterniond& q) {
    th = theta_n;
    q = q_n;
    if (src.empty()) return;
    double total = 0.0;
    for (const auto& x : src) total += x.duration() + 1.0;
    tau = std::fmod(std::max(0.0, tau), total);
    for (size_t i = 0; i < src.size(); ++i) {
      const Source& x = src[i];
      Angles a{};
      Eigen::Quaterniond qa;
      double w = 1.0;
      if (tau < x.duration()) {
        x.at(tau, a, qa);
      } else if (tau < x.duration() + 1.0) {
        x.at(x.duration(), a, qa);
        w = 1.0 - minJerk(tau - x.duration());
      } else {
        tau -= x.duration() + 1.0;
        continue;
      }
      for (size_t j = 0; j < th.size(); ++j) th[j] += w * (a[j] - x.theta.front()[j]);
      q = q_n * Eigen::Quaterniond::Identity().slerp(w, x.pelvis.front().conjugate() * qa);
      return;
    }
  };
  const double t_free = motion.npose + (motion.tpose > 0.0 ? motion.tpose + 2.0 : 0.0);
  const double t_end_free = t_free + motion.duration;
  const double t_total = t_end_free + 1.0 + motion.npose;
  auto freeAt = [&](double tau, Angles& th, Eigen::Quaterniond& q) {
    sourceAt(tau, th, q);
    if (!motion.use_sources) {
      th = theta_n;
      q = q_n;
    }
    const double env = minJerk(tau / 2.0) * minJerk((motion.duration - tau) / 2.0);
    for (size_t k = 0; k < excitations().size(); ++k) {
      const Excitation& e = excitations()[k];
      double m = 0.0;
      for (int i = 0; i < 3; ++i) {
        m += std::sin(2.0 * kPi * sines[k].f[static_cast<size_t>(i)] * tau + sines[k].p[static_cast<size_t>(i)]) / 3.0;
      }
      th[static_cast<size_t>(e.joint)][e.component] += motion.excitation * env * (e.bias + e.amplitude * m);
    }
  };
  auto poseAt = [&](double t, Angles& th, Eigen::Quaterniond& q) {
    const double a = motion.npose;
    if (t < a) {
      th = theta_n;
      q = q_n;
    } else if (motion.tpose > 0.0 && t < a + motion.tpose + 2.0) {
      const double u = t - a;
      double w = 0.0;
      if (u < 1.0) {
        w = minJerk(u);
      } else if (u < 1.0 + motion.tpose) {
        w = 1.0;
      } else {
        w = 1.0 - minJerk(u - 1.0 - motion.tpose);
      }
      for (size_t j = 0; j < th.size(); ++j) th[j] = (1.0 - w) * theta_n[j] + w * theta_t[j];
      q = q_n;
    } else if (t < t_end_free) {
      freeAt(t - t_free, th, q);
    } else if (t < t_end_free + 1.0) {
      Angles e{};
      Eigen::Quaterniond qe;
      freeAt(motion.duration, e, qe);
      const double w = minJerk(t - t_end_free);
      for (size_t j = 0; j < th.size(); ++j) th[j] = (1.0 - w) * e[j] + w * theta_n[j];
      q = qe.slerp(w, q_n);
    } else {
      th = theta_n;
      q = q_n;
    }
    // Postural sway (0.003 rad): a person never holds a pose exactly, so no two samples are identical (identical
    // samples are a frozen stream, a dropout).
    for (size_t j = 0; j < th.size(); ++j) {
      for (int k = 0; k < 3; ++k) th[j][k] += 0.003 * std::sin(2.0 * kPi * (0.21 + 0.013 * (3 * j + k)) * t + j + k);
    }
    // Still components, amplitude and frozen chains.
    if (motion.moving) {
      for (size_t j = 0; j < th.size(); ++j) {
        for (size_t k = 0; k < 3; ++k) {
          if (!(*motion.moving)[j][k]) th[j][static_cast<Eigen::Index>(k)] = theta_n[j][static_cast<Eigen::Index>(k)];
        }
      }
    }
    if (!motion.pelvis_attitude) q = q_n;
    for (size_t j = 0; j < th.size(); ++j) th[j] = theta_n[j] + motion.amplitude * (th[j] - theta_n[j]);
    q = q_n.slerp(motion.amplitude, q);
    for (const Chain c : kChains) {
      if (!motion.frozen[static_cast<size_t>(index(c))]) continue;
      for (const Joint j : chainJoints(c)) th[static_cast<size_t>(j)] = theta_n[static_cast<size_t>(j)];
    }
  };

  std::uniform_real_distribution<double> yaw_dist(-kPi, kPi);
  const double yaw0 = yaw_dist(rng);
  const int n = static_cast<int>(std::floor(t_total * motion.rate)) + 1;
  out.clean.resize(static_cast<size_t>(n));
  Angles th{};
  Eigen::Quaterniond q;
  for (int k = 0; k < n; ++k) {
    const double t = k / motion.rate;
    poseAt(t, th, q);
    mocap::HumanSample& s = out.clean[static_cast<size_t>(k)];
    s.t = t;
    sk.forward(Eigen::Vector3d::Zero(), q, th, s);
    const double lowest = std::min(s.segment_position[static_cast<size_t>(Segment::kLeftFoot)].z(),
                                   s.segment_position[static_cast<size_t>(Segment::kRightFoot)].z());
    const Eigen::Vector3d lift(0.0, 0.0, sk.ankle_height - lowest);
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw0 + corruption.heading_drift * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (size_t g = 0; g < s.segment_position.size(); ++g) {
      s.segment_position[g] = Rz * (s.segment_position[g] + lift);
      s.segment_orientation[g] = Eigen::Quaterniond(Rz * s.segment_orientation[g].toRotationMatrix()).normalized();
    }
  }
  // The heading drift belongs to the corrupted stream only: the clean one has the initial heading throughout.
  if (corruption.heading_drift != 0.0) {
    for (int k = 0; k < n; ++k) {
      auto& s = out.clean[static_cast<size_t>(k)];
      const Eigen::Matrix3d back = Eigen::AngleAxisd(-corruption.heading_drift * s.t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      out.samples.push_back(s);
      for (size_t g = 0; g < s.segment_position.size(); ++g) {
        s.segment_position[g] = back * s.segment_position[g];
        s.segment_orientation[g] = Eigen::Quaterniond(back * s.segment_orientation[g].toRotationMatrix()).normalized();
      }
    }
  } else {
    out.samples = out.clean;
  }

  // Corruption, one random stream per kind (so that e.g. the same seed with and without outliers has the same
  // noise and dropouts).
  std::mt19937_64 crng(corruption.seed * 104729 + 3);
  std::mt19937_64 orng(corruption.seed * 15485863 + 5);
  std::mt19937_64 drng(corruption.seed * 32452843 + 7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (auto& s : out.samples) {
    for (size_t g = 0; g < s.segment_position.size(); ++g) {
      if (corruption.position_noise > 0.0) {
        s.segment_position[g] += corruption.position_noise * Eigen::Vector3d(gauss(crng), gauss(crng), gauss(crng));
      }
      if (corruption.orientation_noise > 0.0) {
        const Eigen::Vector3d w = corruption.orientation_noise * Eigen::Vector3d(gauss(crng), gauss(crng), gauss(crng));
        s.segment_orientation[g] =
            (s.segment_orientation[g] * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitX())))
                .normalized();
      }
    }
    if (corruption.joint_angle_noise > 0.0) {
      for (auto& a : s.joint_angles) a += corruption.joint_angle_noise * Eigen::Vector3d(gauss(crng), gauss(crng), gauss(crng));
    }
  }
  const int burst = std::max(1, static_cast<int>(std::lround(corruption.outlier_burst * motion.rate)));
  if (corruption.outlier_share > 0.0) {
    const int bursts = std::max(1, static_cast<int>(std::lround(corruption.outlier_share * n / burst)));
    std::uniform_int_distribution<int> start(1, std::max(1, n - burst - 1));
    std::vector<bool> hit(static_cast<size_t>(n), false);
    for (int b = 0; b < bursts; ++b) {
      const int k0 = start(orng);
      std::array<Eigen::Vector3d, mocap::kNumSegments> off{};
      for (auto& o : off) o = corruption.outlier_magnitude * Eigen::Vector3d(unit(orng), unit(orng), unit(orng));
      for (int k = k0; k < std::min(n, k0 + burst); ++k) {
        auto& s = out.samples[static_cast<size_t>(k)];
        for (size_t g = 0; g < off.size(); ++g) s.segment_position[g] += off[g];
        hit[static_cast<size_t>(k)] = true;
      }
    }
    out.outlier_samples = static_cast<int>(std::count(hit.begin(), hit.end(), true));
  }
  if (corruption.dropouts > 0) {
    const int len = std::max(1, static_cast<int>(std::lround(corruption.dropout_duration * motion.rate)));
    // At random in the free motion (one per equal share of it), never at the latch sample.
    std::uniform_real_distribution<double> where(0.1, 0.9);
    for (int d = 0; d < corruption.dropouts; ++d) {
      const double centre = t_free + motion.duration * (d + where(drng)) / corruption.dropouts;
      const int k0 = std::clamp(static_cast<int>(centre * motion.rate) - len / 2, 1, n - 1);
      for (int k = k0; k < std::min(n, k0 + len); ++k) {
        auto& s = out.samples[static_cast<size_t>(k)];
        // The clean recording misses the same samples (its fit sees the same poses).
        auto& c = out.clean[static_cast<size_t>(k)];
        for (auto& p : c.segment_position) p.setConstant(std::numeric_limits<double>::quiet_NaN());
        for (auto& a : c.joint_angles) a.setConstant(std::numeric_limits<double>::quiet_NaN());
        if (d % 2 == 0) {
          for (auto& p : s.segment_position) p.setConstant(std::numeric_limits<double>::quiet_NaN());
          for (auto& a : s.joint_angles) a.setConstant(std::numeric_limits<double>::quiet_NaN());
        } else {
          const double t = s.t;
          s = out.samples[static_cast<size_t>(k0 - 1)];
          s.t = t;
        }
        ++out.dropout_samples;
      }
    }
  }
  return out;
}

}  // namespace locoman::calibration
