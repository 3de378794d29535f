"""``pydesc reproduce table1 | regrasp | curves | extensions``: one command per paper result
(:mod:`pydesc.reproduce`), each writing CSV/JSON, markdown and PNG under ``--out``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

RESULTS = ("table1", "regrasp", "curves", "extensions")


def _csv(text: str) -> list[str]:
    return [t for t in (s.strip() for s in text.split(",")) if t]


def cmd_reproduce(args: argparse.Namespace) -> int:
    from pydesc import reproduce
    from pydesc.reproduce.training import seeded_results

    common: dict[str, Any] = {
        "preset_name": args.preset,
        "runs_dir": args.runs,
        "progress": not args.no_progress,
    }
    if args.result == "table1":
        for mode in _csv(args.place_mode):
            doc = reproduce.reproduce_table1(
                categories=_csv(args.categories),
                rows=_csv(args.rows),
                place_mode=mode,
                episodes=args.episodes,
                seed=args.seed,
                train_seed=args.train_seed,
                out_dir=args.out or seeded_results("results/table1", args.train_seed),
                jobs=args.jobs,
                train=not args.no_train,
                keep_cells=args.keep_cells,
                **common,
            )
            from pydesc.reproduce.table1 import table1_markdown

            print(table1_markdown(doc))
    elif args.result == "regrasp":
        doc = reproduce.reproduce_regrasp(
            episodes=args.episodes,
            seed=args.seed,
            train_seed=args.train_seed,
            out_dir=args.out
            or _regrasp_out(args.regrasp_run, args.rounds, args.temporary_labels, args.train_seed),
            run_name=args.regrasp_run,
            rounds=args.rounds,
            temporary_labels=args.temporary_labels,
            **common,
        )
        print(f"regrasp: {doc['learned']['successes']}/{doc['learned']['episodes']} (paper {doc['paper']})")
    elif args.result == "curves":
        seeds = [int(s) for s in _csv(args.seeds)]
        reproduce.reproduce_curves(
            runs=_csv(args.curve_runs),
            seeds=seeds,
            out_dir=args.out or "results/curves",
            keep_curves=args.keep_curves,
            **common,
        )
        print(f"learning curves written to {args.out or 'results/curves'}")
    else:
        extensions_out = args.out or seeded_results("results/extensions", args.train_seed)
        reproduce.reproduce_extensions(
            unseen_runs=_csv(args.unseen_runs),
            channels=not args.no_channels,
            episodes=args.episodes,
            seed=args.seed,
            train_seed=args.train_seed,
            out_dir=extensions_out,
            keep_cells=args.keep_cells,
            **common,
        )
        print((Path(extensions_out) / "extensions.md").read_text())
    return 0


def _regrasp_out(
    run_name: str, rounds: int | None, temporary_labels: int | None = None, train_seed: int = 0
) -> str:
    """``results/regrasp``, ``results/regrasp-lv``; ``-r<rounds>`` added for a non-preset length,
    ``-tl<N>`` for temporary-place labels (the run folder's suffix), ``-s<seed>`` for a training
    seed other than 0 (so another seed's run never overwrites the committed result)."""
    from pydesc.reproduce.training import seeded_results, variant_suffix

    return seeded_results(
        f"results/{run_name.removeprefix('mug-')}" + variant_suffix(rounds, temporary_labels), train_seed
    )


def add_reproduce(sub) -> None:
    from pydesc.reproduce.paper import TABLE1_ROWS

    p = sub.add_parser(
        "reproduce",
        help="one paper result end to end (train what is missing, evaluate, write results/)",
        description="Train the standard runs a result needs (reused or resumed when found in --runs), "
        "evaluate every cell on shared test scenes, write CSV/JSON, markdown and PNG.",
    )
    p.add_argument("result", choices=RESULTS)
    p.add_argument(
        "--preset", default="laptop", help="training preset (default laptop; tiny for a smoke run)"
    )
    p.add_argument(
        "--runs", default="runs/reproduce", help="folder of the training runs (default runs/reproduce)"
    )
    p.add_argument("--out", default=None, help="results folder (default results/<result>)")
    p.add_argument(
        "--episodes", type=int, default=300, help="test episodes per cell (default 300, the paper's)"
    )
    p.add_argument("--seed", type=int, default=0, help="evaluation seed (the test scenes)")
    p.add_argument(
        "--train-seed",
        type=int,
        default=0,
        help="training seed of the runs (other than 0 adds -s<seed> to the default results folder)",
    )
    p.add_argument("--categories", default="bottle,mug", help="table1: categories (default bottle,mug)")
    p.add_argument("--rows", default=",".join(TABLE1_ROWS), help="table1: rows to produce (default all)")
    p.add_argument("--place-mode", default="static", help="table1: static, physics or static,physics")
    p.add_argument(
        "--regrasp-run",
        default="mug-regrasp",
        help="regrasp: the run (default mug-regrasp; mug-regrasp-lv = LV descriptor, results/regrasp-lv)",
    )
    p.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="regrasp: training rounds instead of the preset's (own run folder <run>-r<N>-s<seed>, "
        "results/<run>-r<N>)",
    )
    p.add_argument(
        "--temporary-labels",
        type=int,
        default=None,
        metavar="N",
        help="regrasp: label every good temporary place by a simulated lookahead over the network's "
        "first choice of N next grasp candidates (ours; own run folder <run>-tl<N>-s<seed>, "
        "results/<run>-tl<N>)",
    )
    p.add_argument("--seeds", default="0,1,2", help="curves: training seeds (default 0,1,2)")
    p.add_argument("--curve-runs", default="bottle-isolation,mug-isolation", help="curves: standard runs")
    p.add_argument(
        "--unseen-runs",
        default="bottle-isolation,mug-isolation",
        help="extensions: runs tested on unseen objects",
    )
    p.add_argument(
        "--no-channels", action="store_true", help="extensions: skip the 15-vs-12-channel comparison"
    )
    p.add_argument(
        "--no-train", action="store_true", help="table1: train nothing; tabulate the finished runs only"
    )
    p.add_argument(
        "--keep-cells",
        action="store_true",
        help="table1, extensions: keep the existing file's cells of rows not run now (same preset, seeds)",
    )
    p.add_argument(
        "--keep-curves",
        action="store_true",
        help="curves: keep the existing figure's curves of runs not named now, and of named runs' seeds "
        "whose run folders are gone (same preset)",
    )
    p.add_argument("--jobs", type=int, default=1, help="table1: evaluation processes (default 1)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_reproduce)
