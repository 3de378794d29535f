"""Procedural, seeded bottles with exact convex decompositions (DESIGN.md §1 and appendix).

A bottle is a solid of revolution of a randomized profile — base fillet, straight body (optionally
tapered, with a waist or ribs), shoulder (superellipse of exponent 1–3, or an S-curve), neck, and a
cap or a lip — optionally squeezed to an elliptical section below the shoulder. It is drawn from
``numpy.random.default_rng(seed)`` into a :class:`BottleParams` (:func:`sample_bottle_params`),
built at :data:`BOTTLE_HEIGHT_M` with manifold3d (:func:`build_bottle`), and its collision shape is
merged frustums along the profile (≈ 10 hulls). :func:`generate_bottle` does both; the registry and
the frame conventions are in :mod:`pydesc.objects.generator`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import manifold3d as m3d
import numpy as np

from pydesc.objects.model import ObjectModel
from pydesc.objects.solids import (
    HULL_RING_VERTICES,
    FloatArray,
    _arc,
    _check_seed,
    _check_solid,
    _cover_line,
    _dedupe,
    _finish,
    _mesh_from_manifold,
    _ring,
)

__all__ = [
    "BOTTLE_HEIGHT_M",
    "BOTTLE_SEGMENTS",
    "BottleParams",
    "bottle_profile",
    "build_bottle",
    "generate_bottle",
    "sample_bottle_params",
]

BOTTLE_HEIGHT_M = 0.15
"""Nominal bottle height [m], the middle of the bottle rescale range 0.10–0.20 m."""

BOTTLE_SEGMENTS = 48
"""Segments around a bottle: the polygon departs from the circle by 0.2 % of the radius."""


def _frustum_volume(a: float | FloatArray, b: float | FloatArray, h: float | FloatArray) -> FloatArray:
    """Volume [m³] of circular frustums of end radii ``a``, ``b`` and height ``h``."""
    return np.asarray(np.pi * h * (a * a + a * b + b * b) / 3.0, dtype=np.float64)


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
