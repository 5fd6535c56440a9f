"""Delaunay tetrahedralization of the vertices; circumcenters are the Voronoi vertices.

Paper, section 2. The Voronoi vertices of a point set are the circumcenters of its
Delaunay tetrahedra, and the Voronoi cell of a point has as vertices the
circumcenters of the tetrahedra incident to it. A point on the convex hull has an
unbounded cell; the outward normal of the hull there gives the direction in which
the cell goes to infinity.

Conventions
-----------
* ``tets`` is (m, 4) int32, indices into the input points.
* ``hull_facets`` is (h, 3) int32, the triangles of the convex hull.
* A tetrahedron is flat when ``6 |volume| / (|b| |c| |d|)`` is below a tolerance,
  ``b, c, d`` its three edges at its lowest-numbered corner (the sine-like measure of
  how flat that corner is; coplanar or cospherical points, which Qhull returns by the
  thousand on symmetric input). It has no reliable circumcenter: :func:`circumcenters`
  marks it not ``ok`` and gives it a NaN centre and radius, so it can never become a
  pole.

The backends are registered in :data:`voroskel.backends.BACKENDS`; each takes the
(n, 3) points and returns a :class:`Tetrahedralization`. :func:`delaunay` runs one by
name.
"""

from __future__ import annotations

import os
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from voroskel._native import delaunay_worker
from voroskel.backends import get_backend
from voroskel.errors import DegenerateInputError, counted
from voroskel.mesh.cstreams import silenced_c_output
from voroskel.mesh.orientation import row_norms


@dataclass
class Tetrahedralization:
    """A Delaunay tetrahedralization of ``n_points`` points.

    Attributes
    ----------
    tets : (m, 4) int32 array
    hull_facets : (h, 3) int32 array
        Convex-hull triangles (any winding).
    missing : (k,) int array
        Points left out of the tetrahedralization (coincident with another point).
    n_points : int
    neighbors : (m, 4) int32 array or None
        ``neighbors[t, k]`` is the tetrahedron across the face opposite corner k of
        t, -1 on the hull; None if the backend does not give it (an exact backend
        need not: only the check of an inexact one's poles uses them).
    exact : bool
        The backend decides with exact predicates, so every tetrahedron is Delaunay
        (TetGen); Qhull merges nearly degenerate facets instead, so its poles are
        checked (:func:`voroskel.skeleton.poles.voronoi_poles`).
    """

    tets: np.ndarray
    hull_facets: np.ndarray
    missing: np.ndarray
    n_points: int
    neighbors: np.ndarray | None = None
    exact: bool = False


#: Fewest points with a 3D Delaunay tetrahedralization that bounds a pole (four span
#: one tetrahedron, whose every vertex is on the hull).
MIN_POINTS = 5
#: A point set is flat when its smallest singular value is below this fraction of its
#: largest: the backends' own relative tolerances are about 1e-10.
FLAT_TOLERANCE = 1e-12


