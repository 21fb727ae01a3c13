"""`airexo-host record`: record demonstrations (in the wild, or teleoperating the robot) into episodes.

Keys (a terminal) or stdin lines (no terminal): s/start, e/stop, n/next, d/discard, q/quit.
With --episodes N --episode-seconds T it records N episodes of T seconds on its own.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

from .cli import CliError
from .stream_cmd import SIM_OPTIONS, _sim_args, add_stuck_argument, reader_kwargs


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--mode", choices=("wild", "teleop"), default="wild", help="in the wild (default) or teleop"
    )
    p.add_argument("--out", default="episodes", help="directory for the episodes (default: episodes)")
    p.add_argument("--task", default="", help="task description stored in each episode")
    p.add_argument(
        "--camera",
        action="append",
        metavar="SPEC",
        help="camera: synthetic | opencv:INDEX | realsense[:SERIAL], options ,width=,height=,fps=,name= "
        "(repeat for several; default with the sim: synthetic)",
    )
    p.add_argument("--no-camera", action="store_true", help="record encoders (and robot) only")
    p.add_argument("--codec", choices=("png", "jpeg"), default="png", help="image codec (default png)")
    p.add_argument("--calib", metavar="FILE", help="calibration file (needed with a real exoskeleton)")
    p.add_argument("--model", default="rizon4", help="robot arm model (default rizon4)")
    p.add_argument("--arms", default="left,right", help="arms: left,right (default) | left | right")
    p.add_argument("--scene", default="table", help="collision scene for teleop (default table)")
    p.add_argument("--robot", choices=("sim", "flexiv"), default="sim", help="teleop robot backend")
    p.add_argument("--flexiv-sn", metavar="SN[,SN]", help="Flexiv serial number(s) for --robot flexiv")
    p.add_argument("--teleop-rate", type=float, default=100.0, help="teleop cycle rate in Hz (default 100)")
    p.add_argument("--episodes", type=int, help="stop after this many saved episodes")
    p.add_argument("--episode-seconds", type=float, help="end each episode after this many seconds")
    add_stuck_argument(p)
    p.add_argument("--autostart", action="store_true", help="start an episode at once (and after each save)")
    p.add_argument("--sync-s", type=float, default=0.5, help=argparse.SUPPRESS)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--port", metavar="DEV", help="serial port of the device")
    src.add_argument("--can", metavar="IF:CH", help="CAN INTERFACE:CHANNEL")
    src.add_argument("--replay", metavar="FILE", help="a raw capture instead of a live device")
    p.add_argument("--baud", type=int, default=115200, help="host link baud (serial port)")
    g = p.add_argument_group("simulator (used when no --port/--can/--replay is given)")
    for opt, _flag, typ, help_text in SIM_OPTIONS:
        g.add_argument(opt, type=typ, default=None, help=help_text)


def _transport(args: argparse.Namespace) -> Any:
    from . import protocol as P
    from .transport import TransportError

    if args.port:
        from .transport.serial import SerialTransport

        return SerialTransport(args.port, args.baud)
    if args.can:
        from .transport.can import CanTransport

        try:
            return CanTransport(args.can, base_id=P.CAN_ID_BASE)
        except TransportError as exc:
            raise CliError(str(exc)) from None
    if args.replay:
        from .transport.replay import ReplayTransport

        # paced like the sim's link so a replay records in real time
        return ReplayTransport(args.replay, bytes_per_s=4000.0, frame_aligned=True)
    from .transport.sim import SimTransport

    return SimTransport(_sim_args(args))


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from .calib import Calibration, CalibrationError
    from .cameras import CameraError, CameraThread, open_camera
    from .link import Link
    from .record import HELP, KeyControl, Recorder, cal_scene, robot_meta, sim_calibration
    from .robot import Robot, RobotError
    from .stream import NoDeviceError
    from .transport import TransportError

    if args.episodes is not None and args.episodes < 1:
        raise CliError(f"--episodes {args.episodes} must be >= 1")
    if args.episode_seconds is not None and args.episode_seconds <= 0:
        raise CliError(f"--episode-seconds {args.episode_seconds:g} must be > 0")
    live_device = bool(args.port or args.can)
    if live_device and not args.calib:
        raise CliError("a real exoskeleton needs --calib FILE (from `airexo-host calibrate`)")
    arms = tuple(a.strip() for a in args.arms.split(",") if a.strip())
    try:
        robot = Robot(args.model, arms, scene=args.scene)
    except RobotError as exc:
        raise CliError(str(exc)) from None
    cal: Calibration | None = None
    if args.calib:
        try:
            cal = Calibration.load(args.calib)
            cal.check_robot(robot.arm_model, robot.joint_names)
        except CalibrationError as exc:
            raise CliError(str(exc)) from None
    specs = [] if args.no_camera else (args.camera or ([] if live_device else ["synthetic"]))
    try:
        cams = [open_camera(s, name=f"cam{i}") for i, s in enumerate(specs)]
    except CameraError as exc:
        raise CliError(str(exc)) from None
    names = [c.name for c in cams]
    if len(set(names)) != len(names):
        raise CliError(f"camera names repeat ({names}): give each a name=...")
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create --out {out}: {exc.strerror}") from None

    transport = _transport(args)
    threads: list[CameraThread] = []
    keys: KeyControl | None = None
    rec: Recorder | None = None
    backend: Any = None
    old_term = signal.getsignal(signal.SIGTERM)

    def _term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    tty = sys.stderr.isatty()
    failure = None
    try:
        # a live device that goes away is reconnected; the episode goes on and marks the gap
        reader = Link(transport, reader_kwargs=reader_kwargs(args), reconnect=not args.replay)
        try:
            reader.open(timeout=3.0)
        except (NoDeviceError, TransportError) as exc:
            raise CliError(str(exc)) from None
        if cal is None:
            # the sim's exoskeleton: take its first second as the calibration pose
            deg = []
            t_end = time.monotonic() + 1.0
            while time.monotonic() < t_end:
                deg += [s.degrees for s in reader.poll(0.05) if (s.status == 0).all()]
            if not deg:
                raise CliError("no fault-free sample in 1 s to calibrate the sim from: give --calib FILE")
            cal = sim_calibration(robot, np.asarray(deg))
        cal_map = cal.compile(robot.lower, robot.upper)
        meta = {
            "task": args.task,
            "calibration": cal.to_dict(),
            "robot": robot_meta(robot),
            "source": transport.name,
        }
        teleop = None
        if args.mode == "teleop":
            from .teleop import Teleop, TeleopConfig, TeleopError

            q0 = cal_map.joints(reader.last.degrees[None])[0][0] if reader.last is not None else robot.home
            if args.robot == "sim":
                from .backends.sim import SimRobot

                backend = SimRobot(q0, robot.velocity)
            else:
                from .backends import BackendError
                from .backends.flexiv import FlexivRobot, parse_serials

                if not args.flexiv_sn:
                    raise CliError("--robot flexiv needs --flexiv-sn SN (or SN_LEFT,SN_RIGHT)")
                try:
                    backend = FlexivRobot(
                        parse_serials(args.flexiv_sn, arms), robot.n_per_arm, robot.velocity
                    )
                except BackendError as exc:
                    raise CliError(str(exc)) from None
            try:
                backend.connect()
                teleop = Teleop(robot, cal_map, backend, TeleopConfig(rate_hz=args.teleop_rate))
                teleop.wait_for_encoders(lambda: reader.poll(0.01))
                teleop.begin()
            except (TeleopError, RuntimeError) as exc:
                raise CliError(str(exc)) from None
        threads = [CameraThread(c, codec=args.codec) for c in cams]
        rec = Recorder(reader, out, args.mode, meta, threads, teleop, backend, sync_s=args.sync_s)
        recorder = rec
        for c in cams:
            if c.kind == "synthetic":
                # live, the synthetic camera shows the exoskeleton's own pose
                c.scene = cal_scene(cal_map, lambda: recorder.latest_deg)  # type: ignore[attr-defined]
        try:
            for t in threads:
                t.start()
        except CameraError as exc:
            raise CliError(str(exc)) from None
        keys = KeyControl()
        print(HELP, file=sys.stderr)
        if args.autostart:
            rec.start()
        next_line = time.monotonic()
        while not rec.quit:
            try:
                rec.step()
            except TransportError as exc:
                failure = str(exc)
                break
            for cmd in keys.get():
                rec.command(cmd)
            now = time.monotonic()
            if rec.recording and args.episode_seconds and now - rec.t_episode >= args.episode_seconds:
                rec.stop()
                if args.episodes is None or rec.stats.episodes_saved < args.episodes:
                    rec.start()
            if args.episodes is not None and rec.stats.episodes_saved >= args.episodes:
                break
            if now >= next_line:
                line = rec.status_line()
                sys.stderr.write(("\r" + line + "\033[K") if tty else (line + "\n"))
                sys.stderr.flush()
                next_line = now + (0.2 if tty else 2.0)
            if transport.eof:
                break
    except KeyboardInterrupt:
        pass  # Ctrl-C / SIGTERM: save what is being recorded
    except RuntimeError as exc:
        failure = str(exc)
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if rec is not None:
            rec.close()
        for t in threads:
            t.stop()
        if keys is not None:
            keys.close()
        if backend is not None:
            backend.stop()
            backend.close()
        transport.close()
    if tty:
        sys.stderr.write("\n")
    if rec is not None:
        print(
            f"record: {rec.stats.episodes_saved} episode(s) saved in {out}, "
            f"{rec.stats.episodes_discarded} discarded",
            file=sys.stderr,
        )
    if failure:
        print(f"airexo-host record: {failure}", file=sys.stderr)
        return 2
    return 0
