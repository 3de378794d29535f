"""Can the two-step action sets reach the goal? The privileged planner
(:func:`pydesc.envs.privileged.privileged_pair`, true object pose and mesh) on many isolation scenes
of each category, with the paper's 100 samples, `assume` grasps and `static` places; scenes
where no pair works are listed with their resting face. A uniformly random policy on the same
scenes is the baseline.

Run:  python benchmarks/oracle_policy.py [--scenes N]
"""

from __future__ import annotations

import argparse
import platform
import warnings
from collections import Counter

import numpy as np

warnings.filterwarnings("ignore")

from pydesc.envs import make, wilson_interval  # noqa: E402
from pydesc.envs.privileged import privileged_pair  # noqa: E402


def _random_place(env, rng: np.random.Generator) -> int:
    count = len(env.data.place_poses)
    _, reward, _, _, _ = env.step(int(rng.integers(count)))
    return int(reward == 1.0)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=int, default=60)
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, python {platform.python_version()}; {args.scenes} scenes per row")
    print()
    print("| category | policy | successes | rate | 95% interval | failures |")
    print("|---|---|---|---|---|---|")
    for category in ("bottle", "mug"):
        env = make("two-step-isolation", category=category, episodes_per_scene=1)
        twin = make("two-step-isolation", category=category, episodes_per_scene=1)  # same scenes, random
        rng = np.random.default_rng(0)
        wins, random_wins, failures = 0, 0, Counter()
        for k in range(args.scenes):
            _, info = env.reset(seed=1000) if k == 0 else env.reset()
            obs, _ = twin.reset(seed=1000) if k == 0 else twin.reset()
            _, _, done, _, _ = twin.step(int(rng.integers(len(obs["action_vectors"]))))
            random_wins += _random_place(twin, rng) if not done else 0
            face = info["resting_face"]
            pair = privileged_pair(env)
            if pair is None:
                failures[f"no pair ({face})"] += 1
            else:
                _, _, done, _, g_info = env.step(pair[0])
                if done:
                    failures[f"grasp failed: {g_info['grasp_reason']}"] += 1
                else:
                    _, reward, _, _, p_info = env.step(pair[1])
                    if reward == 1.0:
                        wins += 1
                    else:
                        failures[f"place: {p_info['place_reason']} ({face})"] += 1
        lo, hi = wilson_interval(wins, args.scenes)
        listed = ", ".join(f"{n}× {why}" for why, n in failures.most_common()) or "none"
        print(
            f"| {category} | privileged | {wins}/{args.scenes} | {wins / args.scenes:.2f} | [{lo:.2f}, {hi:.2f}] | {listed} |"
        )
        rlo, rhi = wilson_interval(random_wins, args.scenes)
        print(
            f"| {category} | random (same scenes) | {random_wins}/{args.scenes} | {random_wins / args.scenes:.2f} | [{rlo:.2f}, {rhi:.2f}] | |"
        )


if __name__ == "__main__":
    main()
