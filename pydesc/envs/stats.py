"""Small statistics shared by environment measurements: the Wilson score interval (DESIGN.md §7)."""

from __future__ import annotations

import math

__all__ = ["wilson_interval"]


def wilson_interval(successes: int, trials: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval ``(lo, hi)`` of a success rate; ``z`` = 1.96 gives 95 %.

    Preferred to the normal approximation because it stays inside [0, 1] and is sensible for rates
    near 0 such as the paper's 2 % random baseline. ``trials = 0`` gives ``(0, 1)``.
    """
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f"wilson_interval: need 0 <= successes <= trials, got {successes}/{trials}")
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)
