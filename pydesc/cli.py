"""Command line: ``pydesc demo`` (the main job), ``pydesc train`` / ``eval`` / ``baseline`` /
``plot`` / ``plan`` (learning, evaluation, planning on real clouds), ``pydesc scene`` (settled,
sensed scenes and their pictures), ``pydesc objects`` (build or import an object set and draw it),
``pydesc pictures`` (grasps of one mesh file)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pydesc.files import write_text_atomic


def _demo(args: argparse.Namespace) -> int:
    from pydesc.demo import run_demo, run_learning_demo

    out = Path(args.out)
    summary = run_demo(out / "scenes", n_samples=args.samples, seed=args.seed)
    print(json.dumps(summary, indent=2))
    print(f"scene pictures written to {(out / 'scenes').resolve()}")
    if args.no_learning:
        return 0
    result = run_learning_demo(
        out, args.preset, episodes=args.episodes, seed=args.seed, progress=not args.no_progress
    )
    print(result["table"])
    print(f"results, learning curve and run folder in {out.resolve()}")
    return 0


def _pictures(args: argparse.Namespace) -> int:
    from pydesc import geometry as g
    from pydesc.objects.imported import load_mesh_file
    from pydesc.objects.lathe import table_mesh
    from pydesc.plots import plot_descriptor, plot_grasps

    model = load_mesh_file(
        args.mesh, args.category, unit_scale=args.scale, repair=args.repair, decomposition="convex_hull"
    )
    views, cloud = g.observe([(model.vertices, model.faces), table_mesh()], seed=args.seed)
    cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=args.samples), seed=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_grasps(cloud.points, cand.poses, out / "grasps.png", highlight=0 if len(cand) else None)
    if len(cand):
        plot_descriptor(g.render_descriptors(cloud, cand.poses[0])[0], out / "descriptor.png")
    print(f"{len(cloud)} voxels, {len(cand)} grasp candidates; pictures in {out.resolve()}")
    return 0


def _object_source(args: argparse.Namespace):
    from pydesc.sim.runs import ObjectSource

    start, count = None, 10
    if args.object_seeds:
        try:
            first, _, n = args.object_seeds.partition(":")
            start, count = int(first), int(n or 10)
        except ValueError:
            raise ValueError(f"--object-seeds expects START:COUNT, got {args.object_seeds!r}") from None
    return ObjectSource(args.category, args.split, start, count, args.objects)


def _seed_list(args: argparse.Namespace) -> list[int]:
    if args.count < 1:
        raise ValueError(f"--count must be at least 1, got {args.count}")
    return list(range(args.seed, args.seed + args.count))


def _scene(args: argparse.Namespace) -> int:
    from pydesc.geometry import SensorConfig
    from pydesc.sim.runs import load_objects, run_scenes
    from pydesc.sim.sensing import SensingConfig

    sensing = SensingConfig(
        sensor=SensorConfig(depth_noise_std_m=args.depth_noise_m),
        camera_rotation_noise_deg=args.pose_noise_deg,
        camera_translation_noise_m=args.pose_noise_m,
    )
    objects = load_objects(_object_source(args))
    records = run_scenes(objects, args.kind, _seed_list(args), args.out, sensing=sensing, face=args.face)
    for r in records:
        s = r.summary()
        line = (
            f"{s['kind']} {s['seed']}: {len(s['objects'])} object(s), "
            f"{'at rest' if s['complete'] else 'NOT settled'}"
            f" after {s['steps']} steps, {s['cloud_voxels']} voxels, "
            f"{s['ms_build_and_settle']:.0f} ms scene + {s['ms_sense']:.0f} ms sensing"
        )
        if "registration" in s:
            before, after = s["registration"][0]["object_point_error_mm"]
            line += f", registration {before:.1f} -> {after:.1f} mm"
        print(line)
    print(f"pictures and scenes.json in {Path(args.out).resolve()}")
    return 0


def _objects(args: argparse.Namespace) -> int:
    from pydesc.objects.pictures import plot_objects
    from pydesc.sim.runs import load_objects

    objects = load_objects(_object_source(args))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [
        {
            "id": m.object_id,
            "height_m": round(m.height_m, 4),
            "volume_cm3": round(m.volume_m3 * 1e6, 2),
            "mass_kg": round(m.mass_kg, 4),
            "convex_parts": len(m.convex_parts),
            "source": m.source,
        }
        for m in objects
    ]
    write_text_atomic(out / "objects.json", json.dumps(rows, indent=1))
    picture = plot_objects(objects[: args.max_pictures], out / "objects.png")
    for r in rows:
        size = f"{r['height_m']:.3f} m  {r['volume_cm3']:8.1f} cm3  {r['mass_kg']:.3f} kg"
        print(f"{r['id']:>24}  {size}  {r['convex_parts']} parts")
    print(f"{len(rows)} objects; {picture} and objects.json in {out.resolve()}")
    return 0


def _add_object_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--category", default="mug", help="object category (default mug)")
    parser.add_argument(
        "--split", default="train", choices=["train", "test"], help="paper pool (default train)"
    )
    parser.add_argument(
        "--object-seeds",
        default=None,
        metavar="START:COUNT",
        help="generate these seeds instead of a paper pool",
    )
    parser.add_argument(
        "--objects", default=None, metavar="FOLDER", help="import the meshes of a folder instead"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pydesc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser(
        "demo", help="the main job: scene pictures, a short training run on bottles, evaluation vs random"
    )
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--samples", type=int, default=None, help="grasp samples (default: paper's 100 / 150)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--preset", default="demo", help="training preset (default demo; tiny for a smoke run)")
    demo.add_argument("--episodes", type=int, default=100, help="test episodes per policy (default 100)")
    demo.add_argument("--no-learning", action="store_true", help="only the scene pictures")
    demo.add_argument("--no-progress", action="store_true")
    demo.set_defaults(func=_demo)
    scene = sub.add_parser(
        "scene", help="settle scenes in SAPIEN, sense them, write pictures and scenes.json"
    )
    scene.add_argument("--kind", default="isolation", choices=["isolation", "clutter"])
    _add_object_options(scene)
    scene.add_argument("--seed", type=int, default=0, help="first scene seed")
    scene.add_argument("--count", type=int, default=1, help="number of scenes")
    scene.add_argument("--face", default=None, help="isolation: the face to rest on (default: drawn)")
    scene.add_argument("--depth-noise-m", type=float, default=0.0, help="depth noise std (default 0, paper)")
    scene.add_argument("--pose-noise-deg", type=float, default=0.0, help="camera rotation noise std")
    scene.add_argument("--pose-noise-m", type=float, default=0.0, help="camera translation noise std")
    scene.add_argument("--out", default="out/scene")
    scene.set_defaults(func=_scene)
    objs = sub.add_parser("objects", help="build (or import) an object set, list it and draw it")
    _add_object_options(objs)
    objs.add_argument("--max-pictures", type=int, default=24, help="objects drawn in objects.png")
    objs.add_argument("--out", default="out/objects")
    objs.set_defaults(func=_objects)
    pics = sub.add_parser("pictures", help="grasp candidates and a descriptor of one mesh file")
    pics.add_argument("mesh", help="a mesh file: .obj, .stl, .ply, .glb or .gltf")
    pics.add_argument("--category", default="bottle", help="object category (for its mass)")
    pics.add_argument("--scale", type=float, default=None, help="multiply vertices by this to get metres")
    pics.add_argument("--repair", action="store_true", help="repair open or inside-out meshes")
    pics.add_argument("--out", default="out/pictures")
    pics.add_argument("--samples", type=int, default=100)
    pics.add_argument("--seed", type=int, default=0)
    pics.set_defaults(func=_pictures)
    from pydesc.cli_learn import add_learning_commands

    add_learning_commands(sub)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["plan"]:  # `plan` has its own parser (pydesc.plan), --help included
        from pydesc.plan import plan_main

        return plan_main(argv[1:])
    args = parser.parse_args(argv)
    from pydesc.learn.rollouts import RolloutError
    from pydesc.learn.sarsa import RunError
    from pydesc.sim.physics import SimulationError

    try:
        return int(args.func(args))
    except (ValueError, FileNotFoundError) as exc:  # GeometryError, MeshError, unknown category, ...
        print(f"pydesc: error: {exc}", file=sys.stderr)
        return 2
    except RunError as exc:  # a run folder that cannot be started or resumed; nothing was changed
        print(f"pydesc: error: {exc}", file=sys.stderr)
        return 2
    except (SimulationError, RolloutError) as exc:
        print(
            f"pydesc: {'simulation' if isinstance(exc, SimulationError) else 'rollout'} error: {exc}",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
