"""The hardware checks (airexo_host.cad.checks): each catches what it is for, and the Rizon 4 build meets
them (the light form of `make cad-check`; the full one writes bench/hardware.json for every model)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import trimesh
from airexo_host.cad import checks as C
from airexo_host.cad import harness as H
from airexo_host.cad import operator as O
from airexo_host.cad import parts as P
from airexo_host.cad import spec as S
from build123d import Solid
from conftest import REPO


@pytest.fixture(scope="module")
def report() -> dict:
    """The full check of the Rizon 4 build (about two minutes on a quiet machine)."""
    return C.check_model("rizon4", poses=120)


# -- one-way interfaces ------------------------------------------------------------------------------------


@pytest.mark.parametrize("mate", P.module_mates(), ids=lambda m: m.name)
def test_every_mating_pair_lines_up_at_zero_only(mate):
    # every rotation at which one hole of a part meets one of its mate's, tried in full
    cands = {round((b[0] - a[0]) % 360, 6) for a in mate.a for b in mate.b}
    assert len(cands) > 1 or len(mate.a) == 1
    assert C.aligning_rotations(mate) == [0.0], mate.name
    if mate.mirror_symmetric:
        assert C.mirror_ok(mate), "the right arm's mirrored linkage must fit the same module"


def test_a_pattern_repeating_every_120_degrees_is_caught():
    old = tuple((a, 28.5, "M3") for a in (60.0, 180.0, 300.0))  # the rim pattern before: fits three ways
    assert C.aligning_rotations(P.Mate("old rim", old, old)) == [0.0, 120.0, 240.0]


# -- the drive -------------------------------------------------------------------------------------------


def test_the_old_hexagon_key_turned_three_degrees_the_new_drive_holds():
    # A 10 mm hexagon in a 10.3 mm recess: corner radius 5.77 mm against the recess's 5.15 mm flat distance.
    old = C.hex_free_play_deg(10.0, 10.3)
    assert 3.0 < old < 3.3 and old > 30 * math.degrees(2 * C.QUANT_RAD) / 2
    bl = C.joint_backlash()
    assert all(j["holds"] for j in bl["path"]), "every joint of the drive must hold by friction"
    assert 0 < bl["deg"] <= C.LIMITS["backlash_deg_max"]


def test_a_slipping_joint_adds_its_clearance(monkeypatch):
    monkeypatch.setattr(S, "M3_PRELOAD_IN_PLA_N", 0.01)  # no preload left: every friction joint slips
    bl = C.joint_backlash()
    assert not any(j["holds"] for j in bl["path"])
    assert bl["deg"] > 1.0


# -- screws and walls -------------------------------------------------------------------------------------


def test_every_screw_of_the_module_bites_and_stays_in_its_hole():
    parts = P.joint_module()
    stack = [(pm.solid, np.eye(4)) for pm in parts]
    n = 0
    for pm in parts:
        for sc in pm.screws:
            assert C.screw_problems(sc, stack) == [], (pm.name, sc.where)
            n += 1
    # pivot lower and upper plates, encoder face, stop disc rim, cap rim, hub flange, hub clamp: the guide's
    # step 2
    assert n == 4 + 4 + 3 + 5 + 6 + 2 + 1


def test_a_screw_too_long_for_its_hole_is_caught():
    cap = P.joint_cap()
    stack = [(pm.solid, np.eye(4)) for pm in P.joint_module()]
    sc = cap.screws[0]
    long = dataclasses.replace(sc, length=sc.length + 4, item="screw_m3x12")
    probs = C.screw_problems(long, stack)
    assert any("hole ending" in p for p in probs) and any("printed material" in p for p in probs)


def test_a_thin_wall_is_measured():
    from airexo_host.cad.parts import box, cut_all, cyl

    block = cut_all(box(0, 20, 0, 20, 0, 10), [cyl(3.0, -1, 11, 3.5, 10)])  # 0.5 mm from the x = 0 face
    w, where = C.min_wall(block)
    assert w == pytest.approx(0.5, abs=1e-6) and where is not None
    w_ok, _ = C.min_wall(P.joint_cap().solid)
    assert w_ok >= S.MIN_WALL_MM - 1e-6


def test_the_stress_limit_is_a_third_of_the_strength_unrounded():
    # docs/references.md, "PLA strength": every printed load path held to a third (0.33) of the strength
    assert C.LIMITS["stress_ratio_max"] == pytest.approx(0.33, abs=1e-12)
    assert S.PLA_STRENGTH_ALONG_MPA == 33.0 and S.PLA_STRENGTH_ACROSS_MPA == 16.0

    def verdict(ratio: float) -> bool:
        r = {"stress_ratio_max": round(ratio, 3), "stress_worst": {"ratio_exact": ratio}}
        return C.passes({**PASSING, **r})["stress_ratio_max"]

    assert verdict(0.33)
    assert not verdict(0.3304)  # rounds to 0.330 in the file, still over the limit
    assert not verdict(0.3325)


PASSING = {
    "backlash_deg_max": 0.0,
    "handle_error_mm_max": 0.0,
    "one_way_interfaces": True,
    "screw_breakthroughs": 0,
    "linkage_interference_mm3_max": 0.0,
    "min_sliding_clearance_mm": 0.2,
    "handles_in_reach": {"default": True},
    "stl_all_fit_bed": True,
    "bom_total_usd": 0.0,
    "exo_urdf": {"loads": True, "self_collision_free": True},
    "min_wall_mm": None,
}


def test_a_rod_through_the_next_modules_case_is_caught(light_exo):
    # What a router can do where two joints sit closer than two cases: run the rod through the case.
    assert [r for r in C.linkage_interference(light_exo) if r["mm3"] > C.INTERFERENCE_TOL_MM3] == []
    arm = light_exo.arm
    ln = arm.linkages[2]
    f = arm.joint_origins[2] @ arm.modules[2].placement  # module 3, where linkage 2 ends
    centre = f[:3, 3]
    across = P.cyl_between(centre - 40 * f[:3, 0], centre + 40 * f[:3, 0], 5.0)
    pc = ln.pieces[0]
    bad_ln = dataclasses.replace(ln, pieces=[dataclasses.replace(pc, solid=pc.solid.fuse(across))])
    linkages = [*arm.linkages[:2], bad_ln, *arm.linkages[3:]]
    bad = dataclasses.replace(light_exo, arm=dataclasses.replace(arm, linkages=linkages))
    rows = [r for r in C.linkage_interference(bad) if r["mm3"] > C.INTERFERENCE_TOL_MM3]
    assert [(r["linkage"], r["module"]) for r in rows] == [(pc.name, 3)]
    assert rows[0]["mm3"] == pytest.approx(math.pi * 5.0**2 * 2 * S.CASE_R, rel=0.05)


def test_the_ur5_wrist_fits_at_its_table_scale():
    # At 80 % the UR5's wrist joints sit closer than two module cases leave room for a rod between them;
    # the arm-model table builds it at 1.0, where the rods run clear and every screw bites.
    from airexo_host.cad import assembly as A

    exo = A.build("ur5", limit=False)
    assert exo.scale == 1.0
    assert [r for r in C.linkage_interference(exo) if r["mm3"] > C.INTERFERENCE_TOL_MM3] == []
    assert C.all_screw_problems(exo) == []
    small = A.build("ur5", 0.8, limit=False)
    clash = {(r["linkage"], r["module"]) for r in C.linkage_interference(small) if r["mm3"] > 1000}
    assert clash == {("link_4", 5), ("link_5", 6)}


# -- the load case ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def light_exo():
    from airexo_host.cad import assembly as A

    return A.build("rizon4", size=False, limit=False)


def test_the_holding_hand_carries_part_of_the_arm(light_exo, monkeypatch):
    from airexo_host.cad import loads as L

    exo = light_exo
    mass = L.arm_mass(exo)
    g = L.gravity_in_arm(exo)
    weight = S.G * sum(lp.kg for lp in mass.lumps if lp.body >= 1)
    for q in L.sample_poses(exo, 30)[-30:]:
        frames = L.body_frames(exo, q)
        body, kg, pos = L.world_lumps(mass, frames)
        f = L.hand_force(exo, frames, body, kg, pos, g)
        assert np.linalg.norm(f) <= weight + 1e-9  # a hand that supports, not one that pulls the arm about
        grip = L.grip_position(exo, frames)
        torque = [
            float((L._distal_moment(kg[body >= i], pos[body >= i], o, g) + L._hand_moment(f, grip, o)) @ a)
            for i, (o, a) in enumerate(L._joint_axes(exo, frames), 1)
        ]
        free = [
            float(L._distal_moment(kg[body >= i], pos[body >= i], o, g) @ a)
            for i, (o, a) in enumerate(L._joint_axes(exo, frames), 1)
        ]
        assert np.linalg.norm(torque) <= np.linalg.norm(free) + 1e-9
    qs = L.sample_poses(exo, 40)
    held = L.joint_loads(exo, mass, qs)
    monkeypatch.setattr(L, "hand_force", lambda *a: np.zeros(3))  # the hand lets go: a cantilever
    free_loads = L.joint_loads(exo, mass, qs)
    assert held[0].bend_nm < free_loads[0].bend_nm


def test_every_plate_a_screw_pulls_on_is_in_the_load_case(report):
    """Flange plates at both ends of every linkage, and both faces of every module, carry a stress row."""
    elements = [r["element"] for r in report["stresses"]]
    for k in range(8):
        for end in ("start", "end"):
            assert any(e.startswith(f"link_{k} {end} flange plate (") for e in elements), (k, end)
    for name in [f"joint {i}" for i in range(1, 8)] + ["gripper joint"]:
        assert f"{name}: pre case floor ({P.PRE_FLOOR_T} mm) between flange inserts and case wall" in elements
        cap = S.POST_FACE_Z - S.POST_RIM_Z
        # the cap is a separate print: where a flange insert pulls it off the rim, the rim screw holds it
        assert f"{name}: cap ({cap} mm) between flange inserts and rim screws" in elements


@pytest.fixture(scope="module")
def sized_exo():
    from airexo_host.cad import assembly as A

    return A.build("rizon4", limit=False)


def test_a_flange_plate_too_thin_for_its_moment_is_caught(sized_exo):
    from airexo_host.cad import loads as L

    # the strip between a screw and the root cone, a cantilever: 6 F a / (b t^2), b = seat + 2 a, for a plate
    # solid through (skins meeting in the middle)
    solid = 6 * 100 * 6 / (17.8 * 25)
    assert L.plate_strip_stress_mpa(100.0, 6.0, 2.9, 5.0, 2.5, 0.1) == pytest.approx(solid)
    # 1 mm skins over 3 mm of 10 % infill: (125 - 0.9 * 27) / 125 of the solid plate's second moment
    assert L.plate_strip_stress_mpa(100.0, 6.0, 2.9, 5.0, 1.0, 0.1) == pytest.approx(solid * 125 / 100.7)
    # held at a screw head (r 2.9) rather than along a wall: the strip is that narrow, b = 5.8
    held = L.plate_strip_stress_mpa(100.0, 6.0, 2.9, 5.0, 2.5, 0.1, support_r_mm=2.9)
    assert held == pytest.approx(6 * 100 * 6 / (5.8 * 25))
    exo = sized_exo
    mass = L.arm_mass(exo)
    qs = L.sample_poses(exo, 40)

    def flange_rows(e) -> list[dict]:
        return [r for r in C.stresses(e, mass, qs) if "flange plate" in r["element"]]

    sized = flange_rows(exo)
    assert max(r["ratio"] for r in sized) <= C.LIMITS["stress_ratio_max"]
    plates = [ln.flange_t for ln in exo.arm.linkages]
    assert plates[0] > P.FLANGE_T and min(plates) == P.FLANGE_T  # thick at the shoulder, thin at the wrist
    # link_0 with the thinnest plate, as every flange was before the plates were sized: caught
    arm = exo.arm
    thin_arm = dataclasses.replace(
        arm, linkages=[dataclasses.replace(arm.linkages[0], flange_t=P.FLANGE_T), *arm.linkages[1:]]
    )
    thin = max(flange_rows(dataclasses.replace(exo, arm=thin_arm)), key=lambda r: r["ratio"])
    assert thin["element"].startswith("link_0") and thin["ratio"] > 1.5 * C.LIMITS["stress_ratio_max"]


def test_a_rod_is_as_strong_as_its_slicing():
    from airexo_host.cad import loads as L

    p = S.PROFILES["structural"]
    for r in (7.0, 12.0, 16.0):
        ri = r - p.shell_mm
        tube = math.pi / 4 * (r**4 - ri**4 + p.infill * ri**4)
        upright, j = L.rod_section(r, "structural", flat=False)
        assert upright == pytest.approx(tube, rel=0.01) and j == pytest.approx(2 * tube, rel=0.01)
        # lying flat the skin thins between the perimeters and the top layers: weaker than the tube
        flat, _ = L.rod_section(r, "structural", flat=True)
        assert 0.9 * tube < flat < tube
        # the module parts' 4 layers (0.8 mm) under 3 perimeters (1.35 mm) would leave it far weaker
        thin, _ = L.rod_section(r, "module", flat=True)
        ri = r - S.PROFILES["module"].shell_mm
        assert thin < 0.85 * math.pi / 4 * (r**4 - ri**4 + 0.2 * ri**4)
    # the stress follows: flat is the weaker
    flat_mpa, upright_mpa = (L.rod_stress_mpa(5.0, 1.0, 10.0, "structural", f) for f in (True, False))
    assert flat_mpa > upright_mpa


def test_a_module_face_is_as_strong_as_its_slicing():
    from airexo_host.cad import assembly as A
    from airexo_host.cad import loads as L

    exo = A.build("ur5", limit=False)  # the heaviest shoulder load on the caps
    mass = L.arm_mass(exo)
    qs = L.sample_poses(exo, 40)

    def cap_row(e) -> dict:
        return next(r for r in C.stresses(e, mass, qs) if r["element"].startswith("joint 1: cap ("))

    assert L.plate_skin_mm("face", flat=True) == pytest.approx(1.6)  # 8 layers of 0.2 mm
    thin = [
        dataclasses.replace(pm, profile="module") if pm.name == "joint_cap" else pm for pm in exo.module_parts
    ]
    as_printed, thin_skins = cap_row(exo), cap_row(dataclasses.replace(exo, module_parts=thin))
    # 6 mm cap over 20 % infill: 1.6 mm skins keep 1 - 0.8 (2.8/6)^3 of a solid plate's second moment, 0.8 mm
    # ones 1 - 0.8 (4.4/6)^3
    kept = (1 - 0.8 * 2.8**3 / 216) / (1 - 0.8 * 4.4**3 / 216)
    assert thin_skins["stress_mpa"] == pytest.approx(as_printed["stress_mpa"] * kept, rel=1e-3)  # 3 decimals
    # printed with the module parts' 4 layers, the cap would fail the limit; with its own 8 it passes
    assert as_printed["ratio"] <= C.LIMITS["stress_ratio_max"] < thin_skins["ratio"]


def test_a_flange_standing_up_on_the_bed_is_held_to_the_across_layer_strength(light_exo):
    from airexo_host.cad import loads as L

    for ln in light_exo.arm.linkages:
        legs, (start, end) = L.print_flat(ln)  # a leg lying flat has its end plates standing up
        if legs[0]:
            assert not start, ln.name
        if legs[-1]:
            assert not end, ln.name
    assert L.layer_strength(False) == S.PLA_STRENGTH_ACROSS_MPA < L.layer_strength(True)


# -- the Rizon 4 build meets the acceptance figures --------------------------------------------------------


def test_rizon4_meets_the_hardware_figures(report):
    r = report
    assert r["backlash_deg_max"] <= 0.1
    assert r["handle_error_mm_max"] <= 3.0
    assert r["one_way_interfaces"] is True
    assert r["screw_breakthroughs"] == 0 and r["screws_checked"] > 60
    assert r["linkage_interference"] == [] and r["passes"]["linkage_interference_mm3_max"]
    assert r["min_wall_mm"] >= 1.2 - 1e-6
    assert r["min_sliding_clearance_mm"] >= 0.2 - 1e-9
    assert r["stress_worst"]["ratio_exact"] <= C.LIMITS["stress_ratio_max"], r["stress_worst"]
    assert r["passes"]["stress_ratio_max"]
    assert all(r["handles_in_reach"].values()), r["reach"]
    assert r["stl_all_fit_bed"] and r["plates"] > 5
    assert r["exo_urdf"]["loads"] and r["exo_urdf"]["inertials"] and r["exo_urdf"]["self_collision_free"]
    assert r["exo_urdf"]["collision_geometries"] > 40
    # every figure is measured, and the mass reported with what it is made of
    assert 1.0 < r["mass_kg_per_arm"] < 5.0
    assert set(r["backlash_deg_per_joint"]) == {f"joint{i}" for i in range(1, 8)}


def test_the_committed_report_is_this_models(report):
    """bench/hardware.json (make cad-check) holds today's Rizon 4 figures."""
    path = REPO / "bench" / "hardware.json"
    committed = json.loads(path.read_text())["models"]["rizon4"]
    for key in ("backlash_deg_max", "min_wall_mm", "min_sliding_clearance_mm", "screw_breakthroughs",
                "one_way_interfaces", "bom_total_usd"):
        assert committed[key] == report[key], f"{key}: bench/hardware.json is stale (make cad-check)"
    for key in ("handle_error_mm_max", "stress_ratio_max", "mass_kg_per_arm"):
        assert committed[key] == pytest.approx(report[key], rel=0.05), key


