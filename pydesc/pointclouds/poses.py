"""Camera poses ``T_world_camera`` from JSON/NPY files or inline numbers, validated."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["load_pose"]


def _check_pose(T: Any, where: str) -> NDArray[np.float64]:
    try:
        T = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"camera pose {where}: not a 4×4 array of numbers") from None
    if T.size == 16:
        T = T.reshape(4, 4)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"camera pose {where}: expected a finite 4×4 T_world_camera, got shape {T.shape}")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-9):
        raise ValueError(f"camera pose {where}: the last row must be [0, 0, 0, 1]")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-3) or np.linalg.det(R) <= 0:
        raise ValueError(f"camera pose {where}: the rotation block is not a proper rotation")
    return T


def load_pose(spec: str | Path | ArrayLike) -> NDArray[np.float64]:
    """``T_world_camera`` ``(4, 4)`` from a ``.json``/``.npy`` file, 16 inline numbers (a string
    separated by commas or spaces, or a sequence), or a 4×4 array."""
    if isinstance(spec, str | Path):
        path = Path(spec)
        if path.suffix.lower() in (".json", ".npy"):
            return _check_pose(_read_pose_file(path), repr(str(path)))
        numbers = re.split(r"[,\s]+", str(spec).strip().strip("[]"))
        try:
            values = [float(v) for v in numbers if v]
        except ValueError:
            raise ValueError(
                f"camera pose {str(spec)!r}: neither a .json/.npy file nor 16 inline numbers"
            ) from None
        return _check_pose(values, repr(str(spec)))
    return _check_pose(spec, "(array)")


def _read_pose_file(path: Path) -> Any:
    if not path.is_file():
        raise ValueError(f"camera pose {str(path)!r}: no such file")
    try:
        if path.suffix.lower() == ".npy":
            return np.load(path, allow_pickle=False)
        value = json.loads(path.read_text())
    except (ValueError, OSError, EOFError) as exc:
        raise ValueError(f"camera pose {str(path)!r}: unreadable ({exc})") from None
    if isinstance(value, dict):
        if "T_world_camera" not in value:
            raise ValueError(f"camera pose {str(path)!r}: JSON object without key 'T_world_camera'")
        value = value["T_world_camera"]
    return value
