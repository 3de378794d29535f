"""Smoke test of ``benchmarks/lookahead_cost.py``: both labellers visit the same places of the same
held grasps, and describing only the ranked candidates renders fewer images."""

from __future__ import annotations

from pydesc.envs import make
from tests.scripts import load_benchmark


def test_both_labellers_see_the_same_places_and_the_subset_renders_fewer_images():
    bench = load_benchmark("lookahead_cost")

    def env():
        return make("multi-step-isolation", category="mug", n_samples=30)

    grasps = bench.held_grasps(env(), 6, wanted=1)
    assert grasps, "no scene of the first six holds the mug with two good temporary places"
    s_full, places_full, images_full = bench.lookahead_seconds(env(), grasps, 4, None)
    s_part, places_part, images_part = bench.lookahead_seconds(env(), grasps, 4, 4)
    assert places_full == places_part >= 2 * len(grasps)
    assert 0 < images_part < images_full
    assert s_full > 0 and s_part > 0
