"""Descriptor-based MDP environments with a Gymnasium-style API (DESIGN.md §6, issue 4).

```python
from pydesc.envs import make

env = make("two-step-isolation", category="bottle")
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(0)   # grasp candidate 0
obs, reward, terminated, truncated, info = env.step(3)   # place 3 of the table-clearing set
```
"""

from pydesc.envs.config import PAPER_N_SAMPLES, SCENARIOS, TwoStepConfig
from pydesc.envs.scenes import PLACE_SET_SIZE, SceneData
from pydesc.envs.stats import wilson_interval
from pydesc.envs.two_step import (
    AFTERSTATE_DIM,
    ENV_IDS,
    PHASE_DONE,
    PHASE_GRASP,
    PHASE_PLACE,
    TwoStepEnv,
    make,
)

__all__ = [
    "AFTERSTATE_DIM",
    "ENV_IDS",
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
    "wilson_interval",
]
