"""The multi-step (regrasp) environment and the target box, on real settled, sensed scenes (no mocks
except where a test forces re-sensing to find nothing)."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc._core import GeometryError
from pydesc.envs import scenes as env_scenes
from pydesc.envs.multi_step import (
    ACTION_DIM,
    N_FINAL,
    N_PLACE_SLOTS,
    N_STATE_FLAGS,
    N_TEMPORARY,
    STATE_DIM,
    MultiStepEnv,
    good_temporary_place,
    make_multi_step,
)
from pydesc.envs.two_step import PHASE_DONE, PHASE_GRASP, PHASE_PLACE
from pydesc.sim.box import FINAL_HEIGHTS_M, BoxConfig, BoxPlaceChecker, box_parts, final_place_set
from pydesc.sim.places import place_set

POOL = (0, 1, 2, 3, 4, 5)
"""Generator seeds of a small custom bottle pool (cached on disk after the first build)."""


def _env(**overrides) -> MultiStepEnv:
    settings = {"category": "bottle", "pool": POOL, "n_samples": 100}
    settings.update(overrides)
    return make_multi_step("multi-step-isolation", **settings)


def _top_grasp_and_final_place(env: MultiStepEnv, obs) -> tuple[int, int] | None:
    """A (grasp, place) pair, found with the privileged previews: a top grasp that puts the object
    upright into the box."""
    finals = [j for j, s in enumerate(obs["place_ids"]) if s >= N_TEMPORARY]
    for g, P in enumerate(obs["grasp_poses"]):
        if P[2, 0] > -0.9 or not env.preview_grasp(g).success:
            continue
        for j in finals:
            if env.preview_place(j, grasp_index=g).success:
                return g, j
    return None


def _lay_down_then_stand_up(env: MultiStepEnv, obs) -> tuple[int, int] | None:
    """A (grasp, temporary place) pair that stands a lying object upright at the start spot: a grasp
    from above whose hand axis lies along the object's axis, then a sideways place."""
    up = env.scene.poses[0][:3, 2]
    temporary = [j for j, s in enumerate(obs["place_ids"]) if s < N_TEMPORARY]
    for g, P in enumerate(obs["grasp_poses"]):
        if P[2, 0] > -0.8 or abs(P[:3, 2] @ up) < 0.9 or not env.preview_grasp(g).success:
            continue
        for j in temporary:
            out = env.preview_place(j, grasp_index=g)
            if out.success and out.tilt_deg < 5.0:
                return g, j
    return None


# ----------------------------------------------------------------------------- the box


def test_box_geometry_and_final_place_set():
    box = BoxConfig()
    parts = {p.name: p for p in box_parts(box)}
    assert set(parts) == {"floor", "wall+x", "wall-x", "wall+y", "wall-y"}
    cx, cy = box.centre_xy_m
    # Inner faces 8 cm from the centre, walls 10 cm high, floor top at 5 mm.
    wall = parts["wall+x"]
    assert wall.centre[0] - wall.half_extents[0] == pytest.approx(cx + 0.08)
    assert wall.centre[2] + wall.half_extents[2] == pytest.approx(0.10)
    assert parts["wall-y"].centre[1] + parts["wall-y"].half_extents[1] == pytest.approx(cy - 0.08)
    assert box.floor_top_z == pytest.approx(0.005)
    assert all(p.centre[2] - p.half_extents[2] == pytest.approx(0.0) for p in parts.values())
    poses = final_place_set(box)
    assert poses.shape == (N_FINAL, 4, 4) and len(FINAL_HEIGHTS_M) == N_FINAL
    np.testing.assert_allclose(poses[:, :3, 0], np.tile([0.0, 0.0, -1.0], (N_FINAL, 1)))  # hand down
    with pytest.raises(ValueError, match="BoxConfig"):
        BoxConfig(wall_height_m=0.001)


# ----------------------------------------------------------------------------- final places


def test_a_side_grasp_cannot_place_an_upright_bottle_into_the_box():
    env = _env()
    obs, info = env.reset(seed=0, options={"face": "upright"})
    assert info["resting_face"] == "upright"
    finals = [j for j, s in enumerate(obs["place_ids"]) if s >= N_TEMPORARY]
    poses = obs["grasp_poses"]
    side = [g for g, P in enumerate(poses) if abs(P[2, 0]) < 0.2 and env.preview_grasp(g).success]
    assert len(side) >= 5
    for g in side[:20]:
        for j in finals:
            out = env.preview_place(j, grasp_index=g)
            assert not out.success and out.reason in ("collision", "tilt", "outside box")
    # The rule: a sideways hand over the box is never a final place, whatever else holds.
    scene = env.scene
    checker = BoxPlaceChecker(scene)
    T_ho = np.linalg.inv(obs["grasp_poses"][side[0]]) @ scene.poses[0]
    sideways = place_set(BoxConfig().centre_xy_m, [0.1], families=("side",))[0]
    assert checker.outcome(0, T_ho, sideways).reason == "not hand down"


