"""The evaluation harness on real environments: same scenes for every policy, reasons counted,
partial results kept when a policy crashes, tables rendered."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from pydesc.envs import make
from pydesc.envs.privileged import privileged_pair
from pydesc.evaluation import (
    FAILURE_CATEGORIES,
    classify_episode,
    episode_env_seed,
    evaluate,
    evaluate_many,
)
from pydesc.policies import UniformRandomPolicy

pytestmark = pytest.mark.filterwarnings("ignore")


class PrivilegedPolicy:
    """The privileged planner as a Policy: it reads the environment it is bound to (test only)."""

    name = "privileged"

    def __init__(self, env):
        self.env = env
        self.pair: tuple[int, int] | None = None

    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self.pair = privileged_pair(self.env)

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        if self.pair is None:
            return 0
        return self.pair[obs["phase"]]


class CrashingPolicy(UniformRandomPolicy):
    name = "crashing"

    def __init__(self, crash_at: int):
        self.crash_at, self.episodes = crash_at, 0

    def begin_episode(self, obs, info):
        self.episodes += 1
        if self.episodes > self.crash_at:
            raise RuntimeError("policy bug")


def test_privileged_scores_high_and_random_low():
    env = make("two-step-isolation", category="mug", split="test", episodes_per_scene=1)
    good = evaluate(PrivilegedPolicy(env), env, episodes=8, seed=0, progress=False)
    bad = evaluate(
        UniformRandomPolicy(),
        "two-step-isolation",
        episodes=8,
        seed=0,
        progress=False,
        category="mug",
        split="test",
    )
    assert good.rate >= 7 / 8, good.to_markdown()
    assert bad.rate <= 2 / 8
    # Same seed, same scenes, whether the env was passed in or made by the harness.
    assert [r.object_ids for r in good.records] == [r.object_ids for r in bad.records]
    assert [r.env_seed for r in good.records] == [episode_env_seed(0, e) for e in range(8)]
    # The failure breakdown accounts for every failed episode.
    for result in (good, bad):
        assert sum(result.failures.values()) == result.episodes - result.successes
        assert all(r.outcome == "ok" or r.outcome in FAILURE_CATEGORIES for r in result.records)
        assert all(len(r.actions) in (1, 2) for r in result.records)


def test_same_seed_same_records_and_different_seed_different_scenes():
    kwargs = dict(episodes=4, progress=False, category="bottle", split="test")
    a = evaluate(UniformRandomPolicy(), "two-step-isolation", seed=1, **kwargs)
    b = evaluate(UniformRandomPolicy(), "two-step-isolation", seed=1, **kwargs)
    c = evaluate(UniformRandomPolicy(), "two-step-isolation", seed=2, **kwargs)
    strip = [
        {k: v for k, v in r.to_dict()["records"][i].items() if k != "seconds"}
        for r in (a, b)
        for i in range(4)
    ]
    assert strip[:4] == strip[4:]
    assert [r.env_seed for r in a.records] != [r.env_seed for r in c.records]


class RandomTwin(UniformRandomPolicy):
    name = "random-twin"


def _records(result):
    return [{k: v for k, v in rec.items() if k != "seconds"} for rec in result.to_dict()["records"]]


def test_evaluate_many_shares_scenes_without_changing_records():
    kwargs = dict(episodes=3, seed=4, progress=False, category="bottle", split="test")
    shared = evaluate_many([UniformRandomPolicy(), RandomTwin()], "two-step-isolation", **kwargs)
    alone = evaluate(RandomTwin(), "two-step-isolation", **kwargs)
    assert _records(shared.results[1]) == _records(alone) == _records(shared.results[0])
    assert shared.results[1].skipped_scenes == alone.skipped_scenes


def test_crash_leaves_partial_json(tmp_path):
    path = tmp_path / "run" / "partial.json"
    with pytest.raises(RuntimeError, match="policy bug"):
        evaluate(
            CrashingPolicy(crash_at=3),
            "two-step-isolation",
            episodes=6,
            seed=0,
            progress=False,
            json_path=path,
            category="bottle",
            split="test",
        )
    saved = json.loads(path.read_text())
    assert saved["complete"] is False
    assert "policy bug" in saved["error"]
    assert saved["summary"]["episodes"] == 3 and len(saved["records"]) == 3
    assert not [p for p in path.parent.iterdir() if p.name != "partial.json"]  # no temp file left


def test_evaluate_many_writes_each_result_and_one_table(tmp_path):
    env_id = "two-step-isolation"
    comparison = evaluate_many(
        [UniformRandomPolicy()],
        env_id,
        episodes=3,
        seed=0,
        json_dir=tmp_path,
        progress=False,
        category="mug",
        split="test",
    )
    saved = json.loads((tmp_path / "random.json").read_text())
    assert saved["complete"] is True and saved["summary"]["episodes"] == 3
    table = comparison.to_markdown()
    lines = table.splitlines()
    assert lines[0].startswith("| policy | env | success | rate | 95% CI")
    assert len(lines) == 3 and lines[2].startswith("| random | two-step-isolation | ")
    single = comparison.results[0].to_markdown()
    assert "95% Wilson interval" in single and "no grasp found" in single


def test_multi_step_episodes_are_recorded():
    result = evaluate(
        UniformRandomPolicy(),
        "multi-step-isolation",
        episodes=3,
        seed=0,
        progress=False,
        category="mug",
        split="test",
        n_samples=60,
    )
    assert result.episodes == 3
    for r in result.records:
        assert r.action_kinds[0] == "grasp"
        assert r.temporary_places == sum(
            1
            for k, why in zip(r.action_kinds[1::2], r.place_reasons)
            if k == "temporary place" and why == "ok"
        )


def test_skipped_scenes_are_counted_apart():
    # One sample per scene: some scenes get no candidate and are redrawn, never an episode.
    result = evaluate(
        UniformRandomPolicy(),
        "two-step-isolation",
        episodes=6,
        seed=0,
        progress=False,
        category="bottle",
        split="test",
        n_samples=1,
    )
    assert result.episodes == 6
    assert result.no_grasp_found > 0  # 4 with this seed
    assert result.no_grasp_found == result.skipped_scenes["no grasp candidates"]
    assert sum(r.scene_draw for r in result.records) == sum(result.skipped_scenes.values())


def test_classify_episode_categories():
    grasp_fail = {"action_kind": "grasp", "grasp_success": False, "is_success": False}
    assert classify_episode([grasp_fail], False, False) == "grasp failed"
    place = {"action_kind": "place", "is_success": False, "place_reason": "tilt", "collisions": ()}
    assert classify_episode([{}, {**place, "tilt_deg": 175.0}], False, False) == "upside down"
    assert classify_episode([{}, {**place, "tilt_deg": 88.0}], False, False) == "sideways"
    final = {"action_kind": "final place", "is_success": False, "place_reason": "collision"}
    assert classify_episode([{}, {**final, "collisions": ("box/wall+x",)}], False, False) == "missed box"
    assert classify_episode([{}, {**final, "collisions": ("table",)}], False, False) == "collision"
    assert classify_episode([{}, {**final, "place_reason": "outside box"}], False, False) == "missed box"
    temp = {
        "action_kind": "temporary place",
        "is_success": False,
        "place_success": False,
        "place_reason": "tilt",
    }
    assert classify_episode([{}, temp], False, False) == "bad temporary place"
    assert classify_episode([{}, {**temp, "place_success": True}], False, False) == "no grasp found"
    assert (
        classify_episode([{}, {"action_kind": "grasp", "grasp_success": True}], True, False) == "out of steps"
    )
    assert classify_episode([{}], False, True) == "simulation error"
    assert classify_episode([{}, {**place, "place_reason": "weird"}], False, False) == "other: weird"


def test_bad_arguments():
    with pytest.raises(ValueError, match="`episodes`"):
        evaluate(UniformRandomPolicy(), "two-step-isolation", episodes=0)
    with pytest.raises(ValueError, match="`seed`"):
        evaluate(UniformRandomPolicy(), "two-step-isolation", seed=-1)
    with pytest.raises(ValueError, match="`env_id`"):
        evaluate(UniformRandomPolicy(), "three-step")
    with pytest.raises(ValueError, match="`policy`"):
        evaluate(object(), "two-step-isolation")  # type: ignore[arg-type]
    env = make("two-step-isolation")
    with pytest.raises(ValueError, match="`env_overrides`"):
        evaluate(UniformRandomPolicy(), env, category="mug")
    with pytest.raises(ValueError, match="distinct"):
        evaluate_many([UniformRandomPolicy(), UniformRandomPolicy()], "two-step-isolation")
    from pydesc.baselines import ShapePrimitivesPolicy

    with pytest.raises(ValueError, match="runs in"):
        evaluate(ShapePrimitivesPolicy(), "multi-step-isolation")
