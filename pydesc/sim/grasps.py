"""reach-grasp(T): which object a candidate grasps, and whether the grasp succeeds (DESIGN.md §5).

The grasped object is the one with the most *true surface points* (sampled once per scene from each
object's mesh, with a fixed seed) inside the hand's closing region. Outcome modes:

* ``assume`` (paper): every grasp with an object in the closing region succeeds; the object stays
  rigidly attached at its current pose, ``T_hand_object = inv(T_world_hand) @ T_world_object``.
* ``antipodal`` (ours): the fully open box hand must not touch the table or any object (python-fcl),
  and the closing fingers must meet the grasped object at an antipodal pair: surface points near
  both finger planes whose outward normals lie within the friction cone (15°) of the directions
  the fingers push from (+y at the +y finger, −y at the −y finger).
* ``physics`` (ours): the fully open box hand must not touch the table or any object (python-fcl)
  at the grasp pose nor at the pre-grasp pose backed off along −approach; then a floating
  parallel-jaw gripper in SAPIEN approaches, closes with limited force and lifts 10 cm
  (:mod:`pydesc.sim.gripper`). Success iff the object came up; ``T_hand_object`` is the in-hand
  pose read back from the simulation, not the pre-grasp relative pose.

Outcomes are deterministic per scene, so :class:`GraspOracle` memoizes them; :func:`grasp_oracle`
keeps one oracle per scene and config.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.geometry import HandGeometry
from pydesc.objects.model import ObjectModel
from pydesc.sim.collision import check_pose, nearest_rigid, scene_collision
from pydesc.sim.gripper import GripperConfig, simulate_grasp
from pydesc.sim.hand import inner_aperture_m
from pydesc.sim.physics import PhysicsConfig
from pydesc.sim.scenes import SettledScene

__all__ = [
    "GRASP_MODES",
    "GraspConfig",
    "GraspOracle",
    "GraspOutcome",
    "check_mode",
    "grasp_oracle",
    "reach_grasp",
    "surface_samples",
]

GRASP_MODES = ("assume", "antipodal", "physics")
"""Grasp outcome modes (see the module docstring)."""


def check_mode(mode: str, modes: tuple[str, ...], name: str = "mode") -> str:
    """``mode`` if it is one of ``modes``; otherwise a ``ValueError`` naming the valid ones."""
    if mode not in modes:
        raise ValueError(f"invalid argument `{name}`: unknown mode {mode!r}; expected one of {modes}")
    return mode


@dataclass(frozen=True)
class GraspConfig:
    """Constants of the grasp oracle."""

    hand: HandGeometry = field(default_factory=HandGeometry)
    """Hand geometry (paper values)."""
    points_per_object: int = 2000
    """True surface points sampled per object (area-weighted), for selection and the antipodal test."""
    sample_seed: int = 0
    """Seed of the surface sampling (fixed so that outcomes are deterministic)."""
    friction_cone_deg: float = 15.0
    """Friction cone half-angle of the antipodal test (DESIGN.md §5)."""
    contact_band_m: float = 0.004
    """A surface point counts as a finger contact when it lies within this distance (along the
    closing direction) of the extreme point on that side: about the spacing of 2000 samples on a
    bottle, so the band holds a few dozen points."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """The collision table's size; in ``physics`` mode also the simulation constants."""
    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The simulated gripper of ``physics`` mode (grip force, speeds, success thresholds)."""


@dataclass(frozen=True)
class GraspOutcome:
    """Result of one reach-grasp."""

    success: bool
    """The object is in the hand."""
    object_index: int | None
    """Index (into the scene's models) of the object in the closing region, ``None`` if none."""
    reason: str
    """``"ok"``, ``"no object"``, ``"hand collision"``, ``"not antipodal"`` (``antipodal``), or
    ``"missed"`` / ``"slipped"`` (``physics``: see :class:`pydesc.sim.gripper.GraspSimulation`)."""
    T_hand_object: NDArray[np.float64] | None
    """``(4, 4)`` in-hand pose of the grasped object on success, else ``None``."""
    mode: str
    """The outcome mode that decided it."""


def surface_samples(
    model: ObjectModel, count: int, seed: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``count`` points ``(count, 3)`` drawn uniformly by area on the model's surface (object frame,
    metres) and the outward unit normals ``(count, 3)`` of the faces they lie on."""
    v, f = model.vertices, model.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cross = np.cross(b - a, c - a)
    doubled_area = np.linalg.norm(cross, axis=1)
    rng = np.random.default_rng(seed)
    faces = rng.choice(len(f), size=count, p=doubled_area / doubled_area.sum())
    u, w = rng.random(count), rng.random(count)
    flip = u + w > 1.0  # fold the unit square onto the triangle
    u[flip], w[flip] = 1.0 - u[flip], 1.0 - w[flip]
    points = a[faces] + u[:, None] * (b - a)[faces] + w[:, None] * (c - a)[faces]
    # Outward-wound faces (validated by ObjectModel), so the cross product points outwards.
    normals = cross[faces] / np.maximum(doubled_area[faces], 1e-300)[:, None]
    return points, normals


class GraspOracle:
    """Grasp outcomes in one settled scene, memoized by (pose bytes, mode)."""

    def __init__(self, scene: SettledScene, config: GraspConfig = GraspConfig()) -> None:
        if config.points_per_object < 1:
            raise ValueError("GraspConfig.points_per_object must be at least 1")
        self.scene = scene
        self.config = config
        self.collision = scene_collision(scene, config.physics)
        points, normals, owners = [], [], []
        for i, (model, T) in enumerate(zip(scene.models, scene.poses)):
            p, n = surface_samples(model, config.points_per_object, config.sample_seed)
            points.append(p @ T[:3, :3].T + T[:3, 3])
            normals.append(n @ T[:3, :3].T)
            owners.append(np.full(len(p), i))
        self._points = np.concatenate(points)
        """``(K·N, 3)`` world surface points of every object."""
        self._normals = np.concatenate(normals)
        self._owners = np.concatenate(owners)
        self._cache: dict[tuple[bytes, str], GraspOutcome] = {}
        self.hits = 0
        """Queries answered from the cache."""
        self.misses = 0
        """Queries computed."""

    def outcome(self, T_world_hand: ArrayLike, mode: str = "assume") -> GraspOutcome:
        """The outcome of reaching for a grasp at ``T_world_hand`` ``(4, 4)`` in ``mode``."""
        check_mode(mode, GRASP_MODES)
        T = check_pose(T_world_hand, "T_world_hand")
        key = (T.tobytes(), mode)
        cached = self._cache.get(key)
        if cached is not None:
            self.hits += 1
            return cached
        self.misses += 1
        result = self._compute(T, mode)
        self._cache[key] = result
        return result

    def _in_closing_region(self, T: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        hand = self.config.hand
        local = (self._points - T[:3, 3]) @ T[:3, :3]  # world -> hand frame
        inside = (
            (local[:, 0] >= 0.0)
            & (local[:, 0] <= hand.depth)
            & (np.abs(local[:, 1]) < 0.5 * inner_aperture_m(hand))
            & (np.abs(local[:, 2]) < hand.half_height)
        )
        return inside, local

    def _compute(self, T: NDArray[np.float64], mode: str) -> GraspOutcome:
        inside, local = self._in_closing_region(T)
        counts = np.bincount(self._owners[inside], minlength=len(self.scene.models))
        if counts.max(initial=0) == 0:
            return GraspOutcome(False, None, "no object", None, mode)
        index = int(np.argmax(counts))  # ties -> lowest index, deterministic
        if mode == "physics":
            return self._physics(T, index)
        if mode == "antipodal":
            if self.collision.hand_collisions(T, self.config.hand).any:
                return GraspOutcome(False, index, "hand collision", None, mode)
            mine = inside & (self._owners == index)
            if not self._antipodal(local[mine, 1], self._normals[mine] @ T[:3, :3]):
                return GraspOutcome(False, index, "not antipodal", None, mode)
        # Projected onto SO(3): a settled object pose comes from a float32 physics quaternion and
        # sits up to ~1e-6 off a rotation (5.2e-7 in a 3-bottle clutter scene; candidate poses are
        # exact), and the composition inherits it: 1.02e-6, past check_pose's 1e-6, stopped a
        # training run at a place query (2026-12-24).
        T_hand_object = nearest_rigid(np.linalg.inv(T) @ self.scene.poses[index])
        return GraspOutcome(True, index, "ok", T_hand_object, mode)

    def _physics(self, T: NDArray[np.float64], index: int) -> GraspOutcome:
        cfg = self.config
        T_pre = T.copy()
        T_pre[:3, 3] -= cfg.gripper.pregrasp_m * T[:3, 0]
        # The approach path is a straight line between these two poses; both ends clear is the
        # static check, the simulation then catches anything the moving hand pushes.
        for pose in (T, T_pre):
            if self.collision.hand_collisions(pose, cfg.hand).any:
                return GraspOutcome(False, index, "hand collision", None, "physics")
        sim = simulate_grasp(self.scene.physics(cfg.physics), index, T, cfg.hand, cfg.gripper)
        # Read back from float32 physics: projected onto SO(3) like the static modes' pose.
        T_hand_object = nearest_rigid(sim.T_hand_object) if sim.success else None
        return GraspOutcome(sim.success, index, sim.reason, T_hand_object, "physics")

    def _antipodal(self, y: NDArray[np.float64], normals_hand: NDArray[np.float64]) -> bool:
        """Closing the fingers along y, each stops at the extreme surface point on its side; the grasp
        holds if both contact bands have a normal inside the friction cone of the finger's push."""
        cos_cone = np.cos(np.radians(self.config.friction_cone_deg))
        band = self.config.contact_band_m
        plus = y >= y.max() - band  # touched by the +y finger, which pushes towards −y
        minus = y <= y.min() + band
        return bool((normals_hand[plus, 1] >= cos_cone).any() and (-normals_hand[minus, 1] >= cos_cone).any())


_ORACLES: weakref.WeakKeyDictionary[SettledScene, dict[GraspConfig, GraspOracle]] = (
    weakref.WeakKeyDictionary()
)


def grasp_oracle(scene: SettledScene, config: GraspConfig = GraspConfig()) -> GraspOracle:
    """The grasp oracle of ``scene`` (built on first use, kept while the scene lives)."""
    per_scene = _ORACLES.setdefault(scene, {})
    if config not in per_scene:
        per_scene[config] = GraspOracle(scene, config)
    return per_scene[config]


def reach_grasp(
    scene: SettledScene, T_world_hand: ArrayLike, mode: str = "assume", config: GraspConfig = GraspConfig()
) -> GraspOutcome:
    """The outcome of the grasp ``T_world_hand`` ``(4, 4)`` in ``scene`` (memoized per scene)."""
    return grasp_oracle(scene, config).outcome(T_world_hand, mode)
