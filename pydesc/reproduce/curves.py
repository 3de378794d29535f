"""Learning curves like the paper's left and centre plots: mean ± std over training seeds.

Each standard run named in ``runs`` (default: bottles and mugs trained in isolation) is trained
(or reused) once per seed; the greedy-probe success and the training-episode success of every
round are averaged over the seeds. Written to ``<out_dir>/``: ``learning_curves.png`` (one row
of panels per object category, like the paper's bottle and mug plots), ``learning_curves.md``
(one line per run), ``learning_curves.json`` (per seed and round) and ``learning_curves.csv``
(mean and std per round). ``keep_curves=True`` keeps the curves of runs not named now from the
existing ``learning_curves.json``, and of the seeds of a named run whose run folder is gone (a
machine replaced since, say; a seed whose folder is there is read, or resumed, from it): runs and
seeds trained at different times, on different machines, end up in one figure, and the markdown
names what was carried over.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pydesc.files import save_figure, write_text_atomic
from pydesc.learn.runs import read_metrics
from pydesc.machine import machines_of
from pydesc.reproduce.cells import read_earlier, write_csv, write_json
from pydesc.reproduce.paper import TABLE1_ROWS
from pydesc.reproduce.training import ensure_trained, run_started

__all__ = ["curves_markdown", "plot_curves", "reproduce_curves"]


def reproduce_curves(
    *,
    runs: Sequence[str] = ("bottle-isolation", "mug-isolation"),
    seeds: Sequence[int] = (0, 1, 2),
    preset_name: str = "laptop",
    runs_dir: str | Path = "runs/reproduce",
    out_dir: str | Path = "results/curves",
    progress: bool = True,
    keep_curves: bool = False,
) -> dict[str, Any]:
    if not seeds:
        raise ValueError("invalid argument `seeds`: give at least one training seed")
    out = Path(out_dir)
    # Read (and validate) the earlier file before training anything, so a mismatch fails fast.
    earlier = (
        read_earlier(out / "learning_curves.json", {"preset": preset_name}, "keep_curves")
        if keep_curves
        else {}
    )
    t0 = time.perf_counter()
    curves: dict[str, Any] = {}
    carried_seeds: dict[str, list[int]] = {}
    for name in runs:
        earlier_curve = earlier.get("curves", {}).get(name)
        records = []
        for seed in seeds:
            record = _earlier_seed(earlier_curve, seed)
            # A seed whose folder is there is read (or resumed) from it, never shadowed by the file.
            if record is None or run_started(name, preset_name, runs_dir, seed=seed):
                record = _trained_seed(name, preset_name, runs_dir, seed, progress)
            else:
                carried_seeds.setdefault(name, []).append(seed)
            records.append(record)
        n_rounds = min(len(r["probe_success"]) for r in records)
        epsilon = records[0]["epsilon"][:n_rounds]
        for seed, r in zip(seeds, records):
            if r["epsilon"][:n_rounds] != epsilon:
                raise ValueError(
                    f"{name} seed {seed}: its exploration schedule differs from seed {seeds[0]}'s "
                    "(trained with another config?); the seeds cannot be averaged"
                )
        curves[name] = {
            "seeds": list(seeds),
            "train_seconds": [r["train_seconds"] for r in records],
            "trained_on": [r["trained_on"] for r in records],
            "epsilon": epsilon,
            "probe_success": [r["probe_success"][:n_rounds] for r in records],
            "train_success": [r["train_success"][:n_rounds] for r in records],
        }
    kept = {k: v for k, v in earlier.get("curves", {}).items() if k not in curves}
    document = {
        "preset": preset_name,
        "wall_clock_seconds": time.perf_counter() - t0,
        "curves": dict(sorted((kept | curves).items(), key=lambda item: _run_order(item[0]))),
        "carried_over": sorted(kept),
        "carried_seeds": carried_seeds,
    }
    write_json(out / "learning_curves.json", document)
    write_csv(out / "learning_curves.csv", _round_rows(document))
    write_text_atomic(out / "learning_curves.md", curves_markdown(document) + "\n")
    plot_curves(document, out / "learning_curves.png")
    return document


def _trained_seed(
    name: str, preset_name: str, runs_dir: str | Path, seed: int, progress: bool
) -> dict[str, Any]:
    """One seed's curve from its run folder, trained (or resumed) first if it is not finished."""
    run = ensure_trained(name, preset_name, runs_dir, seed=seed, progress=progress)
    metrics = read_metrics(run.run_dir)
    return {
        "train_seconds": run.train_seconds,
        "trained_on": machines_of(metrics),
        "epsilon": [m["epsilon"] for m in metrics],
        "probe_success": [m["probe_success"] for m in metrics],
        "train_success": [m["train_success"] for m in metrics],
    }


