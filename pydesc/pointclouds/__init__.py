"""Real point clouds from files (PLY, PCD, NPY) with their camera poses, and the processed
:class:`pydesc.geometry.Cloud` built from them exactly as our simulated sensing builds it.

Readers: PLY (``ascii``, ``binary_little_endian``, ``binary_big_endian``; vertex ``x y z``, optional
``nx ny nz``), PCD (``ascii`` and ``binary``; fields ``x y z``; ``binary_compressed`` is refused),
NPY (``(N, 3)`` floating array, no pickles). Non-finite points (an organized sensor cloud marks
missing pixels with NaN) are dropped and counted; a file with no finite point is an error. Every
problem raises ``ValueError`` naming the file.

Camera poses are ``T_world_camera`` ``(4, 4)``: a ``.json`` file (a nested list, or an object with
key ``"T_world_camera"``), a ``.npy`` file, or 16 numbers inline (row-major).

Points are in the camera frame by default (what a sensor driver writes); ``points_frame="world"``
takes them as already expressed in the world frame (the pose then only orients the normals).

:func:`cloud_from_views` then does what :func:`pydesc.geometry.process_cloud` does for rendered
views: table removal (z ≥ table_z + 2 mm) and workspace crop, 2 mm voxels (the OR of the views
that saw each voxel), PCA normals over 30 neighbours facing a camera that saw the point.
"""

from __future__ import annotations

from pydesc.pointclouds.formats import (
    PointFile,
    load_points,
    points_from_array,
    read_npy,
    read_pcd,
    read_ply,
    write_pcd,
    write_ply,
)
from pydesc.pointclouds.poses import load_pose
from pydesc.pointclouds.views import MAX_VIEWS, cloud_from_views, load_views, to_world

__all__ = [
    "MAX_VIEWS",
    "PointFile",
    "cloud_from_views",
    "load_points",
    "load_pose",
    "load_views",
    "points_from_array",
    "read_npy",
    "read_pcd",
    "read_ply",
    "to_world",
    "write_pcd",
    "write_ply",
]
