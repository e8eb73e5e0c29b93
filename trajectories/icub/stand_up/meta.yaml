# Provenance of trajectory.csv, written by `locoman optimise`. Do not edit: regenerate it with the command
# below (scripts/regenerate_trajectories.sh regenerates every committed trajectory).
schema_version: 1
motion: stand_up
kind: stand_up
command: "locoman optimise problems/icub/motions/stand_up.yaml --out trajectories/icub/stand_up"
commit: 87fee19e06a1c24b4297cdf283e42fa732e21244+dirty
generated_utc: 2026-12-19T23:25:37Z
spec: {file: "problems/icub/motions/stand_up.yaml", sha256: d0c4176b024b0f53923b8fb0f1b0c6fdccaeb34c0f04f0685465745b94bd4591}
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
iterations: 32
objective: 0.1323378695
max_violation: 5.223578845e-08
worst_row: "newton_euler[4]"
wall_time_s: 5.861615163
setup_time_s: {plan: 0.041457959, initial_guess: 0.031874449, build: 0.101117579}
initial_guess_max_violation: 1.787542161
problem: {knots: 96, knot_interval: 0.04, variables: 5088, constraints: 9431, jacobian_nonzeros: 90943, gauss_newton_hessian_nonzeros: 111241}
cost_terms:
  acceleration: 0.00638949071
  posture: 0.0693847706
  force_rate: 2.305947031e-05
  force: 0.0007663734078
  torso_tilt: 0.03078034254
  com_height: 0.02499383279
libraries:
  dart: "6.12.1"
  eigen: "3.4.0"
  ipopt: "3.11.9"
  nlopt: "2.7.1"
seat_box: none
