"""What an evaluation produces: per-episode records, the success rate with its Wilson interval, the
failure breakdown, and their JSON and markdown forms."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from pydesc.envs.multi_step import good_temporary_place
from pydesc.envs.stats import wilson_interval
from pydesc.evaluation.failures import FAILURE_CATEGORIES
from pydesc.files import write_text_atomic

__all__ = ["EpisodeRecord", "EvaluationResult", "comparison_markdown"]

SKIP_NO_GRASP = "no grasp candidates"
"""The environments' skip reason for a scene without candidates (the paper's "no grasp found")."""


@dataclass(frozen=True)
class EpisodeRecord:
    """One evaluated episode."""

    episode: int
    env_seed: int
    """Seed of the environment's scene sequence (the same for every policy)."""
    scene_draw: int
    """Draw index of the scene within that sequence (> 0 after skipped draws)."""
    scene_seed: int | None
    """Seed of the scene's layout and settling (two-step; None in multi-step)."""
    object_ids: tuple[str, ...]
    """Ids of the scene's objects (isolation: one)."""
    resting_face: str | None
    n_grasps: int
    n_places: int
    actions: tuple[int, ...]
    """Chosen action indices, in order."""
    action_kinds: tuple[str, ...]
    """``"grasp"``, ``"place"``, ``"temporary place"``, ``"final place"`` per action."""
    reward: float
    """Sum of the episode's rewards."""
    success: bool
    outcome: str
    """``"ok"`` or the failure category (:mod:`pydesc.evaluation.failures`)."""
    grasped_object_ids: tuple[str, ...]
    """Id of the object each successful grasp held (two-step; empty in multi-step)."""
    grasp_reasons: tuple[str, ...]
    place_reasons: tuple[str, ...]
    """Raw oracle reasons of every grasp / place, in order."""
    tilt_deg: float | None
    """Tilt of the last place (degrees), None without a place."""
    gap_m: float | None
    """Release gap of the last place (metres), None without a place."""
    temporary_places: int
    """Good temporary places (multi-step; 0 in two-step)."""
    seconds: float
    """Wall time of the episode, reset (scene build) included."""

    @classmethod
    def from_episode(
        cls,
        episode: int,
        info: dict[str, Any],
        actions: list[int],
        steps: list[dict[str, Any]],
        reward: float,
        outcome: str,
        seconds: float,
    ) -> EpisodeRecord:
        """Build the record from the reset ``info``, the step infos and the episode's totals."""
        ids = info.get("object_ids", (info.get("object_id"),))
        places = [s for s in steps if "place_reason" in s]
        last = places[-1] if places else {}
        return cls(
            episode=episode,
            env_seed=int(info["env_seed"]),
            scene_draw=int(info["scene_draw"]),
            scene_seed=None if info.get("scene_seed") is None else int(info["scene_seed"]),
            object_ids=tuple(str(i) for i in ids),
            resting_face=info.get("resting_face"),
            n_grasps=int(info.get("n_grasps", 0)),
            n_places=int(info.get("n_places", 0)),
            actions=tuple(actions),
            action_kinds=tuple(str(s.get("action_kind")) for s in steps),
            reward=float(reward),
            success=outcome == "ok",
            outcome=outcome,
            grasped_object_ids=tuple(
                str(s["object_id"])
                for s in steps
                if s.get("grasp_success") and s.get("object_id") is not None
            ),
            grasp_reasons=tuple(str(s["grasp_reason"]) for s in steps if "grasp_reason" in s),
            place_reasons=tuple(str(s["place_reason"]) for s in places),
            tilt_deg=None if last.get("tilt_deg") is None else float(last["tilt_deg"]),
            gap_m=None if last.get("gap_m") is None else float(last["gap_m"]),
            temporary_places=sum(good_temporary_place(s) for s in steps),
            seconds=float(seconds),
        )


