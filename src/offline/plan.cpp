// From a motion specification to a knot plan (phases, contacts, sole targets, keyframes) and an initial guess,
// with the whole-body controller run kinematically (include/locoman/offline/plan.hpp).
#include "locoman/offline/plan.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "locoman/core/error.hpp"
#include "locoman/wbc/whole_body_controller.hpp"

namespace locoman::offline {

namespace {

constexpr double kKnotTolerance = 1e-9;

std::string mm(double metres) {
  std::ostringstream o;
  o.precision(3);
  o << std::fixed << metres * 1000.0 << " mm";
  return o.str();
}

/// The whole-body controller run kinematically: its configuration integrated tick by tick.
class Runner {
 public:
  Runner(const model::RobotModel& m, const model::RobotDescription& d, const std::vector<std::string>& seat_frames,
         double dt)
      : model_(m), desc_(d), kin_(m.createData()) {
    wbc::ControllerSettings s;
    s.dt = dt;
    s.left_foot_frame = d.frames.left_sole;
    s.right_foot_frame = d.frames.right_sole;
    s.contact_gain = 0.5 / dt;
    s.joint_limit_margin = 0.07;  // inside the collocation's 3 degree margin
    const double gain = 0.4 / dt;
    s.tasks.push_back({"com", "com", "", gain, 10.0, 0, true, {}});
    s.tasks.push_back({"left_foot", "pose", d.frames.left_sole, gain, 10.0, 0, false, {}});
    s.tasks.push_back({"right_foot", "pose", d.frames.right_sole, gain, 10.0, 0, false, {}});
    s.tasks.push_back({"chest", "orientation", d.frames.torso, gain, 1.0, 0, true, {}});
    s.tasks.push_back({"waist", "orientation", d.frames.waist, gain, 1.0, 0, false, {}});
    for (const auto& f : seat_frames) {
      s.tasks.push_back({"seat_R_" + f, "orientation", f, gain, 10.0, 0, false, {}});
      s.tasks.push_back({"seat_z_" + f, "height", f, gain, 10.0, 0, false, {}});
    }
    s.tasks.push_back({"posture", "posture", "", gain, 0.05, 0, true, {}});
    wbc_ = std::make_unique<wbc::WholeBodyController>(m, s);
    com = wbc_->taskIndex("com");
    foot[0] = wbc_->taskIndex("left_foot");
    foot[1] = wbc_->taskIndex("right_foot");
    chest = wbc_->taskIndex("chest");
    waist = wbc_->taskIndex("waist");
    posture = wbc_->taskIndex("posture");
    for (const auto& f : seat_frames) {
      seat_R.push_back(wbc_->taskIndex("seat_R_" + f));
      seat_z.push_back(wbc_->taskIndex("seat_z_" + f));
    }
    v = Eigen::VectorXd::Zero(m.nv());
  }

  wbc::WholeBodyController& controller() { return *wbc_; }
  void reset(const Eigen::VectorXd& q0) {
    q = q0;
    v.setZero();
    kin_.update(model_, q, v);
  }
  void tick() {
    const wbc::Command& c = wbc_->step(q, v);
    q = c.q_next;
    v = c.v;
    kin_.update(model_, q, v);
    if (c.held) ++failures;
  }
  [[nodiscard]] const model::KinematicsData& kin() const { return kin_; }
  [[nodiscard]] Eigen::Isometry3d pose(const std::string& frame) const { return kin_.framePose(model_, model_.frameId(frame)); }

  int com = -1, foot[2] = {-1, -1}, chest = -1, waist = -1, posture = -1;
  std::vector<int> seat_R, seat_z;
  Eigen::VectorXd q, v;
  int failures = 0;

