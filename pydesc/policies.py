"""What every policy implements, so that one evaluation harness runs them all (DESIGN.md §7).

A policy picks one row of ``obs["action_vectors"]`` (an index into the phase's action set) from an
environment observation (:mod:`pydesc.envs.two_step`, :mod:`pydesc.envs.multi_step`). Learned
Q-policies (:class:`pydesc.learn.policy.QPolicy`), the random baseline and the shape-primitives
baseline all follow this protocol. Randomness comes only from the ``rng`` passed in, so an
evaluation with a fixed seed is reproducible whatever the policy.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy", "UniformRandomPolicy"]


@runtime_checkable
class Policy(Protocol):
    """``begin_episode`` is called after every ``env.reset``; ``act`` before every ``env.step``."""

    name: str

    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None: ...

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int: ...


class UniformRandomPolicy:
    """The paper's random baseline: a uniform grasp, then a uniform place (any phase: uniform)."""

    name = "random"

    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        pass

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        n = len(obs["action_vectors"])
        if n == 0:
            raise RuntimeError("UniformRandomPolicy.act: the observation has no actions (episode over?)")
        return int(rng.integers(n))
