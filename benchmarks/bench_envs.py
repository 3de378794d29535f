"""Two-step environment benchmark (issue 4): episodes per second in ``two-step-isolation``, static
mode (``assume`` grasps, ``static`` places), random policy, no Q-network.

Two runs in the same process, on the paper's bottle training pool with the paper's 100 samples:

* **scene reuse** (the paper's 20 episodes per scene; the issue's target is ≥ 50 episodes/s on one
  core), also the random-policy success rate over ≥ 1000 episodes with its 95 % Wilson interval;
* **baseline**: the same environment without scene reuse (1 episode per scene), which pays for a
  scene every episode.

Time is split between building scenes (settle + sensing + candidates + descriptors + place set,
i.e. the resets that draw a new scene), the other resets, and the oracle steps.
Threads: ``RAYON_NUM_THREADS`` is set to ``--threads`` (default 1 = one core) before pydesc loads.

Run:  python benchmarks/bench_envs.py [--episodes 1000] [--baseline-episodes 100] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import dataclass


@dataclass
class RunStats:
    """Timings of one run, seconds."""

    episodes: int
    successes: int
    scenes: int
    scene_s: float
    """Resets that built a new scene."""
    reuse_reset_s: float
    """Resets on the current scene."""
    step_s: float
    """Grasp and place steps (the oracles and the observation dicts)."""

    @property
    def total_s(self) -> float:
        return self.scene_s + self.reuse_reset_s + self.step_s

    @property
    def episodes_per_s(self) -> float:
        return self.episodes / self.total_s


def run(episodes: int, episodes_per_scene: int, category: str, seed: int) -> RunStats:
    """``episodes`` random-policy episodes; every call of the env timed and attributed."""
    import numpy as np

    from pydesc.envs import make

    env = make("two-step-isolation", category=category, episodes_per_scene=episodes_per_scene)
    rng = np.random.default_rng(seed)
    stats = RunStats(episodes, 0, 0, 0.0, 0.0, 0.0)
    for i in range(episodes):
        t0 = time.perf_counter()
        obs, info = env.reset(seed=seed) if i == 0 else env.reset()
        t1 = time.perf_counter()
        if info["new_scene"]:
            stats.scene_s += t1 - t0
        else:
            stats.reuse_reset_s += t1 - t0
        terminated = False
        while not terminated:
            action = int(rng.integers(len(obs["action_vectors"])))
            t2 = time.perf_counter()
            obs, reward, terminated, _, step_info = env.step(action)
            stats.step_s += time.perf_counter() - t2
        stats.successes += int(step_info["is_success"])
    stats.scenes = env.scenes_used
    return stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes with scene reuse (>= 1000)")
    parser.add_argument("--baseline-episodes", type=int, default=100, help="episodes without scene reuse")
    parser.add_argument("--threads", default="1", help="RAYON_NUM_THREADS for the Rust core")
    parser.add_argument("--category", default="bottle")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from pydesc.envs import wilson_interval
    from pydesc.objects.pools import load_pool

    load_pool(args.category, "train")  # build the pool's disk cache outside the timings
    reuse = run(args.episodes, 20, args.category, args.seed)
    base = run(args.baseline_episodes, 1, args.category, args.seed + 1)

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, python {platform.python_version()}, "
        f"RAYON_NUM_THREADS={args.threads}; two-step-isolation, {args.category} train pool, 100 samples, "
        "assume grasps + static places, random policy\n"
    )
    print(
        "| run | episodes | scenes | episodes/s | scene build s | other resets s | oracle steps s | ms/episode in steps |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, s in (("scene reuse (20/scene)", reuse), ("baseline: no reuse (1/scene)", base)):
        print(
            f"| {name} | {s.episodes} | {s.scenes} | {s.episodes_per_s:.1f} | {s.scene_s:.2f} "
            f"({100 * s.scene_s / s.total_s:.0f} %) | {s.reuse_reset_s:.3f} | {s.step_s:.2f} "
            f"({100 * s.step_s / s.total_s:.0f} %) | {1e3 * s.step_s / s.episodes:.2f} |"
        )
    print(
        f"\nscene reuse / baseline: {reuse.episodes_per_s / base.episodes_per_s:.1f}x episodes/s "
        f"(target >= 50 episodes/s with reuse: {'met' if reuse.episodes_per_s >= 50 else 'NOT met'})"
    )
    per_scene_s = base.scene_s / max(base.scenes, 1)
    print(f"scene build: {1e3 * per_scene_s:.0f} ms per scene (baseline run)")
    for name, s in (("scene reuse", reuse), ("baseline", base)):
        lo, hi = wilson_interval(s.successes, s.episodes)
        print(
            f"random policy ({name}): {s.successes}/{s.episodes} = {s.successes / s.episodes:.3f}, "
            f"95% Wilson [{lo:.3f}, {hi:.3f}] (paper: 0.02)"
        )


if __name__ == "__main__":
    main()
