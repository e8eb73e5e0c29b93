// The NLP description (include/locoman/qp/nlp.hpp): structure collected once by freeze(), evaluations into
// preallocated storage. Back-ends: nlp_ipopt.cpp (Ipopt::TNLP), nlp_nlopt.cpp (NLopt).
#include "locoman/qp/nlp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>

namespace locoman::qp {

namespace {

std::string entryText(const Entry& e) { return "(" + std::to_string(e.first) + ", " + std::to_string(e.second) + ")"; }

}  // namespace

Block Nlp::addVariables(const std::string& name, int size, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                        const Eigen::VectorXd& initial) {
  if (frozen_) throw std::invalid_argument("qp::Nlp: variables '" + name + "' added after freeze()");
  if (size < 0) throw std::invalid_argument("qp::Nlp: variable set '" + name + "' has negative size");
  for (const auto& v : variables_) {
    if (v.name == name) throw std::invalid_argument("qp::Nlp: variable set '" + name + "' exists already");
  }
  if (lower.size() != size || upper.size() != size || initial.size() != size) {
    throw std::invalid_argument("qp::Nlp: variable set '" + name + "': bounds and initial values must have size " +
                                std::to_string(size) + " (got " + std::to_string(lower.size()) + ", " +
                                std::to_string(upper.size()) + ", " + std::to_string(initial.size()) + ")");
  }
  for (int i = 0; i < size; ++i) {
    if (std::isnan(lower[i]) || std::isnan(upper[i]) || !(lower[i] <= upper[i])) {
      throw std::invalid_argument("qp::Nlp: variable set '" + name + "'[" + std::to_string(i) + "]: bounds [" +
                                  std::to_string(lower[i]) + ", " + std::to_string(upper[i]) + "] are empty or NaN");
    }
    if (!std::isfinite(initial[i])) {
      throw std::invalid_argument("qp::Nlp: variable set '" + name + "'[" + std::to_string(i) +
                                  "]: initial value is not finite");
    }
  }
  const Block b{n_, size};
  variables_.push_back({name, b, lower, upper, initial});
  n_ += size;
  return b;
}

Block Nlp::addConstraintSet(std::shared_ptr<ConstraintSet> set) {
  if (frozen_) throw std::invalid_argument("qp::Nlp: constraint set added after freeze()");
  if (!set) throw std::invalid_argument("qp::Nlp: null constraint set");
  if (set->rows() < 0) throw std::invalid_argument("qp::Nlp: constraint set '" + set->name() + "' has negative rows");
  const Block rows{m_, set->rows()};
  m_ += set->rows();
  sets_.push_back(std::move(set));
  set_rows_.push_back(rows);
  return rows;
}

void Nlp::addCostTerm(std::shared_ptr<CostTerm> term) {
  if (frozen_) throw std::invalid_argument("qp::Nlp: cost term added after freeze()");
  if (!term) throw std::invalid_argument("qp::Nlp: null cost term");
  if (term->residuals() < 0 || !(term->weight() >= 0.0) || !std::isfinite(term->weight())) {
    throw std::invalid_argument("qp::Nlp: cost term '" + term->name() + "' needs residuals >= 0 and a finite weight >= 0");
  }
  costs_.push_back(std::move(term));
}

void Nlp::freeze() {
  if (frozen_) return;
  xl_.resize(n_);
  xu_.resize(n_);
  x0_.resize(n_);
  for (const auto& v : variables_) {
    xl_.segment(v.block.offset, v.block.size) = v.lower;
    xu_.segment(v.block.offset, v.block.size) = v.upper;
    x0_.segment(v.block.offset, v.block.size) = v.initial;
  }
  gl_.resize(m_);
  gu_.resize(m_);
  jac_rows_.clear();
  jac_cols_.clear();
  set_jac_.clear();
  std::map<Entry, int> hess_slot;  // (row >= col) -> slot
  auto hessianSlot = [&](int a, int b) {
    const Entry e = a >= b ? Entry{a, b} : Entry{b, a};
    const auto it = hess_slot.find(e);
    if (it != hess_slot.end()) return it->second;
    const int slot = static_cast<int>(hess_rows_.size());
    hess_slot.emplace(e, slot);
    hess_rows_.push_back(e.first);
    hess_cols_.push_back(e.second);
    return slot;
  };
  hess_rows_.clear();
  hess_cols_.clear();
  for (size_t s = 0; s < sets_.size(); ++s) {
    const ConstraintSet& set = *sets_[s];
    const Block rows = set_rows_[s];
    std::vector<Entry> entries;
    set.jacobianPattern(entries);
    std::set<Entry> seen;
    for (const Entry& e : entries) {
      if (e.first < 0 || e.first >= rows.size || e.second < 0 || e.second >= n_) {
        throw std::invalid_argument("qp::Nlp: constraint set '" + set.name() + "': Jacobian entry " + entryText(e) +
                                    " outside its " + std::to_string(rows.size) + " rows x " + std::to_string(n_) +
                                    " variables");
      }
      if (!seen.insert(e).second) {
        throw std::invalid_argument("qp::Nlp: constraint set '" + set.name() + "': Jacobian entry " + entryText(e) +
                                    " declared twice");
      }
    }
    set_jac_.push_back({static_cast<int>(jac_rows_.size()), static_cast<int>(entries.size())});
    for (const Entry& e : entries) {
      jac_rows_.push_back(rows.offset + e.first);
      jac_cols_.push_back(e.second);
    }
    Eigen::VectorXd lo(rows.size), hi(rows.size);
    lo.setConstant(-std::numeric_limits<double>::infinity());
    hi.setConstant(std::numeric_limits<double>::infinity());
    set.bounds(lo, hi);
    for (int i = 0; i < rows.size; ++i) {
      if (std::isnan(lo[i]) || std::isnan(hi[i]) || !(lo[i] <= hi[i])) {
        throw std::invalid_argument("qp::Nlp: constraint set '" + set.name() + "'[" + std::to_string(i) +
                                    "]: bounds [" + std::to_string(lo[i]) + ", " + std::to_string(hi[i]) +
                                    "] are empty or NaN");
      }
    }
    gl_.segment(rows.offset, rows.size) = lo;
    gu_.segment(rows.offset, rows.size) = hi;
  }
  // Cost terms: residual-Jacobian patterns and the pairs of entries that share a residual row (J'J).
  cost_data_.clear();
  for (const auto& term : costs_) {
    CostData d;
    term->jacobianPattern(d.entries);
    std::set<Entry> seen;
    std::vector<std::vector<int>> by_row(static_cast<size_t>(term->residuals()));
    for (size_t k = 0; k < d.entries.size(); ++k) {
      const Entry& e = d.entries[k];
      if (e.first < 0 || e.first >= term->residuals() || e.second < 0 || e.second >= n_) {
        throw std::invalid_argument("qp::Nlp: cost term '" + term->name() + "': Jacobian entry " + entryText(e) +
                                    " outside its " + std::to_string(term->residuals()) + " residuals x " +
                                    std::to_string(n_) + " variables");
      }
      if (!seen.insert(e).second) {
        throw std::invalid_argument("qp::Nlp: cost term '" + term->name() + "': Jacobian entry " + entryText(e) +
                                    " declared twice");
      }
      by_row[static_cast<size_t>(e.first)].push_back(static_cast<int>(k));
    }
    for (const auto& row : by_row) {
      for (size_t a = 0; a < row.size(); ++a) {
        for (size_t b = 0; b <= a; ++b) {
          const int ka = row[a], kb = row[b];
          const int slot = hessianSlot(d.entries[static_cast<size_t>(ka)].second, d.entries[static_cast<size_t>(kb)].second);
          d.pairs.push_back({slot, ka, kb});
        }
      }
    }
    d.r.resize(term->residuals());
    d.jac.resize(static_cast<Eigen::Index>(d.entries.size()));
    cost_data_.push_back(std::move(d));
  }
  // Second-order parts of the constraint sets.
  set_hess_.clear();
  set_hess_slot_.clear();
  for (const auto& set : sets_) {
    std::vector<Entry> entries;
    set->hessianPattern(entries);
    std::set<Entry> seen;
    set_hess_.push_back({static_cast<int>(set_hess_slot_.size()), static_cast<int>(entries.size())});
    for (const Entry& e : entries) {
      if (e.first < 0 || e.first >= n_ || e.second < 0 || e.second > e.first) {
        throw std::invalid_argument("qp::Nlp: constraint set '" + set->name() + "': Hessian entry " + entryText(e) +
                                    " is not in the lower triangle of the " + std::to_string(n_) + " variables");
      }
      if (!seen.insert(e).second) {
        throw std::invalid_argument("qp::Nlp: constraint set '" + set->name() + "': Hessian entry " + entryText(e) +
                                    " declared twice");
      }
      set_hess_slot_.push_back(hessianSlot(e.first, e.second));
    }
  }
  set_hess_values_.resize(static_cast<Eigen::Index>(set_hess_slot_.size()));
  prepared_x_.resize(n_);
  has_prepared_ = false;
  frozen_ = true;
}

void Nlp::setInitialPoint(const Eigen::VectorXd& x0) {
  requireFrozen("setInitialPoint");
  if (x0.size() != n_) throw std::invalid_argument("qp::Nlp::setInitialPoint: size " + std::to_string(x0.size()) +
                                                   ", expected " + std::to_string(n_));
  x0_ = x0;
}

void Nlp::requireFrozen(const char* what) const {
  if (!frozen_) throw std::logic_error(std::string("qp::Nlp::") + what + " before freeze()");
}

void Nlp::prepare(const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (x.size() != n_) throw std::invalid_argument("qp::Nlp: x has size " + std::to_string(x.size()) + ", expected " +
                                                  std::to_string(n_));
  if (has_prepared_ && std::memcmp(x.data(), prepared_x_.data(), sizeof(double) * static_cast<size_t>(n_)) == 0) return;
  prepared_x_ = x;
  has_prepared_ = false;  // stays false if the hook throws
  ++counters_.prepare;
  if (prepare_) prepare_(prepared_x_);
  has_prepared_ = true;
}

void Nlp::residualsAndJacobians(const Eigen::Ref<const Eigen::VectorXd>& x, bool jacobians) {
  for (size_t t = 0; t < costs_.size(); ++t) {
    CostData& d = cost_data_[t];
    costs_[t]->residuals(x, d.r);
    if (jacobians) costs_[t]->jacobian(x, d.jac);
  }
}

double Nlp::objective(const Eigen::Ref<const Eigen::VectorXd>& x) {
  requireFrozen("objective");
  prepare(x);
  ++counters_.objective;
  residualsAndJacobians(x, false);
  double f = 0.0;
  for (size_t t = 0; t < costs_.size(); ++t) f += 0.5 * costs_[t]->weight() * cost_data_[t].r.squaredNorm();
  return f;
}

void Nlp::gradient(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> grad) {
  requireFrozen("gradient");
  prepare(x);
  ++counters_.gradient;
  residualsAndJacobians(x, true);
  grad.setZero();
  for (size_t t = 0; t < costs_.size(); ++t) {
    const CostData& d = cost_data_[t];
    const double w = costs_[t]->weight();
    for (size_t k = 0; k < d.entries.size(); ++k) {
      grad[d.entries[k].second] += w * d.jac[static_cast<Eigen::Index>(k)] * d.r[d.entries[k].first];
    }
  }
}

void Nlp::constraints(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) {
  requireFrozen("constraints");
  prepare(x);
  ++counters_.constraints;
  for (size_t s = 0; s < sets_.size(); ++s) {
    const Block b = set_rows_[s];
    sets_[s]->evaluate(x, g.segment(b.offset, b.size));
  }
}

void Nlp::jacobianValues(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> values) {
  requireFrozen("jacobianValues");
  prepare(x);
  ++counters_.jacobian;
  for (size_t s = 0; s < sets_.size(); ++s) {
    const Block b = set_jac_[s];
    sets_[s]->jacobian(x, values.segment(b.offset, b.size));
  }
}

void Nlp::gaussNewtonHessian(const Eigen::Ref<const Eigen::VectorXd>& x, double obj_factor,
                             const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::Ref<Eigen::VectorXd> values) {
  requireFrozen("gaussNewtonHessian");
  prepare(x);
  ++counters_.hessian;
  values.setZero();
  if (obj_factor != 0.0) {
    residualsAndJacobians(x, true);
    for (size_t t = 0; t < costs_.size(); ++t) {
      const CostData& d = cost_data_[t];
      const double w = obj_factor * costs_[t]->weight();
      // Entries of one residual row have distinct columns, so each pair (a > b) is one lower-triangle entry
      // of J'J (its mirror is implied) and (a, a) a diagonal one.
      for (const auto& p : d.pairs) values[p[0]] += w * d.jac[p[1]] * d.jac[p[2]];
    }
  }
  for (size_t s = 0; s < sets_.size(); ++s) {
    const Block hb = set_hess_[s];
    if (hb.size == 0) continue;
    const Block rb = set_rows_[s];
    auto vals = set_hess_values_.segment(hb.offset, hb.size);
    vals.setZero();
    sets_[s]->hessian(x, lambda.segment(rb.offset, rb.size), vals);
    for (int k = 0; k < hb.size; ++k) values[set_hess_slot_[static_cast<size_t>(hb.offset + k)]] += vals[k];
  }
}

Eigen::MatrixXd Nlp::denseJacobian(const Eigen::Ref<const Eigen::VectorXd>& x) {
  Eigen::VectorXd vals(static_cast<Eigen::Index>(jac_rows_.size()));
  jacobianValues(x, vals);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m_, n_);
  for (size_t k = 0; k < jac_rows_.size(); ++k) J(jac_rows_[k], jac_cols_[k]) += vals[static_cast<Eigen::Index>(k)];
  return J;
}

