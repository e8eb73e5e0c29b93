#include "locoman/wbc/whole_body_controller.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "locoman/io/robot_config.hpp"
#include "locoman/model/robot_dynamics.hpp"
#include "locoman/qp/solver.hpp"
#include "../../support/alloc_counter.hpp"
#include "../../support/test_paths.hpp"

namespace locoman::wbc {
namespace {

TaskSettings task(const std::string& name, const std::string& type, const std::string& frame, double gain,
                  double weight, int priority = 0) {
  TaskSettings t;
  t.name = name;
  t.type = type;
  t.frame = frame;
  t.gain = gain;
  t.weight = weight;
  t.priority = priority;
  return t;
}

ControllerSettings walkingTasks(bool strict) {
  ControllerSettings s;
  s.dt = 0.01;
  s.tasks = {task("com", "com", "", 10.0, 10.0, 0),
             task("left_foot", "pose", "l_sole", 10.0, 10.0, 0),
             task("right_foot", "pose", "r_sole", 10.0, 10.0, 0),
             task("waist", "orientation", "root_link", 5.0, 1.0, strict ? 1 : 0),
             task("waist_height", "height", "root_link", 5.0, 0.1, strict ? 1 : 0),
             task("torso", "orientation", "chest", 5.0, 1.0, strict ? 1 : 0),
             task("head", "orientation", "head", 5.0, 0.1, strict ? 1 : 0),
             task("left_hand", "position", "l_hand_dh_frame", 5.0, 0.1, strict ? 1 : 0),
             task("posture", "posture", "", 5.0, 0.01, strict ? 2 : 0)};
  s.tasks[1].enabled = false;
  s.tasks[2].enabled = false;
  s.tasks[6].enabled = true;
  return s;
}

class WbcTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { robot_ = new io::Robot(io::loadRobot(locoman::testing::icubRobotYaml())); }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  const model::RobotModel& model() const { return *robot_->model; }
  Eigen::VectorXd home() const { return robot_->description.home->q; }
  static io::Robot* robot_;
};
io::Robot* WbcTest::robot_ = nullptr;

// Every task's Jacobian against central finite differences of its value along random directions, and its
// error against the value's difference to the target.
TEST_F(WbcTest, TaskJacobiansAndErrorsMatchFiniteDifferences) {
  const auto& m = model();
  WholeBodyController c(m, walkingTasks(false));
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  Eigen::VectorXd q = home();
  for (int j = 0; j < m.nj(); ++j) q[7 + j] += 0.05 * n01(rng);
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
  auto kin = m.createData();
  // Targets away from the current values, so errors are non-trivial.
  kin.update(m, q, v);
  for (int i = 0; i < c.numTasks(); ++i) {
    c.setEnabled(i, true);
    const auto& t = c.task(i);
    if (t.type == "com") c.setComTarget(i, kin.com() + Eigen::Vector3d(0.01, -0.02, 0.005), Eigen::Vector3d::Zero());
    if (!t.frame.empty()) {
      Eigen::Isometry3d target = kin.framePose(m, m.frameId(t.frame));
      target.translation() += Eigen::Vector3d(0.003, 0.002, -0.004);
      target.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()) * target.linear();
      c.setPoseTarget(i, target, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      c.setHeightTarget(i, target.translation().z(), 0.0);
    }
    if (t.type == "posture") c.setPostureTarget(i, home().tail(m.nj()));
  }
  c.setContacts(false, Eigen::Isometry3d::Identity(), false, Eigen::Isometry3d::Identity());
  (void)c.step(q, v);

  // Task value as a vector: position-like parts directly; orientations through the error to a fixed target.
  auto value = [&](const Eigen::VectorXd& qq, int i) -> Eigen::VectorXd {
    kin.update(m, qq, v);
    const auto& t = c.task(i);
    if (t.type == "com") return kin.com();
    if (t.type == "posture") return qq.tail(m.nj());
    const Eigen::Isometry3d x = kin.framePose(m, m.frameId(t.frame));
    Eigen::VectorXd out(6);
    out.head<3>() = x.translation();
    // Rotation vector of x relative to the identity-perturbation at q: log(R(qq) R(q)')
    kin.update(m, q, v);
    const Eigen::Matrix3d R0 = kin.framePose(m, m.frameId(t.frame)).linear();
    const Eigen::AngleAxisd aa(x.linear() * R0.transpose());
    out.tail<3>() = aa.angle() * aa.axis();
    if (t.type == "pose") return out;
    if (t.type == "position") return out.head<3>();
    if (t.type == "orientation") return out.tail<3>();
    return out.segment<1>(2);
  };
  const double h = 1e-6;
  for (int i = 0; i < c.numTasks(); ++i) {
    const Eigen::MatrixXd J = c.taskJacobian(i);
    for (int trial = 0; trial < 3; ++trial) {
      Eigen::VectorXd dv(m.nv());
      for (int k = 0; k < m.nv(); ++k) dv[k] = n01(rng);
      Eigen::VectorXd qp(m.nq()), qm(m.nq());
      m.integrate(q, dv, h, qp);
      m.integrate(q, dv, -h, qm);
      const Eigen::VectorXd fd = (value(qp, i) - value(qm, i)) / (2 * h);
      EXPECT_LT((J * dv - fd).norm(), 1e-5 * std::max(1.0, fd.norm())) << c.task(i).name;
    }
  }
  // Errors: com and position errors are target - value; the orientation error rotates the frame onto the target.
  kin.update(m, q, v);
  for (int i = 0; i < c.numTasks(); ++i) {
    const auto& t = c.task(i);
    const Eigen::VectorXd e = c.taskError(i);
    if (t.type == "com") {
      EXPECT_LT((e - Eigen::Vector3d(0.01, -0.02, 0.005)).norm(), 1e-12);
    }
    if (t.type == "position" || t.type == "pose") {
      EXPECT_LT((e.head<3>() - Eigen::Vector3d(0.003, 0.002, -0.004)).norm(), 1e-12) << t.name;
    }
    if (t.type == "orientation" || t.type == "pose") {
      const Eigen::Vector3d rot = e.tail<3>();
      EXPECT_NEAR(rot.norm(), 0.05, 1e-12) << t.name;
      EXPECT_LT((rot.normalized() - Eigen::Vector3d(1, 2, 3).normalized()).norm(), 1e-9) << t.name;
    }
    if (t.type == "height") {
      EXPECT_NEAR(e[0], -0.004, 1e-12);
    }
    if (t.type == "posture") {
      EXPECT_LT((e - (home().tail(m.nj()) - q.tail(m.nj()))).norm(), 1e-12);
    }
  }
}

// Closed kinematic loop: from a perturbed posture with both feet held, integrating the commanded velocity drives
// the CoM and the orientations to their targets while the feet stay where they are and the limits hold.
void convergeFromPerturbedPosture(const model::RobotModel& m, const Eigen::VectorXd& home, bool strict) {
  WholeBodyController c(m, walkingTasks(strict));
  auto kin = m.createData();
  Eigen::VectorXd q = home, v = Eigen::VectorXd::Zero(m.nv());
  kin.update(m, q, v);
  const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole")), R = kin.framePose(m, m.frameId("r_sole"));
  const Eigen::Vector3d com_target = kin.com() + Eigen::Vector3d(0.02, 0.03, -0.02);
  std::vector<std::pair<int, Eigen::Isometry3d>> home_frames;
  for (int i = 0; i < c.numTasks(); ++i) {
    if (!c.task(i).frame.empty()) home_frames.emplace_back(i, kin.framePose(m, m.frameId(c.task(i).frame)));
  }
  // Perturb the joints, then move the base so the left sole is back on its pose (the right one is off by a little).
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  for (int j = 0; j < m.nj(); ++j) q[7 + j] += 0.03 * n01(rng);
  c.setContacts(true, L, true, R);
  c.setComTarget(c.taskIndex("com"), com_target, Eigen::Vector3d::Zero());
  for (const auto& [i, T] : home_frames) {
    c.setPoseTarget(i, T, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    c.setHeightTarget(i, T.translation().z() - 0.02, 0.0);
  }
  c.setPostureTarget(c.taskIndex("posture"), home.tail(m.nj()));
  for (int k = 0; k < 300; ++k) {
    const Command& cmd = c.step(q, v);
    ASSERT_FALSE(cmd.held) << "tick " << k << " " << qp::toString(cmd.status);
    for (int j = 0; j < m.nj(); ++j) {
      ASSERT_GE(cmd.v[6 + j], c.jointVelocityLower()[j] - 1e-6);
      ASSERT_LE(cmd.v[6 + j], c.jointVelocityUpper()[j] + 1e-6);
    }
    q = cmd.q_next;
  }
  kin.update(m, q, v);
  // Strict: the CoM (first level) is reached exactly; weighted: a compromise with the lower-weight tasks.
  EXPECT_LT((kin.com() - com_target).norm(), strict ? 1e-4 : 1e-2);
  EXPECT_LT((kin.framePose(m, m.frameId("l_sole")).translation() - L.translation()).norm(), 1e-4);
  EXPECT_LT((kin.framePose(m, m.frameId("r_sole")).translation() - R.translation()).norm(), 1e-4);
  EXPECT_LT(orientationError(L.linear(), kin.framePose(m, m.frameId("l_sole")).linear()).norm(), 1e-4);
  for (const auto& [i, T] : home_frames) {
    if (c.task(i).name == "torso") {
      EXPECT_LT(orientationError(T.linear(), kin.framePose(m, m.frameId("chest")).linear()).norm(), 0.05);
    }
  }
  const auto& lim = m.limits();
  for (int j = 0; j < m.nj(); ++j) {
    EXPECT_GE(q[7 + j], lim.lower[j] - 1e-9);
    EXPECT_LE(q[7 + j], lim.upper[j] + 1e-9);
  }
}

// Sets walking-like targets at the home posture (single support on the left when `single`).
void setHomeTargets(WholeBodyController& c, const model::RobotModel& m, const Eigen::VectorXd& q, bool single) {
  auto kin = m.createData();
  kin.update(m, q, Eigen::VectorXd::Zero(m.nv()));
  const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole")), R = kin.framePose(m, m.frameId("r_sole"));
  c.setContacts(true, L, !single, R);
  c.setComTarget(c.taskIndex("com"), kin.com() + Eigen::Vector3d(0.0, single ? 0.05 : 0.0, -0.01),
                 Eigen::Vector3d(0.05, 0.0, 0.0));
  for (int i = 0; i < c.numTasks(); ++i) {
    if (c.task(i).frame.empty()) continue;
    Eigen::Isometry3d T = kin.framePose(m, m.frameId(c.task(i).frame));
    if (c.task(i).name == "right_foot") T.translation().z() += 0.02;
    c.setPoseTarget(i, T, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    c.setHeightTarget(i, T.translation().z(), 0.0);
  }
  c.setEnabled(c.taskIndex("right_foot"), single);
  c.setPostureTarget(c.taskIndex("posture"), q.tail(m.nj()));
}

// The controller's QP is the task cost rebuilt here from the task Jacobians and errors (checked against finite
// differences above), the gains, weights and feed-forwards; handed to Ipopt it has the same optimum.
TEST_F(WbcTest, LevelQpIsTheTaskCostAndAgreesWithIpopt) {
  const auto& m = model();
  for (bool strict : {false, true}) {
    WholeBodyController c(m, walkingTasks(strict));
    const Eigen::VectorXd q = home();
    setHomeTargets(c, m, q, true);
    const Command& cmd = c.step(q, Eigen::VectorXd::Zero(m.nv()));
    ASSERT_FALSE(cmd.held);
    ASSERT_EQ(cmd.levels_solved, c.numLevels());
    if (!strict) {
      // P = sum_i w_i J_i'J_i + reg I, q = -sum_i w_i J_i' r_i with r_i = feed-forward + gain_i e_i.
      const ControllerSettings settings = walkingTasks(false);
      Eigen::MatrixXd P = settings.regularization * Eigen::MatrixXd::Identity(m.nv(), m.nv());
      Eigen::VectorXd g = Eigen::VectorXd::Zero(m.nv());
      for (int i = 0; i < c.numTasks(); ++i) {
        if (!c.enabled(i)) continue;
        const auto& t = c.task(i);
        const Eigen::MatrixXd J = c.taskJacobian(i);
        Eigen::VectorXd r = t.gain * c.taskError(i);
        if (t.type == "com") r += Eigen::Vector3d(0.05, 0.0, 0.0);
        P += t.weight * J.transpose() * J;
        g -= t.weight * J.transpose() * r;
      }
      const qp::Problem& level = c.levelProblem(0);
      const Eigen::MatrixXd upper = Eigen::MatrixXd(level.P);
      const Eigen::MatrixXd full = upper + upper.transpose() - Eigen::MatrixXd(upper.diagonal().asDiagonal());
      EXPECT_LT((full - P).lpNorm<Eigen::Infinity>(), 1e-9 * std::max(1.0, P.lpNorm<Eigen::Infinity>()));
      EXPECT_LT((level.q - g).lpNorm<Eigen::Infinity>(), 1e-9 * std::max(1.0, g.lpNorm<Eigen::Infinity>()));
    }
    const qp::Problem& last = c.levelProblem(c.numLevels() - 1);
    auto ipopt = qp::makeSolver("ipopt");
    qp::Settings s;
    s.eps_abs = 1e-9;
    s.eps_rel = 1e-9;
    ASSERT_EQ(ipopt->setup(last, s), qp::Status::kSolved);
    ASSERT_EQ(ipopt->solve(last), qp::Status::kSolved);
    EXPECT_NEAR(last.objective(cmd.v), last.objective(ipopt->x()), 1e-6 * std::max(1.0, std::abs(last.objective(cmd.v))));
    EXPECT_LT((cmd.v - ipopt->x()).lpNorm<Eigen::Infinity>(), 1e-4) << "strict " << strict;
    // The stance foot does not move (to the contact feedback, zero here) and the joint bounds hold.
    auto kin = m.createData();
    kin.update(m, q, Eigen::VectorXd::Zero(m.nv()));
    Eigen::MatrixXd J(6, m.nv());
    kin.frameJacobian(m, m.frameId("l_sole"), J);
    EXPECT_LT((J * cmd.v).norm(), 1e-6);
  }
}

// A strict cascade keeps the first level's optimum: its tasks' rows achieve what the first level alone achieves.
TEST_F(WbcTest, StrictCascadeKeepsTheHigherLevelsOptimum) {
  const auto& m = model();
  ControllerSettings only_first = walkingTasks(true);
  for (auto& t : only_first.tasks) {
    if (t.priority > 0) t.enabled = false;
  }
  WholeBodyController a(m, walkingTasks(true)), b(m, only_first);
  const Eigen::VectorXd q = home();
  setHomeTargets(a, m, q, true);
  setHomeTargets(b, m, q, true);
  for (int i = 0; i < b.numTasks(); ++i) {
    if (b.task(i).priority > 0) b.setEnabled(i, false);
  }
  const Eigen::VectorXd va = a.step(q, Eigen::VectorXd::Zero(m.nv())).v;
  const Eigen::VectorXd vb = b.step(q, Eigen::VectorXd::Zero(m.nv())).v;
  for (const std::string name : {"com", "right_foot"}) {
    const Eigen::MatrixXd J = a.taskJacobian(a.taskIndex(name));
    EXPECT_LT((J * va - J * vb).lpNorm<Eigen::Infinity>(), 1e-5) << name;
  }
  // ... and the lower levels did change the solution (they are not ignored).
  EXPECT_GT((va - vb).norm(), 1e-3);
}

// Quasi-static torques in single support against DART's gravity vector: the contact wrench is unique then, so
// tau = g_j - J_j' f with J_b' f = g_b, solved here with a full-pivot LU of DART's own numbers.
TEST_F(WbcTest, PredictedTorquesBalanceDartGravity) {
  const auto& m = model();
  WholeBodyController c(m, walkingTasks(false));
  const Eigen::VectorXd q = home();
  Eigen::VectorXd tau(m.nj());
  c.predictTorques(q, true, false, tau);
  model::RobotDynamics dyn(m);
  dyn.setState(q, Eigen::VectorXd::Zero(m.nv()));
  const Eigen::VectorXd g = dyn.gravityForces();
  auto kin = m.createData();
  kin.update(m, q, Eigen::VectorXd::Zero(m.nv()));
  Eigen::MatrixXd J(6, m.nv());
  kin.frameJacobian(m, m.frameId("l_sole"), J);
  const Eigen::Matrix<double, 6, 6> Jb = J.leftCols<6>();
  const Eigen::Matrix<double, 6, 1> f = Jb.transpose().fullPivLu().solve(g.head<6>());
  const Eigen::VectorXd expected = g.tail(m.nj()) - J.rightCols(m.nj()).transpose() * f;
  EXPECT_LT((tau - expected).lpNorm<Eigen::Infinity>(), 1e-6);
  // The wrench carries the weight.
  EXPECT_NEAR(f[2], m.totalMass() * 9.81, 1e-3 * m.totalMass() * 9.81);
  // The right leg, in the air, holds nothing but its own weight; the left knee carries the body.
  EXPECT_GT(std::abs(tau[m.jointIndex("l_knee")]), 3.0 * std::abs(tau[m.jointIndex("r_knee")]));
}

// Double support with the CoM moved over the left foot: the predicted torques of the loaded leg approach the
// single-support ones (the load goes to the foot under the CoM, not into ankle moments), and with the CoM midway
// both legs carry the same.
TEST_F(WbcTest, DoubleSupportTorquesFollowTheLoadedFoot) {
  const auto& m = model();
  WholeBodyController c(m, walkingTasks(false));
  auto kin = m.createData();
  Eigen::VectorXd q = home(), v = Eigen::VectorXd::Zero(m.nv());
  kin.update(m, q, v);
  const Eigen::Isometry3d L = kin.framePose(m, m.frameId("l_sole")), R = kin.framePose(m, m.frameId("r_sole"));
  Eigen::VectorXd tau_ds(m.nj()), tau_ss(m.nj());
  c.predictTorques(q, true, true, tau_ds);
  EXPECT_NEAR(tau_ds[m.jointIndex("l_knee")], tau_ds[m.jointIndex("r_knee")], 0.01);
  // Shift the CoM 6 cm towards the left sole with both feet held (kinematic loop of the controller itself).
  setHomeTargets(c, m, q, false);
  c.setComTarget(c.taskIndex("com"), kin.com() + Eigen::Vector3d(0.0, 0.06, 0.0), Eigen::Vector3d::Zero());
  for (int k = 0; k < 300; ++k) q = c.step(q, v).q_next;
  kin.update(m, q, v);
  ASSERT_LT(std::abs(kin.com().y() - L.translation().y()), 0.02);
  c.predictTorques(q, true, true, tau_ds);
  c.predictTorques(q, true, false, tau_ss);
  for (const char* joint : {"l_knee", "l_hip_roll", "l_ankle_pitch"}) {
    const int j = m.jointIndex(joint);
    EXPECT_LT(std::abs(tau_ds[j] - tau_ss[j]), 0.25 * std::abs(tau_ss[j]) + 0.5) << joint << " ds " << tau_ds[j]
                                                                                     << " ss " << tau_ss[j];
  }
  (void)R;
}

// With a low effort limit on the stance knee, the torque rows keep the predicted knee torque at the limit while
// the same motion without them exceeds it.
TEST_F(WbcTest, TorqueRowsKeepThePredictedTorqueWithinTheLimit) {
  model::RobotDescription desc = robot_->description;
  const auto& m0 = model();
  Eigen::VectorXd tau0(m0.nj());
  WholeBodyController probe(m0, walkingTasks(false));
  probe.predictTorques(home(), true, false, tau0);
  const double limit = std::abs(tau0[m0.jointIndex("l_knee")]) * 1.05;
  desc.model.limit_overrides["l_knee"].effort = limit;
  const model::RobotModel m(desc.model);
  auto run = [&](int torque_rows) {
    ControllerSettings s = walkingTasks(false);
    s.max_torque_rows = torque_rows;
    WholeBodyController c(m, s);
    Eigen::VectorXd q = home();
    double worst = 0.0;
    int active = 0;
    for (int k = 0; k < 100; ++k) {
      // Lower the CoM: the stance knee bends and its torque grows.
      setHomeTargets(c, m, home(), true);
      auto kin = m.createData();
      kin.update(m, home(), Eigen::VectorXd::Zero(m.nv()));
      c.setComTarget(c.taskIndex("com"), kin.com() + Eigen::Vector3d(0.0, 0.04, -0.06), Eigen::Vector3d::Zero());
      const Command& cmd = c.step(q, Eigen::VectorXd::Zero(m.nv()));
      EXPECT_FALSE(cmd.held);
      active = std::max(active, cmd.torque_rows_active);
      worst = std::max(worst, std::abs(cmd.predicted_torque[m.jointIndex("l_knee")]));
      q = cmd.q_next;
    }
    return std::make_pair(worst, active);
  };
  const auto [with_rows, active] = run(6);
  const auto [without_rows, none] = run(0);
  EXPECT_GT(active, 0);
  EXPECT_EQ(none, 0);
  EXPECT_GT(without_rows, 1.2 * limit);
  EXPECT_LT(with_rows, limit + 0.02 * limit);  // linearisation error of one tick
}

TEST_F(WbcTest, StepIsAllocationFreeAndBadInputHoldsTheCommand) {
  const auto& m = model();
  for (bool strict : {false, true}) {
    WholeBodyController c(m, walkingTasks(strict));
    const Eigen::VectorXd q = home();
    const Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv());
    setHomeTargets(c, m, q, true);
    (void)c.step(q, v);
    const Eigen::VectorXd last = c.command().v;
    if (locoman::testing::allocationCountingAvailable()) {
      locoman::testing::ScopedAllocationCount count;
      for (int k = 0; k < 20; ++k) (void)c.step(q, v);
      EXPECT_EQ(count.count(), 0u) << "strict " << strict;
    }
    Eigen::VectorXd bad = q;
    bad[10] = std::numeric_limits<double>::quiet_NaN();
    const Command& held = c.step(bad, v);
    EXPECT_TRUE(held.held);
    EXPECT_EQ(held.status, qp::Status::kInvalidInput);
    EXPECT_EQ(c.failures(), 1);
    EXPECT_LT((held.v - c.command().v).norm(), 1e-15);
    EXPECT_TRUE(held.v.allFinite());
  }
}

TEST_F(WbcTest, BadSettingsAreRejectedWithTheirName) {
  const auto& m = model();
  ControllerSettings s = walkingTasks(false);
  s.tasks[0].gain = 200.0;  // gain * dt = 2
  EXPECT_THROW({ WholeBodyController c(m, s); }, std::invalid_argument);
  s = walkingTasks(false);
  s.tasks[3].frame = "root_lnk";
  try {
    WholeBodyController c(m, s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("root_link"), std::string::npos) << e.what();
  }
  s = walkingTasks(true);
  s.tasks.back().priority = 0;  // posture above other levels
  EXPECT_THROW({ WholeBodyController c(m, s); }, std::invalid_argument);
  s = walkingTasks(false);
  s.tasks.push_back(s.tasks[0]);
  EXPECT_THROW({ WholeBodyController c(m, s); }, std::invalid_argument);
}

TEST_F(WbcTest, WeightedControllerConvergesWithFeetHeld) { convergeFromPerturbedPosture(model(), home(), false); }
TEST_F(WbcTest, StrictCascadeConvergesWithFeetHeld) { convergeFromPerturbedPosture(model(), home(), true); }

}  // namespace
}  // namespace locoman::wbc
