"""Reading triangle mesh files as they are stored: ``(V, F)`` arrays.

OBJ, OFF and STL go through our fast readers, with libigl for the files they do not
handle; PLY through a reader of ours (libigl's aborts the process on some valid PLY
files). The scene formats glTF (``.gltf``, ``.glb``) and 3MF go through trimesh, an
optional dependency (``pip install '.[scenes]'``): every triangle mesh of the scene
with its scene-graph transform applied, points and lines left out. Polygons are
fan-triangulated and nothing is merged or repaired here (:mod:`voroskel.mesh.repair`
does that): OpenMesh would tear apart neighbours with clashing windings.
"""

from __future__ import annotations

import json
import os
import re
import urllib.parse
from pathlib import Path
from typing import Any

import numpy as np

from voroskel.errors import MeshReadError
from voroskel.mesh.cstreams import silenced_c_output

#: Single-mesh formats, read without optional dependencies.
MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")
#: Scene formats, read through trimesh (the ``scenes`` extra).
SCENE_SUFFIXES = (".gltf", ".glb", ".3mf")
#: Every suffix :func:`read_mesh_arrays` reads (in any case); the command line finds
#: meshes in folders by it.
SUPPORTED_SUFFIXES = MESH_SUFFIXES + SCENE_SUFFIXES

SCENES_INSTALL = "pip install '.[scenes]' in the voroskel checkout"


