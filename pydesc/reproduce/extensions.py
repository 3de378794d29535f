"""Our extensions, measured: unknown-space channels for mugs, and objects never seen before.

1. **15 vs 12 channels (mugs).** The paper attributes its mug errors to the descriptor not showing
   which end of a mug is up. ``mug-isolation`` (12 channels) and ``mug-isolation-unknown`` (15:
   three unknown-space channels) are trained with the same preset and seed and tested on the same
   scenes of the test mugs in isolation.
2. **Unseen objects.** Trained policies are tested on objects generated from a seed range that no
   paper pool uses (:data:`UNSEEN_SEEDS`; the pools' seeds are 63-bit hashes, checked disjoint),
   beside their score on the test pool, same scene seeds.

Written to ``<out_dir>/``: ``extensions.md``, ``extensions.json`` and per-episode JSON.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydesc.files import write_text_atomic
from pydesc.machine import describe_machine
from pydesc.reproduce.cells import Cell, evaluate_cells, write_json
from pydesc.reproduce.training import ensure_trained, run_spec

__all__ = ["UNSEEN_SEEDS", "reproduce_extensions"]

UNSEEN_SEEDS = range(7_000, 7_050)
"""Generator seeds of the unseen-object pools (50 objects per category)."""


def _unseen_pool(category: str) -> tuple[int, ...]:
    from pydesc.objects.pools import pool_seeds

    used = set(pool_seeds(category, "train")) | set(pool_seeds(category, "test"))
    seeds = tuple(s for s in UNSEEN_SEEDS if s not in used)
    assert len(seeds) == len(UNSEEN_SEEDS), "a paper pool uses an 'unseen' seed"
    return seeds


def _policy(run_weights: Path, name: str):
    from pydesc.learn.policy import QPolicy

    return QPolicy.from_weights(run_weights, name)


def _pool_cell(
    name: str,
    weights: Path,
    out: Path,
    *,
    unseen: bool,
    episodes: int,
    seed: int,
    progress: bool,
) -> Cell:
    """Standard run ``name``'s cell on its test pool (or on the unseen pool), in
    ``<out>/episodes/<name>-test`` (``-unseen``). One folder per policy and pool, so the channel
    comparison and the unseen-object table read back each other's episodes instead of playing
    the same 300 scenes twice."""
    spec = run_spec(name)
    descriptor = spec.descriptor()
    objects: dict[str, Any] = {"pool": _unseen_pool(spec.category)} if unseen else {"split": "test"}
    return evaluate_cells(
        [_policy(weights, name)],
        spec.env_id,
        out / "episodes" / f"{name}-{'unseen' if unseen else 'test'}",
        category=spec.category,
        episodes=episodes,
        seed=seed,
        progress=progress,
        descriptor=descriptor,
        **objects,
    )[name]


def reproduce_extensions(
    *,
    unseen_runs: Sequence[str] = ("bottle-isolation", "mug-isolation"),
    channels: bool = True,
    preset_name: str = "laptop",
    episodes: int = 300,
    seed: int = 0,
    train_seed: int = 0,
    runs_dir: str | Path = "runs/reproduce",
    out_dir: str | Path = "results/extensions",
    progress: bool = True,
) -> dict[str, Any]:
    t0 = time.perf_counter()
    out = Path(out_dir)
    document: dict[str, Any] = {
        "preset": preset_name,
        "episodes": episodes,
        "seed": seed,
        "machine": describe_machine(),
    }
    lines: list[str] = []
    common = {"episodes": episodes, "seed": seed, "progress": progress}
    if channels:
        twelve = ensure_trained("mug-isolation", preset_name, runs_dir, seed=train_seed, progress=progress)
        fifteen = ensure_trained(
            "mug-isolation-unknown", preset_name, runs_dir, seed=train_seed, progress=progress
        )
        c12 = _pool_cell("mug-isolation", twelve.weights, out, unseen=False, **common)  # type: ignore[arg-type]
        c15 = _pool_cell("mug-isolation-unknown", fifteen.weights, out, unseen=False, **common)  # type: ignore[arg-type]
        document["channels"] = {
            "12": c12.to_dict(),
            "15": c15.to_dict(),
            "train_seconds": {"12": twelve.train_seconds, "15": fifteen.train_seconds},
        }
        lines += [
            f"**Unknown space (mugs, isolation, test objects, {episodes} episodes, same scenes)**",
            "",
            "| descriptor | success [95% interval] | failures |",
            "|---|---|---|",
            f"| 12 channels (paper) | {c12.text()} | {_failures(c12)} |",
            f"| 15 channels (+ unknown space) | {c15.text()} | {_failures(c15)} |",
            "",
        ]
    if unseen_runs:
        lines += [
            f"**Objects never used in training or testing (generator seeds {UNSEEN_SEEDS.start}–"
            f"{UNSEEN_SEEDS.stop - 1}), {episodes} episodes each**",
            "",
            "| policy | tested in | test pool | unseen objects |",
            "|---|---|---|---|",
        ]
        document["unseen"] = {}
        for name in unseen_runs:
            run = ensure_trained(name, preset_name, runs_dir, seed=train_seed, progress=progress)
            test = _pool_cell(name, run.weights, out, unseen=False, **common)  # type: ignore[arg-type]
            unseen = _pool_cell(name, run.weights, out, unseen=True, **common)  # type: ignore[arg-type]
            document["unseen"][name] = {"test": test.to_dict(), "unseen": unseen.to_dict()}
            lines.append(f"| {name} | {run_spec(name).env_id} | {test.text()} | {unseen.text()} |")
    document["wall_clock_seconds"] = time.perf_counter() - t0
    write_json(out / "extensions.json", document)
    write_text_atomic(out / "extensions.md", "\n".join(lines).rstrip() + "\n")
    return document


def _failures(cell: Cell) -> str:
    return ", ".join(f"{k} {v}" for k, v in cell.failures.items() if v) or "—"
