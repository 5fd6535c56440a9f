"""Polylines to files: a PLY of points and plain edges (trimesh: a ``Path3D``) and an
OBJ of ``l`` lines (pyvista, MeshLab, Blender), both with each line's strength.

``*_lines.ply``: vertex properties ``face`` (the triangle of the lines' surface the point
lies in, -1 for none), ``bary0 bary1 bary2`` (its barycentric coordinates there),
``polyline`` (index of its line) and ``strength`` (its line's); a plain ``edge`` element
(``vertex1 vertex2``), a closed line's last edge back to its first point. ``*_lines.obj``:
the same points, one ``l`` per line, a comment per line with its kind, strength, length
and whether it is closed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from voroskel.lines.polyline import Polyline
from voroskel.mesh.write import atomic_write, write_ply


def _open_points(lines: Sequence[Polyline]) -> list[np.ndarray]:
    """Each line's distinct points (a closed line without its repeated last point)."""
    return [x.points[:-1] if x.closed else x.points for x in lines]


def write_lines_ply(path: str | os.PathLike[str], lines: Sequence[Polyline],
                    comments: Sequence[str] = ()) -> None:
    """Write polylines as a PLY of points and a plain ``edge`` element (module doc)."""
    pts = _open_points(lines)
    sizes = np.array([len(p) for p in pts], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]]) if len(sizes) else sizes
    P = np.concatenate(pts) if pts else np.zeros((0, 3))
    face = np.full(len(P), -1, dtype=np.int32)
    bary = np.zeros((len(P), 3))
    edges = []
    for i, x in enumerate(lines):
        k = sizes[i]
        sl = slice(start[i], start[i] + k)
        if x.faces is not None and x.bary is not None:
            face[sl] = x.faces[:k]
            bary[sl] = x.bary[:k]
        idx = np.arange(start[i], start[i] + k)
        nxt = np.roll(idx, -1) if x.closed else idx[1:]
        edges.append(np.stack([idx[: len(nxt)], nxt], axis=1))
    E = np.concatenate(edges) if edges else np.zeros((0, 2), dtype=np.int64)
    line_id = np.repeat(np.arange(len(lines), dtype=np.int32), sizes)
    strength = np.repeat(np.array([x.strength for x in lines], dtype=np.float32), sizes)
    write_ply(path, P, None,
              vertex_data={"face": face, "bary0": bary[:, 0], "bary1": bary[:, 1],
                           "bary2": bary[:, 2], "polyline": line_id, "strength": strength},
              edges=E, edge_element="edge",
              comments=[*comments, f"{len(lines)} polylines"])


def write_lines_obj(path: str | os.PathLike[str], lines: Sequence[Polyline], name: str,
                    comments: Sequence[str] = ()) -> None:
    """Write polylines as OBJ ``l`` lines with a comment per line (module doc)."""
    out = [f"# {c}\n" for c in comments]
    out += [f"# voroskel {name}: {len(lines)} polylines\n", f"o {name}\n"]
    pts = _open_points(lines)
    for p in pts:
        out.append("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in p))
    start = 1  # OBJ indices start at 1
    for x, p in zip(lines, pts, strict=True):
        idx = list(range(start, start + len(p)))
        if x.closed:
            idx.append(start)
        out.append(f"# polyline {x.kind} strength {x.strength:.6g} length {x.length:.6g}"
                   f"{' closed' if x.closed else ''}\n")
        out.append("l " + " ".join(map(str, idx)) + "\n")
        start += len(p)
    with atomic_write(path, "w") as fh:
        fh.write("".join(out))


def read_lines_ply(path: str | os.PathLike[str], kind: str) -> list[Polyline]:
    """The polylines of a file :func:`write_lines_ply` wrote (``index`` is not stored).

    A line whose edges close back to its first point is closed (its first point is
    repeated at the end again, as in memory).
    """
    from voroskel.mesh.read import read_ply_elements

    el = read_ply_elements(path)
    v = el["vertex"]
    P = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    if len(P) == 0:
        return []
    line_id = np.asarray(v["polyline"], dtype=np.int64)
    face = np.asarray(v["face"], dtype=np.int64)
    bary = np.stack([v["bary0"], v["bary1"], v["bary2"]], axis=1).astype(np.float64)
    strength = np.asarray(v["strength"], dtype=np.float64)
    e = el.get("edge", {})
    E = np.stack([e["vertex1"], e["vertex2"]], axis=1).astype(np.int64) if e else \
        np.zeros((0, 2), dtype=np.int64)
    edges_per_line = np.bincount(line_id[E[:, 0]], minlength=line_id.max() + 1)
    starts = np.flatnonzero(np.r_[True, line_id[1:] != line_id[:-1]])
    ends = np.r_[starts[1:], len(P)]
    out = []
    for a, b in zip(starts, ends, strict=True):
        sl = np.arange(a, b)
        closed = bool(edges_per_line[line_id[a]] == b - a and b - a > 2)
        if closed:
            sl = np.append(sl, a)
        on = face[a] >= 0
        out.append(Polyline(points=P[sl], kind=kind, strength=float(strength[a]),
                            closed=closed, faces=face[sl] if on else None,
                            bary=bary[sl] if on else None))
    return out
