"""The smallest training budget the learning tests share: one scene of two episodes per round, a
one-episode probe, 30 candidate samples per bottle scene (seconds per round on the CI machine)."""

from __future__ import annotations

from typing import Any

from pydesc.learn.config import TrainConfig, preset

ONE_SCENE: dict[str, Any] = dict(
    scenes_per_round=1,
    episodes_per_scene=2,
    probe_episodes=1,
    env={"category": "bottle", "n_samples": 30},
)


def one_scene_config(**changes: Any) -> TrainConfig:
    """The ``tiny`` preset on the one-scene budget, with ``changes`` (rounds, sgd_steps, ...)."""
    return preset("tiny", **{**ONE_SCENE, **changes})
