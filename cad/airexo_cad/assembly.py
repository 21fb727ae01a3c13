"""The exoskeleton for one robot: where every module sits, the linkages between them, gripper, base, camera.

Frames (mm): the base frame has x forward, y to the operator's left, z up, origin on the front face of the
back plate. Each arm's base frame is its mount face on the base; the left arm's chain is the robot's at
`scale`, the right arm's is its mirror image through the y = 0 plane (conjugation by S = diag(1, -1, 1)).
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from build123d import Axis, Plane, Solid, mirror

from . import kinematics as K
from . import limiter
from . import parts as P
from . import spec as S
from .parts import PartModel, box, cyl, disc, polar

MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])
MOUNT_CENTRE = np.array([30.0, 100.0, 60.0])  # left mount face centre on the base
GRIPPER_MODULE_Z = 150.0  # gripper module axis, along the flange z (the hand's size: not scaled)
GRIPPER_RANGE_DEG = (0.0, 60.0)  # scissor opening the limiter allows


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
    notes: list[str] = field(default_factory=list)


def arm_base_frame(side: str) -> np.ndarray:
    rot = np.column_stack([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # robot z -> lateral (+y)
    t = K.transform(rot, MOUNT_CENTRE)
    return t if side == "left" else MIRROR @ t @ MIRROR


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
    name: str, index: int, start: tuple, end: tuple, span: float, cases: list[np.ndarray]
) -> Linkage:
    (p0, n0, x0), (p3, n3, x3) = start, end
    pts = P.route(p0, n0, p3, n3, cases)
    hw: Counter = Counter()
    plate0, holes0 = P.flange_plate(p0, n0, x0, hw)
    plate3, holes3 = P.flange_plate(p3, n3, x3, hw)
    # The rod starts inside each plate so the union is one solid.
    rod_pts = [pts[0] + n0 * 1.0, *pts[1:-1], pts[-1] + n3 * 1.0]
    whole = P.fuse_all([plate0, plate3, *P.rod(rod_pts)])
    whole = P.cut_all(whole, holes0 + holes3)
    single = PartModel(name, P.single_solid(whole, name), hw, "linkages")
    if P.fits_bed(single.solid):
        return Linkage(name, index, [single], pts, span)
    # Too long for the bed: cut the longest leg in the middle and bolt the halves through splice plates.
    legs = [(float(np.linalg.norm(b - a)), k) for k, (a, b) in enumerate(itertools.pairwise(pts))]
    _, k = max(legs)
    a, b = pts[k], pts[k + 1]
    d = (b - a) / np.linalg.norm(b - a)
    mid = (a + b) / 2
    halves = []
    for side, tag in ((-1, "a"), (1, "b")):
        hw_h: Counter = Counter()
        plane = Plane(origin=tuple(mid), z_dir=tuple(d * side))
        keep = Solid.make_box(2000, 2000, 2000, plane).translate((plane.x_dir + plane.y_dir) * -1000)
        piece = P.single_solid(whole.intersect(keep), f"{name}{tag}")
        plate, holes = P.splice_plate(mid, d, side, hw_h)
        piece = P.cut_all(piece.fuse(plate).clean(), holes)
        hw_h["screw_m3x10"] += 4  # each half keeps the flange screws of its own end
        halves.append(PartModel(f"{name}{tag}", P.single_solid(piece, f"{name}{tag}"), hw_h, "linkages"))
    for h in halves:
        if not P.fits_bed(h.solid):
            raise RuntimeError(f"{h.name} does not fit the {S.BED_MM} mm bed even after splitting")
    return Linkage(name, index, halves, pts, span)


def build_arm(robot: K.Robot, scale: float) -> Arm:
    origins = [mm_origin(j, scale) for j in robot.joints] + [K.flange_origin(robot, scale * 1000.0)]
    modules = _module_frames(robot, origins)
    links = []
    n = robot.dof
    # Linkage 0: base mount face -> pre face of module 1, in the arm's base frame.
    m1 = origins[0] @ modules[0].placement
    start = (np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]))
    links.append(
        _linkage("link_0", 0, start, _face(m1, S.PRE_FACE_Z), float(np.linalg.norm(origins[0][:3, 3])), [m1])
    )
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
        links.append(_linkage(f"link_{i}", i, start, end, span, cases))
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
    for a in P.FLANGE_ANGLES:  # inserts for the last linkage's flange
        holes.append(cyl(S.M3_INSERT_R, -1, 5.5, *polar(S.FLANGE_PCD / 2, a)))
        hw["insert_m3"] += 1
    g = gripper_module_frame()
    for a in P.FLANGE_ANGLES:  # through the bracket into the module's pre-face inserts
        p = (g @ np.array([*polar(S.FLANGE_PCD / 2, a), S.PRE_FACE_Z, 1.0]))[:3]
        holes.append(disc(S.M3_CLEAR_R, p + np.array([0, 1.0, 0]), (0, -1, 0), 9))
        hw["screw_m3x10"] += 1
    holes.append(disc(12, (0, y_out + 1, zc), (0, -1, 0), 8))  # window for the encoder cable
    holes.append(cyl(10, 12, 100))  # hollow grip: lighter, and the cable can run inside
    return PartModel(
        "gripper_handle", P.single_solid(P.cut_all(solid, holes), "gripper_handle"), hw, "gripper"
    )


def gripper_lever() -> PartModel:
    """Moving scissor blade with a finger loop; bolts to the gripper module's cap (module frame)."""
    hw: Counter = Counter()
    z0, z1 = S.POST_FACE_Z, S.POST_FACE_Z + 6
    plate = cyl(S.FLANGE_R, z0, z1)
    jaw = box(0, 78, -5, 5, z0, z1)
    tip = cyl(5, z0, z1, 78, 0)
    arm_pts = [(-8, 14), (-70, 30), (-74, 22), (-10, 2)]
    lever = P.prism(arm_pts, z0, z1)
    loop = cyl(15, z0, z1, -82, 34)
    solid = P.fuse_all([plate, jaw, tip, lever, loop])
    holes = [cyl(10.5, z0 - 1, z1 + 1, -82, 34)]
    for a in P.FLANGE_ANGLES:
        x, y = polar(S.FLANGE_PCD / 2, a)
        holes += [cyl(S.M3_CLEAR_R, z0 - 1, z1 + 1, x, y), cyl(S.M3_HEAD_R, z1 - 3, z1 + 1, x, y)]
        hw["screw_m3x10"] += 1
    return PartModel("gripper_lever", P.single_solid(P.cut_all(solid, holes), "gripper_lever"), hw, "gripper")


