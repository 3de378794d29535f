"""Point-cloud file formats: PLY, PCD and NPY readers (and small PLY/PCD writers).

Every reader returns a :class:`PointFile` of the finite points; every problem is a ``ValueError``
naming the file. See :mod:`pydesc.pointclouds` for the formats supported.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PointFile",
    "load_points",
    "points_from_array",
    "read_npy",
    "read_pcd",
    "read_ply",
    "write_pcd",
    "write_ply",
]


@dataclass(frozen=True)
class PointFile:
    """The finite points of one file."""

    path: str
    points: NDArray[np.float32]
    """``(N, 3)`` metres, in the file's frame."""
    normals: NDArray[np.float32] | None
    """``(N, 3)`` when the file had ``nx ny nz`` (not used by the planner: it re-estimates normals
    by PCA, as the network was trained on)."""
    dropped_non_finite: int
    """Points dropped because a coordinate was NaN or infinite."""


def _fail(path: Path | str, message: str) -> ValueError:
    return ValueError(f"point cloud {str(path)!r}: {message}")


def _finish(path: Path, xyz: NDArray[Any], normals: NDArray[Any] | None) -> PointFile:
    """Validate shape, drop non-finite points, return float32 arrays."""
    xyz = np.asarray(xyz)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise _fail(path, f"expected (N, 3) points, got shape {xyz.shape}")
    if len(xyz) == 0:
        raise _fail(path, "the cloud is empty")
    xyz = xyz.astype(np.float64)
    finite = np.isfinite(xyz).all(axis=1)
    dropped = int(len(xyz) - finite.sum())
    if dropped == len(xyz):
        raise _fail(path, f"none of its {len(xyz)} points is finite (all NaN/inf)")
    if dropped:
        warnings.warn(f"point cloud {str(path)!r}: dropped {dropped} non-finite point(s)", stacklevel=3)
    pts = np.ascontiguousarray(xyz[finite], np.float32)
    nrm = None if normals is None else np.ascontiguousarray(np.asarray(normals)[finite], np.float32)
    return PointFile(str(path), pts, nrm, dropped)


# ----------------------------------------------------------------------------- PLY

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


@dataclass
class _PlyElement:
    name: str
    count: int
    properties: list[tuple[str, str]]  # (name, numpy type code)
    has_list: bool = False


def _read_header(path: Path, data: bytes, end_marker: bytes) -> tuple[list[str], int]:
    """Header lines (decoded) and the offset of the first data byte."""
    pattern = re.compile(rb"^" + re.escape(end_marker) + rb"[^\n]*\n", re.MULTILINE)
    match = pattern.search(data, 0, 65536)
    if match is None:
        raise _fail(path, f"malformed header: no `{end_marker.decode()}` line")
    try:
        text = data[: match.start()].decode("ascii")
    except UnicodeDecodeError:
        raise _fail(path, "malformed header: not ASCII") from None
    return [ln.strip() for ln in text.splitlines()], match.end()


