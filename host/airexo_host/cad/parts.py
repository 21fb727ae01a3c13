"""Printed parts (build123d solids, mm) and the bought hardware each one takes.

Every hole that takes a fastener is cut in the same loop that records the fastener, so the bill of
materials counts exactly what the model has holes for.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from build123d import Face, Plane, Solid, Vector, Wire

from . import spec as S


@dataclass(frozen=True)
class Screw:
    """One fastener as the model places it, in its part's frame: the checks measure it against the solids."""

    item: str  # bill-of-materials item (its length is in the name)
    length: float  # mm under the head
    head: tuple[float, float, float]  # where the head seats
    direction: tuple[float, float, float]  # unit vector along the shank, away from the head
    receiver: str  # "insert", "tapped steel", "nut" or "encoder": what the thread bites into
    engage_start: float  # from the head seat to where the thread starts (clamped thickness)
    hole_end: float  # from the head seat to the bottom of the receiving hole (or the receiver's far face)
    where: str

    @property
    def engagement(self) -> float:
        return self.length - self.engage_start


@dataclass(frozen=True)
class Fit:
    """A clearance between two parts; `kind` says whether the printer must hold it (sliding)."""

    name: str
    kind: str  # "sliding", "locating", "clamp", "reamed"
    radial_mm: float


@dataclass(frozen=True)
class Mate:
    """Two parts bolted together: the features (angle deg, radius mm, kind) each side has on the interface.
    It fits one way when only a zero rotation brings every feature of one side onto one of the other."""

    name: str
    a: tuple[tuple[float, float, str], ...]
    b: tuple[tuple[float, float, str], ...]
    mirror_symmetric: bool = False  # also mated by the mirrored right-arm part


def pick_screw(engage_start: float, hole_end: float, receiver: str, where: str) -> int:
    """The longest stock M3 length that stops short of the hole's bottom and still bites enough."""
    need = S.MIN_ENGAGEMENT[receiver]
    fits = [
        n for n in S.SCREW_LENGTHS if n <= hole_end - S.SCREW_TIP_MARGIN + 1e-9 and n - engage_start >= need
    ]
    if not fits:
        raise RuntimeError(
            f"{where}: no M3 length fits (clamped {engage_start} mm, hole ends at {hole_end} mm, "
            f"{need} mm engagement needed in the {receiver})"
        )
    return max(fits)


@dataclass
class PartModel:
    name: str
    solid: Solid
    hardware: Counter = field(default_factory=Counter)  # bom item -> count, per printed copy
    role: str = ""  # which assembly step it belongs to (for the BOM's "used in" column)
    screws: list[Screw] = field(default_factory=list)
    fits: list[Fit] = field(default_factory=list)
    profile: str = "module"  # spec.PROFILES key: how it is sliced
    print_rot: np.ndarray | None = None  # rotation into its print orientation (None: as modelled)
    supports: str = ""  # where it needs supports, "" when none


def add_screw(
    pm_screws: list[Screw],
    hw: Counter,
    head: Sequence[float],
    direction: Sequence[float],
    engage_start: float,
    hole_end: float,
    receiver: str,
    where: str,
    kind: str = "screw",
) -> Screw:
    """Record a screw whose length the model picks from the hole it goes into."""
    n = pick_screw(engage_start, hole_end, receiver, where)
    item = f"{kind}_m3x{n}"
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    sc = Screw(
        item,
        float(n),
        tuple(float(v) for v in head),
        tuple(float(v) for v in d),
        receiver,
        engage_start,
        hole_end,
        where,
    )
    pm_screws.append(sc)
    hw[item] += 1
    return sc


# -- small geometry helpers ---------------------------------------------------------------------------------


def _vec(p: Sequence[float]) -> Vector:
    return Vector(float(p[0]), float(p[1]), float(p[2]))


def cyl(r: float, z0: float, z1: float, x: float = 0.0, y: float = 0.0) -> Solid:
    """A cylinder along z from z0 to z1."""
    return Solid.make_cylinder(r, z1 - z0, Plane(origin=(x, y, z0)))


def cyl_between(a: Sequence[float], b: Sequence[float], r: float) -> Solid:
    a_, b_ = np.asarray(a, float), np.asarray(b, float)
    d = b_ - a_
    n = float(np.linalg.norm(d))
    return Solid.make_cylinder(r, n, Plane(origin=_vec(a_), z_dir=_vec(d / n)))


def disc(
    r: float,
    centre: Sequence[float],
    normal: Sequence[float],
    thickness: float,
    x_dir: Sequence[float] | None = None,
) -> Solid:
    plane = Plane(origin=_vec(centre), z_dir=_vec(normal), x_dir=None if x_dir is None else _vec(x_dir))
    return Solid.make_cylinder(r, thickness, plane)


