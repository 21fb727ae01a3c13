"""Write everything for one arm model: STL (in print orientation) + STEP per printed part, print plates, the
exoskeleton URDF (mesh visuals, simple collision shapes, inertials from the model, the limiter's limits),
the limiter table, the harness and power budget, and the bill of materials."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from build123d import Solid, export_step

from . import assembly as A
from . import bom as B
from . import harness as H
from . import kinematics as K
from . import loads as L
from . import printing as PR
from . import spec as S
from .mesh import to_mesh, write_stl
from .parts import PartModel

STEP_TIMESTAMP = "2000-01-01T00:00:00"  # fixed, so regenerating does not churn the files
GRIPPER_BUS_ID = 8  # the encoder bus: ids 1-7 joints, 8 gripper (a 6-joint arm leaves 7 unused)


@dataclass
class Printed:
    model: PartModel
    copies: int
    side: str  # "both" (same part on each arm), "L", "R" or "-" (one per exoskeleton)
    home: str  # frame its coordinates are in
    legs: list | None = None  # rod legs (linkages), in the part's frame

    @property
    def file_stem(self) -> str:
        return self.model.name if self.side in ("both", "-") else f"{self.model.name}_{self.side}"


def _mirror_model(m: PartModel) -> PartModel:
    return PartModel(m.name, A.mirrored(m.solid), m.hardware, m.role, m.screws, m.fits, m.profile)


def inventory(exo: A.Exo) -> list[Printed]:
    modules_per_arm = exo.robot.dof + 1  # + the gripper's
    out = [Printed(m, 2 * modules_per_arm, "both", "joint module") for m in exo.module_parts]
    mir = np.array([1.0, -1.0, 1.0])
    for link in exo.arm.linkages:
        home = "arm base" if link.index == 0 else f"joint {link.index}"
        legs = list(zip(link.points[:-1], link.points[1:], strict=True))
        for piece in link.pieces:
            out.append(Printed(piece, 1, "L", home, legs))
            out.append(Printed(_mirror_model(piece), 1, "R", home, [(a * mir, b * mir) for a, b in legs]))
    for g in exo.gripper_parts:
        home = "flange" if g.name == "gripper_handle" else "gripper module"
        out.append(Printed(g, 1, "L", home))
        out.append(Printed(_mirror_model(g), 1, "R", home))
    out += [Printed(m, 1, "-", "base") for m in exo.base_parts + exo.camera_parts]
    return out


def orientation(p: Printed, verts: np.ndarray) -> PR.Orientation:
    if p.legs is not None:
        normals = [-(p.legs[0][1] - p.legs[0][0]) / max(np.linalg.norm(p.legs[0][1] - p.legs[0][0]), 1e-9)]
        return PR.linkage_orientation(verts, p.legs, normals)
    rot, sup, note = PR.FIXED[p.model.name]
    return PR.Orientation(rot, sup, note, [])


# -- counts for the bill of materials -----------------------------------------------------------------------


def counts(exo: A.Exo, items: list[Printed], harness_m: float) -> tuple[Counter, dict[str, set[str]], float]:
    c: Counter = Counter()
    used: dict[str, set[str]] = {}
    volume_mm3 = 0.0
    plastic_mm3 = 0.0
    for p in items:
        volume_mm3 += p.model.solid.volume * p.copies
        plastic_mm3 += L.printed_volume(p.model.solid, p.model.profile) * p.copies
        for k, v in p.model.hardware.items():
            c[k] += v * p.copies
            used.setdefault(k, set()).add(p.model.name)
    nodes = exo.robot.dof + 1
    n_modules = 2 * nodes
    for item, n, where in (
        ("encoder", n_modules, "joint module (pre-joint)"),
        ("damping_pivot", n_modules, "joint module (stop disc / post-joint)"),
        ("header_xh4", 2 * n_modules, "T-tap at every encoder: IN and OUT (step 7)"),
        ("tap_board", n_modules, "T-tap at every encoder (step 7)"),
        ("housing_xh4", 2 * 2 * nodes, "both ends of every harness segment (step 7)"),
        ("crimp_xh", 8 * 2 * nodes, "both ends of every harness segment (step 7)"),
        ("zip_tie", 2 * 3 * len(exo.arm.linkages), "cable along the linkages (step 7)"),
    ):
        c[item] += n
        used.setdefault(item, set()).add(where)
    balls = sum(m.setting.balls for m in exo.arm.modules) + A.gripper_setting().balls
    c["steel_ball_5mm"] += 2 * balls
    used.setdefault("steel_ball_5mm", set()).add("limiter_stop_disc seats (step 3)")
    c["cable_4core"] += round(2 * harness_m, 1)
    used.setdefault("cable_4core", set()).add(
        "RS-485 daisy chain along each arm, lengths in harness.json (step 7)"
    )
    mass_kg = plastic_mm3 / 1000.0 * S.PLA_DENSITY_G_CM3 * (1 + S.PRINT_WASTE_FRACTION) / 1000
    c["pla_filament"] += round(mass_kg, 3)
    used.setdefault("pla_filament", set()).add(
        "all printed parts, as sliced with each part's profile (step 1)"
    )
    return c, used, volume_mm3


FIXED = {
    "vest": (1, "base and vest (step 6)"),
    "stm32f405_board": (1, "wiring (step 7): firmware/README.md"),
    "rs485_transceiver": (2, "wiring (step 7): one per arm bus"),
    "can_transceiver": (1, "wiring (step 7): CAN1"),
    "usb_serial": (1, "wiring (step 7): host link, 2 Mbaud"),
    "psu_5v": (1, "power (step 7): 5 V for the encoders and the board"),
    "usb_c_breakout": (1, "power (step 7): the 5 V input"),
    "resistor_120r": (2, "wiring (step 7): the plug in each arm's last OUT header"),
    "resistor_10k": (2, "wiring (step 7): DE pull-down on each transceiver"),
    "dupont_wires": (1, "wiring (step 7): board to transceivers"),
}


def bill(exo: A.Exo, items: list[Printed], harness_m: float) -> list[B.Line]:
    c, used, _ = counts(exo, items, harness_m)
    return B.lines(c, used, FIXED)


# -- URDF of the exoskeleton --------------------------------------------------------------------------------


def _origin(el: ET.Element, t: np.ndarray, mm: bool = True) -> None:
    k = 1e-3 if mm else 1.0
    xyz = t[:3, 3] * k
    rpy = K.matrix_rpy(t[:3, :3])
    ET.SubElement(el, "origin", xyz=" ".join(f"{v:.9g}" for v in xyz), rpy=" ".join(f"{v:.9g}" for v in rpy))


def _cylinder(
    link: ET.Element, tag: str, a: np.ndarray, b: np.ndarray, r_mm: float, colour: str | None
) -> None:
    d = b - a
    n = float(np.linalg.norm(d))
    if n < 1e-6:
        return
    el = ET.SubElement(link, tag)
    _origin(el, K.transform(K.align_z(d / n), (a + b) / 2))
    ET.SubElement(
        ET.SubElement(el, "geometry"), "cylinder", radius=f"{r_mm / 1000:.4f}", length=f"{n / 1000:.4f}"
    )
    if colour:
        ET.SubElement(el, "material", name=colour)


def _mesh_visual(link: ET.Element, stem: str, pose: np.ndarray, print_t: np.ndarray, colour: str) -> None:
    """The part's STL (written in print orientation, mm) placed at `pose` in the link (mm)."""
    vis = ET.SubElement(link, "visual")
    _origin(vis, pose @ np.linalg.inv(print_t))
    ET.SubElement(
        ET.SubElement(vis, "geometry"), "mesh", filename=f"stl/{stem}.stl", scale="0.001 0.001 0.001"
    )
    ET.SubElement(vis, "material", name=colour)


