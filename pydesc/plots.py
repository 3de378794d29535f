"""Matplotlib pictures of what the code computed: grasps on a cloud, descriptors, depth images.

All functions draw on a :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot state, no
display needed), write a PNG and return its path. Units are metres; world z is up.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["plot_grasps", "plot_descriptor", "plot_depth_views", "hand_outline_segments"]

PathLike = str | os.PathLike[str]

_MAX_CLOUD_POINTS = 5000
_PROJECTION_NAMES = ("P0: along hand axis", "P1: along approach", "P2: along closing")
# (row axis, column axis) of each projection's image, in the hand frame (docs/ALGORITHMS.md section 4).
_PROJECTION_AXES = (("x", "y"), ("z", "y"), ("x", "z"))
_CHANNEL_NAMES = ("|n_x|", "|n_y|", "|n_z|", "depth")


def _new_figure(width_in: float, height_in: float):  # -> (Figure, FigureCanvasAgg)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width_in, height_in), dpi=100)
    canvas = FigureCanvasAgg(figure)
    return figure, canvas


def _save(figure, path: PathLike) -> Path:
    from pydesc.files import save_figure

    return save_figure(figure, path, dpi=int(figure.dpi))


# ----------------------------------------------------------------------------------------------
# Grasps
# ----------------------------------------------------------------------------------------------


def hand_outline_segments(
    T_world_hand: ArrayLike,
    *,
    finger_width: float = 0.01,
    outer_width: float = 0.105,
    hand_depth: float = 0.06,
    palm_thickness: float = 0.01,
) -> NDArray[np.float64]:
    """Line segments outlining a two-finger hand, in the world.

    Hand frame: x = approach (palm -> fingertips), y = closing direction, z = hand axis. Drawn in
    the z = 0 plane of the hand: the palm as the rectangle x in [-palm_thickness, 0],
    |y| <= outer_width / 2 (its front edge is the segment at x = 0); the two fingers as segments from
    x = 0 to x = hand_depth at y = +-(outer_width / 2 - finger_width / 2); an approach stub from
    x = -palm_thickness - 0.03 to x = -palm_thickness on y = 0.

    Args:
        T_world_hand: ``(4, 4)`` or ``(M, 4, 4)`` hand poses.
        finger_width, outer_width, hand_depth, palm_thickness: hand geometry [m].

    Returns:
        ``(M, 7, 2, 3)`` float64 segment end points [m] in the world (``M = 1`` for a single pose).
    """
    poses = np.asarray(T_world_hand, dtype=np.float64).reshape(-1, 4, 4)
    half = 0.5 * outer_width
    finger_y = half - 0.5 * finger_width
    back = -palm_thickness
    local = np.array(
        [
            [[0.0, -half, 0.0], [0.0, half, 0.0]],  # palm front (x = 0)
            [[back, -half, 0.0], [back, half, 0.0]],  # palm back
            [[back, -half, 0.0], [0.0, -half, 0.0]],  # palm side
            [[back, half, 0.0], [0.0, half, 0.0]],  # palm side
            [[0.0, -finger_y, 0.0], [hand_depth, -finger_y, 0.0]],  # finger (-y)
            [[0.0, finger_y, 0.0], [hand_depth, finger_y, 0.0]],  # finger (+y)
            [[back - 0.03, 0.0, 0.0], [back, 0.0, 0.0]],  # approach stub
        ]
    )
    rotations, origins = poses[:, :3, :3], poses[:, :3, 3]
    return np.einsum("mij,skj->mski", rotations, local) + origins[:, None, None, :]


def _subsample(points: NDArray[np.float64], limit: int) -> NDArray[np.float64]:
    """At most ``limit`` rows of ``points`` (a fixed-seed random subset, order kept)."""
    if points.shape[0] <= limit:
        return points
    keep = np.sort(np.random.default_rng(0).choice(points.shape[0], limit, replace=False))
    return points[keep]


def _select_hands(
    count: int, max_hands: int, values: NDArray[np.float64] | None, highlight: int | None
) -> NDArray[np.int64]:
    """Indices of the hands to draw: all if few, else the best by value (or evenly spaced)."""
    if count <= max_hands:
        return np.arange(count, dtype=np.int64)
    if values is not None:
        chosen = np.argsort(-values, kind="stable")[:max_hands]
    else:
        chosen = np.linspace(0, count - 1, max_hands).round().astype(np.int64)
    if highlight is not None and highlight not in chosen:
        chosen = np.concatenate([chosen[: max_hands - 1], [highlight]])
    return np.unique(chosen)


def _set_equal_limits(ax, centre: NDArray[np.float64], half_range: float) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.set_xlim(centre[0] - half_range, centre[0] + half_range)
    ax.set_ylim(centre[1] - half_range, centre[1] + half_range)
    ax.set_zlim(centre[2] - half_range, centre[2] + half_range)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.95)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))


def plot_grasps(
    points: ArrayLike,
    poses: ArrayLike,
    path: PathLike,
    *,
    finger_width: float = 0.01,
    outer_width: float = 0.105,
    hand_depth: float = 0.06,
    palm_thickness: float = 0.01,
    highlight: int | None = None,
    max_hands: int = 60,
    title: str | None = None,
    values: ArrayLike | None = None,
) -> Path:
    """Draw a point cloud with hands as gripper outlines (see :func:`hand_outline_segments`).

    Panels: a 3-D view (elevation 30 deg, azimuth 45 deg), a top view (looking down -z, world x to
    the right, y up), and, when ``highlight`` is given, a third close-up of the highlighted hand
    (a 0.2 m cube around its palm). The cloud is drawn as small grey points, subsampled to at most
    5000 (fixed seed, so deterministic). With more than ``max_hands`` poses only ``max_hands`` are
    drawn: the highest ``values`` if given, otherwise evenly spaced indices; the highlighted hand is
    always drawn. Hands are coloured by ``values`` (viridis, with a colourbar) or all in one blue;
    the highlighted hand is red and thicker. All 3-D axes have equal scale.

    Args:
        points: ``(N, 3)`` cloud in the world [m] (N may be 0).
        poses: ``(M, 4, 4)`` ``T_world_hand`` (or one ``(4, 4)``; M may be 0).
        path: output PNG path (parent directories are created).
        finger_width, outer_width, hand_depth, palm_thickness: hand geometry [m].
        highlight: index into ``poses`` of a hand to draw in red, or None.
        max_hands: most hands drawn.
        title: figure title (default: counts of points and hands).
        values: ``(M,)`` per-hand scores (e.g. Q-values) for the colours, or None.

    Returns:
        The PNG path as :class:`pathlib.Path`.
    """
    from matplotlib import cm, colormaps, colors
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    cloud = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    hands = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    count = hands.shape[0]
    scores = None if values is None else np.asarray(values, dtype=np.float64).reshape(-1)
    if scores is not None and scores.shape[0] != count:
        raise ValueError(f"values has {scores.shape[0]} entries for {count} poses")
    if highlight is not None and not 0 <= highlight < count:
        raise ValueError(f"highlight {highlight} out of range for {count} poses")

    shown_cloud = _subsample(cloud, _MAX_CLOUD_POINTS)
    chosen = _select_hands(count, max_hands, scores, highlight)
    geometry = dict(
        finger_width=finger_width,
        outer_width=outer_width,
        hand_depth=hand_depth,
        palm_thickness=palm_thickness,
    )
    segments = hand_outline_segments(hands[chosen], **geometry) if chosen.size else np.zeros((0, 7, 2, 3))

    norm = None
    cmap = colormaps["viridis"]
    if scores is not None and count:
        lo, hi = float(np.min(scores)), float(np.max(scores))
        norm = colors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1e-12)

    # Limits: a cube around everything that is drawn.
    extent_points = [shown_cloud]
    if segments.size:
        extent_points.append(segments.reshape(-1, 3))
    stacked = (
        np.concatenate(extent_points, axis=0) if any(len(p) for p in extent_points) else np.zeros((1, 3))
    )
    lo_xyz, hi_xyz = stacked.min(axis=0), stacked.max(axis=0)
    centre = 0.5 * (lo_xyz + hi_xyz)
    half_range = max(0.5 * float(np.max(hi_xyz - lo_xyz)), 0.02) * 1.05

    views: list[tuple[str, float, float, NDArray[np.float64], float]] = [
        ("view: elevation 30°, azimuth 45°", 30.0, 45.0, centre, half_range),
        ("top view", 90.0, -90.0, centre, half_range),
    ]
    if highlight is not None:
        palm = hands[highlight, :3, 3]
        views.append((f"close-up of hand {highlight}", 30.0, 45.0, palm, 0.1))

    n_panels = len(views)
    colorbar_width = 0.9 if norm is not None else 0.0
    figure, _ = _new_figure(4.6 * n_panels + colorbar_width, 4.9)
    figure.subplots_adjust(
        left=0.01, right=0.99 if norm is None else 0.93, bottom=0.02, top=0.86, wspace=0.08
    )
    axes = []
    for k, (label, elevation, azimuth, view_centre, view_half) in enumerate(views):
        # Fixed draw order (cloud, hands, highlight) instead of mplot3d's depth sorting, so the
        # highlighted hand is never hidden.
        ax = figure.add_subplot(1, n_panels, k + 1, projection="3d", computed_zorder=False)
        axes.append(ax)
        if view_half < half_range:  # close-up: the full cloud near the hand (3-D clipping is unreliable)
            near = np.all(np.abs(cloud - view_centre) <= view_half, axis=1)
            drawn = _subsample(cloud[near], _MAX_CLOUD_POINTS)
        else:
            drawn = shown_cloud
        if drawn.shape[0]:
            ax.scatter(
                drawn[:, 0],
                drawn[:, 1],
                drawn[:, 2],
                s=1.5,
                c="0.55",
                alpha=0.6,
                depthshade=False,
                linewidths=0,
                zorder=1,
            )
        for local_index, hand_index in enumerate(chosen):
            if hand_index == highlight:
                continue
            colour = cmap(norm(scores[hand_index])) if norm is not None and scores is not None else "tab:blue"
            ax.add_collection3d(
                Line3DCollection(segments[local_index], colors=[colour], linewidths=1.4, zorder=2)
            )
        if highlight is not None:
            local_index = int(np.nonzero(chosen == highlight)[0][0])
            ax.add_collection3d(
                Line3DCollection(segments[local_index], colors=["red"], linewidths=3.0, zorder=3)
            )
        _set_equal_limits(ax, view_centre, view_half)
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.set_zlabel("z [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(label, fontsize=10)
        if elevation == 90.0:
            ax.set_zticks([])
            ax.set_zlabel("")

    if title is None:
        title = f"{cloud.shape[0]} points, {count} hands"
    if count > chosen.size:
        title += f" (showing {chosen.size} of {count})"
    figure.suptitle(title, fontsize=12)
    if norm is not None:
        mappable = cm.ScalarMappable(norm=norm, cmap=cmap)
        mappable.set_array(np.asarray(scores))
        colorbar_axes = figure.add_axes((0.945, 0.18, 0.012, 0.6))
        colorbar = figure.colorbar(mappable, cax=colorbar_axes)
        colorbar.set_label("value")
    return _save(figure, path)


# ----------------------------------------------------------------------------------------------
# Descriptor
# ----------------------------------------------------------------------------------------------


def _as_unit_image(image: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(image)
    if array.dtype == np.uint8:
        return array.astype(np.float64) / 255.0
    return np.clip(array.astype(np.float64), 0.0, 1.0)


def plot_descriptor(image: ArrayLike, path: PathLike, title: str | None = None) -> Path:
    """Draw a grasp descriptor channel by channel.

    One row per projection (P0 looking along the hand axis, P1 along the approach, P2 along the
    closing direction); columns ``|n_x|``, ``|n_y|``, ``|n_z|``, ``depth`` (grey, 0 black .. 1 white),
    for 15 channels a fifth column ``unknown`` (channels 12, 13, 14 for P0, P1, P2), and a last column
    with the normal channels composited as RGB = (|n_x|, |n_y|, |n_z|). Row image axis and column
    image axis of each projection are named in the row label (P0: x down, y right; P1: z, y; P2: x, z).

    Args:
        image: ``(12, R, R)`` or ``(15, R, R)`` descriptor (paper: R = 60), float in [0, 1]
            (clipped) or uint8 (divided by 255).
        path: output PNG path.
        title: figure title, or None.

    Returns:
        The PNG path.
    """
    data = _as_unit_image(image)
    if data.ndim != 3 or data.shape[0] not in (12, 15):
        raise ValueError(f"expected (12, R, R) or (15, R, R), got {data.shape}")
    has_unknown = data.shape[0] == 15
    channel_names = list(_CHANNEL_NAMES) + (["unknown"] if has_unknown else []) + ["normals as RGB"]
    n_cols = len(channel_names)
    figure, _ = _new_figure(2.1 * n_cols + 1.0, 2.25 * 3 + (0.5 if title else 0.2))
    grid = figure.add_gridspec(
        3, n_cols, left=0.08, right=0.9, top=0.9 if title else 0.94, bottom=0.03, wspace=0.08, hspace=0.25
    )
    grey_image = None
    for row in range(3):
        base = 4 * row
        panels = [data[base + c] for c in range(4)]
        if has_unknown:
            panels.append(data[12 + row])
        panels.append(np.stack([data[base], data[base + 1], data[base + 2]], axis=-1))
        for col, (panel, name) in enumerate(zip(panels, channel_names)):
            ax = figure.add_subplot(grid[row, col])
            if panel.ndim == 3:
                ax.imshow(panel, interpolation="nearest")
            else:
                grey_image = ax.imshow(panel, cmap="gray", vmin=0.0, vmax=1.0, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"P{row} {name}", fontsize=9)
            if col == 0:
                rows_axis, cols_axis = _PROJECTION_AXES[row]
                ax.set_ylabel(f"{_PROJECTION_NAMES[row]}\nrows {rows_axis}, cols {cols_axis}", fontsize=9)
    if grey_image is not None:
        colorbar_axes = figure.add_axes((0.92, 0.2, 0.015, 0.6))
        figure.colorbar(grey_image, cax=colorbar_axes)
    if title:
        figure.suptitle(title, fontsize=12)
    return _save(figure, path)


# ----------------------------------------------------------------------------------------------
# Depth images
# ----------------------------------------------------------------------------------------------


def plot_depth_views(
    depth: ArrayLike,
    path: PathLike,
    title: str | None = None,
    view_names: Sequence[str] | None = None,
) -> Path:
    """Draw depth images side by side, each with its own colourbar.

    Valid depths (> 0) use the ``viridis`` colour map over that view's [min, max]; pixels with 0 (no
    return) are black.

    Args:
        depth: ``(V, H, W)`` depth images [m] (or one ``(H, W)``), 0 where there is no return.
        path: output PNG path.
        title: figure title, or None.
        view_names: V panel titles (default ``"view k"``).

    Returns:
        The PNG path.
    """
    from matplotlib import colormaps

    stack = np.asarray(depth, dtype=np.float64)
    if stack.ndim == 2:
        stack = stack[None]
    if stack.ndim != 3:
        raise ValueError(f"expected (V, H, W), got {stack.shape}")
    n_views, height, width = stack.shape
    names = list(view_names) if view_names is not None else [f"view {k}" for k in range(n_views)]
    if len(names) != n_views:
        raise ValueError("view_names must name every view")
    panel_width = 4.2 * max(width / max(height, 1), 0.5)
    figure, _ = _new_figure(panel_width * n_views + 0.4, 4.2 + (0.4 if title else 0.0))
    cmap = colormaps["viridis"].with_extremes(bad="black")
    for k in range(n_views):
        ax = figure.add_subplot(1, n_views, k + 1)
        view = stack[k]
        valid = view > 0.0
        masked = np.ma.masked_where(~valid, view)
        if valid.any():
            lo, hi = float(view[valid].min()), float(view[valid].max())
        else:
            lo, hi = 0.0, 1.0
        if hi <= lo:
            hi = lo + 1e-6
        shown = ax.imshow(masked, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest")
        ax.set_facecolor("black")
        ax.set_title(f"{names[k]} ({int(valid.sum())} of {height * width} px hit)", fontsize=10)
        ax.set_xlabel("u [px]", fontsize=8)
        ax.set_ylabel("v [px]", fontsize=8)
        ax.tick_params(labelsize=7)
        colorbar = figure.colorbar(shown, ax=ax, fraction=0.046, pad=0.03)
        colorbar.set_label("depth [m]", fontsize=8)
        colorbar.ax.tick_params(labelsize=7)
    if title:
        figure.suptitle(title, fontsize=12)
    figure.tight_layout()
    return _save(figure, path)
