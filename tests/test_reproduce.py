"""`pydesc reproduce` (issue 6) on tiny budgets: every result trains what it needs, writes its
files, and a second call reuses the runs and the evaluated cells instead of redoing them."""

from __future__ import annotations

import csv
import json

import pytest

from pydesc.cli import main
from pydesc.learn.config import ConfigError, TrainConfig
from pydesc.machine import describe_machine, machine_signature
from pydesc.reproduce import reproduce_table1, run_config
from pydesc.reproduce.paper import PAPER_TABLE1
from pydesc.reproduce.training import ensure_trained, run_spec


def test_standard_run_names_map_to_their_configs():
    c = run_config("mug-clutter-lv", "tiny", seed=3)
    assert (c.env_id, c.env["category"], c.descriptor_volume, c.seed) == (
        "two-step-clutter",
        "mug",
        "large",
        3,
    )
    assert run_config("mug-isolation-unknown", "tiny").unknown_space
    regrasp = run_config("mug-regrasp", "tiny")
    assert regrasp.multi_step
    # The multi-step place checks are written into the run's config (the paper's), so a run folder
    # trained under other checks is refused instead of silently reused.
    assert regrasp.env["temporary_upright"] is False and regrasp.env["static_box_walls"] is False
    assert "temporary_upright" not in run_config("mug-isolation", "tiny").env
    with pytest.raises(ConfigError, match="bottle-isolation"):
        run_spec("teapot-isolation")


def test_table1_writes_its_files_and_reuses_runs_and_cells(tmp_path):
    kwargs = dict(
        categories=["bottle"],
        rows=["isolation", "random"],
        preset_name="tiny",
        episodes=3,
        runs_dir=tmp_path / "runs",
        out_dir=tmp_path / "results",
        progress=False,
    )
    doc = reproduce_table1(**kwargs)
    out = tmp_path / "results" / "static"
    for name in ("table1.md", "table1.csv", "table1.json", "table1.png"):
        assert (out / name).is_file(), name
    assert {(d["row"], d["test"]) for d in doc["cells"]} == {
        (r, t) for r in ("isolation", "random") for t in ("isolation", "clutter")
    }
    assert all(d["episodes"] == 3 for d in doc["cells"])
    assert all(d["paper"] == PAPER_TABLE1["bottle"][d["row"]][d["test"]] for d in doc["cells"])
    md = (out / "table1.md").read_text()
    assert "| trained clutter | not run | 0.78 | not run | 0.87 |" in md
    assert not doc["runs"]["bottle-isolation"]["reused"]
    # Each run's whole config is recorded, so rows trained under different preset values show it.
    assert TrainConfig.from_dict(doc["runs"]["bottle-isolation"]["config"]) == run_config(
        "bottle-isolation", "tiny", 0
    )
    # The machine that trained each run and evaluated each cell is recorded (pydesc.machine).
    here = machine_signature()
    assert doc["runs"]["bottle-isolation"]["trained_on"] == [here]
    assert all(d["evaluated_on"] == here for d in doc["cells"])
    assert doc["machine"] == describe_machine()
    again = reproduce_table1(**kwargs)
    assert again["runs"]["bottle-isolation"]["reused"]
    assert all(d["evaluated_on"] == here for d in again["cells"])  # read back with its machine
    for sidecar in out.rglob("*.machine"):  # as episodes evaluated before the machine was recorded
        sidecar.unlink()
    assert all(d["evaluated_on"] is None for d in reproduce_table1(**kwargs)["cells"])
    assert [d["rate"] for d in again["cells"]] == [d["rate"] for d in doc["cells"]]
    assert not any(d["read_back"] for d in doc["cells"])
    assert all(d["read_back"] for d in again["cells"])  # read back, not re-evaluated
    # ... keeping the wall-clock of the evaluation that made them, not the 0 s it took to read.
    assert all(d["eval_seconds"] > 0.0 for d in doc["cells"])
    assert [d["eval_seconds"] for d in again["cells"]] == pytest.approx(
        [d["eval_seconds"] for d in doc["cells"]], abs=1e-3
    )
    # Other weights in the run folder (a retrained run): its cells are evaluated afresh, the
    # baselines' are still read back.
    import torch

    from pydesc.learn.weights import load_weights, save_weights

    weights = tmp_path / "runs" / "bottle-isolation-s0" / "weights.pt"
    net, meta = load_weights(weights)
    with torch.no_grad():
        next(iter(net.parameters())).add_(0.01)
    save_weights(weights, net, meta)
    third = reproduce_table1(**kwargs)
    redone = {d["row"] for d in third["cells"] if not d["read_back"]}
    assert redone == {"isolation"}


