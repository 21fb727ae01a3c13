"""Pictures for cad/ASSEMBLY.md, rendered from the Rizon 4 model: `airexo-host cad --robot rizon4 --guide`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

from . import assembly as A
from . import kinematics as K
from . import parts as P
from . import spec as S
from .mesh import to_mesh
from .render import Scene, render

MODULE_COLOURS = {
    "joint_pre_case": "pre",
    "limiter_stop_disc": "limiter",
    "joint_post_case": "post",
    "limiter_drive_hub": "hub",
    "joint_cap": "post",
}
PRE_SIDE = ("joint_pre_case", "limiter_stop_disc", "encoder", "damping_pivot")  # turn with the parent


def _m(solid) -> trimesh.Trimesh:
    return to_mesh(solid, 0.3, 0.6)  # coarse: pictures, not prints


def _t(pos=(0, 0, 0), rot=None) -> np.ndarray:
    return K.transform(rot, np.asarray(pos, float))


class Model:
    """Meshes of the Rizon 4 exoskeleton and its poses."""

    def __init__(self, robot: str = "rizon4") -> None:
        self.exo = A.build(robot)
        self.module = {p.name: _m(p.solid) for p in self.exo.module_parts}
        self.bought = {n: _m(s) for n, s in P.bought_module_parts()}
        self.links = {p.name: _m(p.solid) for ln in self.exo.arm.linkages for p in ln.pieces}
        self.links_r = {n: m.copy().apply_transform(A.MIRROR) for n, m in self.links.items()}
        for m in self.links_r.values():
            m.invert()  # mirroring flips the winding
        self.gripper = {p.name: _m(p.solid) for p in self.exo.gripper_parts}
        self.base = _m(self.exo.base_parts[0].solid)
        self.camera = {p.name: _m(p.solid) for p in self.exo.camera_parts}
        self.ball = _m(P.ball_solids([0.0])[0].translate((-S.BALL_RING_R, 0, 0)))

    def balls(self, seats) -> list[np.ndarray]:
        z = S.STOP_DISC_Z[1] - 0.1
        return [_t((*P.polar(S.BALL_RING_R, a), z)) for a in seats]

    def add_module(
        self, sc: Scene, pre: np.ndarray, post: np.ndarray, label: str | None = None, seats=()
    ) -> None:
        for name, mesh in self.module.items():
            t = pre if name in ("joint_pre_case", "limiter_stop_disc") else post
            sc.add(mesh, t, MODULE_COLOURS[name], None)
        sc.add(self.bought["encoder"], pre, "encoder", label)
        for b in self.balls(seats):
            sc.add(self.ball, pre @ b, "ball")

    def add_arm(
        self, sc: Scene, side: str, q, labels: bool = False, q_grip: float = 20.0, upto: int | None = None
    ) -> list[np.ndarray]:
        """Arm at joint angles q (rad), or its first `upto` modules; returns the encoders' world positions."""
        arm = self.exo.arm
        m_side = np.eye(4) if side == "left" else A.MIRROR

        def conj(t):
            return m_side @ t @ m_side

        base = A.arm_base_frame("left")
        links = self.links if side == "left" else self.links_r
        frame = base
        encoders = []
        frames = [base]
        n = len(arm.modules) if upto is None else upto
        for i, (o, mod, j) in enumerate(
            zip(arm.joint_origins[:-1], arm.modules, self.exo.robot.joints, strict=True), 1
        ):
            if i > n:
                break
            pre = frame @ o @ mod.placement
            turn = _t(rot=K.axis_angle(np.array(j.axis), q[i - 1]))
            frame = frame @ o @ turn
            frames.append(frame)
            seats = mod.setting.seats_deg
            self.add_module(
                sc,
                conj(pre),
                conj(frame @ mod.placement),
                f"J{i} ({side}, bus id {i})" if labels else None,
                seats,
            )
            encoders.append(conj(pre)[:3, 3])
        for ln in arm.linkages:
            if ln.index >= n:
                continue
            for pc in ln.pieces:
                sc.add(
                    links[pc.name],
                    conj(frames[ln.index]),
                    "link",
                    ln.name if labels and side == "left" else None,
                )
        if upto is not None:
            return encoders
        flange = frame @ arm.joint_origins[-1]
        g = flange @ A.gripper_module_frame()
        sc.add(
            self.gripper["gripper_handle"] if side == "left" else _mirrored(self.gripper["gripper_handle"]),
            conj(flange),
            "gripper",
            None,
        )
        lever = g @ _t(rot=K.axis_angle(np.array([0, 0, 1.0]), math.radians(q_grip)))
        self.add_module(
            sc,
            conj(g),
            conj(lever),
            f"gripper ({side}, bus id 8)" if labels else None,
            A.gripper_setting().seats_deg,
        )
        lever_mesh = (
            self.gripper["gripper_lever"] if side == "left" else _mirrored(self.gripper["gripper_lever"])
        )
        sc.add(lever_mesh, conj(lever), "gripper", None)
        encoders.append(conj(g)[:3, 3])
        return encoders

    def add_base(self, sc: Scene, labels: bool = True, camera: bool = True) -> None:
        sc.add(self.base, None, "base", "base_frame" if labels else None)
        if not camera:
            return
        mx, my = A.MAST_XY
        sc.add(self.camera["camera_mast"], _t((mx, my, 40)), "camera", "camera_mast" if labels else None)
        sc.add(self.camera["camera_collar"], _t((mx, my, 200)), "camera", "camera_collar" if labels else None)
        arm_t = _t((mx + 16, my, 208))
        sc.add(self.camera["camera_arm"], arm_t, "camera", "camera_arm" if labels else None)
        tilt = (
            arm_t
            @ _t((160, 0, 11.5))
            @ _t(rot=K.axis_angle(np.array([0, 1.0, 0]), math.radians(-20)))
            @ _t((0, 0, 24))
        )
        sc.add(
            self.camera["camera_tilt_plate"],
            tilt,
            "camera",
            'camera_tilt_plate (1/4"-20)' if labels else None,
        )


