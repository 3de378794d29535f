"""Small deterministic synthetic triangle meshes for demos, tests and benchmarks.

Every mesh builder returns ``(vertices, faces)``:

* ``vertices``: ``(V, 3)`` float64, metres, in the object frame (+z up, the object's base at z = 0
  unless stated otherwise);
* ``faces``: ``(F, 3)`` int64 vertex indices, wound counter-clockwise when seen from outside, so the
  right-hand normal ``(v1 - v0) x (v2 - v0)`` points out of the solid and the signed volume is positive.

Surfaces are closed (every undirected edge is shared by exactly two faces) unless a builder is asked
to leave a cap open. Scenes return a list of ``(vertices, faces, T_world_object)`` with the vertices in
the object frame and ``T_world_object`` a ``(4, 4)`` homogeneous pose; the table top is world z = 0.

A later issue brings a full procedural object generator; this module is the small synthetic set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Mesh",
    "SceneObject",
    "lathe",
    "bottle_mesh",
    "cup_mesh",
    "torus_handle_mesh",
    "mug_mesh",
    "box_mesh",
    "table_mesh",
    "pose_matrix",
    "transform_mesh",
    "concatenate_meshes",
    "signed_volume",
    "is_closed",
    "seven_mug_scene",
    "bottle_scene",
]

Mesh = tuple[NDArray[np.float64], NDArray[np.int64]]
"""``(vertices (V, 3) float64 [m], faces (F, 3) int64)``."""

SceneObject = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]
"""``(vertices (V, 3) float64 [m] in the object frame, faces (F, 3) int64, T_world_object (4, 4))``."""


# ----------------------------------------------------------------------------------------------
# Solids of revolution
# ----------------------------------------------------------------------------------------------


def lathe(
    radii: ArrayLike,
    heights: ArrayLike,
    segments: int = 48,
    cap_bottom: bool = True,
    cap_top: bool = True,
) -> Mesh:
    """Solid of revolution of a profile polyline about the z axis.

    The profile is the polyline through the points ``(r_i, z_i)`` in the (radius, height) half-plane,
    usually going up the outside of the object. The outward normal of each profile segment is its
    direction rotated by -90 degrees in the (r, z) plane, ``(dz, -dr)``: a profile going up has its
    material on the axis side (outward = +r); a profile that turns back down (the inner wall of a cup)
    faces the axis. Each profile point with ``r_i > 0`` becomes a ring of ``segments`` vertices at
    angles ``2 pi j / segments``; an end point with ``r = 0`` becomes a single pole vertex on the axis.

    Caps: where an end of the profile has ``r > 0`` and its cap flag is set, the end is closed by a
    fan around a centre vertex ``(0, 0, z_end)`` (equivalent to extending the profile to the axis).
    With both ends closed (by caps or poles) the surface is watertight; a cap left open leaves a hole.

    Args:
        radii: ``(n,)`` profile radii r_i [m], ``>= 0``; only the first and last may be 0.
        heights: ``(n,)`` profile heights z_i [m].
        segments: number of angular segments (>= 3).
        cap_bottom: close the first profile point with a fan if its radius is > 0.
        cap_top: close the last profile point with a fan if its radius is > 0.

    Returns:
        ``(vertices (V, 3) float64 [m], faces (F, 3) int64)``, outward counter-clockwise winding.

    Raises:
        ValueError: for mismatched or too short profiles, negative radii, zero radius in the middle
            of the profile, or repeated consecutive profile points.
    """
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    z = np.asarray(heights, dtype=np.float64).reshape(-1)
    if r.shape != z.shape:
        raise ValueError(f"radii and heights differ in length: {r.shape} vs {z.shape}")
    if segments < 3:
        raise ValueError(f"segments must be >= 3, got {segments}")
    if np.any(r < 0.0) or not np.all(np.isfinite(r)) or not np.all(np.isfinite(z)):
        raise ValueError("radii must be finite and >= 0, heights finite")

    # Caps are the profile extended to the axis: a pole at (0, z_end).
    if cap_bottom and r[0] > 0.0:
        r, z = np.concatenate([[0.0], r]), np.concatenate([[z[0]], z])
    if cap_top and r[-1] > 0.0:
        r, z = np.concatenate([r, [0.0]]), np.concatenate([z, [z[-1]]])
    n = r.shape[0]
    if n < 2:
        raise ValueError("the profile needs at least two points")
    if np.any(r[1:-1] == 0.0):
        raise ValueError("only the first and last profile points may have radius 0")
    if np.any((np.diff(r) == 0.0) & (np.diff(z) == 0.0)):
        raise ValueError("consecutive profile points must differ")
    if n == 2 and r[0] == 0.0 and r[1] == 0.0:
        raise ValueError("the profile is a segment on the axis")

    theta = 2.0 * np.pi * np.arange(segments) / segments
    cos_t, sin_t = np.cos(theta), np.sin(theta)

    vertex_blocks: list[NDArray[np.float64]] = []
    ring_index: list[NDArray[np.int64]] = []  # per profile point: (segments,) vertex ids
    count = 0
    for ri, zi in zip(r, z):
        if ri == 0.0:
            vertex_blocks.append(np.array([[0.0, 0.0, zi]]))
            ring_index.append(np.full(segments, count, dtype=np.int64))
            count += 1
        else:
            ring = np.column_stack([ri * cos_t, ri * sin_t, np.full(segments, zi)])
            vertex_blocks.append(ring)
            ring_index.append(count + np.arange(segments, dtype=np.int64))
            count += segments
    vertices = np.concatenate(vertex_blocks, axis=0)

    j = np.arange(segments)
    jn = (j + 1) % segments
    face_blocks: list[NDArray[np.int64]] = []
    for i in range(n - 1):
        a, b = ring_index[i], ring_index[i + 1]
        # Quad (a_j, a_j+1, b_j+1, b_j); the triangle degenerating at a pole is skipped.
        if r[i] > 0.0:
            face_blocks.append(np.column_stack([a[j], a[jn], b[jn]]))
        if r[i + 1] > 0.0:
            face_blocks.append(np.column_stack([a[j], b[jn], b[j]]))
    faces = np.concatenate(face_blocks, axis=0).astype(np.int64)
    return vertices, faces


def bottle_mesh(
    height: float = 0.20,
    radius: float = 0.035,
    neck_radius: float = 0.013,
    segments: int = 48,
) -> Mesh:
    """A closed bottle standing on z = 0: cylindrical body, rounded shoulder, neck and a screw cap.

    Profile (fractions of ``height``): body up to 0.60, an elliptic quarter-round shoulder of
    10 rings up to 0.78, neck up to 0.90, then a cap 1.5 mm wider than the neck up to ``height``;
    flat bottom and top (fan caps).

    Args:
        height: total height [m].
        radius: body radius [m].
        neck_radius: neck radius [m], ``0 < neck_radius < radius``.
        segments: angular segments.

    Returns:
        ``(vertices (V, 3) float64 [m], faces (F, 3) int64)``; base at z = 0, axis = z.
    """
    if not 0.0 < neck_radius < radius:
        raise ValueError("need 0 < neck_radius < radius")
    if height <= 0.0:
        raise ValueError("height must be > 0")
    z_body, z_shoulder, z_neck = 0.60 * height, 0.78 * height, 0.90 * height
    cap_radius = min(neck_radius + 0.0015, 0.5 * (neck_radius + radius))
    # Quarter ellipse from (radius, z_body) to (neck_radius, z_shoulder), centred (neck_radius, z_body).
    phi = np.linspace(0.0, 0.5 * np.pi, 11)[1:]
    shoulder_r = neck_radius + (radius - neck_radius) * np.cos(phi)
    shoulder_z = z_body + (z_shoulder - z_body) * np.sin(phi)
    radii = np.concatenate([[radius, radius], shoulder_r, [neck_radius, cap_radius, cap_radius]])
    heights = np.concatenate([[0.0, z_body], shoulder_z, [z_neck, z_neck, height]])
    return lathe(radii, heights, segments=segments)


def cup_mesh(
    height: float = 0.10,
    outer_radius: float = 0.04,
    wall: float = 0.005,
    bottom: float = 0.008,
    segments: int = 48,
) -> Mesh:
    """A hollow, open-top cup as one closed surface standing on z = 0.

    Profile: outer bottom (axis -> ``outer_radius`` at z = 0), outer wall up to ``height``, flat rim
    inwards by ``wall``, inner wall down to z = ``bottom``, inner bottom back to the axis. Both profile
    ends are poles on the axis, so the surface is watertight; the solid is the cup's material
    (volume ``pi R^2 h - pi (R - wall)^2 (h - bottom)`` up to polygonisation).

    Args:
        height: outer height [m].
        outer_radius: outer radius R [m].
        wall: wall thickness [m], ``0 < wall < outer_radius``.
        bottom: bottom thickness [m], ``0 < bottom < height``.
        segments: angular segments.

    Returns:
        ``(vertices (V, 3) float64 [m], faces (F, 3) int64)``.
    """
    if not 0.0 < wall < outer_radius:
        raise ValueError("need 0 < wall < outer_radius")
    if not 0.0 < bottom < height:
        raise ValueError("need 0 < bottom < height")
    inner = outer_radius - wall
    radii = [0.0, outer_radius, outer_radius, inner, inner, 0.0]
    heights = [0.0, 0.0, height, height, bottom, bottom]
    return lathe(radii, heights, segments=segments)


def torus_handle_mesh(
    center: ArrayLike = (0.0375, 0.0, 0.055),
    major_radius: float = 0.028,
    tube_radius: float = 0.006,
    major_segments: int = 24,
    tube_segments: int = 12,
) -> Mesh:
    """A half torus in the xz-plane on the +x side of ``center``, closed by two flat end discs.

    The tube's centre line is the half circle ``center + major_radius * (cos a, 0, sin a)`` for
    ``a`` in ``[-pi/2, pi/2]``; its two ends are discs of radius ``tube_radius`` lying in the plane
    ``x = center_x`` (at ``z = center_z -/+ major_radius``). Every point of the handle has
    ``x >= center_x``, so placing ``center_x`` inside a cup's wall sinks the ends into the wall
    without reaching the cavity.

    Args:
        center: ``(3,)`` centre of the torus [m].
        major_radius: radius of the centre line [m].
        tube_radius: radius of the tube [m], ``< major_radius``.
        major_segments: segments along the half circle.
        tube_segments: segments around the tube.

    Returns:
        ``(vertices (V, 3) float64 [m], faces (F, 3) int64)``, closed, outward winding.
    """
    c = np.asarray(center, dtype=np.float64).reshape(3)
    if not 0.0 < tube_radius < major_radius:
        raise ValueError("need 0 < tube_radius < major_radius")
    if major_segments < 1 or tube_segments < 3:
        raise ValueError("need major_segments >= 1 and tube_segments >= 3")
    alpha = np.linspace(-0.5 * np.pi, 0.5 * np.pi, major_segments + 1)  # along the centre line
    beta = 2.0 * np.pi * np.arange(tube_segments) / tube_segments  # around the tube
    ca, sa = np.cos(alpha)[:, None], np.sin(alpha)[:, None]
    cb, sb = np.cos(beta)[None, :], np.sin(beta)[None, :]
    rho = major_radius + tube_radius * cb  # distance from the torus axis (y through center)
    x = c[0] + rho * ca
    y = c[1] + tube_radius * sb * np.ones_like(ca)
    z = c[2] + rho * sa
    rings = np.stack([x, y, z], axis=-1).reshape(-1, 3)  # ring i = rows i*T .. i*T+T-1
    n_ring = major_segments + 1
    t = tube_segments
    start_centre = c + major_radius * np.array([0.0, 0.0, -1.0])
    end_centre = c + major_radius * np.array([0.0, 0.0, 1.0])
    vertices = np.concatenate([rings, start_centre[None], end_centre[None]], axis=0)
    i_start, i_end = n_ring * t, n_ring * t + 1

    k = np.arange(t)
    kn = (k + 1) % t
    blocks: list[NDArray[np.int64]] = []
    for i in range(major_segments):
        a, b = i * t + k, i * t + kn
        a2, b2 = (i + 1) * t + k, (i + 1) * t + kn
        # Tube parameterised by (alpha, beta): d/dbeta x d/dalpha points outward.
        blocks.append(np.column_stack([a, b, b2]))
        blocks.append(np.column_stack([a, b2, a2]))
    # End discs: the start faces -alpha (here -x), the end faces +alpha (also -x at alpha = pi/2).
    blocks.append(np.column_stack([np.full(t, i_start), kn, k]))
    last = (n_ring - 1) * t
    blocks.append(np.column_stack([np.full(t, i_end), last + k, last + kn]))
    faces = np.concatenate(blocks, axis=0).astype(np.int64)
    return vertices, faces


def mug_mesh(
    height: float = 0.10,
    outer_radius: float = 0.04,
    wall: float = 0.005,
    bottom: float = 0.008,
    handle_radius: float | None = None,
    handle_tube_radius: float | None = None,
    segments: int = 48,
    handle_segments: int = 24,
    tube_segments: int = 12,
) -> Mesh:
    """A mug: :func:`cup_mesh` plus a half-torus handle on the +x side.

    The handle is a *separate closed component* concatenated into the same arrays (cup vertices and
    faces first, then the handle's); its flat ends sit in the middle of the wall
    (``x = outer_radius - wall / 2``) so they are buried in the cup's material. Each component is
    watertight and outward wound; the two interpenetrate, so the signed volume of the arrays slightly
    over-counts the union (by the buried end stubs). A ray caster taking the nearest hit is unaffected.

    Args:
        height: outer height [m].
        outer_radius: outer radius R [m].
        wall: wall thickness [m].
        bottom: bottom thickness [m].
        handle_radius: radius of the handle's centre line [m]; default ``0.28 * height``.
        handle_tube_radius: radius of the handle's tube [m]; default ``0.06 * height`` but at most
            ``0.3 * handle_radius``.
        segments: angular segments of the cup.
        handle_segments: segments along the handle.
        tube_segments: segments around the handle's tube.

    Returns:
        ``(vertices (V, 3) float64 [m], faces (F, 3) int64)``; base at z = 0. The handle is centred at
        height ``0.55 * height``, spans ``x`` up to ``outer_radius - wall/2 + handle_radius +
        handle_tube_radius``, and must stay below the rim (ValueError otherwise).
    """
    a = 0.28 * height if handle_radius is None else float(handle_radius)
    tube = min(0.06 * height, 0.3 * a) if handle_tube_radius is None else float(handle_tube_radius)
    z_c = 0.55 * height
    if z_c + a + tube > height or z_c - a - tube < bottom:
        raise ValueError("the handle must fit between the bottom and the rim")
    cup = cup_mesh(height, outer_radius, wall, bottom, segments)
    handle = torus_handle_mesh(
        center=(outer_radius - 0.5 * wall, 0.0, z_c),
        major_radius=a,
        tube_radius=tube,
        major_segments=handle_segments,
        tube_segments=tube_segments,
    )
    return concatenate_meshes([cup, handle])


# ----------------------------------------------------------------------------------------------
# Boxes
# ----------------------------------------------------------------------------------------------


def box_mesh(extents: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0)) -> Mesh:
    """An axis-aligned box (8 vertices, 12 triangles), closed and outward wound.

    Args:
        extents: ``(3,)`` full side lengths (dx, dy, dz) [m], all > 0.
        center: ``(3,)`` centre [m].

    Returns:
        ``(vertices (8, 3) float64 [m], faces (12, 3) int64)``.
    """
    e = np.asarray(extents, dtype=np.float64).reshape(3)
    c = np.asarray(center, dtype=np.float64).reshape(3)
    if np.any(e <= 0.0):
        raise ValueError("extents must be > 0")
    # Vertex k has bits (x, y, z) = (k & 1, k >> 1 & 1, k >> 2 & 1).
    bits = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=np.float64)
    vertices = c + (bits - 0.5) * e
    faces = np.array(
        [
            [0, 2, 3],
            [0, 3, 1],  # z- (bottom)
            [4, 5, 7],
            [4, 7, 6],  # z+ (top)
            [0, 1, 5],
            [0, 5, 4],  # y-
            [2, 6, 7],
            [2, 7, 3],  # y+
            [0, 4, 6],
            [0, 6, 2],  # x-
            [1, 3, 7],
            [1, 7, 5],  # x+
        ],
        dtype=np.int64,
    )
    return vertices, faces


def table_mesh(size: float = 1.0, thickness: float = 0.05) -> Mesh:
    """A square table slab centred on the origin with its top at z = 0.

    Args:
        size: side length in x and y [m].
        thickness: slab thickness [m]; the slab spans ``z`` in ``[-thickness, 0]``.

    Returns:
        ``(vertices (8, 3) float64 [m], faces (12, 3) int64)`` in world coordinates.
    """
    return box_mesh((size, size, thickness), (0.0, 0.0, -0.5 * thickness))


# ----------------------------------------------------------------------------------------------
# Poses and mesh utilities
# ----------------------------------------------------------------------------------------------


def pose_matrix(
    xyz: ArrayLike = (0.0, 0.0, 0.0), yaw: float = 0.0, roll: float = 0.0, pitch: float = 0.0
) -> NDArray[np.float64]:
    """Homogeneous pose from a translation and Z-Y-X Euler angles.

    ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (roll applied first, about the object's x axis), angles in
    radians; the translation ``xyz`` [m] is applied after the rotation.

    Returns:
        ``(4, 4)`` float64 ``T`` with ``p_world = T[:3, :3] @ p_object + T[:3, 3]``.
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = np.asarray(xyz, dtype=np.float64).reshape(3)
    return t


def transform_mesh(vertices: ArrayLike, T: ArrayLike) -> NDArray[np.float64]:
    """Apply a homogeneous transform to vertices.

    Args:
        vertices: ``(V, 3)`` points [m].
        T: ``(4, 4)`` homogeneous transform (e.g. ``T_world_object``).

    Returns:
        ``(V, 3)`` float64 transformed points ``R @ v + t``. Faces are unchanged (a proper rotation
        keeps the winding).
    """
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(T, dtype=np.float64).reshape(4, 4)
    return v @ t[:3, :3].T + t[:3, 3]


def concatenate_meshes(meshes: Sequence[Mesh]) -> Mesh:
    """Concatenate meshes into one ``(vertices, faces)`` pair (face indices offset, order kept)."""
    vertex_blocks, face_blocks, offset = [], [], 0
    for v, f in meshes:
        vertex_blocks.append(np.asarray(v, dtype=np.float64))
        face_blocks.append(np.asarray(f, dtype=np.int64) + offset)
        offset += len(v)
    return np.concatenate(vertex_blocks, axis=0), np.concatenate(face_blocks, axis=0)


def signed_volume(vertices: ArrayLike, faces: ArrayLike) -> float:
    """Signed enclosed volume [m^3] by the divergence theorem; positive for outward winding."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def is_closed(faces: ArrayLike) -> bool:
    """True if every undirected edge is shared by exactly two faces and no directed edge repeats
    (a watertight, consistently oriented surface)."""
    f = np.asarray(faces, dtype=np.int64)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=0)
    if np.unique(directed, axis=0).shape[0] != directed.shape[0]:
        return False
    undirected = np.sort(directed, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


# ----------------------------------------------------------------------------------------------
# Scenes
# ----------------------------------------------------------------------------------------------


def _footprint_circle(vertices_world: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Enclosing circle of the xy projection: (centre (2,) = xy bounding-box centre, radius [m])."""
    xy = vertices_world[:, :2]
    centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return centre, float(np.linalg.norm(xy - centre, axis=1).max())


def seven_mug_scene(seed: int = 0, n_lying: int | None = None) -> list[SceneObject]:
    """Seven mugs of different sizes resting on the table (z = 0), not touching each other.

    For each mug (``numpy.random.default_rng(seed)``): height in [0.08, 0.11] m, outer radius in
    [0.03, 0.04] m, wall in [4, 6] mm, bottom in [6, 9] mm, a random yaw. ``n_lying`` mugs (default:
    1 or 2, drawn) lie on their side: rolled about their own axis so the handle points up, rotated by
    90 degrees about x, and lifted so the lowest vertex is at z = 0; the others stand upright on z = 0.
    Each mug's xy footprint circle (centred on its bounding-box centre, enclosing every vertex) is
    placed at a point of a 3 x 3 grid (spacing 0.14 m, 7 of the 9 cells drawn) with up to 1 cm
    jitter, all centres inside +-0.15 m; any two footprint circles keep a gap >= 1 cm (checked).

    Args:
        seed: random seed; the scene is deterministic for a seed.
        n_lying: number of mugs lying on their side (0..7); None draws 1 or 2.

    Returns:
        List of 7 ``(vertices (V, 3) [m] in the mug frame, faces (F, 3), T_world_object (4, 4))``.
        In the mug frame the base is at z = 0, the axis is z and the handle is on +x.
    """
    rng = np.random.default_rng(seed)
    count, spacing, jitter, limit, gap = 7, 0.14, 0.01, 0.15, 0.01
    lying_count = int(rng.integers(1, 3)) if n_lying is None else int(n_lying)
    if not 0 <= lying_count <= count:
        raise ValueError(f"n_lying must be in 0..{count}")
    lying = np.zeros(count, dtype=bool)
    lying[rng.choice(count, size=lying_count, replace=False)] = True

    meshes: list[Mesh] = []
    orientations: list[NDArray[np.float64]] = []
    lifts, centres, radii = [], [], []
    for i in range(count):
        height = float(rng.uniform(0.08, 0.11))
        radius = float(rng.uniform(0.03, 0.04))
        wall = float(rng.uniform(0.004, 0.006))
        bottom = float(rng.uniform(0.006, 0.009))
        yaw = float(rng.uniform(-np.pi, np.pi))
        vertices, faces = mug_mesh(height, radius, wall, bottom)
        rotation = pose_matrix(yaw=yaw)
        if lying[i]:
            # Handle up (+x -> +y by the roll about z, then +y -> +z by the 90 degrees about x).
            rotation = rotation @ pose_matrix(roll=0.5 * np.pi) @ pose_matrix(yaw=0.5 * np.pi)
        oriented = transform_mesh(vertices, rotation)
        centre, footprint = _footprint_circle(oriented)
        meshes.append((vertices, faces))
        orientations.append(rotation)
        lifts.append(0.0 - float(oriented[:, 2].min()) + 0.0)
        centres.append(centre)
        radii.append(footprint)
    radii_arr = np.array(radii)

    grid = np.array([(gx, gy) for gx in (-spacing, 0.0, spacing) for gy in (-spacing, 0.0, spacing)])
    cells = grid[rng.permutation(len(grid))[:count]]

    def _valid(points: NDArray[np.float64]) -> bool:
        d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
        need = radii_arr[:, None] + radii_arr[None, :] + gap
        off_diagonal = ~np.eye(count, dtype=bool)
        return bool(np.all(d[off_diagonal] >= need[off_diagonal]))

    positions = cells
    for _ in range(200):
        trial = np.clip(cells + rng.uniform(-jitter, jitter, size=cells.shape), -limit, limit)
        if _valid(trial):
            positions = trial
            break
    if not _valid(positions):
        raise RuntimeError("mugs do not fit on the grid; this is a bug in the size ranges")

    scene: list[SceneObject] = []
    for (vertices, faces), rotation, lift, centre, position in zip(
        meshes, orientations, lifts, centres, positions
    ):
        pose = rotation.copy()
        pose[:2, 3] = position - centre
        pose[2, 3] = lift
        scene.append((vertices, faces, pose))
    return scene


def bottle_scene() -> list[SceneObject]:
    """One :func:`bottle_mesh` (default size) upright at the origin; ``T_world_object`` = identity."""
    vertices, faces = bottle_mesh()
    return [(vertices, faces, np.eye(4))]