def _module_collision(link: ET.Element, frame: np.ndarray, conj) -> None:
    a = (frame @ np.array([0, 0, S.PRE_FACE_Z, 1.0]))[:3]
    b = (frame @ np.array([0, 0, S.POST_FACE_Z, 1.0]))[:3]
    _cylinder(link, "collision", a, b, S.CASE_R, None)


def _inertial(link: ET.Element, lumps: list[tuple[float, np.ndarray, np.ndarray]]) -> None:
    """Mass, centre and inertia (about the centre, link axes) from (kg, centre mm, inertia kg m^2 about own
    centre in link axes) lumps."""
    m = sum(kg for kg, _, _ in lumps)
    if m <= 0:
        m, c, inertia = 1e-4, np.zeros(3), np.eye(3) * 1e-8
    else:
        c = sum((kg * p for kg, p, _ in lumps), np.zeros(3)) / m
        inertia = np.zeros((3, 3))
        for kg, p, i_own in lumps:
            r = (p - c) / 1000.0
            inertia += i_own + kg * (float(r @ r) * np.eye(3) - np.outer(r, r))
        inertia += np.eye(3) * 1e-9  # keeps a point-mass link positive definite
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=" ".join(f"{v / 1000:.9g}" for v in c), rpy="0 0 0")
    ET.SubElement(el, "mass", value=f"{m:.6g}")
    ET.SubElement(
        el,
        "inertia",
        ixx=f"{inertia[0, 0]:.6g}",
        ixy=f"{inertia[0, 1]:.6g}",
        ixz=f"{inertia[0, 2]:.6g}",
        iyy=f"{inertia[1, 1]:.6g}",
        iyz=f"{inertia[1, 2]:.6g}",
        izz=f"{inertia[2, 2]:.6g}",
    )


