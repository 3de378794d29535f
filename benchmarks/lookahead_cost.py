"""Cost of the temporary-place lookahead (issue 6, ``TrainConfig.temporary_labels``): seconds per
held grasp to sense what each good temporary place leaves and rank ``--k`` candidates there, when
every candidate is described (``describe=None``, the labeller of the first lookahead run) against
when only the ranked ones are (``describe=k``, the labeller now). Both in the same process, on
the same held grasps of the same scenes (mugs in isolation, the regrasp run's environment, the
LV descriptor), each from a fresh environment so neither reuses the other's memoized sensings;
the labels are the same either way (``tests/test_temporary_labels.py``).

Run:  python benchmarks/lookahead_cost.py [--scenes 12] [--k 64] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any


def held_grasps(env, scenes: int, wanted: int | None = None):
    """(seed, grasp index) of the first candidate that holds the mug, for scenes 0.. whose held
    grasp has two or more good temporary places; at most ``wanted``."""
    import numpy as np

    found: list[tuple[int, int]] = []
    for seed in range(scenes):
        if wanted is not None and len(found) >= wanted:
            break
        obs, _ = env.reset(seed=seed)
        for g in range(len(obs["action_vectors"])):
            if env.preview_grasp(g).success:
                env.step(g)
                if np.isnan(env.terminal_place_rewards()).sum() >= 2:
                    found.append((seed, g))
                break
    return found


def lookahead_seconds(env, grasps, k: int, describe: int | None) -> tuple[float, int, int]:
    """Seconds for every good temporary place of each held grasp: sense there, rank ``k`` with
    a fixed untrained network, play the first-ranked grasp and every final place."""
    import numpy as np
    import torch

    from pydesc.learn.networks import MultiStepQNet
    from pydesc.learn.policy import QScorer, inference_copy

    torch.manual_seed(0)
    scorer = QScorer(inference_copy(MultiStepQNet()))
    total, places, described, seen = 0.0, 0, 0, set()
    for seed, g in grasps:
        env.reset(seed=seed)
        env.step(g)
        rng = np.random.default_rng(seed)
        rewards = env.terminal_place_rewards()
        subsets: dict[int, tuple[Any, Any, Any]] = {}
        t0 = time.perf_counter()
        for i in np.flatnonzero(np.isnan(rewards)):
            nxt = env.temporary_place_observation(int(i), rng, describe=describe)
            places += 1
            if nxt is None:
                continue
            if describe is None:
                # As the previous labeller did: one draw and one subset array per sensing, kept
                # alive so the scorer's feature cache (keyed by the image array) serves its places.
                key = id(nxt["action_images"])
                if key not in subsets:
                    n = len(nxt["action_vectors"])
                    chosen = np.sort(rng.choice(n, size=min(k, n), replace=False))
                    subsets[key] = (
                        nxt["action_images"],
                        chosen,
                        np.ascontiguousarray(nxt["action_images"][chosen]),
                    )
                _, pick, images = subsets[key]
                part = {**nxt, "action_images": images, "action_vectors": nxt["action_vectors"][pick]}
            else:
                pick, part = nxt["candidate_indices"], nxt
            if (seed, id(nxt["action_images"])) not in seen:  # one rendering per resting pose
                seen.add((seed, id(nxt["action_images"])))
                described += len(nxt["action_vectors"])
            best = int(pick[int(np.argmax(scorer.q_values(part)))])
            env.best_final_reward_after_temporary(int(i), best)
        total += time.perf_counter() - t0
    return total, places, described


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=12)
    ap.add_argument("--k", type=int, default=64)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    import torch

    torch.set_num_threads(args.threads)
    from pydesc.envs import make
    from pydesc.envs.config import DescriptorConfig

    def env():
        return make("multi-step-isolation", category="mug", descriptor=DescriptorConfig(volume="large"))

    grasps = held_grasps(env(), args.scenes)
    full = lookahead_seconds(env(), grasps, args.k, None)
    part = lookahead_seconds(env(), grasps, args.k, args.k)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {args.threads} thread(s)"
    )
    print(f"{len(grasps)} held grasps, {full[1]} good temporary places, k = {args.k}")
    for name, (s, _, described) in (("describe every candidate", full), (f"describe {args.k}", part)):
        print(f"{name:>26}: {s:7.2f} s  ({s / len(grasps):.2f} s per held grasp, {described} images)")
    print(f"ratio: {full[0] / part[0]:.2f}x faster")


if __name__ == "__main__":
    main()
