#include <stdexcept>
#include <string>

#include "qp/solvers.hpp"

namespace locoman::qp {

std::vector<std::string_view> solverNames() { return {"ipm", "active_set", "ipopt", "nlopt"}; }

std::unique_ptr<Solver> makeSolver(std::string_view name) {
  if (name == "ipm") return makeIpmSolver();
  if (name == "active_set") return makeActiveSetSolver();
  if (name == "ipopt") return makeIpoptSolver();
  if (name == "nlopt") return makeNloptSolver();
  std::string known;
  for (auto n : solverNames()) known += (known.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown QP solver '" + std::string(name) + "' (known: " + known + ")");
}

}  // namespace locoman::qp
