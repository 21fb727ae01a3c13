"""Robot-side benchmarks: the per-cycle dual-arm collision check, and the teleop loop's timing.

collision_check_us_median  dual Rizon 4 + grippers + table, Robot.in_collision (FK + all pairs
                           with the 20 mm margin), median over random in-limit configurations
teleop_jitter_ms_p99       |cycle period - 2 ms| p99 of the 500 Hz teleop loop driving the sim
                           robot from an in-process 100 Hz sample source, full safety layer on
"""

from __future__ import annotations

import os
import time

import numpy as np


def bench_collision(n: int = 20000) -> dict[str, float | int]:
    from airexo_host.robot import Robot

    robot = Robot("rizon4")
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.lower, robot.upper, (n, robot.nq))
    qs[::2] = robot.home + rng.normal(0, 0.3, (n // 2, robot.nq))  # half near home: mostly clear
    qs = np.clip(qs, robot.lower, robot.upper)
    for q in qs[:500]:  # warm caches
        robot.in_collision(q)
    times = np.empty(n)
    clock = time.perf_counter_ns
    for i, q in enumerate(qs):
        t0 = clock()
        robot.in_collision(q)
        times[i] = clock() - t0
    clear = np.array([not robot.in_collision(q) for q in qs[::2]])
    return {
        "collision_check_us_median": round(float(np.median(times)) / 1e3, 2),
        "collision_check_us_p99": round(float(np.percentile(times, 99)) / 1e3, 2),
        "collision_check_target_us_median": 20,
        "collision_pairs": robot.n_pairs,
        "collision_clear_fraction_near_home": round(float(clear.mean()), 3),
    }


def bench_teleop(seconds: float = 4.0) -> dict[str, float | int]:
    from airexo_host.backends.sim import SimRobot
    from airexo_host.calib import Calibration, JointCal, default_slots
    from airexo_host.protocol import Sample
    from airexo_host.robot import Robot
    from airexo_host.teleop import Teleop, TeleopConfig, try_realtime_priority

    robot = Robot("rizon4")
    slots, _ = default_slots(robot.arms, robot.n_per_arm)
    cal = Calibration(
        "rizon4", list(robot.arms), [JointCal(n, s) for n, s in zip(robot.joint_names, slots, strict=True)]
    )
    backend = SimRobot(robot.home, robot.velocity)
    backend.connect()
    tele = Teleop(robot, cal.compile(robot.lower, robot.upper), backend, TeleopConfig(rate_hz=500.0))
    t0 = time.monotonic()
    state = {"next": t0, "seq": 0}

    def poll() -> list[Sample]:
        now = time.monotonic()
        if now < state["next"]:
            return []
        state["next"] += 0.01  # a 100 Hz exoskeleton: a slow wave on every joint
        state["seq"] += 1
        q = robot.home + 0.3 * np.sin(2 * np.pi * 0.3 * (now - t0) + np.arange(robot.nq))
        raw = np.zeros(16)
        raw[slots] = np.degrees(q) % 360 * 65536 / 360
        return [
            Sample(
                state["seq"],
                int(now * 1e6),
                raw.astype(np.uint16),
                np.zeros(16, np.uint16),
                np.zeros(16, np.uint8),
            )
        ]

    rt = try_realtime_priority()
    try:
        stats = tele.run(poll, duration=seconds)
    finally:
        if rt:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    dt = 1.0 / 500.0
    periods = np.asarray(stats.periods)
    return {
        "teleop_jitter_ms_p99": round(stats.jitter_ms(dt, 99.0), 4),
        "teleop_jitter_ms_max": round(float(np.max(np.abs(periods - dt)) * 1e3), 4),
        "teleop_jitter_target_ms_p99": 0.5,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "teleop_rate_hz": round(float(1.0 / periods.mean()), 1),
        "teleop_overruns": stats.overruns,
        "teleop_rt_priority": int(rt),
    }


def run() -> dict[str, float | int]:
    return {**bench_collision(), **bench_teleop()}


if __name__ == "__main__":
    for k, v in run().items():
        print(f"{k:<40} {v}")
