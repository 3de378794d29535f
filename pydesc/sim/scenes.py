"""Isolation and clutter scenes, settled by physics (DESIGN.md §2).

* Isolation: one object at the table centre resting on one of its 6 axis-aligned faces (upright,
  upside-down and the 4 sides, uniformly; the authors' two-step code never produced upside-down, we
  do), uniform yaw, then simulated until at rest.
* Clutter: ``count`` objects of one category, sampled with replacement, each with its own height,
  uniform random orientations, xy ~ N(0, 8 cm), dropped from a few centimetres above whatever lies
  below them and simulated until at rest ("dumped"; the authors' code did not settle, ours does).
  Objects that end off the table are dropped again near the centre.

Every object is rescaled per scene to a uniform random height in its category's range (paper:
bottles 0.10–0.20 m, mugs 0.06–0.12 m). A scene is fully determined by its seed and inputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pydesc.objects.categories import get_category
from pydesc.objects.model import ObjectModel
from pydesc.sim.physics import PhysicsConfig, PhysicsScene, SimulationError

__all__ = [
    "RESTING_FACES",
    "SceneConfig",
    "SettledScene",
    "make_clutter_scene",
    "make_isolation_scene",
    "resting_face_rotation",
]

RESTING_FACES = ("upright", "upside_down", "+x", "-x", "+y", "-y")
"""The 6 axis-aligned faces an isolated object may rest on; "+x" = the object's +x axis points down."""


@dataclass(frozen=True)
class SceneConfig:
    """How scenes are laid out and settled."""

    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """Simulation constants."""
    rescale: bool = True
    """Rescale each object to a uniform random height in its category's range (paper: yes)."""
    clutter_count: int = 7
    """Objects in a clutter scene (paper: 7)."""
    clutter_position_std_m: float = 0.08
    """Standard deviation of the drop position around the table centre (paper: 8 cm)."""
    drop_gap_range_m: tuple[float, float] = (0.01, 0.04)
    """Height of each dropped object's lowest point above whatever is below it ("a few cm")."""
    clutter_keep_radius_m: float = 0.3
    """An object whose centre ends farther than this from the table centre (or off the table) is
    dropped again near the centre."""
    max_redrops: int = 10
    """Re-drops allowed per scene (each object that leaves the table area costs one) before the
    scene is reported as not fully on the table."""
    isolation_settle_time_s: float = 3.0
    """Simulated-time cap for settling one object."""
    clutter_settle_time_s: float = 8.0
    """Simulated-time cap for settling a clutter dump. A bottle rolling at 10 rad/s needs ~5.3 s
    of damping 1.0 to drop under the rest threshold; at 5 s about 1 dump in 16 was cut off."""
    initial_gap_m: float = 0.001
    """An isolated object starts this far above the table, so it never starts in contact."""

    def __post_init__(self) -> None:
        if self.clutter_count < 1:
            raise ValueError("SceneConfig.clutter_count must be at least 1")
        lo, hi = self.drop_gap_range_m
        if not 0 <= lo <= hi:
            raise ValueError("SceneConfig.drop_gap_range_m must satisfy 0 <= lo <= hi")
        if self.clutter_position_std_m < 0 or self.max_redrops < 0:
            raise ValueError("SceneConfig.clutter_position_std_m and max_redrops must be non-negative")


