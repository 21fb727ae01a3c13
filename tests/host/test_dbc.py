"""firmware/airexo.dbc and the host's CAN unpacker agree: cantools decodes the same values."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest
from airexo_host import protocol as P
from helpers import samples
from hypothesis import given
from test_vectors import of, sample_of

DBC = Path(__file__).resolve().parents[2] / "firmware" / "airexo.dbc"


@pytest.fixture(scope="module")
def db() -> cantools.database.Database:
    if not DBC.is_file():
        pytest.fail(f"{DBC} is missing: the firmware's CAN description must exist")
    return cantools.database.load_file(str(DBC))


def dbc_view(db, frames: list[tuple[int, bytes]]) -> tuple[int, int, int, list[int], list[int]]:
    head = db.decode_message(frames[0][0], frames[0][1], decode_choices=False)
    assert head["version"] == P.PROTO_VERSION
    angles, status = [], []
    for k, (cid, data) in enumerate(frames[1:]):
        sig = db.decode_message(cid, data, decode_choices=False)
        for j in range(4):
            angles.append(int(sig[f"angle_{4 * k + j}"]) << 4)
            status.append(int(sig[f"status_{4 * k + j}"]))
    return int(head["seq"]), int(head["t_us"]), int(head["crc8"]), angles, status


def host_view(frames: list[tuple[int, bytes]]) -> tuple[int, int, int, list[int], list[int]]:
    data = [d for _, d in frames]
    s = P.unpack_can(data)  # raises unless the header's crc8 matches the frames
    return s.seq, s.t_mcu_us, P.can_crc8(data), s.raw.tolist(), s.status.tolist()


def test_dbc_ids_are_the_protocol_ids(db) -> None:
    assert sorted(m.frame_id for m in db.messages) == [
        P.CAN_ID_BASE + k for k in range(P.CAN_FRAMES_PER_SAMPLE)
    ]
    assert all(m.length == 8 and not m.is_extended_frame for m in db.messages)


@pytest.mark.parametrize("v", of("CAN"), ids=lambda v: v["name"])
def test_dbc_decodes_the_can_vectors_like_the_host(db, v: dict) -> None:
    assert dbc_view(db, v["can"]) == host_view(v["can"])
    assert host_view(v["can"])[3] == [a & 0xFFF0 for a in sample_of(v).raw.tolist()]


@given(samples())
def test_dbc_and_host_agree_on_any_sample(s: P.Sample) -> None:
    db = cantools.database.load_file(str(DBC))
    frames = P.pack_can(s)
    assert dbc_view(db, frames) == host_view(frames)
