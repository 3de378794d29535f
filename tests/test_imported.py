"""Tests for :mod:`pydesc.objects.imported`: real files written with trimesh, real coacd, no mocks."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull, Delaunay

from pydesc.objects.categories import UnknownCategoryError, get_category
from pydesc.objects.decomposition import _bounded_hull, _coacd_version
from pydesc.objects.imported import (
    ImportResult,
    MetaFileError,
    _read_meta,
    _resolve,
    decompose_convex,
    load_mesh_file,
    load_mesh_folder,
    load_smoke_set,
    smoke_set_folder,
)
from pydesc.objects.model import MAX_HULL_VERTICES, MeshError, ObjectModel


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Every test starts with an empty cache, as CI does."""
    root = tmp_path_factory.mktemp("cache")
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(root))
    return root


# ---------------------------------------------------------------------------------- helpers


def _trimesh(solid: manifold3d.Manifold) -> trimesh.Trimesh:
    out = solid.to_mesh64()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False)


def _stepped_block_y_up() -> trimesh.Trimesh:
    """In millimetres, +y up, far from the origin: a 40×60×20 block with a 10×40×10 post on top
    (total height 100 mm), so the up direction and its sign are visible in the result."""
    block = manifold3d.Manifold.cube([40.0, 60.0, 20.0]).translate([-20.0, 0.0, -10.0])
    post = manifold3d.Manifold.cube([10.0, 40.0, 10.0]).translate([-5.0, 60.0, -5.0])
    return _trimesh((block + post).translate([500.0, 300.0, -200.0]))


STEPPED_VOLUME_M3 = (40 * 60 * 20 + 10 * 40 * 10) * 1e-9


def _notched_box() -> trimesh.Trimesh:
    """An L-shaped, clearly non-convex solid in metres (6 × 4 × 5 cm with a 3 × 3 cm notch)."""
    box = manifold3d.Manifold.cube([0.06, 0.04, 0.05], True)
    notch = manifold3d.Manifold.cube([0.03, 0.05, 0.03], True).translate([0.02, 0.0, 0.015])
    return _trimesh(box - notch)


def _write_meta(folder: Path, meta: object) -> None:
    (folder / "meta.json").write_text(json.dumps(meta))


def _inside_hulls(points: np.ndarray, parts: tuple[np.ndarray, ...]) -> np.ndarray:
    inside = np.zeros(len(points), dtype=bool)
    for part in parts:
        eq = ConvexHull(part).equations
        inside |= (points @ eq[:, :3].T + eq[:, 3] <= 1e-9).all(axis=1)
    return inside


def _interior_samples(model: ObjectModel, n: int, seed: int) -> np.ndarray:
    mesh = trimesh.Trimesh(model.vertices, model.faces, process=False)
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    candidates = rng.uniform(lo, hi, size=(n, 3))
    return candidates[mesh.contains(candidates)]


