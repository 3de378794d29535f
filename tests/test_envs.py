"""The two-step environments on real settled, sensed scenes with the static oracles (no mocks)."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc.envs import (
    AFTERSTATE_DIM,
    PHASE_DONE,
    PHASE_GRASP,
    PHASE_PLACE,
    PLACE_SET_SIZE,
    MultiStepConfig,
    TwoStepConfig,
    TwoStepEnv,
    make,
    wilson_interval,
)
from pydesc.geometry import CandidateConfig

POOL = (0, 1, 2, 3, 4, 5)
"""Generator seeds of a small custom bottle pool (cached on disk after the first build)."""


def _env(**overrides) -> TwoStepEnv:
    settings = {"n_samples": 30, "pool": POOL}
    settings.update(overrides)
    return make("two-step-isolation", **settings)


def _random_episode(env: TwoStepEnv, rng: np.random.Generator, seed: int | None = None):
    """One uniform-grasp, uniform-place episode; returns (reward, last info, reset info)."""
    obs, reset_info = env.reset(seed=seed)
    obs, reward, terminated, truncated, info = env.step(int(rng.integers(len(obs["action_vectors"]))))
    if not terminated:
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(len(obs["action_vectors"]))))
    assert terminated and not truncated and obs["phase"] == PHASE_DONE
    return reward, info, reset_info


@pytest.fixture(scope="module")
def env() -> TwoStepEnv:
    return _env()


# ----------------------------------------------------------------------------- shapes and types


def test_reset_and_step_shapes_types_and_afterstates(env):
    obs, info = env.reset(seed=0)
    M, P = info["n_grasps"], info["n_places"]
    assert M > 0 and 0 < P <= PLACE_SET_SIZE and AFTERSTATE_DIM == 44
    assert obs["phase"] == PHASE_GRASP
    assert obs["action_images"].shape == (M, 12, 60, 60) and obs["action_images"].dtype == np.uint8
    assert obs["grasp_descriptors"].shape == (M, 12, 60, 60)
    assert obs["grasp_poses"].shape == (M, 4, 4) and obs["place_poses"].shape == (P, 4, 4)
    assert obs["place_onehots"].shape == (P, PLACE_SET_SIZE)
    np.testing.assert_array_equal(obs["place_onehots"].argmax(axis=1), obs["place_ids"])
    vectors = obs["action_vectors"]
    assert vectors.shape == (M, AFTERSTATE_DIM) and vectors.dtype == np.float32
    assert (vectors[:, 0] == 1).all() and (
        vectors[:, 1:] == 0
    ).all()  # [holding, placed, one-hot] = [1, 0, 0]
    assert not obs["state_vector"].any() and not obs["held_descriptor"].any()
    with pytest.raises(ValueError):  # a scene's arrays are shared by its episodes: read-only
        obs["grasp_descriptors"][0, 0, 0, 0] = 1

    # Find a grasp that holds the object (assume mode: any candidate with the object in the hand).
    for g in range(M):
        obs, reward, terminated, truncated, ginfo = env.step(g)
        if not terminated:
            break
        assert reward == 0.0 and ginfo["grasp_reason"] != "ok" and not ginfo["is_success"]
        assert not obs["held_descriptor"].any() and not obs["state_vector"].any()  # nothing held
        obs, info = env.reset(options={"new_scene": False})
    assert obs["phase"] == PHASE_PLACE and ginfo["grasp_success"] and ginfo["object_index"] == 0
    assert reward == 0.0 and not truncated
    assert obs["action_images"].shape == (P, 12, 60, 60)
    np.testing.assert_array_equal(obs["action_images"][P - 1], obs["grasp_descriptors"][g])
    np.testing.assert_array_equal(obs["held_descriptor"], obs["grasp_descriptors"][g])
    vectors = obs["action_vectors"]
    assert vectors.shape == (P, AFTERSTATE_DIM) and (vectors[:, 1] == 1).all() and not vectors[:, 0].any()
    np.testing.assert_array_equal(vectors[:, 2:], obs["place_onehots"])
    assert obs["state_vector"][0] == 1 and obs["state_vector"][1:].sum() == 0

    obs, reward, terminated, truncated, pinfo = env.step(P - 1)
    assert terminated and not truncated and obs["phase"] == PHASE_DONE
    assert isinstance(reward, float) and reward in (0.0, 1.0) and reward == float(pinfo["is_success"])
    assert pinfo["place_reason"] in ("ok", "collision", "tilt", "too high")
    assert obs["action_vectors"].shape == (0, AFTERSTATE_DIM) and obs["action_images"].shape[0] == 0
    expected = np.zeros(AFTERSTATE_DIM, np.float32)
    expected[1], expected[2 + pinfo["place_id"]] = 1, 1
    np.testing.assert_array_equal(obs["state_vector"], expected)


def test_failed_grasp_ends_the_episode_with_reward_zero_and_an_empty_state():
    env = _env(grasp_mode="antipodal")  # side grasps of a lying bottle often hit the table
    obs, info = env.reset(seed=0)
    for g in range(info["n_grasps"]):
        obs, reward, terminated, truncated, ginfo = env.step(g)
        if terminated:
            break
        obs, info = env.reset()
    assert terminated and not truncated and reward == 0.0 and obs["phase"] == PHASE_DONE
    assert not ginfo["grasp_success"] and not ginfo["is_success"]
    assert ginfo["grasp_reason"] in ("no object", "hand collision", "not antipodal")
    assert not obs["held_descriptor"].any() and not obs["state_vector"].any()
    assert obs["action_vectors"].shape == (0, AFTERSTATE_DIM)
    with pytest.raises(RuntimeError, match="ended"):
        env.step(0)


def test_float32_descriptors_and_config_defaults():
    cfg = TwoStepConfig()
    assert (cfg.category, cfg.split, cfg.scenario, cfg.grasp_mode, cfg.place_mode) == (
        "bottle",
        "train",
        "isolation",
        "assume",
        "static",
    )
    assert cfg.samples == 100 and TwoStepConfig(scenario="clutter").samples == 150
    assert cfg.episodes_per_scene == 20 and not cfg.shaped_reward
    obs, _ = _env(descriptor_dtype="float32").reset(seed=1)
    d = obs["grasp_descriptors"]
    assert d.dtype == np.float32 and 0.0 <= d.min() and d.max() <= 1.0


def test_clutter_scene_with_seven_objects():
    env = make("two-step-clutter", n_samples=30, pool=(0, 1, 2), episodes_per_scene=2)
    obs, info = env.reset(seed=0)
    assert len(info["object_ids"]) == 7 and all(0 <= i < 3 for i in info["pool_indices"])
    _, _, terminated, _, ginfo = env.step(0)
    assert ginfo["object_index"] is None or 0 <= ginfo["object_index"] < 7


# ----------------------------------------------------------------------------- policies


def _scripted_pair(env: TwoStepEnv) -> tuple[int, int] | None:
    from pydesc.envs.privileged import privileged_pair

    return privileged_pair(env)


def test_scripted_privileged_policy_succeeds_in_most_isolation_scenes():
    # The paper's 100 samples: with 30, a lying bottle often has no side grasp whose hand axis
    # lies along it (measured: 7/12 scenes solvable at 30 samples, 11/12 at 100).
    env = _env(episodes_per_scene=1, n_samples=100)
    results, no_pair = [], []
    for episode in range(12):
        _, info = env.reset(seed=100) if episode == 0 else env.reset()
        pair = _scripted_pair(env)
        if pair is None:
            no_pair.append(info["resting_face"])
            results.append(False)
            continue
        _, _, terminated, _, ginfo = env.step(pair[0])
        if terminated:
            results.append(False)
            continue
        _, reward, _, _, pinfo = env.step(pair[1])
        results.append(pinfo["is_success"] and reward == 1.0)
    rate = float(np.mean(results))
    print(f"scripted policy: {sum(results)}/{len(results)} = {rate:.2f}; faces without a pair: {no_pair}")
    assert rate >= 0.75


def test_random_policy_success_rate_is_low_like_the_paper():
    env = _env()
    rng = np.random.default_rng(0)
    rewards = [_random_episode(env, rng, seed=7 if i == 0 else None)[0] for i in range(200)]
    wins = int(np.sum(rewards))
    lo, hi = wilson_interval(wins, len(rewards))
    print(
        f"random policy (static): {wins}/{len(rewards)} = {wins / len(rewards):.3f}, 95% [{lo:.3f}, {hi:.3f}]"
    )
    assert env.scenes_used == 10  # 200 episodes / 20 per scene
    assert wins / len(rewards) < 0.15  # paper: 2 %; the task is not solvable by chance


def _upright_scene_env(**overrides) -> TwoStepEnv:
    """An env (paper's 100 samples) reset onto its first scene with an upright bottle."""
    env = _env(episodes_per_scene=1, n_samples=100, **overrides)
    _, info = env.reset(seed=100)
    while info["resting_face"] != "upright":
        _, info = env.reset()
    return env


def test_physics_modes_run_end_to_end_on_a_top_grasp_and_down_place():
    env = _upright_scene_env(grasp_mode="physics", place_mode="physics")
    pair = _scripted_pair(env)
    assert pair is not None
    _, _, terminated, _, ginfo = env.step(pair[0])
    assert not terminated and ginfo["grasp_reason"] == "ok"  # the simulated gripper lifted it
    _, reward, terminated, _, pinfo = env.step(pair[1])
    assert terminated and pinfo["place_reason"] == "ok" and reward == 1.0 and pinfo["tilt_deg"] < 20


def test_shaped_reward_falls_off_for_a_place_three_centimetres_too_high():
    env = _upright_scene_env(shaped_reward=True)
    grasp, place = _scripted_pair(env)
    slot = int(env.data.place_ids[place]) + 3  # same family, 3 cm higher (21 heights per family)
    assert slot // 21 == int(env.data.place_ids[place]) // 21
    higher = int(np.flatnonzero(env.data.place_ids == slot)[0])
    env.step(grasp)
    _, reward, _, _, info = env.step(higher)
    assert info["gap_m"] > 0.03 and info["place_reason"] == "too high" and not info["is_success"]
    assert reward == pytest.approx(np.exp(-50.0 * (info["gap_m"] - 0.02)))


def test_wilson_interval_known_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


# ----------------------------------------------------------------------------- scene reuse


def test_scene_is_reused_for_episodes_per_scene_then_replaced():
    env = _env(episodes_per_scene=3)
    rng = np.random.default_rng(1)
    infos = [_random_episode(env, rng, seed=3 if i == 0 else None)[2] for i in range(7)]
    assert [i["new_scene"] for i in infos] == [True, False, False, True, False, False, True]
    assert [i["episode_in_scene"] for i in infos] == [0, 1, 2, 0, 1, 2, 0]
    assert infos[0]["scene_seed"] == infos[2]["scene_seed"] != infos[3]["scene_seed"]
    assert env.scenes_used == 3
    data = env.data
    _, info = env.reset()
    assert env.data is data and not info["new_scene"]  # the same cloud, candidates and descriptors
    _, info = env.reset(options={"new_scene": True})
    assert env.data is not data and info["new_scene"]


def test_scenes_without_grasp_candidates_are_skipped_and_counted():
    # No sample can have 10^5 neighbours within 1 cm: every scene has zero candidates.
    env = _env(candidates=CandidateConfig(min_neighbours=100_000), max_scene_draws=3)
    with pytest.raises(RuntimeError, match="no grasp candidates"):
        env.reset(seed=0)
    assert env.skip_reasons["no grasp candidates"] == 3


# ----------------------------------------------------------------------------- bad input


def test_bad_actions_and_call_order_give_clear_errors():
    env = _env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    obs, info = env.reset(seed=0)
    M = info["n_grasps"]
    for bad, message in [
        (M, "out of range"),
        (-1, "out of range"),
        (float("nan"), "nan"),
        (np.float32(np.inf), "inf"),
        (1.5, "not an integer"),
        (True, "bool"),
        ("0", "str"),
        (np.array([0, 1]), "shape"),
        (None, "NoneType"),
    ]:
        with pytest.raises(ValueError, match=message):
            env.step(bad)
    assert env.step(np.int64(0))[0] is not None  # numpy integers and 0-d arrays are fine
    while True:
        _, _, terminated, _, _ = env.step(0)
        if terminated:
            break
    with pytest.raises(RuntimeError, match="ended"):
        env.step(0)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"bogus": 1})


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"scenario": "pile"}, "scenario"),
        ({"grasp_mode": "magic"}, "grasp_mode"),
        ({"place_mode": "assume"}, "place_mode"),
        ({"descriptor_dtype": "float16"}, "descriptor_dtype"),
        ({"episodes_per_scene": 0}, "episodes_per_scene"),
        ({"n_samples": 0}, "n_samples"),
        ({"pool": ()}, "pool"),
        ({"pool": ("a",)}, "pool"),
        ({"split": "val"}, "split"),
        ({"camera_target_z": float("nan")}, "camera_target_z"),
        ({"camera_target_z": 2.0}, "camera_target_z"),
    ],
)
def test_bad_config_values_are_rejected(overrides, message):
    with pytest.raises(ValueError, match=message):
        TwoStepConfig(**overrides)


