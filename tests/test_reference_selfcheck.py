"""Self-checks of the slow NumPy reference (pydesc/reference.py) against hand-derived facts.

These test the reference alone (no Rust); differential tests live elsewhere.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
import sys

import numpy as np
import pytest

_ROOT = pathlib.Path(__file__).resolve().parents[1]


def _load_reference():
    try:
        from pydesc import reference  # type: ignore

        return reference
    except Exception:
        pass
    path = _ROOT / "pydesc" / "reference.py"
    spec = importlib.util.spec_from_file_location("pydesc_reference_selfcheck", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


ref = _load_reference()


# ------------------------------------------------------------------ §0 mix


def test_splitmix64_known_values():
    assert ref.splitmix64(0) == 0xE220A8397B1DCDAF
    # Python ints are masked to 64 bits.
    assert ref.splitmix64(1 << 64) == ref.splitmix64(0)
    assert ref.splitmix64(-1) == ref.splitmix64((1 << 64) - 1)
    assert 0 <= ref.splitmix64((1 << 64) - 1) < (1 << 64)


def test_mix_definition_and_array_agree():
    seed, stream = 12345, 2
    for i in [0, 1, 2, 17, 2**40, 2**63 + 5]:
        expected = ref.splitmix64(ref.splitmix64(ref.splitmix64(seed) ^ stream) ^ i)
        assert ref.mix(seed, stream, i) == expected
    idx = np.array([0, 1, 2, 17, 2**40, 2**63 + 5], dtype=np.uint64)
    arr = ref.mix_array(seed, stream, idx)
    assert arr.dtype == np.uint64
    assert [int(x) for x in arr] == [ref.mix(seed, stream, int(i)) for i in idx]
    big_seed = (1 << 64) - 3
    assert int(ref.mix_array(big_seed, 3, np.array([7], dtype=np.uint64))[0]) == ref.mix(big_seed, 3, 7)


def test_unit_range_and_formula():
    vals = [ref.unit(9, 1, i) for i in range(2000)]
    assert all(0.0 <= v < 1.0 for v in vals)
    assert ref.unit(9, 1, 5) == (ref.mix(9, 1, 5) >> 11) / 2.0**53
    assert 0.4 < np.mean(vals) < 0.6
    ua = ref.unit_array(9, 1, np.arange(2000))
    assert np.array_equal(ua, np.array(vals))


# ------------------------------------------------------------------ §1 camera


def test_look_at_frame():
    eye = np.array([0.3, -0.2, 0.4])
    T = ref.look_at(eye, (0.0, 0.0, 0.0))
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(T[:3, 3], eye)
    f = -eye / np.linalg.norm(eye)
    assert np.allclose(R[:, 2], f)
    r = np.cross(f, [0, 0, 1.0])
    assert np.allclose(R[:, 0], r / np.linalg.norm(r))
    assert R[2, 1] < 0  # image "down" points down in the world for a camera looking down
    with pytest.raises(ValueError):
        ref.look_at((0, 0, 1.0), (0, 0, 0))


def test_paper_camera_poses():
    T = ref.paper_camera_poses()
    assert T.shape == (2, 4, 4)
    c = math.sqrt(0.5) * 0.5
    assert np.allclose(T[0, :3, 3], [c, 0, c])
    assert np.allclose(T[1, :3, 3], [-c, 0, c], atol=1e-12)
    cosang = np.dot(T[0, :3, 2], T[1, :3, 2])
    assert abs(cosang) < 1e-12  # lines of sight 90 degrees apart


def _square(z, half):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return v, f


def test_ray_cast_plane_depth_points_indices():
    W = H = 32
    # Pixel rays pass through pixel centres, so cx = cy = 16.5 puts pixel (16, 16) on the axis.
    intr = (W, H, 40.0, 40.0, 16.5, 16.5)
    cams = ref.paper_camera_poses()
    big = _square(0.0, 1.0)
    small = _square(0.05, 0.06)
    poses = np.stack([np.eye(4), np.eye(4)])
    out = ref.ray_cast_depth([big, small], poses, cams, *intr)
    depth, pts = out["depth"], out["points"]
    assert depth.shape == (2, H, W) and depth.dtype == np.float32
    assert np.all(depth > 0)  # the big plane fills every pixel
    assert len(pts) == 2 * W * H
    assert np.all(np.diff(out["view_index"]) >= 0)
    # centre pixel: small square at height 0.05 is hit before the plane (at 0.5 m).
    for v in range(2):
        R, eye = cams[v, :3, :3], cams[v, :3, 3]
        k = v * W * H + 16 * W + 16
        assert out["mesh_index"][k] == 1
        t_expected = (eye[2] - 0.05) / (eye[2] / 0.5)  # along f, |R d_cam| = 1 at the centre
        assert np.isclose(depth[v, 16, 16], t_expected, rtol=1e-6)
        # depth equals camera-frame z of every hit point
        sel = out["view_index"] == v
        zc = (pts[sel] - eye) @ R
        assert np.allclose(zc[:, 2], depth[v].reshape(-1), rtol=1e-6)
    on_plane = out["mesh_index"] == 0
    assert np.allclose(pts[on_plane, 2], 0.0, atol=1e-12)
    assert np.allclose(pts[~on_plane, 2], 0.05, atol=1e-12)
    assert np.all(np.abs(pts[~on_plane, :2]) <= 0.06 + 1e-12)
    # max_depth: everything farther is a miss
    out2 = ref.ray_cast_depth([big], np.eye(4)[None], cams, *intr, max_depth=0.1)
    assert np.all(out2["depth"] == 0) and len(out2["points"]) == 0


def test_ray_cast_noise_formula():
    W = H = 8
    intr = (W, H, 10.0, 10.0, 4.0, 4.0)
    cams = ref.paper_camera_poses()
    mesh = [_square(0.0, 1.0)]
    clean = ref.ray_cast_depth(mesh, np.eye(4)[None], cams, *intr)
    sigma, seed = 0.01, 42
    noisy = ref.ray_cast_depth(mesh, np.eye(4)[None], cams, *intr, noise_std=sigma, seed=seed)
    for view, v, u in [(0, 0, 0), (1, 3, 5), (1, 7, 7)]:
        k = view * W * H + v * W + u
        u1, u2 = ref.unit(seed, 3, 2 * k), ref.unit(seed, 3, 2 * k + 1)
        g = math.sqrt(-2 * math.log(1 - u1)) * math.cos(2 * math.pi * u2)
        expected = np.float32(float(clean["depth"][view, v, u]) + sigma * g)
        assert np.isclose(noisy["depth"][view, v, u], expected, rtol=0, atol=1e-6)
    assert not np.allclose(noisy["depth"], clean["depth"])
    again = ref.ray_cast_depth(mesh, np.eye(4)[None], cams, *intr, noise_std=sigma, seed=seed)
    assert np.array_equal(again["depth"], noisy["depth"])
    # huge noise pushes some depths <= 0: those pixels become misses
    wild = ref.ray_cast_depth(mesh, np.eye(4)[None], cams, *intr, noise_std=5.0, seed=1)
    assert np.count_nonzero(wild["depth"] == 0) > 0
    assert len(wild["points"]) == np.count_nonzero(wild["depth"])


# ------------------------------------------------------------------ §2 cloud


def test_crop_inclusive():
    p = np.array([[0, 0, 0.002], [0, 0, 0.0019], [0.1, 0, 0.01], [0.1000001, 0, 0.01], [0, -0.1, 0.2]])
    m = ref.crop(p, box=((-0.1, 0.1), (-0.1, 0.1), (0.0, 0.2)))
    assert m.tolist() == [True, False, True, False, True]
    assert ref.crop(p, min_z=0.0, table_z=0.01).tolist() == [False, False, True, True, True]


def test_voxelize_order_centroids_masks():
    pts = np.array(
        [
            [0.5, 0.5, 0.5],  # key (0,0,0) view 0
            [0.7, 0.1, 0.2],  # key (0,0,0) view 1
            [-0.5, 3.0, 0.0],  # key (-1,3,0) view 0
            [1.2, 0.0, 0.0],  # key (1,0,0) view 2
            [0.1, 0.9, 0.9],  # key (0,0,0) view 0
            [0.2, -0.5, 5.5],  # key (0,-1,5) view 1
        ]
    )
    vm = np.array([1, 2, 1, 4, 1, 2], dtype=np.uint8)
    out_p, out_m = ref.voxelize(pts, vm, 1.0)
    assert out_p.dtype == np.float32 and out_m.dtype == np.uint8
    expected = np.array(
        [
            [-0.5, 3.0, 0.0],
            [0.2, -0.5, 5.5],
            [(0.5 + 0.7 + 0.1) / 3, (0.5 + 0.1 + 0.9) / 3, (0.5 + 0.2 + 0.9) / 3],
            [1.2, 0.0, 0.0],
        ],
        dtype=np.float32,
    )
    assert np.array_equal(out_p, expected)
    assert out_m.tolist() == [1, 2, 3, 4]


def _plane_grid(n=12, spacing=0.004, z=0.1):
    xs = (np.arange(n) - n / 2) * spacing
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)


def test_normals_plane_face_camera():
    p = _plane_grid()
    cams = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    vm = np.ones(len(p), dtype=np.uint8)
    vm[::3] = 2  # seen from below only
    vm[1::3] = 3  # seen by both: lowest view (0, above) decides
    n = ref.estimate_normals(p, vm, cams, k=30)
    assert np.allclose(np.abs(n[:, 2]), 1.0, atol=1e-9)
    expected_sign = np.where(vm == 2, -1.0, 1.0)
    assert np.allclose(n[:, 2], expected_sign, atol=1e-9)
    with pytest.raises(ValueError):
        ref.estimate_normals(p[:2], vm[:2], cams)


def test_normals_sphere_outward():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = 0.05 * d + np.array([0.0, 0.0, 0.1])
    # six cameras far away; each point uses the camera nearest its outward direction as view 0
    cams = np.array([[2, 0, 0], [-2, 0, 0], [0, 2, 0], [0, -2, 0], [0, 0, 2.1], [0, 0, -1.9]], float)
    best = np.argmax(d @ (cams - [0, 0, 0.1]).T, axis=1)
    vm = (1 << best).astype(np.uint8)
    n = ref.estimate_normals(p, vm, cams, k=12)
    assert np.all(np.einsum("ij,ij->i", n, d) > 0.9)


# ------------------------------------------------------------------ §3 sampling


def test_draw_samples_order():
    s = ref.draw_samples(50, 10, seed=3)
    keys = [ref.mix(3, 1, i) for i in range(50)]
    expected = sorted(range(50), key=lambda i: (keys[i], i))[:10]
    assert s.tolist() == expected
    assert sorted(ref.draw_samples(7, 100, 3).tolist()) == list(range(7))


def test_filter_samples_counts_others_inclusive():
    base = np.zeros((1, 3))
    ang = np.linspace(0, 2 * np.pi, 21, endpoint=False)
    ring = 0.005 * np.stack([np.cos(ang), np.sin(ang), np.zeros(21)], axis=1)
    far = np.array([[1.0, 1.0, 1.0]])
    p21 = np.concatenate([base, ring, far])
    assert ref.filter_samples(p21, np.array([0, 22]), min_neighbours=20).tolist() == [0]
    p20 = np.concatenate([base, ring[:20], far])
    assert ref.filter_samples(p20, np.array([0]), min_neighbours=20).tolist() == []
    # a neighbour at exactly the radius counts
    edge = np.concatenate([p20[:-1], [[0.01, 0.0, 0.0]]])
    assert ref.filter_samples(edge, np.array([0]), min_neighbours=20, radius=0.01).tolist() == [0]
    # draw order is kept
    assert ref.filter_samples(p21, np.array([3, 0, 1])).tolist() == [3, 0, 1]


def _cylinder_cloud(r=0.03, h=0.12, step=0.002):
    n_ang = int(round(2 * np.pi * r / step))
    ang = np.arange(n_ang) * 2 * np.pi / n_ang
    zs = np.arange(0.004, h, step)
    A, Z = np.meshgrid(ang, zs, indexing="ij")
    pts = np.stack([r * np.cos(A).ravel(), r * np.sin(A).ravel(), Z.ravel()], axis=1)
    nrm = np.stack([np.cos(A).ravel(), np.sin(A).ravel(), np.zeros(A.size)], axis=1)
    return pts, nrm


def test_local_frames_cylinder():
    pts, nrm = _cylinder_cloud()
    idx = np.array([100, 2000, 3333])
    frames, valid = ref.local_frames(pts, nrm, idx, radius=0.01)
    assert valid.all()
    for F, i in zip(frames, idx):
        assert np.allclose(F.T @ F, np.eye(3), atol=1e-9)
        assert np.isclose(np.linalg.det(F), 1.0)
        nu, b, a = F[:, 0], F[:, 1], F[:, 2]
        assert np.dot(nu, nrm[i]) > 0.99  # outward radial
        assert np.allclose(a, [0, 0, 1], atol=1e-9)  # largest component positive
        assert np.allclose(b, np.cross(a, nu))
    bad = nrm.copy()
    bad[idx[1]] = np.nan
    frames2, valid2 = ref.local_frames(pts, bad, idx)
    assert valid2.tolist() == [True, False, True]
    assert np.all(np.isnan(frames2[1]))


def _check_hand_geometry(res, cloud, params):
    P = ref.PAPER_HAND_PARAMS | (params or {})
    d, ow, fw, hh, pt = P["depth"], P["outer_width"], P["finger_width"], P["half_height"], P["palm_thickness"]
    for T in res["poses"]:
        R, o = T[:3, :3], T[:3, 3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
        q = (cloud - o) @ R
        inz = np.abs(q[:, 2]) < hh
        fl = (q[:, 0] > 0) & (q[:, 0] < d) & (q[:, 1] > -ow / 2) & (q[:, 1] < -ow / 2 + fw) & inz
        fr = (q[:, 0] > 0) & (q[:, 0] < d) & (q[:, 1] > ow / 2 - fw) & (q[:, 1] < ow / 2) & inz
        palm = (q[:, 0] > -pt) & (q[:, 0] < 0) & (np.abs(q[:, 1]) < ow / 2) & inz
        assert not (fl.any() or fr.any() or palm.any())
        for x in (-pt, d):
            for y in (-ow / 2, ow / 2):
                for z in (-hh, hh):
                    assert (o + R @ [x, y, z])[2] > P["table_z"]


def test_hand_search_cylinder_width_and_twins():
    pts, nrm = _cylinder_cloud()
    vm = np.ones(len(pts), dtype=np.uint8)
    params = {"p_lip": 0.0}  # curvature family only
    res = ref.sample_grasp_candidates(pts, nrm, vm, seed=5, n_samples=12, params=params)
    M = len(res["poses"])
    assert M >= 20 and M % 2 == 0
    assert np.all(res["family"] == 0)
    assert np.all(np.abs(res["widths"] - 0.06) < 0.004), res["widths"]
    assert np.all((res["widths"] >= 0.002) & (res["widths"] <= 0.10))
    # twins: emitted right after, 180 degrees about the approach axis through the palm centre
    assert res["is_twin"].tolist() == [False, True] * (M // 2)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])
    assert np.allclose(res["poses"][1::2], res["poses"][0::2] @ flip)
    for key in ("widths", "sample", "orientation", "family", "bite", "sample_index"):
        assert np.array_equal(res[key][1::2], res[key][0::2])
    # order: samples nondecreasing, then orientation increasing within a sample
    s, k = res["sample"][0::2], res["orientation"][0::2]
    assert np.all(np.diff(s) >= 0)
    assert np.all((np.diff(s) > 0) | (np.diff(k) > 0))
    # curvature family: approach perpendicular to the cylinder axis
    assert np.allclose(res["poses"][:, 2, 0], 0.0, atol=1e-9)
    # theta = 0 (k = 4): approach points at the axis, placement j* = 4 -> c = L_4 + outer/2
    sel = (res["orientation"] == 4) & ~res["is_twin"]
    assert sel.any()
    L4 = 4 * 0.095 / 9 - 0.095
    c = (L4 + 0.01 + (L4 + 0.105 - 0.01)) / 2
    for T, si, beta in zip(res["poses"][sel], res["sample_index"][sel], res["bite"][sel]):
        x, y, o = T[:3, 0], T[:3, 1], T[:3, 3]
        radial = pts[si, :2] / np.linalg.norm(pts[si, :2])
        assert np.allclose(x[:2], -radial, atol=1e-6)
        # signed offset of the palm centre from the sample along the closing axis is c
        assert np.isclose(np.dot(o - pts[si], y), c, atol=1e-9)
        assert np.isclose(np.dot(o - pts[si], x), beta - 0.06, atol=1e-9)
        assert beta >= 0.055 - 1e-12
    search = ref.voxelize(pts, vm, 0.003)[0].astype(np.float64)
    _check_hand_geometry(res, search, params)


def test_hand_search_families_and_empty():
    pts, nrm = _cylinder_cloud()
    vm = np.ones(len(pts), dtype=np.uint8)
    res = ref.sample_grasp_candidates(pts, nrm, vm, seed=11, n_samples=6)
    # family follows unit(seed, 2, i*8 + k) < 0.5
    for f, i, k in zip(res["family"], res["sample_index"], res["orientation"]):
        assert f == (1 if ref.unit(11, 2, int(i) * 8 + int(k)) < 0.5 else 0)
    # a sample with nothing near it yields no hand
    empty = ref.hand_search(
        np.array([[1.0, 1.0, 1.0]]), np.zeros((1, 3)) + 0.5, np.eye(3)[None], np.array([0]), seed=0
    )
    assert empty["poses"].shape == (0, 4, 4) and len(empty["widths"]) == 0


def test_hand_search_table_rejects_low_hands():
    pts, nrm = _cylinder_cloud()
    vm = np.ones(len(pts), dtype=np.uint8)
    res = ref.sample_grasp_candidates(
        pts, nrm, vm, seed=5, n_samples=12, params={"p_lip": 0.0, "table_z": 0.05}
    )
    for T in res["poses"]:
        assert T[2, 3] - 0.02 > 0.05 - 1e-9  # curvature hands: axis vertical, |z| <= half height


# ------------------------------------------------------------------ §4 descriptor


def _block(r, c, R=60):
    img = np.zeros((R, R))
    img[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = 1.0
    return img


@pytest.mark.parametrize("posed", [False, True])
def test_descriptor_single_point(posed):
    q = np.array([0.0258, -0.0312, 0.0734])  # x cell 15, y cell 11, z cell 52
    m = np.array([0.6, 0.0, 0.8])
    T = np.eye(4)
    if posed:
        ang = 0.7
        ax = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
        K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
        T[:3, :3] = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
        T[:3, 3] = [0.1, -0.2, 0.3]
    p = T[:3, :3] @ q + T[:3, 3]
    n = T[:3, :3] @ m
    far = T[:3, :3] @ np.array([0.2, 0.0, 0.0]) + T[:3, 3]  # outside the volume
    D = ref.render_descriptors(np.stack([p, far]), np.stack([n, n]), T[None])
    assert D.shape == (1, 12, 60, 60) and D.dtype == np.float32
    cells = [(15, 11), (52, 11), (15, 52)]  # P0 (x,y), P1 (z,y), P2 (x,z)
    for pi, (r, c) in enumerate(cells):
        B = _block(r, c)
        assert np.allclose(D[0, 4 * pi + 0], 0.75 * B, atol=1e-6)  # 0.6 / 0.8 after joint min-max
        assert np.allclose(D[0, 4 * pi + 1], 0.0)
        assert np.allclose(D[0, 4 * pi + 2], B, atol=1e-6)
        assert np.allclose(D[0, 4 * pi + 3], B, atol=1e-6)


def test_descriptor_depth_mean_and_clamp():
    # two points in one P0 cell with different z: depth channel is 1 - mean d, relative to a
    # third point elsewhere -> min-max normalised ratio is checkable.
    pts = np.array([[0.1, 0.05, 0.0], [0.1, 0.05, 0.1], [0.0, -0.05, -0.1]])  # inclusive bounds
    nrm = np.array([[0, 0, 1.0], [0, 0, 1.0], [1.0, 0, 0]])
    D = ref.render_descriptors(pts, nrm, np.eye(4)[None])
    # P0: first two land in cell (59, 59) (clamped), depth mean d = (0.5 + 1.0)/2 -> 0.25;
    # third at (0, 0) with d = 0 -> 1.0.  Normalised: 0.25 and 1.0 (min 0 from empty cells).
    assert np.isclose(D[0, 3, 59, 59], 0.25)
    assert np.isclose(D[0, 3, 0, 0], 1.0)
    assert np.isclose(D[0, 2, 58, 58], 1.0) and np.isclose(D[0, 0, 1, 1], 1.0)
    # ball filter: a ball around the third point only keeps it
    Db = ref.render_descriptors(pts, nrm, np.eye(4)[None], ball_centers=pts[2:3], ball_radius=0.01)
    assert Db[0, 3, 59, 59] == 0 and np.isclose(Db[0, 3, 0, 0], 1.0)
    # empty descriptor is all zeros
    assert not ref.render_descriptors(pts + 5.0, nrm, np.eye(4)[None]).any()
    u8 = ref.descriptor_to_uint8(np.array([0.0, 0.5 / 255, 1.0, 0.25]))
    assert u8.tolist() == [0, 1, 255, 64]


def test_lv_volume_constants():
    assert ref.STANDARD_VOLUME == ((0.0, 0.10), (-0.05, 0.05), (-0.10, 0.10))
    assert ref.LV_VOLUME == ((0.0, 0.20), (-0.10, 0.10), (-0.20, 0.20))


# ------------------------------------------------------------------ 15-channel variant


def test_grid_shape():
    assert ref.grid_shape(((-0.3, 0.3), (-0.3, 0.3), (0.0, 0.4)), 0.003) == (200, 200, 134)
    assert ref.grid_shape(((0, 1), (0, 1), (0, 0.1)), 0.01) == (100, 100, 10)


def test_occupancy_single_ray_exact():
    eye = np.array([-0.5, 0.0051, 0.0451])
    T = ref.look_at(eye, eye + [1.0, 0.0, 0.0])
    intr = (1, 1, 1.0, 1.0, 0.5, 0.5)  # one pixel, its centre on the optical axis
    bounds = ((-0.1, 0.1), (-0.1, 0.1), (0.0, 0.1))
    hit_depth = np.array([[[0.5349]]])
    end = eye + [0.5349, 0, 0]
    g = ref.occupancy_grid(end[None], hit_depth, T[None], intr, bounds, voxel=0.01)
    assert g.shape == (20, 20, 10) and g.dtype == np.int8
    row = g[:, 10, 4]
    assert row[:13].tolist() == [1] * 13 and row[13] == 2 and np.all(row[14:] == 0)
    assert np.count_nonzero(g) == 14
    # hit without a point: end voxel stays unknown
    g2 = ref.occupancy_grid(np.zeros((0, 3)), hit_depth, T[None], intr, bounds, voxel=0.01)
    assert g2[13, 10, 4] == 0 and np.count_nonzero(g2) == 13
    # miss: the whole line through the grid is free
    g3 = ref.occupancy_grid(np.zeros((0, 3)), np.zeros((1, 1, 1)), T[None], intr, bounds, voxel=0.01)
    assert np.all(g3[:, 10, 4] == 1) and np.count_nonzero(g3) == 20


def test_occupancy_matches_dense_ray_sampling():
    W = H = 16
    intr = (W, H, 14.0, 14.0, 7.7, 8.3)
    cams = ref.paper_camera_poses()
    mesh = [_square(0.05, 0.08)]
    out = ref.ray_cast_depth(mesh, np.eye(4)[None], cams, *intr, max_depth=2.0)
    bounds = ((-0.1, 0.1), (-0.1, 0.1), (0.0, 0.1))
    vox = 0.01
    g = ref.occupancy_grid(out["points"], out["depth"], cams, intr, bounds, vox, max_depth=2.0)
    lo = np.array([-0.1, -0.1, 0.0])
    shape = np.array(g.shape)
    dense = np.zeros(g.shape, dtype=bool)
    for v in range(2):
        R, eye = cams[v, :3, :3], cams[v, :3, 3]
        for r in range(H):
            for c in range(W):
                dvec = R @ [(c + 0.5 - intr[4]) / intr[2], (r + 0.5 - intr[5]) / intr[3], 1.0]
                dep = float(out["depth"][v, r, c])
                end = eye + (dep if dep > 0 else 2.0) * dvec
                ts = np.linspace(0, 1, 40001)
                idx = np.floor((eye + ts[:, None] * (end - eye) - lo) / vox).astype(int)
                ok = np.all((idx >= 0) & (idx < shape), axis=1)
                e = np.floor((end - lo) / vox).astype(int)
                if dep > 0:
                    ok &= ~np.all(idx == e, axis=1)
                dense[tuple(idx[ok].T)] = True
    occ = np.zeros(g.shape, dtype=bool)
    pidx = np.floor((out["points"] - lo) / vox).astype(int)
    pok = np.all((pidx >= 0) & (pidx < shape), axis=1)
    occ[tuple(pidx[pok].T)] = True
    assert np.array_equal(g == 2, occ)
    free_or_occ = g >= 1
    assert np.all(free_or_occ[dense])  # every densely sampled voxel is traversed
    extra = np.count_nonzero((g == 1) & ~dense)
    assert extra <= 0.02 * max(np.count_nonzero(g == 1), 1)  # only corner slivers may differ
    # below the plate's centre nothing is seen
    assert g[10, 10, 1] == 0 and g[9, 9, 2] == 0
    assert np.count_nonzero(g == 1) > 100


def test_descriptor_15_unknown_channels():
    bounds = ((-0.3, 0.3), (-0.3, 0.3), (0.0, 0.4))
    grid = np.ones(ref.grid_shape(bounds, 0.01), dtype=np.int8)  # all free
    pts = np.array([[0.05, 0.0, 0.05]])
    nrm = np.array([[0.0, 0.0, 1.0]])
    T = np.eye(4)  # lattice z < 0 lies outside the grid -> unknown
    D = ref.render_descriptors_15(pts, nrm, T[None], grid, bounds, 0.01, lattice=30)
    assert D.shape == (1, 15, 60, 60)
    assert np.array_equal(D[:, :12], ref.render_descriptors(pts, nrm, T[None]))
    assert not D[0, 12].any()  # P0 looks along z: every column half unknown -> constant -> 0
    expected_rows = np.zeros((60, 60))
    expected_rows[:31] = 1.0  # lattice rows z < 0 are image rows 0..29, dilated to 30
    assert np.array_equal(D[0, 13], expected_rows)  # P1 rows are z
    assert np.array_equal(D[0, 14], expected_rows.T)  # P2 columns are z
    # make world z in [0, 0.04) unknown for x >= 0.05: P0 columns with lattice ix >= 15 then hold
    # 21/30 unknown samples instead of 15/30 -> after min-max image rows 30.. (dilated: 29..) are 1.
    grid2 = grid.copy()
    grid2[35:, :, 0:4] = 0
    D2 = ref.render_descriptors_15(pts, nrm, T[None], grid2, bounds, 0.01, lattice=30)
    exp0 = np.zeros((60, 60))
    exp0[29:] = 1.0
    assert np.array_equal(D2[0, 12], exp0)


def _block_object(extra=None):
    xs = [0.001, 0.01, 0.02]
    ys = np.round(np.arange(-0.02, 0.0250001, 0.0025), 6)
    pts = np.array([[x, y, 0.0] for x in xs for y in ys])
    if extra is not None:
        pts = np.concatenate([pts, np.asarray(extra, float).reshape(-1, 3)])
    return pts


@pytest.mark.parametrize("extra, bite", [(None, 0.06), ([-0.0125, 0.0, 0.0], 0.045)])
def test_hand_search_hand_made_block(extra, bite):
    # frame chosen so that with one orientation (theta = -90 deg) the hand frame R is identity
    nu, b, a = np.array([0, -1.0, 0]), np.array([-1.0, 0, 0]), np.array([0, 0, -1.0])
    frame = np.column_stack([nu, b, a])
    s = np.array([0.0, 0.0, 0.5])
    cloud = _block_object(extra) + s
    params = {"n_orientations": 1, "p_lip": 0.0}
    res = ref.hand_search(cloud, s[None], frame[None], np.array([0]), seed=0, params=params)
    assert len(res["poses"]) == 2
    # object spans q_y in [-0.02, 0.025] -> free placements {3, 4, 5, 6} -> j* = F[1] = 4
    L4 = 4 * (0.105 - 0.01) / 9 - (0.105 - 0.01)
    Rt4 = L4 + 0.105 - 0.01
    c = (L4 + 0.01 + Rt4) / 2
    assert np.isclose(res["bite"][0], bite, atol=1e-12)
    assert np.isclose(res["widths"][0], 0.045, atol=1e-12)
    assert np.allclose(res["poses"][0, :3, :3], np.eye(3), atol=1e-12)
    assert np.allclose(res["poses"][0, :3, 3], s + [bite - 0.06, c, 0.0], atol=1e-12)
    assert res["orientation"].tolist() == [0, 0] and res["sample"].tolist() == [0, 0]
    assert res["is_twin"].tolist() == [False, True]
    # an obstacle in the slab behind the palm at every bite -> no hand at all
    blocked = np.concatenate([cloud, [s + [-0.05, 0.0, 0.0]]])
    res2 = ref.hand_search(blocked, s[None], frame[None], np.array([0]), seed=0, params=params)
    assert len(res2["poses"]) == 0
    # with a small search radius a point in the right finger box is invisible to the search but
    # the cloud-collision check over the whole search cloud still rejects the hand...
    small = dict(params, search_radius=0.04)
    finger_pt = s + [0.03, Rt4 + 0.005, 0.0]
    res3 = ref.hand_search(
        np.concatenate([cloud, [finger_pt]]), s[None], frame[None], np.array([0]), 0, small
    )
    assert len(res3["poses"]) == 0
    # ...and accepts the same point just above the finger box
    res4 = ref.hand_search(
        np.concatenate([cloud, [finger_pt + [0, 0, 0.0201]]]), s[None], frame[None], np.array([0]), 0, small
    )
    assert len(res4["poses"]) == 2


def test_normals_reject_undefined_orientation():
    p = _plane_grid(n=4)
    cams = np.array([[0.0, 0.0, 1.0]])
    vm = np.ones(len(p), dtype=np.uint8)
    vm[3] = 0
    with pytest.raises(ValueError):
        ref.estimate_normals(p, vm, cams)
    vm[3] = 2  # view 1 has no camera
    with pytest.raises(ValueError):
        ref.estimate_normals(p, vm, cams)


def test_knn_ties_broken_by_lower_index():
    # centre point 0 with 6 neighbours at equal distance; k = 4 must take 0 plus indices 1, 2, 3,
    # whose fitted plane is z = 0 (points 4..6 lie off that plane).
    pts = (
        np.array(
            [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1], [0, -1, 0], [5, 5, 5]], float
        )
        * 0.01
    )
    vm = np.ones(len(pts), dtype=np.uint8)
    n = ref.estimate_normals(pts, vm, np.array([[0.0, 0.0, 1.0]]), k=4)
    assert np.allclose(n[0], [0, 0, 1], atol=1e-12)
