"""Objects: procedural mug and bottle pools, imported meshes, and small synthetic test meshes.

* :mod:`pydesc.objects.model` — :class:`ObjectModel` (mesh, convex parts, mass properties);
* :mod:`pydesc.objects.categories` — categories as data (height ranges, mass rules);
* :mod:`pydesc.objects.generator` — seeded procedural objects (entry point), built by
  :mod:`~pydesc.objects.bottles` and :mod:`~pydesc.objects.mugs` on :mod:`~pydesc.objects.solids`
  (manifold3d solids, exact convex parts, checks);
* :mod:`pydesc.objects.pools` — the paper's train/test pools and any seed range, cached on disk;
* :mod:`pydesc.objects.imported` — folders of OBJ/STL/PLY/GLB meshes with ``meta.json``, using
  :mod:`~pydesc.objects.mesh_files` (reading, normalizing), :mod:`~pydesc.objects.repair`
  (welding, hole capping, fusing) and :mod:`~pydesc.objects.decomposition` (coacd, cached);
* :mod:`pydesc.objects.lathe` — tiny synthetic meshes for tests and geometry benchmarks.
"""

from pydesc.objects.categories import (
    CATEGORIES,
    Category,
    UnknownCategoryError,
    get_category,
    register_category,
)
from pydesc.objects.generator import GENERATOR_VERSION, generate, generate_bottle, generate_mug
from pydesc.objects.imported import ImportResult, load_mesh_file, load_mesh_folder, load_smoke_set
from pydesc.objects.lathe import (
    Mesh,
    SceneObject,
    bottle_mesh,
    bottle_scene,
    box_mesh,
    concatenate_meshes,
    cup_mesh,
    is_closed,
    lathe,
    mug_mesh,
    pose_matrix,
    seven_mug_scene,
    signed_volume,
    table_mesh,
    torus_handle_mesh,
    transform_mesh,
)
from pydesc.objects.model import MeshError, ObjectModel
from pydesc.objects.pools import PAPER_POOL_SIZES, custom_pool, load_pool, pool_of_seeds

__all__ = [
    "CATEGORIES",
    "GENERATOR_VERSION",
    "PAPER_POOL_SIZES",
    "Category",
    "ImportResult",
    "Mesh",
    "MeshError",
    "ObjectModel",
    "SceneObject",
    "UnknownCategoryError",
    "bottle_mesh",
    "bottle_scene",
    "box_mesh",
    "concatenate_meshes",
    "cup_mesh",
    "custom_pool",
    "generate",
    "generate_bottle",
    "generate_mug",
    "get_category",
    "is_closed",
    "lathe",
    "load_mesh_file",
    "load_mesh_folder",
    "load_pool",
    "load_smoke_set",
    "mug_mesh",
    "pool_of_seeds",
    "pose_matrix",
    "register_category",
    "seven_mug_scene",
    "signed_volume",
    "table_mesh",
    "torus_handle_mesh",
    "transform_mesh",
]