def _assert_canonical(model: ObjectModel) -> None:
    mesh = trimesh.Trimesh(model.vertices, model.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert model.volume_m3 > 0.0 and model.volume_m3 == pytest.approx(mesh.volume, rel=1e-9)
    assert model.vertices[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    lo, hi = model.vertices[:, :2].min(axis=0), model.vertices[:, :2].max(axis=0)
    np.testing.assert_allclose((lo + hi) / 2.0, 0.0, atol=1e-12)
    for part in model.convex_parts:
        assert 4 <= len(part) <= MAX_HULL_VERTICES
        assert len(ConvexHull(part).vertices) <= MAX_HULL_VERTICES


# ---------------------------------------------------------------------------------- smoke set


def test_smoke_set_is_canonical_and_loads_from_the_shipped_seeds() -> None:
    result = load_mesh_folder(smoke_set_folder(), progress=False)
    assert result.failures == []
    # An empty cache, yet coacd did not run: the decompositions come from pydesc/assets.
    assert result.decompositions == {
        "imported/bottle_robosuite.stl": "seed",
        "imported/mug_pybullet.obj": "seed",
    }, f"shipped seeds missing or stale for coacd {_coacd_version()}: run _write_smoke_set_seeds()"
    by_category = {m.category: m for m in result.models}
    assert sorted(by_category) == ["bottle", "mug"]
    assert 0.06 <= by_category["mug"].height_m <= 0.12
    assert 0.10 <= by_category["bottle"].height_m <= 0.25
    for model in result.models:
        _assert_canonical(model)
        mesh = trimesh.Trimesh(model.vertices, model.faces, process=False)
        # Repair fused the open handle into the cup (one genus-1 body) and the neck onto the bottle.
        assert mesh.body_count == 1
        assert mesh.euler_number == (0 if model.category == "mug" else 2)
        assert Delaunay(model.vertices).find_simplex(model.center_of_mass) >= 0
        assert get_category(model.category).mass_range_kg[0] <= model.mass_kg
        interior = _interior_samples(model, 4000, seed=1)
        assert len(interior) > 300
        covered = _inside_hulls(interior, model.convex_parts).mean()
        assert covered >= 0.98, f"{model.object_id}: hulls cover only {covered:.1%} of the solid"
    mug = by_category["mug"]
    assert len(mug.convex_parts) >= 5  # a non-convex mug needs many parts
    # The handle sticks out along +y in the source file, so the xy box centre lies off the cup's axis.
    assert mug.center_of_mass[1] < -0.01


def test_load_smoke_set_returns_the_same_models() -> None:
    models = load_smoke_set()
    reference = load_mesh_folder(smoke_set_folder(), progress=False).models
    assert [m.object_id for m in models] == [m.object_id for m in reference]
    assert [m.fingerprint() for m in models] == [m.fingerprint() for m in reference]


def test_bottle_seed_equals_a_fresh_coacd_run() -> None:
    bottle = next(m for m in load_smoke_set() if m.category == "bottle")
    fresh = decompose_convex(bottle.vertices, bottle.faces, name="bottle", use_cache=False)
    assert fresh.origin == "computed"
    assert len(fresh.parts) == len(bottle.convex_parts)
    for a, b in zip(fresh.parts, bottle.convex_parts):
        np.testing.assert_array_equal(a, b)


def test_smoke_mug_needs_repair() -> None:
    # The handle of pybullet's mug is an open tube pushed into the wall: rejected without repair.
    path = smoke_set_folder() / "mug_pybullet.obj"
    with pytest.raises(MeshError, match=r"mug_pybullet\.obj.*not watertight.*repair=True"):
        load_mesh_file(path, repair=False, decomposition="convex_hull")


# ---------------------------------------------------------------------------------- formats and meta.json


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb"])
def test_meta_json_up_axis_and_millimetres(tmp_path: Path, suffix: str) -> None:
    name = f"block{suffix}"
    _stepped_block_y_up().export(tmp_path / name)
    _write_meta(
        tmp_path,
        {
            "defaults": {"up_axis": "+y", "unit_scale": 0.001, "decomposition": "convex_hull"},
            "files": {name: {"category": "mug"}},
        },
    )
    result = load_mesh_folder(tmp_path, progress=False)
    assert result.failures == [] and len(result.models) == 1
    model = result.models[0]
    assert model.object_id == f"imported/{name}" and model.category == "mug"
    _assert_canonical(model)
    np.testing.assert_allclose(np.ptp(model.vertices, axis=0), [0.04, 0.02, 0.1], atol=1e-9)
    assert model.volume_m3 == pytest.approx(STEPPED_VOLUME_M3, rel=1e-6)
    # The narrow post is on top: +y became +z, not -z.
    top = model.vertices[model.vertices[:, 2] > 0.07]
    assert np.abs(top[:, 0]).max() <= 0.005 + 1e-9
    assert model.center_of_mass[2] < 0.05


@pytest.mark.parametrize("up_axis", ["+z", "-z", "+y", "-y", "+x", "-x"])
def test_each_up_axis_maps_to_plus_z(tmp_path: Path, up_axis: str) -> None:
    # Rotate the +y-up block so that its up direction points along `up_axis`, then import.
    to_axis = {"+z": [1, 0, 0, 90], "-z": [1, 0, 0, -90], "+y": [1, 0, 0, 0], "-y": [1, 0, 0, 180]}
    to_axis |= {"+x": [0, 0, 1, -90], "-x": [0, 0, 1, 90]}
    *axis, degrees = to_axis[up_axis]
    mesh = _stepped_block_y_up()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.radians(degrees), axis))
    mesh.export(tmp_path / "block.stl")
    model = load_mesh_file(
        tmp_path / "block.stl", "bottle", up_axis=up_axis, unit_scale=0.001, decomposition="convex_hull"
    )
    _assert_canonical(model)
    assert model.height_m == pytest.approx(0.1, abs=1e-9)
    top = model.vertices[model.vertices[:, 2] > 0.07]
    assert np.abs(top[:, :2]).max() <= 0.005 + 1e-9


