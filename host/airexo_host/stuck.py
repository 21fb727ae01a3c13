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
        self._n = slots
        # Plain lists: 16 slots in a Python loop cost less per sample than a dozen numpy calls.
        self._stuck = [False] * slots
        self._episodes = [0] * slots
        self._flagged = [0] * slots
        self._value = [-1] * slots  # last OK raw value, -1: none yet
        self._since_us = [0] * slots  # t_mcu_us of that value's first OK reading
        self._none = np.zeros(slots, bool)
        self._none.flags.writeable = False  # shared by every sample with nothing flagged

    @property
    def enabled(self) -> bool:
        return self._after_us > 0

    @property
    def stuck(self) -> np.ndarray:
        """bool[slots]: flagged now."""
        return np.array(self._stuck, bool)

    @property
    def episodes(self) -> np.ndarray:
        """int[slots]: times each slot became flagged."""
        return np.array(self._episodes, np.int64)

    @property
    def flagged_readings(self) -> np.ndarray:
        """int[slots]: OK readings withheld as stuck."""
        return np.array(self._flagged, np.int64)

    def reset(self) -> None:
        """Forget the runs (device restarted: its clock starts again); episode counts are kept."""
        self._stuck = [False] * self._n
        self._value = [-1] * self._n

    def update(self, raw: np.ndarray, status: np.ndarray, t_mcu_us: int) -> np.ndarray:
        """Takes one sample's readings; returns bool[slots]: the OK readings flagged stuck (read-only)."""
        if not self.enabled:
            return self._none
        ok_status = int(P.Status.OK)
        after = self._after_us
        value, since, stuck = self._value, self._since_us, self._stuck
        hits: list[int] = []
        for k, (v, s) in enumerate(zip(raw.tolist(), status.tolist(), strict=True)):
            if s != ok_status:
                continue  # no value: neither ends nor extends the run
            if v != value[k]:
                value[k], since[k], stuck[k] = v, t_mcu_us, False
                continue
            if not stuck[k] and t_mcu_us - since[k] >= after:
                stuck[k] = True
                self._episodes[k] += 1
            if stuck[k]:
                hits.append(k)
                self._flagged[k] += 1
        if not hits:
            return self._none
        out = np.zeros(self._n, bool)
        out[hits] = True
        return out

    def summary(self) -> dict[str, object]:
        return {
            "stuck_after_s": self.stuck_after_s,
            "stuck_now": [k for k, f in enumerate(self._stuck) if f],
            "stuck_episodes": list(self._episodes),
            "stuck_readings": list(self._flagged),
        }
