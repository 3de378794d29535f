"""Episode collection: one *unit* = one scene's episodes, reproducible from its seed alone.

A unit is what a rollout worker runs (:mod:`pydesc.learn.rollouts`): it builds (or reuses) the
environment, resets it with the unit's seed — so the scene, its cloud, candidates and every
outcome depend on that seed only — and runs ``episodes`` ε-greedy episodes with a fixed network
(two-step: on the same scene, as the paper reuses it 20 times; multi-step: a fresh scene per
episode). The ε-greedy draws come from ``numpy.random.default_rng(unit_seed)``. Torch runs with one
thread inside a unit, so whichever process runs it, and however many there are, the same unit gives
bit-identical episodes.

What comes back is compact: the descriptors of the grasps actually chosen (uint8, each once), and
per episode the chosen inputs ``(image keys, vector)`` with their rewards. The trainer turns
those into Sarsa transitions.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pydesc.envs import make
from pydesc.envs.multi_step import good_temporary_place
from pydesc.envs.two_step import PHASE_GRASP
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
from pydesc.learn.policy import QScorer, inference_copy, single_thread

__all__ = [
    "EpisodeRecord",
    "TerminalLabels",
    "UnitResult",
    "UnitSpec",
    "inference_copy",
    "run_unit",
    "single_thread",
]

ZERO_KEY = -1


@dataclass(frozen=True)
class UnitSpec:
    """Everything a worker needs for one unit (plain values: it is pickled to other processes)."""

    env_id: str
    env_json: str
    """The environment overrides as JSON (``TrainConfig.env`` + descriptor + pool, see ``env_kwargs``)."""
    unit_seed: int
    episodes: int
    epsilon: float
    weights_key: str = ""
    """Identifies the network version (the worker reloads its copy when this changes)."""
    all_places: bool = False
    """Two-step: also record the reward of every place for each held grasp (hindsight labels,
    ``TrainConfig.place_labels == "all"``). Multi-step: record the reward of every place that
    would end the episode (``TrainConfig.place_labels == "terminal"``)."""
    hindsight_grasps: int = 0
    """Two-step with ``all_places``: also label this many random candidates of the scene that no
    episode chose (:meth:`pydesc.envs.two_step.TwoStepEnv.hindsight_grasp`)."""
    temporary_labels: int = 0
    """Multi-step with ``all_places``: also label each good temporary place of a held grasp (not
    the one taken) with ``γ²·`` the best final-place reward of the grasp this unit's network
    ranks first among this many random candidates sensed where that place leaves the object
    (``TrainConfig.temporary_labels``; 0 = off, and off without a network)."""
    gamma: float = 1.0
    """The discount of those labels (``TrainConfig.gamma``)."""


@dataclass
class EpisodeRecord:
    """One episode: the chosen inputs and rewards, and what happened."""

    image_keys: list[tuple[int, ...]] = field(default_factory=list)
    vectors: list[NDArray[np.float32]] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    success: bool = False
    reason: str = ""
    discarded: bool = False
    temporary_places: int = 0
    object_ids: tuple[str, ...] = ()
    place_rewards: NDArray[np.float32] | None = None
    """With ``UnitSpec.all_places``: the reward of each of the 42 places for the held grasp (NaN =
    not available in this scene); None when no grasp was held."""
    terminal_places: list[TerminalLabels] = field(default_factory=list)
    """Multi-step with ``UnitSpec.all_places``: per held grasp, the places that would have ended
    the episode and their rewards (the place actually taken left out: it is a transition already)."""


@dataclass
class TerminalLabels:
    """Hindsight labels of one held grasp in the multi-step environment."""

    held_key: int
    """Image key of the held grasp's descriptor (the state image of the place phase)."""
    place_step: int
    """Index in the episode of the place actually taken from this state (its grasp is the step
    before)."""
    state_vector: NDArray[np.float32]
    action_vectors: NDArray[np.float32]
    """``(K, 51)``: the labelled place actions."""
    rewards: NDArray[np.float32]
    """``(K,)``: what each would have ended the episode with, or for a good temporary place
    labelled with ``UnitSpec.temporary_labels`` the discounted outcome of the lookahead after it."""
    temporary: NDArray[np.bool_] | None = None
    """``(K,)``: which of them are good temporary places valued that way (None: none are)."""


