"""Slow, obviously-correct pure-NumPy reference of ``docs/ALGORITHMS.md``.

Every public function here follows the contract in ``docs/ALGORITHMS.md`` literally; the Rust
core (``rust/core``) follows the same contract and differential tests compare the two to float
tolerance.  Clarity beats speed: distances are brute force, loops over samples / orientations /
rays are plain Python, inner loops over points are vectorised with NumPy.

Units are SI (metres, radians).  World z is up, the table top is z = 0.  ``T_a_b`` is the pose of
frame b in frame a (a 4x4 homogeneous matrix).  All arithmetic is float64 internally; inputs of
any float dtype are accepted.

Details the document leaves open are resolved by the simplest reading; each one is spelled out in
the docstring of the function concerned (search for "Interpretation").  The main ones:

* "within r" / "distance <= r" is evaluated as ``dx*dx + dy*dy + dz*dz <= r*r`` in float64 (left to right).
* Möller–Trumbore: a triangle is missed when its determinant is exactly 0; barycentric bounds are
  inclusive (u >= 0, v >= 0, u + v <= 1); a hit needs 1e-9 < t <= max_depth; equal t on several
  triangles -> the lowest (mesh, triangle) index wins.
* Noisy depth: the world point is computed from the noisy float64 depth; only depth <= 0 is a miss.
* theta_k = -pi/2 + k*pi/n_orient (radians, float64).
* L_j = j*(outer - fw)/(n_place - 1) - (outer - fw), Rt_j = L_j + outer - fw, evaluated left to
  right in float64.
* The occupancy-grid DDA is defined through interval midpoints (see ``occupancy_grid``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "MASK64",
    "splitmix64",
    "mix",
    "unit",
    "mix_array",
    "unit_array",
    "look_at",
    "paper_camera_poses",
    "PAPER_INTRINSICS",
    "REAL_SENSOR_INTRINSICS",
    "ray_cast_depth",
    "crop",
    "voxelize",
    "estimate_normals",
    "draw_samples",
    "filter_samples",
    "local_frames",
    "PAPER_HAND_PARAMS",
    "hand_search",
    "sample_grasp_candidates",
    "STANDARD_VOLUME",
    "LV_VOLUME",
    "render_descriptors",
    "descriptor_to_uint8",
    "grid_shape",
    "occupancy_grid",
    "render_descriptors_15",
    "UNKNOWN",
    "FREE",
    "OCCUPIED",
]

# --------------------------------------------------------------------------------------------
# §0 Deterministic randomness
# --------------------------------------------------------------------------------------------

MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB

STREAM_DRAW = 1
STREAM_FAMILY = 2
STREAM_NOISE = 3


def splitmix64(x: int) -> int:
    """SplitMix64 finaliser of a 64-bit integer (Python int, masked to 64 bits).

    ``splitmix64(0) == 0xE220A8397B1DCDAF``.
    """
    z = (int(x) + _GOLDEN) & MASK64
    z = ((z ^ (z >> 30)) * _M1) & MASK64
    z = ((z ^ (z >> 27)) * _M2) & MASK64
    return z ^ (z >> 31)


def mix(seed: int, stream: int, i: int) -> int:
    """Counter-based hash ``splitmix64(splitmix64(splitmix64(seed) ^ stream) ^ i)`` (mod 2^64)."""
    s = splitmix64(int(seed) & MASK64)
    s = splitmix64(s ^ (int(stream) & MASK64))
    return splitmix64(s ^ (int(i) & MASK64))


def unit(seed: int, stream: int, i: int) -> float:
    """Uniform float in [0, 1): ``(mix(seed, stream, i) >> 11) / 2**53`` (exact in float64)."""
    return (mix(seed, stream, i) >> 11) / float(1 << 53)


def _splitmix64_array(x: np.ndarray) -> np.ndarray:
    """Vectorised splitmix64 on a uint64 array (NumPy uint64 arithmetic wraps modulo 2^64)."""
    x = np.asarray(x, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = x + np.uint64(_GOLDEN)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(_M1)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(_M2)
        return z ^ (z >> np.uint64(31))


def mix_array(seed: int, stream: int, idx: np.ndarray) -> np.ndarray:
    """Vectorised ``mix(seed, stream, i)`` for every i in ``idx``.

    Args:
        seed, stream: Python ints (masked to 64 bits).
        idx: integer array of any shape (converted to uint64; negative values wrap).
    Returns:
        uint64 array of the same shape as ``idx``.
    """
    base = splitmix64(splitmix64(int(seed) & MASK64) ^ (int(stream) & MASK64))
    idx = np.asarray(idx)
    if idx.dtype != np.uint64:
        idx = idx.astype(np.int64).astype(np.uint64)
    return _splitmix64_array(np.uint64(base) ^ idx)


def unit_array(seed: int, stream: int, idx: np.ndarray) -> np.ndarray:
    """Vectorised ``unit``: float64 array in [0, 1), same shape as ``idx``."""
    m = mix_array(seed, stream, idx) >> np.uint64(11)
    return m.astype(np.float64) / float(1 << 53)


# --------------------------------------------------------------------------------------------
# §1 Pinhole depth camera
# --------------------------------------------------------------------------------------------

#: (width, height, fx, fy, cx, cy) of the paper's simulated camera.
PAPER_INTRINSICS = (128, 128, 220.0, 220.0, 64.0, 64.0)
#: (width, height, fx, fy, cx, cy) of the real-sensor preset.
REAL_SENSOR_INTRINSICS = (640, 480, 568.0, 568.0, 320.0, 240.0)


def _f64(a: Any) -> np.ndarray:
    return np.asarray(a, dtype=np.float64)


def look_at(eye: Sequence[float], target: Sequence[float]) -> np.ndarray:
    """Camera pose ``T_world_camera`` (4, 4) of an OpenCV camera at ``eye`` looking at ``target``.

    f = normalise(target - eye); r = normalise(f x z_world); down = f x r;
    ``R_world_camera = [r | down | f]`` (columns), translation = eye.  Metres.

    Interpretation: a line of sight parallel to world z (|f x z| < 1e-12) is rejected with
    ``ValueError`` (the document's construction is undefined there).
    """
    eye_w = _f64(eye).reshape(3)
    target_w = _f64(target).reshape(3)
    f = target_w - eye_w
    nf = np.linalg.norm(f)
    if nf == 0.0:
        raise ValueError("eye and target coincide")
    f = f / nf
    r = np.cross(f, np.array([0.0, 0.0, 1.0]))
    nr = np.linalg.norm(r)
    if nr < 1e-12:
        raise ValueError("line of sight parallel to world z: look_at undefined")
    r = r / nr
    down = np.cross(f, r)
    T = np.eye(4)
    T[:3, 0] = r
    T[:3, 1] = down
    T[:3, 2] = f
    T[:3, 3] = eye_w
    return T


def paper_camera_poses(
    target: Sequence[float] = (0.0, 0.0, 0.0),
    distance: float = 0.5,
    elevation_deg: float = 45.0,
    azimuths_deg: Sequence[float] = (0.0, 180.0),
) -> np.ndarray:
    """Camera poses ``T_world_camera`` (V, 4, 4), one per azimuth.

    eye = target + distance * (cos el cos az, cos el sin az, sin el), angles converted with
    ``np.deg2rad``; each camera looks at ``target`` (``look_at``).  Metres, degrees.
    """
    target_w = _f64(target).reshape(3)
    el = np.deg2rad(float(elevation_deg))
    poses = []
    for az_deg in azimuths_deg:
        az = np.deg2rad(float(az_deg))
        eye = target_w + float(distance) * np.array(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
        )
        poses.append(look_at(eye.tolist(), target_w.tolist()))
    return np.array(poses).reshape(-1, 4, 4)


def _world_triangles(
    meshes: Sequence[tuple[np.ndarray, np.ndarray]], mesh_poses: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """All triangles of all meshes posed in the world: (F, 3, 3) vertices, (F,) mesh index."""
    mesh_poses = _f64(mesh_poses).reshape(-1, 4, 4)
    if len(meshes) != len(mesh_poses):
        raise ValueError("one pose per mesh required")
    tris, ids = [], []
    for m, ((verts, faces), T) in enumerate(zip(meshes, mesh_poses)):
        v = _f64(verts).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        vw = v @ T[:3, :3].T + T[:3, 3]
        tris.append(vw[f])
        ids.append(np.full(len(f), m, dtype=np.int64))
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(tris, axis=0), np.concatenate(ids)


def _moller_trumbore(origin: np.ndarray, dirs: np.ndarray, tris: np.ndarray, max_depth: float) -> np.ndarray:
    """Ray parameter of every (ray, triangle) pair, ``inf`` where missed.

    origin (3,), dirs (W, 3) (not normalised), tris (F, 3, 3). Returns (W, F).
    Both triangle sides count; det == 0 exactly is a miss; barycentric bounds inclusive;
    a hit needs 1e-9 < t <= max_depth.
    """
    v0 = tris[:, 0, :]
    e1 = tris[:, 1, :] - v0  # (F,3)
    e2 = tris[:, 2, :] - v0
    d = dirs[:, None, :]  # (W,1,3)
    pvec = np.cross(d, e2[None, :, :])  # (W,F,3)
    det = np.einsum("fk,wfk->wf", e1, pvec)
    tvec = origin[None, :] - v0  # (F,3)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = 1.0 / det
        u = np.einsum("fk,wfk->wf", tvec, pvec) * inv_det
        qvec = np.cross(tvec, e1)  # (F,3)
        v = np.einsum("wk,fk->wf", dirs, qvec) * inv_det
        t = np.einsum("fk,fk->f", e2, qvec)[None, :] * inv_det
    hit = (det != 0.0) & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > 1e-9) & (t <= max_depth)
    return np.where(hit, t, np.inf)


def _ground_plane_t(
    origin: np.ndarray, dirs: np.ndarray, table: tuple[float, float], max_depth: float
) -> np.ndarray:
    """Ray parameter where each ray (origin (3,), dirs (W, 3)) meets the table square, ``inf`` if not."""
    table_z, half_extent = float(table[0]), float(table[1])
    dz = dirs[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (table_z - origin[2]) / dz
        x = origin[0] + t * dirs[:, 0]
        y = origin[1] + t * dirs[:, 1]
    hit = (dz != 0.0) & (t > 0.0) & (t <= max_depth) & (np.abs(x) <= half_extent) & (np.abs(y) <= half_extent)
    return np.where(hit, t, np.inf)


def ray_cast_depth(
    meshes: Sequence[tuple[np.ndarray, np.ndarray]],
    mesh_poses: np.ndarray,
    camera_poses: np.ndarray,
    width: int,
    height: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    max_depth: float = 10.0,
    noise_std: float = 0.0,
    seed: int = 0,
    table: tuple[float, float] | None = None,
) -> dict[str, np.ndarray]:
    """Render depth images of posed triangle meshes and the world point cloud of all hits.

    Args:
        meshes: list of (vertices (n, 3) metres, faces (f, 3) int) in mesh coordinates.
        mesh_poses: (K, 4, 4) ``T_world_mesh``, one per mesh.
        camera_poses: (V, 4, 4) ``T_world_camera`` (OpenCV camera: x right, y down, z forward).
        width, height: image size in pixels; fx, fy, cx, cy: pinhole intrinsics (pixels).
        max_depth: metres; farther hits are misses.
        noise_std: sigma (metres) of additive Gaussian depth noise (stream 3, Box–Muller).
        seed: noise seed.
        table: ``(table_z, half_extent)`` adds the ground plane: the square ``|x|, |y| <=
            half_extent`` of the plane ``z = table_z`` (world, metres); its hits get mesh index
            ``len(meshes)``.
    Returns:
        dict with ``depth`` (V, H, W) float32 metres (0 = miss), ``points`` (P, 3) float64 world
        hit points, ``view_index`` (P,) int64, ``mesh_index`` (P,) int64.  Points are emitted
        view by view, row-major (v then u).

    Pixel (v, u) has ray ``d_cam = ((u + 0.5 - cx)/fx, (v + 0.5 - cy)/fy, 1)`` (pixel
    centres); depth = ray parameter t.
    Interpretation: Möller–Trumbore with det == 0 exactly a miss, inclusive barycentric bounds,
    hit iff 1e-9 < t <= max_depth; equal minimum t on several triangles -> lowest (mesh,
    triangle) index gives ``mesh_index``.  With noise, depth_n = t + sigma*g (float64), a pixel
    with depth_n <= 0 becomes a miss (depth_n > max_depth is kept), the world point is
    ``eye + depth_n * R d_cam`` and ``depth`` stores float32(depth_n).  noise_std == 0 skips
    noise entirely.
    Ground plane: ``t = (table_z - eye_z) / d_z`` for ``d_z != 0``, a hit iff ``0 < t <= max_depth``
    and ``|eye_x + t d_x|, |eye_y + t d_y| <= half_extent``; it is one more surface in the
    minimum over t, after every triangle, so a mesh wins an exact tie.
    """
    camera_poses = _f64(camera_poses).reshape(-1, 4, 4)
    width, height = int(width), int(height)
    fx, fy, cx, cy = float(fx), float(fy), float(cx), float(cy)
    max_depth = float(max_depth)
    tris, tri_mesh = _world_triangles(meshes, mesh_poses)
    surface_mesh = np.append(tri_mesh, len(meshes))  # the plane's column, if any, comes last
    V = len(camera_poses)
    depth = np.zeros((V, height, width), dtype=np.float32)
    pts, views, mesh_ids = [], [], []
    us = np.arange(width, dtype=np.float64)
    for view, T in enumerate(camera_poses):
        R = T[:3, :3]
        eye = T[:3, 3]
        for v in range(height):
            d_cam = np.stack(
                [(us + 0.5 - cx) / fx, np.full(width, (v + 0.5 - cy) / fy), np.ones(width)], axis=1
            )  # (W,3)
            dirs = d_cam @ R.T  # R d_cam per row
            if len(tris) == 0 and table is None:
                continue
            tt = _moller_trumbore(eye, dirs, tris, max_depth)  # (W,F)
            if table is not None:
                tt = np.concatenate([tt, _ground_plane_t(eye, dirs, table, max_depth)[:, None]], axis=1)
            best = np.argmin(tt, axis=1)  # first minimum = lowest index
            t = tt[np.arange(width), best]
            hit = np.isfinite(t)
            if not hit.any():
                continue
            d = t.copy()
            if noise_std != 0.0:
                k = view * width * height + v * width + np.arange(width, dtype=np.int64)
                u1 = unit_array(seed, STREAM_NOISE, 2 * k)
                u2 = unit_array(seed, STREAM_NOISE, 2 * k + 1)
                g = np.sqrt(-2.0 * np.log(1.0 - u1)) * np.cos(2.0 * np.pi * u2)
                d = np.where(hit, t + float(noise_std) * g, d)
                hit = hit & (d > 0.0)
            cols = np.nonzero(hit)[0]
            depth[view, v, cols] = d[cols].astype(np.float32)
            pts.append(eye[None, :] + d[cols, None] * dirs[cols])
            views.append(np.full(len(cols), view, dtype=np.int64))
            mesh_ids.append(surface_mesh[best[cols]])
    if pts:
        points = np.concatenate(pts, axis=0)
        view_index = np.concatenate(views)
        mesh_index = np.concatenate(mesh_ids)
    else:
        points = np.zeros((0, 3))
        view_index = np.zeros(0, dtype=np.int64)
        mesh_index = np.zeros(0, dtype=np.int64)
    return {"depth": depth, "points": points, "view_index": view_index, "mesh_index": mesh_index}


# --------------------------------------------------------------------------------------------
# §2 Cloud processing
# --------------------------------------------------------------------------------------------

_INF = float("inf")


def crop(
    points: np.ndarray,
    min_z: float = 0.002,
    table_z: float = 0.0,
    box: Sequence[Sequence[float]] = ((-_INF, _INF), (-_INF, _INF), (-_INF, _INF)),
) -> np.ndarray:
    """Boolean keep-mask (N,) for points (N, 3) metres.

    Keeps ``z >= table_z + min_z`` and ``xmin <= x <= xmax``, ``ymin <= y <= ymax``,
    ``zmin <= z <= zmax`` (all inclusive); ``box = ((xmin, xmax), (ymin, ymax), (zmin, zmax))``.
    The threshold ``table_z + min_z`` is computed in float64.
    """
    p = _f64(points).reshape(-1, 3)
    b = _f64(box).reshape(3, 2)
    keep = p[:, 2] >= float(table_z) + float(min_z)
    for a in range(3):
        keep &= (p[:, a] >= b[a, 0]) & (p[:, a] <= b[a, 1])
    return keep


def voxelize(
    points: np.ndarray, view_mask: np.ndarray | None, voxel_size: float
) -> tuple[np.ndarray, np.ndarray]:
    """Merge points sharing a voxel into their centroid.

    Args:
        points: (N, 3) metres.  view_mask: (N,) uint8 bit masks (``1 << view``), or None (zeros).
        voxel_size: s, metres.
    Returns:
        (points (M, 3) float32 centroids, view_mask (M,) uint8 bitwise OR of the members).
    Key = floor(p / s) per axis in float64; voxels are emitted in lexicographic (kx, ky, kz)
    order; the centroid is the float64 sum (in original point order) divided by the count.
    """
    p = _f64(points).reshape(-1, 3)
    n = len(p)
    vm = np.zeros(n, dtype=np.uint8) if view_mask is None else np.asarray(view_mask).astype(np.uint8)
    if n == 0:
        return np.zeros((0, 3), dtype=np.float32), np.zeros(0, dtype=np.uint8)
    keys = np.floor(p / float(voxel_size)).astype(np.int64)
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))  # stable
    ks = keys[order]
    new = np.ones(n, dtype=bool)
    new[1:] = np.any(ks[1:] != ks[:-1], axis=1)
    starts = np.nonzero(new)[0]
    counts = np.diff(np.append(starts, n))
    sums = np.add.reduceat(p[order], starts, axis=0)
    cent = sums / counts[:, None]
    masks = np.bitwise_or.reduceat(vm[order], starts).astype(np.uint8)
    return cent.astype(np.float32), masks


def _sqdist_to(points: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Squared distances (N,) from every point (N, 3) to q (3,), as sum of squared differences."""
    d = points - q[None, :]
    return d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]