def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> Solid:
    return Solid.make_box(x1 - x0, y1 - y0, z1 - z0, Plane(origin=(x0, y0, z0)))


def polar(r: float, deg: float) -> tuple[float, float]:
    return r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg))


def prism(points_xy: Sequence[tuple[float, float]], z0: float, z1: float) -> Solid:
    """A straight prism over a closed polygon in the xy plane."""
    wire = Wire.make_polygon([Vector(x, y, z0) for x, y in points_xy], close=True)
    return Solid.extrude(Face(wire), Vector(0, 0, z1 - z0))


def hexagon_prism(across_flats: float, z0: float, z1: float) -> Solid:
    r = across_flats / math.sqrt(3)  # circumradius
    return prism([polar(r, 30 + 60 * k) for k in range(6)], z0, z1)


def fuse_all(solids: Iterable[Solid]) -> Solid:
    items = list(solids)
    out = items[0]
    if len(items) > 1:
        out = out.fuse(*items[1:]).clean()
    return out


def cut_all(base: Solid, tools: Iterable[Solid]) -> Solid:
    tools = list(tools)
    return base.cut(*tools).clean() if tools else base


def single_solid(shape, name: str) -> Solid:
    solids = shape.solids()
    if len(solids) != 1:
        raise RuntimeError(f"{name}: the model came out as {len(solids)} separate solids, expected 1")
    return solids[0]


# -- the standard joint module (identical on every robot) ------------------------------------------------

# Bolt patterns. Each fits one way only (no rotation but 0 maps it onto itself), so a part mounted one hole
# over cannot happen; the linkage flange pattern is also symmetric about the xz plane, so the mirrored
# linkages of the right arm meet the inserts of its (unmirrored) modules. Rim screws sit halfway between
# two ball seats (seats every 20 deg), the encoder's 3 screws too.
RIM_ANGLES = (50.0, 130.0, 210.0, 270.0, 330.0)  # stop disc -> pre case, cap -> post case
# linkage flanges, gripper, base mounts (0 deg: the notch); six, spaced unevenly so that they line up only at
# 0 deg, and symmetric about it so that a mirrored (right arm) part fits the same module
FLANGE_ANGLES = (30.0, 100.0, 150.0, 210.0, 260.0, 330.0)
# cap -> post case: a rim screw beside each flange insert, so the pull of the outgoing linkage goes straight
# out to a screw instead of across the cap to a lifted rim
CAP_RIM_ANGLES = FLANGE_ANGLES
ENC_ANGLES = (10.0, 130.0, 250.0)  # the encoder's own 3 x 120 deg; its cable exit (CABLE_SLOT_DEG) keys it
PIVOT_LOWER_ANGLES = (40.0, 100.0, 220.0, 340.0)  # 30 deg from the encoder's screws
PIVOT_UPPER_ANGLES = (0.0, 72.0, 216.0, 288.0)
HUB_ANGLES = (252.0, 324.0)  # drive hub flange -> post floor, between two pivot screws, away from its ear
CABLE_SLOT_DEG = 180.0
SLOT_W = 12.0
TICK_ANGLES = tuple(60.0 * k for k in range(1, 6))  # every third seat, counted from the 0 deg notch
NOTCH_R = 1.2  # moulded 0 deg mark on every part of the module, lined up at assembly
TICK_R = 0.6

# Drive hub: a clamp on the encoder's D-shaft, bolted flat onto the post floor (no clearance anywhere in
# the path from the post-joint to the shaft: the backlash check computes what is left).
HUB_FLANGE_R = 13.0
HUB_FLANGE_T = 2.5
HUB_R = 7.0
HUB_TOP = S.POST_RIM_Z - 0.5
SHAFT_CLEAR = 0.8  # radial, the encoder shaft through the post floor
HUB_BORE_CLEAR = 0.1  # radial; the clamp closes it
HUB_SLIT = 1.2
HUB_SCREW_R = 10.0  # the heads sit on the flange, clear of the hub's body
EAR_Y = (4.0, 13.0)
EAR_W = 5.0
CLAMP_Y = 8.3
# The pre case's floor rises to 1 mm below the encoder: the incoming flange's inserts pull on it, and it
# carries them to the case wall as a plate (checks.stresses: the module's faces).
PRE_FLOOR_T = S.STOP_DISC_Z[0] - S.ENC_LEN - 1.0 - S.PRE_FACE_Z
FACE_INSERT_DEPTH = S.M3_INSERT_LEN + 0.5  # flange inserts in both module faces (1.5 mm of cap under them)