def test_unknown_environment_id():
    with pytest.raises(ValueError, match="two-step-isolation"):
        make("multi-step-clutter")


# ----------------------------------------------------------------------------- determinism


def test_same_seed_same_scenes_candidates_and_outcomes():
    def run(seed: int) -> list:
        env = _env(episodes_per_scene=2)
        rng = np.random.default_rng(5)
        trace = []
        for i in range(5):
            reward, info, reset_info = _random_episode(env, rng, seed=seed if i == 0 else None)
            trace.append(
                (reset_info["scene_seed"], reset_info["pool_indices"], reward, info.get("place_reason"))
            )
            trace.append(env.data.candidates.poses.tobytes() + env.data.descriptors.tobytes())
        return trace

    first = run(11)
    assert first == run(11)
    assert first != run(12)


def test_a_non_finite_in_hand_pose_from_the_simulator_is_flagged_and_discarded(env, monkeypatch):
    # A simulator that blows up returns NaN poses; no real scene does that on demand, so the
    # oracle's outcome is replaced by one with a NaN in-hand pose (everything else is real).
    import dataclasses

    obs, _ = env.reset(seed=3, options={"new_scene": True})
    oracle = env.data.grasp_oracle
    real = oracle.outcome

    def blown_up(*args, **kwargs):
        out = real(*args, **kwargs)
        nan_pose = np.full((4, 4), np.nan)
        return dataclasses.replace(out, success=True, T_hand_object=nan_pose, object_index=0)

    monkeypatch.setattr(oracle, "outcome", blown_up)
    obs, reward, terminated, truncated, info = env.step(0)
    assert terminated and reward == 0.0 and not truncated
    assert info["discarded"] and info["grasp_reason"] == "non-finite in-hand pose"
    assert not info["grasp_success"] and obs["phase"] == PHASE_DONE
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(0)


def test_camera_target_z_aims_both_environments_cameras():
    # The one knob a training run's JSON config can turn (``env.camera_target_z``): it replaces
    # the height of the sensing config's target and nothing else.
    assert TwoStepConfig().sensing.sensor.target == (0.0, 0.0, 0.0)  # paper: the table centre
    for env_id in ("two-step-clutter", "multi-step-isolation"):
        config = make(env_id, camera_target_z=0.08).config
        assert config.sensing.sensor.target == (0.0, 0.0, 0.08)
        assert config.sensing.sensor.distance_m == 0.5 and config.sensing.sensor.elevation_deg == 45.0
    with pytest.raises(ValueError, match="camera_target_z"):
        MultiStepConfig(camera_target_z=-1.0)
