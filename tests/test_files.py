"""pydesc.files: the one atomic-write helper behind results, run folders, weights and figures."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from pydesc.files import atomic_path, save_figure, write_bytes_atomic, write_text_atomic


def test_write_text_atomic_creates_parents_and_replaces(tmp_path):
    path = tmp_path / "a" / "b" / "out.json"
    write_text_atomic(path, "one")
    write_text_atomic(path, "two")
    assert path.read_text() == "two"
    assert sorted(p.name for p in path.parent.iterdir()) == ["out.json"]


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "weights.pt"
    write_bytes_atomic(path, lambda f: f.write(b"old"))

    def half_then_fail(f):
        f.write(b"half of the new")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        write_bytes_atomic(path, half_then_fail)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["weights.pt"]


def test_files_get_a_new_files_permissions_not_mkstemps_0600(tmp_path):
    # Shipped weights were written 0600 by tempfile.mkstemp; a package file must be world-readable.
    umask = os.umask(0o022)
    try:
        path = write_bytes_atomic(tmp_path / "w.pt", lambda f: f.write(b"x"))
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_the_temporary_keeps_the_suffix_and_is_unique_per_call(tmp_path):
    target = tmp_path / "entry.npz"
    with atomic_path(target) as first, atomic_path(target) as second:
        assert first.suffix == second.suffix == ".npz" and first != second
        assert first.parent == target.parent and first.name.startswith(".")
        np.savez(first, a=np.arange(2))  # numpy appends no second ".npz"
        np.savez(second, a=np.arange(3))
    with np.load(target) as z:  # the outer block renamed last
        np.testing.assert_array_equal(z["a"], np.arange(2))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry.npz"]


def test_save_figure_writes_a_png_and_closes_pyplot_figures(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "plot.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]