double Nlp::maxViolation(const Eigen::Ref<const Eigen::VectorXd>& x, std::string* where) {
  requireFrozen("maxViolation");
  Eigen::VectorXd g(m_);
  constraints(x, g);
  double worst = 0.0;
  int worst_row = -1, worst_var = -1;
  for (int i = 0; i < m_; ++i) {
    const double v = std::max({gl_[i] - g[i], g[i] - gu_[i], 0.0});
    if (!(v <= worst)) {  // NaN counts as the worst
      worst = std::isnan(v) ? std::numeric_limits<double>::infinity() : v;
      worst_row = i;
      worst_var = -1;
    }
  }
  for (int j = 0; j < n_; ++j) {
    const double v = std::max({xl_[j] - x[j], x[j] - xu_[j], 0.0});
    if (v > worst) {
      worst = v;
      worst_var = j;
      worst_row = -1;
    }
  }
  if (where != nullptr) {
    *where = worst_row >= 0 ? describeRow(worst_row) : worst_var >= 0 ? describeVariable(worst_var) : std::string();
  }
  return worst;
}

std::vector<std::pair<std::string, double>> Nlp::costBreakdown(const Eigen::Ref<const Eigen::VectorXd>& x) {
  requireFrozen("costBreakdown");
  prepare(x);
  residualsAndJacobians(x, false);
  std::vector<std::pair<std::string, double>> out;
  for (size_t t = 0; t < costs_.size(); ++t) {
    out.emplace_back(costs_[t]->name(), 0.5 * costs_[t]->weight() * cost_data_[t].r.squaredNorm());
  }
  return out;
}

