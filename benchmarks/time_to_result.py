"""Time to result: wall-clock from nothing to a two-step isolation bottle policy at >= 0.95 test success.

"From nothing" = an empty object cache (``PYDESC_CACHE_DIR`` pointed at a fresh folder, so the
object pools are generated inside the measurement) and no trained weights. The script trains the
standard run ``--run`` (default ``bottle-isolation``; ``bottle-isolation-lv`` uses the LV
descriptor volume, ``bottle-clutter`` trains in clutter) with ``--preset`` and then evaluates it
greedily on ``--episodes`` isolation test scenes; it prints each phase's wall-clock and whether
the target was reached.
The baseline in the same run is the shape-primitives policy on the same scenes (the best policy
that needs no training).

Run:  python benchmarks/time_to_result.py [--run bottle-isolation] [--preset laptop] [--episodes 300] [--runs DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

TARGET = 0.95
RUNS = ("bottle-isolation", "bottle-isolation-lv", "bottle-clutter", "bottle-clutter-lv")


def main(argv: list[str] | None = None) -> float:
    parser = argparse.ArgumentParser()
    parser.add_argument("--run", default="bottle-isolation", choices=RUNS, help="standard run to train")
    parser.add_argument("--preset", default="laptop")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--runs", default=None, help="run folder root (default: a fresh temporary one)")
    parser.add_argument("--keep-cache", action="store_true", help="use the existing object cache")
    args = parser.parse_args(argv)
    scratch = Path(tempfile.mkdtemp(prefix="pydesc-ttr-"))
    if not args.keep_cache:
        os.environ["PYDESC_CACHE_DIR"] = str(scratch / "cache")
    from pydesc.baselines.shape_primitives import ShapePrimitivesPolicy
    from pydesc.evaluation.harness import evaluate_many
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.policy import QPolicy
    from pydesc.reproduce.training import ensure_trained, run_spec

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}")
    t0 = time.perf_counter()
    spec = run_spec(args.run)
    run = ensure_trained(args.run, args.preset, args.runs or scratch / "runs", progress=True)
    t_train = time.perf_counter() - t0
    t1 = time.perf_counter()
    comparison = evaluate_many(
        [
            QPolicy.from_weights(run.weights, f"trained-{args.run}"),
            ShapePrimitivesPolicy.for_env("two-step-isolation"),
        ],
        "two-step-isolation",
        episodes=args.episodes,
        seed=0,
        category="bottle",
        split="test",
        # The descriptor the run was trained with (the shape primitives read no descriptor).
        descriptor=DescriptorConfig(volume=spec.descriptor_volume, unknown_space=spec.unknown_space),  # type: ignore[arg-type]
    )
    t_eval = time.perf_counter() - t1
    learned = comparison.results[0]
    print(comparison.to_markdown())
    print()
    print(
        f"| phase | wall-clock |\n|---|---|\n| training ({args.run}, {args.preset}) | {t_train / 60:.1f} min |"
    )
    print(f"| evaluation ({args.episodes} episodes, 2 policies) | {t_eval / 60:.1f} min |")
    print(f"| total | {(t_train + t_eval) / 60:.1f} min |")
    reached = learned.rate >= TARGET
    print(
        f"\ntest success {learned.rate:.3f} {'>=' if reached else '<'} {TARGET}: target {'reached' if reached else 'NOT reached'}"
    )
    return learned.rate


if __name__ == "__main__":
    main()
