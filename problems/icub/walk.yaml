# Closed-loop walking of iCub in DART (locoman sim walk). Units: m, s, rad, N, N m. Every key is required unless
# marked optional; unknown keys are errors. Gains are 1/s (task velocity = feed-forward + gain * error).
schema_version: 1
gait: ismpc.yaml                  # the IS-MPC gait generator (it names the robot, robot.yaml)

controller:                       # the whole-body QP (include/locoman/wbc/whole_body_controller.hpp)
  dt: 0.01                        # 100 Hz, the gait generator's period
  contact_gain: 10.0              # feedback on the stance soles' pose error
  regularization: 1.0e-6          # weight of |v|^2
  hierarchy_tolerance: 1.0e-6     # slack on the rows of higher priority levels
  joint_limit_margin: 0.02        # rad kept from the URDF position limits
  default_velocity_limit: 3.0     # rad/s where the URDF gives none (torso, neck, arms)
  default_effort_limit: 40.0      # N m where the URDF gives none (iCub's torso pitch is 36 N m, its legs 37-55)
  torque_activation: 0.85         # torque rows for joints predicted above 85 % of their effort limit
  max_torque_rows: 6
  solver: active_set
  tasks:                          # name: {type, frame (frame types), gain (1/s), weight, priority (optional, 0 is
                                  # the highest; equal priorities share one weighted QP), enabled (optional, true),
                                  # the type's own keys}. Types (include/locoman/wbc/task_registry.hpp): com, pose,
                                  # position, orientation, height (frame), posture (every joint; lowest priority),
                                  # relative_position (frame, relative_to, expressed_in: relative_to | world),
                                  # joint (joints: [names])
    com: {type: com, gain: 10.0, weight: 10.0, priority: 0}                     # tracks the IS-MPC CoM
    left_foot: {type: pose, frame: l_sole, gain: 10.0, weight: 10.0, priority: 0}   # the swing trajectory
    right_foot: {type: pose, frame: r_sole, gain: 10.0, weight: 10.0, priority: 0}
    waist: {type: orientation, frame: root_link, gain: 5.0, weight: 1.0, priority: 0}  # home pose in the walking frame
    torso: {type: orientation, frame: chest, gain: 5.0, weight: 1.0, priority: 0}
    head: {type: orientation, frame: head, gain: 5.0, weight: 0.1, priority: 0}
    posture: {type: posture, gain: 5.0, weight: 0.01, priority: 0}              # the home joints

simulation:                       # include/locoman/sim/simulator.hpp
  time_step: 0.001                # 1 ms physics step
  friction: 1.0
  contact_force_threshold: 10.0   # N: a foot is in contact above this normal force
  servo: contact_chains           # the joints from the base to a foot: velocity servos in DART's constraint solver
                                  # (force-bounded by the effort limits) while the foot touches the ground, DART's
                                  # kinematic velocity actuator while it is in the air; the other joints velocity-
                                  # driven too, but those of implicit_pd_joints (or foot_chains: the legs always
                                  # constraint servos, ~20 % slower | all | implicit_pd: DART's implicit spring is not
                                  # seen by the contact solver: the stance leg is 2-15x softer | bounded: every joint
                                  # effort-bounded, legs constraint servos, arms and neck implicit PD saturated at
                                  # their limits, ~1.3x the CPU time; docs/plant.md; sim/simulator.hpp)
  implicit_pd_joints: [torso_pitch, torso_roll, torso_yaw]
                                  # kept implicit PD: a velocity-driven torso makes the upper body rigid for the
                                  # contact solver and so stiffens the double-support chain (38 N of internal force)
  servo_position_gain: 100.0      # 1/s: the joints (but implicit_pd_joints) track v_ff + gain (q_ref - q)
  servo_velocity_lag: 0.005       # s: those joints, first-order lag of the velocity command (the motor's
                                  # velocity loop; 0: a controller velocity step is an impulse at the bound)
  servo_constraint_mixing: 0.01   # DART's constraint force mixing of the servo (and limit) rows: makes the internal
                                  # force of the two-leg chain in double support determinate (1e-9: 80-105 N)
  servo_engage_height: 0.002      # m: a foot coming down within this height of the ground makes its chain's joints
                                  # constraint servos (the touchdown is taken by force-bounded servos)
  servo_full_effort_error: 0.01   # rad: implicit PD servos: P term reaches the effort limit at this error
  servo_time_constant: 0.005      # s: kd = kp * this
  servo_saturation: true          # the servo torque is bounded by the URDF effort limit
  joint_damping: 0.0              # N m s/rad added to the URDF's joint damping
  mismatch: {link_mass_spread: 0.1, link_com_spread: 0.1, seed: 1}   # the plant is not the model: every link's
                                  # mass, inertia and CoM spread by +-10 % (seeded) from the controller's URDF
                                  # optional plant keys (docs/plant.md; none by default): joint_friction (N m,
                                  # Coulomb, every joint) and mismatch: {link_mass_spread, link_com_spread (each
                                  # link's mass / CoM scaled by 1 + U(-s, s)), seed, com_offset [x, y, z] (m)}
  state_feedback: true            # optional. true (default since issue 16): the controller runs on the measured
                                  # state; false: it integrates its reference state (a position-controlled robot,
                                  # open loop: the CoP then sits on the support's edge in 5 % of the ticks)
  anchor_to_feet: true            # optional: the reference is shifted in the ground plane onto the measured soles
  early_touchdown: true           # optional: a loaded swing foot coming down counts as landed

fall:                             # a fall stops the simulation
  min_base_height: 0.35           # m, the base origin above the ground
  max_base_tilt: 0.7853981633974483  # rad, 45 degrees

balance:                          # optional (without it: no balance feedback). The LIP CoM-correction QP between the
                                  # gait's CoM and the controller, on the measured CoM (sim/walking.hpp)
  feedback: stabilizer            # stabilizer | none (open loop on the gait's CoM)
  margin: 0.01                    # m: the support polygon of the feet in contact, shrunk by this
  velocity_filter: 0.05           # s: low-pass of the measured CoM velocity
  max_correction: 0.05            # m per axis: the corrected CoM command stays this close to the gait's
  position_gain: 1.0              # 1/s: CoM position feedback added to the reference velocity
estimation:                       # optional: simulated sensors and the floating-base EKF (include/locoman/estimation/)
  enabled: true                   # sample the sensors from DART after every physics step and run the estimator
  feedback: true                  # true (default since issue 16's last part): the controllers read the estimate (base
                                  # from the EKF, joints from the encoders, contacts from the F/T sensors); false:
                                  # DART's exact state (for comparison). Logged either way.
  compensate_latency: true        # optional: with feedback, the estimate carried from its IMU sample (9 ms old at a
                                  # tick) to the newest encoder sample (1 ms old); false: the walk falls at 4.1 s
  joint_filter: 0.0               # optional, s: with compensate_latency, the joints the controllers read: the velocity
                                  # command integrated, pulled to the encoders with this time constant (0: encoders
                                  # as they are, here; the 0.2 s observer lags the stance legs: CoP margin 0 mm)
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
