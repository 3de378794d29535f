"""Smoke test of benchmarks/shipped_weights.py: a shipped network is evaluated in its own cell, set
beside the committed float32 figure, and read back on a re-run; the episode comparison counts
changed actions and outcomes."""

from __future__ import annotations

import dataclasses
import json

import pytest

from tests.scripts import load_benchmark


@pytest.fixture(scope="module")
def script():
    return load_benchmark("shipped_weights")


def test_evaluates_a_shipped_network_beside_its_table_cell(script, tmp_path):
    out = tmp_path / "shipped"
    args = ["--names", "mug-isolation", "--episodes", "2", "--out", str(out), "--no-progress"]
    doc = script.main(args)
    (row,) = doc["networks"]
    assert (row["name"], row["scenario"], row["category"]) == ("mug-isolation", "two-step-isolation", "mug")
    assert row["episodes"] == 2 and 0 <= row["successes"] <= 2 and not row["read_back"]
    table = json.loads((script.TABLE1 / "table1.json").read_text())
    (cell,) = [
        d for d in table["cells"] if (d["category"], d["row"], d["test"]) == ("mug", "isolation", "isolation")
    ]
    assert (row["float32_successes"], row["float32_episodes"]) == (cell["successes"], cell["episodes"])
    assert json.loads((out / "shipped_weights.json").read_text()) == doc
    assert "`mug-isolation`" in (out / "shipped_weights.md").read_text()
    again = script.main(args)["networks"][0]
    assert again["read_back"] and again["successes"] == row["successes"]


def test_names_keeps_the_other_rows_of_the_same_files(script, tmp_path):
    out = tmp_path / "shipped"
    common = ["--episodes", "2", "--out", str(out), "--no-progress"]
    script.main(["--names", "mug-isolation", *common])
    doc = script.main(["--names", "bottle-isolation", *common])
    # Shipped (sorted) order; the mug row is the earlier evaluation's, unchanged.
    assert [r["name"] for r in doc["networks"]] == ["bottle-isolation", "mug-isolation"]
    assert "`mug-isolation`" in (out / "shipped_weights.md").read_text()
    # A row whose file has since changed (another SHA-256) is dropped, as is one of other episodes.
    saved = json.loads((out / "shipped_weights.json").read_text())
    saved["networks"][1]["weights_sha256"] = "0" * 64
    (out / "shipped_weights.json").write_text(json.dumps(saved))
    doc = script.main(["--names", "bottle-isolation", *common])
    assert [r["name"] for r in doc["networks"]] == ["bottle-isolation"]
    assert [r["name"] for r in script.main(["--names", "mug-isolation", *common])["networks"]] == [
        "bottle-isolation",
        "mug-isolation",
    ]
    fewer = ["--episodes", "1", "--out", str(out), "--no-progress"]
    assert [r["name"] for r in script.main(["--names", "mug-isolation", *fewer])["networks"]] == [
        "mug-isolation"
    ]


def test_unknown_name_is_refused(script, tmp_path):
    with pytest.raises(SystemExit):
        script.main(["--names", "no-such-network", "--out", str(tmp_path)])


def test_compare_records_counts_changed_actions_and_outcomes(script):
    ref = [{"episode": i, "env_seed": 10 + i, "actions": [i, 1], "success": i % 2 == 0} for i in range(4)]
    assert script.compare_records(ref, ref) == {
        "episodes_compared": 4,
        "other_actions": 0,
        "success_gained": 0,
        "success_lost": 0,
    }
    ours = [dict(r) for r in ref]
    ours[0] |= {"actions": [7, 1], "success": False}  # lost
    ours[1] |= {"actions": [8, 2], "success": True}  # gained
    ours[3] |= {"actions": [3, 5]}  # other place, same outcome
    assert script.compare_records(ours, ref) == {
        "episodes_compared": 4,
        "other_actions": 3,
        "success_gained": 1,
        "success_lost": 1,
    }
    ours[2] = ours[2] | {"env_seed": 99}
    with pytest.raises(ValueError, match="same scenes"):
        script.compare_records(ours, ref)


def test_a_multi_step_network_is_set_beside_the_result_of_the_run_it_was_cut_from(script):
    from pydesc.learn.weights import load_weights, shipped_weights

    shipped = shipped_weights()
    folders = {}
    for name in ("mug-regrasp", "mug-regrasp-lv"):
        _, meta = load_weights(shipped[name])
        ref = script.reference_of(meta)
        assert ref["cell"] == "regrasp" and ref["table"].is_file(), name
        folders[name] = ref["table"].parent.name
    # The shipped LV network is the temporary-label run's (its own results folder).
    assert folders == {"mug-regrasp": "regrasp", "mug-regrasp-lv": "regrasp-lv-tl64"}
    # Another training seed's network is set beside that seed's results folder, never seed 0's.
    _, meta = load_weights(shipped["mug-regrasp-lv"])
    config = dict(meta.provenance["config"], seed=1)
    other_seed = dataclasses.replace(meta, provenance={**meta.provenance, "config": config})
    assert script.reference_of(other_seed)["table"].parent.name == "regrasp-lv-tl64-s1"
