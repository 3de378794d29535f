"""A tour of the pipeline on one clutter scene: procedural mugs dumped on the table and settled in
SAPIEN, sensed by the paper's two views, GPD-style grasp candidates with their descriptors, and the
static oracle's verdict on each grasp (which mug it holds, whether it is antipodal).

Run:  python examples/clutter_grasps.py [--category mug] [--seed 0] [--out out/example]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from pydesc import geometry as g
from pydesc.objects import load_pool
from pydesc.plots import plot_descriptor, plot_grasps
from pydesc.sim import GraspOracle, make_clutter_scene, sense_scene
from pydesc.sim.pictures import plot_scene


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--category", default="mug", choices=["mug", "bottle"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--samples", type=int, default=150, help="grasp samples (paper, clutter: 150)")
    parser.add_argument("--out", default="out/example")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    pool = load_pool(args.category, "train", progress=True)  # built once, then cached
    scene = make_clutter_scene(pool, seed=args.seed)
    sensed = sense_scene(scene, seed=args.seed)
    candidates = g.sample_grasp_candidates(
        sensed.cloud, g.CandidateConfig(n_samples=args.samples), seed=args.seed
    )

    oracle = GraspOracle(scene)
    verdicts = [oracle.outcome(T, "antipodal") for T in candidates.poses]
    reasons = Counter("antipodal" if v.success else v.reason for v in verdicts)
    good = [i for i, v in enumerate(verdicts) if v.success]

    plot_scene(scene, sensed, out / "scene.png")
    values = np.array([1.0 if v.success else 0.0 for v in verdicts])
    plot_grasps(
        sensed.cloud.points,
        candidates.poses,
        out / "grasps.png",
        values=values,
        highlight=good[0] if good else None,
        title="grasp candidates (yellow: antipodal)",
    )
    if good:
        image = g.render_descriptors(sensed.cloud, candidates.poses[good[0]])[0]
        plot_descriptor(image, out / "descriptor.png", title="descriptor of an antipodal grasp")
    summary = {
        "objects": [m.object_id for m in scene.models],
        "settled": scene.complete,
        "cloud_voxels": len(sensed.cloud),
        "candidates": len(candidates),
        "verdicts": dict(reasons),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
