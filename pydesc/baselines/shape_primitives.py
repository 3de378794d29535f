"""The paper's shape-primitives baseline for the two-step scenarios (DESIGN.md §7).

From the sensed cloud only (``obs["cloud_points"]``, ``obs["cloud_normals"]``, ``obs["grasp_poses"]``,
``obs["place_poses"]``: never the true scene):

1. **Segment**: k-means on the cloud (k = 1 in isolation, 7 in clutter) and keep the most isolated
   cluster (its centroid farthest from the nearest other centroid): the object most likely to be
   graspable without disturbing the others.
2. **Fit** a cylinder to it (RANSAC/MLESAC, 1 cm inlier band: :func:`fit_cylinder`); its "up" end is
   the half holding fewer points (a bottle's neck: :func:`fewer_points_end`).
3. **Grasp**: among the candidates whose hand axis (column 2 of ``T_world_hand``) is within 20° of
   the up axis, the one whose closing-region centre is nearest the cylinder centre; if none is
   within 20°, the smallest angle. Only the sign that points the hand axis *along* up is taken:
   every candidate has a 180° twin (hand axis reversed), so "within 20° of the axis, either sign"
   and "hand axis along up" pick from the same pairs, and the sign decides which way up the
   object will come down.
4. **Place**: a side place (approach horizontal, hand axis world +z: the identity rotation of
   :func:`pydesc.sim.places.two_step_place_set`) carries the object's up axis, now along the hand
   axis, to world up. The policy predicts, from the fit expressed in the hand frame, the tilt each
   place would give and keeps the family with the smallest (side places after an aligned grasp;
   down places only win after a grasp whose approach runs down the up axis, which the 20° rule
   never selects but the nearest-angle fallback can). Then the height: the paper's rule puts the
   grasp frame (4 cm behind the fingertips) at cylinder length / 2 + 1.5 cm, right when the grasp
   is at the cylinder centre (``height_rule="paper"``); ``"fit"`` (ours) instead puts the predicted
   lowest point of the cylinder 1.5 cm above the table, correcting for a grasp off the centre.

A failed segmentation or fit (too few points) falls back to a uniform grasp and place, counted in
:attr:`ShapePrimitivesPolicy.fallbacks`. Two-step only: a multi-step observation raises.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from pydesc.baselines.primitives import (
    CylinderFit,
    fewer_points_end,
    fit_cylinder,
    kmeans,
    most_isolated_cluster,
)
from pydesc.geometry import HandGeometry
from pydesc.sim.places import PLACE_OFFSET_M

__all__ = ["SHAPE_PRIMITIVES_ENV_IDS", "ShapePrimitivesPolicy"]

SHAPE_PRIMITIVES_ENV_IDS = ("two-step-isolation", "two-step-clutter")
"""Environments the baseline runs in."""

_CLUSTERS = {"two-step-isolation": 1, "two-step-clutter": 7}
"""Paper: k = 1 in isolation, 7 in clutter (the number of objects dumped)."""


@dataclass(frozen=True)
class _Plan:
    """What the grasp phase decided, for the place phase."""

    grasp_index: int
    T_world_hand: NDArray[np.float64] | None
    """``None`` on a fallback (no fit): then the place is uniform too."""
    up: NDArray[np.float64]
    fit: CylinderFit | None


class ShapePrimitivesPolicy:
    """The shape-primitives baseline (see the module docstring).

    ``n_clusters``: k of the k-means (1 = isolation, 7 = clutter; :meth:`for_env` picks it).
    ``inlier_band_m``: the cylinder fit's band (paper: 1 cm). ``max_axis_angle_deg``: the grasp's
    hand-axis tolerance (paper: 20°). ``clearance_m``: the predicted gap under the object at the
    place (paper: 1.5 cm). ``height_rule``: ``"paper"`` or ``"fit"`` (module docstring).
    """

    env_ids = SHAPE_PRIMITIVES_ENV_IDS

    def __init__(
        self,
        n_clusters: int = 1,
        *,
        inlier_band_m: float = 0.01,
        max_axis_angle_deg: float = 20.0,
        clearance_m: float = 0.015,
        height_rule: Literal["paper", "fit"] = "paper",
        hand: HandGeometry = HandGeometry(),
        name: str = "shape-primitives",
    ) -> None:
        if isinstance(n_clusters, bool) or not isinstance(n_clusters, int) or n_clusters < 1:
            raise ValueError(f"invalid argument `n_clusters`: want a positive integer, got {n_clusters!r}")
        if not 0.0 < max_axis_angle_deg <= 90.0:
            raise ValueError(f"invalid argument `max_axis_angle_deg`: want (0, 90], got {max_axis_angle_deg}")
        if height_rule not in ("paper", "fit"):
            raise ValueError(f"invalid argument `height_rule`: want 'paper' or 'fit', got {height_rule!r}")
        self.n_clusters = n_clusters
        self.inlier_band_m = inlier_band_m
        self.max_axis_angle_deg = max_axis_angle_deg
        self.clearance_m = clearance_m
        self.height_rule = height_rule
        self.hand = hand
        self.name = name
        self.fallbacks = 0
        """Episodes where no cylinder could be fitted (uniform actions instead)."""
        self.last_fit: CylinderFit | None = None
        """The cylinder of the latest grasp decision (diagnostics)."""
        self._plan: _Plan | None = None

    @classmethod
    def for_env(cls, env_id: str, **kwargs: Any) -> ShapePrimitivesPolicy:
        """The baseline configured for ``env_id`` (k = 1 isolation, 7 clutter)."""
        if env_id not in _CLUSTERS:
            raise ValueError(
                f"invalid argument `env_id`: the shape-primitives baseline runs in "
                f"{list(SHAPE_PRIMITIVES_ENV_IDS)}, not {env_id!r}"
            )
        return cls(_CLUSTERS[env_id], **kwargs)

    # ------------------------------------------------------------------ Policy protocol
    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        if "state_image" in obs or "place_onehots" not in obs:
            raise ValueError(
                "ShapePrimitivesPolicy: two-step environments only (it places once on the table, "
                "it cannot plan regrasps into the box); use the random baseline or a learned policy"
            )
        if "cloud_points" not in obs:
            raise ValueError("ShapePrimitivesPolicy: the observation lacks `cloud_points`")
        self._plan = None

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        if obs["phase"] == 0:
            self._plan = self._grasp(obs, rng)
            return self._plan.grasp_index
        if obs["phase"] == 1:
            if self._plan is None:
                raise RuntimeError("ShapePrimitivesPolicy.act: place phase without a grasp decision")
            return self._place(obs, rng)
        raise RuntimeError("ShapePrimitivesPolicy.act: the episode is over (phase 2)")

    # ------------------------------------------------------------------ grasp
    def fit(self, obs: dict[str, Any], rng: np.random.Generator) -> tuple[CylinderFit, NDArray[np.float64]]:
        """The cylinder of the most isolated cluster and its up direction ``(3,)``; ``ValueError``
        when the cloud is too small to fit."""
        points = np.asarray(obs["cloud_points"], np.float64)
        normals = np.asarray(obs["cloud_normals"], np.float64)
        if len(points) < 10:
            raise ValueError(f"ShapePrimitivesPolicy.fit: {len(points)} cloud points, too few to fit")
        if self.n_clusters > 1:
            labels, centroids = kmeans(points, self.n_clusters, rng)
            keep = labels == most_isolated_cluster(centroids)
            points, normals = points[keep], normals[keep]
        cylinder = fit_cylinder(points, normals, rng, inlier_band_m=self.inlier_band_m)
        return cylinder, fewer_points_end(points, cylinder)

    def _grasp(self, obs: dict[str, Any], rng: np.random.Generator) -> _Plan:
        poses = np.asarray(obs["grasp_poses"], np.float64)
        try:
            cylinder, up = self.fit(obs, rng)
        except ValueError:
            self.fallbacks += 1
            return _Plan(int(rng.integers(len(poses))), None, np.array([0.0, 0.0, 1.0]), None)
        self.last_fit = cylinder
        index = self.choose_grasp(poses, cylinder.centre, up)
        return _Plan(index, poses[index], up, cylinder)

    def choose_grasp(
        self, poses: NDArray[np.float64], centre: NDArray[np.float64], up: NDArray[np.float64]
    ) -> int:
        """Index into ``poses`` ``(M, 4, 4)``: hand axis within the tolerance of ``up``, closing-region
        centre nearest ``centre``; else the hand axis closest to ``up``."""
        cos = poses[:, :3, 2] @ up
        aligned = np.flatnonzero(cos >= np.cos(np.radians(self.max_axis_angle_deg)))
        if len(aligned) == 0:
            return int(np.argmax(cos))
        # The object sits between the fingers: the closing region's centre is half the depth ahead.
        centres = poses[aligned, :3, 3] + 0.5 * self.hand.depth * poses[aligned, :3, 0]
        return int(aligned[np.argmin(np.linalg.norm(centres - centre, axis=1))])

    # ------------------------------------------------------------------ place
    def _place(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        plan = self._plan
        assert plan is not None
        places = np.asarray(obs["place_poses"], np.float64)
        if plan.fit is None or plan.T_world_hand is None:
            return int(rng.integers(len(places)))
        return self.choose_place(places, plan.T_world_hand, plan.fit, plan.up)

    def choose_place(
        self,
        places: NDArray[np.float64],
        T_world_grasp: NDArray[np.float64],
        cylinder: CylinderFit,
        up: NDArray[np.float64],
    ) -> int:
        """Index into ``places`` ``(P, 4, 4)`` for the object held by the hand at ``T_world_grasp``:
        smallest predicted tilt of ``up``, then the height rule (module docstring)."""
        R_g, p_g = T_world_grasp[:3, :3], T_world_grasp[:3, 3]
        up_hand = R_g.T @ up
        bottom_hand = R_g.T @ (cylinder.centre - 0.5 * cylinder.length * up - p_g)
        up_z = np.einsum("pj,j->p", places[:, 2, :3], up_hand)  # world z of the object's up, per place
        tilt = np.degrees(np.arccos(np.clip(up_z, -1.0, 1.0)))
        best = np.flatnonzero(tilt <= tilt.min() + 1.0)  # one family: all its heights tilt alike
        if self.height_rule == "paper":
            grasp_frame_z = places[best, 2, 3] + (self.hand.depth - PLACE_OFFSET_M) * places[best, 2, 0]
            error = np.abs(grasp_frame_z - (0.5 * cylinder.length + self.clearance_m))
        else:
            # Lowest predicted point: the bottom disc's centre, lowered by its rim's tilt.
            bottom_z = places[best, 2, :3] @ bottom_hand + places[best, 2, 3]
            rim = cylinder.radius * np.sqrt(np.maximum(0.0, 1.0 - up_z[best] ** 2))
            error = np.abs(bottom_z - rim - self.clearance_m)
        return int(best[np.argmin(error)])
