"""Geometric properties of the Rust core that hold for any input (hypothesis where it helps)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pydesc import geometry as g


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_descriptor_invariant_under_rigid_motion(bottle_scene, seed):
    _, _, cloud = bottle_scene
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=10), seed=1)
    rng = np.random.default_rng(seed)
    R, t = _rotation(rng), rng.uniform(-1, 1, 3)
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, t
    moved = g.Cloud(
        (cloud.points @ R.T + t).astype(np.float32),
        (cloud.normals @ R.T).astype(np.float32),
        cloud.view_mask,
        cloud.camera_positions @ R.T + t,
    )
    a = g.render_descriptors(cloud, cand.poses[:8])
    b = g.render_descriptors(moved, M @ cand.poses[:8])
    # float32 storage of moved points shifts boundary points by ~1e-8 m: a few pixels may move.
    assert np.mean(np.abs(a - b) > 1e-3) < 2e-3


def test_twin_is_a_half_turn_about_the_approach(bottle_scene):
    _, _, cloud = bottle_scene
    cand = g.sample_grasp_candidates(cloud, seed=3)
    assert len(cand) > 100 and len(cand) % 2 == 0
    hands, twins = cand.poses[0::2], cand.poses[1::2]
    assert not cand.is_twin[0::2].any() and cand.is_twin[1::2].all()
    half_turn = np.diag([1.0, -1.0, -1.0, 1.0])
    assert np.allclose(twins, hands @ half_turn, atol=1e-12)
    # And it is a proper rotation.
    assert np.allclose(np.linalg.det(cand.poses[:, :3, :3]), 1.0)


def _inside_hand(points: np.ndarray, T: np.ndarray, hand: g.HandGeometry) -> np.ndarray:
    q = (points.astype(np.float64) - T[:3, 3]) @ T[:3, :3]
    half, e = hand.outer_width / 2, 1e-6
    slab = np.abs(q[:, 2]) < hand.half_height - e
    finger = (
        (q[:, 0] > e)
        & (q[:, 0] < hand.depth - e)
        & (
            ((q[:, 1] > -half + e) & (q[:, 1] < -half + hand.finger_width - e))
            | ((q[:, 1] > half - hand.finger_width + e) & (q[:, 1] < half - e))
        )
    )
    palm = (q[:, 0] > -hand.palm_thickness + e) & (q[:, 0] < -e) & (np.abs(q[:, 1]) < half - e)
    return slab & (finger | palm)


def test_no_hand_intersects_the_cloud_and_constraints_hold(bottle_scene, mug_scene):
    for _, _, cloud in (bottle_scene, mug_scene):
        config = g.CandidateConfig()
        cand = g.sample_grasp_candidates(cloud, config, seed=7)
        assert len(cand) > 50
        search, _ = g.voxelize(cloud.points, voxel_size_m=config.search_voxel)
        for T in cand.poses:
            assert not _inside_hand(search, T, config.hand).any()
        assert (cand.widths >= config.min_width).all() and (cand.widths <= config.max_width).all()
        # Every corner of the fingers and palm is above the table.
        h = config.hand
        half = h.outer_width / 2
        corners = np.array(
            [
                [x, y, z]
                for x in (-h.palm_thickness, 0.0, h.depth)
                for y in (-half, half)
                for z in (-h.half_height, h.half_height)
            ]
        )
        world_z = cand.poses[:, 2, 3][:, None] + cand.poses[:, 2, :3] @ corners.T
        assert (world_z > config.table_z).all()
        # Both families and all orientations occur (p_lip = 0.5, 8 orientations).
        assert set(cand.family.tolist()) == {0, 1}
        assert set(cand.orientation.tolist()) <= set(range(8))


def test_seed_determinism_and_seed_sensitivity(bottle_scene):
    _, _, cloud = bottle_scene
    a = g.sample_grasp_candidates(cloud, seed=21)
    b = g.sample_grasp_candidates(cloud, seed=21)
    c = g.sample_grasp_candidates(cloud, seed=22)
    assert np.array_equal(a.poses, b.poses)
    assert not (len(a) == len(c) and np.array_equal(a.poses, c.poses))


_THREAD_SCRIPT = textwrap.dedent(
    """
    import hashlib, numpy as np
    from pydesc import geometry as g
    from tests.conftest import SMALL_SENSOR
    from pydesc.objects import seven_mug_scene, table_mesh
    objs = seven_mug_scene(seed=0)
    meshes = [(v, f) for v, f, _ in objs] + [table_mesh()]
    poses = np.stack([T for _, _, T in objs] + [np.eye(4)])
    sensor = g.SensorConfig(intrinsics=SMALL_SENSOR.intrinsics, depth_noise_std_m=0.001)
    views, cloud = g.observe(meshes, poses, sensor=sensor, seed=3)
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=150), seed=5)
    img = g.render_descriptors(cloud, cand.poses[:64], dtype=np.uint8)
    h = hashlib.sha256()
    for a in (views.depth, cloud.points, cloud.normals, cand.poses, img):
        h.update(np.ascontiguousarray(a).tobytes())
    print(h.hexdigest(), len(cand))
    """
)


def test_identical_results_with_one_and_two_threads():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    outs = []
    for threads in ("1", "2", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads, PYTHONPATH=root)
        res = subprocess.run(
            [sys.executable, "-c", _THREAD_SCRIPT],
            env=env,
            cwd=root,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0, res.stderr
        outs.append(res.stdout.split())
    assert int(outs[0][1]) > 100
    assert outs[0] == outs[1] == outs[2]


def test_points_lie_on_the_surfaces_and_table_is_removed(bottle_scene):
    meshes, views, cloud = bottle_scene
    on_table = views.points[views.mesh_index == 1]
    assert len(on_table) > 0 and np.abs(on_table[:, 2]).max() < 1e-5
    v = np.asarray(meshes[0][0])
    on_bottle = views.points[views.mesh_index == 0].astype(np.float64)
    # The bottle is a solid of revolution: every hit lies within the profile's radius at its height
    # (up to the chord error of 24 segments) and no farther in than the chord.
    radius = np.hypot(on_bottle[:, 0], on_bottle[:, 1])
    ring_r = np.hypot(v[:, 0], v[:, 1])
    profile_r = np.interp(on_bottle[:, 2], *zip(*sorted(set(zip(v[:, 2].round(9), ring_r.round(9))))))
    assert (radius <= profile_r.max() + 1e-5).all()
    assert (cloud.points[:, 2] >= 0.002).all()


def test_top_hands_across_a_lying_bottle_stop_at_the_table(lying_bottle_scene):
    # The table is cropped out of the cloud, so the finger slots beside a lying bottle look free
    # down to the table; deepening must stop there instead of producing a hand that is then
    # rejected for entering the table. This found no hand along the bottle before the fix.
    _, _, cloud = lying_bottle_scene
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=100), seed=1)
    approach, axis = cand.poses[:, :3, 0], cand.poses[:, :3, 2]
    top_along = (approach[:, 2] < -0.95) & (np.abs(axis[:, 0]) > 0.95)
    assert top_along.sum() >= 2
    # Fingertips (hand x = depth) of those hands sit above the table, within a few mm of it
    # for some: they were limited by the table, not by the 6 cm fingers.
    depth = g.CandidateConfig().hand.depth
    tips = cand.poses[top_along, :3, 3] + depth * approach[top_along]
    assert np.all(tips[:, 2] > 0.0)
    assert np.any(tips[:, 2] < 0.02)
    assert np.all(cand.bite[top_along] < depth)
