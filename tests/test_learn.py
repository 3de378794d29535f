"""Q-networks, replay, ε schedule, labelling, rollouts and resumable runs (issue 5)."""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from pydesc.learn.config import ConfigError, TrainConfig, preset
from pydesc.learn.episodes import UnitSpec
from pydesc.learn.networks import (
    PAPER_MULTI_STEP_ACTION_DIM,
    PAPER_MULTI_STEP_STATE_DIM,
    PAPER_TWO_STEP_VECTOR_DIM,
    ImageBranch,
    MultiStepQNet,
    TwoStepQNet,
    count_parameters,
)
from pydesc.learn.replay import ReplayMemory
from pydesc.learn.rollouts import LocalRollouts
from pydesc.learn.sarsa import CheckpointError, RunError, Trainer, build_network, unit_seed
from tests.one_scene import ONE_SCENE, one_scene_config

# The smallest budget that still exercises every stage: 2 rounds of 2 scenes × 3 episodes.
MICRO = dict(
    rounds=2, scenes_per_round=2, episodes_per_scene=3, sgd_steps=4, probe_episodes=1, replay_size=500
)


def _branch_parameters(channels: int) -> int:
    # DESIGN.md §6: conv 20@5×5 → pool 2 → conv 50@5×5 → pool 2 → FC 500 → FC 100 on 60×60.
    conv1 = channels * 5 * 5 * 20 + 20
    conv2 = 20 * 5 * 5 * 50 + 50
    fc1 = 50 * 12 * 12 * 500 + 500
    fc2 = 500 * 100 + 100
    return conv1 + conv2 + fc1 + fc2


def _head_parameters(inputs: int) -> int:
    return inputs * 60 + 60 + 60 * 60 + 60 + 60 + 1


@pytest.mark.parametrize("channels", [12, 15])
def test_network_parameter_counts_match_the_design(channels):
    for dim in (PAPER_TWO_STEP_VECTOR_DIM, 44):
        net = TwoStepQNet(channels, dim)
        assert count_parameters(net) == _branch_parameters(channels) + _head_parameters(100 + dim)
    for sd, ad in ((PAPER_MULTI_STEP_STATE_DIM, PAPER_MULTI_STEP_ACTION_DIM), (53, 51)):
        net = MultiStepQNet(channels, sd, ad)
        assert count_parameters(net) == 2 * _branch_parameters(channels) + _head_parameters(200 + sd + ad)


def test_network_shapes_and_uint8_scaling():
    net = TwoStepQNet(12, 44).eval()
    images = torch.randint(0, 256, (5, 12, 60, 60), dtype=torch.uint8)
    vectors = torch.zeros(5, 44)
    with torch.no_grad():
        q = net(images, vectors)
        assert q.shape == (5,)
        assert torch.allclose(q, net(images.float() / 255.0, vectors), atol=1e-5)
        assert net.image_features(images).shape == (5, 100)
    with pytest.raises(ValueError, match="expected shape"):
        net(torch.zeros(2, 15, 60, 60), torch.zeros(2, 44))
    with pytest.raises(ValueError, match="vector batch"):
        net(images, torch.zeros(5, 43))
    multi = MultiStepQNet(12, 53, 51).eval()
    with torch.no_grad():
        assert multi(images, torch.zeros(5, 53), images, torch.zeros(5, 51)).shape == (5,)
    # The two branches are not shared.
    assert multi.state_image.conv1.weight.data_ptr() != multi.action_image.conv1.weight.data_ptr()


