"""The safety layer: over 10^5 random exoskeleton readings (wraparound, faults, garbage) no
command leaves the limits, steps beyond the velocity limit or lands in collision."""

from __future__ import annotations

import time

import numpy as np
import pytest
from airexo_host.calib import Calibration, JointCal, default_slots
from airexo_host.robot import Robot
from airexo_host.safety import Hold, SafetyFilter

N_READINGS = 100_000
DT = 0.002  # 500 Hz


@pytest.fixture(scope="module")
def robot():
    return Robot("rizon4")


def random_calibration(robot: Robot, rng: np.random.Generator) -> tuple[Calibration, np.ndarray, np.ndarray]:
    slots, _ = default_slots(robot.arms, robot.n_per_arm)
    offsets = rng.uniform(0, 360, robot.nq)
    k = rng.choice([-1.0, 1.0], robot.nq)
    joints = [
        JointCal(n, s, 0.0, float(o), float(kk))
        for n, s, o, kk in zip(robot.joint_names, slots, offsets, k, strict=True)
    ]
    return Calibration("rizon4", list(robot.arms), joints), offsets, k


def readings(robot: Robot, rng: np.random.Generator, offsets, k, n: int) -> tuple[np.ndarray, np.ndarray]:
    """An exoskeleton wandering over (and past) the whole joint range, as wire values, with
    every kind of bad input mixed in."""
    slots, _ = default_slots(robot.arms, robot.n_per_arm)
    # a random walk with occasional jumps: it reaches the arms' overlap and the table
    steps = rng.normal(0, 0.03, (n, robot.nq))
    jumps = rng.random(n) < 0.002
    steps[jumps] = rng.uniform(-3, 3, (int(jumps.sum()), robot.nq))
    q = np.cumsum(steps, axis=0)
    q = (q + np.pi) % (2 * np.pi) - np.pi  # the exoskeleton turns freely: any angle, wraparound included
    deg = np.zeros((n, 16))
    deg[:, slots] = (offsets + np.degrees(q) / k) % 360
    raw = np.round(deg * 65536 / 360).astype(np.int64) % 65536
    status = np.zeros((n, 16), np.uint8)
    garbage = rng.random(n) < 0.05  # a corrupt sample: random values on every slot
    raw[garbage] = rng.integers(0, 65536, (int(garbage.sum()), 16))
    faulty = rng.random((n, 16)) < 0.01
    status[faulty] = rng.integers(1, 9, int(faulty.sum()))
    near_zero = rng.random((n, 16)) < 0.02  # readings on both sides of the encoder's zero
    raw[near_zero] = rng.choice([0, 1, 65535, 65534], int(near_zero.sum()))
    return raw.astype(np.uint16), status


def test_no_command_outside_limits_faster_than_allowed_or_in_collision(robot):
    rng = np.random.default_rng(2024)
    cal, offsets, k = random_calibration(robot, rng)
    m = cal.compile(robot.lower, robot.upper)
    raw, status = readings(robot, rng, offsets, k, N_READINGS)
    targets, _, ok = m.joints_raw(raw, status)  # the whole stream mapped at once
    f = SafetyFilter(robot, DT, velocity_scale=1.0)
    f.reset(robot.home)
    cmds = np.empty((N_READINGS, robot.nq))
    held = np.zeros(N_READINGS, int)
    t0 = time.process_time()
    for i in range(N_READINGS):
        c = f.step(targets[i], ok[i])
        cmds[i] = c.q
        held[i] = c.hold
    cpu = time.process_time() - t0
    # limits and velocity, over every command
    assert np.all(cmds >= robot.lower) and np.all(cmds <= robot.upper)
    steps = np.abs(np.diff(np.vstack([robot.home, cmds]), axis=0))
    assert np.all(steps <= robot.velocity * DT + 1e-12)
    # collisions: an independent model without pair pruning, at (just under) the same margin
    verify = Robot("rizon4", margin=robot.margin - 1e-6, prune=False)
    changed = np.flatnonzero(np.any(steps > 0, axis=1))
    assert not any(verify.in_collision(cmds[i]) for i in changed)
    # the test means something only if the stream reached every case
    assert (held & Hold.COLLISION).astype(bool).sum() > 100, "the walk never reached a collision"
    assert (held & Hold.FAULT).astype(bool).sum() > 1000
    assert len(changed) > N_READINGS // 4, "the filter barely moved"
    assert cpu < 120


def test_collision_is_held_and_flagged(robot):
    f = SafetyFilter(robot, DT)
    f.reset(robot.home)
    target = robot.home.copy()
    target[1] = -1.9  # the left arm down into the table
    seen = None
    for _ in range(5000):
        c = f.step(target)
        if c.hold & Hold.COLLISION:
            seen = c
            break
    assert seen is not None and "table" in seen.collision
    assert not robot.in_collision(seen.q)
    np.testing.assert_array_equal(f.step(target).q, seen.q)  # it stays held, not creeping in
    back = f.step(robot.home)  # moving away is allowed again
    assert back.hold == Hold.NONE and back.q[1] > seen.q[1]


def test_fault_holds_and_velocity_limit(robot):
    f = SafetyFilter(robot, DT, velocity_scale=0.5)
    f.reset(robot.home)
    target = robot.home + 0.3
    c = f.step(target)
    np.testing.assert_allclose(c.q - robot.home, robot.velocity * 0.5 * DT)
    assert c.rate_limited.all()
    ok = np.ones(robot.nq, bool)
    ok[3] = False
    held = f.step(target, ok)
    assert held.hold == Hold.FAULT
    np.testing.assert_array_equal(held.q, c.q)
    assert f.counters.held["fault"] == 1
    out = f.step(np.full(robot.nq, 10.0))
    assert out.clamped.all()


def test_reset_refuses_an_unsafe_start(robot):
    f = SafetyFilter(robot, DT)
    q = np.array([1.57, 1.57, 0, 0, 0, 0, 0, -1.57, 1.57, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="in collision"):
        f.reset(q)
    with pytest.raises(ValueError, match="outside"):
        f.reset(robot.home + 10)
