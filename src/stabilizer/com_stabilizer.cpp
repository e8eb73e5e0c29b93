#include "locoman/stabilizer/com_stabilizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace locoman::stabilizer {
namespace {

constexpr int kRows = kMaxPolygonVertices;

/// The per-axis data of one tick: z = base + scale u, cost sum_i (a_i + b u_i)^2 + lambda_i (u_i - target_i)^2.
struct Terms {
  double b = 0.0;
  double scale = 1.0;
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d lambda = Eigen::Vector2d::Zero();
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  Eigen::Vector2d base = Eigen::Vector2d::Zero();
  Eigen::Vector2d hessian = Eigen::Vector2d::Zero();      // H_i = b^2 + lambda_i
  Eigen::Vector2d unconstrained = Eigen::Vector2d::Zero();  // z* (ZMP space)
};

Eigen::Vector2d effectiveReferenceVelocity(const StabilizerSettings& s, const StabilizerInput& in) noexcept {
  return in.reference_com_velocity + s.position_gain * (in.reference_com - in.measured_com);
}

Terms makeTerms(const StabilizerSettings& s, const StabilizerInput& in, const SupportPolygon& support,
                const Eigen::Vector2d& previous_zmp) noexcept {
  Terms t;
  const double k = s.gravity / s.com_height;
  const double tk = s.dt * k;
  if (s.variable == Variable::kZmp) {
    t.scale = 1.0;
    t.base.setZero();
    t.lambda = s.regularisation;
    t.target = support.centroid();
  } else {
    t.scale = s.dt;
    t.base = previous_zmp;
    t.lambda = s.velocity_regularisation;
    t.target.setZero();
  }
  t.b = tk * t.scale;
  const Eigen::Vector2d vref = effectiveReferenceVelocity(s, in);
  t.a = vref - in.measured_com_velocity - tk * (in.measured_com - t.base);
  for (int i = 0; i < 2; ++i) {
    t.hessian[i] = t.b * t.b + t.lambda[i];
    const double u = -(t.a[i] * t.b - t.lambda[i] * t.target[i]) / t.hessian[i];
    t.unconstrained[i] = t.base[i] + t.scale * u;
  }
  return t;
}

bool allFinite(const StabilizerInput& in) noexcept {
  return in.reference_com.allFinite() && in.reference_com_velocity.allFinite() &&
         in.reference_com_acceleration.allFinite() && in.measured_com.allFinite() &&
         in.measured_com_velocity.allFinite();
}

double boxViolation(const SupportPolygon& support, const Eigen::Vector2d& z) noexcept {
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  support.boundingBox(lo, hi);
  return std::max((lo - z).maxCoeff(), (z - hi).maxCoeff());
}

}  // namespace

const char* toString(Variable v) noexcept { return v == Variable::kZmp ? "zmp" : "zmp_velocity"; }
const char* toString(SupportConstraint c) noexcept {
  return c == SupportConstraint::kPolygon ? "polygon" : "bounding_box";
}
bool parseVariable(const std::string& name, Variable& out) noexcept {
  if (name == "zmp") {
    out = Variable::kZmp;
  } else if (name == "zmp_velocity") {
    out = Variable::kZmpVelocity;
  } else {
    return false;
  }
  return true;
}
bool parseSupportConstraint(const std::string& name, SupportConstraint& out) noexcept {
  if (name == "polygon") {
    out = SupportConstraint::kPolygon;
  } else if (name == "bounding_box") {
    out = SupportConstraint::kBoundingBox;
  } else {
    return false;
  }
  return true;
}
const char* toString(StabilizerStatus s) noexcept {
  switch (s) {
    case StabilizerStatus::kSolved:
      return "solved";
    case StabilizerStatus::kFallback:
      return "fallback";
    case StabilizerStatus::kHeld:
      return "held";
  }
  return "unknown";
}

void StabilizerSettings::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("stabilizer settings: ") + name + ": expected a finite number > 0, got " +
                                  std::to_string(v));
    }
  };
  auto nonNegative = [](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("stabilizer settings: ") + name +
                                  ": expected a finite number >= 0, got " + std::to_string(v));
    }
  };
  positive(com_height, "com_height");
  positive(gravity, "gravity");
  positive(dt, "dt");
  nonNegative(regularisation.x(), "regularisation.x");
  nonNegative(regularisation.y(), "regularisation.y");
  nonNegative(velocity_regularisation.x(), "velocity_regularisation.x");
  nonNegative(velocity_regularisation.y(), "velocity_regularisation.y");
  nonNegative(position_gain, "position_gain");
  positive(feasibility_tolerance, "feasibility_tolerance");
  if (max_iterations < 1) {
    throw std::invalid_argument("stabilizer settings: max_iterations: expected >= 1, got " +
                                std::to_string(max_iterations));
  }
}

