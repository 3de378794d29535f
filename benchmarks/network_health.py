"""Dead head units and image-feature scale of finished (or interrupted) training runs: the latest
network and, with ``export="best-probe"``, the best-probed one (issue 6; BENCHMARKS.md
"Extension: 15-channel descriptor"; :mod:`pydesc.learn.health` says why).

Each run folder's checkpoint is loaded (network, replay) and measured on the same replay sample,
so the two networks of one run are compared on the same inputs.
Run: ``python benchmarks/network_health.py runs/reproduce/mug-isolation-unknown-s0 [more run folders]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> list[dict]:
    from pydesc.learn.config import TrainConfig
    from pydesc.learn.sarsa import Trainer

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (with config.json, checkpoint.pt)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the replay sample")
    args = parser.parse_args(argv)
    rows = []
    print(
        "| run | network | round | probe | dead units, head layer 1 | dead units, head layer 2 "
        "| image-feature spread | image-feature RMS | Q std | dead units, image FC |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for run in args.runs:
        if not (run / "config.json").is_file():
            parser.error(f"{run}: not a run folder (no config.json)")
        trainer = Trainer(TrainConfig.load(run / "config.json"), run, resume=True, progress=False)
        if not trainer.metrics:
            parser.error(f"{run}: no finished round (no checkpoint)")
        networks = [("latest", len(trainer.metrics) - 1, None)]
        if trainer.best_round is not None:
            networks.append(("best probe", trainer.best_round, trainer.best_state))
        for label, round_index, state in networks:
            if state is not None:
                trainer.net.load_state_dict(state)
            h = trainer.health(np.random.default_rng(args.seed))
            dead = list(h["dead_units"].values())
            row = {"run": run.name, "network": label, "round": round_index, **h}
            rows.append(row)
            print(
                f"| {run.name} | {label} | {round_index} | "
                f"{trainer.metrics[round_index]['probe_success']:.2f} | {dead[0]:.2f} | {dead[1]:.2f} | "
                + " / ".join(f"{v:.2f}" for v in h["feature_spread"].values())
                + " | "
                + " / ".join(f"{v:.2f}" for v in h["feature_rms"].values())
                + f" | {h['q_std']:.3f} | "
                + " / ".join(f"{v:.2f}" for v in h["dead_image_units"].values())
                + " |"
            )
    return rows


if __name__ == "__main__":
    main()