@pytest.mark.parametrize("kind", ["two-step", "multi-step"])
def test_network_health_finds_a_dead_head_layer(kind):
    """A head whose first layer is pushed below zero for every input (what the collapsed
    15-channel run's network looked like) is reported as 100 % dead with a constant output; a
    freshly initialised network is not."""
    from pydesc.learn.health import network_health

    torch.manual_seed(0)
    images = torch.rand(16, 12, 60, 60)
    if kind == "two-step":
        net = TwoStepQNet(12, 44).eval()
        vectors = torch.eye(44)[torch.arange(16) % 44]

        def forward():
            return net(images, vectors)
    else:
        net = MultiStepQNet(12).eval()
        s_vec, a_vec = torch.rand(16, 53), torch.rand(16, 51)

        def forward():
            return net(images, s_vec, images.flip(0), a_vec)

    fresh = network_health(net, forward)
    assert set(fresh["dead_units"]) == {"q.1", "q.3"}
    assert fresh["dead_units"]["q.1"] < 1.0 and fresh["q_std"] > 0
    assert all(v > 0 for v in fresh["feature_rms"].values())
    assert all(v > 0 for v in fresh["feature_spread"].values())
    with torch.no_grad():
        net.q[0].bias.fill_(-1e4)
    dead = network_health(net, forward)
    assert dead["dead_units"]["q.1"] == 1.0 and dead["q_std"] < 1e-6  # constant up to rounding
    assert dead["feature_rms"] == fresh["feature_rms"]  # the image branches are untouched
    assert set(fresh["dead_image_units"]) == set(fresh["feature_rms"])  # one per image branch
    assert all(v < 1.0 for v in fresh["dead_image_units"].values())
    with torch.no_grad():  # the mug clutter-LV collapse: the image branch's FC layer dies
        for branch in (m for m in net.modules() if isinstance(m, ImageBranch)):
            branch.fc1.bias.fill_(-1e4)
    blind = network_health(net, forward)
    assert all(v == 1.0 for v in blind["dead_image_units"].values())
    assert all(v < 1e-6 for v in blind["feature_spread"].values())  # every image looks the same
    # The hooks are gone: a later pass records nothing and changes nothing.
    assert not any(m._forward_hooks for m in net.modules())


def test_training_warns_when_the_head_dies(tmp_path):
    """The collapse the health metric was made for: a dead first head layer at the end of a
    round's SGD is named in a warning (and in metrics.jsonl)."""
    cfg = one_scene_config(rounds=1, sgd_steps=1)
    trainer = Trainer(cfg, tmp_path / "dead", progress=False)
    with torch.no_grad():  # no gradient reaches a dead layer, so SGD cannot revive it
        trainer.net.q[0].bias.fill_(-1e4)
    with pytest.warns(RuntimeWarning, match="round 0: a layer of the Q-head is dead"):
        trainer.train()
    assert trainer.metrics[0]["network_health"]["dead_units"]["q.1"] == 1.0


def test_training_warns_when_the_image_branch_dies(tmp_path):
    """The mug clutter-LV collapse: a dead image-branch FC layer (every descriptor gives the
    same features) is named in a warning and in metrics.jsonl."""
    cfg = one_scene_config(rounds=1, sgd_steps=1)
    trainer = Trainer(cfg, tmp_path / "blind", progress=False)
    with torch.no_grad():  # no gradient passes a dead ReLU, so SGD cannot revive the layer
        trainer.net.image.fc1.bias.fill_(-1e4)
    with pytest.warns(RuntimeWarning, match="round 0: an image branch is dead"):
        trainer.train()
    assert trainer.metrics[0]["network_health"]["dead_image_units"]["image"] == 1.0
    assert trainer.metrics[0]["network_health"]["feature_spread"]["image"] < 1e-6


