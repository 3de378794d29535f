"""Anatomy of a two-step run's failed episodes: for each, what was grasped and where it was put,
what the place check saw, and whether the episode could have been won — with the same grasp and
another place, or with another grasp of the same scene. Issue 6 asks why a cell falls short of
the paper (bottle isolation: 0.98 pooled over four draws against the paper's 1.00): a learned
policy that picks a wrong place for a good grasp needs more or better training; one whose scenes
have no winning (grasp, place) pair at all is bounded by the action sets or the checks.

The network is a run's mean-of-last export (``--average``, default rounds 7–11: Table 1's), played
greedily on the same test scenes as its Table 1 cell (same seed, episode count and environment
settings: the success count matches the cell's). At each place the policy is about to lose, the
privileged oracles are asked (the episode itself is not changed): the reward of every place for
the held grasp (:meth:`TwoStepEnv.all_place_rewards`) and of every candidate grasp of the scene
(:meth:`TwoStepEnv.hindsight_grasp`).

Grasp kinds are read against the true object pose: ``top`` (approach within 30° of the object's
−up), ``bottom`` (within 30° of +up), else ``side``, with ``axis up`` / ``axis down`` / ``axis
across`` for the hand axis of a side grasp against the object's up (within 30°).

Run:  python benchmarks/place_failures.py runs/reproduce/bottle-isolation-s0 [--episodes 300] [--camera-target-z 0.08]
      python benchmarks/place_failures.py runs/reproduce/bottle-isolation-s1 --env two-step-clutter
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is not a package
from checkpoint_networks import averaged_policy, env_overrides, parse_round_list  # noqa: E402

_COS_30 = float(np.cos(np.radians(30.0)))


def place_name(place_id: int) -> str:
    """``"side 8 cm"``: the family and grasp-frame height of a two-step place slot."""
    from pydesc.sim.places import two_step_place_slot

    family, height = two_step_place_slot(place_id)
    return f"{family} {round(100.0 * height)} cm"


def grasp_kind(T_world_hand: np.ndarray, T_world_object: np.ndarray) -> str:
    """``top`` / ``bottom`` / ``side (axis up|down|across)`` of a hand against the object's up."""
    up = T_world_object[:3, 2]
    approach, axis = T_world_hand[:3, 0], T_world_hand[:3, 2]
    if float(approach @ -up) > _COS_30:
        return "top"
    if float(approach @ up) > _COS_30:
        return "bottom"
    along = float(axis @ up)
    return "side, axis " + ("up" if along > _COS_30 else "down" if along < -_COS_30 else "across")


def grasp_height(
    T_world_hand: np.ndarray, T_world_object: np.ndarray, vertices: np.ndarray
) -> tuple[float, float]:
    """How far the hand's closing-region centre sits above the object's base along the object's
    up axis, and the object's height (metres). The standard descriptor reaches 10 cm either way
    along the hand axis: a side grasp more than 10 cm above the base does not see the base, which
    is what sets the place height."""
    from pydesc.sim.hand import PAPER_HAND

    centre_world = T_world_hand[:3, 3] + 0.5 * PAPER_HAND.depth * T_world_hand[:3, 0]
    centre = np.linalg.solve(T_world_object, np.append(centre_world, 1.0))[:3]
    z = vertices[:, 2]
    return float(centre[2] - z.min()), float(z.max() - z.min())


def base_seen(
    points: np.ndarray, T_world_object: np.ndarray, vertices: np.ndarray, band_m: float = 0.015
) -> bool:
    """Whether the cloud ``points`` ``(N, 3)`` hold any point of the object's base: within
    ``band_m`` of its lowest end along its up axis and inside its footprint (+5 mm). The sensor's
    32° field of view (paper value) misses the top ~2 cm of an object taller than ~17 cm at the
    scene centre: an upside-down tall bottle's base."""
    local = (points - T_world_object[:3, 3]) @ T_world_object[:3, :3]
    z = vertices[:, 2]
    radius = float(np.linalg.norm(vertices[:, :2], axis=1).max()) + 0.005
    near = (local[:, 2] - z.min() < band_m) & (np.linalg.norm(local[:, :2], axis=1) < radius)
    return bool(near.any())


