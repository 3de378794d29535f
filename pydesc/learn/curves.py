"""Learning-curve pictures of a run's metrics (one PNG, rewritten after every round)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pydesc.files import save_figure

__all__ = ["plot_learning_curve"]


def plot_learning_curve(metrics: Sequence[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """Training-episode success and greedy-probe success per round, with ε on a second axis."""
    path = Path(path)
    rounds = [m["round"] for m in metrics]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(rounds, [m["train_success"] for m in metrics], "o-", label="training episodes (ε-greedy)")
    if any(m.get("probe_episodes") for m in metrics):
        ax.plot(rounds, [m["probe_success"] for m in metrics], "s-", label="greedy probe")
    if any(m.get("temporary_places_per_episode") for m in metrics):
        ax.plot(
            rounds,
            [m["temporary_places_per_episode"] / 10 for m in metrics],
            "^:",
            label="temporary places / episode ÷ 10",
        )
    ax.set_xlabel("round")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    eps = ax.twinx()
    eps.plot(rounds, [m["epsilon"] for m in metrics], "--", color="gray", label="ε")
    eps.set_ylabel("ε", color="gray")
    eps.set_ylim(-0.02, 1.02)
    lines = ax.get_legend_handles_labels()
    extra = eps.get_legend_handles_labels()
    ax.legend(lines[0] + extra[0], lines[1] + extra[1], loc="upper left", fontsize=8)
    ax.set_title(title or "learning curve")
    fig.tight_layout()
    return save_figure(fig, path)
