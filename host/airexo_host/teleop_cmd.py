"""`airexo-host teleop`: drive a robot (the embedded sim, or Flexiv Rizon) from the exoskeleton."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from typing import Any

from airexo_host.cli import CliError
from airexo_host.robot_cmd import add_robot_arguments, build_robot
from airexo_host.stream_cmd import add_stuck_argument, reader_kwargs
from airexo_host.view import add_view_arguments, open_view


def default_calib_path(model: str) -> str:
    return f"airexo-calib-{model}.yaml"


def add_source_arguments(p: argparse.ArgumentParser) -> None:
    """Where the exoskeleton's samples come from (as `stream`): a serial port, a replay or the sim."""
    from airexo_host.stream_cmd import SIM_OPTIONS

    src = p.add_mutually_exclusive_group()
    src.add_argument("--port", metavar="DEV", help="serial port of the exoskeleton (default: the sim)")
    src.add_argument("--replay", metavar="FILE", help="replay a raw capture (from `stream --capture`)")
    p.add_argument("--baud", type=int, default=115200, help="host link baud (serial port)")
    g = p.add_argument_group("exoskeleton simulator (when no --port/--replay)")
    for opt, _flag, typ, help_text in SIM_OPTIONS:
        g.add_argument(opt, type=typ, default=None, help=help_text)


def open_source(args: argparse.Namespace, reconnect: bool = False) -> tuple[Any, Any]:
    """(transport, reader), connected; CliError with the transport's reason otherwise.

    ``reconnect``: the reader is a link.Link whose poll() never raises when a live device goes away
    (it reports the loss and reconnects when the device is back); a replay still ends at its end."""
    from airexo_host.link import Link
    from airexo_host.stream import NoDeviceError, StreamReader
    from airexo_host.stream_cmd import SIM_OPTIONS
    from airexo_host.transport import TransportError

    if args.port:
        from airexo_host.transport.serial import SerialTransport

        transport = SerialTransport(args.port, args.baud)
    elif args.replay:
        from airexo_host.transport.replay import ReplayTransport

        transport = ReplayTransport(args.replay)
    else:
        from airexo_host.transport.sim import SimTransport

        sim_args: list[str] = []
        for opt, flag, _typ, _help in SIM_OPTIONS:
            v = getattr(args, opt[2:].replace("-", "_"), None)
            if v is not None:
                sim_args += [flag, str(v)]
        transport = SimTransport(sim_args)
    reader: Any
    try:
        if reconnect:
            reader = Link(transport, reader_kwargs=reader_kwargs(args), reconnect=not args.replay)
            reader.open()
        else:
            transport.open()
            reader = StreamReader(transport)
            reader.connect()
    except (TransportError, NoDeviceError) as exc:
        transport.close()
        raise CliError(str(exc)) from None
    return transport, reader


class StatusLine:
    """A live line on a terminal's stderr (5 Hz): holds, collisions, clamps, encoder faults."""

    def __init__(self, robot: Any, period: float = 0.2) -> None:
        self.robot = robot
        self.period = period
        self.next = 0.0
        self.counts: dict[str, int] = {}
        self.cycles = 0

    def log_teleop(self, now: float, enc: Any, target: Any, cmd: Any) -> None:
        self.cycles += 1
        if cmd.hold:
            key = cmd.hold.name.lower() if cmd.hold.name else str(int(cmd.hold))
            self.counts[key] = self.counts.get(key, 0) + 1
        if now < self.next:
            return
        self.next = now + self.period
        faulty = [f"{'L' if i < 8 else 'R'}{i % 8 + 1}" for i in range(16) if 2 <= int(enc.status[i]) <= 7]
        held = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items())) or "none"
        what = (
            cmd.hold.name.lower() if cmd.hold and cmd.hold.name else ("following" if not cmd.hold else "hold")
        )
        extra = f" [{cmd.collision}]" if cmd.collision else ""
        clamp = f" clamped {int(cmd.clamped.sum())}" if cmd.clamped.any() else ""
        sys.stderr.write(
            f"\r{self.cycles:8d} cycles  {what}{extra}{clamp}  held: {held}  "
            f"faulty: {','.join(faulty) or '-'}\033[K"
        )
        sys.stderr.flush()


class _Views:
    """Several observers of each teleop cycle (the rerun view and the status line)."""

    def __init__(self, *views: Any) -> None:
        self.views = [v for v in views if v is not None]

    def log_teleop(self, *a: Any) -> None:
        for v in self.views:
            v.log_teleop(*a)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="sim", choices=("sim", "flexiv"), help="robot backend (default: sim)")
    add_robot_arguments(p, robot_alias=False)
    p.add_argument("--calib", metavar="FILE", help="calibration file (default airexo-calib-MODEL.yaml)")
    p.add_argument("--rate", type=float, default=500.0, help="control rate in Hz (default 500)")
    p.add_argument(
        "--velocity-scale",
        type=float,
        default=0.5,
        help="fraction of the model's joint velocity limits (default 0.5)",
    )
    p.add_argument(
        "--start-threshold",
        type=float,
        default=0.5,
        help="refuse to start when exoskeleton and robot differ by more (rad, default 0.5)",
    )
    p.add_argument("--ramp-speed", type=float, default=0.3, help="joint speed while ramping in (rad/s)")
    p.add_argument("--seconds", type=float, default=None, help="stop after N seconds (default: Ctrl-C)")
    p.add_argument("--summary-json", action="store_true", help="one JSON summary on stdout at exit")
    add_stuck_argument(p)
    p.add_argument(
        "--flexiv-sn", metavar="SN[,SN]", help="Flexiv serial number(s): one system or one per arm"
    )
    p.add_argument(
        "--sim-start",
        default="exo",
        choices=("exo", "home"),
        help="sim robot's start pose: where the exoskeleton points (if safe) or home",
    )
    p.add_argument("--no-rt", action="store_true", help="do not ask for real-time (SCHED_FIFO) priority")
    add_source_arguments(p)
    add_view_arguments(p)


