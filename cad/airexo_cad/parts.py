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


@dataclass
class PartModel:
    name: str
    solid: Solid
    hardware: Counter = field(default_factory=Counter)  # bom item -> count, per printed copy
    role: str = ""  # which assembly step it belongs to (for the BOM's "used in" column)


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

# Three screws per joint face; each pattern is symmetric about the xz plane, so the mirrored linkages of the
# right arm still meet the inserts of its (unmirrored) modules.
RIM_ANGLES = (60.0, 180.0, 300.0)  # stop disc / cap screws
FLANGE_ANGLES = (0.0, 120.0, 240.0)  # linkage flange inserts
ENC_ANGLES = (90.0, 210.0, 330.0)
PIVOT_LOWER_ANGLES = (0.0, 180.0)
PIVOT_UPPER_ANGLES = (90.0, 270.0)
CABLE_SLOT_DEG = 180.0
HUB_AF = 10.0  # drive hub hexagon across flats


def joint_pre_case() -> PartModel:
    """Cup below the limiter: carries the stop disc (and through it the encoder) and the incoming link."""
    z_floor, z_rim = S.PRE_FACE_Z, S.STOP_DISC_Z[0]
    hw: Counter = Counter()
    body = cyl(S.CASE_R, z_floor, z_rim)
    inner_r = S.CASE_R - S.WALL
    cavity = cyl(inner_r, z_floor + 4, z_rim + 1)
    r_rim = S.RIM_SCREW_PCD / 2
    bosses = [cyl(S.BOSS_R, z_floor + 2, z_rim, *polar(r_rim, a)) for a in RIM_ANGLES]
    # Floor bosses give the flange inserts enough depth; they stop 1 mm below the encoder.
    floor_bosses = [
        cyl(4.0, z_floor + 2, S.STOP_DISC_Z[0] - S.ENC_LEN - 1, *polar(S.FLANGE_PCD / 2, a))
        for a in FLANGE_ANGLES
    ]
    cup = cut_all(body, [cavity]).fuse(*bosses, *floor_bosses).clean()
    holes = []
    for a in RIM_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, z_rim - 6, z_rim + 1, *polar(r_rim, a)))
        hw["insert_m3"] += 1
    for a in FLANGE_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, z_floor - 1, z_floor + 5.5, *polar(S.FLANGE_PCD / 2, a)))
        hw["insert_m3"] += 1
    holes.append(cyl(12.0, z_floor - 1, z_floor + 5))  # floor window: lighter, and a second cable route
    # Radial exit for the encoder cable, low in the wall under the encoder's connector.
    cx, cy = polar(S.CASE_R - S.WALL / 2, CABLE_SLOT_DEG)
    slot = Solid.make_box(10, 12, 12, Plane(origin=(cx, cy, -32), z_dir=(0, 0, 1), x_dir=(1, 0, 0)))
    c = slot.center()
    holes.append(slot.translate(Vector(cx - c.X, cy - c.Y, 0)))
    return PartModel(
        "joint_pre_case", single_solid(cut_all(cup, holes), "joint_pre_case"), hw, "joint module"
    )


