"""The multi-step target box: an open box on the table, its final places and the static final-place check.

The box (DESIGN.md §5, multi-step; ours: the paper gives no dimensions) is a floor plate and four
walls, every part an axis-aligned solid box standing on the table top z = 0:

* inner (free) floor 16 × 16 cm (:attr:`BoxConfig.inner_m`): the fully open hand (10.5 cm wide
  along its closing axis, 4 cm thick) fits between the walls when it comes straight down. A mug is
  top-grasped at its rim, so it hangs off-centre (by its radius) under a place pose at the box
  centre: with 12 cm, none of 3 upright pool mugs had a top grasp and final place that fitted; with
  16 cm (measured on generator seeds 0–5, 100 samples, 8 scenes) 5/8 upright mugs and 8/8 upright
  bottles have one (20 cm: 5/8, 24 cm: 6/8);
* walls 10 cm high above the table (:attr:`BoxConfig.wall_height_m`), 5 mm thick
  (:attr:`BoxConfig.thickness_m`); the floor plate is 5 mm thick too, so its top is z = 5 mm;
* centred at the fixed table spot (0.3, −0.3) m (:attr:`BoxConfig.centre_xy_m`), clear of an
  isolation object at the table centre and inside the 1 m table.

**Final places** (:func:`final_place_set`): the hand-down family of :mod:`pydesc.sim.places` above
the box centre, grasp frame 5–20 cm above the box floor top in 1 cm steps (16 poses, the heights of
the temporary places). **Static final-place check** (:class:`BoxPlaceChecker`), in order: the hand
not pointing down (approach more than 20° from −z) → ``"not hand down"`` (the paper's rule: only
hand-down places count as final); the object or the box hand touching the box (``"box/floor"``,
``"box/wall+x"`` …), the table or another object → ``"collision"``; any object vertex outside the
inner walls → ``"outside box"``; tilt of the object's +z above 20° → ``"tilt"``; gap between its
lowest point and the box floor top above 3 cm → ``"too high"``; else success (reward 1, or the
paper's shaping of :class:`~pydesc.sim.places.PlaceConfig`). A side-grasped upright object comes
down lying and fails on the tilt or, lying across the box, on its walls.

**Walls in the static check** (``BoxPlaceChecker(static_walls=...)``). With ``static_walls=False``
(the paper's simulated check; the multi-step env's default, see
:attr:`pydesc.envs.multi_step.MultiStepConfig.static_box_walls`) the static check sees only the
floor plate: no ``"box/wall…"`` collisions and no ``"outside box"``. The authors' simulation judges
a final place like a table place at the box spot (collision, tilt, gap; their ``GetPlaceQuality``)
and the paper's text gives no box size. Walls make the task harder than the paper's: a top-grasped
mug hangs off-centre by its radius under a hand at the box centre, and with walls 210 of the
learned policy's 257 test failures were final places hitting them (``results/regrasp``).

**Physics final-place check** (``mode="physics"``, ours, like :mod:`pydesc.sim.places`): the same
hand-down rule, collision and release-gap checks (no tilt check at the release), then the object is
released in a fresh SAPIEN scene holding the table, the other objects (asleep) and the five box parts
as static boxes, and simulated until at rest or 2 s. Success iff it rests on the box floor (lowest
point within 5 mm of the floor top, centre of mass over the inner floor) with its +z within 20° of
up; else ``"off floor"`` or ``"fell over"``.

The box is not sensed (the cloud holds the objects only) and the grasp oracle does not see it: the
box matters only for final places.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pydesc.geometry import HandGeometry
from pydesc.objects.model import ObjectModel
from pydesc.sim.collision import SceneCollision, check_pose, scene_collision
from pydesc.sim.grasps import check_mode
from pydesc.sim.gripper import put_to_sleep
from pydesc.sim.hand import hand_boxes
from pydesc.sim.physics import PhysicsConfig, PhysicsScene
from pydesc.sim.places import PLACE_MODES, PlaceConfig, PlaceOutcome, place_set
from pydesc.sim.scenes import SettledScene

__all__ = [
    "FINAL_HEIGHTS_M",
    "BoxConfig",
    "BoxPart",
    "BoxPlaceChecker",
    "box_parts",
    "final_place_set",
    "simulate_box_place",
]

FINAL_HEIGHTS_M = tuple(round(0.05 + 0.01 * i, 2) for i in range(16))
"""Heights of the final places' grasp frame above the box floor top: 5–20 cm in 1 cm steps."""


