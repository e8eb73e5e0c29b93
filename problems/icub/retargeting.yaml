# Whole-body retargeting of Xsens MVN motion to iCub (locoman::retarget). Units: rad, s, m.
# Every key is required unless marked optional; unknown keys are errors.
#
# joint_map: robot joint -> signed sum of MVN joint-angle components "<+|-><MVN joint>.<x|y|z>"
# (x abduction / lateral bending, y axial rotation, z flexion; index in the 66-vector = 3 joint + 0/1/2).
# The authors' iCub map (inria-larsen/icub-teleoperation app/conf/retargetingIcub.ini, field notes section 2),
# indices in brackets. Checked on the recordings (tests/unit/retarget/recordings_test.cpp): T-pose gives
# shoulder roll ~ +1.37 rad, N-pose ~ +0.27; the squat gives knees down to ~ -2.0 rad (iCub knees bend negative).
schema_version: 1
mode: delta                        # delta (the paper's: q = q_home + (h - h_first)), absolute or hybrid
hybrid_absolute_joints:            # optional: the joints hybrid mode retargets absolutely (default: the wrists)
  [l_wrist_prosup, l_wrist_pitch, l_wrist_yaw, r_wrist_prosup, r_wrist_pitch, r_wrist_yaw]
joint_map:
  torso_pitch: "+jL4L3.z +jL1T12.z +jT9T8.z"               # +(5 + 8 + 11)
  torso_roll: "-jL4L3.x -jL1T12.x -jT9T8.x"                # -(3 + 6 + 9)
  torso_yaw: "-jL5S1.y -jL4L3.y -jL1T12.y -jT9T8.y"        # -(1 + 4 + 7 + 10)
  neck_pitch: "-jC1Head.z"                                 # -17
  neck_roll: "+jC1Head.x"                                  # +15
  neck_yaw: "+jC1Head.y"                                   # +16
  l_shoulder_pitch: "-jLeftShoulder.z"                     # -35
  l_shoulder_roll: "+jLeftShoulder.x"                      # +33
  l_shoulder_yaw: "+jLeftShoulder.y"                       # +34
  l_elbow: "+jLeftElbow.z"                                 # +38
  l_wrist_prosup: "+jLeftWrist.y"                          # +40
  l_wrist_pitch: "-jLeftWrist.x"                           # -39
  l_wrist_yaw: "-jLeftWrist.z"                             # -41
  r_shoulder_pitch: "-jRightShoulder.z"                    # -23
  r_shoulder_roll: "+jRightShoulder.x"                     # +21
  r_shoulder_yaw: "+jRightShoulder.y"                      # +22
  r_elbow: "+jRightElbow.z"                                # +26
  r_wrist_prosup: "+jRightWrist.y"                         # +28
  r_wrist_pitch: "-jRightWrist.x"                          # -27
  r_wrist_yaw: "-jRightWrist.z"                            # -29
  l_hip_pitch: "+jLeftHip.z"                               # +56
  l_hip_roll: "+jLeftHip.x"                                # +54
  l_hip_yaw: "-jLeftHip.y"                                 # -55
  l_knee: "-jLeftKnee.z"                                   # -59
  l_ankle_pitch: "-jLeftAnkle.z"                           # -62
  l_ankle_roll: "+jLeftAnkle.x"                            # +60
  r_hip_pitch: "+jRightHip.z"                              # +44
  r_hip_roll: "+jRightHip.x"                               # +42
  r_hip_yaw: "-jRightHip.y"                                # -43
  r_knee: "-jRightKnee.z"                                  # -47
  r_ankle_pitch: "-jRightAnkle.z"                          # -50
  r_ankle_roll: "+jRightAnkle.x"                           # +48
chain_origin: limb_root            # optional (default limb_root): the authors' chains, hands from the shoulders, feet
                                   # from the hips, head from the waist; the robot's shoulders and hips follow the
                                   # joint targets (forward kinematics). waist: every vector from the waist (the
                                   # earlier definition; its ratios mix the trunk's motion into the limbs')
limb_roots:                        # with limb_root: the robot frames at the limbs' roots (fixed to chest and pelvis)
  left_arm: l_shoulder_1           # shoulder pitch joint
  right_arm: r_shoulder_1
  left_leg: l_hip_2                # on the hip pitch and roll axes
  right_leg: r_hip_2
limb_ratios:                       # robot / human limb lengths (the authors' doc/limbRatio.txt); or the six chains
                                   # {head, left_arm, right_arm, left_leg, right_leg, pelvis_height}; or an operator
                                   # file of `locoman calibrate`: {operator: operators/NAME.yaml, unidentified:
                                   # error | static | typed, typed: {...}} (README, operator calibration)
  head: 0.545                      # waist -> head
  hands: 0.509                     # shoulder -> hand
  feet: 0.485                      # hip -> foot
  base_z: 0.457                    # world -> waist height
safety:
  limit_margin: 0.0174533          # rad (1 degree, the authors' offset) inside the URDF limits
  spike_threshold: 0.5             # rad per sample (walking-teleoperation)
  spike_max_hold: 10               # samples held before a persistent jump is joined
  recovery_rate: 1.0               # rad/s at which a persistent jump is joined
  timeout: 1.0                     # s without data before returning home (walking-controllers)
  return_duration: 3.0             # s, min-jerk back to the home posture
  approach_duration: 3.0           # s, min-jerk from the robot's posture at start (2-4 s in mature stacks)
com:
  velocity_filter: 0.05            # s, time constant of the CoM reference velocity filter
