"""Descriptor-based MDP environments with a Gymnasium-style API (DESIGN.md §6, issue 4).

```python
from pydesc.envs import make

env = make("two-step-isolation", category="bottle")      # or "two-step-clutter", "multi-step-isolation"
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(0)   # grasp candidate 0
obs, reward, terminated, truncated, info = env.step(3)   # place 3 of the table-clearing set
```
"""

from typing import Any

from pydesc.envs.config import PAPER_N_SAMPLES, SCENARIOS, TwoStepConfig
from pydesc.envs.multi_step import MULTI_STEP_ENV_IDS, MultiStepConfig, MultiStepEnv, make_multi_step
from pydesc.envs.scenes import PLACE_SET_SIZE, SceneData
from pydesc.envs.stats import wilson_interval
from pydesc.envs.two_step import (
    AFTERSTATE_DIM,
    ENV_IDS,
    PHASE_DONE,
    PHASE_GRASP,
    PHASE_PLACE,
    TwoStepEnv,
)
from pydesc.envs.two_step import make as make_two_step


def make(env_id: str, **overrides: Any) -> TwoStepEnv | MultiStepEnv:
    """The environment ``env_id``: ``"two-step-isolation"``, ``"two-step-clutter"`` or
    ``"multi-step-isolation"``; ``overrides`` are fields of its config dataclass."""
    if env_id in MULTI_STEP_ENV_IDS:
        return make_multi_step(env_id, **overrides)
    if env_id in ENV_IDS:
        return make_two_step(env_id, **overrides)
    known = list(ENV_IDS) + list(MULTI_STEP_ENV_IDS)
    raise ValueError(f"invalid argument `env_id`: unknown environment {env_id!r}; expected one of {known}")


__all__ = [
    "AFTERSTATE_DIM",
    "ENV_IDS",
    "MULTI_STEP_ENV_IDS",
    "MultiStepConfig",
    "MultiStepEnv",
    "PAPER_N_SAMPLES",
    "PHASE_DONE",
    "PHASE_GRASP",
    "PHASE_PLACE",
    "PLACE_SET_SIZE",
    "SCENARIOS",
    "SceneData",
    "TwoStepConfig",
    "TwoStepEnv",
    "make",
    "make_multi_step",
    "make_two_step",
    "wilson_interval",
]