def _notch(z0: float, z1: float, deg: float = 0.0, r: float = NOTCH_R) -> Solid:
    return cyl(r, z0, z1, *polar(S.CASE_R, deg))


def joint_pre_case() -> PartModel:
    """Cup below the limiter: carries the stop disc (and through it the encoder) and the incoming link."""
    z_floor, z_rim = S.PRE_FACE_Z, S.STOP_DISC_Z[0]
    hw: Counter = Counter()
    body = cyl(S.CASE_R, z_floor, z_rim)
    inner_r = S.CASE_R - S.WALL
    cavity = cyl(inner_r, z_floor + PRE_FLOOR_T, z_rim + 1)
    r_rim = S.RIM_SCREW_PCD / 2
    bosses = [cyl(S.BOSS_R, z_floor + 2, z_rim, *polar(r_rim, a)) for a in RIM_ANGLES]
    cup = cut_all(body, [cavity]).fuse(*bosses).clean()
    holes = []
    for a in RIM_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, z_rim - 6, z_rim + 1, *polar(r_rim, a)))
        hw["insert_m3"] += 1
    for a in FLANGE_ANGLES:
        holes.append(
            cyl(S.M3_INSERT_R, z_floor - 1, z_floor + FACE_INSERT_DEPTH, *polar(S.FLANGE_PCD / 2, a))
        )
        hw["insert_m3"] += 1
    # floor window: lighter, and a second cable route
    holes.append(cyl(12.0, z_floor - 1, z_floor + PRE_FLOOR_T + 1))
    # Cable exit, open to the rim: the encoder's side-exit cable drops in from above before the disc.
    cx, cy = polar(S.CASE_R - S.WALL / 2, CABLE_SLOT_DEG)
    holes.append(box(cx - 6, cx + 6, cy - SLOT_W / 2, cy + SLOT_W / 2, -32.0, z_rim + 1))
    holes.append(_notch(z_rim - 6, z_rim + 1))
    solid = single_solid(cut_all(cup, holes), "joint_pre_case")
    return PartModel("joint_pre_case", solid, hw, "joint module", profile="face")


def limiter_stop_disc() -> PartModel:
    """Lower limiter layer: holds the encoder face, the pivot's lower plate and the steel-ball seats."""
    z0, z1 = S.STOP_DISC_Z
    hw: Counter = Counter()
    sc: list[Screw] = []
    # The encoder's 12 mm spigot: printed 0.15 mm under and reamed to 12 mm, so the body sits without play.
    holes = [cyl(S.ENC_BOSS_R - 0.15, z0 - 1, z1 + 1), cyl(S.PIVOT_R + 0.3, S.PIVOT_Z[0], z1 + 1)]
    r = S.PIVOT_SCREW_PCD / 2
    cb_top = z0 + S.M3_HEAD_H + S.M3_WASHER_T  # socket head on a washer, flush with the underside
    for a in PIVOT_LOWER_ANGLES:  # from below into the pivot's tapped lower plate
        x, y = polar(r, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1, x, y), cyl(S.M3_WASHER_R + 0.2, z0 - 1, cb_top, x, y)]
        seat = z0 + S.M3_HEAD_H
        clamp = S.PIVOT_Z[0] - seat
        add_screw(
            sc,
            hw,
            (x, y, seat),
            (0, 0, 1),
            clamp,
            clamp + S.PIVOT_PLATE_T,
            "tapped steel",
            "stop disc -> pivot lower plate",
        )
        hw["washer_m3"] += 1
    enc_seat = S.PIVOT_Z[0] - S.M3_HEAD_H  # heads sunk under the pivot's pocket (screwed in first)
    for a in ENC_ANGLES:  # from above into the encoder's face
        x, y = polar(S.ENC_SCREW_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, enc_seat, z1 + 1, x, y)]
        clamp = enc_seat - z0
        add_screw(
            sc,
            hw,
            (x, y, enc_seat),
            (0, 0, -1),
            clamp,
            clamp + S.ENC_THREAD_DEPTH,
            "encoder",
            "stop disc -> encoder face",
        )
    for a in RIM_ANGLES:  # into the pre-joint's inserts
        x, y = polar(S.RIM_SCREW_PCD / 2, a)
        top = z1 - S.M3_HEAD_H
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, top, z1 + 1, x, y)]
        clamp = top - z0
        add_screw(sc, hw, (x, y, top), (0, 0, -1), clamp, clamp + 6.0, "insert", "stop disc -> pre case rim")
    seat_r = S.BALL_D / 2 + S.BALL_SEAT_CLEAR
    for k in range(round(360 / S.BALL_SEAT_STEP_DEG)):
        x, y = polar(S.BALL_RING_R, k * S.BALL_SEAT_STEP_DEG)
        holes.append(cyl(seat_r, z1 - S.BALL_D / 2 - S.BALL_SEAT_CLEAR, z1 + 1, x, y))
    # Underside relief outside the encoder's face and its sunk screw heads, below the ball seats.
    holes.append(cut_all(cyl(S.BALL_RING_R + 2.6, z0 - 1, z0 + 3), [cyl(S.ENC_R + 1.2, z0 - 2, z0 + 4)]))
    holes.append(_notch(z0 - 1, z1 + 1))  # 0 deg: the seats are counted from here
    holes += [_notch(z1 - 1, z1 + 1, a, TICK_R) for a in TICK_ANGLES]
    solid = cut_all(cyl(S.CASE_R, z0, z1), holes)
    fits = [
        Fit("ball in its seat", "locating", S.BALL_SEAT_CLEAR),
        Fit("pivot lower plate in its pocket", "locating", 0.3),
        Fit("encoder spigot in the stop disc (reamed to 12 mm)", "reamed", 0.0),
        Fit("stop disc under the turning post floor (axial)", "sliding", S.POST_FLOOR_Z[0] - z1),
    ]
    return PartModel("limiter_stop_disc", single_solid(solid, "limiter_stop_disc"), hw, "limiter", sc, fits)


