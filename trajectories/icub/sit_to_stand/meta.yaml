# Provenance of trajectory.csv, written by `locoman optimise`. Do not edit: regenerate it with the command
# below (scripts/regenerate_trajectories.sh regenerates every committed trajectory).
schema_version: 1
motion: sit_to_stand
kind: sit_to_stand
command: "locoman optimise problems/icub/motions/sit_to_stand.yaml --out trajectories/icub/sit_to_stand"
commit: 87fee19e06a1c24b4297cdf283e42fa732e21244+dirty
generated_utc: 2026-12-19T23:25:26Z
spec: {file: "problems/icub/motions/sit_to_stand.yaml", sha256: b53a07df86217416d76672f8c947e425bf549080c530b190053168b316b7a9b8}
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
iterations: 20
objective: 0.02728963721
max_violation: 4.884622004e-11
worst_row: "newton_euler[364]"
wall_time_s: 4.028581052
setup_time_s: {plan: 0.077106615, initial_guess: 0.04165051, build: 0.184179741}
initial_guess_max_violation: 0.953631461
problem: {knots: 91, knot_interval: 0.04, variables: 5063, constraints: 9914, jacobian_nonzeros: 92930, gauss_newton_hessian_nonzeros: 108784}
cost_terms:
  acceleration: 0.01075030916
  posture: 0.003564542601
  force_rate: 6.532907136e-05
  force: 0.0003462376528
  torso_tilt: 0.01123538615
  com_height: 0.001327832578
libraries:
  dart: "6.12.1"
  eigen: "3.4.0"
  ipopt: "3.11.9"
  nlopt: "2.7.1"
seat_box: {centre: [-0.2, 0, 0.105], size: [0.25, 0.3, 0.21], top: 0.21}