# -- the operator model -------------------------------------------------------------------------------------


def test_presets_come_from_the_survey_and_order_by_size():
    s, m, lg = (O.preset(n) for n in ("small", "median", "large"))
    assert s.reach < m.reach < lg.reach
    assert s.shoulder_breadth < m.shoulder_breadth < lg.shoulder_breadth
    assert m.upper_arm == pytest.approx((307 + 336) / 2)  # ANSUR II women's and men's means
    with pytest.raises(ValueError, match="use one of median, small, large"):
        O.preset("giant")


def test_preset_reach_matches_published_shoulder_grip_lengths():
    # docs/references.md, [bodyspace]: shoulder-grip length, British adults, women 5th 555 and 50th 600 mm,
    # men 50th 665 and 95th 715 mm; the model builds reach from ANSUR II segment lengths instead
    assert O.preset("small").reach == pytest.approx(555, rel=0.03)
    assert O.preset("median").reach == pytest.approx((600 + 665) / 2, rel=0.03)
    assert O.preset("large").reach == pytest.approx(715, rel=0.03)
    assert O.GRIP_FRACTION == pytest.approx(1 - 0.6)  # fingertip reach = grip reach + 60 % hand length


def test_reach_and_mount_tilt_per_wearer(report):
    frac = report["reachable_fraction_of_robot_limit_box"]
    assert 0 < frac["small"] <= frac["median"] <= frac["large"] <= 1
    assert set(report["mount_tilt_deg"]) == {"median", "small", "large"}


