"""Tests for the procedural generator in :mod:`pydesc.objects.generator` (real manifold3d/trimesh)."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from pydesc.objects import generator as gen
from pydesc.objects.categories import CATEGORIES, Category, UnknownCategoryError
from pydesc.objects.model import MAX_HULL_VERTICES, ObjectModel

SEEDS = range(200)
HEIGHT = {"bottle": gen.BOTTLE_HEIGHT_M, "mug": gen.MUG_HEIGHT_M}
GENUS = {"bottle": 0, "mug": 1}


@pytest.fixture(scope="module")
def objects() -> dict[str, list[ObjectModel]]:
    """200 generated objects per category, built once for the module."""
    return {c: [gen.generate(c, s) for s in SEEDS] for c in ("bottle", "mug")}


@pytest.fixture(scope="module")
def hulls(objects) -> dict[str, list[list[ConvexHull]]]:
    """qhull of every convex part, per category and object (volumes and facet equations)."""
    return {c: [[ConvexHull(p) for p in o.convex_parts] for o in objs] for c, objs in objects.items()}


def _in_any_hull(hulls: list[ConvexHull], points: NDArray[np.float64]) -> NDArray[np.bool_]:
    inside = np.zeros(len(points), dtype=bool)
    for h in hulls:
        inside |= (points @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1) <= 1e-9
    return inside


def _edge(u: NDArray[np.float64], w: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """2-D cross product (w - u) x (p - u) in xy, broadcast over points and triangles."""
    uw, up = w[..., :2] - u[..., :2], p[..., :2] - u[..., :2]
    return uw[..., 0] * up[..., 1] - uw[..., 1] * up[..., 0]


def _inside_mesh(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], points: NDArray[np.float64], grid: int = 24
) -> NDArray[np.bool_]:
    """Reference point-in-solid test: parity of the crossings of a ray from each point towards +z,
    with triangles binned on an xy grid (trimesh's ``contains`` needs embree to be fast)."""
    tri = vertices[faces]
    lo, hi = vertices[:, :2].min(axis=0), vertices[:, :2].max(axis=0)
    cell = (hi - lo) / grid * (1.0 + 1e-9)
    t_lo = np.floor((tri[:, :, :2].min(axis=1) - lo) / cell).astype(int).clip(0, grid - 1)
    t_hi = np.floor((tri[:, :, :2].max(axis=1) - lo) / cell).astype(int).clip(0, grid - 1)
    p_cell = np.floor((points[:, :2] - lo) / cell).astype(int)
    valid = ((p_cell >= 0) & (p_cell < grid)).all(axis=1)
    crossings = np.zeros(len(points), dtype=int)
    key = p_cell[:, 0] * grid + p_cell[:, 1]
    for k in np.unique(key[valid]):
        ix, iy = divmod(int(k), grid)
        pi = np.nonzero(valid & (key == k))[0]
        ti = np.nonzero((t_lo[:, 0] <= ix) & (t_hi[:, 0] >= ix) & (t_lo[:, 1] <= iy) & (t_hi[:, 1] >= iy))[0]
        a, b, c = (tri[ti, j][None] for j in range(3))
        p = points[pi][:, None]

        # Edge functions are the barycentric weights times twice the signed projected area.
        e0, e1, e2 = _edge(b, c, p), _edge(c, a, p), _edge(a, b, p)
        hit = ((e0 > 0) & (e1 > 0) & (e2 > 0)) | ((e0 < 0) & (e1 < 0) & (e2 < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (e0 * a[..., 2] + e1 * b[..., 2] + e2 * c[..., 2]) / (e0 + e1 + e2)
        crossings[pi] += (hit & (z > p[..., 2])).sum(axis=1)
    return crossings % 2 == 1


def _digest(model: ObjectModel) -> str:
    return hashlib.sha256(model.vertices.tobytes() + model.faces.tobytes()).hexdigest()


# ---------------------------------------------------------------------------------------------- mesh


@pytest.mark.parametrize("category", ["bottle", "mug"])
def test_meshes_are_watertight_single_bodies_of_the_right_genus(objects, category):
    for obj in objects[category]:
        mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
        assert mesh.is_watertight and mesh.is_winding_consistent, obj.object_id
        assert mesh.body_count == 1, obj.object_id
        euler = len(mesh.vertices) - len(mesh.edges_unique) + len(mesh.faces)
        assert euler == 2 - 2 * GENUS[category], obj.object_id
        assert mesh.volume > 0.0 and obj.volume_m3 == pytest.approx(mesh.volume, rel=1e-9)


@pytest.mark.parametrize("category", ["bottle", "mug"])
def test_canonical_frame_and_centre_of_mass(objects, category):
    h = HEIGHT[category]
    for obj in objects[category]:
        v = obj.vertices
        # manifold3d's cross-sections round profile points to ~1e-9 m; the base is exact.
        assert v[:, 2].min() == 0.0 and v[:, 2].max() == pytest.approx(h, abs=1e-8), obj.object_id
        # The body axis is the z axis: the rim (mug) or the whole solid (bottle) is centred on it.
        ring = v[v[:, 2] > v[:, 2].max() - 1e-8] if category == "mug" else v
        centre = 0.5 * (ring[:, :2].min(axis=0) + ring[:, :2].max(axis=0))
        assert np.abs(centre).max() < 1e-6 * h, obj.object_id
        hull = ConvexHull(v)
        assert (hull.equations[:, :3] @ obj.center_of_mass + hull.equations[:, 3]).max() < 0.0
        if category == "mug":
            assert v[:, 0].max() > -v[:, 0].min() + 0.1 * h  # the handle sticks out on +x


def test_mug_walls_stay_within_2_5_to_8_mm_after_rescaling(objects):
    """Horizontal wall thickness at mid height, on the side away from the handle, rescaled to the
    smallest and the largest mug height (the normal thickness is ≤ the horizontal one, and at most
    5 % thinner for the steepest taper)."""
    lo, hi = CATEGORIES["mug"].height_range_m
    thick = []
    for obj in objects["mug"]:
        h = obj.height_m
        lines = trimesh.intersections.mesh_plane(
            trimesh.Trimesh(obj.vertices, obj.faces, process=False), [0, 0, 1], [0, 0, 0.5 * h]
        )
        pts = lines.reshape(-1, 3)
        radius = np.hypot(pts[:, 0], pts[:, 1])[pts[:, 0] < 0.0]
        thick.append((radius.max() - radius.min()) / h)
    thick = np.array(thick)
    assert thick.min() * lo >= 0.0025 - 1e-6
    assert thick.max() * hi * 0.95 <= 0.008
    assert thick.max() > 1.3 * thick.min()  # and they do vary


# ---------------------------------------------------------------------------------------------- hulls


@pytest.mark.parametrize("category", ["bottle", "mug"])
def test_hull_parts_are_small_and_not_much_bigger_than_the_solid(objects, hulls, category):
    counts, ratios = [], []
    for obj, parts in zip(objects[category], hulls[category]):
        assert all(4 <= len(p) <= MAX_HULL_VERTICES for p in obj.convex_parts), obj.object_id
        total = sum(h.volume for h in parts)
        ratios.append(total / obj.volume_m3)
        counts.append(len(obj.convex_parts))
    ratios = np.array(ratios)
    assert ratios.min() >= 1.0 - 1e-6  # they cover the solid (volume-wise; point test below)
    assert ratios.max() <= 1.15
    expected = {"bottle": (2, 16), "mug": (20, 90)}[category]
    assert expected[0] <= min(counts) and max(counts) <= expected[1]


@pytest.mark.parametrize("category", ["bottle", "mug"])
def test_hulls_cover_the_solid(objects, hulls, category):
    rng = np.random.default_rng(1)
    # The first 30 seeds hold elliptical and waisted bottles and barrel mugs (checked below).
    chosen = objects[category][:30]
    if category == "bottle":
        assert any(gen.sample_bottle_params(s).aspect > 1.2 for s in range(30))
        assert any(gen.sample_bottle_params(s).waist_depth > 0 for s in range(30))
    else:
        assert any(gen.sample_mug_params(s).bulge > 0 for s in range(30))
    for obj, parts in zip(chosen, hulls[category]):
        lo, hi = obj.vertices.min(axis=0), obj.vertices.max(axis=0)
        pts = rng.uniform(lo, hi, size=(6000, 3))
        pts = pts[_inside_mesh(obj.vertices, obj.faces, pts)]
        assert len(pts) > 300
        covered = _in_any_hull(parts, pts)
        assert covered.mean() >= 0.99, (obj.object_id, covered.mean())


def test_inside_reference_agrees_with_trimesh():
    obj = gen.generate_mug(3)
    pts = np.random.default_rng(0).uniform(obj.vertices.min(0), obj.vertices.max(0), size=(400, 3))
    ours = _inside_mesh(obj.vertices, obj.faces, pts)
    theirs = trimesh.Trimesh(obj.vertices, obj.faces, process=False).contains(pts)
    assert ours.sum() > 20 and (ours == theirs).mean() >= 0.995


def test_mug_hulls_leave_the_cavity_empty(objects, hulls):
    for obj, parts in zip(objects["mug"], hulls["mug"]):
        h = obj.height_m
        # A thin cylinder round the axis from just above the thickest bottom (0.11 H) to the rim;
        # every mug's cavity is wider than 0.2 H.
        t = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
        z = np.linspace(0.13 * h, 0.99 * h, 15)
        r = np.array([0.0, 0.05 * h, 0.1 * h])
        pts = np.array([(ri * np.cos(ti), ri * np.sin(ti), zi) for ri in r for ti in t for zi in z])
        assert not _inside_mesh(obj.vertices, obj.faces, pts).any()
        assert not _in_any_hull(parts, pts).any(), obj.object_id


# ---------------------------------------------------------------------------------------------- seeds


def test_same_seed_gives_identical_meshes_in_another_process(objects):
    code = (
        "import hashlib; from pydesc.objects import generator as g\n"
        "for c, s in [('bottle', 0), ('bottle', 17), ('mug', 0), ('mug', 5), ('bottle', 3), ('mug', 11)]:\n"
        "    m = g.generate(c, s)\n"
        "    print(hashlib.sha256(m.vertices.tobytes() + m.faces.tobytes()).hexdigest())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    here = [_digest(objects[c][s]) for c, s in [("bottle", 0), ("bottle", 17), ("mug", 0), ("mug", 5)]]
    here += [_digest(gen.generate("bottle", 3)), _digest(gen.generate("mug", 11))]
    assert out.stdout.split() == here


def test_same_seed_same_object_and_different_seeds_differ(objects):
    again = gen.generate_mug(7)
    assert np.array_equal(again.vertices, objects["mug"][7].vertices)
    assert np.array_equal(again.faces, objects["mug"][7].faces)
    assert all(np.array_equal(a, b) for a, b in zip(again.convex_parts, objects["mug"][7].convex_parts))
    for category in ("bottle", "mug"):
        assert len({_digest(o) for o in objects[category]}) == len(SEEDS)


def test_ids_and_sources():
    obj = gen.generate("bottle", 12)
    assert obj.object_id == "bottle-seed-12" and obj.category == "bottle"
    assert f"v{gen.GENERATOR_VERSION}" in obj.source and "seed 12" in obj.source
    assert gen.generate("mug", 12, object_id="mug-train-000").object_id == "mug-train-000"
    assert set(gen.GENERATORS) == {"bottle", "mug"}
    # Large (63-bit) seeds, as the pools use, work too.
    assert gen.generate_bottle(2**63 - 1).volume_m3 > 0.0


# ---------------------------------------------------------------------------------------------- variety


def test_bottle_draws_vary():
    params = [gen.sample_bottle_params(s) for s in SEEDS]
    elliptical = np.array([p.aspect for p in params if p.aspect > 1.0])
    assert 0.15 <= len(elliptical) / len(params) <= 0.35
    assert elliptical.max() - elliptical.min() > 0.4
    waists = sum(p.waist_depth > 0 for p in params) / len(params)
    ribs = sum(p.rib_count > 0 for p in params) / len(params)
    assert 0.15 <= waists <= 0.35 and 0.08 <= ribs <= 0.25
    assert {p.shoulder_style for p in params} == {"superellipse", "s-curve"}
    assert {p.top_style for p in params} == {"cap", "lip"}
    radius = np.array([p.body_radius / p.height for p in params])
    assert radius.min() < 0.12 and radius.max() > 0.21
    neck = np.array([p.neck_radius / min(p.body_radius, p.body_top_radius) for p in params])
    assert neck.min() < 0.3 and neck.max() > 0.55


def test_elliptical_bottles_are_elliptical():
    seed = next(s for s in SEEDS if gen.sample_bottle_params(s).aspect > 1.4)
    p = gen.sample_bottle_params(seed)
    v = gen.generate_bottle(seed).vertices
    body = v[v[:, 2] < 0.5 * p.body_top]
    assert np.ptp(body[:, 0]) / np.ptp(body[:, 1]) == pytest.approx(p.aspect, rel=0.02)
    neck = v[(v[:, 2] > p.shoulder_top) & (v[:, 2] < p.neck_top)]
    assert np.ptp(neck[:, 0]) / np.ptp(neck[:, 1]) == pytest.approx(1.0, abs=0.01)


def test_mug_draws_vary():
    params = [gen.sample_mug_params(s) for s in SEEDS]
    roundness = np.array([p.handle_roundness for p in params])
    assert roundness.min() < 0.05 and roundness.max() > 0.95  # D-shaped to C-shaped handles
    reach = np.array([p.handle_reach_top / p.height for p in params])
    assert reach.min() < 0.24 and reach.max() > 0.43
    assert 0.2 <= np.mean([p.bulge > 0 for p in params]) <= 0.4
    taper = np.array([p.taper for p in params])
    assert taper.min() < 0.92 and taper.max() > 1.22
    tube = np.array([p.tube_radius / p.height for p in params])
    assert tube.min() < 0.037 and tube.max() > 0.058


# ---------------------------------------------------------------------------------------------- bad input


def test_unknown_category_names_the_known_ones():
    with pytest.raises(UnknownCategoryError, match="bottle, mug"):
        gen.generate("cup", 0)


def test_registered_category_without_generator(monkeypatch):
    monkeypatch.setitem(CATEGORIES, "bowl", Category("bowl", (0.05, 0.1), 1900.0, (0.1, 0.4)))
    with pytest.raises(ValueError, match="no procedural generator"):
        gen.generate("bowl", 0)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", None, True, np.float64(2.0)])
def test_bad_seeds_are_rejected(seed):
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        gen.generate("mug", seed)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        gen.generate_bottle(seed)


def test_numpy_integer_seeds_match_python_ints():
    assert _digest(gen.generate_bottle(np.int64(5))) == _digest(gen.generate_bottle(5))
