#include "locoman/retarget/retargeter.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>

namespace locoman::retarget {
namespace {

using mocap::Segment;

const Eigen::Vector3d& segment(const mocap::HumanSample& s, Segment seg) noexcept {
  return s.segment_position[static_cast<size_t>(seg)];
}

constexpr std::array<Segment, 5> kVecSegments = {Segment::kHead, Segment::kLeftHand, Segment::kRightHand,
                                                 Segment::kLeftFoot, Segment::kRightFoot};

// The human roots of the vectors with ChainOrigin::kLimbRoot (the authors'): head from the waist, hands from the
// shoulder joints (the upper arms' origins), feet from the hip joints (the upper legs' origins).
constexpr int kWaistRoot = mocap::kNumSegments;
constexpr std::array<int, 5> kLimbRootSegments = {kWaistRoot, static_cast<int>(Segment::kLeftUpperArm),
                                                  static_cast<int>(Segment::kRightUpperArm),
                                                  static_cast<int>(Segment::kLeftUpperLeg),
                                                  static_cast<int>(Segment::kRightUpperLeg)};

constexpr std::array<int, 5> kWaistRoots = {kWaistRoot, kWaistRoot, kWaistRoot, kWaistRoot, kWaistRoot};

bool segmentsFinite(const mocap::HumanSample& s, const std::array<int, 5>& roots) noexcept {
  if (!s.has_segment_poses) return false;
  if (!segment(s, Segment::kPelvis).allFinite() || !segment(s, Segment::kL5).allFinite()) return false;
  for (const Segment seg : kVecSegments) {
    if (!segment(s, seg).allFinite()) return false;
  }
  for (const int r : roots) {
    if (r != kWaistRoot && !s.segment_position[static_cast<size_t>(r)].allFinite()) return false;
  }
  return true;
}

}  // namespace

const char* toString(JointMode m) noexcept {
  switch (m) {
    case JointMode::kDelta:
      return "delta";
    case JointMode::kAbsolute:
      return "absolute";
    case JointMode::kHybrid:
      return "hybrid";
  }
  return "unknown";
}

bool parseJointMode(const std::string& name, JointMode& out) noexcept {
  if (name == "delta") {
    out = JointMode::kDelta;
  } else if (name == "absolute") {
    out = JointMode::kAbsolute;
  } else if (name == "hybrid") {
    out = JointMode::kHybrid;
  } else {
    return false;
  }
  return true;
}

const char* toString(ChainOrigin o) noexcept {
  switch (o) {
    case ChainOrigin::kLimbRoot:
      return "limb_root";
    case ChainOrigin::kWaist:
      return "waist";
  }
  return "unknown";
}

bool parseChainOrigin(const std::string& name, ChainOrigin& out) noexcept {
  if (name == "limb_root") {
    out = ChainOrigin::kLimbRoot;
  } else if (name == "waist") {
    out = ChainOrigin::kWaist;
  } else {
    return false;
  }
  return true;
}

const char* toString(RetargetState s) noexcept {
  switch (s) {
    case RetargetState::kWaiting:
      return "waiting";
    case RetargetState::kApproaching:
      return "approaching";
    case RetargetState::kTracking:
      return "tracking";
    case RetargetState::kReturning:
      return "returning";
    case RetargetState::kHome:
      return "home";
  }
  return "unknown";
}

void RetargetSettings::validate() const {
  auto check = [](bool ok, const std::string& field, const std::string& expected, double v) {
    if (!ok) {
      throw std::invalid_argument("retarget settings: " + field + ": expected " + expected + ", got " +
                                  std::to_string(v));
    }
  };
  auto positive = [&](double v, const std::string& field) {
    check(v > 0.0 && std::isfinite(v), field, "a finite number > 0", v);
  };
  positive(ratios.head, "limb_ratios.head");
  positive(ratios.left_arm, "limb_ratios.left_arm");
  positive(ratios.right_arm, "limb_ratios.right_arm");
  positive(ratios.left_leg, "limb_ratios.left_leg");
  positive(ratios.right_leg, "limb_ratios.right_leg");
  positive(ratios.pelvis_height, "limb_ratios.pelvis_height");
  check(safety.limit_margin >= 0.0 && std::isfinite(safety.limit_margin), "safety.limit_margin",
        "a finite number >= 0", safety.limit_margin);
  positive(safety.spike_threshold, "safety.spike_threshold");
  check(safety.spike_max_hold >= 0, "safety.spike_max_hold", "an integer >= 0", safety.spike_max_hold);
  positive(safety.recovery_rate, "safety.recovery_rate");
  positive(safety.timeout, "safety.timeout");
  positive(safety.return_duration, "safety.return_duration");
  positive(safety.approach_duration, "safety.approach_duration");
  check(com_velocity_filter >= 0.0 && std::isfinite(com_velocity_filter), "com_velocity_filter",
        "a finite number >= 0", com_velocity_filter);
  if (chain_origin == ChainOrigin::kLimbRoot) {
    for (const auto& [field, frame] : {std::pair<const char*, const std::string*>{"left_arm", &limb_roots.left_arm},
                                       {"right_arm", &limb_roots.right_arm},
                                       {"left_leg", &limb_roots.left_leg},
                                       {"right_leg", &limb_roots.right_leg}}) {
      if (frame->empty()) {
        throw std::invalid_argument(std::string("retarget settings: limb_roots.") + field +
                                    ": expected a robot frame name (chain_origin limb_root), got ''");
      }
    }
  }
  std::set<std::string> seen;
  for (const auto& e : joint_map.entries) {
    if (!seen.insert(e.robot_joint).second) {
      throw std::invalid_argument("retarget settings: joint_map: robot joint '" + e.robot_joint +
                                  "' is mapped twice");
    }
    if (e.terms.empty()) {
      throw std::invalid_argument("retarget settings: joint_map." + e.robot_joint + ": no terms");
    }
    for (const auto& t : e.terms) {
      if (t.joint < 0 || t.joint >= mocap::kNumJoints || t.component < 0 || t.component > 2 ||
          (t.sign != 1.0 && t.sign != -1.0)) {
        throw std::invalid_argument("retarget settings: joint_map." + e.robot_joint +
                                    ": a term out of range (joint 0..21, component 0..2, sign +-1)");
      }
    }
  }
  if (mode == JointMode::kHybrid) {
    for (const auto& name : absolute_joints) {
      if (seen.count(name) == 0) {
        throw std::invalid_argument("retarget settings: absolute_joints: '" + name +
                                    "' is not in the joint map (hybrid mode retargets mapped joints only)");
      }
    }
  }
}

bool comGroundOffset(const Eigen::Vector2d& com, const Eigen::Vector2d& left, const Eigen::Vector2d& right,
                     Eigen::Vector2d& offset) noexcept {
  const Eigen::Vector2d d = right - left;
  const double d2 = d.squaredNorm();
  if (!com.allFinite() || !left.allFinite() || !right.allFinite() || !(d2 > 1e-12)) return false;
  const double len = std::sqrt(d2);
  const Eigen::Vector2d n(-d.y() / len, d.x() / len);
  const Eigen::Vector2d r = com - left;
  offset = Eigen::Vector2d(r.dot(d) / d2, r.dot(n) / len);
  return true;
}

Eigen::Vector2d comFromGroundOffset(const Eigen::Vector2d& offset, const Eigen::Vector2d& left,
                                    const Eigen::Vector2d& right, double fore_aft_length) noexcept {
  const Eigen::Vector2d d = right - left;
  // n |d| = (-d_y, d_x)
  const Eigen::Vector2d n_len(-d.y(), d.x());
  const double len = d.norm();
  const double scale = fore_aft_length > 0.0 && len > 1e-12 ? fore_aft_length / len : 1.0;
  return left + offset.x() * d + offset.y() * scale * n_len;
}

double minimumJerk(double s) noexcept {
  if (!(s > 0.0)) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

void Retargeter::configure(const RetargetSettings& settings, const model::RobotModel& model,
                           const model::RobotFrames& frames, const Eigen::VectorXd& q_home) {
  settings.validate();
  if (q_home.size() != model.nq()) {
    throw std::invalid_argument("retargeter: q_home has " + std::to_string(q_home.size()) + " entries, expected nq = " +
                                std::to_string(model.nq()));
  }
  if (!q_home.allFinite()) throw std::invalid_argument("retargeter: q_home is not finite");
  settings_ = settings;
  nj_ = model.nj();
  const auto& lim = model.limits();
  lower_ = lim.lower.array() + settings.safety.limit_margin;
  upper_ = lim.upper.array() - settings.safety.limit_margin;
  for (int j = 0; j < nj_; ++j) {
    if (lower_[j] > upper_[j]) {
      throw std::invalid_argument("retargeter: safety.limit_margin " + std::to_string(settings.safety.limit_margin) +
                                  " rad leaves no range for joint '" + model.jointNames()[static_cast<size_t>(j)] +
                                  "'");
    }
  }
  q_home_ = q_home.tail(nj_);
  const std::set<std::string> absolute(settings.absolute_joints.begin(), settings.absolute_joints.end());
  entries_.clear();
  for (const auto& e : settings.joint_map.entries) {
    Entry out;
    out.robot = model.jointIndex(e.robot_joint);  // throws UnknownNameError
    out.terms = e.terms;
    out.absolute = settings.mode == JointMode::kAbsolute ||
                   (settings.mode == JointMode::kHybrid && absolute.count(e.robot_joint) != 0);
    entries_.push_back(std::move(out));
  }

  // Home references.
  model::KinematicsData data(model);
  data.update(model, q_home, Eigen::VectorXd::Zero(model.nv()));
  auto position = [&](const std::string& frame) {
    return Eigen::Vector3d(data.framePose(model, model.frameId(frame)).translation());
  };
  const Eigen::Vector3d waist = position(frames.waist);
  const Eigen::Vector3d lsole = position(frames.left_sole);
  const Eigen::Vector3d rsole = position(frames.right_sole);
  home_vec_[kHead] = position(frames.head) - waist;
  home_vec_[kLeftHand] = position(frames.left_hand) - waist;
  home_vec_[kRightHand] = position(frames.right_hand) - waist;
  home_vec_[kLeftFoot] = lsole - waist;
  home_vec_[kRightFoot] = rsole - waist;
  // Chain roots and the trunk part's kinematics.
  trunk_part_ = settings.chain_origin == ChainOrigin::kLimbRoot;
  human_root_.fill(kWaistRoot);
  robot_root_.fill(-1);
  for (auto& h : home_root_) h.setZero();
  model_ = nullptr;
  if (trunk_part_) {
    human_root_ = kLimbRootSegments;
    const std::array<const std::string*, kNumVec> roots = {nullptr, &settings.limb_roots.left_arm,
                                                            &settings.limb_roots.right_arm,
                                                            &settings.limb_roots.left_leg,
                                                            &settings.limb_roots.right_leg};
    for (size_t i = 1; i < kNumVec; ++i) {
      robot_root_[i] = model.frameId(*roots[i]);  // throws UnknownNameError
      home_root_[i] = position(*roots[i]) - waist;
    }
    model_ = &model;
    kin_ = model::KinematicsData(model);
    q_fk_ = q_home;
    v_fk_ = Eigen::VectorXd::Zero(model.nv());
    waist_frame_ = model.frameId(frames.waist);
  }
  home_base_height_ = waist.z() - 0.5 * (lsole.z() + rsole.z());
  if (!comGroundOffset(data.com().head<2>(), lsole.head<2>(), rsole.head<2>(), home_com_offset_)) {
    throw std::invalid_argument("retargeter: the home posture's soles coincide");
  }
  home_sole_distance_ = (rsole - lsole).head<2>().norm();
  ratio_ = {settings.ratios.head, settings.ratios.left_arm, settings.ratios.right_arm, settings.ratios.left_leg,
            settings.ratios.right_leg};

  mapped_.assign(static_cast<size_t>(nj_), false);
  for (const Entry& e : entries_) mapped_[static_cast<size_t>(e.robot)] = true;
  const auto ne = static_cast<Eigen::Index>(entries_.size());
  human0_ = Eigen::VectorXd::Zero(ne);
  accepted_ = Eigen::VectorXd::Zero(ne);
  hold_count_.assign(entries_.size(), 0);
  spike_counts_.assign(static_cast<size_t>(nj_), 0);
  target_ = q_home_;
  q_out_ = q_home_;
  q_start_ = q_home_;
  counters_ = {};
  (void)reset(q_home_.cwiseMax(lim.lower).cwiseMin(lim.upper));
}

RetargetOutput Retargeter::makeOutput() const {
  RetargetOutput out;
  out.q = q_out_;
  return out;
}

bool Retargeter::reset(const Eigen::Ref<const Eigen::VectorXd>& q_current) noexcept {
  if (q_current.size() != nj_ || !q_current.allFinite()) return false;
  q_out_ = q_current;
  q_start_ = q_current;
  target_ = q_current;
  state_ = RetargetState::kWaiting;
  phase_t0_ = 0.0;
  blend_ = 0.0;
  return_blend0_ = 0.0;
  has_last_tick_ = false;
  latched_ = false;
  std::fill(hold_count_.begin(), hold_count_.end(), 0);
  cartesian_latched_ = false;
  has_cartesian_ = false;
  for (auto& d : delta_) d.setZero();
  for (auto& d : human_delta_) d.setZero();
  base_delta_ = 0.0;
  human_base_delta_ = 0.0;
  has_com_ = false;
  com_offset_ = home_com_offset_;
  com_velocity_.setZero();
  has_last_com_ = false;
  return true;
}

bool Retargeter::validSample(const mocap::HumanSample& s) const noexcept {
  if (!s.has_joint_angles) return false;
  for (const Entry& e : entries_) {
    for (const JointTerm& t : e.terms) {
      if (!std::isfinite(s.joint_angles[static_cast<size_t>(t.joint)][t.component])) return false;
    }
  }
  return true;
}

void Retargeter::startPhase(RetargetState state, double t) noexcept {
  if (state == RetargetState::kReturning) return_blend0_ = blend_;
  state_ = state;
  phase_t0_ = t;
  q_start_ = q_out_;
}

void Retargeter::useSample(double t, const mocap::HumanSample& s) noexcept {
  const auto& safety = settings_.safety;
  const bool first = !latched_;
  const double dt_sample = first ? 0.0 : std::max(0.0, t - last_sample_t_);
  last_sample_t_ = t;
  // Joints.
  for (size_t k = 0; k < entries_.size(); ++k) {
    const Entry& e = entries_[k];
    const auto ki = static_cast<Eigen::Index>(k);
    const double h = evaluate(e.terms, s);
    if (first) human0_[ki] = h;
    const double raw = e.absolute ? h : q_home_[e.robot] + (h - human0_[ki]);
    if (first) {
      accepted_[ki] = raw;
    } else {
      const double jump = raw - accepted_[ki];
      if (std::abs(jump) <= safety.spike_threshold) {
        accepted_[ki] = raw;
        hold_count_[k] = 0;
      } else if (hold_count_[k] < safety.spike_max_hold) {
        ++hold_count_[k];  // hold the last accepted value
        ++counters_.spikes;
        ++spike_counts_[static_cast<size_t>(e.robot)];
      } else {
        // A persistent jump (a real fast motion or a re-calibration): join it at the recovery rate.
        const double step = safety.recovery_rate * dt_sample;
        accepted_[ki] += std::clamp(jump, -step, step);
      }
    }
    const double clamped = std::clamp(accepted_[ki], lower_[e.robot], upper_[e.robot]);
    if (clamped != accepted_[ki]) ++counters_.clamped;
    target_[e.robot] = clamped;
  }
  if (first) {
    // Unmapped joints: the home posture, within the limits.
    for (int j = 0; j < nj_; ++j) {
      if (!mapped_[static_cast<size_t>(j)]) target_[j] = std::clamp(q_home_[j], lower_[j], upper_[j]);
    }
  }
  latched_ = true;

  // Cartesian deltas.
  if (segmentsFinite(s, human_root_)) {
    const Eigen::Vector3d waist = 0.5 * (segment(s, Segment::kPelvis) + segment(s, Segment::kL5));
    auto root = [&](size_t i) -> Eigen::Vector3d {
      return human_root_[i] == kWaistRoot ? waist : s.segment_position[static_cast<size_t>(human_root_[i])];
    };
    if (!cartesian_latched_) {
      const Eigen::Vector2d d = (segment(s, Segment::kRightFoot) - segment(s, Segment::kLeftFoot)).head<2>();
      const double len = d.norm();
      if (len > 1e-3) {
        heading_R_.setZero();
        heading_R_.row(0) << -d.y() / len, d.x() / len, 0.0;  // forward
        heading_R_.row(1) << -d.x() / len, -d.y() / len, 0.0;  // left
        heading_R_(2, 2) = 1.0;
        for (size_t i = 0; i < kNumVec; ++i) human0_vec_[i] = segment(s, kVecSegments[i]) - root(i);
        human0_waist_z_ = waist.z();
        cartesian_latched_ = true;
      }
    }
    if (cartesian_latched_) {
      // The trunk part: where the joint targets put the robot's limb roots relative to its waist (base at home).
      if (trunk_part_) {
        q_fk_.tail(nj_) = target_;
        kin_.update(*model_, q_fk_, v_fk_);
        const Eigen::Vector3d pw = kin_.framePose(*model_, waist_frame_).translation();
        for (size_t i = 1; i < kNumVec; ++i) {
          delta_[i] = kin_.framePose(*model_, robot_root_[i]).translation() - pw - home_root_[i];
        }
        delta_[kHead].setZero();
      } else {
        for (auto& d : delta_) d.setZero();
      }
      for (size_t i = 0; i < kNumVec; ++i) {
        human_delta_[i].noalias() = heading_R_ * (segment(s, kVecSegments[i]) - root(i) - human0_vec_[i]);
        delta_[i] += ratio_[i] * human_delta_[i];
      }
      human_base_delta_ = waist.z() - human0_waist_z_;
      base_delta_ = settings_.ratios.pelvis_height * human_base_delta_;
      has_cartesian_ = true;
    }
  }
  // CoM ground offset.
  if (s.has_com && segmentsFinite(s, kWaistRoots)) {
    Eigen::Vector2d off;
    if (comGroundOffset(s.com.head<2>(), segment(s, Segment::kLeftFoot).head<2>(),
                        segment(s, Segment::kRightFoot).head<2>(), off)) {
      com_offset_ = off;
      has_com_ = true;
    }
  }
}

void Retargeter::step(const RetargetInput& in, RetargetOutput& out) noexcept {
  ++counters_.ticks;
  if (out.q.size() != nj_ || !std::isfinite(in.t)) return;
  const double t = in.t;
  out.fresh_sample = false;
  if (in.sample != nullptr) {
    if (validSample(*in.sample)) {
      useSample(t, *in.sample);
      ++counters_.samples;
      out.fresh_sample = true;
      last_data_t_ = t;
      if (state_ == RetargetState::kWaiting || state_ == RetargetState::kReturning ||
          state_ == RetargetState::kHome) {
        startPhase(RetargetState::kApproaching, t);
      }
    } else {
      ++counters_.invalid_samples;
    }
  }
  if ((state_ == RetargetState::kApproaching || state_ == RetargetState::kTracking) &&
      t - last_data_t_ > settings_.safety.timeout) {
    ++counters_.timeouts;
    startPhase(RetargetState::kReturning, t);
  }
  switch (state_) {
    case RetargetState::kWaiting:
      blend_ = 0.0;
      break;
    case RetargetState::kApproaching: {
      const double tau = (t - phase_t0_) / settings_.safety.approach_duration;
      const double s = minimumJerk(tau);
      q_out_ = q_start_ + s * (target_ - q_start_);
      blend_ = s;
      if (tau >= 1.0) state_ = RetargetState::kTracking;
      break;
    }
    case RetargetState::kTracking:
      q_out_ = target_;
      blend_ = 1.0;
      break;
    case RetargetState::kReturning: {
      const double tau = (t - phase_t0_) / settings_.safety.return_duration;
      const double s = minimumJerk(tau);
      q_out_ = q_start_ + s * (q_home_ - q_start_);
      blend_ = return_blend0_ * (1.0 - s);
      if (tau >= 1.0) state_ = RetargetState::kHome;
      break;
    }
    case RetargetState::kHome:
      q_out_ = q_home_;
      blend_ = 0.0;
      break;
  }
  out.q = q_out_.cwiseMax(lower_).cwiseMin(upper_);
  out.state = state_;
  out.blend = blend_;

  out.has_cartesian = has_cartesian_;
  out.head = home_vec_[kHead] + blend_ * delta_[kHead];
  out.left_hand = home_vec_[kLeftHand] + blend_ * delta_[kLeftHand];
  out.right_hand = home_vec_[kRightHand] + blend_ * delta_[kRightHand];
  out.left_foot = home_vec_[kLeftFoot] + blend_ * delta_[kLeftFoot];
  out.right_foot = home_vec_[kRightFoot] + blend_ * delta_[kRightFoot];
  out.base_height = home_base_height_ + blend_ * base_delta_;

  out.has_com = has_com_ && in.left_sole.allFinite() && in.right_sole.allFinite() &&
                (in.right_sole - in.left_sole).squaredNorm() > 1e-12;
  if (out.has_com) {
    out.com_offset = home_com_offset_ + blend_ * (com_offset_ - home_com_offset_);
    const Eigen::Vector2d com = comFromGroundOffset(out.com_offset, in.left_sole, in.right_sole, home_sole_distance_);
    if (has_last_com_ && has_last_tick_ && t > last_tick_t_) {
      const double dt = t - last_tick_t_;
      const Eigen::Vector2d v = (com - last_com_) / dt;
      const double alpha = dt / (settings_.com_velocity_filter + dt);
      com_velocity_ += alpha * (v - com_velocity_);
    }
    last_com_ = com;
    has_last_com_ = true;
    out.com = com;
    out.com_velocity = com_velocity_;
  } else {
    has_last_com_ = false;
    com_velocity_.setZero();
    out.com_velocity.setZero();
  }
  last_tick_t_ = t;
  has_last_tick_ = true;
}

}  // namespace locoman::retarget
