"""reach-place(t): the paper's place sets and the ``static`` place check (DESIGN.md §5).

Place poses are ``T_world_hand`` of the hand holding the object. The *grasp frame* is the point
``place_offset_m`` (paper: 4 cm) behind the fingertips on the hand's approach axis, i.e. at
x = depth − 0.04 in the hand frame; a place puts it at a height above a table spot. Two families:

* **down**: approach = −z (world), closing direction y = +x (world), hand axis z = x × y = −y (world).
  After a top grasp (approach along the object's −up) the object comes down upright; the rotation
  about the approach does not change whether it stands, only its yaw.
* **side**: approach = +x (world), closing y = +y, hand axis z = +z (world): the identity rotation.
  The hand axis is vertical, so a side grasp whose hand axis was parallel to the object's up axis
  puts the object back upright. Only z-up is in the set: every candidate comes with its 180° twin
  (y → −y, z → −z), so for each side grasp one of the pair has its z along the object's up axis.

``static`` outcome of placing a held object, in order: collision (object vs table or other objects,
or hand vs table or other objects; the object penetrating the table counts) → ``"collision"``; tilt
of the object's +z from world up above 20° → ``"tilt"``; gap between its lowest point and the table
top above 3 cm → ``"too high"``; else success. Reward 1/0, or the paper's robot-run shaping: 1 up to
a 2 cm gap, then exp(−50·(gap − 0.02)).

``physics`` outcome (ours): the same collision check (→ ``"collision"``) and release gap (→
``"too high"``), but no tilt check at the release; instead the object is released in a fresh
physics scene of the other objects and simulated until at rest or 2 s
(:func:`pydesc.sim.gripper.simulate_place`). Then: not resting on the table (fell off it, or came
to rest on another object) → ``"off table"``; tilt of its +z above 20° → ``"fell over"``; else
success, rewarded as in ``static`` from the release gap. A release tilted by less than 20° that
topples fails here and passes ``static``; one tilted by more than 20° that rights itself passes
here and fails ``static``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull

from pydesc.geometry import HandGeometry
from pydesc.sim.collision import check_pose, scene_collision
from pydesc.sim.grasps import check_mode
from pydesc.sim.gripper import simulate_place
from pydesc.sim.hand import PAPER_HAND, hand_boxes
from pydesc.sim.physics import PhysicsConfig
from pydesc.sim.scenes import SettledScene

__all__ = [
    "PLACE_FAMILIES",
    "PLACE_MODES",
    "PlaceConfig",
    "PlaceOracle",
    "PlaceOutcome",
    "TWO_STEP_PLACE_HEIGHTS_M",
    "free_table_spot",
    "hand_clears_table",
    "place_oracle",
    "place_set",
    "reach_place",
    "remove_table_collisions",
    "start_spot",
    "temporary_place_set",
    "two_step_place_set",
    "two_step_place_slot",
]

PLACE_MODES = ("static", "physics")
"""Place outcome modes (see the module docstring)."""

PLACE_FAMILIES = ("down", "side")
"""Hand pointing down, hand pointing sideways (approach horizontal, hand axis vertical)."""

PLACE_OFFSET_M = 0.04
"""Paper: the grasp frame sits 4 cm behind the fingertips."""

_R_DOWN = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
"""Columns: approach (0,0,−1), closing (1,0,0), hand axis (0,−1,0), world coordinates."""
_R_SIDE = np.eye(3)
"""Columns: approach (1,0,0), closing (0,1,0), hand axis (0,0,1)."""


def _heights(lo: float, hi: float, step: float) -> NDArray[np.float64]:
    n = int(round((hi - lo) / step)) + 1
    return np.asarray(lo + step * np.arange(n), dtype=np.float64)


def place_set(
    spot_xy: ArrayLike,
    heights_m: ArrayLike,
    hand: HandGeometry = PAPER_HAND,
    place_offset_m: float = PLACE_OFFSET_M,
    families: tuple[str, ...] = PLACE_FAMILIES,
) -> NDArray[np.float64]:
    """``(len(families)·H, 4, 4)`` ``T_world_hand``: per family (in order), the grasp frame at each
    height of ``heights_m`` ``(H,)`` metres above the table spot ``spot_xy`` ``(2,)``."""
    spot = np.asarray(spot_xy, dtype=np.float64)
    heights = np.asarray(heights_m, dtype=np.float64).reshape(-1)
    if spot.shape != (2,) or not np.isfinite(spot).all():
        raise ValueError(f"invalid argument `spot_xy`: expected 2 finite numbers, got {spot!r}")
    if not np.isfinite(heights).all():
        raise ValueError("invalid argument `heights_m`: heights must be finite")
    rotations = {"down": _R_DOWN, "side": _R_SIDE}
    poses = []
    for family in families:
        if family not in rotations:
            raise ValueError(
                f"invalid argument `families`: unknown family {family!r}; expected {PLACE_FAMILIES}"
            )
        R = rotations[family]
        for h in heights:
            T = np.eye(4)
            T[:3, :3] = R
            # Palm centre = grasp point − (depth − offset) along the approach.
            T[:3, 3] = np.array([spot[0], spot[1], h]) - (hand.depth - place_offset_m) * R[:, 0]
            poses.append(T)
    return np.stack(poses) if poses else np.zeros((0, 4, 4))


TWO_STEP_PLACE_HEIGHTS_M = _heights(0.05, 0.25, 0.01)
"""Paper: the two-step places put the grasp frame 5–25 cm above the table in 1 cm steps (per
family, in slot order). Read-only: a shared constant."""
TWO_STEP_PLACE_HEIGHTS_M.setflags(write=False)


def two_step_place_set(spot_xy: ArrayLike, hand: HandGeometry = PAPER_HAND) -> NDArray[np.float64]:
    """Paper's two-step place set: down and side, heights 5–25 cm in 1 cm steps: ``(42, 4, 4)``."""
    return place_set(spot_xy, TWO_STEP_PLACE_HEIGHTS_M, hand)


