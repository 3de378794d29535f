"""Synthetic object meshes and scenes (see :mod:`pydesc.objects.lathe`)."""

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

__all__ = [
    "Mesh",
    "SceneObject",
    "bottle_mesh",
    "bottle_scene",
    "box_mesh",
    "concatenate_meshes",
    "cup_mesh",
    "is_closed",
    "lathe",
    "mug_mesh",
    "pose_matrix",
    "seven_mug_scene",
    "signed_volume",
    "table_mesh",
    "torus_handle_mesh",
    "transform_mesh",
]
