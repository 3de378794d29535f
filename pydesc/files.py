"""Atomic file writes, shared by everything pydesc saves (results, run folders, caches, weights).

A file is written to a temporary name beside it, unique to the process and the call, flushed to
disk and then renamed over the target (``os.replace`` is atomic on POSIX and Windows). So a reader
never sees half a file, a run killed mid-write keeps its previous file, and two rollout workers
that write the same cache entry at once each rename a complete file instead of racing on one
temporary name. Files get the ordinary permissions of a new file (``0666`` less the umask), so
shipped weights and results are readable by others, unlike ``tempfile.mkstemp``'s ``0600``.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_path", "write_bytes_atomic", "write_text_atomic", "save_figure"]


@contextmanager
def atomic_path(path: str | os.PathLike[str], *, durable: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` with the same suffix (numpy and matplotlib pick
    the format from it); write the file there. On a clean exit it is fsync-ed (``durable``) and
    renamed over ``path``; on an exception it is removed and ``path`` is left as it was."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.stem}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp{target.suffix}")
    try:
        yield tmp
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_atomic(path: str | os.PathLike[str], write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(f)`` on a binary file that becomes ``path`` atomically; returns ``path``."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)
    return Path(path)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return write_bytes_atomic(path, lambda f: f.write(text.encode()))


def save_figure(figure: Any, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG at ``path`` atomically, then close it if pyplot owns it
    (figures made with ``matplotlib.figure.Figure`` directly need no closing)."""
    with atomic_path(path, durable=False) as tmp:
        figure.savefig(tmp, format="png", dpi=dpi)
    if getattr(figure, "number", None) is not None:  # only pyplot gives a figure a number
        import matplotlib.pyplot as plt

        plt.close(figure)
    return Path(path)
