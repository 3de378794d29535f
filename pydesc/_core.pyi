"""Hand-written stub of the Rust extension ``pydesc._core`` (checked by ``mypy.stubtest`` in CI).

Prefer :mod:`pydesc.geometry`, which coerces arrays; these functions require exact dtypes,
shapes and C-contiguity and raise :class:`GeometryError` otherwise.
"""

from typing import Any

import numpy as np
from numpy.typing import NDArray

__version__: str
__all__ = [
    "GeometryError",
    "__version__",
    "crop_mask",
    "draw_samples",
    "estimate_normals",
    "filter_samples",
    "hand_search",
    "local_frames",
    "look_at",
    "num_threads",
    "occupancy_grid",
    "orbit_cameras",
    "render_depth",
    "render_descriptors",
    "sample_grasp_candidates",
    "voxelize",
]

class GeometryError(ValueError):
    """Bad input to the pydesc geometry core; the message names the argument."""

_Intrinsics = tuple[int, int, float, float, float, float]
_Vec3 = tuple[float, ...] | list[float]

def look_at(eye: _Vec3, target: _Vec3) -> NDArray[np.float64]: ...
def orbit_cameras(
    target: _Vec3, distance: float, elevation_deg: float, azimuths_deg: list[float]
) -> NDArray[np.float64]: ...
def render_depth(
    vertices: list[NDArray[np.float32]],
    triangles: list[NDArray[np.uint32]],
    mesh_poses: NDArray[np.float64],
    camera_poses: NDArray[np.float64],
    intrinsics: _Intrinsics,
    max_depth: float = 10.0,
    noise_std: float = 0.0,
    seed: int = 0,
    table: tuple[float, float] | None = None,
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.uint8], NDArray[np.uint32]]: ...
def crop_mask(
    points: NDArray[np.float32],
    table_z: float = 0.0,
    min_height: float = 0.002,
    lo: _Vec3 = ...,
    hi: _Vec3 = ...,
) -> NDArray[np.bool_]: ...
def voxelize(
    points: NDArray[np.float32], view_mask: NDArray[np.uint8], voxel_size: float
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]: ...
def estimate_normals(
    points: NDArray[np.float32],
    view_mask: NDArray[np.uint8],
    camera_positions: NDArray[np.float64],
    k: int = 30,
) -> NDArray[np.float32]: ...
def draw_samples(n_points: int, n_samples: int, seed: int) -> NDArray[np.int64]: ...
def filter_samples(
    points: NDArray[np.float32], samples: NDArray[np.int64], min_neighbours: int = 20, radius: float = 0.01
) -> NDArray[np.int64]: ...
def local_frames(
    points: NDArray[np.float32],
    normals: NDArray[np.float32],
    samples: NDArray[np.int64],
    radius: float = 0.01,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]: ...
def hand_search(
    search_points: NDArray[np.float32],
    sample_points: NDArray[np.float64],
    frames: NDArray[np.float64],
    sample_point_index: NDArray[np.int64],
    seed: int,
    params: dict[str, Any] | None = None,
) -> dict[str, NDArray[Any]]: ...
def sample_grasp_candidates(
    points: NDArray[np.float32], normals: NDArray[np.float32], seed: int, params: dict[str, Any] | None = None
) -> dict[str, NDArray[Any]]: ...
def occupancy_grid(
    points: NDArray[np.float32],
    depth: NDArray[np.float32],
    camera_poses: NDArray[np.float64],
    intrinsics: _Intrinsics,
    lo: _Vec3,
    hi: _Vec3,
    voxel: float = 0.003,
    max_depth: float = 10.0,
) -> NDArray[np.uint8]: ...
def render_descriptors(
    points: NDArray[np.float32],
    normals: NDArray[np.float32],
    poses: NDArray[np.float64],
    volume_lo: _Vec3 = ...,
    volume_hi: _Vec3 = ...,
    resolution: int = 60,
    ball_centers: NDArray[np.float64] | None = None,
    ball_radius: float | None = None,
    grid: NDArray[np.uint8] | None = None,
    grid_lo: _Vec3 = ...,
    grid_voxel: float = 0.003,
    unknown_lattice: int = 30,
    as_uint8: bool = False,
) -> NDArray[Any]: ...
def num_threads() -> int: ...
