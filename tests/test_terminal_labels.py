"""Terminal hindsight labels for the multi-step environment (``place_labels="terminal"``, ours,
issue 6): the labels are what the places really do when played, the trainer stores them as done
transitions beside the taken ones, and the laptop preset uses them."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc.envs import make
from pydesc.envs.multi_step import N_TEMPORARY, STATE_DIM
from pydesc.learn.config import ConfigError, preset
from pydesc.learn.episodes import UnitSpec, run_unit
from pydesc.learn.sarsa import Trainer

ENV = {"category": "mug", "n_samples": 30}


def _held(env, seed: int):
    """Reset to the scene of ``seed`` and grasp the first candidate that holds the mug."""
    obs, _ = env.reset(seed=seed)
    for g in range(len(obs["action_vectors"])):
        if env.preview_grasp(g).success:
            obs, _, terminated, _, _ = env.step(g)
            assert not terminated
            return g, obs
    pytest.skip(f"no candidate holds the mug in scene {seed}")


def test_terminal_place_rewards_are_what_each_place_does_when_played():
    env = make("multi-step-isolation", **ENV)
    grasp, obs = _held(env, 5)
    labels = env.terminal_place_rewards()
    ids = obs["place_ids"]
    assert labels.shape == (len(ids),) and labels.dtype == np.float32
    # Every final place is labelled; a temporary place is labelled only if it fails.
    assert np.isfinite(labels[ids >= N_TEMPORARY]).all()
    assert set(np.unique(labels[np.isfinite(labels)])) <= {0.0, 1.0}
    checked = {"final": 0, "bad temporary": 0, "good temporary": 0}
    for i in range(len(ids)):
        _, again = _held(env, 5)
        assert np.array_equal(again["place_ids"], ids)
        _, reward, terminated, _, info = env.step(i)
        if np.isnan(labels[i]):  # a temporary place that works: the episode goes on, re-sensed
            assert ids[i] < N_TEMPORARY and info["place_success"]
            assert not terminated or info.get("no_grasps")
            checked["good temporary"] += 1
        else:
            assert terminated and reward == labels[i]
            checked["final" if ids[i] >= N_TEMPORARY else "bad temporary"] += 1
    assert checked["final"] == 16 and checked["good temporary"] > 0
    with pytest.raises(RuntimeError, match="held"):
        env.reset(seed=5)
        env.terminal_place_rewards()


def test_units_record_terminal_labels_without_the_place_taken():
    spec = UnitSpec("multi-step-isolation", _env_json(), 11, 4, 1.0, all_places=True)
    result = run_unit(spec, None)
    held = 0
    for ep in result.episodes:
        # One set of labels per held grasp that was followed by a place.
        places_taken = sum(1 for v in ep.vectors if v[STATE_DIM + 1] or v[STATE_DIM + 2])
        assert len(ep.terminal_places) == places_taken
        for labels in ep.terminal_places:
            held += 1
            assert labels.state_vector[0] == 1.0  # holding
            assert len(labels.action_vectors) == len(labels.rewards) <= 47
            assert np.isfinite(labels.rewards).all()
            # The place this episode took is not among them.
            t = next(t for t, k in enumerate(ep.image_keys) if k == (labels.held_key, -1))
            taken = ep.vectors[t][len(labels.state_vector) :]
            assert not any(np.array_equal(taken, v) for v in labels.action_vectors)
    assert held > 0
    plain = run_unit(UnitSpec("multi-step-isolation", _env_json(), 11, 4, 1.0), None)
    assert all(not ep.terminal_places for ep in plain.episodes)
    # The labels change nothing else: the same episodes either way.
    assert [e.rewards for e in plain.episodes] == [e.rewards for e in result.episodes]


def _env_json() -> str:
    import json

    return json.dumps({"env": ENV, "descriptor": {}, "pool_seeds": None}, sort_keys=True)


def _trained(tmp_path, **changes) -> Trainer:
    """A one-round multi-step run with terminal labels, trained."""
    cfg = preset(
        "tiny",
        "multi-step-isolation",
        rounds=1,
        episodes_per_scene=2,
        place_labels="terminal",
        env=ENV,
        **changes,
    )
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    trainer.train()
    return trainer


def test_the_trainer_stores_terminal_labels_as_done_transitions(tmp_path):
    trainer = _trained(tmp_path, scenes_per_round=2, sgd_steps=2, probe_episodes=1)
    m, n = trainer.replay, len(trainer.replay)
    assert n == trainer.metrics[0]["transitions_added"]
    # Label transitions: the held descriptor as state image, no action image, a place vector, done.
    is_place = (m.x_vec[:n, STATE_DIM + 1] + m.x_vec[:n, STATE_DIM + 2]) > 0
    labels = is_place & m.done[:n] & (m.x_img[:n, 0] >= 0) & (m.x_img[:n, 1] == -1)
    taken_places = sum(1 for i in range(n) if is_place[i])
    assert labels.sum() > 16 and taken_places > labels.sum() / 47
    assert set(np.unique(m.reward[:n][labels])) <= {0.0, 1.0}
    targets = trainer.label()
    assert np.allclose(targets[m.done[:n]], m.reward[:n][m.done[:n]])


def test_terminal_labels_are_multi_step_only_and_the_laptop_preset_uses_them():
    with pytest.raises(ConfigError, match="multi-step environment only"):
        preset("tiny", "two-step-isolation", place_labels="terminal")
    laptop = preset("laptop", "multi-step-isolation")
    assert laptop.place_labels == "terminal" and laptop.hindsight_grasps == 0
    assert (laptop.gamma, laptop.episodes_per_scene, laptop.replay_size, laptop.rounds) == (
        0.98,
        10,
        100_000,
        10,
    )
    assert laptop.env == {
        "category": "mug",
        "n_samples": 100,
        "temporary_upright": False,  # the paper's place checks, written out
        "static_box_walls": False,
    }
    assert laptop.fused_adam and not preset("laptop", "two-step-isolation").fused_adam
    assert (laptop.grasp_targets, laptop.positive_fraction) == ("greedy-observed", 0.25)
    assert preset("paper", "multi-step-isolation").grasp_targets == "sarsa"
    with pytest.raises(ConfigError, match="fused_adam"):
        preset("tiny", "two-step-isolation", optimizer="sgd", fused_adam=True)
    assert preset("paper", "multi-step-isolation").place_labels == "taken"
    assert preset("laptop", "two-step-isolation").place_labels == "all"
    # Two-step runs export the mean of their last rounds (measured on four bottle cells); the
    # multi-step runs, never measured that way, keep the best-probed round.
    two_step = preset("laptop", "two-step-clutter")
    assert (two_step.export, two_step.export_mean_rounds) == ("mean-of-last", 5)
    assert laptop.export == "best-probe"


def test_batched_q_with_distinct_images_once_equals_the_plain_forward_pass(tmp_path):
    import torch

    trainer = _trained(tmp_path, scenes_per_round=1, sgd_steps=1, probe_episodes=0)
    m, net = trainer.replay, trainer.net
    idx = np.random.default_rng(0).integers(len(m), size=64)
    assert (m.x_img[idx, 1] == -1).sum() > 1  # repeated zero action images: the case it shortcuts
    fast = trainer.q_batch(idx)
    vec = torch.from_numpy(m.x_vec[idx])
    si = torch.from_numpy(m.images.gather(m.x_img[idx, 0]))
    ai = torch.from_numpy(m.images.gather(m.x_img[idx, 1]))
    plain = net(si, vec[:, :STATE_DIM], ai, vec[:, STATE_DIM:])
    assert torch.allclose(fast, plain, atol=1e-5)
    # The gradients agree too (one SGD step would be the same).
    grads = []
    for q in (fast, plain):
        net.zero_grad()
        q.sum().backward(retain_graph=True)
        grads.append(torch.cat([p.grad.flatten() for p in net.parameters()]))
    assert torch.allclose(grads[0], grads[1], rtol=1e-4, atol=1e-5)


def _greedy_trainer(tmp_path) -> Trainer:
    return _trained(
        tmp_path, scenes_per_round=3, sgd_steps=2, probe_episodes=0, grasp_targets="greedy-observed"
    )


def test_place_groups_link_each_held_grasp_to_its_places(tmp_path):
    from pydesc.learn.replay import NO_GROUP, ReplayMemory

    trainer = _greedy_trainer(tmp_path)
    m, n = trainer.replay, len(trainer.replay)
    grasps = np.nonzero(m.nx_group[:n] != NO_GROUP)[0]
    assert len(grasps) > 0 and len(set(m.nx_group[grasps])) == len(grasps)  # one group per grasp
    assert m.groups_made == len(grasps)
    for i in grasps:
        assert m.x_vec[i, STATE_DIM] == 1.0 and not m.done[i]  # a grasp, followed by a place
        members = np.nonzero(m.group[:n] == m.nx_group[i])[0]
        assert len(members) > 16  # the place taken + every final place + failing temporary ones
        assert (m.x_img[members, 0] == m.x_img[i, 1]).all()  # held: the grasp's descriptor
        assert (m.x_img[members, 1] == -1).all()
        assert ((m.x_vec[members, STATE_DIM + 1] + m.x_vec[members, STATE_DIM + 2]) == 1).all()
        # The place taken next is one of them, and the only one that may not end the episode.
        taken = [j for j in members if np.array_equal(m.x_vec[j], m.nx_vec[i])]
        assert len(taken) == 1 and m.done[members].sum() >= len(members) - 1
    # Transitions outside any group: grasps without a place after them, first grasps' states.
    assert (m.group[:n] == NO_GROUP).sum() + sum((m.group[:n] == g).sum() for g in m.nx_group[grasps]) == n
    import torch

    # Checkpoints keep the groups (through the tensors that Trainer._checkpoint writes).
    as_written = {k: torch.from_numpy(np.ascontiguousarray(v)).numpy() for k, v in m.state().items()}
    again = ReplayMemory.from_state(as_written)
    assert np.array_equal(again.group, m.group) and np.array_equal(again.nx_group, m.nx_group)
    assert again.groups_made == m.groups_made
    resumed = Trainer(trainer.config, trainer.run_dir, resume=True, progress=False)
    assert np.array_equal(resumed.replay.nx_group, m.nx_group) and resumed.replay.groups_made == m.groups_made
    old = {k: v for k, v in m.state().items() if k not in ("group", "nx_group", "groups_made")}
    assert (ReplayMemory.from_state(old).nx_group == NO_GROUP).all()  # older checkpoints: none


def test_greedy_observed_targets_are_the_best_ranked_known_place_of_the_held_grasp(tmp_path):
    import torch

    from pydesc.learn.replay import NO_GROUP

    trainer = _greedy_trainer(tmp_path)
    m, n, net, gamma = trainer.replay, len(trainer.replay), trainer.net, trainer.config.gamma
    targets = trainer.label()
    sarsa = trainer.config.replace(grasp_targets="sarsa")
    trainer.config = sarsa
    plain_targets = trainer.label()
    # Every transition outside a grasp-with-group keeps its Sarsa target.
    grasps = m.nx_group[:n] != NO_GROUP
    assert np.allclose(targets[~grasps], plain_targets[~grasps], atol=1e-6)
    net.eval()

    def q(rows: np.ndarray) -> np.ndarray:
        vec = torch.from_numpy(m.x_vec[rows])
        si = torch.from_numpy(m.images.gather(m.x_img[rows, 0]))
        ai = torch.from_numpy(m.images.gather(m.x_img[rows, 1]))
        with torch.no_grad():
            return net(si, vec[:, :STATE_DIM], ai, vec[:, STATE_DIM:]).double().numpy()

    changed = 0
    for i in np.nonzero(grasps)[0]:
        members = np.nonzero(m.group[:n] == m.nx_group[i])[0]
        qs = q(members)
        best = members[int(np.argmax(qs))]
        value = m.reward[best] if m.done[best] else qs.max()
        assert targets[i] == pytest.approx(m.reward[i] + gamma * value, abs=1e-5)
        changed += not np.isclose(targets[i], plain_targets[i], atol=1e-6)
    assert changed > 0  # the greedy place is not always the one the ε-random episode took


def test_positive_fraction_fills_that_share_of_each_batch_with_positive_targets(tmp_path):
    trainer = _trained(tmp_path, scenes_per_round=1, sgd_steps=1, probe_episodes=0)
    trainer.config = trainer.config.replace(positive_fraction=0.25, sgd_steps=5)
    positives = np.array([3, 7, 11])
    batches: list[np.ndarray] = []

    def loss_of(idx: np.ndarray):
        batches.append(idx.copy())
        return trainer.q_batch(idx).mean()

    trainer._sgd_loop(len(trainer.replay), loss_of, np.random.default_rng(0), positives)
    k = round(0.25 * trainer.config.batch_size)
    assert len(batches) == 5 and k == 8
    for idx in batches:
        assert set(idx[:k]) <= set(positives) and len(idx) == trainer.config.batch_size
    uniform: list[np.ndarray] = []
    trainer._sgd_loop(
        len(trainer.replay),
        lambda idx: uniform.append(idx) or trainer.q_batch(idx).mean(),
        np.random.default_rng(0),
        None,
    )
    assert not all(set(idx[:k]) <= set(positives) for idx in uniform)


def test_greedy_targets_and_positive_batches_reject_configs_they_do_not_fit():
    with pytest.raises(ConfigError, match="greedy-observed.*terminal"):
        preset("tiny", "multi-step-isolation", grasp_targets="greedy-observed")
    with pytest.raises(ConfigError, match="grasp_targets"):
        preset("tiny", "multi-step-isolation", grasp_targets="max")
    for bad in (1.0, -0.1, True, "0.5", float("nan")):
        with pytest.raises(ConfigError, match="positive_fraction"):
            preset("tiny", "multi-step-isolation", positive_fraction=bad)
    with pytest.raises(ConfigError, match="positive_fraction.*all"):
        preset("laptop", "two-step-isolation", positive_fraction=0.25)
