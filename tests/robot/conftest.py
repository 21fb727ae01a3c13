"""Shared fixtures of the robot-area tests."""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from airexo_host.transport.sim import find_sim


@pytest.fixture
def virtual_capture(tmp_path: Path) -> Callable[..., tuple[Path, Path]]:
    """run(samples, seed, *extra) -> (capture, truth CSV): a deterministic virtual-time run of the
    simulated exoskeleton, the raw host-link bytes a replay reads and the sim's true angles."""

    def run(samples: int, seed: int, *extra: str) -> tuple[Path, Path]:
        cap, truth = tmp_path / f"cap{seed}.bin", tmp_path / f"truth{seed}.csv"
        # find_sim raises "simulator not built: run `make native`" when it is missing
        args = [str(find_sim()), "--virtual", "--samples", str(samples), "--seed", str(seed)]
        subprocess.run(
            [*args, "--capture", str(cap), "--truth", str(truth), *extra],
            check=True,
            capture_output=True,
            timeout=60,
        )
        return cap, truth

    return run
