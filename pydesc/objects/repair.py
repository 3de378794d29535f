"""Cleaning and repair of imported meshes: a file's raw triangles become one closed solid.

:func:`_solidify` is the whole step (the rules are in :mod:`pydesc.objects.imported`'s docstring):
it welds duplicate vertices (:func:`_welded`), drops degenerate and duplicate faces and pieces that
enclose no volume, and — with ``repair`` — makes each piece's winding consistent, caps small holes
(:func:`_cap_holes`) and flips inside-out pieces; then it fuses several closed pieces into one solid
with manifold3d, subtracting the inward-facing shells that other pieces enclose (cavities, found
by the generalized winding number). Meshes that stay open or inside-out raise
:class:`~pydesc.objects.model.MeshError`.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pydesc.objects.model import MeshError

__all__ = ["MAX_HOLE_PERIMETER_FRACTION"]

# The import pipeline logs under one name, whichever module does the work, so a filter on
# "pydesc.objects.imported" sees its repairs and coacd runs as it did before the split.
logger = logging.getLogger("pydesc.objects.imported")

MAX_HOLE_PERIMETER_FRACTION = 0.5
"""With ``repair``, a hole is capped only if its perimeter is at most this fraction of the mesh's
bounding-box diagonal."""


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
