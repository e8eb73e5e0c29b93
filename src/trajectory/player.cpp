#include "locoman/trajectory/player.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "locoman/trajectory/spline.hpp"

namespace locoman::trajectory {

namespace {

constexpr double kTimeEps = 1e-9;

Eigen::Quaterniond quat(const Eigen::Ref<const Eigen::VectorXd>& c, Eigen::Index at) {
  return Eigen::Quaterniond(c[at + 3], c[at], c[at + 1], c[at + 2]);
}

void putQuat(Eigen::Ref<Eigen::VectorXd> c, Eigen::Index at, const Eigen::Quaterniond& qt) {
  c[at] = qt.x();
  c[at + 1] = qt.y();
  c[at + 2] = qt.z();
  c[at + 3] = qt.w();
}

double yawOfX(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

}  // namespace

void PlayerSettings::validate() const {
  if (!(dt > 0.0) || !std::isfinite(dt) || dt > 1.0) {
    throw std::invalid_argument("TrajectoryPlayer: dt must be in (0, 1] s, got " + std::to_string(dt));
  }
}

void TrajectoryPlayer::load(const std::string& folder, const PlayerSettings& settings) {
  const std::filesystem::path p = std::filesystem::path(folder) / "trajectory.csv";
  load(readTrajectoryCsv(p.string()), settings);
}

void TrajectoryPlayer::load(const Trajectory& trajectory, const PlayerSettings& settings) {
  settings.validate();
  if (const std::string problem = trajectory.check(); !problem.empty()) {
    throw std::invalid_argument("TrajectoryPlayer: " + problem);
  }
  loaded_ = false;
  started_ = false;
  settings_ = settings;
  trajectory_ = trajectory;
  resample();
  current_ = makeReference();
  start_ref_ = makeReference();
  ramp_.q = Eigen::VectorXd::Zero(trajectory_.nq());
  loaded_ = true;
}

void TrajectoryPlayer::requireJoints(const std::vector<std::string>& joints) const {
  if (joints != trajectory_.header.joints) {
    std::string want, got;
    for (const auto& j : joints) want += " " + j;
    for (const auto& j : trajectory_.header.joints) got += " " + j;
    throw std::invalid_argument("TrajectoryPlayer: the trajectory's joints are [" + got + " ] but the controller's are [" +
                                want + " ]");
  }
}

void TrajectoryPlayer::resample() {
  const Trajectory& tr = trajectory_;
  const int K = tr.knots();
  const double h = tr.header.knot_interval;
  duration_ = h * (K - 1);
  const double dt = settings_.dt;
  int S = static_cast<int>(std::floor(duration_ / dt + kTimeEps)) + 1;
  if ((S - 1) * dt < duration_ - kTimeEps) ++S;  // a last sample at the end
  table_t_.resize(S);
  for (int i = 0; i < S; ++i) table_t_[i] = std::min(i * dt, duration_);

  ConfigurationSpline cs;
  cs.fit(0.0, h, tr.q);
  CubicSpline com;
  com.fit(0.0, h, tr.com);
  tq_.resize(tr.nq(), S);
  tv_.resize(tr.nv(), S);
  tcom_.resize(3, S);
  tcomv_.resize(3, S);
  tzmp_.resize(2, S);
  tforces_.resize(tr.forces.rows(), S);
  tphase_.assign(static_cast<size_t>(S), 0);
  tcontact_.assign(static_cast<size_t>(S), {false, false, false});
  Eigen::VectorXd qv(tr.nq()), vv(tr.nv()), c3(3), cv3(3);
  for (int i = 0; i < S; ++i) {
    const double tau = table_t_[i];
    cs.evaluate(tau, qv, vv);
    tq_.col(i) = qv;
    tv_.col(i) = vv;
    com.evaluate(tau, c3, &cv3);
    tcom_.col(i) = c3;
    tcomv_.col(i) = cv3;
    const double u = std::clamp(tau / h, 0.0, static_cast<double>(K - 1));
    const int k = std::min(static_cast<int>(std::floor(u + kTimeEps)), K - 1);
    const int k1 = std::min(k + 1, K - 1);
    const double a = std::clamp(u - k, 0.0, 1.0);
    tzmp_.col(i) = (1.0 - a) * tr.zmp.col(k) + a * tr.zmp.col(k1);
    tforces_.col(i) = (1.0 - a) * tr.forces.col(k) + a * tr.forces.col(k1);
    tphase_[static_cast<size_t>(i)] = tr.phase[static_cast<size_t>(k)];
    tcontact_[static_cast<size_t>(i)] = tr.contact[static_cast<size_t>(k)];
  }
  // Soles: held while in contact, a clamped spline through each swing (from its last contact knot to its
  // touch-down knot).
  for (int side = 0; side < 2; ++side) {
    const Eigen::MatrixXd& poses = side == 0 ? tr.left_sole : tr.right_sole;
    tsole_[side].setZero(13, S);
    // Per knot: the knot whose pose a contact run holds, or -1 for swing knots.
    std::vector<int> held(static_cast<size_t>(K), -1);
    for (int k = 0; k < K; ++k) {
      if (!tr.contact[static_cast<size_t>(k)][static_cast<size_t>(side)]) continue;
      held[static_cast<size_t>(k)] =
          (k > 0 && held[static_cast<size_t>(k - 1)] >= 0) ? held[static_cast<size_t>(k - 1)] : k;
    }
    // Swing runs [b, e] of knots without contact, with their spline over [max(b-1, 0), min(e+1, K-1)].
    std::vector<PoseSpline> splines;
    std::vector<int> run_of(static_cast<size_t>(K), -1), run_start;
    for (int k = 0; k < K;) {
      if (held[static_cast<size_t>(k)] >= 0) {
        ++k;
        continue;
      }
      int e = k;
      while (e + 1 < K && held[static_cast<size_t>(e + 1)] < 0) ++e;
      const int a = std::max(k - 1, 0), b = std::min(e + 1, K - 1);
      PoseSpline ps;
      if (b > a) {
        ps.fit(a * h, h, poses.middleCols(a, b - a + 1));
      } else {
        ps.fit(a * h, h, poses.middleCols(a, 1).replicate(1, 2));
      }
      for (int j = k; j <= e; ++j) run_of[static_cast<size_t>(j)] = static_cast<int>(splines.size());
      splines.push_back(ps);
      k = e + 1;
    }
    for (int i = 0; i < S; ++i) {
      const double tau = table_t_[i];
      const int k = std::min(static_cast<int>(std::floor(tau / h + kTimeEps)), K - 1);
      auto col = tsole_[side].col(i);
      if (held[static_cast<size_t>(k)] >= 0) {
        col.head<7>() = poses.col(held[static_cast<size_t>(k)]);
        col.tail<6>().setZero();
      } else {
        Eigen::Isometry3d T;
        Eigen::Vector3d lin, ang;
        splines[static_cast<size_t>(run_of[static_cast<size_t>(k)])].evaluate(tau, T, lin, ang);
        col.head<3>() = T.translation();
        const Eigen::Quaterniond qt(T.linear());
        col[3] = qt.x();
        col[4] = qt.y();
        col[5] = qt.z();
        col[6] = qt.w();
        col.segment<3>(7) = lin;
        col.segment<3>(10) = ang;
      }
    }
  }
}

Reference TrajectoryPlayer::makeReference() const {
  Reference r;
  r.q = Eigen::VectorXd::Zero(trajectory_.nq());
  r.v = Eigen::VectorXd::Zero(trajectory_.nv());
  r.forces = Eigen::VectorXd::Zero(trajectory_.forces.rows());
  r.phase_name = trajectory_.header.phases.empty() ? std::string_view() : trajectory_.header.phases.front();
  return r;
}

void TrajectoryPlayer::tableSample(double tau, Reference& out) const noexcept {
  const int S = static_cast<int>(table_t_.size());
  const double u = std::clamp(tau, 0.0, duration_) / settings_.dt;
  const int i = std::min(static_cast<int>(std::floor(u + kTimeEps)), S - 1);
  const int i1 = std::min(i + 1, S - 1);
  const double span = table_t_[i1] - table_t_[i];
  const double a = span > 0.0 ? std::clamp((std::clamp(tau, 0.0, duration_) - table_t_[i]) / span, 0.0, 1.0) : 0.0;
  const Trajectory& tr = trajectory_;
  const int nj = static_cast<int>(tr.header.joints.size());
  // Configuration: positions and joints linear, the base orientation by slerp.
  out.q.head<3>() = (1.0 - a) * tq_.col(i).head<3>() + a * tq_.col(i1).head<3>();
  putQuat(out.q, 3, quat(tq_.col(i), 3).slerp(a, quat(tq_.col(i1), 3)));
  out.q.tail(nj) = (1.0 - a) * tq_.col(i).tail(nj) + a * tq_.col(i1).tail(nj);
  out.v = (1.0 - a) * tv_.col(i) + a * tv_.col(i1);
  out.com = (1.0 - a) * tcom_.col(i) + a * tcom_.col(i1);
  out.com_velocity = (1.0 - a) * tcomv_.col(i) + a * tcomv_.col(i1);
  out.zmp = (1.0 - a) * tzmp_.col(i) + a * tzmp_.col(i1);
  out.forces = (1.0 - a) * tforces_.col(i) + a * tforces_.col(i1);
  const double h = tr.header.knot_interval;
  const int k = std::min(static_cast<int>(std::floor(std::clamp(tau, 0.0, duration_) / h + kTimeEps)), tr.knots() - 1);
  const auto& c = tr.contact[static_cast<size_t>(k)];
  out.contact[0] = c[0];
  out.contact[1] = c[1];
  out.seat_contact = c[2];
  out.phase = tr.phase[static_cast<size_t>(k)];
  out.phase_name = tr.header.phases[static_cast<size_t>(out.phase)];
  for (int side = 0; side < 2; ++side) {
    const auto A = tsole_[side].col(i);
    const auto B = tsole_[side].col(i1);
    out.world_T_sole[side].setIdentity();
    out.world_T_sole[side].translation() = (1.0 - a) * A.head<3>() + a * B.head<3>();
    out.world_T_sole[side].linear() = quat(A, 3).slerp(a, quat(B, 3)).toRotationMatrix();
    out.sole_linear_velocity[side] = (1.0 - a) * A.segment<3>(7) + a * B.segment<3>(7);
    out.sole_angular_velocity[side] = (1.0 - a) * A.segment<3>(10) + a * B.segment<3>(10);
  }
  out.trajectory_time = std::clamp(tau, 0.0, duration_);
  out.finished = tau > duration_ + kTimeEps;
  // Planar alignment.
  if (!align_.isApprox(Eigen::Isometry3d::Identity())) {
    const Eigen::Matrix3d& R = align_.linear();
    out.q.head<3>() = align_ * Eigen::Vector3d(out.q.head<3>());
    putQuat(out.q, 3, Eigen::Quaterniond(R) * quat(out.q, 3));
    out.v.head<3>() = R * Eigen::Vector3d(out.v.head<3>());
    out.v.segment<3>(3) = R * Eigen::Vector3d(out.v.segment<3>(3));
    out.com = align_ * out.com;
    out.com_velocity = R * out.com_velocity;
    out.zmp = (align_ * Eigen::Vector3d(out.zmp.x(), out.zmp.y(), 0.0)).head<2>();
    for (Eigen::Index p = 0; p + 2 < out.forces.size(); p += 3) {
      out.forces.segment<3>(p) = R * Eigen::Vector3d(out.forces.segment<3>(p));
    }
    for (int side = 0; side < 2; ++side) {
      out.world_T_sole[side] = align_ * out.world_T_sole[side];
      out.sole_linear_velocity[side] = R * out.sole_linear_velocity[side];
      out.sole_angular_velocity[side] = R * out.sole_angular_velocity[side];
    }
  }
}

bool TrajectoryPlayer::start(const RampIn& ramp) noexcept {
  if (!loaded_ || ramp.q.size() != trajectory_.nq() || !ramp.q.allFinite() || !ramp.com.allFinite() ||
      !ramp.world_T_left.matrix().allFinite() || !ramp.world_T_right.matrix().allFinite() ||
      !(ramp.duration >= 0.0) || !std::isfinite(ramp.duration)) {
    return false;
  }
  ramp_.q = ramp.q;  // same size: no allocation
  ramp_.com = ramp.com;
  ramp_.world_T_left = ramp.world_T_left;
  ramp_.world_T_right = ramp.world_T_right;
  ramp_.duration = ramp.duration;
  ramp_.align = ramp.align;
  ramp_duration_ = ramp.duration;
  ramp_sole_[0] = ramp.world_T_left;
  ramp_sole_[1] = ramp.world_T_right;
  align_.setIdentity();
  if (ramp.align) {
    // The trajectory's first feet -> the current feet: rotation about z by the heading difference, then the
    // translation of the feet's midpoint (in the ground plane).
    const Eigen::Vector3d t_left = tsole_[0].col(0).head<3>(), t_right = tsole_[1].col(0).head<3>();
    const double t_yaw = 0.5 * (yawOfX(quat(tsole_[0].col(0), 3).toRotationMatrix()) +
                                yawOfX(quat(tsole_[1].col(0), 3).toRotationMatrix()));
    const double c_yaw = 0.5 * (yawOfX(ramp.world_T_left.linear()) + yawOfX(ramp.world_T_right.linear()));
    const Eigen::Vector3d tm = 0.5 * (t_left + t_right);
    const Eigen::Vector3d cm = 0.5 * (ramp.world_T_left.translation() + ramp.world_T_right.translation());
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(c_yaw - t_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    align_.linear() = Rz;
    Eigen::Vector3d shift = Eigen::Vector3d(cm.x(), cm.y(), 0.0) - Rz * Eigen::Vector3d(tm.x(), tm.y(), 0.0);
    align_.translation() = shift;
  }
  tableSample(0.0, start_ref_);
  tick_ = 0;
  started_ = true;
  return true;
}

void TrajectoryPlayer::sample(double t, Reference& out) const noexcept {
  out.t = t;
  if (!started_ || t >= ramp_duration_ || ramp_duration_ <= 0.0) {
    tableSample(t - ramp_duration_, out);
    out.ramping = false;
    return;
  }
  // Min-jerk ramp from the current state to the (aligned) first sample.
  const double T = ramp_duration_;
  const double u = std::clamp(t / T, 0.0, 1.0);
  const double s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
  const double sd = 30.0 * u * u * (1.0 - u) * (1.0 - u) / T;
  const Reference& g = start_ref_;
  const int nj = static_cast<int>(trajectory_.header.joints.size());
  out.q.head<3>() = ramp_.q.head<3>() + s * (g.q.head<3>() - ramp_.q.head<3>());
  out.q.tail(nj) = ramp_.q.tail(nj) + s * (g.q.tail(nj) - ramp_.q.tail(nj));
  const Eigen::Quaterniond qc = quat(ramp_.q, 3).normalized();
  const Eigen::Quaterniond qg = quat(g.q, 3).normalized();
  putQuat(out.q, 3, qc.slerp(s, qg));
  out.v.head<3>() = sd * (g.q.head<3>() - ramp_.q.head<3>());
  const Eigen::AngleAxisd phi(qg * qc.conjugate());
  out.v.segment<3>(3) = sd * phi.angle() * phi.axis();
  out.v.tail(nj) = sd * (g.q.tail(nj) - ramp_.q.tail(nj));
  out.com = ramp_.com + s * (g.com - ramp_.com);
  out.com_velocity = sd * (g.com - ramp_.com);
  for (int side = 0; side < 2; ++side) {
    const Eigen::Isometry3d& A = ramp_sole_[side];
    const Eigen::Isometry3d& B = g.world_T_sole[side];
    out.world_T_sole[side].setIdentity();
    out.world_T_sole[side].translation() = A.translation() + s * (B.translation() - A.translation());
    const Eigen::Quaterniond qa(A.linear()), qb(B.linear());
    out.world_T_sole[side].linear() = qa.slerp(s, qb).toRotationMatrix();
    out.sole_linear_velocity[side] = sd * (B.translation() - A.translation());
    const Eigen::AngleAxisd d(qb * qa.conjugate());
    out.sole_angular_velocity[side] = sd * d.angle() * d.axis();
  }
  out.contact[0] = g.contact[0];
  out.contact[1] = g.contact[1];
  out.seat_contact = g.seat_contact;
  out.forces = g.forces;
  out.zmp = g.zmp;
  out.phase = -1;
  out.phase_name = ramp_name_;
  out.trajectory_time = 0.0;
  out.ramping = true;
  out.finished = false;
}

const Reference& TrajectoryPlayer::step() noexcept {
  sample(static_cast<double>(tick_) * settings_.dt, current_);
  ++tick_;
  return current_;
}

}  // namespace locoman::trajectory