def test_a_run_folder_with_another_config_is_refused(tmp_path):
    ensure_trained("bottle-isolation", "tiny", tmp_path, progress=False)
    with pytest.raises(ConfigError, match="another config"):
        ensure_trained("bottle-isolation", "tiny", tmp_path, progress=False, sgd_steps=7)


def test_reproduce_cli_tiny_table_and_bad_rows(tmp_path, capsys):
    args = [
        "reproduce",
        "table1",
        "--preset",
        "tiny",
        "--categories",
        "mug",
        "--rows",
        "random",
        "--episodes",
        "2",
        "--runs",
        str(tmp_path / "r"),
        "--out",
        str(tmp_path / "o"),
        "--no-progress",
    ]
    assert main(args) == 0
    assert "**mugs**" in capsys.readouterr().out
    assert json.loads((tmp_path / "o" / "static" / "table1.json").read_text())["cells"][0]["row"] == "random"
    assert main([*args[:7], "teapots", *args[8:]]) != 0
    assert "rows" in capsys.readouterr().err


def test_another_training_seed_never_writes_into_the_committed_table(tmp_path, monkeypatch, capsys):
    # The default results folders hold seed 0's committed results: --train-seed 1 adds -s1.
    monkeypatch.chdir(tmp_path)
    args = ["reproduce", "table1", "--preset", "tiny", "--categories", "mug", "--rows", "random"]
    args += ["--episodes", "2", "--runs", "r", "--no-progress", "--train-seed", "1"]
    assert main(args) == 0
    assert (tmp_path / "results" / "table1-s1" / "static" / "table1.json").is_file()
    assert not (tmp_path / "results" / "table1").exists()
    from pydesc.reproduce.training import seeded_results

    assert seeded_results("results/extensions", 0) == "results/extensions"
    assert seeded_results("results/extensions", 2) == "results/extensions-s2"