@dataclass
class UnitResult:
    spec: UnitSpec
    images: dict[int, NDArray[np.uint8]]
    episodes: list[EpisodeRecord]
    skipped_scenes: int = 0
    hindsight: list[tuple[int, NDArray[np.float32] | None]] = field(default_factory=list)
    """``(image key, place rewards or None for a failed grasp)`` of the unchosen candidates
    labelled in hindsight (``UnitSpec.hindsight_grasps``)."""


def env_kwargs(env_json: str) -> dict[str, Any]:
    """Environment overrides from :attr:`UnitSpec.env_json` (descriptor and pool rebuilt)."""
    from pydesc.geometry import DescriptorConfig

    data = json.loads(env_json)
    out = dict(data.get("env", {}))
    out["descriptor"] = DescriptorConfig(**data.get("descriptor", {}))
    if data.get("pool_seeds") is not None:
        out["pool"] = tuple(data["pool_seeds"])
    return out


_ENVS: dict[tuple[str, str, int], Any] = {}


def _env(spec: UnitSpec) -> Any:
    two_step = not spec.env_id.startswith("multi-step")
    key = (spec.env_id, spec.env_json, spec.episodes if two_step else 0)
    if key not in _ENVS:
        kwargs = env_kwargs(spec.env_json)
        if two_step:
            kwargs["episodes_per_scene"] = spec.episodes
        _ENVS.clear()  # one environment per worker is plenty; keep memory flat
        _ENVS[key] = make(spec.env_id, **kwargs)
    return _ENVS[key]


def _maybe_crash_for_test(spec: UnitSpec) -> None:
    """Fault injection for the worker-restart test: kill this process once for one unit."""
    target, marker = os.environ.get("PYDESC_TEST_CRASH_UNIT"), os.environ.get("PYDESC_TEST_CRASH_MARKER")
    if target and marker and int(target) == spec.unit_seed and not os.path.exists(marker):
        with open(marker, "w") as f:
            f.write(str(os.getpid()))
        os._exit(17)


def run_unit(spec: UnitSpec, net: TwoStepQNet | MultiStepQNet | None, in_worker: bool = False) -> UnitResult:
    """Run one unit with ``net`` (``None`` only when ``epsilon == 1``: every choice is random)."""
    if in_worker:
        _maybe_crash_for_test(spec)
    if net is None and spec.epsilon < 1.0:
        raise ValueError("run_unit: a network is needed unless epsilon == 1")
    env = _env(spec)
    multi = spec.env_id.startswith("multi-step")
    rng = np.random.default_rng(spec.unit_seed)
    scorer = None if net is None else QScorer(inference_copy(net))
    # Temporary-place labels draw their sensings and candidate subsets from their own stream, so
    # the episodes (every ε-draw, scene and outcome) are the same with or without them.
    label_rng = np.random.default_rng([spec.unit_seed, 1])
    labeller = None if scorer is None or not spec.temporary_labels else (scorer, label_rng)
    images: dict[int, NDArray[np.uint8]] = {}
    key_of: dict[tuple[int, int], int] = {}  # (candidate-set id, grasp index) → image key
    # Candidate-set ids must stay unique during the unit: keep every set we keyed alive.
    alive: list[Any] = []
    episodes: list[EpisodeRecord] = []
    skipped = 0
    with single_thread():
        for e in range(spec.episodes):
            obs, info = env.reset(seed=spec.unit_seed) if e == 0 else env.reset()
            skipped += int(info.get("skipped_scenes", 0))
            episodes.append(
                _episode(env, obs, info, spec, rng, scorer, multi, images, key_of, alive, labeller)
            )
        hindsight = [] if multi or not spec.all_places else _hindsight(env, spec, rng, images, key_of)
    return UnitResult(spec, images, episodes, skipped, hindsight)


