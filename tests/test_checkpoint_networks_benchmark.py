"""Smoke test of ``benchmarks/checkpoint_networks.py``: a finished tiny run's last and best-probe
networks are both played on the same test episodes and summarised (multi-step: outcomes; two-step:
a cell per network)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from pydesc.learn.config import preset
from pydesc.learn.runs import round_networks
from pydesc.learn.sarsa import Trainer
from pydesc.learn.weights import load_weights
from tests.scripts import load_benchmark


def _finished_tiny_run(run: Path, env_id: str, category: str, rounds: int = 1) -> Path:
    """Tiny best-probe rounds (one: the checkpoint's last and best network are the same one)."""
    cfg = preset(
        "tiny",
        env_id,
        rounds=rounds,
        export="best-probe",
        scenes_per_round=1,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        env={"category": category, "n_samples": 30},
    )
    Trainer(cfg, run, progress=False).train()
    return run


def test_the_last_and_the_best_network_of_a_run_play_the_same_episodes(tmp_path):
    bench = load_benchmark("checkpoint_networks")
    with pytest.raises(SystemExit, match="no checkpoint|config.json"):
        bench.compare(tmp_path / "nothing", 1, 0, progress=False)
    run = _finished_tiny_run(tmp_path / "run", "multi-step-isolation", "mug")
    result = bench.compare(run, 1, 0, progress=False)
    assert list(result) == ["last round 0", "best round 0"]
    for summary in result.values():
        assert summary["episodes"] == 1 and 0 <= summary["successes"] <= 1
        assert sum(summary["outcomes"].values()) == 1
    # Same network, same episode: the same summary.
    assert result["last round 0"] == result["best round 0"]


def test_a_run_is_played_with_the_candidate_budget_of_its_reproduce_cell(tmp_path):
    """The tiny run trains with 30 samples per sensing; the benchmark tests it with the
    scenario's (the paper's) count, as ``pydesc reproduce`` does, not with the training 30."""
    bench = load_benchmark("checkpoint_networks")
    run = tmp_path / "run"
    run.mkdir()
    cfg = preset("tiny", "multi-step-isolation", env={"category": "mug", "n_samples": 30})
    (run / "config.json").write_text(json.dumps(cfg.to_dict()))
    env_id, overrides = bench.env_overrides(run)
    assert env_id == "multi-step-isolation"
    assert "n_samples" not in overrides
    assert (overrides["split"], overrides["place_mode"], overrides["category"]) == ("test", "static", "mug")


def test_a_two_step_run_gets_a_cell_per_network_on_the_same_scenes(tmp_path):
    bench = load_benchmark("checkpoint_networks")
    run = _finished_tiny_run(tmp_path / "run", "two-step-isolation", "bottle")
    result = bench.compare(run, 2, 0, progress=False)
    assert list(result) == ["last round 0", "best round 0"]
    for cell in result.values():
        assert cell["episodes"] == 2 and 0 <= cell["successes"] <= 2
        assert cell["successes"] + sum(cell["failures"].values()) == 2
        low, high = cell["interval"]
        assert 0.0 <= low <= cell["rate"] <= high <= 1.0
    # One network in both slots, the same scenes: the same cell.
    assert result["last round 0"] == result["best round 0"]


def test_the_kept_round_networks_of_a_run_each_get_a_cell_beside_their_probe(tmp_path, capsys):
    bench = load_benchmark("checkpoint_networks")
    run = _finished_tiny_run(tmp_path / "run", "two-step-isolation", "bottle", rounds=2)
    written = tmp_path / "rounds.json"
    argv = [str(run), "--rounds", "all", "--average", "0,1", "--episodes", "2", "--no-progress"]
    result = bench.main([*argv, "--json", str(written)])
    assert json.loads(written.read_text()) == result
    assert list(result) == ["round 0", "round 1", "average of rounds 0,1"]
    for cell in result.values():
        assert cell["episodes"] == 2 and cell["successes"] + sum(cell["failures"].values()) == 2
    table = capsys.readouterr().out
    assert "| round 0 |" in table and "| round 1 |" in table and "| average of rounds 0,1 | - |" in table
    assert "best-probe rule (over these rounds) picks round" in table
    # The averaged network's weights are the rounds' mean; one round's mean is that round's
    # network, so it plays the same cell.
    first, second = (load_weights(path)[0].state_dict() for path in round_networks(run).values())
    mean = bench.averaged_policy(run, [0, 1]).scorer.net.state_dict()
    assert any(not torch.equal(first[k], second[k]) for k in first)
    assert all(torch.allclose(mean[k], (first[k] + second[k]) / 2) for k in first)
    alone = bench.compare(run, 2, 0, progress=False, rounds=[1], average=[1])
    assert list(alone) == ["round 1", "average of rounds 1"]
    assert alone["round 1"] == alone["average of rounds 1"]
    # --rounds none: the averaged network alone (a mean-of-last export), the same cell.
    only = bench.main([str(run), "--rounds", "none", "--average", "1", "--episodes", "2", "--no-progress"])
    assert only == {"average of rounds 1": alone["average of rounds 1"]}
    with pytest.raises(SystemExit, match="--rounds none needs --average"):
        bench.compare(run, 1, 0, progress=False, rounds=bench.parse_rounds("none"))
    # Table 1's cross cell: the isolation run's round network tested in clutter.
    cross = bench.compare(run, 1, 0, progress=False, rounds=[1], test_env="two-step-clutter")
    assert cross["round 1"]["episodes"] == 1
    with pytest.raises(SystemExit, match="only a two-step run"):
        bench.compare(run, 1, 0, progress=False, rounds=[1], test_env="multi-step-isolation")
    with pytest.raises(SystemExit, match=r"no network kept for round\(s\) \[5\]"):
        bench.compare(run, 1, 0, progress=False, rounds=[5])
    with pytest.raises(SystemExit, match="expected 'all', 'none' or round numbers"):
        bench.parse_rounds("last")
    with pytest.raises(SystemExit, match="--average: expected round numbers"):
        bench.parse_round_list("all", "--average")