def test_a_top_grasp_puts_an_upright_bottle_into_the_box():
    env = _env()
    obs, _ = env.reset(seed=0, options={"face": "upright"})
    pair = _top_grasp_and_final_place(env, obs)
    assert pair is not None
    obs, reward, terminated, truncated, info = env.step(pair[0])
    assert (reward, terminated, truncated, obs["phase"]) == (0.0, False, False, PHASE_PLACE)
    assert obs["state_vector"][0] == 1.0 and obs["state_image"].any()
    assert not obs["action_images"].any()  # place actions have no image
    obs, reward, terminated, truncated, info = env.step(pair[1])
    assert reward == 1.0 and terminated and not truncated and info["is_success"]
    assert info["action_kind"] == "final place" and info["place_reason"] == "ok"
    assert info["tilt_deg"] <= 20.0 and 0.0 < info["gap_m"] <= 0.03
    state = obs["state_vector"]
    assert state[2] == 1.0 and state[3] == 1.0 and state[N_STATE_FLAGS + info["place_id"]] == 1.0


# ----------------------------------------------------------------------------- regrasping


def test_a_lying_bottle_is_stood_up_by_a_temporary_place_then_put_into_the_box():
    env = _env()
    obs, info = env.reset(seed=0, options={"face": "+x"})
    assert env.scene.up_tilt_deg()[0] > 70.0
    assert _top_grasp_and_final_place(env, obs) is None  # not in one grasp and place
    first = _lay_down_then_stand_up(env, obs)
    assert first is not None
    obs, reward, terminated, _, _ = env.step(first[0])
    assert not terminated
    R_held = env._ep().held.T_hand_object[:3, :3]
    assert np.abs(R_held.T @ R_held - np.eye(3)).max() < 1e-12  # exactly rigid in-hand pose
    obs, reward, terminated, truncated, info = env.step(first[1])
    assert (reward, terminated, truncated) == (0.0, False, False)
    assert info["action_kind"] == "temporary place" and info["n_grasps"] > 0
    assert obs["phase"] == PHASE_GRASP and env.scene.up_tilt_deg()[0] < 5.0  # upright, re-sensed
    # The object's new pose is exactly rigid: repeated regrasps compose poses (settled ones from
    # float32 physics among them) and would drift off SO(3) until the place oracle refused them.
    R = env.scene.poses[0][:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12
    assert obs["state_vector"][1] == 1.0 and obs["state_vector"][0] == 0.0
    second = _top_grasp_and_final_place(env, obs)
    assert second is not None
    env.step(second[0])
    obs, reward, terminated, truncated, info = env.step(second[1])
    assert reward == 1.0 and terminated and info["is_success"] and info["actions"] == 4


def test_the_action_cap_truncates_and_an_empty_resensing_ends_the_episode(monkeypatch):
    env = _env(max_actions=2)
    obs, _ = env.reset(seed=0, options={"face": "+x"})
    first = _lay_down_then_stand_up(env, obs)
    assert first is not None
    env.step(first[0])
    obs, reward, terminated, truncated, _ = env.step(first[1])
    assert truncated and not terminated and obs["phase"] == PHASE_DONE
    assert len(obs["action_vectors"]) == 0
    with pytest.raises(RuntimeError, match="ended"):
        env.step(0)

    env = _env()
    obs, _ = env.reset(seed=0, options={"face": "+x"})

    def nothing(*args, **kwargs):
        raise GeometryError("no candidates")

    # Re-sampling goes through the shared describe_grasps helper of pydesc.envs.scenes.
    monkeypatch.setattr(env_scenes, "sample_grasp_candidates", nothing)
    env.step(first[0])
    obs, reward, terminated, truncated, info = env.step(first[1])
    assert terminated and reward == 0.0 and info["no_grasps"] and obs["phase"] == PHASE_DONE


# ----------------------------------------------------------------------------- API


def test_observation_shapes_and_vectors():
    env = _env()
    obs, info = env.reset(seed=3)
    assert STATE_DIM == 53 and ACTION_DIM == 51 and N_PLACE_SLOTS == 48
    M = len(obs["grasp_poses"])
    assert obs["state_vector"].shape == (STATE_DIM,) and not obs["state_vector"].any()
    assert obs["action_vectors"].shape == (M, ACTION_DIM) and obs["action_images"].shape[0] == M
    assert (obs["action_vectors"][:, 0] == 1).all() and not obs["state_image"].any()
    P = info["n_places"]
    assert obs["place_poses"].shape == (P, 4, 4) and (obs["place_ids"][-N_FINAL:] >= N_TEMPORARY).all()
    with pytest.raises(ValueError):
        obs["state_vector"][0] = 1.0  # read-only


def test_bad_actions_and_call_order_give_clear_errors():
    env = _env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="out of range"):
        env.step(len(obs["action_vectors"]))
    with pytest.raises(ValueError, match="grasp index"):
        env.step(True)
    with pytest.raises(RuntimeError, match="nothing is held"):
        env.preview_place(0)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"scene": 1})
    with pytest.raises(ValueError, match="face"):
        env.reset(options={"face": "sideways"})
    with pytest.raises(ValueError, match="place_mode"):
        _env(place_mode="sticky")
    with pytest.raises(ValueError, match="max_actions"):
        _env(max_actions=1)
    with pytest.raises(ValueError, match="env_id"):
        make_multi_step("multi-step-clutter")


