"""The cache's atomic writes: rollout workers on a fresh cache build the same entries at once."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pytest

from pydesc.cache import atomic_savez


def _write_many(path: str, value: int, count: int) -> None:
    for _ in range(count):
        atomic_savez(path, a=np.full(1000, value), b=np.arange(value))


def test_concurrent_writers_of_one_entry_never_fail(tmp_path):
    # Two processes (spawn, as rollout workers are started) race on one entry 50 times each;
    # with one shared temporary name the slower rename found its file gone (FileNotFoundError).
    path = tmp_path / "entry.npz"
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_write_many, args=(str(path), v, 50)) for v in (3, 4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    assert [p.exitcode for p in procs] == [0, 0]
    with np.load(path) as z:  # whichever rename came last: a complete entry of one writer
        value = int(z["a"][0])
        assert value in (3, 4)
        np.testing.assert_array_equal(z["a"], np.full(1000, value))
        np.testing.assert_array_equal(z["b"], np.arange(value))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry.npz"]  # no temporary left


class _Unwritable:
    def __array__(self, *args, **kwargs):
        raise RuntimeError("cannot be written")


def test_a_failed_write_leaves_no_temporary_and_keeps_the_old_entry(tmp_path):
    path = tmp_path / "entry.npz"
    atomic_savez(path, a=np.arange(3))
    with pytest.raises(RuntimeError, match="cannot be written"):
        atomic_savez(path, a=np.arange(5), b=_Unwritable())
    with np.load(path) as z:
        np.testing.assert_array_equal(z["a"], np.arange(3))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry.npz"]


def test_an_entry_name_without_npz_is_refused(tmp_path):
    # numpy would write "entry.npz.npz" beside the name and the rename would miss it.
    with pytest.raises(ValueError, match=r"\.npz"):
        atomic_savez(tmp_path / "entry", a=np.arange(3))
