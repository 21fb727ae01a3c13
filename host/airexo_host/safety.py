"""The per-cycle safety layer between calibrated targets and a robot.

Every cycle: target -> joint limits -> velocity limit (a bounded step from the last command)
-> collision check with margin -> command. The command is the last safe one unless the new
one passes all three, so by induction every command sent is inside the limits, at most one
bounded step from the previous one, and clear of collisions (the first command is the
robot's own pose, refused if that is not clear).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntFlag

import numpy as np

from airexo_host.robot import Robot


class Hold(IntFlag):
    """Why the command did not follow the target this cycle (0: it did, maybe clamped)."""

    NONE = 0
    COLLISION = 1  # the next step would be in collision or inside the margin
    FAULT = 2  # an encoder of a commanded joint is not a valid fresh reading
    STALL = 4  # no valid sample for longer than the watchdog allows
    STOPPED = 8  # the operator stopped teleoperation


@dataclass
class Command:
    q: np.ndarray  # (nq,) rad: what is sent
    clamped: np.ndarray  # (nq,) bool: target outside the limits, clamped
    rate_limited: np.ndarray  # (nq,) bool: step cut to the velocity limit
    hold: Hold = Hold.NONE
    collision: str = ""  # the pair that was in the way, when hold has COLLISION


@dataclass
class SafetyCounters:
    cycles: int = 0
    clamped: int = 0  # cycles with at least one joint clamped
    rate_limited: int = 0
    held: dict[str, int] = field(default_factory=lambda: {h.name.lower(): 0 for h in Hold if h})


class SafetyFilter:
    """Turns targets into safe commands for one robot model at a fixed cycle period ``dt``."""

    def __init__(self, robot: Robot, dt: float, velocity_scale: float = 0.5) -> None:
        if not 0 < velocity_scale <= 1:
            raise ValueError(f"velocity scale must be in (0, 1], got {velocity_scale}")
        if not dt > 0:
            raise ValueError(f"cycle period must be > 0 s, got {dt}")
        self.robot = robot
        self.dt = float(dt)
        self.velocity_scale = float(velocity_scale)
        self.max_step = robot.velocity * velocity_scale * dt  # rad per cycle, per joint
        self.last: np.ndarray | None = None
        self.counters = SafetyCounters()

    def reset(self, q_robot: np.ndarray) -> None:
        """Start from the robot's measured pose; refused if that pose is not safe to hold."""
        q = np.asarray(q_robot, float)
        if not self.robot.within_limits(q):
            raise ValueError(
                "the robot is outside its soft joint limits: move it inside before teleoperating"
            )
        rep = self.robot.check(q)
        if rep.in_collision:
            p = rep.pairs[0]
            raise ValueError(
                f"the robot's pose is in collision or within the margin ({p.first} - {p.second}, "
                f"{p.distance * 1000:.0f} mm): move it clear before teleoperating"
            )
        self.last = q.copy()

    def hold(self, why: Hold) -> Command:
        assert self.last is not None, "reset() first"
        n = self.robot.nq
        self._count(why, False, False)
        return Command(self.last.copy(), np.zeros(n, bool), np.zeros(n, bool), why)

    def step(
        self, target: np.ndarray, ok: np.ndarray | None = None, max_step: np.ndarray | None = None
    ) -> Command:
        """One cycle. ``ok`` (nq,) False marks joints whose target is not valid: the robot holds.
        ``max_step`` (nq,) may only lower the per-cycle step (the start ramp)."""
        assert self.last is not None, "reset() first"
        if ok is not None and not np.all(ok):
            return self.hold(Hold.FAULT)
        target = np.asarray(target, float)
        if not np.all(np.isfinite(target)):
            return self.hold(Hold.FAULT)
        q = np.clip(target, self.robot.lower, self.robot.upper)
        clamped = q != target
        limit = self.max_step if max_step is None else np.minimum(max_step, self.max_step)
        delta = q - self.last
        step = np.clip(delta, -limit, limit)
        rate_limited = step != delta
        q = self.last + step
        # the limits again: last + step stays inside because both ends are, but floating point
        q = np.clip(q, self.robot.lower, self.robot.upper)
        if self.robot.in_collision(q):
            rep = self.robot.check(q)
            pair = f"{rep.pairs[0].first} - {rep.pairs[0].second}" if rep.pairs else ""
            cmd = self.hold(Hold.COLLISION)
            cmd.collision = pair
            cmd.clamped = clamped
            return cmd
        self.last = q
        self._count(Hold.NONE, bool(clamped.any()), bool(rate_limited.any()))
        return Command(q.copy(), clamped, rate_limited)

    def _count(self, why: Hold, clamped: bool, rate_limited: bool) -> None:
        c = self.counters
        c.cycles += 1
        c.clamped += clamped
        c.rate_limited += rate_limited
        for h in Hold:
            if h and why & h:
                c.held[h.name.lower()] += 1
