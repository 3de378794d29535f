"""Does a round's SGD blow the network up because Adam's moments carry over from the last round?
(issue 6; BENCHMARKS.md "mugs in clutter with the LV descriptor").

The `laptop` mug clutter-LV run (seed 0) ended round 0's SGD at a loss of 0.004 and started round
1's at 420 (mean of its first 100 steps); its image features went from RMS 0.56 to 52 in that
round and its image branch later died. Training keeps one Adam optimizer for the whole run and
resets the learning rate to ``lr`` at each round's start (8× the last rounds' 1.25e-4): with the
second-moment estimates of a converged round, the first steps on a round's new data can move the
weights by far more than ``lr`` each.

From a run folder holding the checkpoint after some round R, this plays round R+1 twice on copies
of the folder: as training does (moments carried over) and with fresh Adam moments. Both copies
collect the same episodes and compute the same labels (same network, same seeds); only the SGD
differs. Prints, per variant, the loss of the first and last tenth of the steps, the largest step
loss, the greedy probe and the network health after the round.

Run: ``python benchmarks/round_start_adam.py runs/reproduce/mug-clutter-lv-s1 --work /tmp/adam``
(the run folder is only read; each variant trains in its own copy under ``--work``).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path


def main(argv: list[str] | None = None) -> list[dict]:
    from pydesc.learn.config import TrainConfig
    from pydesc.learn.sarsa import Trainer

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run", type=Path, help="run folder with config.json and checkpoint.pt")
    parser.add_argument("--work", type=Path, required=True, help="folder for the two copies (created)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if not (args.run / "checkpoint.pt").is_file():
        parser.error(f"{args.run}: no checkpoint.pt (no finished round to start from)")
    config = TrainConfig.load(args.run / "config.json")
    if config.optimizer != "adam":
        parser.error(f"{args.run}: optimizer {config.optimizer!r}; this compares Adam's moments")
    rows = []
    print(
        "| variant | round | loss, first tenth | loss, last tenth | largest step loss | probe "
        "| image-feature RMS | image-feature spread | dead units, head layer 1 | dead units, image FC |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for variant in ("moments carried over", "fresh Adam moments"):
        copy = args.work / variant.replace(" ", "-")
        if copy.exists():
            shutil.rmtree(copy)
        shutil.copytree(args.run, copy)
        trainer = Trainer(config, copy, resume=True, progress=not args.no_progress)
        start = trainer.round
        if variant == "fresh Adam moments":
            # Private on purpose: the experiment swaps one thing, the optimizer's state.
            trainer.optimizer = trainer._make_optimizer()
        losses: list[float] = []
        sgd = trainer.sgd

        def recorded_sgd(labels, rng, sgd=sgd, losses=losses):
            out = sgd(labels, rng)
            losses.extend(map(float, out))
            return out

        trainer.sgd = recorded_sgd  # type: ignore[method-assign]
        trainer.train(stop_after_rounds=1)
        row = trainer.metrics[start]
        h = row["network_health"]
        result = {
            "variant": variant,
            "round": start,
            "loss_first": row["loss_first"],
            "loss_last": row["loss_last"],
            "loss_max": max(losses),
            "probe_success": row["probe_success"],
            "network_health": h,
        }
        rows.append(result)
        print(
            f"| {variant} | {start} | {row['loss_first']:.3f} | {row['loss_last']:.3f} | {max(losses):.3f} | "
            f"{row['probe_success']:.2f} | "
            + " / ".join(f"{v:.2f}" for v in h["feature_rms"].values())
            + " | "
            + " / ".join(f"{v:.3f}" for v in h["feature_spread"].values())
            + f" | {next(iter(h['dead_units'].values())):.2f} | "
            + " / ".join(f"{v:.2f}" for v in h.get("dead_image_units", {}).values())
            + " |"
        )
    (args.work / "round_start_adam.json").write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
