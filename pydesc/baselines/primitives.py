"""Shape primitives on a sensed cloud, in NumPy: k-means segmentation and a RANSAC cylinder fit.

Used by the shape-primitives baseline (:mod:`pydesc.baselines.shape_primitives`, DESIGN.md §7),
which follows the paper: segment the cloud with k-means, keep the most isolated cluster, fit a
cylinder to it with a 1 cm inlier band.

**Cylinder fit** (:func:`fit_cylinder`). A hypothesis needs two surface points with normals: both
normals are perpendicular to the axis, so ``axis = n1 × n2``; in the plane normal to the axis the
two normal lines meet at the axis, and their lengths to it give the radius. Hypotheses are scored
with the MSAC/MLESAC truncated quadratic loss ``Σ min(d², τ²)`` (``d`` = distance of a point to the
cylinder surface, ``τ`` = the inlier band): unlike plain RANSAC inlier counting it prefers the
hypothesis that fits its inliers tightest. A point whose normal is more than 30° off the
hypothesis' radial direction scores as an outlier: without this, on small bottles (radius 2 cm
against a 1 cm band) a wide cylinder slanted across the body won on 2 of 12 test scenes.
The best one is refined on its inliers: axis = the direction most perpendicular to their normals
(smallest eigenvector of ``Σ n nᵀ``), then an algebraic circle fit (Kåsa) of the inliers
projected along the axis; refinement repeats while the inlier set changes. The length and centre
come from the extent along the axis of every point near the cylinder (the neck of a bottle,
thinner than its body, still counts for the length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CylinderFit", "fewer_points_end", "fit_cylinder", "kmeans", "most_isolated_cluster"]


@dataclass(frozen=True)
class CylinderFit:
    """A cylinder fitted to a cloud (world frame, metres)."""

    axis: NDArray[np.float64]
    """``(3,)`` unit axis direction (sign arbitrary unless oriented by the caller)."""
    centre: NDArray[np.float64]
    """``(3,)`` point on the axis halfway along the extent of the points near the cylinder."""
    radius: float
    length: float
    """Extent along the axis of the points within ``radius + inlier band`` of the axis."""
    inliers: int
    """Points within the inlier band of the surface."""
    cost: float
    """Mean truncated loss per point (m²): lower is a better fit."""


def _points_array(a: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"invalid argument `{name}`: expected shape (N, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"invalid argument `{name}`: contains NaN or inf")
    return arr


# ---------------------------------------------------------------------- k-means
def kmeans(
    points: ArrayLike, k: int, rng: np.random.Generator, iterations: int = 50
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Lloyd's k-means with k-means++ seeding: ``(N,)`` labels and ``(k', 3)`` centroids, where
    ``k' = min(k, N)``. An emptied cluster is re-seeded at the point farthest from its centroid."""
    P = _points_array(points, "points")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise ValueError(f"invalid argument `k`: expected a positive integer, got {k!r}")
    if len(P) == 0:
        raise ValueError("invalid argument `points`: the cloud is empty")
    k = min(int(k), len(P))
    centroids = _kmeans_pp(P, k, rng)
    labels = np.full(len(P), -1, np.int64)
    for _ in range(iterations):
        d2 = ((P[:, None, :] - centroids[None]) ** 2).sum(axis=2)
        new = np.argmin(d2, axis=1)
        for c in range(k):
            if not (new == c).any():  # re-seed where the fit is worst, so k clusters survive
                far = int(np.argmax(d2[np.arange(len(P)), new]))
                new[far] = c
        if np.array_equal(new, labels):  # converged
            break
        labels = new
        centroids = np.stack([P[labels == c].mean(axis=0) for c in range(k)])
    return labels, centroids


def _kmeans_pp(P: NDArray[np.float64], k: int, rng: np.random.Generator) -> NDArray[np.float64]:
    centres = [P[int(rng.integers(len(P)))]]
    d2 = ((P - centres[0]) ** 2).sum(axis=1)
    for _ in range(1, k):
        total = d2.sum()
        i = int(rng.integers(len(P))) if total <= 0 else int(rng.choice(len(P), p=d2 / total))
        centres.append(P[i])
        d2 = np.minimum(d2, ((P - P[i]) ** 2).sum(axis=1))
    return np.stack(centres)


