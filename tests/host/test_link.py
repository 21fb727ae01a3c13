"""link.Link without a pty: a CAN exoskeleton (python-can's virtual bus) that falls silent is
reported lost within 100 ms at its sample period (later for a slow one, never on one late
sample), and is taken back with seq continuing when it streams again."""

from __future__ import annotations

import time

import can
import numpy as np
import pytest
from airexo_host import protocol as P
from airexo_host.link import Link
from airexo_host.transport.can import CanTransport


def frames(seq: int, t_us: int) -> list[can.Message]:
    s = P.Sample(
        seq, t_us, np.full(16, 1000, np.uint16), np.zeros(16, np.uint16), np.zeros(16, np.uint8)
    )
    return [can.Message(arbitration_id=i, data=d, is_extended_id=False) for i, d in P.pack_can(s)]


@pytest.fixture
def buses(request: pytest.FixtureRequest):
    ch = f"link-{request.node.name}"
    tx, rx = can.Bus(interface="virtual", channel=ch), can.Bus(interface="virtual", channel=ch)
    yield tx, rx
    tx.shutdown()
    rx.shutdown()


def stream(tx: can.BusABC, link: Link, n: int, period_s: float, seq0: int) -> list[P.Sample]:
    """``n`` samples ``period_s`` apart (device time too), polling the link meanwhile."""
    got: list[P.Sample] = []
    t_next = time.monotonic()
    for k in range(n):
        for m in frames(seq0 + k, int((seq0 + k) * period_s * 1e6)):
            tx.send(m)
        t_next += period_s
        while time.monotonic() < t_next:
            got += link.poll(max(0.0, t_next - time.monotonic()))
        assert not link.lost, f"lost while streaming at {1 / period_s:g} Hz"
    return got


def lost_after(link: Link, limit: float) -> float:
    t0 = time.monotonic()
    while not link.lost:
        link.poll(0.05)
        assert time.monotonic() - t0 < limit, "the silent link was never reported lost"
    return time.monotonic() - t0


def test_silent_can_link_is_lost_within_100_ms_and_taken_back(buses) -> None:
    tx, rx = buses
    log: list[str] = []
    link = Link(CanTransport("virtual:x", P.CAN_ID_BASE, bus=rx), log=log.append)
    for m in frames(0, 0):
        tx.send(m)
    link.open(timeout=0.5)  # receive only: the first frames make it a connection
    got = stream(tx, link, 30, 0.01, 1)  # 100 Hz
    dt = lost_after(link, 1.0) + 0.01  # stream() returns one period after the last sample
    assert dt <= 0.1, f"reported {dt * 1e3:.0f} ms after the last sample"
    assert link.losses == 1 and log[-1].startswith("link lost: no sample from virtual:x")
    time.sleep(0.2)
    assert link.poll(0.05) == [] and link.lost
    # the device is back, restarted (seq from 0 again): a new connection, seq continues
    got2 = stream(tx, link, 20, 0.01, 0)
    assert link.reconnects == 1 and any(m.startswith("reconnected after") for m in log)
    seqs = [s.seq for s in got + got2]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), seqs
    s = link.summary()
    assert s["samples"] == len(seqs) and s["link"]["connections"] == 2
    assert 0.2 <= s["link"]["gap_s_max"] < 0.5


def test_a_slow_device_is_lost_after_three_periods_not_one(buses) -> None:
    tx, rx = buses
    link = Link(CanTransport("virtual:y", P.CAN_ID_BASE, bus=rx), log=lambda _m: None)
    for m in frames(0, 0):
        tx.send(m)
    link.open(timeout=0.5)
    stream(tx, link, 14, 0.1, 1)  # 10 Hz: each gap is 100 ms, more than the 80 ms floor
    assert link.loss_after_s == pytest.approx(0.3, abs=0.02)
    dt = lost_after(link, 2.0) + 0.1
    assert 0.25 <= dt <= 0.45, dt


def test_stuck_counts_are_totals_across_connections(buses) -> None:
    """The encoders in frames() never move: with a 0.1 s threshold each connection flags all 16 once,
    and the summary a user reads adds both connections (not just the latest one)."""
    tx, rx = buses
    t = CanTransport("virtual:z", P.CAN_ID_BASE, bus=rx)
    link = Link(t, reader_kwargs={"stuck_after_s": 0.1}, log=lambda _m: None)
    for m in frames(0, 0):
        tx.send(m)
    link.open(timeout=0.5)
    stream(tx, link, 30, 0.01, 1)
    lost_after(link, 1.0)
    stream(tx, link, 20, 0.01, 0)
    assert link.reconnects == 1
    s = link.summary()
    assert s["stuck_episodes"] == [2] * 16
    assert all(n > 0 for n in s["stuck_readings"])
