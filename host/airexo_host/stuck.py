"""Stuck-encoder detection on the host: a slot whose OK value stays bit-identical too long.

The firmware cannot tell a frozen encoder (well-formed replies, old value) from a still joint: both
answer OK with the same count. Only time can: a human-worn exoskeleton never holds a joint to within
one 12-bit count (0.088°) for long. The simulator's motion script dwells at most 0.94 s on one count
over 10^6 samples (three seeds: 0.94, 0.42, 0.88 s), so the default threshold is 2 s.
"""

from __future__ import annotations

import numpy as np

from . import protocol as P

DEFAULT_STUCK_AFTER_S = 2.0


class StuckDetector:
    """Flags slots whose OK reading has not changed for ``stuck_after_s`` seconds of device time.

    Time is each sample's ``t_mcu_us`` (unwrapped). A run starts at the first OK reading of a value and
    ends at the first OK reading of another; non-OK readings neither end nor extend it (they carry no
    value), so faults during a freeze do not hide it. A flagged slot stays flagged until its value
    changes. Bound: no OK reading taken ``stuck_after_s`` or more after the first OK reading of the value
    is left unflagged. Trade-off: a real encoder held perfectly still that long is flagged too (its next
    change clears it); ``stuck_after_s=0`` disables the detector.
    """

    def __init__(self, stuck_after_s: float = DEFAULT_STUCK_AFTER_S, slots: int = P.NUM_ENCODERS) -> None:
        if not stuck_after_s >= 0:
            raise ValueError(f"stuck_after_s must be >= 0 seconds, got {stuck_after_s!r}")
        self.stuck_after_s = float(stuck_after_s)
        self._after_us = round(self.stuck_after_s * 1e6)
        self.stuck = np.zeros(slots, bool)  # current flag per slot
        self.episodes = np.zeros(slots, np.int64)  # times each slot became flagged
        self.flagged_readings = np.zeros(slots, np.int64)  # OK readings withheld as stuck
        self._value = np.full(slots, -1, np.int64)  # last OK raw value, -1: none yet
        self._since_us = np.zeros(slots, np.int64)  # t_mcu_us of that value's first OK reading

    @property
    def enabled(self) -> bool:
        return self._after_us > 0

    def reset(self) -> None:
        """Forget the runs (device restarted: its clock starts again); episode counts are kept."""
        self.stuck[:] = False
        self._value[:] = -1
        self._since_us[:] = 0

    def update(self, raw: np.ndarray, status: np.ndarray, t_mcu_us: int) -> np.ndarray:
        """Takes one sample's readings; returns bool[slots]: the OK readings flagged stuck (a copy)."""
        if not self.enabled:
            return np.zeros_like(self.stuck)
        ok = status == P.Status.OK
        changed = ok & (raw.astype(np.int64) != self._value)
        self._value[changed] = raw[changed]
        self._since_us[changed] = t_mcu_us
        self.stuck[changed] = False
        new = ok & ~self.stuck & (t_mcu_us - self._since_us >= self._after_us)
        self.stuck |= new
        self.episodes += new
        flagged = ok & self.stuck
        self.flagged_readings += flagged
        return flagged

    def summary(self) -> dict[str, object]:
        return {
            "stuck_after_s": self.stuck_after_s,
            "stuck_now": [int(i) for i in np.flatnonzero(self.stuck)],
            "stuck_episodes": self.episodes.tolist(),
            "stuck_readings": self.flagged_readings.tolist(),
        }
