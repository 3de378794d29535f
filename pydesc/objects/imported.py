"""Imported object meshes: a folder of OBJ/STL/PLY/GLB/GLTF files becomes a list of :class:`ObjectModel`.

Each file is read with trimesh (a glTF scene is merged into one mesh with its node transforms),
checked, optionally repaired, normalized to the canonical frame (metres, +z up, base at z = 0, xy
bounding-box centre at the origin) and given a convex decomposition for collisions (coacd, cached on
disk by mesh hash, or a single convex hull). Mass properties come from the watertight mesh
(:meth:`ObjectModel.from_mesh`), never from the hulls.

``meta.json`` (optional, next to the meshes) gives per-folder defaults and per-file overrides::

    {
      "defaults": {"category": "mug", "up_axis": "+y", "unit_scale": 0.001},
      "files": {
        "tall_mug.stl": {"scale_to_height_m": 0.11},
        "scan.ply": {"category": "bottle", "repair": true, "decomposition": "convex_hull"}
      }
    }

Only the two top-level keys ``defaults`` and ``files`` are allowed; ``files`` maps a file name in the
folder to its settings. Settings (all optional):

``category``
    A registered category name (:mod:`pydesc.objects.categories`); required somewhere (argument,
    ``files`` or ``defaults``).
``up_axis``
    The file's axis that points up, one of ``"+z" "-z" "+y" "-y" "+x" "-x"``; it is rotated onto +z
    by a proper rotation. Default ``"+z"``, except ``"+y"`` for ``.glb``/``.gltf`` (the glTF convention).
``unit_scale``
    Factor that turns file units into metres (``0.001`` for millimetres). Default ``1.0``.
``scale_to_height_m``
    If given, the normalized mesh is then scaled uniformly to this height [m].
``repair``
    ``true`` to repair the mesh (see below). Default ``false``.
``decomposition``
    ``"coacd"`` (default) or ``"convex_hull"`` (one hull: fast, exact for convex objects).

Precedence, per setting: a keyword argument that is not ``None`` > the file's ``files`` entry >
``defaults`` > the built-in default. A malformed ``meta.json`` (not JSON, unknown key, bad value, a
``files`` entry naming no mesh in the folder) raises :class:`MetaFileError` naming the file and key.

Cleaning that never changes the solid is always done: duplicate vertices are merged by position (UV
seams are ignored; geometries of a scene that are closed on their own are not welded to each other),
zero-area and duplicate faces and zero-volume pieces are dropped, and several closed pieces are fused
into one solid with manifold3d (their union minus enclosed inward-facing shells, which are cavities),
so overlaps are not counted twice in the mass. Without ``repair`` a mesh that is still open or
inside-out is rejected with a :class:`MeshError` naming the file. With ``repair=True`` the winding is
made consistent per piece; each hole whose perimeter is at most ``MAX_HOLE_PERIMETER_FRACTION`` of the
bounding-box diagonal is capped with a fan about its centroid (right for the convex, nearly planar
holes of handle ends or bottle mouths; a large hole such as the missing bottom of a single-sided cup
is left, and the file rejected); a mesh whose total signed volume is negative is flipped as a whole,
and then any inward-facing piece that no other piece encloses is flipped. Every repair is logged as a
warning. Repair is off by default because it changes the geometry; the shipped smoke set opts in
through its ``meta.json``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
import time
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from pydesc.cache import cache_dir
from pydesc.objects.categories import CATEGORIES, UnknownCategoryError, get_category
from pydesc.objects.model import MAX_HULL_VERTICES, MeshError, ObjectModel, validate_mesh

__all__ = [
    "COACD_SETTINGS",
    "MESH_SUFFIXES",
    "ConvexDecomposition",
    "ImportResult",
    "MetaFileError",
    "decompose_convex",
    "load_mesh_file",
    "load_mesh_folder",
    "load_smoke_set",
    "smoke_set_folder",
]

logger = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf")
"""File suffixes read as meshes (case-insensitive); other files in a folder are ignored."""

COACD_SETTINGS: Mapping[str, Any] = {
    "threshold": 0.05,
    "decimate": True,
    "max_ch_vertex": MAX_HULL_VERTICES,
    "seed": 0,
}
"""coacd arguments (DESIGN.md appendix: looser thresholds fill ~15 % of a mug's cavity)."""

MAX_HOLE_PERIMETER_FRACTION = 0.5
"""With ``repair``, a hole is capped only if its perimeter is at most this fraction of the mesh's
bounding-box diagonal."""

UP_AXES = ("+z", "-z", "+y", "-y", "+x", "-x")
DECOMPOSITIONS = ("coacd", "convex_hull")

# Proper rotations (det +1, so the winding survives) taking each file axis onto +z.
_UP_ROTATIONS = {
    "+z": np.eye(3),
    "-z": np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),
    "+y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "+x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),
    "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
}
_SETTING_KEYS = ("category", "up_axis", "unit_scale", "scale_to_height_m", "repair", "decomposition")
# Bumped whenever the post-processing of coacd's output changes, so old cache entries are not read.
_DECOMPOSITION_FORMAT = 1
_ASSETS = Path(__file__).resolve().parents[1] / "assets"


