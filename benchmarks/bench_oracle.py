"""Static oracle benchmark (issue 4): ms per grasp outcome (``assume``, ``antipodal``) and per
``static`` place outcome, on real candidates (sensed scene → GPD-style sampler) and the paper's
42-pose place set.

Baseline in the same run: the same checks written directly on trimesh, as one would without this
module: ``trimesh.collision.CollisionManager`` (python-fcl underneath, meshes registered once) for
the object/hand-vs-scene collisions, hand boxes as trimesh boxes, the gap from all mesh vertices,
and the grasped object found by resampling the surface per query (no per-scene point cache).
Timings exclude the memo cache (a cache hit is timed in its own column).

Run:  python benchmarks/bench_oracle.py [--repeats N]      (prints a markdown table)
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")

import trimesh  # noqa: E402
from trimesh.collision import CollisionManager  # noqa: E402

from pydesc.geometry import CandidateConfig, sample_grasp_candidates  # noqa: E402
from pydesc.objects.generator import generate_bottle, generate_mug  # noqa: E402
from pydesc.sim.grasps import GraspOracle, grasp_oracle, surface_samples  # noqa: E402
from pydesc.sim.hand import closing_region, hand_boxes  # noqa: E402
from pydesc.sim.physics import TABLE_THICKNESS_M, PhysicsConfig  # noqa: E402
from pydesc.sim.places import PlaceOracle, free_table_spot, place_oracle, two_step_place_set  # noqa: E402
from pydesc.sim.scenes import make_clutter_scene, make_isolation_scene  # noqa: E402
from pydesc.sim.sensing import sense_scene  # noqa: E402


class TrimeshBaseline:
    """The oracle's checks written naively on trimesh's CollisionManager."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.manager = CollisionManager()
        half = PhysicsConfig().table_half_extent_m
        table = trimesh.creation.box((2 * half, 2 * half, TABLE_THICKNESS_M))
        T_table = np.eye(4)
        T_table[2, 3] = -0.5 * TABLE_THICKNESS_M
        self.manager.add_object("table", table, T_table)
        self.meshes = [trimesh.Trimesh(m.vertices, m.faces, process=False) for m in scene.models]
        for i, (mesh, T) in enumerate(zip(self.meshes, scene.poses)):
            self.manager.add_object(f"object:{i}", mesh, T)
        self.region = closing_region()

    def _hand_hits(self, T_world_hand, exclude=None) -> set[str]:
        hits: set[str] = set()
        for b in hand_boxes():
            box = trimesh.creation.box(2 * b.half_extents)
            _, names = self.manager.in_collision_single(box, T_world_hand @ b.T_hand_box, return_names=True)
            hits |= names
        return hits - {f"object:{exclude}"}

    def grasp(self, T_world_hand, antipodal: bool) -> bool:
        counts = []
        for model, T in zip(self.scene.models, self.scene.poses):
            p, _ = surface_samples(model, 2000, 0)
            w = p @ T[:3, :3].T + T[:3, 3]
            local = (w - T_world_hand[:3, 3]) @ T_world_hand[:3, :3]
            counts.append(
                int((np.abs(local - self.region.T_hand_box[:3, 3]) < self.region.half_extents).all(1).sum())
            )
        if max(counts) == 0:
            return False
        return not (antipodal and self._hand_hits(T_world_hand))

    def place(self, index, T_hand_object, T_world_hand) -> str:
        T = T_world_hand @ T_hand_object
        _, names = self.manager.in_collision_single(self.meshes[index], T, return_names=True)
        names = (names - {f"object:{index}"}) | self._hand_hits(T_world_hand, exclude=index)
        gap = float((self.scene.models[index].vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min())
        if names or gap <= 0:
            return "collision"
        if np.degrees(np.arccos(np.clip(T[2, 2], -1, 1))) > 20:
            return "tilt"
        return "ok" if gap <= 0.03 else "too high"


def _per_call_ms(fn, items, repeats: int) -> float:
    started = time.perf_counter()
    for _ in range(repeats):
        for item in items:
            fn(item)
    return 1e3 * (time.perf_counter() - started) / (repeats * len(items))


def _bench_scene(name: str, scene, repeats: int) -> list[tuple[str, str, int, float, float, float]]:
    """Rows (scene, outcome, queries, ours ms, baseline ms, cache-hit ms) for one scene."""
    grasps = sample_grasp_candidates(sense_scene(scene).cloud, seed=0).poses
    oracle, places, base = grasp_oracle(scene), place_oracle(scene), TrimeshBaseline(scene)
    held = [(g.object_index, g.T_hand_object) for T in grasps if (g := oracle.outcome(T, "assume")).success]
    P = two_step_place_set(free_table_spot(scene, seed=0))
    pairs = [(i, T_ho, T) for i, T_ho in held[:10] for T in P]
    # The baseline is slow: both sides run on the same first 20 grasps and 84 (grasp, place) pairs.
    grasps, pairs = grasps[:20], pairs[:84]
    rows = []
    for mode in ("assume", "antipodal"):
        ours = _per_call_ms(lambda T, m=mode: oracle._compute(T, m), grasps, repeats)
        theirs = _per_call_ms(lambda T, m=mode: base.grasp(T, m == "antipodal"), grasps, 1)
        for T in grasps:
            oracle.outcome(T, mode)  # fill the cache: the next pass times hits only
        hit = _per_call_ms(lambda T, m=mode: oracle.outcome(T, m), grasps, repeats)
        rows.append((name, f"grasp `{mode}`", len(grasps), ours, theirs, hit))
    ours = _per_call_ms(lambda q: places._static(q[0], q[1], q[2], None), pairs, repeats)
    theirs = _per_call_ms(lambda q: base.place(*q), pairs, 1)
    for q in pairs:
        places.outcome(*q)
    hit = _per_call_ms(lambda q: places.outcome(*q), pairs, repeats)
    rows.append((name, "place `static`", len(pairs), ours, theirs, hit))
    return rows


def _bench_physics(name, scene) -> list[tuple[str, str, int, float, float]]:
    """``physics`` grasps and places, against the ``antipodal`` / ``static`` checks of the same
    queries in the same run (each ``physics`` outcome builds its own SAPIEN scene)."""
    sensed = sense_scene(scene)
    grasps = list(sample_grasp_candidates(sensed.cloud, CandidateConfig(), seed=0).poses)[:12]
    oracle = GraspOracle(scene)
    places = PlaceOracle(scene)
    rows = []
    ours = _per_call_ms(lambda T: oracle._compute(T, "physics"), grasps, 1)
    base = _per_call_ms(lambda T: oracle._compute(T, "antipodal"), grasps, 3)
    rows.append((name, "grasp `physics` (vs `antipodal`)", len(grasps), ours, base))
    held = [(g.object_index, g.T_hand_object) for T in grasps if (g := oracle.outcome(T, "assume")).success]
    P = two_step_place_set(free_table_spot(scene, seed=0))
    # Only places that pass the release checks are simulated; time those (the others cost ~0.3 ms).
    pairs = [(i, T_ho, T) for i, T_ho in held[:6] for T in P]
    simulated = [q for q in pairs if places._static(q[0], q[1], q[2], None).reason in ("ok", "tilt")][:20]
    if simulated:
        ours = _per_call_ms(lambda q: places._physics(q[0], q[1], q[2], None), simulated, 1)
        base = _per_call_ms(lambda q: places._static(q[0], q[1], q[2], None), simulated, 3)
        rows.append((name, "place `physics`, simulated (vs `static`)", len(simulated), ours, base))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=10, help="passes over each query set")
    args = parser.parse_args()
    scenes = {
        "isolation bottle": make_isolation_scene(generate_bottle(3), seed=1),
        "isolation mug": make_isolation_scene(generate_mug(2), seed=2),
        "clutter bottles (7)": make_clutter_scene([generate_bottle(s) for s in range(4)], seed=0),
    }
    rows = [row for name, scene in scenes.items() for row in _bench_scene(name, scene, args.repeats)]

    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    print()
    print(
        "| scene | outcome | queries | pydesc (ms) | trimesh CollisionManager baseline (ms) | speed-up | cache hit (ms) | target |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, what, n, ours, theirs, hit in rows:
        target = "< 1 ms" if "place" in what else ""
        print(
            f"| {name} | {what} | {n} | {ours:.3f} | {theirs:.3f} | {theirs / ours:.1f}× | {hit:.4f} | {target} |"
        )

    physics_rows = [row for name, scene in scenes.items() for row in _bench_physics(name, scene)]
    print()
    print(
        "| scene | outcome | queries | physics (ms) | check of the same queries (ms) | physics / check | target |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, what, n, ours, base in physics_rows:
        target = "< 100 ms" if "grasp" in what else "< 20 ms"
        print(f"| {name} | {what} | {n} | {ours:.1f} | {base:.3f} | {ours / base:.0f}× | {target} |")


if __name__ == "__main__":
    main()
