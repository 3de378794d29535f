"""Scene runs shared by the CLI and the demo: pick objects, make and sense scenes, write pictures."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pydesc.files import write_text_atomic
from pydesc.objects.model import ObjectModel
from pydesc.sim.scenes import SceneConfig, SettledScene, make_clutter_scene, make_isolation_scene
from pydesc.sim.sensing import SensedScene, SensingConfig, sense_scene

__all__ = ["ObjectSource", "SceneRecord", "load_objects", "run_scenes"]


@dataclass(frozen=True)
class ObjectSource:
    """Where a run's objects come from: a paper pool, a seed range, or a folder of meshes."""

    category: str = "mug"
    split: str = "train"
    """``"train"`` or ``"test"`` (paper pools); ignored with ``seed_start`` or ``folder``."""
    seed_start: int | None = None
    """Generate ``seed_count`` objects from this seed on instead of a paper pool."""
    seed_count: int = 10
    folder: str | None = None
    """Import every mesh of this folder instead (skipping and reporting broken files)."""


def load_objects(source: ObjectSource, progress: bool = True) -> list[ObjectModel]:
    """The objects of ``source``; raises ValueError (naming the problem) when none can be used."""
    if source.folder is not None:
        from pydesc.objects.imported import load_mesh_folder

        result = load_mesh_folder(source.folder, category=source.category, progress=progress)
        if not result.models:
            raise ValueError(f"{source.folder}: no usable mesh ({result.summary()})")
        return result.models
    from pydesc.objects.pools import custom_pool, load_pool

    if source.seed_start is not None:
        return custom_pool(source.category, source.seed_start, source.seed_count, progress=progress)
    return load_pool(source.category, source.split, progress=progress)


@dataclass(frozen=True, eq=False)
class SceneRecord:
    scene: SettledScene
    sensed: SensedScene
    seconds_scene: float
    seconds_sense: float

    def summary(self) -> dict[str, Any]:
        s = self.scene
        out: dict[str, Any] = {
            "kind": s.kind,
            "seed": s.seed,
            "objects": [m.object_id for m in s.models],
            "heights_m": [round(m.height_m, 4) for m in s.models],
            "masses_kg": [round(m.mass_kg, 4) for m in s.models],
            "poses": np.round(s.poses, 6).tolist(),
            "up_tilt_deg": np.round(s.up_tilt_deg(), 2).tolist(),
            "at_rest": s.at_rest,
            "complete": s.complete,
            "steps": s.steps,
            "redrops": s.redrops,
            "resting_face": s.resting_face,
            "cloud_voxels": len(self.sensed.cloud),
            "ms_build_and_settle": round(self.seconds_scene * 1e3, 2),
            "ms_sense": round(self.seconds_sense * 1e3, 2),
        }
        if self.sensed.registration:
            out["registration"] = [
                {
                    "view": r.view,
                    "rotation_error_deg": [
                        round(r.rotation_error_before_deg, 3),
                        round(r.rotation_error_after_deg, 3),
                    ],
                    "object_point_error_mm": [
                        round(r.point_error_before_m * 1e3, 2),
                        round(r.point_error_after_m * 1e3, 2),
                    ],
                    "ms": round(r.seconds * 1e3, 1),
                    "accepted": r.accepted,
                }
                for r in self.sensed.registration
            ]
        return out


def run_scenes(
    objects: Sequence[ObjectModel],
    kind: str,
    seeds: Sequence[int],
    out_dir: str | Path | None,
    scene_config: SceneConfig = SceneConfig(),
    sensing: SensingConfig = SensingConfig(),
    face: str | None = None,
    progress: bool = True,
) -> list[SceneRecord]:
    """Makes, settles and senses one scene per seed; with ``out_dir`` writes a PNG per scene and
    ``scenes.json`` (written after every scene, so an interrupted run keeps what it finished)."""
    from tqdm.auto import tqdm

    from pydesc.sim.pictures import plot_scene

    if kind not in ("isolation", "clutter"):
        raise ValueError(f"unknown scene kind {kind!r}; expected 'isolation' or 'clutter'")
    if not objects:
        raise ValueError("no objects to build scenes from")
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    records: list[SceneRecord] = []
    for seed in tqdm(list(seeds), desc=f"{kind} scenes", unit="scene", disable=not progress):
        started = time.perf_counter()
        if kind == "isolation":
            scene = make_isolation_scene(objects[seed % len(objects)], seed, scene_config, face=face)
        else:
            scene = make_clutter_scene(objects, seed, scene_config)
        mid = time.perf_counter()
        sensed = sense_scene(scene, sensing, seed=seed, physics=scene_config.physics)
        done = time.perf_counter()
        record = SceneRecord(scene, sensed, mid - started, done - mid)
        records.append(record)
        if out is not None:
            category = scene.models[0].category
            plot_scene(scene, sensed, out / f"{kind}-{category}-{seed}.png")
            write_text_atomic(out / "scenes.json", json.dumps([r.summary() for r in records], indent=1))
    return records
