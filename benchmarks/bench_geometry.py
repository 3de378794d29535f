"""Geometry-core benchmark (issue 2): two depth views, normals, candidates (100 and 150 samples) and
descriptors on a fixed bottle scene and a fixed 7-mug scene, Rust with 1 and 2 threads, each as a
ratio against the NumPy reference run in the same job (the reference on a subset where it is slow).

Run:  python benchmarks/bench_geometry.py            (prints a markdown table)
Threads are set per child process with RAYON_NUM_THREADS, so each row runs in a fresh interpreter.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
import numpy as np
from pydesc import geometry as g, reference as ref
from pydesc.objects import bottle_mesh, seven_mug_scene, table_mesh

def best(fn, reps):
    times = []
    for _ in range(reps):
        t = time.perf_counter(); out = fn(); times.append(time.perf_counter() - t)
    return min(times), out

scene = sys.argv[1]
table = table_mesh()
if scene == "bottle":
    meshes, poses = [bottle_mesh(), table], np.stack([np.eye(4)] * 2)
else:
    objs = seven_mug_scene(seed=0)
    meshes = [(v, f) for v, f, _ in objs] + [table]
    poses = np.stack([T for _, _, T in objs] + [np.eye(4)])
res = {}
t_views, views = best(lambda: g.render_depth(meshes, poses), 5)
res["views_ms"] = t_views * 1e3
keep = g.crop(views.points)
masks = (np.uint8(1) << views.view_index[keep]).astype(np.uint8)
pts, vmask = g.voxelize(views.points[keep], masks)
t_norm, normals = best(lambda: g.estimate_normals(pts, vmask, views.camera_positions), 5)
res["normals_ms"] = t_norm * 1e3
res["cloud_points"] = int(len(pts))
cloud = g.Cloud(pts, normals, vmask, views.camera_positions)
for n in (100, 150):
    t_c, cand = best(lambda: g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=n), seed=0), 5)
    res[f"candidates_{n}_ms"] = t_c * 1e3
    res[f"hands_{n}"] = len(cand)
cand = g.sample_grasp_candidates(cloud, g.CandidateConfig(n_samples=100), seed=0)
t_d, _ = best(lambda: g.render_descriptors(cloud, cand.poses), 3)
res["descriptor_us"] = t_d * 1e6 / max(len(cand), 1)
t_d8, _ = best(lambda: g.render_descriptors(cloud, cand.poses, dtype=np.uint8), 3)
res["descriptor_u8_us"] = t_d8 * 1e6 / max(len(cand), 1)
res["decision_step_ms"] = res["views_ms"] + res["normals_ms"] + res["candidates_100_ms"] + t_d * 1e3
if sys.argv[2] == "1":
    # NumPy reference, same inputs; on subsets where it is slow, scaled per unit.
    small = g.SensorConfig(intrinsics=g.CameraIntrinsics(32, 32, 55.0, 55.0, 16.0, 16.0))
    t, _ = best(lambda: ref.ray_cast_depth(meshes, poses, views.camera_poses, *small.intrinsics.as_tuple()), 1)
    res["ref_views_ms"] = t * 1e3 * (128 * 128) / (32 * 32)  # per-pixel cost scaled to 128x128
    t, _ = best(lambda: ref.estimate_normals(pts, vmask, views.camera_positions), 1)
    res["ref_normals_ms"] = t * 1e3
    t, rc = best(lambda: ref.sample_grasp_candidates(pts, normals, vmask, 0, n_samples=100), 1)
    res["ref_candidates_100_ms"] = t * 1e3
    sub = cand.poses[:40]
    t, _ = best(lambda: ref.render_descriptors(pts, normals, sub), 1)
    res["ref_descriptor_us"] = t * 1e6 / len(sub)
print(json.dumps(res))
"""


def run(scene: str, threads: str, with_reference: bool) -> dict:
    env = dict(os.environ, RAYON_NUM_THREADS=threads)
    out = subprocess.run(
        [sys.executable, "-c", CHILD, scene, "1" if with_reference else "0"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def main() -> None:
    rows = []
    for scene in ("bottle", "seven_mugs"):
        one = run(scene, "1", with_reference=True)
        two = run(scene, "2", with_reference=False)
        rows.append((scene, one, two))
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}"
    )
    print()
    print("| scene | stage | NumPy reference | Rust 1 thread | Rust 2 threads | speed-up (1 thread) |")
    print("|---|---|---|---|---|---|")
    stages = [
        ("two depth views 128×128 (ms)", "views_ms"),
        ("normals, k = 30 (ms)", "normals_ms"),
        ("candidates, 100 samples (ms)", "candidates_100_ms"),
        ("candidates, 150 samples (ms)", "candidates_150_ms"),
        ("descriptor 12×60×60 float32 (µs each)", "descriptor_us"),
        ("descriptor 12×60×60 uint8 (µs each)", "descriptor_u8_us"),
        ("whole decision step, 100 samples (ms)", "decision_step_ms"),
    ]
    for scene, one, two in rows:
        for label, key in stages:
            ref_v = one.get("ref_" + key)
            ratio = f"{ref_v / one[key]:.0f}×" if ref_v else "–"
            ref_s = f"{ref_v:.1f}" if ref_v else "–"
            print(
                f"| {scene} ({one['cloud_points']} pts) | {label} | {ref_s} | {one[key]:.2f} | {two[key]:.2f} | {ratio} |"
            )
    print()
    for scene, one, _ in rows:
        print(f"{scene}: {one['hands_100']} hands from 100 samples, {one['hands_150']} from 150")


if __name__ == "__main__":
    main()