def test_glb_scene_is_merged_with_node_transforms_and_defaults_to_y_up(tmp_path: Path) -> None:
    scene = trimesh.Scene()
    cube = trimesh.creation.box((0.02, 0.02, 0.02))
    scene.add_geometry(
        cube, node_name="a", transform=trimesh.transformations.translation_matrix([0.0, 0.01, 0])
    )
    scene.add_geometry(
        cube, node_name="b", transform=trimesh.transformations.translation_matrix([0.1, 0.05, 0])
    )
    scene.export(tmp_path / "two.glb")
    model = load_mesh_file(tmp_path / "two.glb", "mug", decomposition="convex_hull")
    # glTF is +y up: the boxes' y offsets became heights.
    np.testing.assert_allclose(np.ptp(model.vertices, axis=0), [0.12, 0.02, 0.06], atol=1e-9)
    assert model.volume_m3 == pytest.approx(2 * 0.02**3, rel=1e-6)  # GLB stores float32
    assert trimesh.Trimesh(model.vertices, model.faces).body_count == 2


def test_open_geometries_sharing_a_seam_are_welded(tmp_path: Path) -> None:
    # A multi-material file: one closed box stored as two open geometries that share its edges.
    box = trimesh.creation.box((0.03, 0.03, 0.03))
    upper = box.triangles_center[:, 2] > 0.0
    halves = [trimesh.Trimesh(box.vertices, box.faces[m]) for m in (upper, ~upper)]
    trimesh.Scene(halves).export(tmp_path / "split.glb")
    model = load_mesh_file(tmp_path / "split.glb", "mug", up_axis="+z", decomposition="convex_hull")
    assert model.volume_m3 == pytest.approx(0.03**3, rel=1e-6)
    assert trimesh.Trimesh(model.vertices, model.faces).body_count == 1


def test_arguments_override_meta_and_scale_to_height(tmp_path: Path) -> None:
    _stepped_block_y_up().export(tmp_path / "block.obj")
    _write_meta(
        tmp_path,
        {
            "defaults": {"category": "mug", "up_axis": "+y", "unit_scale": 0.001},
            "files": {"block.obj": {"scale_to_height_m": 0.08, "decomposition": "convex_hull"}},
        },
    )
    assert load_mesh_file(tmp_path / "block.obj").height_m == pytest.approx(0.08)
    model = load_mesh_file(tmp_path / "block.obj", "bottle", scale_to_height_m=0.15)
    assert model.category == "bottle" and model.height_m == pytest.approx(0.15)
    # Ignoring meta.json: built-in defaults (+z up, metres), so the 20 mm depth is the height.
    bare = load_mesh_file(tmp_path / "block.obj", "mug", use_meta=False, decomposition="convex_hull")
    assert bare.height_m == pytest.approx(20.0)


def test_overlapping_shells_are_fused_and_cavities_kept(tmp_path: Path) -> None:
    a = trimesh.creation.box((0.04, 0.04, 0.04))
    b = trimesh.creation.box((0.04, 0.04, 0.04))
    b.apply_translation([0.02, 0.0, 0.0])  # overlaps half of `a`
    trimesh.util.concatenate([a, b]).export(tmp_path / "overlap.obj")
    fused = load_mesh_file(tmp_path / "overlap.obj", "mug", decomposition="convex_hull")
    assert fused.volume_m3 == pytest.approx(0.06 * 0.04 * 0.04, rel=1e-6)  # not 2 × 0.04³

    outer = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    inner = trimesh.creation.icosphere(subdivisions=2, radius=0.03)
    inner.invert()
    hollow = trimesh.util.concatenate([outer, inner])
    hollow.export(tmp_path / "hollow.obj")
    model = load_mesh_file(tmp_path / "hollow.obj", "bottle", decomposition="convex_hull")
    assert model.volume_m3 == pytest.approx(outer.volume + inner.volume, rel=1e-6)  # inner.volume < 0