@dataclass(frozen=True)
class BoxConfig:
    """The open target box (see the module docstring; all ours)."""

    centre_xy_m: tuple[float, float] = (0.3, -0.3)
    """Centre of the box on the table, metres."""
    inner_m: float = 0.16
    """Side of the square free floor between the walls' inner faces."""
    wall_height_m: float = 0.10
    """Height of the walls' tops above the table top."""
    thickness_m: float = 0.005
    """Thickness of the walls and of the floor plate."""

    def __post_init__(self) -> None:
        values = (*self.centre_xy_m, self.inner_m, self.wall_height_m, self.thickness_m)
        if len(self.centre_xy_m) != 2 or not np.isfinite(values).all():
            raise ValueError("invalid argument `BoxConfig`: expected finite numbers and a 2-d centre")
        if self.inner_m <= 0 or self.thickness_m <= 0 or self.wall_height_m <= self.thickness_m:
            raise ValueError(
                "invalid argument `BoxConfig`: need inner_m > 0, thickness_m > 0, wall_height_m > thickness_m"
            )

    @property
    def floor_top_z(self) -> float:
        """Height of the box floor's top face, metres."""
        return float(self.thickness_m)


@dataclass(frozen=True)
class BoxPart:
    """One solid box of the target box, in the world frame."""

    name: str
    """``"floor"``, ``"wall+x"``, ``"wall-x"``, ``"wall+y"`` or ``"wall-y"``."""
    half_extents: NDArray[np.float64]
    """``(3,)`` half side lengths along the world axes, metres."""
    centre: NDArray[np.float64]
    """``(3,)`` world position of the box centre, metres."""


def box_parts(config: BoxConfig | None = None) -> list[BoxPart]:
    """The floor plate and the four walls of the box (all standing on the table top z = 0)."""
    c = BoxConfig() if config is None else config
    cx, cy = c.centre_xy_m
    a, t, h = 0.5 * c.inner_m, c.thickness_m, c.wall_height_m
    f = np.asarray
    return [
        BoxPart("floor", f([a + t, a + t, 0.5 * t]), f([cx, cy, 0.5 * t])),
        BoxPart("wall+x", f([0.5 * t, a + t, 0.5 * h]), f([cx + a + 0.5 * t, cy, 0.5 * h])),
        BoxPart("wall-x", f([0.5 * t, a + t, 0.5 * h]), f([cx - a - 0.5 * t, cy, 0.5 * h])),
        BoxPart("wall+y", f([a, 0.5 * t, 0.5 * h]), f([cx, cy + a + 0.5 * t, 0.5 * h])),
        BoxPart("wall-y", f([a, 0.5 * t, 0.5 * h]), f([cx, cy - a - 0.5 * t, 0.5 * h])),
    ]


def final_place_set(config: BoxConfig | None = None, hand: HandGeometry | None = None) -> NDArray[np.float64]:
    """``(16, 4, 4)`` ``T_world_hand``: hand down above the box centre, grasp frame 5–20 cm above the
    box floor top (:data:`FINAL_HEIGHTS_M`)."""
    c = BoxConfig() if config is None else config
    heights = c.floor_top_z + np.asarray(FINAL_HEIGHTS_M)
    return place_set(c.centre_xy_m, heights, HandGeometry() if hand is None else hand, families=("down",))


def _bvh(model: ObjectModel) -> fcl.BVHModel:
    bvh = fcl.BVHModel()
    bvh.beginModel(len(model.vertices), len(model.faces))
    bvh.addSubModel(model.vertices, model.faces.astype(np.int32))
    bvh.endModel()
    return bvh


