"""Command line: ``pydesc demo`` (the main job) and ``pydesc pictures`` (grasps of a mesh file)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _demo(args: argparse.Namespace) -> int:
    from pydesc.demo import run_demo

    summary = run_demo(args.out, n_samples=args.samples, seed=args.seed)
    print(json.dumps(summary, indent=2))
    print(f"pictures written to {Path(args.out).resolve()}")
    return 0


def _load_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a Wavefront OBJ (v / f lines; polygons fanned) or an .npz with
    ``vertices`` and ``faces``."""
    from pydesc.geometry import GeometryError

    if not path.exists():
        raise GeometryError(f"invalid argument `mesh`: {path} does not exist")
    if path.suffix == ".npz":
        data = np.load(path)
        return data["vertices"], data["faces"]
    verts, faces = [], []
    for line in path.read_text(errors="replace").splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v" and len(parts) >= 4:
            verts.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f" and len(parts) >= 4:
            idx = [int(p.split("/")[0]) for p in parts[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            faces += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    if not verts or not faces:
        raise GeometryError(f"invalid argument `mesh`: {path} has no vertices or faces")
    return np.array(verts), np.array(faces)


def _pictures(args: argparse.Namespace) -> int:
    from pydesc import geometry as g
    from pydesc.objects import table_mesh
    from pydesc.plots import plot_descriptor, plot_grasps

    v, f = _load_mesh(Path(args.mesh))
    v = v * args.scale
    v = v - [0.0, 0.0, v[:, 2].min()]  # rest the mesh on the table
    views, cloud = g.observe([(v, f), table_mesh()], seed=args.seed)
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=args.samples), seed=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_grasps(cloud.points, cand.poses, out / "grasps.png", highlight=0 if len(cand) else None)
    if len(cand):
        plot_descriptor(g.render_descriptors(cloud, cand.poses[0])[0], out / "descriptor.png")
    print(f"{len(cloud)} voxels, {len(cand)} grasp candidates; pictures in {out.resolve()}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pydesc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="sense a bottle and 7 mugs, sample grasps, write pictures")
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--samples", type=int, default=None, help="grasp samples (default: paper's 100 / 150)")
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(func=_demo)
    pics = sub.add_parser("pictures", help="grasp candidates and a descriptor of one mesh file")
    pics.add_argument("mesh", help="an .obj file or an .npz with vertices/faces")
    pics.add_argument("--scale", type=float, default=1.0, help="multiply vertices by this to get metres")
    pics.add_argument("--out", default="out/pictures")
    pics.add_argument("--samples", type=int, default=100)
    pics.add_argument("--seed", type=int, default=0)
    pics.set_defaults(func=_pictures)
    args = parser.parse_args(argv)
    from pydesc.geometry import GeometryError

    try:
        return int(args.func(args))
    except GeometryError as exc:
        print(f"pydesc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