# ---------------------------------------------------------------------------------- bad input


def _box(path: Path, invert: bool = False) -> Path:
    mesh = trimesh.creation.box((0.05, 0.05, 0.1))
    if invert:
        mesh.invert()
    mesh.export(path)
    return path


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("empty.obj", b"", "the file is empty"),
        ("empty.stl", b"", "the file is empty"),
        ("text.obj", b"hello\nthis is not a mesh\n", "no triangle mesh"),
        ("text.ply", b"hello\nthis is not a mesh\n", "cannot be read as PLY"),
        ("text.glb", b"hello\nthis is not a mesh\n", "cannot be read as GLB"),
        ("garbage.stl", np.random.default_rng(0).bytes(1000), "no triangle mesh"),
        (
            "nan.obj",
            b"v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
            "not finite",
        ),
        (
            "points.ply",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"end_header\n0 0 0\n1 0 0\n0 1 0\n",
            "not a triangle mesh",
        ),
        ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n", "not watertight"),
        ("model.fbx", b"Kaydara FBX Binary", "unsupported mesh format"),
    ],
)
def test_bad_file_gives_a_mesh_error_naming_it(
    tmp_path: Path, name: str, content: bytes, message: str
) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(MeshError, match=rf"{path.name}.*{message}"):
        load_mesh_file(path, "mug", decomposition="convex_hull")


def test_inside_out_is_rejected_unless_repair(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = _box(tmp_path / "inverted.stl", invert=True)
    with pytest.raises(MeshError, match=r"inverted\.stl.*inside-out.*repair=True"):
        load_mesh_file(path, "mug", decomposition="convex_hull")
    with caplog.at_level(logging.WARNING, logger="pydesc.objects.imported"):
        model = load_mesh_file(path, "mug", repair=True, decomposition="convex_hull")
    assert model.volume_m3 == pytest.approx(0.05 * 0.05 * 0.1, rel=1e-6)  # STL is float32
    assert any("inside-out" in r.getMessage() and "inverted.stl" in r.getMessage() for r in caplog.records)

    # One of two separate boxes inverted: the total volume is zero, the inverted one is not a cavity.
    upright = trimesh.creation.box((0.02, 0.02, 0.02))
    flipped = trimesh.creation.box((0.02, 0.02, 0.02))
    flipped.invert()
    flipped.apply_translation([0.05, 0.0, 0.0])
    trimesh.util.concatenate([upright, flipped]).export(tmp_path / "half_inverted.obj")
    with pytest.raises(MeshError, match=r"half_inverted\.obj.*inside-out"):
        load_mesh_file(tmp_path / "half_inverted.obj", "mug", decomposition="convex_hull")
    pair = load_mesh_file(tmp_path / "half_inverted.obj", "mug", repair=True, decomposition="convex_hull")
    assert pair.volume_m3 == pytest.approx(2 * 0.02**3, rel=1e-6)

    # A hollow sphere written inside-out: repair flips it as a whole, so the cavity stays a cavity.
    outer = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    inner = trimesh.creation.icosphere(subdivisions=2, radius=0.03)
    outer.invert()
    trimesh.util.concatenate([outer, inner]).export(tmp_path / "hollow_inverted.obj")
    with pytest.raises(MeshError, match=r"hollow_inverted\.obj.*inside-out"):
        load_mesh_file(tmp_path / "hollow_inverted.obj", "mug", decomposition="convex_hull")
    hollow = load_mesh_file(tmp_path / "hollow_inverted.obj", "mug", repair=True, decomposition="convex_hull")
    assert hollow.volume_m3 == pytest.approx(-outer.volume - inner.volume, rel=1e-6)


def test_small_holes_are_capped_only_with_repair(tmp_path: Path) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    # A ~1 cm-wide hole at the pole: its perimeter is well under half the bounding-box diagonal.
    near_pole = np.linalg.norm(sphere.triangles_center - [0.0, 0.0, 0.05], axis=1) < 0.006
    assert 4 <= near_pole.sum() <= 8
    trimesh.Trimesh(sphere.vertices, sphere.faces[~near_pole]).export(tmp_path / "pierced.obj")
    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=24)
    top = np.isclose(cylinder.triangles_center[:, 2], 0.05)
    trimesh.Trimesh(cylinder.vertices, cylinder.faces[~top]).export(tmp_path / "open_cup.obj")

    with pytest.raises(MeshError, match=r"pierced\.obj.*not watertight.*repair=True"):
        load_mesh_file(tmp_path / "pierced.obj", "bottle", decomposition="convex_hull")
    model = load_mesh_file(tmp_path / "pierced.obj", "bottle", repair=True, decomposition="convex_hull")
    assert model.volume_m3 == pytest.approx(sphere.volume, rel=2e-3)
    assert 0.099 < model.height_m < 0.1  # the flat cap cuts off the removed pole
    # The whole top of the cup is missing: capping it would invent geometry, so even repair refuses.
    with pytest.raises(MeshError, match=r"open_cup\.obj.*not watertight.*holes longer than"):
        load_mesh_file(tmp_path / "open_cup.obj", "mug", repair=True, decomposition="convex_hull")


