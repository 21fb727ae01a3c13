"""Mass and load case of one arm, from the model: printed volumes (as sliced) x density plus bought parts,
the worst static moments over the limiter ranges, and the stresses they put in each printed load path.

Frames: an arm's own base frame (its mount face on the base, mm), gravity along the exoskeleton base's -z.
Bodies: body 0 is the arm's base (fixed), body i turns with joint i; body n + 1 is the gripper lever.

Load case: the wearer holds the handle. The arm hangs between the vest and the hand: at every pose the hand
lifts the grip (straight up, at most the arm's weight) by what leaves the joints the least torque about their
axes (what the friction pivots and the stops would otherwise have to hold, least squares), and each section
carries the weight beyond it less that lift's moment. The limiter's stops are loaded as if the hand let go
(stop_loads).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import assembly as A
from . import kinematics as K
from . import spec as S
from .parts import PartModel


@dataclass
class Lump:
    name: str
    kg: float
    com: np.ndarray  # mm, in its body's frame
    body: int


@dataclass
class ArmMass:
    lumps: list[Lump] = field(default_factory=list)

    @property
    def kg(self) -> float:
        return sum(lp.kg for lp in self.lumps)

    def by_body(self, n_bodies: int) -> list[tuple[float, np.ndarray]]:
        out = []
        for b in range(n_bodies):
            ls = [lp for lp in self.lumps if lp.body == b]
            m = sum(lp.kg for lp in ls)
            c = sum((lp.kg * lp.com for lp in ls), np.zeros(3)) / m if m > 0 else np.zeros(3)
            out.append((m, c))
        return out


def printed_volume(solid, profile: str) -> float:
    """Plastic a slicer lays down (mm^3): a solid skin over the surface (the profile's perimeters or its top
    and bottom layers, the thicker: an upper bound) plus infill."""
    p = S.PROFILES[profile]
    v = solid.volume
    shell = min(v, solid.area * p.skin_mm)
    return shell + p.infill * (v - shell)


def part_kg(pm: PartModel) -> float:
    return printed_volume(pm.solid, pm.profile) / 1000.0 * S.PLA_DENSITY_G_CM3 / 1000.0


def hardware_kg(hw) -> float:
    g = 0.0
    for item, n in hw.items():
        if item.startswith(("screw_m3x", "button_m3x")):
            g += n * S.screw_mass_g(float(item.rsplit("x", 1)[1]))
        else:
            g += n * S.BOUGHT_MASS_G.get(item, 0.0)
    return g / 1000.0


def _centre(solid) -> np.ndarray:
    from build123d import CenterOf

    c = solid.center(CenterOf.MASS)
    return np.array([c.X, c.Y, c.Z])


PRE_SIDE = ("joint_pre_case", "limiter_stop_disc")  # turn with the parent body


def module_lumps(
    exo: A.Exo,
) -> tuple[list[tuple[str, float, np.ndarray]], list[tuple[str, float, np.ndarray]]]:
    """One module's (name, kg, centre in the module frame) for its pre side and its post side."""
    pre, post = [], []
    for pm in exo.module_parts:
        kg = part_kg(pm) + hardware_kg(pm.hardware)
        (pre if pm.name in PRE_SIDE else post).append((pm.name, kg, _centre(pm.solid)))
    enc_z = S.STOP_DISC_Z[0] - S.ENC_LEN / 2
    pre.append(("encoder", S.encoder_body_mass_g(S.ENC_PIGTAIL_M) / 1000, np.array([0, 0, enc_z])))
    pre.append(("damping_pivot", S.PIVOT_MASS_G / 1000, np.zeros(3)))
    return pre, post