def test_a_fresh_optimizer_each_round_changes_only_later_rounds_sgd_and_resumes_exactly(tmp_path):
    cfg = one_scene_config(rounds=2, sgd_steps=3)
    carried = Trainer(cfg, tmp_path / "carried", progress=False)
    carried.train()
    fresh_cfg = cfg.replace(fresh_optimizer_each_round=True)
    fresh = Trainer(fresh_cfg, tmp_path / "fresh", progress=False)
    fresh.train()
    # Round 0 starts from a fresh optimizer either way; round 1 is where the moments differ.
    assert fresh.metrics[0]["network_health"] == carried.metrics[0]["network_health"]
    assert fresh.metrics[0]["loss_last"] == carried.metrics[0]["loss_last"]
    assert fresh.metrics[1]["network_health"] != carried.metrics[1]["network_health"]
    # Stopped after round 0 and resumed, it plays round 1 exactly as the uninterrupted run.
    part = Trainer(fresh_cfg, tmp_path / "part", progress=False)
    part.train(stop_after_rounds=1)
    resumed = Trainer(fresh_cfg, tmp_path / "part", resume=True, progress=False)
    resumed.train()
    assert resumed.metrics[1]["network_health"] == fresh.metrics[1]["network_health"]
    assert resumed.metrics[1]["loss_last"] == fresh.metrics[1]["loss_last"]
    with pytest.raises(ConfigError, match="fresh_optimizer_each_round"):
        preset("tiny", fresh_optimizer_each_round="yes")


def test_the_adam_presets_that_reset_lr_each_round_start_it_with_fresh_moments():
    """Carried-over Adam moments broke the laptop mug clutter-LV run (two seeds) and a 2-round
    smoke budget at the start of round 1; the paper preset's SGD keeps Caffe's carried momentum."""
    for env_id in ("two-step-isolation", "two-step-clutter", "multi-step-isolation"):
        assert preset("laptop", env_id).fresh_optimizer_each_round
    assert preset("demo").fresh_optimizer_each_round
    assert not preset("paper").fresh_optimizer_each_round
    assert not preset("paper", "multi-step-isolation").fresh_optimizer_each_round


def test_a_run_is_tested_without_its_training_only_env_settings():
    """The multi-step laptop preset samples 100 candidates per sensing to train faster; its
    network is tested with the paper's 200 (2026-12-25: a benchmark that tested with the training
    100 scored one regrasp network 254 / 300 against its cell's 268 on the same scenes). The
    settings that define the task — category, sensor aim, place checks — stay."""
    multi = preset("laptop", "multi-step-isolation")
    assert multi.env["n_samples"] == 100
    test = multi.test_env()
    assert "n_samples" not in test and test["split"] == "test"
    assert test["category"] == multi.env["category"]
    assert all(test[k] == multi.env[k] for k in ("temporary_upright", "static_box_walls") if k in multi.env)
    aimed = preset(
        "laptop",
        "two-step-isolation",
        env={"category": "bottle", "camera_target_z": 0.08, "shaped_reward": True, "n_samples": 50},
    )
    assert aimed.test_env() == {"category": "bottle", "camera_target_z": 0.08, "split": "test"}
    assert aimed.env["n_samples"] == 50  # the run's own config is untouched


def test_epsilon_schedule_of_the_paper_presets():
    two = preset("paper")
    assert [two.epsilon(r) for r in (0, 1, 2)] == [1.0, 0.95, 0.9]
    assert two.epsilon(18) == pytest.approx(0.10)
    assert two.epsilon(40) == pytest.approx(0.10)
    assert all(two.epsilon(r) == 0.0 for r in range(65, 70))
    assert two.epsilon(64) == pytest.approx(0.10)
    multi = preset("paper", "multi-step-isolation")
    assert (multi.rounds, multi.gamma, multi.replay_size) == (150, 0.98, 50_000)
    assert multi.epsilon(19) == pytest.approx(0.05) and multi.epsilon(100) == pytest.approx(0.05)
    assert multi.epsilon(145) == 0.0 and multi.epsilon(144) == pytest.approx(0.05)
    assert (two.sgd_steps, two.batch_size, two.lr, two.momentum, two.weight_decay) == (
        5000,
        32,
        2.5e-4,
        0.9,
        5e-4,
    )
    assert (two.scenes_per_round, two.episodes_per_scene, two.replay_size) == (50, 20, 25_000)