def test_regrasp_curves_and_extensions_write_their_files(tmp_path):
    from pydesc.reproduce import reproduce_curves, reproduce_extensions, reproduce_regrasp
    from pydesc.reproduce.extensions import UNSEEN_SEEDS

    common = dict(preset_name="tiny", runs_dir=tmp_path / "runs", progress=False)
    doc = reproduce_regrasp(episodes=2, out_dir=tmp_path / "regrasp", **common)
    assert doc["learned"]["episodes"] == 2 and doc["paper"] == 0.84
    by_used = doc["learned"]["by_temporary_places"]
    assert sum(n for n, _ in by_used.values()) == 2 and all(0 <= s <= n for n, s in by_used.values())
    assert "temporary places it used" in (tmp_path / "regrasp" / "regrasp.md").read_text()
    assert doc["trained_on"] == [machine_signature()] and doc["machine"] == describe_machine()
    assert (
        f"Evaluated on {machine_signature()}; trained on {machine_signature()}."
        in (tmp_path / "regrasp" / "regrasp.md").read_text()
    )
    for name in ("regrasp.md", "regrasp.json", "regrasp_curve.png"):
        assert (tmp_path / "regrasp" / name).is_file(), name
    curves = reproduce_curves(runs=["bottle-isolation"], seeds=[0, 1], out_dir=tmp_path / "curves", **common)
    probe = curves["curves"]["bottle-isolation"]["probe_success"]
    assert len(probe) == 2 and len(probe[0]) == 2  # 2 seeds × 2 rounds
    assert curves["curves"]["bottle-isolation"]["trained_on"] == [[machine_signature()]] * 2
    for name in ("learning_curves.png", "learning_curves.json", "learning_curves.csv", "learning_curves.md"):
        assert (tmp_path / "curves" / name).is_file(), name
    # keep_curves: a curve of a run not named now (here one written by an earlier call for a run
    # whose folder is gone) is carried over unchanged; without it, it is dropped.
    path = tmp_path / "curves" / "learning_curves.json"
    earlier = json.loads(path.read_text())
    old = {
        "seeds": [0],
        "train_seconds": [60.0],
        "epsilon": [1.0, 0.5],
        "probe_success": [[0.25, 0.75]],
        "train_success": [[0.0, 0.5]],
    }
    earlier["curves"]["mug-clutter"] = old
    path.write_text(json.dumps(earlier))
    kept = reproduce_curves(
        runs=["bottle-isolation"], seeds=[0], out_dir=tmp_path / "curves", keep_curves=True, **common
    )
    assert kept["curves"]["mug-clutter"] == old and kept["carried_over"] == ["mug-clutter"]
    assert list(kept["curves"]) == ["bottle-isolation", "mug-clutter"]  # by category, then row
    assert len(kept["curves"]["bottle-isolation"]["probe_success"]) == 1  # produced now, 1 seed
    assert (
        "| mug-clutter | 0 | 2 | 1.0 | 0.75 ± 0.00 (round 1) | 0.75 ± 0.00 | 0.50 |"
        in (tmp_path / "curves" / "learning_curves.md").read_text()
    )
    csv_runs = {
        line.split(",")[0]
        for line in (tmp_path / "curves" / "learning_curves.csv").read_text().splitlines()[1:]
    }
    assert csv_runs == {"bottle-isolation", "mug-clutter"}
    # The same through the command line (the tiny run is reused, not trained again).
    cli = [
        "reproduce",
        "curves",
        "--preset",
        "tiny",
        "--runs",
        str(tmp_path / "runs"),
        "--out",
        str(tmp_path / "curves"),
        "--seeds",
        "0",
        "--curve-runs",
        "bottle-isolation",
        "--keep-curves",
        "--no-progress",
    ]
    assert main(cli) == 0
    assert set(json.loads(path.read_text())["curves"]) == {"bottle-isolation", "mug-clutter"}
    before = path.read_text()
    with pytest.raises(ValueError, match="preset = 'tiny', this call has 'laptop'"):
        reproduce_curves(
            runs=["bottle-isolation"],
            seeds=[0],
            out_dir=tmp_path / "curves",
            keep_curves=True,
            **(common | {"preset_name": "laptop"}),
        )
    assert path.read_text() == before  # refused before training or writing anything
    # keep_curves also carries over a seed of a named run whose folder is gone (machine replaced):
    # seed 1 comes from the file, seed 0 from its folder, and nothing is trained again.
    both = dict(runs=["bottle-isolation"], seeds=[0, 1], out_dir=tmp_path / "curves", keep_curves=True)
    with_both = reproduce_curves(**both, **common)["curves"]["bottle-isolation"]
    seed1 = tmp_path / "runs" / "bottle-isolation-s1"
    seed1.rename(tmp_path / "gone")
    carried = reproduce_curves(**both, **common)
    assert carried["curves"]["bottle-isolation"] == with_both
    assert carried["carried_seeds"] == {"bottle-isolation": [1]} and not seed1.exists()
    assert "Carried over from an earlier call: mug-clutter, bottle-isolation seed 1." in (
        (tmp_path / "curves" / "learning_curves.md").read_text()
    )
    # A carried seed whose exploration schedule differs from the trained one's is refused.
    earlier = json.loads(path.read_text())
    earlier["curves"]["bottle-isolation"]["epsilon"] = [0.0, 0.0]
    path.write_text(json.dumps(earlier))
    with pytest.raises(ValueError, match="bottle-isolation seed 1: its exploration schedule differs"):
        reproduce_curves(**both, **common)
    (tmp_path / "gone").rename(seed1)
    fresh = reproduce_curves(runs=["bottle-isolation"], seeds=[0], out_dir=tmp_path / "curves", **common)
    assert list(fresh["curves"]) == ["bottle-isolation"] and fresh["carried_over"] == []
    ext = reproduce_extensions(
        unseen_runs=["bottle-isolation"], episodes=2, out_dir=tmp_path / "ext", **common
    )
    assert ext["channels"]["12"]["episodes"] == ext["channels"]["15"]["episodes"] == 2
    assert ext["unseen"]["bottle-isolation"]["unseen"]["episodes"] == 2
    md = (tmp_path / "ext" / "extensions.md").read_text()
    assert "15 channels" in md and f"{UNSEEN_SEEDS.start}" in md
    # The unseen-object episodes really drew objects of the unseen seeds.
    record = json.loads(
        (tmp_path / "ext" / "episodes" / "bottle-isolation-unseen" / "bottle-isolation.json").read_text()
    )
    assert all(oid.startswith("bottle-seed-") for r in record["records"] for oid in r["object_ids"])
    # The 12-channel cell is mug-isolation's test-pool cell: the unseen-object table reads it back
    # instead of playing the same scenes again.
    twelve = tmp_path / "ext" / "episodes" / "mug-isolation-test" / "mug-isolation.json"
    before = twelve.stat().st_mtime_ns
    # keep_cells: what this call does not produce (the channel comparison, the unseen row of
    # bottle-isolation) is carried over from the earlier file; the table keeps its order.
    written = json.loads((tmp_path / "ext" / "extensions.json").read_text())
    kept = reproduce_extensions(
        unseen_runs=["mug-isolation"],
        channels=False,
        episodes=2,
        out_dir=tmp_path / "ext",
        keep_cells=True,
        **common,
    )
    assert kept["channels"] == written["channels"]
    assert kept["carried_over"] == ["channels", "unseen bottle-isolation"]
    assert list(kept["unseen"]) == ["bottle-isolation", "mug-isolation"]
    assert kept["unseen"]["bottle-isolation"] == written["unseen"]["bottle-isolation"]
    assert kept["unseen"]["mug-isolation"]["trained_on"] == [machine_signature()]
    md = (tmp_path / "ext" / "extensions.md").read_text()
    assert "15 channels" in md and "| bottle-isolation |" in md and "| mug-isolation |" in md
    assert "Carried over from an earlier call: channels, unseen bottle-isolation." in md
    with pytest.raises(ValueError, match="episodes = 2"):
        reproduce_extensions(
            unseen_runs=[], channels=False, episodes=3, out_dir=tmp_path / "ext", keep_cells=True, **common
        )
    again = reproduce_extensions(
        unseen_runs=["mug-isolation"], channels=False, episodes=2, out_dir=tmp_path / "ext", **common
    )
    assert twelve.stat().st_mtime_ns == before
    assert again["unseen"]["mug-isolation"]["test"]["rate"] == ext["channels"]["12"]["rate"]
    assert "channels" not in again and list(again["unseen"]) == ["mug-isolation"]  # without keep_cells


