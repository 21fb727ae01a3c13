"""bom.csv: the committed list is the model's (Rizon 4 build), priced under the paper's $600."""

from __future__ import annotations

import csv
import json
import math
from collections import Counter

import pytest
import trimesh
from airexo_host.cad import spec
from conftest import REPO, ROBOTS

TARGET_USD = 600.0  # paper, Sec. III: about $600 in total


def rows(text: str) -> dict[str, dict[str, str]]:
    return {r["item"]: r for r in csv.DictReader(text.splitlines())}


@pytest.fixture(scope="module")
def committed() -> dict[str, dict[str, str]]:
    return rows((REPO / "bom.csv").read_text())


def test_committed_bom_matches_the_model(committed, generated):
    model = rows((generated["rizon4"] / "bom.csv").read_text())
    assert set(committed) == set(model), "bom.csv is stale: run `make cad-guide` to regenerate it"
    for item, r in model.items():
        assert committed[item]["quantity"] == r["quantity"], f"{item}: bom.csv is stale (make cad-guide)"


def test_total_is_the_sum(committed):
    lines = [r for k, r in committed.items() if k != "TOTAL"]
    for r in lines:
        assert float(r["total_usd"]) == pytest.approx(
            float(r["quantity"]) * float(r["unit_price_usd"]), abs=0.006
        )
        assert r["description"] and r["used_in"], f"{r['item']} needs a description and where it is used"
    total = float(committed["TOTAL"]["total_usd"])
    assert total == pytest.approx(sum(float(r["total_usd"]) for r in lines), abs=0.01)


def test_the_target_is_checked_and_reported(committed):
    """`make cad-check` holds every model's total to the paper's $600 and records whether it met it, with
    the same figure as bom.csv (Rizon 4)."""
    report = json.loads((REPO / "bench" / "hardware.json").read_text())
    total = float(committed["TOTAL"]["total_usd"])
    assert report["limits"]["bom_total_usd"] == TARGET_USD
    assert report["models"]["rizon4"]["bom_total_usd"] == pytest.approx(total, abs=0.01), (
        "bom.csv and bench/hardware.json disagree"
    )
    for model, r in report["models"].items():
        assert r["passes"]["bom_total_usd"] == (r["bom_total_usd"] <= TARGET_USD), model


def test_the_papers_cost_categories_add_up_to_the_total(committed, generated):
    """The paper's $600 is 16 encoders plus printing, mechanical parts and wires; the BOM reports that part
    of itself beside the electronics and the vest, which the paper leaves out, and they sum to the total."""
    from airexo_host.cad import bom as B

    manifest = json.loads((generated["rizon4"] / "manifest.json").read_text())
    cats = manifest["bom_by_category_usd"]
    four = (B.ENCODERS, B.BUILD, B.ELECTRONICS, B.VEST)
    assert sum(cats[c] for c in four) == pytest.approx(manifest["bom_total_usd"], abs=0.02)
    assert cats["paper_scope"] == pytest.approx(cats[B.ENCODERS] + cats[B.BUILD], abs=0.01)
    assert cats[B.ENCODERS] == float(committed["encoder"]["total_usd"]) == 16 * 30.0
    by_hand = {c: 0.0 for c in four}
    for item, r in committed.items():
        if item != "TOTAL":
            by_hand[B.category(item)] += float(r["total_usd"])
    assert by_hand == pytest.approx({c: cats[c] for c in four}, abs=0.02)
    assert B.category("stm32f405_board") == B.category("psu_5v") == B.ELECTRONICS
    assert B.category("damping_pivot") == B.category("screw_m3x8") == B.category("cable_4core") == B.BUILD
    with pytest.raises(KeyError):
        B.category("flux_capacitor")
    report = json.loads((REPO / "bench" / "hardware.json").read_text())
    assert report["models"]["rizon4"]["bom_by_category_usd"] == cats, "bench/hardware.json is stale"


# A known shortfall, kept visible in every run (strict: it fails the suite once the BOM meets the target,
# so the marker has to go then): 16 encoders at $30 are $480 and the other bought parts about $122 before
# any plastic, so rizon4, panda and iiwa14 total about $655.
@pytest.mark.xfail(strict=True, reason="BOM over the paper's $600 for rizon4, panda and iiwa14 (about $655)")
def test_the_total_is_within_the_papers_600_dollars(committed):
    report = json.loads((REPO / "bench" / "hardware.json").read_text())
    over = {m: r["bom_total_usd"] for m, r in report["models"].items() if r["bom_total_usd"] > TARGET_USD}
    assert over == {}, over


@pytest.mark.parametrize("robot", ROBOTS)
def test_fastener_counts_are_the_model_holes_times_prints(generated, robot):
    out = generated[robot]
    manifest = json.loads((out / "manifest.json").read_text())
    want: Counter = Counter()
    for p in manifest["parts"]:
        for k, v in p["hardware"].items():
            want[k] += v * p["copies"]
    bom = rows((out / "bom.csv").read_text())
    for item, n in want.items():
        assert int(bom[item]["quantity"]) == n, item


@pytest.mark.parametrize("robot", ROBOTS)
def test_encoders_pivots_and_balls_come_from_the_joints(generated, robot):
    out = generated[robot]
    table = json.loads((out / "joints.json").read_text())
    bom = rows((out / "bom.csv").read_text())
    joints = sum(len(v) for v in table["arms"].values())  # every joint and gripper has one module
    assert int(bom["encoder"]["quantity"]) == joints == (16 if robot != "ur5" else 14)
    assert int(bom["damping_pivot"]["quantity"]) == joints
    balls = sum(r["balls"] for v in table["arms"].values() for r in v)
    assert int(bom["steel_ball_5mm"]["quantity"]) == balls


@pytest.mark.parametrize("robot", ["rizon4", "ur5"])
def test_filament_is_the_printed_parts_plastic(generated, robot):
    out = generated[robot]
    manifest = json.loads((out / "manifest.json").read_text())
    grams = 0.0
    for p in manifest["parts"]:
        m = trimesh.load_mesh(out / "stl" / f"{p['name']}.stl")
        # slicer-like: a solid skin over it (its perimeters or its top and bottom layers, the thicker), then
        # sparse infill
        ps = p["print_settings"]
        line = spec.PROFILES[ps["profile"]].line_mm
        skin = max(ps["perimeters"] * line, ps["top_bottom_layers"] * ps["layer_mm"])
        shell = min(m.volume, m.area * skin)
        grams += (shell + ps["infill"] * (m.volume - shell)) / 1000 * spec.PLA_DENSITY_G_CM3 * p["copies"]
    kg = grams * (1 + spec.PRINT_WASTE_FRACTION) / 1000
    bom = rows((out / "bom.csv").read_text())
    assert float(bom["pla_filament"]["quantity"]) == pytest.approx(kg, rel=0.02)
    assert 0.5 < kg < 5


def test_electronics_from_the_wiring_plan(committed):
    # firmware/README.md: STM32F405 board, USB-serial on the host link, one RS-485 transceiver per arm bus,
    # one CAN transceiver.
    assert int(committed["stm32f405_board"]["quantity"]) == 1
    assert int(committed["usb_serial"]["quantity"]) == 1
    assert int(committed["rs485_transceiver"]["quantity"]) == 2
    assert int(committed["can_transceiver"]["quantity"]) == 1
    assert float(committed["cable_4core"]["quantity"]) > 1
    assert int(committed["vest"]["quantity"]) == 1
    assert not math.isnan(float(committed["TOTAL"]["total_usd"]))
