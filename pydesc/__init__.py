"""pydesc: pick and place without geometric object models.

The geometry core (ray casting, cloud processing, grasp candidates, grasp descriptors) is Rust,
reached through the typed facade :mod:`pydesc.geometry`.
"""

from pydesc._core import GeometryError
from pydesc._core import __version__ as __version__

__all__ = ["GeometryError", "__version__"]
