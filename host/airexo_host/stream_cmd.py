"""`airexo-host stream`: samples from the exoskeleton (default: the firmware-in-the-loop sim).

Status line on stderr (~5 Hz on a terminal), one JSON object per sample with --json, one summary
object at exit with --summary-json. Ctrl-C ends cleanly with exit 0 and the summary.
A device that was streaming and goes away (unplugged, reset, sim restarted) is reported on one line
and reconnected when it is back (link.py); only a device that never answered is an error (exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from typing import Any

from .cli import CliError

# (option, sim flag, type, help) passed through to airexo-sim --realtime
SIM_OPTIONS: list[tuple[str, str, type, str]] = [
    ("--sim-faults", "--faults", str, "fault injection SPEC, e.g. no_reply=0.01,bad_crc=0.01"),
    ("--sim-seed", "--seed", int, "simulator random seed"),
    ("--sim-buses", "--buses", int, "encoder buses (1..4)"),
    ("--sim-baud", "--baud", int, "encoder bus baud"),
    ("--sim-silence-us", "--silence-us", int, "inter-frame silence before each request (us)"),
    ("--sim-timeout-us", "--timeout-us", int, "reply timeout (us)"),
    ("--sim-latency-us", "--latency-us", int, "encoder turnaround (us)"),
    ("--sim-clock-offset-us", "--clock-offset-us", int, "MCU clock offset from the host's (us)"),
    ("--sim-drift-ppm", "--drift-ppm", float, "MCU clock drift (ppm)"),
    ("--sim-profile", "--profile", str, "encoder model: airexo or brt"),
    ("--sim-rate", "--rate", int, "output rate in Hz (0 = one sample per sweep)"),
]


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--port", metavar="DEV", help="serial port of the device (e.g. /dev/ttyACM0)")
    src.add_argument("--can", metavar="IF:CH", help="CAN INTERFACE:CHANNEL (socketcan:can0)")
    src.add_argument("--replay", metavar="FILE", help="replay a raw capture (from --capture)")
    p.add_argument("--baud", type=int, default=115200, help="host link baud (serial port; default 115200)")
    p.add_argument("--seconds", type=float, default=None, help="stop after N seconds (default: Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per sample on stdout")
    p.add_argument("--summary-json", action="store_true", help="one JSON summary object on stdout at exit")
    p.add_argument("--capture", metavar="FILE", help="save the raw byte stream (for --replay FILE)")
    p.add_argument("--replay-rate", type=float, metavar="BYTES_PER_S", help="pace a replay")
    p.add_argument("--connect-timeout", type=float, default=2.0, help=argparse.SUPPRESS)
    add_stuck_argument(p)
    from .view import add_view_arguments  # light: rerun itself is imported when a view opens

    add_view_arguments(p)
    g = p.add_argument_group("simulator (used when no --port/--can/--replay is given)")
    for opt, _flag, typ, help_text in SIM_OPTIONS:
        g.add_argument(opt, type=typ, default=None, help=help_text)


def _stuck_seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not v >= 0:  # also refuses nan
        raise argparse.ArgumentTypeError(
            f"{text} is not a number of seconds >= 0 (0 turns stuck detection off)"
        )
    return v


def add_stuck_argument(p: argparse.ArgumentParser) -> None:
    """--stuck-after-s (stream, teleop, record): the StreamReader's stuck-encoder threshold."""
    p.add_argument(
        "--stuck-after-s",
        type=_stuck_seconds,
        default=None,
        metavar="S",
        help="flag an encoder stuck (its readings invalid: teleop holds) when its OK value has not "
        "changed for S s (default 2; 0 = off, for encoders that repeat exactly at rest)",
    )


def reader_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """StreamReader options from the command line (only those given)."""
    v = getattr(args, "stuck_after_s", None)
    return {} if v is None else {"stuck_after_s": v}


def _sim_args(args: argparse.Namespace) -> list[str]:
    out: list[str] = []
    for opt, flag, _typ, _help in SIM_OPTIONS:
        v = getattr(args, opt[2:].replace("-", "_"))
        if v is not None:
            out += [flag, str(v)]
    return out


def _clean(x: Any) -> Any:
    """JSON without NaN: unknown numbers become null."""
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def sim_injected_at(report: dict[str, Any] | None, last_seq: int | None) -> dict[str, Any] | None:
    """The sim's cumulative injections as of the last sample the host decoded (from its report)."""
    if not report:
        return None
    snaps = report.get("snapshots") or []
    out: dict[str, Any] = {"sim_samples": report.get("samples")}
    if last_seq is None or not snaps:
        out["sim_injected"] = report.get("injected")
        out["sim_injected_seq"] = None
        return out
    want = last_seq & 0xFFFFFFFF
    best = None
    for s in snaps:
        if s.get("seq") == want:
            best = s
            break
    if best is None:
        # Not in the sim's last 256 samples: the nearest earlier one, and say which it is.
        earlier = [s for s in snaps if s.get("seq", -1) <= want]
        best = max(earlier, key=lambda s: s["seq"]) if earlier else None
    out["sim_injected"] = best["injected"] if best else report.get("injected")
    out["sim_injected_seq"] = best["seq"] if best else None
    return out


def sample_json(s: Any) -> str:
    """One sample as the --json line: angles only for OK slots (null otherwise), raw values kept."""
    return json.dumps(
        {
            "seq": s.seq,
            "t_mcu_us": s.t_mcu_us,
            "t_host": None if math.isnan(s.t_host) else round(s.t_host, 6),
            "deg": [round(float(d), 4) if ok else None for d, ok in zip(s.degrees, s.valid, strict=True)],
            "raw": s.raw.tolist(),
            "age_us": s.age_us.tolist(),
            "status": s.status.tolist(),
        }
    )


