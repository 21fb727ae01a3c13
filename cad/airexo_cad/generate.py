"""Write everything for one robot: STEP + STL per printed part, the exoskeleton URDF, limiter table, BOM."""

from __future__ import annotations

import itertools
import json
import math
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from build123d import Solid, export_step

from . import assembly as A
from . import bom as B
from . import kinematics as K
from . import spec as S
from .mesh import oriented_extents, to_mesh, write_stl
from .parts import PartModel, fits

STEP_TIMESTAMP = "2000-01-01T00:00:00"  # fixed, so regenerating does not churn the files
GRIPPER_BUS_ID = 8  # the encoder bus: ids 1-7 joints, 8 gripper (a 6-joint arm leaves 7 unused)


@dataclass
class Printed:
    model: PartModel
    copies: int
    side: str  # "both" (same part on each arm), "L", "R" or "-" (one per exoskeleton)
    home: str  # frame its coordinates are in

    @property
    def file_stem(self) -> str:
        return self.model.name if self.side in ("both", "-") else f"{self.model.name}_{self.side}"


def _mirror_model(m: PartModel) -> PartModel:
    return PartModel(m.name, A.mirrored(m.solid), m.hardware, m.role)


def inventory(exo: A.Exo) -> list[Printed]:
    modules_per_arm = exo.robot.dof + 1  # + the gripper's
    out = [Printed(m, 2 * modules_per_arm, "both", "joint module") for m in exo.module_parts]
    for link in exo.arm.linkages:
        home = "arm base" if link.index == 0 else f"joint {link.index}"
        for piece in link.pieces:
            out.append(Printed(piece, 1, "L", home))
            out.append(Printed(_mirror_model(piece), 1, "R", home))
    for g in exo.gripper_parts:
        home = "flange" if g.name == "gripper_handle" else "gripper module"
        out.append(Printed(g, 1, "L", home))
        out.append(Printed(_mirror_model(g), 1, "R", home))
    out += [Printed(m, 1, "-", "base") for m in exo.base_parts + exo.camera_parts]
    return out


# -- counts for the bill of materials -----------------------------------------------------------------------


def module_centres(exo: A.Exo) -> list[np.ndarray]:
    """Encoder positions of one arm in its base frame (mm), joint 1 first, the gripper's last."""
    t = np.eye(4)
    pts = []
    for o, m in zip(exo.arm.joint_origins[:-1], exo.arm.modules, strict=True):
        t = t @ o
        pts.append((t @ m.placement)[:3, 3])
    flange = t @ exo.arm.joint_origins[-1]
    pts.append((flange @ A.gripper_module_frame())[:3, 3])
    return pts


def cable_m_per_arm(exo: A.Exo) -> float:
    """Daisy chain board -> joint 1 -> ... -> gripper along the arm, with 30 % slack for bends and motion."""
    board = np.array([0.0, 0.0, 0.0])
    base = A.arm_base_frame("left")
    pts = [board] + [(base @ np.append(p, 1.0))[:3] for p in module_centres(exo)]
    run = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(pts))
    return run * 1.3 / 1000.0


def printed_volume(solid: Solid) -> float:
    """Plastic a slicer lays down for this solid (mm^3): a shell over the surface plus sparse infill."""
    v = solid.volume
    shell = min(v, solid.area * S.SHELL_MM)
    return shell + S.INFILL * (v - shell)


def counts(exo: A.Exo, items: list[Printed]) -> tuple[Counter, dict[str, set[str]], float]:
    c: Counter = Counter()
    used: dict[str, set[str]] = {}
    volume_mm3 = 0.0
    plastic_mm3 = 0.0
    for p in items:
        volume_mm3 += p.model.solid.volume * p.copies
        plastic_mm3 += printed_volume(p.model.solid) * p.copies
        for k, v in p.model.hardware.items():
            c[k] += v * p.copies
            used.setdefault(k, set()).add(p.model.name)
    n_modules = 2 * (exo.robot.dof + 1)
    c["encoder"] += n_modules
    c["damping_pivot"] += n_modules
    used.setdefault("encoder", set()).add("joint module (pre-joint)")
    used.setdefault("damping_pivot", set()).add("joint module (stop disc / post-joint)")
    balls = sum(m.setting.balls for m in exo.arm.modules) + A.gripper_setting().balls
    c["steel_ball_5mm"] += 2 * balls
    used.setdefault("steel_ball_5mm", set()).add("limiter_stop_disc seats (step 3)")
    c["zip_tie"] += 2 * 3 * len(exo.arm.linkages)  # three ties hold the cable along each linkage
    used.setdefault("zip_tie", set()).add("cable along the linkages (step 7)")
    c["jst_xh_4p"] += n_modules + 2
    used.setdefault("jst_xh_4p", set()).add("encoder pigtails and the board end of each bus (step 7)")
    c["cable_4core"] += round(2 * cable_m_per_arm(exo), 1)
    used.setdefault("cable_4core", set()).add("RS-485 daisy chain along each arm (step 7)")
    mass_kg = plastic_mm3 / 1000.0 * S.PLA_DENSITY_G_CM3 * (1 + S.PRINT_WASTE_FRACTION) / 1000
    c["pla_filament"] += round(mass_kg, 3)
    used.setdefault("pla_filament", set()).add("all printed parts (step 1)")
    return c, used, volume_mm3


