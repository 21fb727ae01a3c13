"""`airexo-host cad`: one-line errors for bad input, outputs where asked."""

from __future__ import annotations

import pytest
from airexo_host import cli


def test_unknown_robot_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["cad", "--robot", "abb", "--out", "x"])
    assert exc.value.code == 2
    assert "invalid choice: 'abb'" in capsys.readouterr().err


def test_scale_out_of_range_is_one_line_error(capsys, tmp_path):
    assert cli.main(["cad", "--robot", "ur5", "--scale", "5", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scale 5.0 is outside 0.3..1.5" in err[0]


def test_unwritable_output_is_one_line_error(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert cli.main(["cad", "--robot", "ur5", "--out", str(blocker / "sub")]) == 2
    assert "cannot create output directory" in capsys.readouterr().err


def test_generates_urdf_stl_and_bom(capsys, tmp_path):
    assert cli.main(["cad", "--robot", "iiwa", "--no-step", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "BOM total $" in out and "16 encoders" in out
    assert (tmp_path / "airexo_iiwa.urdf").exists() and (tmp_path / "bom.csv").exists()
    assert len(list((tmp_path / "stl").glob("*.stl"))) >= 20