Eigen::Vector2d closedFormZmp(const StabilizerSettings& settings, const StabilizerInput& input,
                              const SupportPolygon& support, const Eigen::Vector2d& previous_zmp) noexcept {
  const Terms t = makeTerms(settings, input, support, previous_zmp);
  if (settings.constraint == SupportConstraint::kBoundingBox) {
    Eigen::Vector2d lo;
    Eigen::Vector2d hi;
    support.boundingBox(lo, hi);
    return t.unconstrained.cwiseMax(lo).cwiseMin(hi);
  }
  return weightedProjection(support, t.unconstrained, t.hessian);
}

ComStabilizer::ComStabilizer() = default;
ComStabilizer::~ComStabilizer() = default;
ComStabilizer::ComStabilizer(ComStabilizer&&) noexcept = default;
ComStabilizer& ComStabilizer::operator=(ComStabilizer&&) noexcept = default;

void ComStabilizer::configure(const StabilizerSettings& settings) {
  settings.validate();
  auto solver = qp::makeSolver(settings.solver);  // throws std::invalid_argument naming the known solvers
  settings_ = settings;

  qp::ProblemBuilder b;
  const qp::Block u = b.addVariables(settings.variable == Variable::kZmp ? "zmp" : "zmp_velocity", 2);
  cost_ = b.addCostTerm("velocity_tracking_and_regularisation", qp::diagonalEntries(u), {u.offset, u.offset + 1});
  std::vector<qp::Entry> rows;
  for (int r = 0; r < kRows; ++r) {
    rows.emplace_back(r, u.offset);
    rows.emplace_back(r, u.offset + 1);
  }
  support_rows_ = b.addConstraintTerm("support_polygon", kRows, rows);
  qp_ = b.build();

  hessian_ = Eigen::VectorXd::Ones(2);
  gradient_ = Eigen::VectorXd::Zero(2);
  a_values_ = Eigen::VectorXd::Zero(2 * kRows);
  lower_ = Eigen::VectorXd::Constant(kRows, -qp::kInf);
  upper_ = Eigen::VectorXd::Constant(kRows, qp::kInf);
  // Valid values for the setup: a unit box in every row direction.
  for (int r = 0; r < kRows; ++r) {
    a_values_[2 * r + (r % 2)] = 1.0;
    lower_[r] = -1.0;
    upper_[r] = 1.0;
  }
  qp_.beginCost();
  qp_.addCost(cost_, hessian_, gradient_);
  qp_.setConstraint(support_rows_, a_values_, lower_, upper_);

  qp::Settings qs;
  qs.eps_abs = 1e-10;
  qs.eps_rel = 1e-10;
  qs.eps_gap_abs = 1e-12;  // the cost is scaled to O(1): a 1e-12 gap is a ZMP error of about 1e-6 m
  qs.eps_gap_rel = 1e-12;
  qs.max_iterations = settings.max_iterations;
  qs.warm_start = true;
  if (const qp::Status st = solver->setup(qp_.problem(), qs); st != qp::Status::kSolved) {
    throw std::invalid_argument(std::string("stabilizer: the QP setup of solver '") + settings.solver +
                                "' failed: " + qp::toString(st));
  }
  solver_ = std::move(solver);
  configured_ = true;
  reset();
}

void ComStabilizer::reset() noexcept {
  has_previous_ = false;
  previous_zmp_.setZero();
  held_com_.setZero();
}

void ComStabilizer::hold(const StabilizerInput& input, const SupportPolygon& support,
                         StabilizerOutput& out) noexcept {
  ++counters_.held;
  Eigen::Vector2d com = held_com_;
  if (!has_previous_) {
    if (input.measured_com.allFinite()) {
      com = input.measured_com;
    } else if (support.valid()) {
      com = support.centroid();
    } else {
      com.setZero();
    }
  }
  const Eigen::Vector2d zmp = has_previous_ ? previous_zmp_ : (support.valid() ? support.centroid() : com);
  out.com = com;
  out.com_velocity.setZero();
  out.zmp = zmp;
  out.zmp_velocity.setZero();
  out.zmp_reference = zmp;
  out.zmp_required = zmp;
  out.saturated = false;
  out.status = StabilizerStatus::kHeld;
  out.qp_status = qp::Status::kInvalidInput;
  out.qp_iterations = 0;
}

