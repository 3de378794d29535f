"""The baselines: the NumPy cylinder fit and k-means on synthetic clouds, and the shape-primitives
policy against random on real two-step scenes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pydesc.baselines import (
    ShapePrimitivesPolicy,
    UniformRandomPolicy,
    fewer_points_end,
    fit_cylinder,
    kmeans,
    make_baseline,
    most_isolated_cluster,
)
from pydesc.envs import make
from pydesc.evaluation import evaluate_many


def _rotation_with_z(axis: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _cylinder_cloud(R, radius, length, rng, n=1200, outlier_fraction=0.0, visible_arc=np.pi):
    """Points and normals on the part of a cylinder's side one view sees (an arc of it), 1 mm
    noise, plus uniform outliers with random normals; axis = R's third column."""
    theta = rng.uniform(-visible_arc / 2, visible_arc / 2, n)
    z = rng.uniform(-length / 2, length / 2, n)
    points = np.column_stack([radius * np.cos(theta), radius * np.sin(theta), z])
    normals = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(n)])
    points += rng.normal(0.0, 0.001, points.shape)
    m = int(round(outlier_fraction / (1 - outlier_fraction) * n))
    outliers = rng.uniform(-0.1, 0.1, (m, 3))
    random_normals = rng.normal(size=(m, 3))
    random_normals /= np.linalg.norm(random_normals, axis=1, keepdims=True)
    centre = np.array([0.1, -0.05, 0.2])
    return (
        np.concatenate([points, outliers]) @ R.T + centre,
        np.concatenate([normals, random_normals]) @ R.T,
        centre,
    )


unit_vectors = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2)


@settings(max_examples=25, deadline=None)
@given(
    axis=unit_vectors,
    radius=st.floats(0.015, 0.06),
    outliers=st.sampled_from([0.0, 0.2]),
    seed=st.integers(0, 2**16),
)
def test_cylinder_fit_recovers_axis_and_radius(axis, radius, outliers, seed):
    rng = np.random.default_rng(seed)
    R = _rotation_with_z(np.asarray(axis))
    points, normals, centre = _cylinder_cloud(R, radius, 0.15, rng, outlier_fraction=outliers)
    fit = fit_cylinder(points, normals, np.random.default_rng(seed))
    angle = np.degrees(np.arccos(min(1.0, abs(float(fit.axis @ R[:, 2])))))
    assert angle < 3.0
    assert abs(fit.radius - radius) < 0.003
    # The axis passes through the true centre (distance of the centre from the fitted line).
    rel = centre - fit.centre
    assert np.linalg.norm(rel - (rel @ fit.axis) * fit.axis) < 0.003


def test_cylinder_fit_is_deterministic_and_length_of_clean_cloud():
    rng = np.random.default_rng(1)
    points, normals, _ = _cylinder_cloud(np.eye(3), 0.03, 0.12, rng)
    a = fit_cylinder(points, normals, np.random.default_rng(5))
    b = fit_cylinder(points, normals, np.random.default_rng(5))
    assert np.array_equal(a.axis, b.axis) and a.radius == b.radius
    assert abs(a.length - 0.12) < 0.005


def test_fewer_points_end_points_at_the_sparse_half():
    rng = np.random.default_rng(2)
    points, normals, _ = _cylinder_cloud(np.eye(3), 0.03, 0.12, rng, n=2000)
    # Thin out the +z half: it plays the bottle's neck end.
    keep = (points[:, 2] < 0.2) | (rng.random(len(points)) < 0.3)
    fit = fit_cylinder(points[keep], normals[keep], np.random.default_rng(0))
    assert fewer_points_end(points[keep], fit)[2] > 0.99


