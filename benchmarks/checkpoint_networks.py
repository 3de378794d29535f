"""A run's last network against the one its ``best-probe`` export kept: both taken from the run
folder's ``checkpoint.pt`` and played greedily on the same test episodes (``static`` places).

- A multi-step run is summarised like ``regrasp_choices.py`` (outcomes, temporary places used,
  success by initial face). For a run whose last round broke its probe (issue 6; BENCHMARKS.md
  "Hindsight labels for temporary places"): how does the broken network fail?
- A two-step run gets each network's cell (success, Wilson interval, failure reasons) on the
  test pool, on the same scenes as its Table 1 / extensions cell at the same seed and episode
  count. For a run whose 20-scene probe picked an early round (BENCHMARKS.md "15 channels again,
  with fresh Adam moments"): would the last round have been better?

Run:  python benchmarks/checkpoint_networks.py runs/reproduce/mug-regrasp-lv-tl64-s0 [--episodes 30]
      python benchmarks/checkpoint_networks.py runs/reproduce/mug-isolation-unknown-s0 --episodes 300
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is not a package
from regrasp_choices import choices, print_summary  # noqa: E402


def env_overrides(run_dir: Path) -> tuple[str, dict[str, Any]]:
    """The run's environment id and its test-split, ``static`` overrides (its env settings and
    descriptor)."""
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.config import TrainConfig

    config = TrainConfig.load(run_dir / "config.json")
    descriptor = DescriptorConfig(volume=config.descriptor_volume, unknown_space=config.unknown_space)  # type: ignore[arg-type]
    return config.env_id, {**config.env, "split": "test", "place_mode": "static", "descriptor": descriptor}


def compare(run_dir: Path, episodes: int, seed: int, progress: bool = True) -> dict[str, dict]:
    """``{"last round N": summary, "best round M": summary}`` over the same ``episodes``: for a
    multi-step run :func:`regrasp_choices.choices`, for a two-step run ``successes``,
    ``episodes``, ``rate``, ``interval`` (95 % Wilson) and ``failures`` (reason → count)."""
    import torch

    from pydesc.evaluation.harness import evaluate, evaluate_many
    from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
    from pydesc.learn.policy import QPolicy

    path = run_dir / "checkpoint.pt"
    if not path.is_file():
        raise SystemExit(f"{path}: no checkpoint (has the run finished a round?)")
    ck = torch.load(path, weights_only=True, map_location="cpu")
    if "best_net" not in ck:
        raise SystemExit(f"{path}: the run exports its last round (export != best-probe): nothing to compare")
    env_id, overrides = env_overrides(run_dir)
    multi_step = env_id.startswith("multi-step")
    # ``round`` counts the rounds finished; the network is the last one's.
    nets = {f"last round {ck['round'] - 1}": ck["net"], f"best round {ck['best_round']}": ck["best_net"]}
    channels = overrides["descriptor"].channels
    policies = []
    for name, state in nets.items():
        net = MultiStepQNet(channels=channels) if multi_step else TwoStepQNet(channels=channels)
        net.load_state_dict(state)
        policies.append(QPolicy(net, name=name))
    if not multi_step:
        # Both networks play each scene in turn: one scene build per episode.
        comparison = evaluate_many(
            policies, env_id, episodes=episodes, seed=seed, progress=progress, **overrides
        )
        return {
            r.policy: {
                "successes": r.successes,
                "episodes": r.episodes,
                "rate": r.rate,
                "interval": list(r.interval),
                "failures": dict(r.failures),
            }
            for r in comparison.results
        }
    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for policy in policies:
            records = Path(tmp) / f"{policy.name.replace(' ', '-')}.json"
            evaluate(
                policy,
                env_id,
                episodes=episodes,
                seed=seed,
                json_path=records,
                progress=progress,
                **overrides,
            )
            out[policy.name] = choices(records)
    return out


def main(argv: list[str] | None = None) -> dict[str, dict]:
    from pydesc.reproduce.cells import rate_text

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run folder trained with export = best-probe")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (the test scenes)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    result = compare(args.run, args.episodes, args.seed, progress=not args.no_progress)
    for name, summary in result.items():
        if "outcomes" in summary:
            print_summary(f"{args.run} {name}", summary)
        else:
            failures = ", ".join(f"{k} {v}" for k, v in summary["failures"].items() if v) or "none"
            print(
                f"{args.run} {name}: {rate_text(summary['rate'], summary['interval'])}; failures: {failures}"
            )
    return result


if __name__ == "__main__":
    main()
