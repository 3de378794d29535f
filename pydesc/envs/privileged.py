"""A privileged planner for the two-step environments: it reads the true object pose and mesh
(which a learned policy never sees) to pick a (grasp, place) pair that should succeed. It proves
that the action sets can reach the goal, and it is the upper bound a learned policy is compared to.
"""

from __future__ import annotations

import numpy as np

from pydesc.envs.two_step import TwoStepEnv
from pydesc.geometry import HandGeometry

__all__ = ["privileged_pair"]


def privileged_pair(
    env: TwoStepEnv, hand: HandGeometry = HandGeometry(), max_tilt_deg: float = 10.0, max_gap_m: float = 0.02
) -> tuple[int, int] | None:
    """The (grasp index, place index) whose rigidly carried object ends upright (tilt ≤
    ``max_tilt_deg``) with its lowest point 1 mm–``max_gap_m`` above the table, smallest gap
    first; the grasp must enclose some of the object's vertices in its closing region. None when no
    pair qualifies. Isolation scenes only (object 0). Margins are tighter than the static check's
    (20°, 3 cm) so that the chosen pair passes it."""
    data = env.data
    model, T_obj = data.scene.models[0], data.scene.poses[0]
    vertices = model.vertices
    half_aperture = 0.5 * (hand.outer_width - 2.0 * hand.finger_width)
    best: tuple[float, int, int] | None = None
    for g, T_grasp in enumerate(data.candidates.poses):
        T_hand_object = np.linalg.inv(T_grasp) @ T_obj
        local = vertices @ T_hand_object[:3, :3].T + T_hand_object[:3, 3]
        inside = (local[:, 0] >= 0) & (local[:, 0] <= hand.depth) & (np.abs(local[:, 1]) < half_aperture)
        if not (inside & (np.abs(local[:, 2]) < hand.half_height)).any():
            continue
        carried = data.place_poses @ T_hand_object  # (P, 4, 4) object poses after each place
        tilt = np.degrees(np.arccos(np.clip(carried[:, 2, 2], -1.0, 1.0)))
        gaps = (np.einsum("vk,pk->pv", vertices, carried[:, 2, :3]) + carried[:, 2, 3][:, None]).min(axis=1)
        ok = (tilt <= max_tilt_deg) & (gaps >= 0.001) & (gaps <= max_gap_m)
        for p in np.flatnonzero(ok):
            if best is None or gaps[p] < best[0]:
                best = (float(gaps[p]), g, int(p))
    return None if best is None else (best[1], best[2])