def most_isolated_cluster(centroids: ArrayLike) -> int:
    """Index of the centroid farthest from its nearest neighbour (0 for a single centroid)."""
    C = _points_array(centroids, "centroids")
    if len(C) == 0:
        raise ValueError("invalid argument `centroids`: no centroid")
    if len(C) == 1:
        return 0
    d = np.linalg.norm(C[:, None] - C[None], axis=2)
    np.fill_diagonal(d, np.inf)
    return int(np.argmax(d.min(axis=1)))


# ---------------------------------------------------------------------- cylinder
def _surface_distance(
    P: NDArray[np.float64],
    axes: NDArray[np.float64],
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    N: NDArray[np.float64] | None = None,
    max_normal_deg: float = 30.0,
) -> NDArray[np.float64]:
    """``(H, N)`` distance of each point to each hypothesis' cylinder surface (infinite cylinders).
    With normals ``N``, a point whose normal is more than ``max_normal_deg`` off the radial
    direction gets distance inf: a flat cap or another object's face lying across the surface is
    not evidence for it (as PCL's normal-weighted cylinder model)."""
    rel = P[None] - centres[:, None]  # (H, N, 3)
    along = np.einsum("hnj,hj->hn", rel, axes)
    radial_vec = rel - along[..., None] * axes[:, None]
    radial = np.linalg.norm(radial_vec, axis=2)
    d = np.abs(radial - radii[:, None])
    if N is not None:
        cos = np.abs(np.einsum("hnj,nj->hn", radial_vec, N)) / np.maximum(radial, 1e-12)
        d = np.where(cos >= np.cos(np.radians(max_normal_deg)), d, np.inf)
    return d


