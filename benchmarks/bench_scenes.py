"""Scene benchmark (issue 3): build and settle isolation and 7-object clutter scenes in SAPIEN, sense
them from the paper's two views, register views under pose noise.

Baselines in the same run:
* settling: the same scene simulated for the full step cap without rest detection (what a fixed
  "simulate N seconds" loop costs);
* ray casting: trimesh's pure-NumPy ray caster (``RayMeshIntersector``, no embree) on the same scene.

Run:  python benchmarks/bench_scenes.py [--seeds N]      (prints a markdown table)
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")

from pydesc.geometry import camera_poses, process_cloud, render_depth  # noqa: E402
from pydesc.objects.generator import generate_bottle, generate_mug  # noqa: E402
from pydesc.sim.physics import PhysicsScene  # noqa: E402
from pydesc.sim.scenes import SceneConfig, make_clutter_scene, make_isolation_scene  # noqa: E402
from pydesc.sim.sensing import SensingConfig, sense_scene  # noqa: E402


def _timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t, out


def _fixed_duration(scene, seconds: float) -> float:
    """Baseline: rebuild the scene at its initial poses and simulate the whole cap."""
    cfg = SceneConfig().physics
    started = time.perf_counter()
    sim = PhysicsScene(cfg)
    for model, pose in zip(scene.models, scene.initial_poses):
        sim.add_object(model, pose)
    sim.step(int(round(seconds / cfg.timestep_s)))
    return time.perf_counter() - started


def _trimesh_views(scene) -> float:
    """Baseline: the two 128×128 depth views by trimesh's NumPy ray caster."""
    import trimesh
    from trimesh.ray.ray_triangle import RayMeshIntersector

    from pydesc.objects.lathe import table_mesh

    parts = [
        trimesh.Trimesh(scene.world_vertices(i), m.faces, process=False) for i, m in enumerate(scene.models)
    ]
    tv, tf = table_mesh()
    parts.append(trimesh.Trimesh(tv, tf, process=False))
    world = trimesh.util.concatenate(parts)
    caster = RayMeshIntersector(world)
    u, v = np.meshgrid(np.arange(128) + 0.5, np.arange(128) + 0.5)
    rays_cam = np.stack([(u - 64) / 220.0, (v - 64) / 220.0, np.ones_like(u)], axis=-1).reshape(-1, 3)
    started = time.perf_counter()
    for T in camera_poses():
        dirs = rays_cam @ T[:3, :3].T
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        caster.intersects_first(np.repeat(T[:3, 3][None], len(dirs), axis=0), dirs)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=20, help="scenes per row (clutter rows use a quarter)")
    args = parser.parse_args()
    n_iso, n_clutter = args.seeds, max(2, args.seeds // 4)
    pools = {
        "mug": [generate_mug(s) for s in range(8)],
        "bottle": [generate_bottle(s) for s in range(8)],
    }
    # Warm up SAPIEN's import and the extension.
    make_isolation_scene(pools["mug"][0], seed=0)

    rows = []
    for category, pool in pools.items():
        for kind, count in (("isolation", n_iso), ("clutter", n_clutter)):
            build, sense_t, fixed, steps, rest = [], [], [], [], []
            for seed in range(count):
                if kind == "isolation":
                    t, scene = _timed(make_isolation_scene, pool[seed % len(pool)], seed=seed)
                    cap = SceneConfig().isolation_settle_time_s
                else:
                    t, scene = _timed(make_clutter_scene, pool, seed=seed)
                    cap = SceneConfig().clutter_settle_time_s
                build.append(t)
                steps.append(scene.steps)
                rest.append(scene.complete if kind == "clutter" else scene.at_rest)
                t_sense, _ = _timed(sense_scene, scene)
                sense_t.append(t_sense)
                if seed < 3:
                    fixed.append(_fixed_duration(scene, cap))
            ms = lambda xs: 1e3 * float(np.mean(xs))  # noqa: E731
            rows.append(
                {
                    "row": f"{kind} {category}",
                    "count": count,
                    "build_settle_ms": ms(build),
                    "steps": float(np.mean(steps)),
                    "at_rest": f"{sum(rest)}/{len(rest)}",
                    "fixed_ms": ms(fixed),
                    "sense_ms": ms(sense_t),
                    "total_ms": ms(build) + ms(sense_t),
                    "scene": scene,
                }
            )

    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}"
    )
    print()
    print(
        "| scene | scenes | build + settle (ms) | steps | at rest | fixed-cap baseline (ms) | settle speed-up | sense (ms) | settled + sensed (ms) | target |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        target = 30 if r["row"].startswith("isolation") else 500
        speedup = r["fixed_ms"] / r["build_settle_ms"]
        print(
            f"| {r['row']} | {r['count']} | {r['build_settle_ms']:.1f} | {r['steps']:.0f} | {r['at_rest']} | "
            f"{r['fixed_ms']:.1f} | {speedup:.1f}× | {r['sense_ms']:.1f} | {r['total_ms']:.1f} | < {target} |"
        )

    # Ray casting against trimesh's NumPy caster, on the last isolation mug and clutter mug scenes.
    print()
    print("| scene | two 128×128 views with table, pydesc Rust (ms) | trimesh NumPy caster (ms) | speed-up |")
    print("|---|---|---|---|")
    for r in rows:
        if r["row"] == "isolation mug":  # trimesh's caster takes ~30 s here; clutter would take minutes
            scene = r["scene"]
            t_rust = min(
                _timed(render_depth, scene.meshes(), scene.poses, table_half_extent_m=0.5)[0]
                for _ in range(5)
            )
            t_tm = _trimesh_views(scene)
            print(f"| {r['row']} | {t_rust * 1e3:.1f} | {t_tm * 1e3:.0f} | {t_tm / t_rust:.0f}× |")

    # Stages of sensing on a clutter scene.
    scene = rows[1]["scene"]
    t_render, views = _timed(render_depth, scene.meshes(), scene.poses, table_half_extent_m=0.5)
    t_cloud, cloud = _timed(process_cloud, views)
    print()
    print(
        f"sensing stages (clutter mug, {len(cloud)} voxels): ray cast {t_render * 1e3:.1f} ms, "
        f"crop + voxelize + normals {t_cloud * 1e3:.1f} ms"
    )

    # Registration under pose noise (3°, 1 cm): error of the object points and time.
    print()
    print("| scene | pose noise | object-point error before (mm) | after (mm) | registration (ms) |")
    print("|---|---|---|---|---|")
    noisy = SensingConfig(camera_rotation_noise_deg=3.0, camera_translation_noise_m=0.01)
    for kind, make in (
        ("clutter mug", lambda s: make_clutter_scene(pools["mug"], seed=s)),
        ("clutter bottle", lambda s: make_clutter_scene(pools["bottle"], seed=s)),
        ("isolation mug", lambda s: make_isolation_scene(pools["mug"][s % 8], seed=s)),
        ("isolation bottle", lambda s: make_isolation_scene(pools["bottle"][s % 8], seed=s)),
    ):
        before, after, secs = [], [], []
        for s in range(n_clutter):
            (rep,) = sense_scene(make(s), noisy, seed=100 + s).registration
            before.append(rep.point_error_before_m)
            after.append(rep.point_error_after_m)
            secs.append(rep.seconds)
        print(
            f"| {kind} ({n_clutter} scenes) | 3°, 1 cm | {1e3 * np.median(before):.1f} (median) | "
            f"{1e3 * np.median(after):.1f} (median), worst {1e3 * np.max(after):.1f} | {1e3 * np.mean(secs):.0f} |"
        )


if __name__ == "__main__":
    main()