std::string Nlp::describeRow(int row) const {
  for (size_t s = 0; s < sets_.size(); ++s) {
    const Block b = set_rows_[s];
    if (row >= b.offset && row < b.offset + b.size) return sets_[s]->name() + "[" + std::to_string(row - b.offset) + "]";
  }
  return "row " + std::to_string(row);
}

std::string Nlp::describeVariable(int index) const {
  for (const auto& v : variables_) {
    if (index >= v.block.offset && index < v.block.offset + v.block.size) {
      return "variables " + v.name + "[" + std::to_string(index - v.block.offset) + "]";
    }
  }
  return "variable " + std::to_string(index);
}

const VariableSet& Nlp::variables(const std::string& name) const {
  for (const auto& v : variables_) {
    if (v.name == name) return v;
  }
  throw std::invalid_argument("qp::Nlp: no variable set '" + name + "'");
}

const char* toString(NlpStatus status) noexcept {
  switch (status) {
    case NlpStatus::kConverged: return "converged";
    case NlpStatus::kAcceptable: return "acceptable";
    case NlpStatus::kInfeasible: return "infeasible";
    case NlpStatus::kMaxIterations: return "max_iterations";
    case NlpStatus::kTimeLimit: return "time_limit";
    case NlpStatus::kInterrupted: return "interrupted";
    case NlpStatus::kEvaluationError: return "evaluation_error";
    case NlpStatus::kNumericalError: return "numerical_error";
    case NlpStatus::kInvalidProblem: return "invalid_problem";
  }
  return "unknown";
}

const char* toString(HessianMode mode) noexcept {
  return mode == HessianMode::kLimitedMemory ? "limited_memory" : "gauss_newton";
}

HessianMode hessianModeFromString(const std::string& name) {
  if (name == "limited_memory") return HessianMode::kLimitedMemory;
  if (name == "gauss_newton") return HessianMode::kGaussNewton;
  throw std::invalid_argument("unknown Hessian mode '" + name + "' (expected limited_memory or gauss_newton)");
}

}  // namespace locoman::qp
