"""Episode format: what a recording writes is what loading returns, torn tails and interrupted
recordings still load, the embedded calibration maps readings into joints (Eq. 1), faults stay faults."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from airexo_host.calib import Calibration, GripperCal, JointCal
from airexo_host.episode import (
    ENC_DTYPE,
    STATUS_HOST_STUCK,
    Episode,
    EpisodeError,
    EpisodeWriter,
    decode_image,
    encode_image,
    list_episodes,
    next_episode_dir,
)
from airexo_host.protocol import Sample
from hypothesis import given, settings
from hypothesis import strategies as st

NAMES = ["left_joint1", "left_joint2"]


def _cal() -> Calibration:
    return Calibration(
        "rizon4",
        ["left"],
        [
            JointCal("left_joint1", 0, q_c=0.5, p_c=350.0, k=1.0),
            JointCal("left_joint2", 1, q_c=0.0, p_c=10.0, k=-1.0),
        ],
        [GripperCal("left", 7)],
    )


def _meta(mode: str = "wild") -> dict:
    return {
        "mode": mode,
        "task": "test",
        "calibration": _cal().to_dict(),
        "robot": {
            "model": "rizon4",
            "arms": ["left"],
            "joint_names": NAMES,
            "nq": 2,
            "lower": [-2.0, -2.0],
            "upper": [2.0, 2.0],
            "grippers": ["left"],
        },
        "cameras": [{"name": "cam0", "kind": "synthetic", "width": 8, "height": 6, "codec": "png"}],
    }


def _sample(seq: int, deg: list[float], status: list[int] | None = None) -> Sample:
    raw = np.zeros(16, np.uint16)
    raw[: len(deg)] = np.round(np.asarray(deg) / 360.0 * 65536) % 65536
    s = Sample.make(seq, 1000 * seq, raw, None, status)
    s.t_host = 100.0 + seq * 0.01
    return s


def test_roundtrip_samples_robot_frames(tmp_path: Path) -> None:
    w = EpisodeWriter(tmp_path / "ep", _meta("teleop"))
    samples = [_sample(i, [0.0, 20.0]) for i in range(5)]
    w.add_samples(samples)
    w.add_robot(100.0, np.array([0.1, 0.2]), np.array([0.11, 0.19]), 0, {"left": 0.05})
    img = (np.arange(6 * 8 * 3) % 251).astype(np.uint8).reshape(6, 8, 3)
    w.add_frame("cam0", 100.02, 7, encode_image(img))
    w.close()
    ep = Episode.load(tmp_path / "ep")
    assert ep.complete and ep.mode == "teleop" and ep.torn_bytes == 0
    assert list(ep.enc["seq"]) == [0, 1, 2, 3, 4]
    assert np.array_equal(ep.enc["raw"][2], samples[2].raw)
    assert ep.enc["t_host"][3] == pytest.approx(100.03)
    assert ep.robot is not None and ep.robot["q_cmd"][0].tolist() == [0.1, 0.2]
    assert ep.robot["width_cmd"][0].tolist() == [0.05]
    cam = ep.cameras["cam0"]
    assert cam.frame_no.tolist() == [7] and np.array_equal(cam.frame(0), img)
    assert ep.meta["counts"] == {"samples": 5, "robot": 1, "frames": {"cam0": 1}}


def test_calibration_in_episode_maps_readings_into_joints(tmp_path: Path) -> None:
    # Eq. 1 with the circle difference: 350 deg -> 10 deg reads +20 deg, not -340
    w = EpisodeWriter(tmp_path / "ep", _meta())
    w.add_samples([_sample(0, [10.0, 30.0]), _sample(1, [350.0, 10.0])])
    w.close()
    _, q, ok = Episode.load(tmp_path / "ep").exo_joints()
    assert ok.all()
    assert q[0] == pytest.approx([0.5 + np.radians(20.0), -np.radians(20.0)], abs=1e-3)
    assert q[1] == pytest.approx([0.5, 0.0], abs=1e-3)


def test_fault_status_is_never_a_valid_joint(tmp_path: Path) -> None:
    w = EpisodeWriter(tmp_path / "ep", _meta())
    w.add_samples([_sample(0, [10.0, 30.0], [0, 2] + [0] * 14), _sample(1, [10.0, 30.0], [1, 0] + [0] * 14)])
    w.close()
    _, _, ok = Episode.load(tmp_path / "ep").exo_joints()
    assert ok.tolist() == [[True, False], [False, True]]


def test_a_reading_the_host_flagged_stuck_is_recorded_invalid(tmp_path: Path) -> None:
    """Status OK from the device, but the stream's stuck detector flagged slot 1: the episode keeps the
    device's status in the low bits and marks the host's verdict, so loading never makes it a joint value."""
    flagged = _sample(0, [10.0, 30.0])
    flagged.stuck = np.zeros(16, bool)
    flagged.stuck[1] = True
    w = EpisodeWriter(tmp_path / "ep", _meta())
    w.add_samples([flagged, _sample(1, [10.0, 31.0])])
    w.close()
    ep = Episode.load(tmp_path / "ep")
    assert ep.enc["status"][0, 1] == STATUS_HOST_STUCK and ep.enc["status"][0, 0] == 0
    _, _, ok = ep.exo_joints()
    assert ok.tolist() == [[True, False], [True, True]]


def test_torn_tail_and_interrupted_recording_load(tmp_path: Path) -> None:
    w = EpisodeWriter(tmp_path / "ep", _meta())
    w.add_samples([_sample(i, [1.0, 2.0]) for i in range(10)])
    w.add_frame("cam0", 1.0, 0, encode_image(np.zeros((6, 8, 3), np.uint8)))
    w.sync()
    # a crash mid-write: half a record in each file, meta.json still says "recording"
    with open(tmp_path / "ep" / "encoders.bin", "ab") as f:
        f.write(b"\x01" * 50)
    with open(tmp_path / "ep" / "cam_cam0.bin", "ab") as f:
        f.write(b"AXF1\x00\x10")
    ep = Episode.load(tmp_path / "ep")
    assert not ep.complete and ep.meta["status"] == "recording"
    assert len(ep.enc) == 10 and len(ep.cameras["cam0"]) == 1
    assert ep.torn_bytes == 56


def test_bad_meta_is_a_one_line_error(tmp_path: Path) -> None:
    (tmp_path / "x").mkdir()
    with pytest.raises(EpisodeError, match=r"no meta\.json"):
        Episode.load(tmp_path / "x")
    (tmp_path / "x" / "meta.json").write_text("{")
    with pytest.raises(EpisodeError, match="not valid JSON"):
        Episode.load(tmp_path / "x")
    (tmp_path / "x" / "meta.json").write_text(json.dumps({"format": "airexo-episode", "version": 99}))
    with pytest.raises(EpisodeError, match="version"):
        Episode.load(tmp_path / "x")


def test_no_calibration_says_how_to_fix(tmp_path: Path) -> None:
    meta = _meta()
    del meta["calibration"]
    w = EpisodeWriter(tmp_path / "ep", meta)
    w.close()
    with pytest.raises(EpisodeError, match="--calib"):
        Episode.load(tmp_path / "ep").exo_joints()


def test_writer_never_overwrites_and_numbers_continue(tmp_path: Path) -> None:
    root = tmp_path / "eps"
    a = next_episode_dir(root)
    EpisodeWriter(a, _meta()).close()
    b = next_episode_dir(root)
    assert a.name == "episode_000000" and b.name == "episode_000001"
    with pytest.raises(EpisodeError, match="already exists"):
        EpisodeWriter(a, _meta())
    trash = EpisodeWriter(b, _meta()).discard(root / ".trash")
    assert trash.exists() and list_episodes([root]) == [a]


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_png_codec_is_lossless(h: int, w: int, seed: int) -> None:
    img = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    assert np.array_equal(decode_image(encode_image(img)), img)


def test_encoder_record_layout_is_fixed() -> None:
    # the documented 104-byte record (docs/dataset.md): a reader in any language relies on it
    assert ENC_DTYPE.itemsize == 104
    assert [ENC_DTYPE.fields[k][1] for k in ("t_host", "t_mcu_us", "seq", "raw", "age_us", "status")] == [
        0,
        8,
        16,
        24,
        56,
        88,
    ]


def test_host_library_works_without_the_learn_extra() -> None:
    # the CLI imports every command module at start-up: none may need torch, OpenCV, av or pyarrow
    import subprocess
    import sys

    code = (
        "import sys\n"
        "for m in ('torch', 'cv2', 'av', 'pyarrow', 'tqdm'): sys.modules[m] = None\n"
        "from airexo_host.cli import build_parser, main\n"
        "build_parser()\n"
        "import airexo_host.record, airexo_host.learn.synth, airexo_host.learn.data\n"
        "from airexo_host.episode import decode_image, encode_image\n"
        "import numpy as np\n"
        "assert (decode_image(encode_image(np.ones((4, 4, 3), np.uint8))) == 1).all()\n"
        "sys.exit(main(['train', 'x', '--out', 'y']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "pip install 'airexo-host[learn]'" in r.stderr, r.stderr
