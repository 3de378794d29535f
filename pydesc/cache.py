"""Where pydesc keeps data it can rebuild: generated object pools, convex decompositions.

The root is ``$PYDESC_CACHE_DIR`` if set, else ``~/.cache/pydesc``. Every entry is keyed by the
version of the code that made it and by its inputs, so a stale entry is never read; deleting the
folder is always safe.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir(*parts: str) -> Path:
    """The cache folder ``<root>/<parts...>``, created if missing."""
    root = os.environ.get("PYDESC_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "pydesc"
    path = base.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path
