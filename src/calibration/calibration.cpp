#include "locoman/calibration/calibration.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "calibration/stage_r_problem.hpp"

namespace locoman::calibration {
namespace {

using mocap::Segment;
using Clock = std::chrono::steady_clock;

constexpr int kBootstrapIterations = 30;

double seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

constexpr size_t seg(Segment s) { return static_cast<size_t>(s); }
constexpr std::array<Segment, 11> kUsedSegments = {
    Segment::kPelvis,   Segment::kL5,        Segment::kHead,         Segment::kLeftHand,
    Segment::kRightHand, Segment::kLeftFoot, Segment::kRightFoot,    Segment::kLeftUpperArm,
    Segment::kRightUpperArm, Segment::kLeftUpperLeg, Segment::kRightUpperLeg};

bool sampleValid(const mocap::HumanSample& s) {
  if (!s.has_joint_angles || !s.has_segment_poses || !std::isfinite(s.t)) return false;
  for (const auto& a : s.joint_angles) {
    if (!a.allFinite()) return false;
  }
  for (const Segment g : kUsedSegments) {
    if (!s.segment_position[seg(g)].allFinite()) return false;
  }
  return true;
}

bool sameSample(const mocap::HumanSample& a, const mocap::HumanSample& b) {
  for (const Segment g : kUsedSegments) {
    if (a.segment_position[seg(g)] != b.segment_position[seg(g)]) return false;
  }
  for (size_t j = 0; j < a.joint_angles.size(); ++j) {
    if (a.joint_angles[j] != b.joint_angles[j]) return false;
  }
  return true;
}

std::string fmt(double v, int precision = 4) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << v;
  return o.str();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// 99.9 % quantiles of the chi-square distribution with 1 and 3 degrees of freedom.
double chi2Quantile(int dim) { return dim == 1 ? 10.828 : 16.266; }

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

void checkStreams(const std::vector<mocap::HumanSample>& samples) {
  const bool any_angles = std::any_of(samples.begin(), samples.end(), [](const auto& s) { return s.has_joint_angles; });
  const bool any_poses = std::any_of(samples.begin(), samples.end(), [](const auto& s) { return s.has_segment_poses; });
  if (!any_poses) {
    throw std::invalid_argument(
        "calibration: the recording has no segment positions (an Xsens folder needs its pos/ stream; MVNX its "
        "position and orientation frames): the Cartesian deltas cannot be computed");
  }
  if (!any_angles) {
    throw std::invalid_argument(
        "calibration: the recording has no joint angles (an Xsens folder needs its jointAngles/ stream): the "
        "joint-space retargeting cannot be computed");
  }
}

// The frames stage R and the tracking error compare (the waist; head, hands, soles; the chains' roots) and the soles'
// ground points at the home posture (the retargeter's input); `data` is left at the home posture.
struct RigFrames {
  model::FrameId waist = -1;
  std::array<model::FrameId, 5> end{};   // head, left hand, right hand, left sole, right sole
  std::array<model::FrameId, 5> root{};  // the retargeted vectors' robot roots (the waist, or shoulders and hips)
  std::array<Eigen::Vector2d, 2> home_soles;
};

RigFrames rigFrames(const CalibrationRobot& robot, model::KinematicsData& data) {
  const model::RobotModel& m = *robot.model;
  RigFrames r;
  r.waist = m.frameId(robot.frames.waist);
  r.end = {m.frameId(robot.frames.head), m.frameId(robot.frames.left_hand), m.frameId(robot.frames.right_hand),
           m.frameId(robot.frames.left_sole), m.frameId(robot.frames.right_sole)};
  r.root.fill(r.waist);
  if (robot.retarget.chain_origin == retarget::ChainOrigin::kLimbRoot) {
    const auto& lr = robot.retarget.limb_roots;
    r.root = {r.waist, m.frameId(lr.left_arm), m.frameId(lr.right_arm), m.frameId(lr.left_leg),
              m.frameId(lr.right_leg)};
  }
  data.update(m, robot.q_home, Eigen::VectorXd::Zero(m.nv()));
  r.home_soles[0] = data.framePose(m, r.end[3]).translation().head<2>();
  r.home_soles[1] = data.framePose(m, r.end[4]).translation().head<2>();
  return r;
}

}  // namespace

const char* toString(Loss l) noexcept {
  switch (l) {
    case Loss::kCauchy:
      return "cauchy";
    case Loss::kHuber:
      return "huber";
    case Loss::kLeastSquares:
      return "least_squares";
  }
  return "unknown";
}

bool parseLoss(const std::string& name, Loss& out) noexcept {
  if (name == "cauchy") {
    out = Loss::kCauchy;
  } else if (name == "huber") {
    out = Loss::kHuber;
  } else if (name == "least_squares") {
    out = Loss::kLeastSquares;
  } else {
    return false;
  }
  return true;
}

void CalibrationSettings::validate() const {
  auto fail = [](const std::string& field, const std::string& expected, double v) {
    throw std::invalid_argument("calibration settings: " + field + ": expected " + expected + ", got " +
                                std::to_string(v));
  };
  auto positive = [&](double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(field, "a finite number > 0", v);
  };
  positive(frame_rate, "frame_rate");
  if (first_sample < 0) fail("first_sample", "an index >= 0", first_sample);
  if (!(skip >= 0.0) || !std::isfinite(skip)) fail("skip", "a finite number >= 0", skip);
  if (!(latch_window >= 0.0) || !std::isfinite(latch_window)) fail("latch_window", "a finite number >= 0", latch_window);
  positive(loss_scale, "loss_scale");
  positive(residual_sigma, "residual_sigma");
  positive(min_residual_sigma, "min_residual_sigma");
  if (!(rigidity_factor >= 0.0) || !std::isfinite(rigidity_factor)) fail("rigidity_factor", "a finite number >= 0", rigidity_factor);
  positive(prior_sigma, "prior_sigma");
  positive(offset_sigma, "offset_sigma");
  positive(joint_offset_sigma, "joint_offset_sigma");
  if (!(lower > 0.0) || !(upper > lower) || !std::isfinite(upper)) fail("lower/upper", "0 < lower < upper", lower);
  if (max_iterations < 1) fail("max_iterations", "an integer >= 1", max_iterations);
  positive(function_tolerance, "function_tolerance");
  positive(max_sigma, "max_sigma");
  if (!(min_motion >= 0.0) || !std::isfinite(min_motion)) fail("min_motion", "a finite number >= 0", min_motion);
  positive(prior_dominated, "prior_dominated");
  positive(min_reciprocal_condition, "min_reciprocal_condition");
  if (bootstrap_resamples < 0 || bootstrap_resamples == 1) {
    fail("bootstrap_resamples", "0 (none) or an integer >= 2", bootstrap_resamples);
  }
  positive(bootstrap_block, "bootstrap_block");
  if (threads < 1) fail("threads", "an integer >= 1", threads);
  segments.validate();
}

retarget::LimbRatios CalibrationResult::ratios(const retarget::LimbRatios& fallback) const {
  retarget::LimbRatios r = fallback;
  for (const Chain c : kChains) {
    const ChainEstimate& e = (*this)[c];
    if (e.identified) setRatio(r, c, e.value);
  }
  return r;
}

ChainSeries extractChainSeries(const std::vector<mocap::HumanSample>& samples, const CalibrationRobot& robot,
                               const CalibrationSettings& settings, const SegmentLengths* rigid) {
  settings.validate();
  if (robot.model == nullptr) throw std::invalid_argument("calibration: no robot model");
  const model::RobotModel& model = *robot.model;
  if (robot.q_home.size() != model.nq() || !robot.q_home.allFinite()) {
    throw std::invalid_argument("calibration: the home posture has " + std::to_string(robot.q_home.size()) +
                                " entries or is not finite, expected nq = " + std::to_string(model.nq()));
  }
  ChainSeries out;
  out.chain_origin = robot.retarget.chain_origin;
  out.joint_names = model.jointNames();
  out.samples_total = static_cast<int>(samples.size());
  if (samples.empty()) throw std::invalid_argument("calibration: the recording has no samples");
  checkStreams(samples);
  if (settings.first_sample >= out.samples_total) {
    throw std::invalid_argument("calibration: first_sample " + std::to_string(settings.first_sample) +
                                " is beyond the recording's " + std::to_string(out.samples_total) + " samples");
  }
  const auto& latch = samples[static_cast<size_t>(settings.first_sample)];
  if (!sampleValid(latch)) {
    throw std::invalid_argument("calibration: the latch sample " + std::to_string(settings.first_sample) +
                                " (t = " + fmt(latch.t, 3) +
                                " s) has no finite joint angles and segment positions (a dropout or NaN); choose "
                                "another first_sample");
  }

  // The retargeter with ratios 1: its Cartesian outputs are the unscaled human deltas.
  retarget::RetargetSettings rs = robot.retarget;
  rs.ratios = retarget::LimbRatios{1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  rs.safety.approach_duration = 1e-9;
  rs.safety.timeout = 1e12;
  retarget::Retargeter retargeter;
  retargeter.configure(rs, model, robot.frames, robot.q_home);
  retarget::RetargetOutput rout = retargeter.makeOutput();
  const int nj = model.nj();

  model::KinematicsData data(model);
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model.nv());
  const RigFrames rig = rigFrames(robot, data);
  const model::FrameId f_waist = rig.waist;
  const std::array<model::FrameId, 5>& f_end = rig.end;
  retarget::RetargetInput rin;
  rin.left_sole = rig.home_soles[0];
  rin.right_sole = rig.home_soles[1];

  Eigen::VectorXd q = robot.q_home;
  Eigen::MatrixXd Jw(6, model.nv()), Jf(6, model.nv()), Jr(6, model.nv());
  const auto& limits = model.limits();
  const double margin = robot.retarget.safety.limit_margin;
  std::vector<bool> mapped(static_cast<size_t>(nj), false);
  for (const auto& e : robot.retarget.joint_map.entries) mapped[static_cast<size_t>(model.jointIndex(e.robot_joint))] = true;

  // Robot chain vectors (and Jacobians) at joint targets qj.
  std::array<Eigen::Vector3d, kNumChains> d_robot{};
  std::array<Eigen::MatrixXd, kNumChains> j_robot{};
  auto robotSide = [&](const Eigen::VectorXd& qj, bool jac) {
    q.tail(nj) = qj;
    data.update(model, q, v0);
    const Eigen::Vector3d pw = data.framePose(model, f_waist).translation();
    std::array<Eigen::Vector3d, 5> p{};
    for (size_t i = 0; i < 5; ++i) p[i] = data.framePose(model, f_end[i]).translation();
    // The chain's own vector: from its root (the waist for the head; the shoulder or hip with limb roots).
    for (size_t i = 0; i < 5; ++i) d_robot[i] = p[i] - data.framePose(model, rig.root[i]).translation();
    const bool left_lower = p[3].z() <= p[4].z();
    d_robot[5] = Eigen::Vector3d(pw.z() - (left_lower ? p[3].z() : p[4].z()), 0.0, 0.0);
    if (!jac) return;
    data.frameJacobian(model, f_waist, Jw);
    for (size_t i = 0; i < 5; ++i) {
      data.frameJacobian(model, f_end[i], Jf);
      data.frameJacobian(model, rig.root[i], Jr);
      j_robot[i] = (Jf.topRows<3>() - Jr.topRows<3>()).rightCols(nj);
      if (i == (left_lower ? 3u : 4u)) {
        j_robot[5] = (Jw.row(2) - Jf.row(2)).rightCols(nj);
      }
    }
    // A clamped or unmapped joint does not pass an offset.
    for (int j = 0; j < nj; ++j) {
      const double v = qj[j];
      const bool clamped = v <= limits.lower[j] + margin + 1e-12 || v >= limits.upper[j] - margin - 1e-12;
      if (clamped || !mapped[static_cast<size_t>(j)]) {
        for (auto& m : j_robot) m.col(j).setZero();
      }
    }
  };

  const double t0 = latch.t;
  const double dt_frame = 1.0 / settings.frame_rate;
  std::array<Eigen::Vector3d, 5> human_ref{};
  double base_ref = 0.0;
  std::array<Eigen::Vector3d, kNumChains> robot_ref{};
  // Window accumulators: the frame is the componentwise median of its samples (robust decimation: a spike of a
  // few samples does not leak into the frame; a glitch longer than half a window stays an outlier of that frame).
  long window = -1;
  double t_sum = 0.0;
  std::array<std::vector<Eigen::Vector3d>, kNumChains> h_win{}, r_win{};
  std::array<Eigen::MatrixXd, kNumChains> j_sum{};
  auto median3 = [](std::vector<Eigen::Vector3d>& v) {
    Eigen::Vector3d m;
    std::vector<double> c(v.size());
    for (int k = 0; k < 3; ++k) {
      for (size_t i = 0; i < v.size(); ++i) c[i] = v[i][k];
      std::sort(c.begin(), c.end());
      const size_t n = c.size();
      m[k] = n % 2 == 1 ? c[n / 2] : 0.5 * (c[n / 2 - 1] + c[n / 2]);
    }
    return m;
  };
  auto flush = [&] {
    const size_t count = h_win[0].size();
    if (count == 0) return;
    out.t.push_back(t_sum / static_cast<double>(count));
    for (int c = 0; c < kNumChains; ++c) {
      const auto cc = static_cast<size_t>(c);
      out.human[cc].push_back(median3(h_win[cc]));
      out.robot[cc].push_back(median3(r_win[cc]));
      if (settings.joint_offsets) out.jacobian[cc].push_back(j_sum[cc] / static_cast<double>(count));
      h_win[cc].clear();
      r_win[cc].clear();
    }
    t_sum = 0.0;
  };

  // Rigidity screening: per joint j the residual e_j = |p_c - p_p - R_p o_j| over its typical size s_j (its median over
  // the recording, at least integrity_rms), aggregated over the 22 joints as an RMS. A burst that moves the segments
  // apart raises e_j on every joint it touches, while the noise keeps each near its median: the RMS pools the
  // evidence of all joints (the largest single e_j against 5 x its median, the earlier test, let 1-29 of the 43-60
  // outlier samples of the Monte Carlo's seeds 1-4 through 1 cm / 1 degree noise; this one catches all of them).
  auto jointResiduals = [&](const mocap::HumanSample& s, std::array<double, mocap::kNumJoints>& e) {
    for (int j = 0; j < mocap::kNumJoints; ++j) {
      const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
      const Eigen::Quaterniond& qp = s.segment_orientation[static_cast<size_t>(js.parent)];
      if (!qp.coeffs().allFinite()) return false;
      e[static_cast<size_t>(j)] = (s.segment_position[static_cast<size_t>(js.child)] -
                                   s.segment_position[static_cast<size_t>(js.parent)] -
                                   qp * rigid->joints[static_cast<size_t>(j)].offset)
                                      .norm();
    }
    return true;
  };
  std::array<double, mocap::kNumJoints> joint_scale{};
  auto rigidity = [&](const mocap::HumanSample& s) {
    std::array<double, mocap::kNumJoints> e{};
    if (!jointResiduals(s, e)) return std::numeric_limits<double>::infinity();
    double sq = 0.0;
    for (size_t j = 0; j < e.size(); ++j) sq += (e[j] / joint_scale[j]) * (e[j] / joint_scale[j]);
    return std::sqrt(sq / static_cast<double>(e.size()));
  };
  double rigid_threshold = std::numeric_limits<double>::infinity();
  if (rigid != nullptr && settings.rigidity_factor > 0.0) {
    std::array<std::vector<double>, mocap::kNumJoints> levels;
    std::array<double, mocap::kNumJoints> e{};
    for (size_t i = static_cast<size_t>(settings.first_sample); i < samples.size(); ++i) {
      if (!sampleValid(samples[i]) || !jointResiduals(samples[i], e)) continue;
      for (size_t j = 0; j < e.size(); ++j) levels[j].push_back(e[j]);
    }
    for (size_t j = 0; j < levels.size(); ++j) {
      joint_scale[j] = std::max(settings.segments.integrity_rms, levels[j].empty() ? 0.0 : percentile(levels[j], 0.5));
    }
    rigid_threshold = settings.rigidity_factor;
    out.rigidity_threshold = rigid_threshold;
  }

  // The reference: the mean over the first latch_window seconds (the N-pose) of the joint angles and segment
  // positions, fed to the retargeter first (1 ms before the first sample). One sample's noise would otherwise be a
  // constant offset in every delta, and the joint-angle part of it a systematic error no offset absorbs.
  mocap::HumanSample reference = latch;
  {
    int n = 0;
    for (auto& a : reference.joint_angles) a.setZero();
    for (auto& p : reference.segment_position) p.setZero();
    for (size_t i = static_cast<size_t>(settings.first_sample); i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (s.t - latch.t > settings.latch_window && n > 0) break;
      if (!sampleValid(s)) continue;
      // A sample breaking the body's rigidity is left out of the reference as it is of the fit (an outlier burst
      // in the N-pose would otherwise be a constant error in every delta).
      if (rigid != nullptr && std::isfinite(rigid_threshold) && rigidity(s) > rigid_threshold) continue;
      for (size_t j = 0; j < s.joint_angles.size(); ++j) reference.joint_angles[j] += s.joint_angles[j];
      for (size_t g = 0; g < s.segment_position.size(); ++g) reference.segment_position[g] += s.segment_position[g];
      ++n;
    }
    if (n == 0) {
      reference = latch;  // every sample of the window breaks the rigidity: the latch sample as it is
    } else {
      for (auto& a : reference.joint_angles) a /= n;
      for (auto& p : reference.segment_position) p /= n;
    }
    rin.t = -1e-3;
    rin.sample = &reference;
    retargeter.step(rin, rout);
    if (!rout.has_cartesian) {
      throw std::invalid_argument("calibration: the retargeter could not latch the operator's heading at the "
                                  "reference pose (the feet coincide in the ground plane)");
    }
    human_ref = retargeter.humanDeltas();  // zero at the latch
    base_ref = retargeter.humanBaseDelta();
    robotSide(rout.q, false);
    robot_ref = d_robot;
  }
  std::array<std::vector<Eigen::Vector3d>, kNumChains> raw_human{}, raw_robot{};  // per used sample, noise estimates
  std::vector<double> raw_t;
  std::vector<int> raw_frame;  // the frame each used sample went into
  const mocap::HumanSample* previous = nullptr;
  out.samples_skipped = settings.first_sample;
  for (size_t i = static_cast<size_t>(settings.first_sample); i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (!sampleValid(s)) {
      ++out.samples_invalid;
      continue;
    }
    if (previous != nullptr && sameSample(s, *previous)) {
      ++out.samples_frozen;
      continue;
    }
    previous = &s;
    if (rigid != nullptr && std::isfinite(rigid_threshold) && rigidity(s) > rigid_threshold) {
      ++out.samples_nonrigid;
      continue;
    }
    const double t = s.t - t0;
    if (!(t > rin.t)) {
      ++out.samples_invalid;  // time does not increase
      continue;
    }
    rin.t = t;
    rin.sample = &s;
    retargeter.step(rin, rout);
    if (!rout.has_cartesian) {
      throw std::invalid_argument("calibration: the retargeter could not latch the operator's heading at sample " +
                                  std::to_string(i) + " (the feet coincide in the ground plane)");
    }
    if (t < settings.skip) {
      ++out.samples_skipped;
      continue;
    }
    robotSide(rout.q, settings.joint_offsets);
    // The human side: the unscaled deltas of the chains' own vectors, which the ratios scale (the Cartesian targets
    // add the robot's trunk part to them, which the robot side's vectors from the roots leave out).
    const std::array<Eigen::Vector3d, 5>& h = retargeter.humanDeltas();
    const long w = static_cast<long>(std::floor(t / dt_frame));
    if (w != window) {
      flush();
      window = w;
      if (settings.joint_offsets) {
        for (int c = 0; c < kNumChains; ++c) {
          j_sum[static_cast<size_t>(c)] = Eigen::MatrixXd::Zero(dimension(kChains[static_cast<size_t>(c)]), nj);
        }
      }
    }
    for (size_t c = 0; c < 5; ++c) {
      h_win[c].push_back(h[c] - human_ref[c]);
      r_win[c].push_back(d_robot[c] - robot_ref[c]);
      if (settings.joint_offsets) j_sum[c] += j_robot[c];
    }
    h_win[5].push_back(Eigen::Vector3d(retargeter.humanBaseDelta() - base_ref, 0.0, 0.0));
    r_win[5].push_back(d_robot[5] - robot_ref[5]);
    for (size_t c = 0; c < static_cast<size_t>(kNumChains); ++c) {
      raw_human[c].push_back(h_win[c].back());
      raw_robot[c].push_back(r_win[c].back());
    }
    raw_t.push_back(t);
    raw_frame.push_back(static_cast<int>(out.t.size()));
    if (settings.joint_offsets) j_sum[5] += j_robot[5];
    t_sum += t;
    ++out.samples_used;
  }
  flush();
  // Human-side noise: second differences of consecutive samples remove the (smooth) motion; their robust spread
  // is sqrt(6) sigma for white noise. A frame (the median of n samples) keeps pi / (2 n) of the variance.
  if (raw_t.size() >= 3 && out.frames() > 0) {
    std::vector<double> dts;
    for (size_t k = 1; k < raw_t.size(); ++k) dts.push_back(raw_t[k] - raw_t[k - 1]);
    const double dt_med = percentile(dts, 0.5);
    const double per_frame = static_cast<double>(out.samples_used) / out.frames();
    for (int c = 0; c < kNumChains; ++c) {
      const auto cc = static_cast<size_t>(c);
      const int d = dimension(kChains[cc]);
      auto spread = [&](const std::vector<Eigen::Vector3d>& x) {
        std::vector<double> a;
        for (size_t k = 1; k + 1 < raw_t.size(); ++k) {
          if (raw_t[k + 1] - raw_t[k - 1] > 3.0 * dt_med) continue;  // across a dropout
          const Eigen::Vector3d d2 = x[k + 1] - 2.0 * x[k] + x[k - 1];
          for (int i = 0; i < d; ++i) a.push_back(std::abs(d2[i]));
        }
        return a.empty() ? 0.0 : 1.4826 * percentile(a, 0.5) / std::sqrt(6.0);
      };
      const double raw = spread(raw_human[cc]);
      const double frame = std::sqrt(1.5707963267948966 / std::max(1.0, per_frame));
      out.human_noise_raw[cc] = raw;
      out.human_noise[cc] = raw * frame;
      out.robot_noise[cc] = spread(raw_robot[cc]) * frame;
    }
    // Per frame: the covariance of the second differences of the samples within +-kNoiseFrames frames.
    constexpr int kNoiseFrames = 5;
    const int F = out.frames();
    for (int c = 0; c < kNumChains; ++c) {
      const auto cc = static_cast<size_t>(c);
      for (int side = 0; side < 2; ++side) {
        const auto& x = side == 0 ? raw_human[cc] : raw_robot[cc];
        std::vector<Eigen::Matrix3d> sum(static_cast<size_t>(F), Eigen::Matrix3d::Zero());
        std::vector<int> count(static_cast<size_t>(F), 0);
        for (size_t k = 1; k + 1 < raw_t.size(); ++k) {
          if (raw_t[k + 1] - raw_t[k - 1] > 3.0 * dt_med) continue;
          const Eigen::Vector3d d2 = x[k + 1] - 2.0 * x[k] + x[k - 1];
          const auto f = static_cast<size_t>(raw_frame[k]);
          sum[f] += d2 * d2.transpose() / 6.0;
          ++count[f];
        }
        auto& cov = side == 0 ? out.human_cov[cc] : out.robot_cov[cc];
        cov.assign(static_cast<size_t>(F), Eigen::Matrix3d::Zero());
        for (int f = 0; f < F; ++f) {
          Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
          int n = 0;
          for (int g = std::max(0, f - kNoiseFrames); g <= std::min(F - 1, f + kNoiseFrames); ++g) {
            acc += sum[static_cast<size_t>(g)];
            n += count[static_cast<size_t>(g)];
          }
          if (n > 0) cov[static_cast<size_t>(f)] = acc / n * (1.5707963267948966 / std::max(1.0, per_frame));
        }
      }
    }
  }
  if (out.frames() < 10) {
    throw std::invalid_argument("calibration: only " + std::to_string(out.frames()) + " frames (of " +
                                fmt(dt_frame, 3) + " s) with valid samples after the latch; expected at least 10 (" +
                                std::to_string(out.samples_invalid) + " invalid and " +
                                std::to_string(out.samples_frozen) + " frozen samples)");
  }
  return out;
}

LinearFit leastSquaresChain(const ChainSeries& series, Chain c, double static_ratio, double sigma,
                            const CalibrationSettings& settings) {
  const int d = dimension(c);
  const auto cc = static_cast<size_t>(index(c));
  const int n = 1 + (settings.offsets ? d : 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  const double w = 1.0 / (sigma * sigma);
  for (int t = 0; t < series.frames(); ++t) {
    // Row block: [Delta d_H, I] (s, b) = Delta d_R.
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(d, n);
    M.col(0) = series.human[cc][static_cast<size_t>(t)].head(d);
    if (settings.offsets) M.rightCols(d).setIdentity();
    A += w * M.transpose() * M;
    rhs += w * M.transpose() * series.robot[cc][static_cast<size_t>(t)].head(d);
  }
  A(0, 0) += 1.0 / (settings.prior_sigma * settings.prior_sigma);
  rhs(0) += static_ratio / (settings.prior_sigma * settings.prior_sigma);
  if (settings.offsets) {
    for (int k = 1; k < n; ++k) A(k, k) += 1.0 / (settings.offset_sigma * settings.offset_sigma);
  }
  const Eigen::VectorXd x = A.ldlt().solve(rhs);
  LinearFit f;
  f.s = x(0);
  if (settings.offsets) f.b.head(d) = x.tail(d);
  return f;
}

CalibrationResult fitRatios(const ChainSeries& series, const std::array<double, kNumChains>& static_ratio,
                            const CalibrationSettings& settings, const Progress& progress) {
  settings.validate();
  auto report = [&](const std::string& stage, const std::string& line) {
    if (progress) progress(stage, line);
  };
  CalibrationResult res;
  res.series = series;
  res.loss = settings.loss;
  const int N = series.frames();
  for (const Chain c : kChains) {
    ChainEstimate& e = res.chains[static_cast<size_t>(index(c))];
    e.static_ratio = static_ratio[static_cast<size_t>(index(c))];
    if (!(e.static_ratio > 0.0) || !std::isfinite(e.static_ratio)) {
      throw std::invalid_argument("calibration: the static ratio of chain '" + std::string(name(c)) +
                                  "' is " + std::to_string(e.static_ratio) + ", expected a finite number > 0");
    }
    // Motion: the 95th percentile of the distance from the median pose.
    const auto& h = series.human[static_cast<size_t>(index(c))];
    const int d = dimension(c);
    Eigen::Vector3d med = Eigen::Vector3d::Zero();
    for (int k = 0; k < d; ++k) {
      std::vector<double> comp(h.size());
      for (size_t t = 0; t < h.size(); ++t) comp[t] = h[t][k];
      med[k] = percentile(comp, 0.5);
    }
    std::vector<double> dist(h.size());
    for (size_t t = 0; t < h.size(); ++t) dist[t] = (h[t] - med).head(d).norm();
    e.motion = percentile(dist, 0.95);
  }

  // ---- Solve ----
  auto t_solve = Clock::now();
  StageRProblem problem(series, static_ratio, settings);
  problem.setStart();
  ceres::Solver::Summary summary = problem.solve(settings.max_iterations, settings.function_tolerance);
  if (settings.robust_scale) {
    problem.estimateScales();
    summary = problem.solve(settings.max_iterations, settings.function_tolerance);
  }
  res.iterations = static_cast<int>(summary.iterations.size());
  res.converged = summary.termination_type == ceres::CONVERGENCE;
  res.solver_message = summary.message;
  res.seconds_solve = seconds(t_solve);
  {
    std::ostringstream line;
    line << toString(settings.loss) << " loss, " << N << " frames, " << res.iterations << " iterations, "
         << (res.converged ? "converged" : "NOT converged: " + summary.message) << ", ratios";
    for (const Chain c : kChains) line << " " << name(c) << " " << fmt(problem.ratio(c), 3);
    report("stage R", line.str());
  }

  // Per-chain fit quality, closed form.
  double outliers = 0.0;
  for (const Chain c : kChains) {
    const auto cc = static_cast<size_t>(index(c));
    ChainEstimate& e = res.chains[cc];
    const int d = dimension(c);
    e.eiv_factor = problem.correctionFactor(c);
    e.value = e.eiv_factor * problem.ratio(c);
    e.offset.head(d) = problem.offset(c);
    e.residual_sigma = problem.scale(c);
    e.closed_form = e.eiv_factor * problem.closedForm(c);
    e.human_noise = series.human_noise[cc];
    const double white = problem.whitening(c);
    res.residual[cc].resize(static_cast<size_t>(N));
    double sq = 0.0;
    int out_count = 0;
    const double q = chi2Quantile(d);
    for (int t = 0; t < N; ++t) {
      const Eigen::VectorXd r = problem.residual(c, t);  // m
      res.residual[cc][static_cast<size_t>(t)] = r.norm();
      sq += r.squaredNorm();
      if (r.squaredNorm() / (white * white) > q) ++out_count;
    }
    e.residual_rms = std::sqrt(sq / N);
    e.outlier_share = static_cast<double>(out_count) / N;
    outliers += e.outlier_share;
    const double m = static_cast<double>(N) * d;
    const double n_par = problem.chainParameterCount(c);
    e.chi2 = 2.0 * problem.chainCost(c) / std::max(1.0, m - n_par);
    e.at_bound = e.value <= settings.lower + 1e-6 || e.value >= settings.upper - 1e-6;
  }
  // Frames beyond the loss's 99.9 % quantile, averaged over the chains, plus the non-rigid samples' share.
  res.outlier_share = outliers / kNumChains +
                      static_cast<double>(series.samples_nonrigid) / std::max(1, series.samples_total);
  if (settings.joint_offsets) {
    res.joint_offset_names = problem.jointOffsetNames();
    res.joint_offsets = problem.jointOffsets();
  }

  // ---- Covariance (posterior, scaled) and identifiability (data only) ----
  auto t_cov = Clock::now();
  const StageRProblem::Covariance cov = problem.covariance(true);
  res.covariance_ok = cov.ok;
  res.correlation.setConstant(std::numeric_limits<double>::quiet_NaN());
  if (cov.ok) {
    std::array<double, kNumChains> scale{};
    for (const Chain c : kChains) {
      const auto cc = static_cast<size_t>(index(c));
      ChainEstimate& e = res.chains[cc];
      scale[cc] = std::sqrt(std::max(1.0, e.chi2));
      e.sigma_unscaled = e.eiv_factor * std::sqrt(cov.ratio(cc, cc));
      e.sigma_chi2 = scale[cc] * e.sigma_unscaled;
      e.sigma = e.sigma_chi2;
      if (!settings.joint_offsets) {
        const int d = dimension(c);
        const int nb = settings.offsets ? 1 + d : 1;
        std::vector<Eigen::Index> idx = {static_cast<Eigen::Index>(cc)};
        for (int k = 0; k < nb - 1; ++k) idx.push_back(cov.offset_index[cc] + k);
        Eigen::MatrixXd bread(nb, nb);
        for (int i = 0; i < nb; ++i) {
          for (int j = 0; j < nb; ++j) bread(i, j) = cov.C(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
        }
        const int lag = std::max(1, static_cast<int>(std::lround(settings.bootstrap_block * settings.frame_rate)));
        const StageRProblem::Sandwich sw = problem.sandwich(c, bread, lag);
        e.sigma_noise = e.eiv_factor * std::sqrt(std::max(0.0, sw.var_noise));
        e.sigma_hac = e.eiv_factor * std::sqrt(std::max(0.0, sw.var_hac));
      }
      const int d = dimension(c);
      for (int k = 0; k < d; ++k) e.offset_sigma[k] = scale[cc] * std::sqrt(cov.offsetVariance(cc, k));
      e.prior_dominated = e.sigma_unscaled > settings.prior_dominated * settings.prior_sigma;
    }
    for (int a = 0; a < kNumChains; ++a) {
      for (int b = 0; b < kNumChains; ++b) {
        res.correlation(a, b) = cov.ratio(static_cast<size_t>(a), static_cast<size_t>(b)) /
                                std::sqrt(cov.ratio(static_cast<size_t>(a), static_cast<size_t>(a)) *
                                          cov.ratio(static_cast<size_t>(b), static_cast<size_t>(b)));
      }
    }
    if (settings.joint_offsets) {
      for (size_t k = 0; k < res.joint_offsets.size(); ++k) res.joint_offset_sigmas.push_back(std::sqrt(cov.jointOffsetVariance(k)));
    }
  }
  const StageRProblem::NullSpace null = problem.dataNullSpace();
  res.data_null_space = null.description;
  for (const Chain c : kChains) {
    res.chains[static_cast<size_t>(index(c))].rank_deficient = null.ratio_involved[static_cast<size_t>(index(c))];
  }
  res.seconds_covariance = seconds(t_cov);
  {
    std::ostringstream line;
    line << (cov.ok ? "posterior covariance (DENSE_SVD) ok" : "posterior covariance FAILED (rank deficient)")
         << "; data-only problem " << (null.description.empty() ? "full rank" : "rank deficient: " + null.description)
         << "; sigma";
    for (const Chain c : kChains) line << " " << name(c) << " " << fmt(res[c].sigma, 4);
    if (!settings.joint_offsets) {
      line << "; sandwich, measured noise / Newey-West";
      for (const Chain c : kChains) line << " " << name(c) << " " << fmt(res[c].sigma_noise, 4) << " / " << fmt(res[c].sigma_hac, 4);
    }
    report("covariance", line.str());
  }

  // ---- Bootstrap ----
  auto t_boot = Clock::now();
  res.bootstrap_correlation.setConstant(std::numeric_limits<double>::quiet_NaN());
  for (auto& e : res.chains) e.sigma_bootstrap = std::numeric_limits<double>::quiet_NaN();
  if (settings.bootstrap_resamples >= 2) {
    const int B = settings.bootstrap_resamples;
    const int L = std::max(1, std::min(N, static_cast<int>(std::lround(settings.bootstrap_block * settings.frame_rate))));
    const int blocks = (N + L - 1) / L;
    std::vector<std::array<double, kNumChains>> draws(static_cast<size_t>(B));
    std::vector<char> ok(static_cast<size_t>(B), 0);
    std::vector<int> iterations(static_cast<size_t>(B), 0);
    const std::vector<double> start = problem.parameters();
    const std::array<double, kNumChains> scales = problem.scales();
    const int workers = std::max(1, std::min(settings.threads, B));
    auto work = [&](int wi) {
      StageRProblem p(series, static_ratio, settings);
      p.setScales(scales);
      std::vector<double> weights(static_cast<size_t>(N));
      for (int r = wi; r < B; r += workers) {
        std::uint64_t state = settings.seed * 0x100000001B3ULL + static_cast<std::uint64_t>(r);
        std::fill(weights.begin(), weights.end(), 0.0);
        for (int k = 0; k < blocks; ++k) {
          const int first = static_cast<int>(splitmix64(state) % static_cast<std::uint64_t>(N - L + 1));
          for (int t = first; t < first + L; ++t) weights[static_cast<size_t>(t)] += 1.0;
        }
        p.setWeights(weights);
        p.setParameters(start);
        // Resamples need the ratio to ~1e-5, far below its spread: looser tolerances, and an iteration cap whose
        // last iterate is kept (Cauchy's reweighting converges linearly).
        const ceres::Solver::Summary s = p.solve(kBootstrapIterations, 1e-7, 1e-6);
        iterations[static_cast<size_t>(r)] = static_cast<int>(s.iterations.size());
        if (s.termination_type == ceres::CONVERGENCE || s.termination_type == ceres::NO_CONVERGENCE) {
          ok[static_cast<size_t>(r)] = 1;
          for (const Chain c : kChains) {
            draws[static_cast<size_t>(r)][static_cast<size_t>(index(c))] = p.correctionFactor(c) * p.ratio(c);
          }
        }
      }
    };
    std::vector<std::thread> pool;
    for (int wi = 1; wi < workers; ++wi) pool.emplace_back(work, wi);
    work(0);
    for (auto& th : pool) th.join();
    std::vector<std::array<double, kNumChains>> good;
    for (int r = 0; r < B; ++r) {
      if (ok[static_cast<size_t>(r)] != 0) good.push_back(draws[static_cast<size_t>(r)]);
    }
    res.bootstrap_failures = B - static_cast<int>(good.size());
    res.bootstrap_iterations = std::accumulate(iterations.begin(), iterations.end(), 0.0) / B;
    if (good.size() >= 2) {
      Eigen::Matrix<double, kNumChains, 1> mean = Eigen::Matrix<double, kNumChains, 1>::Zero();
      for (const auto& g : good) mean += Eigen::Map<const Eigen::Matrix<double, kNumChains, 1>>(g.data());
      mean /= static_cast<double>(good.size());
      Eigen::Matrix<double, kNumChains, kNumChains> C = Eigen::Matrix<double, kNumChains, kNumChains>::Zero();
      for (const auto& g : good) {
        const Eigen::Matrix<double, kNumChains, 1> d = Eigen::Map<const Eigen::Matrix<double, kNumChains, 1>>(g.data()) - mean;
        C += d * d.transpose();
      }
      C /= static_cast<double>(good.size() - 1);
      for (int a = 0; a < kNumChains; ++a) {
        res.chains[static_cast<size_t>(a)].sigma_bootstrap = std::sqrt(C(a, a));
        for (int b = 0; b < kNumChains; ++b) {
          const double den = std::sqrt(C(a, a) * C(b, b));
          res.bootstrap_correlation(a, b) = den > 0.0 ? C(a, b) / den : (a == b ? 1.0 : 0.0);
        }
      }
    }
    std::ostringstream line;
    line << B << " resamples of " << blocks << " blocks of " << L << " frames (" << fmt(settings.bootstrap_block, 1)
         << " s), " << fmt(res.bootstrap_iterations, 1) << " iterations each, " << res.bootstrap_failures
         << " failed; sigma";
    for (const Chain c : kChains) line << " " << name(c) << " " << fmt(res[c].sigma_bootstrap, 4);
    report("bootstrap", line.str());
  }
  res.seconds_bootstrap = seconds(t_boot);

  // ---- Decisions ----
  for (const Chain c : kChains) {
    ChainEstimate& e = res.chains[static_cast<size_t>(index(c))];
    std::vector<std::string> why;
    if (e.motion < settings.min_motion) {
      why.push_back("motion under " + fmt(settings.min_motion, 3) + " m (95th percentile " + fmt(e.motion, 3) +
                    " m): move the chain through its range");
    }
    if (!cov.ok) why.push_back("the posterior covariance is rank deficient (DENSE_SVD)");
    if (e.rank_deficient) {
      why.push_back("not identified by the data without its prior (null direction of the data-only problem: " +
                    null.description + ")");
    }
    if (cov.ok && e.prior_dominated) {
      why.push_back("prior-dominated: posterior sigma " + fmt(e.sigma_unscaled, 4) + " > " +
                    fmt(settings.prior_dominated, 2) + " x the prior's " + fmt(settings.prior_sigma, 3));
    }
    if (e.at_bound) {
      why.push_back("at a bound of [" + fmt(settings.lower, 2) + ", " + fmt(settings.upper, 2) +
                    "] (the covariance ignores bounds)");
    }
    const double worst = std::isfinite(e.sigma_bootstrap) ? std::max(e.sigma, e.sigma_bootstrap) : e.sigma;
    if (cov.ok && worst > settings.max_sigma) {
      why.push_back("sigma " + fmt(worst, 4) + " > " + fmt(settings.max_sigma, 3) + " (refused)");
    }
    if (!res.converged) why.push_back("the solver did not converge: " + res.solver_message);
    e.identified = why.empty();
    for (size_t k = 0; k < why.size(); ++k) e.reason += (k > 0 ? "; " : "") + why[k];
  }
  return res;
}

CalibrationResult calibrate(const std::vector<mocap::HumanSample>& samples, const CalibrationRobot& robot,
                            const CalibrationSettings& settings, const Progress& progress) {
  settings.validate();
  auto report = [&](const std::string& stage, const std::string& line) {
    if (progress) progress(stage, line);
  };
  if (robot.model == nullptr) throw std::invalid_argument("calibration: no robot model");
  if (samples.empty()) throw std::invalid_argument("calibration: the recording has no samples");
  checkStreams(samples);
  auto t_h = Clock::now();
  SegmentLengths human = estimateSegmentLengths(samples, settings.segments, settings.first_sample);
  const std::array<double, kNumChains> robot_len =
      robotChainLengths(*robot.model, robot.frames, robot.q_home, settings.robot_chain_frames);
  std::array<double, kNumChains> static_ratio{};
  for (int c = 0; c < kNumChains; ++c) {
    static_ratio[static_cast<size_t>(c)] = robot_len[static_cast<size_t>(c)] / human.chain_length[static_cast<size_t>(c)];
  }
  const double seconds_h = seconds(t_h);
  {
    std::ostringstream line;
    line << human.frames_used << " frames, offsets " << (human.rigid ? "rigid" : "NOT rigid") << " (worst residual RMS "
         << fmt(1000.0 * human.worst_residual_rms, 2) << " mm), static ratios";
    for (const Chain c : kChains) line << " " << name(c) << " " << fmt(static_ratio[static_cast<size_t>(index(c))], 3);
    if (!human.converged) line << "; NOT converged: " << human.solver_message;
    report("stage H", line.str());
  }
  auto t_data = Clock::now();
  ChainSeries series = extractChainSeries(samples, robot, settings, &human);
  const double seconds_data = seconds(t_data);
  {
    std::ostringstream line;
    line << series.frames() << " frames at " << fmt(settings.frame_rate, 1) << " Hz from " << series.samples_used
         << " of " << series.samples_total << " samples (" << series.samples_invalid << " invalid, "
         << series.samples_frozen << " frozen, " << series.samples_nonrigid << " non-rigid (joint residuals above "
         << fmt(series.rigidity_threshold, 1) << " x their median, RMS), " << series.samples_skipped
         << " before the latch or skipped); human-side noise per frame (mm)";
    for (const Chain c : kChains) line << " " << name(c) << " " << fmt(1000.0 * series.human_noise[static_cast<size_t>(index(c))], 2);
    report("data", line.str());
  }
  CalibrationResult res = fitRatios(series, static_ratio, settings, progress);
  if (!human.converged) {  // the static ratios (the priors) are not to be trusted: nothing is identified
    res.converged = false;
    res.solver_message = "stage H did not converge: " + human.solver_message;
    for (ChainEstimate& e : res.chains) {
      e.identified = false;
      e.reason += (e.reason.empty() ? "" : "; ") + res.solver_message;
    }
  }
  res.human = std::move(human);
  for (const Chain c : kChains) {
    ChainEstimate& e = res.chains[static_cast<size_t>(index(c))];
    e.human_length = res.human.chain_length[static_cast<size_t>(index(c))];
    e.robot_length = robot_len[static_cast<size_t>(index(c))];
  }
  res.seconds_stage_h = seconds_h;
  res.seconds_data = seconds_data;
  return res;
}

TrackingError trackingError(const std::vector<mocap::HumanSample>& samples, const CalibrationRobot& robot,
                            const retarget::LimbRatios& ratios) {
  if (robot.model == nullptr) throw std::invalid_argument("tracking error: no robot model");
  const model::RobotModel& model = *robot.model;
  retarget::RetargetSettings rs = robot.retarget;
  rs.ratios = ratios;
  retarget::Retargeter retargeter;
  retargeter.configure(rs, model, robot.frames, robot.q_home);
  retarget::RetargetOutput out = retargeter.makeOutput();
  model::KinematicsData data(model);
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model.nv());
  const RigFrames rig = rigFrames(robot, data);
  const model::FrameId f_waist = rig.waist;
  const std::array<model::FrameId, 5>& f_end = rig.end;
  retarget::RetargetInput in;
  in.left_sole = rig.home_soles[0];
  in.right_sole = rig.home_soles[1];
  Eigen::VectorXd q = robot.q_home;
  TrackingError e;
  std::array<double, 5> sq{};
  const double t0 = samples.empty() ? 0.0 : samples.front().t;
  double last = -std::numeric_limits<double>::infinity();
  for (const auto& s : samples) {
    const double t = s.t - t0;
    if (!(t > last)) continue;
    last = t;
    in.t = t;
    in.sample = &s;
    retargeter.step(in, out);
    if (out.state != retarget::RetargetState::kTracking || !out.has_cartesian || !out.fresh_sample) continue;
    q.tail(model.nj()) = out.q;
    data.update(model, q, v0);
    const Eigen::Vector3d pw = data.framePose(model, f_waist).translation();
    const std::array<Eigen::Vector3d, 5> target = {out.head, out.left_hand, out.right_hand, out.left_foot, out.right_foot};
    for (size_t k = 0; k < 5; ++k) {
      const double d = (target[k] - (data.framePose(model, f_end[k]).translation() - pw)).norm();
      sq[k] += d * d;
      e.max[k] = std::max(e.max[k], d);
    }
    ++e.ticks;
  }
  for (size_t k = 0; k < 5; ++k) e.rms[k] = e.ticks > 0 ? std::sqrt(sq[k] / e.ticks) : 0.0;
  return e;
}

std::string recordingHash(const std::string& path) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& entry : fs::recursive_directory_iterator(path, ec)) {
      if (entry.is_regular_file() && entry.path().filename() == "data.log") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
  } else if (fs::is_regular_file(path, ec)) {
    files.emplace_back(path);
  }
  if (files.empty()) throw std::invalid_argument("recording hash: nothing to read at '" + path + "'");
  std::uint64_t h = 0xcbf29ce484222325ULL;
  std::vector<char> buf(1 << 16);
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    if (!in) throw std::invalid_argument("recording hash: cannot read '" + f.string() + "'");
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      const std::streamsize got = in.gcount();
      for (std::streamsize k = 0; k < got; ++k) {
        h ^= static_cast<unsigned char>(buf[static_cast<size_t>(k)]);
        h *= 0x100000001b3ULL;
      }
    }
  }
  std::ostringstream o;
  o << "fnv1a64:" << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

}  // namespace locoman::calibration