def _part_inertia(pm: PartModel) -> tuple[float, np.ndarray, np.ndarray]:
    """(kg, centre mm, inertia about the centre in the part's axes, kg m^2) of a printed part as sliced."""
    kg = L.part_kg(pm) + L.hardware_kg(pm.hardware)
    mesh = to_mesh(pm.solid, 0.5, 0.5)
    props = mesh.mass_properties  # unit density, mm
    scale = kg / props["mass"]
    return kg, np.asarray(props["center_mass"]), np.asarray(props["inertia"]) * scale * 1e-6


def _encoder_inertia() -> tuple[float, np.ndarray]:
    kg = S.encoder_body_mass_g(S.ENC_PIGTAIL_M) / 1000
    r, h = S.ENC_R / 1000, S.ENC_LEN / 1000
    i = np.diag([kg * (3 * r * r + h * h) / 12] * 2 + [kg * r * r / 2])
    return kg, i


def urdf(
    exo: A.Exo, stems: dict[str, tuple[str, np.ndarray]] | None = None, effort: list[float] | None = None
) -> str:
    """Both arms: joints `<side>_joint<i>` in the robot's order, then `<side>_gripper`; limits = limiters.

    stems: part name -> (STL stem, print transform) for mesh visuals (STLs in OUT/stl/); without it the
    visuals are cylinders. effort: per joint, the moment about its axis its limiter is sized for."""
    robot = ET.Element("robot", name=f"airexo_{exo.robot.name}")
    for name, rgba in (
        ("module", "0.25 0.45 0.85 1"),
        ("link", "0.85 0.85 0.82 1"),
        ("base", "0.3 0.3 0.3 1"),
    ):
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=rgba)
    arm = exo.arm
    n = exo.robot.dof
    effort = effort or [1.0] * (n + 1)
    parts = {pm.name: pm for pm in exo.module_parts}
    inert = {name: _part_inertia(pm) for name, pm in parts.items()}
    enc_kg, enc_i = _encoder_inertia()

    def module_lumps(frame: np.ndarray, side_names) -> list:
        out = []
        for name in side_names:
            kg, c, i = inert[name]
            r = frame[:3, :3]
            out.append((kg, (frame @ np.append(c, 1))[:3], r @ i @ r.T))
        return out

    def add_module_visuals(link, frame, names) -> None:
        if not stems:
            return
        for name in names:
            stem, pt = stems[name]
            _mesh_visual(link, stem, frame, pt, "module")

    pre_names = [nm for nm in parts if nm in L.PRE_SIDE]
    post_names = [nm for nm in parts if nm not in L.PRE_SIDE]
    base = ET.SubElement(robot, "link", name="exo_base")
    b_pm = exo.base_parts[0]
    kg, c, i = _part_inertia(b_pm)
    _inertial(base, [(kg, c, i)])
    if stems:
        stem, pt = stems["base_frame"]
        _mesh_visual(base, stem, np.eye(4), pt, "base")
    bb = b_pm.solid.bounding_box()
    ET.SubElement(
        ET.SubElement(ET.SubElement(base, "collision"), "geometry"),
        "box",
        size=f"{(bb.max.X - bb.min.X) / 1000:.4f} {(bb.max.Y - bb.min.Y) / 1000:.4f} "
        f"{(bb.max.Z - bb.min.Z) / 1000:.4f}",
    )
    base.find("collision").insert(
        0,
        ET.Element(
            "origin",
            xyz=f"{(bb.max.X + bb.min.X) / 2000:.4f} "
            f"{(bb.max.Y + bb.min.Y) / 2000:.4f} {(bb.max.Z + bb.min.Z) / 2000:.4f}",
            rpy="0 0 0",
        ),
    )
    for side in ("left", "right"):
        m_side = np.eye(4) if side == "left" else A.MIRROR

        def conj(t: np.ndarray, m_side: np.ndarray = m_side) -> np.ndarray:
            return m_side @ t @ m_side

        def pt_(p: np.ndarray, m_side: np.ndarray = m_side) -> np.ndarray:
            return (m_side @ np.append(p, 1.0))[:3]

        suffix = "L" if side == "left" else "R"
        links = [ET.SubElement(robot, "link", name=f"{side}_link0")]
        lumps: list[list] = [[] for _ in range(n + 2)]
        visuals: list[list] = [[] for _ in range(n + 2)]
        mount = ET.SubElement(robot, "joint", name=f"{side}_mount", type="fixed")
        ET.SubElement(mount, "parent", link="exo_base")
        ET.SubElement(mount, "child", link=f"{side}_link0")
        _origin(mount, A.arm_base_frame(side, exo.placement))
        for i in range(1, n + 2):
            links.append(
                ET.SubElement(robot, "link", name=f"{side}_link{i}" if i <= n else f"{side}_gripper_lever")
            )
        for i, (o, mod) in enumerate(zip(arm.joint_origins[:-1], arm.modules, strict=True), 1):
            f_pre = conj(o @ mod.placement)
            f_post = conj(mod.placement)
            lumps[i - 1] += module_lumps(f_pre, pre_names)
            lumps[i - 1].append(
                (
                    enc_kg,
                    (f_pre @ np.array([0, 0, S.STOP_DISC_Z[0] - S.ENC_LEN / 2, 1]))[:3],
                    f_pre[:3, :3] @ enc_i @ f_pre[:3, :3].T,
                )
            )
            lumps[i - 1].append((S.PIVOT_MASS_G / 1000, f_pre[:3, 3], np.zeros((3, 3))))
            lumps[i] += module_lumps(f_post, post_names)
            visuals[i - 1].append((f_pre, pre_names))
            visuals[i].append((f_post, post_names))
            _module_collision(links[i - 1], f_pre, conj)
        flange = arm.joint_origins[-1]
        g = flange @ A.gripper_module_frame()
        lumps[n] += module_lumps(conj(g), pre_names)
        lumps[n].append(
            (
                enc_kg,
                (conj(g) @ np.array([0, 0, S.STOP_DISC_Z[0] - S.ENC_LEN / 2, 1]))[:3],
                conj(g)[:3, :3] @ enc_i @ conj(g)[:3, :3].T,
            )
        )
        visuals[n].append((conj(g), pre_names))
        _module_collision(links[n], conj(g), conj)
        lumps[n + 1] += module_lumps(K.transform(conj(g)[:3, :3], np.zeros(3)), post_names)
        visuals[n + 1].append((K.transform(conj(g)[:3, :3], np.zeros(3)), post_names))
        for ln in arm.linkages:
            owner = ln.index
            for pc in ln.pieces:
                kg, c, i_own = _part_inertia(pc)
                if side == "right":
                    c = c * np.array([1, -1, 1])
                    i_own = A.MIRROR[:3, :3] @ i_own @ A.MIRROR[:3, :3]
                lumps[owner].append((kg, c, i_own))
                if stems:
                    stem, ptr = stems[f"{pc.name}_{suffix}"]
                    _mesh_visual(links[owner], stem, np.eye(4), ptr, "link")
            for a, b in zip(ln.points[:-1], ln.points[1:], strict=True):
                _cylinder(links[owner], "collision", pt_(a), pt_(b), ln.rod_r, None)
            if not stems:
                for a, b in zip(ln.points[:-1], ln.points[1:], strict=True):
                    _cylinder(links[owner], "visual", pt_(a), pt_(b), ln.rod_r, "link")
        handle, lever = exo.gripper_parts
        kg, c, i_own = _part_inertia(handle)
        m3 = A.MIRROR[:3, :3]
        if side == "right":
            i_own = m3 @ i_own @ m3
        fl = conj(flange)
        lumps[n].append(
            (
                kg,
                (fl @ np.append(c * ([1, -1, 1] if side == "right" else 1), 1))[:3],
                fl[:3, :3] @ i_own @ fl[:3, :3].T,
            )
        )
        _cylinder(
            links[n],
            "collision",
            pt_((flange @ np.array([0, 0, 5.0, 1]))[:3]),
            pt_((flange @ np.array([0, 0, 106.0, 1]))[:3]),
            15.0,
            None,
        )
        kg, c, i_own = _part_inertia(lever)
        if side == "right":
            i_own = m3 @ i_own @ m3
        gl = K.transform(conj(g)[:3, :3], np.zeros(3))
        lumps[n + 1].append(
            (
                kg,
                (gl @ np.append(c * ([1, -1, 1] if side == "right" else 1), 1))[:3],
                gl[:3, :3] @ i_own @ gl[:3, :3].T,
            )
        )
        if stems:
            stem, ptr = stems[f"gripper_handle_{suffix}"]
            _mesh_visual(links[n], stem, fl, ptr, "link")
            stem, ptr = stems[f"gripper_lever_{suffix}"]
            _mesh_visual(links[n + 1], stem, gl, ptr, "link")
            for li, vs in enumerate(visuals):
                for frame, names in vs:
                    add_module_visuals(links[li], frame, names)
        for li, link in enumerate(links):
            _inertial(link, lumps[li])
        # joints
        for i, (o, mod, jt) in enumerate(
            zip(arm.joint_origins[:-1], arm.modules, exo.robot.joints, strict=True), 1
        ):
            j = ET.SubElement(robot, "joint", name=f"{side}_joint{i}", type="revolute")
            ET.SubElement(j, "parent", link=links[i - 1].get("name"))
            ET.SubElement(j, "child", link=links[i].get("name"))
            _origin(j, conj(o))
            axis = np.asarray(jt.axis, float) * (1 if side == "left" else -1)
            axis = axis * np.array([1, -1, 1]) if side == "right" else axis  # -S a: same q, mirror pose
            ET.SubElement(j, "axis", xyz=" ".join(f"{v:.9g}" for v in axis))
            lo, hi = mod.joint_range_deg()
            ET.SubElement(
                j,
                "limit",
                lower=f"{math.radians(lo):.5f}",
                upper=f"{math.radians(hi):.5f}",
                effort=f"{effort[i - 1]:.3g}",
                velocity=f"{HUMAN_JOINT_RAD_S:g}",
            )
        # the flange is part of link n: the gripper joint sits on it
        gj = ET.SubElement(robot, "joint", name=f"{side}_gripper", type="revolute")
        ET.SubElement(gj, "parent", link=f"{side}_link{n}")
        ET.SubElement(gj, "child", link=f"{side}_gripper_lever")
        _origin(gj, K.transform(None, conj(arm.joint_origins[-1] @ A.gripper_module_frame())[:3, 3]))
        ax = conj(arm.joint_origins[-1] @ A.gripper_module_frame())[:3, 2]
        ET.SubElement(gj, "axis", xyz=" ".join(f"{v:.9g}" for v in ax))
        g_set = A.gripper_setting()  # the limiter, not the nominal opening
        ET.SubElement(
            gj,
            "limit",
            lower=f"{math.radians(g_set.lower_deg):.5f}",
            upper=f"{math.radians(g_set.upper_deg):.5f}",
            effort=f"{effort[n]:.3g}",
            velocity=f"{HUMAN_JOINT_RAD_S:g}",
        )
        flange_link = ET.SubElement(robot, "link", name=f"{side}_flange")
        fj = ET.SubElement(robot, "joint", name=f"{side}_flange_joint", type="fixed")
        ET.SubElement(fj, "parent", link=f"{side}_link{n}")
        ET.SubElement(fj, "child", link=f"{side}_flange")
        _origin(fj, conj(arm.joint_origins[-1]))
        del flange_link
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


