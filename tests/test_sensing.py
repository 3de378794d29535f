"""Two-view sensing of settled scenes: points on true surfaces, nothing seen through anything, no
table after cropping, seeded noise, and kiss-icp registration under camera-pose noise."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pydesc.geometry import GeometryError, SensorConfig
from pydesc.objects.generator import generate_bottle, generate_mug
from pydesc.reference import _moller_trumbore
from pydesc.sim.registration import register_points
from pydesc.sim.scenes import SceneConfig, make_clutter_scene, make_isolation_scene
from pydesc.sim.sensing import SensingConfig, aim_cameras, sense_scene


@pytest.fixture(scope="module")
def clutter():
    return make_clutter_scene([generate_mug(s) for s in range(3)], seed=4)


@pytest.fixture(scope="module")
def isolation():
    return make_isolation_scene(generate_bottle(2), seed=1, face="+y")


def _world_meshes(scene):
    return [
        trimesh.Trimesh(scene.world_vertices(i), m.faces, process=False) for i, m in enumerate(scene.models)
    ]


@pytest.mark.parametrize("which", ["isolation", "clutter"])
def test_points_lie_on_the_true_surfaces(which, request):
    scene = request.getfixturevalue(which)
    sensed = sense_scene(scene)
    meshes = _world_meshes(scene)
    points = sensed.views.points.astype(np.float64)
    rng = np.random.default_rng(0)
    for k, mesh in enumerate(meshes):
        on_k = np.flatnonzero(sensed.object_index == k)
        if len(on_k) == 0:
            continue  # fully occluded in this clutter
        chosen = rng.choice(on_k, size=min(400, len(on_k)), replace=False)
        _, distance, _ = trimesh.proximity.closest_point(mesh, points[chosen])
        assert distance.max() < 1e-3, f"object {k}: a point is {distance.max() * 1e3:.2f} mm off its mesh"
    table = sensed.object_index == -1
    assert np.abs(points[table, 2]).max() < 1e-4  # table points lie on z = 0


def test_no_point_is_seen_through_another_object(clutter):
    sensed = sense_scene(clutter)
    triangles = np.concatenate([clutter.world_vertices(i)[m.faces] for i, m in enumerate(clutter.models)])
    rng = np.random.default_rng(1)
    for v, T in enumerate(sensed.true_camera_poses):
        eye = T[:3, 3]
        seen = np.flatnonzero((sensed.views.view_index == v) & (sensed.object_index >= 0))
        chosen = rng.choice(seen, size=min(150, len(seen)), replace=False)
        targets = sensed.views.points[chosen].astype(np.float64)
        distance = np.linalg.norm(targets - eye, axis=1)
        directions = (targets - eye) / distance[:, None]
        first_hit = np.concatenate(
            [_moller_trumbore(eye, d, triangles, 10.0).min(axis=1) for d in np.array_split(directions, 30)]
        )
        # The first surface along each ray is the point itself (f32 casting: 0.1 mm slack).
        assert np.all(first_hit > distance - 1e-4)
        assert np.all(np.abs(first_hit - distance) < 1e-4)


@pytest.mark.parametrize("which", ["isolation", "clutter"])
def test_the_table_is_gone_after_cropping(which, request):
    scene = request.getfixturevalue(which)
    sensed = sense_scene(scene)
    assert (sensed.object_index == -1).sum() > 1000  # the table was seen ...
    cloud = sensed.cloud.points.astype(np.float64)
    assert cloud[:, 2].min() >= 0.002 - 1e-6  # ... and removed
    # Every voxel centroid is near an object surface (2 mm voxels: within a voxel diagonal).
    meshes = _world_meshes(scene)
    sample = cloud[np.random.default_rng(2).choice(len(cloud), size=min(600, len(cloud)), replace=False)]
    nearest = np.min([trimesh.proximity.closest_point(m, sample)[1] for m in meshes], axis=0)
    assert nearest.max() < 0.0035


def test_view_index_and_masks(isolation):
    sensed = sense_scene(isolation)
    assert set(np.unique(sensed.views.view_index)) == {0, 1}
    assert set(np.unique(sensed.cloud.view_mask)) <= {1, 2, 3}
    assert {1, 2} <= set(np.unique(sensed.cloud.view_mask))


def test_depth_noise_is_seeded(isolation):
    noisy = SensingConfig(sensor=SensorConfig(depth_noise_std_m=0.002))
    a = sense_scene(isolation, noisy, seed=3)
    b = sense_scene(isolation, noisy, seed=3)
    c = sense_scene(isolation, noisy, seed=4)
    exact = sense_scene(isolation)
    assert np.array_equal(a.views.depth, b.views.depth)
    assert not np.array_equal(a.views.depth, c.views.depth)
    hit = (exact.views.depth > 0) & (a.views.depth > 0)
    error = (a.views.depth - exact.views.depth)[hit]
    assert 0.0015 < error.std() < 0.0025


def test_registration_recovers_the_second_view_in_clutter(clutter):
    noisy = SensingConfig(camera_rotation_noise_deg=4.0, camera_translation_noise_m=0.01)
    sensed = sense_scene(clutter, noisy, seed=7)
    (report,) = sensed.registration
    assert report.point_error_before_m > 0.005
    assert report.point_error_after_m < 0.1 * report.point_error_before_m
    assert report.point_error_after_m < 0.0015
    # Without registration the fused cloud keeps the full error.
    unregistered_config = SensingConfig(
        camera_rotation_noise_deg=4.0, camera_translation_noise_m=0.01, register_views=False
    )
    unregistered = sense_scene(clutter, unregistered_config, seed=7)
    assert unregistered.registration == ()
    view1 = unregistered.views.view_index == 1
    shift = np.linalg.norm(unregistered.views.points[view1] - sensed.views.points[view1], axis=1)
    assert shift.mean() > 0.5 * report.point_error_before_m


def test_register_points_recovers_a_known_motion(clutter):
    sensed = sense_scene(clutter)
    points = sensed.views.points.astype(np.float64)
    near = (np.linalg.norm(points[:, :2], axis=1) < 0.2) & (points[:, 2] > -0.05)
    target = points[near & (sensed.views.view_index == 0)]
    source_true = points[near & (sensed.views.view_index == 1)]
    angle = np.radians(3.0)
    motion = np.eye(4)
    motion[:3, :3] = [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    motion[:3, 3] = [0.01, -0.005, 0.004]
    moved = source_true @ motion[:3, :3].T + motion[:3, 3]
    eye0, eye1 = sensed.true_camera_poses[0, :3, 3], sensed.true_camera_poses[1, :3, 3]
    moved_eye = motion[:3, :3] @ eye1 + motion[:3, 3]

    def residual(T: np.ndarray) -> float:
        recovered = moved @ T[:3, :3].T + T[:3, 3]
        return float(np.sqrt(np.mean(np.sum((recovered - source_true) ** 2, axis=1))))

    before = residual(np.eye(4))
    # kiss-icp alone (no camera positions, so no normals): a few millimetres remain, because a thin
    # wall seen from outside by one view and from inside by the other gets matched to itself.
    point_to_point = residual(register_points(moved, target))
    assert point_to_point < 0.006 and point_to_point < 0.4 * before
    # With the normal-compatible point-to-plane refinement: sub-millimetre.
    refined = residual(register_points(moved, target, source_eye=moved_eye, target_eye=eye0))
    assert refined < 0.001
    assert refined < point_to_point


def test_bad_sensing_input(isolation):
    with pytest.raises(ValueError, match="non-negative"):
        SensingConfig(camera_rotation_noise_deg=-1.0)
    with pytest.raises(ValueError, match="at least 3 points"):
        register_points(np.zeros((2, 3)), np.zeros((10, 3)))
    # A sensor looking away from the scene sees nothing of it: a clear geometry error.
    away = SensingConfig(sensor=SensorConfig(target=(3.0, 3.0, 0.0)), include_table=False)
    with pytest.raises(GeometryError, match="no point"):
        sense_scene(isolation, away)


@pytest.mark.parametrize("which", ["isolation", "clutter"])
def test_closed_form_table_equals_casting_a_table_mesh(which, request):
    # Differential test of the table shortcut: the same views with the table as a BVH mesh.
    from pydesc.geometry import render_depth
    from pydesc.objects.lathe import table_mesh
    from pydesc.sim.physics import TABLE_THICKNESS_M, PhysicsConfig

    scene = request.getfixturevalue(which)
    sensed = sense_scene(scene)
    side = 2.0 * PhysicsConfig().table_half_extent_m
    meshes = scene.meshes() + [table_mesh(side, TABLE_THICKNESS_M)]
    cast = render_depth(meshes, np.concatenate([scene.poses, np.eye(4)[None]]))
    assert np.abs(sensed.views.depth - cast.depth).max() < 1e-6
    assert np.array_equal(sensed.views.view_index, cast.view_index)
    assert np.abs(sensed.views.points - cast.points).max() < 1e-5
    table_id = len(scene.models)
    expected = np.where(cast.mesh_index == table_id, -1, cast.mesh_index.astype(np.int64))
    assert np.array_equal(sensed.object_index, expected)


def test_implausible_registration_is_discarded(clutter):
    from pydesc.sim.registration import RegistrationConfig

    # With no tolerance beyond 0.5° / 5 mm, the (correct, larger) correction counts as implausible.
    strict = SensingConfig(
        camera_rotation_noise_deg=4.0,
        camera_translation_noise_m=0.01,
        registration=RegistrationConfig(max_correction_sigmas=0.0),
    )
    (report,) = sense_scene(clutter, strict, seed=7).registration
    assert not report.accepted
    assert report.point_error_after_m == report.point_error_before_m
    lenient = SensingConfig(
        camera_rotation_noise_deg=4.0,
        camera_translation_noise_m=0.01,
        registration=RegistrationConfig(max_correction_sigmas=None),
    )
    (report,) = sense_scene(clutter, lenient, seed=7).registration
    assert report.accepted and report.point_error_after_m < 0.0015


def test_cameras_aimed_up_see_the_top_of_a_tall_bottle_the_paper_s_view_misses():
    # The paper's 32° views, aimed at the table centre from 0.5 m, end ~2 cm below the top of a
    # 19.5 cm bottle: for an upside-down one that is its base (BENCHMARKS.md "Why
    # `bottle-isolation` stops at 0.98"). Aimed 8 cm up, they see it whole.
    tall = generate_bottle(2).scaled_to_height(0.195)
    scene = make_isolation_scene(tall, seed=1, config=SceneConfig(rescale=False), face="upside_down")
    top = float(scene.world_vertices(0)[:, 2].max())
    assert top == pytest.approx(0.195, abs=2e-3)
    paper = sense_scene(scene, SensingConfig()).cloud.points[:, 2].max()
    aimed = sense_scene(scene, aim_cameras(SensingConfig(), 0.08)).cloud.points[:, 2].max()
    assert paper < top - 0.015
    assert aimed > top - 0.003


def test_aiming_the_cameras_moves_only_the_target_height():
    base = SensingConfig(sensor=SensorConfig(target=(0.01, -0.02, 0.0), distance_m=0.6))
    aimed = aim_cameras(base, 0.08)
    assert aimed.sensor.target == (0.01, -0.02, 0.08)
    assert aimed.sensor.distance_m == 0.6 and aimed.cloud == base.cloud
    assert aim_cameras(base, None) is base
    for bad in (float("nan"), float("inf"), 0.51, -0.6, "0.1", True):
        with pytest.raises(ValueError, match="camera_target_z"):
            aim_cameras(base, bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`env.camera_target_z`"):
        aim_cameras(base, float("nan"), "env.camera_target_z")
