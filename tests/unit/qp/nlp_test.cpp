// The NLP description layer and its Ipopt and NLopt back-ends on problems with known solutions.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>

#include "locoman/qp/nlp.hpp"

namespace locoman::qp {
namespace {

/// Rosenbrock as least squares: r = (1 - x0, 10 (x1 - x0^2)), weight 2, so f = (1-x0)^2 + 100 (x1 - x0^2)^2.
class Rosenbrock final : public CostTerm {
 public:
  Rosenbrock() : CostTerm("rosenbrock", 2, 2.0) {}
  void jacobianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {1, 0}, {1, 1}}; }
  void residuals(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> r) override {
    r << 1.0 - x[0], 10.0 * (x[1] - x[0] * x[0]);
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> v) override {
    v << -1.0, -20.0 * x[0], 10.0;
  }
};

/// x0^2 + x1^2 <= radius^2 (one row). `wrong` scales the Jacobian's first entry (for the derivative checker).
class Disk final : public ConstraintSet {
 public:
  explicit Disk(double radius, double wrong = 1.0) : ConstraintSet("disk", 1), r2_(radius * radius), wrong_(wrong) {}
  void jacobianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {0, 1}}; }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    lo[0] = -kInf;
    hi[0] = r2_;
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) override {
    if (throw_) throw std::runtime_error("disk: evaluation failed on purpose");
    g[0] = x[0] * x[0] + x[1] * x[1];
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> v) override {
    v << 2.0 * x[0] * wrong_, 2.0 * x[1];
  }
  void hessianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {1, 1}}; }
  void hessian(const Eigen::Ref<const Eigen::VectorXd>& /*x*/, const Eigen::Ref<const Eigen::VectorXd>& lambda,
               Eigen::Ref<Eigen::VectorXd> v) override {
    v << 2.0 * lambda[0], 2.0 * lambda[0];
  }
  bool throw_ = false;

 private:
  double r2_;
  double wrong_;
};

Nlp rosenbrockOnDisk(std::shared_ptr<Disk> disk) {
  Nlp nlp;
  nlp.addVariables("x", 2, Eigen::Vector2d::Constant(-kInf), Eigen::Vector2d::Constant(kInf), Eigen::Vector2d(-0.5, 0.3));
  nlp.addCostTerm(std::make_shared<Rosenbrock>());
  nlp.addConstraintSet(std::move(disk));
  nlp.freeze();
  return nlp;
}

// MATLAB's fmincon documentation example: Rosenbrock on the unit disk, x* = (0.7864, 0.6177), f* = 0.0457.
TEST(Nlp, RosenbrockOnTheUnitDiskAllBackEndsAgreeWithTheKnownSolution) {
  for (HessianMode mode : {HessianMode::kLimitedMemory, HessianMode::kGaussNewton}) {
    Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
    IpoptOptions o;
    o.hessian = mode;
    o.tol = 1e-10;
    o.constr_viol_tol = 1e-10;
    const NlpResult r = solveIpopt(nlp, o);
    ASSERT_TRUE(r.converged()) << toString(mode) << ": " << r.solver_status;
    EXPECT_NEAR(r.x[0], 0.7864, 1e-4);
    EXPECT_NEAR(r.x[1], 0.6177, 1e-4);
    EXPECT_NEAR(r.objective, 0.0457, 1e-4);
    EXPECT_LE(r.max_violation, 2e-8);  // Ipopt relaxes bounds by 1e-8 (bound_relax_factor)
  }
  Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
  IpoptOptions o;
  o.tol = 1e-10;
  const NlpResult ip = solveIpopt(nlp, o);
  Nlp nlp2 = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
  const NlpResult nl = solveNlopt(nlp2, NloptOptions{});
  ASSERT_TRUE(nl.converged()) << nl.solver_status;
  EXPECT_NEAR(nl.x[0], ip.x[0], 1e-6);
  EXPECT_NEAR(nl.x[1], ip.x[1], 1e-6);
  EXPECT_NEAR(nl.objective, ip.objective, 1e-8);
}

