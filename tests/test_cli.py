"""Tiny-budget smoke tests of every CLI command."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from pydesc.cli import main
from pydesc.learn.weights import load_weights, save_weights
from pydesc.objects import bottle_mesh


def test_demo_writes_pictures_and_summary(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--samples", "15", "--no-learning"]) == 0
    scenes = tmp_path / "scenes"
    summary = json.loads((scenes / "summary.json").read_text())
    assert summary["bottle"]["grasp_candidates"] > 0
    assert summary["seven_mugs"]["cloud_voxels"] > summary["bottle"]["cloud_voxels"]
    for name in ("bottle", "seven_mugs"):
        for kind in ("scene", "depth", "grasps", "descriptor", "descriptor15"):
            assert (scenes / f"{name}_{kind}.png").stat().st_size > 10_000


TINY_SETS = [
    "--set=rounds=2",
    "--set=scenes_per_round=2",
    "--set=episodes_per_scene=3",
    "--set=sgd_steps=3",
    "--set=probe_episodes=1",
    "--set=env.n_samples=20",
]


def test_train_eval_baseline_plot_and_plan_on_a_tiny_budget(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--preset", "tiny", *TINY_SETS, "--out", str(run), "--no-progress"]) == 0
    assert (run / "weights.pt").exists() and (run / "learning_curve.png").stat().st_size > 10_000
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 2
    out = tmp_path / "eval.json"
    assert main(["eval", "--run", str(run), "--episodes", "3", "--out", str(out), "--no-progress"]) == 0
    result = json.loads(out.read_text())
    assert len(result["records"]) == 3 and result["complete"] and out.with_suffix(".md").exists()
    # --camera-target-z reaches the test environment; without it, the height the weights were
    # trained with (the paper's 0 for this run: no override recorded).
    assert "camera_target_z" not in result["env_overrides"]
    aimed = tmp_path / "aimed.json"
    eval_one = ["eval", "--episodes", "1", "--out", str(aimed), "--no-progress"]
    assert main([*eval_one, "--run", str(run), "--camera-target-z", "0.05"]) == 0
    assert json.loads(aimed.read_text())["env_overrides"]["camera_target_z"] == 0.05
    net, meta = load_weights(run / "weights.pt")
    config = meta.provenance["config"]
    trained_aimed = {**config, "env": {**config["env"], "camera_target_z": 0.08}}
    save_weights(
        tmp_path / "aimed.pt", net, replace(meta, provenance={**meta.provenance, "config": trained_aimed})
    )
    assert main([*eval_one, "--weights", str(tmp_path / "aimed.pt")]) == 0
    assert json.loads(aimed.read_text())["env_overrides"]["camera_target_z"] == 0.08
    # Weights trained on 12-channel descriptors cannot score 15-channel ones.
    assert main(["eval", "--run", str(run), "--unknown-space", "--episodes", "1", "--no-progress"]) == 2
    assert "15 channels, the network reads 12" in capsys.readouterr().err
    for policy in ("random", "shape-primitives"):
        args = ["baseline", "--policy", policy, "--episodes", "2", "--no-progress"]
        assert main([*args, "--out", str(tmp_path / f"{policy}.json")]) == 0
    assert main(["plot", str(run), "--out", str(tmp_path / "curve.png")]) == 0
    assert (tmp_path / "curve.png").stat().st_size > 10_000
    # Resuming a finished run does nothing and succeeds; a second run into the same folder is refused.
    assert main(["train", "--out", str(run), "--resume", "--no-progress"]) == 0
    assert main(["train", "--preset", "tiny", "--out", str(run), "--no-progress"]) == 2
    assert "already holds a run" in capsys.readouterr().err


def test_learning_commands_reject_bad_input_with_a_message(tmp_path, capsys):
    assert main(["train", "--preset", "tiny", "--set=learning_rate=1", "--out", str(tmp_path / "a")]) == 2
    assert "unknown keys" in capsys.readouterr().err
    assert main(["train", "--preset", "tiny", "--set=rounds=0", "--out", str(tmp_path / "b")]) == 2
    assert "`rounds`" in capsys.readouterr().err
    assert main(["train", "--preset", "nope", "--out", str(tmp_path / "c")]) == 2
    assert "unknown preset" in capsys.readouterr().err
    assert main(["eval", "--weights", str(tmp_path / "missing.pt"), "--episodes", "1"]) == 2
    assert "missing.pt" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00not a weights file")
    assert main(["eval", "--weights", str(bad), "--episodes", "1"]) == 2
    assert "bad.pt" in capsys.readouterr().err
    assert main(["plot", str(tmp_path)]) == 2
    assert "metrics.jsonl" in capsys.readouterr().err
    identity = ",".join(str(v) for v in (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1))
    nan_cloud = tmp_path / "nan.npy"
    np.save(nan_cloud, np.full((10, 3), np.nan))
    assert main(["plan", str(nan_cloud), "--pose", identity, "--weights", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pydesc: error:") and "Traceback" not in err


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


def test_demo_with_a_tiny_training_budget_writes_the_results_table(tmp_path):
    out = tmp_path / "demo"
    args = [
        "demo",
        "--out",
        str(out),
        "--samples",
        "15",
        "--preset",
        "tiny",
        "--episodes",
        "2",
        "--no-progress",
    ]
    assert main(args) == 0
    table = (out / "results.md").read_text()
    assert "learned (tiny preset)" in table and "random" in table
    assert (out / "learning_curve.png").stat().st_size > 10_000
    assert (out / "run" / "weights.pt").exists()
    rates = json.loads((out / "results.json").read_text())["rates"]
    assert set(rates) == {"learned (tiny preset)", "random"}