def joint_post_case() -> PartModel:
    """Cup above the limiter; its floor is the limiter's upper layer (groove + tooth), bolted to the pivot."""
    f0, f1 = S.POST_FLOOR_Z
    hw: Counter = Counter()
    sc: list[Screw] = []
    body = cyl(S.CASE_R, f0, S.POST_RIM_Z)
    cavity = cyl(S.CASE_R - S.WALL, f1, S.POST_RIM_Z + 1)
    r_rim = S.RIM_SCREW_PCD / 2
    bosses = [cyl(S.BOSS_R, f1 - 1, S.POST_RIM_Z, *polar(r_rim, a)) for a in CAP_RIM_ANGLES]
    pin_top = f0 + S.GROOVE_DEPTH + S.PIN_EMBED + S.MIN_WALL_MM  # the tooth's boss rises into the cup
    bosses.append(cyl(S.TOOTH_W / 2 + 2.5, f1 - 1, pin_top, S.BALL_RING_R, 0.0))
    cup = cut_all(body, [cavity]).fuse(*bosses).clean()
    # Groove for the balls; the tooth at 0 deg (the joint's zero) is a pin standing in it.
    ring = cut_all(
        cyl(S.BALL_RING_R + S.GROOVE_W / 2, f0 - 1, f0 + S.GROOVE_DEPTH),
        [cyl(S.BALL_RING_R - S.GROOVE_W / 2, f0 - 2, f0 + S.GROOVE_DEPTH + 1)],
    )
    holes = [
        ring,
        cyl(S.PIVOT_R + 0.3, f0 - 1, S.PIVOT_Z[1]),  # pivot upper plate recess
        cyl(S.ENC_SHAFT_R + SHAFT_CLEAR, f0 - 1, f1 + 1),  # encoder shaft passes through
    ]
    seat = S.PIVOT_Z[1] + 3.8  # button head (ISO 7380) on a washer, below the hub flange
    for a in PIVOT_UPPER_ANGLES:  # from inside the cup into the pivot's tapped upper plate
        x, y = polar(S.PIVOT_SCREW_PCD / 2, a)
        holes += [
            cyl(S.M3_CLEAR_R, f0 - 1, f1 + 1, x, y),
            cyl(S.M3_WASHER_R + 0.2, seat - S.M3_WASHER_T, f1 + 1, x, y),
        ]
        clamp = seat - S.PIVOT_Z[1]
        add_screw(
            sc,
            hw,
            (x, y, seat),
            (0, 0, -1),
            clamp,
            clamp + S.PIVOT_PLATE_T,
            "tapped steel",
            "post floor -> pivot upper plate",
            kind="button",
        )
        hw["washer_m3"] += 1
    # The tooth: a steel dowel pin pressed into the groove's ceiling at 0 deg (the joint's zero).
    holes.append(
        cyl(
            S.TOOTH_W / 2 - 0.05,
            f0 + S.GROOVE_DEPTH - 0.5,
            f0 + S.GROOVE_DEPTH + S.PIN_EMBED,
            S.BALL_RING_R,
            0.0,
        )
    )
    hw["dowel_pin_8x14"] += 1
    insert_depth = S.M3_INSERT_LEN + 0.3
    for a in HUB_ANGLES:  # inserts for the drive hub's flange screws
        holes.append(cyl(S.M3_INSERT_R, f1 - insert_depth, f1 + 1, *polar(HUB_SCREW_R, a)))
        hw["insert_m3"] += 1
    for a in CAP_RIM_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, S.POST_RIM_Z - 6, S.POST_RIM_Z + 1, *polar(r_rim, a)))
        hw["insert_m3"] += 1
    holes.append(_notch(S.POST_RIM_Z - 6, S.POST_RIM_Z + 1))
    fits = [
        Fit("ball in the groove (radial, each side)", "sliding", S.GROOVE_W / 2 - S.BALL_D / 2),
        Fit("encoder shaft through the post floor", "sliding", SHAFT_CLEAR),
        Fit("pivot upper plate in its recess", "locating", 0.3),
    ]
    return PartModel(
        "joint_post_case", single_solid(cut_all(cup, holes), "joint_post_case"), hw, "joint module", sc, fits
    )


