"""Bill of materials: counts come from the model (holes, modules, ball seats, cable runs, part volumes)."""

from __future__ import annotations

import csv
import io
from collections import Counter
from dataclasses import dataclass

# item -> (description anyone can buy from, unit, unit price USD). Prices: typical 2024 retail of generic
# parts from online electronics/hardware sellers; a quantity below one pack is priced per piece.
CATALOGUE: dict[str, tuple[str, str, float]] = {
    "encoder": (
        "Absolute angle encoder, 12-bit (4096/rev, 0.088 deg), RS-485 Modbus RTU, 38 mm body, "
        "6 mm D-shaft, 3 x M3 face holes on 32 mm circle, 5 V",
        "pc",
        30.00,
    ),
    "damping_pivot": (
        "Metal damping pivot: two-plate friction hinge, 24 mm dia., 8 mm through-bore, "
        "2 x M3 tapped holes per plate on 18 mm circle",
        "pc",
        1.50,
    ),
    "steel_ball_5mm": ("Steel ball 5 mm, bearing grade (G10-G100)", "pc", 0.03),
    "insert_m3": ("M3 x 4 x 5 mm brass heat-set insert", "pc", 0.04),
    "screw_m3x5": ("M3 x 5 socket head cap screw, steel", "pc", 0.03),
    "screw_m3x6": ("M3 x 6 socket head cap screw, steel", "pc", 0.03),
    "screw_m3x8": ("M3 x 8 socket head cap screw, steel", "pc", 0.03),
    "screw_m3x10": ("M3 x 10 socket head cap screw, steel", "pc", 0.03),
    "screw_m3x16": ("M3 x 16 socket head cap screw, steel", "pc", 0.04),
    "set_screw_m3x6": ("M3 x 6 cup-point set screw (grub screw)", "pc", 0.04),
    "nut_m3": ("M3 hex nut, steel", "pc", 0.01),
    "standoff_m3x10": ("M3 x 10 mm nylon standoff, male-female (screws into the base insert)", "pc", 0.05),
    "thumb_screw_m4": ("M4 x 16 knurled thumb screw", "pc", 0.30),
    "nut_m4": ("M4 hex nut, steel", "pc", 0.02),
    "bolt_m4x25": ("M4 x 25 socket head cap screw, steel", "pc", 0.06),
    "wing_nut_m4": ("M4 wing nut", "pc", 0.10),
    "camera_screw_1_4_20": ('1/4"-20 x 3/8" camera mounting screw with D-ring', "pc", 0.50),
    "strap_25mm": ("25 mm nylon webbing strap, 1.2 m, with side-release buckle", "pc", 2.00),
    "vest": ("Adjustable mesh vest with a firm back panel (e.g. tactical/MOLLE vest), one size", "pc", 12.00),
    "zip_tie": ("Cable tie 2.5 x 100 mm, nylon", "pc", 0.01),
    "stm32f405_board": ("STM32F405RGT6 development board (168 MHz Cortex-M4F, USB, SWD header)", "pc", 12.00),
    "rs485_transceiver": ("MAX3485-class 3.3 V TTL-to-RS-485 module (with 120 ohm termination)", "pc", 1.20),
    "can_transceiver": ("SN65HVD230-class 3.3 V CAN transceiver module", "pc", 1.50),
    "usb_serial": ("USB-to-TTL serial adapter, 3.3 V logic (CP2102 / CH340 class)", "pc", 2.50),
    "resistor_120r": ("120 ohm 1/4 W resistor (bus termination at the far end)", "pc", 0.02),
    "cable_4core": ("4-core 24 AWG cable (5 V, GND, RS-485 A/B), per metre", "m", 0.40),
    "jst_xh_4p": ("JST-XH 4-pin connector pair with crimped leads", "pc", 0.08),
    "dupont_wires": ("Dupont jumper wires, female-female, pack of 40", "pack", 1.50),
    "pla_filament": ("PLA filament 1.75 mm, 1 kg spools", "kg", 15.00),
}


@dataclass(frozen=True)
class Line:
    item: str
    quantity: float
    used_in: str
    source: str  # "cad" when the quantity is measured from the model

    @property
    def description(self) -> str:
        return CATALOGUE[self.item][0]

    @property
    def unit(self) -> str:
        return CATALOGUE[self.item][1]

    @property
    def unit_price(self) -> float:
        return CATALOGUE[self.item][2]

    @property
    def total(self) -> float:
        return round(self.quantity * self.unit_price, 2)


def lines(counts: Counter, used_in: dict[str, set[str]], fixed: dict[str, tuple[float, str]]) -> list[Line]:
    out = []
    for item in CATALOGUE:
        if item in counts:
            out.append(Line(item, counts[item], "; ".join(sorted(used_in.get(item, ()))), "cad"))
        elif item in fixed:
            q, where = fixed[item]
            out.append(Line(item, q, where, "fixed"))
    unknown = set(counts) - set(CATALOGUE)
    if unknown:
        raise KeyError(f"the model uses parts missing from the catalogue: {', '.join(sorted(unknown))}")
    return out


def total(bom: list[Line]) -> float:
    return round(sum(line.total for line in bom), 2)


HEADER = ["item", "quantity", "unit", "unit_price_usd", "total_usd", "description", "used_in", "source"]


def to_csv(bom: list[Line]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HEADER)
    for ln in bom:
        q = f"{ln.quantity:.3f}" if ln.unit in ("kg", "m") else f"{round(ln.quantity)}"
        w.writerow(
            [
                ln.item,
                q,
                ln.unit,
                f"{ln.unit_price:.2f}",
                f"{ln.total:.2f}",
                ln.description,
                ln.used_in,
                ln.source,
            ]
        )
    w.writerow(["TOTAL", "", "", "", f"{total(bom):.2f}", "sum of the lines above", "", ""])
    return buf.getvalue()


def read_csv(text: str) -> dict[str, dict[str, str]]:
    rows = list(csv.DictReader(io.StringIO(text)))
    return {r["item"]: r for r in rows}