@dataclass(frozen=True, eq=False)
class SettledScene:
    """Objects (already rescaled) and their poses after settling."""

    kind: str
    """``"isolation"`` or ``"clutter"``."""
    models: tuple[ObjectModel, ...]
    """The scene's objects, scaled to this scene's heights."""
    poses: NDArray[np.float64]
    """``(K, 4, 4)`` ``T_world_object`` after settling."""
    seed: int
    """The seed the scene was made from."""
    at_rest: bool
    """Every object came to rest before the step cap."""
    steps: int
    """Physics steps taken in all."""
    redrops: int = 0
    """Objects dropped again because they ended off the table (clutter)."""
    resting_face: str | None = None
    """Isolation only: the face the object was put down on (one of :data:`RESTING_FACES`)."""
    initial_poses: NDArray[np.float64] | None = None
    """``(K, 4, 4)`` poses before the final settle."""
    off_table: tuple[int, ...] = ()
    """Objects still off the table after ``max_redrops`` rounds (then the scene is unusable for
    clutter experiments; callers should draw another seed)."""

    @property
    def complete(self) -> bool:
        """At rest with every object on the table."""
        return self.at_rest and not self.off_table

    def meshes(self) -> list[tuple[NDArray[np.float64], NDArray[np.int64]]]:
        """Each object's ``(vertices, faces)`` in its own frame (pair with :attr:`poses`)."""
        return [(m.vertices, m.faces) for m in self.models]

    def world_vertices(self, index: int) -> NDArray[np.float64]:
        """``(V, 3)`` vertices of object ``index`` in the world frame."""
        T = self.poses[index]
        return self.models[index].vertices @ T[:3, :3].T + T[:3, 3]

    def up_tilt_deg(self) -> NDArray[np.float64]:
        """``(K,)`` angle between each object's +z axis and world up, degrees."""
        return np.degrees(np.arccos(np.clip(self.poses[:, 2, 2], -1.0, 1.0)))

    def physics(self, config: PhysicsConfig = PhysicsConfig()) -> PhysicsScene:
        """A fresh physics scene holding these objects at their settled poses."""
        sim = PhysicsScene(config)
        for model, pose in zip(self.models, self.poses):
            sim.add_object(model, pose)
        return sim


def resting_face_rotation(face: str) -> NDArray[np.float64]:
    """``(3, 3)`` rotation that puts the object on ``face`` (its chosen axis pointing down)."""
    c, s = 0.0, 1.0  # cos and sin of 90°
    rotations = {
        "upright": np.eye(3),
        "upside_down": np.diag([1.0, -1.0, -1.0]),  # 180° about x
        "+x": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),  # +90° about y: +x -> -z
        "-x": np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]),  # -90° about y: -x -> -z
        "+y": np.array([[1, 0, 0], [0, c, s], [0, -s, c]]),  # -90° about x: +y -> -z
        "-y": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),  # +90° about x: -y -> -z
    }
    if face not in rotations:
        raise ValueError(f"unknown resting face {face!r}; expected one of {RESTING_FACES}")
    return rotations[face]