@dataclass
class EvaluationResult:
    """A (possibly partial) evaluation of one policy in one environment."""

    policy: str
    env_id: str
    env_overrides: dict[str, Any]
    seed: int
    episodes_requested: int
    records: list[EpisodeRecord] = field(default_factory=list)
    skipped_scenes: Counter[str] = field(default_factory=Counter)
    """Scene draws the environment skipped before an episode, by reason (not episodes)."""
    complete: bool = False
    """False while running and in a partial result written after an error."""
    error: str | None = None

    @classmethod
    def start(
        cls, policy: str, env_id: str, overrides: dict[str, Any], seed: int, episodes: int
    ) -> EvaluationResult:
        return cls(policy, env_id, dict(overrides), seed, episodes)

    def add(self, record: EpisodeRecord, skipped: Counter[str]) -> None:
        self.records.append(record)
        self.skipped_scenes.update(skipped)

    # ------------------------------------------------------------------ summary
    @property
    def episodes(self) -> int:
        """Episodes evaluated (the denominator of :attr:`rate`)."""
        return len(self.records)

    @property
    def successes(self) -> int:
        return sum(r.success for r in self.records)

    @property
    def rate(self) -> float:
        return self.successes / self.episodes if self.records else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        """95 % Wilson score interval of :attr:`rate`."""
        return wilson_interval(self.successes, self.episodes)

    @property
    def mean_reward(self) -> float:
        return sum(r.reward for r in self.records) / self.episodes if self.records else 0.0

    @property
    def no_grasp_found(self) -> int:
        """Scenes skipped because no candidate was found (the paper's separate count)."""
        return int(self.skipped_scenes.get(SKIP_NO_GRASP, 0))

    @property
    def failures(self) -> dict[str, int]:
        """Failed episodes by category: every standard category (zeros included, report order),
        then any ``"other: …"`` reason."""
        counts = Counter(r.outcome for r in self.records if not r.success)
        table = {c: int(counts.pop(c, 0)) for c in FAILURE_CATEGORIES}
        table.update(sorted(counts.items()))
        return table

    def summary(self) -> dict[str, Any]:
        lo, hi = self.interval
        return {
            "successes": self.successes,
            "episodes": self.episodes,
            "rate": self.rate,
            "interval_95": [lo, hi],
            "mean_reward": self.mean_reward,
            "no_grasp_found_scenes": self.no_grasp_found,
            "mean_episode_seconds": sum(r.seconds for r in self.records) / max(1, self.episodes),
        }

    # ------------------------------------------------------------------ output
    def to_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "env_id": self.env_id,
            "env_overrides": self.env_overrides,
            "seed": self.seed,
            "episodes_requested": self.episodes_requested,
            "complete": self.complete,
            "error": self.error,
            "summary": self.summary(),
            "failures": self.failures,
            "skipped_scenes": dict(self.skipped_scenes),
            "records": [asdict(r) for r in self.records],
        }

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` to ``path`` atomically (a reader never sees half a file)."""
        # Overrides may hold objects (a custom pool): their repr is the honest record.
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1, default=repr))

    def to_markdown(self) -> str:
        """The result as a two-column markdown table, failures included (zeros left out)."""
        lo, hi = self.interval
        rows = [
            ("policy", self.policy),
            ("environment", self.env_id + _overrides_text(self.env_overrides)),
            ("success", f"{self.successes}/{self.episodes} = {self.rate:.2f}"),
            ("95% Wilson interval", f"[{lo:.2f}, {hi:.2f}]"),
            ("mean reward", f"{self.mean_reward:.3f}"),
            ("no grasp found (scenes skipped)", str(self.no_grasp_found)),
        ]
        rows += [(f"failed: {c}", str(n)) for c, n in self.failures.items() if n]
        if not self.complete:
            rows.append(("status", f"partial ({self.episodes}/{self.episodes_requested}): {self.error}"))
        lines = ["| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
        return "\n".join(lines)


def _overrides_text(overrides: dict[str, Any]) -> str:
    shown = ", ".join(f"{k}={v}" for k, v in sorted(overrides.items()) if k != "pool")
    return f" ({shown})" if shown else ""


def comparison_markdown(results: Sequence[EvaluationResult]) -> str:
    """One markdown table, a row per result: success, interval, mean reward, skipped scenes and a
    column per failure category that occurs in any row."""
    categories = [c for c in _all_categories(results) if any(r.failures.get(c, 0) for r in results)]
    head = ["policy", "env", "success", "rate", "95% CI", "mean reward", "no grasp found"] + categories
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        lo, hi = r.interval
        cells = [
            r.policy,
            r.env_id,
            f"{r.successes}/{r.episodes}",
            f"{r.rate:.2f}",
            f"[{lo:.2f}, {hi:.2f}]",
            f"{r.mean_reward:.3f}",
            str(r.no_grasp_found),
        ] + [str(r.failures.get(c, 0)) for c in categories]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _all_categories(results: Sequence[EvaluationResult]) -> list[str]:
    seen: dict[str, None] = {}
    for r in results:
        seen.update(dict.fromkeys(r.failures))
    return list(seen)
