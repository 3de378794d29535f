"""The multi-step (regrasp) pick-and-place MDP of the paper: ``multi-step-isolation``.

The task (paper, "Regrasping" experiments; DESIGN.md §5–§6): put one object *upright into a box*.
Actions alternate between a grasp and a place, up to :attr:`MultiStepConfig.max_actions` (paper:
10) in all:

1. **grasp**: the action set is the grasp candidates sampled on the current sensed cloud (paper:
   200 samples in the multi-step scenario), each encoded by its descriptor; the outcome comes from
   :class:`pydesc.sim.grasps.GraspOracle`. A failed grasp ends the episode (reward 0).
2. **place**: the action set is the *temporary* places (hand down or sideways, grasp frame 5–20 cm
   above the table at the *start spot*, the centre of the object's initial footprint:
   :func:`pydesc.sim.places.temporary_place_set`, 32 poses, minus those whose hand hits the table)
   followed by the *final* places into the open box (:func:`pydesc.sim.box.final_place_set`, hand
   down only, 16 poses). A final place ends the episode with reward 1 iff it is good
   (:class:`pydesc.sim.box.BoxPlaceChecker`; ``physics``: released into the box as a SAPIEN static
   body; the static check sees the box floor only unless :attr:`MultiStepConfig.static_box_walls`).
   A bad temporary place ends it with reward 0: one whose object collides or is released more than
   3 cm up (paper; and not upright too with :attr:`MultiStepConfig.temporary_upright`). A good
   temporary place puts the object back
   on the table: in ``static`` mode at its release pose lowered straight down by the release gap
   (at most 3 cm) so it touches the table, in ``physics`` mode where it came to rest after the
   release (:attr:`pydesc.sim.places.PlaceOutcome.T_world_object_after`); then the scene is
   re-sensed, the candidates re-sampled and re-rendered, and the next action is a grasp. If
   nothing is visible or no candidate is found the episode ends (``terminated``, reward 0,
   ``info["no_grasps"] = True``); a physics place whose simulation blows up ends it with
   ``info["place_reason"] = "simulation error"``.

Reaching ``max_actions`` without a final place ends the episode with ``truncated = True``. The box
is not in the sensed cloud and the grasp oracle ignores it (the object starts at the table centre,
the box at (0.3, −0.3) m): it matters for final places only.

**Place slots and vector sizes (a decision).** DESIGN.md §6 gives a 36-d state vector (5 flags +
one-hot of the last place, i.e. 31 place slots) and a 31-d action vector: counts from the authors'
code that match neither the paper's text nor our sets (32 temporary + 16 final = 48 places). We
one-hot over our 48 slots (temporary slots 0–31 in :func:`temporary_place_set` order, final slots
32–47), giving :data:`STATE_DIM` = 5 + 48 = 53 and :data:`ACTION_DIM` = 3 + 48 = 51:

* state vector ``[holding, on table after a temporary place, in the box, episode over,
  actions taken / max_actions, one-hot(last place slot)]``;
* action vector ``[grasp, temporary place, final place, one-hot(place slot)]`` (grasps:
  ``[1, 0, 0, 0…0]``).

**Observation** (a dict; arrays read-only): ``phase`` (0 grasp, 1 place, 2 over);
``state_image`` ``(C, R, R)`` the descriptor of the last successful grasp (zeros before one);
``state_vector`` ``(53,)``; ``action_images`` ``(A, C, R, R)`` (grasp phase: the candidates'
descriptors; place phase: zeros, broadcast without copying); ``action_vectors`` ``(A, 51)``;
``grasp_poses`` ``(M, 4, 4)``; ``place_poses`` ``(P, 4, 4)`` and ``place_ids`` ``(P,)`` (slots) of the
place actions; ``cloud_points`` ``(N, 3)`` and ``cloud_normals`` ``(N, 3)`` the current sensed cloud
(re-sensed after each temporary place).

**Determinism.** Episode ``k`` after ``reset(seed=s)`` draws its object, scene and every later
sensing / candidate seed from ``numpy.random.default_rng([s, k])``: the same seed and actions give
the same episode. Every episode gets a fresh scene (ours: re-sensing makes per-scene reuse moot).
``reset(options={"face": "+x"})`` forces the object's initial resting face (scripted tests,
curricula).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from pydesc._core import GeometryError
from pydesc.envs.scenes import describe_grasps, readonly, resolve_pool
from pydesc.envs.two_step import PHASE_DONE, PHASE_GRASP, PHASE_PLACE, _check_action, _readonly_view
from pydesc.geometry import (
    CandidateConfig,
    DescriptorConfig,
    GraspCandidates,
)
from pydesc.objects.model import ObjectModel
from pydesc.objects.pools import SPLITS
from pydesc.sim.box import BoxConfig, BoxPlaceChecker, final_place_set
from pydesc.sim.collision import nearest_rigid
from pydesc.sim.grasps import GRASP_MODES, GraspConfig, GraspOracle, GraspOutcome, check_mode
from pydesc.sim.physics import SimulationError
from pydesc.sim.places import (
    PLACE_MODES,
    PlaceConfig,
    PlaceOracle,
    PlaceOutcome,
    hand_clears_table,
    start_spot,
    temporary_place_set,
)
from pydesc.sim.scenes import RESTING_FACES, SceneConfig, SettledScene, make_isolation_scene
from pydesc.sim.sensing import SensedScene, SensingConfig, aim_cameras, sense_scene

__all__ = [
    "ACTION_DIM",
    "FINAL_SLOTS",
    "MULTI_STEP_ENV_IDS",
    "N_FINAL",
    "N_PLACE_SLOTS",
    "N_STATE_FLAGS",
    "N_TEMPORARY",
    "STATE_DIM",
    "MultiStepConfig",
    "MultiStepEnv",
    "good_temporary_place",
    "make_multi_step",
]

N_TEMPORARY = 32
"""Temporary places: 2 families × 16 heights (5–20 cm) at the start spot."""
N_FINAL = 16
"""Final places: hand down, 16 heights above the box floor."""
N_PLACE_SLOTS = N_TEMPORARY + N_FINAL
"""One-hot length over all places (temporary slots first)."""
FINAL_SLOTS = range(N_TEMPORARY, N_PLACE_SLOTS)
"""Slots of the final places."""
N_STATE_FLAGS = 5
"""State flags: holding, on table after a temporary place, in box, over, progress."""
STATE_DIM = N_STATE_FLAGS + N_PLACE_SLOTS
"""Length of the state vector (53; see the module docstring)."""
ACTION_DIM = 3 + N_PLACE_SLOTS
"""Length of an action vector (51; see the module docstring)."""

MULTI_STEP_ENV_IDS = ("multi-step-isolation",)
"""Environment names."""


@dataclass(frozen=True)
class MultiStepConfig:
    """A multi-step environment; defaults are the paper's settings unless marked "ours"."""

    category: str = "mug"
    """Object category: ``"bottle"`` or ``"mug"`` (paper's multi-step experiment: mugs)."""
    split: Literal["train", "test"] = "train"
    grasp_mode: str = "assume"
    """``"assume"`` (paper), ``"antipodal"`` or ``"physics"``."""
    place_mode: str = "static"
    """``"static"`` (paper's checks) or ``"physics"`` (released and settled in SAPIEN)."""
    n_samples: int = 200
    """Grasp-candidate samples per sensing (paper: 200 in the multi-step scenario)."""
    max_actions: int = 10
    """Actions (grasps + places) per episode (paper: 10)."""
    descriptor_dtype: Literal["uint8", "float32"] = "uint8"
    pool: tuple[ObjectModel, ...] | tuple[int, ...] | None = field(default=None, compare=False)
    """Custom pool: models or generator seeds of :attr:`category`."""
    max_scene_draws: int = 50
    """Unusable initial scenes skipped in a row before ``reset`` gives up (ours)."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    camera_target_z: float | None = None
    """Ours: aim both cameras this many metres above the table instead of :attr:`sensing`'s target
    height (``None`` = :attr:`sensing` as given; paper: the table centre, 0). Replaces the z of
    ``sensing.sensor.target`` (:func:`pydesc.sim.sensing.aim_cameras`); a JSON number, so a
    training run can set it (``--set env.camera_target_z=0.08``)."""
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    descriptor: DescriptorConfig = field(default_factory=DescriptorConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    place: PlaceConfig = field(default_factory=PlaceConfig)
    box: BoxConfig = field(default_factory=BoxConfig)
    temporary_upright: bool = False
    """Whether a temporary place must also leave the object upright (tilt ≤ 20°). ``False``
    (paper): it fails only when the object collides or is released more than 3 cm up; the paper's
    text ("a temporary placement only fails if the mug is so high it rolls away after dropped or
    too low it is pushed into the table") and the authors' simulation (``okTemp = not collide and
    not gap``) agree. ``True`` was our earlier, stricter rule: only about 2 % of exploratory
    temporary places passed it, and the learned policy never regrasped."""
    static_box_walls: bool = False
    """Whether ``static`` final places check the box walls (``"box/wall…"`` collisions and
    ``"outside box"``). ``False`` (paper): the static check sees the box floor only, like the
    authors' simulated check at the box spot; ``physics`` final places always release into the
    real box, walls included. ``True`` is ours, stricter (see :mod:`pydesc.sim.box`)."""

    def __post_init__(self) -> None:
        check_mode(self.grasp_mode, GRASP_MODES, "grasp_mode")
        for name in ("temporary_upright", "static_box_walls"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"invalid argument `{name}`: expected a bool, got {getattr(self, name)!r}")
        check_mode(self.place_mode, PLACE_MODES, "place_mode")
        if self.split not in SPLITS:
            raise ValueError(f"invalid argument `split`: expected one of {SPLITS}, got {self.split!r}")
        for name in ("n_samples", "max_actions", "max_scene_draws"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"invalid argument `{name}`: expected a positive integer, got {value!r}")
        if self.max_actions < 2:
            raise ValueError("invalid argument `max_actions`: need at least 2 (a grasp and a place)")
        if self.descriptor_dtype not in ("uint8", "float32"):
            raise ValueError(
                f"invalid argument `descriptor_dtype`: want uint8 or float32, got {self.descriptor_dtype!r}"
            )
        object.__setattr__(self, "sensing", aim_cameras(self.sensing, self.camera_target_z))
        if self.pool is not None:
            pool = tuple(self.pool)
            if not pool:
                raise ValueError("invalid argument `pool`: the custom pool is empty")
            object.__setattr__(self, "pool", pool)


def good_temporary_place(info: dict[str, Any]) -> bool:
    """Whether a step's ``info`` is a temporary place that worked (the object is back on the
    table; never true in the two-step environments, whose places end the episode)."""
    return info.get("action_kind") == "temporary place" and bool(info.get("place_success"))


def make_multi_step(env_id: str = "multi-step-isolation", **overrides: Any) -> MultiStepEnv:
    """``MultiStepEnv`` for ``"multi-step-isolation"``; ``overrides`` are :class:`MultiStepConfig` fields."""
    if env_id not in MULTI_STEP_ENV_IDS:
        raise ValueError(
            f"invalid argument `env_id`: unknown environment {env_id!r}; expected one of "
            f"{list(MULTI_STEP_ENV_IDS)}"
        )
    return MultiStepEnv(MultiStepConfig(**overrides))


@dataclass
class _Sensing:
    """The current scene as the robot sees it, and its oracles."""

    scene: SettledScene
    sensed: SensedScene
    candidates: GraspCandidates
    descriptors: NDArray[Any]
    grasp_afterstates: NDArray[np.float32]
    grasp_oracle: GraspOracle
    place_oracle: PlaceOracle
    box_checker: BoxPlaceChecker
    described: NDArray[np.int64] | None = None
    """The candidates ``descriptors`` (and ``grasp_afterstates``) are of, when not all of them
    (the lookahead's sensings, :meth:`MultiStepEnv.temporary_place_observation`)."""


@dataclass
class _Episode:
    rng: np.random.Generator
    spot_xy: NDArray[np.float64]
    place_ids: NDArray[np.int64]
    place_poses: NDArray[np.float64]
    place_afterstates: NDArray[np.float32]
    current: _Sensing
    phase: int = PHASE_GRASP
    actions: int = 0
    held: GraspOutcome | None = None
    held_descriptor: NDArray[Any] | None = None
    last_slot: int | None = None
    on_table_after_temporary: bool = False
    in_box: bool = False
    temporary_places: int = 0
    after_temporary: dict[tuple[bytes, int | None], _Sensing | None] = field(default_factory=dict)
    """Hypothetical sensings after the held grasp's good temporary places, by resting pose and
    ``describe`` (:meth:`MultiStepEnv.temporary_place_observation`); cleared by each new grasp."""
    sensing_after_place: dict[int, _Sensing | None] = field(default_factory=dict)
    """The same sensings by place index (for :meth:`MultiStepEnv.best_final_reward_after_temporary`)."""


class MultiStepEnv:
    """The multi-step regrasp environment (Gymnasium-style API; see the module docstring).

    ``reset(seed=..., options=...) -> (obs, info)``, ``step(action) -> (obs, reward, terminated,
    truncated, info)``. :attr:`scene`, :meth:`preview_grasp` and :meth:`preview_place` are
    privileged (scripted policies, tests), never a learner's observation.
    """

    def __init__(self, config: MultiStepConfig | None = None) -> None:
        self.config = MultiStepConfig() if config is None else config
        self.pool = resolve_pool(self.config.category, self.config.split, self.config.pool)
        self._seed: int | None = None
        self._next_draw = 0
        self._episode: _Episode | None = None
        self.skip_reasons: Counter[str] = Counter()
        """Why initial scenes were skipped since the last seeded reset."""
        self._temporary_all = np.zeros((0, 4, 4))
        self._final_all = final_place_set(self.config.box, self.config.place.hand)
        self._dtype = np.uint8 if self.config.descriptor_dtype == "uint8" else np.float32
        self._zero_image: NDArray[Any] | None = None

    # ------------------------------------------------------------------ privileged accessors
    def _ep(self) -> _Episode:
        if self._episode is None:
            raise RuntimeError("MultiStepEnv: call reset() first")
        return self._episode

    @property
    def scene(self) -> SettledScene:
        """The current true scene (privileged): the object where the last temporary place left it."""
        return self._ep().current.scene

    def preview_grasp(self, index: int) -> GraspOutcome:
        """Outcome grasp candidate ``index`` would have now (privileged, changes nothing)."""
        ep = self._ep()
        i = _check_action(index, len(ep.current.candidates), "grasp")
        return ep.current.grasp_oracle.outcome(ep.current.candidates.poses[i], self.config.grasp_mode)

    def preview_place(self, index: int, grasp_index: int | None = None) -> PlaceOutcome:
        """Outcome place action ``index`` would have now (privileged, changes nothing): with the held
        object in the place phase, or in the grasp phase as if candidate ``grasp_index`` held it
        (``RuntimeError`` if that grasp fails)."""
        ep = self._ep()
        i = _check_action(index, len(ep.place_ids), "place")
        if grasp_index is not None:
            if ep.phase != PHASE_GRASP:
                raise RuntimeError("MultiStepEnv.preview_place: `grasp_index` needs the grasp phase")
            held = self.preview_grasp(grasp_index)
            if not held.success:
                raise RuntimeError(f"MultiStepEnv.preview_place: grasp {grasp_index} fails ({held.reason})")
            return self._place_outcome(ep, i, held)
        if ep.phase != PHASE_PLACE or ep.held is None:
            raise RuntimeError("MultiStepEnv.preview_place: nothing is held")
        return self._place_outcome(ep, i, ep.held)

    def terminal_place_rewards(self) -> NDArray[np.float32]:
        """Hindsight labels (privileged; for training with ``place_labels="terminal"``): for each
        place action of the current place phase, ``(P,)`` float32 in ``obs["place_ids"]`` order,
        the reward it would end the episode with — every final place (1 or 0), every temporary
        place that fails (0) — and NaN for a temporary place that succeeds (the episode would go
        on: its value depends on what comes next). The episode is not changed (the oracles are
        checks or simulate in a copy, and memoize, so the place then taken costs nothing more)."""
        ep = self._ep()
        if ep.phase != PHASE_PLACE or ep.held is None:
            raise RuntimeError("MultiStepEnv.terminal_place_rewards: only while an object is held")
        rewards = np.full(len(ep.place_ids), np.nan, np.float32)
        for i, slot in enumerate(ep.place_ids):
            out = self._place_outcome(ep, i, ep.held)
            if slot >= N_TEMPORARY:
                rewards[i] = float(out.reward)
            elif not out.success:
                rewards[i] = 0.0
        return rewards

    def temporary_place_observation(
        self, index: int, rng: np.random.Generator, describe: int | None = None
    ) -> dict[str, Any] | None:
        """The grasp-phase observation that good temporary place ``index`` of the held grasp would
        lead to (privileged; for hindsight labels of temporary places): the object where that place
        leaves it, re-sensed and its candidates re-sampled with seeds drawn from ``rng`` (not the
        episode's, which stays untouched), the state vector of that place. ``None`` when the
        episode would end instead — the place fails, it is the last action, nothing is sensed
        there, or the simulation blows up. Places that leave the object at the same pose (in
        ``static`` mode every height of one hand family that works) share one sensing; the episode
        is not changed.

        ``describe = k`` gives only ``k`` of the candidates (all when there are fewer), drawn from
        ``rng`` right after they are sampled, sorted: only they are rendered (rendering every
        candidate was half the lookahead's time). ``obs["candidate_indices"]`` then holds their
        indices among all candidates, which :meth:`best_final_reward_after_temporary` takes."""
        ep = self._ep()
        if ep.phase != PHASE_PLACE or ep.held is None:
            raise RuntimeError("MultiStepEnv.temporary_place_observation: only while an object is held")
        positive = isinstance(describe, int | np.integer) and not isinstance(describe, bool) and describe > 0
        if describe is not None and not positive:
            raise ValueError(
                "MultiStepEnv.temporary_place_observation: describe must be a positive integer or "
                f"None, got {describe!r}"
            )
        i = _check_action(index, len(ep.place_ids), "place")
        slot = int(ep.place_ids[i])
        if slot >= N_TEMPORARY:
            raise ValueError(f"MultiStepEnv.temporary_place_observation: place {i} is a final place")
        try:
            out = self._place_outcome(ep, i, ep.held)
            if not out.success or ep.actions + 1 >= self.config.max_actions:
                return None
            scene = self._scene_after_temporary(ep, i, ep.held, out)
            key = (np.round(scene.poses[ep.held.object_index], 6).tobytes(), describe)
            if key not in ep.after_temporary:
                ep.after_temporary[key] = self._sense(scene, rng, describe)[0]
        except SimulationError:
            return None
        current = ep.sensing_after_place[i] = ep.after_temporary[key]
        if current is None:
            return None
        state = _state_vector((False, True, False, False), ep.actions / self.config.max_actions, slot)
        assert ep.held_descriptor is not None
        obs = self._observation_dict(
            ep,
            current,
            PHASE_GRASP,
            state,
            ep.held_descriptor,
            current.descriptors,
            current.grasp_afterstates,
        )
        if current.described is not None:
            obs["grasp_poses"] = readonly(current.candidates.poses[current.described])
            obs["candidate_indices"] = current.described
        return obs

    def best_final_reward_after_temporary(self, index: int, grasp: int) -> float:
        """The best reward a final place gives (1 = upright into the box) when, after good temporary
        place ``index`` of the held grasp, grasp candidate ``grasp`` of the observation
        :meth:`temporary_place_observation` gave for it is taken — 0 if that grasp fails or no
        actions would be left for it and a final place (privileged; the simulated two-step
        lookahead of a temporary place's hindsight label). Call :meth:`temporary_place_observation`
        for ``index`` first; the episode is not changed."""
        ep = self._ep()
        if ep.phase != PHASE_PLACE or ep.held is None:
            raise RuntimeError("MultiStepEnv.best_final_reward_after_temporary: only while an object is held")
        i = _check_action(index, len(ep.place_ids), "place")
        out = self._place_outcome(ep, i, ep.held)
        if not out.success or ep.actions + 3 > self.config.max_actions:  # place, grasp, final place
            return 0.0
        current = ep.sensing_after_place.get(i)
        if current is None:
            raise RuntimeError(
                "MultiStepEnv.best_final_reward_after_temporary: no observation after this place "
                "(call temporary_place_observation first; None there means the episode would end)"
            )
        g = _check_action(grasp, len(current.candidates), "grasp")
        held = current.grasp_oracle.outcome(current.candidates.poses[g], self.config.grasp_mode)
        if not held.success or held.T_hand_object is None or not np.isfinite(held.T_hand_object).all():
            return 0.0
        assert held.object_index is not None
        T_ho = held.T_hand_object  # the grasp oracle hands it out projected onto SO(3)
        return max(
            float(
                current.box_checker.outcome(
                    held.object_index, T_ho, ep.place_poses[j], mode=self.config.place_mode
                ).reward
            )
            for j in np.flatnonzero(ep.place_ids >= N_TEMPORARY)
        )

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode on a fresh scene (see the module docstring for ``seed`` and ``options``)."""
        options = {} if options is None else dict(options)
        unknown = set(options) - {"face"}
        if unknown:
            raise ValueError(f"invalid argument `options`: unknown keys {sorted(unknown)}; known: ['face']")
        face = options.get("face")
        if face is not None and face not in RESTING_FACES:
            raise ValueError(f"invalid argument `options['face']`: expected one of {RESTING_FACES}")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
                raise ValueError(f"invalid argument `seed`: expected a non-negative integer, got {seed!r}")
            self._seed, self._next_draw, self.skip_reasons = int(seed), 0, Counter()
        elif self._seed is None:
            self._seed = int(np.random.SeedSequence().entropy % (1 << 63))  # type: ignore[operator]
        skipped = 0
        for _ in range(self.config.max_scene_draws):
            draw = self._next_draw
            self._next_draw += 1
            episode, reason = self._start(draw, face)
            if episode is not None:
                self._episode = episode
                break
            self.skip_reasons[reason] += 1
            skipped += 1
        else:
            raise RuntimeError(
                f"MultiStepEnv: {self.config.max_scene_draws} scene draws in a row were unusable "
                f"({dict(self.skip_reasons)})"
            )
        scene = episode.current.scene
        info = {
            "env_seed": self._seed,
            "scene_draw": draw,
            "object_id": scene.models[0].object_id,
            "resting_face": scene.resting_face,
            "n_grasps": len(episode.current.candidates),
            "n_places": len(episode.place_ids),
            "skipped_scenes": skipped,
        }
        return self._observation(), info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Grasp (phase 0) or place (phase 1) the action'th row of ``obs["action_vectors"]``."""
        ep = self._episode
        if ep is None:
            raise RuntimeError("MultiStepEnv.step: call reset() before step()")
        if ep.phase == PHASE_DONE:
            raise RuntimeError("MultiStepEnv.step: the episode has ended; call reset() to start another")
        if ep.phase == PHASE_GRASP:
            result = self._grasp(ep, _check_action(action, len(ep.current.candidates), "grasp"))
        else:
            index = _check_action(action, len(ep.place_ids), "place")
            try:
                result = self._place(ep, index)
            except SimulationError:  # physics mode: a blown-up simulation ends the episode, flagged
                ep.phase, ep.held = PHASE_DONE, None
                info = {"action_kind": "place", "place_index": index, "place_success": False}
                info.update(place_reason="simulation error", is_success=False, no_grasps=False)
                result = (self._observation(), 0.0, True, False, info)
        obs, reward, terminated, _, info = result
        ep.actions += 1
        truncated = not terminated and ep.actions >= self.config.max_actions
        if truncated:
            ep.phase = PHASE_DONE
            obs = self._observation()
        info["actions"] = ep.actions
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ internals
    def _sense(
        self, scene: SettledScene, rng: np.random.Generator, describe: int | None = None
    ) -> tuple[_Sensing | None, str]:
        """``describe = k``: only ``k`` random candidates (from ``rng``, after the seeds) get
        descriptors; ``_Sensing.described`` names them."""
        cfg = self.config
        sense_seed, candidate_seed = (int(s) for s in rng.integers(1 << 62, size=2))
        described: list[NDArray[np.int64]] = []

        def pick(n: int) -> NDArray[np.int64]:
            assert describe is not None
            described.append(np.sort(rng.choice(n, size=min(describe, n), replace=False)))
            return described[0]

        try:
            sensed = sense_scene(scene, cfg.sensing, seed=sense_seed, physics=cfg.scene.physics)
            candidates, descriptors = describe_grasps(
                sensed,
                cfg.candidates,
                cfg.n_samples,
                cfg.descriptor,
                self._dtype,
                candidate_seed,
                subset=None if describe is None else pick,
            )
        except GeometryError:
            return None, "nothing visible or no grasp candidates"
        if len(candidates) == 0:
            return None, "no grasp candidates"
        if self._zero_image is None:
            self._zero_image = readonly(np.zeros(descriptors.shape[1:], descriptors.dtype))
        after = np.zeros((len(descriptors), ACTION_DIM), np.float32)
        after[:, 0] = 1.0
        return (
            _Sensing(
                scene=scene,
                sensed=sensed,
                candidates=candidates,
                descriptors=descriptors,
                grasp_afterstates=readonly(after),
                grasp_oracle=GraspOracle(scene, cfg.grasp),
                place_oracle=PlaceOracle(scene, cfg.place),
                box_checker=BoxPlaceChecker(scene, cfg.box, cfg.place, static_walls=cfg.static_box_walls),
                described=readonly(described[0]) if described else None,
            ),
            "",
        )

    def _start(self, draw: int, face: str | None) -> tuple[_Episode | None, str]:
        assert self._seed is not None
        cfg = self.config
        rng = np.random.default_rng([self._seed, draw])
        pool_index = int(rng.integers(len(self.pool)))
        scene_seed = int(rng.integers(1 << 62))
        try:
            scene = make_isolation_scene(self.pool[pool_index], scene_seed, cfg.scene, face=face)
        except SimulationError:
            return None, "simulation error"
        try:
            current, reason = self._sense(scene, rng)
        except SimulationError:
            return None, "simulation error"
        if current is None:
            return None, reason
        spot = start_spot(scene, 0)
        temporary = temporary_place_set(spot, cfg.place.hand)
        keep = np.flatnonzero(hand_clears_table(temporary, cfg.place.hand))
        ids = np.concatenate([keep, np.asarray(FINAL_SLOTS)]).astype(np.int64)
        poses = np.concatenate([temporary[keep], self._final_all])
        after = np.zeros((len(ids), ACTION_DIM), np.float32)
        after[:, 1] = ids < N_TEMPORARY
        after[:, 2] = ids >= N_TEMPORARY
        after[np.arange(len(ids)), 3 + ids] = 1.0
        return (
            _Episode(
                rng=rng,
                spot_xy=readonly(np.asarray(spot, np.float64)),
                place_ids=readonly(ids),
                place_poses=readonly(poses),
                place_afterstates=readonly(after),
                current=current,
            ),
            "",
        )

    def _grasp(self, ep: _Episode, index: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        out = ep.current.grasp_oracle.outcome(ep.current.candidates.poses[index], self.config.grasp_mode)
        success = out.success and out.T_hand_object is not None and bool(np.isfinite(out.T_hand_object).all())
        info: dict[str, Any] = {
            "action_kind": "grasp",
            "grasp_index": index,
            "grasp_success": success,
            "grasp_reason": out.reason if success or not out.success else "non-finite in-hand pose",
            "no_grasps": False,
        }
        if not success:
            ep.phase = PHASE_DONE
            info["is_success"] = False
            return self._observation(), 0.0, True, False, info
        # The in-hand pose is exactly rigid: the grasp oracle projects it onto SO(3) (settled
        # object poses come from float32 physics); a pose re-composed after a temporary place is
        # projected where it is made (_scene_after_temporary).
        ep.held, ep.held_descriptor = out, ep.current.descriptors[index]
        ep.on_table_after_temporary, ep.phase = False, PHASE_PLACE
        ep.after_temporary, ep.sensing_after_place = {}, {}
        return self._observation(), 0.0, False, False, info

    def _place_outcome(self, ep: _Episode, index: int, held: GraspOutcome) -> PlaceOutcome:
        assert held is not None and held.object_index is not None and held.T_hand_object is not None
        T_wh = ep.place_poses[index]
        if ep.place_ids[index] >= N_TEMPORARY:
            return ep.current.box_checker.outcome(
                held.object_index, held.T_hand_object, T_wh, mode=self.config.place_mode
            )
        return ep.current.place_oracle.outcome(
            held.object_index,
            held.T_hand_object,
            T_wh,
            self.config.place_mode,
            upright=self.config.temporary_upright,
        )

    def _scene_after_temporary(
        self, ep: _Episode, index: int, held: GraspOutcome, out: PlaceOutcome
    ) -> SettledScene:
        """The scene after good temporary place ``index``: the object rests where it was released,
        lowered onto the table (static), or where the simulation left it (physics)."""
        assert held.object_index is not None and held.T_hand_object is not None
        T = ep.place_poses[index] @ held.T_hand_object
        if out.T_world_object_after is not None:  # physics: the oracle already simulated the release
            T = out.T_world_object_after
        else:
            T = T.copy()
            T[2, 3] -= max(0.0, out.gap_m)
        poses = np.array(ep.current.scene.poses, dtype=np.float64)
        poses[held.object_index] = nearest_rigid(T)  # no drift off SO(3) over repeated regrasps
        return replace(ep.current.scene, poses=poses)

    def _place(self, ep: _Episode, index: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        held = ep.held
        assert held is not None and held.object_index is not None and held.T_hand_object is not None
        out = self._place_outcome(ep, index, held)
        slot = int(ep.place_ids[index])
        final = slot >= N_TEMPORARY
        ep.last_slot = slot
        info: dict[str, Any] = {
            "action_kind": "final place" if final else "temporary place",
            "place_index": index,
            "place_id": slot,
            "place_success": out.success,
            "place_reason": out.reason,
            "tilt_deg": out.tilt_deg,
            "gap_m": out.gap_m,
            "collisions": out.collisions,
            "no_grasps": False,
        }
        if final or not out.success:
            ep.phase, ep.held = PHASE_DONE, None
            ep.in_box = final and out.success
            info["is_success"] = ep.in_box
            reward = float(out.reward) if final else 0.0
            return self._observation(), reward, True, False, info
        scene = self._scene_after_temporary(ep, index, held, out)
        ep.held, ep.temporary_places = None, ep.temporary_places + 1
        ep.on_table_after_temporary = True
        current, reason = self._sense(scene, ep.rng)
        if current is None:
            ep.phase = PHASE_DONE
            info.update(is_success=False, no_grasps=True, no_grasps_reason=reason)
            return self._observation(), 0.0, True, False, info
        ep.current, ep.phase = current, PHASE_GRASP
        info["n_grasps"] = len(current.candidates)
        return self._observation(), 0.0, False, False, info

    def _observation(self) -> dict[str, Any]:
        ep = self._ep()
        cur = ep.current
        assert self._zero_image is not None
        state = _state_vector(
            (ep.held is not None, ep.on_table_after_temporary, ep.in_box, ep.phase == PHASE_DONE),
            ep.actions / self.config.max_actions,
            ep.last_slot,
        )
        state_image = self._zero_image if ep.held_descriptor is None else ep.held_descriptor
        if ep.phase == PHASE_GRASP:
            images, vectors = cur.descriptors, cur.grasp_afterstates
        elif ep.phase == PHASE_PLACE:
            images = np.broadcast_to(self._zero_image, (len(ep.place_ids), *self._zero_image.shape))
            vectors = ep.place_afterstates
        else:
            images, vectors = cur.descriptors[:0], cur.grasp_afterstates[:0]
        return self._observation_dict(ep, cur, ep.phase, state, state_image, images, vectors)

    @staticmethod
    def _observation_dict(  # noqa: PLR0913
        ep: _Episode,
        cur: _Sensing,
        phase: int,
        state: NDArray[np.float32],
        state_image: NDArray[Any],
        images: NDArray[Any],
        vectors: NDArray[np.float32],
    ) -> dict[str, Any]:
        return {
            "phase": phase,
            "state_image": state_image,
            "state_vector": readonly(state),
            "action_images": images,
            "action_vectors": vectors,
            "grasp_poses": cur.candidates.poses,
            "place_poses": ep.place_poses,
            "place_ids": ep.place_ids,
            "cloud_points": _readonly_view(cur.sensed.cloud.points),
            "cloud_normals": _readonly_view(cur.sensed.cloud.normals),
        }


def _state_vector(
    flags: tuple[bool, bool, bool, bool], progress: float, last_slot: int | None
) -> NDArray[np.float32]:
    """``[holding, on table after a temporary place, in the box, over, progress, one-hot(last place)]``."""
    state = np.zeros(STATE_DIM, np.float32)
    state[: N_STATE_FLAGS - 1] = flags
    state[N_STATE_FLAGS - 1] = progress
    if last_slot is not None:
        state[N_STATE_FLAGS + last_slot] = 1.0
    return state
