"""The paper's two baselines (DESIGN.md §7): uniform random actions, and shape primitives (a
cylinder fitted to the sensed cloud decides the grasp and the place).

``make_baseline("random" | "shape-primitives", env_id)`` builds either, configured for ``env_id``.
"""

from typing import Any

from pydesc.baselines.primitives import (
    CylinderFit,
    fewer_points_end,
    fit_cylinder,
    kmeans,
    most_isolated_cluster,
)
from pydesc.baselines.shape_primitives import SHAPE_PRIMITIVES_ENV_IDS, ShapePrimitivesPolicy
from pydesc.policies import Policy, UniformRandomPolicy

RandomPolicy = UniformRandomPolicy
"""The random baseline (re-exported from :mod:`pydesc.policies`): runs in every environment."""

BASELINES = ("random", "shape-primitives")


def make_baseline(name: str, env_id: str, **kwargs: Any) -> Policy:
    """Baseline ``name`` configured for ``env_id`` (shape primitives: k-means k from the scenario;
    ``ValueError`` outside the two-step environments)."""
    if name == "random":
        return UniformRandomPolicy()
    if name == "shape-primitives":
        return ShapePrimitivesPolicy.for_env(env_id, **kwargs)
    raise ValueError(f"invalid argument `name`: unknown baseline {name!r}; expected one of {BASELINES}")


__all__ = [
    "BASELINES",
    "SHAPE_PRIMITIVES_ENV_IDS",
    "CylinderFit",
    "RandomPolicy",
    "ShapePrimitivesPolicy",
    "UniformRandomPolicy",
    "fewer_points_end",
    "fit_cylinder",
    "kmeans",
    "make_baseline",
    "most_isolated_cluster",
]
