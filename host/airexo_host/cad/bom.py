"""Bill of materials: counts come from the model (holes, modules, ball seats, cable runs, part volumes)."""

from __future__ import annotations

import csv
import io
from collections import Counter
from dataclasses import dataclass

from . import parts as P


def _angles(degs) -> str:
    """A hole pattern as the drawing gives it: angles from the module's 0 deg notch (both plates)."""
    return f"{len(degs)} holes at " + "/".join(f"{d:g}" for d in degs) + " deg"


# item -> (description with a maker part number or a spec anyone can search for, unit, unit price USD).
# Prices: typical 2024 retail from online electronics/hardware sellers; below one pack priced per piece.
# Datasheet figures these parts are chosen by: docs/references.md ("Encoder", "Parts").
CATALOGUE: dict[str, tuple[str, str, float]] = {
    "encoder": (
        "Absolute encoder Briter BRT38 series, RS-485 Modbus RTU, single turn 12 bit (4096/rev, 0.088 deg), "
        "38 mm body, 6 mm shaft with flat, 3 x M3 face holes on 32 mm, 5 V ~50 mA, shipped as id 1, 9600 bd",
        "pc",
        30.00,
    ),
    "damping_pivot": (
        "Friction pivot (damping rotating shaft), two steel plates 30 mm dia. x 2.5 mm, 8 mm bore, holding "
        f"torque ~0.3 N m, M3 tapped on a 24 mm circle: lower plate {_angles(P.PIVOT_LOWER_ANGLES)}, upper "
        f"plate {_angles(P.PIVOT_UPPER_ANGLES)} (no maker part number: order to this drawing)",
        "pc",
        1.50,
    ),
    "steel_ball_5mm": ("Steel ball 5 mm, bearing grade G10-G100 (DIN 5401)", "pc", 0.03),
    "dowel_pin_8x14": ("Dowel pin 8 x 14 mm, hardened steel, ISO 8734 (limiter tooth)", "pc", 0.12),
    "insert_m3": ("M3 x 4 x 5 mm brass heat-set insert (e.g. ruthex RX-M3x5.7 class)", "pc", 0.04),
    "washer_m3": ("M3 washer ISO 7089 (3.2 x 7 x 0.5 mm), steel", "pc", 0.01),
    "nut_m3": ("M3 hex nut ISO 4032, steel", "pc", 0.01),
    "standoff_m3x10": ("M3 x 10 mm nylon standoff, male-female (screws into the base insert)", "pc", 0.05),
    "thumb_screw_m4": ("M4 x 16 knurled thumb screw (DIN 464)", "pc", 0.30),
    "nut_m4": ("M4 hex nut ISO 4032, steel", "pc", 0.02),
    "bolt_m4x25": ("M4 x 25 socket head cap screw ISO 4762, steel", "pc", 0.06),
    "wing_nut_m4": ("M4 wing nut DIN 315", "pc", 0.10),
    "camera_screw_1_4_20": ('1/4"-20 x 3/8" camera mounting screw with D-ring', "pc", 0.50),
    "strap_25mm": ("25 mm nylon webbing strap, 1.2 m, with side-release buckle", "pc", 2.00),
    "vest": ("Adjustable mesh vest with a firm back panel (e.g. tactical/MOLLE vest), one size", "pc", 12.00),
    "zip_tie": ("Cable tie 2.5 x 100 mm, nylon", "pc", 0.01),
    "stm32f405_board": (
        "STM32F405RGT6 core board (LQFP64, 8 MHz crystal, USB, SWD, AMS1117-3.3 regulator)",
        "pc",
        12.00,
    ),
    "rs485_transceiver": (
        "RS-485 module with MAX3485ESA+ (3.3 V, half duplex, 10 Mbit/s) and 120 ohm termination",
        "pc",
        1.50,
    ),
    "can_transceiver": ("CAN module with TI SN65HVD230 (3.3 V)", "pc", 1.50),
    "usb_serial": ("USB-serial module with Silicon Labs CP2102N (up to 3 Mbaud), 3.3 V logic", "pc", 6.00),
    "psu_5v": ("5 V 2 A USB power supply (or a power bank with a 2 A port)", "pc", 6.00),
    "usb_c_breakout": ("USB-C receptacle breakout board (VBUS/GND pads, 5.1 k CC resistors)", "pc", 1.00),
    "resistor_120r": ("120 ohm 1/4 W resistor (bus termination plug)", "pc", 0.02),
    "resistor_10k": ("10 kohm 1/4 W resistor (DE pull-down)", "pc", 0.02),
    "cable_4core": (
        "4-core 0.2 mm2 (24 AWG) flexible PVC cable, red/black/yellow/white, per metre",
        "m",
        0.40,
    ),
    "header_xh4": ("JST B4B-XH-A, 4-pin 2.5 mm header (IN and OUT at each node)", "pc", 0.05),
    "housing_xh4": ("JST XHP-4 4-pin housing", "pc", 0.03),
    "crimp_xh": ("JST SXH-001T-P0.6 crimp contact (22-28 AWG)", "pc", 0.01),
    "tap_board": ("Prototype board 2.54 mm, 20 x 30 mm (T-tap: IN, OUT and the encoder pigtail)", "pc", 0.10),
    "dupont_wires": ("Dupont jumper wires, female-female, pack of 40", "pack", 1.50),
    "pla_filament": ("PLA filament 1.75 mm, 1 kg spools", "kg", 15.00),
}


