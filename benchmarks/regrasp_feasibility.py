"""How often can a grasp reach the regrasp goal at all? (issue 6; BENCHMARKS.md "Regrasping")

For each of ``--scenes`` multi-step mug scenes (training pool, seeds 100, 101, …), every grasp
candidate that holds the mug is checked against every place with the privileged previews: does
some final place put it upright into the box (a direct solution), does some temporary place work
(a regrasp can start)? Prints one row per scene and the place-check reasons, under the paper's
place checks (the env's default) or our earlier strict ones (``--checks strict``: temporary places
upright, box walls in the static check), or both on the same scenes (``--checks paper,strict``).
Run: ``python benchmarks/regrasp_feasibility.py [--scenes 12] [--samples 200] [--checks paper]``.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from pydesc.envs import make
from pydesc.envs.multi_step import N_TEMPORARY
from pydesc.learn.config import MULTI_STEP_CHECKS

CHECKS = {"paper": MULTI_STEP_CHECKS, "strict": {k: True for k in MULTI_STEP_CHECKS}}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=12)
    parser.add_argument("--samples", type=int, default=200, help="grasp samples per sensing (paper: 200)")
    parser.add_argument("--category", default="mug")
    parser.add_argument("--checks", default="paper", help="paper, strict or paper,strict")
    args = parser.parse_args(argv)
    for checks in args.checks.split(","):
        if checks not in CHECKS:
            parser.error(f"--checks: unknown {checks!r}; expected {sorted(CHECKS)}")
        print(f"\n**{checks} checks** ({CHECKS[checks]})\n")
        env = make("multi-step-isolation", category=args.category, n_samples=args.samples, **CHECKS[checks])
        _feasibility(env, args.scenes)


def _feasibility(env, scenes: int) -> None:
    t0 = time.perf_counter()
    reasons: Counter[tuple[str, str]] = Counter()
    totals = Counter()
    print(
        "| scene | resting face | candidates | holding | with a good final place | with a good temporary place |"
    )
    print("|---|---|---|---|---|---|")
    for s in range(scenes):
        obs, info = env.reset(seed=100 + s)
        ids = obs["place_ids"]
        held = direct = temporary = 0
        for g in range(len(obs["action_vectors"])):
            if not env.preview_grasp(g).success:
                continue
            held += 1
            outcomes = [env.preview_place(j, grasp_index=g) for j in range(len(ids))]
            final = [o.success for o, i in zip(outcomes, ids, strict=True) if i >= N_TEMPORARY]
            temp = [o.success for o, i in zip(outcomes, ids, strict=True) if i < N_TEMPORARY]
            direct += any(final)
            temporary += any(temp)
            for o, i in zip(outcomes, ids, strict=True):
                reasons[("final" if i >= N_TEMPORARY else "temporary", o.reason)] += 1
        n = len(obs["action_vectors"])
        totals.update(candidates=n, held=held, direct=direct, temporary=temporary, solvable=direct > 0)
        print(f"| {100 + s} | {info['resting_face']} | {n} | {held} | {direct} | {temporary} |")
    held = max(1, totals["held"])
    print(
        f"\n{scenes} scenes in {time.perf_counter() - t0:.0f} s: {totals['direct']}/{totals['held']} "
        f"= {totals['direct'] / held:.1%} of holding grasps have a good final place "
        f"({totals['solvable']} scenes have one), {totals['temporary'] / held:.1%} a good temporary place"
    )
    print("place checks by outcome:", ", ".join(f"{k[0]} {k[1]}: {v}" for k, v in reasons.most_common()))


if __name__ == "__main__":
    main()
