"""The fastener counts the BOM uses are the holes actually cut in the solids."""

from __future__ import annotations

import pytest
from airexo_cad import spec
from airexo_cad.assembly import base_frame, camera_parts, gripper_handle, gripper_lever
from airexo_cad.parts import joint_module
from build123d import GeomType
from OCP.BRepAdaptor import BRepAdaptor_Surface


def cyl_faces(solid, radius: float) -> int:
    """Cylindrical faces of the given radius (a drilled hole is one such face; OpenCascade keeps it whole)."""
    n = 0
    for f in solid.faces():
        if f.geom_type != GeomType.CYLINDER:
            continue
        r = BRepAdaptor_Surface(f.wrapped).Cylinder().Radius()
        n += abs(r - radius) < 1e-3
    return n


PARTS = [*joint_module(), gripper_handle(), gripper_lever(), base_frame(), *camera_parts()]


@pytest.mark.parametrize("part", PARTS, ids=lambda p: p.name)
def test_insert_holes_match_the_inserts_counted(part):
    assert cyl_faces(part.solid, spec.M3_INSERT_R) == part.hardware.get("insert_m3", 0)


@pytest.mark.parametrize("part", PARTS, ids=lambda p: p.name)
def test_m3_clearance_holes_match_the_screws_counted(part):
    screws = sum(v for k, v in part.hardware.items() if k.startswith("screw_m3"))
    screws -= part.hardware.get("standoff_m3x10", 0)  # those hold the STM32 board on its standoffs
    assert cyl_faces(part.solid, spec.M3_CLEAR_R) == screws


def test_stop_disc_has_a_seat_every_15_degrees():
    disc = next(p for p in joint_module() if p.name == "limiter_stop_disc")
    assert cyl_faces(disc.solid, spec.BALL_D / 2 + 0.1) == 24
