# Which QP solver is fastest at which size of the IS-MPC QP? The control horizon T_c from 0.5 to 4 s is C = 50-400
# samples at dt = 0.01 s (the preview 4.5 s covers the largest bound, 4.41 s). 8 sizes x 2 solvers x 3 replicates
# of a 10 s straight walk (the full sweep: 16 min of case time at load 5-8, ipm's median 58 ms a tick at C = 400);
# solve times per tick (median, p99, max) and failures. The Maros-Meszaros set is experiments/qp_maros_meszaros;
# notebooks/qp_solvers.ipynb draws both from their results.csv.
#   locoman sweep run experiments/qp_solvers --jobs 1                 (one job: timings undisturbed)
schema_version: 1
job: gait
config: ../../problems/icub/ismpc.yaml
flags: {commands: ../../problems/icub/commands/straight.csv, duration: 10}
parameters:
  - key: mpc.control_horizon                    # T_c, s
    values: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
  - key: timing.preview
    values: [4.5]
  - key: mpc.solver
    values: [active_set, ipm]
replicates: 3
metrics: [solve_time_us.median, solve_time_us.p99, solve_time_us.max, qp_failures, saturated_ticks, control_samples,
          preview_samples, solver]
