"""Generate the arm URDFs and their SRDFs from the published kinematics (FACTS.md).

Run ``python -m airexo_host.robots.generate`` after changing a table below; the generated
files are committed so that loading a robot needs no generator. Collision geometry is one
cylinder per link segment (URDF has no capsule); robot.py turns each into a capsule of the
same radius and length, which covers the cylinder and the joint at each end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PI = math.pi


Segment = tuple[tuple[float, float, float], tuple[float, float, float], float]

# Capsules fitted to the collision meshes of example-robot-data 6.0.0 (BSD-3; Franka's and UR's
# own meshes), expressed in this file's link frames: the smallest-volume one or two capsules
# that hold every mesh vertex, plus 5 mm. Rizon 4 and iiwa 14 have no public meshes here: their
# capsules follow the link segments with radii from the vendors' outer dimensions.
PANDA_FIT: dict[int, list[Segment]] = {
    0: [((-0.03, -0.0013, 0.0659), (-0.0586, -0.0011, 0.0522), 0.1257)],
    1: [
        ((0.0181, -0.1049, 0.0237), (-0.0158, -0.1083, 0.0193), 0.0605),
        ((0.003, -0.038, -0.0138), (-0.0015, 0.0137, -0.1529), 0.0934),
    ],
    2: [
        ((-0.0012, -0.1378, -0.0117), (-0.0046, -0.014, -0.0019), 0.0924),
        ((0.0006, 0.021, 0.1004), (0.0186, 0.0501, 0.0519), 0.0681),
    ],
    3: [((0.0708, 0.0559, -0.0042), (-0.0079, -0.0054, -0.0639), 0.0924)],
    4: [((-0.0116, 0.0053, 0.0569), (-0.0914, 0.067, -0.004), 0.0933)],
    5: [((0.0004, 0.0911, -0.0125), (-0.0018, -0.0034, -0.2153), 0.1016)],
    6: [
        ((-0.009, -0.0103, 0.0277), (0.0413, -0.0421, 0.0364), 0.0742),
        ((0.097, 0.0663, -0.0009), (0.1223, -0.028, -0.0108), 0.0619),
    ],
    7: [((-0.0058, -0.0061, 0.0817), (0.0301, 0.0305, 0.0835), 0.0583)],
}
UR5_FIT: dict[int, list[Segment]] = {
    0: [((0.0011, 0.0358, 0.0064), (0.0003, 0.0007, 0.0066), 0.08)],
    1: [((0.0011, -0.0131, 0.0242), (0.0018, -0.0118, -0.0218), 0.088)],
    2: [((-0.0004, -0.0004, 0.1518), (-0.4247, 0.0003, 0.152), 0.1056)],
    3: [
        ((-0.2879, -0.0015, 0.0172), (-0.0013, 0.0009, 0.031), 0.0771),
        ((-0.3903, -0.0011, 0.0484), (-0.3867, 0.0006, -0.0251), 0.0482),
    ],
    4: [((0.0002, -0.0258, -0.0106), (-0.0003, 0.0356, -0.0059), 0.0577)],
    5: [((0.0009, 0.024, -0.0124), (-0.0003, -0.0339, -0.006), 0.0603)],
    6: [((-0.0002, -0.0056, -0.0102), (-0.0002, -0.001, -0.0097), 0.0512)],
}


@dataclass(frozen=True)
class Joint:
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class Arm:
    name: str
    description: str
    joints: list[Joint]
    flange: tuple[tuple[float, float, float], tuple[float, float, float]]
    radii: list[float]  # capsule radius of link0 .. link(n); link n carries the flange segment
    base_radius: float
    home: tuple[float, ...]
    extra: dict[int, list[Segment]] = field(
        default_factory=dict
    )  # link -> more (p0, p1, radius) in its frame
    fitted: dict[int, list[Segment]] | None = None  # link -> capsules fitted to meshes: replace the above


def _rot(rpy: tuple[float, float, float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _rpy(rot: np.ndarray) -> tuple[float, float, float]:
    pitch = math.atan2(-rot[2, 0], math.hypot(rot[0, 0], rot[1, 0]))
    if abs(math.cos(pitch)) < 1e-9:  # gimbal lock: put everything into yaw
        return 0.0, pitch, math.atan2(-rot[0, 1], rot[1, 1])
    return math.atan2(rot[2, 1], rot[2, 2]), pitch, math.atan2(rot[1, 0], rot[0, 0])


def _dh_joint(a_prev: float, alpha_prev: float, d: float) -> tuple[tuple, tuple]:
    """Origin of joint i in link i-1 from modified-DH terms: Tx(a) Rx(alpha) Tz(d)."""
    rot = _rot((alpha_prev, 0.0, 0.0))
    xyz = np.array([a_prev, 0.0, 0.0]) + rot @ np.array([0.0, 0.0, d])
    return tuple(float(round(v, 6)) for v in xyz), (alpha_prev, 0.0, 0.0)


def _std_dh(d: list[float], a: list[float], alpha: list[float]) -> list[tuple[tuple, tuple]]:
    """Joint origins from standard DH rows (Rz(theta) Tz(d) Tx(a) Rx(alpha)): joint i sits after
    row i-1's Tx(a) Rx(alpha), then Tz(d_i)."""
    out = []
    a_prev, alpha_prev = 0.0, 0.0
    for i in range(len(d)):
        out.append(_dh_joint(a_prev, alpha_prev, d[i]))
        a_prev, alpha_prev = a[i], alpha[i]
    out.append(_dh_joint(a_prev, alpha_prev, 0.0))  # the flange
    return out


