# The paper's experiment in one run (`locoman run problems/icub/pick_box.yaml --out out/pick_box`): iCub walks to a
# box from a scripted joystick, stops, spreads its feet by the pre-optimised foot_spread_left motion, switches to the
# low-level mode, squats with the operator of the authors' own box recording (N-box), closes its hands on the box,
# lifts it, switches to standing, brings its feet back by the pre-optimised return_home_left (the hands keep the box:
# playback.hold_tasks) and walks 0.5 m back with it. (Walking straight from the spread stance is refused: the gait
# plans its steps at its lateral distance; docs/multi_mode.md.)
# Units: m, s, rad, kg, N. Every key is required unless marked optional; unknown keys are errors; paths are relative
# to this file.
schema_version: 1
robot: robot.yaml
duration: 56.8                     # s simulated
timeline: commands/pick_box.csv    # the scripted operator: t, vx, vy, omega, event (mode:..., grip:..., stop)
mocap:                             # the operator's stream: a recording played on the run's clock
  recording: ../../data/xsens_recordings/N-box
  take: 0
  start: 23.8                      # s: the recording's first sample; the operator stands still for lead_in before
  lead_in: 3.0                     # s: the retargeter's 3 s approach ends before the operator moves
  rate: 0.5                        # the operator at half speed: at full speed the squat pitches the ZMP out of
                                   # iCub's feet (docs/multi_mode.md)
  until: 4.2                       # s of the recording: the operator has lifted the box and stands (they then
                                   # carry it to the left, beyond the reach of the robot's right arm)
report:
  object: box                      # the scene object judged: lifted, held, hand-to-box distance
  lift_height: 0.05                # m above its start counts as lifted

runtime:                           # include/locoman/control/runtime.hpp and settings.hpp
  start: standing
  state_feedback: false            # the controller integrates its reference state (a position-controlled robot)
  switching:
    blend_time: 1.0                # s: every switch blends all task references by min-jerk
    com_centred_tolerance: 0.15    # low_level -> walking: the CoM's lateral offset o within 0.5 +- this ...
    com_support_margin: 0.02       # ... and inside the double support polygon shrunk by this (m)
    stopped_com_velocity: 0.05     # m/s: the gait counts as stopped once it stands and the CoM is slower than this
    walk_stance_tolerance: 0.03    # optional (m): into walking only with the feet this close to the gait's lateral distance
  controller:                      # the one whole-body controller of every mode (schema of walk.yaml)
    dt: 0.01
    contact_gain: 10.0
    regularization: 1.0e-6
    hierarchy_tolerance: 1.0e-6
    joint_limit_margin: 0.02
    default_velocity_limit: 3.0
    default_effort_limit: 40.0
    torque_activation: 0.85
    max_torque_rows: 6
    solver: active_set
    tasks:
      com: {type: com, gain: 10.0, weight: 10.0}
      left_foot: {type: pose, frame: l_sole, gain: 10.0, weight: 10.0}
      right_foot: {type: pose, frame: r_sole, gain: 10.0, weight: 10.0}
      waist: {type: orientation, frame: root_link, gain: 5.0, weight: 1.0}
      torso: {type: orientation, frame: chest, gain: 5.0, weight: 1.0}
      head: {type: orientation, frame: head, gain: 5.0, weight: 0.1}
      # The hands: retargeted positions in the low-level mode (their orientation held, the palms facing each other),
      # held in the walking frame while walking.
      left_hand: {type: pose, frame: l_hand_dh_frame, gain: 5.0, weight: 1.0}
      right_hand: {type: pose, frame: r_hand_dh_frame, gain: 5.0, weight: 1.0}
      # While gripping: the right hand relative to the left keeps the grip's spacing first.
      hands: {type: relative_position, frame: r_hand_dh_frame, relative_to: l_hand_dh_frame, expressed_in: world,
              gain: 5.0, weight: 5.0, enabled: false}
      posture: {type: posture, gain: 5.0, weight: 0.01}
  walking:
    gait: ismpc.yaml
    anchor_to_feet: true
    early_touchdown: true
  playback:                        # pre-optimised task trajectories (`locoman optimise`), by name for buttons
    ramp_in: 0.5                   # s: min-jerk from the references in force to the trajectory's first sample
    # optional: while the operator holds the box (the grip, kept through standing), a primitive leaves the hands'
    # targets and the arms' posture as they were (return_home_left after the pick-up keeps the box)
    hold_tasks: [left_hand, right_hand]
    hold_joints: [l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow, l_wrist_prosup, l_wrist_pitch,
                  l_wrist_yaw, r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow, r_wrist_prosup,
                  r_wrist_pitch, r_wrist_yaw]
    primitives:
      foot_spread_left: ../../trajectories/icub/foot_spread_left
      foot_spread_right: ../../trajectories/icub/foot_spread_right
      return_home_left: ../../trajectories/icub/return_home_left
  low_level:
    retargeting: retargeting.yaml
    stabilizer:
      com_height: 0.53
      gravity: 9.81
      variable: zmp
      constraint: polygon
      regularisation: [1.0e-4, 2.0e-4]
      velocity_regularisation: [1.0e-8, 2.0e-8]
      position_gain: 1.0
      solver: active_set
      max_iterations: 50
      state: measured
      measured_velocity_filter: 0.05
      foot_margin: 0.01
      acceleration_filter: 0.05
    support:
      source: auto
      lift_height: 0.05
      land_height: 0.025
      com_margin: 0.02
      max_lift: 0.06
      lift_velocity: 0.15
      unload_offset: 0.05
      reload_offset: 0.15
      min_lift: 0.01
    com:
      offset_limit: 0.0
      height_offset: 0.0
      height_from_waist: 1.0       # the robot squats with the operator: its CoM follows the waist-height change
      height_rate_limit: 0.03      # m/s: faster, the squat's ZMP runs to the heel (falls at 0.08 m/s)
      max_drop: 0.09               # m: deeper, the servoed knees (37 N m) sag and the robot sits back
    grip:                          # the operator's grip trigger (timeline `grip:close`) squeezes the box
      from_hands: false
      hold_distance: 0.40          # m (from_hands only)
      release_distance: 0.5        # m (from_hands only)
      squeeze: 0.05                # m: each hand's target moves this far inwards while gripping
      ramp: 0.3                    # s

