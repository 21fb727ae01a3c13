"""The exoskeleton for one robot: where every module sits, the linkages between them, gripper, base, camera.

Frames (mm): the base frame has x forward, y to the operator's left, z up, origin on the front face of the
back plate. Each arm's base frame is its mount face on the base; the left arm's chain is the robot's at
`scale`, the right arm's is its mirror image through the y = 0 plane (conjugation by S = diag(1, -1, 1)).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from build123d import Axis, Plane, Solid, mirror

from . import kinematics as K
from . import limiter
from . import operator as O
from . import parts as P
from . import spec as S
from .parts import PartModel, box, cyl, disc, polar

MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])
PLATE_T = 6.0  # base plate, x -6..0 (x = 0 lies on the wearer's back)
BOSS_T = 10.0
GRIPPER_MODULE_Z = 150.0  # gripper module axis, along the flange z (the hand's size: not scaled)
GRIPPER_RANGE_DEG = (0.0, 60.0)  # scissor opening the limiter allows
BRACKET_T = 6.0


@dataclass
class Module:
    index: int  # 1..n, n + 1 = gripper
    placement: np.ndarray  # module frame in its joint's frame
    sign: int  # +1 when the module's +z (encoder shaft) points along the joint axis: module angle = sign * q
    setting: limiter.LimiterSetting  # in module angles (what the balls see)

    def joint_range_deg(self, sign: int | None = None) -> tuple[float, float]:
        """The range the limiter leaves the joint, in joint angles."""
        s = self.sign if sign is None else sign
        lo, hi = self.setting.lower_deg, self.setting.upper_deg
        return (lo, hi) if s > 0 else (-hi, -lo)


def module_setting(sign: int, lower_rad: float, upper_rad: float) -> limiter.LimiterSetting:
    return limiter.setting(lower_rad, upper_rad) if sign > 0 else limiter.setting(-upper_rad, -lower_rad)


@dataclass
class Linkage:
    name: str
    index: int  # joins joint `index` (0 = base) to joint index + 1 (n + 1 = the gripper flange)
    pieces: list[PartModel]  # one, or two when split to fit the bed
    points: list[np.ndarray]  # rod path in the home frame
    span_mm: float  # distance between the joint origins it carries
    rod_r: float = P.ROD_R  # sized from the load case
    flange_t: float = P.FLANGE_T  # its flange (and splice) plates' thickness, sized from the load case
    flared: bool = True  # the rod flares into its flanges over root cones


@dataclass
class Arm:
    robot: K.Robot
    scale: float
    joint_origins: list[np.ndarray]  # mm, each in its parent's frame; last = flange
    modules: list[Module]
    linkages: list[Linkage]


@dataclass
class Exo:
    robot: K.Robot
    scale: float
    arm: Arm  # the left arm; the right is its mirror
    module_parts: list[PartModel]
    gripper_parts: list[PartModel]
    base_parts: list[PartModel]
    camera_parts: list[PartModel]
    placement: O.Placement
    operator: O.Operator
    notes: list[str] = field(default_factory=list)


def default_scale(robot: str) -> float:
    """The model's exoskeleton scale (the arm-model table's exo_scale: 0.8, the paper's, unless set)."""
    from ..robots.models import get

    return get(robot).exo_scale


def default_placement(robot: str = "rizon4", scale: float | None = None) -> O.Placement:
    scale = default_scale(robot) if scale is None else scale
    return O.place(K.robot(robot), scale, O.preset("median"))


def arm_base_frame(side: str, pl: O.Placement | None = None) -> np.ndarray:
    """An arm's base frame (its mount face) in the base frame: placed for the operator (operator.place)."""
    return (pl or default_placement()).frame(side)


def mm_origin(j: K.Joint, scale: float) -> np.ndarray:
    return K.joint_origin(j, scale * 1000.0)


def _module_frames(robot: K.Robot, origins: list[np.ndarray]) -> list[Module]:
    """Place each module on its joint axis with the pre-joint toward the parent and the post-joint toward
    the child (module_shift_mm slides it along the axis, which changes nothing kinematically)."""
    modules = []
    prev_post = np.zeros(3)  # connection point toward the base, in the previous frame
    for i, j in enumerate(robot.joints, start=1):
        o = origins[i - 1]
        parent = (np.linalg.inv(o) @ np.append(prev_post, 1.0))[:3]  # in this joint's frame
        child = origins[i][:3, 3]  # next joint (or the flange) in this joint's frame
        a = np.asarray(j.axis, float)
        sign = 1 if float((child - parent) @ a) >= 0 else -1
        z_local = sign * a
        m = K.transform(K.align_z(z_local), -j.module_shift_mm * z_local)
        modules.append(Module(i, m, sign, module_setting(sign, j.lower, j.upper)))
        prev_post = (m @ np.array([0, 0, S.POST_FACE_Z, 1.0]))[:3]
    return modules


