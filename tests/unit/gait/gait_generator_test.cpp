// IS-MPC in open loop: ZMP constraints, footstep bounds and CoM boundedness re-checked from the generator's outputs
// for several command scripts, agreement of the MPC QP with Ipopt, and no allocation per tick.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <random>

#include "alloc_counter.hpp"
#include "locoman/gait/gait_generator.hpp"

namespace locoman::gait {
namespace {

struct GaitRun {
  std::vector<GaitSample> samples;
  std::vector<Footstep> footsteps;
  int failures = 0;
};

GaitRun simulate(const CommandSchedule& cmd, double duration, GaitSettings s = GaitSettings{}) {
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  GaitRun r;
  const int n = static_cast<int>(std::lround(duration / s.dt));
  r.samples.reserve(n);
  for (int k = 0; k < n; ++k) r.samples.push_back(gen.step(cmd));
  r.footsteps = gen.footsteps();
  r.failures = gen.qpFailures();
  return r;
}

void checkZmpAndFootsteps(const GaitRun& r, const GaitSettings& s, const std::string& label, int allowed_failures = 0) {
  // A failed solve keeps the previous plan shifted by one sample; it is counted, and allowed only where the test says.
  ASSERT_LE(r.failures, allowed_failures) << label;
  double worst = 0.0;
  for (const auto& smp : r.samples) {
    const Eigen::Vector2d local = Eigen::Rotation2Dd(-smp.zmp_box_theta) * (smp.zmp - smp.zmp_box_centre);
    worst = std::max({worst, std::abs(local.x()) - 0.5 * s.zmp_box_x, std::abs(local.y()) - 0.5 * s.zmp_box_y});
    // CoM bounded with respect to the ZMP.
    ASSERT_LT((smp.com.head<2>() - smp.zmp).norm(), 0.2) << label << " t " << smp.t;
  }
  EXPECT_LT(worst, 1e-6) << label;
  for (size_t j = 2; j < r.footsteps.size(); ++j) {
    const Footstep& f = r.footsteps[j];
    const Footstep& prev = r.footsteps[j - 1];
    ASSERT_NE(f.side, prev.side) << label;
    const Eigen::Vector2d local = Eigen::Rotation2Dd(-prev.theta) * (f.position - prev.position);
    const double lateral = lateralSign(f.side) * s.footsteps.lateral_distance;
    EXPECT_LE(std::abs(local.x()), 0.5 * s.footsteps.kinematic_box_x + 1e-6) << label << " step " << j;
    EXPECT_LE(std::abs(local.y() - lateral), 0.5 * s.footsteps.kinematic_box_y + 1e-6) << label << " step " << j;
    EXPECT_LE(std::abs(f.theta - prev.theta), s.footsteps.theta_max + 1e-6) << label << " step " << j;
  }
}

TEST(GaitGenerator, StraightWalkingTracksTheVelocityAndStops) {
  const GaitSettings s;
  const CommandSchedule cmd({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}});
  const GaitRun r = simulate(cmd, 26.0);
  checkZmpAndFootsteps(r, s, "straight");  // no QP failure, the stop included
  // Mean velocity once at cruise (between 5 s and 20 s) within 10 %.
  const auto at = [&](double t) { return r.samples[static_cast<size_t>(std::lround(t / s.dt)) - 1]; };
  const double v = (at(19.0).com.x() - at(5.0).com.x()) / 14.0;
  EXPECT_NEAR(v, 0.15, 0.015);
  // Stopped in double support with the CoM between the feet.
  const GaitSample& last = r.samples.back();
  EXPECT_EQ(last.support, Support::kDouble);
  EXPECT_LT(last.com_velocity.norm(), 1e-3);
  const Footstep& a = r.footsteps[r.footsteps.size() - 1];
  const Footstep& b = r.footsteps[r.footsteps.size() - 2];
  const Eigen::Vector2d mid = 0.5 * (a.position + b.position);
  EXPECT_LE(std::abs(last.com.x() - mid.x()), 0.5 * s.zmp_box_x + 1e-3);  // inside the standing box between the feet
  EXPECT_LE(std::abs(last.com.y() - mid.y()), 0.5 * s.zmp_box_y + 1e-3);
  EXPECT_NEAR((a.position - b.position).norm(), s.footsteps.lateral_distance, 0.5 * s.footsteps.kinematic_box_y + 1e-6);
}

TEST(GaitGenerator, LateralAndTurningInPlace) {
  const GaitSettings s;
  checkZmpAndFootsteps(simulate(CommandSchedule({{0.0, 0.0, 0.05, 0.0}}), 20.0), s, "lateral");
  const GaitRun turn = simulate(CommandSchedule({{0.0, 0.0, 0.0, 0.3}}), 20.0);
  checkZmpAndFootsteps(turn, s, "turn");
  EXPECT_GT(std::abs(turn.footsteps.back().theta), 1.0);
}

TEST(GaitGenerator, CuspScenarioOfTheTroPaper) {
  const CommandSchedule cmd({{0.0, 0.2, 0.0, 0.2}, {10.0, -0.2, 0.0, 0.0}});
  // The default preview and longer ones (the anticipative tail must stay consistent with any T_p above the bound).
  for (const double preview : {1.5, 2.0, 3.0}) {
    GaitSettings s;
    s.footsteps.preview = preview;
    checkZmpAndFootsteps(simulate(cmd, 20.0, s), s, "cusp, T_p " + std::to_string(preview));
  }
}

// The generator's QP is written on the ZMP positions of the horizon (ring order: sample s in slot s mod C). With the
// ZMP velocities u_i as variables (z_{k+i+1} = z_k + delta sum_{j<=i} u_j) its cost must be sum u_i^2 plus the
// footstep term (up to a constant), and its stability row must weigh u_j by exp(-j eta delta) minus the
// exp(-C eta delta) of the jump to the conjectured ZMP after T_c (the anticipative tail, walking).
TEST(GaitGenerator, QpOnZmpPositionsIsTheZmpVelocityProblem) {
  const GaitSettings s;
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  const CommandSchedule cmd({{0.0, 0.15, 0.0, 0.1}});
  const int C = gen.controlSamples();
  const double eta = std::sqrt(s.gravity / s.com_height);
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0.0, 0.1);
  int checked = 0;
  for (int k = 0; k < 500; ++k) {
    const double z0[2] = {gen.stateX().zmp, gen.stateY().zmp};
    (void)gen.step(cmd);
    if (k < 150 || k % 70 != 0) continue;  // walking (the initial double support lasts 1 s)
    const qp::Problem& p = gen.lastProblem();
    const int n = p.n;
    const int F = (n - 2 * C) / 2;
    ASSERT_EQ(2 * C + 2 * F, n);
    // x = T v + x0, v = [u_x, u_y, f_x, f_y].
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(n);
    for (int a = 0; a < 2; ++a) {
      for (int i = 0; i < C; ++i) {
        const int slot = (k + i + 1) % C;
        x0[a * C + slot] = z0[a];
        for (int j = 0; j <= i; ++j) T(a * C + slot, a * C + j) = s.dt;
      }
    }
    for (int j = 2 * C; j < n; ++j) T(j, j) = 1.0;
    const Eigen::MatrixXd P = Eigen::MatrixXd(p.P).selfadjointView<Eigen::Upper>();
    auto zCost = [&](const Eigen::VectorXd& v) {
      const Eigen::VectorXd x = T * v + x0;
      return 0.5 * x.dot(P * x) + p.q.dot(x);
    };
    auto uCost = [&](const Eigen::VectorXd& v) {  // sum u^2 + beta |f|^2 + (the footstep gradient) . f
      return v.head(2 * C).squaredNorm() + s.beta * v.tail(2 * F).squaredNorm() + p.q.tail(2 * F).dot(v.tail(2 * F));
    };
    Eigen::VectorXd v0 = Eigen::VectorXd::Zero(n);
    const double offset = zCost(v0) - uCost(v0);
    for (int trial = 0; trial < 3; ++trial) {
      Eigen::VectorXd v(n);
      for (int j = 0; j < n; ++j) v[j] = normal(rng);
      EXPECT_NEAR(zCost(v) - uCost(v), offset, 1e-8 * std::max(1.0, std::abs(uCost(v)))) << "tick " << k;
    }
    // The stability rows (the last two), on the velocities.
    const Eigen::MatrixXd A = Eigen::MatrixXd(p.A);
    for (int a = 0; a < 2; ++a) {
      const Eigen::RowVectorXd row = A.row(p.m - 2 + a) * T;
      for (int j = 0; j < C; ++j) {
        const double expected = std::exp(-j * eta * s.dt) - std::exp(-C * eta * s.dt);
        EXPECT_NEAR(row[a * C + j], expected, 1e-9) << "tick " << k << " axis " << a << " u_" << j;
        EXPECT_EQ(row[(1 - a) * C + j], 0.0);
      }
    }
    ++checked;
  }
  EXPECT_EQ(checked, 5);
}