def test_curves_table_gives_each_seeds_minutes_and_names_mixed_machines():
    from pydesc.reproduce.curves import curves_markdown

    def curve(minutes, machines):
        return {
            "seeds": [0, 1],
            "train_seconds": [60.0 * m for m in minutes],
            "trained_on": machines,
            "epsilon": [1.0, 0.5],
            "probe_success": [[0.5, 1.0], [0.5, 0.5]],
            "train_success": [[0.0, 0.5], [0.0, 1.0]],
        }

    document = {
        "preset": "laptop",
        "curves": {
            "bottle-isolation": curve([12.5, 13.0], [["fast"], ["fast"]]),
            "mug-clutter": curve([69.3, 17.2], [[], ["fast"]]),
        },
    }
    md = curves_markdown(document)
    # Seed times stay apart (a mean of 69.3 and 17.2 would hide that one seed ran 4x slower).
    assert "| mug-clutter | 0, 1 | 2 | 69.3, 17.2 | 0.75 ± 0.25 (round 1) | 0.75 ± 0.25 | 0.75 |" in md
    assert "| bottle-isolation | 0, 1 | 2 | 12.5, 13.0 |" in md
    assert (
        "Seeds of one run trained on different machines: "
        "mug-clutter seed 0 on unknown machine, seed 1 on fast." in md
    )
    assert "bottle-isolation seed" not in md