def test_fit_cylinder_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="points"):
        fit_cylinder(np.zeros((5, 3)), np.zeros((5, 3)), rng)
    with pytest.raises(ValueError, match="normals"):
        fit_cylinder(np.zeros((20, 3)), np.zeros((19, 3)), rng)
    with pytest.raises(ValueError, match="NaN"):
        fit_cylinder(np.full((20, 3), np.nan), np.zeros((20, 3)), rng)
    with pytest.raises(ValueError, match="no valid hypothesis"):  # a plane: all normals parallel
        flat = np.column_stack([rng.uniform(size=(50, 2)), np.zeros(50)])
        fit_cylinder(flat, np.tile([0.0, 0.0, 1.0], (50, 1)), rng)


def test_kmeans_keeps_the_isolated_cluster():
    rng = np.random.default_rng(3)
    # Six blobs packed near the origin and one far away: the far one is the most isolated.
    centres = [np.array([0.06 * i, 0.03 * (i % 2), 0.05]) for i in range(6)] + [np.array([0.5, 0.4, 0.05])]
    points = np.concatenate([c + rng.normal(0, 0.008, (300, 3)) for c in centres])
    labels, centroids = kmeans(points, 7, np.random.default_rng(0))
    chosen = most_isolated_cluster(centroids)
    members = points[labels == chosen]
    assert np.linalg.norm(members.mean(axis=0) - centres[-1]) < 0.01
    assert len(members) == 300
    assert most_isolated_cluster(centroids[:1]) == 0
    with pytest.raises(ValueError, match="`k`"):
        kmeans(points, 0, rng)


def _check_cloud_keys(obs):
    points, normals = obs["cloud_points"], obs["cloud_normals"]
    assert points.shape == normals.shape and points.shape[1] == 3 and len(points) > 100
    assert points[:, 2].min() >= 0.0  # table removed
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
    with pytest.raises(ValueError):  # the scene's cloud is shared: read-only
        points[0, 0] = 1.0


def test_shape_primitives_refuses_multi_step():
    with pytest.raises(ValueError, match="two-step-isolation"):
        make_baseline("shape-primitives", "multi-step-isolation")
    env = make("multi-step-isolation", category="mug", split="test")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        obs, info = env.reset(seed=0)
    _check_cloud_keys(obs)
    with pytest.raises(ValueError, match="two-step environments only"):
        ShapePrimitivesPolicy().begin_episode(obs, info)
    assert isinstance(make_baseline("random", "multi-step-isolation"), UniformRandomPolicy)


def test_shape_primitives_uses_the_aligned_grasp_and_an_upright_side_place():
    env = make("two-step-isolation", category="bottle", split="test", episodes_per_scene=1)
    policy = ShapePrimitivesPolicy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        obs, info = env.reset(seed=7)
    _check_cloud_keys(obs)
    policy.begin_episode(obs, info)
    rng = np.random.default_rng(0)
    g = policy.act(obs, rng)
    fit = policy.last_fit
    assert fit is not None
    up = fewer_points_end(obs["cloud_points"], fit)
    hand_axis = obs["grasp_poses"][g][:3, 2]
    assert hand_axis @ up >= np.cos(np.radians(20.0))  # aligned, pointing along up
    obs, _, done, _, _ = env.step(g)
    assert not done
    p = policy.act(obs, rng)
    assert np.allclose(obs["place_poses"][p][:3, :3], np.eye(3))  # the side family


def test_shape_primitives_beats_random_on_isolated_bottles():
    """Paper: 0.43 vs 0.02 (300 episodes); ours is measured in benchmarks/baselines_table.py."""
    policies = [ShapePrimitivesPolicy(), UniformRandomPolicy()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        comparison = evaluate_many(
            policies,
            "two-step-isolation",
            episodes=20,
            seed=3,
            progress=False,
            category="bottle",
            split="test",
        )
    sp, rnd = comparison.results
    assert [r.object_ids for r in sp.records] == [r.object_ids for r in rnd.records]
    # Margin: at least 0.3 in rate (measured: ~0.8 vs ~0.0 on 40 episodes).
    assert sp.rate >= rnd.rate + 0.3, comparison.to_markdown()
