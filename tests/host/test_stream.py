"""StreamReader over an in-memory device: unwrapping, drops, per-slot counters, stalls, commands, sync."""

from __future__ import annotations

import time

import pytest
from airexo_host import protocol as P
from airexo_host.stream import NoDeviceError, StreamReader, Unwrapper
from airexo_host.transport import TransportError
from helpers import FakeDevice, sample
from hypothesis import given, settings
from hypothesis import strategies as st


def reader_for(dev: FakeDevice, **kw) -> StreamReader:
    dev.open()
    r = StreamReader(dev, sync_clock=kw.pop("sync_clock", False), **kw)
    dev.emit(b"\x00")  # the device's stream as seen after its first delimiter
    return r


def drain(r: StreamReader, rounds: int = 3) -> list[P.Sample]:
    out: list[P.Sample] = []
    for _ in range(rounds):
        out += r.poll(0.001)
    return out


def test_unwrapper_follows_wraps_both_ways() -> None:
    u = Unwrapper(16)
    assert [u(v) for v in (65534, 65535, 0, 1, 0xFFFF)] == [65534, 65535, 65536, 65537, 65535]


def test_seq_and_time_unwrap_across_2_pow_32() -> None:
    dev = FakeDevice()
    r = reader_for(dev)
    seqs = [0xFFFFFFFE, 0xFFFFFFFF, 0, 1]
    ts = [0xFFFFFF00, 0xFFFFFFF0, 0x10, 0x200]
    dev.emit(*(sample(s, t) for s, t in zip(seqs, ts, strict=True)))
    got = drain(r)
    assert [s.seq for s in got] == [0xFFFFFFFE, 0xFFFFFFFF, 1 << 32, (1 << 32) + 1]
    assert [s.t_mcu_us for s in got] == [0xFFFFFF00, 0xFFFFFFF0, (1 << 32) + 0x10, (1 << 32) + 0x200]
    assert r.dropped == 0


def test_rate_is_measured_on_the_device_clock() -> None:
    dev = FakeDevice()
    r = reader_for(dev)
    dev.emit(*(sample(s, 1000 + 2500 * s) for s in range(11)))  # 400 Hz, delivered in one burst
    drain(r)
    assert r.rate_hz == pytest.approx(400.0)


def test_gaps_count_as_drops_and_a_restart_is_not_a_drop() -> None:
    dev = FakeDevice()
    r = reader_for(dev)
    dev.emit(*(sample(s, 100 * s) for s in (10, 11, 14, 15, 15, 20)))
    got = drain(r)
    assert [s.seq for s in got] == [10, 11, 14, 15, 20]
    assert r.dropped == 2 + 4 and r.duplicates == 1
    dev.emit(sample(0, 5), sample(1, 105))  # device reset: seq starts again
    got = drain(r)
    assert r.resets == 1 and r.dropped == 6
    assert [s.seq for s in got] == [21, 22]  # seq keeps increasing across the reset
    assert [s.t_mcu_us for s in got] == [5, 105]  # the MCU's own (restarted) time
    assert r.rate_hz == pytest.approx(1e4)  # one sample per 100 us of MCU time since the reset


def test_per_slot_status_counts_and_corrupt_frames() -> None:
    dev = FakeDevice()
    r = reader_for(dev)
    st_a = [P.Status.OK] * 14 + [P.Status.TIMEOUT, P.Status.BAD_CRC]
    st_b = [P.Status.STALE] + [P.Status.OK] * 13 + [P.Status.TIMEOUT, P.Status.DISABLED]
    bad = bytearray(P.encode(sample(3)))
    bad[20] ^= 0x04
    dev.emit(sample(1, status=st_a), sample(2, status=st_b), bytes(bad), sample(4, status=st_a))
    got = drain(r)
    assert [s.seq for s in got] == [1, 2, 4]
    assert r.crc_errors == 1 and r.dropped == 1
    enc = r.encoder_counts()
    assert enc[0] == {"OK": 2, "STALE": 1}
    assert enc[14] == {"TIMEOUT": 3}
    assert enc[15] == {"BAD_CRC": 2, "DISABLED": 1}
    assert r.status_counts.sum() == 16 * 3
    assert not got[0].valid[14] and got[0].valid[:14].all()