def _mirrored(m: trimesh.Trimesh) -> trimesh.Trimesh:
    out = m.copy().apply_transform(A.MIRROR)
    out.invert()
    return out


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=_t((lo + hi) / 2))


# -- the steps --------------------------------------------------------------------------------------------


def step_print(md: Model, out: Path) -> Path:
    sc = Scene()
    sc.add(_box((0, 0, -2), (220, 220, 0)), None, "bed", None)
    layout = [
        ("joint_pre_case", (40, 40, 0), None),
        ("joint_post_case", (115, 40, 0.5), None),
        ("joint_cap", (185, 40, 6), "flip"),
        ("limiter_stop_disc", (40, 115, 8), None),
        ("limiter_drive_hub", (110, 115, -5.5 + 0.2), None),
    ]
    # Pre-case floor down, post-case floor down, cap face down, stop disc seats up: no supports needed.
    lift = {
        "joint_pre_case": -S.PRE_FACE_Z,
        "joint_post_case": -S.POST_FLOOR_Z[0],
        "joint_cap": 0,
        "limiter_stop_disc": -S.STOP_DISC_Z[0],
        "limiter_drive_hub": -(S.POST_FLOOR_Z[1] - 2.8),
    }
    for name, (x, y, _), flip in layout:
        t = _t((x, y, lift[name]))
        if flip:
            t = _t((x, y, S.POST_FACE_Z)) @ _t(rot=np.diag([1.0, -1.0, -1.0]))
        sc.add(md.module[name], t, MODULE_COLOURS[name], name)
    link = md.links["link_7"]
    ext = link.bounds
    sc.add(
        link,
        _t((150 - (ext[0][0] + ext[1][0]) / 2, 165 - (ext[0][1] + ext[1][1]) / 2, -ext[0][2])),
        "link",
        "link_7 (one bed per linkage)",
    )
    path = out / "01_print.png"
    render(sc, path, "1  Print: one joint module per plate, PLA, no supports", azimuth=-70, elevation=50)
    return path


