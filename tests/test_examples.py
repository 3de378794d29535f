"""Tiny-budget smoke tests of the scripts in examples/."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_clutter_grasps_example(tmp_path, monkeypatch):
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path / "cache"))
    summary = _load("clutter_grasps").main(
        ["--category", "bottle", "--samples", "30", "--out", str(tmp_path)]
    )
    assert summary["settled"] and len(summary["objects"]) == 7
    assert sum(summary["verdicts"].values()) == summary["candidates"] > 0
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (tmp_path / "scene.png").stat().st_size > 10_000
    assert (tmp_path / "grasps.png").stat().st_size > 10_000