# The paper's cost breakdown (docs/references.md, "The exoskeleton"): "16 encoders of $30 each; 3D printing
# materials, mechanical parts and wires $120". Its $600 counts those two; the electronics and the vest it
# leaves out.
ENCODERS, BUILD, ELECTRONICS, VEST = (
    "encoders",
    "printing, mechanical parts and wires",
    "electronics",
    "vest and straps",
)
PAPER_SCOPE = (ENCODERS, BUILD)
_CATEGORY = {
    "encoder": ENCODERS,
    **dict.fromkeys(
        (
            "stm32f405_board",
            "rs485_transceiver",
            "can_transceiver",
            "usb_serial",
            "psu_5v",
            "usb_c_breakout",
            "resistor_120r",
            "resistor_10k",
        ),
        ELECTRONICS,
    ),
    **dict.fromkeys(("vest", "strap_25mm"), VEST),
}


def category(item: str) -> str:
    """The paper's cost category of a BOM item: everything not named above is printed, a mechanical part
    or a wire."""
    entry(item)  # an unknown item is an error here too
    return _CATEGORY.get(item, BUILD)


def _screw_entry(item: str) -> tuple[str, str, float] | None:
    """M3 screws come in every stock length the model picks: socket head (ISO 4762) or button (ISO 7380)."""
    kind, _, size = item.partition("_m3x")
    if kind not in ("screw", "button") or not size.isdigit():
        return None
    std = "socket head cap screw ISO 4762" if kind == "screw" else "button head screw ISO 7380"
    return (f"M3 x {size} {std}, steel 8.8", "pc", 0.03 if int(size) <= 12 else 0.04)


def entry(item: str) -> tuple[str, str, float]:
    if item in CATALOGUE:
        return CATALOGUE[item]
    e = _screw_entry(item)
    if e is None:
        raise KeyError(item)
    return e


@dataclass(frozen=True)
class Line:
    item: str
    quantity: float
    used_in: str
    source: str  # "cad" when the quantity is measured from the model

    @property
    def description(self) -> str:
        return entry(self.item)[0]

    @property
    def unit(self) -> str:
        return entry(self.item)[1]

    @property
    def unit_price(self) -> float:
        return entry(self.item)[2]

    @property
    def total(self) -> float:
        return round(self.quantity * self.unit_price, 2)


def lines(counts: Counter, used_in: dict[str, set[str]], fixed: dict[str, tuple[float, str]]) -> list[Line]:
    out = []
    screws = sorted(
        (k for k in counts if _screw_entry(k)), key=lambda k: (k.split("_")[0], int(k.rsplit("x", 1)[1]))
    )
    for item in [*CATALOGUE, *screws]:
        if item in counts:
            out.append(Line(item, counts[item], "; ".join(sorted(used_in.get(item, ()))), "cad"))
        elif item in fixed:
            q, where = fixed[item]
            out.append(Line(item, q, where, "fixed"))
    unknown = {k for k in counts if k not in CATALOGUE and not _screw_entry(k)}
    if unknown:
        raise KeyError(f"the model uses parts missing from the catalogue: {', '.join(sorted(unknown))}")
    return out


def total(bom: list[Line]) -> float:
    return round(sum(line.total for line in bom), 2)


def by_category(bom: list[Line]) -> dict[str, float]:
    """USD per cost category, in the paper's order, and the sum of the ones the paper's $600 counts."""
    out = {c: 0.0 for c in (ENCODERS, BUILD, ELECTRONICS, VEST)}
    for line in bom:
        out[category(line.item)] += line.total
    out = {c: round(v, 2) for c, v in out.items()}
    return {**out, "paper_scope": round(sum(out[c] for c in PAPER_SCOPE), 2)}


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
