"""Physics with real SAPIEN (CPU PhysX): objects stay upright, tilted ones fall, clutter dumps settle."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc.objects.categories import get_category
from pydesc.objects.generator import generate_bottle, generate_mug
from pydesc.sim.physics import PhysicsConfig, PhysicsScene, SimulationError, principal_inertia
from pydesc.sim.scenes import (
    RESTING_FACES,
    SceneConfig,
    make_clutter_scene,
    make_isolation_scene,
    resting_face_rotation,
)

THREE_SECONDS = int(round(3.0 / PhysicsConfig().timestep_s))


@pytest.fixture(scope="module")
def mug():
    return generate_mug(11).scaled_to_height(0.10)


@pytest.fixture(scope="module")
def bottle():
    return generate_bottle(7).scaled_to_height(0.18)


@pytest.fixture(scope="module")
def mug_pool():
    return [generate_mug(s) for s in range(4)]


@pytest.fixture(scope="module")
def bottle_pool():
    return [generate_bottle(s) for s in range(4)]


def _tilt_deg(T: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))


def _on_table(model, rotation: np.ndarray) -> np.ndarray:
    """Pose with the rotated model's lowest point 1 mm above the table and its footprint centred."""
    rotated = model.vertices @ rotation.T
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = [0.0, 0.0, 0.001 - rotated[:, 2].min()]
    return T


def _rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.mark.parametrize("which", ["mug", "bottle"])
def test_upright_object_stays_upright_for_three_seconds(which, request):
    model = request.getfixturevalue(which)
    sim = PhysicsScene()
    start = _on_table(model, np.eye(3))
    sim.add_object(model, start)
    sim.step(THREE_SECONDS)
    T = sim.pose(0)
    assert _tilt_deg(T) < 1.0
    assert np.linalg.norm(T[:2, 3] - start[:2, 3]) < 0.003
    assert abs(T[2, 3]) < 0.002  # resting on z = 0: the canonical base is at the origin
    assert sim.speeds().max() < 0.01


@pytest.mark.parametrize("which", ["mug", "bottle"])
def test_object_tilted_sixty_degrees_falls_over(which, request):
    model = request.getfixturevalue(which)
    sim = PhysicsScene()
    sim.add_object(model, _on_table(model, _rot_x(60.0)))
    sim.step(THREE_SECONDS)
    # It ends lying on its side (about 90°, the handle or rim may prop it a little), not back upright.
    assert 70.0 < _tilt_deg(sim.pose(0)) < 110.0


def test_body_mass_properties_come_from_the_watertight_solid(mug):
    moments, axes = principal_inertia(mug.inertia)
    assert np.allclose(axes @ np.diag(moments) @ axes.T, mug.inertia, rtol=1e-9, atol=1e-15)
    assert np.linalg.det(axes) > 0
    lo, hi = get_category("mug").mass_range_kg
    assert lo <= mug.mass_kg <= hi
    sim = PhysicsScene()
    sim.add_object(mug, _on_table(mug, np.eye(3)))
    assert sim.bodies[0].get_mass() == pytest.approx(mug.mass_kg, rel=1e-6)


@pytest.mark.parametrize("face", RESTING_FACES)
def test_isolation_scene_rests_on_the_requested_face(mug_pool, face):
    scene = make_isolation_scene(mug_pool[1], seed=3, face=face)
    assert scene.at_rest
    assert scene.resting_face == face
    lo, hi = get_category("mug").height_range_m
    assert lo - 1e-9 <= scene.models[0].height_m <= hi + 1e-9
    tilt = float(scene.up_tilt_deg()[0])
    if face == "+x":
        # The generator puts the handle on +x: a mug put down on its handle is unstable and tips,
        # usually onto its base. Physics decides; only rest is required.
        assert tilt < 100.0
    else:
        expected = {"upright": 0.0, "upside_down": 180.0}.get(face, 90.0)
        # Lying on its side a tapered mug tilts by its taper (about 5-10°); allow that and more.
        assert abs(tilt - expected) < (3.0 if face in ("upright", "upside_down") else 35.0)
    lowest = scene.world_vertices(0)[:, 2].min()
    assert -0.002 < lowest < 0.002


def test_isolation_faces_are_drawn_uniformly_with_upside_down_included(bottle_pool):
    faces = [make_isolation_scene(bottle_pool[0], seed=s).resting_face for s in range(60)]
    counts = {f: faces.count(f) for f in RESTING_FACES}
    assert all(c > 0 for c in counts.values()), counts


def test_isolation_scene_is_deterministic(bottle_pool):
    a = make_isolation_scene(bottle_pool[2], seed=5)
    b = make_isolation_scene(bottle_pool[2], seed=5)
    c = make_isolation_scene(bottle_pool[2], seed=6)
    assert np.array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses, c.poses)


