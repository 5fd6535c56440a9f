"""One polyline type for the feature lines of meshes and of point clouds.

Conventions
-----------
* A :class:`Polyline` is a typed curve (``kind`` ``"ridge"`` or ``"ravine"``) through
  ``points`` (k, 3), k >= 2. A **closed** curve repeats its first point at the end
  (``closed`` is then True), as the edge chains of
  :func:`voroskel.mesh.adjacency.polylines` do.
* **Where it lies**: on a surface, ``faces`` (k,) are the triangles the points lie in
  and ``bary`` (k, 3) their barycentric coordinates there, so that the same curve can
  be placed on another embedding of the same triangles (:meth:`Polyline.placed`: the
  comparison judges a line found on a noisy mesh at the same coordinates on the clean
  one). ``index`` (k,) is the vertex (of the mesh, or the point of a cloud) each point
  was made from; a line through a cloud's points has ``index`` and no ``faces``.
* **Strength** (:func:`line_strength`): the per-point feature strength integrated over
  the curve's length, divided by the edge length ``h``: dimensionless, so a line keeps
  its strength when the model is scaled; a line one edge long at the seed threshold
  (strength 1) has strength 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

KINDS = ("ridge", "ravine")


@dataclass(frozen=True, eq=False)
class Polyline:
    """A typed feature curve (see the module conventions).

    Attributes
    ----------
    points : (k, 3) float array
    kind : {'ridge', 'ravine'}
    strength : float
        :func:`line_strength` (NaN when unknown, e.g. the paper's sharp skeletal edges).
    closed : bool
        The last point repeats the first.
    faces : (k,) int array, optional
        Triangle of the surface each point lies in.
    bary : (k, 3) float array, optional
        Barycentric coordinates of each point in its triangle.
    index : (k,) int array, optional
        The vertex or cloud point each point was made from.
    """

    points: np.ndarray
    kind: str
    strength: float = float("nan")
    closed: bool = False
    faces: np.ndarray | None = None
    bary: np.ndarray | None = None
    index: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"a polyline is a ridge or a ravine, not {self.kind!r}")

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """Length of the curve (mesh units)."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def placed(self, V: np.ndarray, F: np.ndarray | None = None) -> np.ndarray:
        """The points at the same places on another embedding ``V`` of the surface.

        With ``faces`` and ``bary``: ``bary`` combinations of the corners ``F[faces]``
        (``F`` the surface's triangles); otherwise the rows ``V[index]``.
        """
        if self.faces is not None and self.bary is not None and F is not None:
            corners = np.asarray(V)[np.asarray(F)[self.faces]]
            return np.einsum("kj,kjd->kd", self.bary, corners)
        if self.index is None:
            raise ValueError("this polyline records no place on a surface")
        return np.asarray(V)[self.index]


def line_strength(points: np.ndarray, strength: np.ndarray, h: float) -> float:
    """∫ strength ds / h along a polyline (trapezoids over its segments).

    Parameters
    ----------
    points : (k, 3) float array
    strength : (k,) float array
        Per point.
    h : float
        The edge length that makes the integral dimensionless.
    """
    if len(points) < 2 or not h > 0:
        return 0.0
    ds = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return float(np.sum(0.5 * (strength[1:] + strength[:-1]) * ds) / h)


def from_chain(V: np.ndarray, chain: np.ndarray, kind: str, F: np.ndarray | None = None,
               corner: np.ndarray | None = None, strength: float = float("nan")
               ) -> Polyline:
    """A polyline through the vertices ``chain`` of a mesh (an edge chain).

    Parameters
    ----------
    V : (n, 3) float array
    chain : (k,) int array
        Vertex indices; a closed chain repeats its first vertex.
    kind : {'ridge', 'ravine'}
    F : (f, 3) int array, optional
        The triangles; with ``corner``, each point is recorded in a triangle of its
        vertex (the vertex's barycentric coordinate 1).
    corner : (n, 2) int array, optional
        A triangle of every vertex and the vertex's corner in it
        (:func:`vertex_corners`).
    strength : float
    """
    chain = np.asarray(chain, dtype=np.int64)
    faces = bary = None
    if F is not None and corner is not None:
        faces = corner[chain, 0]
        bary = np.zeros((len(chain), 3))
        bary[np.arange(len(chain)), corner[chain, 1]] = 1.0
    return Polyline(points=np.asarray(V, dtype=np.float64)[chain], kind=kind,
                    strength=float(strength), closed=bool(len(chain) > 2
                                                          and chain[0] == chain[-1]),
                    faces=faces, bary=bary, index=chain)


def vertex_corners(F: np.ndarray, n: int) -> np.ndarray:
    """(n, 2): for every vertex, the first triangle it is a corner of and which corner
    (-1, 0 for a vertex of no triangle)."""
    out = np.full((n, 2), -1, dtype=np.int64)
    out[:, 1] = 0
    flat = np.asarray(F, dtype=np.int64).ravel()
    # the first occurrence of each vertex in the corner list
    v, first = np.unique(flat[::-1], return_index=True)
    pos = len(flat) - 1 - first
    out[v, 0], out[v, 1] = pos // 3, pos % 3
    return out


def as_edges(lines: Sequence[Polyline], points: Sequence[np.ndarray] | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The segments of some polylines as a mesh of edges, for the edge metrics.

    Parameters
    ----------
    lines : sequence of Polyline
    points : sequence of (k, 3) arrays, optional
        Positions to use instead of each line's own (e.g. :meth:`Polyline.placed`).

    Returns
    -------
    P : (p, 3) float array
        Every line's points, one after another.
    edges : (s, 2) int array
        Consecutive points of each line.
    ridge, ravine : (s,) bool arrays
        The segments of ridge and of ravine lines.
    """
    P, E, kinds = [], [], []
    start = 0
    for i, line in enumerate(lines):
        p = line.points if points is None else np.asarray(points[i], dtype=np.float64)
        k = len(p)
        P.append(p)
        idx = np.arange(start, start + k - 1)
        E.append(np.stack([idx, idx + 1], axis=1))
        kinds.append(np.full(k - 1, line.kind == "ridge"))
        start += k
    if not P:
        z = np.zeros(0, dtype=bool)
        return np.zeros((0, 3)), np.zeros((0, 2), dtype=np.int64), z, z.copy()
    ridge = np.concatenate(kinds)
    return np.concatenate(P), np.concatenate(E), ridge, ~ridge


def records(lines: Sequence[Polyline]) -> list[dict[str, object]]:
    """Each line's points, length, strength (None when unknown) and closedness, as the
    summaries record them."""
    return [{"points": len(x), "length": round(x.length, 6),
             "strength": round(x.strength, 4) if np.isfinite(x.strength) else None,
             "closed": x.closed} for x in lines]


def line_quality(lines: Sequence[Polyline], h: float) -> dict[str, float]:
    """Curve quality of some polylines, as :func:`voroskel.datasets.metrics.curve_quality`
    measures edge sets, in lengths rather than edges.

    Returns
    -------
    dict
        ``polylines``; ``median_length_h`` (median polyline length in units of ``h``);
        ``single_segment_share`` (share of polylines of one segment); ``branching_share``
        (share of the distinct curve points, by ``index``, where more than two curve
        pieces end or pass: a point inside a line counts two, an end one); NaN without
        lines.
    """
    nan = float("nan")
    if not lines:
        return {"polylines": 0, "median_length_h": nan, "single_segment_share": nan,
                "branching_share": nan}
    length = np.array([x.length for x in lines]) / h
    single = np.mean([len(x) == 2 for x in lines])
    branching = nan
    if all(x.index is not None for x in lines):
        parts, weight = [], []
        for x in lines:
            idx = x.index[:-1] if x.closed else x.index
            w = np.full(len(idx), 2)
            if not x.closed:
                w[0] = w[-1] = 1
            parts.append(idx)
            weight.append(w)
        idx, w = np.concatenate(parts), np.concatenate(weight)
        _, inv = np.unique(idx, return_inverse=True)
        deg = np.bincount(inv, weights=w)
        branching = float(np.mean(deg > 2))
    return {"polylines": len(lines), "median_length_h": float(np.median(length)),
            "single_segment_share": float(single), "branching_share": branching}
