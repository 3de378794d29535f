"""Bad input raises GeometryError (a ValueError subclass) naming the argument; never a crash."""

from __future__ import annotations

import numpy as np
import pytest

import pydesc
from pydesc import _core
from pydesc import geometry as g
from pydesc.objects import bottle_mesh


def test_error_type_is_a_value_error():
    assert issubclass(pydesc.GeometryError, ValueError)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points(bad):
    pts = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
    pts[7, 1] = bad
    with pytest.raises(g.GeometryError, match="points.*point 7"):
        g.voxelize(pts)
    with pytest.raises(g.GeometryError, match="points"):
        g.estimate_normals(pts, np.ones(50, np.uint8), [[0, 0, 1.0]])
    with pytest.raises(g.GeometryError, match="points"):
        g.crop(pts)
    cloud = g.Cloud(pts, pts, np.ones(50, np.uint8), np.zeros((1, 3)))
    with pytest.raises(g.GeometryError, match="points"):
        g.sample_grasp_candidates(cloud)
    with pytest.raises(g.GeometryError, match="points"):
        g.render_descriptors(cloud, np.eye(4))


def test_empty_and_single_point_clouds():
    empty = np.zeros((0, 3), np.float32)
    with pytest.raises(g.GeometryError, match="points.*at least 3"):
        g.estimate_normals(empty, np.zeros(0, np.uint8), [[0, 0, 1.0]])
    with pytest.raises(g.GeometryError, match="points.*at least 3"):
        g.estimate_normals(np.zeros((1, 3)), np.ones(1, np.uint8), [[0, 0, 1.0]])
    with pytest.raises(g.GeometryError, match="points.*at least 1"):
        g.sample_grasp_candidates(g.Cloud(empty, empty, np.zeros(0, np.uint8), np.zeros((1, 3))))
    one = np.zeros((1, 3), np.float32)
    # A single point is a valid (if useless) cloud for sampling and descriptors: no hands, zeros.
    assert (
        len(
            g.sample_grasp_candidates(g.Cloud(one, one + [[0, 0, 1]], np.ones(1, np.uint8), np.zeros((1, 3))))
        )
        == 0
    )
    img = g.render_descriptors(g.Cloud(empty, empty, np.zeros(0, np.uint8), np.zeros((1, 3))), np.eye(4))
    assert img.shape == (1, 12, 60, 60) and not img.any()
    vox, masks = g.voxelize(empty)
    assert vox.shape == (0, 3) and masks.shape == (0,)


@pytest.mark.parametrize(
    "bad, pattern",
    [
        (np.zeros((10, 2)), "expected shape"),
        (np.zeros((10, 3, 1)), "expected shape"),
        (np.array(["a", "b", "c"]), "numeric"),
        (np.zeros((4, 3), dtype=complex), "numeric"),
        ([[1, 2, 3], [1, 2]], "not convertible|numeric|shape"),
    ],
)
def test_wrong_dtype_or_shape(bad, pattern):
    with pytest.raises(g.GeometryError, match=f"points.*({pattern})"):
        g.voxelize(bad)


def test_non_contiguous_arrays():
    pts = np.random.default_rng(1).normal(size=(40, 6)).astype(np.float32)[:, ::2]
    assert not pts.flags.c_contiguous
    # The facade copies; the raw extension refuses with a clear message instead of misreading memory.
    assert g.voxelize(pts)[0].shape[1] == 3
    with pytest.raises(_core.GeometryError, match="points.*C-contiguous"):
        _core.voxelize(pts, np.ones(40, np.uint8), 0.01)
    with pytest.raises(_core.GeometryError, match="points.*float32"):
        _core.voxelize(np.zeros((4, 3)), np.ones(4, np.uint8), 0.01)