HUMAN_JOINT_RAD_S = 10.0  # an arm's joints move well under this in use: the limit only flags nonsense
STOP_MARGIN_DEG = 5.0  # a limiter stop stays this far before the first contact


def _collision_model(text: str, base_dir: Path | None = None):
    import coal
    import pinocchio as pin

    model = pin.buildModelFromXML(text)
    if base_dir is None:
        geom = pin.buildGeomFromUrdfString(model, text, pin.COLLISION)
    else:
        geom = pin.buildGeomFromUrdf(model, str(base_dir), pin.COLLISION, package_dirs=[str(base_dir.parent)])
    for g in geom.geometryObjects:
        # A rod's legs as capsules: their round ends fill the knuckle at each bend. A module case keeps its
        # flat ends (a capsule would reach a case radius, 33.5 mm, past each face and meet its neighbours).
        if isinstance(g.geometry, coal.Cylinder) and g.geometry.radius < S.CASE_R / 1000 - 1e-6:
            g.geometry = coal.Capsule(g.geometry.radius, 2 * g.geometry.halfLength)
    parent = {i: model.parents[i] for i in range(model.njoints)}
    for a in range(len(geom.geometryObjects)):
        for b in range(a + 1, len(geom.geometryObjects)):
            ja, jb = geom.geometryObjects[a].parentJoint, geom.geometryObjects[b].parentJoint
            if ja == jb or parent.get(ja) == jb or parent.get(jb) == ja:
                continue  # the same body, or bodies joined by a joint (they meet at its module on purpose)
            if parent.get(parent.get(ja, -1), -2) == jb or parent.get(parent.get(jb, -1), -2) == ja:
                continue  # one body between them: the module of that joint spans both, by design
            geom.addCollisionPair(pin.CollisionPair(a, b))
    return model, geom