def _face(frame: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, outward normal and x direction of a module face at local z (pre: < 0, post: > 0)."""
    centre = (frame @ np.array([0, 0, z, 1.0]))[:3]
    normal = frame[:3, 2] * (1 if z > 0 else -1)
    return centre, normal, frame[:3, 0]


def _linkage(
    name: str,
    index: int,
    start: tuple,
    end: tuple,
    span: float,
    cases: list[np.ndarray],
    rod_r: float = P.ROD_R,
    flange_t: float = P.FLANGE_T,
) -> Linkage:
    (p0, n0, x0), (p3, n3, x3) = start, end
    pts = P.route(p0, n0, p3, n3, cases, rod_r, flange_t)
    hw0: Counter = Counter()
    hw3: Counter = Counter()
    sc0: list = []
    sc3: list = []
    plate0, holes0 = P.flange_plate(p0, n0, x0, hw0, sc0, flange_t)
    plate3, holes3 = P.flange_plate(p3, n3, x3, hw3, sc3, flange_t)
    # The rod starts inside each plate so the union is one solid; cones carry it into the flanges.
    rod_pts = [pts[0] + n0 * 1.0, *pts[1:-1], pts[-1] + n3 * 1.0]
    # A straight rod between two facing flanges too close for two cones goes without.
    flared = len(pts) > 2 or float(np.linalg.norm(p3 - p0)) >= 2 * (flange_t + P.ROOT_LEN + 1.0)
    cones = [P.root_cone(p0, n0, rod_r, flange_t), P.root_cone(p3, n3, rod_r, flange_t)] if flared else []
    whole = P.fuse_all([plate0, plate3, *P.rod(rod_pts, rod_r), *cones])
    whole = P.cut_all(whole, holes0 + holes3)
    single = PartModel(
        name, P.single_solid(whole, name), hw0 + hw3, "linkages", sc0 + sc3, profile="structural"
    )
    if P.fits_bed(single.solid):
        return Linkage(name, index, [single], pts, span, rod_r, flange_t, flared)
    # Too long for the bed: cut the longest leg in the middle and bolt the halves through splice plates.
    k = P.splice_leg(pts)
    a, b = pts[k], pts[k + 1]
    d = (b - a) / np.linalg.norm(b - a)
    mid = (a + b) / 2
    halves = []
    for side, tag, hw_end, sc_end in ((-1, "a", hw0, sc0), (1, "b", hw3, sc3)):
        hw_h: Counter = Counter(hw_end)  # each half keeps the flange screws of its own end
        sc_h = list(sc_end)
        plane = Plane(origin=tuple(mid), z_dir=tuple(d * side))
        keep = Solid.make_box(2000, 2000, 2000, plane).translate((plane.x_dir + plane.y_dir) * -1000)
        piece = P.single_solid(whole.intersect(keep), f"{name}{tag}")
        plate, holes = P.splice_plate(mid, d, side, hw_h, sc_h, rod_r, flange_t)
        piece = P.cut_all(piece.fuse(plate).clean(), holes)
        halves.append(
            PartModel(
                f"{name}{tag}",
                P.single_solid(piece, f"{name}{tag}"),
                hw_h,
                "linkages",
                sc_h,
                profile="structural",
            )
        )
    for h in halves:
        if not P.fits_bed(h.solid):
            raise RuntimeError(f"{h.name} does not fit the {S.BED_MM} mm bed even after splitting")
    return Linkage(name, index, halves, pts, span, rod_r, flange_t, flared)


def _linkage_robust(*args, rod_r: float, flange_t: float) -> Linkage:
    """OpenCascade's booleans fail on a few exact tangencies of rod, knuckle and cone: the next half
    millimetre of radius (stronger, never weaker) builds."""
    err: Exception | None = None
    for extra in (0.0, 0.5, 1.0, 1.5):
        try:
            return _linkage(*args, rod_r + extra, flange_t)
        except RuntimeError as exc:
            err = exc
    raise RuntimeError(f"{args[0]}: the linkage does not build ({err})")


def build_arm(
    robot: K.Robot, scale: float, rod_radii: list[float] | None = None, flange_ts: list[float] | None = None
) -> Arm:
    radii = rod_radii or [P.ROD_R] * (robot.dof + 1)
    plates = flange_ts or [P.FLANGE_T] * (robot.dof + 1)
    origins = [mm_origin(j, scale) for j in robot.joints] + [K.flange_origin(robot, scale * 1000.0)]
    modules = _module_frames(robot, origins)
    links = []
    n = robot.dof
    # Linkage 0: base mount face -> pre face of module 1, in the arm's base frame.
    m1 = origins[0] @ modules[0].placement
    start = (np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]))
    span0 = float(np.linalg.norm(origins[0][:3, 3]))
    end0 = _face(m1, S.PRE_FACE_Z)
    links.append(_linkage_robust("link_0", 0, start, end0, span0, [m1], rod_r=radii[0], flange_t=plates[0]))
    for i in range(1, n + 1):
        mi = modules[i - 1].placement
        start = _face(mi, S.POST_FACE_Z)
        cases = [mi]
        if i < n:
            cases.append(origins[i] @ modules[i].placement)
            end = _face(cases[-1], S.PRE_FACE_Z)
        else:  # to the gripper handle's mount face at the flange
            f = origins[n]
            end = (f[:3, 3], -f[:3, 2], f[:3, 0])
        span = float(np.linalg.norm(origins[i][:3, 3]))
        links.append(
            _linkage_robust(f"link_{i}", i, start, end, span, cases, rod_r=radii[i], flange_t=plates[i])
        )
    return Arm(robot, scale, origins, modules, links)


# -- gripper -------------------------------------------------------------------------------------------------


def gripper_module_frame() -> np.ndarray:
    """The gripper's joint module in the flange frame: axis along flange y, module x toward the jaw tips."""
    rot = np.column_stack([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])
    return K.transform(rot, [0, 0, GRIPPER_MODULE_Z])


def gripper_handle() -> PartModel:
    """Grip bar on the flange, with the fixed scissor blade and the bracket holding the gripper module."""
    hw: Counter = Counter()
    zc = GRIPPER_MODULE_Z
    y_out = S.PRE_FACE_Z  # the module's pre face sits on the bracket's inner side
    mount = cyl(S.FLANGE_R, 0, 6)
    bar = cyl(15, 5, 106)
    neck = box(-15, 15, y_out - 6, 0, 96, 112)
    bracket = disc(S.FLANGE_R + 4, (0, y_out, zc), (0, -1, 0), 6)
    web = box(-12, 12, y_out - 6, y_out, 100, zc)
    blade = box(-5, 5, y_out - 6, y_out, zc, zc + 78)
    tip = cyl(5, 0, 6).rotate(axis=Axis.X, angle=90).translate((0, y_out, zc + 78))
    solid = P.fuse_all([mount, bar, neck, bracket, web, blade, tip])
    holes = []
    sc: list = []
    for a in P.FLANGE_ANGLES:  # inserts for the last linkage's flange
        holes.append(cyl(S.M3_INSERT_R, -1, P.FACE_INSERT_DEPTH, *polar(S.FLANGE_PCD / 2, a)))
        hw["insert_m3"] += 1
    holes.append(cyl(P.NOTCH_R, -1, 7, *polar(S.FLANGE_R, 0.0)))  # 0 deg, lines up with the flange's
    g = gripper_module_frame()
    for a in P.FLANGE_ANGLES:  # through the bracket into the module's pre-face inserts
        p = (g @ np.array([*polar(S.FLANGE_PCD / 2, a), S.PRE_FACE_Z, 1.0]))[:3]
        holes.append(disc(S.M3_CLEAR_R, p + np.array([0, 1.0, 0]), (0, -1, 0), 9))
        # in the gripper module's frame: head on the bracket's outer face, 6 mm of bracket
        head = np.array([*polar(S.FLANGE_PCD / 2, a), S.PRE_FACE_Z - BRACKET_T])
        P.add_screw(
            sc,
            hw,
            head,
            (0, 0, 1),
            BRACKET_T,
            BRACKET_T + P.FACE_INSERT_DEPTH,
            "insert",
            "gripper bracket -> gripper module pre face",
        )
    holes.append(disc(12, (0, y_out + 1, zc), (0, -1, 0), 8))  # window for the encoder cable
    holes.append(cyl(10, 12, 100))  # hollow grip: lighter, and the cable can run inside
    return PartModel(
        "gripper_handle",
        P.single_solid(P.cut_all(solid, holes), "gripper_handle"),
        hw,
        "gripper",
        sc,
        profile="module",
    )


def gripper_lever() -> PartModel:
    """Moving scissor blade with a finger loop; bolts to the gripper module's cap (module frame)."""
    hw: Counter = Counter()
    z0, z1 = S.POST_FACE_Z, S.POST_FACE_Z + 6
    plate = cyl(S.FLANGE_R + 1.5, z0, z1)  # the counterbores keep a full wall to its edge
    jaw = box(0, 78, -5, 5, z0, z1)
    tip = cyl(5, z0, z1, 78, 0)
    arm_pts = [(-8, 14), (-70, 30), (-74, 22), (-10, 2)]
    lever = P.prism(arm_pts, z0, z1)
    loop = cyl(15, z0, z1, -82, 34)
    solid = P.fuse_all([plate, jaw, tip, lever, loop])
    holes = [cyl(10.5, z0 - 1, z1 + 1, -82, 34), cyl(P.NOTCH_R, z0 - 1, z1 + 1, *polar(S.FLANGE_R, 0.0))]
    sc: list = []
    for a in P.FLANGE_ANGLES:
        x, y = polar(S.FLANGE_PCD / 2, a)
        top = z1 - S.M3_HEAD_H
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, top, z1 + 1, x, y)]
        P.add_screw(
            sc,
            hw,
            (x, y, top),
            (0, 0, -1),
            top - z0,
            top - z0 + P.FACE_INSERT_DEPTH,
            "insert",
            "gripper lever -> gripper module cap",
        )
    return PartModel(
        "gripper_lever", P.single_solid(P.cut_all(solid, holes), "gripper_lever"), hw, "gripper", sc
    )