def step_module(md: Model, out: Path) -> Path:
    sc = Scene()
    gap = {
        "joint_pre_case": -45,
        "encoder": -22,
        "limiter_stop_disc": 0,
        "damping_pivot": 18,
        "ball": 10,
        "joint_post_case": 40,
        "limiter_drive_hub": 62,
        "joint_cap": 85,
    }
    for name, mesh in md.module.items():
        sc.add(mesh, _t((0, 0, gap[name])), MODULE_COLOURS[name], name)
    sc.add(md.bought["encoder"], _t((0, 0, gap["encoder"])), "encoder", "encoder (bought)")
    sc.add(md.bought["damping_pivot"], _t((0, 0, gap["damping_pivot"])), "pivot", "damping_pivot (bought)")
    for n, b in enumerate(md.balls([-135.0, 180.0])):
        sc.add(md.ball, _t((0, 0, gap["ball"])) @ b, "ball", "steel balls 5 mm" if n == 0 else None)
    path = out / "02_joint_module.png"
    render(
        sc, path, "2  Joint module, exploded along the joint axis", azimuth=-50, elevation=18, size=(900, 760)
    )
    return path


def step_limiter(md: Model, out: Path) -> Path:
    sc = Scene()
    mod = md.exo.arm.modules[3]  # Rizon 4 joint 4: two balls, an asymmetric range
    sc.add(md.module["limiter_stop_disc"], None, "limiter", "limiter_stop_disc (24 seats, 15 deg apart)")
    for n, b in enumerate(md.balls(mod.setting.seats_deg)):
        seat = mod.setting.seats_deg[n]
        sc.add(md.ball, b, "ball", f"ball in seat {seat:+.0f} deg")
    sc.add(md.bought["damping_pivot"], None, "pivot", "damping_pivot")
    # The post case beside it, turned over to show the groove and the tooth at 0 deg.
    flip = _t((75, 0, S.POST_FLOOR_Z[0] + S.POST_RIM_Z)) @ _t(rot=np.diag([1.0, -1.0, -1.0]))
    sc.add(md.module["joint_post_case"], flip, "post", "joint_post_case underside: groove + tooth (0 deg)")
    sc.points.append((np.array([S.CASE_R, 0, 0]), "index notch = 0 deg"))
    path = out / "03_limiter.png"
    lo, hi = mod.joint_range_deg()
    render(
        sc,
        path,
        f"3  Limiter, Rizon 4 joint 4: balls at {mod.setting.seats_deg} deg -> {lo:.0f}..{hi:.0f} deg",
        azimuth=-90,
        elevation=70,
    )
    return path


def step_arm(md: Model, out: Path) -> Path:
    sc = Scene()
    md.add_arm(sc, "left", np.zeros(md.exo.robot.dof), labels=True)
    path = out / "04_linkages.png"
    render(
        sc,
        path,
        "4  Left arm: modules joined by linkages (zero pose)",
        azimuth=-35,
        elevation=20,
        size=(1000, 700),
    )
    return path


def step_gripper(md: Model, out: Path) -> Path:
    sc = Scene()
    sc.add(md.gripper["gripper_handle"], None, "gripper", "gripper_handle (fixed blade)")
    g = A.gripper_module_frame()
    lever = g @ _t((0, 0, 25)) @ _t(rot=K.axis_angle(np.array([0, 0, 1.0]), math.radians(25)))
    md.add_module(
        sc,
        g @ _t((0, 0, -0)),
        g @ _t((0, 0, 12)),
        "gripper joint module (bus id 8)",
        A.gripper_setting().seats_deg,
    )
    sc.add(md.gripper["gripper_lever"], lever, "gripper", "gripper_lever (moving blade, finger loop)")
    sc.points.append((np.array([0, 0, 0.0]), "mount face: link_7 bolts here"))
    path = out / "05_gripper.png"
    render(sc, path, "5  Gripper: scissor handle on its own joint module", azimuth=-20, elevation=15)
    return path


