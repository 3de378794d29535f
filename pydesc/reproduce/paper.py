"""The paper's numbers (DESIGN.md §7; the seed text's Table 1 and regrasp experiment)."""

from __future__ import annotations

__all__ = ["PAPER_REGRASP_MUG", "PAPER_TABLE1", "TABLE1_ROWS", "TEST_SCENARIOS"]

TABLE1_ROWS = ("isolation", "clutter", "isolation-lv", "clutter-lv", "shape-primitives", "random")
"""Table 1's rows: the four trained policies (scenario they were trained in, LV = large-volume
descriptor), then the two baselines."""

TEST_SCENARIOS = ("isolation", "clutter")
"""Table 1's columns: where each policy is tested."""

PAPER_TABLE1: dict[str, dict[str, dict[str, float]]] = {
    "bottle": {
        "isolation": {"isolation": 1.00, "clutter": 0.67},
        "clutter": {"isolation": 0.78, "clutter": 0.87},
        "isolation-lv": {"isolation": 0.99, "clutter": 0.47},
        "clutter-lv": {"isolation": 0.96, "clutter": 0.80},
        "shape-primitives": {"isolation": 0.43, "clutter": 0.24},
        "random": {"isolation": 0.02, "clutter": 0.02},
    },
    "mug": {
        "isolation": {"isolation": 0.84, "clutter": 0.60},
        "clutter": {"isolation": 0.74, "clutter": 0.75},
        "isolation-lv": {"isolation": 0.91, "clutter": 0.40},
        "clutter-lv": {"isolation": 0.67, "clutter": 0.70},
        "shape-primitives": {"isolation": 0.08, "clutter": 0.12},
        "random": {"isolation": 0.02, "clutter": 0.02},
    },
}
"""Success rate on test objects, 300 simulated episodes per cell: category → row → test scenario."""

PAPER_REGRASP_MUG = 0.84
"""Multi-step (regrasp) mugs in isolation, final place upright into the box."""