// The IS-MPC QP as the generator builds it, at several ticks of a walk: the active-set solution agrees with Ipopt.
TEST(GaitGenerator, MpcQpAgreesWithIpopt) {
  GaitGenerator gen;
  gen.configure(GaitSettings{}, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  const CommandSchedule cmd({{0.0, 0.15, 0.0, 0.1}});
  int compared = 0;
  for (int k = 1; k <= 600; ++k) {
    (void)gen.step(cmd);
    if (k % 75 != 0) continue;
    const qp::Problem& p = gen.lastProblem();
    ASSERT_EQ(gen.lastSolver().info().status, qp::Status::kSolved);
    auto ipopt = qp::makeSolver("ipopt");
    qp::Settings s;
    s.eps_abs = s.eps_rel = 1e-10;
    ASSERT_EQ(ipopt->setup(p, s), qp::Status::kSolved);
    ASSERT_EQ(ipopt->solve(p), qp::Status::kSolved) << "tick " << k;
    const double ref = ipopt->info().objective, obj = gen.lastSolver().info().objective;
    EXPECT_NEAR(obj, ref, 1e-6 * std::max(1.0, std::abs(ref))) << "tick " << k;
    // The variables are the ZMP positions of the horizon and the footstep positions (m).
    EXPECT_LT((gen.lastSolver().x() - ipopt->x()).lpNorm<Eigen::Infinity>(), 1e-5) << "tick " << k;
    ++compared;
  }
  EXPECT_EQ(compared, 8);
}

// Recursive feasibility (T-RO Prop. 5): anticipative tail, T_p above the bound, 10 minutes of random command
// changes within the robot's capacity (and a second script with a longer preview): not one infeasible QP, and the
// CoM stays bounded with respect to the ZMP.
GaitSettings velocityObjective() {
  GaitSettings s;
  s.objective = MpcObjective::kVelocity;
  return s;
}

// The seed paper's objective (Humanoids 2016, Sect. V) as the generator assembles it on the ring of ZMP positions:
// for ZMP trajectories drawn at random (footsteps at zero), 1/2 x'Px + q'x must equal, up to a constant, the sum of
// the squared ZMP velocities plus w (v_ave - v_ref)^2 per axis, v_ave the CoM velocity averaged over the first nu
// samples of the exact LIP simulated sample by sample from the generator's state (Lip::step, not the QP's
// coefficients), v_ref the command rotated by the heading (the mean yaw of the two latest footsteps, read from the
// generator's footstep list), on a walk that turns.
void checkVelocityObjective(int samples) {
  GaitSettings s = velocityObjective();
  s.velocity_samples = samples;
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  const CommandSchedule cmd({{0.0, 0.12, 0.02, 0.15}});
  const int C = gen.controlSamples();
  const Lip lip(s.com_height, s.gravity, s.dt);
  const int nu = samples > 0 ? samples : C;
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 0.05);
  int checked = 0;
  for (int k = 0; k < 800; ++k) {
    const LipState st[2] = {gen.stateX(), gen.stateY()};
    double heading = 0.0;
    {
      const auto& fs = gen.footsteps();
      int last_left = -1, last_right = -1;
      for (int j = 0; j < static_cast<int>(fs.size()); ++j) (fs[j].side == Side::kLeft ? last_left : last_right) = j;
      const double yl = fs[last_left].theta;
      double yr = fs[last_right].theta;
      while (yr - yl > M_PI) yr -= 2.0 * M_PI;
      while (yr - yl < -M_PI) yr += 2.0 * M_PI;
      heading = 0.5 * (yl + yr);
    }
    (void)gen.step(cmd);
    if (k < 150 || k % 90 != 0) continue;  // walking, at several phases of the steps
    const Eigen::Vector2d v_ref = Eigen::Rotation2Dd(heading) * Eigen::Vector2d(0.12, 0.02);
    const qp::Problem& p = gen.lastProblem();
    const Eigen::MatrixXd P = Eigen::MatrixXd(p.P).selfadjointView<Eigen::Upper>();
    auto qpCost = [&](const Eigen::VectorXd& x) { return 0.5 * x.dot(P * x) + p.q.dot(x); };
    auto paperCost = [&](const Eigen::VectorXd& x) {
      double J = 0.0;
      for (int a = 0; a < 2; ++a) {
        LipState lst = st[a];
        double z_prev = st[a].zmp, v_sum = 0.0;
        for (int i = 1; i <= C; ++i) {
          const double z = x[a * C + (k + i) % C];  // sample k+i in slot (k+i) mod C
          const double u = (z - z_prev) / s.dt;
          J += u * u;
          if (i <= nu) {
            lst = lip.step(lst, u);
            v_sum += lst.com_velocity;
          }
          z_prev = z;
        }
        const double e = v_sum / nu - v_ref[a];
        J += s.velocity_weight * e * e;
      }
      return J;
    };
    // The two auxiliary variables (the last ones) hold the average velocity: they follow from the last two
    // (equality) rows.
    const Eigen::MatrixXd A = Eigen::MatrixXd(p.A);
    ASSERT_EQ(p.l[p.m - 1], p.u[p.m - 1]);
    auto complete = [&](Eigen::VectorXd x) {
      for (int r = 0; r < 2; ++r) {
        const int row = p.m - 2 + r;
        EXPECT_EQ(A(row, p.n - 2 + r), 1.0);
        x[p.n - 2 + r] = 0.0;
        x[p.n - 2 + r] = p.l[row] - A.row(row).dot(x);
      }
      return x;
    };
    const Eigen::VectorXd x0 = complete(Eigen::VectorXd::Zero(p.n));
    const double offset = qpCost(x0) - paperCost(x0);
    for (int trial = 0; trial < 3; ++trial) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(p.n);
      for (int j = 0; j < 2 * C; ++j) x[j] = normal(rng);
      x = complete(x);
      EXPECT_NEAR(qpCost(x) - paperCost(x), offset, 1e-7 * std::max(1.0, std::abs(paperCost(x)))) << "tick " << k;
    }
    // The footstep term is the regularisation: P's footstep diagonal is 2 x its weight.
    EXPECT_NEAR(P(2 * C, 2 * C), 2.0 * s.velocity_footstep_weight, 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, 7);
}

