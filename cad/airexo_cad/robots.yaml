# Kinematics of the target robots, URDF style: each joint's origin (xyz in m, rpy in rad) relative to the
# previous joint's frame, its axis in its own frame, and the limits the teleop mapping clamps to (rad).
# The exoskeleton copies these at `scale` (default 0.8); only the linkages change between robots.
#
# Sources (see /work/shared/reference/FACTS.md):
#   rizon4: Flexiv vendor URDF (table in FACTS.md), hard limits.
#   panda:  Franka's published modified-DH table (a, d, alpha), written out as URDF origins
#           (xyz = (a, -sin(alpha) d, cos(alpha) d), rpy = (alpha, 0, 0)); tests re-derive it from the DH table.
#   iiwa14: KUKA's d1 = 0.36, d3 = 0.42, d5 = 0.40, d7 = 0.126 m split between consecutive joints as in the
#           vendor URDF (0.1575 + 0.2025, 0.2045 + 0.2155, 0.1845 + 0.2155, 0.081 + 0.045); tests check the sums.
#   ur5:    Universal Robots URDF; its offsets reproduce the DH table (d4 = 0.13585 - 0.1197 + 0.093 = 0.10915),
#           tests compare forward kinematics with DH. 6 joints, so that exoskeleton has 6 joints + gripper.
#
# module_shift_mm: slides a joint module along its own axis toward the parent (kinematically neutral); needed
# where two joints are closer than two module cases (Panda 1/2 and 5/6 coincide; iiwa 7 is 65 mm off joint 6's
# axis, so module 6 moves down out of module 7's way).

robots:
  rizon4:
    title: Flexiv Rizon 4
    joints:
      - {xyz: [0, 0, 0.155],          rpy: [0, 0, -3.141592653589793], axis: [0, 0, 1], lower: -2.8798, upper: 2.8798}
      - {xyz: [0, 0.03, 0.21],        rpy: [0, 0, 0],                  axis: [0, 1, 0], lower: -2.3562, upper: 2.3562}
      - {xyz: [0, 0.035, 0.205],      rpy: [0, 0, 0],                  axis: [0, 0, 1], lower: -3.0543, upper: 3.0543}
      - {xyz: [-0.02, -0.03, 0.19],   rpy: [0, 0, -3.141592653589793], axis: [0, 1, 0], lower: -1.9548, upper: 2.7751}
      - {xyz: [-0.02, 0.025, 0.195],  rpy: [0, 0, -3.141592653589793], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543}
      - {xyz: [0, 0.03, 0.19],        rpy: [0, 0, 0],                  axis: [0, 1, 0], lower: -1.4835, upper: 4.6251}
      - {xyz: [-0.015, 0.073, 0.11],  rpy: [0, -1.5707963267948966, 0], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543}
    flange: {xyz: [0, 0, 0.081], rpy: [0, 0, -3.141592653589793]}

  panda:
    title: Franka Emika Panda
    dh_modified:  # Craig convention, per joint: a, d, alpha (m, m, rad); flange d = 0.107
      a: [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
      d: [0.333, 0, 0.316, 0, 0.384, 0, 0]
      alpha: [0, -1.5707963267948966, 1.5707963267948966, 1.5707963267948966, -1.5707963267948966,
              1.5707963267948966, 1.5707963267948966]
      flange_d: 0.107
    joints:
      - {xyz: [0, 0, 0.333],       rpy: [0, 0, 0],                   axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, module_shift_mm: 110}
      - {xyz: [0, 0, 0],           rpy: [-1.5707963267948966, 0, 0], axis: [0, 0, 1], lower: -1.7628, upper: 1.7628}
      - {xyz: [0, -0.316, 0],      rpy: [1.5707963267948966, 0, 0],  axis: [0, 0, 1], lower: -2.8973, upper: 2.8973}
      - {xyz: [0.0825, 0, 0],      rpy: [1.5707963267948966, 0, 0],  axis: [0, 0, 1], lower: -3.0718, upper: -0.0698}
      - {xyz: [-0.0825, 0.384, 0], rpy: [-1.5707963267948966, 0, 0], axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, module_shift_mm: 110}
      - {xyz: [0, 0, 0],           rpy: [1.5707963267948966, 0, 0],  axis: [0, 0, 1], lower: -0.0175, upper: 3.7525}
      - {xyz: [0.088, 0, 0],       rpy: [1.5707963267948966, 0, 0],  axis: [0, 0, 1], lower: -2.8973, upper: 2.8973}
    flange: {xyz: [0, 0, 0.107], rpy: [0, 0, 0]}

  iiwa:
    title: KUKA LBR iiwa 14 R820
    dh_d: [0.36, 0.42, 0.40, 0.126]  # FACTS.md: d1, d3, d5, d7
    joints:
      - {xyz: [0, 0, 0.1575],  rpy: [0, 0, 0],                                 axis: [0, 0, 1], lower: -2.9671, upper: 2.9671}
      - {xyz: [0, 0, 0.2025],  rpy: [1.5707963267948966, 0, 3.141592653589793], axis: [0, 0, 1], lower: -2.0944, upper: 2.0944}
      - {xyz: [0, 0.2045, 0],  rpy: [1.5707963267948966, 0, 3.141592653589793], axis: [0, 0, 1], lower: -2.9671, upper: 2.9671}
      - {xyz: [0, 0, 0.2155],  rpy: [1.5707963267948966, 0, 0],                 axis: [0, 0, 1], lower: -2.0944, upper: 2.0944}
      - {xyz: [0, 0.1845, 0],  rpy: [-1.5707963267948966, 3.141592653589793, 0], axis: [0, 0, 1], lower: -2.9671, upper: 2.9671}
      - {xyz: [0, 0, 0.2155],  rpy: [1.5707963267948966, 0, 0],                 axis: [0, 0, 1], lower: -2.0944, upper: 2.0944, module_shift_mm: 60}
      - {xyz: [0, 0.081, 0],   rpy: [-1.5707963267948966, 3.141592653589793, 0], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543}
    flange: {xyz: [0, 0, 0.045], rpy: [0, 0, 0]}

  ur5:
    title: Universal Robots UR5
    dh:  # standard DH (FACTS.md): d, a, alpha
      d: [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
      a: [0, -0.425, -0.39225, 0, 0, 0]
      alpha: [1.5707963267948966, 0, 0, 1.5707963267948966, -1.5707963267948966, 0]
    joints:
      - {xyz: [0, 0, 0.089159],    rpy: [0, 0, 0],                  axis: [0, 0, 1], lower: -6.2832, upper: 6.2832}
      - {xyz: [0, 0.13585, 0],     rpy: [0, 1.5707963267948966, 0], axis: [0, 1, 0], lower: -6.2832, upper: 6.2832}
      - {xyz: [0, -0.1197, 0.425], rpy: [0, 0, 0],                  axis: [0, 1, 0], lower: -6.2832, upper: 6.2832}
      - {xyz: [0, 0, 0.39225],     rpy: [0, 1.5707963267948966, 0], axis: [0, 1, 0], lower: -6.2832, upper: 6.2832}
      - {xyz: [0, 0.093, 0],       rpy: [0, 0, 0],                  axis: [0, 0, 1], lower: -6.2832, upper: 6.2832}
      - {xyz: [0, 0, 0.09465],     rpy: [0, 0, 0],                  axis: [0, 1, 0], lower: -6.2832, upper: 6.2832}
    flange: {xyz: [0, 0.0823, 0], rpy: [0, 0, 1.5707963267948966]}