def start_pose(model, exo: A.Exo | None = None, calibration: list[float] | None = None) -> np.ndarray:
    """Both arms in the calibration pose (the pose the wearer works around), inside the limiter ranges;
    without one, zero."""
    import pinocchio as pin

    from ..robots.models import get

    q = pin.neutral(model)
    qc = calibration if calibration is not None else (list(get(exo.robot.name).calibration) if exo else None)
    if qc is not None:
        for side in ("left", "right"):
            for i, v in enumerate(qc, 1):
                q[model.joints[model.getJointId(f"{side}_joint{i}")].idx_q] = v
    return np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)


def drop_touching(model, geom, q: np.ndarray, margin_m: float = 0.002) -> list[str]:
    """Remove the pairs closer than `margin_m` at q: they touch by design there (like an SRDF's 'Default'
    pairs), and any motion would count them."""
    import pinocchio as pin

    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.computeDistances(model, data, geom, gdata, q)
    near = [
        (cp.first, cp.second)
        for k, cp in enumerate(geom.collisionPairs)
        if gdata.distanceResults[k].min_distance < margin_m
    ]  # copies: removing shifts the vector
    names = []
    for a, b in near:
        names.append(f"{geom.geometryObjects[a].name} / {geom.geometryObjects[b].name}")
        geom.removeCollisionPair(pin.CollisionPair(a, b))
    return names