# -- printing ---------------------------------------------------------------------------------------------


def test_plates_fit_the_bed(generated):
    plates = sorted((generated["rizon4"] / "plates").glob("plate_*.stl"))
    assert plates
    for p in plates:
        m = trimesh.load_mesh(p)
        lo, hi = m.bounds
        assert lo[0] >= -0.5 and lo[1] >= -0.5 and lo[2] >= -1e-6, p.name
        assert hi[0] <= S.BED_MM[0] + 0.5 and hi[1] <= S.BED_MM[1] + 0.5 and hi[2] <= S.BED_MM[2], p.name


def test_every_part_says_how_to_print_it(generated):
    manifest = json.loads((generated["rizon4"] / "manifest.json").read_text())
    for p in manifest["parts"]:
        ps = p["print_settings"]
        assert ps["material"] == "PLA" and ps["perimeters"] >= 3 and 0 < ps["infill"] < 1, p["name"]
        assert p["print_orientation"], p["name"]
    names = {p["name"] for p in manifest["parts"]}
    assert "tolerance_coupon" in names
    assert any(p["supports"] for p in manifest["parts"]), "the parts that need supports are named"


def test_stl_files_lie_on_the_bed(generated):
    for f in (generated["rizon4"] / "stl").glob("*.stl"):
        assert trimesh.load_mesh(f).bounds[0][2] == pytest.approx(0, abs=1e-4), f.name


