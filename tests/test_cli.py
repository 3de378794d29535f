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


def test_scene_command_writes_pictures_and_records(tmp_path, monkeypatch):
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "scene"
    args = ["scene", "--kind", "clutter", "--category", "bottle", "--object-seeds", "0:3", "--out", str(out)]
    assert main(args + ["--pose-noise-deg", "2", "--pose-noise-m", "0.005"]) == 0
    records = json.loads((out / "scenes.json").read_text())
    assert len(records) == 1 and len(records[0]["objects"]) == 7
    assert records[0]["complete"] and records[0]["cloud_voxels"] > 1000
    assert "registration" in records[0]
    assert (out / "clutter-bottle-0.png").stat().st_size > 10_000


def test_scene_command_on_imported_meshes(tmp_path):
    from pydesc.objects.imported import smoke_set_folder

    out = tmp_path / "iso"
    args = [
        "scene",
        "--objects",
        str(smoke_set_folder()),
        "--category",
        "mug",
        "--count",
        "2",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    records = json.loads((out / "scenes.json").read_text())
    assert [r["seed"] for r in records] == [0, 1]
    assert all(r["objects"][0].startswith("imported/") for r in records)


def test_objects_command_lists_and_draws(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path / "cache"))
    assert main(["objects", "--category", "mug", "--object-seeds", "5:3", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "objects.json").read_text())
    assert [r["id"] for r in rows] == ["mug-seed-5", "mug-seed-6", "mug-seed-7"]
    assert (tmp_path / "objects.png").stat().st_size > 10_000
    assert "3 objects" in capsys.readouterr().out


def test_scene_command_reports_bad_input(tmp_path, capsys):
    assert main(["scene", "--category", "teapot", "--out", str(tmp_path)]) == 2
    assert "teapot" in capsys.readouterr().err
    assert main(["scene", "--objects", str(tmp_path / "nowhere"), "--out", str(tmp_path)]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["scene", "--object-seeds", "x:y", "--out", str(tmp_path)]) == 2
    assert main(["scene", "--count", "0", "--out", str(tmp_path)]) == 2