def collision_free_ranges(exo: A.Exo, step_deg: float = 2.0) -> list[tuple[float, float]]:
    """Per joint of the left arm (joint angles, deg): how far it turns each way from the start pose (zero,
    brought into each joint's limiter range), the others there, before two non-adjacent bodies touch."""
    import pinocchio as pin

    model, geom = _collision_model(urdf(exo))
    q0 = start_pose(model, exo)  # the calibration pose: the same start as urdf_check's
    start = {
        i: math.degrees(q0[model.joints[model.getJointId(f"left_joint{i}")].idx_q])
        for i in range(1, exo.robot.dof + 1)
    }
    drop_touching(model, geom, q0)
    data, gdata = model.createData(), pin.GeometryData(geom)
    out = []
    for i, jt in enumerate(exo.robot.joints, 1):
        iq = model.joints[model.getJointId(f"left_joint{i}")].idx_q
        ends = []
        # a seat step past the robot's limits: the limiter's stops may sit that far out
        for limit in (math.degrees(jt.upper) + 20.0, math.degrees(jt.lower) - 20.0):
            limit = min(max(limit, start[i] - 340.0), start[i] + 340.0)
            last = start[i]
            for v in np.linspace(start[i], limit, max(2, int(abs(limit - start[i]) / step_deg) + 1))[1:]:
                q = q0.copy()
                q[iq] = math.radians(v)
                if pin.computeCollisions(model, data, geom, gdata, q, True):
                    break
                last = float(v)
            ends.append(last)
        out.append((ends[1], ends[0]))
    return out


def limit_to_collision_free(exo: A.Exo) -> list[tuple[float, float]]:
    """Set every joint's limiter so that its stops come before the exoskeleton would hit itself."""
    from ..robots.models import get
    from . import limiter

    free = collision_free_ranges(exo)
    qc = [math.degrees(v) for v in get(exo.robot.name).calibration]
    for mod, jt, (lo, hi), start in zip(exo.arm.modules, exo.robot.joints, free, qc, strict=True):
        f_lo = lo + STOP_MARGIN_DEG if lo > math.degrees(jt.lower) - 20.0 + 1e-6 else -1e9
        f_hi = hi - STOP_MARGIN_DEG if hi < math.degrees(jt.upper) + 20.0 - 1e-6 else 1e9
        if f_lo < -1e8 and f_hi > 1e8:
            continue
        if mod.sign > 0:
            new = limiter.setting_within(jt.lower, jt.upper, f_lo, f_hi)
        else:
            new = limiter.setting_within(-jt.upper, -jt.lower, -f_hi, -f_lo)
        old, mod.setting = mod.setting, new
        lo_j, hi_j = mod.joint_range_deg()
        if not lo_j <= start <= hi_j:  # the seat grid cannot stop it in time: keep the robot's range
            mod.setting = old
    return free


