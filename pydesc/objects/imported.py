"""Imported object meshes: a folder of OBJ/STL/PLY/GLB/GLTF files becomes a list of :class:`ObjectModel`.

Each file is read with trimesh (a glTF scene is merged into one mesh with its node transforms),
checked, optionally repaired, normalized to the canonical frame (metres, +z up, base at z = 0, xy
bounding-box centre at the origin) and given a convex decomposition for collisions (coacd, cached on
disk by mesh hash, or a single convex hull). Mass properties come from the watertight mesh
(:meth:`ObjectModel.from_mesh`), never from the hulls.

``meta.json`` (optional, next to the meshes) gives per-folder defaults and per-file overrides::

    {
      "defaults": {"category": "mug", "up_axis": "+y", "unit_scale": 0.001},
      "files": {
        "tall_mug.stl": {"scale_to_height_m": 0.11},
        "scan.ply": {"category": "bottle", "repair": true, "decomposition": "convex_hull"}
      }
    }

Only the two top-level keys ``defaults`` and ``files`` are allowed; ``files`` maps a file name in the
folder to its settings. Settings (all optional):

``category``
    A registered category name (:mod:`pydesc.objects.categories`); required somewhere (argument,
    ``files`` or ``defaults``).
``up_axis``
    The file's axis that points up, one of ``"+z" "-z" "+y" "-y" "+x" "-x"``; it is rotated onto +z
    by a proper rotation. Default ``"+z"``, except ``"+y"`` for ``.glb``/``.gltf`` (the glTF convention).
``unit_scale``
    Factor that turns file units into metres (``0.001`` for millimetres). Default ``1.0``.
``scale_to_height_m``
    If given, the normalized mesh is then scaled uniformly to this height [m].
``repair``
    ``true`` to repair the mesh (see below). Default ``false``.
``decomposition``
    ``"coacd"`` (default) or ``"convex_hull"`` (one hull: fast, exact for convex objects).

Precedence, per setting: a keyword argument that is not ``None`` > the file's ``files`` entry >
``defaults`` > the built-in default. A malformed ``meta.json`` (not JSON, unknown key, bad value, a
``files`` entry naming no mesh in the folder) raises :class:`MetaFileError` naming the file and key.

Cleaning that never changes the solid is always done: duplicate vertices are merged by position (UV
seams are ignored; geometries of a scene that are closed on their own are not welded to each other),
zero-area and duplicate faces and zero-volume pieces are dropped, and several closed pieces are fused
into one solid with manifold3d (their union minus enclosed inward-facing shells, which are cavities),
so overlaps are not counted twice in the mass. Without ``repair`` a mesh that is still open or
inside-out is rejected with a :class:`MeshError` naming the file. With ``repair=True`` the winding is
made consistent per piece; each hole whose perimeter is at most ``MAX_HOLE_PERIMETER_FRACTION`` of the
bounding-box diagonal is capped with a fan about its centroid (right for the convex, nearly planar
holes of handle ends or bottle mouths; a large hole such as the missing bottom of a single-sided cup
is left, and the file rejected); a mesh whose total signed volume is negative is flipped as a whole,
and then any inward-facing piece that no other piece encloses is flipped. Every repair is logged as a
warning. Repair is off by default because it changes the geometry; the shipped smoke set opts in
through its ``meta.json``.

This module holds the settings (``meta.json`` and keyword arguments) and the public loaders;
reading files and the canonical frame are in :mod:`pydesc.objects.mesh_files`, cleaning and
repair in :mod:`pydesc.objects.repair`, coacd and its cache in :mod:`pydesc.objects.decomposition`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from pydesc.objects.categories import CATEGORIES, UnknownCategoryError, get_category
from pydesc.objects.decomposition import (
    _SEEDS,
    COACD_SETTINGS,
    ConvexDecomposition,
    _cache_key,
    _coacd_version,
    _write_parts,
    decompose_convex,
)
from pydesc.objects.decomposition import DECOMPOSITIONS as DECOMPOSITIONS
from pydesc.objects.mesh_files import MESH_SUFFIXES, _normalize, _read_triangles
from pydesc.objects.mesh_files import UP_AXES as UP_AXES
from pydesc.objects.model import MeshError, ObjectModel, validate_mesh
from pydesc.objects.repair import MAX_HOLE_PERIMETER_FRACTION as MAX_HOLE_PERIMETER_FRACTION
from pydesc.objects.repair import _solidify

# The ``X as X`` imports above re-export public names that were never in ``__all__``, so they
# stay importable from here as before this module was split.
__all__ = [
    "COACD_SETTINGS",
    "MESH_SUFFIXES",
    "ConvexDecomposition",
    "ImportResult",
    "MetaFileError",
    "decompose_convex",
    "load_mesh_file",
    "load_mesh_folder",
    "load_smoke_set",
    "smoke_set_folder",
]

logger = logging.getLogger(__name__)

_SETTING_KEYS = ("category", "up_axis", "unit_scale", "scale_to_height_m", "repair", "decomposition")
_ASSETS = Path(__file__).resolve().parents[1] / "assets"


class MetaFileError(ValueError):
    """A ``meta.json`` (or keyword argument) that is not valid: the message names the file and key."""


# ---------------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class _Settings:
    category: str | None = None
    up_axis: str | None = None
    unit_scale: float = 1.0
    scale_to_height_m: float | None = None
    repair: bool = False
    decomposition: str = "coacd"


def _check_setting(key: str, value: Any, where: str) -> Any:
    """``value`` for setting ``key`` if valid, else :class:`MetaFileError` naming ``where`` and ``key``."""
    if key not in _SETTING_KEYS:
        raise MetaFileError(f"{where}: unknown key {key!r}; allowed keys: {', '.join(_SETTING_KEYS)}")
    if key == "category":
        ok, expected = isinstance(value, str), "a category name"
    elif key == "up_axis":
        ok, expected = value in UP_AXES, "one of " + ", ".join(UP_AXES)
    elif key in ("unit_scale", "scale_to_height_m"):
        number = isinstance(value, int | float) and not isinstance(value, bool)
        ok, expected = number and math.isfinite(value) and value > 0, "a positive finite number"
        value = float(value) if ok else value
    elif key == "repair":
        ok, expected = isinstance(value, bool), "true or false"
    else:
        ok, expected = value in DECOMPOSITIONS, "one of " + ", ".join(DECOMPOSITIONS)
    if not ok:
        raise MetaFileError(f"{where}: {key!r} must be {expected}, got {value!r}")
    return value


def _settings_from(entries: Mapping[str, Any], where: str, base: _Settings) -> _Settings:
    if not isinstance(entries, Mapping):
        raise MetaFileError(f"{where}: must be a JSON object of settings, got {type(entries).__name__}")
    values = {key: _check_setting(key, value, where) for key, value in entries.items()}
    return _Settings(**{**base.__dict__, **values})


def _read_meta(folder: Path) -> tuple[_Settings, dict[str, _Settings]]:
    """Folder defaults and per-file settings from ``folder/meta.json`` (empty if there is none)."""
    path = folder / "meta.json"
    if not path.is_file():
        return _Settings(), {}
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise MetaFileError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(meta, dict):
        raise MetaFileError(f"{path}: must hold a JSON object with 'defaults' and/or 'files'")
    unknown = sorted(set(meta) - {"defaults", "files"})
    if unknown:
        raise MetaFileError(f"{path}: unknown top-level key {unknown[0]!r}; allowed: 'defaults', 'files'")
    defaults = _settings_from(meta.get("defaults", {}), f"{path} [defaults]", _Settings())
    files = meta.get("files", {})
    if not isinstance(files, dict):
        raise MetaFileError(f"{path}: 'files' must map file names to settings")
    per_file = {}
    for name, entries in files.items():
        if not (folder / name).is_file() or Path(name).suffix.lower() not in MESH_SUFFIXES:
            raise MetaFileError(f"{path}: 'files' key {name!r} names no mesh file in {folder}")
        per_file[name] = _settings_from(entries, f"{path} [files][{name!r}]", defaults)
    return defaults, per_file


def _resolve(base: _Settings, path: Path, overrides: Mapping[str, Any]) -> _Settings:
    """``base`` with the non-``None`` keyword overrides applied (checked like meta.json values)."""
    given = {k: v for k, v in overrides.items() if v is not None}
    settings = _settings_from(given, f"{path}: argument", base)
    if settings.up_axis is None:
        default_up = "+y" if path.suffix.lower() in (".glb", ".gltf") else "+z"
        settings = _Settings(**{**settings.__dict__, "up_axis": default_up})
    return settings


# ---------------------------------------------------------------------------------- public loaders


@dataclass
class ImportResult:
    """What a folder import produced."""

    models: list[ObjectModel] = field(default_factory=list)
    """The meshes that loaded, in file-name order."""
    failures: list[tuple[Path, str]] = field(default_factory=list)
    """``(file, reason)`` for each mesh file that could not be used."""
    decompositions: dict[str, str] = field(default_factory=dict)
    """``object_id`` → :attr:`ConvexDecomposition.origin` (``computed``, ``cache``, ``seed``, ...)."""

    def summary(self) -> str:
        """One line: how many loaded, how many failed and why."""
        text = f"imported {len(self.models)} meshes, {len(self.failures)} failed"
        if self.failures:
            text += ": " + "; ".join(reason for _, reason in self.failures)  # each names its file
        return text


def _check_category(path: Path, category: str | None) -> str:
    if category is None:
        known = ", ".join(sorted(CATEGORIES))
        raise UnknownCategoryError(
            f'{path}: no object category given (pass category= or set "category" in meta.json); '
            f"known categories: {known}"
        )
    try:
        get_category(category)
    except UnknownCategoryError as e:
        raise UnknownCategoryError(f"{path}: {e}") from None
    return category


def _canonical_mesh(path: Path, settings: _Settings) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The file's closed solid in the canonical frame (metres, +z up, base at z = 0)."""
    name = str(path)
    v, f = _solidify(_read_triangles(path), name, settings.repair)
    assert settings.up_axis is not None  # always set by _resolve
    v = _normalize(v, settings.up_axis, settings.unit_scale)
    if settings.scale_to_height_m is not None:
        v = v * (settings.scale_to_height_m / float(v[:, 2].max()))
    height = float(v[:, 2].max())
    if not 0.01 <= height <= 2.0:
        logger.warning("%s: normalized height is %.4g m; check unit_scale and up_axis", name, height)
    return validate_mesh(v, f, name)


