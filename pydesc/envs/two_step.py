"""The two-step pick-and-place MDP of the paper: ``two-step-isolation`` and ``two-step-clutter``.

An episode is one ``reach-grasp`` then one ``reach-place`` (the paper's Experiments section, DESIGN.md §5–§6):

1. **grasp**: the action set is the scene's GPD-style grasp candidates, sampled on the sensed cloud
   (paper: 100 samples in isolation, 150 in clutter), each encoded by its descriptor. The outcome
   comes from :class:`pydesc.sim.grasps.GraspOracle` (``assume`` = the paper's simulation,
   ``antipodal``, ``physics``). A failed grasp ends the episode with reward 0.
2. **place**: the action set is the paper's two-step place set at one free table spot of the scene
   (hand down or sideways, grasp frame 5–25 cm above the table in 1 cm steps: 42 poses), minus the
   poses whose box hand hits the table. The outcome comes from :class:`pydesc.sim.places.PlaceOracle`
   (``static`` = the paper's checks, or ``physics``); reward 1/0, or the paper's robot-run shaping.
   The episode terminates after the place.

**Afterstate encoding (a decision).** DESIGN.md §6 scores afterstates with the descriptor of the
chosen or held grasp plus the vector ``[holding, placed, one-hot(place)]`` and gives it 43 entries
(one-hot over 41 places), a number from the authors' code: the paper itself never counts the
places, and its place set as written (two families × heights 5–25 cm in 1 cm steps) has 42 poses,
which is what :func:`pydesc.sim.places.two_step_place_set` builds. We one-hot over that full
42-pose set, indexed by the pose's position in it (*before* the table filter, so a place keeps its
slot whatever the scene), giving **44-d** vectors (:data:`AFTERSTATE_DIM`). Grasp afterstates are
``[1, 0, 0…0]``; the afterstate of place ``k`` is ``[0, 1, e_k]``.

**Observation** (a dict; the same keys in every phase; every array read-only, since a scene's
arrays are shared by its episodes):

* ``phase``: 0 = choose a grasp, 1 = choose a place, 2 = episode over (no actions).
* ``action_images`` ``(A, C, R, R)`` and ``action_vectors`` ``(A, 44)`` float32: the afterstate of
  each of the phase's ``A`` actions (grasp phase: the candidates' descriptors; place phase: the held
  grasp's descriptor, broadcast without copying). An action is an index into these rows.
* ``state_vector`` ``(44,)``: the current state's vector (zeros before a grasp).
* ``held_descriptor`` ``(C, R, R)``: the held (after the place: last held) grasp's descriptor;
  zeros before a grasp and after a failed one.
* ``grasp_descriptors`` ``(M, C, R, R)``, ``grasp_poses`` ``(M, 4, 4)`` ``T_world_hand``: all candidates.
* ``place_poses`` ``(P, 4, 4)`` ``T_world_hand``, ``place_ids`` ``(P,)`` (slot in the 42-pose set),
  ``place_onehots`` ``(P, 42)`` float32: the places that clear the table.
* ``cloud_points`` ``(N, 3)`` float32 metres and ``cloud_normals`` ``(N, 3)`` unit vectors: the
  sensed composite cloud (table removed, voxelized; normals face a camera) that the candidates were
  sampled on: what the robot saw, for model-fitting baselines (:mod:`pydesc.baselines`).

C = 12 (15 with unknown-space channels), R = 60; descriptors are uint8 (0–255, default, 4× smaller in
a replay memory) or float32 in [0, 1].

**Scene reuse** (paper): a scene, its cloud, candidates, descriptors and place set serve
``episodes_per_scene`` episodes; the object is back at its settled pose at each reset (the oracles
never move the scene: ``assume``/``static`` are geometric checks, ``physics`` simulates in a fresh
copy). Scene ``k`` after ``reset(seed=s)`` is drawn with ``numpy.random.default_rng([s, k])``, so the
same seed gives the same scenes, candidates and outcomes. A scene that cannot be used (no grasp
candidate, nothing visible, no free spot, a clutter object off the table) is skipped and counted.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pydesc.envs.config import TwoStepConfig
from pydesc.envs.scenes import PLACE_SET_SIZE, SceneData, build_scene, readonly, resolve_pool
from pydesc.objects.model import ObjectModel
from pydesc.sim.grasps import GraspOutcome
from pydesc.sim.scenes import SettledScene

__all__ = [
    "AFTERSTATE_DIM",
    "ENV_IDS",
    "PHASE_DONE",
    "PHASE_GRASP",
    "PHASE_PLACE",
    "TwoStepEnv",
    "make",
]

AFTERSTATE_DIM = 2 + PLACE_SET_SIZE
"""Length of the afterstate vector ``[holding, placed, one-hot(42 places)]`` (see the module docstring)."""

PHASE_GRASP, PHASE_PLACE, PHASE_DONE = 0, 1, 2
"""Values of ``obs["phase"]``."""

ENV_IDS = {"two-step-isolation": "isolation", "two-step-clutter": "clutter"}
"""Environment names (the paper's scenarios) and their scenario."""


def make(env_id: str, **overrides: Any) -> TwoStepEnv:
    """``TwoStepEnv`` for ``"two-step-isolation"`` or ``"two-step-clutter"``; ``overrides`` are
    :class:`TwoStepConfig` fields (e.g. ``category="mug"``, ``grasp_mode="physics"``)."""
    if env_id not in ENV_IDS:
        raise ValueError(
            f"invalid argument `env_id`: unknown environment {env_id!r}; expected one of {list(ENV_IDS)}"
        )
    if "scenario" in overrides:
        raise ValueError("invalid argument `scenario`: the environment id already fixes it")
    return TwoStepEnv(TwoStepConfig(scenario=ENV_IDS[env_id], **overrides))


def _readonly_view(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: a policy may read the sensed cloud but never change the scene's."""
    view = a.view()
    view.setflags(write=False)
    return view


def _check_action(action: Any, count: int, what: str) -> int:
    """``action`` as an index in ``[0, count)``; ``ValueError`` naming the problem otherwise."""
    value = action
    if isinstance(value, np.ndarray):
        if value.ndim != 0:
            raise ValueError(
                f"invalid action: expected one {what} index, got an array of shape {value.shape}"
            )
        value = value.item()
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"invalid action: expected a {what} index, got the bool {value!r}")
    if isinstance(value, float | np.floating):
        if not np.isfinite(value):
            raise ValueError(f"invalid action: the {what} index is {value!r}")
        if not float(value).is_integer():
            raise ValueError(f"invalid action: the {what} index {value!r} is not an integer")
        value = int(value)
    if not isinstance(value, int | np.integer):
        raise ValueError(f"invalid action: expected a {what} index, got {type(action).__name__}")
    if not 0 <= int(value) < count:
        raise ValueError(f"invalid action: {what} index {int(value)} out of range [0, {count})")
    return int(value)


@dataclass
class _Episode:
    """Mutable state of the running episode."""

    phase: int = PHASE_GRASP
    grasp_index: int | None = None
    grasp: GraspOutcome | None = None
    place_id: int | None = None
    info: dict[str, Any] = field(default_factory=dict)


class TwoStepEnv:
    """The two-step pick-and-place environment (Gymnasium-style API; see the module docstring).

    ``reset(seed=..., options=...) -> (obs, info)``, ``step(action) -> (obs, reward, terminated,
    truncated, info)``. ``truncated`` is always False (two steps at most). ``options`` may hold
    ``{"new_scene": True}`` to leave the current scene early.

    The attributes :attr:`scene` (true objects and poses), :attr:`sensed` and the oracles are
    privileged: for scripted policies, tests and evaluation, never for a learner's observation.
    """

    def __init__(self, config: TwoStepConfig | None = None) -> None:
        config = TwoStepConfig() if config is None else config
        self.config = config
        self.pool: tuple[ObjectModel, ...] = resolve_pool(config.category, config.split, config.pool)
        """The objects scenes are drawn from (one category)."""
        self._seed: int | None = None
        self._next_draw = 0
        self._data: SceneData | None = None
        self._episodes_on_scene = 0
        self._episode: _Episode | None = None
        self.scenes_used = 0
        """Scenes built and used since the last seeded reset."""
        self.skip_reasons: Counter[str] = Counter()
        """Why scenes were skipped since the last seeded reset (reason → count)."""

    # ------------------------------------------------------------------ privileged accessors
    @property
    def data(self) -> SceneData:
        """Everything about the current scene (privileged); ``RuntimeError`` before ``reset``."""
        if self._data is None:
            raise RuntimeError("TwoStepEnv: call reset() first")
        return self._data

    @property
    def scene(self) -> SettledScene:
        """The current scene's true objects and poses (privileged)."""
        return self.data.scene

    @property
    def skipped_scenes(self) -> int:
        """Scenes skipped since the last seeded reset."""
        return sum(self.skip_reasons.values())

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode: on the current scene while it has episodes left, else on the next one.

        ``seed`` restarts the scene sequence (scene ``k`` is drawn from ``[seed, k]``); without a
        seed the first reset draws one from the OS. Returns the grasp-phase observation and an
        info dict with the scene's identity and counters.
        """
        options = {} if options is None else dict(options)
        unknown = set(options) - {"new_scene"}
        if unknown:
            raise ValueError(
                f"invalid argument `options`: unknown keys {sorted(unknown)}; known: ['new_scene']"
            )
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
                raise ValueError(f"invalid argument `seed`: expected a non-negative integer, got {seed!r}")
            self._seed = int(seed)
            self._next_draw = 0
            self._data = None
            self.scenes_used = 0
            self.skip_reasons = Counter()
        elif self._seed is None:
            self._seed = int(np.random.SeedSequence().entropy % (1 << 63))  # type: ignore[operator]
        new_scene = (
            self._data is None
            or self._episodes_on_scene >= self.config.episodes_per_scene
            or bool(options.get("new_scene", False))
        )
        skipped_now = 0
        if new_scene:
            skipped_now = self._next_scene()
        data = self.data
        self._episode = _Episode()
        info = {
            "env_seed": self._seed,
            "new_scene": new_scene,
            "scene_draw": data.draw,
            "scene_seed": data.scene_seed,
            "scenes_used": self.scenes_used,
            "episode_in_scene": self._episodes_on_scene,
            "pool_indices": data.pool_indices,
            "object_ids": tuple(m.object_id for m in data.scene.models),
            "resting_face": data.scene.resting_face,
            "n_grasps": len(data.candidates),
            "n_places": len(data.place_ids),
            "skipped_scenes": skipped_now,
            "skipped_scenes_total": self.skipped_scenes,
            "skip_reasons": dict(self.skip_reasons),
        }
        self._episodes_on_scene += 1
        return self._observation(), info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Grasp (phase 0) or place (phase 1) the action'th row of ``obs["action_vectors"]``."""
        episode = self._episode
        if episode is None or self._data is None:
            raise RuntimeError("TwoStepEnv.step: call reset() before step()")
        if episode.phase == PHASE_DONE:
            raise RuntimeError("TwoStepEnv.step: the episode has ended; call reset() to start another")
        if episode.phase == PHASE_GRASP:
            return self._grasp(_check_action(action, len(self._data.candidates), "grasp"))
        return self._place(_check_action(action, len(self._data.place_ids), "place"))

    def all_place_rewards(self) -> np.ndarray:
        """Hindsight labels (privileged; for training with ``place_labels="all"``): the reward every
        place of the 42-pose set would give the held grasp, ``(42,)`` float32, NaN for the slots
        whose hand hits the table in this scene. Only in the place phase; the episode is not
        changed (the oracles are geometric checks or simulate in a copy, and memoize, so the place
        then taken costs nothing more)."""
        episode = self._episode
        if episode is None or episode.phase != PHASE_PLACE or episode.grasp is None:
            raise RuntimeError("TwoStepEnv.all_place_rewards: only while an object is held (place phase)")
        return self._place_rewards(episode.grasp)

    def hindsight_grasp(self, index: int) -> np.ndarray | None:
        """Hindsight labels of candidate ``index`` of the current scene without playing it
        (privileged, for training): :meth:`all_place_rewards` had it been grasped, or None if the
        grasp fails. The running episode is not changed."""
        data = self.data
        index = _check_action(index, len(data.candidates), "grasp")
        out = data.grasp_oracle.outcome(data.candidates.poses[index], self.config.grasp_mode)
        if not out.success or out.T_hand_object is None or not np.isfinite(out.T_hand_object).all():
            return None
        return self._place_rewards(out)

    def _place_rewards(self, grasp: GraspOutcome) -> np.ndarray:
        data = self.data
        assert grasp.object_index is not None and grasp.T_hand_object is not None
        rewards = np.full(PLACE_SET_SIZE, np.nan, np.float32)
        for k, place_id in enumerate(data.place_ids):
            out = data.place_oracle.outcome(
                grasp.object_index, grasp.T_hand_object, data.place_poses[k], self.config.place_mode
            )
            rewards[int(place_id)] = out.reward
        return rewards

    # ------------------------------------------------------------------ internals
    def _next_scene(self) -> int:
        """Build the next usable scene; returns how many draws were skipped on the way."""
        assert self._seed is not None
        for skipped in range(self.config.max_scene_draws):
            draw = self._next_draw
            self._next_draw += 1
            data, reason = build_scene(self.config, self.pool, self._seed, draw)
            if data is not None:
                self._data = data
                self._episodes_on_scene = 0
                self.scenes_used += 1
                return skipped
            self.skip_reasons[reason] += 1
        raise RuntimeError(
            f"TwoStepEnv: {self.config.max_scene_draws} scene draws in a row were unusable "
            f"({dict(self.skip_reasons)}); check the pool and the candidate settings"
        )

    def _grasp(self, index: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        data, episode = self.data, self._episode
        assert episode is not None
        out = data.grasp_oracle.outcome(data.candidates.poses[index], self.config.grasp_mode)
        success = out.success
        discarded = False
        if success and (out.T_hand_object is None or not np.isfinite(out.T_hand_object).all()):
            # A simulator that returns a non-finite in-hand pose: flag and end, never place with it.
            success, discarded = False, True
        info: dict[str, Any] = {
            "action_kind": "grasp",
            "grasp_index": index,
            "grasp_success": success,
            "grasp_reason": "non-finite in-hand pose" if discarded else out.reason,
            "object_index": out.object_index,
            "object_id": None if out.object_index is None else data.scene.models[out.object_index].object_id,
            "discarded": discarded,
        }
        episode.grasp_index, episode.info = index, info
        if not success:
            episode.phase = PHASE_DONE
            info["is_success"] = False
            return self._observation(), 0.0, True, False, info
        episode.grasp, episode.phase = out, PHASE_PLACE
        return self._observation(), 0.0, False, False, info

    def _place(self, index: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        data, episode = self.data, self._episode
        assert episode is not None and episode.grasp is not None
        assert episode.grasp.object_index is not None and episode.grasp.T_hand_object is not None
        out = data.place_oracle.outcome(
            episode.grasp.object_index,
            episode.grasp.T_hand_object,
            data.place_poses[index],
            self.config.place_mode,
        )
        episode.place_id, episode.phase = int(data.place_ids[index]), PHASE_DONE
        info = {
            "action_kind": "place",
            "place_index": index,
            "place_id": episode.place_id,
            "place_success": out.success,
            "place_reason": out.reason,
            "tilt_deg": out.tilt_deg,
            "gap_m": out.gap_m,
            "collisions": out.collisions,
            "grasp_index": episode.grasp_index,
            "object_index": episode.grasp.object_index,
            "is_success": out.success,
        }
        return self._observation(), float(out.reward), True, False, info

    def _observation(self) -> dict[str, Any]:
        data, episode = self.data, self._episode
        assert episode is not None
        state = np.zeros(AFTERSTATE_DIM, np.float32)
        # Only a grasp that holds the object enters the state; a failed one leaves it empty.
        held = data.zero_image if episode.grasp is None else data.descriptors[episode.grasp_index]
        if episode.phase == PHASE_GRASP:
            images, vectors = data.descriptors, data.grasp_afterstates
        elif episode.phase == PHASE_PLACE:
            state[0] = 1.0
            images = np.broadcast_to(held, (len(data.place_ids), *held.shape))
            vectors = data.place_afterstates
        else:
            if episode.place_id is not None:
                state[1], state[2 + episode.place_id] = 1.0, 1.0
            images, vectors = data.descriptors[:0], data.grasp_afterstates[:0]
        return {
            "phase": episode.phase,
            "action_images": images,
            "action_vectors": vectors,
            "state_vector": readonly(state),
            "held_descriptor": held,
            "grasp_descriptors": data.descriptors,
            "grasp_poses": data.candidates.poses,
            "place_poses": data.place_poses,
            "place_ids": data.place_ids,
            "place_onehots": data.place_onehots,
            "cloud_points": _readonly_view(data.sensed.cloud.points),
            "cloud_normals": _readonly_view(data.sensed.cloud.normals),
        }