def arm_mass(exo: A.Exo, harness_m: float = 0.0) -> ArmMass:
    """Every lump of the left arm in its body's frame (the right arm is its mirror image)."""
    arm = exo.arm
    n = exo.robot.dof
    pre, post = module_lumps(exo)
    out = ArmMass()
    for i, (o, mod) in enumerate(zip(arm.joint_origins[:-1], arm.modules, strict=True), 1):
        for name, kg, c in pre:  # fixed to the parent, at the joint's origin
            out.lumps.append(Lump(f"{name}{i}", kg, (o @ mod.placement @ np.append(c, 1))[:3], i - 1))
        for name, kg, c in post:
            out.lumps.append(Lump(f"{name}{i}", kg, (mod.placement @ np.append(c, 1))[:3], i))
        balls = mod.setting.balls * S.BOUGHT_MASS_G["steel_ball_5mm"] / 1000
        out.lumps.append(Lump(f"balls{i}", balls, (o @ mod.placement)[:3, 3], i - 1))
    for ln in arm.linkages:
        for pc in ln.pieces:
            kg = part_kg(pc) + hardware_kg(pc.hardware)
            out.lumps.append(Lump(pc.name, kg, _centre(pc.solid), ln.index))
    flange = arm.joint_origins[-1]
    g = flange @ A.gripper_module_frame()
    handle, lever = exo.gripper_parts
    out.lumps.append(
        Lump(
            "gripper_handle",
            part_kg(handle) + hardware_kg(handle.hardware),
            (flange @ np.append(_centre(handle.solid), 1))[:3],
            n,
        )
    )
    for name, kg, c in pre:
        out.lumps.append(Lump(f"{name}_gripper", kg, (g @ np.append(c, 1))[:3], n))
    for name, kg, c in post:
        out.lumps.append(Lump(f"{name}_gripper", kg, (g @ np.append(c, 1))[:3], n + 1))
    out.lumps.append(
        Lump(
            "gripper_lever",
            part_kg(lever) + hardware_kg(lever.hardware),
            (g @ np.append(_centre(lever.solid), 1))[:3],
            n + 1,
        )
    )
    if harness_m > 0:  # spread along the arm, one share per module
        share = harness_m * S.CABLE_G_PER_M / 1000 / (n + 1)
        for i, (o, mod) in enumerate(zip(arm.joint_origins[:-1], arm.modules, strict=True), 1):
            out.lumps.append(Lump(f"harness{i}", share, (o @ mod.placement)[:3, 3], i - 1))
        out.lumps.append(Lump("harness_gripper", share, g[:3, 3], n))
    return out


def body_frames(exo: A.Exo, q: np.ndarray, q_grip: float = 0.0) -> list[np.ndarray]:
    """Frames of bodies 0..n+1 in the arm's base frame (mm) at joint angles q (rad)."""
    arm = exo.arm
    t = np.eye(4)
    frames = [t]
    for o, jt, qi in zip(arm.joint_origins[:-1], exo.robot.joints, q, strict=True):
        t = t @ o @ K.transform(K.axis_angle(np.array(jt.axis), qi))
        frames.append(t)
    g = t @ arm.joint_origins[-1] @ A.gripper_module_frame()
    frames.append(
        g
        @ K.transform(K.axis_angle(np.array([0, 0, 1.0]), q_grip))
        @ np.linalg.inv(A.gripper_module_frame())
        @ np.linalg.inv(arm.joint_origins[-1])
    )
    return frames


def gravity_in_arm(exo: A.Exo, side: str = "left") -> np.ndarray:
    """Gravity direction (unit) in the arm's base frame: the exoskeleton's base is upright on the wearer."""
    base = A.arm_base_frame(side, exo.placement)
    return base[:3, :3].T @ np.array([0.0, 0.0, -1.0])


@dataclass
class JointLoad:
    axis_nm: float  # worst moment about the joint axis (what the pivot's friction or the stop must hold)
    bend_nm: float  # worst moment across the joint (through the pivot and the cases)