def _lowest_view(mask: int) -> int:
    m = int(mask)
    if m == 0:
        return -1
    return (m & -m).bit_length() - 1


def estimate_normals(
    points: np.ndarray, view_mask: np.ndarray, camera_positions: np.ndarray, k: int = 30
) -> np.ndarray:
    """Unit surface normals (N, 3) from PCA of the k nearest neighbours, facing a camera.

    Args:
        points: (N, 3) metres (N >= 3).  view_mask: (N,) uint8 (bit c = seen by view c).
        camera_positions: (V, 3) eye positions in the world, metres.  k: neighbourhood size.
    Neighbours: the k nearest points by squared distance (sum of squared differences, float64),
    the point itself included, ties broken by lower index (stable sort); all points if N < k.
    Normal = eigenvector (``numpy.linalg.eigh``) of the smallest eigenvalue of
    ``sum (q - qbar)(q - qbar)^T``; flipped iff ``n . (eye_c - p) < 0`` with c the lowest set bit
    of the point's view mask.
    Interpretation: a point whose view mask is empty, or whose lowest view has no camera
    position, is rejected with ``ValueError`` (as is k < 3), since its orientation is undefined.
    """
    p = _f64(points).reshape(-1, 3)
    n = len(p)
    if n < 3:
        raise ValueError("a cloud needs at least 3 points")
    vm = np.asarray(view_mask).reshape(-1)
    cams = _f64(camera_positions).reshape(-1, 3)
    if int(k) < 3:
        raise ValueError("k must be >= 3")
    if len(vm) != n:
        raise ValueError("view_mask must have one entry per point")
    lowest = [_lowest_view(m) for m in vm]
    bad = [i for i, c in enumerate(lowest) if c < 0 or c >= len(cams)]
    if bad:
        raise ValueError(f"point {bad[0]} has view mask {int(vm[bad[0]])} but {len(cams)} camera(s)")
    kk = min(int(k), n)
    normals = np.empty((n, 3))
    chunk = 256
    for s0 in range(0, n, chunk):
        blk = p[s0 : s0 + chunk]
        diff = blk[:, None, :] - p[None, :, :]
        d2 = diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1] + diff[..., 2] * diff[..., 2]
        # k smallest by (d2, index): candidates <= the k-th smallest value, then a stable sort.
        kth = np.partition(d2, kk - 1, axis=1)[:, kk - 1]
        nn = np.empty((len(blk), kk), dtype=np.int64)
        for r in range(len(blk)):
            cand = np.nonzero(d2[r] <= kth[r])[0]  # increasing index
            nn[r] = cand[np.argsort(d2[r, cand], kind="stable")[:kk]]
        nb = p[nn]  # (b, kk, 3)
        c = nb - nb.mean(axis=1, keepdims=True)
        cov = np.einsum("bki,bkj->bij", c, c)
        _, vecs = np.linalg.eigh(cov)
        normals[s0 : s0 + chunk] = vecs[:, :, 0]
    for i in range(n):
        c = lowest[i]
        if np.dot(normals[i], cams[c] - p[i]) < 0.0:
            normals[i] = -normals[i]
    return normals


