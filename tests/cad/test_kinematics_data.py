"""The robot tables the linkages are sized from (cad/airexo_cad/robots.yaml) against published kinematics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from airexo_cad import kinematics as K
from conftest import REPO, chain_fk, urdf_chain


def dh_standard(d, a, alpha, q) -> np.ndarray:
    t = np.eye(4)
    for di, ai, li, qi in zip(d, a, alpha, q, strict=True):
        ct, st, ca, sa = math.cos(qi), math.sin(qi), math.cos(li), math.sin(li)
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, ai * ct],
                [st, ct * ca, -ct * sa, ai * st],
                [0, sa, ca, di],
                [0, 0, 0, 1],
            ]
        )
    return t


def dh_modified(a, d, alpha, q) -> np.ndarray:
    t = np.eye(4)
    for ai, di, li, qi in zip(a, d, alpha, q, strict=True):
        ct, st, ca, sa = math.cos(qi), math.sin(qi), math.cos(li), math.sin(li)
        t = t @ np.array(
            [
                [ct, -st, 0, ai],
                [st * ca, ct * ca, -sa, -sa * di],
                [st * sa, ct * sa, ca, ca * di],
                [0, 0, 0, 1],
            ]
        )
    return t


Q = np.random.default_rng(7).uniform(-2.5, 2.5, size=(20, 7))


def test_panda_table_is_franka_modified_dh():
    r = K.robot("panda")
    dh = r.raw["dh_modified"]
    for q in Q:
        flange = dh_modified(dh["a"], dh["d"], dh["alpha"], q) @ K.transform(None, [0, 0, dh["flange_d"]])
        assert np.allclose(K.forward(r, q)[-1], flange, atol=1e-9)


def test_iiwa_table_splits_kuka_d_values():
    # FACTS.md: d1 = 0.36, d3 = 0.42, d5 = 0.40, d7 = 0.126 m; iiwa DH has a = 0, alpha = -+pi/2.
    r = K.robot("iiwa")
    d1, d3, d5, d7 = r.raw["dh_d"]
    assert (d1, d3, d5, d7) == (0.36, 0.42, 0.40, 0.126)
    al = [-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0]
    for q in Q:
        dh = dh_standard([d1, 0, d3, 0, d5, 0, d7], [0] * 7, al, q)
        assert np.allclose(K.forward(r, q)[-1][:3, 3], dh[:3, 3], atol=1e-9)


def test_ur5_table_reproduces_dh_up_to_the_base_half_turn():
    # FACTS.md UR5 DH; the URDF convention's base is turned by pi about z relative to DH's.
    r = K.robot("ur5")
    dh = r.raw["dh"]
    assert dh["d"][0] == 0.089159 and dh["a"][1:3] == [-0.425, -0.39225]
    assert dh["d"][3:] == [0.10915, 0.09465, 0.0823]
    rz = np.diag([-1.0, -1.0, 1.0])
    for q in Q[:, :6]:
        p = dh_standard(dh["d"], dh["a"], dh["alpha"], q)[:3, 3]
        assert np.allclose(K.forward(r, q)[-1][:3, 3], rz @ p, atol=1e-9)


def test_rizon4_table_matches_the_vendor_urdf_rows():
    # FACTS.md, Flexiv Rizon 4: joint 4 origin (-0.02, -0.03, 0.19), yaw -pi; joint 6 limits -1.4835..4.6251.
    r = K.robot("rizon4")
    assert r.joints[3].xyz == (-0.02, -0.03, 0.19) and r.joints[3].rpy[2] == pytest.approx(-math.pi)
    assert (r.joints[5].lower, r.joints[5].upper) == (-1.4835, 4.6251)
    assert r.flange_xyz == (0, 0, 0.081)


ROBOT_URDFS = {"rizon4": "rizon4.urdf", "panda": "panda.urdf", "ur5": "ur5.urdf", "iiwa": "iiwa14.urdf"}


@pytest.mark.parametrize("name", sorted(ROBOT_URDFS))
def test_same_kinematics_as_the_robot_models_in_host(name: str):
    """The host's robot URDFs (host/airexo_host/robots/) and this table put the flange at the same distance
    from the base for any q (origins may sit elsewhere along the axes, and the bases may differ by a yaw)."""
    path: Path = REPO / "host" / "airexo_host" / "robots" / ROBOT_URDFS[name]
    assert path.exists(), f"{path} is missing: the robot models and the CAD must describe the same arms"
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    children = {j.find("child").get("link") for j in root.findall("joint")}
    parents = {j.find("parent").get("link") for j in root.findall("joint")}
    tips = sorted(children - parents)
    chain = max((urdf_chain(path, t) for t in tips), key=lambda c: sum(j["type"] == "revolute" for j in c))
    r = K.robot(name)
    n_rev = sum(j["type"] == "revolute" for j in chain)
    assert n_rev == r.dof
    rev = [j for j in chain if j["type"] == "revolute"]
    assert [j["lower"] for j in rev] == pytest.approx([j.lower for j in r.joints], abs=1e-3)
    for q in Q[:, : r.dof]:
        theirs = chain_fk(chain, q)[-1][:3, 3] - chain_fk(chain, q)[0][:3, 3] * np.array([1, 1, 0])
        mine = K.forward(r, q)[-1][:3, 3]
        assert np.linalg.norm(theirs) == pytest.approx(np.linalg.norm(mine), abs=1e-6)
        assert theirs[2] == pytest.approx(mine[2], abs=1e-6)
