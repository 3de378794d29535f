"""Table 1 of the paper: trained policies and baselines, each tested in isolation and in clutter.

For each category, the four trained rows (trained in isolation / in clutter, standard or large
(LV) descriptor volume; :mod:`pydesc.reproduce.training`) and the shape-primitives and random
baselines are evaluated greedily on ``episodes`` scenes of the test objects in each test scenario.
Rows that share a descriptor volume play the very same scenes (one scene build serves them all);
the LV rows play scenes with the same seeds. ``place_mode`` picks the table: ``static`` (the
paper's checks) or ``physics`` (ours: the released object must settle upright). The trained
policies are the same in both tables (trained with ``train_place_mode``, static by default), so
the physics table says how the paper's criterion transfers to a physically simulated release.

Written to ``<out_dir>/<place_mode>/``: ``table1.md`` (ours with interval beside the paper),
``table1.csv`` (a row per cell), ``table1.json`` (cells, runs, wall-clock), ``table1.png`` and
the per-episode JSON of every cell under ``episodes/`` (re-used when the table is re-run).
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydesc.files import save_figure, write_text_atomic
from pydesc.machine import describe_machine
from pydesc.reproduce.cells import (
    Cell,
    evaluate_cells,
    read_earlier,
    shown_path,
    write_csv,
    write_json,
)
from pydesc.reproduce.paper import PAPER_TABLE1, TABLE1_ROWS, TEST_SCENARIOS
from pydesc.reproduce.training import TrainedRun, ensure_trained, find_trained

__all__ = ["TRAINED_ROWS", "reproduce_table1"]

TRAINED_ROWS = ("isolation", "clutter", "isolation-lv", "clutter-lv")

_TABLE_ORDER = {
    key: i
    for i, key in enumerate((c, r, t) for c in PAPER_TABLE1 for r in TABLE1_ROWS for t in TEST_SCENARIOS)
}
"""Position of each (category, row, test scenario) cell in the table: the one order of every
writer, whether a cell was evaluated now or carried over with ``keep_cells``."""


def _check(rows: Sequence[str], categories: Sequence[str], place_mode: str) -> None:
    bad_rows = [r for r in rows if r not in TABLE1_ROWS]
    if bad_rows:
        raise ValueError(
            f"invalid argument `rows`: unknown rows {bad_rows}; expected some of {list(TABLE1_ROWS)}"
        )
    bad = [c for c in categories if c not in PAPER_TABLE1]
    if bad:
        raise ValueError(
            f"invalid argument `categories`: unknown {bad}; expected some of {list(PAPER_TABLE1)}"
        )
    if place_mode not in ("static", "physics"):
        raise ValueError(f"invalid argument `place_mode`: {place_mode!r}; want static or physics")


@dataclass(frozen=True)
class _Group:
    """Policies that play the same scenes: one category, test scenario and descriptor volume.
    Plain values only, so a group can be evaluated in another process."""

    category: str
    test: str
    volume: str
    rows: tuple[str, ...]
    weights: tuple[str | None, ...]
    """Weights file per row (None for the baselines)."""


def _groups(categories: Sequence[str], rows: Sequence[str], runs: dict[str, TrainedRun]) -> list[_Group]:
    groups = []
    for category in categories:
        for test in TEST_SCENARIOS:
            for volume in ("standard", "large"):
                members = [
                    r
                    for r in rows
                    if ("large" if r.endswith("-lv") else "standard") == volume
                    and (r not in TRAINED_ROWS or f"{category}-{r}" in runs)
                ]
                if members:
                    weights = tuple(
                        str(runs[f"{category}-{r}"].weights) if r in TRAINED_ROWS else None for r in members
                    )
                    groups.append(_Group(category, test, volume, tuple(members), weights))
    return groups


def _policy(row: str, test: str, weights: str | None):
    from pydesc.baselines.shape_primitives import ShapePrimitivesPolicy
    from pydesc.learn.policy import QPolicy
    from pydesc.policies import UniformRandomPolicy

    if row == "shape-primitives":
        return ShapePrimitivesPolicy.for_env(f"two-step-{test}")
    if row == "random":
        return UniformRandomPolicy()
    assert weights is not None
    return QPolicy.from_weights(weights, _policy_name(row))


def _evaluate_group(
    group: _Group, out: Path, episodes: int, seed: int, place_mode: str, progress: bool
) -> dict[str, Cell]:
    from pydesc.geometry import DescriptorConfig

    return evaluate_cells(
        [_policy(r, group.test, w) for r, w in zip(group.rows, group.weights)],
        f"two-step-{group.test}",
        episodes_folder(out, group.category, group.test, group.volume),
        episodes=episodes,
        seed=seed,
        progress=progress,
        category=group.category,
        split="test",
        place_mode=place_mode,
        descriptor=DescriptorConfig(volume=group.volume),  # type: ignore[arg-type]
    )


def episodes_folder(out: Path, category: str, test: str, volume: str) -> Path:
    """Where a table in ``out`` (``results/table1/<place mode>``) keeps the per-episode records of
    its cells for ``category`` tested in ``test`` with the ``volume`` descriptor (one file per
    policy, ``<policy name>.json``; trained rows are ``trained-<row>``)."""
    return out / "episodes" / f"{category}-{test}-{volume}"


def _policy_name(row: str) -> str:
    return row if row in ("shape-primitives", "random") else f"trained-{row}"


def reproduce_table1(
    *,
    categories: Sequence[str] = ("bottle", "mug"),
    rows: Sequence[str] = TABLE1_ROWS,
    place_mode: str = "static",
    train_place_mode: str = "static",
    preset_name: str = "laptop",
    episodes: int = 300,
    seed: int = 0,
    train_seed: int = 0,
    runs_dir: str | Path = "runs/reproduce",
    out_dir: str | Path = "results/table1",
    progress: bool = True,
    jobs: int = 1,
    train: bool = True,
    keep_cells: bool = False,
) -> dict[str, Any]:
    """Train what is missing, evaluate every cell, write the table (see the module docstring).

    ``jobs`` > 1 evaluates that many groups of cells at once in spawned processes (each runs on
    one thread; training always runs alone first). ``train=False`` trains nothing: rows whose
    runs are not finished in ``runs_dir`` are left out ("not run" in the table). ``keep_cells=True``
    keeps, from the ``table1.json`` already in ``out_dir``, the cells this call does not produce
    (same preset, episodes and seeds, else ``ValueError``): a row trained on another day (whose
    run folder is gone) stays in the table beside the rows added now, and the document lists
    the cells carried over. Returns the JSON document written to ``table1.json``."""
    _check(rows, categories, place_mode)
    out = Path(out_dir) / place_mode
    t_start = time.perf_counter()
    runs: dict[str, TrainedRun] = {}
    for category in categories:
        for row in rows:
            if row in TRAINED_ROWS:
                name = f"{category}-{row}"
                changes: dict[str, Any] = {
                    "seed": train_seed,
                    "env": {} if train_place_mode == "static" else {"place_mode": train_place_mode},
                }
                if train:
                    runs[name] = ensure_trained(name, preset_name, runs_dir, progress=progress, **changes)
                else:
                    run = find_trained(name, preset_name, runs_dir, **changes)
                    if run is not None:
                        runs[name] = run
    groups = _groups(categories, rows, runs)
    if jobs > 1 and len(groups) > 1:
        # Evaluation runs one thread per process (QPolicy): processes are how it uses more cores.
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(jobs, len(groups)), mp_context=ctx) as pool:
            futures = [
                pool.submit(_evaluate_group, g, out, episodes, seed, place_mode, False) for g in groups
            ]
            found = [f.result() for f in futures]
    else:
        found = [_evaluate_group(g, out, episodes, seed, place_mode, progress) for g in groups]
    cells: dict[tuple[str, str, str], Cell] = {}
    for group, group_cells in zip(groups, found):
        for row in group.rows:
            cells[(group.category, row, group.test)] = group_cells[_policy_name(row)]
    cells = {key: cells[key] for key in sorted(cells, key=_TABLE_ORDER.__getitem__)}
    cell_rows: list[dict[str, Any]] = [
        {
            "category": c,
            "row": row,
            "test": test,
            "successes": cell.successes,
            "episodes": cell.episodes,
            "rate": cell.rate,
            "interval_95": list(cell.interval),
            "paper": PAPER_TABLE1[c][row][test],
            "failures": cell.failures,
            "no_grasp_found_scenes": cell.no_grasp_found_scenes,
            "eval_seconds": cell.seconds,
            "read_back": cell.read_back,
            "evaluated_on": cell.evaluated_on,
        }
        for (c, row, test), cell in cells.items()
    ]
    carried: list[dict[str, Any]] = []
    earlier_runs: dict[str, Any] = {}
    if keep_cells:
        wanted = {
            "preset": preset_name,
            "episodes": episodes,
            "seed": seed,
            "train_seed": train_seed,
            "train_place_mode": train_place_mode,
        }
        earlier = read_earlier(out / "table1.json", wanted, "keep_cells")
        produced = set(cells)
        carried = [
            d for d in earlier.get("cells", []) if (d["category"], d["row"], d["test"]) not in produced
        ]
        rows_carried = {f"{d['category']}-{d['row']}" for d in carried}
        earlier_runs = {k: v for k, v in earlier.get("runs", {}).items() if k in rows_carried}
        cell_rows = sorted(
            cell_rows + carried, key=lambda d: _TABLE_ORDER[(d["category"], d["row"], d["test"])]
        )
    document: dict[str, Any] = {
        "place_mode": place_mode,
        "train_place_mode": train_place_mode,
        "preset": preset_name,
        "episodes": episodes,
        "seed": seed,
        "train_seed": train_seed,
        "wall_clock_seconds": time.perf_counter() - t_start,
        "machine": describe_machine(),
        "runs": earlier_runs
        | {
            # The whole config, not just the preset's name: a preset's values can change between
            # the days rows of one table were trained (fresh_optimizer_each_round, 2026-12-20).
            name: {
                "run_dir": shown_path(r.run_dir),
                "train_seconds": r.train_seconds,
                "reused": r.reused,
                "trained_on": r.trained_on,
                "config": r.config.to_dict(),
            }
            for name, r in runs.items()
        },
        "cells": cell_rows,
        "carried_over": [f"{d['category']} {d['row']} / {d['test']}" for d in carried],
    }
    write_json(out / "table1.json", document)
    write_csv(
        out / "table1.csv",
        [
            {k: v for k, v in d.items() if k not in ("failures",)}
            | {"lo": d["interval_95"][0], "hi": d["interval_95"][1]}
            for d in cell_rows
        ],
    )
    write_text_atomic(out / "table1.md", table1_markdown(document) + "\n")
    plot_table1(document, out / "table1.png")
    return document


def _verdict(rate: float, lo: float, hi: float, paper: float) -> str:
    if lo <= paper <= hi:
        return "≈"
    return "▲" if rate > paper else "▼"


def table1_markdown(document: dict[str, Any]) -> str:
    """Ours ``rate [lo, hi]`` beside the paper's value per cell; ▲/▼ = paper outside our interval."""
    by_key = {(d["category"], d["row"], d["test"]): d for d in document["cells"]}
    lines = [
        f"Test objects, {document['episodes']} greedy episodes per cell, place mode "
        f"`{document['place_mode']}` (policies trained with `{document['train_place_mode']}`, "
        f"preset `{document['preset']}`). Ours: success [95% Wilson interval]; ≈ the paper's value is "
        "inside our interval, ▲ above it, ▼ below it.",
        "",
    ]
    for category in PAPER_TABLE1:
        if not any(k[0] == category for k in by_key):
            continue
        lines += [
            f"**{category}s**",
            "",
            "| policy | test: isolation (ours) | paper | test: clutter (ours) | paper |",
            "|---|---|---|---|---|",
        ]
        for row in TABLE1_ROWS:
            cells = []
            for test in TEST_SCENARIOS:
                d = by_key.get((category, row, test))
                paper = PAPER_TABLE1[category][row][test]
                if d is None:
                    cells += ["not run", f"{paper:.2f}"]
                else:
                    lo, hi = d["interval_95"]
                    cells += [
                        f"{d['rate']:.2f} [{lo:.2f}, {hi:.2f}] {_verdict(d['rate'], lo, hi, paper)}",
                        f"{paper:.2f}",
                    ]
            label = row if row in ("shape-primitives", "random") else f"trained {row}"
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip()