# -- base and camera mount -------------------------------------------------------------------------------

MAST_XY = (-22.0, 0.0)
MAST_R = 10.0
BOARD_HOLES = ((-20.0, 20.0), (20.0, 20.0), (-20.0, 60.0), (20.0, 60.0))  # y, z on the back plate


def base_frame() -> PartModel:
    """Back plate on the vest, side walls the arms bolt to, mast socket for the camera."""
    hw: Counter = Counter()
    plate = box(-6, 0, -100, 100, -80, 80)
    walls = [box(0, 60, 94, 100, 20, 100), box(0, 60, -100, -94, 20, 100)]
    gussets = [box(-6, 60, 94 - 6, 94, 20, 26), box(-6, 60, -94, -88, 20, 26)]
    socket = cyl(MAST_R + 5, 30, 80, *MAST_XY)
    rib = box(-22, -6, -4, 4, 30, 80)
    solid = P.fuse_all([plate, *walls, *gussets, socket, rib])
    holes = [cyl(MAST_R + 0.2, 40, 81, *MAST_XY)]
    # Thumb screw clamping the mast, through a nut trap in the socket.
    holes.append(Solid.make_cylinder(S.M4_CLEAR_R, 20, Plane(origin=(MAST_XY[0], 0, 65), z_dir=(-1, 0, 0))))
    holes.append(box(MAST_XY[0] - 14, MAST_XY[0] - 11, -3.8, 3.8, 61, 81))
    hw["thumb_screw_m4"] += 1
    hw["nut_m4"] += 1
    for side in (1, -1):
        centre = MOUNT_CENTRE * np.array([1, side, 1])
        for a in P.FLANGE_ANGLES:  # inserts for linkage 0's flange, in the wall's outer face
            dx, dz = polar(S.FLANGE_PCD / 2, a)
            p = centre + np.array([dx, 0, -dz])
            holes.append(disc(S.M3_INSERT_R, p + np.array([0, side * 1.0, 0]), (0, -side, 0), 6.5))
            hw["insert_m3"] += 1
    for y, z in BOARD_HOLES:  # STM32 board on standoffs, on the back plate's front face
        holes.append(Solid.make_cylinder(S.M3_INSERT_R, 5.5, Plane(origin=(1, y, z), z_dir=(-1, 0, 0))))
        hw["insert_m3"] += 1
        hw["standoff_m3x10"] += 1
        hw["screw_m3x6"] += 1  # holds the board on the standoff
    for y in (-40.0, 40.0):  # lightening windows either side of the board
        holes.append(box(-7, 1, y - 15, y + 15, -70, 10))
    for y in (-70.0, 70.0):  # slots for the vest straps
        for z in (-60.0, 60.0):
            holes.append(box(-7, 1, y - 14, y + 14, z - 3, z + 3))
    hw["strap_25mm"] += 2  # one strap through each pair of slots on a side
    return PartModel("base_frame", P.single_solid(P.cut_all(solid, holes), "base_frame"), hw, "base and vest")


