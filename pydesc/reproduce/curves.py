"""Learning curves like the paper's left and centre plots: mean ± std over training seeds.

Each standard run named in ``runs`` (default: bottles and mugs trained in isolation) is trained
(or reused) once per seed; the greedy-probe success and the training-episode success of every
round are averaged over the seeds. Written to ``<out_dir>/``: ``learning_curves.png``,
``learning_curves.json`` (per seed and round) and ``learning_curves.csv`` (mean and std).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pydesc.files import save_figure
from pydesc.reproduce.cells import write_csv, write_json
from pydesc.reproduce.training import ensure_trained

__all__ = ["plot_curves", "reproduce_curves"]


def reproduce_curves(
    *,
    runs: Sequence[str] = ("bottle-isolation", "mug-isolation"),
    seeds: Sequence[int] = (0, 1, 2),
    preset_name: str = "laptop",
    runs_dir: str | Path = "runs/reproduce",
    out_dir: str | Path = "results/curves",
    progress: bool = True,
) -> dict[str, Any]:
    if not seeds:
        raise ValueError("invalid argument `seeds`: give at least one training seed")
    t0 = time.perf_counter()
    curves: dict[str, Any] = {}
    rows = []
    for name in runs:
        per_seed = {}
        seconds = []
        for seed in seeds:
            run = ensure_trained(name, preset_name, runs_dir, seed=seed, progress=progress)
            lines = (run.run_dir / "metrics.jsonl").read_text().splitlines()
            per_seed[seed] = [json.loads(line) for line in lines if line]
            seconds.append(run.train_seconds)
        n_rounds = min(len(m) for m in per_seed.values())
        probe = np.array([[m[r]["probe_success"] for r in range(n_rounds)] for m in per_seed.values()])
        train = np.array([[m[r]["train_success"] for r in range(n_rounds)] for m in per_seed.values()])
        eps = [per_seed[seeds[0]][r]["epsilon"] for r in range(n_rounds)]
        curves[name] = {
            "seeds": list(seeds),
            "train_seconds": seconds,
            "epsilon": eps,
            "probe_success": probe.tolist(),
            "train_success": train.tolist(),
        }
        for r in range(n_rounds):
            rows.append(
                {
                    "run": name,
                    "round": r,
                    "epsilon": eps[r],
                    "seeds": len(seeds),
                    "probe_mean": float(probe[:, r].mean()),
                    "probe_std": float(probe[:, r].std()),
                    "train_mean": float(train[:, r].mean()),
                    "train_std": float(train[:, r].std()),
                }
            )
    out = Path(out_dir)
    document = {"preset": preset_name, "wall_clock_seconds": time.perf_counter() - t0, "curves": curves}
    write_json(out / "learning_curves.json", document)
    write_csv(out / "learning_curves.csv", rows)
    plot_curves(document, out / "learning_curves.png")
    return document


def plot_curves(document: dict[str, Any], path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    names = list(document["curves"])
    fig, axes = plt.subplots(1, max(1, len(names)), figsize=(5.5 * max(1, len(names)), 3.8), squeeze=False)
    for ax, name in zip(axes[0], names):
        c = document["curves"][name]
        for key, label in (
            ("probe_success", "greedy probe"),
            ("train_success", "training episodes (ε-greedy)"),
        ):
            a = np.asarray(c[key], float)
            x = np.arange(a.shape[1])
            mean, std = a.mean(0), a.std(0)
            ax.plot(x, mean, "o-", ms=3, label=label)
            ax.fill_between(x, mean - std, mean + std, alpha=0.2)
        ax.plot(np.arange(len(c["epsilon"])), c["epsilon"], "--", color="gray", label="ε")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("round")
        ax.set_ylabel("success rate")
        ax.set_title(f"{name} ({len(c['seeds'])} seed{'s' if len(c['seeds']) > 1 else ''}, mean ± std)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, path)