@pytest.mark.parametrize("category", ["mug", "bottle"])
def test_clutter_dump_ends_at_rest_on_the_table(category, mug_pool, bottle_pool):
    pool = mug_pool if category == "mug" else bottle_pool
    config = SceneConfig()
    for seed in range(2):
        scene = make_clutter_scene(pool, seed=seed, config=config)
        assert len(scene.models) == config.clutter_count
        assert scene.complete, f"seed {seed}: not at rest after {scene.steps} steps ({scene.off_table})"
        sim = scene.physics()
        assert sim.speeds().max() < 1e-9  # a fresh scene at the settled poses starts still
        lo, hi = get_category(category).height_range_m
        for i, model in enumerate(scene.models):
            world = scene.world_vertices(i)
            assert world[:, 2].min() > -0.002, f"object {i} is below the table top"
            com = scene.poses[i, :3, :3] @ model.center_of_mass + scene.poses[i, :3, 3]
            assert np.linalg.norm(com[:2]) < config.clutter_keep_radius_m
            assert lo - 1e-9 <= model.height_m <= hi + 1e-9
        # Settled means still: another second of simulation moves nothing noticeably.
        sim.step(240)
        moved = np.linalg.norm(sim.poses()[:, :3, 3] - scene.poses[:, :3, 3], axis=1)
        assert moved.max() < 0.005


def test_clutter_objects_do_not_interpenetrate(mug_pool):
    import trimesh

    scene = make_clutter_scene(mug_pool, seed=5)
    meshes = [
        trimesh.Trimesh(scene.world_vertices(i), m.faces, process=False) for i, m in enumerate(scene.models)
    ]
    rng = np.random.default_rng(0)
    deepest = 0.0
    for i, model in enumerate(scene.models):
        points = scene.world_vertices(i)[rng.choice(len(model.vertices), 300, replace=False)]
        for j, other in enumerate(meshes):
            lo, hi = other.bounds
            if i == j or not (np.all(points.max(axis=0) > lo) and np.all(points.min(axis=0) < hi)):
                continue
            deepest = max(deepest, float(trimesh.proximity.signed_distance(other, points).max()))
    assert deepest < 0.0015, f"objects interpenetrate by {deepest * 1e3:.2f} mm"


def test_clutter_objects_that_fall_off_are_dropped_again(mug_pool):
    # A wide drop spread throws objects off a small table; they must come back.
    config = SceneConfig(
        physics=PhysicsConfig(table_half_extent_m=0.2),
        clutter_position_std_m=0.12,
        clutter_keep_radius_m=0.19,
    )
    scene = make_clutter_scene(mug_pool, seed=1, config=config)
    assert scene.redrops > 0
    assert scene.complete, (scene.at_rest, scene.off_table)
    for i, model in enumerate(scene.models):
        com = scene.poses[i, :3, :3] @ model.center_of_mass + scene.poses[i, :3, 3]
        assert com[2] > 0.0


def test_resting_face_rotations_put_the_named_axis_down():
    axes = {"+x": [1, 0, 0], "-x": [-1, 0, 0], "+y": [0, 1, 0], "-y": [0, -1, 0], "upside_down": [0, 0, 1]}
    for face, axis in axes.items():
        R = resting_face_rotation(face)
        assert np.allclose(R @ np.array(axis, float), [0.0, 0.0, -1.0])
        assert np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(resting_face_rotation("upright"), np.eye(3))


def test_bad_scene_input_gives_clear_errors(mug_pool, bottle_pool):
    with pytest.raises(ValueError, match="unknown resting face"):
        make_isolation_scene(mug_pool[0], seed=0, face="sideways")
    with pytest.raises(TypeError, match="ObjectModel"):
        make_isolation_scene("mug.obj", seed=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="empty"):
        make_clutter_scene([], seed=0)
    with pytest.raises(ValueError, match="one category"):
        make_clutter_scene([mug_pool[0], bottle_pool[0]], seed=0)
    with pytest.raises(ValueError, match="finite"):
        PhysicsScene().add_object(mug_pool[0], np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="timestep_s"):
        PhysicsConfig(timestep_s=0.0)
    with pytest.raises(ValueError, match="clutter_count"):
        SceneConfig(clutter_count=0)
    assert issubclass(SimulationError, RuntimeError)


def test_clutter_scene_is_identical_across_processes():
    import subprocess
    import sys

    code = (
        "import hashlib, warnings; warnings.simplefilter('ignore');"
        "from pydesc.objects.generator import generate_bottle;"
        "from pydesc.sim.scenes import make_clutter_scene;"
        "s = make_clutter_scene([generate_bottle(k) for k in range(3)], seed=9);"
        "print(hashlib.sha256(s.poses.tobytes()).hexdigest(), s.steps)"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    outputs = [r.stdout.strip().splitlines()[-1] for r in runs]
    assert outputs[0] == outputs[1]
