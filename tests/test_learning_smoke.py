"""Learning smoke test (issue 5): a tiny batch-Sarsa budget on two-step isolation bottles clearly
beats the random policy on unseen test-pool scenes.

Budget: 2 rounds (ε = 1.0, then 0.7) of 25 training-pool scenes × 40 episodes, 600 Adam steps of
batch 32 per round, 30 candidate samples per scene (a few minutes on the 2-core CI machine).

What such a budget learns, measured (BENCHMARKS.md "Learning"): the *orientation* of the place —
which place family and which twin of a grasp leave the bottle upright — long before the exact
place height (most of its failures are places too low, i.e. collisions with the table). So
the test asserts, over the same 60 test scenes for both policies:

* the learned greedy policy leaves the object upright (tilt ≤ 20°, whatever the height) in at
  least 20 percentage points more episodes than the random policy, and
* its success rate is at least the random policy's.

Measured on the project VM (2026-12-12, 145 s): learned upright 0.50, success 0.08; random upright
0.05, success 0.00 (an earlier NCHW-layout build: 0.38 / 0.10). The 20-point bar sits far enough
below the measured margin (33–45 points; binomial sd ≈ 6 points at n = 60) that a CPU with other
float rounding still passes, while a learner that learned nothing does not.

An untrained or broken learner (labels, replay, SGD or greedy scoring) picks places about as
uprightly as random, so the first assertion fails.

The budget trains with ``fresh_optimizer_each_round`` (2026-12-20): on the VM of that day the same
budget with Adam's moments carried into round 1 blew the image features up (RMS 0.15 → 25 in
round 1) and scored upright 0.00, success 0.00 (random 0.07 / 0.00) — the round-start breakage
of BENCHMARKS.md "Mugs in clutter with the LV descriptor" — while fresh moments scored upright
0.42, success 0.13 on the same scenes. The bars are unchanged.
"""

from __future__ import annotations

import numpy as np

from pydesc.evaluation import evaluate_many
from pydesc.learn.config import preset
from pydesc.learn.policy import QPolicy
from pydesc.learn.sarsa import Trainer
from pydesc.policies import UniformRandomPolicy

SAMPLES = 30
BUDGET = dict(
    rounds=2,
    scenes_per_round=25,
    episodes_per_scene=40,
    sgd_steps=600,
    lr_halving_steps=300,
    eps_step=0.3,
    eps_min=0.4,
    greedy_last_rounds=0,
    probe_episodes=0,
    fresh_optimizer_each_round=True,
    workers=1,
    env={"category": "bottle", "n_samples": SAMPLES},
)
EPISODES = 60


def _upright(result) -> float:
    tilts = [r.tilt_deg for r in result.records]
    return float(np.mean([t is not None and t <= 20.0 for t in tilts]))


def test_a_tiny_budget_clearly_beats_random_on_test_bottles(tmp_path):
    trainer = Trainer(preset("fast", **BUDGET), tmp_path / "run", progress=False)
    trainer.train()
    learned, random = evaluate_many(
        [QPolicy(trainer.net, "learned"), UniformRandomPolicy()],
        "two-step-isolation",
        episodes=EPISODES,
        seed=1,
        progress=False,
        category="bottle",
        split="test",
        n_samples=SAMPLES,
    ).results
    report = (
        f"learned: success {learned.rate:.2f}, upright {_upright(learned):.2f}; "
        f"random: success {random.rate:.2f}, upright {_upright(random):.2f}"
    )
    print(report)
    assert _upright(learned) >= _upright(random) + 0.20, report
    assert learned.rate >= random.rate, report