def _distal_moment(kg: np.ndarray, pos: np.ndarray, about: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Gravity's moment (N m) about `about` of point masses kg at pos (mm): sum m (p - a) x g."""
    lever = (kg[:, None] * (pos - about)).sum(axis=0) / 1000.0
    return np.cross(lever, S.G * g)


HANDLE_GRIP_Z = 55.0  # mm along the flange: where the hand holds the grip bar


def grip_position(exo: A.Exo, frames: list[np.ndarray]) -> np.ndarray:
    n = exo.robot.dof
    return (frames[n] @ exo.arm.joint_origins[-1] @ np.array([0, 0, HANDLE_GRIP_Z, 1.0]))[:3]


def _joint_axes(exo: A.Exo, frames: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each arm joint's (point on its axis, axis) in the arm's base frame (mm)."""
    out = []
    for i, jt in enumerate(exo.robot.joints, 1):
        f = frames[i]
        out.append(((f @ exo.arm.modules[i - 1].placement)[:3, 3], f[:3, :3] @ np.asarray(jt.axis, float)))
    return out


def hand_force(
    exo: A.Exo, frames: list[np.ndarray], body: np.ndarray, kg: np.ndarray, pos: np.ndarray, g: np.ndarray
) -> np.ndarray:
    """The force (N, arm base frame) the holding hand puts on the grip: straight up, between nothing and
    the arm's weight, the lift that leaves the arm joints the least gravity torque about their axes (least
    squares over the joints). A hand that supports, not one that pushes the arm sideways."""
    grip = grip_position(exo, frames)
    rows, rhs = [], []
    for i, (about, axis) in enumerate(_joint_axes(exo, frames), 1):
        sel = body >= i
        rows.append(float(np.cross(axis, grip - about) @ -g) / 1000.0)  # N m of axial torque per N of lift
        rhs.append(-float(_distal_moment(kg[sel], pos[sel], about, g) @ axis))
    a, b = np.array(rows), np.array(rhs)
    lift = float(a @ b / (a @ a)) if float(a @ a) > 1e-12 else 0.0
    weight = S.G * float(kg[body >= 1].sum())
    return -g * min(max(lift, 0.0), weight)


def _hand_moment(force: np.ndarray, grip: np.ndarray, about: np.ndarray) -> np.ndarray:
    return np.cross((grip - about) / 1000.0, force)


def sample_poses(exo: A.Exo, n: int = 400, seed: int = 0) -> np.ndarray:
    """Joint angles inside the limiter ranges: random ones, the zero pose and every joint at its ends."""
    lo = np.array([math.radians(m.joint_range_deg()[0]) for m in exo.arm.modules])
    hi = np.array([math.radians(m.joint_range_deg()[1]) for m in exo.arm.modules])
    rng = np.random.default_rng(seed)
    qs = [np.clip(np.zeros_like(lo), lo, hi)]
    for i in range(len(lo)):
        for v in (lo[i], hi[i], math.pi / 2, -math.pi / 2):
            q = np.clip(np.zeros_like(lo), lo, hi)
            q[i] = np.clip(v, lo[i], hi[i])
            qs.append(q)
    qs += list(rng.uniform(lo, hi, size=(n, len(lo))))
    return np.array(qs)


def world_lumps(mass: ArmMass, frames: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(body, kg, position mm) arrays of every lump at the pose the body frames give."""
    body = np.array([lp.body for lp in mass.lumps])
    kg = np.array([lp.kg for lp in mass.lumps])
    com = np.array([lp.com for lp in mass.lumps])
    pos = np.empty_like(com)
    for b in np.unique(body):
        sel = body == b
        f = frames[b]
        pos[sel] = com[sel] @ f[:3, :3].T + f[:3, 3]
    return body, kg, pos


def joint_loads(exo: A.Exo, mass: ArmMass, qs: np.ndarray) -> list[JointLoad]:
    """Per joint (and the gripper's), the worst moments over the poses qs."""
    n = exo.robot.dof
    g = gravity_in_arm(exo)
    worst = [[0.0, 0.0] for _ in range(n + 1)]
    for q in qs:
        frames = body_frames(exo, q)
        body, kg, pos = world_lumps(mass, frames)
        hand, grip = hand_force(exo, frames, body, kg, pos, g), grip_position(exo, frames)
        for i in range(1, n + 2):  # joint i turns body i (i = n + 1: the gripper)
            f = frames[i]
            if i <= n:
                axis = f[:3, :3] @ np.asarray(exo.robot.joints[i - 1].axis, float)
                about = (f @ exo.arm.modules[i - 1].placement)[:3, 3]
            else:
                gm = frames[n] @ exo.arm.joint_origins[-1] @ A.gripper_module_frame()
                axis, about = gm[:3, 2], gm[:3, 3]
            sel = body >= i
            m = _distal_moment(kg[sel], pos[sel], about, g)
            if i <= n:  # the hand holds the handle, beyond every arm joint; the gripper's lever is free
                m = m + _hand_moment(hand, grip, about)
            t = float(m @ axis)
            worst[i - 1][0] = max(worst[i - 1][0], abs(t))
            worst[i - 1][1] = max(worst[i - 1][1], float(np.linalg.norm(m - t * axis)))
    return [JointLoad(a, b) for a, b in worst]


def linkage_moments(exo: A.Exo, mass: ArmMass, qs: np.ndarray) -> dict[str, list[tuple[float, float]]]:
    """Per linkage, per leg: the worst (bending, torsion) in N m at the leg's proximal end.

    A leg's proximal end carries everything beyond it: the bodies past the linkage's joint and the part of
    the linkage itself past that point (its own mass is lumped at its centre), less the holding hand's
    force at the grip (every linkage lies between the base and the grip)."""
    g = gravity_in_arm(exo)
    out: dict[str, list[list[float]]] = {}
    for q in qs:
        frames = body_frames(exo, q)
        body, kg, pos = world_lumps(mass, frames)
        hand, grip = hand_force(exo, frames, body, kg, pos, g), grip_position(exo, frames)
        for ln in exo.arm.linkages:
            f = frames[ln.index]
            legs = list(zip(ln.points[:-1], ln.points[1:], strict=True))
            rows = out.setdefault(ln.name, [[0.0, 0.0] for _ in legs])
            beyond = body > ln.index
            own = np.array([lp.name.startswith(ln.name) for lp in mass.lumps])
            for k, (a, b) in enumerate(legs):
                a_w = (f @ np.append(a, 1))[:3]
                t_dir = f[:3, :3] @ ((b - a) / max(np.linalg.norm(b - a), 1e-9))
                # the linkage's own mass counts as beyond this section for the part of it farther along
                frac = 1.0 - k / max(len(legs), 1)
                w = np.where(beyond, kg, 0.0) + np.where(own, kg * frac, 0.0)
                m = _distal_moment(w, pos, a_w, g) + _hand_moment(hand, grip, a_w)
                tors = abs(float(m @ t_dir))
                bend = float(np.linalg.norm(m - (m @ t_dir) * t_dir))
                rows[k][0] = max(rows[k][0], bend)
                rows[k][1] = max(rows[k][1], tors)
    return {k: [tuple(r) for r in v] for k, v in out.items()}


@functools.lru_cache(maxsize=512)
def rod_section(r: float, profile: str, flat: bool = True) -> tuple[float, float]:
    """(I_min, J) in mm^4 of a printed round rod's section, the solid where the slicer lays it and the
    profile's infill share elsewhere.

    Standing up (across its layers) each layer is a disc: its perimeters make a solid tube. Lying flat
    (layers along it) a point of the section is solid when it lies within the perimeters' width of the
    outline across its layer, or within the top/bottom layers' depth of the surface above or below it:
    thinner than the perimeters near the top and bottom, and thinnest about 35 deg off them."""
    p = S.PROFILES[profile]
    n = 400
    c = (np.arange(n) + 0.5) / n * 2 * r - r
    x, y = np.meshgrid(c, c)  # y up from the bed
    inside = x**2 + y**2 <= r**2
    if flat:
        across = np.sqrt(np.maximum(r**2 - y**2, 0.0)) - np.abs(x)  # to the outline in this layer
        down = np.sqrt(np.maximum(r**2 - x**2, 0.0)) - np.abs(y)  # to the surface above or below
        solid = (across <= p.shell_mm) | (down <= p.top_bottom_layers * p.layer_mm)
    else:
        solid = np.hypot(x, y) >= r - p.shell_mm
    w = np.where(inside, np.where(solid, 1.0, p.infill), 0.0) * (2 * r / n) ** 2
    ix, iy = float((w * y**2).sum()), float((w * x**2).sum())
    return min(ix, iy), ix + iy


def rod_stress_mpa(bend_nm: float, tors_nm: float, r: float, profile: str, flat: bool = True) -> float:
    """Von Mises stress at the surface of the printed rod (rod_section), bent about its weakest axis."""
    i_min, j = rod_section(r, profile, flat)
    sigma = bend_nm * 1000 * r / i_min
    tau = tors_nm * 1000 * r / j
    return math.hypot(sigma, math.sqrt(3) * tau)


SIZING_RATIO = 0.28  # under the limit: sized on fewer poses and before the rods' own added mass (checks found
# up to 11 % more than the sizing saw)


def bolt_group_force(moment_nm: float, angles_deg, r_mm: float) -> float:
    """Largest screw tension (N) in a ring of screws carrying a bending moment about any diameter
    (F = M y / sum y^2, the worst direction of the moment)."""
    a = np.radians(np.asarray(angles_deg, float))
    worst = 0.0
    for phi in np.radians(np.arange(0.0, 180.0, 1.0)):
        y = r_mm * np.sin(a - phi)
        worst = max(worst, moment_nm * 1000 * float(np.abs(y).max()) / float((y**2).sum()))
    return worst


def rod_radius(bend_nm: float, tors_nm: float, flat: bool, profile: str = "structural") -> float:
    """Smallest rod radius (0.5 mm steps, at least parts.ROD_R) that keeps the stress within the limit of
    the strength its print orientation gives it (lying flat or not, print_flat)."""
    from .parts import ROD_R

    r = ROD_R
    while rod_stress_mpa(bend_nm, tors_nm, r, profile, flat) > SIZING_RATIO * layer_strength(flat) and r < 30:
        r += 0.5
    return r


def layer_strength(flat: bool) -> float:
    """PLA's strength along its layers (a part lying flat on the bed) or across them (standing up)."""
    return S.PLA_STRENGTH_ALONG_MPA if flat else S.PLA_STRENGTH_ACROSS_MPA


def print_flat(ln) -> tuple[list[bool], tuple[bool, bool]]:
    """Whether a linkage's print orientation (printing.linkage_orientation, of its largest piece) lays each
    rod leg, and its (start, end) flange plates, flat: along their layers (layer_strength).

    A leg lying within FLAT_DEG of the bed has its layers along it. A flange plate bends along its layers only
    when it lies within FLAT_DEG of the bed plane: one standing up bends across them somewhere round its
    screw circle, and a linkage printed in pieces is taken as standing up."""
    from . import printing
    from .mesh import to_mesh

    piece = max(ln.pieces, key=lambda p: p.solid.volume)
    verts = to_mesh(piece.solid, 0.5, 0.5).vertices
    legs = list(zip(ln.points[:-1], ln.points[1:], strict=True))
    normals = [-(legs[0][1] - legs[0][0]) / np.linalg.norm(legs[0][1] - legs[0][0])]
    orient = printing.linkage_orientation(verts, legs, normals)
    flat = iter(orient.flat_legs)
    rods = [next(flat) if np.linalg.norm(b - a) > 1e-6 else True for a, b in legs]
    plates = []
    for a, b in (legs[0], legs[-1]):
        n = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)  # a flange's plate is normal to its leg
        lies = abs(float((orient.rot @ n)[2])) >= math.cos(math.radians(printing.FLAT_DEG))
        plates.append(lies and len(ln.pieces) == 1)
    return rods, (plates[0], plates[1])