class BoxPlaceChecker:
    """``static`` final places into the box for the objects of one scene (see the module docstring)."""

    def __init__(
        self,
        scene: SettledScene,
        box: BoxConfig | None = None,
        config: PlaceConfig | None = None,
        static_walls: bool = True,
    ) -> None:
        self.scene = scene
        self.box = BoxConfig() if box is None else box
        self.config = PlaceConfig() if config is None else config
        self.static_walls = bool(static_walls)
        """``static`` places: check the walls too (``"box/wall…"`` collisions, ``"outside box"``).
        ``False`` is the paper's simulated check: the floor plate is the target surface and the
        walls are not there (``physics`` places always release into the real box)."""
        self.collision: SceneCollision = scene_collision(scene, self.config.physics)
        self.parts = box_parts(self.box)
        self._part_objects = [
            fcl.CollisionObject(fcl.Box(*(2.0 * p.half_extents)), fcl.Transform(np.eye(3), p.centre))
            for p in self.parts
        ]
        self._moving = [fcl.CollisionObject(_bvh(m), fcl.Transform()) for m in scene.models]
        self._request = fcl.CollisionRequest()
        self._cache: dict[tuple[int, bytes, bytes, float | None, str], PlaceOutcome] = {}

    def _box_hits(self, bodies: list[fcl.CollisionObject], walls: bool = True) -> tuple[str, ...]:
        return tuple(
            f"box/{part.name}"
            for part, obj in zip(self.parts, self._part_objects)
            if (walls or part.name == "floor")
            and any(fcl.collide(b, obj, self._request, fcl.CollisionResult()) > 0 for b in bodies)
        )

    def outcome(
        self,
        held_index: int,
        T_hand_object: ArrayLike,
        T_world_hand: ArrayLike,
        opening_m: float | None = None,
        mode: str = "static",
    ) -> PlaceOutcome:
        """Outcome of releasing object ``held_index`` (held at ``T_hand_object``) with the hand at
        ``T_world_hand`` into the box (``mode``: ``"static"`` or ``"physics"``; memoized)."""
        check_mode(mode, PLACE_MODES)
        if not 0 <= int(held_index) < len(self.scene.models):
            raise ValueError(
                f"invalid argument `held_index`: {held_index} out of range [0, {len(self.scene.models)})"
            )
        index = int(held_index)
        T_wh = check_pose(T_world_hand, "T_world_hand")
        T_ho = check_pose(T_hand_object, "T_hand_object")
        key = (index, T_ho.tobytes(), T_wh.tobytes(), opening_m, mode)
        cached = self._cache.get(key)
        if cached is None:
            cached = self._cache[key] = self._compute(index, T_ho, T_wh, opening_m, mode)
        return cached

    def _compute(
        self,
        index: int,
        T_ho: NDArray[np.float64],
        T_wh: NDArray[np.float64],
        opening_m: float | None,
        mode: str,
    ) -> PlaceOutcome:
        T = T_wh @ T_ho
        cfg = self.config
        tilt = float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))
        vertices = self.scene.models[index].vertices @ T[:3, :3].T + T[:3, 3]
        gap = float(vertices[:, 2].min()) - self.box.floor_top_z
        approach_down = float(-T_wh[2, 0])
        if approach_down < np.cos(np.radians(cfg.max_tilt_deg)):
            return PlaceOutcome(False, "not hand down", tilt, gap, 0.0, mode)
        body = self._moving[index]
        body.setTransform(fcl.Transform(T[:3, :3], T[:3, 3]))
        hand_bodies = [
            fcl.CollisionObject(fcl.Box(*(2.0 * b.half_extents)), fcl.Transform(*_split(T_wh @ b.T_hand_box)))
            for b in hand_boxes(cfg.hand, opening_m)
        ]
        walls = mode == "physics" or self.static_walls
        collided = (
            self.collision.object_collisions(index, T).names()
            + self._box_hits([body], walls)
            + tuple(
                f"hand/{n}"
                for n in self.collision.hand_collisions(T_wh, cfg.hand, opening_m, exclude=index).names()
            )
            + tuple(f"hand/{n}" for n in self._box_hits(hand_bodies, walls))
        )
        if gap <= 0.0 and "box/floor" not in collided:
            collided = collided + ("box/floor",)
        if collided:
            return PlaceOutcome(False, "collision", tilt, gap, 0.0, mode, collided)
        if mode == "physics":
            return self._physics(index, T, gap)
        a = 0.5 * self.box.inner_m
        offset = np.abs(vertices[:, :2] - np.asarray(self.box.centre_xy_m))
        if walls and (offset > a).any():
            return PlaceOutcome(False, "outside box", tilt, gap, 0.0, "static")
        if tilt > cfg.max_tilt_deg:
            return PlaceOutcome(False, "tilt", tilt, gap, 0.0, "static")
        success = gap <= cfg.max_gap_m
        return PlaceOutcome(
            success, "ok" if success else "too high", tilt, gap, self._reward(success, gap), mode
        )

    def _reward(self, success: bool, gap: float) -> float:
        cfg = self.config
        if cfg.shaped_reward:
            return float(np.exp(-cfg.shaped_rate_per_m * max(0.0, gap - cfg.shaped_gap_m)))
        return 1.0 if success else 0.0

    def _physics(self, index: int, T: NDArray[np.float64], gap: float) -> PlaceOutcome:
        cfg = self.config
        tilt0 = float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))
        if gap > cfg.max_gap_m:
            return PlaceOutcome(False, "too high", tilt0, gap, self._reward(False, gap), "physics")
        final = simulate_box_place(self.scene, index, T, self.box, cfg.physics, cfg.physics_settle_time_s)
        model = self.scene.models[index]
        tilt = float(np.degrees(np.arccos(np.clip(final[2, 2], -1.0, 1.0))))
        lowest = float((model.vertices @ final[2, :3] + final[2, 3]).min()) - self.box.floor_top_z
        com = final[:3, :3] @ model.center_of_mass + final[:3, 3]
        inside = bool((np.abs(com[:2] - np.asarray(self.box.centre_xy_m)) < 0.5 * self.box.inner_m).all())
        if not (inside and abs(lowest) <= cfg.on_table_m):
            return PlaceOutcome(False, "off floor", tilt, gap, 0.0, "physics")
        if tilt > cfg.max_tilt_deg:
            return PlaceOutcome(False, "fell over", tilt, gap, 0.0, "physics")
        return PlaceOutcome(True, "ok", tilt, gap, self._reward(True, gap), "physics")


