"""A run's last network against the one its ``best-probe`` export kept: both taken from the run
folder's ``checkpoint.pt`` and played greedily on the same test episodes (``static`` places).
With ``--rounds`` (``all`` or e.g. ``3,7,11``) the networks are instead the rounds' own, from
the run folder's ``round-networks/`` (kept since 2026-12-22), each beside its probe success:
which round would an export rule have been right to pick? ``--average 6,7,8,9,10`` adds the
network whose weights are the mean of those rounds' (an export rule that picks no single round:
the networks have no batch statistics to re-estimate); ``--rounds none --average 7,8,9,10,11``
plays that network alone (a mean-of-last run's export, e.g. another seed's on Table 1's scenes).

- A multi-step run is summarised like ``regrasp_choices.py`` (outcomes, temporary places used,
  success by initial face). For a run whose last round broke its probe (issue 6; BENCHMARKS.md
  "Hindsight labels for temporary places"): how does the broken network fail?
- A two-step run gets each network's cell (success, Wilson interval, failure reasons) on the
  test pool, on the same scenes as its Table 1 / extensions cell at the same seed and episode
  count. For a run whose 20-scene probe picked an early round (BENCHMARKS.md "15 channels again,
  with fresh Adam moments"): would the last round have been better?

Run:  python benchmarks/checkpoint_networks.py runs/reproduce/mug-regrasp-lv-tl64-s0 [--episodes 30]
      python benchmarks/checkpoint_networks.py runs/reproduce/mug-isolation-unknown-s0 --episodes 300
      python benchmarks/checkpoint_networks.py runs/reproduce/bottle-isolation-lv-s0 --rounds all --episodes 100
      python benchmarks/checkpoint_networks.py runs/reproduce/bottle-isolation-s1 --rounds none --average 7,8,9,10,11 --episodes 300 --env two-step-clutter
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Literal

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is not a package
from regrasp_choices import choices, print_summary  # noqa: E402


def env_overrides(run_dir: Path) -> tuple[str, dict[str, Any]]:
    """The run's environment id and its test-split, ``static`` overrides: its env settings but
    the training-only ones (:meth:`~pydesc.learn.config.TrainConfig.test_env`: a multi-step run
    is tested with the paper's 200 candidate samples, not its training 100, as its
    ``pydesc reproduce`` cell is) and its descriptor."""
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.config import ConfigError, TrainConfig

    try:
        config = TrainConfig.load(run_dir / "config.json")
    except ConfigError as exc:
        raise SystemExit(f"{run_dir}: not a run folder ({exc})") from None
    descriptor = DescriptorConfig(volume=config.descriptor_volume, unknown_space=config.unknown_space)  # type: ignore[arg-type]
    return config.env_id, {**config.test_env(), "place_mode": "static", "descriptor": descriptor}


def checkpoint_policies(run_dir: Path, multi_step: bool, channels: int) -> list:
    """The checkpoint's last and best-probed networks as greedy policies, named
    ``last round N`` and ``best round M``."""
    import torch

    from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
    from pydesc.learn.policy import QPolicy

    path = run_dir / "checkpoint.pt"
    if not path.is_file():
        raise SystemExit(f"{path}: no checkpoint (has the run finished a round?)")
    ck = torch.load(path, weights_only=True, map_location="cpu")
    if "best_net" not in ck:
        raise SystemExit(f"{path}: the run exports its last round (export != best-probe): nothing to compare")
    # ``round`` counts the rounds finished; the network is the last one's.
    nets = {f"last round {ck['round'] - 1}": ck["net"], f"best round {ck['best_round']}": ck["best_net"]}
    policies = []
    for name, state in nets.items():
        net = MultiStepQNet(channels=channels) if multi_step else TwoStepQNet(channels=channels)
        net.load_state_dict(state)
        policies.append(QPolicy(net, name=name))
    return policies


def load_rounds(run_dir: Path, rounds: list[int] | Literal["all"]) -> dict:
    """``{round: network}`` of ``rounds`` (or every kept round) from ``round-networks/``, each
    file read once; a clear exit for a run without them or a round it did not keep."""
    from pydesc.learn.runs import ROUND_NETWORKS_DIR, CheckpointError, load_round_networks, round_networks

    kept = round_networks(run_dir)
    if not kept:
        raise SystemExit(
            f"{run_dir / ROUND_NETWORKS_DIR}: no round networks (the run was trained before "
            "they were kept, 2026-12-22); compare its checkpoint's networks without --rounds"
        )
    try:
        return load_round_networks(run_dir, list(kept) if rounds == "all" else rounds)
    except CheckpointError as exc:
        raise SystemExit(str(exc)) from None


def averaged_policy(run_dir: Path, rounds: list[int]):
    """The mean of ``rounds``' kept networks (:func:`pydesc.learn.weights.average_networks`) as a greedy policy,
    named ``average of rounds a,b,c``."""
    from pydesc.learn.policy import QPolicy
    from pydesc.learn.weights import average_networks

    if not rounds:
        raise SystemExit("--average: name at least one round")
    nets = load_rounds(run_dir, rounds)
    return QPolicy(
        average_networks(list(nets.values())), name="average of rounds " + ",".join(map(str, rounds))
    )


def compare(
    run_dir: Path,
    episodes: int,
    seed: int,
    progress: bool = True,
    rounds: list[int] | Literal["all"] | None = None,
    test_env: str | None = None,
    average: list[int] | None = None,
) -> dict[str, dict]:
    """``{"last round N": summary, "best round M": summary}`` over the same ``episodes`` (with
    ``rounds``, those kept round networks: ``{"round N": summary}``): for a
    multi-step run :func:`regrasp_choices.choices`, for a two-step run ``successes``,
    ``episodes``, ``rate``, ``interval`` (95 % Wilson) and ``failures`` (reason → count).
    ``test_env`` tests a two-step run in the other two-step scenario (Table 1's cross cells);
    ``average`` adds the mean of those rounds' networks (:func:`averaged_policy`)."""
    from pydesc.evaluation.harness import evaluate, evaluate_many
    from pydesc.learn.policy import QPolicy

    env_id, overrides = env_overrides(run_dir)
    multi_step = env_id.startswith("multi-step")
    if test_env is not None:
        if multi_step or not test_env.startswith("two-step"):
            raise SystemExit(f"--env {test_env}: only a two-step run can be tested in another two-step scene")
        env_id = test_env
    if rounds is None:
        policies = checkpoint_policies(run_dir, multi_step, overrides["descriptor"].channels)
    else:
        policies = [QPolicy(net, name=f"round {r}") for r, net in load_rounds(run_dir, rounds).items()]
    if average is not None:
        policies.append(averaged_policy(run_dir, average))
    if not policies:
        raise SystemExit("nothing to play: --rounds none needs --average")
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


def parse_rounds(text: str | None) -> list[int] | Literal["all"] | None:
    """``--rounds``: absent → None (the checkpoint's two networks), ``all``, ``none`` → ``[]``
    (only the ``--average`` network: a mean-of-last run's exported network alone), or ``3,7,11``."""
    if text is None or text == "all":
        return text  # type: ignore[return-value]
    if text == "none":
        return []
    try:
        return parse_round_list(text, "--rounds")
    except SystemExit:
        raise SystemExit(
            f"--rounds: expected 'all', 'none' or round numbers like 3,7,11, got {text!r}"
        ) from None


def parse_round_list(text: str, option: str) -> list[int]:
    """``3,7,11`` → ``[3, 7, 11]``; a clear exit naming ``option`` otherwise."""
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        raise SystemExit(f"{option}: expected round numbers like 3,7,11, got {text!r}") from None


def failures_text(cell: dict) -> str:
    """``"sideways 3, collision 2"`` (the reasons that occurred), or ``"none"``."""
    return ", ".join(f"{k} {v}" for k, v in cell["failures"].items() if v) or "none"


def print_round_table(run_dir: Path, result: dict[str, dict]) -> None:
    """A markdown table of the kept rounds' cells beside their probes, and which round the
    ``best-probe`` rule (on the probes), the last round and the test cells themselves pick."""
    from pydesc.learn.runs import read_metrics
    from pydesc.reproduce.cells import rate_text

    metrics = {m["round"]: m for m in read_metrics(run_dir)}
    print("| network | probe | test success [95 %] | failures |\n|---|---|---|---|")
    for name, cell in result.items():
        r = int(name.split()[-1]) if name.startswith("round ") else None
        probe = None if r is None else metrics.get(r, {}).get("probe_success")
        probe_text = "-" if probe is None else f"{probe:.2f}"
        print(
            f"| {name} | {probe_text} | {rate_text(cell['rate'], cell['interval'])} | {failures_text(cell)} |"
        )
    rounds = [int(name.split()[-1]) for name in result if name.startswith("round ")]
    probes = {r: metrics[r]["probe_success"] for r in rounds if r in metrics}
    if probes:
        best_probe = max(r for r in probes if probes[r] == max(probes.values()))  # latest among ties
        print(
            f"best-probe rule (over these rounds) picks round {best_probe}; the last is round {max(rounds)}"
        )
    best_test = max(result.values(), key=lambda c: c["rate"])["rate"]
    print("highest test success:", ", ".join(n for n, c in result.items() if c["rate"] == best_test))


def main(argv: list[str] | None = None) -> dict[str, dict]:
    from pydesc.reproduce.cells import rate_text

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "run", type=Path, help="a run folder (without --rounds: trained with export = best-probe)"
    )
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (the test scenes)")
    parser.add_argument(
        "--rounds",
        default=None,
        help="'all' or e.g. 3,7,11: the rounds' kept networks instead of the checkpoint's; "
        "'none': only the --average network",
    )
    parser.add_argument(
        "--env", default=None, help="test in this two-step scenario (default: the one the run trained in)"
    )
    parser.add_argument(
        "--average", default=None, help="e.g. 6,7,8,9,10: also play the mean of these rounds' kept networks"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the summaries to this JSON file")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    rounds = parse_rounds(args.rounds)
    average = None if args.average is None else parse_round_list(args.average, "--average")
    result = compare(
        args.run,
        args.episodes,
        args.seed,
        progress=not args.no_progress,
        rounds=rounds,
        test_env=args.env,
        average=average,
    )
    for name, summary in result.items():
        if "outcomes" in summary:
            print_summary(f"{args.run} {name}", summary)
        else:
            rate = rate_text(summary["rate"], summary["interval"])
            print(f"{args.run} {name}: {rate}; failures: {failures_text(summary)}")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    if rounds is not None and all("outcomes" not in s for s in result.values()):
        print_round_table(args.run, result)
    return result


if __name__ == "__main__":
    main()
