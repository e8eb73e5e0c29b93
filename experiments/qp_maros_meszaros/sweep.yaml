# The QP solvers on the shipped part of the Maros-Meszaros set (data/maros_meszaros, 17 problems): problems solved
# to the reference objective and the shifted geometric mean of the solve times, 3 replicates.
#   locoman sweep run experiments/qp_maros_meszaros --jobs 1
schema_version: 1
job: qp bench
# max-iterations 5000: qp bench's default of 200 suits ipm (at most 29 iterations here) but stopped active_set on
# PRIMALC2, QSCAGR7 and QFORPLAN (one working-set change an iteration: 14/17 solved at 200, 16/17 at 5000); the
# 10 s time limit per problem bounds every solver instead.
flags: {dir: ../../data/maros_meszaros, eps: 1.0e-6, time-limit: 10, max-iterations: 5000}
parameters:
  - flag: solver
    values: [ipm, active_set, ipopt, nlopt]
replicates: 3
metrics: [solved, solved.total, shifted_geometric_mean_ms, shifted_geometric_mean_solved_ms]