class MetaFileError(ValueError):
    """A ``meta.json`` (or keyword argument) that is not valid: the message names the file and key."""


# ---------------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class _Settings:
    category: str | None = None
    up_axis: str | None = None
    unit_scale: float = 1.0
    scale_to_height_m: float | None = None
    repair: bool = False
    decomposition: str = "coacd"


def _check_setting(key: str, value: Any, where: str) -> Any:
    """``value`` for setting ``key`` if valid, else :class:`MetaFileError` naming ``where`` and ``key``."""
    if key not in _SETTING_KEYS:
        raise MetaFileError(f"{where}: unknown key {key!r}; allowed keys: {', '.join(_SETTING_KEYS)}")
    if key == "category":
        ok, expected = isinstance(value, str), "a category name"
    elif key == "up_axis":
        ok, expected = value in UP_AXES, "one of " + ", ".join(UP_AXES)
    elif key in ("unit_scale", "scale_to_height_m"):
        number = isinstance(value, int | float) and not isinstance(value, bool)
        ok, expected = number and math.isfinite(value) and value > 0, "a positive finite number"
        value = float(value) if ok else value
    elif key == "repair":
        ok, expected = isinstance(value, bool), "true or false"
    else:
        ok, expected = value in DECOMPOSITIONS, "one of " + ", ".join(DECOMPOSITIONS)
    if not ok:
        raise MetaFileError(f"{where}: {key!r} must be {expected}, got {value!r}")
    return value


def _settings_from(entries: Mapping[str, Any], where: str, base: _Settings) -> _Settings:
    if not isinstance(entries, Mapping):
        raise MetaFileError(f"{where}: must be a JSON object of settings, got {type(entries).__name__}")
    values = {key: _check_setting(key, value, where) for key, value in entries.items()}
    return _Settings(**{**base.__dict__, **values})


def _read_meta(folder: Path) -> tuple[_Settings, dict[str, _Settings]]:
    """Folder defaults and per-file settings from ``folder/meta.json`` (empty if there is none)."""
    path = folder / "meta.json"
    if not path.is_file():
        return _Settings(), {}
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise MetaFileError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(meta, dict):
        raise MetaFileError(f"{path}: must hold a JSON object with 'defaults' and/or 'files'")
    unknown = sorted(set(meta) - {"defaults", "files"})
    if unknown:
        raise MetaFileError(f"{path}: unknown top-level key {unknown[0]!r}; allowed: 'defaults', 'files'")
    defaults = _settings_from(meta.get("defaults", {}), f"{path} [defaults]", _Settings())
    files = meta.get("files", {})
    if not isinstance(files, dict):
        raise MetaFileError(f"{path}: 'files' must map file names to settings")
    per_file = {}
    for name, entries in files.items():
        if not (folder / name).is_file() or Path(name).suffix.lower() not in MESH_SUFFIXES:
            raise MetaFileError(f"{path}: 'files' key {name!r} names no mesh file in {folder}")
        per_file[name] = _settings_from(entries, f"{path} [files][{name!r}]", defaults)
    return defaults, per_file


