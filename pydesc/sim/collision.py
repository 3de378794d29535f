"""Static collision queries with python-fcl: the box hand and held objects against a settled scene.

The scene's objects are ``fcl.BVHModel`` s of their true (watertight) meshes, built once per
:class:`~pydesc.sim.scenes.SettledScene` and reused (:func:`scene_collision` caches them); the table
is a box whose top face is z = 0 with the half extent of :class:`~pydesc.sim.physics.PhysicsConfig`.

A BVH model is a surface: fcl reports contact when surfaces touch or cross, not when a box lies
entirely inside a mesh without touching its surface. For the hand (fingers 6 cm long, palm 10.5 cm
wide) against 6–20 cm objects this needs a hand buried in an object, which the grasp and place sets
do not produce; objects pushed into the table are caught by the table box (solid) and the place
check's gap test.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.geometry import HandGeometry
from pydesc.objects.model import ObjectModel
from pydesc.sim.hand import PAPER_HAND, hand_boxes
from pydesc.sim.physics import TABLE_THICKNESS_M, PhysicsConfig
from pydesc.sim.scenes import SettledScene

__all__ = ["Collisions", "SceneCollision", "check_pose", "scene_collision"]


def check_pose(T: ArrayLike, name: str) -> NDArray[np.float64]:
    """``T`` as a ``(4, 4)`` float64 rigid transform; ``ValueError`` naming ``name`` if it has the wrong
    shape, is not finite (NaN/inf, e.g. from a simulator) or is not a proper rigid transform."""
    try:
        a = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"invalid argument `{name}`: not a numeric (4, 4) pose ({exc})") from None
    if a.shape != (4, 4):
        raise ValueError(f"invalid argument `{name}`: expected a (4, 4) pose, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"invalid argument `{name}`: the pose has non-finite entries (NaN or inf)")
    R = a[:3, :3]
    # Plain max-abs tests: np.allclose costs ~10 µs each, which would dominate a memoized query.
    rotation_error = float(np.abs(R.T @ R - np.eye(3)).max())
    orthonormal = rotation_error <= 1e-6
    bottom_row = float(np.abs(a[3] - (0.0, 0.0, 0.0, 1.0)).max()) <= 1e-9
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = R.tolist()
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    if not (orthonormal and bottom_row and det > 0.0):
        raise ValueError(
            f"invalid argument `{name}`: not a proper rigid transform (rotation not in SO(3): "
            f"max |RᵀR − I| = {rotation_error:.3g} (tolerance 1e-6), "
            f"det R = {det:.9g}, bottom row {a[3].tolist()})"
        )
    return np.ascontiguousarray(a)


def nearest_rigid(T: ArrayLike) -> NDArray[np.float64]:
    """``T`` with its rotation replaced by the nearest rotation matrix (SVD projection onto SO(3)):
    poses composed over and over — an object put down and picked up again in a multi-step
    episode, its settled pose from float32 physics among the factors — drift off SO(3) by a
    little each time, and :func:`check_pose` would eventually refuse them."""
    a = np.array(T, dtype=np.float64)
    U, _, Vt = np.linalg.svd(a[:3, :3])
    if np.linalg.det(U @ Vt) < 0.0:
        U[:, -1] = -U[:, -1]
    a[:3, :3] = U @ Vt
    a[3] = (0.0, 0.0, 0.0, 1.0)
    return a


@dataclass(frozen=True)
class Collisions:
    """Which bodies a query found in contact."""

    table: bool
    """The query body touches or crosses the table box."""
    objects: tuple[int, ...]
    """Indices (into the scene's models) of the objects it touches, ascending."""

    @property
    def any(self) -> bool:
        """True if anything collides."""
        return self.table or bool(self.objects)

    def names(self) -> tuple[str, ...]:
        """``("table", "object:3", ...)``, for logs and failure reasons."""
        return (("table",) if self.table else ()) + tuple(f"object:{i}" for i in self.objects)


def _transform(T: NDArray[np.float64]) -> fcl.Transform:
    return fcl.Transform(T[:3, :3], T[:3, 3])


def _bvh(model: ObjectModel) -> fcl.BVHModel:
    bvh = fcl.BVHModel()
    bvh.beginModel(len(model.vertices), len(model.faces))
    bvh.addSubModel(model.vertices, model.faces.astype(np.int32))
    bvh.endModel()
    return bvh


class SceneCollision:
    """fcl collision world of one settled scene: the table and every object at its settled pose."""

    def __init__(self, scene: SettledScene, physics: PhysicsConfig = PhysicsConfig()) -> None:
        # No reference to ``scene`` is kept: the cache below is keyed weakly by the scene, and a
        # value that holds its own key keeps both alive forever (every scene's BVHs leaked, about
        # 1.7 MB per multi-step episode: rollout workers grew by ~0.4 GB a minute).
        self.physics = physics
        self._geometries = [_bvh(m) for m in scene.models]
        self._objects = [
            fcl.CollisionObject(g, _transform(np.asarray(T, dtype=np.float64)))
            for g, T in zip(self._geometries, scene.poses)
        ]
        half = physics.table_half_extent_m
        self._table = fcl.CollisionObject(
            fcl.Box(2.0 * half, 2.0 * half, TABLE_THICKNESS_M),
            fcl.Transform(np.eye(3), np.array([0.0, 0.0, -0.5 * TABLE_THICKNESS_M])),
        )
        # One moving copy per object shares its BVH: posing a held object never touches the scene.
        self._moving = [fcl.CollisionObject(g, fcl.Transform()) for g in self._geometries]
        self._request = fcl.CollisionRequest()

    def _touches(self, a: fcl.CollisionObject, b: fcl.CollisionObject) -> bool:
        return fcl.collide(a, b, self._request, fcl.CollisionResult()) > 0

    def _against_scene(self, bodies: list[fcl.CollisionObject], exclude: int | None) -> Collisions:
        table = any(self._touches(b, self._table) for b in bodies)
        hits = tuple(
            i
            for i, obj in enumerate(self._objects)
            if i != exclude and any(self._touches(b, obj) for b in bodies)
        )
        return Collisions(table, hits)

    def _check_index(self, index: int | None, name: str) -> None:
        if index is not None and not 0 <= int(index) < len(self._objects):
            raise ValueError(
                f"invalid argument `{name}`: object index {index} out of range [0, {len(self._objects)})"
            )

    def hand_collisions(
        self,
        T_world_hand: ArrayLike,
        hand: HandGeometry = PAPER_HAND,
        opening_m: float | None = None,
        exclude: int | None = None,
    ) -> Collisions:
        """The box hand (:func:`~pydesc.sim.hand.hand_boxes`, fingers ``opening_m`` apart, ``None`` =
        fully open) at ``T_world_hand`` ``(4, 4)`` against the table and the objects, except ``exclude``
        (the object being held)."""
        T = check_pose(T_world_hand, "T_world_hand")
        self._check_index(exclude, "exclude")
        bodies = [
            fcl.CollisionObject(fcl.Box(*(2.0 * b.half_extents)), _transform(T @ b.T_hand_box))
            for b in hand_boxes(hand, opening_m)
        ]
        return self._against_scene(bodies, exclude)

    def object_collisions(self, index: int, T_world_object: ArrayLike) -> Collisions:
        """Object ``index`` moved to ``T_world_object`` ``(4, 4)`` (e.g. held at a place pose) against
        the table and every other object (its own settled copy is ignored)."""
        self._check_index(index, "index")
        T = check_pose(T_world_object, "T_world_object")
        body = self._moving[index]
        body.setTransform(_transform(T))
        return self._against_scene([body], int(index))


_CACHE: weakref.WeakKeyDictionary[SettledScene, dict[PhysicsConfig, SceneCollision]] = (
    weakref.WeakKeyDictionary()
)


def scene_collision(scene: SettledScene, physics: PhysicsConfig = PhysicsConfig()) -> SceneCollision:
    """The collision world of ``scene``, built on first use and then reused while the scene lives."""
    per_scene = _CACHE.setdefault(scene, {})
    if physics not in per_scene:
        per_scene[physics] = SceneCollision(scene, physics)
    return per_scene[physics]
