"""The README's main job, ``pydesc demo``, in two parts.

1. :func:`run_learning_demo`: a short batch-Sarsa run (the ``demo`` preset) on two-step isolation
   bottles of the paper's training pool, then a greedy evaluation on the *test* pool beside the
   random baseline on the same scenes: a results table (markdown + JSON) and the learning curve.
2. :func:`run_demo`: a test-pool bottle alone on the table and a clutter of seven test-pool mugs,
   settled by SAPIEN physics and sensed by the paper's two views; GPD-style grasp candidates, their
   descriptors, and pictures a person can check.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from pydesc import geometry as g
from pydesc.files import write_text_atomic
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


def run_learning_demo(
    out_dir: str | Path = "out/demo",
    preset_name: str = "demo",
    episodes: int = 100,
    seed: int = 0,
    progress: bool = True,
    **config_changes: Any,
) -> dict:
    """Train (``out_dir/run``), evaluate the learned policy and the random baseline on the same
    ``episodes`` test scenes, write ``results.md``, ``results.json`` and ``learning_curve.png``."""
    from pydesc.evaluation import evaluate_many
    from pydesc.learn.config import preset
    from pydesc.learn.episodes import env_kwargs
    from pydesc.learn.policy import QPolicy
    from pydesc.learn.sarsa import Trainer
    from pydesc.policies import UniformRandomPolicy

    out = Path(out_dir)
    run = out / "run"
    config = preset(preset_name, "two-step-isolation", seed=seed, **config_changes)
    t0 = time.perf_counter()
    resume = (run / "config.json").exists()
    trainer = Trainer(config, run, resume=resume, progress=progress)
    summary = trainer.train()
    t_train = time.perf_counter() - t0
    trainer_net = trainer.net
    overrides = {k: v for k, v in env_kwargs(trainer.env_json).items() if k != "split"}
    comparison = evaluate_many(
        [QPolicy(trainer_net, name=f"learned ({preset_name} preset)"), UniformRandomPolicy()],
        "two-step-isolation",
        episodes=episodes,
        seed=seed,
        json_dir=out / "evaluation",
        progress=progress,
        split="test",
        **overrides,
    )
    t_eval = time.perf_counter() - t0 - t_train
    table = comparison.to_markdown()
    write_text_atomic(
        out / "results.md",
        f"# pydesc demo: two-step isolation, bottles (train pool → test pool)\n\n{table}\n\n"
        f"Training: `{preset_name}` preset, {summary.rounds_done} rounds, {t_train / 60:.1f} min; "
        f"evaluation: {episodes} greedy episodes per policy on the same test scenes, "
        f"{t_eval / 60:.1f} min.\n",
    )
    shutil.copyfile(run / "learning_curve.png", out / "learning_curve.png")
    result = {
        "table": table,
        "rates": {r.policy: r.rate for r in comparison.results},
        "train_minutes": t_train / 60,
        "eval_minutes": t_eval / 60,
        "run": str(run),
    }
    write_text_atomic(out / "results.json", json.dumps(result, indent=2))
    return result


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
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2))
    return summary