def _hypotheses(
    P: NDArray[np.float64],
    N: NDArray[np.float64],
    rng: np.random.Generator,
    count: int,
    radius_range: tuple[float, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Up to ``count`` (axis, axis point, radius) hypotheses from random point pairs with normals."""
    i = rng.integers(len(P), size=count)
    j = rng.integers(len(P), size=count)
    axes = np.cross(N[i], N[j])
    norm = np.linalg.norm(axes, axis=1)
    # Nearly parallel normals (same side of the cylinder, or a flat patch) give no usable axis.
    ok = norm > np.sin(np.radians(10.0))
    i, j, axes = i[ok], j[ok], axes[ok] / norm[ok, None]
    # In the plane normal to the axis, solve p_i + s·n_i = p_j + t·n_j (the two normal lines meet).
    ni, nj, d = N[i], N[j], P[j] - P[i]
    a11, a12, a22 = (ni * ni).sum(1), -(ni * nj).sum(1), (nj * nj).sum(1)
    b1, b2 = (ni * d).sum(1), -(nj * d).sum(1)
    det = a11 * a22 - a12 * a12
    s = (a22 * b1 - a12 * b2) / det
    t = (a11 * b2 - a12 * b1) / det
    centres = P[i] + s[:, None] * ni
    radii = 0.5 * (np.abs(s) + np.abs(t))
    lo, hi = radius_range
    keep = (radii >= lo) & (radii <= hi) & np.isfinite(radii)
    return axes[keep], centres[keep], radii[keep]


def _circle_fit(xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Kåsa algebraic circle fit: centre ``(2,)`` and radius of points ``(n, 2)``."""
    A = np.column_stack([xy, np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = 0.5 * sol[:2]
    return centre, float(np.sqrt(max(sol[2] + centre @ centre, 0.0)))


def _plane_basis(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(3, 2)`` orthonormal basis of the plane normal to ``axis``."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(axis, u)])


def _refine(
    P: NDArray[np.float64], N: NDArray[np.float64], axis: NDArray[np.float64], centre: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Least-squares axis, axis point and radius from inlier points ``P`` and normals ``N``."""
    M = N.T @ N
    _, vectors = np.linalg.eigh(M)
    new_axis = vectors[:, 0] * (1.0 if vectors[:, 0] @ axis >= 0 else -1.0)
    basis = _plane_basis(new_axis)
    xy = (P - centre) @ basis
    c2, radius = _circle_fit(xy)
    return new_axis, centre + basis @ c2, radius


def fit_cylinder(
    points: ArrayLike,
    normals: ArrayLike,
    rng: np.random.Generator,
    *,
    inlier_band_m: float = 0.01,
    hypotheses: int = 400,
    radius_range_m: tuple[float, float] = (0.005, 0.12),
    refinements: int = 5,
    score_points: int = 1500,
) -> CylinderFit:
    """RANSAC/MLESAC cylinder fit of ``points`` ``(N, 3)`` with unit ``normals`` ``(N, 3)`` (see the
    module docstring); ``inlier_band_m``: the truncation ``τ`` and inlier threshold. Deterministic
    for a given ``rng`` state. ``ValueError`` when the cloud is too small or no hypothesis fits."""
    P = _points_array(points, "points")
    N = _points_array(normals, "normals")
    if len(N) != len(P):
        raise ValueError(f"invalid argument `normals`: {len(N)} normals for {len(P)} points")
    if len(P) < 10:
        raise ValueError(f"invalid argument `points`: {len(P)} points, need at least 10 for a cylinder fit")
    if not inlier_band_m > 0:
        raise ValueError(f"invalid argument `inlier_band_m`: expected > 0, got {inlier_band_m!r}")
    tau2 = inlier_band_m**2
    axes, centres, radii = _hypotheses(P, N, rng, hypotheses, radius_range_m)
    if len(axes) == 0:
        raise ValueError("fit_cylinder: no valid hypothesis (normals all parallel, or radius out of range)")
    # Scoring dominates the cost; a random subset ranks hypotheses as well as the whole cloud.
    subset = rng.permutation(len(P))[:score_points] if len(P) > score_points else np.arange(len(P))
    Ps, Ns = P[subset], N[subset]
    best, best_cost = 0, np.inf
    for start in range(0, len(axes), 32):  # chunks bound the (H, N, 3) temporary
        stop = start + 32
        d = _surface_distance(Ps, axes[start:stop], centres[start:stop], radii[start:stop], Ns)
        cost = np.minimum(d**2, tau2).sum(axis=1)
        k = int(np.argmin(cost))
        if cost[k] < best_cost:
            best, best_cost = start + k, float(cost[k])
    axis, centre, radius = axes[best], centres[best], float(radii[best])
    inliers = _surface_distance(P, axis[None], centre[None], np.array([radius]), N)[0] < inlier_band_m
    for _ in range(refinements):
        if inliers.sum() < 6:
            break
        axis, centre, radius = _refine(P[inliers], N[inliers], axis, centre)
        d = _surface_distance(P, axis[None], centre[None], np.array([radius]), N)[0]
        new = d < inlier_band_m
        if np.array_equal(new, inliers):
            break
        inliers = new
    d = _surface_distance(P, axis[None], centre[None], np.array([radius]), N)[0]
    return _with_extent(P, axis, centre, radius, inlier_band_m, d, tau2)


def _with_extent(
    P: NDArray[np.float64],
    axis: NDArray[np.float64],
    centre: NDArray[np.float64],
    radius: float,
    band: float,
    d: NDArray[np.float64],
    tau2: float,
) -> CylinderFit:
    rel = P - centre
    along = rel @ axis
    radial = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    near = radial <= radius + band
    lo, hi = (along[near].min(), along[near].max()) if near.any() else (0.0, 0.0)
    return CylinderFit(
        axis=axis,
        centre=centre + 0.5 * (lo + hi) * axis,
        radius=radius,
        length=float(hi - lo),
        inliers=int((d < band).sum()),
        cost=float(np.minimum(d**2, tau2).mean()),
    )


def fewer_points_end(points: ArrayLike, fit: CylinderFit) -> NDArray[np.float64]:
    """``fit.axis`` signed to point at the half of the cylinder (split at its centre) holding fewer
    of the points near it: for a bottle, the neck end."""
    P = _points_array(points, "points")
    rel = P - fit.centre
    along = rel @ fit.axis
    radial = np.linalg.norm(rel - along[:, None] * fit.axis, axis=1)
    near = radial <= fit.radius + 0.01
    above = int((along[near] > 0).sum())
    below = int((along[near] < 0).sum())
    return fit.axis if above < below else -fit.axis