LINKAGE_INFILL = S.PROFILES["structural"].infill


def plate_skin_mm(profile: str, flat: bool) -> float:
    """Solid plastic on each face of a printed plate: its top and bottom layers when it lies on the bed, its
    perimeters when it stands up (then its faces are walls)."""
    p = S.PROFILES[profile]
    return p.top_bottom_layers * p.layer_mm if flat else p.shell_mm


def plate_strip_stress_mpa(
    force_n: float,
    span_mm: float,
    seat_r_mm: float,
    t_mm: float,
    skin_mm: float,
    infill: float,
    support_r_mm: float | None = None,
) -> float:
    """Bending stress where a screw pulls on a printed plate held a span away (a flange's root cone, a
    case wall): the strip from the screw to the support as a cantilever, as wide as the screw's seat plus
    the span each side (the load spreads at 45 deg): sigma = 6 F a / (b t^2) for a solid plate. A plate held
    at a point (a screw head of radius `support_r_mm`) is no wider there than that. A sliced plate is solid
    only in its skins (plate_skin_mm); its core is infill, which keeps `infill` of its share of the
    section's second moment."""
    width = 2 * seat_r_mm + 2 * span_mm
    if support_r_mm is not None:
        width = min(width, 2 * support_r_mm)
    core = max(0.0, t_mm - 2 * skin_mm)
    kept = (t_mm**3 - (1.0 - infill) * core**3) / t_mm**3
    return 6 * force_n * span_mm / (width * t_mm**2 * kept)


