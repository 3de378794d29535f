"""Rigid-body physics on SAPIEN 3's CPU PhysX: a table and objects built from their convex parts.

Collision shapes only: SAPIEN's renderer does not run on these machines (no Vulkan device), and
pydesc senses scenes by its own ray caster. PCM contact generation is off (with PCM on, a bottle on a
box table rocked over within seconds) and bodies carry angular damping, without which bottles on
their side roll forever (DESIGN.md §2 and Appendix).

Worker processes must be started with ``spawn``, not ``fork``: PhysX keeps global state.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.objects.model import ObjectModel

__all__ = ["PhysicsConfig", "PhysicsScene", "SettleResult", "SimulationError", "TABLE_THICKNESS_M"]

TABLE_THICKNESS_M = 0.05
"""The table is a static box whose top face is the plane z = 0."""


class SimulationError(RuntimeError):
    """The simulator produced an unusable state (non-finite poses, an object lost below the table)."""


@dataclass(frozen=True)
class PhysicsConfig:
    """Simulation constants. Defaults are ours (the paper did not simulate dynamics)."""

    timestep_s: float = 1.0 / 240.0
    """Physics step."""
    static_friction: float = 0.8
    """Coulomb static friction coefficient of every contact (PhysX averages the two materials)."""
    dynamic_friction: float = 0.6
    """Coulomb dynamic friction coefficient."""
    restitution: float = 0.0
    """Bounciness; 0 so that dropped objects come to rest quickly."""
    angular_damping: float = 1.0
    """Per-body angular damping [1/s]; stops bottles from rolling forever."""
    linear_damping: float = 0.0
    """Per-body linear damping [1/s]."""
    table_half_extent_m: float = 0.5
    """Half the side of the square table top, centred on the world origin."""
    rest_linear_speed_m_s: float = 0.005
    """A body is at rest when its linear speed is below this ..."""
    rest_angular_speed_rad_s: float = 0.05
    """... and its angular speed below this, ..."""
    rest_checks: int = 3
    """... at this many consecutive checks, one every ``rest_check_every`` steps."""
    rest_check_every: int = 8
    """Steps between two rest checks (a check costs a Python round trip per body)."""
    solver_position_iterations: int = 4
    """PhysX position iterations per step (PhysX's default is 4; 8 made 7-mug dumps ~40 % slower
    without measurably less interpenetration)."""
    contact_offset_m: float = 0.004
    """Shapes closer than this generate contacts (PhysX's default is 1 cm). Each mug is ~35 thin
    convex parts, so a smaller offset means far fewer part pairs per step: 1 cm → 4 mm made a 7-mug
    dump ~3× faster. Measured on 6 dumps: objects interpenetrate by < 0.4 mm and sink < 0.5 mm
    into the table (tested: < 1.5 mm)."""

    def __post_init__(self) -> None:
        positive = (
            "timestep_s",
            "table_half_extent_m",
            "rest_linear_speed_m_s",
            "rest_angular_speed_rad_s",
            "contact_offset_m",
        )
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"PhysicsConfig.{name} must be positive and finite, got {value}")
        for name in (
            "static_friction",
            "dynamic_friction",
            "restitution",
            "angular_damping",
            "linear_damping",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PhysicsConfig.{name} must be non-negative and finite, got {value}")
        for name in ("rest_checks", "rest_check_every", "solver_position_iterations"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"PhysicsConfig.{name} must be at least 1")


@dataclass(frozen=True)
class SettleResult:
    """How a call to :meth:`PhysicsScene.settle` ended."""

    steps: int
    """Physics steps taken."""
    sim_time_s: float
    """Simulated time, seconds."""
    at_rest: bool
    """True if every body came to rest before the step cap."""


def import_sapien():  # -> the sapien module
    """Imports SAPIEN lazily: the import costs ~0.3 s and warns that no Vulkan device exists."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import sapien
    return sapien


def principal_inertia(inertia: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Principal moments ``(3,)`` and the rotation ``(3,3)`` (columns = principal axes, det +1)."""
    moments, axes = np.linalg.eigh(np.asarray(inertia, dtype=np.float64))
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return np.maximum(moments, 1e-12), axes


def quat_wxyz(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion ``(w, x, y, z)`` (SAPIEN's order) of a ``(3, 3)`` rotation."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return np.array([w, x, y, z])


def pose_to_matrix(pose) -> NDArray[np.float64]:  # sapien.Pose -> (4, 4)
    return np.asarray(pose.to_transformation_matrix(), dtype=np.float64)


class PhysicsScene:
    """One SAPIEN scene with only the CPU physics system: the table plus dynamic objects.

    Creating a scene costs well under a millisecond, so each episode gets a fresh one. Object handles
    are indices in insertion order; :meth:`poses` returns ``T_world_object`` of each object's
    canonical frame (the frame of its mesh and convex parts).
    """

    def __init__(self, config: PhysicsConfig = PhysicsConfig()) -> None:
        sapien = import_sapien()
        self.config = config
        self._sapien = sapien
        scene_config = sapien.physx.PhysxSceneConfig()
        scene_config.enable_pcm = False
        sapien.physx.set_scene_config(scene_config)
        self._scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self._scene.set_timestep(config.timestep_s)
        self._material = sapien.physx.PhysxMaterial(
            config.static_friction, config.dynamic_friction, config.restitution
        )
        self._bodies: list = []
        self._entities: list = []
        self.models: list[ObjectModel] = []
        self._add_table()

    def _add_table(self) -> None:
        sapien = self._sapien
        h = self.config.table_half_extent_m
        half = np.array([h, h, 0.5 * TABLE_THICKNESS_M], dtype=np.float32)
        shape = sapien.physx.PhysxCollisionShapeBox(half, self._material)
        shape.set_contact_offset(self.config.contact_offset_m)
        shape.set_local_pose(sapien.Pose([0.0, 0.0, -0.5 * TABLE_THICKNESS_M]))
        body = sapien.physx.PhysxRigidStaticComponent()
        body.attach(shape)
        entity = sapien.Entity()
        entity.set_name("table")
        entity.add_component(body)
        self._scene.add_entity(entity)

    # ------------------------------------------------------------------------------ access

    @property
    def sapien(self):  # the sapien module, imported lazily
        """The ``sapien`` module, for callers that add their own bodies (gripper, box)."""
        return self._sapien

    @property
    def sapien_scene(self):
        """The underlying ``sapien.Scene`` (physics system only)."""
        return self._scene

    @property
    def material(self):
        """The ``PhysxMaterial`` every shape of this scene uses."""
        return self._material

    @property
    def bodies(self) -> tuple:
        """The objects' ``PhysxRigidDynamicComponent`` in handle order."""
        return tuple(self._bodies)

    # ------------------------------------------------------------------------------ objects

    def add_object(self, model: ObjectModel, T_world_object: ArrayLike) -> int:
        """Adds ``model`` as a dynamic body at ``T_world_object`` (4×4); returns its handle."""
        sapien = self._sapien
        pose = np.asarray(T_world_object, dtype=np.float64)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise ValueError(f"T_world_object of {model.object_id} must be a finite (4, 4) matrix")
        body = sapien.physx.PhysxRigidDynamicComponent()
        ones = np.ones(3, dtype=np.float32)
        for part in model.convex_parts:
            shape = sapien.physx.PhysxCollisionShapeConvexMesh(part.astype(np.float32), ones, self._material)
            shape.set_contact_offset(self.config.contact_offset_m)
            body.attach(shape)
        # Mass properties of the watertight solid, not PhysX's estimate from the hulls.
        moments, axes = principal_inertia(model.inertia)
        body.set_mass(model.mass_kg)
        body.set_cmass_local_pose(sapien.Pose(model.center_of_mass.astype(np.float32), quat_wxyz(axes)))
        body.set_inertia(moments.astype(np.float32))
        body.set_angular_damping(self.config.angular_damping)
        body.set_linear_damping(self.config.linear_damping)
        body.set_solver_position_iterations(self.config.solver_position_iterations)
        entity = sapien.Entity()
        entity.set_name(model.object_id)
        entity.add_component(body)
        entity.set_pose(sapien.Pose(pose.astype(np.float32)))
        self._scene.add_entity(entity)
        self._bodies.append(body)
        self._entities.append(entity)
        self.models.append(model)
        return len(self._bodies) - 1

    def set_pose(self, handle: int, T_world_object: ArrayLike) -> None:
        """Teleports an object and zeroes its velocity."""
        pose = np.asarray(T_world_object, dtype=np.float32)
        self._entities[handle].set_pose(self._sapien.Pose(pose))
        body = self._bodies[handle]
        body.set_linear_velocity(np.zeros(3, np.float32))
        body.set_angular_velocity(np.zeros(3, np.float32))
        body.wake_up()

    def __len__(self) -> int:
        return len(self._bodies)

    def pose(self, handle: int) -> NDArray[np.float64]:
        """``(4, 4)`` ``T_world_object`` of one object."""
        T = pose_to_matrix(self._entities[handle].get_pose())
        if not np.isfinite(T).all():
            raise SimulationError(
                f"the simulator returned a non-finite pose for {self.models[handle].object_id}"
            )
        return T

    def poses(self) -> NDArray[np.float64]:
        """``(K, 4, 4)`` ``T_world_object`` of every object."""
        if not self._bodies:
            return np.zeros((0, 4, 4))
        return np.stack([self.pose(i) for i in range(len(self._bodies))])

    def speeds(self) -> NDArray[np.float64]:
        """``(K, 2)``: linear speed [m/s] and angular speed [rad/s] of every object."""
        return np.array(
            [
                (np.linalg.norm(b.get_linear_velocity()), np.linalg.norm(b.get_angular_velocity()))
                for b in self._bodies
            ],
            dtype=np.float64,
        ).reshape(-1, 2)

    # ------------------------------------------------------------------------------ stepping

    def step(self, steps: int = 1) -> None:
        for _ in range(int(steps)):
            self._scene.step()

    def settle(
        self,
        max_time_s: float,
        ignore_below_z: float | None = None,
        on_check: Callable[[PhysicsScene], bool] | None = None,
    ) -> SettleResult:
        """Steps until every object is at rest (see :class:`PhysicsConfig`) or ``max_time_s`` passes.

        Objects whose origin is below ``ignore_below_z`` (fallen off the table, still falling) do
        not hold the settle up; the caller deals with them. ``on_check(scene)`` runs at every rest
        check; it may move objects (e.g. re-drop one that rolled away) and returns True when it did,
        which restarts the rest count.
        """
        c = self.config
        max_steps = max(1, int(round(max_time_s / c.timestep_s)))
        calm, steps = 0, 0
        while steps < max_steps:
            n = min(c.rest_check_every, max_steps - steps)
            for _ in range(n):
                self._scene.step()
            steps += n
            v = self.speeds()
            if not np.isfinite(v).all():
                raise SimulationError("the simulator produced non-finite velocities while settling")
            resting = (v[:, 0] < c.rest_linear_speed_m_s) & (v[:, 1] < c.rest_angular_speed_rad_s)
            if ignore_below_z is not None:
                heights = np.array([e.get_pose().p[2] for e in self._entities])
                resting |= heights < ignore_below_z
            calm = calm + 1 if bool(resting.all()) else 0
            if on_check is not None and on_check(self):
                calm = 0
            if calm >= c.rest_checks:
                return SettleResult(steps, steps * c.timestep_s, True)
        return SettleResult(steps, steps * c.timestep_s, False)
