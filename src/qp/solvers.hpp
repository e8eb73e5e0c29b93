#pragma once
// Private: the factories behind qp::makeSolver(). Each back-end lives in its own source file.
#include <memory>

#include "locoman/qp/solver.hpp"

namespace locoman::qp {

std::unique_ptr<Solver> makeIpmSolver();        // ipm_solver.cpp: sparse primal-dual interior point (sparse_ldl.cpp)
std::unique_ptr<Solver> makeActiveSetSolver();  // active_set_solver.cpp: dense dual active set (Goldfarb-Idnani)
std::unique_ptr<Solver> makeIpoptSolver();      // ipopt_solver.cpp: COIN-OR Ipopt 3.11 back-end
std::unique_ptr<Solver> makeNloptSolver();      // nlopt_solver.cpp: NLopt SLSQP back-end

}  // namespace locoman::qp
