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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import manifold3d as m3d
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from pydesc.objects.categories import get_category
from pydesc.objects.model import MAX_HULL_VERTICES, MeshError, ObjectModel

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

GENERATOR_VERSION = 1
"""Bumped whenever the output for some seed changes; part of every cache key."""

BOTTLE_HEIGHT_M = 0.15
"""Nominal bottle height [m], the middle of the bottle rescale range 0.10–0.20 m."""
MUG_HEIGHT_M = 0.09
"""Nominal mug height [m], the middle of the mug rescale range 0.06–0.12 m."""

MIN_MUG_WALL_M = 0.0025
"""Thinnest mug wall at the smallest rescaled height (DESIGN.md §1: walls 2.5–8 mm)."""
SMALLEST_MUG_HEIGHT_M = 0.06
"""Lower end of the mug rescale range; the wall fraction is floored so that a mug rescaled to this
height keeps a ≥ 2.5 mm wall. The upper end of the wall range (0.065 H) gives 7.8 mm at 0.12 m."""

BOTTLE_SEGMENTS = 48
"""Segments around a bottle: the polygon departs from the circle by 0.2 % of the radius."""
MUG_SEGMENTS = 48
"""Segments around a mug (a multiple of :data:`MUG_WALL_SECTORS`)."""
MUG_WALL_SECTORS = 24
"""Convex ring sectors of the mug wall; each spans 2 mesh segments, so the hull's inner chord
over-fills the cavity by ≈ 3 % of the wall volume (16 sectors would be ≈ 10 %)."""
HULL_RING_VERTICES = 32
"""Vertices of a frustum hull's rings: two rings of 32 use the 64-vertex budget exactly."""
TUBE_SEGMENTS = 16
"""Segments around the handle tube (mesh and hull rings)."""

FloatArray = NDArray[np.float64]


class GeneratorError(RuntimeError):
    """A generated object failed a validity check. This is a bug in the generator, not bad luck: the
    message names the seed so that it can be reproduced."""


def generated_source(category: str, seed: int) -> str:
    """The :attr:`ObjectModel.source` of a generated object: generator version, category and seed."""
    return f"pydesc generator v{GENERATOR_VERSION}: {category} seed {seed}"


def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r} ({type(seed).__name__})")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return int(seed)


# ----------------------------------------------------------------------------------------------
# Profile and hull helpers
# ----------------------------------------------------------------------------------------------


def _arc(
    center: tuple[float, float], radius: float, a0: float, a1: float, n: int
) -> list[tuple[float, float]]:
    """``n`` points of a circular arc (both ends included) in the (r, z) plane, angles in radians."""
    t = np.linspace(a0, a1, n)
    return list(zip(center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)))


def _dedupe(points: list[tuple[float, float]], tol: float = 1e-7) -> FloatArray:
    """Drops consecutive points closer than ``tol`` [m] (manifold's cross-sections round points to
    ~1e-8 m, which would make them coincide)."""
    out = [points[0]]
    for p in points[1:]:
        if math.dist(p, out[-1]) > tol:
            out.append(p)
    return np.asarray(out, dtype=np.float64)


def _cover_line(z: FloatArray, r: FloatArray) -> tuple[float, float]:
    """The line ``l(z) >= r_i`` at every point with the least area over ``[z[0], z[-1]]``.

    That is the supporting line of the points' upper convex hull at the interval's midpoint. Returns
    its values at the two ends. ``z`` is non-decreasing and ``z[-1] > z[0]``.
    """
    order = np.lexsort((r, z))
    hull: list[tuple[float, float]] = []
    for i in order:
        p = (float(z[i]), float(r[i]))
        while len(hull) >= 2:
            (az, ar), (bz, br) = hull[-2], hull[-1]
            if (bz - az) * (p[1] - ar) - (br - ar) * (p[0] - az) >= 0.0:
                hull.pop()
            else:
                break
        hull.append(p)
    z0, z1 = float(z[0]), float(z[-1])
    zm = 0.5 * (z0 + z1)
    for (az, ar), (bz, br) in zip(hull[:-1], hull[1:]):
        if bz > az and az <= zm <= bz:
            slope = (br - ar) / (bz - az)
            return ar + slope * (z0 - az), ar + slope * (z1 - az)
    raise AssertionError("the upper hull spans the interval")  # pragma: no cover


def _frustum_volume(a: float | FloatArray, b: float | FloatArray, h: float | FloatArray) -> FloatArray:
    """Volume [m³] of circular frustums of end radii ``a``, ``b`` and height ``h``."""
    return np.asarray(np.pi * h * (a * a + a * b + b * b) / 3.0, dtype=np.float64)


def _ring(radius: float, z: float, n: int, sx: float = 1.0, sy: float = 1.0) -> FloatArray:
    """``(n, 3)`` regular n-gon circumscribing the circle of ``radius`` at height ``z``, then scaled
    by ``(sx, sy)`` in x and y (the circle, scaled the same way, stays inside)."""
    t = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    rho = radius / math.cos(math.pi / n)
    return np.column_stack([sx * rho * np.cos(t), sy * rho * np.sin(t), np.full(n, z)])


