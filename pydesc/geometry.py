"""Typed facade over the Rust geometry core.

Every array is coerced (dtype, shape, contiguity) once, here; the core then validates values
(finite points, proper rotations, sizes) and raises :class:`pydesc.GeometryError`, a ``ValueError``
subclass whose message names the offending argument. Units are SI (metres, radians unless a name
says ``_deg``). World z is up and the table top is z = 0. Hand frame (GPD convention): x = approach
(palm → fingertips), y = closing direction, z = hand axis, origin at the palm centre.

Defaults of every config dataclass are the paper's values (DESIGN.md §2–§4, docs/ALGORITHMS.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc import _core
from pydesc._core import GeometryError

__all__ = [
    "CameraIntrinsics",
    "Cloud",
    "CloudConfig",
    "CandidateConfig",
    "DepthViews",
    "DescriptorConfig",
    "GeometryError",
    "GraspCandidates",
    "HandGeometry",
    "OccupancyGrid",
    "SensorConfig",
    "camera_poses",
    "crop",
    "estimate_normals",
    "observe",
    "occupancy_grid",
    "process_cloud",
    "render_depth",
    "render_descriptors",
    "sample_grasp_candidates",
    "voxelize",
]

Mesh = tuple[ArrayLike, ArrayLike]
"""A triangle mesh: vertices ``(V, 3)`` metres and triangle vertex indices ``(F, 3)``."""


# ----------------------------------------------------------------------------- coercion helpers


def _array(x: Any, name: str, dtype: type, shape: tuple[int | None, ...]) -> NDArray[Any]:
    """``x`` as a C-contiguous array of ``dtype`` with the given shape (None = any size)."""
    try:
        a = np.asarray(x)
    except Exception as exc:  # e.g. ragged lists
        raise GeometryError(f"invalid argument `{name}`: not convertible to an array ({exc})") from None
    if a.dtype.kind not in "fiub":
        raise GeometryError(f"invalid argument `{name}`: expected a numeric array, got dtype {a.dtype}")
    if a.dtype.kind == "f" and np.issubdtype(dtype, np.integer):
        raise GeometryError(f"invalid argument `{name}`: expected integers, got dtype {a.dtype}")
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if a.ndim != len(shape) or any(s is not None and a.shape[i] != s for i, s in enumerate(shape)):
        raise GeometryError(f"invalid argument `{name}`: expected shape {want}, got {a.shape}")
    return np.ascontiguousarray(a, dtype=dtype)


def _points(x: Any, name: str = "points") -> NDArray[np.float32]:
    return _array(x, name, np.float32, (None, 3))


def _poses(x: Any, name: str) -> NDArray[np.float64]:
    a = np.asarray(x)
    if a.ndim == 2:
        a = a[None]
    return _array(a, name, np.float64, (None, 4, 4))


# ----------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (OpenCV camera axes: x right, y down, z forward)."""

    width: int = 128
    """Image width, pixels (paper: 128)."""
    height: int = 128
    """Image height, pixels (paper: 128)."""
    fx: float = 220.0
    """Focal length along x, pixels (paper: 220)."""
    fy: float = 220.0
    """Focal length along y, pixels (paper: 220)."""
    cx: float = 64.0
    """Principal point column, pixels."""
    cy: float = 64.0
    """Principal point row, pixels."""

    @classmethod
    def paper(cls) -> CameraIntrinsics:
        """The paper's simulated sensor: 128×128, f = 220."""
        return cls()

    @classmethod
    def real_sensor(cls) -> CameraIntrinsics:
        """A structured-light sensor preset: 640×480, f = 568."""
        return cls(640, 480, 568.0, 568.0, 320.0, 240.0)

    def as_tuple(self) -> tuple[int, int, float, float, float, float]:
        return (self.width, self.height, self.fx, self.fy, self.cx, self.cy)


