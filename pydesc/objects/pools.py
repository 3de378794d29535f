"""Object pools: the paper's train/test splits of generated objects, and pools of any seed range.

The paper trained on 55 bottles / 56 mugs and tested on 18 bottles / 19 mugs (:data:`PAPER_POOL_SIZES`).
Object ``i`` of a split has the stable id ``"<category>-<split>-<iii>"`` and a seed derived from
``(category, split, i)`` by SHA-256 (reduced to 63 bits), so pools are the same on every machine and
train and test never share an object. Pools of other seeds, for evaluating on unseen objects, are
built on demand with :func:`custom_pool` (ids ``"<category>-seed-<seed>"``) or :func:`pool_of_seeds`.

Objects are cached on disk under ``cache_dir("objects", "generator-v<GENERATOR_VERSION>")`` as
``<category>-<seed>.npz``, so a pool is generated once per generator version; a cache entry that cannot
be read is regenerated and overwritten.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np
from tqdm.auto import tqdm

from pydesc.cache import cache_dir
from pydesc.objects.categories import get_category
from pydesc.objects.generator import GENERATOR_VERSION, GENERATORS, generate, generated_source
from pydesc.objects.model import ObjectModel

__all__ = [
    "PAPER_POOL_SIZES",
    "SPLITS",
    "Split",
    "custom_pool",
    "load_pool",
    "object_path",
    "pool_ids",
    "pool_of_seeds",
    "pool_seed",
    "pool_seeds",
]

Split = Literal["train", "test"]
SPLITS: tuple[Split, ...] = ("train", "test")

PAPER_POOL_SIZES: dict[str, dict[str, int]] = {
    "bottle": {"train": 55, "test": 18},
    "mug": {"train": 56, "test": 19},
}
"""Objects per category and split, as in the paper."""

_SEED_BITS = 63  # fits numpy's int64 and any signed 64-bit consumer


def _check_pool(category: str, split: str) -> int:
    """The size of ``(category, split)``; clear errors for unknown categories and splits."""
    get_category(category)
    if category not in PAPER_POOL_SIZES:
        known = ", ".join(sorted(PAPER_POOL_SIZES))
        raise ValueError(f"category {category!r} has no generated pool (pools exist for: {known})")
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}; got {split!r}")
    return PAPER_POOL_SIZES[category][split]


def pool_seed(category: str, split: str, index: int) -> int:
    """Generator seed of object ``index`` of a pool: the first 63 bits of
    ``sha256("<category>/<split>/<index>")`` (stable across runs, unlike Python's ``hash``)."""
    digest = hashlib.sha256(f"{category}/{split}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> (64 - _SEED_BITS)


def pool_ids(category: str, split: str) -> list[str]:
    """Stable ids ``"<category>-<split>-<iii>"`` of a paper pool, in index order."""
    size = _check_pool(category, split)
    return [f"{category}-{split}-{i:03d}" for i in range(size)]


def pool_seeds(category: str, split: str) -> list[int]:
    """Generator seeds of a paper pool, in index order."""
    size = _check_pool(category, split)
    return [pool_seed(category, split, i) for i in range(size)]


def object_path(category: str, seed: int) -> Path:
    """Cache file of the generated object ``(category, seed)`` for the current generator version."""
    return cache_dir("objects", f"generator-v{GENERATOR_VERSION}") / f"{category}-{seed}.npz"


def _read_cached(path: Path, category: str, seed: int) -> ObjectModel | None:
    """The cached model, or None when the file is missing, unreadable or not this object."""
    if not path.is_file():
        return None
    try:
        model = ObjectModel.load(path)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if model.category != category or model.source != generated_source(category, seed):
        return None
    return model


def _load_one(category: str, seed: int, object_id: str, cache: bool) -> ObjectModel:
    if not cache:
        return generate(category, seed, object_id)
    path = object_path(category, seed)
    model = _read_cached(path, category, seed)
    if model is None:
        model = generate(category, seed, object_id)
        model.save(path)
    # The cache is keyed by seed; the same seed may be loaded under another pool's id.
    return model if model.object_id == object_id else replace(model, object_id=object_id)


def _load_many(
    category: str, seeds: Sequence[int], ids: Sequence[str], cache: bool, progress: bool
) -> list[ObjectModel]:
    items = zip(seeds, ids)
    bar = tqdm(items, total=len(seeds), desc=f"{category} objects", unit="obj", disable=not progress)
    return [_load_one(category, seed, object_id, cache) for seed, object_id in bar]


def load_pool(category: str, split: str, cache: bool = True, progress: bool = False) -> list[ObjectModel]:
    """The paper pool ``(category, split)`` as models at the nominal height, in index order.

    Args:
        category: ``"bottle"`` or ``"mug"``.
        split: ``"train"`` or ``"test"``.
        cache: read objects from (and write them to) the disk cache; False always regenerates.
        progress: show a progress bar while loading or building.
    """
    return _load_many(category, pool_seeds(category, split), pool_ids(category, split), cache, progress)


def pool_of_seeds(
    category: str, seeds: Iterable[int], cache: bool = True, progress: bool = False
) -> list[ObjectModel]:
    """Generated objects of the given seeds (ids ``"<category>-seed-<seed>"``), e.g. to evaluate on
    objects seen in no paper pool."""
    get_category(category)
    if category not in GENERATORS:
        known = ", ".join(sorted(GENERATORS))
        raise ValueError(f"category {category!r} has no procedural generator (generated categories: {known})")
    seed_list = list(seeds)
    for seed in seed_list:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seeds must be non-negative integers, got {seed!r}")
    seed_list = [int(seed) for seed in seed_list]
    ids = [f"{category}-seed-{seed}" for seed in seed_list]
    return _load_many(category, seed_list, ids, cache, progress)


def custom_pool(
    category: str, start: int, count: int, cache: bool = True, progress: bool = False
) -> list[ObjectModel]:
    """The ``count`` objects of seeds ``start, start + 1, …`` (ids ``"<category>-seed-<seed>"``).

    The paper pools' seeds are 63-bit hashes, all above 2³² (tested), so any range of smaller seeds
    holds only objects that no paper pool trains or tests on.
    """
    if isinstance(start, bool) or not isinstance(start, int) or start < 0:
        raise ValueError(f"start must be a non-negative integer, got {start!r}")
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise ValueError(f"count must be a non-negative integer, got {count!r}")
    return pool_of_seeds(category, range(start, start + count), cache, progress)