def test_missing_file_and_folders(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nothere.obj"):
        load_mesh_file(tmp_path / "nothere.obj", "mug")
    with pytest.raises(FileNotFoundError, match="nofolder"):
        load_mesh_folder(tmp_path / "nofolder", progress=False)
    (tmp_path / "README.txt").write_text("no meshes here")
    with pytest.raises(FileNotFoundError, match=rf"{tmp_path.name}.*no mesh files"):
        load_mesh_folder(tmp_path, "mug", progress=False)


def test_unknown_or_missing_category(tmp_path: Path) -> None:
    path = _box(tmp_path / "box.obj")
    with pytest.raises(UnknownCategoryError, match=r"box\.obj.*'teapot'.*bottle, mug"):
        load_mesh_file(path, "teapot")
    with pytest.raises(UnknownCategoryError, match=r"box\.obj.*no object category"):
        load_mesh_file(path)
    _write_meta(tmp_path, {"files": {"box.obj": {"category": "kettle"}}})
    with pytest.raises(UnknownCategoryError, match=r"box\.obj.*'kettle'"):
        load_mesh_file(path)


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ("{not json", "not valid JSON"),
        ('["a list"]', "JSON object"),
        ('{"category": "mug"}', "unknown top-level key 'category'"),
        ('{"defaults": {"colour": "red"}}', r"\[defaults\].*unknown key 'colour'"),
        ('{"defaults": {"up_axis": "up"}}', r"'up_axis' must be one of \+z"),
        ('{"defaults": {"unit_scale": -1}}', "'unit_scale' must be a positive finite number"),
        ('{"defaults": {"unit_scale": "mm"}}', "'unit_scale' must be a positive finite number"),
        ('{"defaults": {"repair": "yes"}}', "'repair' must be true or false"),
        ('{"defaults": {"decomposition": "vhacd"}}', "'decomposition' must be one of coacd"),
        ('{"files": {"box.obj": {"scale_to_height_m": 0}}}', r"\[files\]\['box.obj'\].*'scale_to_height_m'"),
        ('{"files": {"other.obj": {"category": "mug"}}}', "'other.obj' names no mesh file"),
        ('{"files": ["box.obj"]}', "'files' must map file names"),
    ],
)
def test_bad_meta_json_names_the_file_and_key(tmp_path: Path, meta: str, message: str) -> None:
    _box(tmp_path / "box.obj")
    (tmp_path / "meta.json").write_text(meta)
    with pytest.raises(MetaFileError, match=rf"meta\.json.*{message}"):
        load_mesh_folder(tmp_path, "mug", progress=False)
    with pytest.raises(MetaFileError, match=r"meta\.json"):
        load_mesh_file(tmp_path / "box.obj", "mug")


def test_bad_keyword_argument_is_named(tmp_path: Path) -> None:
    path = _box(tmp_path / "box.obj")
    with pytest.raises(MetaFileError, match=r"box\.obj.*'up_axis'"):
        load_mesh_file(path, "mug", up_axis="z")
    with pytest.raises(MetaFileError, match=r"box\.obj.*'unit_scale'"):
        load_mesh_file(path, "mug", unit_scale=float("nan"))


