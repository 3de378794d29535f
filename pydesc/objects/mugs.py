"""Procedural, seeded mugs with exact convex decompositions (DESIGN.md §1 and appendix).

A mug is a hollow tapered or barrel cup (open top, closed bottom) with one handle, a tube swept
along a rounded C- to D-shaped path; the cavity is subtracted after the handle union so nothing
pokes into it, leaving one body of genus 1. It is drawn from ``numpy.random.default_rng(seed)`` into
a :class:`MugParams` (:func:`sample_mug_params`), built at :data:`MUG_HEIGHT_M` with manifold3d
(:func:`build_mug`), and its collision shape is the bottom disc, ring sectors of the wall and
segments of the handle (≈ 30 hulls) that leave the cavity empty. :func:`generate_mug` does both;
the registry and the frame conventions are in :mod:`pydesc.objects.generator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d as m3d
import numpy as np

from pydesc.objects.model import ObjectModel
from pydesc.objects.solids import (
    HULL_RING_VERTICES,
    FloatArray,
    GeneratorError,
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
    "MIN_MUG_WALL_M",
    "MUG_HEIGHT_M",
    "MUG_SEGMENTS",
    "MUG_WALL_SECTORS",
    "SMALLEST_MUG_HEIGHT_M",
    "TUBE_SEGMENTS",
    "MugParams",
    "build_mug",
    "generate_mug",
    "sample_mug_params",
]

MUG_HEIGHT_M = 0.09
"""Nominal mug height [m], the middle of the mug rescale range 0.06–0.12 m."""

MIN_MUG_WALL_M = 0.0025
"""Thinnest mug wall at the smallest rescaled height (DESIGN.md §1: walls 2.5–8 mm)."""
SMALLEST_MUG_HEIGHT_M = 0.06
"""Lower end of the mug rescale range; the wall fraction is floored so that a mug rescaled to this
height keeps a ≥ 2.5 mm wall. The upper end of the wall range (0.065 H) gives 7.8 mm at 0.12 m."""

MUG_SEGMENTS = 48
"""Segments around a mug (a multiple of :data:`MUG_WALL_SECTORS`)."""
MUG_WALL_SECTORS = 24
"""Convex ring sectors of the mug wall; each spans 2 mesh segments, so the hull's inner chord
over-fills the cavity by ≈ 3 % of the wall volume (16 sectors would be ≈ 10 %)."""
TUBE_SEGMENTS = 16
"""Segments around the handle tube (mesh and hull rings)."""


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