def test_bad_meshes_are_named():
    v, f = bottle_mesh(segments=12)
    with pytest.raises(g.GeometryError, match=r"meshes\[0\]"):
        g.render_depth([(v[:0], f)])
    with pytest.raises(g.GeometryError, match=r"meshes\[1\]"):
        g.render_depth([(v, f), (v, f + len(v))])
    collinear = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    with pytest.raises(g.GeometryError, match=r"meshes\[0\].*zero area"):
        g.render_depth([(collinear, [[0, 1, 2]])])
    bad_v = np.array(v)
    bad_v[3, 2] = np.nan
    with pytest.raises(g.GeometryError, match=r"meshes\[0\].*not finite"):
        g.render_depth([(bad_v, f)])
    with pytest.raises(g.GeometryError, match="triangles"):
        g.render_depth([(v, f.astype(float) + 0.5)])
    with pytest.raises(g.GeometryError, match="meshes"):
        g.render_depth([])


def test_bad_images_and_poses():
    v, f = bottle_mesh(segments=12)
    for w, h in ((0, 10), (10, 0)):
        sensor = g.SensorConfig(intrinsics=g.CameraIntrinsics(w, h, 10.0, 10.0, 5.0, 5.0))
        with pytest.raises(g.GeometryError, match="intrinsics"):
            g.render_depth([(v, f)], sensor=sensor)
    with pytest.raises(g.GeometryError, match="intrinsics.fx"):
        g.render_depth([(v, f)], sensor=g.SensorConfig(intrinsics=g.CameraIntrinsics(fx=0.0)))
    skew = np.eye(4)
    skew[0, 1] = 0.5
    with pytest.raises(g.GeometryError, match="mesh_poses"):
        g.render_depth([(v, f)], skew)
    cloud = g.Cloud(
        np.zeros((3, 3), np.float32), np.zeros((3, 3), np.float32), np.ones(3, np.uint8), np.zeros((1, 3))
    )
    with pytest.raises(g.GeometryError, match="poses"):
        g.render_descriptors(cloud, np.full((4, 4), np.nan))
    with pytest.raises(g.GeometryError, match="poses.*shape"):
        g.render_descriptors(cloud, np.zeros((2, 3, 4)))
    with pytest.raises(g.GeometryError, match="eye"):
        _core.look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])


def test_bad_configs():
    cloud = g.Cloud(
        np.zeros((3, 3), np.float32), np.zeros((3, 3), np.float32), np.ones(3, np.uint8), np.zeros((1, 3))
    )
    with pytest.raises(g.GeometryError, match="p_lip"):
        g.sample_grasp_candidates(cloud, g.CandidateConfig(p_lip=1.5))
    with pytest.raises(g.GeometryError, match="search_radius"):
        g.sample_grasp_candidates(cloud, g.CandidateConfig(search_radius=-1.0))
    with pytest.raises(g.GeometryError, match="outer_width"):
        g.sample_grasp_candidates(cloud, g.CandidateConfig(hand=g.HandGeometry(outer_width=0.01)))
    with pytest.raises(g.GeometryError, match="unknown parameter"):
        _core.sample_grasp_candidates(cloud.points, cloud.normals, 0, {"bogus": 1.0})
    with pytest.raises(g.GeometryError, match="volume"):
        g.render_descriptors(cloud, np.eye(4), g.DescriptorConfig(volume="huge"))  # type: ignore[arg-type]
    with pytest.raises(g.GeometryError, match="resolution"):
        g.render_descriptors(cloud, np.eye(4), g.DescriptorConfig(resolution=0))
    with pytest.raises(g.GeometryError, match="grid"):
        g.render_descriptors(cloud, np.eye(4), g.DescriptorConfig(unknown_space=True))
    with pytest.raises(g.GeometryError, match="voxel_size"):
        g.voxelize(cloud.points, voxel_size_m=0.0)
    with pytest.raises(g.GeometryError, match="view_mask"):
        g.estimate_normals(np.random.default_rng(0).normal(size=(5, 3)), np.zeros(5, np.uint8), [[0, 0, 1.0]])