def _earlier_seed(earlier_curve: dict[str, Any] | None, seed: int) -> dict[str, Any] | None:
    """Seed ``seed``'s curve in an earlier call's record of a run, or None if it has none. Files
    written before machines were recorded per seed give it ``trained_on`` = [] (unknown)."""
    if earlier_curve is None or seed not in earlier_curve["seeds"]:
        return None
    i = earlier_curve["seeds"].index(seed)
    trained_on = earlier_curve.get("trained_on")
    return {
        "train_seconds": earlier_curve["train_seconds"][i],
        "trained_on": trained_on[i] if trained_on else [],
        "epsilon": earlier_curve["epsilon"],
        "probe_success": earlier_curve["probe_success"][i],
        "train_success": earlier_curve["train_success"][i],
    }


def _round_rows(document: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for name, c in document["curves"].items():
        probe = np.asarray(c["probe_success"], float)
        train = np.asarray(c["train_success"], float)
        for r, eps in enumerate(c["epsilon"]):
            rows.append(
                {
                    "run": name,
                    "round": r,
                    "epsilon": eps,
                    "seeds": len(c["seeds"]),
                    "probe_mean": float(probe[:, r].mean()),
                    "probe_std": float(probe[:, r].std()),
                    "train_mean": float(train[:, r].mean()),
                    "train_std": float(train[:, r].std()),
                }
            )
    return rows


def curves_markdown(document: dict[str, Any]) -> str:
    """One line per run: seeds, rounds, training minutes, best and last greedy probe (mean ± std)."""
    lines = [
        f"Learning curves, preset `{document['preset']}`: greedy probe success per round "
        "(mean ± std over the seeds).",
        "",
        "| run | seeds | rounds | training (min, per seed) | best probe (first round with it) | last probe "
        "| last ε-greedy training success |",
        "|---|---|---|---|---|---|---|",
    ]
    # Per-seed minutes, not a mean: seeds trained on machines of different speed (or beside other
    # jobs) do not average into a meaningful time, so the machines are named where they differ.
    for name, c in document["curves"].items():
        probe = np.asarray(c["probe_success"], float)
        train = np.asarray(c["train_success"], float)
        mean, std = probe.mean(0), probe.std(0)
        best = int(mean.argmax())
        lines.append(
            f"| {name} | {', '.join(map(str, c['seeds']))} | {probe.shape[1]} | "
            f"{', '.join(f'{t / 60:.1f}' for t in c['train_seconds'])} | "
            f"{mean[best]:.2f} ± {std[best]:.2f} (round {best}) | "
            f"{mean[-1]:.2f} ± {std[-1]:.2f} | {train.mean(0)[-1]:.2f} |"
        )
    mixed = _mixed_machines(document)
    if mixed:
        lines += ["", "Seeds of one run trained on different machines: " + "; ".join(mixed) + "."]
    carried = list(document.get("carried_over", [])) + [
        f"{name} seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}"
        for name, seeds in document.get("carried_seeds", {}).items()
    ]
    if carried:
        lines += ["", "Carried over from an earlier call: " + ", ".join(carried) + "."]
    return "\n".join(lines)


def _mixed_machines(document: dict[str, Any]) -> list[str]:
    """For each run whose seeds were not all trained on one machine: which seed ran where."""
    mixed = []
    for name, c in document["curves"].items():
        # .get: a run kept from a document written before machines were recorded has no trained_on.
        machines = [" + ".join(m) if m else "unknown machine" for m in c.get("trained_on", [])]
        if len(set(machines)) > 1:
            mixed.append(f"{name} " + ", ".join(f"seed {s} on {m}" for s, m in zip(c["seeds"], machines)))
    return mixed


def _category(name: str) -> str:
    return name.split("-", 1)[0]


def _run_order(name: str) -> tuple[str, int, str]:
    """Runs by category, then in Table 1's row order (isolation, clutter, isolation-lv, …), then
    any other run name (``mug-regrasp``, ``mug-isolation-unknown``) alphabetically."""
    category, _, row = name.partition("-")
    return (category, TABLE1_ROWS.index(row) if row in TABLE1_ROWS else len(TABLE1_ROWS), row)


def plot_curves(document: dict[str, Any], path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    names = list(document["curves"])
    # One row per category (bottles, mugs, ...) in order of first appearance.
    categories = list(dict.fromkeys(_category(n) for n in names)) or [""]
    grid = [[n for n in names if _category(n) == c] for c in categories]
    n_cols = max(1, *(len(g) for g in grid))
    fig, axes = plt.subplots(len(grid), n_cols, figsize=(5.0 * n_cols, 3.6 * len(grid)), squeeze=False)
    for row, row_names in enumerate(grid):
        for col in range(n_cols):
            ax = axes[row][col]
            if col >= len(row_names):
                ax.set_axis_off()
                continue
            name = row_names[col]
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
            n = len(c["seeds"])
            ax.set_title(f"{name} ({n} seed{'s' if n > 1 else ''}, mean ± std)", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, path)
