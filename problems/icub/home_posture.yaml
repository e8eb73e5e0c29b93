# Home posture of iCub, written by `locoman model home`. Units: m, rad.
# Do not edit by hand: regenerate it with the command in provenance.command.
schema_version: 1
world_T_base:
  position: [0.00042418306979324303, -0.00013667484273778991, 0.60126950529644219]
  quaternion_xyzw: [-0.027635423600038837, 6.074807743020434e-05, 0.99961806688045196, 6.1891604549631339e-06]
joints:
  torso_pitch: -0.085828168872409558
  torso_roll: 0.0014272896565551388
  torso_yaw: -3.4397341510271833e-05
  neck_pitch: 0.014571466927102679
  neck_roll: 0.00029100553147212488
  neck_yaw: -5.772273937875197e-05
  l_shoulder_pitch: -0.17689321944670666
  l_shoulder_roll: 0.29378877336668491
  l_shoulder_yaw: 0.0073520711022070874
  l_elbow: 0.56809716227522844
  l_wrist_prosup: 0.0011256474578324755
  l_wrist_pitch: 0.0007657865931249661
  l_wrist_yaw: 0.0059944847434535717
  r_shoulder_pitch: -0.1770769396524878
  r_shoulder_roll: 0.29335691663301133
  r_shoulder_yaw: 0.0074006910117396154
  r_elbow: 0.56812943633222857
  r_wrist_prosup: 0.0010452690824982172
  r_wrist_pitch: 0.00078301354426376616
  r_wrist_yaw: 0.0059988551601942086
  l_hip_pitch: 0.21567425664356238
  l_hip_roll: 6.5455762668012107e-05
  l_hip_yaw: -1.8556775940001791e-06
  l_knee: -0.58837165207609599
  l_ankle_pitch: -0.31741951101288102
  l_ankle_roll: 5.7543294507825206e-05
  r_hip_pitch: 0.21600940635026755
  r_hip_roll: -0.00066996727935869573
  r_hip_yaw: 0.00017001934328080451
  r_knee: -0.58855642771241523
  r_ankle_pitch: -0.3172691889001133
  r_ankle_roll: 0.00056991711653280562
provenance:
  command: locoman model home --robot problems/icub/robot.yaml
  evaluations: 54
  generated_utc: 2026-12-13T08:58:37Z
  max_constraint_violation: 1.249e-16
  objective: 0.367629
  problem: com_height=0.53 com_forward_offset=0 sole_distance=0.14 base_yaw=3.14159 joint_weight=1 base_orientation_weight=10 limit_margin=0.05 reference_joints=8
  robot_spec: problems/icub/robot.yaml
  solver: nlopt LD_SLSQP
  status: FTOL_REACHED
