"""World-frame views from files and the processed cloud built from them, as our sensing builds it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.geometry import Cloud, CloudConfig, crop, estimate_normals, voxelize
from pydesc.pointclouds.formats import PointFile, load_points, points_from_array
from pydesc.pointclouds.poses import load_pose

__all__ = ["MAX_VIEWS", "cloud_from_views", "load_views", "to_world"]

MAX_VIEWS = 8
"""A voxel's view mask is one byte: at most 8 views."""


def to_world(points: ArrayLike, T_world_camera: ArrayLike) -> NDArray[np.float32]:
    """Camera-frame points ``(N, 3)`` expressed in the world frame (float64 arithmetic)."""
    p = np.asarray(points, np.float64)
    T = np.asarray(T_world_camera, np.float64)
    return np.ascontiguousarray(p @ T[:3, :3].T + T[:3, 3], np.float32)


def cloud_from_views(
    views: Sequence[tuple[ArrayLike, ArrayLike]], config: CloudConfig = CloudConfig()
) -> Cloud:
    """The processed cloud of world-frame points seen by one or more cameras.

    ``views``: ``(points (N_v, 3) world frame, T_world_camera (4, 4))`` per view, at most
    :data:`MAX_VIEWS`. Same steps and order as :func:`pydesc.geometry.process_cloud` (crop on the
    concatenated views, voxelize with view bits, PCA normals facing a camera that saw the voxel), so
    rendered views give the identical cloud. ``ValueError`` when nothing is left.
    """
    if not 1 <= len(views) <= MAX_VIEWS:
        raise ValueError(f"invalid argument `views`: expected 1 to {MAX_VIEWS} views, got {len(views)}")
    per_view = [np.asarray(p, np.float32).reshape(-1, 3) for p, _ in views]
    points = np.concatenate(per_view)
    view_index = np.concatenate([np.full(len(p), v, np.uint8) for v, p in enumerate(per_view)])
    eyes = np.stack([np.asarray(T, np.float64)[:3, 3] for _, T in views])
    keep = crop(points, config)
    if not keep.any():
        raise ValueError(
            f"no point is left after table removal (z >= {config.table_z + config.min_height_m:.4f} m) "
            f"and the workspace crop {config.workspace_lo} to {config.workspace_hi}; "
            "check the table height and the camera poses"
        )
    masks = (np.uint8(1) << view_index[keep]).astype(np.uint8)
    pts, vmask = voxelize(points[keep], masks, config.voxel_size_m)
    if len(pts) < 3:
        raise ValueError(f"only {len(pts)} voxel(s) left after cropping; normals need 3")
    normals = estimate_normals(pts, vmask, eyes, config.normals_k)
    return Cloud(pts, normals, vmask, eyes)


def load_views(
    clouds: Sequence[str | Path | ArrayLike],
    poses: Sequence[str | Path | ArrayLike],
    points_frame: str = "camera",
) -> tuple[list[tuple[NDArray[np.float32], NDArray[np.float64]]], list[PointFile]]:
    """World-frame ``(points, T_world_camera)`` per view, and the clouds as read (for counts).

    A cloud is a file path (:func:`load_points`) or an ``(N, 3)`` array; a pose anything
    :func:`load_pose` takes. ``points_frame``: ``"camera"`` (transformed by the pose) or ``"world"``.
    """
    if len(clouds) != len(poses):
        raise ValueError(f"{len(clouds)} cloud(s) but {len(poses)} camera pose(s); give one pose per cloud")
    if points_frame not in ("camera", "world"):
        raise ValueError(
            f"invalid argument `points_frame`: expected 'camera' or 'world', got {points_frame!r}"
        )
    if len(clouds) == 0:
        raise ValueError("no point cloud given")
    views, files = [], []
    for cloud, pose in zip(clouds, poses):
        f = load_points(cloud) if isinstance(cloud, str | Path) else points_from_array(cloud)
        T = load_pose(pose)
        views.append((to_world(f.points, T) if points_frame == "camera" else f.points, T))
        files.append(f)
    return views, files