def urdf_check(path: Path, calibration: list[float] | None = None, steps: int = 25) -> dict:
    """Load the exoskeleton URDF with Pinocchio (inertials, collision shapes) and sweep every joint, one at a
    time, through its limiter range from the calibration pose: no two non-adjacent links may touch."""
    import pinocchio as pin

    model, geom = _collision_model(path.read_text(), path)
    inertias_ok = all(model.inertias[i].mass > 0 for i in range(1, model.njoints))
    q0 = start_pose(model, calibration=calibration)
    touching = drop_touching(model, geom, q0)
    data, gdata = model.createData(), pin.GeometryData(geom)
    hits = []
    checked = 0
    for j in range(1, model.njoints):
        iq = model.joints[j].idx_q
        for v in np.linspace(model.lowerPositionLimit[iq], model.upperPositionLimit[iq], steps):
            q = q0.copy()
            q[iq] = v
            checked += 1
            if pin.computeCollisions(model, data, geom, gdata, q, True):
                hits.append(f"{model.names[j]} at {math.degrees(v):.0f} deg")
                break
    return {
        "loads": True,
        "joints": model.njoints - 1,
        "inertials": inertias_ok,
        "collision_geometries": len(geom.geometryObjects),
        "pairs_checked": len(geom.collisionPairs),
        "pairs_touching_at_start_pose": touching,
        "poses_checked": checked,
        "self_collision_free": not hits,
        "collisions": hits,
    }


# -- joint table --------------------------------------------------------------------------------------------


def joint_table(exo: A.Exo) -> dict:
    """Per arm and joint: limiter seats to fill, the range they give, shortfall vs the robot, encoder sign."""
    arms = {}
    for side, flip in (("left", 1), ("right", -1)):
        rows = []
        for mod, jt in zip(exo.arm.modules, exo.robot.joints, strict=True):
            sign = mod.sign * flip  # the right arm's modules sit mirrored: module angle = -sign * q
            seats = [round(s * flip, 3) if abs(s) != 180 else 180.0 for s in mod.setting.seats_deg]
            lo, hi = mod.joint_range_deg(mod.sign)
            rows.append(
                {
                    "joint": f"{side}_joint{mod.index}",
                    "bus_id": mod.index,
                    "encoder_sign": sign,
                    "ball_seats_deg": sorted(seats),
                    "balls": mod.setting.balls,
                    "exo_range_deg": [round(lo, 2), round(hi, 2)],
                    "robot_range_deg": [round(math.degrees(jt.lower), 2), round(math.degrees(jt.upper), 2)],
                    "shortfall_deg": round(mod.setting.shortfall_deg, 2),
                }
            )
        g = A.gripper_setting()
        rows.append(
            {
                "joint": f"{side}_gripper",
                "bus_id": GRIPPER_BUS_ID,
                "encoder_sign": flip,
                "ball_seats_deg": sorted(round(s * flip, 3) if abs(s) != 180 else 180.0 for s in g.seats_deg),
                "balls": g.balls,
                "exo_range_deg": [round(g.lower_deg, 2), round(g.upper_deg, 2)],
                "robot_range_deg": list(A.GRIPPER_RANGE_DEG),
                "shortfall_deg": round(g.shortfall_deg, 2),
            }
        )
        arms[side] = rows
    return {"robot": exo.robot.name, "scale": exo.scale, "arms": arms}


# -- the command ------------------------------------------------------------------------------------------


