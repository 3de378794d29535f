"""Tests for the synthetic meshes in :mod:`pydesc.objects.lathe`."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

# ``pydesc.objects.lathe`` the attribute is the re-exported function; fetch the module itself.
lt = importlib.import_module("pydesc.objects.lathe")

SEGMENTS = 48
# Area of a regular S-gon inscribed in the unit circle over pi.
POLYGON_FACTOR = SEGMENTS / (2.0 * math.pi) * math.sin(2.0 * math.pi / SEGMENTS)


def _meshes() -> dict[str, lt.Mesh]:
    return {
        "cylinder": lt.lathe([0.03, 0.03], [0.0, 0.1], segments=SEGMENTS),
        "cone": lt.lathe([0.05, 0.0], [0.0, 0.08], segments=SEGMENTS),
        "bottle": lt.bottle_mesh(),
        "cup": lt.cup_mesh(),
        "handle": lt.torus_handle_mesh(center=(0.0, 0.0, 0.05)),
        "mug": lt.mug_mesh(),
        "box": lt.box_mesh((0.1, 0.2, 0.3), (0.05, 0.1, 0.15)),
    }


@pytest.mark.parametrize("name", list(_meshes()))
def test_mesh_closed_outward_on_table(name: str) -> None:
    vertices, faces = _meshes()[name]
    assert vertices.dtype == np.float64 and vertices.ndim == 2 and vertices.shape[1] == 3
    assert faces.dtype == np.int64 and faces.ndim == 2 and faces.shape[1] == 3
    assert faces.min() >= 0 and faces.max() < len(vertices)
    assert lt.is_closed(faces)
    assert lt.signed_volume(vertices, faces) > 0.0
    # Every face is non-degenerate.
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    assert np.linalg.norm(np.cross(b - a, c - a), axis=1).min() > 1e-12
    if name != "handle":
        assert abs(vertices[:, 2].min()) < 1e-12


def test_every_edge_shared_by_two_faces() -> None:
    _, faces = lt.mug_mesh()
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_open_lathe_is_not_closed() -> None:
    _, faces = lt.lathe([0.03, 0.03], [0.0, 0.1], cap_top=False)
    assert not lt.is_closed(faces)


def test_cylinder_volume() -> None:
    r, h = 0.03, 0.1
    vertices, faces = lt.lathe([r, r], [0.0, h], segments=SEGMENTS)
    volume = lt.signed_volume(vertices, faces)
    assert volume == pytest.approx(math.pi * r * r * h, rel=0.01)
    assert volume == pytest.approx(POLYGON_FACTOR * math.pi * r * r * h, rel=1e-9)


def test_cup_volume() -> None:
    h, r, wall, bottom = 0.10, 0.04, 0.005, 0.008
    vertices, faces = lt.cup_mesh(h, r, wall, bottom, segments=SEGMENTS)
    expected = math.pi * (r * r * h - (r - wall) ** 2 * (h - bottom))
    assert lt.signed_volume(vertices, faces) == pytest.approx(expected, rel=0.02)


def test_bottle_volume_between_bounds() -> None:
    h, r, neck = 0.20, 0.035, 0.013
    vertices, faces = lt.bottle_mesh(h, r, neck)
    volume = lt.signed_volume(vertices, faces)
    assert math.pi * neck * neck * h < volume < math.pi * r * r * h
    # Body cylinder alone (60 % of the height) is a lower bound.
    assert volume > POLYGON_FACTOR * math.pi * r * r * 0.6 * h
    assert vertices[:, 2].max() == pytest.approx(h)


def test_mug_handle_outside_cavity_and_on_plus_x() -> None:
    h, r, wall = 0.10, 0.04, 0.005
    cup_v, cup_f = lt.cup_mesh(h, r, wall)
    vertices, faces = lt.mug_mesh(h, r, wall)
    handle = vertices[len(cup_v) :]
    assert lt.is_closed(faces[len(cup_f) :] - len(cup_v))
    assert handle[:, 0].min() >= r - wall - 1e-12  # never inside the cavity
    assert handle[:, 0].max() > r + 0.02  # sticks out on +x
    assert handle[:, 2].max() < h and handle[:, 2].min() > 0.0


def test_box_and_table() -> None:
    vertices, faces = lt.table_mesh(size=1.0, thickness=0.05)
    assert vertices[:, 2].max() == pytest.approx(0.0)
    assert vertices[:, 2].min() == pytest.approx(-0.05)
    assert lt.signed_volume(vertices, faces) == pytest.approx(0.05)
    assert lt.is_closed(faces)


def test_pose_matrix_and_transform() -> None:
    t = lt.pose_matrix((1.0, 2.0, 3.0), yaw=0.3, roll=-0.7, pitch=0.2)
    rotation = t[:3, :3]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(t[3], [0.0, 0.0, 0.0, 1.0])
    yaw_only = lt.pose_matrix(yaw=0.5 * math.pi)
    np.testing.assert_allclose(lt.transform_mesh([[1.0, 0.0, 0.0]], yaw_only), [[0.0, 1.0, 0.0]], atol=1e-12)
    roll_only = lt.pose_matrix(roll=0.5 * math.pi)
    np.testing.assert_allclose(
        lt.transform_mesh([[0.0, 0.0, 1.0]], roll_only), [[0.0, -1.0, 0.0]], atol=1e-12
    )
    # A rigid motion keeps the volume and the orientation.
    vertices, faces = lt.mug_mesh()
    moved = lt.transform_mesh(vertices, t)
    assert lt.signed_volume(moved, faces) == pytest.approx(lt.signed_volume(vertices, faces), rel=1e-9)


def _footprint(vertices_world: np.ndarray) -> tuple[np.ndarray, float]:
    xy = vertices_world[:, :2]
    centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return centre, float(np.linalg.norm(xy - centre, axis=1).max())


@pytest.mark.parametrize("seed", range(10))
def test_seven_mug_scene(seed: int) -> None:
    scene = lt.seven_mug_scene(seed)
    assert len(scene) == 7
    footprints = []
    lying = 0
    for vertices, faces, pose in scene:
        assert pose.shape == (4, 4)
        assert lt.is_closed(faces)
        world = lt.transform_mesh(vertices, pose)
        assert abs(world[:, 2].min()) < 1e-9  # resting on the table
        axis_z = pose[2, 2]
        assert abs(axis_z - 1.0) < 1e-9 or abs(axis_z) < 1e-9  # upright or on its side
        lying += abs(axis_z) < 1e-9
        centre, radius = _footprint(world)
        assert np.all(np.abs(centre) <= 0.15 + 1e-9)
        footprints.append((centre, radius))
    assert 1 <= lying <= 2
    for i in range(7):
        for j in range(i + 1, 7):
            (ci, ri), (cj, rj) = footprints[i], footprints[j]
            assert np.linalg.norm(ci - cj) >= ri + rj + 0.01 - 1e-9


def test_seven_mug_scene_deterministic_and_varied() -> None:
    a, b, c = lt.seven_mug_scene(3), lt.seven_mug_scene(3), lt.seven_mug_scene(4)
    for (va, fa, ta), (vb, fb, tb) in zip(a, b):
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(fa, fb)
        np.testing.assert_array_equal(ta, tb)
    assert any(not np.array_equal(ta, tc) for (_, _, ta), (_, _, tc) in zip(a, c))
    heights = [v[:, 2].max() for v, _, _ in a]
    assert len(set(np.round(heights, 6))) == 7


def test_seven_mug_scene_all_upright() -> None:
    for _vertices, _, pose in lt.seven_mug_scene(1, n_lying=0):
        assert pose[2, 2] == pytest.approx(1.0)


def test_bottle_scene() -> None:
    ((vertices, faces, pose),) = lt.bottle_scene()
    np.testing.assert_array_equal(pose, np.eye(4))
    assert lt.is_closed(faces)
    assert abs(vertices[:, 2].min()) < 1e-12


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radii": [0.1, 0.0, 0.1], "heights": [0.0, 0.1, 0.2]},
        {"radii": [0.1, 0.1], "heights": [0.0, 0.0]},
        {"radii": [0.1], "heights": [0.0, 0.1]},
        {"radii": [-0.1, 0.1], "heights": [0.0, 0.1]},
    ],
)
def test_lathe_rejects_bad_profiles(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        lt.lathe(**kwargs)
