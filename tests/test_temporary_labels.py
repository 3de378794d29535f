"""Hindsight labels for good temporary places (``TrainConfig.temporary_labels``, ours, issue 6):
the observation a temporary place would lead to is the one the episode really sees when it takes
that place, asking for it changes nothing, and each label is ``γ²·`` the best final-place reward
of the next grasp the collecting network ranks first there (a simulated lookahead)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import torch

from pydesc.envs import make
from pydesc.envs.multi_step import N_STATE_FLAGS, N_TEMPORARY, STATE_DIM
from pydesc.learn.config import ConfigError, preset
from pydesc.learn.episodes import (
    UnitSpec,
    _temporary_labels,
    run_unit,
    temporary_labels_describing_every_candidate,
)
from pydesc.learn.networks import MultiStepQNet
from pydesc.learn.policy import QScorer, inference_copy
from pydesc.learn.sarsa import Trainer

ENV = {"category": "mug", "n_samples": 30}
SCENE = 5


def _held(env, seed: int = SCENE):
    """Reset to the scene of ``seed`` and grasp the first candidate that holds the mug."""
    obs, _ = env.reset(seed=seed)
    for g in range(len(obs["action_vectors"])):
        if env.preview_grasp(g).success:
            obs, _, terminated, _, _ = env.step(g)
            assert not terminated
            return obs
    pytest.skip(f"no candidate holds the mug in scene {seed}")


def _good_temporary(env) -> list[int]:
    rewards = env.terminal_place_rewards()
    good = [int(i) for i in np.flatnonzero(np.isnan(rewards))]
    assert good, "the held grasp has no good temporary place in this scene"
    return good


def test_the_observation_after_a_temporary_place_is_the_one_the_episode_then_sees():
    env = make("multi-step-isolation", **ENV)
    _held(env)
    checked = 0
    for i in _good_temporary(env)[:3]:
        _held(env)
        # The episode's own sensing seeds: the hypothetical re-sensing draws the same ones.
        predicted = env.temporary_place_observation(i, copy.deepcopy(env._episode.rng))
        real, reward, terminated, truncated, info = env.step(i)
        assert info["place_success"] and not (terminated or truncated) and reward == 0.0
        assert predicted is not None
        for key in ("state_vector", "state_image", "action_images", "action_vectors", "grasp_poses"):
            assert np.array_equal(predicted[key], real[key]), key
        assert np.array_equal(predicted["cloud_points"], real["cloud_points"])
        assert predicted["phase"] == real["phase"]
        checked += 1
    assert checked > 0


def test_asking_changes_nothing_and_places_with_one_resting_pose_share_a_sensing():
    env, plain = make("multi-step-isolation", **ENV), make("multi-step-isolation", **ENV)
    _held(env)
    good = _good_temporary(env)
    rng = np.random.default_rng(0)
    seen = [env.temporary_place_observation(i, rng) for i in good]
    assert all(o is not None for o in seen)
    # In static mode the heights of one hand family that work leave the mug at one pose.
    sensings = {id(o["action_images"]) for o in seen}
    assert 1 <= len(sensings) <= 2 < len(good)
    for o, i in zip(seen, good, strict=True):
        slot = int(env._episode.place_ids[i])
        assert o["state_vector"][N_STATE_FLAGS + slot] == 1.0 and o["state_vector"][:2].tolist() == [0.0, 1.0]
    # The episode goes on as in an environment that was never asked.
    _held(plain)
    after, after_plain = env.step(good[0])[0], plain.step(good[0])[0]
    assert np.array_equal(after["action_images"], after_plain["action_images"])
    assert np.array_equal(after["grasp_poses"], after_plain["grasp_poses"])


def test_places_that_end_the_episode_have_no_next_observation():
    env = make("multi-step-isolation", **ENV)
    obs = _held(env)
    rewards = env.terminal_place_rewards()
    ids = obs["place_ids"]
    bad = [i for i in range(len(ids)) if ids[i] < N_TEMPORARY and rewards[i] == 0.0]
    assert bad and env.temporary_place_observation(bad[0], np.random.default_rng(0)) is None
    final = int(np.flatnonzero(ids >= N_TEMPORARY)[0])
    with pytest.raises(ValueError, match="final place"):
        env.temporary_place_observation(final, np.random.default_rng(0))
    # The last action of an episode: a good temporary place then only truncates it.
    short = make("multi-step-isolation", max_actions=2, **ENV)
    _held(short)
    assert short.temporary_place_observation(_good_temporary(short)[0], np.random.default_rng(0)) is None
    short.reset(seed=SCENE)
    with pytest.raises(RuntimeError, match="held"):
        short.temporary_place_observation(0, np.random.default_rng(0))


def _scorer() -> QScorer:
    torch.manual_seed(0)
    return QScorer(inference_copy(MultiStepQNet()))


def test_each_label_is_the_lookahead_of_the_next_grasp_the_network_ranks_first():
    env, scorer, gamma = make("multi-step-isolation", **ENV), _scorer(), 0.98
    _held(env)
    rewards = env.terminal_place_rewards()
    good = _good_temporary(env)
    taken = good[0]
    for k in (100_000, 3):
        _held(env)
        spec = UnitSpec("multi-step-isolation", "{}", 0, 1, 0.0, temporary_labels=k, gamma=gamma)
        labels, mask = _temporary_labels(env, rewards, taken, spec, scorer, np.random.default_rng(1))
        assert mask.tolist() == [i in good and i != taken for i in range(len(rewards))]
        assert np.array_equal(labels[~np.isnan(rewards)], rewards[~np.isnan(rewards)])
        assert np.isnan(labels[taken]) and set(labels[mask].tolist()) <= {0.0, np.float32(gamma**2)}
        if k > 1000:  # every candidate ranked: the label is the greedy grasp's, played out
            for i in np.flatnonzero(mask):
                # The sensing is memoized for the held grasp: any rng gives the one labelled.
                nxt = env.temporary_place_observation(int(i), np.random.default_rng(9), describe=k)
                assert len(nxt["candidate_indices"]) == len(nxt["action_vectors"]) == len(nxt["grasp_poses"])
                greedy = int(nxt["candidate_indices"][int(np.argmax(scorer.q_values(nxt)))])
                assert labels[i] == np.float32(
                    gamma**2 * env.best_final_reward_after_temporary(int(i), greedy)
                )


def test_describing_only_the_ranked_candidates_gives_the_images_of_describing_them_all():
    env = make("multi-step-isolation", **ENV)
    _held(env)
    i = _good_temporary(env)[0]
    rng = np.random.default_rng(4)
    full = env.temporary_place_observation(i, copy.deepcopy(rng))
    part = env.temporary_place_observation(i, rng, describe=7)
    assert "candidate_indices" not in full and full["action_images"].shape[0] > 7
    pick = part["candidate_indices"]
    assert len(pick) == 7 and np.all(np.diff(pick) > 0)  # sorted, no repeats
    # The same sensing (seeds drawn first), and the images of those candidates, bit for bit.
    assert np.array_equal(part["cloud_points"], full["cloud_points"])
    assert np.array_equal(part["action_images"], full["action_images"][pick])
    assert np.array_equal(part["action_vectors"], full["action_vectors"][pick])
    assert np.array_equal(part["grasp_poses"], full["grasp_poses"][pick])
    assert np.array_equal(part["state_image"], full["state_image"])
    # More than there are: every candidate, in order.
    _held(env)
    every = env.temporary_place_observation(i, np.random.default_rng(4), describe=10**6)
    assert np.array_equal(every["candidate_indices"], np.arange(len(full["action_vectors"])))
    assert np.array_equal(every["action_images"], full["action_images"])
    for bad in (0, -3, 2.5, True, "7"):
        with pytest.raises(ValueError, match="describe must be a positive integer"):
            env.temporary_place_observation(i, rng, describe=bad)


@pytest.mark.parametrize("k", [2, 16])
def test_the_labels_are_those_of_describing_every_candidate_then_ranking_a_random_few(k, monkeypatch):
    env, scorer = make("multi-step-isolation", **ENV), _scorer()
    spec = UnitSpec("multi-step-isolation", "{}", 0, 1, 0.0, temporary_labels=k, gamma=0.98)
    compared = 0
    for seed in (SCENE, SCENE + 1):
        _held(env, seed)
        rewards = env.terminal_place_rewards()
        good = [int(i) for i in np.flatnonzero(np.isnan(rewards))]
        if len(good) < 2:
            continue
        # Both sense the held grasp's places afresh (memoized per ``describe``), from equal streams;
        # the grasps they play out are recorded, since most labels are 0 either way.
        played: list[tuple[int, int]] = []
        lookahead = env.best_final_reward_after_temporary

        def recorded(index: int, grasp: int, played=played, lookahead=lookahead) -> float:
            played.append((index, grasp))
            return lookahead(index, grasp)

        monkeypatch.setattr(env, "best_final_reward_after_temporary", recorded)
        labels, _ = _temporary_labels(env, rewards, good[0], spec, scorer, np.random.default_rng(seed))
        ours, played[:] = list(played), []
        reference, _ = temporary_labels_describing_every_candidate(
            env, rewards, good[0], spec, scorer, np.random.default_rng(seed)
        )
        assert ours == played and len(ours) > 0
        assert np.array_equal(labels, reference, equal_nan=True)
        compared += len(good) - 1
    assert compared > 0


def test_the_lookahead_is_what_playing_the_place_the_grasp_and_the_best_final_place_gives():
    env = make("multi-step-isolation", **ENV)
    _held(env)
    place = _good_temporary(env)[-1]  # in this scene: a hand family after which some grasps finish
    rng = copy.deepcopy(env._episode.rng)
    nxt = env.temporary_place_observation(place, rng)
    ids = nxt["place_ids"]
    outcomes = {}
    for g in range(min(len(nxt["action_vectors"]), 24)):
        outcomes[g] = env.best_final_reward_after_temporary(place, g)
    assert set(outcomes.values()) == {0.0, 1.0}  # both cases are checked
    for g, predicted in outcomes.items():
        best = 0.0
        for j in np.flatnonzero(ids >= N_TEMPORARY):
            _held(env)
            env.step(place)  # the episode's own sensing: the same as the one predicted
            _, _, terminated, _, info = env.step(g)
            if terminated:  # the grasp fails
                assert not info["grasp_success"]
                break
            _, reward, _, _, _ = env.step(int(j))
            best = max(best, reward)
            if best == 1.0:
                break
        assert best == predicted, g
    with pytest.raises(RuntimeError, match="temporary_place_observation first"):
        _held(env)
        env.best_final_reward_after_temporary(place, 0)
    # Too few actions left for a grasp and a final place after the temporary place.
    short = make("multi-step-isolation", max_actions=3, **ENV)
    _held(short)
    assert short.best_final_reward_after_temporary(_good_temporary(short)[0], 0) == 0.0


def _env_json() -> str:
    return json.dumps({"env": ENV, "descriptor": {}, "pool_seeds": None}, sort_keys=True)


def test_units_label_temporary_places_without_changing_their_episodes():
    net = MultiStepQNet()
    args = ("multi-step-isolation", _env_json(), 11, 3, 0.5)
    plain = run_unit(UnitSpec(*args, all_places=True), net)
    labelled = run_unit(UnitSpec(*args, all_places=True, temporary_labels=8, gamma=0.98), net)
    again = run_unit(UnitSpec(*args, all_places=True, temporary_labels=8, gamma=0.98), net)
    assert [e.rewards for e in plain.episodes] == [e.rewards for e in labelled.episodes]
    assert [e.image_keys for e in plain.episodes] == [e.image_keys for e in labelled.episodes]
    n = 0
    for ep_plain, ep_labelled, ep_again in zip(
        plain.episodes, labelled.episodes, again.episodes, strict=True
    ):
        places = (ep_plain.terminal_places, ep_labelled.terminal_places, ep_again.terminal_places)
        for lp, ll, la in zip(*places, strict=True):
            assert lp.temporary is None and ll.temporary is not None
            # The terminal labels are kept; the good temporary places come on top of them.
            assert len(ll.rewards) == len(lp.rewards) + ll.temporary.sum()
            assert np.array_equal(ll.rewards[~ll.temporary], lp.rewards)
            assert np.array_equal(ll.rewards, la.rewards)  # reproducible
            n += int(ll.temporary.sum())
    assert n > 0
    # Without a network (ε = 1) there is nothing to value them with.
    random = run_unit(UnitSpec(*args[:-1], 1.0, all_places=True, temporary_labels=8), None)
    assert all(t.temporary is None for e in random.episodes for t in e.terminal_places)


def test_the_trainer_stores_them_as_done_transitions_from_its_second_round(tmp_path):
    cfg = preset(
        "tiny",
        "multi-step-isolation",
        rounds=2,
        scenes_per_round=2,
        episodes_per_scene=2,
        sgd_steps=2,
        probe_episodes=1,
        place_labels="terminal",
        grasp_targets="greedy-observed",
        temporary_labels=8,
        env=ENV,
    )
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    trainer.train()
    first, second = trainer.metrics
    assert first["temporary_labels"] == 0  # round 0 is ε = 1: no network yet
    assert second["temporary_labels"] > 0 and np.isfinite(second["temporary_label_mean"])
    m, n = trainer.replay, len(trainer.replay)
    temporary_done = m.done[:n] & (m.x_vec[:n, STATE_DIM + 1] == 1) & (m.x_img[:n, 1] == -1)
    # Their labels: γ² (the lookahead reached the box) or 0, as many as the round made.
    gamma2 = np.float32(cfg.gamma**2)
    values = m.reward[:n][temporary_done]
    assert set(values.tolist()) <= {0.0, gamma2}
    assert (values == gamma2).sum() == round(
        second["temporary_label_mean"] * second["temporary_labels"] / gamma2
    )


def test_temporary_labels_need_terminal_labels_and_get_their_own_run_folder():
    from pydesc.reproduce.training import run_config, run_folder

    with pytest.raises(ConfigError, match="temporary_labels.*terminal"):
        preset("tiny", "multi-step-isolation", temporary_labels=8)
    for bad in (-1, True, 2.5):
        with pytest.raises(ConfigError, match="temporary_labels"):
            preset("laptop", "multi-step-isolation", temporary_labels=bad)
    assert preset("laptop", "multi-step-isolation").temporary_labels == 0
    config = run_config("mug-regrasp-lv", "laptop", temporary_labels=64)
    assert run_folder("mug-regrasp-lv", "laptop", "runs", 0, config).name == "mug-regrasp-lv-tl64-s0"
    longer = config.replace(rounds=16)
    assert run_folder("mug-regrasp-lv", "laptop", "runs", 0, longer).name == "mug-regrasp-lv-r16-tl64-s0"
    standard = run_config("mug-regrasp-lv", "laptop")
    assert run_folder("mug-regrasp-lv", "laptop", "runs", 0, standard).name == "mug-regrasp-lv-s0"
    # Results folders follow the run folders; another training seed never writes over seed 0's.
    from pydesc.cli_reproduce import _regrasp_out

    assert _regrasp_out("mug-regrasp-lv", None, 64) == "results/regrasp-lv-tl64"
    assert _regrasp_out("mug-regrasp-lv", 16, None) == "results/regrasp-lv-r16"
    assert _regrasp_out("mug-regrasp-lv", None, 64, train_seed=1) == "results/regrasp-lv-tl64-s1"
    assert _regrasp_out("mug-regrasp", None, None) == "results/regrasp"


def test_the_cli_names_the_missing_terminal_labels(tmp_path, capsys):
    from pydesc.cli import main

    args = ["reproduce", "regrasp", "--preset", "tiny", "--runs", str(tmp_path / "runs")]
    args += ["--out", str(tmp_path / "out"), "--episodes", "2", "--no-progress", "--temporary-labels", "8"]
    assert main(args) != 0
    assert "temporary_labels" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