@dataclass(frozen=True)
class SensorConfig:
    """Where the depth views are taken from. Paper: two views 0.5 m from the scene centre at 45°
    elevation on opposite sides, lines of sight 90° apart."""

    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Point the cameras look at, metres."""
    distance_m: float = 0.5
    """Camera distance from ``target``."""
    elevation_deg: float = 45.0
    """Camera elevation above the table plane."""
    azimuths_deg: tuple[float, ...] = (0.0, 180.0)
    """One view per azimuth."""
    max_depth_m: float = 10.0
    """Rays longer than this return no depth."""
    depth_noise_std_m: float = 0.0
    """Standard deviation of Gaussian depth noise (0 = exact, the paper's simulation)."""


@dataclass(frozen=True)
class CloudConfig:
    """Table removal, workspace crop, voxelization and normals (paper values)."""

    table_z: float = 0.0
    """Height of the table top, metres."""
    min_height_m: float = 0.002
    """Points lower than this above the table are dropped (table removal)."""
    workspace_lo: tuple[float, float, float] = (-1.0, -1.0, -1.0)
    workspace_hi: tuple[float, float, float] = (1.0, 1.0, 2.0)
    voxel_size_m: float = 0.002
    """Voxel edge of the processed cloud."""
    normals_k: int = 30
    """Neighbours of the PCA normal estimate."""


@dataclass(frozen=True)
class HandGeometry:
    """A Robotiq-85-like parallel-jaw hand, metres."""

    finger_width: float = 0.01
    """Finger thickness along the closing direction."""
    outer_width: float = 0.105
    """Outer width across both fingers; the inner aperture is outer − 2·finger = 8.5 cm."""
    depth: float = 0.06
    """Finger length from palm to fingertips."""
    half_height: float = 0.02
    """Half of the hand's extent along the hand axis."""
    palm_thickness: float = 0.01
    """Palm plate behind the finger roots (table and cloud collision)."""


@dataclass(frozen=True)
class CandidateConfig:
    """The GPD-style sampler of DESIGN.md §3; defaults are the paper's two-step isolation values."""

    hand: HandGeometry = field(default_factory=HandGeometry)
    n_samples: int = 100
    """Samples drawn from the cloud (paper: 100 isolation, 150 clutter, 200 multi-step)."""
    min_neighbours: int = 20
    """A sample is kept with more than this many other points within ``neighbour_radius``."""
    neighbour_radius: float = 0.01
    frame_radius: float = 0.01
    """Radius of the normals defining a sample's local frame."""
    search_voxel: float = 0.003
    """Voxel size of the cloud the hand search runs on."""
    search_radius: float = 0.095
    """The hand search ignores points farther than this from the sample."""
    n_orientations: int = 8
    """Hand orientations per sample over [−90°, 90°) (paper: 8, step 22.5°)."""
    p_lip: float = 0.5
    """Probability of the "lip" family (rotation about the binormal) per orientation."""
    n_placements: int = 10
    """Lateral finger placements evaluated per orientation."""
    initial_bite: float = 0.015
    deepen_step: float = 0.005
    min_width: float = 0.002
    max_width: float = 0.10
    table_z: float = 0.0
    check_cloud_collision: bool = True
    """Ours: also reject hands whose fingers or palm contain any cloud point (GPD only looks
    within ``search_radius``)."""

    def as_params(self) -> dict[str, Any]:
        """Flat parameter dict for the Rust core."""
        d = asdict(self)
        d.update(d.pop("hand"))
        return d


VolumeName = Literal["standard", "large"]

STANDARD_VOLUME = ((0.0, -0.05, -0.10), (0.10, 0.05, 0.10))
"""Paper's standard descriptor cuboid in the hand frame: 10 × 10 × 20 cm from the palm."""
LARGE_VOLUME = ((0.0, -0.10, -0.20), (0.20, 0.10, 0.20))
"""Paper's large-volume (LV) cuboid: 20 × 20 × 40 cm from the palm."""


@dataclass(frozen=True)
class DescriptorConfig:
    """Grasp descriptor images (DESIGN.md §4)."""

    volume: VolumeName = "standard"
    """``standard`` (10×10×20 cm) or ``large`` (LV, 20×20×40 cm)."""
    resolution: int = 60
    """Image side, pixels."""
    ball_radius_m: float | None = None
    """The authors' extra cut at a ball around the sample (off by default)."""
    unknown_space: bool = False
    """Ours: append 3 unknown-space channels (15 in all) from an occupancy grid."""
    grid_lo: tuple[float, float, float] = (-0.3, -0.3, 0.0)
    grid_hi: tuple[float, float, float] = (0.3, 0.3, 0.4)
    grid_voxel_m: float = 0.003
    unknown_lattice: int = 30
    """Lattice side sampling the cuboid for unknown space."""

    @property
    def bounds(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        if self.volume == "standard":
            return STANDARD_VOLUME
        if self.volume == "large":
            return LARGE_VOLUME
        raise GeometryError(f"invalid argument `volume`: expected 'standard' or 'large', got {self.volume!r}")

    @property
    def channels(self) -> int:
        return 15 if self.unknown_space else 12


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class DepthViews:
    """Ray-cast depth images and the world-frame points they contain."""

    depth: NDArray[np.float32]
    """``(V, H, W)`` depth along each optical axis, metres; 0 = no return."""
    points: NDArray[np.float32]
    """``(P, 3)`` world points, view by view, row-major."""
    view_index: NDArray[np.uint8]
    """``(P,)`` view that saw each point."""
    mesh_index: NDArray[np.uint32]
    """``(P,)`` mesh each point lies on."""
    camera_poses: NDArray[np.float64]
    """``(V, 4, 4)`` ``T_world_camera``."""
    intrinsics: CameraIntrinsics

    @property
    def camera_positions(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.camera_poses[:, :3, 3])


@dataclass(frozen=True)
class Cloud:
    """A processed cloud: cropped, voxelized, with normals facing a camera that saw each point."""

    points: NDArray[np.float32]
    """``(N, 3)`` metres."""
    normals: NDArray[np.float32]
    """``(N, 3)`` unit normals."""
    view_mask: NDArray[np.uint8]
    """``(N,)`` bit v set when view v saw the voxel."""
    camera_positions: NDArray[np.float64]
    """``(V, 3)`` eyes of the views."""

    def __post_init__(self) -> None:
        # Coerce once so that every consumer gets contiguous float32 / uint8 arrays.
        pts = _points(self.points, "cloud.points")
        nrm = _points(self.normals, "cloud.normals")
        mask = _array(self.view_mask, "cloud.view_mask", np.uint8, (None,))
        eyes = _array(self.camera_positions, "cloud.camera_positions", np.float64, (None, 3))
        if not (len(pts) == len(nrm) == len(mask)):
            raise GeometryError(
                f"invalid argument `cloud`: {len(pts)} points, {len(nrm)} normals, {len(mask)} view masks"
            )
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "normals", nrm)
        object.__setattr__(self, "view_mask", mask)
        object.__setattr__(self, "camera_positions", eyes)

    def __len__(self) -> int:
        return int(self.points.shape[0])


@dataclass(frozen=True)
class GraspCandidates:
    """Grasp candidates; hand i and i+1 form a (hand, 180° twin) pair."""

    poses: NDArray[np.float64]
    """``(M, 4, 4)`` ``T_world_hand`` (palm centre; x approach, y closing, z hand axis)."""
    widths: NDArray[np.float64]
    """``(M,)`` object width between the fingers, metres."""
    sample_index: NDArray[np.int64]
    """``(M,)`` index into the cloud of each hand's sample point."""
    orientation: NDArray[np.int64]
    """``(M,)`` orientation index k (θ = −90° + 22.5°·k with the paper's 8)."""
    family: NDArray[np.int64]
    """``(M,)`` 0 = rotation about the curvature axis, 1 = lip family (about the binormal)."""
    bite: NDArray[np.float64]
    """``(M,)`` fingertip reach beyond the sample after deepening, metres."""
    is_twin: NDArray[np.bool_]
    samples: NDArray[np.int64]
    """``(S,)`` cloud indices of the kept samples."""
    frames: NDArray[np.float64]
    """``(S, 3, 3)`` local frames (columns: normal, binormal, curvature axis)."""
    hand: HandGeometry

    def __len__(self) -> int:
        return int(self.poses.shape[0])


@dataclass(frozen=True)
class OccupancyGrid:
    """Three-state voxel grid: 0 unknown, 1 free, 2 occupied; cell (i, j, k) spans
    ``lo + voxel·[i, i+1) × …``."""

    cells: NDArray[np.uint8]
    lo: tuple[float, float, float]
    voxel_m: float

    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2


# ----------------------------------------------------------------------------- functions


def camera_poses(sensor: SensorConfig = SensorConfig()) -> NDArray[np.float64]:
    """``(V, 4, 4)`` ``T_world_camera`` of the sensor's views."""
    return _core.orbit_cameras(
        tuple(sensor.target), sensor.distance_m, sensor.elevation_deg, list(sensor.azimuths_deg)
    )


def render_depth(
    meshes: Sequence[Mesh],
    mesh_poses: ArrayLike | None = None,
    sensor: SensorConfig = SensorConfig(),
    seed: int = 0,
    camera_poses_override: ArrayLike | None = None,
    table_half_extent_m: float | None = None,
    table_z: float = 0.0,
) -> DepthViews:
    """Ray casts every view of ``sensor`` against the posed meshes.

    ``meshes``: sequence of ``(vertices (V,3), triangles (F,3))``; ``mesh_poses``: ``(K,4,4)``
    ``T_world_mesh`` (identity when omitted). Depth noise, if configured, is seeded by ``seed``.
    ``table_half_extent_m``: when given, the table top ``|x|, |y| ≤ table_half_extent_m`` at
    ``z = table_z`` (metres, world frame) is intersected in closed form, much cheaper than a table
    mesh; its returns have ``mesh_index == len(meshes)``.
    """
    if len(meshes) == 0:
        raise GeometryError("invalid argument `meshes`: the scene needs at least one mesh")
    verts, tris = [], []
    for i, mesh in enumerate(meshes):
        if len(mesh) != 2:
            raise GeometryError(f"invalid argument `meshes[{i}]`: expected (vertices, triangles)")
        verts.append(_points(mesh[0], f"meshes[{i}].vertices"))
        t = _array(mesh[1], f"meshes[{i}].triangles", np.int64, (None, 3))
        if t.size and t.min() < 0:
            raise GeometryError(f"degenerate mesh `meshes[{i}]`: negative vertex index")
        tris.append(np.ascontiguousarray(t, dtype=np.uint32))
    poses = (
        np.repeat(np.eye(4)[None], len(meshes), axis=0)
        if mesh_poses is None
        else _poses(mesh_poses, "mesh_poses")
    )
    cams = (
        camera_poses(sensor)
        if camera_poses_override is None
        else _poses(camera_poses_override, "camera_poses")
    )
    depth, points, view_index, mesh_index = _core.render_depth(
        verts,
        tris,
        poses,
        cams,
        sensor.intrinsics.as_tuple(),
        sensor.max_depth_m,
        sensor.depth_noise_std_m,
        int(seed),
        None if table_half_extent_m is None else (float(table_z), float(table_half_extent_m)),
    )
    return DepthViews(depth, points, view_index, mesh_index, cams, sensor.intrinsics)


def crop(points: ArrayLike, config: CloudConfig = CloudConfig()) -> NDArray[np.bool_]:
    """``(N,)`` mask of points above the table (``z ≥ table_z + min_height_m``) inside the workspace."""
    return _core.crop_mask(
        _points(points),
        config.table_z,
        config.min_height_m,
        tuple(config.workspace_lo),
        tuple(config.workspace_hi),
    )


def voxelize(
    points: ArrayLike, view_mask: ArrayLike | None = None, voxel_size_m: float = 0.002
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """Centroid per occupied voxel and the OR of its points' view bits, in voxel-key order."""
    p = _points(points)
    m = np.ones(len(p), np.uint8) if view_mask is None else _array(view_mask, "view_mask", np.uint8, (None,))
    return _core.voxelize(p, m, float(voxel_size_m))


def estimate_normals(
    points: ArrayLike, view_mask: ArrayLike, camera_positions: ArrayLike, k: int = 30
) -> NDArray[np.float32]:
    """``(N, 3)`` PCA normals over the k nearest neighbours, facing the lowest camera in each mask."""
    p = _points(points)
    return _core.estimate_normals(
        p,
        _array(view_mask, "view_mask", np.uint8, (None,)),
        _array(camera_positions, "camera_positions", np.float64, (None, 3)),
        int(k),
    )


def process_cloud(views: DepthViews, config: CloudConfig = CloudConfig()) -> Cloud:
    """Table removal and workspace crop, voxelization, normals."""
    keep = crop(views.points, config)
    if not keep.any():
        raise GeometryError("invalid argument `views`: no point is left after table removal and cropping")
    masks = (np.uint8(1) << views.view_index[keep]).astype(np.uint8)
    pts, vmask = voxelize(views.points[keep], masks, config.voxel_size_m)
    if len(pts) < 3:
        raise GeometryError(f"invalid argument `views`: only {len(pts)} voxel(s) left; normals need 3")
    normals = estimate_normals(pts, vmask, views.camera_positions, config.normals_k)
    return Cloud(pts, normals, vmask, views.camera_positions)


def observe(
    meshes: Sequence[Mesh],
    mesh_poses: ArrayLike | None = None,
    sensor: SensorConfig = SensorConfig(),
    cloud_config: CloudConfig = CloudConfig(),
    seed: int = 0,
) -> tuple[DepthViews, Cloud]:
    """Two-view sensing of a scene: depth images, then the processed composite cloud."""
    views = render_depth(meshes, mesh_poses, sensor, seed)
    return views, process_cloud(views, cloud_config)


def sample_grasp_candidates(
    cloud: Cloud, config: CandidateConfig = CandidateConfig(), seed: int = 0
) -> GraspCandidates:
    """GPD-style grasp candidates on a processed cloud (DESIGN.md §3), hands and twins."""
    if not isinstance(cloud, Cloud):
        raise GeometryError(
            f"invalid argument `cloud`: expected a pydesc.geometry.Cloud, got {type(cloud).__name__}"
        )
    out = _core.sample_grasp_candidates(cloud.points, cloud.normals, int(seed), config.as_params())
    return GraspCandidates(
        poses=out["poses"],
        widths=out["widths"],
        sample_index=out["sample_index"],
        orientation=out["orientation"],
        family=out["family"],
        bite=out["bite"],
        is_twin=out["is_twin"],
        samples=out["samples"],
        frames=out["frames"],
        hand=config.hand,
    )


def occupancy_grid(
    views: DepthViews, cloud: Cloud, config: DescriptorConfig = DescriptorConfig()
) -> OccupancyGrid:
    """Unknown/free/occupied grid by ray traversal from each camera through the voxel grid."""
    cells = _core.occupancy_grid(
        cloud.points,
        np.ascontiguousarray(views.depth, dtype=np.float32),
        views.camera_poses,
        views.intrinsics.as_tuple(),
        tuple(config.grid_lo),
        tuple(config.grid_hi),
        config.grid_voxel_m,
    )
    return OccupancyGrid(cells, config.grid_lo, config.grid_voxel_m)


def render_descriptors(
    cloud: Cloud,
    poses: ArrayLike,
    config: DescriptorConfig = DescriptorConfig(),
    grid: OccupancyGrid | None = None,
    ball_centers: ArrayLike | None = None,
    dtype: type = np.float32,
) -> NDArray[Any]:
    """Grasp descriptor images ``(M, C, R, R)`` in [0, 1] (float32) or 0–255 (uint8).

    C = 12: for projections P0 (along the hand axis), P1 (along the approach), P2 (along the
    closing direction), the channels |n_x|, |n_y|, |n_z|, 1 − depth. With
    ``config.unknown_space`` (and ``grid``) three unknown-space channels follow (C = 15).
    """
    if dtype not in (np.float32, np.uint8):
        raise GeometryError(f"invalid argument `dtype`: expected numpy.float32 or numpy.uint8, got {dtype}")
    if config.unknown_space and grid is None:
        raise GeometryError("invalid argument `grid`: required when config.unknown_space is set")
    lo, hi = config.bounds
    centres = None if ball_centers is None else _array(ball_centers, "ball_centers", np.float64, (None, 3))
    use_grid = grid if config.unknown_space else None
    return _core.render_descriptors(
        cloud.points,
        cloud.normals,
        _poses(poses, "poses"),
        lo,
        hi,
        config.resolution,
        centres,
        config.ball_radius_m,
        None if use_grid is None else np.ascontiguousarray(use_grid.cells, dtype=np.uint8),
        (0.0, 0.0, 0.0) if use_grid is None else tuple(use_grid.lo),
        0.003 if use_grid is None else use_grid.voxel_m,
        config.unknown_lattice,
        dtype == np.uint8,
    )
