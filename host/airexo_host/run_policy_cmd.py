"""`airexo-host run-policy CKPT`: a trained policy (ACT or VINN) drives the robot at the control rate.

Every action goes through the teleop safety layer (limits, bounded step, collision margin). With
``--robot sim`` and no --camera, the camera is synthetic and shows a held-out sim seed's motion
(--world-seed), and the summary reports how closely the robot followed it.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import Any

from .cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkpoint", metavar="CKPT", help="policy checkpoint from `airexo-host train`")
    p.add_argument("--robot", choices=("sim", "flexiv"), default="sim", help="robot backend (default sim)")
    p.add_argument("--flexiv-sn", metavar="SN[,SN]", help="Flexiv serial number(s) for --robot flexiv")
    p.add_argument("--model", default="rizon4", help="robot arm model (default rizon4)")
    p.add_argument("--arms", default="left,right", help="arms (default left,right)")
    p.add_argument("--scene", default="table", help="collision scene (default table)")
    p.add_argument("--rate", type=float, default=5.0, help="control rate in Hz (default 5, the paper's)")
    p.add_argument("--k", type=float, default=0.01, help="temporal ensemble weight exp(-k i) (default 0.01)")
    p.add_argument("--velocity-scale", type=float, default=0.5, help="of the joint velocity limits")
    p.add_argument("--seconds", type=float, help="stop after N seconds (default: Ctrl-C)")
    p.add_argument("--camera", action="append", metavar="SPEC", help="camera(s), in the checkpoint's order")
    p.add_argument("--world-seed", type=int, default=1000, help="sim seed of the synthetic world to show")
    p.add_argument("--threads", type=int, help="torch CPU threads (default 1)")
    p.add_argument("--summary-json", action="store_true", help="one JSON summary on stdout at exit")


def run(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from .cameras import CameraError, CameraThread, open_camera

    try:
        from .learn.deploy import DeployError, PolicyRunner
        from .learn.policy import CheckpointError, Policy, set_threads
    except ImportError as exc:
        raise CliError(
            f"the learning extra is not installed ({exc.name}): pip install 'airexo-host[learn]'"
        ) from None
    from .robot import Robot, RobotError

    if args.rate <= 0:
        raise CliError(f"--rate {args.rate:g} must be > 0 Hz")
    if args.seconds is not None and args.seconds <= 0:
        raise CliError(f"--seconds {args.seconds:g} must be > 0")
    set_threads(args.threads)
    try:
        policy = Policy.load(args.checkpoint)
    except CheckpointError as exc:
        raise CliError(str(exc)) from None
    arms = tuple(a.strip() for a in args.arms.split(",") if a.strip())
    try:
        robot = Robot(args.model, arms, scene=args.scene)
    except RobotError as exc:
        raise CliError(str(exc)) from None

    scene = None
    if args.camera:
        if len(args.camera) != len(policy.cameras):
            raise CliError(
                f"the policy was trained on {len(policy.cameras)} camera(s) {policy.cameras}, "
                f"got {len(args.camera)} --camera"
            )
        try:
            cams = [open_camera(s, name=n) for s, n in zip(args.camera, policy.cameras, strict=True)]
        except CameraError as exc:
            raise CliError(str(exc)) from None
        q0 = None
    else:
        if args.robot != "sim":
            raise CliError("--robot flexiv needs --camera SPEC (the synthetic world is for the sim)")
        from .cameras.synthetic import SyntheticCamera
        from .learn.synth import BACKGROUND, GoalScene, world_trajectory

        t_w, q_w, cal = world_trajectory(args.world_seed, (args.seconds or 60.0) + 5.0, robot)
        idx = np.array([robot.joint_names.index(n) for n in policy.task.action if n in robot.joint_names])
        q_c = np.array([cal.joints[i].q_c for i in idx])
        scene = GoalScene(t_w, q_w, idx, q_c)
        cams = [
            SyntheticCamera(n, policy.image_size, policy.image_size, policy.fps, scene, BACKGROUND["teleop"])
            for n in policy.cameras
        ]
        q0 = scene.pose(0.0)
    threads = [CameraThread(c, codec="png", max_queue=2) for c in cams]

    backend: Any
    if args.robot == "sim":
        from .backends.sim import SimRobot

        backend = SimRobot(robot.home if q0 is None else q0, robot.velocity)
    else:
        from .backends import BackendError
        from .backends.flexiv import FlexivRobot, parse_serials

        if not args.flexiv_sn:
            raise CliError("--robot flexiv needs --flexiv-sn SN (or SN_LEFT,SN_RIGHT)")
        try:
            backend = FlexivRobot(parse_serials(args.flexiv_sn, arms), robot.n_per_arm, robot.velocity)
        except BackendError as exc:
            raise CliError(str(exc)) from None

    def frames() -> list[Any]:
        return [None if t.latest is None else t.latest.image for t in threads]

    stop = {"flag": False}

    def _term(signum: int, frame: object) -> None:
        stop["flag"] = True

    old = signal.signal(signal.SIGTERM, _term)
    failure = None
    runner = None
    t_start = time.monotonic()
    try:
        try:
            backend.connect()
            runner = PolicyRunner(policy, robot, backend, frames, args.rate, args.k, args.velocity_scale)
        except (DeployError, RuntimeError) as exc:
            raise CliError(str(exc)) from None
        if scene is not None:
            scene.start(time.monotonic())
        try:
            for t in threads:
                t.start()
        except CameraError as exc:
            raise CliError(str(exc)) from None
        t_start = time.monotonic()
        try:
            runner.run(args.seconds, lambda: stop["flag"])
        except KeyboardInterrupt:
            pass
        except (DeployError, RuntimeError) as exc:
            failure = str(exc)
    finally:
        signal.signal(signal.SIGTERM, old)
        for t in threads:
            t.stop()
        backend.close()
    assert runner is not None
    st = runner.stats
    summary: dict[str, Any] = {
        "checkpoint": args.checkpoint,
        "kind": policy.kind,
        "robot": args.robot,
        "rate_hz": args.rate,
        "steps": st.steps,
        "seconds": round(time.monotonic() - t_start, 3),
        "infer_ms_median": round(float(np.median(st.infer_ms)), 3) if st.infer_ms else None,
        "held": st.held,
        "overruns": st.overruns,
        "safety": {
            "clamped": runner.safety.counters.clamped,
            "rate_limited": runner.safety.counters.rate_limited,
        },
    }
    if scene is not None and st.log:
        idx = np.array([robot.joint_names.index(n) for n in policy.task.action if n in robot.joint_names])
        t_rel = np.array([r["t"] for r in st.log]) - (scene.t0 or 0.0)
        q = np.array([r["q"] for r in st.log])[:, idx]
        want = np.array([scene.pose(t + 1.0 / args.rate)[idx] for t in t_rel])
        hold = np.asarray(q0)[idx][None]
        summary["track_err_rad"] = round(float(np.abs(q - want).mean()), 4)
        summary["hold_still_err_rad"] = round(float(np.abs(hold - want).mean()), 4)
    print(
        f"run-policy: {st.steps} steps at {args.rate:g} Hz, inference median "
        f"{summary['infer_ms_median']} ms, held {st.held or 0}",
        file=sys.stderr,
    )
    if args.summary_json:
        print(json.dumps(summary))
    if failure:
        print(f"airexo-host run-policy: {failure}", file=sys.stderr)
        return 2
    return 0