def limiter_drive_hub() -> PartModel:
    """Clamps the encoder's D-shaft (split bore, one M3 across the slit) and is bolted flat onto the post
    floor by two M3: friction locks both joints, so the post-joint turns the shaft without free play."""
    f1 = S.POST_FLOOR_Z[1]
    z_c = f1 + HUB_FLANGE_T  # the clamp section starts above the flange
    hw: Counter = Counter()
    sc: list[Screw] = []
    flange = cyl(HUB_FLANGE_R, f1, z_c)
    body = cyl(HUB_R, z_c, HUB_TOP)
    ear = box(-EAR_W, EAR_W, EAR_Y[0], EAR_Y[1], z_c, HUB_TOP)  # the clamp ear, on +y (the flat is on +x)
    solid = fuse_all([flange, body, ear])
    bore_r = S.ENC_SHAFT_R + HUB_BORE_CLEAR
    flat_x = S.ENC_SHAFT_R - S.ENC_FLAT_DEPTH + HUB_BORE_CLEAR
    bore = cyl(bore_r, f1 - 1, HUB_TOP + 1).cut(box(flat_x, bore_r + 1, -4, 4, f1 - 2, HUB_TOP + 2))
    slit = box(-HUB_SLIT / 2, HUB_SLIT / 2, bore_r - 0.5, EAR_Y[1] + 1, z_c, HUB_TOP + 1)
    holes = [bore, slit]
    # Clamp screw along x across the slit: head on the +x face, nut in a trap on the -x side.
    z_s = z_c + S.M3_NUT_AF / 2 + 0.15 + S.MIN_WALL_MM  # the nut trap keeps a full wall over the flange
    holes.append(
        Solid.make_cylinder(
            S.M3_CLEAR_R, 2 * EAR_W + 2, Plane(origin=(EAR_W + 1, CLAMP_Y, z_s), z_dir=(-1, 0, 0))
        )
    )
    nut_face = -HUB_SLIT / 2 - 1.8
    nut_r = S.M3_NUT_AF / math.sqrt(3) + 0.15
    holes.append(
        box(-EAR_W - 1, nut_face, CLAMP_Y - nut_r, CLAMP_Y + nut_r, z_s - S.M3_NUT_AF / 2 - 0.15, HUB_TOP + 1)
    )
    clamp = EAR_W - nut_face
    # the tip may stand 1 mm out of the ear's far face, into the empty cup
    add_screw(
        sc,
        hw,
        (EAR_W, CLAMP_Y, z_s),
        (-1, 0, 0),
        clamp,
        2 * EAR_W + 1.0,
        "nut",
        "drive hub clamp across the slit",
    )
    hw["nut_m3"] += 1
    for a in HUB_ANGLES:  # down through the flange into the post floor's inserts
        x, y = polar(HUB_SCREW_R, a)
        holes.append(cyl(S.M3_CLEAR_R, f1 - 1, z_c + 1, x, y))
        add_screw(
            sc,
            hw,
            (x, y, z_c),
            (0, 0, -1),
            HUB_FLANGE_T,
            HUB_FLANGE_T + S.M3_INSERT_LEN + 0.3,
            "insert",
            "drive hub flange -> post floor",
        )
    holes.append(cyl(NOTCH_R, f1 - 1, z_c + 1, *polar(HUB_FLANGE_R, 0.0)))
    solid = cut_all(solid, holes)
    fits = [Fit("drive hub bore on the encoder shaft (closed by the clamp)", "clamp", HUB_BORE_CLEAR)]
    return PartModel("limiter_drive_hub", single_solid(solid, "limiter_drive_hub"), hw, "limiter", sc, fits)


