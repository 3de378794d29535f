"""Two-view sensing of a settled scene (DESIGN.md §2).

The scene's true meshes at their settled poses, and the table, are ray cast by the Rust core from
the paper's two views; the views' points form the composite cloud (each point keeps the view that
saw it), the table is removed (z < 2 mm) and the cloud voxelized at 2 mm, with normals.

Optional depth noise (Gaussian along each ray) and camera-pose noise. View 0 defines the world frame
(it is the camera calibrated against the table); pose noise perturbs where every other view believes
it is, as an extrinsic calibration error would. With pose noise, each other view's points are
registered onto view 0's by kiss-icp, coarse to fine, and the residual pose error is reported.

Registration (:mod:`pydesc.sim.registration`: kiss-icp coarse to fine, then our normal-compatible
point-to-plane refinement) brings the object points of clutter scenes from 15–39 mm off to
0.1–0.8 mm (3° and 1 cm of noise); isolated objects are harder (see that module and BENCHMARKS.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from pydesc.geometry import (
    Cloud,
    CloudConfig,
    DepthViews,
    SensorConfig,
    camera_poses,
    process_cloud,
    render_depth,
)
from pydesc.sim.physics import PhysicsConfig
from pydesc.sim.registration import RegistrationConfig, register_points
from pydesc.sim.scenes import SettledScene

__all__ = [
    "MAX_CAMERA_TARGET_Z_M",
    "RegistrationReport",
    "SensedScene",
    "SensingConfig",
    "aim_cameras",
    "sense_scene",
]

MAX_CAMERA_TARGET_Z_M = 0.5
"""Largest ``camera_target_z`` accepted (metres above or below the table): the cameras stand
0.5 m from their target, so a target farther away than that from the table makes no view of it."""


@dataclass(frozen=True)
class SensingConfig:
    """What the sensor sees and how its cloud is processed."""

    sensor: SensorConfig = field(default_factory=SensorConfig)
    """Intrinsics, view placement and depth noise (paper: 2 views, 128×128, f = 220, no noise)."""
    cloud: CloudConfig = field(default_factory=CloudConfig)
    """Table removal, crop, voxelization and normals (paper: z < 2 mm removed, 2 mm voxels)."""
    camera_translation_noise_m: float = 0.0
    """Std of the believed-position error of every view but view 0, per axis, metres."""
    camera_rotation_noise_deg: float = 0.0
    """Std of the believed-orientation error of every view but view 0 (rotation angle), degrees."""
    register_views: bool = True
    """With pose noise, register each view onto view 0 (kiss-icp); off = fuse with the wrong poses."""
    registration: RegistrationConfig = field(default_factory=RegistrationConfig)
    include_table: bool = True
    """The table top appears in the views (then is removed by the crop), as on a real sensor; it
    matters for registration and for the free space of the unknown-space descriptor channels."""

    def __post_init__(self) -> None:
        if not (self.camera_translation_noise_m >= 0 and self.camera_rotation_noise_deg >= 0):
            raise ValueError("SensingConfig: camera pose noise must be non-negative")

    @property
    def has_pose_noise(self) -> bool:
        return self.camera_translation_noise_m > 0 or self.camera_rotation_noise_deg > 0


def aim_cameras(
    sensing: SensingConfig, target_z: float | None, name: str = "camera_target_z"
) -> SensingConfig:
    """``sensing`` with both cameras aimed ``target_z`` metres above the table (the target's x, y
    kept; ``None`` = unchanged). The paper aims them at the table centre (z = 0): its 32° field of
    view then misses the top ~2 cm of an object taller than ~17.5 cm, the base of an upside-down
    tall bottle (BENCHMARKS.md "Why `bottle-isolation` stops at 0.98"). ``name`` is the argument
    named in the error for a value that is not a finite number within ±0.5 m."""
    if target_z is None:
        return sensing
    if (
        isinstance(target_z, bool)
        or not isinstance(target_z, int | float | np.integer | np.floating)
        or not np.isfinite(target_z)
        or abs(float(target_z)) > MAX_CAMERA_TARGET_Z_M
    ):
        raise ValueError(
            f"invalid argument `{name}`: expected metres in [-{MAX_CAMERA_TARGET_Z_M}, "
            f"{MAX_CAMERA_TARGET_Z_M}] (paper: 0, the table centre), got {target_z!r}"
        )
    x, y, _ = sensing.sensor.target
    return replace(sensing, sensor=replace(sensing.sensor, target=(x, y, float(target_z))))


@dataclass(frozen=True)
class RegistrationReport:
    """Pose error of one view relative to view 0, before and after registration."""

    view: int
    rotation_error_before_deg: float
    translation_error_before_m: float
    rotation_error_after_deg: float
    translation_error_after_m: float
    point_error_before_m: float
    """RMS displacement of the view's object points from their true positions, before."""
    point_error_after_m: float
    """The same after registration: the error the fused cloud actually carries."""
    seconds: float
    accepted: bool = True
    """False when the correction was implausibly large for the configured pose noise (see
    :attr:`pydesc.sim.registration.RegistrationConfig.max_correction_sigmas`) and was discarded:
    the view keeps its believed pose."""


@dataclass(frozen=True, eq=False)
class SensedScene:
    """What the sensor produced for one scene."""

    views: DepthViews
    """Depth images and world points; points and camera poses are the *believed* ones."""
    cloud: Cloud
    """The processed composite cloud (table removed, voxelized, normals)."""
    true_camera_poses: NDArray[np.float64]
    """``(V, 4, 4)`` where the cameras really were."""
    registration: tuple[RegistrationReport, ...] = ()
    """One report per registered view (empty without pose noise)."""
    object_index: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    """``(P,)`` for each view point, the scene object it lies on, −1 for the table."""


