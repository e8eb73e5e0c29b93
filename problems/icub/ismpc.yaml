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
  objective: candidates           # candidates: beta ||f - f_hat||^2 to QP2's candidates (T-RO 2020) | velocity: the
                                  # seed paper's w (v_ave - v_ref)^2 on the CoM velocity averaged over the first
                                  # `samples` of the horizon, the footsteps free within their boxes (Humanoids 2016)
  velocity:                       # used by objective: velocity
    weight: 1.0e4                 # w (the seed paper's NAO value)
    samples: 0                    # nu, the samples averaged; 0: all C of the control horizon (the seed paper's 5
                                  # drifted sideways 0.59 m in 19 s at iCub's 0.8 s steps: the window ends before
                                  # the footsteps act)
    footstep_weight: 1.0e-2       # replaces beta: a regularisation towards QP2's candidates (the seed paper: none)
  max_zmp_velocity: 0.5           # m/s, for the feasibility bound on the preview (T-RO eq. 28)
  solver: active_set
  reinit_threshold: 0.02          # m, optional (0: never): when the LIP's CoM is farther than this from the
                                  # measured CoM, the LIP restarts from the measured CoM and velocity (walking in
                                  # closed loop; 3 mm RMS apart on a straight walk, so only a disturbance triggers it)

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
  kinematic_box: model            # model: d_a,x x d_a,y (and its centre) derived from the legs' kinematics at the
                                  # home posture's pelvis height (include/locoman/model/step_envelope.hpp): the
                                  # largest box of steps both legs reach at every relative yaw within theta_max,
                                  # with joint-limit margins and no foot overlap, holding the cruise step
                                  # v_bar T_bar forward; `locoman gait --print-config` shows it and what bounds each
                                  # side | fixed: kinematic_box_x, kinematic_box_y (m) centred on (0, +-l) (T-RO)
  envelope:
    joint_limit_margin: 0.1       # rad kept from the leg joints' URDF limits
    foot_clearance: 0.01          # m between the sole rectangles (0.095 m wide soles: l >= 0.10 m at equal yaw)
    resolution: 0.01              # m, the box's grid
    pelvis_fractions: [0.25, 0.5, 0.75]  # the pelvis checked at these fractions of the way from the stance to the
                                  # swing foot (the CoM crosses between the feet in the double support)
  timing_box_fill: 1.0            # the timing rule's kinematic bound: T_s also fits the commanded step per step
                                  # in this share of the box's room (and omega T_s of theta_max); 0: T-RO eq. 1 only.
                                  # 0.9 shortened the 0.15 m/s cruise steps from 0.8 to 0.72 s, and the paper's
                                  # experiment (pick_box.yaml) then fell in its squat: the robot reached the box
                                  # elsewhere; 1.0 keeps the cruise steps and still bounds the turn in place
  swing_apex: 0.025