def generate(
    robot_name: str,
    scale: float | None,
    out: Path,
    step: bool = True,
    exo: A.Exo | None = None,
    operator: str = "median",
    plates: bool = True,
) -> dict:
    """Build the model and write it under `out` (scale None: the model's exo_scale); returns the manifest
    (also written as manifest.json)."""
    exo = exo or A.build(robot_name, scale, operator=operator)
    robot_name = exo.robot.name  # the model's current name, also when given an old alias
    items = inventory(exo)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stl").mkdir(exist_ok=True)
    if step:
        (out / "step").mkdir(exist_ok=True)
    parts, stems, footprints = [], {}, []
    meshes = {}
    for p in items:
        stem = p.file_stem
        mesh = to_mesh(p.model.solid)
        if not (mesh.is_watertight and mesh.is_winding_consistent):
            raise RuntimeError(f"{stem}: its STL mesh is not a closed manifold; the CAD model needs fixing")
        orient = orientation(p, mesh.vertices)
        verts, t = PR.lift(mesh.vertices, orient.rot)
        printed = trimesh.Trimesh(verts, mesh.faces, process=False)
        write_stl(printed, out / "stl" / f"{stem}.stl")
        meshes[stem] = printed
        stems[stem if p.side in ("L", "R") else p.model.name] = (stem, t)
        if step:
            export_step(p.model.solid, out / "step" / f"{stem}.step", timestamp=STEP_TIMESTAMP)
        w, h, deg = PR.footprint(verts)
        height = float(np.ptp(verts[:, 2]))
        fits = PR.fits_bed(verts)
        footprints += [(stem, w, h)] * p.copies
        prof = S.PROFILES[p.model.profile]
        parts.append(
            {
                "name": stem,
                "copies": p.copies,
                "side": p.side,
                "home_frame": p.home,
                "role": p.model.role,
                "volume_cm3": round(p.model.solid.volume / 1000, 3),
                "print_extents_mm": [round(w, 1), round(h, 1), round(height, 1)],
                "print_orientation": orient.note,
                "supports": orient.supports,
                "print_settings": {
                    "material": "PLA",
                    "layer_mm": prof.layer_mm,
                    "perimeters": prof.perimeters,
                    "top_bottom_layers": prof.top_bottom_layers,
                    "infill": prof.infill,
                    "pattern": prof.pattern,
                    "profile": prof.name,
                },
                "fits_bed": fits,
                "hardware": dict(p.model.hardware),
            }
        )
    plate_rows = PR.pack(footprints)
    if plates:
        (out / "plates").mkdir(exist_ok=True)
        for k, plate in enumerate(plate_rows, 1):
            placed = []
            for name, x, y, w, h in plate:
                m = meshes[name].copy()
                _, _, deg = PR.footprint(m.vertices)
                m.apply_transform(K.transform(K.axis_angle(np.array([0, 0, 1.0]), -math.radians(deg))))
                lo = m.bounds[0]
                swap = (m.extents[0] < m.extents[1]) != (w < h)
                if swap:
                    m.apply_transform(K.transform(K.axis_angle(np.array([0, 0, 1.0]), math.pi / 2)))
                    lo = m.bounds[0]
                m.apply_translation([x - lo[0], y - lo[1], -lo[2]])
                placed.append(m)
            write_stl(trimesh.util.concatenate(placed), out / "plates" / f"plate_{k:02d}.stl")
    loads_mass = L.arm_mass(exo)
    hn = H.harness(exo)
    (out / "harness.json").write_text(json.dumps(hn, indent=2) + "\n")
    jl = L.joint_loads(exo, loads_mass, L.sample_poses(exo, 60))
    (out / f"airexo_{robot_name}.urdf").write_text(urdf(exo, stems, [max(j.axis_nm, 0.01) for j in jl]))
    table = joint_table(exo)
    (out / "joints.json").write_text(json.dumps(table, indent=2) + "\n")
    lines = bill(exo, items, hn["per_arm_m"])
    (out / "bom.csv").write_text(B.to_csv(lines))
    counts_, _, volume = counts(exo, items, hn["per_arm_m"])
    manifest = {
        "robot": robot_name,
        "scale": exo.scale,
        "operator": exo.operator.name,
        "mount_tilt_deg": exo.placement.tilt_deg,
        "bed_mm": list(S.BED_MM),
        "parts": parts,
        "plates": [
            [{"part": n_, "x": round(x, 1), "y": round(y, 1)} for n_, x, y, _, _ in pl] for pl in plate_rows
        ],
        "linkages": [
            {
                "name": ln.name,
                "index": ln.index,
                "span_mm": round(ln.span_mm, 3),
                "rod_radius_mm": ln.rod_r,
                "flange_plate_mm": ln.flange_t,
                "pieces": [pc.name for pc in ln.pieces],
            }
            for ln in exo.arm.linkages
        ],
        "printed_volume_cm3": round(volume / 1000, 1),
        "filament_kg": counts_["pla_filament"],
        "bom_total_usd": B.total(lines),
        "bom_by_category_usd": B.by_category(lines),
        "encoders": counts_["encoder"],
        "harness": {"per_arm_m": hn["per_arm_m"]},
        "power": hn["power"],
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def module_solids() -> dict[str, Solid]:
    from .parts import joint_module

    return {m.name: m.solid for m in joint_module()}


def shortfalls(out: Path) -> list[str]:
    """One line per joint whose limiter cannot give the robot's whole range (from joints.json)."""
    table = json.loads((out / "joints.json").read_text())
    rows = []
    for side_rows in table["arms"].values():
        for r in side_rows:
            if r["shortfall_deg"] > 0:
                rows.append(
                    f"{r['joint']}: exo {r['exo_range_deg']} deg vs robot {r['robot_range_deg']} deg, "
                    f"{r['shortfall_deg']:.1f} deg short (the mapping clamps there)"
                )
    return rows
