"""Convex decomposition of imported meshes: coacd, its disk cache and the shipped seeds.

:func:`decompose_convex` returns the convex parts used as an imported object's collision shape:
coacd's parts (run with :data:`COACD_SETTINGS`), each reduced to at most
:data:`~pydesc.objects.model.MAX_HULL_VERTICES` vertices by :func:`_bounded_hull`, or the single
convex hull. coacd's results are cached on disk by mesh and settings hash, and the smoke set's ship
as seed files under ``pydesc/assets/decompositions/coacd-<version>/`` (written by
:func:`pydesc.objects.imported._write_smoke_set_seeds`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from pydesc.cache import cache_dir
from pydesc.objects.model import MAX_HULL_VERTICES, MeshError

__all__ = ["COACD_SETTINGS", "DECOMPOSITIONS", "ConvexDecomposition", "decompose_convex"]

# The import pipeline logs under one name, whichever module does the work, so a filter on
# "pydesc.objects.imported" sees its repairs and coacd runs as it did before the split.
logger = logging.getLogger("pydesc.objects.imported")

COACD_SETTINGS: Mapping[str, Any] = {
    "threshold": 0.05,
    "decimate": True,
    "max_ch_vertex": MAX_HULL_VERTICES,
    "seed": 0,
}
"""coacd arguments (DESIGN.md appendix: looser thresholds fill ~15 % of a mug's cavity)."""
DECOMPOSITIONS = ("coacd", "convex_hull")

# Bumped whenever the post-processing of coacd's output changes, so old cache entries are not read.
_DECOMPOSITION_FORMAT = 1
_SEEDS = Path(__file__).resolve().parents[1] / "assets" / "decompositions"
"""The precomputed coacd decompositions shipped with pydesc, one folder per coacd version."""


@dataclass(frozen=True)
class ConvexDecomposition:
    """Convex parts of a mesh and where they came from."""

    parts: tuple[NDArray[np.float64], ...]
    """Vertex sets ``(k, 3)`` [m], ``4 <= k <= MAX_HULL_VERTICES``, each the vertices of its own hull."""
    origin: Literal["computed", "cache", "seed", "convex_hull"]
    """``computed`` (coacd ran now), ``cache`` (read from the disk cache), ``seed`` (read from the
    precomputed decompositions shipped in ``pydesc/assets/decompositions``), ``convex_hull``."""
    cache_path: Path | None = None
    """The cache entry that was read or written (``None`` for ``convex_hull``)."""


def _bounded_hull(
    points: NDArray[np.float64], max_vertices: int = MAX_HULL_VERTICES
) -> NDArray[np.float64] | None:
    """The vertices of a convex hull of at most ``max_vertices`` points that contains ``points``.

    If the hull of ``points`` has too many vertices, a farthest-point subset of them is taken and
    scaled about its centroid just enough that its hull contains every original point (a superset,
    so the collision shape never shrinks). ``None`` if the points span no volume.
    """
    from scipy.spatial import ConvexHull, QhullError

    points = np.asarray(points, dtype=np.float64)
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    extent = float(np.ptp(points, axis=0).max())
    if not hull.volume > 1e-9 * extent**3:
        return None
    verts = points[hull.vertices]
    if len(verts) <= max_vertices:
        return np.ascontiguousarray(verts)
    chosen = [int(np.argmax(np.linalg.norm(verts - verts.mean(axis=0), axis=1)))]
    distance = np.linalg.norm(verts - verts[chosen[0]], axis=1)
    for _ in range(max_vertices - 1):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(verts - verts[chosen[-1]], axis=1))
    subset = verts[chosen]
    centre = subset.mean(axis=0)
    try:
        facets = ConvexHull(subset).equations  # n·x + d <= 0 inside
    except QhullError:
        facets = np.zeros((0, 4))
    height = -(facets[:, :3] @ centre + facets[:, 3])  # > 0: distance of the centre to each facet
    if len(facets) == 0 or not (height > 1e-12 * extent).all():
        # A sliver the subset cannot span: its bounding box is still a superset.
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    factor = max(1.0, float(((verts - centre) @ facets[:, :3].T / height).max()))
    return np.ascontiguousarray(centre + (subset - centre) * factor)


