"""Tiny-budget smoke tests of every CLI command."""

from __future__ import annotations

import json

import pytest

from pydesc.cli import main
from pydesc.objects import bottle_mesh


def test_demo_writes_pictures_and_summary(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--samples", "15"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["bottle"]["grasp_candidates"] > 0
    assert summary["seven_mugs"]["cloud_voxels"] > summary["bottle"]["cloud_voxels"]
    for name in ("bottle", "seven_mugs"):
        for kind in ("scene", "depth", "grasps", "descriptor", "descriptor15"):
            assert (tmp_path / f"{name}_{kind}.png").stat().st_size > 10_000


def test_pictures_of_an_obj_file(tmp_path):
    v, f = bottle_mesh(segments=16)
    obj = tmp_path / "bottle.obj"
    obj.write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in v * 1000)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
    )
    assert (
        main(["pictures", str(obj), "--scale", "0.001", "--out", str(tmp_path / "pics"), "--samples", "20"])
        == 0
    )
    assert (tmp_path / "pics" / "grasps.png").exists() and (tmp_path / "pics" / "descriptor.png").exists()


def test_pictures_reports_a_broken_file(tmp_path, capsys):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\n")
    assert main(["pictures", str(bad), "--out", str(tmp_path)]) == 2
    assert "broken.obj" in capsys.readouterr().err
    assert main(["pictures", str(tmp_path / "missing.obj")]) == 2


def test_unknown_command_exits_with_usage():
    with pytest.raises(SystemExit):
        main(["fly"])