def test_same_seed_same_episode():
    def run() -> list:
        env = _env()
        obs, info = env.reset(seed=11)
        trace = [info["object_id"], obs["grasp_poses"].copy()]
        rng = np.random.default_rng(0)
        for _ in range(4):
            obs, reward, terminated, truncated, info = env.step(int(rng.integers(len(obs["action_vectors"]))))
            trace += [reward, info.get("place_reason", info.get("grasp_reason")), obs["state_vector"].copy()]
            if terminated or truncated:
                break
        return trace

    a, b = run(), run()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


def test_physics_places_a_top_grasp_into_the_real_box_and_not_a_side_grasp():
    env = _env(place_mode="physics")
    obs, _ = env.reset(seed=0, options={"face": "upright"})
    finals = [j for j, s in enumerate(obs["place_ids"]) if s >= N_TEMPORARY]
    side = next(
        g for g, P in enumerate(obs["grasp_poses"]) if abs(P[2, 0]) < 0.2 and env.preview_grasp(g).success
    )
    assert not any(env.preview_place(j, grasp_index=side).success for j in finals)
    pair = _top_grasp_and_final_place(env, obs)
    assert pair is not None
    env.step(pair[0])
    _, reward, terminated, _, info = env.step(pair[1])
    assert reward == 1.0 and terminated and info["place_reason"] == "ok" and info["tilt_deg"] < 20.0


def test_physics_regrasp_resettles_the_object_after_a_temporary_place():
    env = _env(place_mode="physics")
    obs, _ = env.reset(seed=0, options={"face": "+x"})
    first = _lay_down_then_stand_up(env, obs)
    assert first is not None
    env.step(first[0])
    obs, reward, terminated, truncated, info = env.step(first[1])
    assert not terminated and obs["phase"] == PHASE_GRASP
    lowest = float(env.scene.world_vertices(0)[:, 2].min())
    assert env.scene.up_tilt_deg()[0] < 20.0 and abs(lowest) < 0.005  # settled on the table
    second = _top_grasp_and_final_place(env, obs)
    assert second is not None
    env.step(second[0])
    _, reward, terminated, _, info = env.step(second[1])
    assert reward == 1.0 and info["is_success"]


def test_a_mug_lying_on_its_side_is_regrasped_into_the_box():
    env = _env(category="mug", pool=(0, 1, 2, 3))
    obs, _ = env.reset(seed=0, options={"face": "-y"})
    assert env.scene.up_tilt_deg()[0] > 70.0
    first = _lay_down_then_stand_up(env, obs)
    assert first is not None
    _, _, _, _, grasp_info = env.step(first[0])
    obs, _, terminated, _, info = env.step(first[1])
    assert not terminated and env.scene.up_tilt_deg()[0] < 5.0
    # What the trainer counts as a temporary place (its learning curve's non-goal places).
    assert good_temporary_place(info) and not good_temporary_place(grasp_info)
    second = _top_grasp_and_final_place(env, obs)
    assert second is not None
    env.step(second[0])
    _, reward, terminated, _, info = env.step(second[1])
    assert reward == 1.0 and terminated and info["is_success"] and not good_temporary_place(info)


def test_nearest_rigid_projects_drifted_rotations_onto_so3():
    from scipy.spatial.transform import Rotation

    from pydesc.sim.collision import check_pose, nearest_rigid

    rng = np.random.default_rng(0)
    for _ in range(50):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        T[:3, 3] = rng.normal(size=3)
        drifted = T.copy()
        drifted[:3, :3] += rng.normal(scale=1e-5, size=(3, 3))  # far past check_pose's 1e-6
        with pytest.raises(ValueError, match="SO\\(3\\)"):
            check_pose(drifted, "T")
        fixed = nearest_rigid(drifted)
        check_pose(fixed, "T")
        assert np.abs(fixed[:3, :3] - T[:3, :3]).max() < 1e-4 and np.array_equal(fixed[:3, 3], T[:3, 3])
        assert np.allclose(nearest_rigid(T), T, atol=1e-12)  # a rigid pose is left as it is