def two_step_place_slot(slot: int) -> tuple[str, float]:
    """The family and grasp-frame height (metres) of slot ``slot`` of :func:`two_step_place_set`."""
    per_family = len(TWO_STEP_PLACE_HEIGHTS_M)
    if not 0 <= int(slot) < per_family * len(PLACE_FAMILIES):
        raise ValueError(
            f"invalid argument `slot`: {slot} out of range [0, {per_family * len(PLACE_FAMILIES)})"
        )
    return PLACE_FAMILIES[int(slot) // per_family], float(TWO_STEP_PLACE_HEIGHTS_M[int(slot) % per_family])


def temporary_place_set(spot_xy: ArrayLike, hand: HandGeometry = PAPER_HAND) -> NDArray[np.float64]:
    """Multi-step temporary places at the start spot: down and side, 5–20 cm in 1 cm steps: ``(32, 4, 4)``."""
    return place_set(spot_xy, _heights(0.05, 0.20, 0.01), hand)


def hand_clears_table(
    poses: ArrayLike, hand: HandGeometry = PAPER_HAND, opening_m: float | None = None
) -> NDArray[np.bool_]:
    """``(M,)`` True where every corner of the box hand at ``poses`` ``(M, 4, 4)`` is above the table
    top z = 0 (exact for boxes against the table plane; the spots lie on the table)."""
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    corners = np.concatenate(
        [b.T_hand_box[:3, 3] + signs * b.half_extents for b in hand_boxes(hand, opening_m)]
    )  # (32, 3) in the hand frame
    z = np.einsum("mj,cj->mc", P[:, 2, :3], corners) + P[:, 2, 3][:, None]
    return np.asarray((z > 0.0).all(axis=1))


def remove_table_collisions(
    poses: ArrayLike, hand: HandGeometry = PAPER_HAND, opening_m: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The poses ``(M', 4, 4)`` whose box hand clears the table, and the keep mask ``(M,)``."""
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    keep = hand_clears_table(P, hand, opening_m)
    return P[keep], keep


def free_table_spot(
    scene: SettledScene,
    seed: int,
    clearance_m: float = 0.25,
    edge_margin_m: float = 0.1,
    physics: PhysicsConfig = PhysicsConfig(),
    tries: int = 4096,
) -> NDArray[np.float64]:
    """``(2,)`` a point on the table at least ``clearance_m`` (in xy) from every object of ``scene``
    and ``edge_margin_m`` inside the table edge, drawn uniformly with ``seed`` (deterministic).
    Raises ``ValueError`` if none of ``tries`` draws is free."""
    half = physics.table_half_extent_m - edge_margin_m
    if half <= 0:
        raise ValueError("free_table_spot: edge_margin_m leaves no table")
    # Each object as its xy bounding circle: conservative and cheap.
    centres, radii = [], []
    for i in range(len(scene.models)):
        xy = scene.world_vertices(i)[:, :2]
        c = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
        centres.append(c)
        radii.append(float(np.linalg.norm(xy - c, axis=1).max()))
    rng = np.random.default_rng(seed)
    draws = rng.uniform(-half, half, size=(tries, 2))
    if centres:
        dist = np.linalg.norm(draws[:, None, :] - np.asarray(centres)[None], axis=2) - np.asarray(radii)[None]
        free = (dist >= clearance_m).all(axis=1)
    else:
        free = np.ones(tries, dtype=bool)
    if not free.any():
        raise ValueError(f"free_table_spot: no spot {clearance_m} m clear of the objects in {tries} draws")
    return draws[int(np.argmax(free))]


def start_spot(scene: SettledScene, index: int) -> NDArray[np.float64]:
    """``(2,)`` the centre of object ``index``'s footprint (xy bounding box of its settled mesh), the
    spot of the multi-step temporary places (:func:`temporary_place_set`)."""
    if not 0 <= int(index) < len(scene.models):
        raise ValueError(f"invalid argument `index`: {index} out of range [0, {len(scene.models)})")
    xy = scene.world_vertices(int(index))[:, :2]
    return np.asarray(0.5 * (xy.min(axis=0) + xy.max(axis=0)), dtype=np.float64)


@dataclass(frozen=True)
class PlaceConfig:
    """Thresholds of the ``static`` place check (paper values)."""

    hand: HandGeometry = field(default_factory=HandGeometry)
    max_tilt_deg: float = 20.0
    """Largest angle between the object's +z and world up."""
    max_gap_m: float = 0.03
    """Largest gap between the object's lowest point and the table top."""
    shaped_reward: bool = False
    """Use the paper's robot-run shaping instead of the 1/0 reward."""
    shaped_gap_m: float = 0.02
    """Shaping: reward 1 up to this gap ..."""
    shaped_rate_per_m: float = 50.0
    """... then exp(−rate·(gap − shaped_gap_m))."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """The collision table's size; in ``physics`` mode also the simulation constants."""
    physics_settle_time_s: float = 2.0
    """``physics`` mode: simulated-time cap of the settle after the release (DESIGN.md §5: 2 s)."""
    on_table_m: float = 0.005
    """``physics`` mode: the object rests on the table when its lowest point ends within this of
    the table top (and its centre of mass over it)."""


@dataclass(frozen=True)
class PlaceOutcome:
    """Result of one reach-place."""

    success: bool
    reason: str
    """``"ok"``, ``"collision"``, ``"tilt"`` (``static``), ``"too high"``, or ``"fell over"`` and
    ``"off table"`` (``physics``)."""
    tilt_deg: float
    """Angle between the object's +z and world up, degrees: at the release (``static``, and
    ``physics`` when nothing was simulated), after settling (``physics`` when simulated)."""
    gap_m: float
    """Height of the object's lowest point above the table top at the release, metres (negative =
    inside the table)."""
    reward: float
    """1/0, or the shaped reward (0 after a collision or tilt failure)."""
    mode: str
    collisions: tuple[str, ...] = ()
    """What collided (``"table"``, ``"object:3"``, prefixed ``"hand/"`` for the hand)."""
    T_world_object_after: NDArray[np.float64] | None = field(default=None, compare=False, repr=False)
    """``physics`` places that were simulated: the object's ``(4, 4)`` pose after settling."""


class PlaceOracle:
    """Place outcomes in one settled scene, memoized by (held object, in-hand pose, place pose,
    opening, mode)."""

    def __init__(self, scene: SettledScene, config: PlaceConfig = PlaceConfig()) -> None:
        self.scene = scene
        self.config = config
        self.collision = scene_collision(scene, config.physics)
        # The lowest point of a posed solid is a vertex of its convex hull: ~10× fewer vertices.
        self._hull_vertices = [m.vertices[ConvexHull(m.vertices).vertices] for m in scene.models]
        self._cache: dict[tuple[int, bytes, bytes, float | None, str, bool], PlaceOutcome] = {}
        self.hits = 0
        """Queries answered from the cache."""
        self.misses = 0
        """Queries computed."""

    def outcome(
        self,
        held_index: int,
        T_hand_object: ArrayLike,
        T_world_hand: ArrayLike,
        mode: str = "static",
        opening_m: float | None = None,
        upright: bool = True,
    ) -> PlaceOutcome:
        """Outcome of placing object ``held_index``, held at ``T_hand_object`` ``(4, 4)``, with the hand
        at ``T_world_hand`` ``(4, 4)`` and its fingers ``opening_m`` apart (``None`` = fully open).

        ``upright=False`` drops the tilt check (``static``: at the release; ``physics``: "fell over"
        after settling): a place then succeeds wherever the object comes to rest on the table, as
        the paper's temporary places do (the multi-step task's regrasp places)."""
        check_mode(mode, PLACE_MODES)
        if not 0 <= int(held_index) < len(self.scene.models):
            raise ValueError(
                f"invalid argument `held_index`: {held_index} out of range [0, {len(self.scene.models)})"
            )
        T_ho = check_pose(T_hand_object, "T_hand_object")
        T_wh = check_pose(T_world_hand, "T_world_hand")
        key = (int(held_index), T_ho.tobytes(), T_wh.tobytes(), opening_m, mode, bool(upright))
        cached = self._cache.get(key)
        if cached is not None:
            self.hits += 1
            return cached
        self.misses += 1
        if mode == "physics":
            result = self._physics(int(held_index), T_ho, T_wh, opening_m, bool(upright))
        else:
            result = self._static(int(held_index), T_ho, T_wh, opening_m, bool(upright))
        self._cache[key] = result
        return result

    def _release_checks(
        self, index: int, T: NDArray[np.float64], T_wh: NDArray[np.float64], opening_m: float | None
    ) -> tuple[float, float, tuple[str, ...]]:
        """Tilt (degrees), gap (metres) and what collides, for the object released at ``T``."""
        tilt = float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))
        gap = float((self._hull_vertices[index] @ T[2, :3] + T[2, 3]).min())
        hits = self.collision.object_collisions(index, T).names()
        hand = self.collision.hand_collisions(T_wh, self.config.hand, opening_m, exclude=index).names()
        collided = hits + tuple(f"hand/{n}" for n in hand)
        if gap <= 0.0 and "table" not in hits:
            collided = collided + ("table",)  # touching or buried: the surface check alone decides
        return tilt, gap, collided

    def _reward(self, success: bool, gap: float) -> float:
        cfg = self.config
        if cfg.shaped_reward:
            return float(np.exp(-cfg.shaped_rate_per_m * max(0.0, gap - cfg.shaped_gap_m)))
        return 1.0 if success else 0.0

    def _static(
        self,
        index: int,
        T_ho: NDArray[np.float64],
        T_wh: NDArray[np.float64],
        opening_m: float | None,
        upright: bool = True,
    ) -> PlaceOutcome:
        cfg = self.config
        tilt, gap, collided = self._release_checks(index, T_wh @ T_ho, T_wh, opening_m)
        if collided:
            return PlaceOutcome(False, "collision", tilt, gap, 0.0, "static", collided)
        if upright and tilt > cfg.max_tilt_deg:
            return PlaceOutcome(False, "tilt", tilt, gap, 0.0, "static")
        success = gap <= cfg.max_gap_m
        reason = "ok" if success else "too high"
        return PlaceOutcome(success, reason, tilt, gap, self._reward(success, gap), "static")

    def _physics(
        self,
        index: int,
        T_ho: NDArray[np.float64],
        T_wh: NDArray[np.float64],
        opening_m: float | None,
        upright: bool = True,
    ) -> PlaceOutcome:
        cfg = self.config
        T = T_wh @ T_ho
        tilt, gap, collided = self._release_checks(index, T, T_wh, opening_m)
        if collided:
            return PlaceOutcome(False, "collision", tilt, gap, 0.0, "physics", collided)
        if gap > cfg.max_gap_m:  # decided at the release: no need to watch it fall
            return PlaceOutcome(False, "too high", tilt, gap, self._reward(False, gap), "physics")
        after = simulate_place(
            self.scene,
            index,
            T,
            self._hull_vertices[index],
            cfg.physics,
            cfg.physics_settle_time_s,
            cfg.on_table_m,
        )
        settled = after.T_world_object
        if not after.on_table:
            return PlaceOutcome(False, "off table", after.tilt_deg, gap, 0.0, "physics", (), settled)
        if upright and after.tilt_deg > cfg.max_tilt_deg:
            return PlaceOutcome(False, "fell over", after.tilt_deg, gap, 0.0, "physics", (), settled)
        return PlaceOutcome(True, "ok", after.tilt_deg, gap, self._reward(True, gap), "physics", (), settled)


_ORACLES: weakref.WeakKeyDictionary[SettledScene, dict[PlaceConfig, PlaceOracle]] = (
    weakref.WeakKeyDictionary()
)


def place_oracle(scene: SettledScene, config: PlaceConfig = PlaceConfig()) -> PlaceOracle:
    """The place oracle of ``scene`` (built on first use, kept while the scene lives)."""
    per_scene = _ORACLES.setdefault(scene, {})
    if config not in per_scene:
        per_scene[config] = PlaceOracle(scene, config)
    return per_scene[config]


def reach_place(
    scene: SettledScene,
    held_index: int,
    T_hand_object: ArrayLike,
    T_world_hand: ArrayLike,
    mode: str = "static",
    opening_m: float | None = None,
    config: PlaceConfig = PlaceConfig(),
) -> PlaceOutcome:
    """The outcome of placing the held object with the hand at ``T_world_hand`` (memoized per scene)."""
    return place_oracle(scene, config).outcome(held_index, T_hand_object, T_world_hand, mode, opening_m)