def _resolve(base: _Settings, path: Path, overrides: Mapping[str, Any]) -> _Settings:
    """``base`` with the non-``None`` keyword overrides applied (checked like meta.json values)."""
    given = {k: v for k, v in overrides.items() if v is not None}
    settings = _settings_from(given, f"{path}: argument", base)
    if settings.up_axis is None:
        default_up = "+y" if path.suffix.lower() in (".glb", ".gltf") else "+z"
        settings = _Settings(**{**settings.__dict__, "up_axis": default_up})
    return settings


# ---------------------------------------------------------------------------------- reading


def _read_triangles(path: Path) -> list[tuple[NDArray[np.float64], NDArray[np.int64]]]:
    """The file's meshes as raw ``(vertices (V,3), faces (F,3))``, one per geometry instance (a
    scene node's transform applied); every reader failure becomes a :class:`MeshError`."""
    import trimesh

    fmt = path.suffix.lower().lstrip(".")
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: the file is empty")
    try:
        loaded = trimesh.load(str(path), file_type=fmt, process=False)
        if isinstance(loaded, trimesh.Scene):
            meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)] if loaded.geometry else []
            if not meshes:
                raise MeshError(f"{path}: holds no triangle mesh (not a valid {fmt.upper()} file?)")
        elif isinstance(loaded, trimesh.Trimesh):
            meshes = [loaded]
        else:
            raise MeshError(f"{path}: holds a {type(loaded).__name__}, not a triangle mesh")
        pieces = [
            (np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)) for m in meshes
        ]
    except MeshError:
        raise
    except Exception as e:  # trimesh raises many types (ValueError, IndexError, KeyError, ...)
        raise MeshError(f"{path}: cannot be read as {fmt.upper()} ({type(e).__name__}: {e})") from e
    pieces = [(v, f) for v, f in pieces if len(v) and len(f)]
    if not pieces:
        raise MeshError(f"{path}: holds no triangles")
    bad = sum(int((~np.isfinite(v).all(axis=1)).sum()) for v, _ in pieces)
    if bad:
        raise MeshError(f"{path}: {bad} vertices are not finite (NaN or inf)")
    return pieces


# ---------------------------------------------------------------------------------- cleaning and repair


