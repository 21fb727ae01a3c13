# Two arms on a narrower base, each turned 30° outwards and tilted 15° forward.
version: 1
left: {xyz: [0.0, 0.25, 0.0], rpy: [0.0, 0.2618, 0.5236], gripper: true}
right: {xyz: [0.0, -0.25, 0.0], rpy: [0.0, 0.2618, -0.5236], gripper: true}
