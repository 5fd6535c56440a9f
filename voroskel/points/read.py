"""Reading point clouds: PLY of points, ``.xyz``/``.pts`` text, ``.npy``, or an array.

Every reader ends in :func:`as_point_cloud`, which refuses what no Delaunay
tetrahedralization can take (too few points, NaN or infinite coordinates, points that
span no volume) with a one-line :class:`PointCloudError`, and merges duplicate points
(Delaunay needs distinct points; the merge is counted in the returned
:class:`PointCloud`, and ``inverse`` maps every input row to its kept point).

Formats
-------
* PLY (ASCII or binary): a ``vertex`` element with ``x y z`` and optionally
  ``nx ny nz``; a ``face`` element, if any, must be empty (a PLY with faces is a mesh).
  Other elements are ignored.
* ``.xyz`` / ``.pts``: one point per line, ``x y z`` or ``x y z nx ny nz``; other column
  counts of at least 3 give positions only (colours, intensities). ``#`` starts a
  comment; a first line holding one integer (the point count of ``.pts`` files) is
  skipped.
* ``.npy``: an (n, 3) or (n, 6) numeric array (positions, or positions and normals).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from voroskel.errors import InputError, MeshReadError, counted
from voroskel.mesh.read import read_ply_elements
from voroskel.params import PointParams
from voroskel.skeleton.voronoi import MIN_POINTS, flatness

#: Suffixes :func:`read_points` reads (in any case).
POINT_SUFFIXES = (".ply", ".xyz", ".pts", ".npy")


#: Points nearer each other than this fraction of the bounding-box diagonal are merged
#: by default: the parameter ``cloud.points.merge_tolerance`` (both Delaunay backends
#: treat points that close as coincident and would leave one of them out).
MERGE_TOLERANCE = PointParams.merge_tolerance



class PointCloudError(InputError):
    """A point cloud is missing, unreadable, empty, or cannot give a Delaunay."""


@dataclass
class PointCloud:
    """Distinct points of a cloud, with the map back to the rows they came from.

    Attributes
    ----------
    points : (m, 3) float64 array
        The distinct points, in the order of their first row.
    normals : (m, 3) float64 array or None
        The normals stored with the points (of each point's first row), if any.
    index : (m,) int64 array
        The input row of each kept point.
    inverse : (n,) int64 array
        The kept point of each input row.
    n_merged : int
        Input rows merged into an earlier one (``n - m``).
    """

    points: np.ndarray
    normals: np.ndarray | None
    index: np.ndarray
    inverse: np.ndarray
    n_merged: int

    @property
    def n_input(self) -> int:
        """Rows of the input."""
        return len(self.inverse)


def read_point_cloud(path: str | os.PathLike[str],
                     merge_tolerance: float = MERGE_TOLERANCE) -> PointCloud:
    """Read a point-cloud file (see the module's Formats) as a :class:`PointCloud`.

    Raises
    ------
    PointCloudError
        On a missing, empty or unparsable file, or a cloud :func:`as_point_cloud`
        refuses.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in POINT_SUFFIXES:
        raise PointCloudError(f"{p}: unknown point-cloud format {p.suffix!r} "
                              f"(expected one of {', '.join(POINT_SUFFIXES)})")
    if not p.is_file():
        raise PointCloudError(f"{p}: no such file")
    try:
        if suffix == ".ply":
            P, N = _read_ply_points(p)
        elif suffix == ".npy":
            P, N = _read_npy(p)
        else:
            P, N = _read_text(p)
    except OSError as exc:
        raise PointCloudError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    return as_point_cloud(P, N, name=str(p), merge_tolerance=merge_tolerance)


def read_points(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a point-cloud file: ``(P, normals)``, duplicates merged.

    Returns
    -------
    P : (m, 3) float64 array
        The distinct points (see :func:`read_point_cloud` for the merge count and map).
    normals : (m, 3) float64 array or None
        The stored normals, or None if the file has none.

    Raises
    ------
    PointCloudError
        As :func:`read_point_cloud`.
    """
    cloud = read_point_cloud(path)
    return cloud.points, cloud.normals


def as_points(obj: Any) -> np.ndarray:
    """An (n, 3) array-like as checked, distinct float64 points (see :func:`as_point_cloud`)."""
    return as_point_cloud(obj).points


def as_point_cloud(obj: Any, normals: Any = None, name: str = "points",
                   merge_tolerance: float = MERGE_TOLERANCE) -> PointCloud:
    """Check an (n, 3) array-like of points and merge its duplicates.

    Parameters
    ----------
    obj : (n, 3) array-like
    normals : (n, 3) array-like, optional
        Stored normals, kept for each point's first row.
    name : str
        What the messages call the input (a file name).
    merge_tolerance : float
        Points nearer than this times the bounding-box diagonal are merged
        (``PointParams.merge_tolerance``).

    Returns
    -------
    PointCloud

    Raises
    ------
    PointCloudError
        If the shape is not (n, 3), a coordinate is NaN or infinite, fewer than
        :data:`MIN_POINTS` distinct points remain, or they are coplanar or collinear.
    """
    try:
        P = np.array(obj, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PointCloudError(f"{name}: not an array of point coordinates ({exc})") from None
    if P.ndim != 2 or P.shape[1] != 3:
        raise PointCloudError(f"{name}: points must have shape (n, 3), got {P.shape}")
    n = len(P)
    if n == 0:
        raise PointCloudError(f"{name}: no points")
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():
        raise PointCloudError(f"{name}: {counted(int(bad.sum()), 'point')} of {n:,} "
                              "have NaN or infinite coordinates")
    N = None
    if normals is not None:
        N = np.array(normals, dtype=np.float64)
        if N.shape != P.shape:
            raise PointCloudError(f"{name}: normals must have shape {P.shape}, got {N.shape}")
    index, inverse = _distinct(P, merge_tolerance)
    kept = P[index]
    if len(kept) < MIN_POINTS:
        merged = f" ({counted(len(kept), 'distinct point')} of {n:,})" if len(kept) < n else ""
        raise PointCloudError(f"{name}: {counted(len(kept), 'point')}{merged} "
                              f"{'is' if len(kept) == 1 else 'are'} too few for a 3D "
                              f"Delaunay tetrahedralization (need {MIN_POINTS})")
    kind = flatness(kept)  # the mesh pipeline's test: both refuse the same clouds
    if kind:
        raise PointCloudError(f"{name}: all {len(kept):,} points are {kind}: they span no "
                              "volume, so they have no Delaunay tetrahedralization")
    return PointCloud(points=kept, normals=None if N is None else N[index], index=index,
                      inverse=inverse, n_merged=n - len(kept))


def _distinct(P: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """``(index, inverse)``: the first row of each group of coincident points, in row
    order, and the group of every row (exact duplicates, then points nearer than
    ``tolerance`` times the diagonal)."""
    _, first, inv = np.unique(P, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(first)  # groups numbered in the order of their first row
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    index, inverse = first[order], rank[inv]
    diag = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))
    if len(index) > 1 and diag > 0:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        pairs = cKDTree(P[index]).query_pairs(tolerance * diag, output_type="ndarray")
        if len(pairs):
            m = len(index)
            g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
            _, label = connected_components(g, directed=False)
            # each near group is represented by its first row, numbered in row order
            first_of = np.full(label.max() + 1, m, dtype=np.int64)
            np.minimum.at(first_of, label, np.arange(m))
            keep = np.sort(first_of)
            new = np.empty(label.max() + 1, dtype=np.int64)
            new[label[keep]] = np.arange(len(keep))
            index, inverse = index[keep], new[label][inverse]
    return index.astype(np.int64), inverse.astype(np.int64)


def _read_ply_points(p: Path) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        elements = read_ply_elements(p)
    except MeshReadError as exc:
        raise PointCloudError(str(exc)) from None
    vertex = elements.get("vertex")
    if not vertex or not all(c in vertex for c in "xyz"):
        raise PointCloudError(f"{p}: no vertex element with x, y, z in the PLY file")
    faces = elements.get("face", {})
    n_faces = len(next(iter(faces.values()))) if faces else 0
    if n_faces:
        raise PointCloudError(f"{p}: has {counted(n_faces, 'face')}: a mesh, not a point "
                              "cloud (read it as a mesh)")
    P = np.stack([np.asarray(vertex[c], dtype=np.float64) for c in "xyz"], axis=1)
    N = (np.stack([np.asarray(vertex[c], dtype=np.float64) for c in ("nx", "ny", "nz")],
                  axis=1) if all(c in vertex for c in ("nx", "ny", "nz")) else None)
    return P, N


def _read_npy(p: Path) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        a = np.load(p, allow_pickle=False)
    except (ValueError, EOFError) as exc:
        raise PointCloudError(f"{p}: not a valid .npy file ({exc})") from None
    if a.ndim != 2 or a.shape[1] not in (3, 6) or a.dtype.kind not in "fiu":
        raise PointCloudError(f"{p}: expected an (n, 3) or (n, 6) numeric array, got "
                              f"{a.dtype} {a.shape}")
    a = a.astype(np.float64)
    return a[:, :3], (a[:, 3:] if a.shape[1] == 6 else None)


def _read_text(p: Path) -> tuple[np.ndarray, np.ndarray | None]:
    text = p.read_bytes().decode("utf-8", "replace")
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise PointCloudError(f"{p}: empty file (no points)")
    first = lines[0].split()
    if len(first) == 1 and first[0].isdigit():  # the point count of .pts files
        lines = lines[1:]
        if not lines:
            raise PointCloudError(f"{p}: empty file (no points after the count line)")
    try:
        a = np.loadtxt(io.StringIO("\n".join(lines)), dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise PointCloudError(f"{p}: not a table of numbers "
                              f"({str(exc).splitlines()[0]})") from None
    if a.shape[1] < 3:
        raise PointCloudError(f"{p}: expected at least 3 columns (x y z), got {a.shape[1]}")
    return a[:, :3], (a[:, 3:6] if a.shape[1] == 6 else None)