def _load(path: Path, settings: _Settings) -> tuple[ObjectModel, ConvexDecomposition]:
    category = _check_category(path, settings.category)  # before any slow work
    v, f = _canonical_mesh(path, settings)
    method: Literal["coacd", "convex_hull"] = (
        "convex_hull" if settings.decomposition == "convex_hull" else "coacd"
    )
    decomposition = decompose_convex(v, f, method=method, name=str(path))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    model = ObjectModel.from_mesh(
        f"imported/{path.name}", category, v, f, decomposition.parts, source=f"{path} (sha256 {digest})"
    )
    return model, decomposition


def load_mesh_file(
    path: str | Path,
    category: str | None = None,
    *,
    up_axis: str | None = None,
    unit_scale: float | None = None,
    scale_to_height_m: float | None = None,
    repair: bool | None = None,
    decomposition: Literal["coacd", "convex_hull"] | None = None,
    use_meta: bool = True,
) -> ObjectModel:
    """Reads one mesh file as an :class:`ObjectModel` in the canonical frame.

    Arguments left ``None`` come from ``meta.json`` next to the file (if ``use_meta``), else from
    the defaults in the module docstring. Raises :class:`FileNotFoundError`, :class:`MeshError`
    (unreadable, empty, non-finite, open or inside-out mesh), :class:`UnknownCategoryError` or
    :class:`MetaFileError`, each naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported mesh format {path.suffix!r}; supported: {', '.join(MESH_SUFFIXES)}"
        )
    base = _Settings()
    if use_meta:
        defaults, per_file = _read_meta(path.parent)
        base = per_file.get(path.name, defaults)
    given = {
        "category": category,
        "up_axis": up_axis,
        "unit_scale": unit_scale,
        "scale_to_height_m": scale_to_height_m,
        "repair": repair,
        "decomposition": decomposition,
    }
    return _load(path, _resolve(base, path, given))[0]


def load_mesh_folder(
    folder: str | Path,
    category: str | None = None,
    *,
    up_axis: str | None = None,
    unit_scale: float | None = None,
    scale_to_height_m: float | None = None,
    repair: bool | None = None,
    decomposition: Literal["coacd", "convex_hull"] | None = None,
    on_error: Literal["skip", "raise"] = "skip",
    progress: bool = True,
) -> ImportResult:
    """Reads every mesh file directly in ``folder`` (not its subfolders), in file-name order.

    Settings as in :func:`load_mesh_file`. With ``on_error="skip"`` a file that fails is reported in
    :attr:`ImportResult.failures` and the batch goes on; ``"raise"`` re-raises the first failure.
    A missing folder or one without mesh files raises :class:`FileNotFoundError`; a bad
    ``meta.json`` raises :class:`MetaFileError` (it concerns every file). Logs a summary.
    """
    folder = Path(folder)
    if on_error not in ("skip", "raise"):
        raise ValueError(f"on_error must be 'skip' or 'raise', got {on_error!r}")
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise FileNotFoundError(f"{folder}: holds no mesh files ({', '.join(MESH_SUFFIXES)})")
    defaults, per_file = _read_meta(folder)
    given = {
        "category": category,
        "up_axis": up_axis,
        "unit_scale": unit_scale,
        "scale_to_height_m": scale_to_height_m,
        "repair": repair,
        "decomposition": decomposition,
    }
    # Keyword arguments are checked once, before any slow work.
    settings = {p: _resolve(per_file.get(p.name, defaults), p, given) for p in files}

    from tqdm import tqdm

    result = ImportResult()
    for path in tqdm(files, desc=f"importing {folder.name}", unit="mesh", disable=not progress):
        try:
            model, parts = _load(path, settings[path])
        except (ValueError, OSError) as e:  # MeshError, UnknownCategoryError, unreadable file
            if on_error == "raise":
                raise
            logger.warning("skipping %s", e)
            result.failures.append((path, str(e)))
            continue
        result.models.append(model)
        result.decompositions[model.object_id] = parts.origin
    logger.info("%s: %s", folder, result.summary())
    if progress:
        tqdm.write(result.summary(), file=sys.stderr)
    return result


def smoke_set_folder() -> Path:
    """The folder of the small real meshes shipped with pydesc (a mug and a bottle, with licences)."""
    return _ASSETS / "meshes"


def load_smoke_set(decomposition: Literal["coacd", "convex_hull"] = "coacd") -> list[ObjectModel]:
    """The shipped smoke set as models; its coacd decompositions ship as seeds, so this is fast."""
    return load_mesh_folder(
        smoke_set_folder(), decomposition=decomposition, on_error="raise", progress=False
    ).models


def _write_smoke_set_seeds() -> list[Path]:
    """Recomputes the shipped coacd seeds (after a coacd upgrade or a change to the smoke set).

    Run ``python -c "from pydesc.objects.imported import _write_smoke_set_seeds as w; w()"`` and
    commit the files it writes under ``pydesc/assets/decompositions/``.
    """
    folder = smoke_set_folder()
    defaults, per_file = _read_meta(folder)
    written = []
    for path in sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES):
        v, f = _canonical_mesh(path, _resolve(per_file.get(path.name, defaults), path, {}))
        parts = decompose_convex(v, f, name=str(path), use_cache=False).parts
        target = _SEEDS / f"coacd-{_coacd_version()}" / _cache_key(v, f)
        target.parent.mkdir(parents=True, exist_ok=True)
        _write_parts(target, parts)
        written.append(target)
    return written