def flatness(points: np.ndarray) -> str | None:
    """``"collinear"`` or ``"coplanar"`` when the points span no volume (see
    :data:`FLAT_TOLERANCE`), else None."""
    centred = points - points.mean(axis=0)
    # the smallest singular value measures the thickness of the point set (on a
    # subsample: the SVD of millions of rows costs more than it tells)
    sv = np.linalg.svd(centred[:: max(1, len(points) // 100_000)], compute_uv=False)
    if sv[-1] > FLAT_TOLERANCE * sv[0]:
        return None
    return "collinear" if sv[1] <= FLAT_TOLERANCE * sv[0] else "coplanar"


def _check_points(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise DegenerateInputError(f"points must have shape (n, 3), got {points.shape}")
    if len(points) < MIN_POINTS:
        raise DegenerateInputError(
            f"{counted(len(points), 'point')} {'is' if len(points) == 1 else 'are'} too few "
            f"for a 3D Delaunay tetrahedralization (need {MIN_POINTS})"
        )
    kind = flatness(points)
    if kind:
        raise DegenerateInputError(f"all vertices are {kind}: the points span no volume")
    return points


def _missing_points(tets: np.ndarray, n: int) -> np.ndarray:
    """Indices of the points no tetrahedron uses (a mask: sorting 4m indices is slower)."""
    used = np.zeros(n, dtype=bool)
    used[tets.ravel()] = True
    return np.flatnonzero(~used)


def delaunay_qhull(points: np.ndarray) -> Tetrahedralization:
    """Delaunay tetrahedralization with scipy's Qhull (always available).

    Qhull merges nearly degenerate facets and triangulates the merged cells, so a few
    returned tetrahedra may not be Delaunay (``exact=False``; the pole stage checks the
    circumcenters it picks).

    Parameters
    ----------
    points : (n, 3) float array

    Returns
    -------
    Tetrahedralization

    Raises
    ------
    DegenerateInputError
        If the points are too few or span no volume.
    """
    # scipy.spatial costs a tenth of a second to import: only this backend needs it
    from scipy.spatial import Delaunay, QhullError

    points = _check_points(points)
    centred = points - points.mean(axis=0)
    try:
        with silenced_c_output():
            tri = Delaunay(centred)
    except QhullError as exc:
        code = re.search(r"QH\d+", str(exc))
        raise DegenerateInputError(
            "no Delaunay tetrahedralization: the points are too close to degenerate for "
            "Qhull (nearly coplanar or coincident parts); try --backend tetgen"
            + (f" (Qhull {code.group(0)})" if code else "")) from None
    tets = tri.simplices.astype(np.int32, copy=False)
    hull = tri.convex_hull.astype(np.int32, copy=False)
    missing = _missing_points(tets, len(points))
    return Tetrahedralization(tets=tets, hull_facets=hull, missing=missing,
                              n_points=len(points),
                              neighbors=tri.neighbors.astype(np.int32, copy=False))


def delaunay_tetgen(points: np.ndarray) -> Tetrahedralization:
    """Delaunay tetrahedralization with TetGen (exact predicates), through ``tetgenpy``.

    Gives the same tetrahedra as Qhull on general input, 3-7 times faster on this step
    (1-2.6 times on a whole run, measured on the bunny and Igea head).
    TetGen is AGPL-3.0 licensed; ``tetgenpy`` is an optional dependency
    (``pip install '.[fast]'`` in the checkout).

    Raises
    ------
    DegenerateInputError
        If the points are too few or span no volume.
    ImportError
        If ``tetgenpy`` is not installed.
    """
    import tetgenpy

    points = _check_points(points)
    centred = points - points.mean(axis=0)
    tio = tetgenpy.TetgenIO()
    tio.setup_points(centred)
    del centred  # TetGen has its own copy: the memory goes to its structures instead
    # Q: quiet. J: keep the points TetGen drops as duplicates in its numbering, so the
    # tetrahedra index the input as it is, and N: give no points back (50 MB less at
    # 2 M points). No neighbours (switch n): its exact tetrahedra need no check, and
    # the hull comes as TetGen's boundary triangles (0.25 GB and 2 s less at 2 M points)
    try:
        with silenced_c_output():  # TetGen prints its own messages past Python's streams
            out = tetgenpy.tetrahedralize("QJN", tio)
    except RuntimeError:  # tetgenpy turns TetGen's failures into an anonymous error
        raise DegenerateInputError(
            "no Delaunay tetrahedralization: TetGen found the points too close to "
            "degenerate (nearly coplanar parts or points too close together for its "
            "tolerance); try --backend qhull") from None
    tets = np.ascontiguousarray(out.tetrahedra(), dtype=np.int32)
    hull = np.ascontiguousarray(out.trifaces(), dtype=np.int32)
    del out
    missing = _missing_points(tets, len(points))
    return Tetrahedralization(tets=tets, hull_facets=hull, missing=missing,
                              n_points=len(points), exact=True)


def delaunay(points: np.ndarray, backend: str = "auto") -> Tetrahedralization:
    """Delaunay tetrahedralization of ``points`` with the named backend.

    Parameters
    ----------
    points : (n, 3) float array
    backend : str
        A key of :data:`voroskel.backends.BACKENDS`, or ``"auto"``
        (:func:`voroskel.backends.resolve_backend`).

    Returns
    -------
    Tetrahedralization

    Raises
    ------
    InputError
        If no such backend is registered or its package is not installed.
    DegenerateInputError
        If the points are too few or span no volume.
    """
    return get_backend(backend).load()(points)


def start_delaunay_worker(backend: str = "auto") -> delaunay_worker.Job:
    """A worker process for :func:`delaunay`, started before its points exist.

    Its start-up (Python, numpy, the backend's imports) overlaps the caller's work;
    hand it the points with ``job.submit(points)``. See :func:`delaunay_in_child`.

    Raises
    ------
    InputError
        If no such backend is registered or its package is not installed.
    OSError
        If the system refuses the process: run :func:`delaunay` in process then.
    """
    b = get_backend(backend)
    b.load()  # an unknown or missing backend fails here, not in the worker
    return delaunay_worker.start(b.name)


def delaunay_in_child(points: np.ndarray, backend: str = "auto") -> delaunay_worker.Job:
    """:func:`delaunay` started in a worker process, returning at once.

    TetGen holds Python's interpreter lock for its whole run, so in process no other
    thread moves meanwhile; in a worker process (:mod:`voroskel._native.delaunay_worker`,
    Linux only: see its ``available()``) it leaves the caller's threads the other cores.

    Parameters
    ----------
    points : (n, 3) float array
    backend : str
        As for :func:`delaunay`.

    Returns
    -------
    voroskel._native.delaunay_worker.Job
        A context manager (leaving it ends a worker whose result was not taken);
        ``job.result()`` is ``(Tetrahedralization, WorkerInfo)`` (``seconds``,
        ``peak_extra_bytes``), or raises what :func:`delaunay` would have raised.

    Raises
    ------
    InputError
        If no such backend is registered or its package is not installed.
    OSError
        If the system refuses the process: run :func:`delaunay` in process then.
    """
    job = start_delaunay_worker(backend)
    try:
        return job.submit(points)
    except BaseException:
        job.close()
        raise


def circumcenters(
    points: np.ndarray,
    tets: np.ndarray,
    degenerate_tolerance: float = 1e-10,
    chunk: int = 1 << 14,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circumcenters and circumradii of tetrahedra: the Voronoi vertices.

    Parameters
    ----------
    points : (n, 3) float array
    tets : (m, 4) int array
    degenerate_tolerance : float
        A tetrahedron is degenerate when ``6 |volume| / (|b| |c| |d|)`` is below this
        (``b, c, d`` the edges at its lowest-numbered corner: the sine-like measure of
        how flat the corner is); its centre and radius are NaN.
    chunk : int
        Tetrahedra processed at a time: small enough that the temporaries stay in
        the processor's cache (about twice as fast as large chunks).

    Returns
    -------
    centers : (m, 3) float64 array
    radii : (m,) float64 array
    ok : (m,) bool array
        False for degenerate tetrahedra.

    Notes
    -----
    With ``b, c, d`` the edge vectors from the first corner ``a``, the centre is
    ``a + (|b|² c×d + |c|² d×b + |d|² b×c) / (2 b·(c×d))``; working relative to ``a``
    keeps the round-off proportional to the tetrahedron's size, not its position.
    """
    m = len(tets)
    centers = np.empty((m, 3))
    radii = np.empty(m)
    ok = np.empty(m, dtype=bool)
    X, Y, Z = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)

    def one_chunk(s: int) -> None:
        # sorted corners: the same tetrahedron gives bit-identical results whichever
        # backend listed it, in whatever corner order
        t0, t1, t2, t3 = _sorted_corners(tets[s : s + chunk])
        ax, ay, az = X[t0], Y[t0], Z[t0]
        bx, by, bz = X[t1] - ax, Y[t1] - ay, Z[t1] - az
        cx, cy, cz = X[t2] - ax, Y[t2] - ay, Z[t2] - az
        dx, dy, dz = X[t3] - ax, Y[t3] - ay, Z[t3] - az
        # cross products c x d, d x b, b x c written out: np.cross is several times slower
        u1, u2, u3 = cy * dz - cz * dy, cz * dx - cx * dz, cx * dy - cy * dx
        v1, v2, v3 = dy * bz - dz * by, dz * bx - dx * bz, dx * by - dy * bx
        w1, w2, w3 = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
        det = bx * u1 + by * u2 + bz * u3
        bb = bx * bx + by * by + bz * bz
        cc = cx * cx + cy * cy + cz * cz
        dd = dx * dx + dy * dy + dz * dz
        good = np.abs(det) > degenerate_tolerance * np.sqrt(bb * cc * dd)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(good, 0.5 / det, np.nan)
        ox = (bb * u1 + cc * v1 + dd * w1) * inv
        oy = (bb * u2 + cc * v2 + dd * w2) * inv
        oz = (bb * u3 + cc * v3 + dd * w3) * inv
        sl = slice(s, s + chunk)
        centers[sl, 0] = ax + ox
        centers[sl, 1] = ay + oy
        centers[sl, 2] = az + oz
        radii[sl] = np.sqrt(ox * ox + oy * oy + oz * oz)
        ok[sl] = good

    starts = range(0, m, chunk)
    workers = min(len(starts), os.cpu_count() or 1)
    if workers > 1:  # numpy releases the GIL in these array operations
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(one_chunk, starts))
    else:
        for s in starts:
            one_chunk(s)
    return centers, radii, ok


def _sorted_corners(t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The four corner columns of ``t`` sorted per row (a five-comparison network)."""
    a, b, c, d = t.T
    a, b = np.minimum(a, b), np.maximum(a, b)
    c, d = np.minimum(c, d), np.maximum(c, d)
    a, c = np.minimum(a, c), np.maximum(a, c)
    b, d = np.minimum(b, d), np.maximum(b, d)
    b, c = np.minimum(b, c), np.maximum(b, c)
    return a, b, c, d


def hull_vertex_normals(
    points: np.ndarray, hull_facets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normal of the convex hull at each hull vertex.

    Parameters
    ----------
    points : (n, 3) float array
    hull_facets : (h, 3) int array

    Returns
    -------
    normals : (n, 3) float array
        Area-weighted average of the outward normals of the hull triangles around
        each hull vertex; zero for vertices not on the hull.
    on_hull : (n,) bool array
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    # the same triangles in one order, with their corners in one order: backends list
    # them differently, and the sums below must not depend on it
    hull_facets = np.sort(hull_facets, axis=1)
    hull_facets = hull_facets[np.lexsort(hull_facets.T[::-1])]
    p0 = points[hull_facets[:, 0]]
    fn = np.cross(points[hull_facets[:, 1]] - p0, points[hull_facets[:, 2]] - p0)
    # The centroid of all points is inside the hull: outward points away from it.
    centre = points.mean(axis=0)
    fc = (p0 + points[hull_facets[:, 1]] + points[hull_facets[:, 2]]) / 3.0
    sign = np.sign(np.einsum("ij,ij->i", fn, fc - centre))
    fn *= sign[:, None]
    normals = np.zeros((n, 3))
    for k in range(3):  # the three corners of each facet
        for c in range(3):
            normals[:, c] += np.bincount(hull_facets[:, k], weights=fn[:, c], minlength=n)
    on_hull = np.zeros(n, dtype=bool)
    on_hull[hull_facets.ravel()] = True
    length = row_norms(normals)
    normals[on_hull] /= np.where(length[on_hull] > 0, length[on_hull], 1.0)[:, None]
    return normals, on_hull