 private:
  const model::RobotModel& model_;
  const model::RobotDescription& desc_;
  model::KinematicsData kin_;
  std::unique_ptr<wbc::WholeBodyController> wbc_;
};

/// The joints within 0.08 rad of a URDF limit at q (the controller keeps 0.07 rad; for keyframe errors).
std::string jointsAtLimits(const model::RobotModel& m, const Eigen::VectorXd& q) {
  std::string out;
  const auto& lim = m.limits();
  for (int j = 0; j < m.nj(); ++j) {
    const double lo = q[7 + j] - lim.lower[j], hi = lim.upper[j] - q[7 + j];
    if (std::min(lo, hi) < 0.08) out += (out.empty() ? "" : ", ") + m.jointNames()[static_cast<size_t>(j)];
  }
  return out.empty() ? "none" : out;
}

Eigen::Vector3d soleCentre(const model::RobotDescription& d, const Eigen::Isometry3d& world_T_sole, bool left) {
  const Eigen::Vector2d c = d.sole.centreFor(left);
  return world_T_sole * Eigen::Vector3d(c.x(), c.y(), 0.0);
}

std::vector<std::string> seatFrames(const std::optional<SeatSpec>& seat) {
  std::vector<std::string> out;
  if (!seat) return out;
  for (const auto& p : seat->points) {
    if (std::find(out.begin(), out.end(), p.frame) == out.end()) out.push_back(p.frame);
  }
  return out;
}

/// The seated orientation of a thigh frame: its home x axis (forward along the front of the thigh) turned up,
/// its bone (-z, towards the knee) pointing forward: columns (e_z, y, -e_x) with y the home lateral axis.
Eigen::Matrix3d seatedThigh(const Eigen::Matrix3d& home) {
  Eigen::Vector3d y = home.col(1);
  y.z() = 0.0;
  y.normalize();
  Eigen::Matrix3d R;
  const Eigen::Vector3d z = -Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = y.cross(z);
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

}  // namespace

Eigen::VectorXd homeOnGround(const model::RobotModel& model, const model::RobotDescription& d) {
  if (!d.home) {
    throw Error("the robot has no solved home posture (run `locoman model home --robot " + d.source_file + "`)");
  }
  Eigen::VectorXd q = d.home->q;
  model::KinematicsData kin = model.createData();
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(model.nv());
  kin.update(model, q, v);
  const double z = 0.5 * (kin.framePose(model, model.frameId(d.frames.left_sole)).translation().z() +
                          kin.framePose(model, model.frameId(d.frames.right_sole)).translation().z());
  q[2] += d.sole.face_below_frame - z;
  return q;
}

MotionPlan makePlan(const MotionSpec& spec, const model::RobotModel& model, const model::RobotDescription& d) {
  MotionPlan p;
  p.kind = spec.kind;
  p.name = spec.name;
  p.h = spec.knot_interval;
  p.seat = spec.seat;
  const std::vector<std::string> names = phaseNames(spec.kind);
  if (spec.phases.size() != names.size()) {
    throw std::invalid_argument("motion '" + spec.name + "': expected " + std::to_string(names.size()) + " phases");
  }
  std::vector<int> intervals;
  for (size_t j = 0; j < names.size(); ++j) {
    if (spec.phases[j].first != names[j]) {
      throw std::invalid_argument("motion '" + spec.name + "': phase " + std::to_string(j) + " must be '" + names[j] +
                                  "', is '" + spec.phases[j].first + "'");
    }
    const double n = spec.phases[j].second / p.h;
    const long r = std::lround(n);
    if (r < 1 || std::abs(n - static_cast<double>(r)) > kKnotTolerance * std::max(1.0, n)) {
      throw std::invalid_argument("motion '" + spec.name + "': phase '" + names[j] + "' lasts " +
                                  std::to_string(spec.phases[j].second) + " s, not a positive whole number of knot "
                                  "intervals of " + std::to_string(p.h) + " s");
    }
    intervals.push_back(static_cast<int>(r));
  }
  p.phase_names = names;
  int N = 0;
  for (int n : intervals) N += n;
  p.knots = N + 1;
  const int K = p.knots;
  p.phase_of_knot.assign(static_cast<size_t>(K), static_cast<int>(names.size()) - 1);
  std::vector<int> phase_start;
  {
    int k = 0;
    for (size_t j = 0; j < intervals.size(); ++j) {
      phase_start.push_back(k);
      for (int i = 0; i < intervals[j]; ++i) p.phase_of_knot[static_cast<size_t>(k++)] = static_cast<int>(j);
    }
    phase_start.push_back(N);
  }

  // Contacts per phase.
  const int mover = spec.left ? 0 : 1;
  const bool stepping = spec.kind == MotionKind::kFootSpread || spec.kind == MotionKind::kReturnHome;
  p.contact.assign(static_cast<size_t>(K), {true, true, false});
  for (int k = 0; k < K; ++k) {
    const int ph = p.phase_of_knot[static_cast<size_t>(k)];
    if (stepping && ph == 1) p.contact[static_cast<size_t>(k)][static_cast<size_t>(mover)] = false;
    if (spec.kind == MotionKind::kSitToStand && ph == 0) p.contact[static_cast<size_t>(k)][2] = true;
  }

  // The home stance and the sole targets.
  p.q_home = homeOnGround(model, d);
  model::KinematicsData kin = model.createData();
  const Eigen::VectorXd zero_v = Eigen::VectorXd::Zero(model.nv());
  kin.update(model, p.q_home, zero_v);
  const model::FrameId sole_id[2] = {model.frameId(d.frames.left_sole), model.frameId(d.frames.right_sole)};
  const Eigen::Isometry3d home_sole[2] = {kin.framePose(model, sole_id[0]), kin.framePose(model, sole_id[1])};
  const Eigen::Vector3d home_com = kin.com();
  Eigen::Isometry3d spread = home_sole[mover];
  spread.translation().y() += (spec.left ? 1.0 : -1.0) * spec.spread_distance;
  p.sole_target.assign(static_cast<size_t>(K), {home_sole[0], home_sole[1]});
  if (stepping) {
    const Eigen::Isometry3d before = spec.kind == MotionKind::kFootSpread ? home_sole[mover] : spread;
    const Eigen::Isometry3d after = spec.kind == MotionKind::kFootSpread ? spread : home_sole[mover];
    for (int k = 0; k < K; ++k) {
      p.sole_target[static_cast<size_t>(k)][static_cast<size_t>(mover)] =
          p.phase_of_knot[static_cast<size_t>(k)] < 1 ? before : after;
    }
  }
  // Swings and transitions.
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < K;) {
      if (p.contact[static_cast<size_t>(k)][static_cast<size_t>(side)]) {
        ++k;
        continue;
      }
      int e = k;
      while (e + 1 < K && !p.contact[static_cast<size_t>(e + 1)][static_cast<size_t>(side)]) ++e;
      if (k == 0 || e == K - 1) throw std::invalid_argument("motion '" + spec.name + "': a swing at the start or end");
      SwingPlan s;
      s.side = side;
      s.first = k;
      s.last = e;
      s.lift_pose = p.sole_target[static_cast<size_t>(k - 1)][static_cast<size_t>(side)];
      s.land_pose = p.sole_target[static_cast<size_t>(e + 1)][static_cast<size_t>(side)];
      s.height = spec.swing_height;
      p.swings.push_back(s);
      k = e + 1;
    }
  }
  constexpr int kWindow = 5;  // knots around a lift-off or touch-down without the minimum normal force
  p.transition.assign(static_cast<size_t>(K), {false, false});
  for (int k = 0; k < K; ++k) {
    for (int side = 0; side < 2; ++side) {
      for (int j = std::max(0, k - kWindow); j <= std::min(K - 1, k + kWindow); ++j) {
        if (p.contact[static_cast<size_t>(j)][static_cast<size_t>(side)] != p.contact[static_cast<size_t>(k)][static_cast<size_t>(side)]) {
          p.transition[static_cast<size_t>(k)][static_cast<size_t>(side)] = true;
        }
      }
    }
  }

