"""A box model of the Robotiq-85-like parallel-jaw hand, for collision checks (DESIGN.md §3, §5).

Everything is in the hand frame (GPD convention): x = approach (palm → fingertips), y = closing
direction, z = hand axis, origin at the palm centre. The fingers span x ∈ [0, depth], the palm plate
x ∈ [−palm_thickness, 0]. Behind the palm sits the gripper body (the Robotiq-85 housing and the wrist
coupling), which is what hits the table first when the hand points down close to it.

Numbers (paper values from :class:`pydesc.geometry.HandGeometry`, body ours):

* fingers: ``finger_width`` (1 cm) along y, ``depth`` (6 cm) along x, ``2·half_height`` (4 cm) along z,
  their inner faces at y = ±opening/2;
* palm plate: ``palm_thickness`` (1 cm) along x, ``outer_width`` (10.5 cm) along y, 4 cm along z;
* body: :data:`BODY_LENGTH_M` (9 cm) along −x behind the palm plate, ``outer_width`` wide along y and
  :data:`BODY_THICKNESS_M` (6 cm) along z. A Robotiq 2F-85 housing is about 9 × 8.5 × 6 cm (its
  coupling adds a little length); taking the full outer width keeps the model conservative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pydesc.geometry import HandGeometry

__all__ = [
    "BODY_LENGTH_M",
    "BODY_THICKNESS_M",
    "HandBox",
    "PAPER_HAND",
    "closing_region",
    "hand_boxes",
    "inner_aperture_m",
]

PAPER_HAND = HandGeometry()
"""The paper's hand (the default of every function here; a module constant, as config defaults are)."""
BODY_LENGTH_M = 0.09
"""Length of the gripper body (housing + wrist coupling) behind the palm plate, along −x, metres."""
BODY_THICKNESS_M = 0.06
"""Thickness of the gripper body along the hand axis z, metres (thicker than the 4 cm fingers)."""


@dataclass(frozen=True)
class HandBox:
    """One box of the hand model."""

    name: str
    """``"finger+y"``, ``"finger-y"``, ``"palm"``, ``"body"`` or ``"closing_region"``."""
    half_extents: NDArray[np.float64]
    """``(3,)`` half side lengths along the box axes, metres."""
    T_hand_box: NDArray[np.float64]
    """``(4, 4)`` pose of the box centre (axes parallel to the hand frame)."""


def inner_aperture_m(hand: HandGeometry = PAPER_HAND) -> float:
    """The fully open distance between the fingers' inner faces (paper: 10.5 − 2·1 = 8.5 cm)."""
    return hand.outer_width - 2.0 * hand.finger_width


def _box(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> HandBox:
    lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    T = np.eye(4)
    T[:3, 3] = 0.5 * (lo_a + hi_a)
    return HandBox(name, 0.5 * (hi_a - lo_a), T)


def hand_boxes(hand: HandGeometry = PAPER_HAND, opening_m: float | None = None) -> list[HandBox]:
    """The hand as four boxes: two fingers, the palm plate and the body behind it.

    ``opening_m`` is the distance between the fingers' inner faces, metres; ``None`` = fully open
    (:func:`inner_aperture_m`). Raises ``ValueError`` if it is not finite or outside [0, aperture].
    """
    aperture = inner_aperture_m(hand)
    opening = aperture if opening_m is None else float(opening_m)
    if not (np.isfinite(opening) and 0.0 <= opening <= aperture + 1e-9):
        raise ValueError(
            f"invalid argument `opening_m`: expected a width in [0, {aperture:.4f}] m, got {opening}"
        )
    d, fw, hh, pt = hand.depth, hand.finger_width, hand.half_height, hand.palm_thickness
    half_open = 0.5 * opening
    half_outer = 0.5 * hand.outer_width
    half_body = 0.5 * BODY_THICKNESS_M
    return [
        _box("finger+y", (0.0, half_open, -hh), (d, half_open + fw, hh)),
        _box("finger-y", (0.0, -half_open - fw, -hh), (d, -half_open, hh)),
        _box("palm", (-pt, -half_outer, -hh), (0.0, half_outer, hh)),
        _box("body", (-pt - BODY_LENGTH_M, -half_outer, -half_body), (-pt, half_outer, half_body)),
    ]


def closing_region(hand: HandGeometry = PAPER_HAND) -> HandBox:
    """The volume swept by the closing fingers: x ∈ [0, depth], |y| < aperture/2, |z| < half_height."""
    half_open = 0.5 * inner_aperture_m(hand)
    return _box(
        "closing_region", (0.0, -half_open, -hand.half_height), (hand.depth, half_open, hand.half_height)
    )
