"""Picture of a settled scene beside what the sensor made of it (a PNG a person can check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pydesc.plots import PathLike, _new_figure, _save, _set_equal_limits, _subsample
from pydesc.sim.scenes import SettledScene
from pydesc.sim.sensing import SensedScene

__all__ = ["plot_scene"]

_OBJECT_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3", "#8c8c8c")
# Voxel view masks: seen by view 0 only, view 1 only, both.
_VIEW_COLOURS = {1: "#1f77b4", 2: "#ff7f0e", 3: "#2ca02c"}
_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def _shaded(colour: str, normals: NDArray[np.float64]) -> NDArray[np.float64]:
    from matplotlib.colors import to_rgb

    base = np.array(to_rgb(colour))
    intensity = 0.45 + 0.55 * np.clip(normals @ _LIGHT, 0.0, 1.0)
    return np.clip(base[None, :] * intensity[:, None], 0.0, 1.0)


def _scene_bounds(scene: SettledScene) -> tuple[NDArray[np.float64], float]:
    verts = np.concatenate([scene.world_vertices(i) for i in range(len(scene.models))])
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    lo[2] = min(lo[2], 0.0)
    centre = 0.5 * (lo + hi)
    return centre, max(0.5 * float(np.max(hi - lo)), 0.03) * 1.1


def plot_scene(
    scene: SettledScene, sensed: SensedScene | None, path: PathLike, title: str | None = None
) -> Path:
    """Left: the settled meshes on the table (shaded, one colour per object). Right: the processed
    cloud, coloured by which view saw each voxel (blue view 0, orange view 1, green both). Both
    panels share the same axes (metres, equal scale); the table top z = 0 is drawn as a grey square."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    figure, _ = _new_figure(12.0 if sensed is not None else 6.5, 6.0)
    centre, half = _scene_bounds(scene)
    panels = 2 if sensed is not None else 1
    table = np.array(
        [
            [centre[0] - half, centre[1] - half, 0.0],
            [centre[0] + half, centre[1] - half, 0.0],
            [centre[0] + half, centre[1] + half, 0.0],
            [centre[0] - half, centre[1] + half, 0.0],
        ]
    )

    ax = figure.add_subplot(1, panels, 1, projection="3d")
    # The table as an outline: a filled polygon this large wins matplotlib's depth sort over objects.
    outline = np.concatenate([table, table[:1]])
    ax.plot(*outline.T, color="0.4", lw=1.0)
    for i, model in enumerate(scene.models):
        tris = scene.world_vertices(i)[model.faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-18)
        colour = _OBJECT_COLOURS[i % len(_OBJECT_COLOURS)]
        ax.add_collection3d(Poly3DCollection(tris, facecolors=_shaded(colour, normals), edgecolors="none"))
    _set_equal_limits(ax, centre, half)
    ax.view_init(elev=30, azim=45)
    ax.set_title("settled scene (true meshes)")

    if sensed is not None:
        ax2 = figure.add_subplot(1, 2, 2, projection="3d")
        ax2.plot(*outline.T, color="0.4", lw=1.0)
        points = sensed.cloud.points.astype(np.float64)
        masks = sensed.cloud.view_mask
        for mask, colour in _VIEW_COLOURS.items():
            chosen = _subsample(points[masks == mask], 6000)
            label = {1: "view 0", 2: "view 1", 3: "both views"}[mask]
            if len(chosen):
                ax2.scatter(
                    chosen[:, 0], chosen[:, 1], chosen[:, 2], s=0.6, c=colour, label=label, depthshade=False
                )
        _set_equal_limits(ax2, centre, half)
        ax2.view_init(elev=30, azim=45)
        ax2.legend(loc="upper left", markerscale=5, fontsize=8)
        subtitle = f"sensed cloud: {len(points)} voxels"
        if sensed.registration:
            r = sensed.registration[0]
            before, after = r.point_error_before_m * 1e3, r.point_error_after_m * 1e3
            subtitle += f"\nregistration error {before:.1f} → {after:.1f} mm"
        ax2.set_title(subtitle)

    names = ", ".join(sorted({m.category for m in scene.models}))
    state = "at rest" if scene.at_rest else "NOT at rest"
    face = f", on face {scene.resting_face}" if scene.resting_face else ""
    default_title = f"{scene.kind} scene {scene.seed}: {len(scene.models)} {names}{face}"
    figure.suptitle(title or f"{default_title}; {state} after {scene.steps} steps")
    figure.tight_layout()
    return _save(figure, path)