def _rizon4() -> Arm:
    # FACTS.md: vendor URDF joint table of Flexiv Rizon 4 (Apache-2.0); flange (0,0,0.081) rpy (0,0,-pi).
    rows = [
        ((0, 0, 0.155), (0, 0, -PI), (0, 0, 1), -2.8798, 2.8798, 2.0944, 123),
        ((0, 0.03, 0.21), (0, 0, 0), (0, 1, 0), -2.3562, 2.3562, 2.0944, 123),
        ((0, 0.035, 0.205), (0, 0, 0), (0, 0, 1), -3.0543, 3.0543, 2.4435, 64),
        ((-0.02, -0.03, 0.19), (0, 0, -PI), (0, 1, 0), -1.9548, 2.7751, 2.4435, 64),
        ((-0.02, 0.025, 0.195), (0, 0, -PI), (0, 0, 1), -3.0543, 3.0543, 4.8869, 39),
        ((0, 0.03, 0.19), (0, 0, 0), (0, 1, 0), -1.4835, 4.6251, 4.8869, 39),
        ((-0.015, 0.073, 0.11), (0, -PI / 2, 0), (0, 0, 1), -3.0543, 3.0543, 4.8869, 39),
    ]
    joints = [Joint(*r) for r in rows]
    return Arm(
        "rizon4",
        "Flexiv Rizon 4 (7 DoF), kinematics from the vendor URDF",
        joints,
        ((0, 0, 0.081), (0, 0, -PI)),
        radii=[0.08, 0.075, 0.07, 0.065, 0.06, 0.055, 0.055, 0.05],
        base_radius=0.09,
        home=(0, 0, 0, 0, 0, 0, 0),
    )


def _panda() -> Arm:
    # Franka Panda: Craig (modified) DH from Franka's documentation; limits and velocities from the datasheet.
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0]
    alpha = [0, -PI / 2, PI / 2, PI / 2, -PI / 2, PI / 2, PI / 2]
    lim = [
        (-2.8973, 2.8973),
        (-1.7628, 1.7628),
        (-2.8973, 2.8973),
        (-3.0718, -0.0698),
        (-2.8973, 2.8973),
        (-0.0175, 3.7525),
        (-2.8973, 2.8973),
    ]
    vel = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
    eff = [87, 87, 87, 87, 12, 12, 12]
    joints = []
    for i in range(7):
        xyz, rpy = _dh_joint(a[i], alpha[i], d[i])
        joints.append(Joint(xyz, rpy, (0, 0, 1), lim[i][0], lim[i][1], vel[i], eff[i]))
    return Arm(
        "panda",
        "Franka Emika Panda (7 DoF), modified DH from the vendor documentation",
        joints,
        ((0, 0, 0.107), (0, 0, 0)),
        radii=[0.08, 0.07, 0.07, 0.065, 0.065, 0.06, 0.055, 0.05],
        base_radius=0.09,
        home=(0, -0.785, 0, -2.356, 0, 1.571, 0.785),
        fitted=PANDA_FIT,
    )


