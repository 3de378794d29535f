"""Smoke test of the learning micro-benchmarks (benchmarks/bench_learn.py): every variant runs and
reports a rate; the timings themselves are for BENCHMARKS.md, not for tests."""

from __future__ import annotations

import json

import pytest

from tests.scripts import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_learn")


@pytest.mark.parametrize(("fused", "distinct"), [(False, False), (True, True)])
def test_multi_step_sgd_variants_run(bench, fused, distinct):
    assert bench.multi_step_sgd_rate(fused, distinct, steps=1) > 0


def test_two_step_sgd_rate_runs(bench):
    import torch

    assert bench.sgd_rate("adam", True, False, torch.get_num_threads(), steps=1) > 0


def test_regrasp_feasibility_runs_on_one_small_scene(capsys):
    module = load_benchmark("regrasp_feasibility")
    module.main(["--scenes", "1", "--samples", "15", "--checks", "paper,strict"])
    out = capsys.readouterr().out
    assert out.count("| 100 |") == 2 and out.count("holding grasps have a good final place") == 2
    assert "**paper checks**" in out and "**strict checks**" in out
    with pytest.raises(SystemExit):
        module.main(["--checks", "lenient"])


def test_time_to_result_runs_with_a_tiny_budget(capsys, tmp_path, monkeypatch):
    # The LV run: the evaluation must render the descriptors the run was trained with.
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path / "cache"))
    module = load_benchmark("time_to_result")
    argv = ["--run", "bottle-isolation-lv", "--preset", "tiny", "--episodes", "2"]
    argv += ["--runs", str(tmp_path / "runs")]
    rate = module.main([*argv, "--keep-cache"])
    out = capsys.readouterr().out
    assert 0.0 <= rate <= 1.0 and "training (bottle-isolation-lv, tiny)" in out and "target" in out
    assert (tmp_path / "runs" / "bottle-isolation-lv-s0" / "weights.pt").is_file()
    with pytest.raises(SystemExit):
        module.main(["--run", "mug-regrasp"])


def test_network_health_reports_both_networks_of_a_run(capsys, tmp_path):
    from pydesc.learn.sarsa import Trainer
    from tests.one_scene import one_scene_config

    config = one_scene_config(rounds=1, sgd_steps=2, export="best-probe")
    Trainer(config, tmp_path / "run", progress=False).train()
    module = load_benchmark("network_health")
    rows = module.main([str(tmp_path / "run")])
    assert [r["network"] for r in rows] == ["latest", "best probe"] and rows[0]["round"] == 0
    # One round: the best-probed network is the latest, measured on the same sample.
    assert rows[0]["dead_units"] == rows[1]["dead_units"]
    assert "| run | latest | 0 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        module.main([str(tmp_path)])  # not a run folder


def test_round_start_adam_replays_the_next_round_with_and_without_carried_moments(capsys, tmp_path):
    from pydesc.learn.sarsa import Trainer
    from tests.one_scene import one_scene_config

    config = one_scene_config(rounds=2, sgd_steps=3)
    Trainer(config, tmp_path / "run", progress=False).train(stop_after_rounds=1)
    straight = Trainer(config, tmp_path / "straight", progress=False)
    straight.train()
    module = load_benchmark("round_start_adam")
    rows = module.main([str(tmp_path / "run"), "--work", str(tmp_path / "work"), "--no-progress"])
    carried, fresh = rows
    assert carried["round"] == fresh["round"] == 1
    # "Moments carried over" is round 1 exactly as an uninterrupted run plays it ...
    assert carried["loss_first"] == straight.metrics[1]["loss_first"]
    assert carried["network_health"] == straight.metrics[1]["network_health"]
    # ... and fresh moments change only the SGD: other weights after the round.
    assert fresh["network_health"] != carried["network_health"]
    assert "| fresh Adam moments | 1 |" in capsys.readouterr().out
    assert (tmp_path / "run" / "metrics.jsonl").read_text().count("\n") == 1  # the source is only read
    with pytest.raises(SystemExit):
        module.main([str(tmp_path), "--work", str(tmp_path / "w2")])  # no checkpoint there


def test_regrasp_choices_reads_final_heights_and_faces(tmp_path, capsys):
    module = load_benchmark("regrasp_choices")

    def record(actions, kinds, success, outcome, face, temporary=0):
        return {
            "actions": actions,
            "action_kinds": kinds,
            "n_places": 48,
            "success": success,
            "outcome": outcome,
            "resting_face": face,
            "temporary_places": temporary,
        }

    records = [
        record([3, 37], ["grasp", "final place"], True, "ok", "upright"),  # slot 37 - 32 = 5: 10 cm
        record([3, 32], ["grasp", "final place"], False, "missed box", "upright"),  # slot 0: 5 cm
        record(
            [1, 4, 2, 47], ["grasp", "temporary place", "grasp", "final place"], True, "ok", "upside_down", 1
        ),  # slot 15: 20 cm
        record([1, 4], ["grasp", "temporary place"], False, "bad temporary place", "upside_down"),
    ]
    path = tmp_path / "trained-regrasp.json"
    path.write_text(json.dumps({"records": records}))
    (c,) = module.main([str(path)])
    assert c["final_height_cm"] == {5: [1, 0], 10: [1, 1], 20: [1, 1]}
    assert c["by_face"] == {"upright": [2, 1], "upside_down": [2, 1]}
    assert c["temporary_places"] == {0: 3, 1: 1} and c["outcomes"]["bad temporary place"] == 1
    assert "10 → 1, 1" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        module.main([str(tmp_path / "missing.json")])