def _yaw(angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _random_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """Uniform on SO(3), from a uniform unit quaternion."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rescaled(model: ObjectModel, rng: np.random.Generator, config: SceneConfig) -> ObjectModel:
    if not config.rescale:
        return model
    lo, hi = get_category(model.category).height_range_m
    return model.scaled_to_height(float(rng.uniform(lo, hi)))


def _pose(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def _check_model(model: object, where: str) -> ObjectModel:
    if not isinstance(model, ObjectModel):
        raise TypeError(f"{where}: expected a pydesc ObjectModel, got {type(model).__name__}")
    return model


def make_isolation_scene(
    model: ObjectModel,
    seed: int,
    config: SceneConfig = SceneConfig(),
    face: str | None = None,
) -> SettledScene:
    """One object on one of its 6 faces (``face`` or uniformly drawn), uniform yaw, settled."""
    _check_model(model, "make_isolation_scene")
    rng = np.random.default_rng(seed)
    scaled = _rescaled(model, rng, config)
    chosen = RESTING_FACES[int(rng.integers(len(RESTING_FACES)))] if face is None else face
    rotation = _yaw(float(rng.uniform(-np.pi, np.pi))) @ resting_face_rotation(chosen)
    rotated = scaled.vertices @ rotation.T
    lo, hi = rotated.min(axis=0), rotated.max(axis=0)
    # Footprint centred on the table centre, lowest point just above the table.
    translation = np.array([-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), config.initial_gap_m - lo[2]])
    initial = _pose(rotation, translation)
    sim = PhysicsScene(config.physics)
    sim.add_object(scaled, initial)
    result = sim.settle(config.isolation_settle_time_s)
    return SettledScene(
        kind="isolation",
        models=(scaled,),
        poses=sim.poses(),
        seed=int(seed),
        at_rest=result.at_rest,
        steps=result.steps,
        resting_face=chosen,
        initial_poses=initial[None],
    )


def _drop_pose(
    model: ObjectModel,
    rng: np.random.Generator,
    config: SceneConfig,
    placed_boxes: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    std_m: float,
) -> tuple[NDArray[np.float64], tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """A random orientation and xy, lifted so the object starts a few cm above every placed box it
    overlaps (so nothing starts interpenetrating); returns the pose and its world bounding box."""
    rotation = _random_rotation(rng)
    rotated = model.vertices @ rotation.T
    lo, hi = rotated.min(axis=0), rotated.max(axis=0)
    centre_xy = rng.normal(0.0, std_m, size=2)
    offset_xy = centre_xy - 0.5 * (lo[:2] + hi[:2])
    floor = 0.0
    for box_lo, box_hi in placed_boxes:
        overlaps = np.all(lo[:2] + offset_xy < box_hi[:2]) and np.all(hi[:2] + offset_xy > box_lo[:2])
        if overlaps:
            floor = max(floor, float(box_hi[2]))
    gap = float(rng.uniform(*config.drop_gap_range_m))
    translation = np.array([offset_xy[0], offset_xy[1], floor + gap - lo[2]])
    return _pose(rotation, translation), (lo + translation, hi + translation)


def _world_box(model: ObjectModel, T: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    w = model.vertices @ T[:3, :3].T + T[:3, 3]
    return w.min(axis=0), w.max(axis=0)


def _off_table(poses: NDArray[np.float64], models: Sequence[ObjectModel], config: SceneConfig) -> list[int]:
    """Objects whose centre of mass is outside the keep radius or below the table top."""
    out = []
    for i, (T, m) in enumerate(zip(poses, models)):
        com = T[:3, :3] @ m.center_of_mass + T[:3, 3]
        half = config.physics.table_half_extent_m
        outside = np.linalg.norm(com[:2]) > config.clutter_keep_radius_m or np.any(np.abs(com[:2]) > half)
        if outside or com[2] < 0.0:
            out.append(i)
    return out


def make_clutter_scene(
    pool: Sequence[ObjectModel],
    seed: int,
    config: SceneConfig = SceneConfig(),
) -> SettledScene:
    """``config.clutter_count`` objects drawn with replacement from ``pool`` (one category), dumped
    on the table and settled; objects that end off the table are dropped again near the centre."""
    if len(pool) == 0:
        raise ValueError("make_clutter_scene: the object pool is empty")
    for i, m in enumerate(pool):
        _check_model(m, f"make_clutter_scene: pool[{i}]")
    categories = {m.category for m in pool}
    if len(categories) != 1:
        raise ValueError(f"make_clutter_scene: a clutter scene holds one category, got {sorted(categories)}")
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(pool), size=config.clutter_count)
    models = [_rescaled(pool[int(i)], rng, config) for i in picks]

    sim = PhysicsScene(config.physics)
    boxes: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    initial = []
    for model in models:
        pose, box = _drop_pose(model, rng, config, boxes, config.clutter_position_std_m)
        boxes.append(box)
        initial.append(pose)
        sim.add_object(model, pose)
    redrops = 0

    def redrop_lost(scene: PhysicsScene) -> bool:
        # Re-drop an object as soon as it leaves the table area, rather than after the rest of the
        # pile has settled: one settle instead of a settle per round.
        nonlocal redrops
        if redrops >= config.max_redrops:
            return False
        poses = scene.poses()
        lost = _off_table(poses, models, config)
        if not lost:
            return False
        boxes = [_world_box(models[i], poses[i]) for i in range(len(models)) if i not in lost]
        for i in lost[: config.max_redrops - redrops]:
            pose, box = _drop_pose(models[i], rng, config, boxes, 0.5 * config.clutter_position_std_m)
            boxes.append(box)
            scene.set_pose(i, pose)
            redrops += 1
        return True

    result = sim.settle(config.clutter_settle_time_s, ignore_below_z=-0.05, on_check=redrop_lost)
    steps, at_rest = result.steps, result.at_rest
    final = sim.poses()
    lost = _off_table(final, models, config)
    on_table = [i for i in range(len(models)) if i not in lost]
    lowest = min(
        (float((models[i].vertices @ final[i, :3, :3].T + final[i, :3, 3])[:, 2].min()) for i in on_table),
        default=0.0,
    )
    if lowest < -0.01:
        raise SimulationError(f"clutter scene {seed}: an object sank {-lowest * 1e3:.1f} mm into the table")
    return SettledScene(
        kind="clutter",
        models=tuple(models),
        poses=final,
        seed=int(seed),
        at_rest=at_rest,
        steps=steps,
        redrops=redrops,
        initial_poses=np.stack(initial),
        off_table=tuple(lost),
    )
