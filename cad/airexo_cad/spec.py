"""Dimensions of the standard joint module and the bought parts it is sized around (mm).

The joint module is identical on every robot: nothing here depends on the target robot.
Bought-part dimensions are those of common generic parts; check yours before printing.
"""

from __future__ import annotations

import math

# Print bed the parts must fit (x, y, z) and the tessellation of the STL files.
BED_MM = (220.0, 220.0, 250.0)
STL_TOLERANCE_MM = 0.05
STL_ANGULAR_RAD = 0.25

# Joint module frame: the joint axis is +z, the limiter plane (joint origin) is z = 0,
# the pre-joint (toward the base) lies below, the post-joint above.
CASE_R = 32.0  # outer radius of the cases
WALL = 3.0
PRE_FACE_Z = -44.0  # the pre-joint's floor: incoming linkage bolts here
STOP_DISC_Z = (-8.0, 0.0)  # limiter lower layer, screwed onto the pre-joint rim
POST_FLOOR_Z = (0.5, 8.5)  # limiter upper layer = floor of the post-joint
POST_RIM_Z = 20.0  # the cap sits on the rim
POST_FACE_Z = 26.0  # top of the cap: outgoing linkage bolts here
BOSS_R = 3.5  # screw bosses inside the walls
RIM_SCREW_PCD = 57.0  # stop disc -> pre case and cap -> post case, 4 x M3
FLANGE_PCD = 40.0  # linkage flanges, 4 x M3 into heat-set inserts
FLANGE_R = 24.0

# Generic RS-485 absolute encoder, 38 mm class (12-bit, 4096 counts/rev).
ENC_R = 19.0
ENC_LEN = 28.0
ENC_SHAFT_R = 3.0
ENC_SHAFT_LEN = 20.0  # from the mounting face
ENC_BOSS_R = 6.0
ENC_BOSS_LEN = 2.0
ENC_SCREW_PCD = 32.0  # 3 x M3 on the shaft face

# Damping pivot: two metal plates with an adjustable friction interface and an 8 mm through-bore.
PIVOT_R = 12.0
PIVOT_BORE_R = 4.0
PIVOT_Z = (-3.0, 3.0)  # sits in pockets of the stop disc and the post floor
PIVOT_SCREW_PCD = 18.0  # 2 x M3 per plate, the plates' holes 90 deg apart

# Limiter: steel balls in seats on the stop disc, a tooth in the groove under the post floor.
BALL_D = 5.0
BALL_RING_R = 22.0
BALL_SEAT_STEP_DEG = 15.0  # 24 seats
GROOVE_W = 6.0
GROOVE_DEPTH = 3.0
TOOTH_W = 5.0

# Fastener hole sizes.
M3_CLEAR_R = 1.7
M3_HEAD_R = 2.9
M3_INSERT_R = 2.0  # hole for an M3 x 4 x 5 heat-set insert
M4_CLEAR_R = 2.2


def stop_half_angle_deg() -> float:
    """Angle from the tooth's centre to a ball's centre when they touch."""
    return math.degrees(math.asin((TOOTH_W / 2) / BALL_RING_R) + math.asin((BALL_D / 2) / BALL_RING_R))


# Printing (used for the filament estimate and the guide).
PLA_DENSITY_G_CM3 = 1.24
# Filament per part, as a slicer would lay it: a shell of SHELL_MM (3 perimeters / 4-5 top and bottom layers)
# over the part's surface, and INFILL of the volume inside it.
SHELL_MM = 1.0
INFILL = 0.20
PRINT_WASTE_FRACTION = 0.10  # brims, purge, failed prints
