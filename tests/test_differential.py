"""Rust core versus the slow NumPy reference (pydesc/reference.py), stage by stage."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc import _core
from pydesc import geometry as g
from pydesc import reference as ref
from pydesc.objects.lathe import table_mesh


@pytest.fixture(scope="module", params=["bottle", "mug", "lying-bottle"])
def scene(request, bottle_scene, mug_scene, lying_bottle_scene):
    return {"bottle": bottle_scene, "mug": mug_scene, "lying-bottle": lying_bottle_scene}[request.param]


def test_ray_cast_matches_reference(bottle_scene):
    meshes, views, _ = bottle_scene
    r = ref.ray_cast_depth(
        meshes, np.repeat(np.eye(4)[None], 2, 0), views.camera_poses, 48, 48, 82.5, 82.5, 24, 24
    )
    small = g.render_depth(
        meshes, sensor=g.SensorConfig(intrinsics=g.CameraIntrinsics(48, 48, 82.5, 82.5, 24.0, 24.0))
    )
    assert np.array_equal(r["depth"] > 0, small.depth > 0)
    both = (r["depth"] > 0) & (small.depth > 0)
    # parry casts in float32: agreement to a few micrometres.
    assert np.abs(r["depth"][both] - small.depth[both]).max() < 1e-5
    assert np.array_equal(r["mesh_index"], small.mesh_index)


def test_ground_plane_matches_reference(bottle_scene):
    meshes, _, _ = bottle_scene
    bottle = meshes[:1]
    # A small table, so that its edges are in view; with noise, which table returns get too.
    sensor = g.SensorConfig(
        intrinsics=g.CameraIntrinsics(48, 48, 82.5, 82.5, 24.0, 24.0), depth_noise_std_m=0.001
    )
    got = g.render_depth(bottle, sensor=sensor, seed=3, table_half_extent_m=0.15)
    want = ref.ray_cast_depth(
        bottle,
        np.eye(4)[None],
        got.camera_poses,
        *sensor.intrinsics.as_tuple(),
        noise_std=0.001,
        seed=3,
        table=(0.0, 0.15),
    )
    assert np.array_equal(want["depth"] > 0, got.depth > 0)
    assert (got.depth == 0).any()
    assert np.array_equal(want["mesh_index"], got.mesh_index)
    assert set(np.unique(got.mesh_index)) == {0, 1}  # the plane is mesh len(meshes)
    assert np.abs(want["depth"] - got.depth).max() < 1e-5
    # The plane is intersected in float64 on both sides: its returns agree to float32 rounding.
    on_plane = got.mesh_index == 1
    assert np.abs(want["points"][on_plane] - got.points[on_plane]).max() < 1e-6


def test_ground_plane_equals_a_table_mesh(bottle_scene):
    meshes, _, _ = bottle_scene
    half = 0.3
    # Wide views from above the table square: its edges are in view, and the slab's side faces
    # are never the first hit (a ray reaching them from an eye above the square crosses the top).
    sensor = g.SensorConfig(
        intrinsics=g.CameraIntrinsics(64, 64, 40.0, 40.0, 32.0, 32.0), distance_m=0.8, elevation_deg=70.0
    )
    plane = g.render_depth(meshes[:1], sensor=sensor, table_half_extent_m=half)
    slab = g.render_depth([meshes[0], table_mesh(2 * half, 0.05)], sensor=sensor)
    assert np.abs(plane.camera_positions[:, :2]).max() < half
    assert (plane.depth == 0).any() and (plane.mesh_index == 1).any()
    assert np.array_equal(plane.depth > 0, slab.depth > 0)
    assert np.array_equal(plane.mesh_index, slab.mesh_index)  # table mesh 1 <-> plane id 1
    assert np.abs(plane.depth - slab.depth).max() < 1e-6
    assert np.abs(plane.points - slab.points).max() < 1e-6


def test_voxelize_matches_reference(scene):
    _, views, _ = scene
    masks = (np.uint8(1) << views.view_index).astype(np.uint8)
    pr, mr = _core.voxelize(views.points, masks, 0.003)
    pe, me = ref.voxelize(views.points, masks, 0.003)
    assert pr.shape == pe.shape
    assert np.abs(pr - pe).max() < 1e-7
    assert np.array_equal(mr, me)


def test_normals_match_reference(scene):
    _, views, cloud = scene
    nr = ref.estimate_normals(cloud.points, cloud.view_mask, views.camera_positions)
    dots = np.sum(nr * cloud.normals, axis=1)
    # Same sign everywhere, same direction wherever the neighbourhood is not degenerate.
    assert (dots > 0).all()
    assert np.mean(dots > 0.9999) > 0.99


def test_samples_filter_and_frames_match_reference(scene):
    _, _, cloud = scene
    drawn = _core.draw_samples(len(cloud), 100, 11)
    assert np.array_equal(drawn, ref.draw_samples(len(cloud), 100, 11))
    kept = _core.filter_samples(cloud.points, drawn)
    assert np.array_equal(kept, ref.filter_samples(cloud.points, drawn))
    assert len(kept) > 20
    fr, valid = _core.local_frames(cloud.points, cloud.normals, kept)
    fe, valid_e = ref.local_frames(cloud.points, cloud.normals, kept)
    assert np.array_equal(valid, valid_e)
    # Compare frames where the eigen-problem is well posed (distinct eigenvalues): on flat patches
    # the curvature axis is any tangent direction and LAPACK and nalgebra may legitimately differ.
    normals = cloud.normals.astype(np.float64)
    for s, i in enumerate(kept):
        near = np.sum((cloud.points - cloud.points[i]) ** 2, axis=1) <= 0.01**2
        w = np.linalg.eigvalsh(normals[near].T @ normals[near])
        if w[1] - w[0] > 1e-3 * w[2] and w[2] - w[1] > 1e-3 * w[2]:
            assert np.abs(fr[s] - fe[s]).max() < 1e-6, s


def test_hand_search_matches_reference(scene):
    _, _, cloud = scene
    kept = _core.filter_samples(cloud.points, _core.draw_samples(len(cloud), 60, 5))
    frames, valid = _core.local_frames(cloud.points, cloud.normals, kept)
    kept, frames = kept[valid], frames[valid]
    search, _ = _core.voxelize(cloud.points, np.ones(len(cloud), np.uint8), 0.003)
    samples = cloud.points[kept].astype(np.float64)
    got = _core.hand_search(search, samples, frames, kept, 5)
    want = ref.hand_search(search, samples, frames, kept, 5)
    assert len(got["poses"]) > 50
    assert len(got["poses"]) == len(want["poses"])
    for key in ("sample", "orientation", "family", "is_twin"):
        assert np.array_equal(got[key], want[key]), key
    assert np.abs(got["poses"] - want["poses"]).max() < 1e-9
    assert np.abs(got["widths"] - want["widths"]).max() < 1e-9
    assert np.abs(got["bite"] - want["bite"]).max() < 1e-12


def test_full_sampler_matches_reference(bottle_scene):
    _, _, cloud = bottle_scene
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=40), seed=2)
    want = ref.sample_grasp_candidates(cloud.points, cloud.normals, cloud.view_mask, 2, n_samples=40)
    assert len(cand) == len(want["poses"]) > 0
    assert np.array_equal(cand.sample_index, want["sample_index"])
    assert np.abs(cand.poses - want["poses"]).max() < 1e-9


def _compare_images(got: np.ndarray, want: np.ndarray) -> None:
    assert got.shape == want.shape
    diff = np.abs(got - want)
    # Points lying exactly on a cell boundary (the sample point sits at hand-frame z = 0, a row
    # boundary of P1 and P2) may be binned on either side by rounding; allow a handful of pixels.
    assert np.mean(diff > 1e-4) < 1e-3
    assert diff.mean() < 1e-4


def test_descriptors_match_reference(scene):
    _, _, cloud = scene
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=30), seed=4)
    poses = cand.poses[:24]
    _compare_images(
        g.render_descriptors(cloud, poses), ref.render_descriptors(cloud.points, cloud.normals, poses)
    )
    lv = g.DescriptorConfig(volume="large")
    _compare_images(
        g.render_descriptors(cloud, poses, lv),
        ref.render_descriptors(cloud.points, cloud.normals, poses, volume=ref.LV_VOLUME),
    )


def test_occupancy_and_unknown_channels_match_reference(bottle_scene):
    meshes, _, _ = bottle_scene
    sensor = g.SensorConfig(intrinsics=g.CameraIntrinsics(24, 24, 41.25, 41.25, 12.0, 12.0))
    views = g.render_depth(meshes, sensor=sensor)
    keep = g.crop(views.points)
    pts = views.points[keep]
    config = g.DescriptorConfig(
        unknown_space=True, grid_lo=(-0.1, -0.1, 0.0), grid_hi=(0.1, 0.1, 0.25), grid_voxel_m=0.01
    )
    cloud = g.Cloud(
        pts,
        np.tile(np.float32([0, 0, 1]), (len(pts), 1)),
        np.ones(len(pts), np.uint8),
        views.camera_positions,
    )
    grid = g.occupancy_grid(views, cloud, config)
    want = ref.occupancy_grid(
        pts,
        views.depth,
        views.camera_poses,
        sensor.intrinsics.as_tuple(),
        bounds=((-0.1, 0.1), (-0.1, 0.1), (0.0, 0.25)),
        voxel=0.01,
    )
    assert grid.cells.shape == want.shape
    # DDA and the reference's interval test differ only for rays through voxel edges/corners.
    assert np.mean(grid.cells == want) > 0.995
    assert (grid.cells == g.OccupancyGrid.UNKNOWN).any() and (grid.cells == g.OccupancyGrid.FREE).any()
    # Approach roughly downwards, in a generic pose so that lattice samples do not sit exactly on
    # voxel faces (where the two implementations may round differently).
    T = np.eye(4)
    a, b = 0.3, 0.2
    Ry = np.array(
        [
            [np.cos(np.pi / 2 + a), 0, np.sin(np.pi / 2 + a)],
            [0, 1, 0],
            [-np.sin(np.pi / 2 + a), 0, np.cos(np.pi / 2 + a)],
        ]
    )
    Rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    T[:3, :3] = Rz @ Ry
    T[:3, 3] = [0.013, -0.007, 0.2717]
    img = g.render_descriptors(cloud, T, config, grid)
    ref_img = ref.render_descriptors_15(
        pts,
        cloud.normals,
        T[None],
        grid.cells.astype(np.int8),
        ((-0.1, 0.1), (-0.1, 0.1), (0.0, 0.25)),
        0.01,
    )
    assert img.shape == (1, 15, 60, 60)
    _compare_images(img, ref_img)
