"""Link: a StreamReader that survives the device going away (unplug/replug, MCU reset, sim restart).

transport -> protocol -> stream (StreamReader, one per connection) -> here -> teleop/record/view.

``poll()`` never raises on link loss. A loss is either the transport failing (EIO, an empty read:
USB unplugged, pty closed) or silence while streaming: no sample for ``loss_after_s`` =
max(``loss_min_s`` 0.08 s, ``loss_periods`` 3 x the device's sample period), so at the default
40 Hz (25 ms) and faster a loss is reported within 100 ms; a device streaming slowly (a 10 Hz
``--rate``) is declared lost after three missed samples (0.3 s), never on a single late one.
Until a connection has 10 samples (its rate unknown, START and the ping burst in flight) the
bound is 0.5 s.

On a loss it prints one line, counts it, and then

* transport failed: closes it and tries to open it again every ``retry_s`` (0.1 s; a SimTransport
  respawns its simulator);
* silence (the port stays open: an MCU reset, the cable between MCU and adapter): keeps the port
  and sends START and GET_INFO again every 0.25 s.

The first valid frame from the device makes a fresh StreamReader the current one (fresh clock
sync, fresh seq unwrap), printed as ``reconnected after X s``. Totals (samples, drops, CRC
errors, encoder statuses, losses, reconnects, gaps) run across connections; ``seq`` keeps
increasing across a reconnect (the first sample after it follows the last one before) and each
gap is kept in ``gaps`` (host time.monotonic() of the loss and of the return).
"""

from __future__ import annotations

import sys
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, BinaryIO

import numpy as np

from . import protocol as P
from .stream import StreamReader
from .transport import Transport, TransportError

# Memory bounds: a 10-minute stream must not grow the host (StreamReader bounds its own deques).
LATENCY_KEEP = 20_000  # latency samples kept for the percentiles (the most recent ones, ~20 s at 1 kHz)
GAPS_KEEP = 256


@dataclass
class Gap:
    t_lost: float  # host time.monotonic() the loss was detected
    reason: str
    t_back: float | None = None  # when the device answered again; None while it is away

    def duration_s(self, now: float) -> float:
        return (self.t_back if self.t_back is not None else now) - self.t_lost

    def as_dict(self, now: float) -> dict[str, Any]:
        return {
            "t_lost": round(self.t_lost, 6),
            "t_back": None if self.t_back is None else round(self.t_back, 6),
            "s": round(self.duration_s(now), 3),
            "reason": self.reason,
        }