def plot_table1(document: dict[str, Any], path: str | Path) -> Path:
    """Grouped bars (ours, 95 % interval as error bars) with the paper's values as black marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    categories = [c for c in PAPER_TABLE1 if any(d["category"] == c for d in document["cells"])]
    by_key = {(d["category"], d["row"], d["test"]): d for d in document["cells"]}
    fig, axes = plt.subplots(
        1, max(1, len(categories)), figsize=(6.5 * max(1, len(categories)), 4), squeeze=False
    )
    width = 0.38
    for ax, category in zip(axes[0], categories):
        for j, test in enumerate(TEST_SCENARIOS):
            xs = [i + (j - 0.5) * width for i in range(len(TABLE1_ROWS))]
            rates: list[float] = []
            errs: list[list[float]] = [[], []]
            paper: list[float] = []
            for row in TABLE1_ROWS:
                d = by_key.get((category, row, test))
                rate = d["rate"] if d else float("nan")
                rates.append(rate)
                # max(0, ·): a Wilson bound can sit a rounding error past the rate at 0 and 1.
                errs[0].append(max(0.0, rate - d["interval_95"][0]) if d else 0.0)
                errs[1].append(max(0.0, d["interval_95"][1] - rate) if d else 0.0)
                paper.append(PAPER_TABLE1[category][row][test])
            ax.bar(xs, rates, width, yerr=errs, capsize=2, label=f"ours, tested in {test}")
            ax.plot(xs, paper, "k_", markersize=14, mew=2, label="paper" if j == 0 else None)
        ax.set_xticks(range(len(TABLE1_ROWS)))
        ax.set_xticklabels([r.replace("-", "\n", 1) for r in TABLE1_ROWS], fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success rate")
        ax.set_title(f"{category}s ({document['place_mode']} places)")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return save_figure(fig, path)
