"""Replays the fuzz regressions and seeds in pytest (the libFuzzer runs are make fuzz / fuzz-short).

- every input in tests/fuzz/regressions/frame_decoder/ through the frame-decoder invariants;
- the seeds made from tests/vectors through all three targets (the C ones via the ctest replay
  binaries, build/tests/fuzz/fuzz_replay_*, which make native builds);
- the invariants catch a decoder that loses reject counts or accepts a bad CRC.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import fuzz_frame_decoder as fd
import make_seeds
import pytest
from airexo_host import protocol as P

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
REGRESSIONS = HERE / "regressions"


def _inputs(target: str) -> list[Path]:
    return sorted(p for p in (REGRESSIONS / target).iterdir() if not p.name.startswith("."))


@pytest.mark.parametrize("path", _inputs("frame_decoder"), ids=lambda p: p.name)
def test_frame_decoder_regression(path: Path) -> None:
    fd.check(path.read_bytes())


def test_every_target_has_regressions() -> None:
    for target in ("modbus", "host_cmd", "frame_decoder"):
        assert _inputs(target), f"tests/fuzz/regressions/{target}/ is empty"


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("seeds")
    assert make_seeds.main(["make_seeds.py", str(out)]) == 0
    return out


def test_frame_decoder_seeds(seeds: Path) -> None:
    files = sorted((seeds / "frame_decoder").iterdir())
    assert len(files) >= 20  # one per message and INVALID vector
    decoded = 0
    for f in files:
        fd.check(f.read_bytes())
        _, chunks, _ = fd.build_stream(f.read_bytes())
        dec = P.FrameDecoder(accept=P.DEVICE_TYPES | P.HOST_TYPES)
        decoded += sum(len(dec.feed(c)) for c in chunks)
    assert decoded >= 15  # the seeds really carry frames the decoder takes


@pytest.mark.parametrize("target", ["modbus", "host_cmd"])
def test_c_target_seeds(seeds: Path, target: str) -> None:
    exe = ROOT / "build" / "tests" / "fuzz" / f"fuzz_replay_{target}"
    assert exe.exists(), f"{exe} missing: run make native"
    proc = subprocess.run([str(exe), str(seeds / target)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "no invariant failed" in proc.stdout


def test_invariants_catch_lost_rejects(monkeypatch: pytest.MonkeyPatch) -> None:
    feed = P.FrameDecoder.feed

    def forgetful(self: P.FrameDecoder, chunk: bytes) -> list[P.Message]:
        out = feed(self, chunk)
        self.rejects.pop("crc", None)
        return out

    monkeypatch.setattr(P.FrameDecoder, "feed", forgetful)
    bad_crc = b"\x00" + make_seeds.record(0, b"\x00") + make_seeds.record(2 | 4 * 20, b"\x01\x06\x81")
    with pytest.raises(AssertionError):
        fd.check(bad_crc)


def test_invariants_catch_a_frame_that_is_not_in_the_input(monkeypatch: pytest.MonkeyPatch) -> None:
    feed = P.FrameDecoder.feed

    def inventive(self: P.FrameDecoder, chunk: bytes) -> list[P.Message]:
        out = feed(self, chunk)
        if out:
            out[0] = P.Ack(0x99)  # a message no frame of the input holds
        return out

    monkeypatch.setattr(P.FrameDecoder, "feed", inventive)
    data = (REGRESSIONS / "frame_decoder" / "first_frame_before_any_delimiter_dropped").read_bytes()
    with pytest.raises(AssertionError, match="not a frame of the input"):
        fd.check(data)