def _hindsight(env, spec: UnitSpec, rng, images: dict, key_of: dict) -> list:
    """Hindsight labels of ``spec.hindsight_grasps`` random candidates no episode of the unit chose."""
    data = env.data
    cset = id(data.candidates.poses)
    unchosen = [i for i in range(len(data.candidates)) if (cset, i) not in key_of]
    if not unchosen or spec.hindsight_grasps == 0:
        return []
    picks = rng.choice(unchosen, size=min(spec.hindsight_grasps, len(unchosen)), replace=False)
    out = []
    for i in sorted(int(p) for p in picks):
        key = len(images)
        key_of[(cset, i)] = key
        images[key] = np.array(data.descriptors[i], dtype=np.uint8)
        out.append((key, env.hindsight_grasp(i)))
    return out


def _image_key(obs: dict[str, Any], index: int, images: dict, key_of: dict) -> int:
    """Key of candidate ``index``'s descriptor, stored once per (candidate set, index)."""
    cset = id(obs["grasp_poses"])
    k = key_of.get((cset, index))
    if k is None:
        k = len(images)
        key_of[(cset, index)] = k
        images[k] = np.array(obs["action_images"][index], dtype=np.uint8)
    return k


def _episode(env, obs, info, spec, rng, scorer, multi, images, key_of, alive, labeller) -> EpisodeRecord:  # noqa: PLR0913
    epsilon = spec.epsilon
    rec = EpisodeRecord(object_ids=tuple(info.get("object_ids", ())))
    held_key = ZERO_KEY
    terminal: tuple[int, dict[str, Any], NDArray[np.float32]] | None = None  # awaiting the place
    while True:
        n = len(obs["action_vectors"])
        if rng.random() < epsilon:
            a = int(rng.integers(n))
        else:
            assert scorer is not None
            a = int(np.argmax(scorer.q_values(obs)))
        grasp_phase = obs["phase"] == PHASE_GRASP
        vec = np.asarray(obs["action_vectors"][a], np.float32)
        if grasp_phase:
            alive.append(obs["grasp_poses"])
            key = _image_key(obs, a, images, key_of)
        if multi:
            action_key = key if grasp_phase else ZERO_KEY
            rec.image_keys.append((held_key, action_key))
            rec.vectors.append(np.concatenate([np.asarray(obs["state_vector"], np.float32), vec]))
        else:
            # Afterstate: the chosen grasp's descriptor, or the held one for a place.
            rec.image_keys.append((key if grasp_phase else held_key,))
            rec.vectors.append(vec)
        if terminal is not None:  # the place of this step is a transition already: not a label
            held, place_obs, rewards = terminal
            temporary = None
            if labeller is not None:
                rewards, temporary = _temporary_labels(env, rewards, a, spec, *labeller)
            rec.terminal_places.append(
                _terminal_labels(
                    held, place_obs, rewards, taken=a, step=len(rec.vectors) - 1, temporary=temporary
                )
            )
            terminal = None
        obs, reward, terminated, truncated, info = env.step(a)
        rec.rewards.append(float(reward))
        if grasp_phase and info.get("grasp_success"):
            held_key = key
            if spec.all_places and not multi and not terminated:
                rec.place_rewards = env.all_place_rewards()
            if spec.all_places and multi and not (terminated or truncated):
                terminal = (key, obs, env.terminal_place_rewards())
        rec.temporary_places += good_temporary_place(info)
        if terminated or truncated:
            rec.success = bool(info.get("is_success", False))
            rec.discarded = bool(info.get("discarded", False))
            rec.reason = _reason(info, truncated)
            return rec


def _terminal_labels(  # noqa: PLR0913
    held_key: int,
    obs: dict[str, Any],
    rewards: NDArray[np.float32],
    taken: int,
    step: int,
    temporary: NDArray[np.bool_] | None = None,
) -> TerminalLabels:
    keep = np.isfinite(rewards)
    keep[taken] = False
    return TerminalLabels(
        held_key,
        step,
        np.array(obs["state_vector"], np.float32),
        np.array(obs["action_vectors"][keep], np.float32),
        rewards[keep].astype(np.float32),
        None if temporary is None else temporary[keep],
    )