def joint_cap() -> PartModel:
    """Closes the post-joint; the outgoing link bolts to its face."""
    z0, z1 = S.POST_RIM_Z, S.POST_FACE_Z
    hw: Counter = Counter()
    sc: list[Screw] = []
    holes = []
    for a in CAP_RIM_ANGLES:
        x, y = polar(S.RIM_SCREW_PCD / 2, a)
        top = z1 - S.M3_HEAD_H
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, top, z1 + 1, x, y)]
        clamp = top - z0
        add_screw(sc, hw, (x, y, top), (0, 0, -1), clamp, clamp + 6.0, "insert", "cap -> post case rim")
    for a in FLANGE_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, z1 - FACE_INSERT_DEPTH, z1 + 1, *polar(S.FLANGE_PCD / 2, a)))
        hw["insert_m3"] += 1
    holes.append(cyl(12.0, z0 - 1, z1 + 1))  # window onto the drive hub; also saves plastic
    holes.append(_notch(z0 - 1, z1 + 1))
    return PartModel(
        "joint_cap",
        single_solid(cut_all(cyl(S.CASE_R, z0, z1), holes), "joint_cap"),
        hw,
        "joint module",
        sc,
        profile="face",
    )


JOINT_MODULE_PARTS = (
    "joint_pre_case",
    "limiter_stop_disc",
    "joint_post_case",
    "limiter_drive_hub",
    "joint_cap",
)


def joint_module() -> list[PartModel]:
    return [joint_pre_case(), limiter_stop_disc(), joint_post_case(), limiter_drive_hub(), joint_cap()]


def module_mates() -> list[Mate]:
    """Every bolted interface whose angle reaches the reading or the limiter, with both sides' features."""
    rim = (*((a, S.RIM_SCREW_PCD / 2, "M3") for a in RIM_ANGLES), (0.0, S.CASE_R, "notch"))
    cap_rim = (*((a, S.RIM_SCREW_PCD / 2, "M3") for a in CAP_RIM_ANGLES), (0.0, S.CASE_R, "notch"))
    flange = (*((a, S.FLANGE_PCD / 2, "M3") for a in FLANGE_ANGLES), (0.0, S.FLANGE_R, "notch"))
    enc = (*((a, S.ENC_SCREW_PCD / 2, "M3") for a in ENC_ANGLES), (CABLE_SLOT_DEG, S.CASE_R, "cable"))
    hub = (*((a, HUB_SCREW_R, "M3") for a in HUB_ANGLES), (0.0, HUB_FLANGE_R, "notch"))
    d_flat = ((0.0, S.ENC_SHAFT_R, "flat"),)
    return [
        Mate("stop disc on the pre case rim", rim, rim),
        Mate("cap on the post case rim", cap_rim, cap_rim),
        Mate("linkage flange on a module face (pre case floor, cap)", flange, flange, mirror_symmetric=True),
        Mate("encoder on the stop disc (its cable exit in the case's slot)", enc, enc),
        Mate("drive hub on the post floor", hub, hub),
        Mate("drive hub on the encoder's D-shaft", d_flat, d_flat),
    ]


# Bought parts of one module, for renders: (name, solid, colour key).
def bought_module_parts() -> list[tuple[str, Solid]]:
    z_face = S.STOP_DISC_Z[0]
    enc = cyl(S.ENC_R, z_face - S.ENC_LEN, z_face).fuse(
        cyl(S.ENC_BOSS_R, z_face, z_face + S.ENC_BOSS_LEN),
        cyl(S.ENC_SHAFT_R, z_face, z_face + S.ENC_SHAFT_LEN),
    )
    enc = enc.cut(
        box(
            S.ENC_SHAFT_R - S.ENC_FLAT_DEPTH,
            S.ENC_SHAFT_R + 1,
            -4,
            4,
            z_face + 6,
            z_face + S.ENC_SHAFT_LEN + 1,
        )
    )
    pivot = cut_all(
        cyl(S.PIVOT_R, S.PIVOT_Z[0], -0.5).fuse(
            cyl(S.PIVOT_R, 0.5, S.PIVOT_Z[1]), cyl(S.PIVOT_R - 2, -0.5, 0.5)
        ),
        [cyl(S.PIVOT_BORE_R, S.PIVOT_Z[0] - 1, S.PIVOT_Z[1] + 1)],
    )
    return [("encoder", enc.clean()), ("damping_pivot", pivot.clean())]


def ball_solids(seats_deg: Iterable[float]) -> list[Solid]:
    z = S.STOP_DISC_Z[1] - S.BALL_SEAT_CLEAR  # resting on the seat's bottom
    return [Solid.make_sphere(S.BALL_D / 2, Plane(origin=(*polar(S.BALL_RING_R, a), z))) for a in seats_deg]