def limiter_stop_disc() -> PartModel:
    """Lower limiter layer: holds the encoder face, the pivot's lower plate and the steel-ball seats."""
    z0, z1 = S.STOP_DISC_Z
    hw: Counter = Counter()
    holes = [cyl(S.ENC_BOSS_R + 0.3, z0 - 1, z1 + 1), cyl(S.PIVOT_R + 0.3, S.PIVOT_Z[0], z1 + 1)]
    r = S.PIVOT_SCREW_PCD / 2
    for a in PIVOT_LOWER_ANGLES:  # from below into the pivot's tapped lower plate
        x, y = polar(r, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1, x, y), cyl(S.M3_HEAD_R, z0 - 1, z0 + 3, x, y)]
        hw["screw_m3x5"] += 1
    for a in ENC_ANGLES:  # from above into the encoder's face
        x, y = polar(S.ENC_SCREW_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, z1 - 3, z1 + 1, x, y)]
        hw["screw_m3x8"] += 1
    for a in RIM_ANGLES:  # into the pre-joint's inserts
        x, y = polar(S.RIM_SCREW_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, z1 - 3, z1 + 1, x, y)]
        hw["screw_m3x10"] += 1
    seat_r = S.BALL_D / 2 + 0.1
    for k in range(round(360 / S.BALL_SEAT_STEP_DEG)):
        x, y = polar(S.BALL_RING_R, k * S.BALL_SEAT_STEP_DEG)
        holes.append(cyl(seat_r, z1 - S.BALL_D / 2 - 0.1, z1 + 1, x, y))
    # Underside relief outside the encoder's face, below the ball seats (saves plastic).
    holes.append(
        cut_all(
            cyl(S.RIM_SCREW_PCD / 2 - S.M3_HEAD_R - 0.5, z0 - 1, z0 + 3), [cyl(S.ENC_R + 0.5, z0 - 2, z0 + 4)]
        )
    )
    # Index notch at 0 deg on the rim so the seat angles can be counted from it.
    notch = cyl(1.2, z0 - 1, z1 + 1, S.CASE_R, 0)
    holes.append(notch)
    solid = cut_all(cyl(S.CASE_R, z0, z1), holes)
    return PartModel("limiter_stop_disc", single_solid(solid, "limiter_stop_disc"), hw, "limiter")


def joint_post_case() -> PartModel:
    """Cup above the limiter; its floor is the limiter's upper layer (groove + tooth), bolted to the pivot."""
    f0, f1 = S.POST_FLOOR_Z
    hw: Counter = Counter()
    body = cyl(S.CASE_R, f0, S.POST_RIM_Z)
    cavity = cyl(S.CASE_R - S.WALL, f1, S.POST_RIM_Z + 1)
    r_rim = S.RIM_SCREW_PCD / 2
    bosses = [cyl(S.BOSS_R, f1 - 1, S.POST_RIM_Z, *polar(r_rim, a)) for a in RIM_ANGLES]
    cup = cut_all(body, [cavity]).fuse(*bosses).clean()
    # Groove for the balls, interrupted by the tooth at 0 deg (the joint's zero).
    ring = cut_all(
        cyl(S.BALL_RING_R + S.GROOVE_W / 2, f0 - 1, f0 + S.GROOVE_DEPTH),
        [cyl(S.BALL_RING_R - S.GROOVE_W / 2, f0 - 2, f0 + S.GROOVE_DEPTH + 1)],
    )
    tooth = box(
        S.BALL_RING_R - S.GROOVE_W,
        S.BALL_RING_R + S.GROOVE_W,
        -S.TOOTH_W / 2,
        S.TOOTH_W / 2,
        f0 - 2,
        f0 + S.GROOVE_DEPTH + 1,
    )
    holes = [
        cut_all(ring, [tooth]),
        cyl(S.PIVOT_R + 0.3, f0 - 1, S.PIVOT_Z[1]),  # pivot upper plate recess
        cyl(S.PIVOT_BORE_R + 0.5, f0 - 1, f1 + 1),  # encoder shaft passes through
        hexagon_prism(HUB_AF + 0.3, f1 - 3, f1 + 1),  # drive hub key
    ]
    for a in PIVOT_UPPER_ANGLES:  # from inside the cup into the pivot's tapped upper plate
        x, y = polar(S.PIVOT_SCREW_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, f0 - 1, f1 + 1, x, y), cyl(S.M3_HEAD_R, f1 - 3, f1 + 1, x, y)]
        hw["screw_m3x5"] += 1
    for a in RIM_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, S.POST_RIM_Z - 6, S.POST_RIM_Z + 1, *polar(r_rim, a)))
        hw["insert_m3"] += 1
    return PartModel(
        "joint_post_case", single_solid(cut_all(cup, holes), "joint_post_case"), hw, "joint module"
    )


