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


def _ply_element(name: str, columns: Mapping[str, np.ndarray], n: int) -> tuple[str, np.ndarray]:
    """Header lines and a structured array for one PLY element of scalar properties."""
    fields = []
    for key, col in columns.items():
        col = np.asarray(col)
        if col.dtype == bool:
            col = col.astype(np.uint8)
        elif col.dtype.kind == "i":
            col = col.astype(np.int32)
        if col.shape != (n,):
            raise InputError(f"PLY {name}.{key}: expected shape ({n},), got {col.shape}")
        fields.append((key, col))
    dtype = np.dtype([(k, c.dtype.newbyteorder("<")) for k, c in fields])
    data = np.empty(n, dtype=dtype)
    for k, c in fields:
        data[k] = c
    header = f"element {name} {n}\n" + "".join(
        f"property {_PLY_TYPES[c.dtype]} {k}\n" for k, c in fields
    )
    return header, data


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
    vh, vd = _ply_element("vertex", cols, len(V))
    parts = [vh]
    blobs: list[np.ndarray] = [vd]  # written from their own memory, not copied to bytes
    if F is not None:
        F = np.asarray(F, dtype=np.int32)
        fd = np.empty(len(F), dtype=[("n", "u1"), ("v", "<i4", (3,))])
        fd["n"] = 3
        fd["v"] = F
        parts.append(f"element face {len(F)}\nproperty list uchar int vertex_indices\n")
        blobs.append(fd)
    if edges is not None:
        edges = np.asarray(edges)
        ecols: dict[str, np.ndarray] = {"vertex1": edges[:, 0], "vertex2": edges[:, 1]}
        ecols.update(edge_data or {})
        eh, ed = _ply_element(edge_element, ecols, len(edges))
        parts.append(eh)
        blobs.append(ed)
    header = "ply\nformat binary_little_endian 1.0\n"
    header += "".join(f"comment {c}\n" for c in comments)
    header += "".join(parts) + "end_header\n"
    with atomic_write(path) as fh:
        fh.write(header.encode("ascii"))
        for b in blobs:
            fh.write(memoryview(b).cast("B"))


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
