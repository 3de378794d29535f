"""Object generator benchmark (issue 3): generated objects per second per category, as a ratio
against the old fixed synthetic meshes of :mod:`pydesc.objects.lathe` timed in the same process.

The baseline builds a mesh only (no booleans, no hulls, no checks); the generator's row includes
everything a pool entry costs: drawing the parameters, manifold3d solids and booleans, the convex
decomposition, the validity checks and the mass properties. The `from_mesh` column isolates the part
of that cost any object source pays: :meth:`ObjectModel.from_mesh` (validation, trimesh mass
properties) on the generated mesh.

Run:  python benchmarks/bench_objects.py [--objects N]      (prints a markdown table)
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from importlib.metadata import version

from pydesc.machine import cpu_model
from pydesc.objects import generator as gen
from pydesc.objects.lathe import bottle_mesh, mug_mesh
from pydesc.objects.model import ObjectModel


def per_call_ms(fn: Callable[[int], object], count: int, repeats: int = 3) -> float:
    """Best over ``repeats`` of the mean time [ms] of ``fn(i)`` for ``i`` in ``range(count)``."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(count):
            fn(i)
        best = min(best, (time.perf_counter() - start) / count)
    return best * 1e3


def bench_generator(count: int) -> list[tuple[str, float, float, float]]:
    """Rows ``(category, generator ms, of which from_mesh ms, baseline ms)``, per object."""
    baselines: dict[str, Callable[[int], object]] = {
        "bottle": lambda i: bottle_mesh(),
        "mug": lambda i: mug_mesh(),
    }
    rows = []
    for category in ("bottle", "mug"):
        gen.generate(category, 0)  # warm-up: imports, caches
        base = per_call_ms(baselines[category], count)
        full = per_call_ms(lambda i, c=category: gen.generate(c, i), count)
        models = [gen.generate(category, i) for i in range(count)]
        check = per_call_ms(
            lambda i, ms=models, c=category: ObjectModel.from_mesh(
                "m", c, ms[i].vertices, ms[i].faces, ms[i].convex_parts
            ),
            count,
        )
        rows.append((category, full, check, base))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--objects", type=int, default=40, help="distinct seeds timed per category")
    args = parser.parse_args(argv)

    print(f"Machine: {cpu_model()}, {os.cpu_count()} logical CPUs, "
          f"Python {platform.python_version()}, numpy {version('numpy')}, manifold3d {version('manifold3d')}, "
          f"trimesh {version('trimesh')}; generator v{gen.GENERATOR_VERSION}, {args.objects} seeds per category")  # fmt: skip
    print()
    print(
        "| category | generator ms / object | objects / s | of which `from_mesh` ms | baseline (lathe) ms | ratio vs baseline |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for category, ms, check, base in bench_generator(args.objects):
        print(f"| {category} | {ms:.2f} | {1e3 / ms:.0f} | {check:.2f} | {base:.3f} | {ms / base:.1f}× |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
