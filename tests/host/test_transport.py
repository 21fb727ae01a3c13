"""Transports: clear one-line errors for bad ports, disconnect detection, replay pacing, CAN reassembly."""

from __future__ import annotations

import errno
import json
import os
import select
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest
import serial
from airexo_host import protocol as P
from airexo_host.stream import StreamReader
from airexo_host.transport import TransportError
from airexo_host.transport.can import CanTransport
from airexo_host.transport.replay import ReplayTransport
from airexo_host.transport.serial import SerialTransport, _open_error
from helpers import sample
from hypothesis import given, settings
from hypothesis import strategies as st


def cli(*args: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from airexo_host.cli import main; sys.exit(main())", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_missing_port() -> None:
    with pytest.raises(TransportError, match=r"^serial port /dev/ttyNOPE0 does not exist: check the cable"):
        SerialTransport("/dev/ttyNOPE0").open()


def test_permission_and_busy_messages_name_the_port_and_the_fix() -> None:
    # Root ignores file modes here, so the mapping is checked on the errors pyserial raises.
    denied = _open_error(
        "/dev/ttyUSB0", serial.SerialException(errno.EACCES, "could not open port: Permission denied")
    )
    assert str(denied) == (
        "serial port /dev/ttyUSB0 permission denied: join the dialout group "
        "(sudo usermod -aG dialout $USER, log in again)"
    )
    assert "\n" not in str(denied)


def test_a_port_open_elsewhere_is_busy() -> None:
    master, slave = os.openpty()
    path = os.ttyname(slave)
    a = SerialTransport(path)
    a.open()
    try:
        with pytest.raises(
            TransportError, match=rf"^serial port {path} is busy: another program has it open"
        ):
            SerialTransport(path).open()
    finally:
        a.close()
        os.close(slave)
        os.close(master)


def test_not_a_serial_port() -> None:
    with pytest.raises(TransportError, match=r"^serial port /dev/null is not a serial port"):
        SerialTransport("/dev/null").open()


def test_an_unplugged_device_is_an_error_not_silence() -> None:
    master, slave = os.openpty()
    t = SerialTransport(os.ttyname(slave))
    t.open()
    os.close(slave)
    os.write(master, P.encode(sample(1)))
    assert t.read(1.0).endswith(b"\x00")
    os.close(master)  # the other end goes away, like a USB adapter pulled out
    with pytest.raises(TransportError, match=r"disconnected|failed"):
        for _ in range(10):
            t.read(0.2)
    t.close()


def test_unplug_mid_stream_exits_2_with_the_summary_and_keeps_the_capture(tmp_path: Path) -> None:
    master, slave = os.openpty()
    path = os.ttyname(slave)
    sent = bytearray(b"\x00")

    def device() -> None:
        select.select([master], [], [], 10.0)  # start once the host has opened the port and spoken
        os.write(master, b"\x00")
        for seq in range(40):
            while select.select([master], [], [], 0)[0]:
                os.read(master, 4096)  # the host's commands and pings
            frame = P.encode(sample(seq, 1000 * seq))
            sent.extend(frame)
            os.write(master, frame)
            time.sleep(0.02)
        os.close(master)

    th = threading.Thread(target=device, daemon=True)
    th.start()
    cap = tmp_path / "c.cap"
    r = cli("stream", "--port", path, "--summary-json", "--capture", str(cap), "--seconds", "10")
    th.join()
    os.close(slave)
    assert r.returncode == 2
    summary = json.loads(r.stdout.splitlines()[-1])
    assert summary["samples"] == 40 and summary["dropped"] == 0
    assert "disconnected" in summary["error"] or "failed" in summary["error"]
    assert r.stderr.strip().splitlines()[-1].startswith(f"airexo-host stream: serial port {path}")
    assert cap.read_bytes() == bytes(sent)  # nothing recorded is lost


def test_replay_missing_file() -> None:
    with pytest.raises(TransportError, match=r"^replay file /nope/x.cap does not exist"):
        ReplayTransport("/nope/x.cap").open()


def test_replay_returns_the_bytes_and_paces_them(tmp_path: Path) -> None:
    data = b"".join(P.encode(sample(i)) for i in range(30))
    f = tmp_path / "r.cap"
    f.write_bytes(data)
    t = ReplayTransport(str(f), bytes_per_s=10_000)
    t.open()
    got = bytearray()
    t0 = time.monotonic()
    while not t.eof:
        got += t.read(0.05)
    took = time.monotonic() - t0
    t.close()
    assert bytes(got) == data
    assert took >= 0.9 * len(data) / 10_000


def test_can_spec_errors() -> None:
    with pytest.raises(TransportError, match="is not INTERFACE:CHANNEL"):
        CanTransport("virtual", base_id=P.CAN_ID_BASE)
    r = cli("stream", "--can", "nosuchinterface:can0")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "CAN nosuchinterface:can0 cannot be opened" in r.stderr
    r = cli("stream", "--can", "virtual:x", "--capture", "/tmp/x")
    assert r.returncode == 2 and "--capture records the serial byte stream" in r.stderr


def test_can_reassembly_drops_partial_samples_and_ignores_other_traffic() -> None:
    tx = can.Bus(interface="virtual", channel="airexo-reasm")
    t = CanTransport("virtual:airexo-reasm", base_id=P.CAN_ID_BASE)
    t.open()
    try:
        frames = [P.pack_can(sample(s, 100 * s, raw=16 * s)) for s in range(4)]

        def send(cid: int, data: bytes, **kw) -> None:
            tx.send(can.Message(arbitration_id=cid, data=data, is_extended_id=False, **kw))

        for cid, d in frames[0]:
            send(cid, d)
        for cid, d in [frames[1][0], frames[1][1], frames[1][3]]:  # frame 2 lost
            send(cid, d)
        send(0x555, b"\x01\x02")  # someone else's frame
        for cid, d in frames[2][:3]:
            send(cid, d)
        send(frames[2][3][0], frames[2][3][1][:4])  # short frame: the sample is dropped
        for cid, d in frames[3][1:]:  # no header
            send(cid, d)
        for cid, d in frames[3]:
            send(cid, d)
        r = StreamReader(t)
        got = []
        for _ in range(5):
            got += r.poll(0.05)
    finally:
        t.close()
        tx.shutdown()
    assert [s.seq for s in got] == [0, 3]
    assert t.incomplete == 2 and t.foreign == 1
    assert r.dropped == 2  # seq 1 and 2 never arrived whole


class _ListBus:
    """A stand-in for a python-can bus that hands out a fixed list of frames."""

    def __init__(self, msgs: list[can.Message]) -> None:
        self.msgs = list(msgs)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.msgs.pop(0) if self.msgs else None

    def shutdown(self) -> None:
        pass


@settings(max_examples=100, deadline=None)
@given(st.lists(st.booleans(), min_size=5 * 12, max_size=5 * 12))
def test_can_frames_lost_at_random_never_make_a_wrong_sample(keep: list[bool]) -> None:
    sent = [sample(s, 100 * s, status=[s % 9] * 16, raw=16 * s) for s in range(12)]
    # Receive timestamps as on a real bus: one sample per ms, its 5 frames back to back.
    msgs = [
        can.Message(arbitration_id=cid, data=d, is_extended_id=False, timestamp=1.0 + i * 1e-3 + k * 111e-6)
        for i, s in enumerate(sent)
        for k, (cid, d) in enumerate(P.pack_can(s))
    ]
    kept = [m for m, k in zip(msgs, keep, strict=True) if k]
    t = CanTransport("virtual:unused", base_id=P.CAN_ID_BASE, bus=_ListBus(kept))
    r = StreamReader(t)
    got = r.poll(0)
    complete = [s for i, s in enumerate(sent) if all(keep[5 * i : 5 * i + 5])]
    assert [(g.seq, g.t_mcu_us, g.raw.tolist(), g.status.tolist()) for g in got] == [
        (s.seq, s.t_mcu_us, (s.raw & 0xFFF0).tolist(), s.status.tolist()) for s in complete
    ]


def test_can_frames_of_two_samples_never_join_into_one() -> None:
    """Sample 1 loses frames 3, 4 and sample 2 its header, 1, 2: frames 1..4 carry no sample number, so
    only the timing (a sample's frames come back to back) tells 1's frames 1, 2 from 2's frames 3, 4."""
    a = sample(1, 100, status=[1] * 16, raw=0x100)
    b = sample(2, 1100, status=[2] * 16, raw=0x200)
    fa, fb = P.pack_can(a), P.pack_can(b)
    t0, frame_s, period_s = 10.0, 111e-6, 1e-3

    def msg(cid: int, data: bytes, t: float) -> can.Message:
        return can.Message(arbitration_id=cid, data=data, is_extended_id=False, timestamp=t)

    frames = [msg(*fa[k], t0 + k * frame_s) for k in (0, 1, 2)]
    frames += [msg(*fb[k], t0 + period_s + k * frame_s) for k in (3, 4)]
    t = CanTransport("virtual:unused", base_id=P.CAN_ID_BASE, bus=_ListBus(frames))
    assert StreamReader(t).poll(0) == []
    assert t.late == 1
    # Without timestamps the same frames would be taken for a sample: n_ok (0 = 0) cannot tell.
    untimed = [msg(m.arbitration_id, bytes(m.data), 0.0) for m in frames]
    t2 = CanTransport("virtual:unused", base_id=P.CAN_ID_BASE, bus=_ListBus(untimed))
    (mixed,) = StreamReader(t2).poll(0)
    assert mixed.status.tolist() == [1] * 8 + [2] * 8
