"""Reading and checking triangle meshes, writing results.

Reading goes through libigl (OBJ, OFF, STL) and, for PLY, a small reader of ours
(libigl's aborts the process on some valid PLY files); polygons are fan-triangulated
and nothing is merged, since OpenMesh would tear apart neighbours with clashing
windings. Writing is ours, in binary little-endian PLY and plain OBJ, so
that custom per-vertex and per-edge properties reach MeshLab, trimesh and pyvista.

Every writer writes to a temporary file in the target folder and renames it into
place, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import igl
import numpy as np
import openmesh as om

from voroskel.errors import InputError, MeshReadError

SUPPORTED_SUFFIXES = (".obj", ".off", ".ply", ".stl")


@dataclass
class MeshReport:
    """What :func:`repair_mesh` found and repaired, for the summary and as warnings."""

    input_vertices: int = 0
    input_faces: int = 0
    merged_duplicate_vertices: int = 0
    removed_unreferenced_vertices: int = 0
    removed_degenerate_faces: int = 0
    removed_duplicate_faces: int = 0
    removed_nonmanifold_faces: int = 0
    components: int = 0
    boundary_edges: int = 0
    nonmanifold_edges: int = 0
    flipped_faces: int = 0
    flipped_components: int = 0
    nonorientable_components: int = 0
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able copy."""
        return dict(self.__dict__)