# -- base and camera mount -------------------------------------------------------------------------------

MAST_XY = (-PLATE_T - 16.0, 0.0)
MAST_R = 10.0
MAST_TOP = 35.0  # the mast stands 200 mm: its socket can sit low
BOARD_Z = -75.0  # the board's centre on the plate's back, below the mast, between the mounts
BOARD_HOLES = ((-20.0, -20.0), (20.0, -20.0), (-20.0, 20.0), (20.0, 20.0))  # y, z about BOARD_Z


def base_frame(pl: O.Placement | None = None) -> PartModel:
    """Back plate on the vest, a boss for each arm's mount where the operator model puts it, and on the
    plate's back (never between the plate and the wearer) the board's standoffs and the camera's socket."""
    pl = pl or default_placement()
    hw: Counter = Counter()
    sc: list = []
    mounts = [pl.frame("left"), pl.frame("right")]
    y_half = max(abs(m[1, 3]) for m in mounts) + S.FLANGE_R + 12
    z_lo = min(m[2, 3] for m in mounts) - S.FLANGE_R - 12
    z_hi = max(BOARD_Z + 45, MAST_TOP)
    plate = box(-PLATE_T, 0, -y_half, y_half, z_lo, z_hi)
    parts = [plate]
    holes = []
    for m in mounts:
        c, n, xd = m[:3, 3], m[:3, 2], m[:3, 0]
        parts.append(disc(S.FLANGE_R + 3, c - n * BOSS_T, n, BOSS_T, xd))
        # a web from the plate's back to the boss, kept behind the mount face (the linkage's flange sits
        # on it; a mount facing sideways would otherwise have the web stand 14 mm proud of it)
        behind = Plane(origin=tuple(c), z_dir=tuple(-n))
        keep = Solid.make_box(2000, 2000, 2000, behind).translate((behind.x_dir + behind.y_dir) * -1000)
        web = box(c[0] - 10, -PLATE_T + 1, c[1] - 14, c[1] + 14, c[2] - 14, c[2] + 14)
        parts.append(P.single_solid(web.intersect(keep), "base web"))
        yd = np.cross(n, xd)
        for a in P.FLANGE_ANGLES:  # inserts for linkage 0's flange
            ca, sa = math.cos(math.radians(a)), math.sin(math.radians(a))
            p = c + (ca * xd + sa * yd) * (S.FLANGE_PCD / 2)
            holes.append(disc(S.M3_INSERT_R, p + n, -n, P.FACE_INSERT_DEPTH + 1))
            hw["insert_m3"] += 1
        holes.append(disc(P.NOTCH_R, c + xd * (S.FLANGE_R + 3) + n, -n, BOSS_T + 1))
    # camera mast socket, behind the plate at the top centre
    mx, my = MAST_XY
    socket_r = MAST_R + 7.0  # the nut trap in its wall keeps a full wall each side
    parts.append(cyl(socket_r, MAST_TOP - 50, MAST_TOP, mx, my))
    parts.append(box(mx, -PLATE_T + 1, -6, 6, MAST_TOP - 50, MAST_TOP))
    holes.append(cyl(MAST_R + 0.2, MAST_TOP - 40, MAST_TOP + 1, mx, my))
    holes.append(
        Solid.make_cylinder(
            S.M4_CLEAR_R, 20, Plane(origin=(mx - socket_r - 1, my, MAST_TOP - 15), z_dir=(1, 0, 0))
        )
    )
    holes.append(box(mx - MAST_R - 5.1, mx - MAST_R - 1.9, my - 3.8, my + 3.8, MAST_TOP - 19, MAST_TOP + 1))
    hw["thumb_screw_m4"] += 1
    hw["nut_m4"] += 1
    for y, z in BOARD_HOLES:  # the board on standoffs, on the plate's back face
        holes.append(
            Solid.make_cylinder(
                S.M3_INSERT_R, 5.0, Plane(origin=(-PLATE_T - 1, y, BOARD_Z + z), z_dir=(1, 0, 0))
            )
        )
        hw["insert_m3"] += 1
        hw["standoff_m3x10"] += 1
        hw["screw_m3x6"] += 1  # holds the board on the standoff
    for y in (-y_half + 18, y_half - 18):  # slots for the vest straps
        for z in (z_lo + 15, z_hi - 15):
            holes.append(box(-PLATE_T - 1, 1, y - 3, y + 3, z - 14, z + 14))
    hw["strap_25mm"] += 2  # one strap through each pair of slots on a side
    solid = P.cut_all(P.fuse_all(parts), holes)
    return PartModel(
        "base_frame", P.single_solid(solid, "base_frame"), hw, "base and vest", sc, profile="base"
    )