def _temporary_labels(  # noqa: PLR0913
    env, rewards: NDArray[np.float32], taken: int, spec: UnitSpec, scorer: QScorer, rng: np.random.Generator
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """``rewards`` (the terminal labels of the held grasp) with each good temporary place but the
    one taken labelled by a simulated lookahead — ``γ²·`` the best final-place reward of the grasp
    this unit's network ranks first among ``spec.temporary_labels`` random candidates sensed after
    that place (0 if it fails, or if the episode would end there) — and the mask of those places.
    The value is an outcome, not a Q: valuing them by ``γ·max Q`` of those candidates instead
    (commit 8e3d15a) fed the max's upward bias back through the temporary places' own labels
    (mean label 0.03 → 0.73 in four rounds, probe 0.55 → 0.00; BENCHMARKS.md)."""
    out = rewards.copy()
    temporary = np.zeros(len(rewards), bool)
    gamma2 = spec.gamma * spec.gamma
    for i in np.flatnonzero(np.isnan(rewards)):
        if i == taken:
            continue
        # Only the candidates ranked are described; places that share a resting pose share them
        # (the same arrays, so the scorer's feature cache, keyed by the image array, serves them).
        nxt = env.temporary_place_observation(int(i), rng, describe=spec.temporary_labels)
        temporary[i] = True
        if nxt is None:
            out[i] = 0.0
            continue
        best = int(nxt["candidate_indices"][int(np.argmax(scorer.q_values(nxt)))])
        out[i] = np.float32(gamma2 * env.best_final_reward_after_temporary(int(i), best))
    return out, temporary


def temporary_labels_describing_every_candidate(  # noqa: PLR0913
    env, rewards: NDArray[np.float32], taken: int, spec: UnitSpec, scorer: QScorer, rng: np.random.Generator
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Reference for :func:`_temporary_labels`: the labeller before it described only the ranked
    candidates (the first lookahead run, 2026-12-21, trained with it). It describes every candidate
    after each good temporary place, then draws the ``spec.temporary_labels`` to rank from the same
    stream; one drawn subset per sensing, so the scorer's feature cache serves the places that
    share it, as it did. Same labels and same grasps played (the differential test); kept as the
    baseline of ``benchmarks/lookahead_cost.py``."""
    out = rewards.copy()
    temporary = np.zeros(len(rewards), bool)
    gamma2 = spec.gamma * spec.gamma
    subsets: dict[int, tuple[Any, NDArray[np.intp], NDArray[Any], NDArray[Any]]] = {}
    for i in np.flatnonzero(np.isnan(rewards)):
        if i == taken:
            continue
        nxt = env.temporary_place_observation(int(i), rng)
        temporary[i] = True
        if nxt is None:
            out[i] = 0.0
            continue
        key = id(nxt["action_images"])
        if key not in subsets:
            n = len(nxt["action_vectors"])
            pick = np.sort(rng.choice(n, size=min(spec.temporary_labels, n), replace=False))
            # The sensed images are kept alive with their subset, so their ``id`` is not reused.
            images = np.ascontiguousarray(nxt["action_images"][pick])
            subsets[key] = (nxt["action_images"], pick, images, nxt["action_vectors"][pick])
        _, pick, images, vectors = subsets[key]
        # The candidates are shared by the places of one resting pose; the state is this place's.
        part = {**nxt, "action_images": images, "action_vectors": vectors}
        best = int(pick[int(np.argmax(scorer.q_values(part)))])
        out[i] = np.float32(gamma2 * env.best_final_reward_after_temporary(int(i), best))
    return out, temporary


def _reason(info: dict[str, Any], truncated: bool) -> str:
    if truncated:
        return "out of steps"
    if info.get("no_grasps"):
        return "no grasp found"
    if info.get("action_kind") == "grasp" and not info.get("grasp_success", False):
        return "grasp failed"
    return str(info.get("place_reason", "ok"))