/// Distance to a point a under |x|^2 = 1: closed form x* = a / |a|.
class Distance final : public CostTerm {
 public:
  explicit Distance(Eigen::Vector3d a) : CostTerm("distance", 3, 1.0), a_(std::move(a)) {}
  void jacobianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {1, 1}, {2, 2}}; }
  void residuals(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> r) override { r = x - a_; }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override { v.setOnes(); }

 private:
  Eigen::Vector3d a_;
};

class Sphere final : public ConstraintSet {
 public:
  Sphere() : ConstraintSet("sphere", 1) {}
  void jacobianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {0, 1}, {0, 2}}; }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override { lo[0] = hi[0] = 1.0; }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) override {
    g[0] = x.squaredNorm();
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> v) override { v = 2.0 * x; }
  // Without this curvature the Gauss-Newton mode converges only linearly (249 iterations to Ipopt's acceptable
  // level instead of 12).
  void hessianPattern(std::vector<Entry>& e) const override { e = {{0, 0}, {1, 1}, {2, 2}}; }
  void hessian(const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>& lambda,
               Eigen::Ref<Eigen::VectorXd> v) override {
    v.setConstant(2.0 * lambda[0]);
  }
};

TEST(Nlp, ProjectionOntoTheSphereMatchesTheClosedForm) {
  const Eigen::Vector3d a(0.3, -2.0, 1.1);
  for (int backend = 0; backend < 3; ++backend) {
    Nlp nlp;
    nlp.addVariables("x", 3, Eigen::Vector3d::Constant(-kInf), Eigen::Vector3d::Constant(kInf), Eigen::Vector3d(1, 0, 0));
    nlp.addCostTerm(std::make_shared<Distance>(a));
    nlp.addConstraintSet(std::make_shared<Sphere>());
    IpoptOptions o;
    o.tol = 1e-10;
    o.hessian = backend == 1 ? HessianMode::kGaussNewton : HessianMode::kLimitedMemory;
    const NlpResult r = backend < 2 ? solveIpopt(nlp, o) : solveNlopt(nlp, NloptOptions{});
    ASSERT_TRUE(r.converged()) << backend << ": " << r.solver_status;
    if (backend < 2) {
      EXPECT_EQ(r.status, NlpStatus::kConverged) << backend;
    }
    EXPECT_LE((r.x - a.normalized()).norm(), 1e-6) << backend;
  }
}

TEST(Nlp, GaussNewtonHessianIsTheCostsJtJPlusTheSetsSecondOrderPart) {
  Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
  const Eigen::Vector2d x(0.4, -0.7);
  Eigen::VectorXd values(static_cast<Eigen::Index>(nlp.hessianRows().size()));
  const Eigen::VectorXd lambda = Eigen::VectorXd::Constant(1, 0.3);
  nlp.gaussNewtonHessian(x, 0.5, lambda, values);
  Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
  for (size_t k = 0; k < nlp.hessianRows().size(); ++k) {
    H(nlp.hessianRows()[k], nlp.hessianCols()[k]) += values[static_cast<Eigen::Index>(k)];
  }
  Eigen::Matrix2d J;
  J << -1.0, 0.0, -20.0 * x[0], 10.0;
  const Eigen::Matrix2d expected = 0.5 * 2.0 * J.transpose() * J + 2.0 * 0.3 * Eigen::Matrix2d::Identity();
  EXPECT_NEAR(H(0, 0), expected(0, 0), 1e-12);
  EXPECT_NEAR(H(1, 0), expected(1, 0), 1e-12);
  EXPECT_NEAR(H(1, 1), expected(1, 1), 1e-12);
  EXPECT_DOUBLE_EQ(H(0, 1), 0.0);  // lower triangle only
  // Gradient = w J'r.
  Eigen::Vector2d grad;
  nlp.gradient(x, grad);
  const Eigen::Vector2d r(1.0 - x[0], 10.0 * (x[1] - x[0] * x[0]));
  EXPECT_LE((grad - 2.0 * J.transpose() * r).norm(), 1e-12);
}

TEST(Nlp, AnExceptionInAnEvaluationIsRethrownAfterTheSolveNotThroughTheSolver) {
  auto disk = std::make_shared<Disk>(1.0);
  Nlp nlp = rosenbrockOnDisk(disk);
  disk->throw_ = true;
  EXPECT_THROW((void)solveIpopt(nlp, IpoptOptions{}), std::runtime_error);
  EXPECT_THROW((void)solveNlopt(nlp, NloptOptions{}), std::runtime_error);
}