# -- linkages --------------------------------------------------------------------------------------------

ROD_R = 7.0  # the thinnest rod; each linkage is sized from its load case (loads.rod_radius)
KNUCKLE_EXTRA = 2.0  # knuckle at each bend: rod radius + this (2 R != a stub leg, or two knuckles touch)
STUB = 12.0
FLANGE_T = 5.0  # the thinnest flange plate; each linkage's is sized from its load case (loads.size_linkages)
# The rod flares into each flange over a cone to 1 mm inside the screw heads, so the flange face carries the
# moment and the plate bends only between the cone and its screws.
ROOT_R = 18.0
ROOT_LEN = 10.0
SPLICE_R = 16.0
SPLICE_PCD = 24.0
SPLICE_ANGLES = (15.0, 75.0, 145.0, 225.0, 305.0)  # five bolts, one way


def flange_span_mm(rod_r: float, flared: bool = True) -> float:
    """How far a flange plate reaches from what holds it (its root cone, or the rod where it has none or is
    thicker) to its screws."""
    return S.FLANGE_PCD / 2 - (max(ROOT_R, rod_r) if flared else rod_r)


def inside_module(points: np.ndarray, frame: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Which points (N x 3, in the frame `frame` is given in) lie inside a module's case, grown by margin."""
    local = (np.linalg.inv(frame) @ np.c_[points, np.ones(len(points))].T).T[:, :3]
    radial = np.hypot(local[:, 0], local[:, 1])
    z = local[:, 2]
    return (radial < S.CASE_R + margin) & (z > S.PRE_FACE_Z - margin) & (z < S.POST_FACE_Z + margin)


def _clashes(path: list[np.ndarray], modules: Sequence[np.ndarray], rod_r: float = ROD_R) -> int:
    """Sample points of the path's middle legs inside a module case (the stubs touch it on purpose)."""
    n = 0
    for a, b in itertools.pairwise(path[1:-1]):
        t = np.linspace(0, 1, 40)[:, None]
        pts = a + (b - a) * t
        n += sum(int(inside_module(pts, m, rod_r - 0.5).sum()) for m in modules)
    return n


def route(
    p0: np.ndarray,
    n0: np.ndarray,
    p3: np.ndarray,
    n3: np.ndarray,
    modules: Sequence[np.ndarray] = (),
    rod_r: float = ROD_R,
    flange_t: float = FLANGE_T,
) -> list[np.ndarray]:
    """Rod path from one module face (centre p0, outward normal n0) to the next (p3, n3).

    Leave each face straight out, then join the two stub ends with an L: either travel along the far
    module's axis first, or across it first, whichever keeps the rod out of the module cases `modules`.
    """
    stub = STUB + 2.0 * (rod_r - ROD_R)  # a thicker rod bends farther out: its knuckle clears the screw heads
    p1 = p0 + n0 * (flange_t + stub)
    p2 = p3 + n3 * (flange_t + stub)
    d = p3 - p0
    if np.linalg.norm(d) > 1e-6 and float(d @ n0) / np.linalg.norm(d) > 0.999 and float(n0 @ n3) < -0.999:
        return [p0, p3]  # faces look at each other: one straight rod
    candidates = []
    for q in (p1 + n3 * float((p2 - p1) @ n3), p2 + n3 * float((p1 - p2) @ n3)):
        pts = [p0, p1, q, p2, p3]
        path = [pts[0]]
        for p in pts[1:]:
            if np.linalg.norm(p - path[-1]) > 1e-3:
                path.append(p)
        candidates.append((_clashes(path, modules, rod_r), len(path), path))
    return min(candidates, key=lambda c: (c[0], c[1]))[2]


def rod(points: Sequence[np.ndarray], r: float = ROD_R) -> list[Solid]:
    parts: list[Solid] = []
    for a, b in itertools.pairwise(points):
        parts.append(cyl_between(a, b, r))
    # At a bend, a short cylinder across the bend plane covers the rods' ends. (A sphere would touch the rods
    # tangentially and leave its poles' degenerate edges in the mesh.)
    for prev, p, nxt in zip(points[:-2], points[1:-1], points[2:], strict=True):
        n = np.cross(p - prev, nxt - p)
        if np.linalg.norm(n) < 1e-6 * np.linalg.norm(p - prev) * np.linalg.norm(nxt - p):
            continue  # straight on
        n = n / np.linalg.norm(n)
        h = r + 1.5
        parts.append(
            Solid.make_cylinder(r + KNUCKLE_EXTRA, 2 * h, Plane(origin=_vec(p - n * h), z_dir=_vec(n)))
        )
    return parts


def root_cone(centre: np.ndarray, normal: np.ndarray, r: float, flange_t: float = FLANGE_T) -> Solid:
    """Frustum from ROOT_R on a flange's outer face to the rod's radius, ROOT_LEN along the normal."""
    base = centre + normal * (flange_t - 0.5)
    plane = Plane(origin=_vec(base), z_dir=_vec(normal))
    if r >= ROOT_R - 1e-3:  # a rod as thick as the root needs no flare (OCC refuses a cone of equal radii)
        return Solid.make_cylinder(r, ROOT_LEN + 0.5, plane)
    return Solid.make_cone(ROOT_R, r, ROOT_LEN + 0.5, plane)


def flange_plate(
    centre: np.ndarray,
    normal: np.ndarray,
    x_dir: np.ndarray,
    hw: Counter,
    screws: list[Screw] | None = None,
    t: float = FLANGE_T,
) -> tuple[Solid, list]:
    """Disc t thick bolted to a module face: clearance holes matching the module's flange inserts, and the
    0 deg notch that lines up with the module's."""
    plate = disc(S.FLANGE_R, centre, normal, t, x_dir)
    y_dir = np.cross(normal, x_dir)
    holes = []
    for a in FLANGE_ANGLES:
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        p = centre + (c * x_dir + s * y_dir) * (S.FLANGE_PCD / 2)
        holes.append(disc(S.M3_CLEAR_R, p - normal, normal, t + 2))
        head = p + normal * t
        add_screw(
            screws if screws is not None else [],
            hw,
            head,
            -normal,
            t,
            t + FACE_INSERT_DEPTH,
            "insert",
            "linkage flange -> module face",
        )
    holes.append(disc(NOTCH_R, centre + x_dir * S.FLANGE_R - normal, normal, t + 2))
    return plate, holes


def plate_takes_stock_screws(t: float) -> bool:
    """Whether a flange plate t thick, and a pair of splice plates, each take a stock M3 length that bites."""
    try:
        pick_screw(t, t + FACE_INSERT_DEPTH, "insert", "linkage flange")
        pick_screw(2 * t, 2 * t + S.M3_NUT_H + 1.0, "nut", "splice plates")
    except RuntimeError:
        return False
    return True


def splice_leg(points: Sequence[np.ndarray]) -> int:
    """The leg a linkage too long for the bed is cut on, in the middle: its longest."""
    return max((float(np.linalg.norm(b - a)), k) for k, (a, b) in enumerate(itertools.pairwise(points)))[1]


def splice_pcd_r(rod_r: float) -> float:
    """Bolt circle of the splice plates: the bolts pass beside the rod, heads and nuts clear of it (a hole cut
    into the rod's skin would leave a wall thinner than three perimeters between them)."""
    return max(SPLICE_PCD / 2, rod_r + S.M3_HEAD_R + 0.3)


def splice_plate(
    centre: np.ndarray,
    direction: np.ndarray,
    side: int,
    hw: Counter,
    screws: list[Screw] | None = None,
    rod_r: float = ROD_R,
    t: float = FLANGE_T,
) -> tuple[Solid, list]:
    """Half of a bolted joint splitting a rod too long for the bed (side -1 before the cut, +1 after)."""
    n = direction * side
    pcd_r = splice_pcd_r(rod_r)
    plate = disc(max(SPLICE_R, pcd_r + S.M3_HEAD_R + S.MIN_WALL_MM), centre, n, t)
    x_dir = np.cross(direction, [0, 0, 1.0])
    if np.linalg.norm(x_dir) < 1e-6:
        x_dir = np.cross(direction, [1.0, 0, 0])
    x_dir /= np.linalg.norm(x_dir)
    y_dir = np.cross(direction, x_dir)
    holes = []
    for a in SPLICE_ANGLES:
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        p = centre + (c * x_dir + s * y_dir) * pcd_r
        holes.append(disc(S.M3_CLEAR_R, p - n, n, t + 2))
    if side > 0:  # one bolt + nut per hole, counted once per joint
        for a in SPLICE_ANGLES:
            c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
            p = centre + (c * x_dir + s * y_dir) * pcd_r
            add_screw(
                screws if screws is not None else [],
                hw,
                p + n * t,
                -n,
                2 * t,
                2 * t + S.M3_NUT_H + 1.0,
                "nut",
                "splice plates",
            )
            hw["nut_m3"] += 1
    return plate, holes


def fits_bed(solid: Solid) -> bool:
    from .mesh import oriented_extents  # local import: mesh needs trimesh

    return fits(oriented_extents(solid))


def fits(extents: Sequence[float]) -> bool:
    return all(e <= b + 1e-6 for e, b in zip(sorted(extents), sorted(S.BED_MM), strict=True))
