"""Writing results: binary PLY with custom properties, OBJ polylines, JSON.

Our own writers, so that per-vertex and per-edge properties reach MeshLab, trimesh and
pyvista. Every writer writes to a temporary file in the target folder and renames it
into place, so an interrupted run never leaves a half-written file. The polyline OBJ
format is read back here too (:func:`read_polylines_obj`).
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from voroskel.errors import InputError


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` and rename it to ``path`` on success."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


_PLY_TYPES = {
    np.dtype(np.float32): "float",
    np.dtype(np.float64): "double",
    np.dtype(np.int32): "int",
    np.dtype(np.uint8): "uchar",
}


#: Rows written at a time: one small record buffer, reused, instead of a copy of every
#: element (fresh memory is costly to fault in, and millions of rows are common).
_ROWS = 1 << 16

#: One PLY element: its header lines, record dtype and ``(name, column)`` fields.
_Element = tuple[str, np.dtype, list[tuple[str, np.ndarray]]]


def _ply_element(name: str, columns: Mapping[str, np.ndarray], n: int) -> _Element:
    """Header lines, record dtype and columns of one PLY element of scalar properties
    (bool is written as ``uchar``, any integer as ``int``)."""
    fields = []
    types = []
    for key, col in columns.items():
        col = np.asarray(col)
        if col.dtype == bool:
            kind = np.dtype(np.uint8)
        elif col.dtype.kind == "i":
            kind = np.dtype(np.int32)
        else:
            kind = col.dtype
        if col.shape != (n,):
            raise InputError(f"PLY {name}.{key}: expected shape ({n},), got {col.shape}")
        fields.append((key, col))
        types.append(kind)
    dtype = np.dtype([(k, t.newbyteorder("<")) for (k, _), t in zip(fields, types, strict=True)])
    header = f"element {name} {n}\n" + "".join(
        f"property {_PLY_TYPES[t]} {k}\n" for (k, _), t in zip(fields, types, strict=True)
    )
    return header, dtype, fields


def _write_records(fh: IO[Any], dtype: np.dtype, fields: list[tuple[str, np.ndarray]],
                   n: int) -> None:
    """Write ``n`` records of ``dtype`` filled from the columns, a chunk at a time."""
    buf = np.empty(min(n, _ROWS), dtype=dtype)
    for s in range(0, n, _ROWS):
        rows = buf[: min(n, s + _ROWS) - s]
        for key, col in fields:
            rows[key] = col[s : s + len(rows)]  # cast as astype casts (bool, int64)
        fh.write(memoryview(rows).cast("B"))


def write_ply(
    path: str | os.PathLike[str],
    V: np.ndarray,
    F: np.ndarray | None = None,
    vertex_data: Mapping[str, np.ndarray] | None = None,
    edges: np.ndarray | None = None,
    edge_data: Mapping[str, np.ndarray] | None = None,
    comments: Sequence[str] = (),
    edge_element: str = "edge",
) -> None:
    """Write a binary little-endian PLY with optional faces, edges and properties.

    Parameters
    ----------
    path : path-like
    V : (n, 3) float array
    F : (m, 3) int array, optional
    vertex_data : mapping of name to (n,) array, optional
        Extra scalar vertex properties (bool is written as ``uchar``).
    edges : (k, 2) int array, optional
        Written as an element of ``vertex1``, ``vertex2`` (see ``edge_element``).
    edge_data : mapping of name to (k,) array, optional
        Extra scalar edge properties.
    comments : sequence of str
        Header comment lines.
    edge_element : str
        Name of the edge element. trimesh refuses an ``edge`` element with properties
        beyond the two indices; under another name every reader skips what it does
        not know and still loads the mesh.
    """
    V = np.asarray(V, dtype=np.float64)
    if not np.isfinite(V).all():
        raise InputError(f"{path}: refusing to write non-finite vertex coordinates")
    cols: dict[str, np.ndarray] = {"x": V[:, 0], "y": V[:, 1], "z": V[:, 2]}
    cols.update(vertex_data or {})
    elements = [_ply_element("vertex", cols, len(V))]
    if F is not None:
        F = np.asarray(F)
        if F.ndim != 2 or F.shape[1] != 3:
            raise InputError(f"PLY faces: expected shape (m, 3), got {F.shape}")
        # a list property of three ints per face: a count and three indices per record
        face_dtype = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
        elements.append((f"element face {len(F)}\nproperty list uchar int vertex_indices\n",
                         face_dtype, [("n", np.full(len(F), 3, dtype=np.uint8)), ("v", F)]))
    if edges is not None:
        edges = np.asarray(edges)
        ecols: dict[str, np.ndarray] = {"vertex1": edges[:, 0], "vertex2": edges[:, 1]}
        ecols.update(edge_data or {})
        elements.append(_ply_element(edge_element, ecols, len(edges)))
    header = "ply\nformat binary_little_endian 1.0\n"
    header += "".join(f"comment {c}\n" for c in comments)
    header += "".join(h for h, _, _ in elements) + "end_header\n"
    with atomic_write(path) as fh:
        fh.write(header.encode("ascii"))
        for _, dtype, fields in elements:
            _write_records(fh, dtype, fields, len(fields[0][1]))


def write_polylines_obj(
    path: str | os.PathLike[str], V: np.ndarray, polylines: Sequence[np.ndarray], name: str
) -> None:
    """Write polylines (each an array of indices into ``V``) as OBJ ``l`` lines.

    Only the vertices the polylines use are written, renumbered.
    """
    V = np.asarray(V, dtype=np.float64)
    used = np.unique(np.concatenate(polylines)) if len(polylines) else np.zeros(0, np.int64)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used)) + 1  # OBJ indices start at 1
    lines = [f"# voroskel {name}: {len(polylines)} polylines\n", f"o {name}\n"]
    lines.append("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in V[used]))
    lines.append("".join("l " + " ".join(map(str, remap[p])) + "\n" for p in polylines))
    with atomic_write(path, "w") as fh:
        fh.write("".join(lines))


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON (numpy scalars and arrays converted)."""

    def default(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON serializable: {type(o).__name__}")

    with atomic_write(path, "w") as fh:
        json.dump(data, fh, indent=2, default=default, allow_nan=False)
        fh.write("\n")


def read_polylines_obj(path: str | os.PathLike[str]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Vertices and polylines (0-based index arrays) of an OBJ of ``l`` lines."""
    verts: list[list[float]] = []
    lines: list[np.ndarray] = []
    for row in Path(path).read_text().splitlines():
        w = row.split()
        if w and w[0] == "v":
            verts.append([float(x) for x in w[1:4]])
        elif w and w[0] == "l":
            lines.append(np.array([int(x.split("/")[0]) - 1 for x in w[1:]], dtype=np.int64))
    return np.array(verts, dtype=np.float64).reshape(-1, 3), lines