class FailureRecorder:
    """A greedy Q policy that, before each place it is about to lose, records why and what else
    would have won. Satisfies :class:`pydesc.policies.Policy` (name, begin_episode, act)."""

    def __init__(self, inner: Any, env: Any) -> None:
        self.inner, self.env, self.name = inner, env, inner.name
        self.failures: list[dict[str, Any]] = []
        self.places = Counter[str]()
        """Chosen place of every episode that placed, won or lost."""
        self.grasp_heights: list[tuple[float, bool, bool]] = []
        """Per placing episode: the grasp's closing-region centre above the object's base along
        its up axis (m), whether the cloud saw the base, and whether the place won."""
        self._episode = -1
        self._grasp: int | None = None

    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self._episode += 1
        self._grasp = None
        self.inner.begin_episode(obs, info)

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        action = self.inner.act(obs, rng)
        if obs["phase"] == 0:
            self._grasp = action
            return action
        data, env = self.env.data, self.env
        place_id = int(data.place_ids[action])
        self.places[place_name(place_id)] += 1
        rewards = env.all_place_rewards()  # (42,), NaN where the hand hits the table
        assert self._grasp is not None
        grasp = data.grasp_oracle.outcome(data.candidates.poses[self._grasp], env.config.grasp_mode)
        held = int(grasp.object_index)
        above_base, height = grasp_height(
            data.candidates.poses[self._grasp], data.scene.poses[held], data.scene.models[held].vertices
        )
        seen = base_seen(
            np.asarray(data.sensed.cloud.points), data.scene.poses[held], data.scene.models[held].vertices
        )
        won = bool(rewards[place_id] == 1.0)
        self.grasp_heights.append((above_base, seen, won))
        if won:
            return action
        out = data.place_oracle.outcome(
            held, grasp.T_hand_object, data.place_poses[action], env.config.place_mode
        )
        q = self.inner.scorer.q_values(obs)
        winning = [int(p) for p in np.flatnonzero(rewards == 1.0)]
        slot_of = {int(p): k for k, p in enumerate(data.place_ids)}
        winning_grasps = sum(
            1
            for g in range(len(data.candidates))
            if (r := env.hindsight_grasp(g)) is not None and bool(np.any(r == 1.0))
        )
        self.failures.append(
            {
                "episode": self._episode,
                "object_id": data.scene.models[held].object_id,
                "grasp": grasp_kind(data.candidates.poses[self._grasp], data.scene.poses[held]),
                "grasp_above_base_cm": round(100.0 * above_base, 1),
                "object_height_cm": round(100.0 * height, 1),
                "base_seen": seen,
                "place": place_name(place_id),
                "reason": out.reason,
                "collisions": list(out.collisions),
                "tilt_deg": round(out.tilt_deg, 1),
                "gap_mm": round(1000.0 * out.gap_m, 1),
                "q_chosen": round(float(q[action]), 3),
                "winning_places": [place_name(p) for p in winning],
                "q_best_winning": round(max(float(q[slot_of[p]]) for p in winning), 3) if winning else None,
                "winning_grasps": winning_grasps,
                "grasps": len(data.candidates),
            }
        )
        return action


def cell_environment(run_dir: Path, test_env: str | None = None, camera_target_z: float | None = None) -> Any:
    """The run's two-step test environment (Table 1's cell settings, one episode per scene), in
    ``test_env`` instead of the run's own scenario if given, with its cameras aimed at
    ``camera_target_z`` metres above the table centre if given (default: the run's training
    height; the paper aims them at the table top, 0)."""
    from pydesc.envs import make

    env_id, overrides = env_overrides(run_dir)
    if test_env is not None:
        env_id = test_env
    if not env_id.startswith("two-step"):
        raise SystemExit(f"{run_dir}: a {env_id} run; this script reads two-step runs")
    if camera_target_z is not None:  # the same scenes seen by cameras aimed elsewhere than in training
        overrides["camera_target_z"] = camera_target_z
    # One episode per scene, as the harness makes it from an id (Table 1's cells).
    return make(env_id, **{"episodes_per_scene": 1, **overrides})


def anatomy(
    run_dir: Path,
    average: list[int],
    episodes: int,
    seed: int,
    test_env: str | None,
    progress: bool,
    camera_target_z: float | None = None,
) -> dict:
    """Play the mean of ``average``'s round networks on ``episodes`` test scenes and report every
    lost place (see the module docstring)."""
    from pydesc.evaluation.harness import evaluate

    env = cell_environment(run_dir, test_env, camera_target_z)
    policy = FailureRecorder(averaged_policy(run_dir, average), env)
    start = time.perf_counter()
    result = evaluate(policy, env, episodes=episodes, seed=seed, progress=progress)
    won = [r for r in result.records if r.success and r.gap_m is not None and r.tilt_deg is not None]
    gaps_mm = np.array([1000.0 * r.gap_m for r in won])
    tilts = np.array([r.tilt_deg for r in won])
    above_base = np.array([a for a, _, _ in policy.grasp_heights], float)
    seen = np.array([b for _, b, _ in policy.grasp_heights], bool)
    placed_won = np.array([w for _, _, w in policy.grasp_heights], bool)
    faces = Counter(str(r.resting_face) for r in result.records)
    faces_won = Counter(str(r.resting_face) for r in result.records if r.success)
    blind = above_base > 0.10  # the base lies beyond the standard descriptor's 10 cm
    return {
        "run": str(run_dir),
        "env": result.env_id,
        "camera_target_z": env.config.sensing.sensor.target[2],  # the height these scenes were seen from
        "policy": policy.name,
        "successes": result.successes,
        "episodes": result.episodes,
        "failures_by_category": {k: n for k, n in result.failures.items() if n},
        "places_chosen": dict(policy.places.most_common()),
        "failed_places": policy.failures,
        # How close the won places came to the checks' limits (gap 0–30 mm, tilt 20°).
        "won_margins": {
            "gap_mm_quartiles": _quartiles(gaps_mm),
            "gap_below_5_mm": int((gaps_mm < 5.0).sum()),
            "gap_above_25_mm": int((gaps_mm > 25.0).sum()),
            "tilt_above_15_deg": int((tilts > 15.0).sum()),
        },
        # Where along the object the chosen grasps sat, won against lost places.
        "grasp_above_base_cm": {
            "won_quartiles": _quartiles(100.0 * above_base[placed_won]),
            "lost_quartiles": _quartiles(100.0 * above_base[~placed_won]),
            "base_beyond_10_cm": int(blind.sum()),
            "base_beyond_10_cm_won": int((blind & placed_won).sum()),
        },
        "base_not_seen": int((~seen).sum()),
        "base_not_seen_won": int((~seen & placed_won).sum()),
        "won_by_resting_face": {face: f"{faces_won[face]}/{n}" for face, n in sorted(faces.items())},
        "seconds": round(time.perf_counter() - start, 1),
    }