def camera_parts() -> list[PartModel]:
    """Mast (height), collar (swivel), slotted arm (reach) and tilt plate with the 1/4"-20 camera screw."""
    mast = cyl(MAST_R, 0, 200)
    mast_flat = box(MAST_R - 1.5, MAST_R + 1, -MAST_R, MAST_R, -1, 201)  # flat for the thumb screws
    mast_m = PartModel(
        "camera_mast",
        P.single_solid(P.cut_all(mast, [mast_flat]), "camera_mast"),
        Counter(),
        "camera mount",
        fits=[P.Fit("camera mast in the base's socket", "sliding", 0.2)],
        profile="light",
    )
    hw_c: Counter = Counter({"thumb_screw_m4": 2, "nut_m4": 2})
    collar = P.fuse_all([cyl(MAST_R + 8, 0, 30), box(0, 40, -10, 10, 0, 30)])
    collar = P.cut_all(
        collar,
        [
            cyl(MAST_R + 0.3, -1, 31),
            Solid.make_cylinder(S.M4_CLEAR_R, 20, Plane(origin=(0, 0, 15), z_dir=(-1, 0, 0))),
            box(-14.8, -11.5, -3.8, 3.8, 11, 31),  # nut trap: mast clamp (full walls each side)
            box(16, 41, -4.2, 4.2, 8, 31),  # arm socket
            Solid.make_cylinder(S.M4_CLEAR_R, 30, Plane(origin=(30, -15, 19.5), z_dir=(0, 1, 0))),
            box(27, 33, 5.4, 8.6, 16, 31),  # nut trap: arm clamp (full walls to the socket and the outside)
        ],
    )
    collar_m = PartModel(
        "camera_collar",
        P.single_solid(collar, "camera_collar"),
        hw_c,
        "camera mount",
        fits=[
            P.Fit("camera collar on the mast", "sliding", 0.3),
            P.Fit("camera arm in the collar", "sliding", 0.2),
        ],
        profile="light",
    )
    arm = P.fuse_all(
        [box(0, 160, -4, 4, 0, 23), cyl(11.5, -4, 4, 160, 0).rotate(Axis.X, 90).translate((0, 0, 11.5))]
    )
    arm = P.cut_all(
        arm,
        [
            box(20, 130, -5, 5, 9, 14),  # reach slot for the clamp screw
            Solid.make_cylinder(S.M4_CLEAR_R, 12, Plane(origin=(160, -6, 11.5), z_dir=(0, 1, 0))),
        ],
    )
    arm_m = PartModel(
        "camera_arm", P.single_solid(arm, "camera_arm"), Counter(), "camera mount", profile="light"
    )
    hw_t: Counter = Counter({"bolt_m4x25": 1, "wing_nut_m4": 1, "camera_screw_1_4_20": 1})
    tilt = P.fuse_all([box(-30, 30, -25, 25, 0, 5), box(-8, 8, -12, -5, -24, 0), box(-8, 8, 5, 12, -24, 0)])
    tilt = P.cut_all(
        tilt,
        [
            cyl(3.4, -1, 6),  # 1/4"-20 camera screw
            Solid.make_cylinder(S.M4_CLEAR_R, 30, Plane(origin=(0, -15, -14), z_dir=(0, 1, 0))),
        ],
    )
    tilt_m = PartModel(
        "camera_tilt_plate", P.single_solid(tilt, "camera_tilt_plate"), hw_t, "camera mount", profile="light"
    )
    return [mast_m, collar_m, arm_m, tilt_m]