def camera_parts() -> list[PartModel]:
    """Mast (height), collar (swivel), slotted arm (reach) and tilt plate with the 1/4"-20 camera screw."""
    mast = cyl(MAST_R, 0, 200)
    mast_flat = box(MAST_R - 1.5, MAST_R + 1, -MAST_R, MAST_R, -1, 201)  # flat for the thumb screws
    mast_m = PartModel(
        "camera_mast", P.single_solid(P.cut_all(mast, [mast_flat]), "camera_mast"), Counter(), "camera mount"
    )
    hw_c: Counter = Counter({"thumb_screw_m4": 2, "nut_m4": 2})
    collar = P.fuse_all([cyl(MAST_R + 6, 0, 30), box(0, 40, -10, 10, 0, 30)])
    collar = P.cut_all(
        collar,
        [
            cyl(MAST_R + 0.3, -1, 31),
            Solid.make_cylinder(S.M4_CLEAR_R, 20, Plane(origin=(0, 0, 15), z_dir=(-1, 0, 0))),
            box(-14, -11, -3.8, 3.8, 11, 31),  # nut trap: mast clamp
            box(16, 41, -4.2, 4.2, 8, 31),  # arm socket
            Solid.make_cylinder(S.M4_CLEAR_R, 30, Plane(origin=(30, -15, 19.5), z_dir=(0, 1, 0))),
            box(27, 33, 6.5, 9.5, 16, 31),  # nut trap: arm clamp
        ],
    )
    collar_m = PartModel("camera_collar", P.single_solid(collar, "camera_collar"), hw_c, "camera mount")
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
    arm_m = PartModel("camera_arm", P.single_solid(arm, "camera_arm"), Counter(), "camera mount")
    hw_t: Counter = Counter({"bolt_m4x25": 1, "wing_nut_m4": 1, "camera_screw_1_4_20": 1})
    tilt = P.fuse_all([box(-30, 30, -25, 25, 0, 5), box(-8, 8, -12, -5, -24, 0), box(-8, 8, 5, 12, -24, 0)])
    tilt = P.cut_all(
        tilt,
        [
            cyl(3.4, -1, 6),  # 1/4"-20 camera screw
            Solid.make_cylinder(S.M4_CLEAR_R, 30, Plane(origin=(0, -15, -14), z_dir=(0, 1, 0))),
        ],
    )
    tilt_m = PartModel("camera_tilt_plate", P.single_solid(tilt, "camera_tilt_plate"), hw_t, "camera mount")
    return [mast_m, collar_m, arm_m, tilt_m]


def build(robot_name: str, scale: float = 0.8) -> Exo:
    if not 0.3 <= scale <= 1.5:
        raise ValueError(f"scale {scale} is outside 0.3..1.5; 0.8 is the paper's (80 % of the robot)")
    r = K.robot(robot_name)
    arm = build_arm(r, scale)
    return Exo(
        r, scale, arm, P.joint_module(), [gripper_handle(), gripper_lever()], [base_frame()], camera_parts()
    )


def mirrored(solid: Solid) -> Solid:
    return mirror(solid, about=Plane.XZ)


def gripper_setting() -> limiter.LimiterSetting:
    lo, hi = GRIPPER_RANGE_DEG
    return limiter.setting(math.radians(lo), math.radians(hi))
