"""The wiring: board pins (read from the firmware's board file), the two daisy-chained RS-485 buses,
connector pinouts, cable lengths measured along the model with a slack loop per joint, and the power budget.

The board's pins come from the firmware port's board folder (BOARDS/<board>/board_config.h, one folder
per board: firmware/README.md, "Boards and wiring"); point it at another board's file to draw that board.
Figures of bought parts: docs/references.md ("Encoder", "Parts").
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import assembly as A
from . import spec as S

REPO = Path(__file__).resolve().parents[3]
BOARDS = REPO / "firmware" / "ports" / "stm32f405" / "boards"
PINS_H = BOARDS / "generic" / "board_config.h"  # the default board

# Harness connector (JST XH, 2.5 mm): pin -> (signal, wire colour). The same on every node's IN and OUT.
PINOUT = {1: ("+5 V", "red"), 2: ("GND", "black"), 3: ("A (D+)", "yellow"), 4: ("B (D-)", "white")}
SLACK_R = S.CASE_R + 6.0  # a cable crossing a joint loops round its case at this radius
CONNECTOR_ALLOWANCE_M = 0.06  # strain relief and crimp length, both ends of a segment
BOARD_MA = 100.0  # STM32F405 at 168 MHz, all peripherals on (upper bound, datasheet)
RS485_DRIVE_MA = 40.0  # a 3.3 V transceiver driving a bus terminated at both ends, while it sends
CAN_MA = 17.0  # SN65HVD230, dominant
REGULATOR_MA = 1000.0  # the board's 3.3 V LDO (AMS1117-3.3 class)
WIRE_OHM_PER_M = 0.084  # 24 AWG copper
ENC_MIN_V = 4.75  # encoder supply, 5 V -5 %
USB2_MA, USB3_MA = 500.0, 900.0


@dataclass
class BoardPins:
    source: str
    name: str
    host: tuple[str, str]  # (tx, rx)
    buses: list[tuple[str, str, str, str]]  # (uart, tx, rx, de)
    can: tuple[str, str]  # (tx, rx)
    led: str


def _pin(port: str, num: str) -> str:
    return f"P{port}{num}"


def read_pins(path: Path | None = None, feather: bool = False) -> BoardPins:
    """The pin map of one board from its board_config.h (default: the generic STM32F405RG board;
    ``feather``: the Adafruit Feather STM32F405's)."""
    path = path or BOARDS / ("feather" if feather else "generic") / "board_config.h"
    text = section = path.read_text()
    pin_re = r"\{GPIO_PORT_([A-D]),\s*(\d+)\}"
    host = re.search(r"BOARD_HOST_UART[^{]*\{(USART\d)_BASE[^{]*" + pin_re + r"[,\s\\]*" + pin_re, section)
    sep = r"[,\s\\]*"  # a comma, blanks and the macro's line continuations
    buses = re.findall(
        r"\{(U[S]?ART\d)_BASE[^{]*" + pin_re + sep + pin_re + sep + pin_re + r"\}",
        section.split("BOARD_BUS_UARTS", 1)[1],
    )
    can_rx = re.search(r"BOARD_CAN_RX\s*\(\(struct pin\)" + pin_re, text)
    can_tx = re.search(r"BOARD_CAN_TX\s*\(\(struct pin\)" + pin_re, text)
    led = re.search(r"BOARD_LED_PIN\s*\(\(struct pin\)" + pin_re, section)
    name = re.search(r'BOARD_NAME\s+"([^"]+)"', section)
    if not (host and buses and can_rx and can_tx and led and name):
        raise ValueError(f"{path}: the pin map was not found where this reader expects it")
    return BoardPins(
        source=str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path),
        name=name.group(1),
        host=(_pin(*host.group(2, 3)), _pin(*host.group(4, 5))),
        buses=[(u, _pin(a, b), _pin(c, d), _pin(e, f)) for u, a, b, c, d, e, f in buses],
        can=(_pin(*can_tx.groups()), _pin(*can_rx.groups())),
        led=_pin(*led.groups()),
    )


@dataclass
class Segment:
    name: str  # "board -> J1", "J1 -> J2", ..., "J7 -> gripper"
    run_m: float  # along the model
    slack_m: float  # the loop that lets the joint it crosses turn through its range
    length_m: float = field(init=False)

    def __post_init__(self) -> None:
        self.length_m = round(self.run_m + self.slack_m + CONNECTOR_ALLOWANCE_M, 3)


