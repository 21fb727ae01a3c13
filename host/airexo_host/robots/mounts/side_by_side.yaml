# The default: the paper's setup (Fig. 10), two arms side by side on one base, upright, facing +x,
# 0.7 m apart. Copy and edit for another setup: xyz in m, rpy in rad, in the base frame.
version: 1
left: {xyz: [0.0, 0.35, 0.0], rpy: [0.0, 0.0, 0.0], gripper: true}
right: {xyz: [0.0, -0.35, 0.0], rpy: [0.0, 0.0, 0.0], gripper: true}