def _mesh_from_manifold(solid: m3d.Manifold) -> tuple[FloatArray, NDArray[np.int64]]:
    mesh = solid.to_mesh64()
    vertices = np.array(mesh.vert_properties[:, :3], dtype=np.float64)
    faces = np.array(mesh.tri_verts, dtype=np.int64)
    return vertices, faces


def _check_solid(solid: m3d.Manifold, genus: int, name: str) -> None:
    if solid.status() != m3d.Error.NoError or solid.is_empty():
        raise GeneratorError(f"{name}: manifold3d failed ({solid.status()})")
    if not solid.volume() > 0.0:
        raise GeneratorError(f"{name}: the solid is inside-out (volume {solid.volume():.3g} m³)")
    bodies = len(solid.decompose())
    if bodies != 1:
        raise GeneratorError(f"{name}: expected one body, got {bodies}")
    if solid.genus() != genus:
        raise GeneratorError(f"{name}: expected genus {genus}, got {solid.genus()}")


def _finish(
    object_id: str,
    category: str,
    seed: int,
    vertices: FloatArray,
    faces: NDArray[np.int64],
    parts: list[FloatArray],
) -> ObjectModel:
    """Final checks shared by every generated object, then the model (``from_mesh`` checks the
    winding, the volume and watertightness)."""
    name = f"{object_id} ({category} seed {seed})"
    if vertices[:, 2].min() != 0.0:
        raise GeneratorError(f"{name}: the base is at z = {vertices[:, 2].min():.3g}, not 0")
    for i, p in enumerate(parts):
        if len(p) > MAX_HULL_VERTICES:
            raise GeneratorError(f"{name}: hull {i} has {len(p)} > {MAX_HULL_VERTICES} vertices")
    try:
        model = ObjectModel.from_mesh(
            object_id, category, vertices, faces, parts, generated_source(category, seed)
        )
    except MeshError as e:
        raise GeneratorError(f"{name}: {e}") from e
    # Inside the hull of a vertex subset implies inside the mesh's hull, and qhull on ~300 points is
    # ~10x faster than on all of them; the full hull decides only if the subset says no.
    com = model.center_of_mass
    for subset in (vertices[:: max(1, len(vertices) // 300)], vertices):
        hull = ConvexHull(subset)
        if (hull.equations[:, :3] @ com + hull.equations[:, 3]).max() <= 1e-12:
            return model
    raise GeneratorError(f"{name}: the centre of mass lies outside the convex hull")


# ----------------------------------------------------------------------------------------------
# Bottles
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BottleParams:
    """One bottle's shape. Lengths in metres at the nominal height; z measured from the base."""

    seed: int
    height: float
    """Total height (:data:`BOTTLE_HEIGHT_M`)."""
    body_radius: float
    """Radius at the base (0.11–0.22 H)."""
    body_top_radius: float
    """Radius at the top of the straight body (gentle taper for about a third of the bottles)."""
    base_fillet: float
    """Radius of the rounded bottom edge."""
    body_top: float
    """z where the straight body ends and the shoulder begins."""
    waist_depth: float
    """Relative narrowing at the waist's middle (0: no waist; else 0.05–0.15)."""
    waist_center: float
    """z of the waist's narrowest point."""
    waist_half_width: float
    """Half the waist's extent along z."""
    rib_count: int
    """Number of circumferential grooves (0: none)."""
    rib_depth: float
    """Groove depth [m]."""
    rib_span: tuple[float, float]
    """z range holding the grooves."""
    shoulder_style: Literal["superellipse", "s-curve"]
    shoulder_exponent: float
    """Superellipse exponent (1: cone, 2: ellipse, 3: boxy); unused for an S-curve."""
    shoulder_top: float
    """z where the shoulder meets the neck."""
    neck_radius: float
    """Neck radius at the shoulder (0.25–0.6 of the body radius)."""
    neck_top_radius: float
    """Neck radius at its top (a slight taper)."""
    neck_top: float
    """z where the neck meets the cap or lip."""
    top_style: Literal["cap", "lip"]
    top_radius: float
    """Cap radius (1.0–1.25 × neck) or lip bead radius."""
    top_round: float
    """Rounding radius of the top's upper edge."""
    top_bottom_round: float
    """Rounding radius of the top's lower edge (a lip is a rounded bead)."""
    aspect: float
    """Elliptical section: x/y ratio below the shoulder (1: round), blending to round at the neck."""


def sample_bottle_params(seed: int) -> BottleParams:
    """Draws a bottle from the appendix's ranges (fractions of the height H)."""
    seed = _check_seed(seed)
    rng = np.random.default_rng(seed)
    h = BOTTLE_HEIGHT_M
    radius = rng.uniform(0.11, 0.22) * h
    top_radius = radius * (rng.uniform(0.93, 1.06) if rng.random() < 0.35 else 1.0)
    # Section lengths, drawn independently and normalised to sum to H (their means already sum to
    # ≈ 0.97 H, so the normalisation barely moves them).
    lengths = np.array(
        [rng.uniform(0.35, 0.70), rng.uniform(0.06, 0.35), rng.uniform(0.06, 0.30), rng.uniform(0.03, 0.08)]
    )
    body_len, shoulder_len, neck_len, top_len = lengths / lengths.sum() * h
    body_top = float(body_len)
    shoulder_top = body_top + float(shoulder_len)
    neck_top = shoulder_top + float(neck_len)

    waist_depth, waist_center, waist_half = 0.0, 0.5 * body_top, 0.0
    rib_count, rib_depth, rib_span = 0, 0.0, (0.0, 0.0)
    feature = rng.random()
    if feature < 0.25:
        waist_depth = rng.uniform(0.05, 0.15)
        waist_center = rng.uniform(0.35, 0.65) * body_top
        waist_half = rng.uniform(0.15, 0.30) * body_top
    elif feature < 0.40:
        rib_count = int(rng.integers(3, 8))
        rib_depth = rng.uniform(0.02, 0.05) * radius
        rib_span = (rng.uniform(0.15, 0.30) * body_top, rng.uniform(0.70, 0.90) * body_top)

    s_curve = rng.random() < 0.3
    exponent = rng.uniform(1.0, 3.0)
    neck_radius = rng.uniform(0.25, 0.6) * min(radius, top_radius)
    neck_top_radius = neck_radius * rng.uniform(0.9, 1.0)
    if rng.random() < 0.65:
        style: Literal["cap", "lip"] = "cap"
        top_r = neck_top_radius * rng.uniform(1.0, 1.25)
        top_round = rng.uniform(0.1, 0.35) * min(float(top_len), top_r)
        bottom_round = 0.2 * min(float(top_len), top_r - neck_top_radius)
    else:
        style = "lip"
        top_r = neck_top_radius * rng.uniform(1.06, 1.20)
        bead = min(0.45 * float(top_len), top_r - neck_top_radius)
        top_round, bottom_round = bead, bead
    aspect = rng.uniform(1.0, 1.6) if rng.random() < 0.25 else 1.0
    return BottleParams(
        seed=seed,
        height=h,
        body_radius=float(radius),
        body_top_radius=float(top_radius),
        base_fillet=float(rng.uniform(0.03, 0.10) * radius),
        body_top=body_top,
        waist_depth=float(waist_depth),
        waist_center=float(waist_center),
        waist_half_width=float(waist_half),
        rib_count=rib_count,
        rib_depth=float(rib_depth),
        rib_span=(float(rib_span[0]), float(rib_span[1])),
        shoulder_style="s-curve" if s_curve else "superellipse",
        shoulder_exponent=float(exponent),
        shoulder_top=shoulder_top,
        neck_radius=float(neck_radius),
        neck_top_radius=float(neck_top_radius),
        neck_top=neck_top,
        top_style=style,
        top_radius=float(top_r),
        top_round=float(top_round),
        top_bottom_round=float(bottom_round),
        aspect=float(aspect),
    )


def _bottle_body_radius(p: BottleParams, z: FloatArray) -> FloatArray:
    """Radius of the straight body at heights ``z`` (taper, waist, ribs) [m]."""
    r = p.body_radius + (p.body_top_radius - p.body_radius) * z / p.body_top
    if p.waist_depth > 0.0:
        u = np.clip((z - p.waist_center) / p.waist_half_width, -1.0, 1.0)
        r = r * (1.0 - p.waist_depth * 0.5 * (1.0 + np.cos(np.pi * u)))
    if p.rib_count > 0:
        u = np.clip((z[:, None] - _rib_centres(p)[None, :]) / (0.3 * _rib_pitch(p)), -1.0, 1.0)
        r = r - p.rib_depth * (0.5 * (1.0 + np.cos(np.pi * u))).sum(axis=1)
    return np.asarray(r, dtype=np.float64)


def _rib_pitch(p: BottleParams) -> float:
    return (p.rib_span[1] - p.rib_span[0]) / max(p.rib_count, 1)


def _rib_centres(p: BottleParams) -> FloatArray:
    """z of the grooves' deepest points; each groove spans ±0.3 pitch around it."""
    return p.rib_span[0] + _rib_pitch(p) * (np.arange(p.rib_count, dtype=np.float64) + 0.5)


def bottle_profile(p: BottleParams) -> FloatArray:
    """``(n, 2)`` side profile ``(r, z)`` [m] from the base edge to the top edge, z non-decreasing.

    The solid is this polyline revolved about the z axis and closed by flat discs at z = 0 and
    z = H. Curves are sampled finely enough that the polyline is the shape (the mesh uses it as is).
    """
    f = p.base_fillet
    pts: list[tuple[float, float]] = _arc((p.body_radius - f, f), f, -0.5 * np.pi, 0.0, 5)
    # The fillet ends on the vertical through the base radius; the body continues from just above,
    # sampled densely only where it curves (the waist, the grooves).
    z_body = [np.array([p.body_top])]
    if p.waist_depth > 0.0:
        z_body.append(p.waist_center + p.waist_half_width * np.linspace(-1.0, 1.0, 13))
    for c in _rib_centres(p):
        z_body.append(c + 0.3 * _rib_pitch(p) * np.linspace(-1.0, 1.0, 7))
    z = np.unique(np.concatenate(z_body))
    z = z[(z > f) & (z <= p.body_top)]
    pts += list(zip(_bottle_body_radius(p, z), z))
    # Shoulder from (body top radius, body_top) to (neck radius, shoulder_top).
    r0, r1 = p.body_top_radius, p.neck_radius
    dz = p.shoulder_top - p.body_top
    if p.shoulder_style == "s-curve":
        u = np.linspace(0.0, 1.0, 13)[1:]
        pts += list(zip(r1 + (r0 - r1) * 0.5 * (1.0 + np.cos(np.pi * u)), p.body_top + dz * u))
    else:
        # Superellipse |x|^e + |y|^e = 1 by its angle parameter; e = 1 is a cone.
        t = np.linspace(0.0, 0.5 * np.pi, 13)[1:]
        e = 2.0 / p.shoulder_exponent
        pts += list(zip(r1 + (r0 - r1) * np.cos(t) ** e, p.body_top + dz * np.sin(t) ** e))
    pts.append((p.neck_top_radius, p.neck_top))
    # Cap or lip: a short cylinder with rounded lower and upper edges.
    rt, h, rb, ru = p.top_radius, p.height, p.top_bottom_round, p.top_round
    if rb > 0.0:
        pts.append((rt - rb, p.neck_top))
        pts += _arc((rt - rb, p.neck_top + rb), rb, -0.5 * np.pi, 0.0, 6)[1:]
    else:
        pts.append((rt, p.neck_top))
    pts += _arc((rt - ru, h - ru), ru, 0.0, 0.5 * np.pi, 6)
    return _dedupe(pts)


def _bottle_scale(p: BottleParams, z: FloatArray) -> tuple[FloatArray, FloatArray]:
    """xy scale factors at heights ``z`` for an elliptical section: area-preserving
    ``(sqrt(aspect), 1/sqrt(aspect))`` up to the shoulder, blending smoothly to round at the neck."""
    u = np.clip((z - p.body_top) / (p.shoulder_top - p.body_top), 0.0, 1.0)
    weight = 1.0 - u * u * (3.0 - 2.0 * u)
    sx = np.sqrt(p.aspect) ** weight
    return sx, 1.0 / sx


def _bottle_hulls(p: BottleParams, profile: FloatArray, tol: float = 0.025) -> list[FloatArray]:
    """Merged frustums along the profile: consecutive profile segments are grouped while the
    covering frustum over-fills the group by at most ``tol`` of its volume (plus 0.1 % of the whole);
    each group becomes the hull of two circumscribing 32-gons, scaled by the section's largest x and
    y factors over the group (so an elliptical section stays covered)."""
    r, z = profile[:, 0], profile[:, 1]
    seg = _frustum_volume(r[:-1], r[1:], np.diff(z))
    prefix = np.concatenate([[0.0], np.cumsum(seg)])
    small = 1e-3 * prefix[-1]
    scale_x, scale_y = _bottle_scale(p, z)  # sx falls and sy rises with z
    hulls: list[FloatArray] = []
    s, n = 0, len(z)
    while s < n - 1:
        best: tuple[int, float, float, float, float] | None = None
        for e in range(s + 1, n):
            if z[e] - z[s] <= 1e-9:
                continue  # a ledge (cap step) has no height: it joins the next group
            a, b = _cover_line(z[s : e + 1], r[s : e + 1])
            env_x, env_y = float(scale_x[s]), float(scale_y[e])
            cover = float(_frustum_volume(a, b, z[e] - z[s])) * env_x * env_y
            exact = prefix[e] - prefix[s]
            if best is not None and cover - exact > tol * exact + small:
                break
            best = (e, a, b, env_x, env_y)
        if best is None:
            break  # only zero-height segments remain
        e, a, b, env_x, env_y = best
        hulls.append(
            np.concatenate(
                [
                    _ring(a, float(z[s]), HULL_RING_VERTICES, env_x, env_y),
                    _ring(b, float(z[e]), HULL_RING_VERTICES, env_x, env_y),
                ]
            )
        )
        s = e
    return hulls


def build_bottle(p: BottleParams, object_id: str | None = None) -> ObjectModel:
    """The bottle of parameters ``p`` as a validated model with its convex parts."""
    object_id = object_id or f"bottle-seed-{p.seed}"
    profile = bottle_profile(p)
    polygon = np.concatenate([[[0.0, 0.0]], profile, [[0.0, p.height]]])
    solid = m3d.Manifold.revolve(m3d.CrossSection([polygon]), BOTTLE_SEGMENTS)
    _check_solid(solid, 0, f"{object_id} (bottle seed {p.seed})")
    vertices, faces = _mesh_from_manifold(solid)
    hulls = _bottle_hulls(p, profile)
    if p.aspect != 1.0:
        sx, sy = _bottle_scale(p, vertices[:, 2])
        vertices[:, 0] *= sx
        vertices[:, 1] *= sy
    return _finish(object_id, "bottle", p.seed, vertices, faces, hulls)


def generate_bottle(seed: int, object_id: str | None = None) -> ObjectModel:
    """The bottle of ``seed`` (a non-negative integer), at :data:`BOTTLE_HEIGHT_M`."""
    return build_bottle(sample_bottle_params(seed), object_id)


# ----------------------------------------------------------------------------------------------
# Mugs
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MugParams:
    """One mug's shape. Lengths in metres at the nominal height; z from the base; handle offsets
    ``d`` are measured horizontally from the outer wall (d > 0 outside), in the xz plane on +x."""

    seed: int
    height: float
    """Total height (:data:`MUG_HEIGHT_M`)."""
    radius: float
    """Outer radius at the base (0.32–0.55 H)."""
    taper: float
    """Top over bottom outer radius of the straight part (0.90–1.25)."""
    bulge: float
    """Barrel bulge: extra outer radius at mid height [m] (0 for a plain taper)."""
    wall: float
    """Wall thickness, normal to the wall [m]."""
    bottom: float
    """Bottom thickness [m] (0.05–0.11 H)."""
    foot_fillet: float
    """Rounding radius of the outer bottom edge."""
    rim_fillet: float
    """Rounding radius of the outer rim edge."""
    handle_top: float
    """z of the upper attachment (0.70–0.88 H)."""
    handle_bottom: float
    """z of the lower attachment (0.12–0.38 H)."""
    handle_reach_top: float
    """Centre-line distance beyond the wall of the handle's upper corner (0.22–0.45 H)."""
    handle_reach_bottom: float
    """Same at the lower corner (0.75–1.1 × the upper: the handle leans)."""
    handle_corner_radius: float
    """Bend radius of the two corners: small for a D, as round as fits for a C."""
    handle_roundness: float
    """0 (D) … 1 (C): where the corner radius lies between its smallest and largest value."""
    tube_radius: float
    """Handle tube radius in the handle plane (0.035–0.06 H)."""
    tube_aspect: float
    """Tube width across the handle plane over its thickness (1.0–1.4: a flattened handle)."""


def sample_mug_params(seed: int) -> MugParams:
    """Draws a mug from the appendix's ranges (fractions of the height H).

    The wall is drawn in [2.5 mm / 0.06 m, 0.065] × H rather than the appendix's [0.03, 0.065] so
    that every mug, rescaled anywhere in 0.06–0.12 m, keeps a 2.5–7.8 mm wall.
    """
    seed = _check_seed(seed)
    rng = np.random.default_rng(seed)
    h = MUG_HEIGHT_M
    radius = rng.uniform(0.32, 0.55) * h
    taper = rng.uniform(0.90, 1.25)
    bulge = rng.uniform(0.03, 0.08) * radius if rng.random() < 0.3 else 0.0
    wall = rng.uniform(MIN_MUG_WALL_M / SMALLEST_MUG_HEIGHT_M, 0.065) * h
    top = rng.uniform(0.70, 0.88) * h
    low = rng.uniform(0.12, 0.38) * h
    reach_top = rng.uniform(0.22, 0.45) * h
    reach_bottom = reach_top * rng.uniform(0.75, 1.1)
    tube = rng.uniform(0.035, 0.06) * h
    roundness = rng.random()
    # Corner radius: at least 1.6 tube radii (the tube cannot fold onto itself), at most what the
    # two corners' tangent lengths leave of the straight sides.
    g1, g2 = _corner_turns(reach_top, reach_bottom, top, low)
    side = math.hypot(reach_top - reach_bottom, top - low)
    rho_max = 0.98 * min(reach_top / g1, reach_bottom / g2, side / (g1 + g2))
    rho_min = 1.6 * tube
    if rho_max < rho_min:  # cannot happen within the ranges above; guards their future edits
        raise GeneratorError(f"mug seed {seed}: no handle corner radius fits the drawn handle")
    return MugParams(
        seed=seed,
        height=h,
        radius=float(radius),
        taper=float(taper),
        bulge=float(bulge),
        wall=float(wall),
        bottom=float(rng.uniform(0.05, 0.11) * h),
        foot_fillet=float(rng.uniform(0.3, 0.8) * wall),
        rim_fillet=float(rng.uniform(0.2, 0.45) * wall),
        handle_top=float(top),
        handle_bottom=float(low),
        handle_reach_top=float(reach_top),
        handle_reach_bottom=float(reach_bottom),
        handle_corner_radius=float(rho_min + roundness * (rho_max - rho_min)),
        handle_roundness=float(roundness),
        tube_radius=float(tube),
        tube_aspect=float(rng.uniform(1.0, 1.4)),
    )


def _corner_turns(reach_top: float, reach_bottom: float, top: float, low: float) -> tuple[float, float]:
    """``tan(turn / 2)`` at the handle's upper and lower corners (a fillet of radius ρ needs
    ``ρ tan(turn / 2)`` of both adjacent sides)."""
    side = math.atan2(low - top, reach_bottom - reach_top)  # direction of the outer side
    turn_top = abs(side)  # from +d (outwards along the top straight) to the side
    turn_bottom = math.pi - turn_top  # from the side to -d (back to the wall)
    return math.tan(0.5 * turn_top), math.tan(0.5 * turn_bottom)


def _mug_outer_radius(p: MugParams, z: FloatArray) -> FloatArray:
    """Outer radius of the unrounded wall at heights ``z`` [m]."""
    lin = p.radius * (1.0 + (p.taper - 1.0) * z / p.height)
    return np.asarray(lin + p.bulge * np.sin(np.pi * z / p.height), dtype=np.float64)


def _mug_outer_slope(p: MugParams, z: FloatArray) -> FloatArray:
    """d r_outer / d z at heights ``z``."""
    slope = p.radius * (p.taper - 1.0) / p.height
    return np.asarray(slope + p.bulge * np.pi / p.height * np.cos(np.pi * z / p.height), dtype=np.float64)


def _mug_inner_radius(p: MugParams, z: FloatArray) -> FloatArray:
    """Cavity radius at heights ``z``: the outer wall offset inwards by the wall's normal thickness."""
    return _mug_outer_radius(p, z) - p.wall * np.sqrt(1.0 + _mug_outer_slope(p, z) ** 2)


def _mug_wall_z(p: MugParams) -> FloatArray:
    """Heights at which the wall is sampled, bottom of the cavity to the rim."""
    return np.linspace(p.bottom, p.height, 13 if p.bulge > 0.0 else 2)


def _mug_outer_profile(p: MugParams) -> FloatArray:
    """``(n, 2)`` outer side profile ``(r, z)`` from the foot edge up to the rim, rounded at both."""
    f, g, h = p.foot_fillet, p.rim_fillet, p.height
    z = np.linspace(0.0, h, 17 if p.bulge > 0.0 else 2)
    z = z[(z > f) & (z < h - g)]
    r_foot = float(_mug_outer_radius(p, np.array([f]))[0])
    r_rim = float(_mug_outer_radius(p, np.array([h - g]))[0])
    pts = _arc((r_foot - f, f), f, -0.5 * np.pi, 0.0, 6)
    pts += list(zip(_mug_outer_radius(p, z), z))
    pts += _arc((r_rim - g, h - g), g, 0.0, 0.5 * np.pi, 6)
    return _dedupe(pts)


def _handle_path(p: MugParams, d_top: float, d_bottom: float) -> tuple[FloatArray, FloatArray, float]:
    """Centre line of the handle in the handle plane, from ``(d_top, handle_top)`` out along the
    upper straight, round the two filleted corners and back along the lower straight to
    ``(d_bottom, handle_bottom)``.

    Returns ``(points (M, 3) [m], unit tangents (M, 3), smallest bend radius [m])`` in the mug frame
    (y = 0): ``x = r_outer(z) + d``. Straights are sampled every ≤ 1.5 tube radii, arcs every ≤ 9°.
    """
    rho = p.handle_corner_radius
    corners = np.array(
        [
            [d_top, p.handle_top],
            [p.handle_reach_top, p.handle_top],
            [p.handle_reach_bottom, p.handle_bottom],
            [d_bottom, p.handle_bottom],
        ]
    )
    dirs = np.diff(corners, axis=0)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pieces: list[FloatArray] = [corners[:1]]
    tangents: list[FloatArray] = [dirs[:1]]
    start = corners[0]
    for k in (1, 2):
        a, b = dirs[k - 1], dirs[k]
        turn = math.acos(float(np.clip(a @ b, -1.0, 1.0)))
        t_len = rho * math.tan(0.5 * turn)
        t_in, t_out = corners[k] - a * t_len, corners[k] + b * t_len
        n_line = max(1, math.ceil(np.linalg.norm(t_in - start) / (1.5 * p.tube_radius)))
        u = np.linspace(0.0, 1.0, n_line + 1)[1:, None]
        pieces.append(start + u * (t_in - start))
        tangents.append(np.repeat(a[None], n_line, axis=0))
        # Both corners turn clockwise in the (d, z) plane: the centre lies to the right of a.
        centre = t_in + rho * np.array([a[1], -a[0]])
        phi0 = math.atan2(t_in[1] - centre[1], t_in[0] - centre[0])
        phi = phi0 - np.linspace(0.0, turn, max(2, math.ceil(math.degrees(turn) / 9.0)) + 1)[1:]
        pieces.append(centre + rho * np.column_stack([np.cos(phi), np.sin(phi)]))
        tangents.append(np.column_stack([np.sin(phi), -np.cos(phi)]))
        start = t_out
    n_line = max(1, math.ceil(np.linalg.norm(corners[3] - start) / (1.5 * p.tube_radius)))
    u = np.linspace(0.0, 1.0, n_line + 1)[1:, None]
    pieces.append(start + u * (corners[3] - start))
    tangents.append(np.repeat(dirs[2][None], n_line, axis=0))
    dz = np.concatenate(pieces)
    tz = np.concatenate(tangents)
    # Into the mug frame: the wall's own slope bends the path slightly.
    r_out = _mug_outer_radius(p, dz[:, 1])
    points = np.column_stack([r_out + dz[:, 0], np.zeros(len(dz)), dz[:, 1]])
    tx = tz[:, 0] + _mug_outer_slope(p, dz[:, 1]) * tz[:, 1]
    tangent = np.column_stack([tx, np.zeros(len(dz)), tz[:, 1]])
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # Discrete bend radius: segment length over turning angle, the tube must stay thinner.
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    turn_angle = np.arccos(np.clip(np.einsum("ij,ij->i", tangent[:-1], tangent[1:]), -1.0, 1.0))
    bend = np.where(turn_angle > 1e-9, step / np.maximum(turn_angle, 1e-12), np.inf)
    return points, tangent, float(bend.min())


def _tube_rings(p: MugParams, points: FloatArray, tangent: FloatArray, inflate: float = 0.0) -> FloatArray:
    """``(M, TUBE_SEGMENTS, 3)`` cross-section rings of the handle tube, perpendicular to the path;
    ``inflate`` [m] widens each ring (hulls); rings circumscribe the ellipse when inflated."""
    normal = np.column_stack([-tangent[:, 2], np.zeros(len(points)), tangent[:, 0]])
    phi = 2.0 * np.pi * np.arange(TUBE_SEGMENTS) / TUBE_SEGMENTS
    grow = 1.0 / math.cos(math.pi / TUBE_SEGMENTS) if inflate > 0.0 else 1.0
    a = (p.tube_radius + inflate) * grow
    b = (p.tube_radius * p.tube_aspect + inflate) * grow
    ring = a * np.cos(phi)[None, :, None] * normal[:, None, :]
    ring[:, :, 1] += b * np.sin(phi)[None, :]
    return np.asarray(points[:, None, :] + ring, dtype=np.float64)


def _tube_manifold(p: MugParams, points: FloatArray, tangent: FloatArray) -> m3d.Manifold:
    """The handle tube as a closed, outward-wound mesh (rings along the path, fan-capped ends)."""
    rings = _tube_rings(p, points, tangent)
    m, t = len(points), TUBE_SEGMENTS
    vertices = np.concatenate([rings.reshape(-1, 3), points[:1], points[-1:]])
    j = np.arange(t)
    jn = (j + 1) % t
    i = np.arange(m - 1)[:, None]
    a, b = i * t + j, (i + 1) * t + j
    c, d = (i + 1) * t + jn, i * t + jn
    side = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    first, last = m * t, m * t + 1
    start = np.column_stack([np.full(t, first), j, jn])
    end = np.column_stack([np.full(t, last), (m - 1) * t + jn, (m - 1) * t + j])
    faces = np.concatenate([side, start, end]).astype(np.uint64)
    return m3d.Manifold(m3d.Mesh64(vert_properties=vertices, tri_verts=faces))


def _mug_wall_hulls(p: MugParams, outer: FloatArray, tol: float = 0.1) -> list[FloatArray]:
    """Bottom disc plus ring sectors of the wall, in bands along z (one band unless the wall bulges).

    A sector's outer side is the outer profile's own points (exact, the outer wall being convex in
    section); its inner side is the greatest line below the cavity profile, so a band grows while
    that line over-fills the cavity by at most ``tol`` of the band's wall area in the (r, z)
    section. Sector corners sit on the mesh's own vertex angles, 2 mesh segments per sector.
    """
    r_o, z_o = outer[:, 0], outer[:, 1]
    z_w = _mug_wall_z(p)
    r_i = _mug_inner_radius(p, z_w)

    def outer_points(z0: float, z1: float) -> FloatArray:
        inside = (z_o > z0) & (z_o < z1)
        zz = np.concatenate([[z0], z_o[inside], [z1]])
        return np.column_stack([np.interp(zz, z_o, r_o), zz])

    # Bottom disc: a covering frustum over [0, bottom], where the cavity begins.
    foot = outer_points(0.0, p.bottom)
    a, b = _cover_line(foot[:, 1], foot[:, 0])
    hulls = [np.concatenate([_ring(a, 0.0, HULL_RING_VERTICES), _ring(b, p.bottom, HULL_RING_VERTICES)])]

    bands: list[FloatArray] = []  # per band: (levels, 2) section points (r, z) of a sector's hull
    s = 0
    while s < len(z_w) - 1:
        best = None
        for e in range(s + 1, len(z_w)):
            i0, i1 = (-v for v in _cover_line(z_w[s : e + 1], -r_i[s : e + 1]))
            zz = np.linspace(z_w[s], z_w[e], 33)
            ri = np.interp(zz, z_w, r_i)
            over = np.trapezoid(ri - np.interp(zz, [zz[0], zz[-1]], [i0, i1]), zz)
            if best is not None and over > tol * np.trapezoid(np.interp(zz, z_o, r_o) - ri, zz):
                break
            best = (e, i0, i1)
        assert best is not None
        e, i0, i1 = best
        band = outer_points(float(z_w[s]), float(z_w[e]))
        # Inner corners at the band's ends: (radius, z); the 64-vertex budget allows 19 outer levels.
        keep = np.unique(np.linspace(0, len(band) - 1, min(len(band), 19)).round().astype(int))
        bands.append(np.concatenate([band[keep], [[i0, z_w[s]], [i1, z_w[e]]]]))
        s = e
    per = MUG_SEGMENTS // MUG_WALL_SECTORS
    for levels in bands:
        for k in range(MUG_WALL_SECTORS):
            t = 2.0 * np.pi * (k * per + np.arange(per + 1)) / MUG_SEGMENTS
            x = levels[:, :1] * np.cos(t)[None, :]
            y = levels[:, :1] * np.sin(t)[None, :]
            z = np.broadcast_to(levels[:, 1:], x.shape)
            hulls.append(np.stack([x, y, z], axis=-1).reshape(-1, 3))
    return hulls


def _handle_hulls(p: MugParams, tol: float = 0.12) -> list[FloatArray]:
    """Handle segments between the two mid-wall crossings: the path is cut where its chord departs
    from the centre line by more than ``tol`` tube radii; each piece is the hull of its two end rings,
    widened by that departure (times 1.7, for the outside of the bend)."""
    z = np.array([p.handle_top, p.handle_bottom])
    mid = -0.5 * (_mug_outer_radius(p, z) - _mug_inner_radius(p, z))
    points, tangent, _ = _handle_path(p, float(mid[0]), float(mid[1]))
    hulls: list[FloatArray] = []
    s, n = 0, len(points)
    while s < n - 1:
        e, dev = s + 1, 0.0
        while e + 1 < n:
            chord = points[e + 1] - points[s]
            rel = points[s + 1 : e + 1] - points[s]
            along = rel @ chord / (chord @ chord)
            d = float(np.linalg.norm(rel - along[:, None] * chord, axis=1).max())
            if d > tol * p.tube_radius:
                break
            e, dev = e + 1, d
        rings = _tube_rings(p, points[[s, e]], tangent[[s, e]], inflate=1.7 * dev + 1e-6)
        hulls.append(rings.reshape(-1, 3))
        s = e
    return hulls


def build_mug(p: MugParams, object_id: str | None = None) -> ObjectModel:
    """The mug of parameters ``p`` as a validated model with its convex parts."""
    object_id = object_id or f"mug-seed-{p.seed}"
    name = f"{object_id} (mug seed {p.seed})"
    h = p.height
    outer = _mug_outer_profile(p)
    body = m3d.Manifold.revolve(
        m3d.CrossSection([np.concatenate([[[0.0, 0.0]], outer, [[0.0, h]]])]), MUG_SEGMENTS
    )
    # The cavity continues its wall line past the rim so the cut leaves a clean flat rim.
    z_w = _mug_wall_z(p)
    r_w = _mug_inner_radius(p, z_w)
    over = 0.05 * h
    r_above = float(r_w[-1] + (r_w[-1] - r_w[-2]) / (z_w[-1] - z_w[-2]) * over)
    cavity_profile = np.concatenate(
        [[[0.0, p.bottom]], np.column_stack([r_w, z_w]), [[r_above, h + over], [0.0, h + over]]]
    )
    cavity = m3d.Manifold.revolve(m3d.CrossSection([cavity_profile]), MUG_SEGMENTS)
    # Handle ends reach a tube radius (and 2 % of H) past the inner wall, so the cavity cut trims
    # them flush: the tube is fused through the whole wall and nothing of it is left inside.
    z_end = np.array([p.handle_top, p.handle_bottom])
    d_end = _mug_inner_radius(p, z_end) - _mug_outer_radius(p, z_end)
    d_end -= p.tube_radius * p.tube_aspect + 0.02 * h
    points, tangent, bend = _handle_path(p, float(d_end[0]), float(d_end[1]))
    if bend < 1.1 * p.tube_radius:
        raise GeneratorError(f"{name}: the handle bends tighter ({bend:.4f} m) than its tube is thick")
    handle = _tube_manifold(p, points, tangent)
    _check_solid(handle, 0, f"{name} (handle tube)")
    solid = (body + handle) - cavity
    _check_solid(solid, 1, name)
    vertices, faces = _mesh_from_manifold(solid)
    hulls = _mug_wall_hulls(p, outer) + _handle_hulls(p)
    return _finish(object_id, "mug", p.seed, vertices, faces, hulls)


def generate_mug(seed: int, object_id: str | None = None) -> ObjectModel:
    """The mug of ``seed`` (a non-negative integer), at :data:`MUG_HEIGHT_M`."""
    return build_mug(sample_mug_params(seed), object_id)


# ----------------------------------------------------------------------------------------------
# Registry
# ----------------------------------------------------------------------------------------------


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