FIXED = {
    "vest": (1, "base and vest (step 6)"),
    "stm32f405_board": (1, "wiring (step 7): firmware/README.md"),
    "rs485_transceiver": (2, "wiring (step 7): USART2 left bus, USART3 right bus"),
    "can_transceiver": (1, "wiring (step 7): CAN1"),
    "usb_serial": (1, "wiring (step 7): USART1 host link"),
    "resistor_120r": (2, "wiring (step 7): far end of each RS-485 bus"),
    "dupont_wires": (1, "wiring (step 7): board to transceivers"),
}


def bill(exo: A.Exo, items: list[Printed]) -> list[B.Line]:
    c, used, _ = counts(exo, items)
    return B.lines(c, used, FIXED)


# -- URDF of the exoskeleton --------------------------------------------------------------------------------


def _origin(el: ET.Element, t: np.ndarray, mm: bool = True) -> None:
    k = 1e-3 if mm else 1.0
    xyz = t[:3, 3] * k
    rpy = K.matrix_rpy(t[:3, :3])
    ET.SubElement(el, "origin", xyz=" ".join(f"{v:.9g}" for v in xyz), rpy=" ".join(f"{v:.9g}" for v in rpy))


def _cylinder_visual(link: ET.Element, a: np.ndarray, b: np.ndarray, r_mm: float, colour: str) -> None:
    d = b - a
    n = float(np.linalg.norm(d))
    if n < 1e-6:
        return
    t = K.transform(K.align_z(d / n), (a + b) / 2)
    vis = ET.SubElement(link, "visual")
    _origin(vis, t)
    geo = ET.SubElement(vis, "geometry")
    ET.SubElement(geo, "cylinder", radius=f"{r_mm / 1000:.4f}", length=f"{n / 1000:.4f}")
    ET.SubElement(vis, "material", name=colour)


def _module_visual(link: ET.Element, frame: np.ndarray) -> None:
    a = (frame @ np.array([0, 0, S.PRE_FACE_Z, 1.0]))[:3]
    b = (frame @ np.array([0, 0, S.POST_FACE_Z, 1.0]))[:3]
    _cylinder_visual(link, a, b, S.CASE_R, "module")