def plate_thickness(pulls: list[tuple[float, float, float, float]]) -> float:
    """Thinnest plate (0.5 mm steps from parts.FLANGE_T) that keeps the strip under every (screw force N,
    span mm, strength MPa, skin mm) within the sizing ratio (plate_strip_stress_mpa). Only thicknesses that
    take stock screw lengths both as a flange and as a splice plate are tried (a linkage is split only once
    it is built); where none is enough, the thickest, and the checks report the stress."""
    from .parts import FLANGE_T, plate_takes_stock_screws

    steps = [float(t) for t in np.arange(FLANGE_T, 20.0, 0.5) if plate_takes_stock_screws(float(t))]
    for t in steps:
        if all(
            plate_strip_stress_mpa(f, a, S.M3_HEAD_R, t, skin, LINKAGE_INFILL) <= SIZING_RATIO * st
            for f, a, st, skin in pulls
        ):
            return t
    return steps[-1]


def plate_pulls(ln, moments: list[tuple[float, float]], flanges: tuple[bool, bool], rod_r: float) -> list:
    """Every printed plate a linkage's screws pull on: (what, where it bends, screw force N, span mm,
    strength MPa, skin mm (plate_skin_mm), bending N m) for its start and end flange and, when it is split,
    its splice plates.
    `moments` are its legs' (bending, torsion), `flanges` whether its plates lie flat (print_flat), `rod_r`
    its rod's radius."""
    from .parts import FLANGE_ANGLES, SPLICE_ANGLES, flange_span_mm, splice_leg, splice_pcd_r

    out = []
    for end, (bend, _), flat in zip(("start", "end"), (moments[0], moments[-1]), flanges, strict=True):
        f = bolt_group_force(bend, FLANGE_ANGLES, S.FLANGE_PCD / 2)
        span = flange_span_mm(rod_r, ln.flared)
        skin = plate_skin_mm("structural", flat)
        out.append(
            (f"{end} flange plate", "between screws and root", f, span, layer_strength(flat), skin, bend)
        )
    if len(ln.pieces) > 1:
        bend = moments[splice_leg(ln.points)][0]
        pcd = splice_pcd_r(rod_r)
        f = bolt_group_force(bend, SPLICE_ANGLES, pcd)
        # the cut leg is the longest, and lies flat: its splice plates stand up
        out.append(
            (
                "splice plates",
                "between bolts and rod",
                f,
                pcd - rod_r,
                layer_strength(False),
                plate_skin_mm("structural", flat=False),
                bend,
            )
        )
    return out


