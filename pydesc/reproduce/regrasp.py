"""The multi-step (regrasp) result: mugs in isolation, final place upright into the box.

Trains (or reuses) the standard run ``mug-regrasp`` (the multi-step environment with the paper's
Sarsa, :mod:`pydesc.reproduce.training`; ``run_name="mug-regrasp-lv"`` for the same with the LV
descriptor volume, ours), evaluates it greedily on ``episodes`` test scenes, and
draws its learning curve like the paper's right-hand plot: per round, the fraction of training
episodes that ended in a successful final place and the non-goal (temporary) places per episode.

Written to ``<out_dir>/``: ``regrasp.md``, ``regrasp.json``, ``regrasp_curve.png`` and the
per-episode JSON under ``episodes/``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from pydesc.files import save_figure, write_text_atomic
from pydesc.learn.config import MULTI_STEP_CHECKS
from pydesc.learn.runs import read_metrics
from pydesc.machine import describe_machine, machines_of
from pydesc.reproduce.cells import evaluate_cells, shown_path, write_json
from pydesc.reproduce.paper import PAPER_REGRASP_MUG
from pydesc.reproduce.training import ensure_trained, run_spec

__all__ = ["plot_regrasp_curve", "reproduce_regrasp"]


def reproduce_regrasp(
    *,
    preset_name: str = "laptop",
    episodes: int = 300,
    seed: int = 0,
    train_seed: int = 0,
    place_mode: str = "static",
    runs_dir: str | Path = "runs/reproduce",
    out_dir: str | Path = "results/regrasp",
    progress: bool = True,
    run_name: str = "mug-regrasp",
    rounds: int | None = None,
    temporary_labels: int | None = None,
) -> dict[str, Any]:
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.policy import QPolicy
    from pydesc.policies import Policy, UniformRandomPolicy

    spec = run_spec(run_name)
    if spec.env_id != "multi-step-isolation" or spec.category != "mug":
        raise ValueError(f"invalid argument `run_name`: {run_name!r} is not a multi-step mug run")
    t0 = time.perf_counter()
    out = Path(out_dir)
    if rounds is not None and rounds < 1:
        raise ValueError(f"invalid argument `rounds`: {rounds}; want at least 1 training round")
    # Another round count or temporary-place labelling than the preset's trains into its own
    # folder (``<run>-r<rounds>-tl<N>-s<seed>``, :func:`~pydesc.reproduce.training.run_folder`).
    changes: dict[str, Any] = {} if rounds is None else {"rounds": rounds}
    if temporary_labels is not None:
        changes["temporary_labels"] = temporary_labels
    run = ensure_trained(run_name, preset_name, runs_dir, seed=train_seed, progress=progress, **changes)
    # Tested in the environment it was trained in (the paper's place checks, unless the preset
    # says), less its training-only settings: the paper's 200 candidate samples, not training's 100.
    test_env = {**run.config.test_env(), "place_mode": place_mode}
    checks = {k: test_env[k] for k in MULTI_STEP_CHECKS if k in test_env}
    # ... and with the descriptors it was trained on (given only when not the default, so the
    # standard run's saved episodes stay valid).
    descriptor = spec.descriptor()
    overrides: dict[str, Any] = {} if descriptor == DescriptorConfig() else {"descriptor": descriptor}
    policies: list[Policy] = [QPolicy.from_weights(run.weights, "trained-regrasp"), UniformRandomPolicy()]
    cells = evaluate_cells(
        policies,
        "multi-step-isolation",
        out / "episodes",
        episodes=episodes,
        seed=seed,
        progress=progress,
        **test_env,
        **overrides,
    )
    metrics = read_metrics(run.run_dir)
    plot_regrasp_curve(metrics, out / "regrasp_curve.png")
    learned, random = cells["trained-regrasp"], cells["random"]
    machine, trained_on = describe_machine(), machines_of(metrics)  # metrics: read above
    document = {
        "preset": preset_name,
        "episodes": episodes,
        "seed": seed,
        "place_mode": place_mode,
        "checks": checks,
        "paper": PAPER_REGRASP_MUG,
        "learned": learned.to_dict(),
        "random": random.to_dict(),
        "train_seconds": run.train_seconds,
        "wall_clock_seconds": time.perf_counter() - t0,
        "machine": machine,
        "trained_on": trained_on,
        "run": run_name,
        "rounds": run.config.rounds,
        "temporary_labels": run.config.temporary_labels,
        "descriptor_volume": spec.descriptor_volume,
        "run_dir": shown_path(run.run_dir),
        "config": run.config.to_dict(),
    }
    write_json(out / "regrasp.json", document)
    header = (
        "| policy | success (final place upright in the box) | 95% interval "
        "| temporary places / episode | paper |"
    )
    rows = [
        ("trained (regrasp)", learned, f"{PAPER_REGRASP_MUG:.2f}"),
        ("random", random, "—"),
    ]
    lines = [
        f"Multi-step mugs in isolation (run `{run_name}`, {spec.descriptor_volume} descriptor volume, "
        f"{run.config.rounds} training rounds"
        + (
            f", good temporary places labelled by a lookahead over {run.config.temporary_labels} next grasps"
            if run.config.temporary_labels
            else ""
        )
        + "), "
        f"test objects, {episodes} greedy episodes, `{place_mode}` places, preset `{preset_name}`; "
        "place checks: " + ", ".join(f"`{k}={v}`" for k, v in checks.items()) + ".",
        "",
        header,
        "|---|---|---|---|---|",
    ] + [
        f"| {label} | {c.successes}/{c.episodes} = {c.rate:.2f} | [{c.interval[0]:.2f}, "
        f"{c.interval[1]:.2f}] | {c.mean_temporary_places:.2f} | {paper} |"
        for label, c, paper in rows
    ]
    used = ", ".join(f"{k} → {n_succ}/{n_ep}" for k, (n_ep, n_succ) in learned.by_temporary_places.items())
    lines += [
        "",
        f"Trained policy by the number of temporary places it used (number → successes/episodes): {used}.",
        "",
        f"Evaluated on {learned.evaluated_on or 'a machine not recorded'}; trained on "
        + "; ".join(trained_on)
        + ".",
    ]
    write_text_atomic(out / "regrasp.md", "\n".join(lines) + "\n")
    return document


def plot_regrasp_curve(metrics: list[dict[str, Any]], path: str | Path) -> Path:
    """Successful final places and temporary (non-goal) places per training episode, per round."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    rounds = [m["round"] for m in metrics]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(rounds, [m["train_success"] for m in metrics], "o-", label="successful final places / episode")
    ax.plot(
        rounds,
        [m.get("temporary_places_per_episode", 0.0) for m in metrics],
        "s-",
        label="non-goal (temporary) places / episode",
    )
    if any(m.get("probe_episodes") for m in metrics):
        ax.plot(rounds, [m["probe_success"] for m in metrics], "^:", label="greedy probe success")
    ax.set_xlabel("round")
    ax.set_ylabel("per training episode")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("multi-step mugs in isolation (regrasp)")
    fig.tight_layout()
    return save_figure(fig, path)