# --------------------------------------------------------------------------------------------
# §3 Grasp candidates
# --------------------------------------------------------------------------------------------


def draw_samples(n_points: int, n_samples: int, seed: int) -> np.ndarray:
    """Sample point indices (min(n_samples, N),) int64: indices ordered by (mix(seed, 1, i), i)."""
    n = int(n_points)
    idx = np.arange(n, dtype=np.int64)
    keys = mix_array(seed, STREAM_DRAW, idx.astype(np.uint64))
    order = np.lexsort((idx, keys))
    return order[: min(int(n_samples), n)].astype(np.int64)


def filter_samples(
    points: np.ndarray, sample_idx: np.ndarray, min_neighbours: int = 20, radius: float = 0.01
) -> np.ndarray:
    """Keep drawn samples (point indices) with more than ``min_neighbours`` other points within
    ``radius`` metres (``|p - s|^2 <= r^2``); returned in draw order, int64.

    "Other" excludes only the sample's own index (coincident duplicates do count).
    """
    p = _f64(points).reshape(-1, 3)
    r2 = float(radius) * float(radius)
    kept = []
    for i in np.asarray(sample_idx, dtype=np.int64).reshape(-1):
        d2 = _sqdist_to(p, p[i])
        cnt = int(np.count_nonzero(d2 <= r2)) - 1  # minus the sample itself
        if cnt > int(min_neighbours):
            kept.append(int(i))
    return np.array(kept, dtype=np.int64)


