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
from dataclasses import asdict
from pathlib import Path
from typing import Any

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
    from pydesc.geometry import DescriptorConfig

    t0 = time.perf_counter()
    out = Path(out_dir)
    document: dict[str, Any] = {"preset": preset_name, "episodes": episodes, "seed": seed}
    lines: list[str] = []
    if channels:
        twelve = ensure_trained("mug-isolation", preset_name, runs_dir, seed=train_seed, progress=progress)
        fifteen = ensure_trained(
            "mug-isolation-unknown", preset_name, runs_dir, seed=train_seed, progress=progress
        )
        common = {
            "category": "mug",
            "split": "test",
            "episodes": episodes,
            "seed": seed,
            "progress": progress,
        }
        c12 = evaluate_cells(
            [_policy(twelve.weights, "trained-12-channels")],
            "two-step-isolation",
            out / "episodes" / "mug-channels-12",
            descriptor=DescriptorConfig(),
            **common,  # type: ignore[arg-type]
        )["trained-12-channels"]
        c15 = evaluate_cells(
            [_policy(fifteen.weights, "trained-15-channels")],
            "two-step-isolation",
            out / "episodes" / "mug-channels-15",
            descriptor=DescriptorConfig(unknown_space=True),
            **common,  # type: ignore[arg-type]
        )["trained-15-channels"]
        document["channels"] = {
            "12": asdict(c12),
            "15": asdict(c15),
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
            spec = run_spec(name)
            run = ensure_trained(name, preset_name, runs_dir, seed=train_seed, progress=progress)
            descriptor = DescriptorConfig(volume=spec.descriptor_volume, unknown_space=spec.unknown_space)  # type: ignore[arg-type]
            common = {
                "category": spec.category,
                "episodes": episodes,
                "seed": seed,
                "progress": progress,
                "descriptor": descriptor,
            }
            test = evaluate_cells(
                [_policy(run.weights, name)],
                spec.env_id,
                out / "episodes" / f"{name}-test",
                split="test",
                **common,  # type: ignore[arg-type]
            )[name]
            unseen = evaluate_cells(
                [_policy(run.weights, name)],
                spec.env_id,
                out / "episodes" / f"{name}-unseen",
                pool=_unseen_pool(spec.category),
                **common,  # type: ignore[arg-type]
            )[name]
            document["unseen"][name] = {"test": asdict(test), "unseen": asdict(unseen)}
            lines.append(f"| {name} | {spec.env_id} | {test.text()} | {unseen.text()} |")
    document["wall_clock_seconds"] = time.perf_counter() - t0
    write_json(out / "extensions.json", document)
    (out / "extensions.md").write_text("\n".join(lines).rstrip() + "\n")
    return document


def _failures(cell: Cell) -> str:
    return ", ".join(f"{k} {v}" for k, v in cell.failures.items() if v) or "—"