def urdf(exo: A.Exo) -> str:
    """Both arms: joints `<side>_joint<i>` in the robot's order, then `<side>_gripper`; limits = limiters."""
    robot = ET.Element("robot", name=f"airexo_{exo.robot.name}")
    for name, rgba in (
        ("module", "0.25 0.45 0.85 1"),
        ("link", "0.85 0.85 0.82 1"),
        ("base", "0.3 0.3 0.3 1"),
    ):
        mat = ET.SubElement(robot, "material", name=name)
        ET.SubElement(mat, "color", rgba=rgba)
    base = ET.SubElement(robot, "link", name="exo_base")
    vis = ET.SubElement(base, "visual")
    _origin(vis, K.transform(None, [-3, 0, 0]))
    ET.SubElement(ET.SubElement(vis, "geometry"), "box", size="0.006 0.2 0.16")
    ET.SubElement(vis, "material", name="base")
    arm = exo.arm
    n = exo.robot.dof
    for side in ("left", "right"):
        m_side = np.eye(4) if side == "left" else A.MIRROR

        def conj(t: np.ndarray, m_side: np.ndarray = m_side) -> np.ndarray:
            return m_side @ t @ m_side

        def pt(p: np.ndarray, m_side: np.ndarray = m_side) -> np.ndarray:
            return (m_side @ np.append(p, 1.0))[:3]

        links = [ET.SubElement(robot, "link", name=f"{side}_link0")]
        mount = ET.SubElement(robot, "joint", name=f"{side}_mount", type="fixed")
        ET.SubElement(mount, "parent", link="exo_base")
        ET.SubElement(mount, "child", link=f"{side}_link0")
        _origin(mount, A.arm_base_frame(side))
        for i, (o, mod, jt) in enumerate(
            zip(arm.joint_origins[:-1], arm.modules, exo.robot.joints, strict=True), 1
        ):
            parent = links[-1]
            _module_visual(parent, conj(o @ mod.placement))
            child = ET.SubElement(robot, "link", name=f"{side}_link{i}")
            links.append(child)
            j = ET.SubElement(robot, "joint", name=f"{side}_joint{i}", type="revolute")
            ET.SubElement(j, "parent", link=parent.get("name"))
            ET.SubElement(j, "child", link=child.get("name"))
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
                effort="1",
                velocity="10",
            )
        for link in arm.linkages:
            owner = links[link.index]
            for a, b in zip(link.points[:-1], link.points[1:], strict=True):
                _cylinder_visual(owner, pt(a), pt(b), 8.0, "link")
        flange = ET.SubElement(robot, "link", name=f"{side}_flange")
        fj = ET.SubElement(robot, "joint", name=f"{side}_flange_joint", type="fixed")
        ET.SubElement(fj, "parent", link=f"{side}_link{n}")
        ET.SubElement(fj, "child", link=f"{side}_flange")
        _origin(fj, conj(arm.joint_origins[-1]))
        g = conj(A.gripper_module_frame())
        _module_visual(flange, g)
        _cylinder_visual(flange, pt(np.array([0, 0, 5.0])), pt(np.array([0, 0, 106.0])), 15, "link")
        lever = ET.SubElement(robot, "link", name=f"{side}_gripper_lever")
        _cylinder_visual(lever, np.array([0, 0, 0.0]), np.array([0, 0, 78.0]), 5, "link")
        gj = ET.SubElement(robot, "joint", name=f"{side}_gripper", type="revolute")
        ET.SubElement(gj, "parent", link=f"{side}_flange")
        ET.SubElement(gj, "child", link=f"{side}_gripper_lever")
        _origin(gj, K.transform(None, g[:3, 3]))
        ET.SubElement(gj, "axis", xyz="0 1 0")
        g_set = A.gripper_setting()  # the limiter, not the nominal opening
        lo, hi = g_set.lower_deg, g_set.upper_deg
        ET.SubElement(
            gj,
            "limit",
            lower=f"{math.radians(lo):.5f}",
            upper=f"{math.radians(hi):.5f}",
            effort="1",
            velocity="10",
        )
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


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


def generate(robot_name: str, scale: float, out: Path, step: bool = True) -> dict:
    """Build the model and write it under `out`; returns the manifest (also written as manifest.json)."""
    exo = A.build(robot_name, scale)
    items = inventory(exo)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stl").mkdir(exist_ok=True)
    if step:
        (out / "step").mkdir(exist_ok=True)
    parts = []
    for p in items:
        stem = p.file_stem
        mesh = to_mesh(p.model.solid)
        if not (mesh.is_watertight and mesh.is_winding_consistent):
            raise RuntimeError(f"{stem}: its STL mesh is not a closed manifold; the CAD model needs fixing")
        write_stl(mesh, out / "stl" / f"{stem}.stl")
        if step:
            export_step(p.model.solid, out / "step" / f"{stem}.step", timestamp=STEP_TIMESTAMP)
        ext = oriented_extents(mesh)
        parts.append(
            {
                "name": stem,
                "copies": p.copies,
                "side": p.side,
                "home_frame": p.home,
                "role": p.model.role,
                "volume_cm3": round(p.model.solid.volume / 1000, 3),
                "print_extents_mm": [round(e, 1) for e in ext],
                "fits_bed": fits(ext),
                "hardware": dict(p.model.hardware),
            }
        )
    (out / f"airexo_{robot_name}.urdf").write_text(urdf(exo))
    table = joint_table(exo)
    (out / "joints.json").write_text(json.dumps(table, indent=2) + "\n")
    lines = bill(exo, items)
    (out / "bom.csv").write_text(B.to_csv(lines))
    counts_, _, volume = counts(exo, items)
    manifest = {
        "robot": robot_name,
        "scale": scale,
        "bed_mm": list(S.BED_MM),
        "parts": parts,
        "linkages": [
            {
                "name": ln.name,
                "index": ln.index,
                "span_mm": round(ln.span_mm, 3),
                "pieces": [pc.name for pc in ln.pieces],
            }
            for ln in exo.arm.linkages
        ],
        "printed_volume_cm3": round(volume / 1000, 1),
        "filament_kg": counts_["pla_filament"],
        "bom_total_usd": B.total(lines),
        "encoders": counts_["encoder"],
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