def step_base(md: Model, out: Path) -> Path:
    sc = Scene()
    md.add_base(sc)
    for side in ("left", "right"):
        md.add_arm(sc, side, np.zeros(md.exo.robot.dof), upto=1)
    sc.points.append((A.MOUNT_CENTRE + np.array([0, 40, 0]), "link_0 -> joint 1 (each side)"))
    for y in (-70, 70):  # the vest straps through the slots
        sc.add(
            _box((-9, y - 12.5, -110), (-7, y + 12.5, 110)),
            None,
            (60, 60, 140),
            "vest strap" if y > 0 else None,
        )
    path = out / "06_base_vest.png"
    render(
        sc,
        path,
        "6  Base on the vest: arms' first joints, camera mount",
        azimuth=-150,
        elevation=20,
        size=(1000, 700),
    )
    return path


BOARD = ((2, -30, 10), (14, 30, 70))  # STM32 board on its standoffs (base frame, mm)


def step_wiring(md: Model, out: Path) -> Path:
    sc = Scene()
    md.add_base(sc, labels=False, camera=False)
    sc.add(_box(*BOARD), None, "board", "STM32F405 board (firmware/README.md)")
    sc.add(_box((14, -28, 12), (18, -12, 30)), None, (40, 40, 160), "USART2 -> RS-485 #1 (left)")
    sc.add(_box((14, 12, 12), (18, 28, 30)), None, (40, 40, 160), "USART3 -> RS-485 #2 (right)")
    sc.add(_box((14, -8, 50), (18, 8, 66)), None, (160, 40, 40), "CAN1 -> SN65HVD230")
    sc.add(_box((14, -28, 50), (18, -12, 66)), None, (120, 120, 40), "USART1 -> USB-serial to host")
    q = np.zeros(md.exo.robot.dof)
    for side, colour in (("left", (30, 60, 200)), ("right", (200, 60, 30))):
        enc = md.add_arm(sc, side, q, upto=2)
        start = np.array([18.0, -20 if side == "left" else 20, 21])
        sc.lines.append((np.vstack([start, *enc]), colour, f"{side}: id 1, 2 ... 8"))
    path = out / "07_wiring.png"
    render(
        sc,
        path,
        "7  Wiring: one RS-485 daisy chain per arm (120 ohm at the gripper end)",
        azimuth=-25,
        elevation=35,
        size=(1000, 700),
    )
    return path


def step_power(md: Model, out: Path) -> Path:
    sc = Scene()
    md.add_base(sc, labels=False)
    q = np.radians([30, 40, 0, 70, 0, 20, 0])[: md.exo.robot.dof]
    md.add_arm(sc, "left", q, labels=True, q_grip=40)
    md.add_arm(sc, "right", q)
    path = out / "08_power_up.png"
    render(
        sc,
        path,
        "8  First power-up: airexo-host stream, move each joint",
        azimuth=-140,
        elevation=25,
        size=(1000, 700),
    )
    return path


def step_calibration(md: Model, out: Path) -> Path:
    sc = Scene()
    md.add_base(sc, labels=False, camera=False)
    q = np.zeros(md.exo.robot.dof)
    md.add_arm(sc, "left", q)
    md.add_arm(sc, "right", q)
    # The robot's own joint positions at full size, drawn from the same base: the exoskeleton is 80 % of it.
    for side in ("left", "right"):
        base = A.arm_base_frame(side)
        pts = [base[:3, 3]]
        m_side = np.eye(4) if side == "left" else A.MIRROR
        for f in K.forward(md.exo.robot, q, scale=1000.0):
            pts.append((base @ (m_side @ f @ m_side))[:3, 3] if side == "right" else (base @ f)[:3, 3])
        sc.lines.append((np.array(pts), (230, 120, 20), "robot at q_c (100 %)" if side == "left" else None))
    sc.points.append((np.array([0, 0, -80.0]), "base_frame"))
    sc.points.append((A.MOUNT_CENTRE + np.array([0, 500, 0]), "exoskeleton at q = 0 (80 %)"))
    path = out / "09_calibration.png"
    render(
        sc,
        path,
        "9  Calibration pose q_c = 0: align the exoskeleton with the robot",
        azimuth=10,
        elevation=15,
        size=(1300, 480),
    )
    return path


STEPS = (
    step_print,
    step_module,
    step_limiter,
    step_arm,
    step_gripper,
    step_base,
    step_wiring,
    step_power,
    step_calibration,
)


def render_all(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    md = Model("rizon4")
    return [step(md, out) for step in STEPS]
