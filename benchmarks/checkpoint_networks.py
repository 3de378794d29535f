"""A multi-step run's last network against the one its ``best-probe`` export kept: both taken from
the run folder's ``checkpoint.pt`` and played greedily on the same test episodes, then summarised
like ``regrasp_choices.py`` (outcomes, temporary places used, success by initial face). For a run
whose last round broke its probe (issue 6; BENCHMARKS.md "Hindsight labels for temporary
places"): how does the broken network fail?

Run:  python benchmarks/checkpoint_networks.py runs/reproduce/mug-regrasp-lv-tl64-s0 [--episodes 30]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is not a package
from regrasp_choices import choices, print_summary  # noqa: E402


def env_overrides(run_dir: Path) -> dict[str, Any]:
    """Test-split, ``static`` overrides of the run's environment (its env settings and descriptor)."""
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.config import TrainConfig

    config = TrainConfig.load(run_dir / "config.json")
    if not config.env_id.startswith("multi-step"):
        raise SystemExit(f"{run_dir}: a {config.env_id} run; this script compares multi-step runs")
    descriptor = DescriptorConfig(volume=config.descriptor_volume, unknown_space=config.unknown_space)  # type: ignore[arg-type]
    return {**config.env, "split": "test", "place_mode": "static", "descriptor": descriptor}


def compare(run_dir: Path, episodes: int, seed: int, progress: bool = True) -> dict[str, dict]:
    """``{"last round N": summary, "best round M": summary}`` (:func:`regrasp_choices.choices`)
    over the same ``episodes``."""
    import torch

    from pydesc.evaluation.harness import evaluate
    from pydesc.learn.networks import MultiStepQNet
    from pydesc.learn.policy import QPolicy

    path = run_dir / "checkpoint.pt"
    if not path.is_file():
        raise SystemExit(f"{path}: no checkpoint (has the run finished a round?)")
    ck = torch.load(path, weights_only=True, map_location="cpu")
    if "best_net" not in ck:
        raise SystemExit(f"{path}: the run exports its last round (export != best-probe): nothing to compare")
    overrides = env_overrides(run_dir)
    # ``round`` counts the rounds finished; the network is the last one's.
    nets = {f"last round {ck['round'] - 1}": ck["net"], f"best round {ck['best_round']}": ck["best_net"]}
    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, state in nets.items():
            net = MultiStepQNet(channels=overrides["descriptor"].channels)
            net.load_state_dict(state)
            records = Path(tmp) / f"{name.replace(' ', '-')}.json"
            policy = QPolicy(net, name=name)
            evaluate(
                policy,
                "multi-step-isolation",
                episodes=episodes,
                seed=seed,
                json_path=records,
                progress=progress,
                **overrides,
            )
            out[name] = choices(records)
    return out


def main(argv: list[str] | None = None) -> dict[str, dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a multi-step run folder")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (the test scenes)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    result = compare(args.run, args.episodes, args.seed, progress=not args.no_progress)
    for name, summary in result.items():
        print_summary(f"{args.run} {name}", summary)
    return result


if __name__ == "__main__":
    main()
