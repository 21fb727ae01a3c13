"""Dimensions of the standard joint module, the bought parts it is sized around, and the material data
the checks use (mm, g, N, MPa unless named otherwise).

The joint module is identical on every robot: nothing here depends on the target robot. Where a figure
comes from a datasheet or a study, docs/references.md names it (the section is given next to it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Print bed the parts must fit (x, y, z) and the tessellation of the STL files.
BED_MM = (220.0, 220.0, 250.0)
STL_TOLERANCE_MM = 0.05
STL_ANGULAR_RAD = 0.25

# Joint module frame: the joint axis is +z, the limiter plane (joint origin) is z = 0,
# the pre-joint (toward the base) lies below, the post-joint above.
CASE_R = 33.5  # outer radius of the cases
WALL = 2.4  # four perimeters; the cases see under 2 MPa (loads: module bending)
PRE_FACE_Z = -44.0  # the pre-joint's floor: incoming linkage bolts here
STOP_DISC_Z = (-8.0, 0.0)  # limiter lower layer, screwed onto the pre-joint rim
POST_FLOOR_Z = (0.5, 10.0)  # limiter upper layer = floor of the post-joint (0.5 mm axial running gap)
POST_RIM_Z = 20.0  # the cap sits on the rim
POST_FACE_Z = 26.0  # top of the cap: outgoing linkage bolts here
BOSS_R = 3.5  # screw bosses inside the walls
RIM_SCREW_PCD = 58.0  # stop disc -> pre case, cap -> post case, M3 (parts.RIM_ANGLES, CAP_RIM_ANGLES)
FLANGE_PCD = 44.0  # linkage flanges, M3 into heat-set inserts (parts.FLANGE_ANGLES)
FLANGE_R = 26.0

# Encoder (docs/references.md, "Encoder"): 38 mm class single-turn RS-485 absolute encoder, 12 bit.
ENC_R = 19.0
ENC_LEN = 28.0
ENC_SHAFT_R = 3.0  # 6 mm shaft with a 0.5 mm deep flat
ENC_FLAT_DEPTH = 0.5
ENC_SHAFT_LEN = 20.0  # from the mounting face
ENC_BOSS_R = 6.0  # centring spigot, 12 mm
ENC_BOSS_LEN = 2.0
ENC_SCREW_PCD = 32.0  # 3 x M3 on the shaft face
ENC_THREAD_DEPTH = 5.0  # usable depth of its face threads
ENC_COUNTS = 4096
ENC_MASS_G = 150.0  # with its 1 m cable, as sold
ENC_CABLE_AS_SOLD_M = 1.0
ENC_CURRENT_MA = 50.0  # at 5 V
ENC_START_TORQUE_NM = 0.01  # shaft starting torque (upper bound used for the drive)

# Damping pivot: two steel plates with a friction interface and an 8 mm through-bore (docs/references.md,
# "Parts"). Lower plate z -3..-0.5, friction gap -0.5..0.5, upper plate 0.5..3; each plate tapped M3.
PIVOT_R = 15.0
PIVOT_BORE_R = 4.0
PIVOT_Z = (-3.0, 3.0)
PIVOT_PLATE_T = 2.5
PIVOT_SCREW_PCD = 24.0  # M3 tapped in each plate (parts.PIVOT_LOWER_ANGLES, PIVOT_UPPER_ANGLES)
PIVOT_MASS_G = 28.0
PIVOT_FRICTION_NM = 0.3  # holding torque the pivot is set to (its spec range, docs/references.md "Parts")

# Limiter: steel balls in seats on the stop disc, a tooth in the groove under the post floor.
BALL_D = 5.0
BALL_RING_R = 23.0
BALL_SEAT_STEP_DEG = 20.0  # 18 seats (at 15 deg the walls between seats fall under 1.2 mm)
BALL_SEAT_CLEAR = 0.2  # radial: the ball drops in however the printer rounds
GROOVE_W = 9.0
GROOVE_DEPTH = 3.0
TOOTH_W = 8.0  # the tooth is an 8 mm steel dowel pin (ISO 8734 8 x 14) pressed into the post floor
PIN_LEN = 14.0
PIN_EMBED = PIN_LEN - GROOVE_DEPTH  # the rest stands in the groove; the PLA round the embedded length bears
# the stop's load (11 mm keeps the UR5's shoulder stop, the worst, at a quarter of PLA's bearing strength)

# Fastener hole sizes.
M3_CLEAR_R = 1.7
M3_HEAD_R = 2.9  # socket head 5.5 mm + clearance
M3_HEAD_H = 3.0  # socket head cap screw (ISO 4762)
M3_BUTTON_H = 1.65  # button head (ISO 7380)
M3_INSERT_R = 2.0  # hole for an M3 x 4 x 5 heat-set insert
M3_WASHER_R = 3.5  # ISO 7089 M3: 7 mm, 0.5 mm thick
M3_WASHER_T = 0.5
M3_INSERT_LEN = 4.0
M3_NUT_AF = 5.5
M3_NUT_H = 2.4
M4_CLEAR_R = 2.2
SCREW_LENGTHS = (4, 5, 6, 8, 10, 12, 16, 20, 25)  # stock M3 lengths the model picks from
MIN_ENGAGEMENT = {"insert": 3.0, "tapped steel": 2.0, "nut": 1.8, "encoder": 2.5}
SCREW_TIP_MARGIN = 0.3  # a screw stops at least this short of its hole's bottom


def stop_half_angle_deg() -> float:
    """Angle from the tooth's centre to a ball's centre when they touch."""
    return math.degrees(math.asin((TOOTH_W / 2) / BALL_RING_R) + math.asin((BALL_D / 2) / BALL_RING_R))


# -- material (docs/references.md, "PLA strength") ------------------------------------------------------
PLA_DENSITY_G_CM3 = 1.24
PLA_STRENGTH_ALONG_MPA = 33.0  # tensile, loaded along the layers (printed flat)
PLA_STRENGTH_ACROSS_MPA = 16.0  # tensile, loaded across the layers (printed upright)
PLA_COMPRESSIVE_MPA = 60.0  # bearing under screw heads and washers
PLA_SHEAR_MODULUS_MPA = 1200.0  # torsional stiffness of printed PLA (E ~ 3.2 GPa, nu ~ 0.35)
STRESS_RATIO_LIMIT = 0.33  # worst stress / strength: a third, at the two decimals it is stated with
PLA_FRICTION = 0.3  # PLA on PLA / on steel, dry (lower bound)
M3_PRELOAD_IN_PLA_N = 300.0  # what an M3 keeps in a heat-set insert after PLA creep (lower bound)
INSERT_PULLOUT_N = 900.0  # M3 heat-set insert in PLA (docs/references.md, "Parts")
M3_STRESS_AREA_MM2 = 5.03
M3_PROOF_MPA = 580.0  # property class 8.8
STEEL_BALL_SHEAR_N = 2000.0  # far above what a PLA tooth carries; the tooth is the weak part
G = 9.81


@dataclass(frozen=True)
class PrintProfile:
    """How a part is sliced: the checks (mass, strength) use the same settings the guide prints."""

    name: str
    layer_mm: float
    perimeters: int
    top_bottom_layers: int
    infill: float
    pattern: str = "gyroid"
    line_mm: float = 0.45

    @property
    def shell_mm(self) -> float:
        return self.perimeters * self.line_mm

    @property
    def skin_mm(self) -> float:
        """Solid plastic under a part's surface: its perimeters or its top and bottom layers, the thicker."""
        return max(self.shell_mm, self.top_bottom_layers * self.layer_mm)


