"""Shared machinery of the procedural generators (:mod:`pydesc.objects.generator`).

Everything :mod:`~pydesc.objects.bottles` and :mod:`~pydesc.objects.mugs` both use: the generator
version and the ``source`` string it stamps on every object, :class:`GeneratorError` and the seed
check, the (r, z) profile helpers (arcs, de-duplication, the least-area covering line), the
circumscribing hull ring, manifold3d → NumPy mesh conversion, the solid checks (one body, expected
genus, positive volume) and :func:`_finish`, the final validation that turns a mesh and its hulls
into an :class:`~pydesc.objects.model.ObjectModel`.
"""

from __future__ import annotations

import math

import manifold3d as m3d
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from pydesc.objects.model import MAX_HULL_VERTICES, MeshError, ObjectModel

__all__ = [
    "GENERATOR_VERSION",
    "HULL_RING_VERTICES",
    "FloatArray",
    "GeneratorError",
    "generated_source",
]

GENERATOR_VERSION = 1
"""Bumped whenever the output for some seed changes; part of every cache key."""

HULL_RING_VERTICES = 32
"""Vertices of a frustum hull's rings: two rings of 32 use the 64-vertex budget exactly."""

FloatArray = NDArray[np.float64]


class GeneratorError(RuntimeError):
    """A generated object failed a validity check. This is a bug in the generator, not bad luck: the
    message names the seed so that it can be reproduced."""


def generated_source(category: str, seed: int) -> str:
    """The :attr:`ObjectModel.source` of a generated object: generator version, category and seed."""
    return f"pydesc generator v{GENERATOR_VERSION}: {category} seed {seed}"


def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r} ({type(seed).__name__})")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return int(seed)


def _arc(
    center: tuple[float, float], radius: float, a0: float, a1: float, n: int
) -> list[tuple[float, float]]:
    """``n`` points of a circular arc (both ends included) in the (r, z) plane, angles in radians."""
    t = np.linspace(a0, a1, n)
    return list(zip(center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)))


def _dedupe(points: list[tuple[float, float]], tol: float = 1e-7) -> FloatArray:
    """Drops consecutive points closer than ``tol`` [m] (manifold's cross-sections round points to
    ~1e-8 m, which would make them coincide)."""
    out = [points[0]]
    for p in points[1:]:
        if math.dist(p, out[-1]) > tol:
            out.append(p)
    return np.asarray(out, dtype=np.float64)


def _cover_line(z: FloatArray, r: FloatArray) -> tuple[float, float]:
    """The line ``l(z) >= r_i`` at every point with the least area over ``[z[0], z[-1]]``.

    That is the supporting line of the points' upper convex hull at the interval's midpoint. Returns
    its values at the two ends. ``z`` is non-decreasing and ``z[-1] > z[0]``.
    """
    order = np.lexsort((r, z))
    hull: list[tuple[float, float]] = []
    for i in order:
        p = (float(z[i]), float(r[i]))
        while len(hull) >= 2:
            (az, ar), (bz, br) = hull[-2], hull[-1]
            if (bz - az) * (p[1] - ar) - (br - ar) * (p[0] - az) >= 0.0:
                hull.pop()
            else:
                break
        hull.append(p)
    z0, z1 = float(z[0]), float(z[-1])
    zm = 0.5 * (z0 + z1)
    for (az, ar), (bz, br) in zip(hull[:-1], hull[1:]):
        if bz > az and az <= zm <= bz:
            slope = (br - ar) / (bz - az)
            return ar + slope * (z0 - az), ar + slope * (z1 - az)
    raise AssertionError("the upper hull spans the interval")  # pragma: no cover


def _ring(radius: float, z: float, n: int, sx: float = 1.0, sy: float = 1.0) -> FloatArray:
    """``(n, 3)`` regular n-gon circumscribing the circle of ``radius`` at height ``z``, then scaled
    by ``(sx, sy)`` in x and y (the circle, scaled the same way, stays inside)."""
    t = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    rho = radius / math.cos(math.pi / n)
    return np.column_stack([sx * rho * np.cos(t), sy * rho * np.sin(t), np.full(n, z)])


def _mesh_from_manifold(solid: m3d.Manifold) -> tuple[FloatArray, NDArray[np.int64]]:
    mesh = solid.to_mesh64()
    vertices = np.array(mesh.vert_properties[:, :3], dtype=np.float64)
    faces = np.array(mesh.tri_verts, dtype=np.int64)
    return vertices, faces


def _check_solid(solid: m3d.Manifold, genus: int, name: str) -> None:
    if solid.status() != m3d.Error.NoError or solid.is_empty():
        raise GeneratorError(f"{name}: manifold3d failed ({solid.status()})")
    if not solid.volume() > 0.0:
        raise GeneratorError(f"{name}: the solid is inside-out (volume {solid.volume():.3g} m³)")
    bodies = len(solid.decompose())
    if bodies != 1:
        raise GeneratorError(f"{name}: expected one body, got {bodies}")
    if solid.genus() != genus:
        raise GeneratorError(f"{name}: expected genus {genus}, got {solid.genus()}")


def _finish(
    object_id: str,
    category: str,
    seed: int,
    vertices: FloatArray,
    faces: NDArray[np.int64],
    parts: list[FloatArray],
) -> ObjectModel:
    """Final checks shared by every generated object, then the model (``from_mesh`` checks the
    winding, the volume and watertightness)."""
    name = f"{object_id} ({category} seed {seed})"
    if vertices[:, 2].min() != 0.0:
        raise GeneratorError(f"{name}: the base is at z = {vertices[:, 2].min():.3g}, not 0")
    for i, p in enumerate(parts):
        if len(p) > MAX_HULL_VERTICES:
            raise GeneratorError(f"{name}: hull {i} has {len(p)} > {MAX_HULL_VERTICES} vertices")
    try:
        model = ObjectModel.from_mesh(
            object_id, category, vertices, faces, parts, generated_source(category, seed)
        )
    except MeshError as e:
        raise GeneratorError(f"{name}: {e}") from e
    # Inside the hull of a vertex subset implies inside the mesh's hull, and qhull on ~300 points is
    # ~10x faster than on all of them; the full hull decides only if the subset says no.
    com = model.center_of_mass
    for subset in (vertices[:: max(1, len(vertices) // 300)], vertices):
        hull = ConvexHull(subset)
        if (hull.equations[:, :3] @ com + hull.equations[:, 3]).max() <= 1e-12:
            return model
    raise GeneratorError(f"{name}: the centre of mass lies outside the convex hull")
