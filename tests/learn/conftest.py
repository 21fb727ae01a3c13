"""Shared fixtures of the learning tests."""

from __future__ import annotations

import pytest
from airexo_host.transport.sim import REPO_ROOT

SIM = REPO_ROOT / "build" / "hil_sim" / "airexo-sim"


@pytest.fixture(scope="session")
def sim_built() -> None:
    # `make test` builds the simulator first: missing means a broken build, not a reason to skip.
    if not SIM.exists():
        pytest.fail(f"{SIM} is not built: run `make native`", pytrace=False)
