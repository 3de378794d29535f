"""Smoke test of ``benchmarks/checkpoint_networks.py``: a finished tiny multi-step run's last and
best-probe networks are both played on the same test episodes and summarised."""

from __future__ import annotations

import pytest

from pydesc.learn.config import preset
from pydesc.learn.sarsa import Trainer
from tests.scripts import load_benchmark


def test_the_last_and_the_best_network_of_a_run_play_the_same_episodes(tmp_path):
    bench = load_benchmark("checkpoint_networks")
    with pytest.raises(SystemExit, match="no checkpoint|config.json"):
        bench.compare(tmp_path / "nothing", 1, 0, progress=False)
    cfg = preset(
        "tiny",
        "multi-step-isolation",
        rounds=1,
        export="best-probe",
        scenes_per_round=1,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        env={"category": "mug", "n_samples": 30},
    )
    run = tmp_path / "run"
    Trainer(cfg, run, progress=False).train()
    result = bench.compare(run, 1, 0, progress=False)
    assert list(result) == ["last round 0", "best round 0"]
    for summary in result.values():
        assert summary["episodes"] == 1 and 0 <= summary["successes"] <= 1
        assert sum(summary["outcomes"].values()) == 1
    # Same network, same episode: the same summary.
    assert result["last round 0"] == result["best round 0"]


def test_a_two_step_run_gets_a_cell_per_network_on_the_same_scenes(tmp_path):
    bench = load_benchmark("checkpoint_networks")
    cfg = preset(
        "tiny",
        "two-step-isolation",
        rounds=1,
        export="best-probe",
        scenes_per_round=1,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        env={"category": "bottle", "n_samples": 30},
    )
    run = tmp_path / "run"
    Trainer(cfg, run, progress=False).train()
    result = bench.compare(run, 2, 0, progress=False)
    assert list(result) == ["last round 0", "best round 0"]
    for cell in result.values():
        assert cell["episodes"] == 2 and 0 <= cell["successes"] <= 2
        assert cell["successes"] + sum(cell["failures"].values()) == 2
        low, high = cell["interval"]
        assert 0.0 <= low <= cell["rate"] <= high <= 1.0
    # One network in both slots, the same scenes: the same cell.
    assert result["last round 0"] == result["best round 0"]