TEST(GaitGenerator, VelocityObjectiveIsTheSeedPapersCostOnTheSimulatedLip) {
  checkVelocityObjective(0);  // the whole control horizon (the default)
  checkVelocityObjective(7);  // a window shorter than a step
}

// Walking with the seed paper's objective: the CoM tracks the commanded velocity through the velocity term (the
// footsteps follow), the ZMP stays in its boxes and the footsteps in theirs (re-checked from the outputs), the
// robot stops on a zero command. Control case: with the velocity term's weight at 1e-6 the same command is not
// tracked (the footsteps' regularisation alone does not make the robot walk at speed).
TEST(GaitGenerator, VelocityObjectiveWalksAtTheCommandedVelocity) {
  const GaitSettings s = velocityObjective();
  const CommandSchedule cmd({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}});
  const GaitRun r = simulate(cmd, 26.0, s);
  checkZmpAndFootsteps(r, s, "velocity objective, straight");
  const auto at = [&](const GaitRun& run, double t) { return run.samples[static_cast<size_t>(std::lround(t / s.dt)) - 1]; };
  const double v = (at(r, 19.0).com.x() - at(r, 5.0).com.x()) / 14.0;
  EXPECT_NEAR(v, 0.15, 0.015);
  EXPECT_LT(r.samples.back().com_velocity.norm(), 1e-3);
  EXPECT_EQ(r.samples.back().support, Support::kDouble);
  checkZmpAndFootsteps(simulate(CommandSchedule({{0.0, 0.0, 0.05, 0.0}}), 20.0, s), s, "velocity objective, lateral");
  const GaitRun turn = simulate(CommandSchedule({{0.0, 0.0, 0.0, 0.3}}), 20.0, s);
  checkZmpAndFootsteps(turn, s, "velocity objective, turn");
  EXPECT_GT(std::abs(turn.footsteps.back().theta), 1.0);

  GaitSettings weak = s;
  weak.velocity_weight = 1e-6;
  const GaitRun c = simulate(cmd, 26.0, weak);
  const double v_weak = (at(c, 19.0).com.x() - at(c, 5.0).com.x()) / 14.0;
  EXPECT_LT(v_weak, 0.5 * 0.15) << "control case: without the velocity term the command must not be tracked";
}

