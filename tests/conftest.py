"""Shared tiny fixtures: a bottle and a mug on the table, sensed by two reduced-resolution views."""

from __future__ import annotations

import numpy as np
import pytest

from pydesc import geometry as g
from pydesc.objects import bottle_mesh, mug_mesh, table_mesh

# Half the paper's resolution with the same field of view: fast, yet dense enough (≈ 2.5k voxels)
# for the paper's 20-neighbours-within-1-cm sample filter.
SMALL_SENSOR = g.SensorConfig(intrinsics=g.CameraIntrinsics(96, 96, 165.0, 165.0, 48.0, 48.0))


def _scene(mesh):
    v, f = mesh
    tv, tf = table_mesh()
    return [(v, f), (tv, tf)]


@pytest.fixture(scope="session")
def bottle_scene():
    meshes = _scene(bottle_mesh(segments=24))
    views, cloud = g.observe(meshes, sensor=SMALL_SENSOR)
    return meshes, views, cloud


@pytest.fixture(scope="session")
def mug_scene():
    v, f = mug_mesh(segments=24)
    # Lying on its side, handle up, rotated so both views see into it differently.
    meshes = _scene((v, f))
    pose = np.eye(4)
    views, cloud = g.observe(meshes, np.stack([pose, np.eye(4)]), sensor=SMALL_SENSOR)
    return meshes, views, cloud


@pytest.fixture(scope="session")
def lying_bottle_scene():
    """A bottle thinner than the 6 cm fingers lying along world x: a top-down hand across it can
    only go as deep as the table allows (docs/ALGORITHMS.md §3.5, deepening)."""
    radius = 0.022
    v, f = bottle_mesh(height=0.18, radius=radius, segments=24)
    meshes = _scene((v, f))
    # Rotate the standing bottle onto its side (its axis along world x), body resting on z = 0.
    lie = np.array([[0.0, 0.0, 1.0, -0.09], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, radius], [0, 0, 0, 1]])
    views, cloud = g.observe(meshes, np.stack([lie, np.eye(4)]), sensor=SMALL_SENSOR)
    return meshes, views, cloud