def simulate_box_place(
    scene: SettledScene,
    held_index: int,
    T_world_object: NDArray[np.float64],
    box: BoxConfig | None = None,
    physics: PhysicsConfig | None = None,
    settle_time_s: float = 2.0,
) -> NDArray[np.float64]:
    """``(4, 4)`` pose of object ``held_index`` of ``scene`` after releasing it at rest at
    ``T_world_object`` into the box (a static body) among the other objects and simulating until at
    rest or ``settle_time_s`` seconds."""
    cfg = PhysicsConfig() if physics is None else physics
    sim = PhysicsScene(cfg)
    sapien = sim.sapien
    for part in box_parts(box):
        shape = sapien.physx.PhysxCollisionShapeBox(part.half_extents.astype(np.float32), sim.material)
        shape.set_contact_offset(cfg.contact_offset_m)
        body = sapien.physx.PhysxRigidStaticComponent()
        body.attach(shape)
        entity = sapien.Entity()
        entity.set_name(f"box/{part.name}")
        entity.add_component(body)
        entity.set_pose(sapien.Pose(part.centre.astype(np.float32)))
        sim.sapien_scene.add_entity(entity)
    for i, (model, pose) in enumerate(zip(scene.models, scene.poses)):
        if i != held_index:
            sim.add_object(model, pose)
    put_to_sleep(sim)
    handle = sim.add_object(scene.models[held_index], T_world_object)
    sim.settle(settle_time_s, ignore_below_z=-0.05)
    return sim.pose(handle)


def _split(T: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return T[:3, :3], T[:3, 3]