def size_linkages(exo: A.Exo, poses: int = 300) -> tuple[list[float], list[float]]:
    """Per linkage, the rod radius and the flange plates' thickness that keep its worst stress within the
    limit (a third) of the strength its print orientation gives each leg and each plate."""
    from .harness import harness

    mass = arm_mass(exo, harness(exo)["per_arm_m"])  # the mass the checks load it with, cables included
    lm = linkage_moments(exo, mass, sample_poses(exo, poses))
    radii, plates = [], []
    for ln in exo.arm.linkages:
        legs_flat, flanges = print_flat(ln)
        legs = lm[ln.name]
        r = max(rod_radius(b, t, flat) for (b, t), flat in zip(legs, legs_flat, strict=True))
        radii.append(r)
        pulls = [(f, a, st, skin) for _, _, f, a, st, skin, _ in plate_pulls(ln, legs, flanges, r)]
        plates.append(plate_thickness(pulls))
    return radii, plates


def stop_loads(exo: A.Exo, mass: ArmMass, samples: int = 150, seed: int = 2) -> list[float]:
    """Per joint, the worst moment that pushes it into one of its limiter stops while it rests there (N m):
    the joint at its lower or upper stop, the others anywhere in their ranges. A stop never carries a
    moment that pulls the joint away from it."""
    n = exo.robot.dof
    g = gravity_in_arm(exo)
    lo = np.array([math.radians(m.joint_range_deg()[0]) for m in exo.arm.modules])
    hi = np.array([math.radians(m.joint_range_deg()[1]) for m in exo.arm.modules])
    rng = np.random.default_rng(seed)
    worst = [0.0] * n
    for i in range(n):
        for q in rng.uniform(lo, hi, size=(samples, n)):
            for end, sgn in ((lo[i], -1.0), (hi[i], 1.0)):
                q[i] = end
                frames = body_frames(exo, q)
                body, kg, pos = world_lumps(mass, frames)
                f = frames[i + 1]
                axis = f[:3, :3] @ np.asarray(exo.robot.joints[i].axis, float)
                about = (f @ exo.arm.modules[i].placement)[:3, 3]
                sel = body >= i + 1
                t = float(_distal_moment(kg[sel], pos[sel], about, g) @ axis)
                worst[i] = max(worst[i], sgn * t)  # > 0: gravity drives the joint into this stop
    return worst
