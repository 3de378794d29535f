"""Hand rotations and poses shared by the oracle tests."""

from __future__ import annotations

import numpy as np

# Hand rotations (columns: approach x, closing y, hand axis z, in world coordinates).
R_TOP = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])  # approach −z, closing +x
R_SIDE = np.eye(3)  # approach +x, closing +y, hand axis up: parallel to an upright object's axis


def hand_pose(R: np.ndarray, t) -> np.ndarray:
    """``(4, 4)`` pose with rotation ``R`` and translation ``t``."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T