def local_frames(
    points: np.ndarray, normals: np.ndarray, sample_idx: np.ndarray, radius: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """Local reference frames at samples.

    Args:
        points (N, 3), normals (N, 3) world; sample_idx (S,) point indices; radius metres.
    Returns:
        (frames (S, 3, 3) with columns (normal nu, binormal b, curvature axis a),
         valid (S,) bool: all entries finite).
    M = sum n n^T over the normals of the points with ``|p - s|^2 <= r^2`` (s included).
    nu = eigenvector of the largest eigenvalue (``eigh``), flipped iff ``nu . sum n < 0``;
    a = eigenvector of the smallest eigenvalue, negated iff its first largest-magnitude
    component (``argmax |a|``) is negative; b = a x nu.  A non-finite M gives an all-NaN frame.
    Note: with degenerate eigenvalues (e.g. a perfect plane) a is not unique.
    """
    p = _f64(points).reshape(-1, 3)
    nrm = _f64(normals).reshape(-1, 3)
    r2 = float(radius) * float(radius)
    idx = np.asarray(sample_idx, dtype=np.int64).reshape(-1)
    frames = np.full((len(idx), 3, 3), np.nan)
    for s, i in enumerate(idx):
        sel = _sqdist_to(p, p[i]) <= r2
        ns = nrm[sel]
        M = ns.T @ ns
        if not np.all(np.isfinite(M)):
            continue
        _, vecs = np.linalg.eigh(M)
        nu = vecs[:, 2].copy()
        if np.dot(nu, ns.sum(axis=0)) < 0.0:
            nu = -nu
        a = vecs[:, 0].copy()
        j = int(np.argmax(np.abs(a)))
        if a[j] < 0.0:
            a = -a
        b = np.cross(a, nu)
        frames[s] = np.column_stack([nu, b, a])
    valid = np.all(np.isfinite(frames.reshape(len(idx), 9)), axis=1)
    return frames, valid


#: Paper hand / search parameters (metres, counts, probability).
PAPER_HAND_PARAMS: dict[str, float] = {
    "finger_width": 0.01,
    "outer_width": 0.105,
    "depth": 0.06,
    "half_height": 0.02,
    "palm_thickness": 0.01,
    "n_placements": 10,
    "initial_bite": 0.015,
    "deepen_step": 0.005,
    "min_width": 0.002,
    "max_width": 0.10,
    "n_orientations": 8,
    "p_lip": 0.5,
    "search_radius": 0.095,
    "table_z": 0.0,
}


def _rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _finger_bounds(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """L_j and Rt_j (n_place,) of §3.5, evaluated left to right in float64."""
    outer, fw = float(p["outer_width"]), float(p["finger_width"])
    n_place = int(p["n_placements"])
    if n_place < 2:
        raise ValueError("n_placements must be >= 2")
    j = np.arange(n_place, dtype=np.float64)
    L = j * (outer - fw) / (n_place - 1) - (outer - fw)
    Rt = L + outer - fw
    return L, Rt


def _free_placements(q: np.ndarray, beta: float, p: dict) -> np.ndarray:
    """Free mask (n_place,) of the finger placements at bite ``beta`` for slab points q (n, 3)."""
    depth, fw = float(p["depth"]), float(p["finger_width"])
    L, Rt = _finger_bounds(p)
    top = beta
    bottom = beta - depth
    sel = q[:, 0] < top
    none = np.zeros(len(L), dtype=bool)
    if not sel.any():
        return none
    if np.any(q[sel, 0] < bottom):
        return none  # palm collision
    y = q[sel, 1][None, :]
    left_blocked = np.any((y > L[:, None]) & (y < (L + fw)[:, None]), axis=1)
    right_blocked = np.any((y > Rt[:, None]) & (y < (Rt + fw)[:, None]), axis=1)
    return ~left_blocked & ~right_blocked


def _hand_boxes(p: dict) -> list[tuple[tuple[float, float], tuple[float, float], tuple[float, float]]]:
    """(x, y, z) ranges of left finger, right finger and palm in the hand frame."""
    depth, outer, fw = float(p["depth"]), float(p["outer_width"]), float(p["finger_width"])
    hh, pt = float(p["half_height"]), float(p["palm_thickness"])
    h = outer / 2.0
    return [
        ((0.0, depth), (-h, -h + fw), (-hh, hh)),
        ((0.0, depth), (h - fw, h), (-hh, hh)),
        ((-pt, 0.0), (-h, h), (-hh, hh)),
    ]


def _table_ok(R: np.ndarray, o: np.ndarray, p: dict) -> bool:
    """All 24 box corners have world z > table_z."""
    tz = float(p["table_z"])
    for bx, by, bz in _hand_boxes(p):
        for x in bx:
            for y in by:
                for z in bz:
                    w = o + R @ np.array([x, y, z])
                    if not w[2] > tz:
                        return False
    return True


COLLISION_MARGIN = 1e-6
"""Boxes are shrunk by this much (metres) for the cloud-collision test, so that a point touching a
face (within rounding) never counts: the deepened palm rests exactly on the sample point."""


def _cloud_collides(points: np.ndarray, R: np.ndarray, o: np.ndarray, p: dict) -> bool:
    """True iff a point lies strictly inside a finger or the palm box (hand frame), each box
    shrunk by ``COLLISION_MARGIN``."""
    q = (points - o[None, :]) @ R  # R^T (p - o) per row
    e = COLLISION_MARGIN
    for (x0, x1), (y0, y1), (z0, z1) in _hand_boxes(p):
        inside = (
            (q[:, 0] > x0 + e)
            & (q[:, 0] < x1 - e)
            & (q[:, 1] > y0 + e)
            & (q[:, 1] < y1 - e)
            & (q[:, 2] > z0 + e)
            & (q[:, 2] < z1 - e)
        )
        if inside.any():
            return True
    return False


def _hand_origin(s: np.ndarray, R: np.ndarray, beta: float, jstar: int, p: dict) -> np.ndarray:
    """§3.6: palm-centred origin of placement j* at bite beta."""
    L, Rt = _finger_bounds(p)
    c = (L[jstar] + float(p["finger_width"]) + Rt[jstar]) / 2.0
    return s + R @ np.array([beta - float(p["depth"]), c, 0.0])


def _search_one(q_slab: np.ndarray, s: np.ndarray, R: np.ndarray, p: dict) -> tuple[float, int, float] | None:
    """§3.5 on slab points (search frame) of sample s in frame R. Returns (beta*, j*, width) or None."""
    depth, fw = float(p["depth"]), float(p["finger_width"])
    beta0, step = float(p["initial_bite"]), float(p["deepen_step"])
    free = _free_placements(q_slab, beta0, p)
    F = np.nonzero(free)[0]
    if len(F) == 0:
        return None
    jstar = int(F[math.ceil(len(F) / 2) - 1])
    beta = beta0
    m = 1
    while True:
        bm = beta0 + m * step
        if not bm <= depth + 1e-9:
            break
        if _free_placements(q_slab, bm, p)[jstar] and _table_ok(R, _hand_origin(s, R, bm, jstar, p), p):
            beta = bm
            m += 1
        else:
            break
    L, Rt = _finger_bounds(p)
    top, bottom = beta, beta - depth
    reg = (
        (q_slab[:, 0] > bottom)
        & (q_slab[:, 0] < top)
        & (q_slab[:, 1] > L[jstar] + fw)
        & (q_slab[:, 1] < Rt[jstar])
    )
    if not reg.any():
        return None
    ys = q_slab[reg, 1]
    width = float(ys.max() - ys.min())
    if not (float(p["min_width"]) <= width <= float(p["max_width"])):
        return None
    return beta, jstar, width


def _empty_hands() -> dict[str, np.ndarray]:
    return {
        "poses": np.zeros((0, 4, 4)),
        "widths": np.zeros(0),
        "sample": np.zeros(0, dtype=np.int64),
        "orientation": np.zeros(0, dtype=np.int64),
        "family": np.zeros(0, dtype=np.int64),
        "bite": np.zeros(0),
        "is_twin": np.zeros(0, dtype=bool),
    }


def hand_search(
    points: np.ndarray,
    sample_points: np.ndarray,
    frames: np.ndarray,
    sample_point_index: np.ndarray,
    seed: int,
    params: dict | None = None,
) -> dict[str, np.ndarray]:
    """GPD-style hand search, §3 steps 4–9.

    Args:
        points: (N, 3) search cloud (already re-voxelized at the search voxel, 3 mm), metres.
        sample_points: (S, 3) sample positions s (world, metres).
        frames: (S, 3, 3) local frames, columns (nu, b, a) (``local_frames``).
        sample_point_index: (S,) int, point index i of each sample (used by the family hash
            ``unit(seed, 2, i*n_orient + k)``).
        seed: int.  params: overrides of ``PAPER_HAND_PARAMS``.
    Returns:
        dict with ``poses`` (M, 4, 4) ``T_world_hand`` (palm-centred), ``widths`` (M,) metres,
        ``sample`` (M,) int64 position in the sample list, ``orientation`` (M,) int64 k,
        ``family`` (M,) int64 (0 curvature, 1 lip), ``bite`` (M,) beta* metres,
        ``is_twin`` (M,) bool.  Order: samples, then k, then (hand, twin).

    Interpretation: theta_k = -pi/2 + k*pi/n_orient; search neighbourhood
    ``|p - s|^2 <= search_radius^2``; every comparison follows the document's strictness
    (slab |q_z| < half_height, open finger / closing intervals, width range inclusive,
    deepen while beta_m <= depth + 1e-9 and the hand at beta_m clears the table, table corners
    z > table_z, collision strictly inside in the hand frame ``R^T (p - o)`` over the whole
    search cloud).  Twins are emitted without re-checking (their boxes are the same sets).
    """
    p = {**PAPER_HAND_PARAMS, **(params or {})}
    P = _f64(points).reshape(-1, 3)
    S_pts = _f64(sample_points).reshape(-1, 3)
    Fr = _f64(frames).reshape(-1, 3, 3)
    sidx = np.asarray(sample_point_index, dtype=np.int64).reshape(-1)
    n_orient = int(p["n_orientations"])
    hh = float(p["half_height"])
    r2 = float(p["search_radius"]) ** 2
    out: dict[str, list] = {k: [] for k in _empty_hands()}
    for s_pos in range(len(S_pts)):
        s = S_pts[s_pos]
        nu, b, a = Fr[s_pos][:, 0], Fr[s_pos][:, 1], Fr[s_pos][:, 2]
        B = np.column_stack([-nu, b, -a])
        near = P[_sqdist_to(P, s) <= r2]
        i = int(sidx[s_pos])
        for k in range(n_orient):
            theta = -math.pi / 2.0 + k * math.pi / n_orient
            family = 1 if unit(seed, STREAM_FAMILY, i * n_orient + k) < float(p["p_lip"]) else 0
            R = B @ (_rot_y(theta) if family == 1 else _rot_z(theta))
            q = (near - s[None, :]) @ R  # R^T (p - s)
            q_slab = q[np.abs(q[:, 2]) < hh]
            res = _search_one(q_slab, s, R, p)
            if res is None:
                continue
            beta, jstar, width = res
            o = _hand_origin(s, R, beta, jstar, p)
            if not _table_ok(R, o, p):
                continue
            if _cloud_collides(P, R, o, p):
                continue
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = o
            twin = T.copy()
            twin[:3, 1] = -T[:3, 1]
            twin[:3, 2] = -T[:3, 2]
            for pose, is_twin in ((T, False), (twin, True)):
                out["poses"].append(pose)
                out["widths"].append(width)
                out["sample"].append(s_pos)
                out["orientation"].append(k)
                out["family"].append(family)
                out["bite"].append(beta)
                out["is_twin"].append(is_twin)
    if not out["poses"]:
        return _empty_hands()
    return {
        "poses": np.array(out["poses"]),
        "widths": np.array(out["widths"], dtype=np.float64),
        "sample": np.array(out["sample"], dtype=np.int64),
        "orientation": np.array(out["orientation"], dtype=np.int64),
        "family": np.array(out["family"], dtype=np.int64),
        "bite": np.array(out["bite"], dtype=np.float64),
        "is_twin": np.array(out["is_twin"], dtype=bool),
    }


def sample_grasp_candidates(
    points: np.ndarray,
    normals: np.ndarray,
    view_mask: np.ndarray,
    seed: int,
    n_samples: int = 100,
    min_neighbours: int = 20,
    neighbour_radius: float = 0.01,
    frame_radius: float = 0.01,
    search_voxel: float = 0.003,
    params: dict | None = None,
) -> dict[str, np.ndarray]:
    """Full §3 pipeline: draw -> filter -> local frames (drop invalid) -> voxelize the cloud at
    ``search_voxel`` -> ``hand_search``.

    Args:
        points (N, 3), normals (N, 3): processed cloud (2 mm voxels), world, metres.
        view_mask (N,) uint8.  seed int.  Radii / voxel in metres.  params: hand overrides.
    Returns:
        ``hand_search``'s dict plus ``sample_index`` (M,) int64: the index in ``points`` of each
        hand's sample.  ``sample`` indexes the list of kept samples (after filter and frame
        validity).
    """
    P = _f64(points).reshape(-1, 3)
    drawn = draw_samples(len(P), n_samples, seed)
    kept = filter_samples(P, drawn, min_neighbours, neighbour_radius)
    frames, valid = local_frames(P, normals, kept, frame_radius)
    kept = kept[valid]
    frames = frames[valid]
    search_cloud, _ = voxelize(P, view_mask, search_voxel)
    res = hand_search(search_cloud, P[kept], frames, kept, seed, params)
    res["sample_index"] = kept[res["sample"]] if len(res["sample"]) else np.zeros(0, dtype=np.int64)
    return res


# --------------------------------------------------------------------------------------------
# §4 Grasp descriptor
# --------------------------------------------------------------------------------------------

#: Standard descriptor cuboid in the hand frame: ((xlo, xhi), (ylo, yhi), (zlo, zhi)), metres.
STANDARD_VOLUME = ((0.0, 0.10), (-0.05, 0.05), (-0.10, 0.10))
#: Large-volume (LV) descriptor cuboid.
LV_VOLUME = ((0.0, 0.20), (-0.10, 0.10), (-0.20, 0.20))

#: (row axis, column axis, depth axis) of projections P0, P1, P2.
_PROJECTIONS = ((0, 1, 2), (2, 1, 0), (0, 2, 1))


def _dilate3(img: np.ndarray) -> np.ndarray:
    """3x3 grey dilation of (..., R, C): max over the in-bounds neighbours (self included)."""
    R, C = img.shape[-2:]
    pad = np.full(img.shape[:-2] + (R + 2, C + 2), -np.inf)
    pad[..., 1 : R + 1, 1 : C + 1] = img
    out = np.full(img.shape, -np.inf)
    for dr in range(3):
        for dc in range(3):
            out = np.maximum(out, pad[..., dr : dr + R, dc : dc + C])
    return out


def _minmax(v: np.ndarray) -> np.ndarray:
    lo, hi = float(v.min()), float(v.max())
    if hi - lo < 1e-12:
        return np.zeros_like(v)
    return (v - lo) / (hi - lo)


def _cell_index(c: np.ndarray, lo: float, hi: float, R: int) -> np.ndarray:
    scale = R / (hi - lo)  # computed once, as the Rust core does
    return np.minimum(np.floor((c - lo) * scale), R - 1).astype(np.int64)


def render_descriptors(
    points: np.ndarray,
    normals: np.ndarray,
    poses: np.ndarray,
    volume: Sequence[Sequence[float]] = STANDARD_VOLUME,
    resolution: int = 60,
    ball_centers: np.ndarray | None = None,
    ball_radius: float | None = None,
) -> np.ndarray:
    """12-channel grasp descriptors (M, 12, R, R) float32 in [0, 1], §4.

    Args:
        points (N, 3), normals (N, 3): world, metres.  poses (M, 4, 4) ``T_world_hand``.
        volume: ((xlo, xhi), (ylo, yhi), (zlo, zhi)) hand-frame cuboid, metres.
        resolution: R.  ball_centers (M, 3) world / ball_radius metres: optional; when both are
            given, points with ``|p - centre|^2 > r^2`` are dropped for that hand.
    Channels: [P0 nx, ny, nz, depth, P1 ..., P2 ...]; P0 = (rows x, cols y, depth z),
    P1 = (z, y, x), P2 = (x, z, y).  Normal channels are |m̂_x|, |m̂_y|, |m̂_z| of the hand-frame
    components of m̂ = Σm/|Σm| (same component order for every projection); depth channel
    1 - mean d; 3x3 dilation; min–max normalisation (normal channels jointly, depth alone).
    Cell index ``min(floor((c - lo)*s), R - 1)`` with ``s = R/(hi - lo)``, in float64.
    """
    P = _f64(points).reshape(-1, 3)
    Nn = _f64(normals).reshape(-1, 3)
    poses = _f64(poses).reshape(-1, 4, 4)
    vol = _f64(volume).reshape(3, 2)
    Rr = int(resolution)
    use_ball = ball_centers is not None and ball_radius is not None
    if use_ball:
        centers = _f64(ball_centers).reshape(-1, 3)
        br2 = float(ball_radius) ** 2  # type: ignore[arg-type]  # use_ball implies not None
    out = np.zeros((len(poses), 12, Rr, Rr), dtype=np.float32)
    for h, T in enumerate(poses):
        Rm, o = T[:3, :3], T[:3, 3]
        q = (P - o[None, :]) @ Rm
        m = Nn @ Rm
        keep = np.all((q >= vol[None, :, 0]) & (q <= vol[None, :, 1]), axis=1)
        if use_ball:
            keep &= _sqdist_to(P, centers[h]) <= br2
        q, m = q[keep], m[keep]
        for pi, (ra, ca, da) in enumerate(_PROJECTIONS):
            ri = _cell_index(q[:, ra], vol[ra, 0], vol[ra, 1], Rr)
            ci = _cell_index(q[:, ca], vol[ca, 0], vol[ca, 1], Rr)
            d = (q[:, da] - vol[da, 0]) * (1.0 / (vol[da, 1] - vol[da, 0]))
            flat = ri * Rr + ci
            sm = np.stack(
                [np.bincount(flat, weights=m[:, a], minlength=Rr * Rr) for a in range(3)], axis=1
            ).reshape(Rr, Rr, 3)
            sd = np.bincount(flat, weights=d, minlength=Rr * Rr).reshape(Rr, Rr)
            cnt = np.bincount(flat, minlength=Rr * Rr).reshape(Rr, Rr).astype(np.float64)
            norm = np.sqrt(np.sum(sm * sm, axis=2))
            with np.errstate(divide="ignore", invalid="ignore"):
                nimg = np.where(norm[..., None] > 0.0, np.abs(sm / norm[..., None]), 0.0)
                dimg = np.where(cnt > 0.0, 1.0 - sd / cnt, 0.0)
            nimg = np.moveaxis(nimg, 2, 0)  # (3, R, R)
            nimg = _minmax(_dilate3(nimg))
            dimg = _minmax(_dilate3(dimg))
            out[h, 4 * pi : 4 * pi + 3] = nimg
            out[h, 4 * pi + 3] = dimg
    return out


def descriptor_to_uint8(desc: np.ndarray) -> np.ndarray:
    """round(255 v) as uint8, rounding halves away from zero (v >= 0): floor(x) + (x - floor(x) >= 0.5)."""
    x = 255.0 * _f64(desc)
    f = np.floor(x)
    return np.clip(f + (x - f >= 0.5), 0, 255).astype(np.uint8)


# ----- 15-channel variant: occupancy grid -----

UNKNOWN = 0
FREE = 1
OCCUPIED = 2


def grid_shape(bounds: Sequence[Sequence[float]], voxel: float) -> tuple[int, int, int]:
    """Voxels per axis: ceil((hi - lo)/voxel), or round(...) when within 1e-9 of an integer."""
    b = _f64(bounds).reshape(3, 2)
    shape = []
    for a in range(3):
        x = (b[a, 1] - b[a, 0]) / float(voxel)
        r = round(x)
        shape.append(int(r) if abs(x - r) < 1e-9 else int(math.ceil(x)))
    return tuple(shape)  # type: ignore[return-value]


def _grid_index(p: np.ndarray, lo: np.ndarray, voxel: float) -> np.ndarray:
    return np.floor((p - lo) / voxel).astype(np.int64)


def _in_grid(idx: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    return np.all((idx >= 0) & (idx < np.asarray(shape)[None, :]), axis=1)


def _ray_voxels(
    e: np.ndarray, end: np.ndarray, lo: np.ndarray, voxel: float, shape: Sequence[int]
) -> np.ndarray:
    """In-grid voxel indices (n, 3) traversed by the segment eye -> end (midpoint definition)."""
    delta = end - e
    ts = [np.array([0.0, 1.0])]
    for a in range(3):
        if delta[a] == 0.0:
            continue
        a0, a1 = sorted((e[a], end[a]))
        k0 = max(int(math.floor((a0 - lo[a]) / voxel)) - 1, 0)
        k1 = min(int(math.ceil((a1 - lo[a]) / voxel)) + 1, int(shape[a]))
        if k1 < k0:
            continue
        planes = lo[a] + np.arange(k0, k1 + 1, dtype=np.float64) * voxel
        t = (planes - e[a]) / delta[a]
        ts.append(t[(t > 0.0) & (t < 1.0)])
    t = np.unique(np.concatenate(ts))  # sorted, distinct
    mids = 0.5 * (t[:-1] + t[1:])
    pts = e[None, :] + mids[:, None] * delta[None, :]
    idx = _grid_index(pts, lo, voxel)
    return idx[_in_grid(idx, shape)]


def occupancy_grid(
    points: np.ndarray,
    depth: np.ndarray,
    camera_poses: np.ndarray,
    intrinsics: Sequence[float],
    bounds: Sequence[Sequence[float]] = ((-0.3, 0.3), (-0.3, 0.3), (0.0, 0.4)),
    voxel: float = 0.003,
    max_depth: float = 10.0,
) -> np.ndarray:
    """Three-state occupancy grid (nx, ny, nz) int8: 0 unknown, 1 free, 2 occupied.

    Args:
        points (N, 3) world metres (occupied voxels).  depth (V, H, W) metres (0 = miss).
        camera_poses (V, 4, 4) ``T_world_camera``.  intrinsics (width, height, fx, fy, cx, cy).
        bounds ((xlo, xhi), (ylo, yhi), (zlo, zhi)) metres; voxel metres; max_depth metres.
    Voxel index = floor((p - lo)/voxel) per axis; shape = ``grid_shape(bounds, voxel)``.
    Every pixel of every view casts a ray from the eye along ``R d_cam`` to its end point:
    ``eye + depth*R d_cam`` for a hit (depth > 0, converted to float64), ``eye +
    max_depth*R d_cam`` for a miss.

    Interpretation (the DDA): the traversed voxels of the segment p(t) = eye + t*(end - eye),
    t in [0, 1], are exactly ``floor((p(t_mid) - lo)/voxel)`` for the midpoints t_mid of
    consecutive distinct values of the sorted set {0, 1} ∪ {t in (0, 1): p_a(t) = lo_a +
    k*voxel, k = 0..n_a, any axis a with a nonzero delta} (plane positions lo_a + k*voxel in
    float64).  Voxels the segment only touches at an edge or corner are not traversed.  Each
    traversed in-grid voxel becomes free, except (for hits only) the voxel containing the end
    point; a miss marks its end voxel free too.  Occupied (any point's voxel) overrides free.
    """
    b = _f64(bounds).reshape(3, 2)
    lo = b[:, 0].copy()
    voxel = float(voxel)
    shape = grid_shape(b.tolist(), voxel)
    grid = np.zeros(shape, dtype=np.int8)
    width, height, fx, fy, cx, cy = intrinsics
    width, height = int(width), int(height)
    fx, fy, cx, cy = float(fx), float(fy), float(cx), float(cy)
    depth = _f64(depth).reshape(-1, height, width)
    camera_poses = _f64(camera_poses).reshape(-1, 4, 4)
    free = np.zeros(shape, dtype=bool)
    for view, T in enumerate(camera_poses):
        Rm, eye = T[:3, :3], T[:3, 3]
        for v in range(height):
            for u in range(width):
                d_cam = np.array([(u + 0.5 - cx) / fx, (v + 0.5 - cy) / fy, 1.0])
                dirv = Rm @ d_cam
                dep = depth[view, v, u]
                hit = dep > 0.0
                end = eye + (dep if hit else float(max_depth)) * dirv
                vox = _ray_voxels(eye, end, lo, voxel, shape)
                if hit and len(vox):
                    e_idx = _grid_index(end[None, :], lo, voxel)[0]
                    vox = vox[~np.all(vox == e_idx[None, :], axis=1)]
                if len(vox):
                    free[vox[:, 0], vox[:, 1], vox[:, 2]] = True
    grid[free] = FREE
    P = _f64(points).reshape(-1, 3)
    if len(P):
        idx = _grid_index(P, lo, voxel)
        idx = idx[_in_grid(idx, shape)]
        grid[idx[:, 0], idx[:, 1], idx[:, 2]] = OCCUPIED
    return grid


def render_descriptors_15(
    points: np.ndarray,
    normals: np.ndarray,
    poses: np.ndarray,
    grid: np.ndarray,
    bounds: Sequence[Sequence[float]] = ((-0.3, 0.3), (-0.3, 0.3), (0.0, 0.4)),
    voxel: float = 0.003,
    lattice: int = 30,
    volume: Sequence[Sequence[float]] = STANDARD_VOLUME,
    resolution: int = 60,
    ball_centers: np.ndarray | None = None,
    ball_radius: float | None = None,
) -> np.ndarray:
    """15-channel descriptors (M, 15, R, R) float32: ``render_descriptors`` + unknown space.

    Channels 12, 13, 14 (P0, P1, P2): the cuboid is sampled at hand-frame lattice points
    ``lo + (idx + 0.5)*(hi - lo)/L`` (per axis, idx = 0..L-1, left to right in float64),
    transformed to the world (``o + R q``) and looked up in ``grid`` (index floor((w - lo_g)/
    voxel); outside = unknown).  Image cell (r, c) = fraction of unknown samples in lattice
    column ((r*L)//R, (c*L)//R) along the projection's depth axis (same row/col/depth axes as
    the 12 channels); then 3x3 dilation and min–max normalisation of each channel alone.
    The ball filter does not affect the unknown channels.
    """
    poses = _f64(poses).reshape(-1, 4, 4)
    Rr, Lt = int(resolution), int(lattice)
    base = render_descriptors(points, normals, poses, volume, Rr, ball_centers, ball_radius)
    vol = _f64(volume).reshape(3, 2)
    gb = _f64(bounds).reshape(3, 2)
    glo = gb[:, 0].copy()
    grid = np.asarray(grid)
    shape = grid.shape
    axes = [
        vol[a, 0] + (np.arange(Lt, dtype=np.float64) + 0.5) * (vol[a, 1] - vol[a, 0]) / Lt for a in range(3)
    ]
    X, Y, Z = np.meshgrid(axes[0], axes[1], axes[2], indexing="ij")
    qlat = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)  # (L^3, 3), (ix, iy, iz) C order
    rc = (np.arange(Rr) * Lt) // Rr
    out = np.zeros((len(poses), 15, Rr, Rr), dtype=np.float32)
    out[:, :12] = base
    for h, T in enumerate(poses):
        Rm, o = T[:3, :3], T[:3, 3]
        w = qlat @ Rm.T + o[None, :]
        idx = _grid_index(w, glo, float(voxel))
        ok = _in_grid(idx, shape)
        unknown = np.ones(len(w), dtype=bool)
        ii = idx[ok]
        unknown[ok] = grid[ii[:, 0], ii[:, 1], ii[:, 2]] == UNKNOWN
        U = unknown.reshape(Lt, Lt, Lt).astype(np.float64)  # [ix, iy, iz]
        for pi, (ra, ca, da) in enumerate(_PROJECTIONS):
            frac = U.mean(axis=da)  # remaining axes in increasing order
            rem = [a for a in range(3) if a != da]
            if rem != [ra, ca]:
                frac = frac.T
            img = frac[rc[:, None], rc[None, :]]
            out[h, 12 + pi] = _minmax(_dilate3(img))
    return out
