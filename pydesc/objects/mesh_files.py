"""Reading mesh files for :mod:`pydesc.objects.imported`: formats, readers, the canonical frame.

:func:`_read_triangles` turns an OBJ/STL/PLY/GLB/GLTF file into raw ``(vertices, faces)`` arrays
with trimesh (a glTF scene's node transforms applied), turning every reader failure into a
:class:`~pydesc.objects.model.MeshError` that names the file; :func:`_normalize` rotates a file's up
axis onto +z by a proper rotation and scales to metres, base at z = 0 and xy box centre at the origin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pydesc.objects.model import MeshError

__all__ = ["MESH_SUFFIXES", "UP_AXES"]

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf")
"""File suffixes read as meshes (case-insensitive); other files in a folder are ignored."""

UP_AXES = ("+z", "-z", "+y", "-y", "+x", "-x")

# Proper rotations (det +1, so the winding survives) taking each file axis onto +z.
_UP_ROTATIONS = {
    "+z": np.eye(3),
    "-z": np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),
    "+y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "+x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),
    "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
}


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


def _normalize(v: NDArray[np.float64], up_axis: str, unit_scale: float) -> NDArray[np.float64]:
    """Rotates ``up_axis`` onto +z and scales to metres, base at z = 0, xy box centre at the origin."""
    v = (v @ _UP_ROTATIONS[up_axis].T) * unit_scale
    lo, hi = v.min(axis=0), v.max(axis=0)
    return v - np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]])