def tolerance_coupon() -> PartModel:
    """Print first: one hole of each fit the parts rely on, to check the printer holds them (labelled in
    the guide, left to right): M3 clearance, insert, ball seat, shaft clamp bore, shaft clearance, the
    encoder spigot (to ream to 12 mm), and the camera mast's socket."""
    holes_d = [
        2 * S.M3_CLEAR_R,
        2 * S.M3_INSERT_R,
        S.BALL_D + 2 * S.BALL_SEAT_CLEAR,
        2 * (S.ENC_SHAFT_R + P.HUB_BORE_CLEAR),
        2 * (S.ENC_SHAFT_R + P.SHAFT_CLEAR),
        2 * (S.ENC_BOSS_R - 0.15),
        2 * (MAST_R + 0.2),
    ]
    x, holes = 6.0, []
    for d in holes_d:
        x += d / 2 + 3
        holes.append(cyl(d / 2, -1, 6, x, 0))
        x += d / 2
    plate = box(0, x + 6, -14, 14, 0, 5)
    return PartModel(
        "tolerance_coupon",
        P.single_solid(P.cut_all(plate, holes), "tolerance_coupon"),
        Counter(),
        "printing",
        profile="module",
    )


def build(
    robot_name: str,
    scale: float | None = None,
    size: bool = True,
    operator: str = "median",
    limit: bool = True,
) -> Exo:
    """The exoskeleton for one arm model and wearer, at `scale` (default: the model's exo_scale); `size`
    sizes every linkage's rod from the load case."""
    scale = default_scale(robot_name) if scale is None else scale
    if not 0.3 <= scale <= 1.5:
        raise ValueError(f"scale {scale} is outside 0.3..1.5; 0.8 is the paper's (80 % of the robot)")
    from . import loads  # the load case needs the assembly

    r = K.robot(robot_name)
    arm = build_arm(r, scale)
    op = O.preset(operator)
    pl = O.place(r, scale, op)
    exo = Exo(
        r,
        scale,
        arm,
        P.joint_module(),
        [gripper_handle(), gripper_lever()],
        [base_frame(pl), tolerance_coupon()],
        camera_parts(),
        pl,
        op,
    )
    if size:  # the linkages' own mass changes their moments: size twice
        for _ in range(2):
            radii, plates = loads.size_linkages(exo)
            built = [(ln.rod_r, ln.flange_t) for ln in exo.arm.linkages]
            if list(zip(radii, plates, strict=True)) == built:
                break
            exo.arm = build_arm(r, scale, radii, plates)
    from .generate import limit_to_collision_free

    if not limit:
        return exo
    exo.notes.append(f"collision-free ranges (deg, from zero): {limit_to_collision_free(exo)}")
    return exo


def mirrored(solid: Solid) -> Solid:
    return mirror(solid, about=Plane.XZ)


def gripper_setting() -> limiter.LimiterSetting:
    lo, hi = GRIPPER_RANGE_DEG
    return limiter.setting(math.radians(lo), math.radians(hi))