def test_config_rejects_unknown_keys_and_impossible_values(tmp_path):
    with pytest.raises(ConfigError, match="unknown keys"):
        TrainConfig.from_dict({"rounds": 3, "learning_rate": 0.1})
    with pytest.raises(ConfigError, match="`rounds`"):
        TrainConfig(rounds=0)
    with pytest.raises(ConfigError, match="`lr`"):
        TrainConfig(lr=float("nan"))
    with pytest.raises(ConfigError, match="`env`"):
        TrainConfig(env={"categroy": "mug"})
    for key in ("max_actions", "temporary_upright", "static_box_walls"):
        with pytest.raises(ConfigError, match=f"env.{key}.*multi-step"):
            TrainConfig(env={key: 3})  # a two-step run
    for bad in (float("nan"), 0.9, "high"):  # stopped before a worker would build the env
        with pytest.raises(ConfigError, match="invalid config `env.camera_target_z`"):
            TrainConfig(env={"camera_target_z": bad})
    with pytest.raises(ConfigError, match="eps_min"):
        TrainConfig(eps_min=0.9, eps_start=0.5)
    with pytest.raises(ConfigError, match="`device`"):
        TrainConfig(device="tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="no CUDA GPU"):
            Trainer(TrainConfig(device="cuda"), tmp_path / "gpu", progress=False)
    bad = tmp_path / "c.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        TrainConfig.load(bad)
    cfg = preset("fast", object_seeds=(10, 5))
    assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_replay_keeps_exactly_the_newest_transitions_and_frees_their_images():
    mem = ReplayMemory(10, 1, 3, (2, 4, 4))
    for i in range(25):
        slot = mem.images.add(np.full((2, 4, 4), i, np.uint8))
        v = np.array([i, 0, 0], np.float32)
        mem.add(np.array([slot]), v, float(i), False, np.array([slot]), v)
        mem.add(np.array([slot]), v, float(i), True, None, None)
    assert len(mem) == 10 and mem.total_added == 50
    order = mem.order()
    assert list(mem.reward[order]) == [float(i) for i in range(20, 25) for _ in range(2)]
    # Each episode's two transitions share one image; only the last 5 episodes' images remain.
    assert len(mem.images) == 5
    assert sorted({int(mem.images.gather(mem.x_img[i])[0, 0, 0, 0]) for i in order}) == list(range(20, 25))
    assert len(mem.images.data) <= 16  # freed slots are reused, the store does not grow forever
    again = ReplayMemory.from_state(mem.state())
    assert np.array_equal(again.x_img, mem.x_img) and again.cursor == mem.cursor


def _micro(tmp_path, name="run", **changes):
    cfg = preset("tiny", **{**MICRO, **changes})
    return cfg, tmp_path / name


def test_labels_use_the_network_from_before_the_round(tmp_path, monkeypatch):
    cfg, run = _micro(tmp_path, rounds=2, eps_step=0.5, greedy_last_rounds=0)
    trainer = Trainer(cfg, run, progress=False)
    seen = {}
    real_sgd = trainer.sgd

    def spy(labels, rng):
        # Recompute the labels with a frozen copy of the network as it is *now* (before SGD).
        frozen = copy.deepcopy(trainer.net)
        m = trainer.replay
        live = ~m.done[: len(m)]
        with torch.no_grad():
            q = frozen(
                torch.from_numpy(m.images.gather(m.nx_img[: len(m), 0][live])),
                torch.from_numpy(m.nx_vec[: len(m)][live]),
            )
        want = m.reward[: len(m)].copy()
        want[live] += cfg.gamma * q.numpy()
        seen.setdefault("diffs", []).append(float(np.abs(want - labels).max()))
        seen.setdefault("live", []).append(int(live.sum()))
        return real_sgd(labels, rng)

    monkeypatch.setattr(trainer, "sgd", spy)
    trainer.train()
    assert len(seen["diffs"]) == 2 and max(seen["diffs"]) < 1e-5
    assert min(seen["live"]) > 0  # grasp transitions bootstrap from the place afterstate


def test_one_and_two_workers_give_identical_episodes(tmp_path, monkeypatch):
    cfg, run = _micro(tmp_path)
    env_json = Trainer(cfg, run, progress=False).env_json
    net = build_network(cfg)
    specs = [UnitSpec(cfg.env_id, env_json, unit_seed(3, 1, u), 3, 0.5, "w") for u in range(3)]
    with LocalRollouts(1) as one:
        a = one.run(specs, net)
    marker = tmp_path / "crashed"
    monkeypatch.setenv("PYDESC_TEST_CRASH_UNIT", str(specs[1].unit_seed))
    monkeypatch.setenv("PYDESC_TEST_CRASH_MARKER", str(marker))
    with LocalRollouts(2) as two:
        b = two.run(specs, net)
        restarts = two.restarts
    assert marker.exists() and restarts == 1  # a worker really died and its unit was redone
    for ra, rb in zip(a, b, strict=True):
        assert ra.spec == rb.spec
        assert sorted(ra.images) == sorted(rb.images)
        assert all(np.array_equal(ra.images[k], rb.images[k]) for k in ra.images)
        for ea, eb in zip(ra.episodes, rb.episodes, strict=True):
            assert ea.image_keys == eb.image_keys and ea.rewards == eb.rewards and ea.reason == eb.reason
            assert all(np.array_equal(x, y) for x, y in zip(ea.vectors, eb.vectors, strict=True))


def _train_cmd(run: Path, *extra: str) -> list[str]:
    sets = [f"--set={k}={json.dumps(v)}" for k, v in {**MICRO, "rounds": 3}.items()]
    return [
        sys.executable,
        "-m",
        "pydesc.cli",
        "train",
        "--preset",
        "tiny",
        *sets,
        "--out",
        str(run),
        "--no-progress",
        *extra,
    ]


def _weights(run: Path) -> dict[str, torch.Tensor]:
    from pydesc.learn.weights import load_weights

    net, _ = load_weights(run / "weights.pt")
    return net.state_dict()


def test_a_run_killed_mid_round_resumes_to_the_same_weights(tmp_path):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    subprocess.run(_train_cmd(whole), check=True, capture_output=True)
    proc = subprocess.Popen(_train_cmd(killed), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    metrics = killed / "metrics.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and not (metrics.exists() and metrics.read_text().count("\n") >= 1):
        time.sleep(0.05)
    time.sleep(0.5)  # well inside round 1
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "weights.pt").exists()
    done_before = metrics.read_text().count("\n")
    assert 1 <= done_before < 3
    out = subprocess.run(_train_cmd(killed, "--resume"), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    a, b = _weights(whole), _weights(killed)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [json.loads(x)["train_success"] for x in metrics.read_text().splitlines()] == [
        json.loads(x)["train_success"] for x in (whole / "metrics.jsonl").read_text().splitlines()
    ]


def test_a_corrupt_checkpoint_is_named_and_the_run_folder_is_left_alone(tmp_path):
    cfg, run = _micro(tmp_path, rounds=1)
    Trainer(cfg, run, progress=False).train()
    ck = run / "checkpoint.pt"
    data = ck.read_bytes()
    ck.write_bytes(data[: len(data) // 3])
    before = sorted(p.name for p in run.iterdir())
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        Trainer(cfg, run, resume=True, progress=False)
    assert sorted(p.name for p in run.iterdir()) == before and ck.read_bytes() == data[: len(data) // 3]
    with pytest.raises(RunError, match="already holds a run"):
        Trainer(cfg, run, progress=False)
    with pytest.raises(RunError, match="configuration differs"):
        Trainer(cfg.replace(seed=5), run, resume=True, progress=False)


def test_a_damaged_metrics_file_is_named_where_results_are_drawn_and_skipped_in_bookkeeping(tmp_path, capsys):
    from pydesc.cli import main
    from pydesc.learn.runs import read_metrics

    with pytest.raises(RunError, match="does not exist"):
        read_metrics(tmp_path)
    assert read_metrics(tmp_path, skip_damaged=True) == []
    rows = [{"round": 0, "train_success": 0.5}, {"round": 1, "train_success": 0.75}]
    metrics = tmp_path / "metrics.jsonl"
    metrics.write_text(json.dumps(rows[0]) + "\n\n" + json.dumps(rows[1]) + "\n")
    assert read_metrics(tmp_path) == rows  # a blank line is not a round
    for damage in ('{"round": 2, "train_succ', "[1, 2]"):  # cut off by a kill; valid JSON, not a row
        metrics.write_text(json.dumps(rows[0]) + "\n" + damage + "\n" + json.dumps(rows[1]) + "\n")
        with pytest.raises(RunError, match=r"metrics\.jsonl:2 is not a JSON object"):
            read_metrics(tmp_path)
        assert read_metrics(tmp_path, skip_damaged=True) == rows
        assert main(["plot", str(tmp_path)]) == 2
        assert "metrics.jsonl:2" in capsys.readouterr().err
    assert not (tmp_path / "learning_curve.png").exists()
    metrics.write_text("\n")
    assert main(["plot", str(tmp_path)]) == 2
    assert "no finished round" in capsys.readouterr().err


def test_the_ray_backend_without_ray_says_how_to_get_it():
    import importlib.util

    from pydesc.learn.rollouts import RolloutError, make_rollouts

    with pytest.raises(RolloutError, match="cluster address"):
        make_rollouts("ray", 1, None)
    with pytest.raises(ConfigError, match="ray_address"):
        TrainConfig(backend="ray")
    if importlib.util.find_spec("ray") is not None:
        pytest.skip("ray is installed here; the missing-ray message cannot be shown")
    with pytest.raises(RolloutError, match="pip install ray"):
        make_rollouts("ray", 1, "ray://head:10001")


def test_multi_step_training_runs_and_its_labels_bootstrap_through_both_branches(tmp_path):
    cfg = preset(
        "tiny",
        "multi-step-isolation",
        rounds=1,
        scenes_per_round=2,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        gamma=0.98,
        env={"category": "mug", "n_samples": 40},
    )
    trainer = Trainer(cfg, tmp_path / "multi", progress=False)
    summary = trainer.train()
    m = trainer.replay
    assert summary.rounds_done == 1 and len(m) == summary.metrics[0]["transitions_added"] >= 4
    assert m.x_img.shape[1] == 2 and m.x_vec.shape[1] == 53 + 51
    # A grasp's input has a zero state image before anything is held, the place after it the held one.
    first = m.order()[0]
    assert m.x_img[first, 0] == -1 and m.x_img[first, 1] >= 0
    health = summary.metrics[0]["network_health"]
    assert set(health["dead_units"]) == {"q.1", "q.3"}  # the head's ReLUs, one per layer
    assert set(health["feature_rms"]) == {"state_image", "action_image"}
    labels = trainer.label()
    live = ~m.done[: len(m)]
    assert live.any() and np.all(np.isfinite(labels))
    assert np.allclose(labels[~live], m.reward[: len(m)][~live])


def test_a_run_s_camera_target_reaches_the_environments_its_episodes_run_in(tmp_path):
    from pydesc.envs import make
    from pydesc.learn.episodes import env_kwargs

    aimed = one_scene_config(env={**ONE_SCENE["env"], "camera_target_z": 0.08})
    trainer = Trainer(aimed, tmp_path / "run", progress=False)
    # Rollout workers, probes and labels all build their environment from this JSON.
    env = make(aimed.env_id, **env_kwargs(trainer.env_json))
    assert env.config.sensing.sensor.target == (0.0, 0.0, 0.08)
    assert TrainConfig.load(tmp_path / "run" / "config.json").env["camera_target_z"] == 0.08
