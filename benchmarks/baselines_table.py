"""The baseline rows of the paper's Table 1: shape primitives and random, bottles and mugs, two-step
isolation and clutter, test objects, ``assume`` grasps and ``static`` places, greedy episodes on
fresh scenes (both policies see the same scenes: :func:`pydesc.evaluation.evaluate_many`).

Writes ``<out>/<env>-<category>/<policy>.json`` (every episode), ``<out>/summary.json`` and
``<out>/table.md``, and prints the table.

Run:  python benchmarks/baselines_table.py [--episodes 300] [--seed 0] [--out results/baselines]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

from pydesc.baselines import make_baseline  # noqa: E402
from pydesc.evaluation import EvaluationResult, evaluate_many  # noqa: E402

PAPER = {  # Table 1, test objects, 300 episodes: (isolation, clutter)
    ("shape-primitives", "bottle"): (0.43, 0.24),
    ("shape-primitives", "mug"): (0.08, 0.12),
    ("random", "bottle"): (0.02, 0.02),
    ("random", "mug"): (0.02, 0.02),
}
ENVS = ("two-step-isolation", "two-step-clutter")


def _cell(r: EvaluationResult) -> str:
    lo, hi = r.interval
    return f"{r.rate:.2f} [{lo:.2f}, {hi:.2f}] (n={r.episodes}, skipped {sum(r.skipped_scenes.values())})"


def _failures(r: EvaluationResult) -> str:
    return ", ".join(f"{n} {c}" for c, n in r.failures.items() if n) or "none"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--categories", nargs="+", default=["bottle", "mug"])
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=ENVS)
    parser.add_argument("--out", type=Path, default=Path("results/baselines"))
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args()
    results: dict[tuple[str, str, str], EvaluationResult] = {}
    seconds: dict[tuple[str, str], float] = {}
    for category in args.categories:
        for env_id in args.envs:
            start = time.perf_counter()
            policies = [make_baseline("shape-primitives", env_id), make_baseline("random", env_id)]
            comparison = evaluate_many(
                policies,
                env_id,
                episodes=args.episodes,
                seed=args.seed,
                json_dir=args.out / f"{env_id}-{category}",
                progress=not args.no_progress,
                category=category,
                split="test",
                grasp_mode="assume",
                place_mode="static",
            )
            seconds[(env_id, category)] = time.perf_counter() - start
            print(f"\n{env_id}, {category} ({seconds[(env_id, category)]:.0f} s)\n{comparison.to_markdown()}")
            for r in comparison.results:
                results[(r.policy, category, env_id)] = r
    lines = [
        f"Baselines, test split, assume/static, seed {args.seed}, {args.episodes} episodes per cell; "
        f"{platform.machine()} python {platform.python_version()}.",
        "",
        "| policy | category | isolation: ours [95% CI] | paper | clutter: ours [95% CI] | paper |",
        "|---|---|---|---|---|---|",
    ]
    for policy in ("shape-primitives", "random"):
        for category in args.categories:
            cells = []
            for i, env_id in enumerate(ENVS):
                r = results.get((policy, category, env_id))
                paper = PAPER.get((policy, category), (None, None))[i]
                cells += [_cell(r) if r else "–", "–" if paper is None else f"{paper:.2f}"]
            lines.append(f"| {policy} | {category} | " + " | ".join(cells) + " |")
    lines += ["", "Failures (episodes):", ""]
    for (policy, category, env_id), r in results.items():
        lines.append(f"- {policy}, {category}, {env_id}: {_failures(r)}")
    table = "\n".join(lines)
    print("\n" + table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(table + "\n")
    summary = {
        f"{policy}/{category}/{env_id}": {
            **r.summary(),
            "failures": r.failures,
            "skipped": dict(r.skipped_scenes),
        }
        for (policy, category, env_id), r in results.items()
    }
    summary["seconds"] = {f"{e}/{c}": s for (e, c), s in seconds.items()}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