# ----------------------------------------------------------------------------- the paper's checks vs ours


def _final_outcomes(env: MultiStepEnv, obs, walls: bool, max_grasps: int = 25):
    """Static box outcomes of the first ``max_grasps`` top grasps × all final places, by a checker
    with or without the walls, on the env's current scene."""
    scene = env.scene
    checker = BoxPlaceChecker(scene, env.config.box, env.config.place, static_walls=walls)
    finals = [P for P, s in zip(obs["place_poses"], obs["place_ids"]) if s >= N_TEMPORARY]
    out = {}
    tops = [g for g, P in enumerate(obs["grasp_poses"]) if P[2, 0] < -0.9 and env.preview_grasp(g).success]
    for g in tops[:max_grasps]:
        held = env.preview_grasp(g)
        for j, T_wh in enumerate(finals):
            out[g, j] = checker.outcome(held.object_index, held.T_hand_object, T_wh)
    return out


def test_without_walls_the_static_box_check_only_drops_the_wall_failures():
    # An upright mug, top-grasped at its rim, hangs off-centre under a hand at the box centre: with
    # walls some final places hit them or overhang; the paper's check (floor only) keeps every
    # other check and every success.
    env = _env(category="mug", pool=(0, 1, 2, 3))
    obs, _ = env.reset(seed=0, options={"face": "upright"})
    walled, open_ = _final_outcomes(env, obs, True), _final_outcomes(env, obs, False)
    assert walled.keys() == open_.keys() and len(walled) > 0
    freed = 0
    for key, w in walled.items():
        o = open_[key]
        assert not any(c.startswith(("box/wall", "hand/box/wall")) for c in o.collisions)
        assert o.reason != "outside box"
        if w.success:
            assert o == w  # a success stays one, with the same tilt and gap
        wall_only = w.reason == "outside box" or (
            w.reason == "collision" and all("box/wall" in c for c in w.collisions)
        )
        if not wall_only and not w.success:
            assert o.reason == w.reason  # failures for other reasons stay
        freed += wall_only and o.success
    assert freed > 0, "no final place of this mug was stopped by the walls alone"
    # The env's default is the paper's check, and the strict one is one flag away.
    assert not env.config.static_box_walls and not env._ep().current.box_checker.static_walls
    strict = _env(static_box_walls=True)
    strict.reset(seed=0, options={"face": "upright"})
    assert strict._ep().current.box_checker.static_walls


def test_temporary_places_fail_only_on_collision_or_height_unless_upright_is_asked():
    # The same lying bottle (same seed) in the paper's rule and in our stricter one.
    paper, strict = _env(), _env(temporary_upright=True)
    obs, _ = paper.reset(seed=0, options={"face": "+x"})
    obs_strict, _ = strict.reset(seed=0, options={"face": "+x"})
    np.testing.assert_array_equal(obs["grasp_poses"], obs_strict["grasp_poses"])
    temporary = [j for j, s in enumerate(obs["place_ids"]) if s < N_TEMPORARY]
    grasps = [g for g in range(len(obs["grasp_poses"])) if paper.preview_grasp(g).success][:15]
    tilted_successes = 0
    for g in grasps:
        for j in temporary:
            p, s = paper.preview_place(j, grasp_index=g), strict.preview_place(j, grasp_index=g)
            assert (p.tilt_deg, p.gap_m, p.collisions) == (s.tilt_deg, s.gap_m, s.collisions)
            assert p.success == (not p.collisions and p.gap_m <= paper.config.place.max_gap_m)
            if s.reason == "tilt":
                tilted_successes += p.success
            else:
                assert p.success == s.success and p.reason == s.reason
    assert tilted_successes > 0
    # A tilted temporary place goes on to a re-sensed grasp phase with the object touching the table.
    for g in grasps:
        for j in temporary:
            out = paper.preview_place(j, grasp_index=g)
            if out.success and out.tilt_deg > 45.0:
                paper.step(g)
                next_obs, reward, terminated, _, info = paper.step(j)
                assert (reward, terminated, next_obs["phase"]) == (0.0, False, PHASE_GRASP)
                assert info["place_reason"] == "ok" and info["tilt_deg"] > 45.0
                vertices = paper.scene.models[0].vertices
                T = paper.scene.poses[0]
                assert (vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min() == pytest.approx(0.0, abs=1e-9)
                return
    pytest.fail("no temporary place left the lying bottle tilted")


def test_the_check_flags_must_be_bools():
    for name in ("temporary_upright", "static_box_walls"):
        with pytest.raises(ValueError, match=name):
            _env(**{name: "yes"})
