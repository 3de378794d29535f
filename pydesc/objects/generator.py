"""Procedural, seeded bottles and mugs with exact convex decompositions (DESIGN.md §1 and appendix).

Each object is drawn from ``numpy.random.default_rng(seed)`` into a parameter record
(:class:`BottleParams`, :class:`MugParams`), built as a manifold3d solid and returned as an
:class:`~pydesc.objects.model.ObjectModel`. The same seed gives bit-identical vertices and faces in
every process (tested), so a seed *is* the object.

Canonical frame: metres, +z up, base at exactly z = 0, body axis at x = y = 0 (a mug's handle lies
on +x). Objects are built at a nominal height — :data:`BOTTLE_HEIGHT_M`, :data:`MUG_HEIGHT_M`, the
middle of each category's per-episode rescale range — with every length drawn as a fraction of that
height from the ranges of DESIGN.md's appendix. Scenes rescale them per episode anyway.

* Bottle: a solid of revolution of a randomized profile — base fillet, straight body (optionally
  tapered, with a waist or ribs), shoulder (superellipse of exponent 1–3, or an S-curve), neck, and a
  cap or a lip — optionally squeezed to an elliptical section below the shoulder.
* Mug: a hollow tapered or barrel cup (open top, closed bottom) with one handle, a tube swept along a
  rounded C- to D-shaped path; the cavity is subtracted after the handle union so nothing pokes into
  it. One body of genus 1.

The generator knows its parts, so it also emits the convex decomposition used as the collision
shape: merged frustums along the bottle profile (≈ 10 hulls); for a mug the bottom disc, ring
sectors of the wall and segments of the handle (≈ 30 hulls). Every hull has at most
:data:`~pydesc.objects.model.MAX_HULL_VERTICES` vertices; the hulls cover the solid and leave the
mug's cavity empty. Every mesh is checked before it is returned: watertight, one body, the expected
genus, positive volume, centre of mass inside the convex hull, base at z = 0 — a failure raises
:class:`GeneratorError` (a generator bug: draws are never retried).

This module is the entry point — :data:`GENERATORS` and :func:`generate` — and re-exports the
category modules: :mod:`pydesc.objects.bottles`, :mod:`pydesc.objects.mugs`, and
:mod:`pydesc.objects.solids` (the helpers both share, :data:`GENERATOR_VERSION` among them).
"""

from __future__ import annotations

from typing import Protocol

from pydesc.objects.bottles import (
    BOTTLE_HEIGHT_M,
    BottleParams,
    build_bottle,
    generate_bottle,
    sample_bottle_params,
)
from pydesc.objects.bottles import BOTTLE_SEGMENTS as BOTTLE_SEGMENTS
from pydesc.objects.bottles import bottle_profile as bottle_profile
from pydesc.objects.categories import get_category
from pydesc.objects.model import ObjectModel
from pydesc.objects.mugs import MIN_MUG_WALL_M as MIN_MUG_WALL_M
from pydesc.objects.mugs import (
    MUG_HEIGHT_M,
    MugParams,
    build_mug,
    generate_mug,
    sample_mug_params,
)
from pydesc.objects.mugs import MUG_SEGMENTS as MUG_SEGMENTS
from pydesc.objects.mugs import MUG_WALL_SECTORS as MUG_WALL_SECTORS
from pydesc.objects.mugs import SMALLEST_MUG_HEIGHT_M as SMALLEST_MUG_HEIGHT_M
from pydesc.objects.mugs import TUBE_SEGMENTS as TUBE_SEGMENTS
from pydesc.objects.solids import GENERATOR_VERSION, GeneratorError, generated_source
from pydesc.objects.solids import HULL_RING_VERTICES as HULL_RING_VERTICES
from pydesc.objects.solids import FloatArray as FloatArray

# The ``X as X`` imports above re-export public names that were never in ``__all__``, so they
# stay importable from here as before this module was split.
__all__ = [
    "BOTTLE_HEIGHT_M",
    "GENERATORS",
    "GENERATOR_VERSION",
    "MUG_HEIGHT_M",
    "BottleParams",
    "GeneratorError",
    "MugParams",
    "ObjectGenerator",
    "build_bottle",
    "build_mug",
    "generate",
    "generate_bottle",
    "generate_mug",
    "generated_source",
    "sample_bottle_params",
    "sample_mug_params",
]


class ObjectGenerator(Protocol):
    """A category's generator: the object of ``seed`` (id defaulting to ``"<category>-seed-<seed>"``)."""

    def __call__(self, seed: int, object_id: str | None = None) -> ObjectModel: ...


GENERATORS: dict[str, ObjectGenerator] = {"bottle": generate_bottle, "mug": generate_mug}
"""Procedural generator per category."""


def generate(category: str, seed: int, object_id: str | None = None) -> ObjectModel:
    """The object of ``seed`` in ``category``; the id defaults to ``"<category>-seed-<seed>"``.

    Raises:
        UnknownCategoryError: the category is not registered (the message lists the known ones).
        ValueError: no generator exists for the category, or ``seed`` is not a non-negative integer.
    """
    get_category(category)
    try:
        fn = GENERATORS[category]
    except KeyError:
        known = ", ".join(sorted(GENERATORS))
        raise ValueError(
            f"category {category!r} has no procedural generator (generated categories: {known})"
        ) from None
    return fn(seed, object_id)