TEST(GaitGenerator, VelocityObjectiveSettingsAreValidated) {
  GaitSettings s = velocityObjective();
  s.velocity_samples = -1;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s.velocity_samples = 101;  // C = 100
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s.velocity_samples = 100;
  EXPECT_NO_THROW(s.validate());
  s.velocity_weight = -1.0;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  MpcObjective o = MpcObjective::kCandidates;
  EXPECT_TRUE(parseObjective("velocity", o));
  EXPECT_EQ(o, MpcObjective::kVelocity);
  EXPECT_FALSE(parseObjective("Velocity", o));
}

void randomCommands(unsigned seed, double preview, double duration, GaitSettings s = GaitSettings{}) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> vx(-0.1, 0.2), vy(-0.012, 0.012), w(-0.15, 0.15);
  std::vector<VelocityCommand> cmds;
  for (double t = 0.0; t < duration; t += 5.0) cmds.push_back({t, vx(rng), vy(rng), w(rng)});
  s.footsteps.preview = preview;
  ASSERT_GE(s.footsteps.preview, s.previewBound());
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0), 2000);
  const CommandSchedule schedule(cmds);
  int not_solved = 0;
  double worst = 0.0, first_failure = -1.0;
  const int ticks = static_cast<int>(std::lround(duration / s.dt));
  for (int k = 0; k < ticks; ++k) {
    const GaitSample& smp = gen.step(schedule);
    if (smp.status != qp::Status::kSolved) {
      if (not_solved++ == 0) first_failure = smp.t;
    }
    worst = std::max(worst, (smp.com.head<2>() - smp.zmp).norm());
  }
  EXPECT_EQ(not_solved, 0) << "first at t = " << first_failure << " s (preview " << preview << " s)";
  EXPECT_EQ(gen.qpFailures(), 0);
  EXPECT_LT(worst, 0.15);  // CoM bounded with respect to the ZMP
  EXPECT_GT(gen.footsteps().size(), static_cast<size_t>(duration / 2.0));
}