  // Keyframes and boundary conditions.
  const double dt = p.h / 4.0;
  const std::vector<std::string> sframes = seatFrames(spec.seat);
  Runner run(model, d, sframes, dt);
  auto wbc = [&]() -> wbc::WholeBodyController& { return run.controller(); };
  auto settle = [&](int ticks, const std::function<void(double)>& targets) {
    for (int n = 0; n < ticks; ++n) {
      targets(n * dt);
      run.tick();
    }
  };
  p.q_start = p.q_home;
  switch (spec.kind) {
    case MotionKind::kFootSpread:
    case MotionKind::kReturnHome: {
      // The spread stance (return_home: the start; foot_spread: the end, checked for reach): the moving sole
      // dragged to its spread pose (kinematically), the CoM between the feet.
      run.reset(p.q_home);
      Eigen::Isometry3d feet[2] = {home_sole[0], home_sole[1]};
      const Eigen::Isometry3d target = spread;
      const Eigen::Vector3d mid = 0.5 * (soleCentre(d, mover == 0 ? target : home_sole[0], true) +
                                         soleCentre(d, mover == 1 ? target : home_sole[1], false));
      const int ramp = static_cast<int>(2.0 / dt);
      settle(ramp + static_cast<int>(2.0 / dt), [&](double t) {
        const double s = minJerk(t / (ramp * dt));
        feet[mover].translation() = home_sole[mover].translation() + s * (target.translation() - home_sole[mover].translation());
        wbc().setContacts(true, feet[0], true, feet[1]);
        wbc().setComTarget(run.com, home_com + s * (Eigen::Vector3d(mid.x(), mid.y(), home_com.z()) - home_com),
                           Eigen::Vector3d::Zero());
        wbc().setPostureTarget(run.posture, p.q_home.tail(model.nj()));
        wbc().setPoseTarget(run.chest, Eigen::Isometry3d(kin.framePose(model, model.frameId(d.frames.torso)).linear()),
                            Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      });
      const double err = (run.pose(d.frames.left_sole).translation() - (mover == 0 ? target : home_sole[0]).translation()).norm() +
                         (run.pose(d.frames.right_sole).translation() - (mover == 1 ? target : home_sole[1]).translation()).norm();
      if (err > 1e-3) {
        throw Error("motion '" + spec.name + "': the keyframe IK cannot place the " + (spec.left ? "left" : "right") +
                    " sole " + mm(spec.spread_distance) + " outward (sole error " + mm(err) +
                    "): the legs cannot make this spread");
      }
      if (spec.kind == MotionKind::kReturnHome) p.q_start = run.q;
      break;
    }
    case MotionKind::kStandUp: {
      // The crouch: the CoM lowered by crouch_depth (plus 5 mm inside the bound) over the middle of the feet.
      run.reset(p.q_home);
      // The posture and chest tasks nearly off: at the ankle pitch limit the CoM goes down only with a strong
      // forward lean of the torso (about 1 rad for iCub).
      wbc().setWeight(run.chest, 1e-4);
      wbc().setWeight(run.posture, 1e-4);
      const Eigen::Vector3d goal(home_com.x(), home_com.y(), home_com.z() - spec.crouch_depth - 0.005);
      const int ramp = static_cast<int>(3.0 / dt);
      settle(ramp + static_cast<int>(2.0 / dt), [&](double t) {
        const double s = minJerk(t / (ramp * dt));
        wbc().setContacts(true, home_sole[0], true, home_sole[1]);
        wbc().setComTarget(run.com, home_com + s * (goal - home_com), Eigen::Vector3d::Zero());
        wbc().setPostureTarget(run.posture, p.q_home.tail(model.nj()));
        wbc().setPoseTarget(run.chest, Eigen::Isometry3d(kin.framePose(model, model.frameId(d.frames.torso)).linear()),
                            Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      });
      const double err = (run.kin().com() - goal).norm();
      if (err > 5e-3) {
        throw Error("motion '" + spec.name + "': the keyframe IK cannot lower the CoM by " + mm(spec.crouch_depth) +
                    " with the feet flat (CoM error " + mm(err) + ", CoM height reached " + mm(run.kin().com().z()) +
                    ", joints at their limits: " + jointsAtLimits(model, run.q) + ", torque margin " +
                    std::to_string(wbc().command().torque_margin) + " N m): the crouch is out of reach");
      }
      p.q_start = run.q;
      p.start_free = true;
      p.start_com_max_height = home_com.z() - spec.crouch_depth;
      break;
    }
    case MotionKind::kSitToStand: {
      // Seated: the thigh frames horizontal with the seat points on the box top, the feet at the home stance.
      run.reset(p.q_home);
      wbc().setEnabled(run.com, false);
      wbc().setWeight(run.posture, 1e-4);
      const double top = spec.seat->box.top();
      std::vector<Eigen::Matrix3d> R_home, R_seat;
      std::vector<double> z_seat;
      for (const auto& f : sframes) {
        R_home.push_back(kin.framePose(model, model.frameId(f)).linear());
        R_seat.push_back(seatedThigh(R_home.back()));
        // The frame's height that puts its (lowest) seat point on the top face.
        double lowest = std::numeric_limits<double>::infinity();
        for (const auto& sp : spec.seat->points) {
          if (sp.frame == f) lowest = std::min(lowest, (R_seat.back() * sp.point).z());
        }
        z_seat.push_back(top - lowest);
      }
      const int ramp = static_cast<int>(3.0 / dt);
      for (size_t i = 0; i < sframes.size(); ++i) {
        wbc().setEnabled(run.seat_R[i], true);
        wbc().setEnabled(run.seat_z[i], true);
      }
      // The seated posture: home with the specification's joint targets (arms forward, clear of the thighs), the
      // pelvis and chest upright.
      Eigen::VectorXd q_hold = p.q_home;
      for (const auto& [joint, value] : spec.seat->posture) q_hold[7 + model.jointIndex(joint)] = value;
      wbc().setEnabled(run.waist, true);
      wbc().setPoseTarget(run.waist, Eigen::Isometry3d(kin.framePose(model, model.frameId(d.frames.waist)).linear()),
                          Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      settle(ramp + static_cast<int>(4.0 / dt), [&](double t) {
        const double s = minJerk(t / (ramp * dt));
        wbc().setContacts(true, home_sole[0], true, home_sole[1]);
        for (size_t i = 0; i < sframes.size(); ++i) {
          const Eigen::Quaterniond qa(R_home[i]), qb(R_seat[i]);
          wbc().setPoseTarget(run.seat_R[i], Eigen::Isometry3d(qa.slerp(s, qb).toRotationMatrix()), Eigen::Vector3d::Zero(),
                              Eigen::Vector3d::Zero());
          const double z0 = kin.framePose(model, model.frameId(sframes[i])).translation().z();
          wbc().setHeightTarget(run.seat_z[i], z0 + s * (z_seat[i] - z0), 0.0);
        }
        wbc().setPostureTarget(run.posture, p.q_home.tail(model.nj()) + s * (q_hold.tail(model.nj()) - p.q_home.tail(model.nj())));
        wbc().setPoseTarget(run.chest, Eigen::Isometry3d(kin.framePose(model, model.frameId(d.frames.torso)).linear()),
                            Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      });
      p.q_start = run.q;
      // Check the seat points: on the top face, inside its footprint.
      const auto& box = spec.seat->box;
      for (size_t i = 0; i < spec.seat->points.size(); ++i) {
        const auto& sp = spec.seat->points[i];
        const Eigen::Vector3d w = run.pose(sp.frame) * sp.point;
        if (std::abs(w.z() - top) > 5e-4) {
          throw Error("motion '" + spec.name + "': the keyframe IK cannot seat the robot: seat point " +
                      std::to_string(i) + " (" + sp.frame + ") is " + mm(w.z() - top) + " from the box top at z = " +
                      mm(top) + " (joints at their limits: " + jointsAtLimits(model, run.q) + ")");
        }
        const Eigen::Vector3d rel = w - box.centre;
        if (std::abs(rel.x()) > 0.5 * box.size.x() - 0.01 || std::abs(rel.y()) > 0.5 * box.size.y() - 0.01) {
          throw Error("motion '" + spec.name + "': seat point " + std::to_string(i) + " (" + sp.frame + ") sits at (" +
                      mm(w.x()) + ", " + mm(w.y()) + "), not 1 cm inside the box top (centre (" + mm(box.centre.x()) +
                      ", " + mm(box.centre.y()) + "), size " + mm(box.size.x()) + " x " + mm(box.size.y()) + ")");
        }
        p.seat_targets.push_back(w);  // where it sits (within 0.5 mm of the top, checked above)
      }
      break;
    }
  }
  if (spec.kind != MotionKind::kFootSpread) {
    p.end_fixed = true;
    p.q_end = p.q_home;
  } else {
    p.end_com_centred = true;
  }
  if (spec.kind == MotionKind::kStandUp || spec.kind == MotionKind::kSitToStand) {
    kin.update(model, p.q_start, zero_v);
    p.com_rise_start = kin.com().z();
    p.com_rise_end = home_com.z();
    p.rise_first = phase_start[1];
    p.rise_last = phase_start[2];
  }
  if (spec.kind == MotionKind::kSitToStand) p.seat_off_knot = phase_start[1];
  return p;
}

Eigen::MatrixXd initialGuess(const MotionSpec& spec, const MotionPlan& p, const model::RobotModel& model,
                             const model::RobotDescription& d) {
  const int K = p.knots;
  const double h = p.h;
  constexpr int kTicksPerKnot = 4;
  const double dt = h / kTicksPerKnot;
  const std::vector<std::string> sframes = seatFrames(p.seat);
  Runner run(model, d, sframes, dt);
  run.reset(p.q_start);
  wbc::WholeBodyController& w = run.controller();
  model::KinematicsData kin = model.createData();
  const Eigen::VectorXd zero_v = Eigen::VectorXd::Zero(model.nv());
  kin.update(model, p.q_home, zero_v);
  const Eigen::Vector3d home_com = kin.com();
  const Eigen::Matrix3d home_chest = kin.framePose(model, model.frameId(d.frames.torso)).linear();
  kin.update(model, p.q_start, zero_v);
  const Eigen::Vector3d start_com = kin.com();
  std::vector<Eigen::Matrix3d> seat_R;
  std::vector<double> seat_z;
  for (const auto& f : sframes) {
    const Eigen::Isometry3d T = kin.framePose(model, model.frameId(f));
    seat_R.push_back(T.linear());
    seat_z.push_back(T.translation().z());
  }
  // CoM keyframes at the phase ends.
  const int nph = static_cast<int>(p.phase_names.size());
  std::vector<int> phase_end(static_cast<size_t>(nph), 0), phase_begin(static_cast<size_t>(nph), 0);
  for (int k = K - 1; k >= 0; --k) phase_begin[static_cast<size_t>(p.phase_of_knot[static_cast<size_t>(k)])] = k;
  for (int j = 0; j < nph; ++j) phase_end[static_cast<size_t>(j)] = j + 1 < nph ? phase_begin[static_cast<size_t>(j + 1)] : K - 1;
  auto centre = [&](int k, int side) {
    const Eigen::Vector2d c = d.sole.centreFor(side == 0);
    return Eigen::Vector3d(p.sole_target[static_cast<size_t>(k)][static_cast<size_t>(side)] * Eigen::Vector3d(c.x(), c.y(), 0.0));
  };
  std::vector<Eigen::Vector3d> com_key(static_cast<size_t>(nph + 1));
  com_key[0] = start_com;
  const int mover = spec.left ? 0 : 1;
  for (int j = 0; j < nph; ++j) {
    const int e = phase_end[static_cast<size_t>(j)];
    Eigen::Vector3d c = com_key[static_cast<size_t>(j)];
    switch (p.kind) {
      case MotionKind::kFootSpread:
      case MotionKind::kReturnHome:
        if (j <= 1) {
          const Eigen::Vector3d s = centre(e, 1 - mover);
          c.head<2>() = s.head<2>();
        } else {
          c.head<2>() = (0.5 * (centre(e, 0) + centre(e, 1))).head<2>();
        }
        if (p.end_fixed && j == nph - 1) c = home_com;
        break;
      case MotionKind::kStandUp:
        if (j >= 1) c = home_com;
        break;
      case MotionKind::kSitToStand:
        if (j == 0) {
          const Eigen::Vector3d m = 0.5 * (centre(e, 0) + centre(e, 1));
          c.head<2>() = m.head<2>();
        } else {
          c = home_com;
        }
        break;
    }
    com_key[static_cast<size_t>(j + 1)] = c;
  }

  Eigen::MatrixXd Q(model.nq(), K);
  Q.col(0) = p.q_start;
  const int ticks = (K - 1) * kTicksPerKnot;
  for (int n = 0; n < ticks; ++n) {
    const double t = (n + 1) * dt;  // the target of the configuration this tick produces
    const int k = std::min(static_cast<int>(std::floor(t / h + 1e-9)), K - 1);
    const int ph = p.phase_of_knot[static_cast<size_t>(k)];
    const double t0 = phase_begin[static_cast<size_t>(ph)] * h, t1 = phase_end[static_cast<size_t>(ph)] * h;
    const double u = t1 > t0 ? (t - t0) / (t1 - t0) : 1.0;
    const double s = minJerk(u), sd = t1 > t0 ? minJerkRate(u) / (t1 - t0) : 0.0;
    const auto& c = p.contact[static_cast<size_t>(k)];
    w.setContacts(c[0], p.sole_target[static_cast<size_t>(k)][0], c[1], p.sole_target[static_cast<size_t>(k)][1]);
    for (int side = 0; side < 2; ++side) w.setEnabled(run.foot[side], !c[static_cast<size_t>(side)]);
    for (const auto& sw : p.swings) {
      if (k < sw.first || k > sw.last) continue;
      const double ta = (sw.first - 1) * h, tb = (sw.last + 1) * h;
      const double us = (t - ta) / (tb - ta);
      const double m = minJerk(us), md = minJerkRate(us) / (tb - ta);
      Eigen::Isometry3d T = sw.lift_pose;
      T.translation() += m * (sw.land_pose.translation() - sw.lift_pose.translation());
      T.translation().z() += swingProfile(sw.height, us);
      w.setPoseTarget(run.foot[sw.side], T, md * (sw.land_pose.translation() - sw.lift_pose.translation()),
                      Eigen::Vector3d::Zero());
    }
    const Eigen::Vector3d& ca = com_key[static_cast<size_t>(ph)];
    const Eigen::Vector3d& cb = com_key[static_cast<size_t>(ph + 1)];
    w.setComTarget(run.com, ca + s * (cb - ca), sd * (cb - ca));
    // Posture: home, or for the stand-up motions a blend from the start posture during the rise.
    Eigen::VectorXd posture = p.q_home.tail(model.nj());
    const bool stand = p.kind == MotionKind::kStandUp || p.kind == MotionKind::kSitToStand;
    if (stand) {
      const double r = ph == 0 ? 0.0 : ph == 1 ? s : 1.0;
      posture = p.q_start.tail(model.nj()) + r * (p.q_home.tail(model.nj()) - p.q_start.tail(model.nj()));
    }
    w.setPostureTarget(run.posture, posture);
    w.setPoseTarget(run.chest, Eigen::Isometry3d(home_chest), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    w.setWeight(run.chest, stand ? 0.05 : 1.0);
    const bool seated = c[2];
    for (size_t i = 0; i < sframes.size(); ++i) {
      w.setEnabled(run.seat_R[i], seated);
      w.setEnabled(run.seat_z[i], seated);
      w.setPoseTarget(run.seat_R[i], Eigen::Isometry3d(seat_R[i]), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      w.setHeightTarget(run.seat_z[i], seat_z[i], 0.0);
    }
    run.tick();
    if ((n + 1) % kTicksPerKnot == 0) Q.col((n + 1) / kTicksPerKnot) = run.q;
  }
  // At rest at both ends, as the NLP's boundary rows ask (x_0 = x_1 = x_2, x_{N-2} = x_{N-1} = x_N).
  Q.col(1) = Q.col(0);
  Q.col(2) = Q.col(0);
  Q.col(K - 1) = p.end_fixed ? p.q_end : Q.col(K - 3);
  Q.col(K - 2) = Q.col(K - 1);
  Q.col(K - 3) = Q.col(K - 1);
  return Q;
}

}  // namespace locoman::offline
