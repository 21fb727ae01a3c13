# The arm models: the one table that the host's robot URDFs/SRDFs (robots/generate.py), the
# exoskeleton CAD (airexo_host/cad/) and every list of model names (command-line choices, make
# variables) are made from. Adding a model is one entry here (then `python -m airexo_host.robots.generate`).
#
# Convention, for every model: URDF joint origins. Each joint's origin is xyz (m) and rpy (rad, URDF's
# R = Rz(yaw) Ry(pitch) Rx(roll)) relative to the previous joint's frame (joint 1: the arm's base), its
# axis in its own frame, its hard limits (rad), velocity (rad/s) and effort (N m); `flange` is fixed to
# the last joint's frame. Angles may be written `pi`, `-pi/2`, `2pi` or `170deg`.
# Published tables in other conventions (DH) are not repeated here: tests/robot/test_models.py
# re-derives these origins from them (docs/references.md, "Robot kinematics").
#
# rizon4: Flexiv's vendor URDF.  panda: Franka's modified-DH table written as URDF origins
# (xyz = (a, -sin(alpha) d, cos(alpha) d), rpy = (alpha, 0, 0)).  ur5: Universal Robots' ur_description
# URDF, with the base turned by pi about z (joint 1's rpy) so that the base frame is the controller's
# (the DH table's) and the flange is tool0.  iiwa14: KUKA's datasheet link lengths
# (d1 = 0.36 = 0.1575 + 0.2025, d3 = 0.42, d5 = 0.40, d7 = 0.126 m), the joints' axes alternating z / y.
#
# Collision geometry: `capsules` per link (fitted to the vendor's meshes by robots/fit_meshes.py), or
# `capsule_radii`: one capsule per link from its origin to the next joint.
# module_shift_mm (exoskeleton only): slides that joint's module along its own axis toward the parent
# (negative: away from it; kinematically neutral), where two joints are closer than two module cases
# (Panda 1/2, 3/4 and 5/6 coincide; iiwa 7 sits 81 mm off joint 6's axis, so joint 6's flange must clear
# joint 7's case; UR5 joint 2's case sits too close to joint 1's for the rod and the flange screws between
# them; in its wrist joint 4's module sits 6 mm up its axis and joint 6's 6 mm down its, which keeps links 4
# and 5 out of the cases of joints 5 and 6).
# calibration: the pose the exoskeleton is calibrated in (the robot's q_c of the paper's Eq. 1) and that
# the CAD's reach check uses; fully stretched (zero) puts the handles out of most wearers' reach at 80 %.
# exo_scale (exoskeleton only, default 0.8, the paper's 80 %): the exoskeleton's size relative to the robot.
# The UR5 is built at 1.0: at 80 % its wrist joints (4, 5, 6) sit 74-76 mm apart, too close for two 67 mm
# module cases and a rod between them; at 1.0 the handles are still in every preset wearer's reach (the
# CAD's reach check).
# aliases: old names still accepted, with a deprecation note, for one release.

