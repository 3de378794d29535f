"""The object model every source produces (generator pools, imported meshes) and scenes consume.

An :class:`ObjectModel` is a watertight triangle mesh in its canonical frame (metres, +z up, base
at z = 0, xy origin on the body axis for generated objects or at the base's bounding-box centre for
imported ones), a convex decomposition used as its collision shape, and its mass properties computed
from the watertight solid (never from the hulls, which may over-fill cavities).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.objects.categories import get_category

__all__ = ["MeshError", "ObjectModel", "mass_properties", "validate_mesh"]

MAX_HULL_VERTICES = 64
"""Upper bound on the vertices of one convex part (PhysX's convex-mesh limit is 255; 64 keeps
contact generation cheap)."""


class MeshError(ValueError):
    """A mesh that cannot be used: empty, not a mesh, non-finite, open, inside-out, degenerate.
    The message names the mesh (its file or object id)."""


def validate_mesh(
    vertices: ArrayLike, faces: ArrayLike, name: str
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Checks a triangle mesh and returns it as ``(float64 (V,3), int64 (F,3))``.

    Raises :class:`MeshError` naming ``name`` when the mesh is empty, has wrong shapes, non-finite
    vertices, out-of-range indices, zero volume, or is inside-out (negative signed volume).
    Watertightness is checked by the caller that requires it (:func:`mass_properties` does).
    """
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.size == 0 or f.size == 0:
        raise MeshError(f"{name}: the mesh is empty ({len(v)} vertices, {len(f)} faces)")
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(f"{name}: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(f"{name}: faces must be triangles of shape (F, 3), got {f.shape}")
    if v.dtype.kind not in "fiu" or f.dtype.kind not in "iu":
        raise MeshError(f"{name}: vertices must be numeric and faces integer (got {v.dtype}, {f.dtype})")
    v = v.astype(np.float64)
    f = f.astype(np.int64)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise MeshError(f"{name}: {int(bad.sum())} vertices are not finite (NaN or inf)")
    if f.min() < 0 or f.max() >= len(v):
        raise MeshError(f"{name}: face indices must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    extent = float(np.ptp(v, axis=0).max())
    if extent <= 0.0 or abs(volume) <= 1e-12 * extent**3:
        raise MeshError(f"{name}: the mesh encloses no volume (degenerate or not a solid)")
    if volume < 0.0:
        raise MeshError(f"{name}: the mesh is inside-out (faces wound clockwise, signed volume {volume:.3g})")
    return np.ascontiguousarray(v), np.ascontiguousarray(f)


def mass_properties(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], name: str
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Volume [m³], centre of mass ``(3,)`` [m] and inertia per unit mass ``(3,3)`` [m²] about the
    centre of mass, of the uniform solid bounded by a watertight, outward-wound mesh."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    if not mesh.is_watertight:
        raise MeshError(f"{name}: the mesh is not watertight, so it has no well-defined volume")
    volume = float(mesh.volume)
    if not volume > 0.0:
        raise MeshError(f"{name}: the mesh encloses no positive volume ({volume:.3g} m³)")
    props = mesh.mass_properties  # density 1: mass == volume, inertia about the centre of mass
    com = np.asarray(props["center_mass"], dtype=np.float64)
    inertia_per_kg = np.asarray(props["inertia"], dtype=np.float64) / volume
    return volume, com, inertia_per_kg


def _hash_arrays(*arrays: NDArray[np.generic]) -> str:
    digest = hashlib.sha256()
    for a in arrays:
        digest.update(str(a.shape).encode())
        digest.update(np.ascontiguousarray(a).tobytes())
    return digest.hexdigest()[:16]


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A rigid object in its canonical frame, ready for physics and sensing."""

    object_id: str
    """Stable id, e.g. ``"mug-train-003"`` (pools) or ``"imported/<file>"``."""
    category: str
    """A registered category name (:mod:`pydesc.objects.categories`)."""
    vertices: NDArray[np.float64]
    """``(V, 3)`` metres, canonical frame (+z up, base at z = 0)."""
    faces: NDArray[np.int64]
    """``(F, 3)`` outward-wound triangles of a watertight surface."""
    convex_parts: tuple[NDArray[np.float64], ...]
    """Collision shape: vertex sets ``(k, 3)``, k ≤ 64, whose convex hulls together cover the solid."""
    volume_m3: float
    """Volume of the watertight solid."""
    center_of_mass: NDArray[np.float64]
    """``(3,)`` metres, of the uniform solid."""
    inertia_per_kg: NDArray[np.float64]
    """``(3, 3)`` m², inertia tensor about the centre of mass divided by the mass."""
    source: str = ""
    """Where the object came from: generator version and seed, or a file path."""
    scale: float = 1.0
    """Uniform scale applied to the source geometry (1 = as generated or imported)."""
    _fingerprint: list[str] = field(default_factory=list, repr=False, compare=False)

    @classmethod
    def from_mesh(
        cls,
        object_id: str,
        category: str,
        vertices: ArrayLike,
        faces: ArrayLike,
        convex_parts: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...],
        source: str = "",
    ) -> ObjectModel:
        """Validates the mesh and parts and computes the mass properties from the watertight solid."""
        get_category(category)
        v, f = validate_mesh(vertices, faces, object_id)
        volume, com, inertia = mass_properties(v, f, object_id)
        parts = []
        for i, p in enumerate(convex_parts):
            p = np.ascontiguousarray(np.asarray(p, dtype=np.float64))
            if p.ndim != 2 or p.shape[1] != 3 or len(p) < 4:
                raise MeshError(f"{object_id}: convex part {i} must be (k >= 4, 3) points, got {p.shape}")
            if len(p) > MAX_HULL_VERTICES:
                raise MeshError(f"{object_id}: convex part {i} has {len(p)} > {MAX_HULL_VERTICES} vertices")
            if not np.isfinite(p).all():
                raise MeshError(f"{object_id}: convex part {i} has non-finite vertices")
            parts.append(p)
        if not parts:
            raise MeshError(f"{object_id}: no convex parts were given for the collision shape")
        return cls(object_id, category, v, f, tuple(parts), volume, com, inertia, source)

    # ------------------------------------------------------------------------------ derived

    @property
    def height_m(self) -> float:
        """Extent along z (the base is at z = 0)."""
        return float(self.vertices[:, 2].max() - self.vertices[:, 2].min())

    @property
    def mass_kg(self) -> float:
        """Mass by the category's rule (density × volume, clamped)."""
        return get_category(self.category).mass_kg(self.volume_m3)

    @property
    def inertia(self) -> NDArray[np.float64]:
        """``(3, 3)`` kg·m² about the centre of mass, in the object frame."""
        return self.inertia_per_kg * self.mass_kg

    def fingerprint(self) -> str:
        """Content hash of the geometry (mesh and parts), for caches."""
        if not self._fingerprint:
            self._fingerprint.append(_hash_arrays(self.vertices, self.faces, *self.convex_parts))
        return self._fingerprint[0]

    def scaled(self, factor: float) -> ObjectModel:
        """The same object uniformly scaled by ``factor`` about the canonical origin."""
        if not (np.isfinite(factor) and factor > 0.0):
            raise ValueError(f"scale factor must be positive and finite, got {factor}")
        s = float(factor)
        return replace(
            self,
            vertices=self.vertices * s,
            convex_parts=tuple(p * s for p in self.convex_parts),
            volume_m3=self.volume_m3 * s**3,
            center_of_mass=self.center_of_mass * s,
            inertia_per_kg=self.inertia_per_kg * s**2,
            scale=self.scale * s,
            _fingerprint=[],
        )

    def scaled_to_height(self, height_m: float) -> ObjectModel:
        """The same object uniformly scaled so that its height is ``height_m``."""
        return self.scaled(height_m / self.height_m)

    # ------------------------------------------------------------------------------ storage

    def save(self, path: str | Path) -> Path:
        """Writes the model to ``path`` (``.npz``); :meth:`load` reads it back bit-identically."""
        from pydesc.cache import atomic_savez

        sizes = np.array([len(p) for p in self.convex_parts], dtype=np.int64)
        # Atomic, with a per-process temporary name: a crash never leaves a half-written cache
        # entry, and workers generating the same object at once do not collide.
        return atomic_savez(
            path,
            object_id=np.array(self.object_id),
            category=np.array(self.category),
            source=np.array(self.source),
            scale=np.array(self.scale),
            vertices=self.vertices,
            faces=self.faces,
            part_sizes=sizes,
            part_vertices=np.concatenate(self.convex_parts, axis=0),
            volume_m3=np.array(self.volume_m3),
            center_of_mass=self.center_of_mass,
            inertia_per_kg=self.inertia_per_kg,
        )

    @classmethod
    def load(cls, path: str | Path) -> ObjectModel:
        """Reads a model written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as z:
            parts = tuple(np.split(z["part_vertices"], np.cumsum(z["part_sizes"])[:-1]))
            return cls(
                object_id=str(z["object_id"]),
                category=str(z["category"]),
                vertices=z["vertices"],
                faces=z["faces"],
                convex_parts=tuple(np.ascontiguousarray(p) for p in parts),
                volume_m3=float(z["volume_m3"]),
                center_of_mass=z["center_of_mass"],
                inertia_per_kg=z["inertia_per_kg"],
                source=str(z["source"]),
                scale=float(z["scale"]),
            )