def test_batch_keeps_good_files_and_reports_each_broken_one(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    _box(tmp_path / "good_a.obj")
    _box(tmp_path / "good_b.stl")
    _box(tmp_path / "inverted.ply", invert=True)
    (tmp_path / "empty.obj").write_bytes(b"")
    (tmp_path / "text.stl").write_text("solid? no, just words\n")
    (tmp_path / "nan.obj").write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "notes.txt").write_text("ignored: not a mesh suffix")
    _write_meta(tmp_path, {"defaults": {"category": "mug", "decomposition": "convex_hull"}})

    result = load_mesh_folder(tmp_path)
    assert isinstance(result, ImportResult)
    assert [m.object_id for m in result.models] == ["imported/good_a.obj", "imported/good_b.stl"]
    reasons = {path.name: reason for path, reason in result.failures}
    assert sorted(reasons) == ["empty.obj", "inverted.ply", "nan.obj", "text.stl"]
    assert "empty" in reasons["empty.obj"] and "inside-out" in reasons["inverted.ply"]
    assert "not finite" in reasons["nan.obj"] and "no triangle mesh" in reasons["text.stl"]
    for path, reason in result.failures:
        assert str(path) in reason
    assert "imported 2 meshes, 4 failed" in capsys.readouterr().err
    with pytest.raises(MeshError, match=r"empty\.obj"):
        load_mesh_folder(tmp_path, on_error="raise", progress=False)


# ---------------------------------------------------------------------------------- decomposition


def test_coacd_runs_once_then_hits_the_cache(tmp_path: Path, _private_cache: Path) -> None:
    _notched_box().export(tmp_path / "notched.stl")
    first = load_mesh_folder(tmp_path, "mug", progress=False)
    assert first.decompositions == {"imported/notched.stl": "computed"}
    entries = list((_private_cache / "coacd" / f"coacd-{_coacd_version()}").glob("*.npz"))
    assert len(entries) == 1
    stamp = entries[0].stat().st_mtime_ns

    second = load_mesh_folder(tmp_path, "mug", progress=False)
    assert second.decompositions == {"imported/notched.stl": "cache"}
    assert entries[0].stat().st_mtime_ns == stamp
    a, b = first.models[0], second.models[0]
    assert len(a.convex_parts) == len(b.convex_parts) >= 2  # non-convex: one hull would fill the notch
    for pa, pb in zip(a.convex_parts, b.convex_parts):
        np.testing.assert_array_equal(pa, pb)
    # A corrupt entry is ignored and rewritten, not trusted.
    entries[0].write_bytes(b"not an npz")
    third = load_mesh_folder(tmp_path, "mug", progress=False)
    assert third.decompositions == {"imported/notched.stl": "computed"}
    assert decompose_convex(a.vertices, a.faces).origin == "cache"

    _assert_canonical(a)
    assert _inside_hulls(_interior_samples(a, 3000, seed=2), a.convex_parts).mean() >= 0.98
    # The hulls leave the notch (x > 0.0, z > 0.02 in the canonical frame) mostly empty.
    rng = np.random.default_rng(3)
    notch = rng.uniform([0.007, -0.018, 0.027], [0.028, 0.018, 0.048], size=(2000, 3))
    assert _inside_hulls(notch, a.convex_parts).mean() <= 0.05


def test_bounded_hull_has_at_most_64_vertices_and_contains_the_points() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    assert len(sphere.vertices) > 4 * MAX_HULL_VERTICES
    hull = _bounded_hull(sphere.vertices)
    assert hull is not None and len(hull) <= MAX_HULL_VERTICES
    assert _inside_hulls(sphere.vertices * (1 - 1e-9), (hull,)).all()
    assert ConvexHull(hull).volume <= 1.3 * sphere.volume  # a superset, but not a loose one
    assert _bounded_hull(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])) is None  # flat
    parts = decompose_convex(sphere.vertices, sphere.faces, method="convex_hull")
    assert parts.origin == "convex_hull" and len(parts.parts) == 1


def test_resolve_defaults_glb_to_y_up(tmp_path: Path) -> None:
    defaults, per_file = _read_meta(tmp_path)
    assert per_file == {}
    assert _resolve(defaults, tmp_path / "a.glb", {}).up_axis == "+y"
    assert _resolve(defaults, tmp_path / "a.gltf", {}).up_axis == "+y"
    assert _resolve(defaults, tmp_path / "a.obj", {}).up_axis == "+z"
    assert _resolve(defaults, tmp_path / "a.glb", {"up_axis": "-x"}).up_axis == "-x"
