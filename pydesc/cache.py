"""Where pydesc keeps data it can rebuild: generated object pools, convex decompositions.

The root is ``$PYDESC_CACHE_DIR`` if set, else ``~/.cache/pydesc``. Every entry is keyed by the
version of the code that made it and by its inputs, so a stale entry is never read; deleting the
folder is always safe.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["atomic_savez", "cache_dir"]


def cache_dir(*parts: str) -> Path:
    """The cache folder ``<root>/<parts...>``, created if missing."""
    root = os.environ.get("PYDESC_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "pydesc"
    path = base.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


def atomic_savez(path: str | Path, **arrays: Any) -> Path:
    """``numpy.savez`` to ``path`` atomically: written to a temporary file unique to this process
    and call, then renamed over ``path``. A crash never leaves a half-written entry, and rollout
    workers that build the same entry at once (a fresh cache) each rename a complete file instead
    of racing on one temporary name."""
    import numpy as np

    from pydesc.files import atomic_path

    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"atomic_savez: {path} must end in .npz (numpy would append it)")
    with atomic_path(path, durable=False) as tmp:
        np.savez(tmp, **arrays)
    return path
