# IS-MPC gait generation for iCub (locoman gait / sim walk). Units: m, s, rad. Every key is required.
# Sources: ../shared/reference/field_notes.md sections 1.2 and 7 (T-RO 2020 parameters; iCub walking-controllers).
schema_version: 1
robot: robot.yaml                 # initial feet: the sole frames at its home posture

lip:
  com_height: 0.53                # h: LIP height of IIT's iCub walking controllers
  gravity: 9.81
  dt: 0.01                        # delta: 100 Hz

mpc:
  control_horizon: 1.0            # T_c (C = 100)
  tail: anticipative              # truncated | periodic | anticipative: the ZMP after T_c is the centre of the
                                  # support box of the planned footsteps (the MPC's footstep variables inside T_c),
                                  # so the tail is what the next ticks see (recursive feasibility, T-RO Prop. 5)
  beta: 1.0e4                     # footstep weight (T-RO)
  max_zmp_velocity: 0.5           # m/s, for the feasibility bound on the preview (T-RO eq. 28)
  solver: active_set

zmp_box:                          # d_z: a box centred on the sole frame, inside the 0.195 x 0.095 m sole
  x: 0.06
  y: 0.04

timing:                           # T_s = T_bar (alpha + v_bar) / (alpha + |v|), clamped
  nominal_step_duration: 0.8      # T_bar (T-RO; iCub planners 0.8-0.9 s)
  cruise_velocity: 0.15           # v_bar (L_bar = 0.12 m)
  alpha: 0.1
  min_step_duration: 0.5
  max_step_duration: 2.0
  double_support_fraction: 0.4    # T-RO: 60 % single, 40 % double support
  initial_double_support: 1.0     # the first double support from standing
  preview: 1.5                    # T_p >= T_c + log(2 v_max / (eta min(d_zx, d_zy))) / eta = 1.41 s

footsteps:
  theta_max: 0.39269908169872414  # pi/8 per step
  lateral_distance: 0.14          # l: the home posture's sole distance
  kinematic_box_x: 0.30           # d_a,x (iCub max step length 0.20-0.21 m)
  kinematic_box_y: 0.06           # d_a,y (widths 0.11-0.17 m)
  swing_apex: 0.025
