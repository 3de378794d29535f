"""The README's main job (for now): a bottle of the paper's test pool alone on the table and a
clutter of seven test-pool mugs, both settled by SAPIEN physics and sensed by the paper's two
views; then GPD-style grasp candidates and their descriptors, and pictures a person can check."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from pydesc import geometry as g
from pydesc.objects.pools import load_pool
from pydesc.plots import plot_depth_views, plot_descriptor, plot_grasps
from pydesc.sim.pictures import plot_scene
from pydesc.sim.scenes import SettledScene, make_clutter_scene, make_isolation_scene
from pydesc.sim.sensing import sense_scene


def _scenes(seed: int) -> dict[str, SettledScene]:
    bottles = load_pool("bottle", "test", progress=True)
    mugs = load_pool("mug", "test", progress=True)
    return {
        "bottle": make_isolation_scene(bottles[seed % len(bottles)], seed, face="upright"),
        "seven_mugs": make_clutter_scene(mugs, seed),
    }


def run_demo(out_dir: str | Path = "out/demo", n_samples: int | None = None, seed: int = 0) -> dict:
    """Writes, per scene, depth views, the cloud with its grasp candidates, and one descriptor
    (12 and 15 channels) into ``out_dir``; returns (and writes) a summary with timings."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, dict] = {}
    for name, scene in _scenes(seed).items():
        samples = n_samples or (100 if name == "bottle" else 150)  # paper: isolation / clutter
        t0 = time.perf_counter()
        sensed = sense_scene(scene, seed=seed)
        views, cloud = sensed.views, sensed.cloud
        t1 = time.perf_counter()
        plot_scene(scene, sensed, out / f"{name}_scene.png")
        cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=samples), seed=seed)
        t2 = time.perf_counter()
        images = g.render_descriptors(cloud, cand.poses)
        t3 = time.perf_counter()
        plot_depth_views(views.depth, out / f"{name}_depth.png", title=f"{name}: two paper views")
        best = int(np.argmax(cand.widths)) if len(cand) else None
        plot_grasps(
            cloud.points,
            cand.poses,
            out / f"{name}_grasps.png",
            highlight=best,
            title=f"{name}: {len(cand)} grasp candidates from {len(cand.samples)} samples",
        )
        if len(cand):
            plot_descriptor(
                images[best], out / f"{name}_descriptor.png", title=f"{name}: descriptor of the red grasp"
            )
            config15 = g.DescriptorConfig(unknown_space=True)
            grid = g.occupancy_grid(views, cloud, config15)
            img15 = g.render_descriptors(cloud, cand.poses[best], config15, grid)[0]
            plot_descriptor(
                img15,
                out / f"{name}_descriptor15.png",
                title=f"{name}: 15-channel descriptor (unknown space)",
            )
        summary[name] = {
            "objects": [m.object_id for m in scene.models],
            "settled": scene.complete,
            "physics_steps": scene.steps,
            "points": int(len(views.points)),
            "cloud_voxels": len(cloud),
            "samples_kept": int(len(cand.samples)),
            "grasp_candidates": len(cand),
            "ms_sense": round((t1 - t0) * 1e3, 2),
            "ms_candidates": round((t2 - t1) * 1e3, 2),
            "us_per_descriptor": round((t3 - t2) * 1e6 / max(len(cand), 1), 1),
        }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