def _slot_name(i: int) -> str:
    return ("L" if i < 8 else "R") + str(i % 8 + 1)


def _status_line(reader: Any, elapsed: float) -> str:
    from . import protocol as P

    s = reader.last
    faulty = []
    cells = []
    if s is not None:
        deg = s.degrees
        for i in range(P.NUM_ENCODERS):
            st = int(s.status[i])
            if P.Status.TIMEOUT <= st <= P.Status.TRUNCATED:
                faulty.append(_slot_name(i))
            if st == P.Status.OK:
                cells.append(f"{deg[i]:6.1f}")
            else:  # never show a stale or faulty reading as an angle
                cells.append("   off" if st == P.Status.DISABLED else "  ----")
    left = " ".join(cells[:8]) if cells else ""
    right = " ".join(cells[8:]) if cells else ""
    bad = f"{len(faulty)} {','.join(faulty)}" if faulty else "0"
    stall = " LINK LOST" if reader.lost else (" STALLED" if reader.stalled else "")
    names = [_slot_name(i) for i, x in enumerate(reader.stuck) if x]
    stuck_txt = f"  stuck {','.join(names)}" if names else ""
    return (
        f"{elapsed:6.1f}s {reader.rate_hz:7.1f} Hz  drop {reader.dropped}  crc {reader.crc_errors}  "
        f"faulty {bad}{stuck_txt}{stall} | L {left} | R {right}"
    )


def run(args: argparse.Namespace) -> int:
    from . import protocol as P
    from .link import Link
    from .stream import NoDeviceError
    from .transport import Transport, TransportError

    if args.capture and args.can:
        raise CliError("--capture records the serial byte stream; for CAN use candump -l")
    if args.seconds is not None and args.seconds <= 0:
        raise CliError(f"--seconds {args.seconds:g} must be > 0")

    transport: Transport
    if args.port:
        from .transport.serial import SerialTransport

        transport = SerialTransport(args.port, args.baud)
    elif args.can:
        from .transport.can import CanTransport

        try:
            transport = CanTransport(args.can, base_id=P.CAN_ID_BASE)
        except TransportError as exc:
            raise CliError(str(exc)) from None
    elif args.replay:
        from .transport.replay import ReplayTransport

        transport = ReplayTransport(args.replay, bytes_per_s=args.replay_rate)
    else:
        from .transport.sim import SimTransport

        transport = SimTransport(_sim_args(args))

    capture = None
    if args.capture:
        try:
            capture = open(args.capture, "wb")
        except OSError as exc:
            raise CliError(f"cannot write capture file {args.capture}: {exc.strerror}") from None

    tty = sys.stderr.isatty()
    out = sys.stdout
    reader: Link | None = None
    view = None
    failure: str | None = None
    old_term = signal.getsignal(signal.SIGTERM)

    def _term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    t_start = time.monotonic()
    try:
        # a replay ends at its end; every live source reconnects after a loss
        link = Link(transport, capture=capture, reader_kwargs=reader_kwargs(args), reconnect=not args.replay)
        try:
            link.open(timeout=args.connect_timeout)
        except (NoDeviceError, TransportError) as exc:
            raise CliError(str(exc)) from None
        reader = link
        if reader.info is not None:
            print(reader.info.describe(), file=sys.stderr)
        elif transport.writable:
            print("device info not received (device answers, but not to GET_INFO)", file=sys.stderr)
        from .view import open_view

        view = open_view(args)
        t_start = time.monotonic()
        end = None if args.seconds is None else t_start + args.seconds
        next_line = t_start
        while not failure and (end is None or time.monotonic() < end):
            try:
                samples = reader.poll(0.05)
            except TransportError as exc:
                failure = str(exc)
                break
            if view is not None:
                for s in samples:
                    view.log_sample(s, reader)
            if args.json and samples:
                try:
                    out.write("".join(sample_json(s) + "\n" for s in samples))
                except BrokenPipeError:
                    # The reader of stdout went away (e.g. `| head`): a normal end, no summary to write.
                    os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())
                    args.summary_json = False
                    break
            now = time.monotonic()
            if tty and now >= next_line:
                sys.stderr.write("\r" + _status_line(reader, now - t_start) + "\033[K")
                sys.stderr.flush()
                next_line = now + 0.2
            if transport.eof:
                break
    except KeyboardInterrupt:
        pass  # Ctrl-C / SIGTERM: a normal end, the summary follows
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if view is not None:
            view.close()
        transport.close()
        if capture is not None:
            capture.close()
    elapsed = time.monotonic() - t_start
    if reader is None:
        return 130  # interrupted while opening: nothing was read
    line = _status_line(reader, elapsed)
    sys.stderr.write(("\r" + line + "\033[K\n") if tty else (line + "\n"))
    if failure:
        print(f"airexo-host stream: {failure}", file=sys.stderr)
    if args.summary_json:
        summary = reader.summary()
        summary["seconds"] = round(elapsed, 3)
        if isinstance(transport, _sim_transport_class()):
            # the sim's report numbers the samples of its own (the last) connection
            injected = sim_injected_at(transport.report, reader.reader.last_seq)
            summary.update(injected or {"sim_injected": None})
        if failure:
            summary["error"] = failure
        out.write(json.dumps(_clean(summary)) + "\n")
    out.flush()
    return 2 if failure else 0


def _sim_transport_class() -> type:
    from .transport.sim import SimTransport

    return SimTransport