def test_table1_keep_cells_carries_over_the_rows_not_produced_now(tmp_path):
    kwargs = dict(
        categories=["bottle"],
        preset_name="tiny",
        episodes=3,
        runs_dir=tmp_path / "runs",
        out_dir=tmp_path / "results",
        progress=False,
    )
    first = reproduce_table1(rows=["random"], **kwargs)
    # Another day: the random row's cells are in table1.json, only the shape primitives are run.
    plain = reproduce_table1(rows=["shape-primitives"], **kwargs)
    assert {d["row"] for d in plain["cells"]} == {"shape-primitives"}  # without keep_cells: replaced
    reproduce_table1(rows=["random"], **kwargs)
    kept = reproduce_table1(rows=["shape-primitives"], keep_cells=True, **kwargs)
    assert [(d["row"], d["test"]) for d in kept["cells"]] == [
        ("shape-primitives", "isolation"),
        ("shape-primitives", "clutter"),
        ("random", "isolation"),
        ("random", "clutter"),
    ]  # table order

    def outcome(d: dict) -> dict:  # the third call read the random cells back (their seconds to 1 ms)
        return {k: v for k, v in d.items() if k != "read_back"} | {
            "eval_seconds": round(d["eval_seconds"], 3)
        }

    assert [outcome(d) for d in kept["cells"] if d["row"] == "random"] == [outcome(d) for d in first["cells"]]
    assert kept["carried_over"] == ["bottle random / isolation", "bottle random / clutter"]
    md = (tmp_path / "results" / "static" / "table1.md").read_text()
    assert "| random |" in md and "| shape-primitives |" in md
    # Cells carried over from a table written before a field existed (here `evaluated_on`, as
    # in tables made before 2026-12-21) sit in the CSV beside new cells that have it.
    table = tmp_path / "results" / "static" / "table1.json"
    old = json.loads(table.read_text())
    for d in old["cells"]:
        del d["evaluated_on"]
    table.write_text(json.dumps(old))
    mixed = reproduce_table1(rows=["random"], keep_cells=True, **kwargs)
    assert mixed["cells"][0]["row"] == "shape-primitives" and "evaluated_on" not in mixed["cells"][0]
    with (tmp_path / "results" / "static" / "table1.csv").open(newline="") as f:
        csv_rows = list(csv.DictReader(f))
    assert [(d["row"], d["evaluated_on"]) for d in csv_rows] == [
        ("shape-primitives", ""),
        ("shape-primitives", ""),
        ("random", machine_signature()),
        ("random", machine_signature()),
    ]
    # A table made with other settings is not mixed in.
    with pytest.raises(ValueError, match="episodes = 3"):
        reproduce_table1(rows=["random"], keep_cells=True, **(kwargs | {"episodes": 4}))
    (tmp_path / "results" / "static" / "table1.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        reproduce_table1(rows=["random"], keep_cells=True, **kwargs)


def test_result_files_record_run_folders_relative_to_the_working_directory(tmp_path, monkeypatch):
    from pydesc.reproduce.cells import shown_path

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "runs" / "reproduce" / "mug-isolation-s0"
    assert shown_path(run) == "runs/reproduce/mug-isolation-s0"
    assert shown_path("runs/x") == "runs/x"
    outside = tmp_path.parent / "elsewhere"
    assert shown_path(outside) == str(outside)


def test_regrasp_with_the_lv_descriptor_trains_and_tests_on_lv_descriptors(tmp_path):
    from pydesc.reproduce import reproduce_regrasp

    common = dict(preset_name="tiny", runs_dir=tmp_path / "runs", progress=False)
    doc = reproduce_regrasp(episodes=2, out_dir=tmp_path / "regrasp-lv", run_name="mug-regrasp-lv", **common)
    assert doc["run"] == "mug-regrasp-lv" and doc["descriptor_volume"] == "large"
    assert (
        json.loads((tmp_path / "runs" / "mug-regrasp-lv-s0" / "config.json").read_text())["descriptor_volume"]
        == "large"
    )
    record = json.loads((tmp_path / "regrasp-lv" / "episodes" / "trained-regrasp.json").read_text())
    assert "volume='large'" in record["env_overrides"]["descriptor"]  # the env rendered LV descriptors
    assert "large descriptor volume" in (tmp_path / "regrasp-lv" / "regrasp.md").read_text()
    with pytest.raises(ValueError, match="not a multi-step mug run"):
        reproduce_regrasp(run_name="mug-isolation-lv", **common)


def test_regrasp_with_more_rounds_trains_into_its_own_folder(tmp_path, capsys):
    from pydesc.cli import main
    from pydesc.reproduce.training import run_config

    rounds = run_config("mug-regrasp", "tiny").rounds + 1
    runs, out = tmp_path / "runs", tmp_path / "out"
    args = ["reproduce", "regrasp", "--preset", "tiny", "--runs", str(runs), "--out", str(out)]
    args += ["--episodes", "2", "--no-progress", "--rounds"]
    assert main([*args, str(rounds)]) == 0
    run_dir = runs / f"mug-regrasp-r{rounds}-s0"
    assert json.loads((run_dir / "config.json").read_text())["rounds"] == rounds
    assert len((run_dir / "metrics.jsonl").read_text().splitlines()) == rounds
    assert not (runs / "mug-regrasp-s0").exists()  # the standard run's folder is left alone
    document = json.loads((out / "regrasp.json").read_text())
    assert document["rounds"] == rounds
    assert document["config"] == json.loads((run_dir / "config.json").read_text())
    assert f"{rounds} training rounds" in (out / "regrasp.md").read_text()
    capsys.readouterr()
    assert main([*args, "0"]) != 0
    assert "rounds" in capsys.readouterr().err


def test_a_cell_counts_temporary_places_per_episode():
    from pydesc.reproduce.cells import Cell

    records = [
        {"temporary_places": t, "success": s} for t, s in ((0, True), (1, False), (2, True), (1, True))
    ]
    summary = {"successes": 3, "episodes": 4, "rate": 0.75, "interval_95": [0.3, 0.95]}
    cell = Cell.from_result_dict({"policy": "p", "env_id": "e", "summary": summary, "records": records})
    assert cell.by_temporary_places == {"0": [1, 1], "1": [2, 1], "2": [1, 1]}
    assert cell.mean_temporary_places == 1.0
    d = cell.to_dict()
    assert d["mean_temporary_places"] == 1.0 and d["by_temporary_places"] == cell.by_temporary_places
    two_step = Cell.from_result_dict({"policy": "p", "env_id": "e", "summary": summary})
    assert two_step.mean_temporary_places == 0.0