void ComStabilizer::step(const StabilizerInput& input, const SupportPolygon& support,
                         StabilizerOutput& out) noexcept {
  ++counters_.ticks;
  if (!configured_ || !allFinite(input) || !support.valid()) {
    hold(input, support, out);
    return;
  }
  const StabilizerSettings& s = settings_;
  const Eigen::Vector2d previous = has_previous_ ? previous_zmp_ : support.centroid();
  const Terms t = makeTerms(s, input, support, previous);
  const double k = s.gravity / s.com_height;
  const double tk = s.dt * k;

  // Cost, scaled by 1 / max H so that P is O(1): P = 2 H / w, q = 2 (a b - lambda target) / w.
  const double w = std::max(t.hessian.x(), t.hessian.y());
  double constant = 0.0;
  for (int i = 0; i < 2; ++i) {
    hessian_[i] = 2.0 * t.hessian[i] / w;
    gradient_[i] = 2.0 * (t.a[i] * t.b - t.lambda[i] * t.target[i]) / w;
    constant += (t.a[i] * t.a[i] + t.lambda[i] * t.target[i] * t.target[i]) / w;
  }
  qp_.beginCost();
  qp_.addCost(cost_, hessian_, gradient_);
  qp_.mutableProblem().c = constant;

  // Rows: n_k'(base + scale u) <= d_k, i.e. n_k' u <= (d_k - n_k' base) / scale; or the bounding box per axis.
  a_values_.setZero();
  lower_.setConstant(-qp::kInf);
  upper_.setConstant(qp::kInf);
  if (s.constraint == SupportConstraint::kPolygon) {
    for (int r = 0; r < support.size(); ++r) {
      a_values_[2 * r] = support.normal(r).x();
      a_values_[2 * r + 1] = support.normal(r).y();
      upper_[r] = (support.offset(r) - support.normal(r).dot(t.base)) / t.scale;
    }
  } else {
    Eigen::Vector2d lo;
    Eigen::Vector2d hi;
    support.boundingBox(lo, hi);
    for (int r = 0; r < 2; ++r) {
      a_values_[2 * r + r] = 1.0;
      lower_[r] = (lo[r] - t.base[r]) / t.scale;
      upper_[r] = (hi[r] - t.base[r]) / t.scale;
    }
  }
  qp_.setConstraint(support_rows_, a_values_, lower_, upper_);

  const qp::Status st = solver_->solve(qp_.problem());
  out.qp_status = st;
  out.qp_iterations = solver_->info().iterations;
  Eigen::Vector2d z = Eigen::Vector2d::Zero();
  bool ok = st == qp::Status::kSolved && solver_->x().size() == 2 && solver_->x().allFinite();
  if (ok) {
    z = t.base + t.scale * solver_->x().head<2>();
    const double violation =
        s.constraint == SupportConstraint::kPolygon ? support.maxViolation(z) : boxViolation(support, z);
    ok = violation <= s.feasibility_tolerance;
  }
  if (ok) {
    out.status = StabilizerStatus::kSolved;
    ++counters_.solved;
  } else {
    z = closedFormZmp(s, input, support, previous);
    out.status = StabilizerStatus::kFallback;
    ++counters_.fallbacks;
  }
  const double violation_star = s.constraint == SupportConstraint::kPolygon ? support.maxViolation(t.unconstrained)
                                                                            : boxViolation(support, t.unconstrained);
  out.saturated = violation_star > 0.0;

  const Eigen::Vector2d vref = effectiveReferenceVelocity(s, input);
  out.zmp = z;
  out.zmp_velocity = (z - previous) / s.dt;
  out.com_velocity = input.measured_com_velocity + tk * (input.measured_com - z);
  out.com = input.measured_com + s.dt * out.com_velocity;
  out.zmp_reference = input.reference_com - input.reference_com_acceleration / k;
  out.zmp_required = input.measured_com - (vref - input.measured_com_velocity) / tk;

  previous_zmp_ = z;
  held_com_ = out.com;
  has_previous_ = true;
}

}  // namespace locoman::stabilizer