def _half_edges(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def _open_half_edges(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """Directed edges ``(E, 2)`` whose undirected edge is used by exactly one face (the boundary)."""
    he = _half_edges(faces)
    _, inverse, counts = np.unique(np.sort(he, axis=1), axis=0, return_inverse=True, return_counts=True)
    return he[counts[inverse.ravel()] == 1]


def _is_closed(faces: NDArray[np.int64]) -> bool:
    """Watertight and consistently wound: every directed edge once, and its reverse once."""
    he = _half_edges(faces)
    n = int(faces.max()) + 1
    forward = he[:, 0] * n + he[:, 1]
    if len(np.unique(forward)) != len(forward):
        return False
    return bool(np.isin(he[:, 1] * n + he[:, 0], forward).all())


def _signed_volume(v: NDArray[np.float64], f: NDArray[np.int64]) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _winding_number(
    points: NDArray[np.float64], v: NDArray[np.float64], f: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Generalized winding number ``(P,)`` of a closed mesh at ``points``: ≈ 1 inside, 0 outside."""
    total = np.zeros(len(points))
    for start in range(0, len(f), 4096):  # chunks bound the (P, chunk, 3) temporaries
        a, b, c = (v[f[start : start + 4096, k]][None] - points[:, None] for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        denom = (
            la * lb * lc
            + np.einsum("pfi,pfi->pf", a, b) * lc
            + np.einsum("pfi,pfi->pf", b, c) * la
            + np.einsum("pfi,pfi->pf", c, a) * lb
        )
        total += np.arctan2(det, denom).sum(axis=1)
    return total / (2.0 * np.pi)


def _cap_holes(
    v: NDArray[np.float64], f: NDArray[np.int64], max_perimeter: float
) -> tuple[NDArray[np.float64], NDArray[np.int64], int]:
    """Caps each boundary loop of perimeter ≤ ``max_perimeter`` [m] with a fan about its centroid.

    Returns the new vertices and faces and the number of holes capped. Loops that cannot be traced
    (a vertex on two boundary loops, i.e. a non-manifold boundary) are left open.
    """
    boundary = _open_half_edges(f)
    following: dict[int, int] = {}
    for a, b in boundary:
        if int(a) in following:
            return v, f, 0
        following[int(a)] = int(b)
    new_vertices, new_faces, seen = [v], [f], set()
    count = len(v)
    for start in following:
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        nxt = following[start]
        while nxt != start:
            if nxt in seen or nxt not in following:
                return v, f, 0
            loop.append(nxt)
            seen.add(nxt)
            nxt = following[nxt]
        ring = np.array(loop)
        perimeter = float(np.linalg.norm(v[np.roll(ring, -1)] - v[ring], axis=1).sum())
        if len(ring) < 3 or perimeter > max_perimeter:
            continue
        new_vertices.append(v[ring].mean(axis=0, keepdims=True))
        # The face holding boundary edge a→b runs it forward, so the cap must run b→a.
        new_faces.append(np.column_stack([np.roll(ring, -1), ring, np.full(len(ring), count)]))
        count += 1
    capped = len(new_vertices) - 1
    return np.vstack(new_vertices), np.vstack(new_faces), capped


def _manifold_of(v: NDArray[np.float64], f: NDArray[np.int64], name: str) -> Any:
    import manifold3d

    used, local = np.unique(f, return_inverse=True)
    mesh = manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(v[used]), tri_verts=local.reshape(-1, 3).astype(np.uint64)
    )
    solid = manifold3d.Manifold(mesh)
    if solid.status() != manifold3d.Error.NoError:
        raise MeshError(f"{name}: manifold3d rejects a closed piece of the mesh ({solid.status()})")
    return solid


def _merged(v: NDArray[np.float64], f: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Duplicate vertices merged by position (no visuals are attached, so UV seams do not split)."""
    import trimesh

    mesh = trimesh.Trimesh(v, f, process=False, validate=False)
    mesh.merge_vertices()
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def _concatenated(
    pieces: list[tuple[NDArray[np.float64], NDArray[np.int64]]],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    offsets = np.cumsum([0] + [len(v) for v, _ in pieces[:-1]])
    return np.vstack([v for v, _ in pieces]), np.vstack([f + o for (_, f), o in zip(pieces, offsets)])


def _welded(
    pieces: list[tuple[NDArray[np.float64], NDArray[np.int64]]],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """One vertex/face array from a file's geometries. Geometries that are closed on their own stay
    apart (welding touching pieces, e.g. of a collision decomposition, would make non-manifold
    edges); otherwise all are merged by position, so parts split along a seam (multi-material
    files) close each other."""
    merged = [_merged(v, f) for v, f in pieces]
    if len(merged) == 1 or all(_is_closed(f) for _, f in merged):
        return _concatenated(merged)
    return _merged(*_concatenated(merged))


def _solidify(
    pieces: list[tuple[NDArray[np.float64], NDArray[np.int64]]], name: str, repair: bool
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """One clean, closed, outward-wound solid from a file's raw geometries, or a :class:`MeshError`."""
    import manifold3d
    import trimesh

    mesh = trimesh.Trimesh(*_welded(pieces), process=False, validate=False)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    v, f = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    if len(f) == 0:
        raise MeshError(f"{name}: every face is degenerate (zero area)")
    extent = float(np.ptp(v, axis=0).max())
    diagonal = float(np.linalg.norm(np.ptp(v, axis=0)))
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(f))

    bodies: list[tuple[NDArray[np.int64], float]] = []
    for label in np.unique(labels):
        fb = f[labels == label]
        if repair:
            piece = trimesh.Trimesh(v, fb, process=False, validate=False)
            trimesh.repair.fix_winding(piece)
            if not np.array_equal(piece.faces, fb):
                logger.warning("%s: made the winding of a piece consistent", name)
            fb = np.asarray(piece.faces, dtype=np.int64)
            n_faces = len(fb)
            v, fb, capped = _cap_holes(v, fb, MAX_HOLE_PERIMETER_FRACTION * diagonal)
            if capped:
                logger.warning("%s: capped %d hole(s) in a piece of %d faces", name, capped, n_faces)
        if not _is_closed(fb):
            n_open = len(_open_half_edges(fb))
            hint = (
                f"holes longer than {MAX_HOLE_PERIMETER_FRACTION:g} x the bounding-box diagonal or "
                "non-manifold edges remain"
                if repair
                else 'pass repair=True (or "repair": true in meta.json) to try to close it'
            )
            defect = f"{n_open} open edges" if n_open else "faces wound inconsistently"
            raise MeshError(
                f"{name}: the mesh is not watertight ({defect} in a piece of {len(fb)} faces; "
                f"{hint}), so it has no mass properties"
            )
        volume = _signed_volume(v, fb)
        if abs(volume) <= 1e-6 * extent**3:
            logger.info("%s: dropped a closed piece of %d faces that encloses no volume", name, len(fb))
            continue
        bodies.append((fb, volume))
    if not bodies:
        raise MeshError(f"{name}: the mesh encloses no volume (degenerate or not a solid)")
    if repair and sum(vol for _, vol in bodies) < 0.0:
        # The whole file is inside-out (e.g. exported with a mirrored transform): flip it all at once,
        # so that its cavities stay cavities.
        logger.warning("%s: flipped the mesh, which was inside-out", name)
        bodies = [(fb[:, ::-1], -vol) for fb, vol in bodies]

    outward = [fb for fb, vol in bodies if vol > 0]
    cavities = []
    for fb, vol in bodies:
        if vol > 0:
            continue
        probe = v[np.unique(fb)[:8]]
        enclosed = (
            bool(outward) and float(np.median(sum(_winding_number(probe, v, fo) for fo in outward))) > 0.5
        )
        if enclosed:
            cavities.append(fb[:, ::-1])  # an inward shell inside a solid: a cavity, kept
        elif repair:
            logger.warning("%s: flipped an inside-out piece of %d faces", name, len(fb))
            outward.append(fb[:, ::-1])
        else:
            raise MeshError(
                f"{name}: the mesh is inside-out (faces wound clockwise, signed volume {vol:.3g}); "
                'pass repair=True (or "repair": true in meta.json) to flip it'
            )
    if not outward:
        raise MeshError(f"{name}: the mesh is inside-out (only inward-facing shells)")
    if len(outward) == 1 and not cavities:
        used, local = np.unique(outward[0], return_inverse=True)
        return v[used], local.reshape(-1, 3).astype(np.int64)

    # Several shells: fuse them so overlaps count once and cavities are subtracted.
    solid = manifold3d.Manifold.batch_boolean(
        [_manifold_of(v, fb, name) for fb in outward], manifold3d.OpType.Add
    )
    if cavities:
        holes = manifold3d.Manifold.batch_boolean(
            [_manifold_of(v, fb, name) for fb in cavities], manifold3d.OpType.Add
        )
        solid = solid - holes
    out = solid.to_mesh64()
    fused_v = np.asarray(out.vert_properties, dtype=np.float64)[:, :3]
    fused_f = np.asarray(out.tri_verts, dtype=np.int64)
    if len(fused_f) == 0:
        raise MeshError(f"{name}: fusing the mesh's {len(outward)} pieces left nothing")
    logger.info("%s: fused %d shells (%d cavities) into one solid", name, len(outward), len(cavities))
    return np.ascontiguousarray(fused_v), np.ascontiguousarray(fused_f)


def _normalize(v: NDArray[np.float64], up_axis: str, unit_scale: float) -> NDArray[np.float64]:
    """Rotates ``up_axis`` onto +z and scales to metres, base at z = 0, xy box centre at the origin."""
    v = (v @ _UP_ROTATIONS[up_axis].T) * unit_scale
    lo, hi = v.min(axis=0), v.max(axis=0)
    return v - np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]])


# ---------------------------------------------------------------------------------- convex decomposition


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
    tmp = path.with_name(path.name + ".tmp.npz")
    sizes = np.array([len(p) for p in parts], dtype=np.int64)
    np.savez(tmp, part_sizes=sizes, part_vertices=np.concatenate(parts, axis=0))
    tmp.replace(path)  # atomic: a crash or a parallel import never leaves a half-written entry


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
    seed = _ASSETS / "decompositions" / subdir / key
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


# ---------------------------------------------------------------------------------- public loaders


@dataclass
class ImportResult:
    """What a folder import produced."""

    models: list[ObjectModel] = field(default_factory=list)
    """The meshes that loaded, in file-name order."""
    failures: list[tuple[Path, str]] = field(default_factory=list)
    """``(file, reason)`` for each mesh file that could not be used."""
    decompositions: dict[str, str] = field(default_factory=dict)
    """``object_id`` → :attr:`ConvexDecomposition.origin` (``computed``, ``cache``, ``seed``, ...)."""

    def summary(self) -> str:
        """One line: how many loaded, how many failed and why."""
        text = f"imported {len(self.models)} meshes, {len(self.failures)} failed"
        if self.failures:
            text += ": " + "; ".join(reason for _, reason in self.failures)  # each names its file
        return text


def _check_category(path: Path, category: str | None) -> str:
    if category is None:
        known = ", ".join(sorted(CATEGORIES))
        raise UnknownCategoryError(
            f'{path}: no object category given (pass category= or set "category" in meta.json); '
            f"known categories: {known}"
        )
    try:
        get_category(category)
    except UnknownCategoryError as e:
        raise UnknownCategoryError(f"{path}: {e}") from None
    return category


def _canonical_mesh(path: Path, settings: _Settings) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The file's closed solid in the canonical frame (metres, +z up, base at z = 0)."""
    name = str(path)
    v, f = _solidify(_read_triangles(path), name, settings.repair)
    assert settings.up_axis is not None  # always set by _resolve
    v = _normalize(v, settings.up_axis, settings.unit_scale)
    if settings.scale_to_height_m is not None:
        v = v * (settings.scale_to_height_m / float(v[:, 2].max()))
    height = float(v[:, 2].max())
    if not 0.01 <= height <= 2.0:
        logger.warning("%s: normalized height is %.4g m; check unit_scale and up_axis", name, height)
    return validate_mesh(v, f, name)


def _load(path: Path, settings: _Settings) -> tuple[ObjectModel, ConvexDecomposition]:
    category = _check_category(path, settings.category)  # before any slow work
    v, f = _canonical_mesh(path, settings)
    method: Literal["coacd", "convex_hull"] = (
        "convex_hull" if settings.decomposition == "convex_hull" else "coacd"
    )
    decomposition = decompose_convex(v, f, method=method, name=str(path))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    model = ObjectModel.from_mesh(
        f"imported/{path.name}", category, v, f, decomposition.parts, source=f"{path} (sha256 {digest})"
    )
    return model, decomposition


def load_mesh_file(
    path: str | Path,
    category: str | None = None,
    *,
    up_axis: str | None = None,
    unit_scale: float | None = None,
    scale_to_height_m: float | None = None,
    repair: bool | None = None,
    decomposition: Literal["coacd", "convex_hull"] | None = None,
    use_meta: bool = True,
) -> ObjectModel:
    """Reads one mesh file as an :class:`ObjectModel` in the canonical frame.

    Arguments left ``None`` come from ``meta.json`` next to the file (if ``use_meta``), else from
    the defaults in the module docstring. Raises :class:`FileNotFoundError`, :class:`MeshError`
    (unreadable, empty, non-finite, open or inside-out mesh), :class:`UnknownCategoryError` or
    :class:`MetaFileError`, each naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported mesh format {path.suffix!r}; supported: {', '.join(MESH_SUFFIXES)}"
        )
    base = _Settings()
    if use_meta:
        defaults, per_file = _read_meta(path.parent)
        base = per_file.get(path.name, defaults)
    given = {
        "category": category,
        "up_axis": up_axis,
        "unit_scale": unit_scale,
        "scale_to_height_m": scale_to_height_m,
        "repair": repair,
        "decomposition": decomposition,
    }
    return _load(path, _resolve(base, path, given))[0]


def load_mesh_folder(
    folder: str | Path,
    category: str | None = None,
    *,
    up_axis: str | None = None,
    unit_scale: float | None = None,
    scale_to_height_m: float | None = None,
    repair: bool | None = None,
    decomposition: Literal["coacd", "convex_hull"] | None = None,
    on_error: Literal["skip", "raise"] = "skip",
    progress: bool = True,
) -> ImportResult:
    """Reads every mesh file directly in ``folder`` (not its subfolders), in file-name order.

    Settings as in :func:`load_mesh_file`. With ``on_error="skip"`` a file that fails is reported in
    :attr:`ImportResult.failures` and the batch goes on; ``"raise"`` re-raises the first failure.
    A missing folder or one without mesh files raises :class:`FileNotFoundError`; a bad
    ``meta.json`` raises :class:`MetaFileError` (it concerns every file). Logs a summary.
    """
    folder = Path(folder)
    if on_error not in ("skip", "raise"):
        raise ValueError(f"on_error must be 'skip' or 'raise', got {on_error!r}")
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise FileNotFoundError(f"{folder}: holds no mesh files ({', '.join(MESH_SUFFIXES)})")
    defaults, per_file = _read_meta(folder)
    given = {
        "category": category,
        "up_axis": up_axis,
        "unit_scale": unit_scale,
        "scale_to_height_m": scale_to_height_m,
        "repair": repair,
        "decomposition": decomposition,
    }
    # Keyword arguments are checked once, before any slow work.
    settings = {p: _resolve(per_file.get(p.name, defaults), p, given) for p in files}

    from tqdm import tqdm

    result = ImportResult()
    for path in tqdm(files, desc=f"importing {folder.name}", unit="mesh", disable=not progress):
        try:
            model, parts = _load(path, settings[path])
        except (ValueError, OSError) as e:  # MeshError, UnknownCategoryError, unreadable file
            if on_error == "raise":
                raise
            logger.warning("skipping %s", e)
            result.failures.append((path, str(e)))
            continue
        result.models.append(model)
        result.decompositions[model.object_id] = parts.origin
    logger.info("%s: %s", folder, result.summary())
    if progress:
        tqdm.write(result.summary(), file=sys.stderr)
    return result


def smoke_set_folder() -> Path:
    """The folder of the small real meshes shipped with pydesc (a mug and a bottle, with licences)."""
    return _ASSETS / "meshes"


def load_smoke_set(decomposition: Literal["coacd", "convex_hull"] = "coacd") -> list[ObjectModel]:
    """The shipped smoke set as models; its coacd decompositions ship as seeds, so this is fast."""
    return load_mesh_folder(
        smoke_set_folder(), decomposition=decomposition, on_error="raise", progress=False
    ).models


def _write_smoke_set_seeds() -> list[Path]:
    """Recomputes the shipped coacd seeds (after a coacd upgrade or a change to the smoke set).

    Run ``python -c "from pydesc.objects.imported import _write_smoke_set_seeds as w; w()"`` and
    commit the files it writes under ``pydesc/assets/decompositions/``.
    """
    folder = smoke_set_folder()
    defaults, per_file = _read_meta(folder)
    written = []
    for path in sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES):
        v, f = _canonical_mesh(path, _resolve(per_file.get(path.name, defaults), path, {}))
        parts = decompose_convex(v, f, name=str(path), use_cache=False).parts
        target = _ASSETS / "decompositions" / f"coacd-{_coacd_version()}" / _cache_key(v, f)
        target.parent.mkdir(parents=True, exist_ok=True)
        _write_parts(target, parts)
        written.append(target)
    return written