# -- wiring -----------------------------------------------------------------------------------------------


def test_pins_are_the_firmware_boards():
    pins = H.read_pins()
    assert pins.source == "firmware/ports/stm32f405/boards/generic/board_config.h"
    readme = (REPO / "firmware" / "README.md").read_text()
    for pin in (*pins.host, *pins.buses[0][1:], *pins.buses[1][1:], *pins.can):
        assert pin in readme, f"{pin} is not in firmware/README.md's wiring table"
    feather = H.read_pins(feather=True)
    assert feather.name == "feather-f405" and feather.host == ("PB6", "PB7")


def test_harness_is_measured_along_the_arm(generated):
    hn = json.loads((generated["rizon4"] / "harness.json").read_text())
    segs = hn["segments"]
    assert len(segs) == 8  # board -> J1, J1 -> J2, ..., J7 -> gripper
    assert all(s["slack_m"] > 0 for s in segs[1:]) and segs[0]["slack_m"] == 0
    assert hn["per_arm_m"] == pytest.approx(sum(s["length_m"] for s in segs), abs=1e-6)
    assert set(hn["pinout"]) == {"1", "2", "3", "4"}
    pw = hn["power"]
    assert pw["encoders_ma"] == 16 * S.ENC_CURRENT_MA
    assert not pw["usb2_port_enough"] and pw["last_encoder_ok"] and pw["regulator_ok"]


def test_usb_serial_in_the_bom_does_the_host_links_rate(generated):
    bom = (generated["rizon4"] / "bom.csv").read_text()
    assert "CP2102N" in bom and "CP2102 /" not in bom and "CH340" not in bom


def test_board_and_camera_are_on_the_base_s_back():
    from airexo_host.cad import assembly as A

    assert A.MAST_XY[0] + A.MAST_R + 5 < -A.PLATE_T + 1e-9 or A.MAST_XY[0] < -A.PLATE_T
    base = A.base_frame()
    bb = base.solid.bounding_box()
    assert bb.max.X <= 1e-6, "nothing stands out of the face that lies on the wearer"
    assert isinstance(base.solid, Solid)
