# The low-level teleoperation mode in closed loop (`locoman sim retarget`, `locoman teleop`): retargeting ->
# LIP CoM stabiliser -> whole-body controller -> DART. Units: m, s, rad. Every key is required unless marked
# optional; unknown keys are errors. Paths are relative to this file.
schema_version: 2
robot: robot.yaml
retargeting: retargeting.yaml      # the joint map, limb ratios and safety layer (min-jerk approach, timeout)

timing:
  settle_time: 0.5                 # s standing on the ground before the human motion starts
  hold_after: 1.0                  # s simulated after the recording's last sample (sim retarget)

stabilizer:                        # the paper's LIP CoM-correction QP (include/locoman/stabilizer/com_stabilizer.hpp)
  com_height: 0.53                 # LIP height h (field notes section 7); dt is the controller's
  gravity: 9.81
  variable: zmp                    # zmp (the authors' LIPThread) or zmp_velocity (LIPvelThread)
  constraint: polygon              # polygon (exact support) or bounding_box (the paper's per-axis box)
  regularisation: [1.0e-4, 2.0e-4]           # lambda x, y (1/s^2), the authors' 1 : 2
  velocity_regularisation: [1.0e-8, 2.0e-8]  # zmp_velocity variant only
  position_gain: 1.0               # 1/s: CoM position feedback added to the reference velocity
  solver: active_set
  max_iterations: 50
  state: measured                  # measured: the paper's LIP step from the measured CoM; command: from the CoM
                                   # command (a reference shaper without balance feedback)
  measured_velocity_filter: 0.05   # s: low-pass of the measured CoM velocity (0: none)
  foot_margin: 0.01                # m: the stabiliser's footprint is the sole shrunk by this on every side
  acceleration_filter: 0.05        # s: low-pass of the reference CoM acceleration (for the unstabilised ZMP)

support:                           # which feet carry the robot (include/locoman/sim/retargeting.hpp)
  source: auto                     # auto: the samples' foot contacts when present, else the height rule
  lift_height: 0.05                # m: an operator's foot this far above the other one is lifted ...
  land_height: 0.025               # m: ... and down again below this
  com_margin: 0.02                 # m: the robot releases a foot once its measured CoM is this far inside the other
  max_lift: 0.06                   # m: the robot's foot rises by ratio_feet x the operator's, at most this
  lift_velocity: 0.15              # m/s
  unload_offset: 0.05              # the operator's CoM offset o below this unloads the right foot (above 1 - it, the left)
  reload_offset: 0.15              # ... until o is back above this (below 1 - it)
  min_lift: 0.01                   # m, clearance of a released foot
  polygon: controller_contacts     # optional: the stabiliser's support = the feet the controller holds in contact
                                   # | measured_contacts (the code's default): those AND measured in contact. Kept at
                                   # the former rule here: with measured_contacts the N-shift fault runs (mocap
                                   # dropouts, spikes, lost datagrams; fault_test) fall in the low-level mode

com:
  offset_limit: 0.0                # double support: the operator's lateral offset o clamped into [it, 1 - it]
                                   # (0: the paper's mapping, the CoM may go right over a sole)
  height_offset: 0.0               # m added to the home CoM height while retargeting (blended with the approach)
  height_from_waist: 0.0           # the CoM height follows the retargeted waist-height change times this (1.0
                                   # bends the knees beyond their 37 N m effort limit in N-squat and Tbottle)