def limiter_drive_hub() -> PartModel:
    """Clamps the encoder shaft (set screw on its flat) and is keyed to the post-joint by a hexagon."""
    f1 = S.POST_FLOOR_Z[1]
    hw: Counter = Counter()
    key = hexagon_prism(HUB_AF, f1 - 3 + 0.2, f1)
    collar = cyl(7.0, f1, f1 + 5.5)
    solid = key.fuse(collar).clean()
    bore = cyl(S.ENC_SHAFT_R + 0.1, f1 - 4, f1 + 7)
    flat_fill = box(S.ENC_SHAFT_R - 0.5, S.ENC_SHAFT_R + 1, -4, 4, f1 - 4, f1 + 7)  # D-flat of the shaft
    z_s = f1 + 2.75
    set_hole = Solid.make_cylinder(1.6, 9, Plane(origin=(0, 0, z_s), z_dir=(-1, 0, 0)))
    nut = box(-5.5, -3.0, -2.85, 2.85, z_s - 2.9, f1 + 6)
    hw["set_screw_m3x6"] += 1
    hw["nut_m3"] += 1
    solid = solid.cut(bore.cut(flat_fill), set_hole, nut).clean()
    return PartModel("limiter_drive_hub", single_solid(solid, "limiter_drive_hub"), hw, "limiter")


