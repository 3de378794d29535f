"""The learning commands of the CLI: ``train``, ``eval``, ``baseline``, ``plot`` and ``plan``
(``demo`` lives in :mod:`pydesc.demo`). Each returns an exit code; bad input raises ValueError
(or a subclass), which :func:`pydesc.cli.main` prints as ``pydesc: error: …`` with exit code 2."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from pydesc.files import write_text_atomic
from pydesc.learn.runs import METRICS_NAME, RunError, read_metrics

ENV_CHOICES = ["two-step-isolation", "two-step-clutter", "multi-step-isolation"]


# ----------------------------------------------------------------------------- train
def _parse_set(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs; VALUE is read as JSON when it parses, else as a string; ``env.X=V``
    sets an environment override."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        if key.startswith("env."):
            out.setdefault("env", {})[key[4:]] = value
        else:
            out[key] = value
    return out


def train_config(args: argparse.Namespace):
    from pydesc.learn.config import TrainConfig, preset

    if args.config:
        base = TrainConfig.load(args.config).to_dict()
    else:
        base = preset(args.preset, args.env).to_dict()
        base["env"] = {**base["env"], "category": args.category or base["env"].get("category", "bottle")}
    changes = _parse_set(args.set or [])
    if "env" in changes:
        base["env"] = {**base["env"], **changes.pop("env")}
    base.update(changes)
    for flag in ("seed", "workers", "rounds"):
        if getattr(args, flag) is not None:
            base[flag] = getattr(args, flag)
    return TrainConfig.from_dict(base)


def cmd_train(args: argparse.Namespace) -> int:
    from pydesc.learn.config import TrainConfig
    from pydesc.learn.sarsa import Trainer

    out = Path(args.out)
    if args.resume:
        config = TrainConfig.load(out / "config.json")
    else:
        config = train_config(args)
    trainer = Trainer(config, out, resume=args.resume, progress=not args.no_progress)
    summary = trainer.train()
    last = summary.metrics[-1] if summary.metrics else {}
    print(
        json.dumps(
            {
                "run": str(out.resolve()),
                "rounds": summary.rounds_done,
                "final_train_success": last.get("train_success"),
                "final_probe_success": last.get("probe_success"),
                "weights": str(summary.weights_path),
            },
            indent=2,
        )
    )
    return 0


def add_train(sub) -> None:
    p = sub.add_parser("train", help="train a Q-network by batch Sarsa (a resumable run folder)")
    p.add_argument("--preset", default="laptop", help="paper | laptop | fast | demo | tiny (default laptop)")
    p.add_argument("--env", default="two-step-isolation", choices=ENV_CHOICES)
    p.add_argument("--category", default=None, help="bottle or mug (default: bottle; multi-step: mug)")
    p.add_argument("--config", default=None, help="a config.json to start from instead of a preset")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config value (repeatable)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--workers", type=int, default=None, help="rollout processes (default: preset's)")
    p.add_argument("--rounds", type=int, default=None)
    p.add_argument("--out", default="runs/train", help="run folder (default runs/train)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out where it stopped")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_train)


# ----------------------------------------------------------------------------- eval / baseline
def _env_options(p: argparse.ArgumentParser, env_default: str | None) -> None:
    p.add_argument("--env", default=env_default, choices=ENV_CHOICES, help="scenario (default: the weights')")
    p.add_argument("--category", default=None, help="bottle or mug (default: the weights' / bottle)")
    p.add_argument("--split", default="test", choices=["train", "test"], help="paper pool (default test)")
    p.add_argument("--object-seeds", default=None, metavar="START:COUNT", help="generated objects instead")
    p.add_argument("--objects", default=None, metavar="FOLDER", help="imported meshes instead")
    p.add_argument("--grasp-mode", default=None, choices=["assume", "antipodal", "physics"])
    p.add_argument("--place-mode", default=None, choices=["static", "physics"])
    p.add_argument(
        "--camera-target-z",
        type=float,
        default=None,
        metavar="M",
        help="aim both cameras this high above the table centre, metres (paper: 0; eval: the height the "
        "weights were trained with)",
    )
    p.add_argument("--episodes", type=int, default=300, help="greedy episodes (default 300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="write the result JSON here (and a .md beside it)")
    p.add_argument("--no-progress", action="store_true")


def _pool_override(args: argparse.Namespace, category: str) -> dict[str, Any]:
    from pydesc.sim.runs import ObjectSource, load_objects

    if args.objects:
        return {"pool": tuple(load_objects(ObjectSource(category, folder=args.objects)))}
    if args.object_seeds:
        try:
            first, _, n = args.object_seeds.partition(":")
            start, count = int(first), int(n or 10)
        except ValueError:
            raise ValueError(f"--object-seeds expects START:COUNT, got {args.object_seeds!r}") from None
        return {"pool": tuple(range(start, start + count))}
    return {"split": args.split}


def _env_overrides(args: argparse.Namespace, category: str) -> dict[str, Any]:
    out: dict[str, Any] = {"category": category, **_pool_override(args, category)}
    if args.grasp_mode:
        out["grasp_mode"] = args.grasp_mode
    if args.place_mode:
        out["place_mode"] = args.place_mode
    if args.camera_target_z is not None:
        out["camera_target_z"] = args.camera_target_z
    return out


def _report(result, args: argparse.Namespace) -> None:
    print(result.to_markdown())
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        result.to_json(out)
        write_text_atomic(out.with_suffix(".md"), result.to_markdown() + "\n")
        print(f"results written to {out.resolve()}")


def _weights_path(args: argparse.Namespace) -> Path:
    if args.weights:
        return Path(args.weights)
    if args.run:
        return Path(args.run) / "weights.pt"
    raise ValueError("eval needs --weights FILE or --run FOLDER")


def cmd_eval(args: argparse.Namespace) -> int:
    from pydesc.evaluation.harness import evaluate
    from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
    from pydesc.learn.policy import QPolicy
    from pydesc.learn.weights import check_compatible, load_weights

    net, meta = load_weights(_weights_path(args))
    env_id = args.env or (meta.scenario if meta.scenario in ENV_CHOICES else "two-step-isolation")
    if (env_id.startswith("multi-step")) != (meta.kind == "multi-step"):
        raise ValueError(f"the weights are a {meta.kind} network; they cannot run {env_id}")
    descriptor = meta.descriptor
    if args.unknown_space is not None or args.descriptor_volume is not None:
        from dataclasses import replace

        descriptor = replace(
            descriptor,
            unknown_space=descriptor.unknown_space if args.unknown_space is None else args.unknown_space,
            volume=descriptor.volume if args.descriptor_volume is None else args.descriptor_volume,
        )
    check_compatible(meta, descriptor)
    category = args.category or meta.category or "bottle"
    overrides = {**_env_overrides(args, category), "descriptor": descriptor}
    # A network trained with its cameras aimed higher is tested the way it saw its scenes.
    trained_target_z = meta.provenance.get("config", {}).get("env", {}).get("camera_target_z")
    if args.camera_target_z is None and trained_target_z is not None:
        overrides["camera_target_z"] = trained_target_z
    assert isinstance(net, TwoStepQNet | MultiStepQNet)
    policy = QPolicy(net, name=f"q-network ({Path(_weights_path(args)).name})")
    result = evaluate(
        policy, env_id, episodes=args.episodes, seed=args.seed, progress=not args.no_progress, **overrides
    )
    _report(result, args)
    return 0


def add_eval(sub) -> None:
    p = sub.add_parser("eval", help="greedy evaluation of trained weights (success, 95%% interval, failures)")
    p.add_argument(
        "--weights",
        default=None,
        help="a weights file (pydesc train writes RUN/weights.pt) or a shipped name (e.g. bottle-isolation)",
    )
    p.add_argument("--run", default=None, help="a run folder (uses its weights.pt)")
    p.add_argument("--descriptor-volume", default=None, choices=["standard", "large"])
    p.add_argument("--unknown-space", default=None, action=argparse.BooleanOptionalAction)
    _env_options(p, None)
    p.set_defaults(func=cmd_eval)


def cmd_baseline(args: argparse.Namespace) -> int:
    from pydesc.evaluation.harness import evaluate

    policy: Any
    env_id = args.env or "two-step-isolation"
    if args.policy == "random":
        from pydesc.policies import UniformRandomPolicy

        policy = UniformRandomPolicy()
    else:
        from pydesc.baselines.shape_primitives import ShapePrimitivesPolicy

        policy = ShapePrimitivesPolicy.for_env(env_id)  # k-means k = 1 in isolation, 7 in clutter
    category = args.category or ("mug" if env_id.startswith("multi-step") else "bottle")
    result = evaluate(
        policy,
        env_id,
        episodes=args.episodes,
        seed=args.seed,
        progress=not args.no_progress,
        **_env_overrides(args, category),
    )
    _report(result, args)
    return 0


def add_baseline(sub) -> None:
    p = sub.add_parser("baseline", help="evaluate a baseline policy (random, shape-primitives)")
    p.add_argument("--policy", default="shape-primitives", choices=["random", "shape-primitives"])
    _env_options(p, "two-step-isolation")
    p.set_defaults(func=cmd_baseline)


# ----------------------------------------------------------------------------- plot
def cmd_plot(args: argparse.Namespace) -> int:
    from pydesc.learn.curves import plot_learning_curve

    run = Path(args.run)
    rows = read_metrics(run)
    if not rows:
        raise RunError(f"{run / METRICS_NAME} holds no finished round yet")
    out = Path(args.out) if args.out else run / "learning_curve.png"
    plot_learning_curve(rows, out, title=str(run.name))
    print(f"learning curve of {len(rows)} rounds written to {out.resolve()}")
    return 0


def add_plot(sub) -> None:
    p = sub.add_parser("plot", help="redraw a run's learning curve from its metrics.jsonl")
    p.add_argument("run", help="a run folder")
    p.add_argument("--out", default=None, help="PNG path (default RUN/learning_curve.png)")
    p.set_defaults(func=cmd_plot)


# ----------------------------------------------------------------------------- plan
def add_plan(sub) -> None:
    # Listed for `pydesc --help`; main() hands `pydesc plan ...` straight to pydesc.plan.plan_main.
    sub.add_parser("plan", help="rank grasps of real point clouds with trained weights; JSON for any robot")


def add_learning_commands(sub) -> None:
    from pydesc.cli_reproduce import add_reproduce

    for add in (add_train, add_eval, add_baseline, add_plot, add_plan, add_reproduce):
        add(sub)