def _rotation_angle_deg(R: NDArray[np.float64]) -> float:
    return float(np.degrees(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))))


def _axis_angle(rng: np.random.Generator, std_deg: float) -> NDArray[np.float64]:
    if std_deg <= 0:
        return np.eye(3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.normal(0.0, std_deg))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _noisy_poses(
    true: NDArray[np.float64], config: SensingConfig, rng: np.random.Generator
) -> NDArray[np.float64]:
    believed = true.copy()
    for v in range(1, len(true)):
        delta = np.eye(4)
        delta[:3, :3] = _axis_angle(rng, config.camera_rotation_noise_deg)
        delta[:3, 3] = rng.normal(0.0, config.camera_translation_noise_m, size=3)
        # The error is a small motion of the camera about its own centre, expressed in the world.
        centre = true[v, :3, 3]
        T_shift = np.eye(4)
        T_shift[:3, 3] = centre
        T_back = np.eye(4)
        T_back[:3, 3] = -centre
        believed[v] = T_shift @ delta @ T_back @ true[v]
    return believed


def _relative_error(T_est: NDArray[np.float64], T_true: NDArray[np.float64]) -> tuple[float, float]:
    """Rotation [deg] and translation [m] of ``T_est⁻¹ T_true`` (both world-from-camera)."""
    E = np.linalg.inv(T_est) @ T_true
    return _rotation_angle_deg(E[:3, :3]), float(np.linalg.norm(E[:3, 3]))


def _plausible(
    correction: NDArray[np.float64],
    target: NDArray[np.float64],
    eye: NDArray[np.float64],
    config: SensingConfig,
) -> bool:
    """Whether a registration correction is within ``max_correction_sigmas`` of the pose-noise model.

    A diverged ICP (typical for a lone symmetric object) moves the view by far more than the
    calibration error it is meant to fix; such a correction is discarded rather than applied.
    """
    k = config.registration.max_correction_sigmas
    if k is None:
        return True
    sigma_rot = np.radians(config.camera_rotation_noise_deg)
    angle = np.arccos(np.clip(0.5 * (np.trace(correction[:3, :3]) - 1.0), -1.0, 1.0))
    moved = float(np.linalg.norm(correction[:3, :3] @ target + correction[:3, 3] - target))
    lever = float(np.linalg.norm(eye - target))
    max_angle = k * sigma_rot + np.radians(0.5)
    max_move = k * (np.sqrt(3.0) * config.camera_translation_noise_m + lever * sigma_rot) + 0.005
    return bool(angle <= max_angle and moved <= max_move)


def _roi(points: NDArray[np.float64], target: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
    near = np.linalg.norm(points[:, :2] - target[:2], axis=1) < radius
    return near & (points[:, 2] > target[2] - 0.05)


def _rms(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))) if len(a) else 0.0


def sense_scene(
    scene: SettledScene,
    config: SensingConfig = SensingConfig(),
    seed: int = 0,
    physics: PhysicsConfig = PhysicsConfig(),
) -> SensedScene:
    """Ray casts ``scene`` from the sensor's views and returns the processed composite cloud.

    ``seed`` drives the depth noise and the camera-pose noise. Raises
    :class:`pydesc.GeometryError` if nothing of the objects is visible after table removal.
    """
    sensor = config.sensor
    true_poses = camera_poses(sensor)
    # The table top as a closed-form plane in the caster: exact, and cheaper than a table mesh.
    table = physics.table_half_extent_m if config.include_table else None
    views = render_depth(
        scene.meshes(),
        scene.poses,
        sensor,
        seed=seed,
        camera_poses_override=true_poses,
        table_half_extent_m=table,
    )
    object_index = views.mesh_index.astype(np.int64)
    object_index[views.mesh_index >= len(scene.models)] = -1

    reports: list[RegistrationReport] = []
    if config.has_pose_noise:
        rng = np.random.default_rng([seed, 0x5E45])
        believed = _noisy_poses(true_poses, config, rng)
        points = views.points.astype(np.float64)
        # Each view's points re-expressed through the pose the system believes the camera had.
        for v in range(len(true_poses)):
            sel = views.view_index == v
            T = believed[v] @ np.linalg.inv(true_poses[v])
            points[sel] = points[sel] @ T[:3, :3].T + T[:3, 3]
        if config.register_views:
            target = np.asarray(sensor.target, dtype=np.float64)
            radius = config.registration.roi_radius_m
            truth = views.points.astype(np.float64)
            reference = points[(views.view_index == 0) & _roi(points, target, radius)]
            for v in range(1, len(true_poses)):
                sel = views.view_index == v
                on_objects = sel & (object_index >= 0)
                rot0, trans0 = _relative_error(believed[v], true_poses[v])
                err0 = _rms(points[on_objects], truth[on_objects])
                started = time.perf_counter()
                source = points[sel & _roi(points, target, radius)]
                correction = register_points(
                    source, reference, config.registration, believed[v, :3, 3], believed[0, :3, 3]
                )
                seconds = time.perf_counter() - started
                accepted = _plausible(correction, target, true_poses[v, :3, 3], config)
                if accepted:
                    points[sel] = points[sel] @ correction[:3, :3].T + correction[:3, 3]
                    believed[v] = correction @ believed[v]
                rot1, trans1 = _relative_error(believed[v], true_poses[v])
                err1 = _rms(points[on_objects], truth[on_objects])
                reports.append(
                    RegistrationReport(v, rot0, trans0, rot1, trans1, err0, err1, seconds, accepted)
                )
        views = replace(views, points=points.astype(np.float32), camera_poses=believed)
    cloud = process_cloud(views, config.cloud)
    return SensedScene(views, cloud, true_poses, tuple(reports), object_index)
