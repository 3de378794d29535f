"""Point-cloud files: our writers vs hand-written files, NaN handling, bad input, camera poses, and the
processed cloud equal to the one our sensing builds."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from pydesc import geometry as g
from pydesc.pointclouds import (
    cloud_from_views,
    load_points,
    load_pose,
    load_views,
    read_npy,
    read_pcd,
    read_ply,
    to_world,
    write_pcd,
    write_ply,
)

RNG = np.random.default_rng(7)
POINTS = RNG.normal(scale=0.1, size=(50, 3)).astype(np.float32)
NORMALS = RNG.normal(size=(50, 3)).astype(np.float32)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_writer_round_trip(tmp_path, binary):
    f = read_ply(write_ply(tmp_path / "a.ply", POINTS, NORMALS, binary=binary))
    np.testing.assert_array_equal(f.points, POINTS)
    np.testing.assert_array_equal(f.normals, NORMALS)
    assert f.dropped_non_finite == 0


@pytest.mark.parametrize("binary", [True, False])
def test_pcd_writer_round_trip(tmp_path, binary):
    f = read_pcd(write_pcd(tmp_path / "a.pcd", POINTS, binary=binary))
    np.testing.assert_array_equal(f.points, POINTS)
    assert f.normals is None


@pytest.mark.parametrize("endian", ["<", ">"])
def test_hand_written_binary_ply(tmp_path, endian):
    """Double-precision coordinates, a colour, a `camera` element before the vertices and faces
    after them: what other tools write."""
    name = "binary_little_endian" if endian == "<" else "binary_big_endian"
    header = (
        f"ply\nformat {name} 1.0\ncomment written by hand\nelement camera 1\nproperty float view_px\n"
        "property int id\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
        "property uchar red\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
    body = struct.pack(endian + "fi", 1.5, 7)
    pts = [(0.1, 0.2, 0.3), (-1.0, 2.5, 1e-3), (0.0, 0.0, 4.0)]
    for i, p in enumerate(pts):
        body += struct.pack(endian + "dddBfff", *p, 200 + i, 0.0, 0.0, 1.0)
    body += struct.pack(endian + "Biii", 3, 0, 1, 2)
    path = tmp_path / "hand.ply"
    path.write_bytes(header.encode() + body)
    f = read_ply(path)
    np.testing.assert_array_equal(f.points, np.asarray(pts, np.float32))
    np.testing.assert_array_equal(f.normals, np.tile([0, 0, 1], (3, 1)).astype(np.float32))


def test_hand_written_ascii_ply_with_nan(tmp_path):
    text = (
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0.5\nnan 1 1\n1 2 3\n0.25 inf 0\n3 0 1 2\n"
    )
    path = tmp_path / "nan.ply"
    path.write_text(text)
    with pytest.warns(UserWarning, match="dropped 2 non-finite"):
        f = read_ply(path)
    np.testing.assert_array_equal(f.points, np.array([[0, 0, 0.5], [1, 2, 3]], np.float32))
    assert f.dropped_non_finite == 2


def test_hand_written_pcd_binary_and_ascii(tmp_path):
    """Extra fields (rgb, a 3-count field), an organized 2×2 cloud with a NaN pixel."""
    header = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb normal\nSIZE 4 4 4 4 4\nTYPE F F F U F\n"
        "COUNT 1 1 1 1 3\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA {}\n"
    )
    pts = [(0.1, 0.2, 0.3), (float("nan"),) * 3, (1.0, -2.0, 3.0), (0.5, 0.5, 0.5)]
    body = b"".join(struct.pack("<fffIfff", *p, 0xFF00FF, 0, 0, 1) for p in pts)
    (tmp_path / "b.pcd").write_bytes(header.format("binary").encode() + body)
    rows = "".join(" ".join(str(v) for v in (*p, 16711935, 0, 0, 1)) + "\n" for p in pts)
    (tmp_path / "a.pcd").write_text(header.format("ascii") + rows)
    want = np.asarray([pts[0], pts[2], pts[3]], np.float32)
    for name in ("b.pcd", "a.pcd"):
        with pytest.warns(UserWarning, match="dropped 1 non-finite"):
            f = read_pcd(tmp_path / name)
        np.testing.assert_array_equal(f.points, want)


def test_npy(tmp_path):
    np.save(tmp_path / "p.npy", POINTS.astype(np.float64))
    np.testing.assert_array_equal(read_npy(tmp_path / "p.npy").points, POINTS)
    np.save(tmp_path / "i.npy", np.zeros((4, 3), np.int32))
    with pytest.raises(ValueError, match="i.npy.*floating"):
        load_points(tmp_path / "i.npy")
    np.save(tmp_path / "s.npy", np.zeros((4, 4)))
    with pytest.raises(ValueError, match=r"s.npy.*\(N, 3\).*\(4, 4\)"):
        load_points(tmp_path / "s.npy")
    np.save(tmp_path / "o.npy", np.array([None, 1], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="o.npy"):
        load_points(tmp_path / "o.npy")


def test_all_nan_is_an_error(tmp_path):
    write_ply(tmp_path / "n.ply", np.full((5, 3), np.nan))
    with pytest.raises(ValueError, match=r"n.ply.*none of its 5 points is finite"):
        load_points(tmp_path / "n.ply")


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("a.xyz", b"1 2 3\n", "unknown extension '.xyz'"),
        ("a.ply", b"plyx\nformat ascii 1.0\nend_header\n", "does not start with `ply`"),
        ("a.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no `end_header`"),
        ("a.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "no x/y/z"),
        ("a.ply", b"ply\nformat binary_foo 1.0\nend_header\n", "unsupported or missing format"),
        (
            "a.ply",
            b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n",
            "empty",
        ),  # fmt: skip
        (
            "a.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n" + b"\0" * 20,
            "truncated",
        ),  # fmt: skip
        (
            "a.ply",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n1 2 3\n",
            "truncated",
        ),  # fmt: skip
        (
            "a.ply",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n1 2 zz\n",
            "malformed data",
        ),  # fmt: skip
        (
            "a.pcd",
            b"VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n",
            "lack x y z",
        ),
        (
            "a.pcd",
            b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n",
            "binary_compressed",
        ),
        ("a.pcd", b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n", "differ in length"),
        ("a.pcd", b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\n", "no `DATA`"),
    ],
)
def test_bad_files_name_the_file(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message) as err:
        load_points(path)
    assert str(path) in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match=r"nope.ply.*no such file"):
        load_points(tmp_path / "nope.ply")


def _pose():
    T = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [0.1, -0.2, 0.5]
    return T


def test_pose_sources(tmp_path):
    T = _pose()
    (tmp_path / "a.json").write_text(json.dumps(T.tolist()))
    (tmp_path / "b.json").write_text(json.dumps({"T_world_camera": T.tolist(), "frame": "base"}))
    np.save(tmp_path / "c.npy", T)
    inline = ",".join(repr(float(v)) for v in T.ravel())
    for spec in (
        tmp_path / "a.json",
        str(tmp_path / "b.json"),
        tmp_path / "c.npy",
        inline,
        T,
        T.ravel().tolist(),
    ):
        np.testing.assert_array_equal(load_pose(spec), T)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("1,2,3", "expected a finite 4×4"),
        ("a,b", "neither a .json/.npy file nor 16 inline numbers"),
        (np.diag([2.0, 1, 1, 1]), "not a proper rotation"),
        (np.diag([-1.0, 1, 1, 1]), "not a proper rotation"),
        (np.vstack([np.eye(4)[:3], [[0, 0, 1, 1]]]), "last row"),
        (np.full((4, 4), np.nan), "finite"),
        ("missing.json", "no such file"),
    ],
)
def test_bad_poses(spec, message):
    with pytest.raises(ValueError, match=message):
        load_pose(spec)


def test_bad_json_pose(tmp_path):
    (tmp_path / "p.json").write_text('{"pose": []}')
    with pytest.raises(ValueError, match="p.json.*T_world_camera"):
        load_pose(tmp_path / "p.json")
    (tmp_path / "q.json").write_text("[[1, 0")
    with pytest.raises(ValueError, match="q.json.*unreadable"):
        load_pose(tmp_path / "q.json")


def _per_view(views):
    return [
        (views.points[views.view_index == v], views.camera_poses[v]) for v in range(len(views.camera_poses))
    ]


def test_cloud_from_views_equals_process_cloud(bottle_scene):
    _, views, cloud = bottle_scene
    ours = cloud_from_views(_per_view(views))
    for name in ("points", "normals", "view_mask", "camera_positions"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(cloud, name))


def test_camera_frame_files_give_nearly_the_same_cloud(tmp_path, bottle_scene):
    """Points written in the camera frame and brought back by the pose: the same cloud up to float
    rounding (a few voxels may flip at voxel boundaries)."""
    _, views, cloud = bottle_scene
    paths, poses = [], []
    for v, (pts, T) in enumerate(_per_view(views)):
        camera = (pts.astype(np.float64) - T[:3, 3]) @ T[:3, :3]
        paths.append(
            write_pcd(tmp_path / f"v{v}.pcd", camera) if v else write_ply(tmp_path / f"v{v}.ply", camera)
        )
        np.save(tmp_path / f"T{v}.npy", T)
        poses.append(tmp_path / f"T{v}.npy")
    loaded, files = load_views(paths, poses)
    assert [len(f.points) for f in files] == [len(p) for p, _ in _per_view(views)]
    ours = cloud_from_views(loaded)
    assert abs(len(ours) - len(cloud)) <= 0.01 * len(cloud)
    np.testing.assert_allclose(to_world(files[0].points, loaded[0][1]), _per_view(views)[0][0], atol=1e-6)


def test_table_height_is_honoured(bottle_scene):
    _, views, cloud = bottle_scene
    lifted = [(p + np.float32([0, 0, 0.5]), T) for p, T in _per_view(views)]
    # Everything is above z = 0 now; the table at 0.5 m must be removed again.
    assert len(cloud_from_views(lifted, g.CloudConfig(table_z=0.5))) == pytest.approx(len(cloud), rel=0.02)
    assert len(cloud_from_views(lifted)) > 2 * len(cloud)


def test_cloud_errors(bottle_scene):
    with pytest.raises(ValueError, match="no point is left after table removal"):
        cloud_from_views([(np.array([[0, 0, -0.1]], np.float32), np.eye(4))])
    with pytest.raises(ValueError, match="1 to 8 views"):
        cloud_from_views([])
    with pytest.raises(ValueError, match="2 cloud"):
        load_views(["a.ply", "b.ply"], ["1"])