TEST(Nlp, TheProgressCallbackStopsTheSolveAndKeepsTheLastIterate) {
  Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
  int calls = 0;
  const NlpResult r = solveIpopt(nlp, IpoptOptions{}, [&](const NlpProgress& p) {
    ++calls;
    EXPECT_GE(p.elapsed, 0.0);
    return p.iteration < 3;
  });
  EXPECT_EQ(r.status, NlpStatus::kInterrupted);
  EXPECT_FALSE(r.converged());
  EXPECT_EQ(calls, 4);  // iterations 0..3
  EXPECT_TRUE(r.x.allFinite());
  EXPECT_NE(r.x[0], -0.5);  // moved from the start
}

TEST(Nlp, IpoptsDerivativeCheckerFlagsAWrongJacobianAndPassesTheRightOne) {
  IpoptOptions o;
  o.derivative_test = true;
  o.max_iter = 0;
  int errors = -2;
  {
    Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0));
    (void)solveIpopt(nlp, o, {}, &errors);
    EXPECT_EQ(errors, 0);
  }
  {
    Nlp nlp = rosenbrockOnDisk(std::make_shared<Disk>(1.0, 1.5));
    (void)solveIpopt(nlp, o, {}, &errors);
    EXPECT_GE(errors, 1);
  }
}

TEST(Nlp, InfeasibleConstraintsAreReportedAsInfeasibleWithAnExplanation) {
  // x0^2 + x1^2 <= 1 and x0 >= 2 (bounds): no feasible point.
  Nlp nlp;
  nlp.addVariables("x", 2, Eigen::Vector2d(2.0, -kInf), Eigen::Vector2d(kInf, kInf), Eigen::Vector2d(2.5, 0.0));
  nlp.addCostTerm(std::make_shared<Rosenbrock>());
  nlp.addConstraintSet(std::make_shared<Disk>(1.0));
  const NlpResult r = solveIpopt(nlp, IpoptOptions{});
  EXPECT_EQ(r.status, NlpStatus::kInfeasible) << r.solver_status;
  EXPECT_NE(r.explanation.find("cannot"), std::string::npos);
  EXPECT_GT(r.max_violation, 0.5);
  EXPECT_EQ(r.worst_row, "disk[0]");
}

class BadPattern final : public ConstraintSet {
 public:
  explicit BadPattern(std::vector<Entry> e) : ConstraintSet("bad", 1), e_(std::move(e)) {}
  void jacobianPattern(std::vector<Entry>& e) const override { e = e_; }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override { lo[0] = hi[0] = 0.0; }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> g) override { g.setZero(); }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override { v.setZero(); }

 private:
  std::vector<Entry> e_;
};

TEST(Nlp, PatternsAreCheckedAtFreeze) {
  for (const std::vector<Entry>& e : {std::vector<Entry>{{0, 0}, {0, 0}}, std::vector<Entry>{{1, 0}},
                                      std::vector<Entry>{{0, 5}}}) {
    Nlp nlp;
    nlp.addVariables("x", 2, Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), Eigen::Vector2d::Zero());
    nlp.addConstraintSet(std::make_shared<BadPattern>(e));
    try {
      nlp.freeze();
      FAIL() << "accepted a bad pattern";
    } catch (const std::invalid_argument& ex) {
      EXPECT_NE(std::string(ex.what()).find("'bad'"), std::string::npos) << ex.what();
    }
  }
  Nlp nlp;
  EXPECT_THROW(nlp.addVariables("x", 2, Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1), Eigen::Vector2d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(nlp.addVariables("y", 1, Eigen::VectorXd::Zero(1), Eigen::VectorXd::Ones(1),
                                Eigen::VectorXd::Constant(1, std::nan(""))),
               std::invalid_argument);
}

TEST(Nlp, VersionsAreReported) {
  EXPECT_EQ(ipoptVersion().rfind("3.11", 0), 0u);
  EXPECT_FALSE(nloptVersion().empty());
}

}  // namespace
}  // namespace locoman::qp
