"""Smoke test of the learning micro-benchmarks (benchmarks/bench_learn.py): every variant runs and
reports a rate; the timings themselves are for BENCHMARKS.md, not for tests."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_learn.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_learn", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(("fused", "distinct"), [(False, False), (True, True)])
def test_multi_step_sgd_variants_run(bench, fused, distinct):
    assert bench.multi_step_sgd_rate(fused, distinct, steps=1) > 0


def test_two_step_sgd_rate_runs(bench):
    import torch

    assert bench.sgd_rate("adam", True, False, torch.get_num_threads(), steps=1) > 0


def test_regrasp_feasibility_runs_on_one_small_scene(capsys):
    spec = importlib.util.spec_from_file_location("feasibility", BENCH.parent / "regrasp_feasibility.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--scenes", "1", "--samples", "15", "--checks", "paper,strict"])
    out = capsys.readouterr().out
    assert out.count("| 100 |") == 2 and out.count("holding grasps have a good final place") == 2
    assert "**paper checks**" in out and "**strict checks**" in out
    with pytest.raises(SystemExit):
        module.main(["--checks", "lenient"])


def test_time_to_result_runs_with_a_tiny_budget(capsys, tmp_path, monkeypatch):
    # The LV run: the evaluation must render the descriptors the run was trained with.
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path / "cache"))
    spec = importlib.util.spec_from_file_location("ttr", BENCH.parent / "time_to_result.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argv = ["--run", "bottle-isolation-lv", "--preset", "tiny", "--episodes", "2"]
    argv += ["--runs", str(tmp_path / "runs")]
    rate = module.main([*argv, "--keep-cache"])
    out = capsys.readouterr().out
    assert 0.0 <= rate <= 1.0 and "training (bottle-isolation-lv, tiny)" in out and "target" in out
    assert (tmp_path / "runs" / "bottle-isolation-lv-s0" / "weights.pt").is_file()
    with pytest.raises(SystemExit):
        module.main(["--run", "mug-regrasp"])


def test_network_health_reports_both_networks_of_a_run(capsys, tmp_path):
    from pydesc.learn.config import preset
    from pydesc.learn.sarsa import Trainer

    config = preset(
        "tiny",
        rounds=1,
        scenes_per_round=1,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        export="best-probe",
        env={"category": "bottle", "n_samples": 30},
    )
    Trainer(config, tmp_path / "run", progress=False).train()
    spec = importlib.util.spec_from_file_location("health", BENCH.parent / "network_health.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rows = module.main([str(tmp_path / "run")])
    assert [r["network"] for r in rows] == ["latest", "best probe"] and rows[0]["round"] == 0
    # One round: the best-probed network is the latest, measured on the same sample.
    assert rows[0]["dead_units"] == rows[1]["dead_units"]
    assert "| run | latest | 0 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        module.main([str(tmp_path)])  # not a run folder