def read_mesh_arrays(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a mesh file as it is stored: ``(V, F)`` with polygons triangulated.

    Parameters
    ----------
    path : path-like
        An ``.obj``, ``.off``, ``.ply`` or ``.stl`` file.

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array
        No vertex is merged and nothing is repaired (see :func:`repair_mesh`).

    Raises
    ------
    MeshReadError
        If the file is missing, of an unsupported kind, unreadable, or holds no
        triangle.
    """
    p = Path(path)
    if not p.exists():
        raise MeshReadError(f"{p}: no such file")
    if not p.is_file():
        raise MeshReadError(f"{p}: not a file")
    if p.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshReadError(
            f"{p}: unsupported format {p.suffix or '(no suffix)'!r}; "
            f"expected one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if p.stat().st_size == 0:
        raise MeshReadError(f"{p}: the file is empty")
    try:
        if p.suffix.lower() == ".ply":
            # libigl's PLY reader returns polygons untriangulated and aborts the whole
            # process on faces of mixed sizes or vertex properties of mixed types.
            V, F = _read_ply(p)
        else:
            with _silenced_c_output():
                V, F = igl.read_triangle_mesh(str(p))
    except (RuntimeError, ValueError, KeyError, IndexError):
        raise MeshReadError(
            f"{p}: cannot be read: not a valid {p.suffix[1:].upper()} triangle mesh file"
        ) from None
    V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
    F = _fan_triangulate(np.asarray(F, dtype=np.int64))
    if len(V) == 0 or len(F) == 0:
        raise MeshReadError(f"{p}: no triangles could be read from the file")
    if F.min() < 0 or F.max() >= len(V):
        raise MeshReadError(f"{p}: faces index vertices that do not exist")
    return V, F


def _fan_triangulate(P: np.ndarray) -> np.ndarray:
    """Triangles ``(p0, pi, pi+1)`` of polygon rows ``P`` (m, k); (m*(k-2), 3) int64."""
    P = np.asarray(P, dtype=np.int64)
    if P.ndim != 2 or P.shape[1] < 3:
        return np.zeros((0, 3), dtype=np.int64)
    k = P.shape[1]
    tris = np.stack([np.repeat(P[:, :1], k - 2, axis=1), P[:, 1:-1], P[:, 2:]], axis=-1)
    return tris.reshape(-1, 3)


_PLY_SCALARS = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
                "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
                "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
                "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def read_ply_elements(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """Every element of an ASCII or binary PLY file, as columns.

    Returns
    -------
    dict
        Element name to a dict of property name to an array (lists: an (n, k) array
        when all rows have k entries, else a list of arrays).

    Raises
    ------
    ValueError, KeyError, IndexError
        On a malformed or truncated file.
    """
    data = Path(path).read_bytes()
    head = re.match(rb"ply\r?\n(.*?)end_header[ \t]*\r?\n", data, re.S)
    if head is None:
        raise ValueError("no PLY header")
    fmt, elements = None, []  # elements: (name, count, [(prop, type or (ctype, itype))])
    for line in head.group(1).decode("ascii", "replace").splitlines():
        w = line.split()
        if not w or w[0] in ("comment", "obj_info"):
            continue
        if w[0] == "format" and len(w) == 3:
            fmt = w[1]
        elif w[0] == "element" and len(w) == 3 and int(w[2]) >= 0:
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and elements and len(w) == 5 and w[1] == "list":
            elements[-1][2].append((w[4], (_PLY_SCALARS[w[2]], _PLY_SCALARS[w[3]])))
        elif w[0] == "property" and elements and len(w) == 3:
            elements[-1][2].append((w[2], _PLY_SCALARS[w[1]]))
        else:
            raise ValueError(f"bad PLY header line {line!r}")
    end = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": ""}[fmt]
    tokens = data[head.end():].split() if not end else []
    pos = 0 if not end else head.end()
    values: dict[str, dict[str, Any]] = {}
    for name, count, props in elements:
        cols: dict[str, Any] = {}
        if not end:  # ASCII: whitespace-separated tokens, row after row
            if all(isinstance(t, str) for _, t in props):
                block = tokens[pos : pos + count * len(props)]
                if len(block) < count * len(props):
                    raise IndexError("truncated PLY")
                arr = np.array(block, dtype=np.float64).reshape(count, len(props))
                cols = {k: arr[:, i] for i, (k, _) in enumerate(props)}
                pos += count * len(props)
            else:
                rows: list[list[Any]] = [[] for _ in props]
                for _ in range(count):
                    for i, (_, t) in enumerate(props):
                        n = 0 if isinstance(t, str) else int(tokens[pos])
                        item = tokens[pos : pos + 1 + n]
                        if len(item) < 1 + n:
                            raise IndexError("truncated PLY")
                        rows[i].append(float(item[0]) if isinstance(t, str)
                                       else np.array(item[1:], dtype=np.int64))
                        pos += 1 + n
                cols = {k: rows[i] for i, (k, _) in enumerate(props)}
        else:  # binary: one structured read, if every list has the first row's length
            fields: list[tuple[Any, ...]] = []
            first_len: dict[str, int] = {}  # list lengths of the first row
            q = pos
            for i, (_, t) in enumerate(props):
                if isinstance(t, str):
                    fields.append((f"p{i}", end + t))
                    q += np.dtype(t).itemsize
                    continue
                n = int(np.frombuffer(data, end + t[0], 1, q)[0]) if count else 0
                fields += [(f"c{i}", end + t[0]), (f"p{i}", end + t[1], (n,))]
                first_len[f"c{i}"] = n
                q += np.dtype(t[0]).itemsize + n * np.dtype(t[1]).itemsize
            dt = np.dtype(fields)
            arr = (np.frombuffer(data, dt, count, pos)
                   if len(data) >= pos + count * dt.itemsize else None)
            if arr is not None and all((arr[c] == n).all() for c, n in first_len.items()):
                cols = {k: arr[f"p{i}"] for i, (k, _) in enumerate(props)}
                pos += count * dt.itemsize
            else:  # lists of varying length: row by row
                rows = [[] for _ in props]
                for _ in range(count):
                    for i, (_, t) in enumerate(props):
                        ct, it = (t, None) if isinstance(t, str) else t
                        c = np.frombuffer(data, end + ct, 1, pos)[0]
                        pos += np.dtype(ct).itemsize
                        if it is not None:
                            n = int(c)
                            c = np.frombuffer(data, end + it, n, pos).astype(np.int64)
                            pos += n * np.dtype(it).itemsize
                        rows[i].append(c)
                cols = {k: rows[i] for i, (k, _) in enumerate(props)}
        values[name] = cols
    return values


def _read_ply(p: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and fan-triangulated faces of an ASCII or binary PLY file.

    Raises ValueError, KeyError or IndexError on a malformed or truncated file.
    """
    values = read_ply_elements(p)
    V = np.stack([np.asarray(values["vertex"][c], dtype=np.float64) for c in "xyz"], axis=1)
    face = values.get("face", {})
    polys = face.get("vertex_indices", face.get("vertex_index", []))
    if isinstance(polys, np.ndarray):  # all faces of one size
        return V, _fan_triangulate(polys)
    # faces of mixed sizes: triangulate each size at once, then restore the file order
    sizes = np.array([len(q) for q in polys], dtype=np.int64)
    tris, owner = [np.zeros((0, 3), dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for k in np.unique(sizes):
        idx = np.flatnonzero(sizes == k)
        t = _fan_triangulate(np.array([polys[j] for j in idx]).reshape(len(idx), k))
        tris.append(t)
        owner.append(np.repeat(idx, max(k - 2, 0)))
    order = np.argsort(np.concatenate(owner), kind="stable")
    return V, np.concatenate(tris)[order]


@contextlib.contextmanager
def _silenced_c_output() -> Iterator[None]:
    """Swallow what C++ code prints to stdout and stderr (libigl's readers chatter).

    Our own message says what went wrong; libigl's, printed past Python's streams and
    without a newline, would only garble it.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def load_mesh(path: str | os.PathLike[str]) -> om.TriMesh:
    """Read a mesh file, repair it (:func:`repair_mesh`) and return an OpenMesh ``TriMesh``.

    Raises
    ------
    MeshReadError, InputError
        If the file cannot be read or the mesh cannot be repaired.
    """
    V, F, _ = repair_mesh(*read_mesh_arrays(path))
    return mesh_from_arrays(V, F)


def mesh_from_arrays(V: np.ndarray, F: np.ndarray) -> om.TriMesh:
    """Build a ``TriMesh`` from a vertex array ``V`` (n, 3) and triangles ``F`` (m, 3).

    Raises
    ------
    InputError
        If the arrays have the wrong shape or ``F`` indexes past ``V``.
    """
    V, F = check_arrays(V, F)
    return om.TriMesh(np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int32))


def check_arrays(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate shapes and indices of ``(V, F)``; return float64 and int64 copies."""
    V = np.array(V, dtype=np.float64)
    F = np.array(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"vertices must have shape (n, 3), got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"faces must have shape (m, 3) triangles, got {F.shape}")
    if F.size and (F.dtype.kind not in "iu"):
        raise InputError(f"face indices must be integers, got {F.dtype}")
    F = F.astype(np.int64)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise InputError("faces index vertices that do not exist")
    return V, F


def mesh_arrays(mesh: om.TriMesh) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` arrays of a ``TriMesh`` (copies: float64 (n, 3), int64 (m, 3))."""
    return np.array(mesh.points(), dtype=np.float64), mesh.fv_indices().astype(np.int64)


def repair_mesh(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, MeshReport]:
    """Check a raw triangle mesh and repair what can be repaired without guessing.

    In order: refuse non-finite coordinates; merge vertices closer than
    :data:`MERGE_TOLERANCE` bounding-box diagonals (STL files store every triangle on
    its own, and duplicate points have no Voronoi cell of their own); drop triangles
    that repeat a vertex or have zero area (they have no normal), and triangles with
    the same three vertices as an earlier one; drop vertices no triangle uses; orient
    every component consistently (:func:`voroskel.orientation.orient_consistently`);
    drop the triangles a half-edge mesh cannot hold (a third triangle on an edge, a
    second fan at a vertex). Every repair is counted in the report and described in
    its ``warnings``.

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array
    report : MeshReport

    Raises
    ------
    InputError
        If the coordinates are not finite or no triangle survives.
    """
    from voroskel.orientation import orient_consistently

    V, F = check_arrays(V, F)
    report = MeshReport(input_vertices=len(V), input_faces=len(F))
    if len(F) == 0:
        raise InputError("the mesh has no triangles")
    if not np.isfinite(V).all():
        bad = int((~np.isfinite(V).all(axis=1)).sum())
        raise InputError(f"{bad} vertices have NaN or infinite coordinates")
    V, F, merged = merge_close_vertices(V, F)
    if merged:
        report.merged_duplicate_vertices = merged
        report.warnings.append(f"merged {merged} duplicate vertices")
    repeated = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    scale = float(np.ptp(V, axis=0).max())
    degenerate = repeated | (area2 <= (scale * 1e-12) ** 2)
    if degenerate.any():
        F = F[~degenerate]
        report.removed_degenerate_faces = int(degenerate.sum())
        report.warnings.append(f"removed {report.removed_degenerate_faces} zero-area triangles")
        if len(F) == 0:
            raise InputError("every triangle of the mesh has zero area")
    Fs = np.sort(F, axis=1)
    if len(V) < 2**21:  # one int64 key per triangle: far faster than unique rows
        _, first = np.unique((Fs[:, 0] << 42) | (Fs[:, 1] << 21) | Fs[:, 2], return_index=True)
    else:
        _, first = np.unique(Fs, axis=0, return_index=True)
    if len(first) < len(F):
        report.removed_duplicate_faces = len(F) - len(first)
        report.warnings.append(
            f"removed {report.removed_duplicate_faces} triangles that repeat another's vertices"
        )
        F = F[np.sort(first)]
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    if not used.all():
        report.removed_unreferenced_vertices = int((~used).sum())
        report.warnings.append(
            f"removed {report.removed_unreferenced_vertices} vertices that no triangle uses"
        )
        remap = np.cumsum(used) - 1
        V, F = V[used], remap[F]
    F, orient = orient_consistently(F)
    report.components = orient.components
    report.flipped_faces = orient.flipped_faces
    report.nonorientable_components = orient.nonorientable_components
    report.nonmanifold_edges = orient.nonmanifold_edges
    report.boundary_edges = orient.boundary_edges
    if orient.flipped_faces:
        report.warnings.append(
            f"flipped {orient.flipped_faces} triangles to orient their components consistently"
        )
    if orient.nonorientable_components:
        report.warnings.append(
            f"{orient.nonorientable_components} components are not orientable; their "
            "normals are unreliable"
        )
    if orient.nonmanifold_edges:
        report.warnings.append(f"{orient.nonmanifold_edges} edges are shared by more than two "
                               "triangles (non-manifold)")
    F, dropped = _halfedge_representable(V, F)
    if dropped:
        report.removed_nonmanifold_faces = dropped
        report.boundary_edges = orient_consistently(F)[1].boundary_edges
        report.warnings.append(
            f"removed {dropped} triangles at non-manifold edges or vertices (a half-edge "
            "mesh cannot hold them)"
        )
        used = np.zeros(len(V), dtype=bool)
        used[F.ravel()] = True
        if not used.all():
            report.removed_unreferenced_vertices += int((~used).sum())
            remap = np.cumsum(used) - 1
            V, F = V[used], remap[F]
    return V, F, report


#: Vertices closer than this fraction of the bounding-box diagonal are one vertex.
MERGE_TOLERANCE = 1e-12


def merge_close_vertices(
    V: np.ndarray, F: np.ndarray, tolerance: float = MERGE_TOLERANCE
) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices closer than ``tolerance`` bounding-box diagonals.

    Exact duplicates (STL files repeat every vertex of every triangle) and near ones
    left by CAD exports would be separate Delaunay points a hair apart, with
    meaningless Voronoi cells. Each group keeps the position of its first vertex, and
    the vertex order of first occurrences is kept.

    Returns
    -------
    V, F : arrays
    merged : int
        Number of vertices removed.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    pairs = cKDTree(V).query_pairs(tolerance * diag, output_type="ndarray")
    if len(pairs) == 0:
        return V, F, 0
    n = len(V)
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    first = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    keep = np.zeros(n, dtype=bool)
    keep[first] = True
    new_index = np.cumsum(keep) - 1
    rep = new_index[first[label]]
    return V[keep], rep[F], int(n - keep.sum())


def _halfedge_representable(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles that OpenMesh accepts, in order, and how many it refused.

    OpenMesh refuses (with a message on stderr) a triangle that would make an edge
    or a vertex non-manifold; we drop it explicitly, and report it, rather than let
    the half-edge mesh silently differ from the arrays.
    """
    with _silenced_c_output():
        mesh = om.TriMesh(np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int32))
    if mesh.n_faces() == len(F):
        return F, 0
    kept = mesh.fv_indices().astype(np.int64)
    row = np.dtype((np.void, F.dtype.itemsize * 3))
    ok = np.isin(np.ascontiguousarray(F).view(row).ravel(),
                 np.ascontiguousarray(kept).view(row).ravel())
    return F[ok], int(len(F) - mesh.n_faces())


def as_arrays(mesh_or_path: Any) -> tuple[np.ndarray, np.ndarray]:
    """Raw ``(V, F)`` of any mesh input :func:`voroskel.extract` accepts.

    Parameters
    ----------
    mesh_or_path : path, openmesh.TriMesh, (V, F) pair, trimesh.Trimesh or pyvista.PolyData
        Objects of other libraries are recognised by their attributes, so neither
        trimesh nor pyvista is imported here: ``.vertices`` and ``.faces`` (m, 3)
        (trimesh), ``.points`` and a flat ``.faces`` array ``[3, a, b, c, 3, ...]``
        (pyvista ``PolyData``).

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array

    Raises
    ------
    InputError
        If the input is of none of these kinds, or a ``PolyData`` has no faces, faces
        that are not triangles, or triangle strips (call its ``triangulate()`` first).
    """
    if isinstance(mesh_or_path, om.TriMesh):
        return mesh_arrays(mesh_or_path)
    if isinstance(mesh_or_path, (str, os.PathLike)):
        return read_mesh_arrays(mesh_or_path)
    if isinstance(mesh_or_path, tuple) and len(mesh_or_path) == 2:
        return check_arrays(*mesh_or_path)
    if hasattr(mesh_or_path, "points") and hasattr(mesh_or_path, "faces"):
        return _polydata_arrays(mesh_or_path)
    if hasattr(mesh_or_path, "vertices") and hasattr(mesh_or_path, "faces"):
        return check_arrays(np.asarray(mesh_or_path.vertices), np.asarray(mesh_or_path.faces))
    raise InputError(
        f"expected a mesh path, an openmesh.TriMesh, a (V, F) pair, a trimesh.Trimesh or "
        f"a pyvista.PolyData, got {type(mesh_or_path).__name__}"
    )


def _polydata_arrays(poly: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` of a pyvista ``PolyData`` whose faces are all triangles."""
    name = type(poly).__name__
    if int(getattr(poly, "n_strips", 0) or 0):
        raise InputError(f"{name} holds triangle strips; call .triangulate() first")
    cells = np.asarray(poly.faces, dtype=np.int64).ravel()
    if cells.size == 0:
        raise InputError(f"{name} has no faces (only points, lines or vertices)")
    if cells.size % 4 or not (cells[::4] == 3).all():
        raise InputError(f"{name} has faces that are not triangles; call .triangulate() first")
    return check_arrays(np.asarray(poly.points), cells.reshape(-1, 4)[:, 1:])


# --------------------------------------------------------------------------------------
# writing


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
            raise ValueError(f"PLY {name}.{key}: expected shape ({n},), got {col.shape}")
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
        raise ValueError(f"{path}: refusing to write non-finite vertex coordinates")
    cols: dict[str, np.ndarray] = {"x": V[:, 0], "y": V[:, 1], "z": V[:, 2]}
    cols.update(vertex_data or {})
    vh, vd = _ply_element("vertex", cols, len(V))
    parts = [vh]
    blobs = [vd.tobytes()]
    if F is not None:
        F = np.asarray(F, dtype=np.int32)
        fd = np.empty(len(F), dtype=[("n", "u1"), ("v", "<i4", (3,))])
        fd["n"] = 3
        fd["v"] = F
        parts.append(f"element face {len(F)}\nproperty list uchar int vertex_indices\n")
        blobs.append(fd.tobytes())
    if edges is not None:
        edges = np.asarray(edges)
        ecols: dict[str, np.ndarray] = {"vertex1": edges[:, 0], "vertex2": edges[:, 1]}
        ecols.update(edge_data or {})
        eh, ed = _ply_element(edge_element, ecols, len(edges))
        parts.append(eh)
        blobs.append(ed.tobytes())
    header = "ply\nformat binary_little_endian 1.0\n"
    header += "".join(f"comment {c}\n" for c in comments)
    header += "".join(parts) + "end_header\n"
    with atomic_write(path) as fh:
        fh.write(header.encode("ascii"))
        for b in blobs:
            fh.write(b)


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