def _ur5() -> Arm:
    # FACTS.md: UR5 standard DH. Six joints: the exoskeleton's seventh encoder is not mapped.
    d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
    a = [0, -0.425, -0.39225, 0, 0, 0]
    alpha = [PI / 2, 0, 0, PI / 2, -PI / 2, 0]
    origins = _std_dh(d, a, alpha)
    vel = [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]
    eff = [150, 150, 150, 28, 28, 28]
    joints = [
        Joint(origins[i][0], origins[i][1], (0, 0, 1), -2 * PI, 2 * PI, vel[i], eff[i]) for i in range(6)
    ]
    return Arm(
        "ur5",
        "Universal Robots UR5 (6 DoF), standard DH from the vendor",
        joints,
        origins[6],
        radii=[0.075, 0.07, 0.065, 0.055, 0.05, 0.05, 0.045],
        base_radius=0.08,
        home=(0, -PI / 2, 0, -PI / 2, 0, 0),
        fitted=UR5_FIT,
    )


def _iiwa14() -> Arm:
    # FACTS.md: KUKA LBR iiwa 14: d1 0.36, d3 0.42, d5 0.40, d7 0.126; +-170/+-120 alternating, J7 +-175 deg.
    deg = PI / 180
    z = [
        (0.1575, (0, 0, 1)),
        (0.2025, (0, 1, 0)),
        (0.2045, (0, 0, 1)),
        (0.2155, (0, -1, 0)),
        (0.1845, (0, 0, 1)),
        (0.2155, (0, 1, 0)),
        (0.081, (0, 0, 1)),
    ]
    lim = [170, 120, 170, 120, 170, 120, 175]
    vel = [1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562]
    eff = [320, 320, 176, 176, 110, 40, 40]
    joints = [
        Joint((0, 0, h), (0, 0, 0), ax, -lim[i] * deg, lim[i] * deg, vel[i], eff[i])
        for i, (h, ax) in enumerate(z)
    ]
    return Arm(
        "iiwa14",
        "KUKA LBR iiwa 14 R820 (7 DoF), link lengths from the vendor datasheet",
        joints,
        ((0, 0, 0.045), (0, 0, 0)),
        radii=[0.085, 0.08, 0.08, 0.075, 0.07, 0.065, 0.06, 0.05],
        base_radius=0.1,
        home=(0, 0, 0, 0, 0, 0, 0),
    )


ARMS = {a.name: a for a in (_rizon4(), _panda(), _ur5(), _iiwa14())}


def _cyl(p0: np.ndarray, p1: np.ndarray, radius: float) -> str:
    v = p1 - p0
    length = float(np.linalg.norm(v))
    mid = (p0 + p1) / 2
    if length < 1e-6:  # a joint with no offset: a short cylinder along z
        half = np.array([0.0, 0.0, radius / 2])
        return _cyl(p0 - half, p0 + half, radius)
    zdir = v / length
    # rotation taking +z onto the segment: axis z x v
    axis = np.cross([0, 0, 1.0], zdir)
    s, c = float(np.linalg.norm(axis)), float(zdir[2])
    if s < 1e-9:
        rot = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / s
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + s * kx + (1 - c) * kx @ kx
    r, p, y = _rpy(rot)
    return (
        f'<collision><origin xyz="{mid[0]:.6f} {mid[1]:.6f} {mid[2]:.6f}" rpy="{r:.6f} {p:.6f} {y:.6f}"/>'
        f'<geometry><cylinder radius="{radius}" length="{length:.6f}"/></geometry></collision>'
    )


