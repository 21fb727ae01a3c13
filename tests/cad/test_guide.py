"""cad/ASSEMBLY.md: its pictures exist and are small, its limiter table is the model's, and the pictures are
rendered into the command's output folder only."""

from __future__ import annotations

import json
import re

import numpy as np
from airexo_host.cad import guide
from airexo_host.cad.parts import limiter_stop_disc
from airexo_host.cad.render import COLOURS, Scene, render
from conftest import REPO
from PIL import Image

DOC = REPO / "cad" / "ASSEMBLY.md"


def test_every_step_has_its_picture_in_the_guide():
    text = DOC.read_text()
    refs = re.findall(r"!\[[^\]]*\]\((guide/[^)]+\.png)\)", text)
    names = {step.__name__ for step in guide.STEPS}
    assert (
        len(refs) == len(names) == 9
    )  # print, module, limiter, linkages, gripper, base, wiring, power-up, calib
    for ref in refs:
        path = REPO / "cad" / ref
        assert path.exists(), f"{ref} missing: run `make cad-guide`"
        assert path.stat().st_size < 200_000, f"{ref} is {path.stat().st_size} B (limit 200 KB)"
        with Image.open(path) as img:
            assert img.format == "PNG" and img.width >= 800


def test_limiter_table_matches_the_rizon4_model(generated):
    rows = {
        r["joint"]: r for r in json.loads((generated["rizon4"] / "joints.json").read_text())["arms"]["left"]
    }
    table = {}
    for line in DOC.read_text().splitlines():
        m = re.match(r"\| (joint\d|gripper) \| ([^|]+) \| [^|]+ \| [^|]+ \| ([\d.]+) \|", line)
        if m:
            table[f"left_{m.group(1)}"] = (
                [float(x.replace("−", "-")) for x in m.group(2).split(",")],
                float(m.group(3)),
            )
    assert set(table) == set(rows)
    for joint, (seats, short) in table.items():
        assert sorted(seats) == rows[joint]["ball_seats_deg"], joint
        assert short == round(rows[joint]["shortfall_deg"], 1), joint


def test_the_guide_counts_the_inserts_and_flange_screws_the_model_has(generated):
    from airexo_host.cad.parts import FLANGE_ANGLES

    parts = {p["name"]: p for p in json.loads((generated["rizon4"] / "manifest.json").read_text())["parts"]}
    text = " ".join(DOC.read_text().split())
    m = re.search(
        r"(\d+) in each pre case \(.*?\), (\d+) in each post case \(.*?\), (\d+) in each cap, "
        r"(\d+) in each gripper handle, (\d+) in the base",
        text,
    )
    assert m, "the insert list of step 1 is missing"
    names = ("joint_pre_case", "joint_post_case", "joint_cap", "gripper_handle_L", "base_frame")
    for name, n in zip(names, m.groups(), strict=True):
        assert int(n) == parts[name]["hardware"]["insert_m3"], name
    flange = re.search(r"Each flange takes (\d+) × M3 into the module's inserts", text)
    assert flange and int(flange.group(1)) == len(FLANGE_ANGLES)


def test_renderer_draws_the_named_part(tmp_path):
    from airexo_host.cad.mesh import to_mesh

    sc = Scene()
    sc.add(to_mesh(limiter_stop_disc().solid, 0.3, 0.6), None, "limiter")
    path = tmp_path / "disc.png"
    render(sc, path, "test", size=(400, 300))
    rgb = np.asarray(Image.open(path).convert("RGB")).reshape(-1, 3).astype(int)
    orange = np.array(COLOURS["limiter"])
    # Lit or shaded, the disc's pixels keep the hue of its colour: mostly red, some green, little blue.
    near = (rgb[:, 0] > rgb[:, 2] + 60) & (rgb[:, 1] > rgb[:, 2] + 20)
    assert near.mean() > 0.05, "the part is not in the picture"
    assert orange[0] > orange[2]


def test_guide_pictures_go_under_out_only(tmp_path):
    """`cad --guide` renders into OUT/guide/; the source tree's cad/guide/ is `make cad-guide`'s to update."""
    import hashlib

    from airexo_host import cli

    src = REPO / "cad" / "guide"
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in src.glob("*.png")}
    out = tmp_path / "rizon4"
    assert cli.main(["cad", "--model", "rizon4", "--no-step", "--guide", "--out", str(out)]) == 0
    pics = sorted(p.name for p in (out / "guide").glob("*.png"))
    assert len(pics) == len(guide.STEPS) == 9
    assert {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in src.glob("*.png")} == before
    assert sorted(before) == pics, "cad/guide/ has the same pictures the command renders (make cad-guide)"
