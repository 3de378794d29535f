"""Evaluated cells, reused when their JSON is already on disk, and the tables and plots of them.

A *cell* is one policy evaluated greedily in one environment on the shared test scenes
(:func:`pydesc.evaluation.evaluate_many`). Its per-episode JSON goes to
``<episodes_dir>/<policy>.json``; when that file is complete and was made with the same
environment, overrides, seed and episode count — and, for a policy loaded from a weights file,
the same file (its SHA-256 in ``<policy>.weights-sha256`` beside it) — the cell is read back
instead of re-run, so a reproduction that was interrupted picks up where it stopped and a
retrained run is evaluated afresh.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from pydesc.evaluation.harness import evaluate_many
from pydesc.files import write_text_atomic
from pydesc.machine import machine_signature
from pydesc.policies import Policy

__all__ = ["Cell", "evaluate_cells", "write_csv", "write_json"]


@dataclass(frozen=True)
class Cell:
    """One evaluated policy: its counts and 95 % Wilson interval."""

    policy: str
    env_id: str
    successes: int
    episodes: int
    rate: float
    interval: tuple[float, float]
    failures: dict[str, int]
    no_grasp_found_scenes: int
    seconds: float
    """Wall-clock of the evaluation that produced it, also when the cell is read back (0 when
    that evaluation predates the recorded seconds)."""
    by_temporary_places: dict[str, list[int]] = field(default_factory=dict)
    """Multi-step: temporary places used → ``[episodes, successes]`` (keys are strings: JSON)."""
    read_back: bool = False
    """Read back from the episodes file of an earlier call instead of evaluated by this one."""
    evaluated_on: str | None = None
    """The machine of the evaluation that produced it (:func:`pydesc.machine.machine_signature`),
    also when read back; ``None`` where that evaluation predates the record (2026-12-21)."""

    @classmethod
    def from_result_dict(
        cls,
        d: dict[str, Any],
        seconds: float = 0.0,
        read_back: bool = False,
        evaluated_on: str | None = None,
    ) -> Cell:
        s = d["summary"]
        records = d.get("records", [])
        return cls(
            d["policy"],
            d["env_id"],
            int(s["successes"]),
            int(s["episodes"]),
            float(s["rate"]),
            (float(s["interval_95"][0]), float(s["interval_95"][1])),
            {k: int(v) for k, v in d.get("failures", {}).items()},
            int(s.get("no_grasp_found_scenes", 0)),
            seconds,
            _by_temporary_places(records),
            read_back,
            evaluated_on,
        )

    @property
    def mean_temporary_places(self) -> float:
        """Temporary places per episode (0 for two-step cells)."""
        n = sum(episodes for episodes, _ in self.by_temporary_places.values())
        used = sum(int(k) * episodes for k, (episodes, _) in self.by_temporary_places.items())
        return used / n if n else 0.0

    def to_dict(self) -> dict[str, Any]:
        """The fields and ``mean_temporary_places``, for the results JSON."""
        return asdict(self) | {"mean_temporary_places": self.mean_temporary_places}

    def text(self) -> str:
        """``0.84 [0.80, 0.88]``."""
        return rate_text(self.rate, self.interval)


def rate_text(rate: float, interval: Sequence[float]) -> str:
    """``0.84 [0.80, 0.88]``: a success rate with its 95 % interval (also for cells read from
    a results JSON, whose intervals are lists)."""
    return f"{rate:.2f} [{interval[0]:.2f}, {interval[1]:.2f}]"


def _by_temporary_places(records: list[dict[str, Any]]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for r in records:
        row = out.setdefault(str(int(r.get("temporary_places", 0))), [0, 0])
        row[0] += 1
        row[1] += int(bool(r.get("success")))
    return dict(sorted(out.items(), key=lambda kv: int(kv[0])))


def _overrides_json(overrides: dict[str, Any]) -> Any:
    # The evaluation JSON stores overrides with default=repr; compare in that same form.
    return json.loads(json.dumps(overrides, default=repr))


def _sidecar(path: Path, suffix: str) -> Path:
    # Beside the episodes file: ".weights-sha256" (which weights made it), ".eval-seconds" and
    # ".machine" (so a cell read back on a later call keeps the wall-clock and the machine of the
    # evaluation that made it).
    return path.with_name(path.stem + suffix)


def _stored_seconds(path: Path) -> float:
    try:
        seconds = float(_sidecar(path, ".eval-seconds").read_text())
    except (OSError, ValueError):
        return 0.0  # evaluated before the seconds were recorded (or the file is unreadable)
    return seconds if math.isfinite(seconds) and seconds >= 0.0 else 0.0


def _stored_machine(path: Path) -> str | None:
    try:
        return _sidecar(path, ".machine").read_text().strip() or None
    except OSError:
        return None  # evaluated before the machine was recorded (or the file is unreadable)


def _cached(
    path: Path, env_id: str, overrides: dict[str, Any], episodes: int, seed: int, fingerprint: str | None
) -> Cell | None:
    if not path.is_file():
        return None
    stored = _sidecar(path, ".weights-sha256")
    if (stored.read_text().strip() if stored.is_file() else None) != fingerprint:
        return None  # made with other weights (or none recorded): evaluate again
    try:
        d = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None  # unreadable: evaluate again (the file is rewritten atomically)
    same = (
        d.get("complete")
        and d.get("env_id") == env_id
        and d.get("seed") == seed
        and d.get("episodes_requested") == episodes
        and d.get("env_overrides") == _overrides_json(overrides)
    )
    if not same:
        return None
    return Cell.from_result_dict(d, _stored_seconds(path), read_back=True, evaluated_on=_stored_machine(path))


def _fingerprint(policy: Policy) -> str | None:
    value = getattr(policy, "fingerprint", None)
    return value if isinstance(value, str) else None


def evaluate_cells(
    policies: Sequence[Policy],
    env_id: str,
    episodes_dir: str | Path,
    *,
    episodes: int,
    seed: int,
    progress: bool = True,
    **overrides: Any,
) -> dict[str, Cell]:
    """Each policy's cell (policy name → :class:`Cell`): read back where possible, the rest
    evaluated together on the same scenes."""
    episodes_dir = Path(episodes_dir)
    cells: dict[str, Cell] = {}
    todo = []
    for policy in policies:
        cell = _cached(
            episodes_dir / f"{policy.name}.json", env_id, overrides, episodes, seed, _fingerprint(policy)
        )
        if cell is None:
            todo.append(policy)
        else:
            cells[policy.name] = cell
    if todo:
        t0 = time.perf_counter()
        comparison = evaluate_many(
            todo, env_id, episodes=episodes, seed=seed, json_dir=episodes_dir, progress=progress, **overrides
        )
        seconds = time.perf_counter() - t0
        machine = machine_signature()
        for result in comparison.results:
            cells[result.policy] = Cell.from_result_dict(result.to_dict(), seconds, evaluated_on=machine)
        for policy in todo:
            episodes_file = episodes_dir / f"{policy.name}.json"
            write_text_atomic(_sidecar(episodes_file, ".eval-seconds"), f"{seconds:.3f}\n")
            write_text_atomic(_sidecar(episodes_file, ".machine"), f"{machine}\n")
            stored = _sidecar(episodes_file, ".weights-sha256")
            fingerprint = _fingerprint(policy)
            if fingerprint is None:
                stored.unlink(missing_ok=True)
            else:
                write_text_atomic(stored, f"{fingerprint}\n")
    return {p.name: cells[p.name] for p in policies}


def shown_path(path: str | Path) -> str:
    """``path`` as a result file records it: relative to the working directory when it lies
    under it (``runs/reproduce/mug-isolation-s0``), so committed results do not carry the
    absolute paths of the machine that made them; else as given."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def write_json(path: str | Path, data: Any) -> Path:
    return write_text_atomic(path, json.dumps(data, indent=1, default=repr) + "\n")


def read_earlier(path: Path, wanted: dict[str, Any], option: str) -> dict[str, Any]:
    """The results JSON at ``path`` that ``option`` (``keep_cells``, ``keep_curves``) may carry
    entries over from: ``{}`` if it is missing, a ``ValueError`` if it is not valid JSON or was
    made with a setting other than ``wanted`` (naming the setting)."""
    if not path.is_file():
        return {}
    try:
        earlier = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{option}: {path} is not valid JSON ({exc}); move it away to start anew") from None
    for key, value in wanted.items():
        if earlier.get(key) != value:
            raise ValueError(
                f"{option}: {path} was made with {key} = {earlier.get(key)!r}, this call has "
                f"{value!r}; its results are not comparable (move it away, or match the setting)"
            )
    return earlier


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]]) -> Path:
    text = io.StringIO(newline="")
    # Every key of every row, in order of first appearance: rows carried over from an older
    # results file can lack a field added since (``evaluated_on``); theirs is left empty.
    fieldnames = list(dict.fromkeys(k for row in rows for k in row))
    writer = csv.DictWriter(text, fieldnames=fieldnames)
    writer.writeheader()
    writer.writerows(rows)
    return write_text_atomic(path, text.getvalue())