def load_map(args: argparse.Namespace, robot: Any) -> Any:
    from airexo_host.calib import Calibration, CalibrationError

    path = args.calib or default_calib_path(robot.arm_model)
    try:
        cal = Calibration.load(path)
        cal.check_robot(robot.arm_model, robot.joint_names)
        return cal.compile(robot.lower, robot.upper)
    except CalibrationError as exc:
        raise CliError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    from airexo_host.backends import BackendError
    from airexo_host.teleop import Teleop, TeleopConfig, TeleopError, try_realtime_priority

    if args.rate <= 0 or args.rate > 2000:
        raise CliError(f"--rate {args.rate:g} must be in (0, 2000] Hz")
    if not 0 < args.velocity_scale <= 1:
        raise CliError(f"--velocity-scale {args.velocity_scale:g} must be in (0, 1]")
    robot = build_robot(args)
    cal_map = load_map(args, robot)
    cfg = TeleopConfig(
        rate_hz=args.rate,
        velocity_scale=args.velocity_scale,
        start_threshold=args.start_threshold,
        ramp_speed=args.ramp_speed,
    )
    if args.robot == "flexiv":  # refuse a bad command line before starting anything
        if robot.arm_model != "rizon4":
            raise CliError(
                f"--robot flexiv drives Flexiv Rizon arms: use --model rizon4, not {robot.arm_model}"
            )
        if not args.flexiv_sn:
            raise CliError(
                "--robot flexiv needs --flexiv-sn SERIAL (e.g. Rizon4-123456), one per arm or one system"
            )
    # the robot holds through a link loss (the watchdog sees no fresh readings) and ramps in after it
    transport, reader = open_source(args, reconnect=True)
    backend: Any = None
    view = None
    stop = threading.Event()
    old_term = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        if args.robot == "sim":
            from airexo_host.backends.sim import SimRobot

            backend = SimRobot(robot.home, robot.velocity)
        else:
            from airexo_host.backends.flexiv import FlexivRobot, parse_serials

            backend = FlexivRobot(
                parse_serials(args.flexiv_sn, robot.arms),
                robot.n_per_arm,
                robot.velocity * args.velocity_scale,
            )
        backend.connect()
        view = open_view(args, robot, None)
        if view is not None:
            from airexo_host.view import ThreadedView

            view = ThreadedView(view)  # rerun's logging off the control loop's thread
        if view is not None and view.url and args.rrd:
            print(f"recording the view to {args.rrd}", file=sys.stderr)
        status = StatusLine(robot) if sys.stderr.isatty() else None
        tele = Teleop(robot, cal_map, backend, cfg, view=_Views(view, status) if status else view)
        if not args.no_rt and not try_realtime_priority():
            print(
                "teleop: no real-time priority (needs root or CAP_SYS_NICE): expect ms of jitter on a busy "
                "machine",
                file=sys.stderr,
            )

        def started() -> None:
            print(
                f"teleop: {args.robot} {robot.arm_model} x{len(robot.arms)} at {cfg.rate_hz:g} Hz, "
                f"following the exoskeleton; Ctrl-C to stop",
                file=sys.stderr,
                flush=True,
            )

        place = args.robot == "sim" and args.sim_start == "exo"
        stats = tele.run(lambda: reader.poll(0.0), stop, args.seconds, place_robot=place, on_start=started)
    except (TeleopError, BackendError) as exc:
        raise CliError(str(exc)) from None
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if backend is not None:
            backend.close()
        transport.close()
        if view is not None:
            view.close()
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    dt = 1.0 / cfg.rate_hz
    summary = {
        "cycles": stats.cycles,
        "samples": stats.samples,
        "overruns": stats.overruns,
        "jitter_ms_p99": round(stats.jitter_ms(dt), 4),
        "held": stats.held,
        "collision_holds": stats.collisions,
        "clamped_cycles": stats.clamped,
        "ramp_cycles": stats.ramp_cycles,
        "safety": tele.safety.counters.__dict__,
        "link": {
            "losses": reader.losses,
            "reconnects": reader.reconnects,
            "gap_s_max": round(reader.gap_s_max, 3),
        },
    }
    print(
        f"teleop: {stats.cycles} cycles, {stats.samples} samples, jitter p99 {summary['jitter_ms_p99']} ms, "
        f"held {stats.held or 'never'}",
        file=sys.stderr,
    )
    if args.rrd:
        print(
            f"view saved: open it with `{sys.executable.rsplit('/', 1)[0]}/rerun {args.rrd}`", file=sys.stderr
        )
    if args.summary_json:
        print(json.dumps(summary))
    return 0
