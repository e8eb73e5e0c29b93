// Motion specifications: the committed ones read; bad ones give clear errors (what, where, expected, found) or
// Ipopt's status in words, never a silently wrong trajectory.
#include <gtest/gtest.h>

#include "locoman/core/error.hpp"
#include "locoman/offline/collocation.hpp"
#include "locoman/offline/plan.hpp"
#include "offline_support.hpp"

namespace locoman::offline {
namespace {

using testing::specVariant;
using testing::writeTemp;

std::string configError(const std::string& file) {
  try {
    (void)io::loadMotionConfig(file);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(MotionSpec, TheCommittedSpecificationsRead) {
  for (const char* name : {"foot_spread_left", "foot_spread_right", "return_home_left", "stand_up", "sit_to_stand"}) {
    const io::MotionConfig c = io::loadMotionConfig(testing::motionSpecPath(name));
    EXPECT_EQ(c.spec.name, name);
    EXPECT_EQ(c.spec.phases.size(), phaseNames(c.spec.kind).size());
  }
  const io::MotionConfig l = io::loadMotionConfig(testing::motionSpecPath("foot_spread_left"));
  EXPECT_TRUE(l.spec.left);
  EXPECT_DOUBLE_EQ(l.spec.spread_distance, 0.06);
  EXPECT_FALSE(io::loadMotionConfig(testing::motionSpecPath("foot_spread_right")).spec.left);
  const io::MotionConfig s = io::loadMotionConfig(testing::motionSpecPath("sit_to_stand"));
  ASSERT_TRUE(s.spec.seat.has_value());
  EXPECT_EQ(s.spec.seat->points.size(), 4u);
  EXPECT_DOUBLE_EQ(s.spec.seat->box.top(), 0.21);
}

TEST(MotionSpec, SpreadDistanceDefaultsTo6cm) {
  const std::string f = writeTemp(
      "no_distance.yaml", specVariant("foot_spread_left", "spread_distance: 0.06", "# spread_distance omitted"));
  EXPECT_DOUBLE_EQ(io::loadMotionConfig(f).spec.spread_distance, 0.06);
}

TEST(MotionSpec, AnUnknownFrameIsAConfigErrorWithLineAndSuggestion) {
  const std::string f = writeTemp("bad_frame.yaml", specVariant("sit_to_stand", "{frame: l_upper_leg, point: [-0.04, 0.0, 0.075]}",
                                                                "{frame: l_upper_legg, point: [-0.04, 0.0, 0.075]}"));
  const std::string e = configError(f);
  EXPECT_NE(e.find("unknown frame 'l_upper_legg'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'l_upper_leg'"), std::string::npos) << e;
  EXPECT_NE(e.find("seat.contacts[0].frame"), std::string::npos) << e;
  EXPECT_NE(e.find("bad_frame.yaml:1"), std::string::npos) << e;  // a line number (the contacts are at line 1x)
}

TEST(MotionSpec, ANonFiniteValueIsAConfigError) {
  for (const char* value : {".nan", ".inf", "-.inf"}) {
    const std::string f = writeTemp("nan.yaml", specVariant("foot_spread_left", "spread_distance: 0.06",
                                                            std::string("spread_distance: ") + value));
    const std::string e = configError(f);
    EXPECT_NE(e.find("spread_distance"), std::string::npos) << e;
    EXPECT_NE(e.find("finite"), std::string::npos) << e;
  }
}

TEST(MotionSpec, StructuralMistakesAreConfigErrors) {
  struct Case {
    const char* motion;
    const char* from;
    const char* to;
    const char* expect;
  };
  for (const Case& c : {
           Case{"foot_spread_left", "  swing: 1.2 ", "  swing: 1.21", "not a whole number of knot intervals"},
           Case{"foot_spread_left", "side: left ", "side: up   ", "expected left or right"},
           Case{"foot_spread_left", "spread_distance: 0.06", "spread_distance: -0.06", "positive distance"},
           Case{"foot_spread_left", "  hold: 0.4", "  hold: 0.4\n  extra: 0.4", "unknown phase 'extra'"},
           Case{"foot_spread_left", "schema_version: 1", "schema_version: 2", "unsupported schema version"},
           Case{"foot_spread_left", "knot_interval: 0.04", "knot_intervals: 0.04", "did you mean"},
           Case{"foot_spread_left", "motion: foot_spread", "motion: moonwalk", "unknown motion 'moonwalk'"},
           Case{"foot_spread_left", "frozen_joints: [neck_pitch,", "frozen_joints: [neck_pich,", "unknown joint 'neck_pich'"},
           Case{"stand_up", "crouch_depth: 0.16", "crouch_depth: 0.10", "at least 0.15 m"},
           Case{"foot_spread_left", "  hessian: gauss_newton", "  hessian: bfgs", "expected limited_memory or gauss_newton"},
           Case{"foot_spread_left", "  friction: 0.3", "  friction: 0.3\n  stiction: 0.5", "unknown key"},
       }) {
    const std::string f = writeTemp("bad.yaml", specVariant(c.motion, c.from, c.to));
    const std::string e = configError(f);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.to << " -> " << e;
    EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  }
}

std::string planError(const std::string& motion, const std::string& from, const std::string& to) {
  const io::MotionConfig c = io::loadMotionConfig(writeTemp("reach.yaml", specVariant(motion, from, to)));
  try {
    (void)makePlan(c.spec, *c.robot.model, c.robot.description);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MotionSpec, AnUnreachableCrouchIsRefusedWithTheReason) {
  const std::string e = planError("stand_up", "crouch_depth: 0.16", "crouch_depth: 0.45");
  EXPECT_NE(e.find("cannot lower the CoM by 450.000 mm"), std::string::npos) << e;
  EXPECT_NE(e.find("out of reach"), std::string::npos) << e;
}

TEST(MotionSpec, ASpreadTheLegsCannotMakeIsRefused) {
  for (const char* motion : {"foot_spread_left", "return_home_left"}) {
    const std::string e = planError(motion, "spread_distance: 0.06", "spread_distance: 0.40");
    EXPECT_NE(e.find("the legs cannot make this spread"), std::string::npos) << motion << ": " << e;
  }
  EXPECT_EQ(planError("foot_spread_left", "", ""), "");  // the committed spread is reachable
}

TEST(MotionSpec, AnInfeasibleProblemEndsWithIpoptsStatusInWords) {
  // Torques limited to 2 % of the URDF efforts: the robot cannot even stand. Ipopt must say so in words, and the
  // result is not converged (`locoman optimise` then exits 1; tests/integration/offline_cli_test.cpp).
  io::MotionConfig c = testing::shortMotion("foot_spread_left", {0.04, 0.12, 0.04, 0.04});
  c.spec.torque_fraction = 0.02;
  const auto& m = *c.robot.model;
  const MotionPlan plan = makePlan(c.spec, m, c.robot.description);
  const Eigen::MatrixXd guess = initialGuess(c.spec, plan, m, c.robot.description);
  CollocationOptions o;
  o.max_knots = 5;
  Collocation col(m, c.robot.description, c.spec, plan, o);
  const Eigen::MatrixXd g = guess.leftCols(col.knots());
  col.nlp().setInitialPoint(
      col.pack(g, col.staticForces(g)).cwiseMax(col.nlp().variableLower()).cwiseMin(col.nlp().variableUpper()));
  qp::IpoptOptions io = c.spec.solver;
  io.max_iter = 500;
  const qp::NlpResult r = qp::solveIpopt(col.nlp(), io);
  // Ipopt either proves local infeasibility or runs out of iterations while the violation stays: both are
  // reported with what they mean and where the largest violation is.
  EXPECT_FALSE(r.converged()) << r.solver_status;
  EXPECT_TRUE(r.status == qp::NlpStatus::kInfeasible || r.status == qp::NlpStatus::kMaxIterations)
      << r.solver_status << ": " << r.explanation;
  EXPECT_GT(r.explanation.size(), 20u) << r.explanation;
  EXPECT_GT(r.max_violation, 1e-3) << r.worst_row;
  std::printf("status %s (%s), violation %.3g at %s\n", r.solver_status.c_str(), r.explanation.c_str(),
              r.max_violation, r.worst_row.c_str());
}

}  // namespace
}  // namespace locoman::offline
