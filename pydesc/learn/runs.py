"""Run folders on disk: ``config.json``, ``checkpoint.pt``, ``metrics.jsonl``, ``learning_curve.png``.

Every file is written atomically (a temporary file, fsync, ``os.replace``), so a run killed at any
moment leaves either the previous round's files or the new ones, never half a file. A checkpoint
is a plain dict of tensors, numbers and strings read back with ``torch.load(weights_only=True)``
(no pickled code runs); any problem reading it raises :class:`CheckpointError` naming the file.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydesc.files import write_bytes_atomic, write_text_atomic
from pydesc.learn.config import ConfigError, TrainConfig

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "CheckpointError",
    "METRICS_NAME",
    "ROUND_NETWORKS_DIR",
    "RunError",
    "load_round_networks",
    "read_checkpoint",
    "read_metrics",
    "round_network_name",
    "round_networks",
    "start_run_folder",
    "write_round",
]

CHECKPOINT_FORMAT = 1
CHECKPOINT_NAME = "checkpoint.pt"
METRICS_NAME = "metrics.jsonl"
ROUND_NETWORKS_DIR = "round-networks"
"""Sub-folder with every finished round's network (``round-NN.pt``, float16 weights files)."""


class RunError(RuntimeError):
    """A run folder that cannot be started or resumed as asked."""


class CheckpointError(RunError):
    """A checkpoint that is missing, truncated, corrupt or from another run."""


def round_network_name(round_index: int) -> str:
    """File name of round ``round_index``'s network in :data:`ROUND_NETWORKS_DIR`."""
    return f"round-{round_index:02d}.pt"


def round_networks(run_dir: Path) -> dict[int, Path]:
    """``{round: weights file}`` of the round networks ``run_dir`` holds (none for a run
    trained before they were kept, 2026-12-22), in round order."""
    found = {}
    for path in (Path(run_dir) / ROUND_NETWORKS_DIR).glob("round-*.pt"):
        digits = path.stem.removeprefix("round-")
        if digits.isdigit():
            found[int(digits)] = path
    return dict(sorted(found.items()))


def load_round_networks(run_dir: Path, rounds: Sequence[int]) -> dict[int, Any]:
    """``{round: network}`` of ``rounds`` from ``run_dir``'s round networks, each file read once.
    A :class:`CheckpointError` names the rounds without a kept file, or the file that does not
    load. Shared by ``export="mean-of-last"`` and ``benchmarks/checkpoint_networks.py``."""
    from pydesc.learn.weights import WeightsError, load_weights

    kept = round_networks(run_dir)
    missing = sorted(set(rounds) - set(kept))
    if missing:
        raise CheckpointError(
            f"{Path(run_dir) / ROUND_NETWORKS_DIR}: no network kept for round(s) {missing}; "
            f"kept: {list(kept)}"
        )
    try:
        return {r: load_weights(kept[r])[0] for r in rounds}
    except WeightsError as exc:
        raise CheckpointError(str(exc)) from exc


def start_run_folder(run_dir: Path, config: TrainConfig) -> None:
    """Create ``run_dir`` with its ``config.json``; refuse a folder that already holds a run."""
    if (run_dir / CHECKPOINT_NAME).exists() or (run_dir / METRICS_NAME).exists():
        raise RunError(
            f"run folder {run_dir} already holds a run; pass --resume to continue it or choose another folder"
        )
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(run_dir / "config.json", json.dumps(config.to_dict(), indent=2) + "\n")


def read_checkpoint(run_dir: Path, config: TrainConfig) -> dict[str, Any] | None:
    """The latest checkpoint of the run in ``run_dir`` (``None`` if no round has finished), after
    checking that the folder's ``config.json`` and the checkpoint both belong to ``config``."""
    cfg_path = run_dir / "config.json"
    if not cfg_path.exists():
        raise RunError(f"cannot resume: {cfg_path} does not exist (not a run folder?)")
    if TrainConfig.load(cfg_path) != config:
        raise RunError(f"cannot resume: the configuration differs from the run's {cfg_path}")
    path = run_dir / CHECKPOINT_NAME
    if not path.exists():
        return None
    import torch  # here, not at the top: reading metrics (reports, curves) needs no torch

    try:
        ck = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # truncated zip, bad pickle, ...: name the file, not the internals
        raise CheckpointError(
            f"checkpoint {path} is unreadable ({type(exc).__name__}: {str(exc)[:200]}); "
            "it is corrupt or truncated — delete it to restart the run from round 0"
        ) from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"checkpoint {path} has an unknown format")
    # Compared as configs, not dicts: a checkpoint written before a field with a default existed
    # belongs to the same run.
    try:
        same = TrainConfig.from_dict(ck.get("config")) == config
    except ConfigError:
        same = False
    if not same:
        raise CheckpointError(f"checkpoint {path} belongs to another configuration")
    if not isinstance(ck.get("round"), int) or not isinstance(ck.get("metrics"), str):
        raise CheckpointError(f"checkpoint {path} lacks its round index or metrics")
    return ck


def read_metrics(run_dir: Path, *, skip_damaged: bool = False) -> list[dict[str, Any]]:
    """The rows of a run's ``metrics.jsonl``, one per finished round, in order.

    A missing file or a line that is not a JSON object raises :class:`RunError` naming the file
    and line, since a curve or result drawn from a damaged file would be silently wrong. With
    ``skip_damaged`` (for bookkeeping such as a run's wall-clock or machines, where a lost row
    should cost only its own figure) a missing file gives no rows and a damaged line is skipped.
    """
    path = run_dir / METRICS_NAME
    if not path.is_file():
        if skip_damaged:
            return []
        raise RunError(f"{path} does not exist: is {run_dir} a run folder with a finished round?")
    rows: list[dict[str, Any]] = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            row = None
        if isinstance(row, dict):
            rows.append(row)
        elif not skip_damaged:
            raise RunError(
                f"{path}:{n} is not a JSON object: the file is damaged "
                f"(the run's {CHECKPOINT_NAME} keeps a copy of every round's metrics)"
            )
    return rows


def write_round(run_dir: Path, state: dict[str, Any], metrics: Sequence[dict[str, Any]], title: str) -> None:
    """Checkpoint ``state`` (network, optimizer, replay, round, config), then rewrite
    ``metrics.jsonl`` from ``metrics`` and redraw ``learning_curve.png``."""
    import torch

    ck = {"format": CHECKPOINT_FORMAT, **state, "metrics": json.dumps(list(metrics))}
    write_bytes_atomic(run_dir / CHECKPOINT_NAME, lambda f: torch.save(ck, f))
    write_text_atomic(run_dir / METRICS_NAME, "".join(json.dumps(m) + "\n" for m in metrics))
    try:
        from pydesc.learn.curves import plot_learning_curve

        plot_learning_curve(metrics, run_dir / "learning_curve.png", title=title)
    except Exception as exc:  # a plot must never lose a round
        print(f"pydesc: warning: learning curve not drawn: {exc}")