def _parse_ply_header(path: Path, lines: list[str]) -> tuple[str, list[_PlyElement]]:
    if not lines or lines[0] != "ply":
        raise _fail(path, "malformed header: the file does not start with `ply`")
    fmt, elements = None, []
    for ln in lines[1:]:
        words = ln.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append(_PlyElement(words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) >= 3:
            if words[1] == "list":
                elements[-1].has_list = True
                elements[-1].properties.append((words[-1], "list"))
            elif words[1] in _PLY_TYPES and len(words) == 3:
                elements[-1].properties.append((words[2], _PLY_TYPES[words[1]]))
            else:
                raise _fail(path, f"malformed header: bad property line {ln!r}")
        else:
            raise _fail(path, f"malformed header: unexpected line {ln!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise _fail(path, f"malformed header: unsupported or missing format {fmt!r}")
    return fmt, elements


def _vertex_element(path: Path, elements: list[_PlyElement]) -> tuple[int, _PlyElement]:
    for i, el in enumerate(elements):
        if el.name == "vertex":
            names = [p[0] for p in el.properties]
            if not {"x", "y", "z"} <= set(names):
                raise _fail(path, f"malformed header: vertex has no x/y/z properties ({names})")
            if el.has_list:
                raise _fail(path, "malformed header: list properties on vertices are not supported")
            return i, el
    raise _fail(path, "malformed header: no `element vertex`")


def read_ply(path: str | Path) -> PointFile:
    """Vertices (and ``nx ny nz`` if present) of a PLY file."""
    path = Path(path)
    data = _read_bytes(path)
    lines, offset = _read_header(path, data, b"end_header")
    fmt, elements = _parse_ply_header(path, lines)
    index, vertex = _vertex_element(path, elements)
    before = elements[:index]
    if fmt == "ascii":
        skip = sum(el.count for el in before)
        rows = _ascii_rows(path, data[offset:], skip, vertex.count, len(vertex.properties))
        table = {name: rows[:, j] for j, (name, _) in enumerate(vertex.properties)}
    else:
        if any(el.has_list for el in before):
            raise _fail(path, "elements with list properties before the vertices are not supported")
        order = "<" if fmt == "binary_little_endian" else ">"
        skip = sum(el.count * np.dtype([(n, order + t) for n, t in el.properties]).itemsize for el in before)
        dtype = np.dtype([(n, order + t) for n, t in vertex.properties])
        need = offset + skip + vertex.count * dtype.itemsize
        if len(data) < need:
            raise _fail(path, f"truncated: {len(data)} bytes, the header announces at least {need}")
        rec = np.frombuffer(data, dtype, vertex.count, offset + skip)
        table = {name: rec[name].astype(np.float64) for name in dtype.names or ()}
    return _from_table(path, table, ("x", "y", "z"), ("nx", "ny", "nz"))


def _ascii_rows(path: Path, body: bytes, skip: int, count: int, width: int) -> NDArray[np.float64]:
    lines = [ln for ln in body.decode("ascii", errors="replace").splitlines() if ln.strip()]
    rows = lines[skip : skip + count]
    if len(rows) < count:
        raise _fail(path, f"truncated: {len(rows)} data rows, the header announces {count}")
    tokens = " ".join(rows).split()
    if len(tokens) != count * width:
        raise _fail(path, f"malformed data: expected {width} values per row, {count} rows")
    try:
        # One vectorized parse: a 640×480 ascii cloud is 300k rows.
        return np.array(tokens, dtype=np.float64).reshape(count, width)
    except ValueError as exc:
        raise _fail(path, f"malformed data row ({exc})") from None


def _from_table(path: Path, table: dict[str, Any], xyz: tuple[str, ...], nrm: tuple[str, ...]) -> PointFile:
    points = np.stack([np.asarray(table[k], np.float64) for k in xyz], axis=1)
    normals = np.stack([table[k] for k in nrm], axis=1) if all(k in table for k in nrm) else None
    return _finish(path, points, normals)


# ----------------------------------------------------------------------------- PCD

_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
              ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}  # fmt: skip


def _parse_pcd_header(path: Path, lines: list[str]) -> tuple[dict[str, list[str]], np.dtype[Any], int]:
    header: dict[str, list[str]] = {}
    for ln in lines:
        if ln and not ln.startswith("#"):
            key, *values = ln.split()
            header[key.upper()] = values
    fields_ = header.get("FIELDS")
    if not fields_:
        raise _fail(path, "malformed header: no FIELDS line")
    n = len(fields_)
    sizes = header.get("SIZE", [])
    types = header.get("TYPE", [])
    counts = header.get("COUNT", ["1"] * n)
    if not (len(sizes) == len(types) == len(counts) == n):
        raise _fail(path, "malformed header: FIELDS, SIZE, TYPE and COUNT differ in length")
    try:
        spec: list[Any] = []
        for name, size, kind, count in zip(fields_, sizes, types, counts):
            code = _PCD_TYPES[(kind.upper(), int(size))]
            spec.append((name, code, (int(count),)) if int(count) != 1 else (name, code))
        points = int(header.get("POINTS", [""])[0] or int(header["WIDTH"][0]) * int(header["HEIGHT"][0]))
    except (KeyError, ValueError, IndexError):
        raise _fail(path, "malformed header: bad SIZE/TYPE/COUNT/POINTS/WIDTH/HEIGHT") from None
    if len(set(fields_)) != n:  # e.g. several `_` padding fields
        spec = [(f"{s[0]}__{i}",) + tuple(s[1:]) for i, s in enumerate(spec)]
    if not {"x", "y", "z"} <= set(fields_):
        raise _fail(path, f"malformed header: fields {fields_} lack x y z")
    return header, np.dtype(spec), points


def read_pcd(path: str | Path) -> PointFile:
    """Points (fields ``x y z``; ``normal_x normal_y normal_z`` if present) of a PCD file."""
    path = Path(path)
    data = _read_bytes(path)
    lines, offset = _read_header(path, data, b"DATA")
    header_line = data[:offset].decode("ascii", errors="replace").splitlines()[-1].split()
    mode = header_line[1].lower() if len(header_line) > 1 else ""
    header, dtype, count = _parse_pcd_header(path, lines)
    names = {n.split("__")[0]: n for n in dtype.names or ()}
    if mode == "ascii":
        rows = _ascii_rows(path, data[offset:], 0, count, _flat_width(dtype))
        flat = _ascii_columns(dtype)
        table = {name: rows[:, flat[names[name]]] for name in names}
    elif mode == "binary":
        need = offset + count * dtype.itemsize
        if len(data) < need:
            raise _fail(path, f"truncated: {len(data)} bytes, the header announces at least {need}")
        rec = np.frombuffer(data, dtype.newbyteorder("<"), count, offset)
        table = {name: rec[names[name]] for name in names if rec[names[name]].ndim == 1}
    elif mode == "binary_compressed":
        raise _fail(path, "DATA binary_compressed is not supported; re-save it as binary or ascii")
    else:
        raise _fail(path, f"malformed header: unknown DATA mode {mode!r}")
    return _from_table(path, table, ("x", "y", "z"), ("normal_x", "normal_y", "normal_z"))


def _flat_width(dtype: np.dtype[Any]) -> int:
    return sum(int(np.prod(dtype[n].shape)) if dtype[n].shape else 1 for n in dtype.names or ())


def _ascii_columns(dtype: np.dtype[Any]) -> dict[str, int]:
    """First ascii column of each field (fields with COUNT > 1 span several columns)."""
    cols, at = {}, 0
    for n in dtype.names or ():
        cols[n] = at
        at += int(np.prod(dtype[n].shape)) if dtype[n].shape else 1
    return cols


# ----------------------------------------------------------------------------- NPY and dispatch


def read_npy(path: str | Path) -> PointFile:
    """An ``(N, 3)`` floating array saved with ``numpy.save`` (pickled objects are refused)."""
    path = Path(path)
    _read_bytes(path, check_only=True)
    try:
        a = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise _fail(path, f"not a readable .npy array ({exc})") from None
    if not isinstance(a, np.ndarray) or a.dtype.kind != "f":
        raise _fail(path, f"expected a floating (N, 3) array, got dtype {getattr(a, 'dtype', type(a))}")
    return _finish(path, a, None)


_READERS = {".ply": read_ply, ".pcd": read_pcd, ".npy": read_npy}


def _read_bytes(path: Path, check_only: bool = False) -> bytes:
    if not path.is_file():
        raise _fail(path, "no such file")
    return b"" if check_only else path.read_bytes()


def load_points(path: str | Path) -> PointFile:
    """Read a ``.ply``, ``.pcd`` or ``.npy`` point cloud (chosen by extension)."""
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise _fail(path, f"unknown extension {path.suffix!r}; expected one of {sorted(_READERS)}")
    return reader(path)


def points_from_array(points: ArrayLike, name: str = "<array>") -> PointFile:
    """An in-memory ``(N, 3)`` cloud, checked and cleaned like a file's."""
    return _finish(Path(name), np.asarray(points), None)


# ----------------------------------------------------------------------------- writers


def write_ply(
    path: str | Path, points: ArrayLike, normals: ArrayLike | None = None, binary: bool = True
) -> Path:
    """Write float32 vertices (and normals) as PLY, binary little-endian or ascii."""
    path = Path(path)
    p = np.asarray(points, np.float32).reshape(-1, 3)
    cols = [p] if normals is None else [p, np.asarray(normals, np.float32).reshape(-1, 3)]
    names = ["x", "y", "z"] + ([] if normals is None else ["nx", "ny", "nz"])
    head = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0", f"element vertex {len(p)}"]
    head += [f"property float {n}" for n in names] + ["end_header"]
    table = np.concatenate(cols, axis=1)
    with open(path, "wb") as f:
        f.write(("\n".join(head) + "\n").encode("ascii"))
        if binary:
            f.write(np.ascontiguousarray(table, "<f4").tobytes())
        else:
            f.write("".join(" ".join(repr(float(v)) for v in row) + "\n" for row in table).encode())
    return path


def write_pcd(path: str | Path, points: ArrayLike, binary: bool = True) -> Path:
    """Write float32 ``x y z`` as an unorganized PCD (v0.7), binary or ascii."""
    path = Path(path)
    p = np.asarray(points, np.float32).reshape(-1, 3)
    head = [
        "# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4",
        "TYPE F F F", "COUNT 1 1 1", f"WIDTH {len(p)}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {len(p)}", f"DATA {'binary' if binary else 'ascii'}",
    ]  # fmt: skip
    with open(path, "wb") as f:
        f.write(("\n".join(head) + "\n").encode("ascii"))
        if binary:
            f.write(np.ascontiguousarray(p, "<f4").tobytes())
        else:
            f.write("".join(" ".join(repr(float(v)) for v in row) + "\n" for row in p).encode())
    return path