def read_mesh_arrays(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a mesh file as it is stored: ``(V, F)`` with polygons triangulated.

    Parameters
    ----------
    path : path-like
        An ``.obj``, ``.off``, ``.ply`` or ``.stl`` file, or a ``.gltf``, ``.glb`` or
        ``.3mf`` scene (these need trimesh, and 3MF also lxml and networkx: the
        ``scenes`` extra). A scene's triangle meshes are placed by their scene-graph
        transforms and concatenated in the scene's node order; a mesh placed by a
        mirroring transform has its triangles reversed, so they keep facing the same
        side. Point clouds and lines are left out.

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int64 array
        No vertex is merged and nothing is repaired (see :func:`repair_mesh`): the
        meshes of a scene share no vertex.

    Raises
    ------
    MeshReadError
        If the file is missing, of an unsupported kind, unreadable, holds no triangle,
        or is a scene while trimesh (or, for 3MF, lxml or networkx) is not installed.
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
    if p.suffix.lower() in SCENE_SUFFIXES:
        V, F = _read_scene(p)
    else:
        try:
            V, F = _read(p)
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


class _Unusual(Exception):
    """A file our fast reader does not handle (libigl's reader takes it instead)."""


def _read(p: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(V, polygons)`` of a file by its suffix: our readers, libigl for unusual ones.

    Our readers parse whole blocks of numbers at once (``numpy.loadtxt``'s C parser,
    ``numpy.frombuffer``) and cover what real files hold; a file they do not handle
    (OBJ with relative indices, OFF with faces of mixed sizes, ...) goes to libigl.
    PLY is always ours: libigl's PLY reader returns polygons untriangulated and aborts
    the whole process on faces of mixed sizes or vertex properties of mixed types.
    """
    suffix = p.suffix.lower()
    if suffix == ".ply":
        return _read_ply(p)
    data = p.read_bytes()
    try:
        return {".off": _read_off, ".obj": _read_obj, ".stl": _read_stl}[suffix](data)
    except (_Unusual, ValueError, IndexError):
        import igl  # imported here: the command line must start without it

        with silenced_c_output():
            return igl.read_triangle_mesh(str(p))


def _read_scene(p: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` of a glTF or 3MF scene through trimesh: its triangle meshes, placed.

    Each scene-graph node that holds a triangle mesh contributes that mesh's vertices
    under the node's world transform (a mesh instanced by two nodes comes twice), in
    the scene's node order; a transform of negative determinant (a mirror) reverses
    the triangles, as glTF prescribes, so that they keep facing outward. Nothing is
    merged (trimesh's processing is off). Raises MeshReadError (one line) if trimesh
    or a 3MF dependency is missing, or the file cannot be read.
    """
    kind = p.suffix[1:].upper()
    try:
        import trimesh  # imported here: optional, and slow to import
    except ImportError:
        raise MeshReadError(f"{p}: reading {kind} files needs trimesh: {SCENES_INSTALL}") from None
    if kind == "3MF":
        try:  # trimesh's 3MF reader needs both; without them it fails with a bare wrapper
            import lxml.etree  # noqa: F401
            import networkx  # noqa: F401
        except ImportError as exc:
            raise MeshReadError(
                f"{p}: reading 3MF files needs lxml and networkx ({exc.name} is not "
                f"installed): {SCENES_INSTALL}") from None
    elif kind == "GLTF":
        _check_gltf_buffers(p)
    load = getattr(trimesh, "load_scene", None)  # absent from early trimesh 4 releases
    try:
        scene = (load(str(p), process=False) if load is not None
                 else trimesh.load(str(p), force="scene", process=False))
        placed = [scene.graph[node] for node in scene.graph.nodes_geometry]
    except Exception as exc:  # a bad file fails inside trimesh in many ways
        missing = (f" (a file it refers to, {Path(exc.filename).name}, is missing)"
                   if isinstance(exc, FileNotFoundError) and exc.filename else "")
        raise MeshReadError(f"{p}: cannot be read: not a valid {kind} file{missing}") from None
    Vs = [np.zeros((0, 3), dtype=np.float64)]
    Fs = [np.zeros((0, 3), dtype=np.int64)]
    n = 0
    for matrix, name in placed:
        g = scene.geometry.get(name)
        # points and lines (PointCloud, Path3D) are no surface: left out
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        M = np.asarray(matrix, dtype=np.float64)
        V = np.asarray(g.vertices, dtype=np.float64).reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
        F = np.asarray(g.faces, dtype=np.int64).reshape(-1, 3)
        if np.linalg.det(M[:3, :3]) < 0:
            F = F[:, ::-1]
        Vs.append(V)
        Fs.append(F + n)
        n += len(V)
    return np.concatenate(Vs), np.concatenate(Fs)


def _check_gltf_buffers(p: Path) -> None:
    """Refuse a ``.gltf`` that is not JSON or whose external buffer files are missing.

    trimesh reports both as a missing file of a made-up name; this names the real one.
    """
    try:
        doc = json.loads(p.read_bytes())
        uris = [b.get("uri") for b in doc.get("buffers", [])]
    except (ValueError, AttributeError, TypeError):
        raise MeshReadError(f"{p}: cannot be read: not a valid GLTF file") from None
    for uri in uris:
        if not isinstance(uri, str) or uri.startswith("data:"):
            continue
        if not (p.parent / urllib.parse.unquote(uri)).is_file():
            raise MeshReadError(
                f"{p}: cannot be read: the buffer file it refers to, {uri}, is missing")


def _rows(block: bytes, usecols: Any = None, dtype: Any = np.float64) -> np.ndarray:
    """Whitespace-separated rows of numbers as a 2D array (numpy's C parser)."""
    import io

    out = np.loadtxt(io.BytesIO(block), dtype=dtype, usecols=usecols, comments="#", ndmin=2)
    return out


def _polygons(rows: np.ndarray) -> np.ndarray:
    """Integer polygon rows ``k i1 .. ik`` of one size ``k``, as (m, k) indices.

    Rows with colours after the indices do not parse as integers and go to libigl.
    """
    k = rows[:, 0]
    if len(rows) == 0 or (k != k[0]).any() or k[0] < 3 or rows.shape[1] != 1 + int(k[0]):
        raise _Unusual("faces of mixed sizes or with extra values")
    return rows[:, 1:]


_NON_SPACE = np.ones(256, dtype=bool)
_NON_SPACE[[9, 10, 11, 12, 13, 32]] = False


def _read_off(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """OFF: header, vertex count line, ``n`` vertex lines, ``m`` face lines."""
    if b"#" in data:
        data = re.sub(rb"#[^\n]*", b"", data)
    head = re.match(rb"\s*[A-Z]*OFF\s+(\d+)\s+(\d+)\s+\d+[^\n]*\n", data)
    if head is None or not data.lstrip().startswith(b"OFF"):
        raise _Unusual("not a plain OFF header")
    nv, nf = int(head.group(1)), int(head.group(2))
    body = data[head.end():]
    b = np.frombuffer(body, dtype=np.uint8)
    newline = np.flatnonzero(b == 10)
    if nv == 0 or nf == 0:
        raise IndexError("no vertices or no faces")
    if len(newline) >= nv:  # the usual file: no blank line among the vertices
        cut = newline[nv - 1] + 1
        V = _rows(body[:cut], usecols=(0, 1, 2))
        if len(V) == nv:
            F = _rows(body[cut:], dtype=np.int64)
            if len(F) < nf:
                raise IndexError("truncated OFF")
            return V, _polygons(F[:nf])
    # the byte offset after the nv-th line that holds a number (blank lines skipped)
    if len(newline) == 0 or newline[-1] != len(b) - 1:
        newline = np.append(newline, len(b))
    start = np.r_[0, newline[:-1] + 1]
    # a line holds a number when some byte of it is not white space (empty lines: none)
    nonblank = np.flatnonzero(
        np.maximum.reduceat(_NON_SPACE[b].view(np.uint8), np.minimum(start, len(b) - 1))
        .astype(bool) & (newline > start))
    if len(nonblank) < nv + nf:
        raise IndexError("truncated OFF")
    cut = newline[nonblank[nv - 1]] + 1
    V = _rows(body[:cut], usecols=(0, 1, 2))
    F = _rows(body[cut:], dtype=np.int64)
    if len(V) != nv or len(F) < nf:
        raise IndexError("truncated OFF")
    return V, _polygons(F[:nf])


def _read_obj(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """OBJ: ``v x y z`` and ``f a b c`` lines (``a/t/n`` forms too), in any order."""
    vlines = b"".join(re.findall(rb"(?m)^v[ \t][^\n]*\n?", data))
    flines = b"".join(re.findall(rb"(?m)^f[ \t][^\n]*\n?", data))
    if not vlines or not flines:
        raise _Unusual("no v or f lines")
    V = _rows(vlines.replace(b"v", b" "), usecols=(0, 1, 2))
    flines = re.sub(rb"/[^\s]*", b"", flines).replace(b"f", b" ")
    P = _rows(flines, dtype=np.int64)
    if P.shape[1] < 3 or (P <= 0).any():
        raise _Unusual("relative or missing face indices")
    return V, P - 1


def _read_stl(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Binary STL (50-byte records) or ASCII STL (``vertex x y z`` lines)."""
    if len(data) >= 84:
        n = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                ("a", "<u2")]), n, 84)
            V = rec["v"].reshape(-1, 3).astype(np.float64)
            return V, np.arange(len(V), dtype=np.int64).reshape(-1, 3)
    if not data.lstrip().startswith(b"solid"):
        raise _Unusual("neither binary nor ASCII STL")
    corners = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
    if not corners or len(corners) % 3:
        raise _Unusual("ASCII STL without whole triangles")
    V = _rows(b"\n".join(b" ".join(c) for c in corners))
    return V, np.arange(len(V), dtype=np.int64).reshape(-1, 3)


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
    MeshReadError
        On a missing, malformed or truncated file.
    """
    try:
        return _ply_elements(Path(path).read_bytes())
    except OSError as exc:
        raise MeshReadError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (ValueError, KeyError, IndexError) as exc:
        raise MeshReadError(f"{path}: not a valid PLY file ({exc})") from None


def _ply_elements(data: bytes) -> dict[str, dict[str, Any]]:
    """:func:`read_ply_elements` on the file's bytes; ValueError/KeyError/IndexError if bad."""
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
    values = _ply_elements(p.read_bytes())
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