def _polyline(points: list[np.ndarray]) -> float:
    return sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))


def connector_point(frame: np.ndarray) -> np.ndarray:
    """Where a module's encoder cable leaves its pre case (the cable slot), in `frame`'s parent frame."""
    from .parts import CABLE_SLOT_DEG, polar

    return (frame @ np.array([*polar(S.CASE_R + 2, CABLE_SLOT_DEG), -20.0, 1.0]))[:3]


def segments(exo: A.Exo) -> list[Segment]:
    """One arm's daisy chain, board to gripper, each cable measured along the model at the zero pose."""
    arm = exo.arm
    n = exo.robot.dof
    base = A.arm_base_frame("left", exo.placement)
    frames, t = [], np.eye(4)  # module frames in the arm's base frame (mm), zero pose
    for o, m in zip(arm.joint_origins[:-1], arm.modules, strict=True):
        t = t @ o
        frames.append(t @ m.placement)
    flange = t @ arm.joint_origins[-1]
    frames.append(flange @ A.gripper_module_frame())
    board = np.linalg.inv(base) @ np.array([-A.PLATE_T - 12.0, -20.0, A.BOARD_Z, 1.0])
    out = []
    lk0 = arm.linkages[0]
    pts = [board[:3], np.zeros(3), *lk0.points[1:], connector_point(frames[0])]
    out.append(Segment("board -> J1", _polyline(pts) / 1000, 0.0))
    t = np.eye(4)
    for i in range(1, n + 1):
        t = t @ arm.joint_origins[i - 1]
        ln = arm.linkages[i]
        start = connector_point(frames[i - 1])
        path = [start, *[(t @ np.append(p, 1.0))[:3] for p in ln.points], connector_point(frames[i])]
        lo, hi = arm.modules[i - 1].joint_range_deg()
        slack = SLACK_R * math.radians(min(hi - lo, 360.0)) / 1000
        name = f"J{i} -> {'gripper' if i == n else f'J{i + 1}'}"
        out.append(Segment(name, _polyline(path) / 1000 + ln.flange_t / 1000, slack))
    return out


def power(exo: A.Exo, segs: list[Segment]) -> dict:
    """Supply currents and the voltage left at each arm's last encoder."""
    nodes = exo.robot.dof + 1
    enc = 2 * nodes * S.ENC_CURRENT_MA
    logic_3v3 = BOARD_MA + 2 * RS485_DRIVE_MA + CAN_MA
    total_5v = enc + logic_3v3
    # voltage drop: the current in each segment is what the encoders beyond it draw, both conductors
    drop, remaining = 0.0, nodes
    for sg in segs:
        drop += 2 * WIRE_OHM_PER_M * sg.length_m * remaining * S.ENC_CURRENT_MA / 1000
        remaining -= 1
    return {
        "supply": "5 V >= 2 A wall adapter or power bank into the 5 V input (USB-C breakout): it feeds both "
        "harnesses' pin 1 and the board's 5 V pin; the host's USB port powers only the USB-serial",
        "encoders_ma": enc,
        "per_arm_ma": nodes * S.ENC_CURRENT_MA,
        "logic_3v3_ma": logic_3v3,
        "regulator_ma": REGULATOR_MA,
        "regulator_ok": logic_3v3 <= 0.5 * REGULATOR_MA,
        "total_5v_ma": total_5v,
        "usb2_port_enough": total_5v <= USB2_MA,
        "usb3_port_enough": total_5v <= USB3_MA,
        "last_encoder_v": round(5.0 - drop, 3),
        "last_encoder_ok": 5.0 - drop >= ENC_MIN_V,
    }


def harness(exo: A.Exo) -> dict:
    segs = segments(exo)
    return {
        "per_arm_m": round(sum(s.length_m for s in segs), 3),
        "segments": [s.__dict__ for s in segs],
        "connectors": "JST XH 4-pin: every node has an IN and an OUT header (B4B-XH-A) on a T-tap board "
        "with the encoder's pigtail; every segment has an XHP-4 housing at each end",
        "pinout": {str(k): {"signal": v[0], "colour": v[1]} for k, v in PINOUT.items()},
        "termination": "120 ohm across A-B at both ends: the transceiver module's resistor at the board, "
        "a 120 ohm plug in the last node's OUT header",
        "power": power(exo, segs),
    }
