"""The static grasp and place oracle with real python-fcl on generated, SAPIEN-settled scenes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pydesc.geometry import HandGeometry, sample_grasp_candidates
from pydesc.objects.generator import generate_bottle, generate_mug
from pydesc.sim.collision import check_pose, scene_collision
from pydesc.sim.grasps import GraspConfig, grasp_oracle, reach_grasp, surface_samples
from pydesc.sim.hand import BODY_LENGTH_M, closing_region, hand_boxes, inner_aperture_m
from pydesc.sim.places import (
    TWO_STEP_PLACE_HEIGHTS_M,
    PlaceConfig,
    free_table_spot,
    place_oracle,
    place_set,
    reach_place,
    remove_table_collisions,
    start_spot,
    temporary_place_set,
    two_step_place_set,
    two_step_place_slot,
)
from pydesc.sim.scenes import SettledScene, make_clutter_scene, make_isolation_scene
from pydesc.sim.sensing import sense_scene
from tests.hand_poses import R_SIDE, R_TOP, hand_pose

HAND = HandGeometry()
R_SIDE_AXIS_FLAT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # closing vertical


@pytest.fixture(scope="module")
def scene() -> SettledScene:
    """An upright bottle (seed 7, about 16 cm tall, body radius about 2.9 cm) at the table centre."""
    return make_isolation_scene(generate_bottle(7), seed=0, face="upright")


@pytest.fixture(scope="module")
def spot(scene) -> np.ndarray:
    return free_table_spot(scene, seed=0)


def _top_grasp(scene) -> np.ndarray:
    """Palm 1 cm above the cap, fingers reaching 6 cm down around the neck and shoulder."""
    return hand_pose(R_TOP, [0.0, 0.0, scene.models[0].height_m + 0.01])


def _side_grasp(R: np.ndarray, z: float = 0.095) -> np.ndarray:
    """Palm 5 cm from the bottle axis on −x, fingertips 1 cm past the axis, at height ``z``."""
    return hand_pose(R, [-0.05, 0.0, z])


def _expected_gap(scene, T_hand_object, T_world_hand) -> float:
    T = T_world_hand @ T_hand_object
    return float((scene.models[0].vertices @ T[2, :3] + T[2, 3]).min())


# ----------------------------------------------------------------------------- hand model


def test_hand_boxes_match_the_hand_geometry():
    boxes = {b.name: b for b in hand_boxes(HAND)}
    assert set(boxes) == {"finger+y", "finger-y", "palm", "body"}
    finger = boxes["finger+y"]
    np.testing.assert_allclose(finger.half_extents, [HAND.depth / 2, HAND.finger_width / 2, HAND.half_height])
    # Fully open, the fingers' inner faces are the 8.5 cm aperture apart and the outer faces 10.5 cm.
    assert finger.T_hand_box[1, 3] - finger.half_extents[1] == pytest.approx(inner_aperture_m(HAND) / 2)
    assert finger.T_hand_box[1, 3] + finger.half_extents[1] == pytest.approx(HAND.outer_width / 2)
    body = boxes["body"]
    assert body.T_hand_box[0, 3] + body.half_extents[0] == pytest.approx(-HAND.palm_thickness)
    assert 2 * body.half_extents[0] == pytest.approx(BODY_LENGTH_M)
    closed = {b.name: b for b in hand_boxes(HAND, opening_m=0.03)}["finger-y"]
    assert closed.T_hand_box[1, 3] + closed.half_extents[1] == pytest.approx(-0.015)
    region = closing_region(HAND)
    np.testing.assert_allclose(region.half_extents, [0.03, 0.0425, 0.02])
    with pytest.raises(ValueError, match="opening_m"):
        hand_boxes(HAND, opening_m=0.2)


# ----------------------------------------------------------------------------- grasps


def test_top_grasp_assume_finds_the_bottle_and_attaches_it_rigidly(scene):
    T = _top_grasp(scene)
    out = reach_grasp(scene, T, "assume")
    assert out.success and out.object_index == 0 and out.reason == "ok" and out.mode == "assume"
    np.testing.assert_allclose(T @ out.T_hand_object, scene.poses[0], atol=1e-12)


def _rotation_error(T: np.ndarray) -> float:
    R = np.asarray(T)[:3, :3]
    return float(np.abs(R.T @ R - np.eye(3)).max())


def test_a_hand_pose_at_the_edge_of_so3_gives_a_rigid_in_hand_pose_that_places(scene, spot):
    # Settled poses from float32 physics sit up to ~1e-6 off SO(3); an in-hand pose composed
    # from one once landed at 1.02e-6, past check_pose's 1e-6, and stopped a training run at a
    # place query (2026-12-24). The oracle projects the in-hand pose onto SO(3). Here the drift
    # is put into the hand pose, which the oracle composes the same way.
    T = _top_grasp(scene)
    stretch = np.eye(3) + np.diag([4.9e-7, -4.9e-7, 4.9e-7])  # RᵀR off by ≈ 9.8e-7: still accepted
    T[:3, :3] = T[:3, :3] @ stretch
    check_pose(T, "T")
    assert _rotation_error(np.linalg.inv(T) @ scene.poses[0]) > 9e-7  # what the oracle composes
    out = reach_grasp(scene, T, "assume")
    assert out.success and out.T_hand_object is not None
    assert _rotation_error(out.T_hand_object) < 1e-12
    np.testing.assert_allclose(T @ out.T_hand_object, scene.poses[0], atol=1e-6)
    outcomes = [reach_place(scene, 0, out.T_hand_object, P) for P in two_step_place_set(spot)[:21]]
    assert any(o.success for o in outcomes)  # and no "not a proper rigid transform" on the way


def test_check_pose_names_how_far_a_pose_is_off_so3():
    T = np.eye(4)
    T[:3, :3] *= 1.0 + 2e-6
    with pytest.raises(ValueError, match=r"T_x.*SO\(3\).*RᵀR − I\| = 4e-06 \(tolerance 1e-6\)"):
        check_pose(T, "T_x")


def test_top_grasp_then_down_place_at_the_right_height_succeeds_and_too_high_or_low_fail(scene, spot):
    grasp = reach_grasp(scene, _top_grasp(scene), "assume")
    places = two_step_place_set(spot)[:21]  # the down family
    gaps = np.array([_expected_gap(scene, grasp.T_hand_object, P) for P in places])
    good = int(np.flatnonzero((gaps > 0.0) & (gaps <= 0.03))[0])
    out = reach_place(scene, 0, grasp.T_hand_object, places[good])
    assert out.success and out.reason == "ok" and out.reward == 1.0
    assert out.tilt_deg < 1.0 and 0.0 < out.gap_m <= 0.03
    assert out.gap_m == pytest.approx(gaps[good], abs=1e-9)

    too_high = places[good].copy()
    too_high[2, 3] += 0.10  # the same place 10 cm higher
    out = reach_place(scene, 0, grasp.T_hand_object, too_high)
    assert not out.success and out.reason == "too high" and out.reward == 0.0
    assert out.gap_m == pytest.approx(gaps[good] + 0.10, abs=1e-9)

    too_low = places[good].copy()
    too_low[2, 3] -= gaps[good] + 0.02  # the bottle's base 2 cm inside the table
    out = reach_place(scene, 0, grasp.T_hand_object, too_low)
    assert not out.success and out.reason == "collision" and "table" in out.collisions
    assert out.gap_m == pytest.approx(-0.02, abs=1e-9)


def test_shaped_reward_falls_off_beyond_two_centimetres(scene, spot):
    grasp = reach_grasp(scene, _top_grasp(scene), "assume")
    shaped = PlaceConfig(shaped_reward=True)
    for P in two_step_place_set(spot)[:21]:
        out = reach_place(scene, 0, grasp.T_hand_object, P, config=shaped)
        if out.reason in ("ok", "too high"):
            expected = 1.0 if out.gap_m <= 0.02 else np.exp(-50.0 * (out.gap_m - 0.02))
            assert out.reward == pytest.approx(expected)


def test_side_grasp_places_upright_only_with_the_hand_axis_along_the_object_axis(scene, spot):
    side_places = two_step_place_set(spot)[21:]
    right = reach_grasp(scene, _side_grasp(R_SIDE), "assume")
    reasons = [reach_place(scene, 0, right.T_hand_object, P).reason for P in side_places]
    assert "ok" in reasons and "tilt" not in reasons

    wrong = reach_grasp(scene, _side_grasp(R_SIDE_AXIS_FLAT), "assume")
    assert wrong.success
    outs = [reach_place(scene, 0, wrong.T_hand_object, P) for P in side_places]
    # The bottle ends lying on its side: every place that does not collide fails the tilt check.
    assert {o.reason for o in outs} <= {"tilt", "collision"} and any(o.reason == "tilt" for o in outs)
    assert all(o.tilt_deg == pytest.approx(90.0, abs=1.0) for o in outs)


def test_antipodal_side_grasp_through_the_axis_no_object_and_hand_collision(scene):
    ok = reach_grasp(scene, _side_grasp(R_SIDE), "antipodal")
    assert ok.success and ok.object_index == 0 and ok.mode == "antipodal"

    turned_away = _side_grasp(np.diag([-1.0, -1.0, 1.0]))  # approach −x: fingers point away from it
    out = reach_grasp(scene, turned_away, "antipodal")
    assert not out.success and out.reason == "no object" and out.object_index is None

    into_table = _side_grasp(R_SIDE, z=0.01)  # fingers span z ∈ [−1, 3] cm
    out = reach_grasp(scene, into_table, "antipodal")
    assert not out.success and out.reason == "hand collision" and out.object_index == 0
    assert reach_grasp(scene, into_table, "assume").success  # the paper's mode ignores collisions


def test_antipodal_rejects_fingers_closing_on_the_sloping_shoulder(scene):
    # From the top, the closing region reaches from 1 cm above the cap down to just below the
    # shoulder: the widest points the fingers meet are on the shoulder, whose normals tilt up far more
    # than 15°, so the fingers would slip up. The hand itself touches nothing.
    T = _top_grasp(scene)
    assert not scene_collision(scene).hand_collisions(T).any
    out = reach_grasp(scene, T, "antipodal")
    assert not out.success and out.reason == "not antipodal" and out.object_index == 0
    # With a 40° cone the same contacts hold: the test is the friction cone, not the contact search.
    assert reach_grasp(scene, T, "antipodal", GraspConfig(friction_cone_deg=40.0)).success


def test_surface_samples_are_deterministic_on_the_surface_with_outward_normals(scene):
    model = scene.models[0]
    p1, n1 = surface_samples(model, 500, seed=3)
    p2, n2 = surface_samples(model, 500, seed=3)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(n1, n2)
    np.testing.assert_allclose(np.linalg.norm(n1, axis=1), 1.0, atol=1e-9)
    # A bottle is star-shaped about its axis: on the body the normal points away from the axis.
    body = (p1[:, 2] > 0.07) & (p1[:, 2] < 0.10) & (np.hypot(p1[:, 0], p1[:, 1]) > 0.02)
    assert body.sum() > 20
    assert (np.einsum("ij,ij->i", p1[body, :2], n1[body, :2]) > 0).all()


# ----------------------------------------------------------------------------- place sets


def _is_rigid(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return bool(
        np.allclose(R.T @ R, np.eye(3))
        and np.isclose(np.linalg.det(R), 1.0)
        and np.allclose(T[3], [0, 0, 0, 1])
    )


def test_two_step_place_set_has_42_rigid_poses_with_the_grasp_frame_at_the_heights(spot):
    P = two_step_place_set(spot)
    assert P.shape == (42, 4, 4)
    assert all(_is_rigid(T) for T in P)
    grasp_frame = P[:, :3, 3] + (HAND.depth - 0.04) * P[:, :3, 0]  # 4 cm behind the fingertips
    np.testing.assert_allclose(grasp_frame[:, :2], np.broadcast_to(spot, (42, 2)), atol=1e-12)
    heights = np.round(np.arange(0.05, 0.2501, 0.01), 6)
    np.testing.assert_allclose(grasp_frame[:, 2], np.concatenate([heights, heights]), atol=1e-12)
    np.testing.assert_allclose(P[:21, :3, 0], np.broadcast_to([0, 0, -1.0], (21, 3)))  # down
    np.testing.assert_allclose(P[21:, :3, 2], np.broadcast_to([0, 0, 1.0], (21, 3)))  # side: z up
    assert np.allclose(P[21:, 2, 0], 0.0)  # side: approach horizontal
    assert temporary_place_set(spot).shape == (32, 4, 4)
    # Each slot's name is its pose: the family from the approach, the height from the grasp frame.
    for slot, T in enumerate(P):
        family, height = two_step_place_slot(slot)
        assert family == ("down" if np.isclose(T[2, 0], -1.0) else "side")
        assert height == pytest.approx(grasp_frame[slot, 2], abs=1e-12)
    with pytest.raises(ValueError, match="slot"):
        two_step_place_slot(42)
    assert not TWO_STEP_PLACE_HEIGHTS_M.flags.writeable


def test_temporary_place_back_at_the_start_spot_puts_the_bottle_where_it_was(scene):
    # Multi-step: a temporary place at the start spot (5–20 cm) with the top grasp's own rotation
    # can put the bottle down where it stood; its settled copy does not count as an obstacle.
    grasp = reach_grasp(scene, _top_grasp(scene), "assume")
    here = start_spot(scene, 0)
    np.testing.assert_allclose(here, scene.poses[0, :2, 3], atol=2e-3)
    outs = [reach_place(scene, 0, grasp.T_hand_object, P) for P in temporary_place_set(here)[:16]]
    assert [o.reason for o in outs].count("ok") == 3  # gaps of ~6, 16 and 26 mm
    with pytest.raises(ValueError, match="index"):
        start_spot(scene, 1)


def test_table_filter_removes_exactly_the_poses_whose_hand_hits_the_table(scene, spot):
    # Heights from 5 mm up: some down hands reach into the table, some side hands' bodies do too.
    poses = place_set(spot, np.arange(0.005, 0.25, 0.01))
    kept, keep = remove_table_collisions(poses)
    assert 0 < len(kept) < len(poses) and keep.sum() == len(kept)
    world = scene_collision(scene)
    fcl_hits = np.array([world.hand_collisions(T).table for T in poses])
    np.testing.assert_array_equal(keep, ~fcl_hits)  # the analytic filter agrees with fcl
    # Down hands go when the fingertips (grasp frame − 4 cm) are below the table; side hands when the
    # 6 cm body (grasp frame − 3 cm) is.
    n = len(poses) // 2
    heights = poses[:n, 2, 3] - (HAND.depth - 0.04)
    np.testing.assert_array_equal(keep[:n], heights - 0.04 > 0)
    np.testing.assert_array_equal(keep[n:], poses[n:, 2, 3] - 0.03 > 0)
    # The paper's set starts high enough that nothing is removed with this hand.
    assert remove_table_collisions(two_step_place_set(spot))[1].all()


def test_free_table_spot_is_clear_of_the_object_and_deterministic(scene):
    a = free_table_spot(scene, seed=5)
    assert np.array_equal(a, free_table_spot(scene, seed=5))
    xy = scene.world_vertices(0)[:, :2]
    assert np.linalg.norm(xy - a, axis=1).min() >= 0.25
    assert np.abs(a).max() <= 0.4
    with pytest.raises(ValueError, match="no spot"):
        free_table_spot(scene, seed=0, clearance_m=2.0)


# ----------------------------------------------------------------------------- collisions


@pytest.fixture(scope="module")
def two_bottles(scene) -> SettledScene:
    """The settled bottle and a copy of it 10 cm along +x (posed by hand, no settling needed)."""
    second = scene.poses[0].copy()
    second[0, 3] += 0.10
    return SettledScene(
        kind="clutter", models=scene.models * 2, poses=np.stack([scene.poses[0], second]), seed=0,
        at_rest=True, steps=0,
    )  # fmt: skip


def test_a_scene_collision_world_dies_with_its_scene(two_bottles):
    import gc
    import weakref

    from pydesc.sim.collision import _CACHE

    scene = replace(two_bottles, seed=1)  # a scene only this test holds
    world = weakref.ref(scene_collision(scene))
    gone = weakref.ref(scene)
    assert world() is not None and len(_CACHE) >= 1
    del scene
    gc.collect()
    # The cache must not keep the scene (nor its BVHs) alive: multi-step episodes make a scene
    # per sensing, and rollout workers grew by gigabytes when it did.
    assert gone() is None and world() is None


def test_object_and_hand_collisions_name_the_bodies(two_bottles):
    world = scene_collision(two_bottles)
    assert world is scene_collision(two_bottles)  # BVHs built once per scene
    moved = two_bottles.poses[0].copy()
    moved[0, 3] += 0.05  # 5 cm over: crosses the other bottle (radius 2.9 cm) but lifted off the table
    moved[2, 3] += 0.01
    hits = world.object_collisions(0, moved)
    assert hits.objects == (1,) and not hits.table
    lifted = two_bottles.poses[0].copy()
    lifted[2, 3] += 0.02
    assert not world.object_collisions(0, lifted).any  # its own settled copy is ignored

    # The side grasp of bottle 0 from −x clears bottle 1. The same grasp of bottle 1 comes from between
    # the bottles: its fingers and palm are free, but the gripper body 9 cm behind the palm hits bottle 0.
    T = _side_grasp(R_SIDE)
    assert not world.hand_collisions(T).any
    of_second = T.copy()
    of_second[0, 3] += 0.10
    assert world.hand_collisions(of_second).objects == (0,)
    assert not world.hand_collisions(of_second, exclude=0).any
    assert not world.hand_collisions(of_second, HAND, opening_m=None, exclude=0).table


def test_place_onto_another_object_is_a_collision(two_bottles):
    grasp = reach_grasp(two_bottles, _top_grasp(two_bottles), "assume")
    assert grasp.object_index == 0
    over = _top_grasp(two_bottles)
    over[0, 3] += 0.10  # right above bottle 1, at the height it was grasped from: overlapping it
    out = reach_place(two_bottles, 0, grasp.T_hand_object, over)
    assert out.reason == "collision" and "object:1" in out.collisions


@pytest.mark.parametrize("which", ["clutter bottles", "isolation mug"])
def test_real_candidates_fcl_hand_collisions_agree_with_a_point_in_box_reference(which):
    """Differential test on the sampler's candidates: a true surface point inside a hand box means the
    surface crosses that box, so fcl must report that object; the converse can miss thin crossings
    between samples, so only most hands must agree exactly."""
    if which == "clutter bottles":
        scene = make_clutter_scene([generate_bottle(s) for s in range(3)], seed=1)
    else:
        scene = make_isolation_scene(generate_mug(2), seed=2)
    poses = sample_grasp_candidates(sense_scene(scene).cloud, seed=0).poses
    assert len(poses) > 50
    oracle, world = grasp_oracle(scene), scene_collision(scene)
    points, owners = oracle._points, oracle._owners  # the oracle's true surface samples (world)
    agree = 0
    for T in poses:
        reference: set[int] = set()
        for b in hand_boxes(HAND):
            M = T @ b.T_hand_box
            local = (points - M[:3, 3]) @ M[:3, :3]
            reference |= set(owners[(np.abs(local) < b.half_extents).all(axis=1)].tolist())
        found = set(world.hand_collisions(T).objects)
        assert reference <= found
        agree += reference == found
    assert agree >= 0.85 * len(poses)
    # Every candidate lies on an object; antipodal successes are a strict, non-empty subset.
    assume = [oracle.outcome(T, "assume") for T in poses]
    antipodal = [oracle.outcome(T, "antipodal") for T in poses]
    assert all(o.success for o in assume)
    assert all(a.object_index == b.object_index for a, b in zip(assume, antipodal))
    reasons = {o.reason for o in antipodal}
    assert 0 < sum(o.success for o in antipodal) < len(poses) and reasons <= {
        "ok",
        "hand collision",
        "not antipodal",
    }


# ----------------------------------------------------------------------------- bad input, cache


def test_bad_poses_and_modes_raise_clear_errors(scene):
    bad = _top_grasp(scene)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="T_world_hand.*non-finite"):
        reach_grasp(scene, bad, "assume")
    with pytest.raises(ValueError, match="T_world_hand.*non-finite"):
        reach_place(scene, 0, np.eye(4), bad)
    with pytest.raises(ValueError, match="T_hand_object.*non-finite"):
        reach_place(scene, 0, bad, np.eye(4))
    with pytest.raises(ValueError, match="rigid"):
        check_pose(np.diag([2.0, 1.0, 1.0, 1.0]), "T")
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        reach_grasp(scene, np.eye(3), "assume")
    with pytest.raises(ValueError, match="'assume', 'antipodal', 'physics'"):
        reach_grasp(scene, _top_grasp(scene), "telepathy")
    with pytest.raises(ValueError, match="'static', 'physics'"):
        reach_place(scene, 0, np.eye(4), np.eye(4), mode="telepathy")
    with pytest.raises(ValueError, match="held_index"):
        reach_place(scene, 3, np.eye(4), np.eye(4))


def test_repeated_queries_are_served_from_the_cache(scene, spot):
    config = GraspConfig(points_per_object=1500)  # a fresh oracle, so the counters start at zero
    oracle = grasp_oracle(scene, config)
    T = _side_grasp(R_SIDE)
    first = reach_grasp(scene, T, "antipodal", config)
    assert (oracle.hits, oracle.misses) == (0, 1)
    again = reach_grasp(scene, T.copy(), "antipodal", config)
    assert again is first and (oracle.hits, oracle.misses) == (1, 1)
    reach_grasp(scene, T, "assume", config)  # another mode is another entry
    assert (oracle.hits, oracle.misses) == (1, 2)

    place_config = PlaceConfig(max_gap_m=0.031)
    places = place_oracle(scene, place_config)
    P = two_step_place_set(spot)[30]
    a = reach_place(scene, 0, first.T_hand_object, P, config=place_config)
    b = reach_place(scene, 0, first.T_hand_object, P, config=place_config)
    assert a is b and (places.hits, places.misses) == (1, 1)