controller:                        # the whole-body QP, in the schema of walk.yaml (wbc/whole_body_controller.hpp)
  dt: 0.01                         # s, control period (the stabiliser's T)
  contact_gain: 10.0               # 1/s, feedback on the stance soles' pose error
  regularization: 1.0e-6           # weight of |v|^2
  hierarchy_tolerance: 1.0e-6      # slack on the rows of higher priority levels
  joint_limit_margin: 0.02         # rad kept from the URDF limits
  default_velocity_limit: 3.0      # rad/s where the URDF gives none (torso, neck, arms)
  default_effort_limit: 40.0       # N m where the URDF gives none
  torque_activation: 0.85          # torque rows for joints predicted above 85 % of their effort limit
  max_torque_rows: 6
  solver: active_set
  tasks:                           # name: {type, frame, gain, weight, priority, enabled, ...} as in walk.yaml. The
                                   # loop drives com, left_foot, right_foot, posture (and head, left_hand,
                                   # right_hand as position tasks when present); other tasks: orientation / height
    com: {type: com, gain: 10.0, weight: 10.0}
    left_foot: {type: pose, frame: l_sole, gain: 10.0, weight: 10.0}    # enabled while the foot is lifted
    right_foot: {type: pose, frame: r_sole, gain: 10.0, weight: 10.0}
    waist: {type: orientation, frame: root_link, gain: 5.0, weight: 1.0}  # the pelvis keeps its home attitude
    left_hand: {type: position, frame: l_hand_dh_frame, gain: 5.0, weight: 0.1, enabled: false}
    right_hand: {type: position, frame: r_hand_dh_frame, gain: 5.0, weight: 0.1, enabled: false}
    posture: {type: posture, gain: 10.0, weight: 0.01}   # the retargeted joints

sim:                               # include/locoman/sim/simulator.hpp
  time_step: 0.001                 # s
  friction: 1.0
  contact_force_threshold: 10.0    # N
  servo: contact_chains            # the joints from the base to a foot: velocity servos in DART's constraint solver
                                   # (force-bounded by the effort limits) while the foot touches the ground, DART's
                                   # kinematic velocity actuator while it is in the air; the other joints velocity-
                                   # driven too, but those of implicit_pd_joints (or foot_chains: the legs always
                                   # constraint servos, ~20 % slower | all | implicit_pd: DART's implicit spring is not
                                   # seen by the contact solver: the stance leg is 2-15x softer | bounded: every joint
                                   # effort-bounded, legs constraint servos, arms and neck implicit PD saturated at
                                   # their limits; docs/plant.md; sim/simulator.hpp)
  implicit_pd_joints: [torso_pitch, torso_roll, torso_yaw]
                                   # kept implicit PD: a velocity-driven torso makes the upper body rigid for the
                                   # contact solver and so stiffens the double-support chain (38 N of internal force)
  servo_position_gain: 100.0       # 1/s: the joints (but implicit_pd_joints) track v_ff + gain (q_ref - q)
  servo_velocity_lag: 0.005        # s: those joints, first-order lag of the velocity command (the motor's
                                   # velocity loop; 0: a controller velocity step is an impulse at the bound)
  servo_constraint_mixing: 0.01    # DART's constraint force mixing of the servo (and limit) rows: makes the internal
                                   # force of the two-leg chain in double support determinate (1e-9: 80-105 N)
  servo_engage_height: 0.002       # m: a foot coming down within this height of the ground makes its chain's joints
                                   # constraint servos (the touchdown is taken by force-bounded servos)
  servo_full_effort_error: 0.01    # rad: implicit PD servos, P term reaches the effort limit at this error
  servo_time_constant: 0.005       # s: kd = kp * this
  servo_saturation: true           # optional: the servo torque is bounded by the URDF effort limit
  mismatch: {link_mass_spread: 0.1, link_com_spread: 0.1, seed: 1}   # optional: every link's mass, inertia and CoM
                                   # spread by +-10 % (seeded) from the controller's URDF (docs/plant.md)

fall:
  min_base_height: 0.35            # m
  max_base_tilt: 0.7853981633974483  # rad

estimation:                       # optional: simulated sensors and the floating-base EKF (include/locoman/estimation/)
  enabled: true                   # sample the sensors from DART after every physics step and run the estimator
  feedback: true                  # true (default): the controllers read the estimate (base from the EKF, joints from
                                  # the encoders, contacts from the F/T sensors, latency-compensated: docs/estimation.md);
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