simulation:
  time_step: 0.001
  friction: 1.0
  contact_force_threshold: 10.0
  servo: contact_chains           # or bounded: every joint effort-bounded (docs/plant.md)
  implicit_pd_joints: [torso_pitch, torso_roll, torso_yaw]
  servo_position_gain: 100.0
  servo_velocity_lag: 0.005
  servo_constraint_mixing: 0.01
  servo_engage_height: 0.002
  servo_full_effort_error: 0.01
  servo_time_constant: 0.005
  servo_saturation: true
  joint_damping: 0.0
                                   # optional mismatch: {link_mass_spread, link_com_spread, seed} (docs/plant.md):
                                   # not on by default here: with walk.yaml's +-10 % (seed 1) the squat's knees sag and
                                   # the robot falls at 29.8 s (docs/plant.md)
  objects:                         # boxes in the world (optional); mass 0: fixed
    - {name: stand, size: [0.1, 0.3, 0.44], mass: 0.0, position: [1.50, 0.03, 0.22]}
    - {name: box, size: [0.08, 0.20, 0.12], mass: 0.3, position: [1.50, 0.03, 0.50]}
  grasp_links: [l_hand, r_hand]    # the palms collide with the objects (the other links pass through them)
  grasp_effort_scale: 0.2          # the grasping arms' servos are bounded by 20 % of their effort limits
  grasp_friction: 0.6              # palm friction (DART takes the smaller coefficient of two shapes)

fall:
  min_base_height: 0.35
  max_base_tilt: 0.7853981633974483

estimation:                       # optional: simulated sensors and the floating-base EKF (include/locoman/estimation/)
  enabled: true                   # sample the sensors from DART after every physics step and run the estimator
  feedback: true                  # true (default): the controllers read the estimate (base from the EKF, joints from the
                                  # encoders, contacts from the F/T sensors, latency-compensated: docs/estimation.md);
                                  # false: DART's exact state (for comparison). The estimate is logged either way.
  contacts_at_force_rate: false   # optional: contacts decided at the estimator's IMU samples (true: at every F/T one)
                                  # Defaults (iCub's sensors, sources in docs/estimation.md):
  # sensors:
  #   seed: 1
  #   encoders: {period: 0.001, latency: 0.001, resolution: 4.3633231e-6, velocity_window: 0.01}
  #     (iCub's motor-side encoder, 14400 counts per turn through the 100:1 drive; the joint-side 12-bit AEA is
  #     0.0015339808: docs/estimation.md)
  #   imu: {period: 0.005, latency: 0.005, gyro_noise_density: 1.22e-4, gyro_bias: 4.85e-5, gyro_bias_walk: 4.85e-6,
  #         accel_noise_density: 1.18e-3, accel_bias: 2.94e-4, accel_bias_walk: 2.94e-5, orientation_noise: 3.5e-3}
  #   force_torque: {period: 0.001, latency: 0.001, force_noise: 0.25, torque_noise: 0.005}
  # estimator: {use_kinematics: true, accel_noise: 0.05, gyro_noise: 1e-3, foot_slip: 2e-3, kinematics_noise: 4e-3,
  #             contact_on: 40, contact_off: 20, innovation_gate: 50}