def _coacd_version() -> str:
    return version("coacd")


def _cache_key(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> str:
    mesh_hash = hashlib.sha256()
    mesh_hash.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    mesh_hash.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    settings = json.dumps({**COACD_SETTINGS, "format": _DECOMPOSITION_FORMAT}, sort_keys=True)
    return f"{mesh_hash.hexdigest()[:32]}-{hashlib.sha256(settings.encode()).hexdigest()[:12]}.npz"


def _read_parts(path: Path) -> tuple[NDArray[np.float64], ...] | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            sizes, points = z["part_sizes"], z["part_vertices"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as e:
        logger.warning("ignoring unreadable decomposition cache entry %s (%s)", path, e)
        return None
    return tuple(np.ascontiguousarray(p) for p in np.split(points, np.cumsum(sizes)[:-1]))


def _write_parts(path: Path, parts: tuple[NDArray[np.float64], ...]) -> None:
    from pydesc.cache import atomic_savez

    sizes = np.array([len(p) for p in parts], dtype=np.int64)
    # atomic, per-process temporary name: a crash or a parallel build never leaves a half-written entry
    atomic_savez(path, part_sizes=sizes, part_vertices=np.concatenate(parts, axis=0))


def decompose_convex(
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    *,
    method: Literal["coacd", "convex_hull"] = "coacd",
    name: str = "mesh",
    use_cache: bool = True,
) -> ConvexDecomposition:
    """Convex parts covering the closed mesh ``vertices (V,3) [m]``, ``faces (F,3)``.

    ``coacd`` runs coacd with :data:`COACD_SETTINGS` (2–120 s per mesh). Its result is stored under
    ``cache_dir("coacd", "coacd-<version>")/<mesh sha256>-<settings hash>.npz``; with ``use_cache``
    that entry, or a shipped seed under ``pydesc/assets/decompositions/coacd-<version>/``, is read
    instead of running coacd again. ``convex_hull`` returns the single hull (exact for convex
    objects). Every part has at most :data:`MAX_HULL_VERTICES` vertices (see :func:`_bounded_hull`).
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if method == "convex_hull":
        hull = _bounded_hull(vertices)
        if hull is None:
            raise MeshError(f"{name}: the mesh spans no volume, so it has no convex hull")
        return ConvexDecomposition((hull,), "convex_hull")
    if method != "coacd":
        raise ValueError(f"decomposition method must be one of {', '.join(DECOMPOSITIONS)}, got {method!r}")

    subdir = f"coacd-{_coacd_version()}"
    key = _cache_key(vertices, faces)
    path = cache_dir("coacd", subdir) / key
    seed = _SEEDS / subdir / key
    if use_cache:
        if path.is_file() and (cached := _read_parts(path)) is not None:
            return ConvexDecomposition(cached, "cache", path)
        if seed.is_file() and (seeded := _read_parts(seed)) is not None:
            return ConvexDecomposition(seeded, "seed", seed)

    import coacd

    coacd.set_log_level("error")
    logger.info("%s: running coacd on %d faces (can take minutes; cached afterwards)", name, len(faces))
    start = time.perf_counter()
    try:
        raw = coacd.run_coacd(coacd.Mesh(vertices, faces), **COACD_SETTINGS)
    except Exception as e:  # coacd raises bare RuntimeErrors from C++
        raise MeshError(f"{name}: coacd failed ({type(e).__name__}: {e})") from e
    hulls = [_bounded_hull(np.asarray(part_vertices, dtype=np.float64)) for part_vertices, _ in raw]
    parts = tuple(h for h in hulls if h is not None)
    if len(parts) < len(hulls):
        logger.info("%s: dropped %d flat coacd parts", name, len(hulls) - len(parts))
    if not parts:
        raise MeshError(f"{name}: coacd returned no part with volume")
    logger.info("%s: coacd made %d parts in %.1f s", name, len(parts), time.perf_counter() - start)
    _write_parts(path, parts)
    return ConvexDecomposition(parts, "computed", path)