version: 1
models:
  rizon4:
    title: Flexiv Rizon 4
    description: Flexiv Rizon 4 (7 DoF), kinematics from the vendor URDF
    joints:  # xyz (m), rpy (rad), axis, lower/upper (rad), velocity (rad/s), effort (N m)
      - {xyz: [0, 0, 0.155], rpy: [0, 0, -pi], axis: [0, 0, 1], lower: -2.8798, upper: 2.8798, velocity: 2.0944, effort: 123}
      - {xyz: [0, 0.03, 0.21], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -2.3562, upper: 2.3562, velocity: 2.0944, effort: 123}
      - {xyz: [0, 0.035, 0.205], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543, velocity: 2.4435, effort: 64}
      - {xyz: [-0.02, -0.03, 0.19], rpy: [0, 0, -pi], axis: [0, 1, 0], lower: -1.9548, upper: 2.7751, velocity: 2.4435, effort: 64}
      - {xyz: [-0.02, 0.025, 0.195], rpy: [0, 0, -pi], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543, velocity: 4.8869, effort: 39}
      - {xyz: [0, 0.03, 0.19], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -1.4835, upper: 4.6251, velocity: 4.8869, effort: 39}
      - {xyz: [-0.015, 0.073, 0.11], rpy: [0, -pi/2, 0], axis: [0, 0, 1], lower: -3.0543, upper: 3.0543, velocity: 4.8869, effort: 39}
    flange: {xyz: [0, 0, 0.081], rpy: [0, 0, -pi]}
    home: [0, 0, 0, 0, 0, 0, 0]
    calibration: [0deg, -60deg, 10deg, 85deg, 15deg, -20deg, 0deg]  # arms forward, elbows bent: the handles in the wearer's reach
    capsule_radii: [0.09, 0.075, 0.07, 0.065, 0.06, 0.055, 0.055, 0.05]  # link0..link7: one capsule from each link's origin to the next joint
  panda:
    title: Franka Emika Panda
    description: Franka Emika Panda (7 DoF), modified DH from the vendor documentation
    joints:  # xyz (m), rpy (rad), axis, lower/upper (rad), velocity (rad/s), effort (N m)
      - {xyz: [0, 0, 0.333], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, velocity: 2.175, effort: 87, module_shift_mm: 110}
      - {xyz: [0, 0, 0], rpy: [-pi/2, 0, 0], axis: [0, 0, 1], lower: -1.7628, upper: 1.7628, velocity: 2.175, effort: 87}
      - {xyz: [0, -0.316, 0], rpy: [pi/2, 0, 0], axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, velocity: 2.175, effort: 87, module_shift_mm: 62}
      - {xyz: [0.0825, 0, 0], rpy: [pi/2, 0, 0], axis: [0, 0, 1], lower: -3.0718, upper: -0.0698, velocity: 2.175, effort: 87}
      - {xyz: [-0.0825, 0.384, 0], rpy: [-pi/2, 0, 0], axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, velocity: 2.61, effort: 12, module_shift_mm: 110}
      - {xyz: [0, 0, 0], rpy: [pi/2, 0, 0], axis: [0, 0, 1], lower: -0.0175, upper: 3.7525, velocity: 2.61, effort: 12}
      - {xyz: [0.088, 0, 0], rpy: [pi/2, 0, 0], axis: [0, 0, 1], lower: -2.8973, upper: 2.8973, velocity: 2.61, effort: 12}
    flange: {xyz: [0, 0, 0.107], rpy: [0, 0, 0]}
    home: [0, -0.785, 0, -2.356, 0, 1.571, 0.785]
    calibration: [35deg, 80deg, -25deg, -65deg, -15deg, 35deg, 25deg]  # arms forward, elbows bent: the handles in the wearer's reach
    capsules:  # per link: [p0, p1, radius] in the link's frame (m), fitted to the vendor's meshes
      0: [[[-0.03, -0.0013, 0.0659], [-0.0586, -0.0011, 0.0522], 0.1257]]
      1: [[[0.0181, -0.1049, 0.0237], [-0.0158, -0.1083, 0.0193], 0.0605], [[0.003, -0.038, -0.0138], [-0.0015, 0.0137, -0.1529], 0.0934]]
      2: [[[-0.0012, -0.1378, -0.0117], [-0.0046, -0.014, -0.0019], 0.0924], [[0.0006, 0.021, 0.1004], [0.0186, 0.0501, 0.0519], 0.0681]]
      3: [[[0.0708, 0.0559, -0.0042], [-0.0079, -0.0054, -0.0639], 0.0924]]
      4: [[[-0.0116, 0.0053, 0.0569], [-0.0914, 0.067, -0.004], 0.0933]]
      5: [[[0.0004, 0.0911, -0.0125], [-0.0018, -0.0034, -0.2153], 0.1016]]
      6: [[[-0.009, -0.0103, 0.0277], [0.0413, -0.0421, 0.0364], 0.0742], [[0.097, 0.0663, -0.0009], [0.1223, -0.028, -0.0108], 0.0619]]
      7: [[[-0.0058, -0.0061, 0.0817], [0.0301, 0.0305, 0.0835], 0.0583]]
  ur5:
    title: Universal Robots UR5
    description: Universal Robots UR5 (6 DoF), the vendor URDF in the controller's base frame
    joints:  # xyz (m), rpy (rad), axis, lower/upper (rad), velocity (rad/s), effort (N m)
      - {xyz: [0, 0, 0.089159], rpy: [0, 0, pi], axis: [0, 0, 1], lower: -2pi, upper: 2pi, velocity: 3.15, effort: 150}
      - {xyz: [0, 0.13585, 0], rpy: [0, pi/2, 0], axis: [0, 1, 0], lower: -2pi, upper: 2pi, velocity: 3.15, effort: 150, module_shift_mm: -22}
      - {xyz: [0, -0.1197, 0.425], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -2pi, upper: 2pi, velocity: 3.15, effort: 150}
      - {xyz: [0, 0, 0.39225], rpy: [0, pi/2, 0], axis: [0, 1, 0], lower: -2pi, upper: 2pi, velocity: 3.2, effort: 28, module_shift_mm: 6}
      - {xyz: [0, 0.093, 0], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -2pi, upper: 2pi, velocity: 3.2, effort: 28}
      - {xyz: [0, 0, 0.09465], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -2pi, upper: 2pi, velocity: 3.2, effort: 28, module_shift_mm: -6}
    flange: {xyz: [0, 0.0823, 0], rpy: [-pi/2, 0, 0]}
    home: [0, -pi/2, 0, -pi/2, 0, 0]
    exo_scale: 1.0  # the wrist's modules need the room (see above)
    calibration: [175deg, 0deg, -100deg, -110deg, 65deg, 85deg]  # upper arms level, elbows bent: the handles in reach, the two wrists apart
    capsules:  # per link: [p0, p1, radius] in the link's frame (m), fitted to the vendor's meshes
      0: [[[0.0011, 0.0358, 0.0064], [0.0003, 0.0007, 0.0066], 0.08]]
      1: [[[-0.0011, 0.0131, 0.0242], [-0.0018, 0.0118, -0.0218], 0.088]]
      2: [[[0.0004, 0.0159, 0.0004], [-0.0003, 0.0161, 0.4247], 0.1056]]
      3: [[[0.0015, 0.001, 0.2879], [-0.0009, 0.0148, 0.0013], 0.0771], [[0.0011, 0.0322, 0.3903], [-0.0006, -0.0413, 0.3867], 0.0482]]
      4: [[[0.0002, 0.0824, 0.0258], [-0.0003, 0.0871, -0.0356], 0.0577]]
      5: [[[0.0009, 0.024, 0.0822], [-0.0003, -0.0339, 0.0886], 0.0603]]
      6: [[[-0.0002, 0.0721, 0.0056], [-0.0002, 0.0726, 0.001], 0.0512]]
  iiwa14:
    title: KUKA LBR iiwa 14 R820
    description: KUKA LBR iiwa 14 R820 (7 DoF), link lengths from the vendor datasheet
    aliases: [iiwa]
    joints:  # xyz (m), rpy (rad), axis, lower/upper (rad), velocity (rad/s), effort (N m)
      - {xyz: [0, 0, 0.1575], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -170deg, upper: 170deg, velocity: 1.4835, effort: 320}
      - {xyz: [0, 0, 0.2025], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -120deg, upper: 120deg, velocity: 1.4835, effort: 320}
      - {xyz: [0, 0, 0.2045], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -170deg, upper: 170deg, velocity: 1.7453, effort: 176}
      - {xyz: [0, 0, 0.2155], rpy: [0, 0, 0], axis: [0, -1, 0], lower: -120deg, upper: 120deg, velocity: 1.309, effort: 176}
      - {xyz: [0, 0, 0.1845], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -170deg, upper: 170deg, velocity: 2.2689, effort: 110}
      - {xyz: [0, 0, 0.2155], rpy: [0, 0, 0], axis: [0, 1, 0], lower: -120deg, upper: 120deg, velocity: 2.3562, effort: 40, module_shift_mm: 66}
      - {xyz: [0, 0, 0.081], rpy: [0, 0, 0], axis: [0, 0, 1], lower: -175deg, upper: 175deg, velocity: 2.3562, effort: 40}
    flange: {xyz: [0, 0, 0.045], rpy: [0, 0, 0]}
    home: [0, 0, 0, 0, 0, 0, 0]
    calibration: [5deg, 75deg, 5deg, -70deg, -10deg, 105deg, 5deg]  # arms forward, elbows bent: the handles in the wearer's reach
    capsule_radii: [0.1, 0.08, 0.08, 0.075, 0.07, 0.065, 0.06, 0.05]  # link0..link7: one capsule from each link's origin to the next joint