def test_a_quiet_link_is_a_stall() -> None:
    dev = FakeDevice()
    r = reader_for(dev, stall_after_s=0.05)
    dev.emit(sample(1))
    drain(r)
    t_end = time.monotonic() + 0.2
    while time.monotonic() < t_end:
        r.poll(0.01)
    assert r.stalled and r.stalls == 1
    dev.emit(sample(2))
    drain(r)
    assert not r.stalled and r.stalls == 1
    t_end = time.monotonic() + 0.2
    while time.monotonic() < t_end:  # noise keeps arriving, but no valid frame: still a stall
        dev.emit(b"\x13\x37\x00")
        r.poll(0.01)
    assert r.stalled and r.stalls == 2 and r.decoder.rejects["cobs"] > 0


def info() -> P.DeviceInfo:
    return P.DeviceInfo((0, 1, 0), 1, "dev", "fake", 1, P.Config())


def test_connect_asks_for_info_and_starts() -> None:
    dev = FakeDevice()
    dev.on_command = lambda c: [info()] if c.type == P.MsgType.CMD_GET_INFO else [P.Ack(int(c.type))]
    r = reader_for(dev)
    r.connect(timeout=1.0)
    assert r.info == info()
    types = [c.type for c in dev.commands]
    assert P.MsgType.CMD_GET_INFO in types and P.MsgType.CMD_START in types


def test_silence_is_no_device_with_a_clear_message() -> None:
    dev = FakeDevice(respond=False)
    dev.open()
    r = StreamReader(dev)
    t0 = time.monotonic()
    with pytest.raises(NoDeviceError, match=r"no AirExo device answered on fake within 0.3 s"):
        r.connect(timeout=0.3)
    assert time.monotonic() - t0 < 1.0


def test_set_config_refusal_is_reported() -> None:
    dev = FakeDevice()
    refusal = P.DeviceError(P.ErrorCode.CONFIG, P.CfgField.ENC_ID, 2, "config: encoder 3: id 9 not on bus")
    dev.on_command = lambda c: [refusal] if c.type == P.MsgType.CMD_SET_CONFIG else []
    r = reader_for(dev)
    with pytest.raises(TransportError, match="CONFIG field ENC_ID index 2"):
        r.set_config(P.Config())
    dev.on_command = lambda c: [sample(1), P.Ack(P.MsgType.CMD_SET_CONFIG)]
    r.set_config(P.Config())
    assert [s.seq for s in r.poll(0)] == [1]  # a sample that came with the answer is not lost
    with pytest.raises(P.ConfigError):
        r.set_config(P.Config(buses=()))


def test_clock_sync_maps_samples_onto_host_time() -> None:
    offset_us, ppm = 7_000_000_123, 150.0

    def mcu(t: float) -> int:
        return round((t * 1e6 + offset_us) * (1 + ppm * 1e-6)) & 0xFFFFFFFF

    dev = FakeDevice(mcu=mcu)
    r = reader_for(dev, sync_clock=True)
    t_end = time.monotonic() + 0.3
    while time.monotonic() < t_end:
        r.poll(0.01)
    assert r.clock.exchanges >= StreamReader.BURST_PINGS
    t = time.monotonic()
    dev.emit(sample(1, mcu(t)))
    (s,) = drain(r)
    assert abs(s.t_host - t) < 100e-6
    assert 0 <= r.latency_ms(99) < 50


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.integers(1, 5000), min_size=1, max_size=40))
def test_drops_are_exactly_the_gaps_whatever_the_wraps(start: int, steps: list[int]) -> None:
    dev = FakeDevice()
    r = reader_for(dev)
    seqs = [start]
    for k in steps:
        seqs.append(seqs[-1] + k)
    dev.emit(*(sample(q & 0xFFFFFFFF, (1000 * i) & 0xFFFFFFFF) for i, q in enumerate(seqs)))
    got = drain(r)
    assert [s.seq for s in got] == seqs  # unwrapped: the true, ever-increasing count
    assert r.dropped == sum(k - 1 for k in steps)