class Link:
    STREAMING, PROBING, CLOSED = "streaming", "probing", "closed"
    RESEND_S = 0.25  # START/GET_INFO again on a port that is open but silent
    SETTLE_SAMPLES = 10
    SETTLE_LOSS_S = 0.5

    def __init__(
        self,
        transport: Transport,
        capture: BinaryIO | None = None,
        reader_kwargs: dict[str, Any] | None = None,
        loss_min_s: float = 0.08,
        loss_periods: float = 3.0,
        retry_s: float = 0.1,
        log: Callable[[str], None] | None = None,
        timer: Callable[[], float] = time.monotonic,
        reconnect: bool = True,
    ) -> None:
        self.t = transport
        self.capture = capture
        self.reader_kwargs = {"latency_keep": LATENCY_KEEP, **(reader_kwargs or {})}
        self.loss_min_s = loss_min_s
        self.loss_periods = loss_periods
        self.retry_s = retry_s
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self._now = timer  # not `clock`: that is the reader's ClockMap, which consumers read
        self.reconnect = reconnect
        self.state = self.CLOSED
        self.reader = self._new_reader()
        self.losses = 0
        self.reconnects = 0
        self.connections = 0  # readers that received frames; a consumer resets per-connection state on change
        self.gaps: deque[Gap] = deque(maxlen=GAPS_KEEP)
        self.gap_s_total = 0.0
        self.gap_s_max = 0.0
        self.last_error: str | None = None  # the latest reason opening failed while away
        self._base: dict[str, int] = Counter()
        self._status_base = np.zeros_like(self.reader.status_counts)
        self._stuck_base = np.zeros((2, P.NUM_ENCODERS), np.int64)  # episodes, flagged readings per slot
        self._rejects_base: Counter[str] = Counter()
        self._seq_off: int | None = 0
        self._first_seq: int | None = None
        self._last_seq: int | None = None
        self._last_sample = timer()
        self._next_try = 0.0
        self._next_send = 0.0

    def _new_reader(self) -> StreamReader:
        return StreamReader(self.t, capture=self.capture, **self.reader_kwargs)

    # ---- state ---------------------------------------------------------------------------------
    @property
    def lost(self) -> bool:
        return self.state != self.STREAMING

    @property
    def loss_after_s(self) -> float:
        r = self.reader
        if r.samples < self.SETTLE_SAMPLES or r.rate_hz <= 0:
            # a connection's first samples come irregularly (START, the ping burst): no tight bound yet
            return max(self.loss_min_s, self.SETTLE_LOSS_S)
        return max(self.loss_min_s, self.loss_periods / r.rate_hz)

    def open(self, timeout: float = 2.0) -> None:
        """The first connection: open, GET_INFO, START. Raises TransportError/NoDeviceError as
        StreamReader.connect does: a device that never answered is a setup error, not a loss."""
        self.t.open()
        self.state = self.STREAMING
        try:
            self.reader.connect(timeout=timeout)
        except TransportError as exc:
            if self.reader.frames == 0 or not self.reconnect:
                raise
            self._lose(str(exc), close=True)  # it spoke, then went away: a loss like any other
            return
        self.connections = 1
        self._last_sample = self._now()

    # ---- reading -------------------------------------------------------------------------------
    def poll(self, timeout: float = 0.05) -> list[P.Sample]:
        """New samples (seq continued across connections); [] while the device is away. Raises
        TransportError only with ``reconnect=False``."""
        now = self._now()
        if self.state == self.STREAMING:
            return self._poll_streaming(timeout, now)
        return self._recover(timeout, now)

    def _poll_streaming(self, timeout: float, now: float) -> list[P.Sample]:
        r = self.reader
        watching = r.samples > 0 and not self.t.eof
        if watching:
            # wake at the loss deadline, so a silent link is reported on time
            timeout = max(0.0, min(timeout, self._last_sample + self.loss_after_s - now))
        try:
            samples = r.poll(timeout)
        except TransportError as exc:
            if not self.reconnect:
                raise
            self._lose(str(exc), close=True)
            return []
        now = self._now()
        if samples:
            self._last_sample = now
            return self._number(samples)
        silent = now - self._last_sample
        if watching and self.reconnect and silent > self.loss_after_s:
            self._lose(f"no sample from {self.t.name} for {silent * 1e3:.0f} ms", close=False)
        return []

    def _recover(self, timeout: float, now: float) -> list[P.Sample]:
        if self.state == self.CLOSED:
            if now < self._next_try:
                if timeout > 0:
                    time.sleep(min(timeout, self._next_try - now))
                return []
            self._next_try = now + self.retry_s
            try:
                self.t.open()
            except TransportError as exc:
                self.last_error = str(exc)
                return []
            self._probe()
        r = self.reader
        try:
            if self.t.writable and now >= self._next_send:
                r.start()
                r.send(P.Command(P.MsgType.CMD_GET_INFO))
                self._next_send = now + self.RESEND_S
            samples = r.poll(min(timeout, self.RESEND_S))
        except TransportError as exc:
            self.last_error = str(exc)
            self._close()
            return []
        if r.frames == 0:
            return []
        # The device answers: this reader is the new connection, with its own clock sync.
        now = self._now()
        gap = self.gaps[-1]
        gap.t_back = now
        dt = gap.duration_s(now)
        self.gap_s_total += dt
        self.gap_s_max = max(self.gap_s_max, dt)
        self.reconnects += 1
        self.connections += 1
        self.state = self.STREAMING
        self._last_sample = now
        r.sync_clock = self.t.writable and self.reader_kwargs.get("sync_clock", True)
        self._seq_off = None  # set by the first sample of this connection
        who = f": {r.info.describe()}" if r.info is not None else ""
        self.log(f"reconnected after {dt:.3f} s{who}")
        return self._number(samples)

    def _probe(self) -> None:
        """A fresh reader on the (re)opened transport, quiet until the device answers."""
        self.reader = self._new_reader()
        # no pings into a silent port: the clock burst starts when the device is back
        self.reader.sync_clock = False
        self.state = self.PROBING
        self._next_send = 0.0

    def _close(self) -> None:
        self.t.close()
        self.state = self.CLOSED
        self._next_try = self._now() + self.retry_s

    def _lose(self, reason: str, close: bool) -> None:
        now = self._now()
        self.losses += 1
        self.gaps.append(Gap(now, reason))
        self._fold(self.reader)
        how = "reopening" if close else "asking it again"
        every = self.retry_s if close else self.RESEND_S
        self.log(f"link lost: {reason}; {how} every {every:g} s (Ctrl-C ends)")
        if close:
            self.t.close()
            self.state = self.CLOSED
            self._next_try = now  # the first retry at once: a replug may already be there
            self.reader = self._new_reader()
        else:
            self._probe()

    def _fold(self, r: StreamReader) -> None:
        """Adds a finished connection's counters to the totals."""
        for k in ("samples", "dropped", "crc_errors", "stalls", "duplicates", "resets"):
            self._base[k] += int(getattr(r, k))
        self._base["bytes"] += r.decoder.bytes_in
        self._base["frames"] += r.frames
        self._status_base += r.status_counts
        self._stuck_base += self._stuck_counts(r)
        self._rejects_base.update(r.decoder.rejects)

    @staticmethod
    def _stuck_counts(r: StreamReader) -> np.ndarray:
        d = r.stuck_detector.summary()
        return np.array([d["stuck_episodes"], d["stuck_readings"]], np.int64)

    def _number(self, samples: list[P.Sample]) -> list[P.Sample]:
        if not samples:
            return samples
        if self._seq_off is None:  # the first sample after a reconnect follows the last one before
            self._seq_off = 0 if self._last_seq is None else self._last_seq + 1 - samples[0].seq
        for s in samples:
            s.seq += self._seq_off
        if self._first_seq is None:
            self._first_seq = samples[0].seq
        self._last_seq = samples[-1].seq
        return samples

    # ---- what consumers read (the current connection's reader for everything else) --------------
    def __getattr__(self, name: str) -> Any:
        if name == "reader":  # not set yet (during __init__)
            raise AttributeError(name)
        return getattr(self.reader, name)

    def _total(self, name: str) -> int:
        return self._base[name] + int(getattr(self.reader, name))

    @property
    def samples(self) -> int:
        return self._total("samples")

    @property
    def dropped(self) -> int:
        return self._total("dropped")

    @property
    def crc_errors(self) -> int:
        return self._total("crc_errors")

    @property
    def stalls(self) -> int:
        return self._total("stalls")

    @property
    def stalled(self) -> bool:
        return self.lost or bool(self.reader.stalled)

    @property
    def first_seq(self) -> int | None:
        return self._first_seq

    @property
    def last_seq(self) -> int | None:
        return self._last_seq

    def summary(self) -> dict[str, object]:
        r = self.reader
        out = r.summary()
        now = self._now()
        counts = self._status_base + r.status_counts
        rejects = self._rejects_base + Counter(r.decoder.rejects)
        out.update(
            samples=self.samples,
            frames=self._base["frames"] + r.frames,
            first_seq=self.first_seq,
            last_seq=self.last_seq,
            dropped=self.dropped,
            resets=self._total("resets"),
            duplicates=self._total("duplicates"),
            crc_errors=self.crc_errors,
            rejects=dict(rejects),
            bytes=self._base["bytes"] + r.decoder.bytes_in,
            stalls=self.stalls,
            encoders=[{P.STATUS_NAMES[k]: int(c) for k, c in enumerate(row) if c} for row in counts],
        )
        stuck = self._stuck_base + self._stuck_counts(r)
        out.update(stuck_episodes=stuck[0].tolist(), stuck_readings=stuck[1].tolist())
        out["link"] = {
            "state": self.state,
            "losses": self.losses,
            "reconnects": self.reconnects,
            "connections": self.connections,
            "loss_after_s": round(self.loss_after_s, 3),
            "gap_s_total": round(self.gap_s_total, 3),
            "gap_s_max": round(self.gap_s_max, 3),
            "gaps": [g.as_dict(now) for g in list(self.gaps)[-16:]],
            # this connection only: a reconnect starts a fresh clock sync
            "connection_samples": r.samples,
            "connection_clock_synced": r.clock.synced,
            "connection_clock_exchanges": r.clock.exchanges,
            "last_error": self.last_error if self.lost else None,
        }
        return out
