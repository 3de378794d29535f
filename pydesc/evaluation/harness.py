"""Greedy evaluation of a policy on fresh scenes, as the paper reports it (DESIGN.md §7).

```python
from pydesc.baselines import ShapePrimitivesPolicy
from pydesc.evaluation import evaluate

result = evaluate(ShapePrimitivesPolicy(), "two-step-isolation", episodes=300, seed=0,
                  category="bottle", split="test", json_path="results/sp.json")
print(result.to_markdown())
```

**Same scenes for every policy.** Episode ``e`` resets the environment with a seed derived from
``(seed, e)`` (:func:`episode_env_seed`), so the scene (and in ``assume``/``static`` mode every
outcome) depends only on ``seed``, the environment config and ``e``, never on the policy or on
earlier episodes; the policy's randomness is ``numpy.random.default_rng([seed, e])``. Two-step
environments default to ``episodes_per_scene=1`` (a fresh scene per episode, as the paper's test
runs); with ``episodes_per_scene=k`` episodes ``e`` share scene ``e // k``.

**Skipped scenes.** A scene with no grasp candidate (or otherwise unusable) is redrawn by the
environment before the episode starts; the harness counts these draws by reason
(:attr:`EvaluationResult.skipped_scenes`) apart from the success rate, as the paper does.

**Crash safety.** With ``json_path``, the result is written atomically (temporary file +
``os.replace``) at the end, and also when the policy, the environment or a Ctrl-C interrupts the
run: the partial result (``complete = false``, the error text) keeps every finished episode; the
exception is then re-raised.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from pydesc.envs import ENV_IDS, MULTI_STEP_ENV_IDS, MultiStepEnv, TwoStepEnv, make
from pydesc.evaluation.failures import classify_episode
from pydesc.evaluation.results import EpisodeRecord, EvaluationResult, comparison_markdown
from pydesc.policies import Policy
from pydesc.sim.physics import SimulationError

__all__ = ["Comparison", "episode_env_seed", "evaluate", "evaluate_many"]

_STEP_CAP = 64
"""Steps after which an episode is stopped: far above either environment's own cap (2 and 10),
so reaching it means the environment failed to end the episode."""


def episode_env_seed(seed: int, scene: int) -> int:
    """The ``env.reset`` seed of scene ``scene`` of an evaluation with ``seed``: a 63-bit hash of
    the pair, so that evaluations with different seeds do not share scenes."""
    state = np.random.SeedSequence([int(seed), int(scene), 0x5EED]).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def _check_count(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < minimum:
        raise ValueError(f"invalid argument `{name}`: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def _env_id_of(env: TwoStepEnv | MultiStepEnv) -> str:
    if isinstance(env, MultiStepEnv):
        return MULTI_STEP_ENV_IDS[0]
    return f"two-step-{env.config.scenario}"


def _open_env(
    env_id: str | TwoStepEnv | MultiStepEnv, overrides: dict[str, Any]
) -> tuple[str, TwoStepEnv | MultiStepEnv]:
    """The environment to run and its id: ``env_id`` made with ``overrides`` (two-step: one episode
    per scene unless overridden), or an environment instance passed in (then no overrides)."""
    if isinstance(env_id, TwoStepEnv | MultiStepEnv):
        if overrides:
            raise ValueError(
                f"invalid argument `env_overrides`: {sorted(overrides)} given with an environment instance"
            )
        return _env_id_of(env_id), env_id
    if not isinstance(env_id, str):
        raise ValueError(f"invalid argument `env_id`: expected a name or an environment, got {env_id!r}")
    if env_id in ENV_IDS:
        overrides = {"episodes_per_scene": 1, **overrides}
    return env_id, make(env_id, **overrides)


def _check_supported(policy: Policy, env_id: str) -> None:
    """A policy may list the environments it runs in (``env_ids``); fail before any scene is built."""
    supported = getattr(policy, "env_ids", None)
    if supported is not None and env_id not in supported:
        raise ValueError(
            f"invalid argument `env_id`: policy {policy.name!r} runs in {list(supported)}, not {env_id!r}"
        )


def _reset(
    env: TwoStepEnv | MultiStepEnv, seed: int, scene: int, fresh: bool
) -> tuple[dict[str, Any], dict[str, Any], Counter[str]]:
    """Reset onto scene ``scene``: built afresh (``fresh``) or the environment's current one.
    Returns the observation, the info and the scene draws skipped on the way, by reason."""
    if fresh:
        obs, info = env.reset(seed=episode_env_seed(seed, scene))
        # A seeded reset restarts the environment's skip counter: what it holds now is this reset's.
        return obs, info, Counter(env.skip_reasons)
    obs, info = env.reset()
    if info.get("new_scene", True):
        raise RuntimeError("evaluate: the environment built a new scene where one was to be reused")
    return obs, info, Counter()


def _scene_of(env: TwoStepEnv | MultiStepEnv, episode: int) -> tuple[int, bool]:
    """Scene index of ``episode`` and whether it starts that scene (two-step: ``episodes_per_scene``
    episodes share one; multi-step: a scene per episode)."""
    per_scene = env.config.episodes_per_scene if isinstance(env, TwoStepEnv) else 1
    scene, within = divmod(episode, per_scene)
    return scene, within == 0


def _run_episode(
    policy: Policy, env: TwoStepEnv | MultiStepEnv, seed: int, episode: int, scene: int, fresh: bool
) -> tuple[EpisodeRecord, Counter[str]]:
    """Play one greedy episode on scene ``scene``; returns its record and the scenes skipped before it."""
    start = time.perf_counter()
    obs, info, skipped = _reset(env, seed, scene, fresh)
    rng = np.random.default_rng([seed, episode])
    policy.begin_episode(obs, info)
    actions: list[int] = []
    steps: list[dict[str, Any]] = []
    reward, truncated, sim_error = 0.0, False, False
    for _ in range(_STEP_CAP):
        action = policy.act(obs, rng)
        try:
            obs, r, terminated, truncated, step_info = env.step(action)
        except SimulationError:
            sim_error = True  # the simulator's failure, not the policy's: a failed episode
            break
        actions.append(int(action))
        steps.append(step_info)
        reward += float(r)
        if terminated or truncated:
            break
    else:
        raise RuntimeError(f"evaluate: episode {episode} did not end within {_STEP_CAP} steps")
    outcome = classify_episode(steps, truncated, sim_error)
    record = EpisodeRecord.from_episode(
        episode, info, actions, steps, reward, outcome, time.perf_counter() - start
    )
    return record, skipped


def _save_partial(
    results: Sequence[EvaluationResult], paths: Sequence[Path | None], error: BaseException
) -> None:
    """Record ``error`` in each result and write those that have a path (partial results)."""
    for result, path in zip(results, paths):
        result.error = f"{type(error).__name__}: {error}"
        if path is not None:
            result.to_json(path)


def _finish(results: Sequence[EvaluationResult], paths: Sequence[Path | None]) -> None:
    for result, path in zip(results, paths):
        result.complete = True
        if path is not None:
            result.to_json(path)


def evaluate(
    policy: Policy,
    env_id: str | TwoStepEnv | MultiStepEnv,
    *,
    episodes: int = 300,
    seed: int = 0,
    json_path: str | Path | None = None,
    progress: bool = True,
    **env_overrides: Any,
) -> EvaluationResult:
    """Run ``episodes`` greedy episodes of ``policy`` in ``env_id`` and report them.

    ``env_id`` is an environment name (``"two-step-isolation"``, ``"two-step-clutter"``,
    ``"multi-step-isolation"``, made with ``env_overrides``: config fields such as
    ``category="mug", split="test"``) or an environment instance (for privileged scripted policies
    that must read it; no overrides then; its ``episodes_per_scene`` is honoured). ``json_path``:
    where the result goes (also when interrupted; see the module docstring). ``progress``: show a
    tqdm bar.
    """
    episodes = _check_count(episodes, "episodes", 1)
    seed = _check_count(seed, "seed", 0)
    _check_policy(policy)
    name, env = _open_env(env_id, dict(env_overrides))
    _check_supported(policy, name)
    result = EvaluationResult.start(policy.name, name, env_overrides, seed, episodes)
    path = None if json_path is None else Path(json_path)
    bar = tqdm(total=episodes, desc=f"{policy.name} @ {name}", disable=not progress, leave=False)
    try:
        for e in range(episodes):
            result.add(*_run_episode(policy, env, seed, e, *_scene_of(env, e)))
            bar.update(1)
            bar.set_postfix(rate=f"{result.rate:.2f}")
    except BaseException as error:  # KeyboardInterrupt too: keep what was evaluated
        _save_partial([result], [path], error)
        raise
    finally:
        bar.close()
    _finish([result], [path])
    return result


def _check_policy(policy: Any) -> None:
    if not isinstance(policy, Policy):
        raise ValueError(f"invalid argument `policy`: {type(policy).__name__} lacks name/begin_episode/act")


@dataclass
class Comparison:
    """Several policies evaluated on the same scenes (:func:`evaluate_many`)."""

    env_id: str
    results: list[EvaluationResult]

    def to_markdown(self) -> str:
        """One table, a row per policy (:func:`pydesc.evaluation.results.comparison_markdown`)."""
        return comparison_markdown(self.results)


def evaluate_many(
    policies: Sequence[Policy],
    env_id: str,
    *,
    episodes: int = 300,
    seed: int = 0,
    json_dir: str | Path | None = None,
    progress: bool = True,
    **env_overrides: Any,
) -> Comparison:
    """:func:`evaluate` each policy with the same ``seed``, so all see the same scenes; with
    ``json_dir``, each result goes to ``<json_dir>/<policy name>.json``.

    In the two-step environments (one episode per scene) each scene is built once and played by
    every policy in turn: the same records as separate :func:`evaluate` calls, at one scene build
    per episode instead of one per policy and episode.
    """
    if not policies:
        raise ValueError("invalid argument `policies`: no policy given")
    for policy in policies:
        _check_policy(policy)
    names = [p.name for p in policies]
    if len(set(names)) != len(names):
        raise ValueError(f"invalid argument `policies`: names must be distinct, got {names}")
    paths = [None if json_dir is None else Path(json_dir) / f"{name}.json" for name in names]
    if env_id not in ENV_IDS or "episodes_per_scene" in env_overrides:
        results = [
            evaluate(
                p, env_id, episodes=episodes, seed=seed, json_path=path, progress=progress, **env_overrides
            )
            for p, path in zip(policies, paths)
        ]
        return Comparison(env_id, results)
    return Comparison(
        env_id, _evaluate_shared(policies, env_id, episodes, seed, paths, progress, env_overrides)
    )


def _evaluate_shared(
    policies: Sequence[Policy],
    env_id: str,
    episodes: int,
    seed: int,
    paths: list[Path | None],
    progress: bool,
    overrides: dict[str, Any],
) -> list[EvaluationResult]:
    """Every policy on each two-step scene in turn (see :func:`evaluate_many`)."""
    episodes = _check_count(episodes, "episodes", 1)
    seed = _check_count(seed, "seed", 0)
    for policy in policies:
        _check_supported(policy, env_id)
    # One scene serves one episode of each policy; the first policy's reset builds it.
    env = make(env_id, **{**overrides, "episodes_per_scene": len(policies)})
    results = [EvaluationResult.start(p.name, env_id, overrides, seed, episodes) for p in policies]
    bar = tqdm(total=episodes, desc=f"{len(policies)} policies @ {env_id}", disable=not progress, leave=False)
    try:
        for e in range(episodes):
            skipped: Counter[str] = Counter()
            for i, policy in enumerate(policies):
                record, skipped_now = _run_episode(policy, env, seed, e, e, fresh=i == 0)
                skipped = skipped_now if i == 0 else skipped  # the draws skipped before this scene
                results[i].add(record, skipped)
            bar.update(1)
    except BaseException as error:  # KeyboardInterrupt too: keep what was evaluated
        _save_partial(results, paths, error)
        raise
    finally:
        bar.close()
    _finish(results, paths)
    return results