PROFILES = {
    "module": PrintProfile("module", 0.2, 3, 4, 0.20),
    # the module's face plates (pre case floor, cap): the flange screws bend them, and a plate's strength is
    # in its skins, so these print with 1.6 mm of them top and bottom
    "face": PrintProfile("face", 0.2, 3, 8, 0.20),
    # linkages: the perimeters carry the load as a tube; a wider rod with fewer perimeters and little infill
    # is lighter for the same bending strength (loads.rod_radius sizes each rod for its own profile)
    "structural": PrintProfile("structural", 0.2, 4, 9, 0.10),
    "light": PrintProfile("light", 0.24, 3, 4, 0.15),  # camera mount
    "base": PrintProfile("base", 0.24, 3, 4, 0.15),
}
PRINT_WASTE_FRACTION = 0.10  # brims, purge, failed prints
NOZZLE_MM = 0.4
MIN_WALL_MM = 3 * NOZZLE_MM  # three perimeters
MIN_SLIDING_CLEARANCE_MM = 0.2

# Bought parts' masses (g) for the load case.
BOUGHT_MASS_G = {
    "encoder": ENC_MASS_G,
    "damping_pivot": PIVOT_MASS_G,
    "insert_m3": 0.35,
    "nut_m3": 0.5,
    "steel_ball_5mm": 0.51,
    "washer_m3": 0.12,
    "dowel_pin_8x14": 5.5,  # steel, 8 mm x 14 mm
}
CABLE_G_PER_M = 20.0  # 4-core 24 AWG harness cable
ENC_CABLE_G_PER_M = 30.0  # the encoder's own shielded cable


def screw_mass_g(length_mm: float) -> float:
    """Steel M3 socket head cap screw: head ~0.45 g plus ~0.055 g per mm of shank."""
    return 0.45 + 0.055 * length_mm


def encoder_body_mass_g(pigtail_m: float) -> float:
    """The encoder once its cable is cut to a pigtail (the harness replaces the rest)."""
    return ENC_MASS_G - (ENC_CABLE_AS_SOLD_M - pigtail_m) * ENC_CABLE_G_PER_M


ENC_PIGTAIL_M = 0.15
