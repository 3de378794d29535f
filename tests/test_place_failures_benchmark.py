"""``benchmarks/place_failures.py``: the grasp-kind, grasp-height and base-visibility geometry on
constructed poses, and a smoke run on a tiny trained run (every lost place is reported, with what
else would have won; the report adds up to the evaluation)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pydesc.learn.sarsa import Trainer
from tests.one_scene import one_scene_config
from tests.scripts import load_benchmark

bench = load_benchmark("place_failures")


def _pose(approach, axis, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A hand pose with columns approach, closing = axis × approach, hand axis."""
    a, z = np.asarray(approach, float), np.asarray(axis, float)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = a, np.cross(z, a), z, origin
    return T


UPRIGHT = np.eye(4)
UPSIDE_DOWN = np.diag([1.0, -1.0, -1.0, 1.0])


@pytest.mark.parametrize(
    ("approach", "axis", "object_pose", "kind"),
    [
        ((0, 0, -1), (1, 0, 0), UPRIGHT, "top"),
        ((0, 0, 1), (1, 0, 0), UPRIGHT, "bottom"),
        ((0, 0, -1), (1, 0, 0), UPSIDE_DOWN, "bottom"),  # the object's up points down
        ((1, 0, 0), (0, 0, 1), UPRIGHT, "side, axis up"),
        ((1, 0, 0), (0, 0, 1), UPSIDE_DOWN, "side, axis down"),
        ((1, 0, 0), (0, 1, 0), UPRIGHT, "side, axis across"),
    ],
)
def test_grasp_kinds_are_read_against_the_object_up_axis(approach, axis, object_pose, kind):
    assert bench.grasp_kind(_pose(approach, axis), object_pose) == kind


def test_a_side_grasp_sits_at_its_closing_region_centre_above_the_base():
    rng = np.random.default_rng(0)
    vertices = np.column_stack([rng.uniform(-0.03, 0.03, (200, 2)), rng.uniform(0.0, 0.18, 200)])
    vertices[:2, 2] = (0.0, 0.18)  # base at 0, top at 18 cm
    depth = 0.06  # the paper's hand
    # Side hand whose palm is 5 cm from the axis and 7 cm up: closing centre 3 cm further on.
    hand = _pose((1, 0, 0), (0, 0, 1), origin=(-0.05, 0.0, 0.07))
    above, height = bench.grasp_height(hand, UPRIGHT, vertices)
    assert above == pytest.approx(0.07) and height == pytest.approx(0.18)
    # Upside down and lifted: the base is now on top, 18 cm up; the hand 4 cm below it.
    flipped = UPSIDE_DOWN.copy()
    flipped[2, 3] = 0.18
    hand = _pose((1, 0, 0), (0, 0, -1), origin=(-0.5 * depth - 0.02, 0.0, 0.14))
    above, _ = bench.grasp_height(hand, flipped, vertices)
    assert above == pytest.approx(0.04)


def test_the_base_is_seen_only_through_points_at_it_within_the_footprint():
    vertices = np.array([[0.03, 0, 0], [-0.03, 0, 0], [0, 0.03, 0.18], [0, -0.03, 0.1]])
    at_base = np.array([[0.01, 0.0, 0.005]])
    assert bench.base_seen(at_base, UPRIGHT, vertices)
    assert not bench.base_seen(at_base + [0, 0, 0.05], UPRIGHT, vertices)  # above the band
    assert not bench.base_seen(at_base + [0.2, 0, 0], UPRIGHT, vertices)  # beside the object
    assert not bench.base_seen(np.zeros((0, 3)), UPRIGHT, vertices)
    # Upside down at 18 cm: a point near the table is at the cap, not the base.
    flipped = UPSIDE_DOWN.copy()
    flipped[2, 3] = 0.18
    assert not bench.base_seen(at_base, flipped, vertices)
    assert bench.base_seen(np.array([[0.0, 0.0, 0.175]]), flipped, vertices)


def test_place_names_cover_both_families():
    assert bench.place_name(0) == "down 5 cm" and bench.place_name(20) == "down 25 cm"
    assert bench.place_name(21) == "side 5 cm" and bench.place_name(41) == "side 25 cm"


def test_a_tiny_run_s_lost_places_are_each_reported(tmp_path, capsys):
    run = tmp_path / "run"
    Trainer(one_scene_config(rounds=1, sgd_steps=2), run, progress=False).train()
    written = tmp_path / "report.json"
    report = bench.main(
        [str(run), "--average", "0", "--episodes", "3", "--no-progress", "--json", str(written)]
    )
    assert json.loads(written.read_text()) == report
    assert report["episodes"] == 3 and report["camera_target_z"] == 0.0
    lost = report["failed_places"]
    grasp_failures = report["failures_by_category"].get("grasp failed", 0)
    # Every episode that placed and lost is in the table, once.
    assert len(lost) == report["episodes"] - report["successes"] - grasp_failures
    assert len({f["episode"] for f in lost}) == len(lost)
    for f in lost:
        assert f["reason"] != "ok" and 0 <= f["winning_grasps"] <= f["grasps"]
        assert f["place"] not in f["winning_places"]
    faces = report["won_by_resting_face"].values()
    assert sum(int(x.split("/")[1]) for x in faces) == 3
    assert sum(int(x.split("/")[0]) for x in faces) == report["successes"]
    assert f"{report['successes']}/3" in capsys.readouterr().out
    # Cameras aimed higher: the same scenes' environment, only the sensor's target moved.
    env = bench.cell_environment(run, camera_target_z=0.08)
    assert env.config.sensing.sensor.target == (0.0, 0.0, 0.08) and env.config.split == "test"
    assert bench.cell_environment(run).config.sensing.sensor.target == (0.0, 0.0, 0.0)
    with pytest.raises(SystemExit, match="reads two-step runs"):
        bench.cell_environment(run, test_env="multi-step-isolation")
