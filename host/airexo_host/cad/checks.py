"""The hardware checks, measured on the model itself (geometry, masses, stresses): `make cad-check`.

    python -m airexo_host.cad.checks [--model rizon4 ...] [--out bench/hardware.json]

Each figure comes from the solids, the screws and fits the parts record where their holes are cut, the
load case (loads.py), the operator model (operator.py) and the generated output folder. The process exits
non-zero when a figure misses its bound (the bounds are in LIMITS).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import assembly as A
from . import loads as L
from . import parts as P
from . import spec as S

INTERFERENCE_TOL_MM3 = 1.0  # a flange bolted flat on a face only touches it; more is material inside material
LIMITS = {
    "backlash_deg_max": 0.1,
    "handle_error_mm_max": 3.0,
    "screw_breakthroughs": 0,
    "linkage_interference_mm3_max": INTERFERENCE_TOL_MM3,
    "min_wall_mm": S.MIN_WALL_MM,
    "min_sliding_clearance_mm": S.MIN_SLIDING_CLEARANCE_MM,
    "stress_ratio_max": S.STRESS_RATIO_LIMIT,  # a third of the strength (0.33), compared unrounded
    "bom_total_usd": 600.0,
}
QUANT_RAD = math.pi / S.ENC_COUNTS  # half a count of a 12-bit encoder
HANDLE_GRIP_Z = L.HANDLE_GRIP_Z


# -- walls -----------------------------------------------------------------------------------------------


def min_wall(solid, limit: float = 3.0) -> tuple[float, tuple[float, float, float] | None]:
    """Thinnest material between two faces of a solid that do not share an edge, measured through the
    material (the closest points' midpoint lies inside the solid), in mm, with where it is."""
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_IN

    faces = solid.faces()
    edges: dict[int, set[int]] = {}
    for i, f in enumerate(faces):
        for e in f.edges():
            edges.setdefault(hash(e), set()).add(i)
    adjacent = {pair for group in edges.values() for pair in itertools.combinations(sorted(group), 2)}
    boxes = [f.bounding_box() for f in faces]
    clf = BRepClass3d_SolidClassifier(solid.wrapped)
    best: tuple[float, tuple[float, float, float] | None] = (math.inf, None)
    for a, b in itertools.combinations(range(len(faces)), 2):
        if (a, b) in adjacent:
            continue
        ba, bb = boxes[a], boxes[b]
        gap = max(
            ba.min.X - bb.max.X,
            bb.min.X - ba.max.X,
            ba.min.Y - bb.max.Y,
            bb.min.Y - ba.max.Y,
            ba.min.Z - bb.max.Z,
            bb.min.Z - ba.max.Z,
            0.0,
        )
        if gap > min(limit, best[0]):
            continue
        d = BRepExtrema_DistShapeShape(faces[a].wrapped, faces[b].wrapped)
        if not d.IsDone() or d.NbSolution() == 0:
            continue
        dist = d.Value()
        if dist >= best[0] or dist < 1e-6:
            continue
        for k in range(1, d.NbSolution() + 1):
            p, q = d.PointOnShape1(k), d.PointOnShape2(k)
            m = gp_Pnt((p.X() + q.X()) / 2, (p.Y() + q.Y()) / 2, (p.Z() + q.Z()) / 2)
            clf.Perform(m, 1e-6)
            if clf.State() == TopAbs_IN:
                best = (dist, (round(m.X(), 2), round(m.Y(), 2), round(m.Z(), 2)))
                break
    return best


# -- screws ----------------------------------------------------------------------------------------------


def _inside(solid, pts: np.ndarray) -> np.ndarray:
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_IN

    clf = BRepClass3d_SolidClassifier(solid.wrapped)
    out = []
    for p in pts:
        clf.Perform(gp_Pnt(*map(float, p)), 1e-6)
        out.append(clf.State() == TopAbs_IN)
    return np.array(out)


def screw_problems(sc: P.Screw, stack: list[tuple[object, np.ndarray]]) -> list[str]:
    """What is wrong with one screw: too little thread, longer than its hole, or its shank passing through
    printed material (a breakthrough or a collision). `stack`: (solid, transform into the screw's frame)."""
    out = []
    if sc.engagement < S.MIN_ENGAGEMENT[sc.receiver] - 1e-9:
        out.append(f"{sc.engagement:.1f} mm of thread in the {sc.receiver}")
    if sc.length > sc.hole_end - S.SCREW_TIP_MARGIN + 1e-9:
        out.append(f"{sc.length:g} mm screw in a hole ending at {sc.hole_end:.1f} mm")
    head, d = np.array(sc.head), np.array(sc.direction)
    core = head + np.outer(np.linspace(0.3, sc.length, 24), d)  # the shank's axis, head to tip
    for solid, t in stack:
        local = (np.linalg.inv(t) @ np.c_[core, np.ones(len(core))].T).T[:, :3]
        if _inside(solid, local).any():
            out.append("its shank runs through printed material")
            break
    return out


def module_stack(exo: A.Exo) -> list[tuple[object, np.ndarray]]:
    return [(pm.solid, np.eye(4)) for pm in exo.module_parts]


def all_screw_problems(exo: A.Exo) -> list[dict]:
    rows = []
    stack = module_stack(exo)
    for pm in exo.module_parts:
        for sc in pm.screws:
            rows.append((pm.name, sc, stack))
    arm = exo.arm
    for ln in arm.linkages:
        faces = []
        if ln.index > 0:
            faces.append(arm.modules[ln.index - 1].placement)
        if ln.index < len(arm.modules):
            faces.append(arm.joint_origins[ln.index] @ arm.modules[ln.index].placement)
        st = [(pm.solid, f) for f in faces for pm in exo.module_parts]
        for pc in ln.pieces:
            st_pc = [(pc.solid, np.eye(4)), *st]
            for sc in pc.screws:
                rows.append((pc.name, sc, st_pc if sc.receiver == "insert" else [(pc.solid, np.eye(4))]))
    for g in exo.gripper_parts:
        for sc in g.screws:
            rows.append((g.name, sc, stack))
    out = []
    for name, sc, st in rows:
        probs = screw_problems(sc, st)
        if probs:
            out.append({"part": name, "screw": sc.item, "where": sc.where, "problems": probs})
    return out


def _volume(shape) -> float:
    if shape is None:
        return 0.0
    return float(sum(s.volume for s in shape)) if isinstance(shape, list) else float(shape.volume)


def linkage_interference(exo: A.Exo) -> list[dict]:
    """Volume of every linkage inside the cases of the two modules it joins, each case taken as its whole
    cylinder (its post side turns, so a rod must stay out of all of it)."""
    arm = exo.arm
    rows = []
    for ln in arm.linkages:
        ends = []
        if ln.index > 0:
            ends.append((ln.index, arm.modules[ln.index - 1].placement))
        if ln.index < len(arm.modules):
            ends.append((ln.index + 1, arm.joint_origins[ln.index] @ arm.modules[ln.index].placement))
        for pc in ln.pieces:
            for module, f in ends:
                a, b = ((f @ np.array([0.0, 0.0, z, 1.0]))[:3] for z in (S.PRE_FACE_Z, S.POST_FACE_Z))
                v = _volume(pc.solid.intersect(P.cyl_between(a, b, S.CASE_R)))
                rows.append({"linkage": pc.name, "module": module, "mm3": round(v, 1)})
    return rows


def screw_count(exo: A.Exo) -> int:
    n = sum(len(pm.screws) for pm in exo.module_parts)
    n += sum(len(pc.screws) for ln in exo.arm.linkages for pc in ln.pieces)
    return n + sum(len(g.screws) for g in exo.gripper_parts)


# -- one-way interfaces ----------------------------------------------------------------------------------


def aligning_rotations(mate: P.Mate, tol_deg: float = 0.5) -> list[float]:
    """Every rotation (deg, [0, 360)) at which at least one hole lines up and then every feature of one side
    lands on a feature of the same kind and radius on the other."""
    cands = sorted(
        {
            round((fb[0] - fa[0]) % 360.0, 6)
            for fa in mate.a
            for fb in mate.b
            if fa[2] == fb[2] and abs(fa[1] - fb[1]) < 1e-6
        }
    )
    out = []
    for th in cands:
        ok = True
        for a, r, kind in mate.a:
            if not any(
                kind == k2 and abs(r - r2) < 1e-6 and _angdiff(a + th, b) < tol_deg for b, r2, k2 in mate.b
            ):
                ok = False
                break
        if ok:
            out.append(th if th < 360 - tol_deg else 0.0)
    return sorted(set(out))


def _angdiff(a: float, b: float) -> float:
    d = (a - b) % 360.0
    return min(d, 360.0 - d)


def mirror_ok(mate: P.Mate) -> bool:
    """The mirrored (right-arm) part carries the pattern reflected about the xz plane: it must be the same."""
    ref = P.Mate(mate.name, tuple((-a % 360.0, r, k) for a, r, k in mate.a), mate.b)
    return 0.0 in aligning_rotations(ref)


def one_way(mates: list[P.Mate]) -> list[dict]:
    rows = []
    for m in mates:
        rots = aligning_rotations(m)
        rows.append(
            {
                "interface": m.name,
                "aligning_rotations_deg": rots,
                "one_way": rots == [0.0],
                "mirrored_part_fits": mirror_ok(m) if m.mirror_symmetric else None,
            }
        )
    return rows


# -- backlash and handle error -----------------------------------------------------------------------------


def hex_free_play_deg(across_flats: float, recess_af: float) -> float:
    """Free turn of a hexagon key in a larger hexagonal recess before its corners bind (the old drive)."""
    corner = across_flats / math.sqrt(3)
    half = recess_af / 2
    return 30.0 - math.degrees(math.acos(min(1.0, half / corner)))


def friction_capacity_nm(n_screws: int, radius_mm: float) -> float:
    return n_screws * S.M3_PRELOAD_IN_PLA_N * S.PLA_FRICTION * radius_mm / 1000.0


def clamp_capacity_nm() -> float:
    """A split clamp on the shaft: the screw's preload presses both halves on it (normal force ~ 2 F)."""
    return 2 * S.M3_PRELOAD_IN_PLA_N * S.PLA_FRICTION * S.ENC_SHAFT_R / 1000.0


def tube_windup_rad(torque_nm: float, r_out: float, r_in: float, length: float) -> float:
    j = math.pi / 2 * (r_out**4 - r_in**4)
    return torque_nm * 1000.0 * length / (S.PLA_SHEAR_MODULUS_MPA * j)


def joint_backlash() -> dict:
    """Worst free rotation of the encoder shaft against the post-joint, and of the encoder body against the
    pre-joint, from the drive's geometry: each joint in the path either holds by friction (then only its
    elastic wind-up counts) or slips up to its clearance."""
    t_enc = S.ENC_START_TORQUE_NM
    t_case = S.PIVOT_FRICTION_NM + t_enc  # what turning the joint puts through the cases
    path = []

    def joint(name: str, torque: float, capacity: float, slip_rad: float, windup: float) -> None:
        holds = capacity >= 2 * torque  # a factor of two on the lower-bound preload
        path.append(
            {
                "joint": name,
                "torque_nm": round(torque, 4),
                "friction_capacity_nm": round(capacity, 4),
                "holds": holds,
                "free_play_deg": round(math.degrees(windup if holds else slip_rad + windup), 6),
            }
        )

    slip_clear = S.M3_CLEAR_R - 1.5  # M3 shank in its clearance hole
    hub_l = P.HUB_TOP - S.POST_FLOOR_Z[1]
    joint(
        "encoder shaft in the hub's clamp",
        t_enc,
        clamp_capacity_nm(),
        math.asin(P.HUB_BORE_CLEAR / math.sqrt(S.ENC_SHAFT_R**2 - (S.ENC_SHAFT_R - S.ENC_FLAT_DEPTH) ** 2)),
        tube_windup_rad(t_enc, P.HUB_R, S.ENC_SHAFT_R, hub_l),
    )
    joint(
        "drive hub on the post floor",
        t_enc,
        friction_capacity_nm(len(P.HUB_ANGLES), P.HUB_SCREW_R),
        math.asin(slip_clear / P.HUB_SCREW_R),
        0.0,
    )
    joint(
        "encoder body on the stop disc",
        t_enc,
        friction_capacity_nm(len(P.ENC_ANGLES), S.ENC_SCREW_PCD / 2),
        math.asin(slip_clear / (S.ENC_SCREW_PCD / 2)),
        0.0,
    )
    r_in = S.CASE_R - S.WALL
    joint(
        "stop disc on the pre case",
        t_case,
        friction_capacity_nm(len(P.RIM_ANGLES), S.RIM_SCREW_PCD / 2),
        math.asin(slip_clear / (S.RIM_SCREW_PCD / 2)),
        tube_windup_rad(t_case, S.CASE_R, r_in, S.STOP_DISC_Z[0] - S.PRE_FACE_Z),
    )
    joint(
        "cap on the post case",
        t_case,
        friction_capacity_nm(len(P.CAP_RIM_ANGLES), S.RIM_SCREW_PCD / 2),
        math.asin(slip_clear / (S.RIM_SCREW_PCD / 2)),
        tube_windup_rad(t_case, S.CASE_R, r_in, S.POST_RIM_Z - S.POST_FLOOR_Z[1]),
    )
    for face in ("pre case floor", "cap"):
        joint(
            f"linkage flange on the {face}",
            t_case,
            friction_capacity_nm(len(P.FLANGE_ANGLES), S.FLANGE_PCD / 2),
            math.asin(slip_clear / (S.FLANGE_PCD / 2)),
            0.0,
        )
    total = sum(j["free_play_deg"] for j in path)
    return {"deg": total, "path": path}


def handle_point(exo: A.Exo, q: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """The grip's position and each joint's (origin, axis) in the arm's base frame (mm) at q."""
    arm = exo.arm
    t = np.eye(4)
    axes = []
    from . import kinematics as K

    for o, jt, qi in zip(arm.joint_origins[:-1], exo.robot.joints, q, strict=True):
        t = t @ o
        axes.append((t[:3, 3].copy(), t[:3, :3] @ np.asarray(jt.axis, float)))
        t = t @ K.transform(K.axis_angle(np.array(jt.axis), qi))
    grip = (t @ arm.joint_origins[-1] @ np.array([0, 0, HANDLE_GRIP_Z, 1.0]))[:3]
    return grip, axes


def handle_error_mm(exo: A.Exo, per_joint_rad: list[float], qs: np.ndarray) -> float:
    """Worst-case grip position error: each joint's free play plus half an encoder count, stacked through
    the arm's kinematics (the sum of |axis x lever| times the angle error), worst over the poses."""
    worst = 0.0
    for q in qs:
        grip, axes = handle_point(exo, q)
        e = sum(
            float(np.linalg.norm(np.cross(a, grip - o))) * (d + QUANT_RAD)
            for (o, a), d in zip(axes, per_joint_rad, strict=True)
        )
        worst = max(worst, e)
    return worst


# -- stresses --------------------------------------------------------------------------------------------


def stresses(exo: A.Exo, mass: L.ArmMass, qs: np.ndarray) -> list[dict]:
    """Worst stress / strength in every printed load path: rods per leg and flange and splice plates (with
    the strength their print orientation gives), module walls and faces, pivot screws, flange and rim
    inserts, the limiter's tooth."""
    rows = []
    lm = L.linkage_moments(exo, mass, qs)
    fl_r = S.FLANGE_PCD / 2
    for ln in exo.arm.linkages:
        legs_flat, flanges = L.print_flat(ln)
        for k, ((bend, tors), flat) in enumerate(zip(lm[ln.name], legs_flat, strict=True)):
            rows.append(
                {
                    "element": f"{ln.name} leg {k + 1} (rod r {ln.rod_r} mm)",
                    "stress_mpa": L.rod_stress_mpa(bend, tors, ln.rod_r, "structural", flat),
                    "strength_mpa": L.layer_strength(flat),
                    "bending_nm": bend,
                    "torsion_nm": tors,
                }
            )
        # Each flange plate bends between its screws and the rod's root cone, a splice plate beside the rod.
        for what, where, f, span, st, skin, bend in L.plate_pulls(ln, lm[ln.name], flanges, ln.rod_r):
            rows.append(
                {
                    "element": f"{ln.name} {what} ({ln.flange_t} mm) {where}",
                    "stress_mpa": L.plate_strip_stress_mpa(
                        f, span, S.M3_HEAD_R, ln.flange_t, skin, L.LINKAGE_INFILL
                    ),
                    "strength_mpa": st,
                    "bending_nm": bend,
                    "force_n": f,
                }
            )
    jl = L.joint_loads(exo, mass, qs)
    stops = [*L.stop_loads(exo, mass), 0.0]  # the gripper's stop only meets the hand
    r_in = S.CASE_R - S.WALL
    z_tube = math.pi * (S.CASE_R**4 - r_in**4) / (4 * S.CASE_R)
    pcd = S.PIVOT_SCREW_PCD / 2
    washer_area = math.pi * (S.M3_WASHER_R**2 - S.M3_CLEAR_R**2)
    for i, j in enumerate(jl, 1):
        name = f"joint {i}" if i <= exo.robot.dof else "gripper joint"
        m = j.bend_nm
        rows.append(
            {
                "element": f"{name}: case wall bending (printed upright: across layers)",
                "stress_mpa": m * 1000 / z_tube,
                "strength_mpa": S.PLA_STRENGTH_ACROSS_MPA,
                "bending_nm": m,
            }
        )
        for plate, angles in (("lower", P.PIVOT_LOWER_ANGLES), ("upper", P.PIVOT_UPPER_ANGLES)):
            f = L.bolt_group_force(m, angles, pcd)
            rows.append(
                {
                    "element": f"{name}: pivot {plate} plate screws, PLA under the washers",
                    "stress_mpa": f / washer_area,
                    "strength_mpa": S.PLA_COMPRESSIVE_MPA,
                    "force_n": f,
                }
            )
            rows.append(
                {
                    "element": f"{name}: pivot {plate} plate screws, steel (8.8)",
                    "stress_mpa": f / S.M3_STRESS_AREA_MM2,
                    "strength_mpa": S.M3_PROOF_MPA,
                    "force_n": f,
                }
            )
        for rim, angles in (("stop disc", P.RIM_ANGLES), ("cap", P.CAP_RIM_ANGLES)):
            f_rim = L.bolt_group_force(m, angles, S.RIM_SCREW_PCD / 2)
            rows.append(
                {
                    "element": f"{name}: {rim} rim screw inserts (pull-out)",
                    "stress_mpa": f_rim,
                    "strength_mpa": S.INSERT_PULLOUT_N,
                    "force_n": f_rim,
                    "unit": "N",
                }
            )
        f_fl = L.bolt_group_force(m, P.FLANGE_ANGLES, S.FLANGE_PCD / 2)
        rows.append(
            {
                "element": f"{name}: linkage flange inserts (pull-out)",
                "stress_mpa": f_fl,
                "strength_mpa": S.INSERT_PULLOUT_N,
                "force_n": f_fl,
                "unit": "N",
            }
        )
        # The module's faces: each flange insert pulls on the face plate. The pre case's floor is one print
        # with its wall, which holds it all round; the cap is a separate part that lifts off the rim where
        # it is pulled, so what holds it there is the rim screw beside each insert, and the strip is as wide
        # as that screw's head. The pre case prints floor down and the cap face down: both bend along
        # their layers.
        profile = {pm.name: pm.profile for pm in exo.module_parts}
        if P.CAP_RIM_ANGLES != P.FLANGE_ANGLES:
            raise ValueError("the cap's strip runs from each flange insert out to the rim screw beside it")
        wall_span = S.CASE_R - S.WALL - (fl_r + S.M3_INSERT_R)
        screw_span = S.RIM_SCREW_PCD / 2 - fl_r - S.M3_INSERT_R - S.M3_HEAD_R
        cap_t = S.POST_FACE_Z - S.POST_RIM_Z
        faces = (
            ("pre case floor", P.PRE_FLOOR_T, profile["joint_pre_case"], "case wall", wall_span, None),
            ("cap", cap_t, profile["joint_cap"], "rim screws", screw_span, S.M3_HEAD_R),
        )
        for face, t, prof, held, span, support_r in faces:
            skin, infill = L.plate_skin_mm(prof, flat=True), S.PROFILES[prof].infill
            sig = L.plate_strip_stress_mpa(f_fl, span, S.M3_INSERT_R, t, skin, infill, support_r)
            rows.append(
                {
                    "element": f"{name}: {face} ({t} mm) between flange inserts and {held}",
                    "stress_mpa": sig,
                    "strength_mpa": S.PLA_STRENGTH_ALONG_MPA,
                    "force_n": f_fl,
                }
            )
        # The tooth (a steel pin in the post floor) stops the joint against what gravity pushes into the
        # stop; the PLA round it bears the contact, peaking at the hole's mouth (p = F/(d L) + 6 F a/(d L^2)).
        f_t = stops[i - 1] * 1000 / S.BALL_RING_R
        a = S.GROOVE_DEPTH / 2
        p_pin = f_t / (S.TOOTH_W * S.PIN_EMBED) + 6 * f_t * a / (S.TOOTH_W * S.PIN_EMBED**2)
        rows.append(
            {
                "element": f"{name}: limiter tooth pin, PLA bearing",
                "stress_mpa": p_pin,
                "strength_mpa": S.PLA_COMPRESSIVE_MPA,
                "force_n": f_t,
            }
        )
    for r in rows:
        r["ratio"] = r["stress_mpa"] / r["strength_mpa"]
        r["ratio_exact"] = float(r["ratio"])
        for k in ("stress_mpa", "ratio", "bending_nm", "torsion_nm", "force_n"):
            if k in r:
                r[k] = round(float(r[k]), 3)
    return rows


# -- the whole check ---------------------------------------------------------------------------------------


def check_model(name: str, scale: float | None = None, poses: int = 200, walls: bool = True) -> dict:
    from ..robots.models import get
    from . import generate as G
    from . import operator as O

    t0 = time.monotonic()
    exo = A.build(name, scale)
    scale = exo.scale
    with tempfile.TemporaryDirectory(prefix=f"airexo-cad-{name}-") as tmp:
        manifest = G.generate(name, scale, Path(tmp), step=False, exo=exo)
        urdf_report = G.urdf_check(
            Path(tmp) / f"airexo_{exo.robot.name}.urdf", list(get(exo.robot.name).calibration)
        )
    harness = manifest["harness"]["per_arm_m"]
    mass = L.arm_mass(exo, harness)
    qs = L.sample_poses(exo, poses)
    bl = joint_backlash()
    per_joint = [math.radians(bl["deg"])] * exo.robot.dof
    err = handle_error_mm(exo, per_joint, qs)
    st = stresses(exo, mass, qs)
    worst = max(st, key=lambda r: r["ratio"])
    screws = all_screw_problems(exo)
    clashes = [r for r in linkage_interference(exo) if r["mm3"] > INTERFERENCE_TOL_MM3]
    mates = one_way(P.module_mates())
    fits = [f for pm in exo.module_parts + exo.camera_parts for f in pm.fits]
    sliding = [f for f in fits if f.kind == "sliding"]
    wall_rows = {}
    if walls:
        unique = {
            pm.name: pm for pm in exo.module_parts + exo.gripper_parts + exo.base_parts + exo.camera_parts
        }
        for ln in exo.arm.linkages:
            for pc in ln.pieces:
                unique[pc.name] = pc
        for n, pm in unique.items():
            w, where = min_wall(pm.solid)
            wall_rows[n] = {"mm": round(w, 3), "at": where}
    reach = O.reach_report(exo)
    out = {
        "model": exo.robot.name,
        "scale": scale,
        "backlash_deg_max": round(bl["deg"], 6),
        "backlash_deg_per_joint": {f"joint{i}": round(bl["deg"], 6) for i in range(1, exo.robot.dof + 1)},
        "backlash_path": bl["path"],
        "encoder_quantization_deg": round(math.degrees(2 * QUANT_RAD), 4),
        "handle_error_mm_max": round(err, 3),
        "one_way_interfaces": all(m["one_way"] and m["mirrored_part_fits"] is not False for m in mates),
        "interfaces": mates,
        "screw_breakthroughs": len(screws),
        "screws_checked": screw_count(exo),
        "screw_problems": screws,
        "linkage_interference_mm3_max": max((r["mm3"] for r in clashes), default=0.0),
        "linkage_interference": clashes,
        "min_wall_mm": min((w["mm"] for w in wall_rows.values()), default=None),
        "walls": wall_rows,
        "min_sliding_clearance_mm": round(min(f.radial_mm for f in sliding), 3),
        "fits": [{"fit": f.name, "kind": f.kind, "radial_mm": f.radial_mm} for f in fits],
        "stress_ratio_max": round(worst["ratio"], 3),
        "stress_worst": worst,
        "stresses": st,
        "pla_strength_mpa": {
            "along_layers": S.PLA_STRENGTH_ALONG_MPA,
            "across_layers": S.PLA_STRENGTH_ACROSS_MPA,
            "source": "docs/references.md, PLA strength",
        },
        "mass_kg_per_arm": round(mass.kg, 3),
        "joint_loads_nm": [
            {"axis": round(j.axis_nm, 2), "bending": round(j.bend_nm, 2)}
            for j in L.joint_loads(exo, mass, qs)
        ],
        "rod_radius_mm": {ln.name: ln.rod_r for ln in exo.arm.linkages},
        "flange_plate_mm": {ln.name: ln.flange_t for ln in exo.arm.linkages},
        **reach,
        "stl_all_fit_bed": all(p["fits_bed"] for p in manifest["parts"]),
        "plates": len(manifest["plates"]),
        "supports": {p["name"]: p["supports"] for p in manifest["parts"] if p["supports"]},
        "bom_total_usd": manifest["bom_total_usd"],
        # the paper's $600 counts the encoders and the printing, mechanical parts and wires only
        "bom_by_category_usd": manifest["bom_by_category_usd"],
        "power": manifest["power"],
        "exo_urdf": urdf_report,
        "seconds": round(time.monotonic() - t0, 1),
    }
    out["passes"] = passes(out)
    return out


def passes(r: dict) -> dict[str, bool]:
    ok = {
        "backlash_deg_max": r["backlash_deg_max"] <= LIMITS["backlash_deg_max"],
        "handle_error_mm_max": r["handle_error_mm_max"] <= LIMITS["handle_error_mm_max"],
        "one_way_interfaces": bool(r["one_way_interfaces"]),
        "screw_breakthroughs": r["screw_breakthroughs"] == 0,
        "linkage_interference_mm3_max": r["linkage_interference_mm3_max"]
        <= LIMITS["linkage_interference_mm3_max"],
        "min_sliding_clearance_mm": r["min_sliding_clearance_mm"]
        >= LIMITS["min_sliding_clearance_mm"] - 1e-9,
        # the unrounded worst ratio: a figure rounded to 0.333 must not pass a 0.3334 stress
        "stress_ratio_max": r["stress_worst"]["ratio_exact"] <= LIMITS["stress_ratio_max"],
        "handles_in_reach": all(r["handles_in_reach"].values()),
        "stl_all_fit_bed": r["stl_all_fit_bed"],
        "bom_total_usd": r["bom_total_usd"] <= LIMITS["bom_total_usd"],
        "exo_urdf": r["exo_urdf"]["loads"] and r["exo_urdf"]["self_collision_free"],
    }
    if r["min_wall_mm"] is not None:
        ok["min_wall_mm"] = r["min_wall_mm"] >= LIMITS["min_wall_mm"] - 1e-6
    return ok


def main(argv: list[str] | None = None) -> int:
    from ..robots.models import canonical, names

    ap = argparse.ArgumentParser(prog="python -m airexo_host.cad.checks", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--model", action="append", help="arm model (repeatable; default: every model of the table)"
    )
    ap.add_argument("--out", type=Path, default=Path("bench/hardware.json"))
    ap.add_argument("--poses", type=int, default=200, help="random poses for the load case and the errors")
    ap.add_argument(
        "--no-walls", action="store_true", help="skip the wall-thickness measurement (slowest part)"
    )
    args = ap.parse_args(argv)
    models = [canonical(m) for m in (args.model or names())]
    report = {"limits": LIMITS, "models": {}}
    failed = []
    for m in models:
        r = check_model(m, poses=args.poses, walls=not args.no_walls)
        report["models"][m] = r
        bad = [k for k, v in r["passes"].items() if not v]
        print(
            f"{m}: backlash {r['backlash_deg_max']:.4f} deg, handle error {r['handle_error_mm_max']:.2f} mm, "
            f"stress ratio {r['stress_ratio_max']:.2f}, walls {r['min_wall_mm']} mm, "
            f"{r['mass_kg_per_arm']:.2f} kg/arm, BOM ${r['bom_total_usd']:.2f} "
            f"(paper's scope ${r['bom_by_category_usd']['paper_scope']:.2f}), {r['seconds']} s"
            + (f"  FAILS: {', '.join(bad)}" if bad else "")
        )
        failed += [f"{m}: {b}" for b in bad]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".partial")
    tmp.write_text(json.dumps(report, indent=1) + "\n")
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    if failed:
        print("hardware checks failed: " + "; ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
