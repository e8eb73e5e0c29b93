# Provenance of trajectory.csv, written by `locoman optimise`. Do not edit: regenerate it with the command
# below (scripts/regenerate_trajectories.sh regenerates every committed trajectory).
schema_version: 1
motion: return_home_left
kind: return_home
command: "locoman optimise problems/icub/motions/return_home_left.yaml --out trajectories/icub/return_home_left"
commit: 87fee19e06a1c24b4297cdf283e42fa732e21244+dirty
generated_utc: 2026-12-19T23:25:17Z
spec: {file: "problems/icub/motions/return_home_left.yaml", sha256: 6735bea9769361c9d959809b7503561cf6250668faff4dad55b28adab9aa5e3a}
robot: {file: "problems/icub/robot.yaml", sha256: d7110ee397b685697ac70bfc72a6d6fe18755701b928187e81a977cd841ef94e}
urdf: {file: "models/icub/model.urdf", sha256: 2956eb4a4f28797f78d0a6a045538f1ff63151cd360e1a23768aa58bb190f88f}
home_posture: {file: "problems/icub/home_posture.yaml", sha256: fee2912ccc5119e7e64352c73ffa8f81631c4d86f1629137d5b09acd828dba81}
solver:
  name: ipopt
  version: 3.11.9
  options:
    hessian_approximation: "exact"
    locoman_hessian: "gauss-newton (cost J'J + constraint sets' second-order parts)"
    tol: "1e-06"
    constr_viol_tol: "1e-06"
    acceptable_tol: "0.0001"
    acceptable_iter: "10"
    max_iter: "3000"
    mu_strategy: "adaptive"
    linear_solver: "mumps"
    mumps_pivot_order: "0"
    nlp_scaling_method: "gradient-based"
    locoman_max_wall_time: "120"
status: converged
converged: true
solver_status: Solve_Succeeded
explanation: "converged to a point satisfying the tolerances"
iterations: 24
objective: 0.0041190715
max_violation: 9.866586249e-09
worst_row: "swing[59]"
wall_time_s: 3.886355651
setup_time_s: {plan: 0.016330622, initial_guess: 0.016667394, build: 0.046369348}
initial_guess_max_violation: 0.333654634
problem: {knots: 101, knot_interval: 0.04, variables: 4993, constraints: 8954, jacobian_nonzeros: 89942, gauss_newton_hessian_nonzeros: 77712}
cost_terms:
  swing_tracking: 0.0003375260118
  acceleration: 0.002659809892
  posture: 0.0004769706817
  force_rate: 0.0001426538764
  force: 0.000461446121
  torso_tilt: 4.066491631e-05
libraries:
  dart: "6.12.1"
  eigen: "3.4.0"
  ipopt: "3.11.9"
  nlopt: "2.7.1"
seat_box: none
