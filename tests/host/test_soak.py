"""The fault soak (bench/soak.py, `make soak-faults` runs 10^6 samples) in short: 30 000 samples, every fault
kind, decoded by the host's stream path with the stuck detector and checked against the sim's truth."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from airexo_host.transport import TransportError
from airexo_host.transport.sim import find_sim

REPO = Path(__file__).resolve().parents[2]
SAMPLES = 30_000
# Higher stuck and link rates than the long run so that 30 000 samples (34 s of virtual time) hold
# dozens of stuck episodes and lost frames.
SHORT = ["--rate", "stuck=1e-4", "--rate", "link_drop=1e-5", "--rate", "link_bit_error=2e-6"]


def _soak(tmp_path: Path, *extra: str) -> tuple[subprocess.CompletedProcess[str], dict]:
    try:
        find_sim()
    except TransportError as exc:
        pytest.fail(str(exc))
    out = tmp_path / "soak.json"
    out.write_text(json.dumps({"stream_memory": {"kept": True}}))
    cmd = [sys.executable, str(REPO / "bench" / "soak.py"), "--samples", str(SAMPLES), "--out", str(out)]
    r = subprocess.run([*cmd, *SHORT, *extra], capture_output=True, text=True, timeout=300, check=False)
    return r, json.loads(out.read_text())


@pytest.fixture(scope="module")
def soak(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess[str], dict]:
    return _soak(tmp_path_factory.mktemp("soak"))


def test_no_corrupted_reading_is_delivered_as_ok(soak: tuple[subprocess.CompletedProcess[str], dict]) -> None:
    r, d = soak
    assert r.returncode == 0, r.stdout + r.stderr
    assert d["samples"] == SAMPLES
    assert d["fault_soak"]["corrupt_delivered_ok"] == 0
    assert d["fault_soak"]["readings_delivered_valid"] > 0.9 * SAMPLES * 16
    for kind, f in d["faults"].items():
        assert f["corrupt_delivered_ok"] == 0, kind


def test_every_kind_is_injected_and_every_detectable_one_detected(
    soak: tuple[subprocess.CompletedProcess[str], dict],
) -> None:
    _, d = soak
    kinds = {"no_reply", "bad_crc", "wrong_id", "truncated", "exception", "bit_error", "stuck"}
    assert set(d["faults"]) == kinds | {"link_bit_error", "link_drop"}
    for kind, f in d["faults"].items():
        assert f["injected"] > 10, kind
        if kind == "stuck":
            # Only an episode cut by the end of the run can be too short to flag.
            assert f["injected"] - f["detectable"] <= 16
            assert f["detected_of_detectable"] == f["detectable"]
        else:
            assert f["detected"] == f["injected"], kind
    assert d["faults"]["bit_error"]["request_hit"] > 0 and d["faults"]["bit_error"]["reply_hit"] > 0


def test_stuck_flag_latency_is_within_the_documented_bound(
    soak: tuple[subprocess.CompletedProcess[str], dict],
) -> None:
    _, d = soak
    s = d["fault_soak"]
    assert s["false_stuck_flags"] == 0
    assert s["longest_natural_dwell_s"] < s["stuck_after_s"] / 2
    # stuck.py's bound: flagged at the first OK reading stuck_after_s after the first OK frozen one; a
    # sample is ~1.1 ms here, and readings lost to faults can delay that first one by a few samples.
    assert s["stuck_flag_latency_from_first_ok_s"]["max"] <= s["stuck_after_s"] + 0.02
    assert s["stuck_flag_latency_s"]["median"] <= s["stuck_after_s"] + 0.01


def test_lost_frames_are_the_link_faults_and_are_counted_as_drops(
    soak: tuple[subprocess.CompletedProcess[str], dict],
) -> None:
    _, d = soak
    s = d["fault_soak"]
    hit = d["faults"]["link_bit_error"]["injected"] + d["faults"]["link_drop"]["injected"]
    assert s["samples_lost_unexplained"] == 0
    assert hit <= s["samples_lost"] == s["host_dropped"] <= hit + s["samples_lost_collateral"]
    assert sum(s["frames_rejected"].values()) >= d["faults"]["link_drop"]["injected"]


def test_other_keys_of_the_json_are_kept(soak: tuple[subprocess.CompletedProcess[str], dict]) -> None:
    _, d = soak
    assert d["stream_memory"] == {"kept": True}


def test_the_soak_fails_when_stuck_encoders_go_unflagged(tmp_path: Path) -> None:
    """With the detector off, frozen readings reach consumers as valid: the soak must say so."""
    r, d = _soak(tmp_path, "--stuck-after-s", "0")
    assert r.returncode == 1
    assert d["faults"]["stuck"]["corrupt_delivered_ok"] > 0 and d["faults"]["stuck"]["detected"] == 0
    assert "FAIL" in r.stderr
