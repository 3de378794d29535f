"""The trained policies behind the paper's results, trained (or resumed, or reused) on demand.

A *standard run* is named ``<category>-<variant>`` (``bottle-isolation``, ``mug-clutter-lv``,
``mug-regrasp``, ``mug-isolation-unknown`` …) plus the seed: :func:`run_config` turns the name,
a preset and a seed into a :class:`~pydesc.learn.config.TrainConfig`, and :func:`ensure_trained`
leaves ``<runs>/<name>-s<seed>/weights.pt`` behind — training from nothing, resuming a run that
was stopped (its checkpoint), or reusing a finished run whose ``config.json`` is the same. A
finished run trained with another config is an error, never silently overwritten.

Wall-clock is recorded per run in ``timing.json`` (summed over resumed pieces), so the README can
say what each result cost on this machine.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydesc.learn.config import ConfigError, TrainConfig, preset

__all__ = [
    "RUN_VARIANTS",
    "RunSpec",
    "TrainedRun",
    "ensure_trained",
    "find_trained",
    "run_config",
    "run_spec",
]


@dataclass(frozen=True)
class RunSpec:
    """What distinguishes one standard run from another."""

    env_id: str
    category: str
    descriptor_volume: str = "standard"
    unknown_space: bool = False


RUN_VARIANTS: dict[str, tuple[str, str, bool]] = {
    # variant → (environment, descriptor volume, unknown-space channels)
    "isolation": ("two-step-isolation", "standard", False),
    "clutter": ("two-step-clutter", "standard", False),
    "isolation-lv": ("two-step-isolation", "large", False),
    "clutter-lv": ("two-step-clutter", "large", False),
    "isolation-unknown": ("two-step-isolation", "standard", True),
    "regrasp": ("multi-step-isolation", "standard", False),
}


def run_spec(name: str) -> RunSpec:
    """The spec of ``<category>-<variant>``; ``ConfigError`` naming the valid names otherwise."""
    category, _, variant = name.partition("-")
    if category not in ("bottle", "mug") or variant not in RUN_VARIANTS:
        valid = [f"{c}-{v}" for c in ("bottle", "mug") for v in RUN_VARIANTS]
        raise ConfigError(f"unknown standard run {name!r}; expected one of {valid}")
    env_id, volume, unknown = RUN_VARIANTS[variant]
    return RunSpec(env_id, category, volume, unknown)


def run_config(name: str, preset_name: str, seed: int = 0, **changes: Any) -> TrainConfig:
    """The config of standard run ``name`` under ``preset_name`` with ``seed`` (and ``changes``)."""
    spec = run_spec(name)
    base = preset(preset_name, spec.env_id)
    env = {**base.env, **changes.pop("env", {}), "category": spec.category}
    return base.replace(
        env=env,
        descriptor_volume=spec.descriptor_volume,
        unknown_space=spec.unknown_space,
        seed=seed,
        **changes,
    )


@dataclass
class TrainedRun:
    name: str
    run_dir: Path
    weights: Path
    config: TrainConfig
    train_seconds: float
    """Wall-clock spent training this run, summed over its pieces (``timing.json``)."""
    reused: bool
    """True when a finished run was found and nothing was trained now."""


def _timing(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "timing.json"
    if path.is_file():
        try:
            return dict(json.loads(path.read_text()))
        except (json.JSONDecodeError, TypeError, ValueError):
            pass  # a damaged timing file loses only the record, never the run
    return {"train_seconds": 0.0, "pieces": 0}


def _check_folder(run_dir: Path, config: TrainConfig) -> bool:
    """True if ``run_dir`` holds a run of ``config`` (finished or not), False if it holds none;
    ``ConfigError`` if it holds a run of another config."""
    config_file = run_dir / "config.json"
    if not config_file.is_file():
        return False
    try:
        stored = TrainConfig.load(config_file)
    except ConfigError as exc:
        raise ConfigError(f"run folder {run_dir}: {exc}; move it away to retrain") from None
    if stored != config:
        raise ConfigError(
            f"run folder {run_dir} holds a run with another config (preset or code changed?); "
            "move it away, or pass another runs folder"
        )
    return True


def find_trained(
    name: str, preset_name: str, runs_dir: str | Path, *, seed: int = 0, **changes: Any
) -> TrainedRun | None:
    """The finished standard run ``name`` in ``runs_dir``, or None if it is not (yet) there."""
    config = run_config(name, preset_name, seed, **changes)
    run_dir = Path(runs_dir) / f"{name}-s{seed}"
    weights = run_dir / "weights.pt"
    if _check_folder(run_dir, config) and weights.is_file():
        return TrainedRun(name, run_dir, weights, config, _timing(run_dir)["train_seconds"], True)
    return None


def ensure_trained(
    name: str,
    preset_name: str,
    runs_dir: str | Path,
    *,
    seed: int = 0,
    progress: bool = True,
    **changes: Any,
) -> TrainedRun:
    """Train standard run ``name`` into ``<runs_dir>/<name>-s<seed>`` unless it is done already."""
    from pydesc.learn.sarsa import Trainer

    found = find_trained(name, preset_name, runs_dir, seed=seed, **dict(changes))
    if found is not None:
        return found
    config = run_config(name, preset_name, seed, **changes)
    run_dir = Path(runs_dir) / f"{name}-s{seed}"
    t0 = time.perf_counter()
    trainer = Trainer(config, run_dir, resume=_check_folder(run_dir, config), progress=progress)
    trainer.train()
    timing = _timing(run_dir)
    timing["train_seconds"] = float(timing["train_seconds"]) + time.perf_counter() - t0
    timing["pieces"] = int(timing["pieces"]) + 1
    (run_dir / "timing.json").write_text(json.dumps(timing, indent=1) + "\n")
    return TrainedRun(name, run_dir, run_dir / "weights.pt", config, float(timing["train_seconds"]), False)
