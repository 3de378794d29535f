"""Cost of the temporary-place lookahead (issue 6, ``TrainConfig.temporary_labels``): seconds per
held grasp to sense what each good temporary place leaves and rank ``--k`` candidates there, when
every candidate is described (``describe=None``, the labeller of the first lookahead run) against
when only the ranked ones are (``describe=k``, the labeller now). Both in the same process, on
the same held grasps of the same scenes (mugs in isolation, the regrasp run's environment, the
LV descriptor), each from a fresh environment so neither reuses the other's memoized sensings;
the labels are the same either way (``tests/test_temporary_labels.py``). Both are the library's
own labellers: ``learn.episodes._temporary_labels`` and its reference
``temporary_labels_describing_every_candidate``.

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
    """Seconds to label every good temporary place of each held grasp (sense there, rank ``k``
    with a fixed untrained network, play the first-ranked grasp and every final place), by the
    training labeller (``describe=k``) or its every-candidate reference (``describe=None``); with
    the number of places labelled and of candidate images rendered (one rendering per sensing)."""
    import numpy as np
    import torch

    from pydesc.learn.episodes import UnitSpec, _temporary_labels, temporary_labels_describing_every_candidate
    from pydesc.learn.networks import MultiStepQNet
    from pydesc.learn.policy import QScorer, inference_copy

    torch.manual_seed(0)
    scorer = QScorer(inference_copy(MultiStepQNet()))
    spec = UnitSpec("multi-step-isolation", "{}", 0, 1, 0.0, temporary_labels=k, gamma=0.98)
    labeller = temporary_labels_describing_every_candidate if describe is None else _temporary_labels
    sensings: dict[int, Any] = {}  # kept alive, so their ids stay theirs
    sense = env.temporary_place_observation

    def counted(index: int, rng, describe: int | None = None):
        nxt = sense(index, rng, describe=describe)
        if nxt is not None:
            sensings.setdefault(id(nxt["action_images"]), nxt)
        return nxt

    env.temporary_place_observation = counted
    total, places, described = 0.0, 0, 0
    for seed, g in grasps:
        env.reset(seed=seed)
        env.step(g)
        rewards = env.terminal_place_rewards()
        t0 = time.perf_counter()
        _, labelled = labeller(env, rewards, -1, spec, scorer, np.random.default_rng(seed))
        total += time.perf_counter() - t0
        places += int(labelled.sum())
        described += sum(len(nxt["action_vectors"]) for nxt in sensings.values())
        sensings.clear()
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