TEST(GaitGenerator, TenMinutesOfRandomCommandsStayFeasible) { randomCommands(2026, 1.5, 600.0); }

TEST(GaitGenerator, RandomCommandsWithALongerPreviewStayFeasible) { randomCommands(7, 2.5, 150.0); }

TEST(GaitGenerator, RandomCommandsStayFeasibleWithTheVelocityObjective) {
  randomCommands(11, 1.5, 150.0, velocityObjective());
}

TEST(GaitGenerator, PreviewSatisfiesTheFeasibilityBound) {
  const GaitSettings s;
  EXPECT_GE(s.footsteps.preview, s.previewBound());
}

// The LIP re-initialised from a measured CoM: 3 cm away (above the 2 cm threshold) it restarts there with the
// measured velocity, exactly; 1 cm away (below) nothing changes. After the restart the IS-MPC keeps solving, the ZMP
// stays in its boxes and the CoM stays bounded (from 2 s after the restart its DCM within 0.1 m of the ZMP box
// across).
TEST(GaitGenerator, ReinitialisesTheLipFromTheMeasuredComBeyondTheThreshold) {
  GaitSettings s;
  s.reinit_threshold = 0.02;
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  const CommandSchedule cmd({{0.0, 0.1, 0.0, 0.0}});
  GaitRun r;
  for (int k = 0; k < 300; ++k) gen.step(cmd);
  const Eigen::Vector2d c(gen.stateX().com, gen.stateY().com);
  const double zx = gen.stateX().zmp, zy = gen.stateY().zmp;
  // Below the threshold: unchanged.
  EXPECT_FALSE(gen.reinitialise(c + Eigen::Vector2d(0.0, 0.01), Eigen::Vector2d(0.3, 0.0)));
  EXPECT_EQ(gen.stateY().com, c.y());
  // Non-finite: ignored.
  EXPECT_FALSE(gen.reinitialise(Eigen::Vector2d(NAN, 0.0), Eigen::Vector2d::Zero()));
  // Above: the measured CoM and velocity, the ZMP kept.
  // A drift along the walk (the measured CoM 2.5 cm ahead of the LIP's, at the LIP's velocity): the footsteps,
  // still variables, absorb it. (A 3 cm lateral jump with 5 cm/s sideways makes the QP infeasible within a step:
  // 236 failed ticks and a diverging CoM; the threshold must stay below what the ZMP box can recover.)
  const Eigen::Vector2d measured = c + Eigen::Vector2d(0.025, 0.0);
  const Eigen::Vector2d measured_v(gen.stateX().com_velocity, gen.stateY().com_velocity);
  EXPECT_TRUE(gen.reinitialise(measured, measured_v));
  EXPECT_EQ(gen.reinitialisations(), 1);
  EXPECT_EQ(gen.stateX().com, measured.x());
  EXPECT_EQ(gen.stateY().com, measured.y());
  EXPECT_EQ(gen.stateX().com_velocity, measured_v.x());
  EXPECT_EQ(gen.stateY().com_velocity, measured_v.y());
  EXPECT_EQ(gen.stateX().zmp, zx);
  EXPECT_EQ(gen.stateY().zmp, zy);
  // The next sample starts from it: one exact LIP step away (within the step's motion, under 1 cm).
  const GaitSample& first = gen.step(cmd);
  EXPECT_LT((first.com.head<2>() - measured).norm(), 0.01);
  for (int k = 0; k < 500; ++k) r.samples.push_back(gen.step(cmd));
  r.footsteps = gen.footsteps();
  r.failures = gen.qpFailures();
  checkZmpAndFootsteps(r, s, "after the re-initialisation");
  const double eta = std::sqrt(s.gravity / s.com_height);
  for (std::size_t k = 200; k < r.samples.size(); ++k) {
    const auto& smp = r.samples[k];
    const Eigen::Vector2d dcm = smp.com.head<2>() + smp.com_velocity.head<2>() / eta;
    const Eigen::Vector2d local = Eigen::Rotation2Dd(-smp.zmp_box_theta) * (dcm - smp.zmp_box_centre);
    EXPECT_LT(std::abs(local.y()), 0.5 * s.zmp_box_y + 0.1) << k;
  }
  // Off (threshold 0): never.
  GaitGenerator off;
  off.configure(GaitSettings{}, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  EXPECT_FALSE(off.reinitialise(Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d::Zero()));
}

// The footsteps the console draws as planned (GaitGenerator::plannedFootsteps): none while standing; walking, the
// first one is the footstep that lifts off next (same side, orientation and, to the tick's re-solve, position), and
// the chain of the swing target and the planned footsteps satisfies the kinematic box and theta_max re-checked here.
TEST(GaitGenerator, PlannedFootstepsAreTheFootstepsPlacedNext) {
  const GaitSettings s;
  GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
  const CommandSchedule cmd({{0.0, 0.0, 0.0, 0.0}, {1.0, 0.15, 0.0, 0.15}, {9.0, 0.0, 0.0, 0.0}});
  PlannedFootstep plan[16], before[16];
  int n_before = 0, lift_offs = 0, chains = 0;
  double worst_lift_off = 0.0, worst_final = 0.0;
  std::vector<std::pair<int, Eigen::Vector2d>> predicted;  // (footstep index, planned position at its lift-off)
  for (int k = 0; k < static_cast<int>(std::lround(14.0 / s.dt)); ++k) {
    const std::size_t placed = gen.footsteps().size();
    (void)gen.step(cmd);
    const int n = gen.plannedFootsteps(plan, 16);
    ASSERT_GE(n, 0);
    if (gen.time() < 1.0 - 1e-9 || gen.time() > 12.0) {
      EXPECT_EQ(n, 0) << "t " << gen.time();
    }
    if (gen.footsteps().size() == placed + 1) {  // a lift-off this tick: the new footstep was planned first before
      ASSERT_GT(n_before, 0) << "t " << gen.time();
      const Footstep& f = gen.footsteps().back();
      EXPECT_EQ(f.side, before[0].side);
      EXPECT_NEAR(f.theta, before[0].theta, 1e-12);
      worst_lift_off = std::max(worst_lift_off, (f.position - before[0].position).norm());
      predicted.emplace_back(f.index, before[0].position);
      ++lift_offs;
    }
    if (n > 0) {  // the chain: the newest footstep of the other side (the swing target, or the support) then the plan
      const auto& f = gen.footsteps();
      Footstep prev = f.back().side != plan[0].side ? f.back() : f[f.size() - 2];
      for (int j = 0; j < n; ++j) {
        ASSERT_NE(plan[j].side, prev.side) << "t " << gen.time() << " planned " << j;
        const Eigen::Vector2d local = Eigen::Rotation2Dd(-prev.theta) * (plan[j].position - prev.position);
        const double lateral = lateralSign(plan[j].side) * s.footsteps.lateral_distance;
        EXPECT_LE(std::abs(local.x()), 0.5 * s.footsteps.kinematic_box_x + 1e-6) << "t " << gen.time() << " " << j;
        EXPECT_LE(std::abs(local.y() - lateral), 0.5 * s.footsteps.kinematic_box_y + 1e-6) << "t " << gen.time();
        EXPECT_LE(std::abs(plan[j].theta - prev.theta), s.footsteps.theta_max + 1e-6) << "t " << gen.time();
        prev.side = plan[j].side;
        prev.position = plan[j].position;
        prev.theta = plan[j].theta;
        ++chains;
      }
    }
    std::copy(plan, plan + n, before);
    n_before = n;
  }
  for (const auto& [index, position] : predicted) {
    worst_final = std::max(worst_final, (gen.footsteps()[static_cast<std::size_t>(index)].position - position).norm());
  }
  EXPECT_GE(lift_offs, 8);
  EXPECT_GT(chains, 100);
  // One tick's re-solve moves the new footstep little; the swing's re-solves move it by the IS-MPC's adjustment.
  EXPECT_LT(worst_lift_off, 0.005);  // measured 3.5 mm
  EXPECT_LT(worst_final, 0.01);  // measured 4.5 mm
  std::cout << "[ measured ] " << lift_offs << " lift-offs: planned vs placed " << worst_lift_off * 1e3
            << " mm at lift-off, " << worst_final * 1e3 << " mm at touch-down (worst)\n";
}

TEST(GaitGenerator, StepAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP();
  for (const GaitSettings& s : {GaitSettings{}, velocityObjective()}) {
    GaitGenerator gen;
    gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0));
    const CommandSchedule cmd({{0.0, 0.15, 0.02, 0.1}});
    for (int k = 0; k < 300; ++k) (void)gen.step(cmd);
    testing::ScopedAllocationCount count;
    PlannedFootstep plan[16];
    for (int k = 0; k < 300; ++k) {
      (void)gen.step(cmd);
      (void)gen.plannedFootsteps(plan, 16);
    }
    EXPECT_EQ(count.count(), 0u) << toString(s.objective);
  }
}

}  // namespace
}  // namespace locoman::gait
