"""The trained policies behind the paper's results, trained (or resumed, or reused) on demand.

A *standard run* is named ``<category>-<variant>`` (``bottle-isolation``, ``mug-clutter-lv``,
``mug-regrasp``, ``mug-isolation-unknown`` …) plus the seed: :func:`run_config` turns the name,
a preset and a seed into a :class:`~pydesc.learn.config.TrainConfig`, and :func:`ensure_trained`
leaves ``<runs>/<name>-s<seed>/weights.pt`` behind — training from nothing, resuming a run that
was stopped (its checkpoint), or reusing a finished run whose ``config.json`` is the same. A
finished run trained with another config is an error, never silently overwritten.

Each run's wall-clock is the sum of its rounds' (:func:`run_wall_clock`, from ``metrics.jsonl``),
so the README can say what each result cost on this machine, resumed runs included.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydesc.learn.config import ConfigError, TrainConfig, preset
from pydesc.learn.runs import read_metrics
from pydesc.machine import machines_of

if TYPE_CHECKING:
    from pydesc.geometry import DescriptorConfig

__all__ = [
    "RUN_VARIANTS",
    "RunSpec",
    "TrainedRun",
    "ensure_trained",
    "find_trained",
    "config_suffix",
    "run_config",
    "run_folder",
    "run_started",
    "run_machines",
    "run_spec",
    "seeded_results",
    "variant_suffix",
]


@dataclass(frozen=True)
class RunSpec:
    """What distinguishes one standard run from another."""

    env_id: str
    category: str
    descriptor_volume: str = "standard"
    unknown_space: bool = False

    def descriptor(self) -> DescriptorConfig:
        """The descriptor configuration the run trains and is tested with."""
        from pydesc.geometry import DescriptorConfig

        return DescriptorConfig(volume=self.descriptor_volume, unknown_space=self.unknown_space)  # type: ignore[arg-type]


RUN_VARIANTS: dict[str, tuple[str, str, bool]] = {
    # variant → (environment, descriptor volume, unknown-space channels)
    "isolation": ("two-step-isolation", "standard", False),
    "clutter": ("two-step-clutter", "standard", False),
    "isolation-lv": ("two-step-isolation", "large", False),
    "clutter-lv": ("two-step-clutter", "large", False),
    "isolation-unknown": ("two-step-isolation", "standard", True),
    "regrasp": ("multi-step-isolation", "standard", False),
    "regrasp-lv": ("multi-step-isolation", "large", False),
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
    """Wall-clock of the run's rounds (:func:`run_wall_clock`)."""
    reused: bool
    """True when a finished run was found and nothing was trained now."""

    @property
    def trained_on(self) -> list[str]:
        """The machines that trained its rounds (:func:`run_machines`)."""
        return run_machines(self.run_dir)


def run_machines(run_dir: Path) -> list[str]:
    """The distinct machines (:func:`pydesc.machine.machine_signature`) that trained a run's
    finished rounds (:func:`pydesc.machine.machines_of` of its ``metrics.jsonl``)."""
    return machines_of(read_metrics(run_dir, skip_damaged=True))


def run_wall_clock(run_dir: Path) -> float:
    """Wall-clock of a run's finished rounds, from its ``metrics.jsonl`` (so a run stopped and
    resumed counts each round once; the part of a round that was killed and redone is not
    counted). Older runs without a per-round total count the sum of their phases."""
    total = 0.0
    for row in read_metrics(run_dir, skip_damaged=True):
        seconds = row.get("seconds")
        if isinstance(seconds, dict):  # a damaged row loses only its own time
            total += float(seconds.get("round", sum(seconds.values())))
    return total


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


def run_folder(name: str, preset_name: str, runs_dir: str | Path, seed: int, config: TrainConfig) -> Path:
    """``<runs_dir>/<name>-s<seed>``, with ``-r<rounds>`` for a run trained for another number of
    rounds than its preset's and ``-tl<N>`` for one with other temporary-place labels
    (``temporary_labels``), so such a run and the standard one sit side by side (a folder holding
    another config is refused, never overwritten)."""
    return Path(runs_dir) / f"{name}{config_suffix(name, preset_name, config, seed)}-s{seed}"


def config_suffix(name: str, preset_name: str, config: TrainConfig, seed: int = 0) -> str:
    """The :func:`variant_suffix` of ``config`` against the standard run ``name`` of the preset:
    ``-r<rounds>`` / ``-tl<N>`` for each value that differs from the standard one."""
    standard = run_config(name, preset_name, seed)
    return variant_suffix(
        None if config.rounds == standard.rounds else config.rounds,
        None if config.temporary_labels == standard.temporary_labels else config.temporary_labels,
    )


def variant_suffix(rounds: int | None, temporary_labels: int | None) -> str:
    """``-r<rounds>`` and ``-tl<N>`` for the values given (None: the preset's), in that order: the
    name part that sets a non-standard run's folder, and its results folder, apart."""
    return ("" if rounds is None else f"-r{rounds}") + (
        "" if temporary_labels is None else f"-tl{temporary_labels}"
    )


def seeded_results(results_dir: str, train_seed: int) -> str:
    """A default results folder, with ``-s<seed>`` added for a training seed other than 0: the
    committed results are seed 0's, and another seed's runs must not overwrite them."""
    return results_dir + (f"-s{train_seed}" if train_seed != 0 else "")


def find_trained(
    name: str, preset_name: str, runs_dir: str | Path, *, seed: int = 0, **changes: Any
) -> TrainedRun | None:
    """The finished standard run ``name`` in ``runs_dir``, or None if it is not (yet) there."""
    config = run_config(name, preset_name, seed, **changes)
    run_dir = run_folder(name, preset_name, runs_dir, seed, config)
    weights = run_dir / "weights.pt"
    if _check_folder(run_dir, config) and weights.is_file():
        return TrainedRun(name, run_dir, weights, config, run_wall_clock(run_dir), True)
    return None


def run_started(name: str, preset_name: str, runs_dir: str | Path, *, seed: int = 0, **changes: Any) -> bool:
    """True if ``runs_dir`` holds standard run ``name``'s folder with a run in it, finished or
    not (:func:`ensure_trained` would read or resume it rather than start one)."""
    config = run_config(name, preset_name, seed, **changes)
    return (run_folder(name, preset_name, runs_dir, seed, config) / "config.json").is_file()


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
    run_dir = run_folder(name, preset_name, runs_dir, seed, config)
    trainer = Trainer(config, run_dir, resume=_check_folder(run_dir, config), progress=progress)
    trainer.train()
    return TrainedRun(name, run_dir, run_dir / "weights.pt", config, run_wall_clock(run_dir), False)
