"""Hindsight place labels (``place_labels="all"``, ours, issue 6): the environment's labels are the
rewards the places really give, the memory keeps the newest records, the trainer learns from them
and resumes exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pydesc.envs import make
from pydesc.envs.scenes import PLACE_SET_SIZE
from pydesc.learn.config import ConfigError, TrainConfig, preset
from pydesc.learn.replay import AllPlacesMemory
from pydesc.learn.runs import round_networks
from pydesc.learn.sarsa import Trainer
from pydesc.machine import machine_signature

MICRO = dict(
    rounds=2,
    scenes_per_round=2,
    episodes_per_scene=3,
    sgd_steps=4,
    probe_episodes=1,
    replay_size=500,
    place_labels="all",
    hindsight_grasps=3,
)


@pytest.mark.parametrize("category", ["bottle", "mug"])
def test_all_place_rewards_are_what_each_place_gives_when_played(category):
    # One scene for every reset below (each place is played from a fresh grasp).
    env = make("two-step-isolation", category=category, n_samples=30, episodes_per_scene=10_000)
    obs, _ = env.reset(seed=3)
    n_grasps, checked = len(obs["action_vectors"]), 0
    for grasp in range(0, n_grasps, max(1, n_grasps // 4)):
        obs, _ = env.reset()
        obs, _, terminated, _, _ = env.step(grasp)
        if terminated:
            continue
        labels = env.all_place_rewards()
        assert labels.shape == (PLACE_SET_SIZE,) and labels.dtype == np.float32
        ids = obs["place_ids"]
        assert np.isnan(np.delete(labels, ids)).all() and np.isfinite(labels[ids]).all()
        assert np.array_equal(env.hindsight_grasp(grasp), labels, equal_nan=True)
        for k in range(len(ids)):
            obs, _ = env.reset()
            env.step(grasp)
            _, reward, _, _, _ = env.step(k)
            assert reward == labels[ids[k]]
        checked += 1
    assert checked >= 2


def test_all_place_rewards_outside_the_place_phase_is_refused():
    env = make("two-step-isolation", n_samples=30)
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="place phase"):
        env.all_place_rewards()
    with pytest.raises(ValueError, match="out of range"):
        env.hindsight_grasp(10_000)


def test_all_places_memory_is_fifo_frees_images_and_round_trips():
    mem = AllPlacesMemory(3, 4, (12, 60, 60))
    rewards = np.array([1.0, 0.0, np.nan, 0.0], np.float32)
    for i in range(5):
        mem.add(mem.images.add(np.full((12, 60, 60), i, np.uint8)), None if i == 2 else rewards)
    assert len(mem) == 3 and len(mem.images) == 3  # records 2, 3, 4: the two oldest images freed
    kept = sorted(int(mem.images.gather(mem.image[i : i + 1])[0, 0, 0, 0]) for i in range(3))
    assert kept == [2, 3, 4]
    assert mem.held.sum() == 2 and mem.valid[mem.held].sum() == 6
    back = AllPlacesMemory.from_state(mem.state())
    for name in ("image", "held", "place_reward", "valid"):
        assert np.array_equal(getattr(back, name), getattr(mem, name))
    with pytest.raises(ValueError, match="place rewards"):
        mem.add(0, np.zeros(5, np.float32))


def test_hindsight_config_is_checked():
    with pytest.raises(ConfigError, match="hindsight_grasps"):
        TrainConfig(hindsight_grasps=3)
    with pytest.raises(ConfigError, match="place_labels"):
        TrainConfig(place_labels="some")
    with pytest.raises(ConfigError, match="two-step"):
        preset("tiny", "multi-step-isolation", place_labels="all")


def test_training_with_hindsight_labels_targets_the_best_place_and_resumes_exactly(tmp_path):
    config = preset("tiny", **MICRO)
    trainer = Trainer(config, tmp_path / "a", progress=False)
    trainer.train(stop_after_rounds=1)
    mem = trainer.replay
    assert isinstance(mem, AllPlacesMemory)
    # 2 scenes × (3 episodes + 3 hindsight candidates), every grasp held in `assume` mode.
    assert len(mem) == 12 and mem.held[:12].all()
    labels = trainer.label()
    # The target is the observed reward of the place the network would choose for that grasp.
    net = trainer.net.eval()
    expected = []
    for i in range(12):
        image = torch.from_numpy(mem.images.gather(mem.image[i : i + 1]))
        valid = np.flatnonzero(mem.valid[i])
        vectors = torch.zeros((len(valid), 44))
        vectors[:, 1] = 1.0
        vectors[torch.arange(len(valid)), 2 + torch.from_numpy(valid)] = 1.0
        with torch.no_grad():
            q = net(image.expand(len(valid), -1, -1, -1), vectors)
        expected.append(mem.place_reward[i, valid[int(torch.argmax(q))]])
    assert np.array_equal(labels, np.array(expected, np.float32))
    assert labels.max() <= 1.0 and labels.min() >= 0.0
    trainer.train()
    resumed = Trainer(config, tmp_path / "b", progress=False)
    resumed.train(stop_after_rounds=1)
    resumed = Trainer(config, tmp_path / "b", resume=True, progress=False)
    resumed.train()
    a, b = trainer.net.state_dict(), resumed.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    # Every round records the network's health; a resumed run records the same numbers.
    health = [row["network_health"] for row in trainer.metrics]
    assert health == [row["network_health"] for row in resumed.metrics]
    assert set(health[-1]["dead_units"]) == {"q.1", "q.3"}
    assert all(0.0 <= f <= 1.0 for f in health[-1]["dead_units"].values())
    assert health[-1]["feature_rms"]["image"] > 0 and health[-1]["q_std"] >= 0


def test_hindsight_sgd_fits_the_place_labels(tmp_path):
    config = preset("tiny", **{**MICRO, "rounds": 1, "sgd_steps": 150, "greedy_last_rounds": 0})
    trainer = Trainer(config, tmp_path / "fit", progress=False)
    trainer.train()
    losses = trainer.sgd(trainer.label(), np.random.default_rng(0))
    # Like for like: the end of this pass against its own start, on the same labels. (Round 0's
    # first loss was on other labels: after the round, greedy-place lookups can give grasps
    # targets of 1, and on one CPU they did — 3 of 12 — so that comparison failed at 0.075 vs
    # 0.5 × 0.024 while this pass fitted its labels 4.4×.)
    assert losses[-15:].mean() < 0.5 * losses[:15].mean()


def test_best_probe_export_writes_the_best_probed_rounds_network_and_resumes_exactly(tmp_path):
    from pydesc.learn.weights import load_weights

    config = preset("tiny", **{**MICRO, "rounds": 3, "probe_episodes": 2, "export": "best-probe"})
    trainer = Trainer(config, tmp_path / "a", progress=False)
    states = []
    for _ in range(config.rounds):
        trainer.train(stop_after_rounds=1)
        states.append({k: v.clone() for k, v in trainer.net.state_dict().items()})
    probes = [row["probe_success"] for row in trainer.metrics]
    best = max(i for i, p in enumerate(probes) if p == max(probes))  # the latest among ties
    net, meta = load_weights(tmp_path / "a" / "weights.pt")
    assert meta.provenance["exported_round"] == best
    # Every round says which machine trained it, and the weights carry the set (pydesc.machine).
    assert all(row["machine"] == machine_signature() for row in trainer.metrics)
    assert meta.provenance["trained_on"] == [machine_signature()]
    assert all(torch.equal(net.state_dict()[k], states[best][k]) for k in states[best])
    # Every round's network is kept (float16), named by its round and probe, so an export rule
    # can be judged afterwards.
    kept = round_networks(tmp_path / "a")
    assert list(kept) == [0, 1, 2]
    for r, path in kept.items():
        round_net, round_meta = load_weights(path)
        assert round_meta.provenance["exported_round"] == r
        assert round_meta.provenance["exported_probe_success"] == probes[r]
        for k, v in states[r].items():
            if v.is_floating_point():
                assert torch.allclose(round_net.state_dict()[k], v, rtol=1e-3, atol=1e-4), (r, k)
    # Killed after round 1 and resumed: the best network travels in the checkpoint.
    resumed = Trainer(config, tmp_path / "b", progress=False)
    resumed.train(stop_after_rounds=1)
    resumed = Trainer(config, tmp_path / "b", resume=True, progress=False)
    resumed.train()
    again, _ = load_weights(tmp_path / "b" / "weights.pt")
    assert all(torch.equal(net.state_dict()[k], again.state_dict()[k]) for k in states[best])
    assert list(round_networks(tmp_path / "b")) == [0, 1, 2]


def test_best_probe_keeps_an_earlier_round_when_a_later_one_probes_worse(tmp_path):
    config = preset("tiny", **{**MICRO, "rounds": 1, "export": "best-probe"})
    trainer = Trainer(config, tmp_path / "k", progress=False)
    weight = next(iter(trainer.net.parameters()))
    for r, probe in enumerate([0.5, 0.9, 0.4, 0.9, 0.2]):
        with torch.no_grad():
            weight.fill_(float(r))
        trainer.metrics.append({"round": r, "probe_success": probe})
        trainer._keep_if_best(trainer.metrics[-1])
    assert trainer.best_round == 3  # the best probe, the later of the two 0.9s
    name = next(n for n, p in trainer.net.named_parameters() if p is weight)
    assert torch.all(trainer.best_state[name] == 3.0)


def test_best_probe_export_needs_a_probe():
    with pytest.raises(ConfigError, match="best-probe.*probe_episodes"):
        preset("tiny", **{**MICRO, "probe_episodes": 0, "export": "best-probe"})
    with pytest.raises(ConfigError, match="export"):
        preset("tiny", export="best")


def test_mean_of_last_export_averages_the_last_rounds_kept_networks(tmp_path):
    from pydesc.learn.runs import CheckpointError
    from pydesc.learn.weights import load_weights

    config = preset("tiny", **{**MICRO, "rounds": 3, "export": "mean-of-last", "export_mean_rounds": 2})
    trainer = Trainer(config, tmp_path / "m", progress=False)
    trainer.train()
    kept = round_networks(tmp_path / "m")
    assert list(kept) == [0, 1, 2]
    net, meta = load_weights(tmp_path / "m" / "weights.pt")
    assert meta.provenance["averaged_rounds"] == [1, 2]
    assert meta.provenance["exported_round"] is None and meta.provenance["exported_probe_success"] is None
    one, two = (load_weights(kept[r])[0].state_dict() for r in (1, 2))
    for k, v in net.state_dict().items():
        if v.is_floating_point():
            assert torch.allclose(v, (one[k] + two[k]) / 2, atol=1e-6), k
    assert not all(torch.equal(one[k], two[k]) for k in one)  # a mean of two different networks
    # More rounds asked for than the run has: all of them.
    trainer.config = dataclasses.replace(config, export_mean_rounds=9)
    assert trainer.averaged_network()[0] == [0, 1, 2]
    # A missing round file is named, not averaged around.
    kept[1].unlink()
    with pytest.raises(CheckpointError, match=r"round\(s\) \[1\].*mean-of-last"):
        trainer.export_weights(tmp_path / "m" / "again.pt")
    with pytest.raises(ConfigError, match="export_mean_rounds"):
        preset("tiny", **{**MICRO, "export_mean_rounds": 0})


def test_average_networks_is_the_elementwise_mean_and_refuses_mismatches():
    from pydesc.learn.networks import TwoStepQNet
    from pydesc.learn.weights import WeightsError, average_networks

    torch.manual_seed(0)
    a, b, c = TwoStepQNet(channels=12), TwoStepQNet(channels=12), TwoStepQNet(channels=15)
    mean = average_networks([a, b])
    for k, v in mean.state_dict().items():
        assert torch.allclose(v, (a.state_dict()[k] + b.state_dict()[k]) / 2, atol=1e-7), k
    assert all(torch.equal(v, a.state_dict()[k]) for k, v in average_networks([a]).state_dict().items())
    assert mean is not b and not torch.equal(next(b.parameters()), next(mean.parameters()))
    with pytest.raises(WeightsError, match="no network"):
        average_networks([])
    with pytest.raises(WeightsError, match="other weights"):
        average_networks([c, a])
