"""Greedy evaluation of policies on the paper's scenarios, with the paper's statistics (DESIGN.md §7).

:func:`evaluate` runs one policy, :func:`evaluate_many` several on the same scenes; results carry
the success rate, its 95 % Wilson interval, a failure breakdown (:mod:`pydesc.evaluation.failures`)
and per-episode records, and write themselves as JSON or markdown.
"""

from pydesc.evaluation.failures import FAILURE_CATEGORIES, UPSIDE_DOWN_DEG, classify_episode
from pydesc.evaluation.harness import Comparison, episode_env_seed, evaluate, evaluate_many
from pydesc.evaluation.results import EpisodeRecord, EvaluationResult, comparison_markdown

__all__ = [
    "FAILURE_CATEGORIES",
    "UPSIDE_DOWN_DEG",
    "Comparison",
    "EpisodeRecord",
    "EvaluationResult",
    "classify_episode",
    "comparison_markdown",
    "episode_env_seed",
    "evaluate",
    "evaluate_many",
]
