"""Registering one depth view's points onto another's (used when camera poses are noisy).

Two stages:

1. kiss-icp, coarse to fine: point-to-point ICP against a voxel map, one pass per voxel size
   (2 cm → 3 mm). A single pass stalled at 5–7° of error; coarse to fine converges from several
   degrees and a centimetre.
2. ours: point-to-plane refinement with normal compatibility. Point-to-point matching leaves a
   few millimetres of bias with these clouds: a thin mug wall is seen from outside by one view and
   from inside by the other, and the two surfaces get matched to each other. Each view's normals
   face its own camera, so those surfaces have opposite normals; pairing only points whose normals
   agree (dot > 0.7) removes the bias (measured: 2–6 mm → 0.2–0.5 mm on clutter scenes).

For one isolated object the problem is ill posed: the views see opposite sides of a nearly
symmetric solid and share only its top and the table, so some scenes still register badly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["RegistrationConfig", "refine_point_to_plane", "register_points"]


@dataclass(frozen=True)
class RegistrationConfig:
    """Coarse-to-fine kiss-icp, then normal-compatible point-to-plane refinement."""

    voxel_sizes_m: tuple[float, ...] = (0.02, 0.01, 0.005, 0.003)
    """One kiss-icp pass per voxel size, coarse to fine."""
    max_correspondence_factor: float = 1.5
    """kiss-icp ignores correspondences farther than this × the pass's voxel size."""
    max_iterations: int = 30
    """kiss-icp iterations per pass."""
    convergence: float = 1e-4
    """kiss-icp stops a pass when the update is smaller than this."""
    roi_radius_m: float = 0.2
    """Only points within this horizontal distance of the sensor target (and above 5 cm below the
    table top) take part: far table points carry no information and swamp the objects."""
    refine_with_normals: bool = True
    """Run the point-to-plane refinement (needs each view's camera position)."""
    refine_voxel_m: float = 0.003
    """Voxel size of the clouds the refinement works on."""
    refine_normals_k: int = 20
    """Neighbours for the refinement's PCA normals."""
    refine_max_distance_m: float = 0.006
    """Pairs farther apart than this are ignored."""
    refine_min_normal_dot: float = 0.7
    """Pairs whose normals disagree more than this are ignored (opposite sides of a thin wall)."""
    refine_iterations: int = 30
    """Gauss–Newton iterations of the refinement."""
    max_correction_sigmas: float | None = 4.0
    """In :func:`pydesc.sim.sensing.sense_scene`: a correction larger than this many standard
    deviations of the configured pose noise (rotation, and motion of the scene centre; plus 0.5°
    and 5 mm) is treated as a failed registration and discarded. None accepts every result."""


def _rodrigues(w: NDArray[np.float64]) -> NDArray[np.float64]:
    theta = float(np.linalg.norm(w))
    if theta < 1e-15:
        return np.eye(3)
    k = w / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def _check_cloud(points: ArrayLike, name: str) -> NDArray[np.float64]:
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64))
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"registration: `{name}` must have shape (N, 3), got {p.shape}")
    if len(p) < 3:
        raise ValueError(f"registration needs at least 3 points per cloud, `{name}` has {len(p)}")
    if not np.isfinite(p).all():
        raise ValueError(f"registration: `{name}` holds non-finite points")
    return p


def _kiss_icp(
    src: NDArray[np.float64], tgt: NDArray[np.float64], config: RegistrationConfig
) -> NDArray[np.float64]:
    from kiss_icp.mapping import VoxelHashMap
    from kiss_icp.registration import Registration
    from kiss_icp.voxelization import voxel_down_sample

    registration = Registration(config.max_iterations, config.convergence, max_num_threads=1)
    T = np.eye(4)
    extent = float(np.ptp(np.concatenate([src, tgt]), axis=0).max()) + 1.0
    for voxel in config.voxel_sizes_m:
        voxel_map = VoxelHashMap(voxel_size=voxel, max_distance=extent * 10, max_points_per_voxel=20)
        voxel_map.add_points(tgt)
        T = registration.align_points_to_map(
            points=voxel_down_sample(src, voxel * 0.5),
            voxel_map=voxel_map,
            initial_guess=T,
            max_correspondance_distance=config.max_correspondence_factor * voxel,
            kernel=voxel / 3.0,
        )
    return np.asarray(T, dtype=np.float64)


def _cloud_with_normals(
    points: NDArray[np.float64], eye: NDArray[np.float64], config: RegistrationConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    from pydesc.geometry import estimate_normals, voxelize

    p, mask = voxelize(points.astype(np.float32), None, config.refine_voxel_m)
    if len(p) < config.refine_normals_k:
        return p.astype(np.float64), np.zeros((len(p), 3))
    n = estimate_normals(p, mask, np.asarray(eye, dtype=np.float64)[None], config.refine_normals_k)
    return p.astype(np.float64), n.astype(np.float64)


def refine_point_to_plane(
    source: NDArray[np.float64],
    source_normals: NDArray[np.float64],
    target: NDArray[np.float64],
    target_normals: NDArray[np.float64],
    initial: NDArray[np.float64],
    config: RegistrationConfig = RegistrationConfig(),
) -> NDArray[np.float64]:
    """Gauss–Newton point-to-plane ICP from ``initial`` (4×4), pairing each moved source point with
    its nearest target point when they are close and their normals agree."""
    from scipy.spatial import cKDTree

    tree = cKDTree(target)
    T = np.asarray(initial, dtype=np.float64).copy()
    for _ in range(config.refine_iterations):
        q = source @ T[:3, :3].T + T[:3, 3]
        nq = source_normals @ T[:3, :3].T
        distance, index = tree.query(q, distance_upper_bound=config.refine_max_distance_m)
        found = np.isfinite(distance)
        index = np.where(found, index, 0)
        pair = found & (np.einsum("ij,ij->i", nq, target_normals[index]) > config.refine_min_normal_dot)
        if pair.sum() < 6:
            break
        q, p, n = q[pair], target[index[pair]], target_normals[index[pair]]
        residual = np.einsum("ij,ij->i", q - p, n)
        J = np.hstack([np.cross(q, n), n])
        # A little damping keeps directions the pairs do not constrain (sliding along a plane) still.
        H = J.T @ J + 1e-7 * len(q) * np.eye(6)
        step = -np.linalg.solve(H, J.T @ residual)
        delta = np.eye(4)
        delta[:3, :3] = _rodrigues(step[:3])
        delta[:3, 3] = step[3:]
        T = delta @ T
        if np.linalg.norm(step) < 1e-8:
            break
    return T


def register_points(
    source: ArrayLike,
    target: ArrayLike,
    config: RegistrationConfig = RegistrationConfig(),
    source_eye: ArrayLike | None = None,
    target_eye: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """``(4, 4)`` transform that moves ``source`` points onto ``target`` points.

    kiss-icp coarse to fine; then, when both cameras' positions are given (``source_eye`` in the
    source points' frame) and ``config.refine_with_normals``, the point-to-plane refinement.
    """
    src = _check_cloud(source, "source")
    tgt = _check_cloud(target, "target")
    T = _kiss_icp(src, tgt, config)
    if config.refine_with_normals and source_eye is not None and target_eye is not None:
        sp, sn = _cloud_with_normals(src, np.asarray(source_eye, dtype=np.float64), config)
        tp, tn = _cloud_with_normals(tgt, np.asarray(target_eye, dtype=np.float64), config)
        if len(sp) >= config.refine_normals_k and len(tp) >= config.refine_normals_k:
            T = refine_point_to_plane(sp, sn, tp, tn, T, config)
    return T