def urdf(arm: Arm) -> str:
    n = len(arm.joints)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {arm.description}. Generated by generate.py: edit that. -->",
        f'<robot name="{arm.name}">',
    ]
    for i in range(n + 1):
        nxt = arm.joints[i].xyz if i < n else arm.flange[0]
        segs = []
        if arm.fitted is not None:
            for p0, p1, r in arm.fitted[i]:
                segs.append(_cyl(np.array(p0, float), np.array(p1, float), r))
        else:
            r = arm.base_radius if i == 0 else arm.radii[i]
            segs.append(_cyl(np.zeros(3), np.array(nxt, float), r))
            for p0, p1, r in arm.extra.get(i, []):
                segs.append(_cyl(np.array(p0, float), np.array(p1, float), r))
        geo = "".join(segs)
        vis = geo.replace("<collision>", "<visual>").replace("</collision>", "</visual>")
        lines.append(f'  <link name="link{i}">{vis}{geo}</link>')
    for i, j in enumerate(arm.joints):
        lines.append(
            f'  <joint name="joint{i + 1}" type="revolute">'
            f'<parent link="link{i}"/><child link="link{i + 1}"/>'
            f'<origin xyz="{j.xyz[0]} {j.xyz[1]} {j.xyz[2]}" '
            f'rpy="{j.rpy[0]:.15g} {j.rpy[1]:.15g} {j.rpy[2]:.15g}"/>'
            f'<axis xyz="{j.axis[0]} {j.axis[1]} {j.axis[2]}"/>'
            f'<limit lower="{j.lower}" upper="{j.upper}" velocity="{j.velocity}" '
            f'effort="{j.effort}"/></joint>'
        )
    (fx, fr) = arm.flange
    lines.append('  <link name="flange"/>')
    lines.append(
        f'  <joint name="flange_joint" type="fixed"><parent link="link{n}"/><child link="flange"/>'
        f'<origin xyz="{fx[0]} {fx[1]} {fx[2]}" rpy="{fr[0]:.15g} {fr[1]:.15g} {fr[2]:.15g}"/></joint>'
    )
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def srdf(arm: Arm, margin: float = 0.03, samples: int = 20000, seed: int = 1) -> str:
    """Pairs of one arm's links that are not checked: adjacent links, and pairs whose capsules
    meet by construction (see below)."""
    import pinocchio as pin

    from airexo_host.robot import capsules_from_urdf_geometry

    text = urdf(arm)
    model = pin.buildModelFromXML(text)
    geom = pin.buildGeomFromUrdfString(model, text, pin.COLLISION)
    capsules_from_urdf_geometry(geom)
    link_of = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    n = len(arm.joints)
    idx = {f"link{i}": i for i in range(n + 1)}
    disabled: dict[tuple[str, str], str] = {}
    for i in range(n):
        disabled[(f"link{i}", f"link{i + 1}")] = "Adjacent"
    geom.addAllCollisionPairs()
    data, gdata = model.createData(), pin.GeometryData(geom)
    rng = np.random.default_rng(seed)
    near = {}
    for _ in range(samples):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.computeDistances(model, data, geom, gdata, q)
        for k, cp in enumerate(geom.collisionPairs):
            a, b = link_of[cp.first], link_of[cp.second]
            if a == b:
                continue
            key = tuple(sorted((a, b), key=lambda s: idx[s]))
            near.setdefault(key, 0)
            if gdata.distanceResults[k].min_distance < margin:
                near[key] += 1
    # MoveIt Setup Assistant's rules: pairs inside the margin at the home pose ("Default") or in
    # most random configurations ("Often"; capsules that meet at a joint housing) cannot be
    # checked usefully. Every other pair stays checked, however rarely it came close.
    pin.computeDistances(model, data, geom, gdata, np.array(arm.home, float))
    for k, cp in enumerate(geom.collisionPairs):
        a, b = link_of[cp.first], link_of[cp.second]
        key = tuple(sorted((a, b), key=lambda s: idx[s]))
        if a != b and key not in disabled and gdata.distanceResults[k].min_distance < margin:
            disabled[key] = "Default"
    for key, hits in near.items():
        if key not in disabled and hits > 0.5 * samples:
            disabled[key] = "Often"
    out = [
        '<?xml version="1.0"?>',
        f"<!-- {arm.name}: collision pairs not checked. Generated by generate.py. -->",
        f'<robot name="{arm.name}">',
    ]
    for (a, b), why in sorted(disabled.items(), key=lambda kv: (idx[kv[0][0]], idx[kv[0][1]])):
        out.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>')
    out.append('  <group_state name="home" group="arm">')
    for i, v in enumerate(arm.home):
        out.append(f'    <joint name="joint{i + 1}" value="{v:.6f}"/>')
    out.append("  </group_state>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def main() -> None:
    for arm in ARMS.values():
        (HERE / f"{arm.name}.urdf").write_text(urdf(arm))
        (HERE / f"{arm.name}.srdf").write_text(srdf(arm))
        print(f"wrote {arm.name}.urdf, {arm.name}.srdf")


if __name__ == "__main__":
    main()
