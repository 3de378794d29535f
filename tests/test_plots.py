"""Smoke tests for :mod:`pydesc.plots`: each picture renders to a non-trivial PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from pydesc import plots


def _assert_real_png(path: Path) -> None:
    assert path.exists()
    assert path.stat().st_size > 5_000
    pixels = mpimg.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 100 and pixels.shape[1] > 100
    flat = pixels.reshape(-1, pixels.shape[-1])
    assert np.ptp(flat, axis=0).max() > 0.1  # not a single flat colour
    assert np.unique(flat[::7], axis=0).shape[0] > 10


def _top_down_hand(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """Approach -z (hand x), closing along yaw in the xy-plane."""
    closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    approach = np.array([0.0, 0.0, -1.0])
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([approach, closing, np.cross(approach, closing)])
    pose[:3, 3] = (x, y, z)
    return pose


@pytest.fixture()
def cloud() -> np.ndarray:
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, 6000)
    height = rng.uniform(0, 0.1, 6000)
    return np.column_stack([0.04 * np.cos(angle), 0.04 * np.sin(angle), height])


def test_hand_outline_segments_geometry() -> None:
    segments = plots.hand_outline_segments(np.eye(4), finger_width=0.01, outer_width=0.1, hand_depth=0.06)
    assert segments.shape == (1, 7, 2, 3)
    fingers = segments[0, 4:6]
    np.testing.assert_allclose(fingers[:, :, 1], [[-0.045, -0.045], [0.045, 0.045]])
    np.testing.assert_allclose(fingers[:, :, 0], [[0.0, 0.06], [0.0, 0.06]])
    np.testing.assert_allclose(segments[0, 6, :, 0], [-0.04, -0.01])


def test_plot_grasps(tmp_path: Path, cloud: np.ndarray) -> None:
    poses = np.array([_top_down_hand(0.0, 0.0, 0.13, yaw) for yaw in np.linspace(0, np.pi, 5)])
    out = plots.plot_grasps(cloud, poses, tmp_path / "grasps.png", title="cylinder")
    _assert_real_png(Path(out))


def test_plot_grasps_values_highlight_and_many_hands(tmp_path: Path, cloud: np.ndarray) -> None:
    poses = np.array([_top_down_hand(0.0, 0.0, 0.13, yaw) for yaw in np.linspace(0, np.pi, 80)])
    values = np.linspace(-1.0, 2.0, len(poses))
    out = plots.plot_grasps(
        cloud, poses, tmp_path / "sub" / "grasps_q.png", values=values, highlight=3, max_hands=20
    )
    _assert_real_png(Path(out))


def test_plot_grasps_empty_inputs(tmp_path: Path) -> None:
    out = plots.plot_grasps(np.zeros((0, 3)), np.zeros((0, 4, 4)), tmp_path / "empty.png")
    assert Path(out).exists()


@pytest.mark.parametrize("channels", [12, 15])
def test_plot_descriptor(tmp_path: Path, channels: int) -> None:
    rng = np.random.default_rng(1)
    image = np.zeros((channels, 60, 60))
    image[:, 20:40, 15:45] = rng.random((channels, 20, 30))
    out = plots.plot_descriptor(image, tmp_path / f"descriptor{channels}.png", title="synthetic")
    _assert_real_png(Path(out))


def test_plot_descriptor_uint8(tmp_path: Path) -> None:
    image = np.zeros((12, 60, 60), dtype=np.uint8)
    image[:, 10:50, 10:30] = 255
    _assert_real_png(Path(plots.plot_descriptor(image, tmp_path / "descriptor_u8.png")))


def test_plot_descriptor_rejects_bad_shape(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        plots.plot_descriptor(np.zeros((13, 60, 60)), tmp_path / "bad.png")


def test_plot_depth_views(tmp_path: Path) -> None:
    v, u = np.mgrid[0:48, 0:64]
    depth = np.stack([0.4 + 0.002 * u, 0.6 - 0.002 * v])
    depth[:, :10, :] = 0.0  # no return
    out = plots.plot_depth_views(depth, tmp_path / "depth.png", title="ramps")
    _assert_real_png(Path(out))
    # A single (H, W) image and an all-miss view are accepted.
    _assert_real_png(Path(plots.plot_depth_views(depth[0], tmp_path / "one.png")))
    assert Path(plots.plot_depth_views(np.zeros((1, 8, 8)), tmp_path / "none.png")).exists()
