"""Tests for the object pools and their disk cache in :mod:`pydesc.objects.pools`."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pydesc.objects import generator as gen
from pydesc.objects import pools
from pydesc.objects.categories import UnknownCategoryError
from pydesc.objects.model import ObjectModel


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache root for the test; returns the folder the current generator version uses."""
    monkeypatch.setenv("PYDESC_CACHE_DIR", str(tmp_path))
    return tmp_path / "objects" / f"generator-v{gen.GENERATOR_VERSION}"


def _same_geometry(a: ObjectModel, b: ObjectModel) -> bool:
    return (
        np.array_equal(a.vertices, b.vertices)
        and np.array_equal(a.faces, b.faces)
        and len(a.convex_parts) == len(b.convex_parts)
        and all(np.array_equal(p, q) for p, q in zip(a.convex_parts, b.convex_parts))
    )


# ---------------------------------------------------------------------------------------------- ids


def test_pool_sizes_are_the_papers():
    assert pools.PAPER_POOL_SIZES == {"bottle": {"train": 55, "test": 18}, "mug": {"train": 56, "test": 19}}
    for category, sizes in pools.PAPER_POOL_SIZES.items():
        for split, size in sizes.items():
            assert len(pools.pool_ids(category, split)) == size
            assert len(pools.pool_seeds(category, split)) == size


def test_ids_are_stable_and_readable():
    ids = pools.pool_ids("mug", "train")
    assert ids[3] == "mug-train-003" and ids[-1] == "mug-train-055"
    assert pools.pool_ids("bottle", "test")[0] == "bottle-test-000"


def test_seeds_are_sha256_derived_and_stable():
    digest = hashlib.sha256(b"mug/train/3").digest()
    assert pools.pool_seed("mug", "train", 3) == int.from_bytes(digest[:8], "big") >> 1
    # Pinned: changing the derivation would silently change every pool.
    assert pools.pool_seed("mug", "train", 3) == 4539581672592436041
    assert pools.pool_seeds("bottle", "test")[0] == 2257026630392648166


def test_train_and_test_never_share_ids_or_seeds():
    all_seeds: list[int] = []
    for category in pools.PAPER_POOL_SIZES:
        train_ids, test_ids = set(pools.pool_ids(category, "train")), set(pools.pool_ids(category, "test"))
        train, test = set(pools.pool_seeds(category, "train")), set(pools.pool_seeds(category, "test"))
        assert not train_ids & test_ids and not train & test
        all_seeds += pools.pool_seeds(category, "train") + pools.pool_seeds(category, "test")
    assert len(set(all_seeds)) == len(all_seeds)
    # 63-bit seeds, all above 2**32: a custom pool of small seeds never overlaps a paper pool.
    assert all(2**32 < s < 2**63 for s in all_seeds)


# ---------------------------------------------------------------------------------------------- cache


def test_load_pool_builds_once_then_reads_the_cache(cache, monkeypatch):
    first = pools.load_pool("bottle", "test")
    assert [m.object_id for m in first] == pools.pool_ids("bottle", "test")
    files = sorted(cache.glob("bottle-*.npz"))
    assert len(files) == 18
    assert {f.name for f in files} == {f"bottle-{s}.npz" for s in pools.pool_seeds("bottle", "test")}

    def fail(*args, **kwargs):
        raise AssertionError("the second load must not regenerate")

    monkeypatch.setattr(pools, "generate", fail)
    second = pools.load_pool("bottle", "test")
    assert [m.object_id for m in second] == [m.object_id for m in first]
    assert all(_same_geometry(a, b) for a, b in zip(first, second))
    assert all(a.volume_m3 == b.volume_m3 for a, b in zip(first, second))


def test_pool_objects_are_the_generators(cache):
    seeds = pools.pool_seeds("mug", "test")
    loaded = pools.load_pool("mug", "test")
    assert _same_geometry(loaded[4], gen.generate("mug", seeds[4]))
    assert all(m.category == "mug" and m.height_m == pytest.approx(gen.MUG_HEIGHT_M) for m in loaded)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "other-object"])
def test_a_damaged_cache_entry_is_regenerated(cache, damage):
    models = pools.load_pool("bottle", "test")
    seeds = pools.pool_seeds("bottle", "test")
    path = pools.object_path("bottle", seeds[2])
    if damage == "garbage":
        path.write_bytes(b"not an npz file at all")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid file holding another seed's object
        path.write_bytes(pools.object_path("bottle", seeds[3]).read_bytes())
    again = pools.load_pool("bottle", "test")
    assert _same_geometry(again[2], models[2]) and again[2].object_id == "bottle-test-002"
    reread = ObjectModel.load(path)  # overwritten with a good entry
    assert _same_geometry(reread, models[2])


def test_cache_false_generates_without_writing(cache):
    models = pools.custom_pool("bottle", 40, 2, cache=False)
    assert [m.object_id for m in models] == ["bottle-seed-40", "bottle-seed-41"]
    assert not list(cache.glob("*.npz"))


def test_custom_pools_of_unseen_seeds(cache):
    models = pools.custom_pool("mug", 1000, 3)
    assert [m.object_id for m in models] == ["mug-seed-1000", "mug-seed-1001", "mug-seed-1002"]
    assert _same_geometry(models[1], gen.generate_mug(1001))
    assert pools.custom_pool("mug", 5, 0) == []
    listed = pools.pool_of_seeds("bottle", [7, np.int64(3)])
    assert [m.object_id for m in listed] == ["bottle-seed-7", "bottle-seed-3"]


def test_a_cached_seed_is_served_under_each_pools_own_id(cache):
    seed = pools.pool_seeds("bottle", "test")[0]
    (as_custom,) = pools.pool_of_seeds("bottle", [seed])
    as_pool = pools.load_pool("bottle", "test")[0]
    assert as_custom.object_id == f"bottle-seed-{seed}" and as_pool.object_id == "bottle-test-000"
    assert _same_geometry(as_custom, as_pool)
    assert len(list(cache.glob(f"bottle-{seed}.npz"))) == 1


def test_progress_bar_when_asked(cache, capsys):
    pools.custom_pool("bottle", 0, 2, progress=True)
    assert "bottle objects" in capsys.readouterr().err
    pools.custom_pool("bottle", 0, 2, progress=False)
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------------------------------------- bad input


def test_bad_pool_requests():
    with pytest.raises(UnknownCategoryError, match="bottle, mug"):
        pools.load_pool("cup", "train")
    with pytest.raises(ValueError, match="split must be one of train, test"):
        pools.load_pool("mug", "validation")
    with pytest.raises(ValueError, match="start must be a non-negative integer"):
        pools.custom_pool("mug", -1, 2)
    with pytest.raises(ValueError, match="count must be a non-negative integer"):
        pools.custom_pool("mug", 0, 2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seeds must be non-negative integers"):
        pools.pool_of_seeds("mug", [1, 1.5])  # type: ignore[list-item]
    with pytest.raises(UnknownCategoryError):
        pools.pool_of_seeds("cup", [1])
