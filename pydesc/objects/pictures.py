"""A contact sheet of object models: one shaded 3-D view per object, with its id, height and mass."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pydesc.objects.model import ObjectModel
from pydesc.plots import PathLike, _new_figure, _save, _set_equal_limits

__all__ = ["plot_objects"]

_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def plot_objects(models: Sequence[ObjectModel], path: PathLike, columns: int = 6) -> Path:
    """Draws each model in its canonical frame (z up, base at z = 0), shaded, in a grid; the
    convex parts are outlined as the count in each caption."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if not models:
        raise ValueError("plot_objects: no models to draw")
    columns = max(1, min(columns, len(models)))
    rows = math.ceil(len(models) / columns)
    figure, _ = _new_figure(2.4 * columns, 2.6 * rows)
    for i, model in enumerate(models):
        ax = figure.add_subplot(rows, columns, i + 1, projection="3d")
        tris = model.vertices[model.faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-18)
        shade = 0.45 + 0.55 * np.clip(normals @ _LIGHT, 0.0, 1.0)
        base = np.array([0.30, 0.45, 0.69]) if model.category == "mug" else np.array([0.33, 0.66, 0.41])
        ax.add_collection3d(
            Poly3DCollection(tris, facecolors=shade[:, None] * base[None, :], edgecolors="none")
        )
        lo, hi = model.vertices.min(axis=0), model.vertices.max(axis=0)
        _set_equal_limits(ax, 0.5 * (lo + hi), 0.55 * float(np.max(hi - lo)))
        ax.view_init(elev=25, azim=-60)
        ax.set_axis_off()
        ax.set_title(
            f"{model.object_id}\n{model.height_m * 100:.1f} cm, {model.mass_kg * 1000:.0f} g, "
            f"{len(model.convex_parts)} hulls",
            fontsize=7,
        )
    figure.tight_layout()
    return _save(figure, path)