def joint_cap() -> PartModel:
    """Closes the post-joint; the outgoing link bolts to its face."""
    z0, z1 = S.POST_RIM_Z, S.POST_FACE_Z
    hw: Counter = Counter()
    holes = []
    for a in RIM_ANGLES:
        x, y = polar(S.RIM_SCREW_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, z1 - 3, z1 + 1, x, y)]
        hw["screw_m3x8"] += 1
    for a in FLANGE_ANGLES:
        holes.append(cyl(S.M3_INSERT_R, z1 - 5.5, z1 + 1, *polar(S.FLANGE_PCD / 2, a)))
        hw["insert_m3"] += 1
    holes.append(cyl(12.0, z0 - 1, z1 + 1))  # window onto the drive hub; also saves plastic
    return PartModel(
        "joint_cap", single_solid(cut_all(cyl(S.CASE_R, z0, z1), holes), "joint_cap"), hw, "joint module"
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


# Bought parts of one module, for renders: (name, solid, colour key).
def bought_module_parts() -> list[tuple[str, Solid]]:
    z_face = S.STOP_DISC_Z[0]
    enc = cyl(S.ENC_R, z_face - S.ENC_LEN, z_face).fuse(
        cyl(S.ENC_BOSS_R, z_face, z_face + S.ENC_BOSS_LEN),
        cyl(S.ENC_SHAFT_R, z_face, z_face + S.ENC_SHAFT_LEN),
    )
    pivot = cut_all(
        cyl(S.PIVOT_R, S.PIVOT_Z[0], -0.5).fuse(
            cyl(S.PIVOT_R, 0.5, S.PIVOT_Z[1]), cyl(S.PIVOT_R - 2, -0.5, 0.5)
        ),
        [cyl(S.PIVOT_BORE_R, S.PIVOT_Z[0] - 1, S.PIVOT_Z[1] + 1)],
    )
    return [("encoder", enc.clean()), ("damping_pivot", pivot.clean())]


def ball_solids(seats_deg: Iterable[float]) -> list[Solid]:
    z = S.STOP_DISC_Z[1] - 0.1
    return [Solid.make_sphere(S.BALL_D / 2, Plane(origin=(*polar(S.BALL_RING_R, a), z))) for a in seats_deg]


# -- linkages --------------------------------------------------------------------------------------------

ROD_R = 7.0
KNUCKLE_R = 9.0  # knuckle at each bend; 2 R != a stub leg (17 mm), or two knuckles touch tangentially
STUB = 12.0
FLANGE_T = 5.0
SPLICE_R = 16.0
SPLICE_PCD = 24.0


def inside_module(points: np.ndarray, frame: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Which points (N x 3, in the frame `frame` is given in) lie inside a module's case, grown by margin."""
    local = (np.linalg.inv(frame) @ np.c_[points, np.ones(len(points))].T).T[:, :3]
    radial = np.hypot(local[:, 0], local[:, 1])
    z = local[:, 2]
    return (radial < S.CASE_R + margin) & (z > S.PRE_FACE_Z - margin) & (z < S.POST_FACE_Z + margin)


def _clashes(path: list[np.ndarray], modules: Sequence[np.ndarray]) -> int:
    """Sample points of the path's middle legs inside a module case (the stubs touch it on purpose)."""
    n = 0
    for a, b in itertools.pairwise(path[1:-1]):
        t = np.linspace(0, 1, 40)[:, None]
        pts = a + (b - a) * t
        n += sum(int(inside_module(pts, m, ROD_R - 0.5).sum()) for m in modules)
    return n


def route(
    p0: np.ndarray, n0: np.ndarray, p3: np.ndarray, n3: np.ndarray, modules: Sequence[np.ndarray] = ()
) -> list[np.ndarray]:
    """Rod path from one module face (centre p0, outward normal n0) to the next (p3, n3).

    Leave each face straight out, then join the two stub ends with an L: either travel along the far
    module's axis first, or across it first, whichever keeps the rod out of the module cases `modules`.
    """
    p1 = p0 + n0 * (FLANGE_T + STUB)
    p2 = p3 + n3 * (FLANGE_T + STUB)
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
        candidates.append((_clashes(path, modules), len(path), path))
    return min(candidates, key=lambda c: (c[0], c[1]))[2]


def rod(points: Sequence[np.ndarray]) -> list[Solid]:
    parts: list[Solid] = []
    for a, b in itertools.pairwise(points):
        parts.append(cyl_between(a, b, ROD_R))
    # At a bend, a short cylinder across the bend plane covers the rods' ends. (A sphere would touch the rods
    # tangentially and leave its poles' degenerate edges in the mesh.)
    for prev, p, nxt in zip(points[:-2], points[1:-1], points[2:], strict=True):
        n = np.cross(p - prev, nxt - p)
        if np.linalg.norm(n) < 1e-6 * np.linalg.norm(p - prev) * np.linalg.norm(nxt - p):
            continue  # straight on
        n = n / np.linalg.norm(n)
        h = ROD_R + 1.5
        parts.append(Solid.make_cylinder(KNUCKLE_R, 2 * h, Plane(origin=_vec(p - n * h), z_dir=_vec(n))))
    return parts


def flange_plate(
    centre: np.ndarray, normal: np.ndarray, x_dir: np.ndarray, hw: Counter
) -> tuple[Solid, list]:
    """Disc bolted to a module face: 4 clearance holes matching the module's flange inserts."""
    plate = disc(S.FLANGE_R, centre, normal, FLANGE_T, x_dir)
    y_dir = np.cross(normal, x_dir)
    holes = []
    for a in FLANGE_ANGLES:
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        p = centre + (c * x_dir + s * y_dir) * (S.FLANGE_PCD / 2)
        holes.append(disc(S.M3_CLEAR_R, p - normal, normal, FLANGE_T + 2))
        hw["screw_m3x10"] += 1
    return plate, holes


def splice_plate(centre: np.ndarray, direction: np.ndarray, side: int, hw: Counter) -> tuple[Solid, list]:
    """Half of a bolted joint splitting a rod too long for the bed (side -1 before the cut, +1 after)."""
    n = direction * side
    plate = disc(SPLICE_R, centre, n, FLANGE_T)
    x_dir = np.cross(direction, [0, 0, 1.0])
    if np.linalg.norm(x_dir) < 1e-6:
        x_dir = np.cross(direction, [1.0, 0, 0])
    x_dir /= np.linalg.norm(x_dir)
    y_dir = np.cross(direction, x_dir)
    holes = []
    for a in FLANGE_ANGLES:
        c, s = math.cos(math.radians(a + 45)), math.sin(math.radians(a + 45))
        p = centre + (c * x_dir + s * y_dir) * (SPLICE_PCD / 2)
        holes.append(disc(S.M3_CLEAR_R, p - n, n, FLANGE_T + 2))
    if side > 0:  # one bolt + nut per hole, counted once per joint
        hw["screw_m3x16"] += 4
        hw["nut_m3"] += 4
    return plate, holes


def fits_bed(solid: Solid) -> bool:
    from .mesh import oriented_extents  # local import: mesh needs trimesh

    return fits(oriented_extents(solid))


def fits(extents: Sequence[float]) -> bool:
    return all(e <= b + 1e-6 for e, b in zip(sorted(extents), sorted(S.BED_MM), strict=True))