def _quartiles(values: np.ndarray) -> list[float] | None:
    """Quartiles rounded to 0.1, or None for no values."""
    return [round(float(q), 1) for q in np.percentile(values, [25, 50, 75])] if len(values) else None


def print_report(report: dict) -> None:
    print(
        f"{report['run']} on {report['env']}"
        + ("" if not report["camera_target_z"] else f" (cameras aimed {report['camera_target_z']} m up)")
        + f", {report['policy']}: {report['successes']}/{report['episodes']}"
    )
    print(f"failure categories: {report['failures_by_category']}")
    print(f"places chosen (all episodes): {report['places_chosen']}")
    failed = report["failed_places"]
    print()
    print(
        "| episode | object | height cm | grasp | above base cm | place | reason | what collided | tilt ° | gap mm "
        "| winning places with this grasp | winning grasps |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for f in failed:
        wins = ", ".join(f["winning_places"]) or "none"
        print(
            f"| {f['episode']} | {f['object_id']} | {f['object_height_cm']} | {f['grasp']} | "
            f"{f['grasp_above_base_cm']}{'' if f['base_seen'] else ' (base unseen)'} | {f['place']} | {f['reason']} | "
            f"{', '.join(f['collisions']) or '-'} | {f['tilt_deg']} | {f['gap_mm']} | {wins} | "
            f"{f['winning_grasps']}/{f['grasps']} |"
        )
    recoverable = sum(1 for f in failed if f["winning_places"])
    unsolvable = sum(1 for f in failed if f["winning_grasps"] == 0)
    print()
    print(
        f"{len(failed)} failed places: {recoverable} with a winning place for the same grasp, "
        f"{len(failed) - recoverable} whose grasp had none; {unsolvable} in scenes with no winning grasp at all"
    )
    m = report["won_margins"]
    print(
        f"won places: gap quartiles {m['gap_mm_quartiles']} mm; {m['gap_below_5_mm']} with a gap under 5 mm, "
        f"{m['gap_above_25_mm']} over 25 mm, {m['tilt_above_15_deg']} tilted over 15°"
    )
    g = report["grasp_above_base_cm"]
    print(
        f"grasp centre above the object's base: won places {g['won_quartiles']} cm, lost {g['lost_quartiles']} cm "
        f"(quartiles); {g['base_beyond_10_cm']} grasps more than 10 cm above the base "
        f"(the standard descriptor does not reach it), {g['base_beyond_10_cm_won']} of them won"
    )
    print(
        f"base of the held object not in the cloud: {report['base_not_seen']} placing episodes, "
        f"{report['base_not_seen_won']} of them won"
    )
    print(f"won by resting face: {report['won_by_resting_face']}")
    print(f"({report['seconds']} s)")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="a two-step run folder with round-networks/")
    parser.add_argument(
        "--average", default="7,8,9,10,11", help="rounds whose mean network plays (Table 1's export)"
    )
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (the test scenes)")
    parser.add_argument("--env", default=None, help="test in this two-step environment instead of the run's")
    parser.add_argument(
        "--camera-target-z",
        type=float,
        default=None,
        help="aim the two cameras at this height above the table centre (m; paper: 0) in the test scenes "
        "(default: the run's training height)",
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the report to this JSON file")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    report = anatomy(
        args.run_dir,
        parse_round_list(args.average, "--average"),
        args.episodes,
        args.seed,
        args.env,
        not args.no_progress,
        args.camera_target_z,
    )
    print_report(report)
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    main()
