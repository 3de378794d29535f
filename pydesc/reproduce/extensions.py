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
from pydesc.reproduce.cells import Cell, evaluate_cells, rate_text, read_earlier, write_json
from pydesc.reproduce.training import ensure_trained, run_spec

__all__ = ["UNSEEN_SEEDS", "extensions_markdown", "reproduce_extensions"]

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
    keep_cells: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Measure the extensions and write ``extensions.md``/``.json`` into ``out_dir``.

    ``keep_cells=True`` carries over from the existing ``extensions.json`` what this call does not
    produce: the unseen-object rows of runs not named in ``unseen_runs``, and the channel
    comparison when ``channels`` is off (the earlier file must have the same preset, episodes,
    scene seed and training seed). Without it the file holds only what this call produced.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    earlier: dict[str, Any] = {}
    if keep_cells:
        earlier = read_earlier(
            out / "extensions.json", {"preset": preset_name, "episodes": episodes, "seed": seed}, "keep_cells"
        )
        # Files written before the training seed was recorded (2026-12-21) were all seed 0's.
        if earlier and earlier.get("train_seed", 0) != train_seed:
            raise ValueError(
                f"keep_cells: {out / 'extensions.json'} was made with train_seed = "
                f"{earlier.get('train_seed', 0)}, this call has {train_seed}; its results are not comparable"
            )
    document: dict[str, Any] = {
        "preset": preset_name,
        "episodes": episodes,
        "seed": seed,
        "train_seed": train_seed,
        "machine": describe_machine(),
    }
    carried: list[str] = []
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
            "trained_on": {"12": twelve.trained_on, "15": fifteen.trained_on},
        }
    elif "channels" in earlier:
        document["channels"] = earlier["channels"]
        carried.append("channels")
    unseen: dict[str, Any] = {}
    for name in unseen_runs:
        run = ensure_trained(name, preset_name, runs_dir, seed=train_seed, progress=progress)
        test = _pool_cell(name, run.weights, out, unseen=False, **common)  # type: ignore[arg-type]
        on_unseen = _pool_cell(name, run.weights, out, unseen=True, **common)  # type: ignore[arg-type]
        unseen[name] = {"test": test.to_dict(), "unseen": on_unseen.to_dict(), "trained_on": run.trained_on}
    kept = {k: v for k, v in earlier.get("unseen", {}).items() if k not in unseen}
    carried += [f"unseen {name}" for name in kept]
    if unseen or kept:
        # The earlier file's order first, so a row re-run now keeps its place in the table.
        order = [*earlier.get("unseen", {}), *(k for k in unseen if k not in earlier.get("unseen", {}))]
        document["unseen"] = {k: unseen.get(k, kept.get(k)) for k in order}
    document["carried_over"] = carried
    document["wall_clock_seconds"] = time.perf_counter() - t0
    write_json(out / "extensions.json", document)
    write_text_atomic(out / "extensions.md", extensions_markdown(document) + "\n")
    return document


def _cell_text(cell: dict[str, Any]) -> str:
    return rate_text(cell["rate"], cell["interval"])


def _failures(cell: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in cell["failures"].items() if v) or "—"


def extensions_markdown(document: dict[str, Any]) -> str:
    """The markdown tables of an ``extensions.json`` document, the cells run now and those
    carried over alike."""
    episodes = document["episodes"]
    lines: list[str] = []
    if "channels" in document:
        c12, c15 = document["channels"]["12"], document["channels"]["15"]
        lines += [
            f"**Unknown space (mugs, isolation, test objects, {episodes} episodes, same scenes)**",
            "",
            "| descriptor | success [95% interval] | failures |",
            "|---|---|---|",
            f"| 12 channels (paper) | {_cell_text(c12)} | {_failures(c12)} |",
            f"| 15 channels (+ unknown space) | {_cell_text(c15)} | {_failures(c15)} |",
            "",
        ]
    if document.get("unseen"):
        lines += [
            f"**Objects never used in training or testing (generator seeds {UNSEEN_SEEDS.start}–"
            f"{UNSEEN_SEEDS.stop - 1}), {episodes} episodes each**",
            "",
            "| policy | tested in | test pool | unseen objects |",
            "|---|---|---|---|",
        ]
        for name, row in document["unseen"].items():
            test, unseen = _cell_text(row["test"]), _cell_text(row["unseen"])
            lines.append(f"| {name} | {run_spec(name).env_id} | {test} | {unseen} |")
    if document.get("carried_over"):
        lines += ["", f"Carried over from an earlier call: {', '.join(document['carried_over'])}."]
    return "\n".join(lines).rstrip()
