"""Sharp creases of a noisy mesh: where two smooth sheets meet at an angle.

Conventions
-----------
* **What is measured**: a crease is a curve where the surface's normal jumps, the
  line where two smooth sheets meet at an angle (CAD edges, the rim of a lens, the
  seam of two fused spheres). Smooth curvature extrema (an ellipsoid's equator) are
  not creases; they belong to the crest detector.
* **Units**: every radius is a multiple of the noise-corrected mean edge length
  ``h_c`` (:func:`voroskel.robust.noise.estimate_noise`), so that nothing grows with the
  noise; positions are processed as ``(V - centre) / h_c``. The crease strength
  :attr:`Creases.strength` is a ratio of eigenvalues, without units.
* **Ridge / ravine**: on an outward-oriented mesh a **ridge** is a convex crease (the
  surface falls away on both sides, as along a box's edges) and a **ravine** a
  concave one (an inner corner). On an inverted mesh they swap.
* **Edges** are the given ``edges`` (OpenMesh order,
  :func:`voroskel.mesh.topology.edge_topology`): the masks index exactly those rows.

Method
------
Parameters are the fields of :class:`voroskel.params.CreaseParams`, named in ``code``.

1. **Normal voting** (:func:`pca_votes`, :func:`crease_strength`,
   :func:`crease_frames`): the PCA normal ``n_p`` of the area-weighted vertices within
   ``pca_radius`` of each vertex, then the tensor ``C_p = Σ A_q n_q n_qᵀ`` over the
   vertices ``q`` within ``vote_radius`` (``A_q`` the vertex area). With
   ``λ0 <= λ1 <= λ2`` its eigenvalues, the strength is
   ``m₂ = (λ1 - λ0) / (λ0 + λ1 + λ2)``: about 0 on a smooth sheet (one normal), large
   where two normals meet; subtracting ``λ0`` removes most of the isotropic noise
   floor. The eigenvector of ``λ0`` runs *along* the crease; the ball's mean normal,
   made orthogonal to it, is the normal, and their cross product the direction
   *across*. Vertices with ``m₂ > band_strength`` form the **band**.
2. **Wedge fit** (:func:`wedge_fits`): at every band vertex, heights ``z`` of the
   vertices within ``fit_radius`` over the tangent frame (``t`` across, ``s`` along),
   area-weighted least squares of the wedge ``z = c0 + c1 t + c2 |t - δ| + c3 s² +
   c4 s + c5 s t`` for every offset ``δ`` of the scan (``offset_range``,
   ``offset_step``), and of the quadric (``t²`` in place of ``|t - δ|``); an offset
   counts only with points on both of its sides. The best ``δ`` places the crease
   inside the band; ``c2 < 0`` there means convex. A vertex is a **candidate** when
   ``|δ|`` is at most ``max_offset`` of its local edge length (the crease passes
   through it) and the wedge fits better than the quadric (it is a crease, not a
   tight bend), or, where the fit has too few points to decide anything
   (``min_fit_points``), always, with ``δ = 0``; fits that leave no residual at all
   (``planar_rss``) are planar and never candidates.
3. **Non-maximum suppression**: a candidate goes when another one within
   ``nms_radius``, lying more across than along from it, is nearer its own crease
   (smaller ``|δ|`` relative to the local edge length).
4. **Crease edges**: mesh edges between candidates within ``along_cos`` (60 degrees)
   of the crease direction.
5. **Chains** (:mod:`voroskel.robust.curves`), ``passes`` times: bridge gaps of cost up
   to ``gap`` through the band, break full triangles and cycles of at most
   ``cycle_edges`` edges, prune spurs up to ``spur``. The cost of an edge is its
   length times ``1 + offset_cost (o0 + o1) + turn_cost (1 - cos)``, ``o`` the end
   points' ``|δ|`` over their local edge length and ``cos`` the edge's alignment with
   the crease: paths follow the crease vertices. Then hysteresis (a curve must reach
   ``m₂ > seed_strength`` somewhere) and pieces shorter than ``min_length`` go.
6. **Types**: ridge where the wedge slope ``c2``, averaged ``type_smoothing`` times
   over each vertex and its curve neighbours, is negative at the edge, ravine
   otherwise.
7. **Exact creases on clean meshes** (:func:`prefer_exact`, ours, after the study):
   the voting is made for noise and rounds off or breaks CAD creases near corners (the
   clean stepped block: recall 0.73). When the noise level is far below what an
   ``exact_angle`` dihedral angle could be confused with (:func:`exact_gate`), every
   edge whose dihedral angle exceeds ``exact_angle`` and ``exact_z`` standard
   deviations of its noise (:func:`dihedral_noise`) is a crease
   (:func:`exact_creases`, convex = ridge), in place of the voted edges near it,
   provided those edges form curves (:func:`single_edge_share` at most
   ``exact_max_single``; on clean scans they are scattered folds). Both gates are
   bands, not switches (:func:`exact_fade`): across ``exact_band`` either side of a
   gate only connected pieces of exact creases long enough (:func:`fade_length`)
   are used, so that no rounding-level change of the noise estimate changes the
   method. Measured (one-to-one typed F1, clean): block 0.87 -> 0.995, uneven block
   0.73 -> 0.98, mechpart 0.80 -> 0.90, fandisk 0.82 -> 0.91; smooth shapes
   unchanged. Used edge by edge on noisy meshes instead of behind the gate, it lost
   (block at 0.25 %: 0.88 -> 0.67; mechpart at 0.1 %: 0.77 -> 0.68).

The parameters are the robust crease study's (its PCA variant), chosen on the seed-0
noisy cases of lens, twin, mechpart, fandisk and block and held out on the rest; one
fixed set for every mesh, the only adaptive quantities being ``h_c`` and the local
edge length. The rules for degenerate fits (too few points, planar, one-sided
offsets) and for PCA balls without a plane are this port's: the study left them to
rounding. Measured one-to-one typed F1 (crease only; lens, twin's ravine, mechpart,
fandisk, block, block_irregular; 3 seeds): 0.89 clean, 0.87 at 0.1 %, 0.84 at
0.25 %, 0.69 at 0.5 %, 0.45 at 1 % noise (of the bounding-box diagonal).

Cost: the PCA and voting balls come from one KD-tree pair query at the larger radius,
filtered for the smaller (:func:`pairs_within`); the wedge fits query the band's balls,
the suppression the candidates'. Sums over balls are sparse products; eigenvalues are
in closed form and every small system is solved without LAPACK
(:mod:`voroskel.robust.linalg`: the same rounding on every machine); the offset scan
costs one pass over the fit pairs for all offsets at once (:func:`fit_wedges`); the
chain clean-up searches all chain ends at once.

Examples
--------
>>> from voroskel.datasets import shapes
>>> from voroskel.mesh.adjacency import Topology
>>> from voroskel.robust.noise import estimate_noise
>>> V, F, _ = shapes.lens(n_rings=24, n_around=96)
>>> mesh = Topology.from_arrays(V, F)
>>> found = detect_creases(mesh, estimate_noise(mesh))
>>> int(found.ridge.sum()), int(found.ravine.sum())  # the rim: 96 edges, convex
(96, 0)
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from voroskel.mesh.adjacency import hysteresis, polylines, ring_average
from voroskel.mesh.orientation import face_normals, row_norms
from voroskel.mesh.topology import connected_labels
from voroskel.params import CreaseParams
from voroskel.robust import curves
from voroskel.robust.linalg import outer6, solve_spd, sym3_eigenvalues, sym3_eigenvector
from voroskel.robust.noise import NoiseEstimate

if TYPE_CHECKING:
    from voroskel.mesh.adjacency import Topology

#: Centres per block of the offset scan's last step (its terms are K x 6 per centre): the
#: size of the temporaries only, not the result.
_WEDGE_BLOCK = 1024

@dataclass(frozen=True)
class Creases:
    """The sharp creases of one mesh (see the module conventions).

    Attributes
    ----------
    ridge, ravine : (m,) bool arrays
        Convex and concave crease edges, per row of the given ``edges``: clean curves.
    strength : (n,) float array
        The crease measure m₂ of every vertex (0 … 1).
    crease_vertices : (n,) bool array
        The vertices on a ridge or ravine edge.
    candidates : (n,) bool array
        The vertices the wedge fits placed a crease on, after the suppression (before
        the chains were cleaned).
    timings : dict
        Seconds per step.
    shift : (n, 3) float array, optional
        Per band vertex, the step ``δ`` across the crease to the kink of its best wedge
        (mesh units, in the tangent plane; 0 elsewhere): where the crease through that
        vertex really lies.
    exact : (n,) bool array, optional
        The vertices of the exact creases used (:func:`prefer_exact`): on their crease.
    """

    ridge: np.ndarray
    ravine: np.ndarray
    strength: np.ndarray
    crease_vertices: np.ndarray
    candidates: np.ndarray
    timings: dict[str, float] = field(default_factory=dict, compare=False)
    shift: np.ndarray | None = field(default=None, compare=False)
    exact: np.ndarray | None = field(default=None, compare=False)


@dataclass(frozen=True)
class WedgeFits:
    """Best wedge fits at some vertices (in units of h_c).

    Attributes
    ----------
    offset : (k,) float array
        The ``δ`` of the best wedge.
    slope : (k,) float array
        Its ``c2``: negative where the crease is convex.
    rss_wedge, rss_quadric : (k,) float arrays
        Weighted residuals of the best wedge and of the quadric.
    weight : (k,) float array
        Total weight of each fit.
    count : (k,) int array
        Points of each fit.
    """

    offset: np.ndarray
    slope: np.ndarray
    rss_wedge: np.ndarray
    rss_quadric: np.ndarray
    weight: np.ndarray
    count: np.ndarray


def detect_creases(mesh: Topology, noise: NoiseEstimate,
                   params: CreaseParams | None = None) -> Creases:
    """Sharp creases of an outward-oriented, possibly noisy mesh (see the module conventions).

    Parameters
    ----------
    mesh : Topology
        The mesh, its edges in OpenMesh order (:mod:`voroskel.mesh.topology`): the masks
        index ``mesh.ev``.
    noise : NoiseEstimate
        Of this mesh (:func:`voroskel.robust.noise.estimate_noise`).
    params : CreaseParams, optional
        Default: ``CreaseParams()``. Thresholds are used as given (the sensitivity is
        applied by :meth:`voroskel.params.RobustParams.scaled`).

    Returns
    -------
    Creases
        Timings (s) under ``"normals"`` (PCA normals), ``"voting"``, ``"wedge"``,
        ``"candidates"`` (offset test, suppression, crease edges), ``"chains"`` and
        ``"types"``.
    """
    p = params or CreaseParams()
    clock = _Clock()
    V, F, edges = mesh.V, mesh.F, mesh.ev
    n = len(V)
    none = np.zeros(len(edges), dtype=bool)
    if n == 0 or len(F) == 0 or noise.h_c <= 0:
        return Creases(none, none.copy(), np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))
    X = (V - V.mean(axis=0)) / noise.h_c
    area, vn = mesh.vertex_areas / noise.h_c**2, mesh.vertex_normals
    L = mesh.edge_lengths
    # relative to the mean: noise inflates both alike
    local = local_edge_length(edges, L, n, p.local_length_rounds, mesh.ring) / L.mean()
    tree = cKDTree(X, balanced_tree=False, compact_nodes=False)
    # one query for both balls: the smaller one's pairs are the larger one's filtered
    wide = max(p.pca_radius, p.vote_radius)
    pairs = tree.query_pairs(wide, output_type="ndarray")

    def ball(radius: float) -> np.ndarray:
        return pairs if radius == wide else pairs_within(X, pairs, radius)

    votes, normals = pca_votes(X, F, area, vn, tree, p.pca_radius, ball(p.pca_radius),
                               p.collinear)
    clock.lap("normals")
    # the voting tensors and, beside them, the balls' mean normals
    sums = ball_sums(tree, p.vote_radius, np.concatenate([votes, area[:, None] * normals],
                                                         axis=1), ball(p.vote_radius))
    C, mean_normal = sums[:, :6], sums[:, 6:]
    strength = crease_strength(C)
    band = strength > p.band_strength
    bidx = np.flatnonzero(band)
    frame = np.zeros((n, 3, 3))  # only the band needs one
    frame[bidx] = crease_frames(C[bidx], mean_normal[bidx], vn[bidx])
    clock.lap("voting")
    fits = wedge_fits(X, frame[bidx], area, tree, bidx, p)
    clock.lap("wedge")
    offset = np.zeros(n)
    slope = np.zeros(n)
    offset[bidx], slope[bidx] = fits.offset, fits.slope
    rel = np.abs(offset) / local  # how far off its crease a vertex is, in its own edges
    cand = np.zeros(n, dtype=bool)
    few = fits.count < p.min_fit_points  # nothing to test: on its crease, as the band says
    rel[bidx[few]] = 0.0
    cand[bidx] = few | ((rel[bidx] <= p.max_offset) & (fits.rss_wedge < fits.rss_quadric)
                        & (fits.rss_quadric > p.planar_rss * fits.weight))
    cand &= suppress_non_maxima(X, frame, -rel, cand, p.nms_radius)
    along = np.where(band[:, None], frame[:, :, 0], 0.0)
    sel, cost = crease_edges(X, edges, along, cand, rel, p)
    clock.lap("candidates")
    sel = clean_chains(sel, X, mesh, cand, band, cost, along, p)
    strong = sel & ((strength[edges[:, 0]] > p.seed_strength)
                    | (strength[edges[:, 1]] > p.seed_strength))
    sel = hysteresis(edges, strong, sel, n)
    sel = curves.drop_short(sel, X, edges, p.min_length)
    clock.lap("chains")
    convex = convex_edges(edges, sel, slope, n, p.type_smoothing)
    ridge, ravine = sel & convex, sel & ~convex
    on = np.zeros(n, dtype=bool)
    on[edges[sel].ravel()] = True
    clock.lap("types")
    shift = np.zeros((n, 3))
    fitted = bidx[~few]
    shift[fitted] = (offset[fitted] * noise.h_c)[:, None] * frame[fitted, :, 1]
    return Creases(ridge=ridge, ravine=ravine, strength=strength, crease_vertices=on,
                   candidates=cand, timings=clock.laps, shift=shift)


class _Clock:
    """Seconds between successive laps."""

    def __init__(self) -> None:
        self.t = time.perf_counter()
        self.laps: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.laps[name] = now - self.t
        self.t = now


def local_edge_length(edges: np.ndarray, L: np.ndarray, n: int, rounds: int,
                      ring: sp.csr_matrix | None = None) -> np.ndarray:
    """Mean length of each vertex's edges, averaged ``rounds`` times over its 1-ring.

    Parameters
    ----------
    edges : (m, 2) int array
    L : (m,) float array
        Edge lengths.
    n : int
    rounds : int
        Averaging rounds (each over the vertex and its neighbours).
    ring : sparse matrix, optional
        :func:`voroskel.mesh.adjacency.ring_matrix` of ``edges``, if at hand.

    Returns
    -------
    (n,) float array
        (The mean edge length where a vertex has no edges.)
    """
    deg = np.bincount(edges.ravel(), minlength=n)
    total = np.bincount(edges[:, 0], L, n) + np.bincount(edges[:, 1], L, n)
    out = np.where(deg > 0, total / np.maximum(deg, 1), L.mean() if len(L) else 0.0)
    return ring_average(edges, out, n, rounds, ring)


def ball_sums(tree: cKDTree, radius: float, Q: np.ndarray,
              pairs: np.ndarray | None = None) -> np.ndarray:
    """``Σ_{|x_j - x_i| <= radius} Q_j`` for every point ``i`` of the tree.

    Parameters
    ----------
    tree : cKDTree
        Of the points.
    radius : float
    Q : (n, k) float array
    pairs : (m, 2) int array, optional
        ``tree.query_pairs(radius)`` as an array, if known (or :func:`pairs_within` of a
        larger radius' pairs: the same pairs in the same order).

    Returns
    -------
    (n, k) float array
    """
    n = tree.n
    if pairs is None:
        pairs = tree.query_pairs(radius, output_type="ndarray")
    pairs = pairs.astype(np.int32)
    # each pair once; the sparse product in both directions, plus the point itself
    up = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return up @ Q + up.T @ Q + Q


def pairs_within(X: np.ndarray, pairs: np.ndarray, radius: float) -> np.ndarray:
    """The pairs, in order, whose points are within ``radius`` (Euclidean).

    Kept where ``(d_x² + d_y²) + d_z² <= radius²``, ``d`` the difference of the two
    points: the sum and the test ``cKDTree.query_pairs`` makes, and its pairs come in
    the same order whatever the radius (a depth-first walk of the same tree). So the
    pairs of a larger radius filtered here are those of ``query_pairs(radius)``, in its
    order (tested, exact ties included), for the cost of one pass over them.

    Parameters
    ----------
    X : (n, 3) float array
        The tree's points.
    pairs : (m, 2) int array
        ``query_pairs`` of a radius at least ``radius``.
    radius : float

    Returns
    -------
    (k, 2) int array
    """
    a, b = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    d2 = np.zeros(len(pairs))
    for c in range(3):  # column by column: gathers from one contiguous column are faster
        col = np.ascontiguousarray(X[:, c])
        d = col[a] - col[b]
        d2 += d * d
    return pairs[d2 <= radius * radius]


def pca_votes(X: np.ndarray, F: np.ndarray, area: np.ndarray, vn: np.ndarray,
              tree: cKDTree, radius: float, pairs: np.ndarray | None, collinear: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's vote ``A_p n_p n_pᵀ``, ``n_p`` its PCA normal, and that normal.

    The PCA normal is the least principal axis of the area-weighted points within
    ``radius``. Where those points are nearly collinear (a vertex of an uneven mesh
    whose ball holds one to three vertices: no plane), the vertex votes with its
    triangles instead, ``Σ_f (A_f / 3) n_f n_fᵀ`` (on a crease, both sheets' normals).

    Parameters
    ----------
    X : (n, 3) float array
        Points, centred and in units of the radius' scale (the covariance is taken
        from raw moments, which a far origin would cancel).
    F : (f, 3) int array
    area : (n,) float array
        Vertex areas.
    vn : (n, 3) float array
        Unit vertex normals of the mesh: the outward side of each PCA normal.
    tree : cKDTree
        Of ``X``.
    radius : float
    pairs : (m, 2) int array, optional
        The pairs within ``radius``, if known (see :func:`ball_sums`).
    collinear : float
        Balls with ``lambda1 <= collinear lambda2`` vote with their triangles.

    Returns
    -------
    votes : (n, 6) float array
        Components xx, yy, zz, xy, xz, yz.
    normals : (n, 3) float array
        The PCA normals, on the side of ``vn`` (``vn`` itself where the ball is flat).
    """
    Q = np.concatenate([area[:, None], area[:, None] * X, area[:, None] * outer6(X)], axis=1)
    S = ball_sums(tree, radius, Q, pairs)
    W = np.maximum(S[:, 0], 1e-300)
    mean = S[:, 1:4] / W[:, None]
    cov = S[:, 4:] / W[:, None] - outer6(mean)
    lam = sym3_eigenvalues(cov)
    normals = sym3_eigenvector(cov, lam[:, 0])
    normals *= np.where(np.einsum("ij,ij->i", normals, vn) < 0, -1.0, 1.0)[:, None]
    votes = area[:, None] * outer6(normals)
    flat = np.flatnonzero(lam[:, 1] <= collinear * np.maximum(lam[:, 2], 1e-300))
    if len(flat):
        on = np.isin(F, flat).any(axis=1)
        fn = face_normals(X, F[on])
        fa = row_norms(fn)
        fv = outer6(fn / np.maximum(fa, 1e-300)[:, None]) * (fa / 6.0)[:, None]  # A_f / 3
        own = np.zeros((len(X), 6))
        for k in range(3):
            for c in range(6):
                own[:, c] += np.bincount(F[on, k], fv[:, c], minlength=len(X))
        votes[flat] = own[flat]
        normals[flat] = vn[flat]
    return votes, normals


def crease_strength(C: np.ndarray) -> np.ndarray:
    """The crease measure ``m₂ = (λ1 - λ0) / (λ0 + λ1 + λ2)`` of voting tensors.

    Parameters
    ----------
    C : (n, 6) float array
        Voting tensors (:func:`ball_sums` of :func:`pca_votes`).

    Returns
    -------
    (n,) float array
        0 … 1.
    """
    lam = np.maximum(sym3_eigenvalues(C), 0.0)
    total = lam.sum(axis=1)
    return np.where(total > 0, (lam[:, 1] - lam[:, 0]) / np.where(total > 0, total, 1.0), 0.0)


def crease_frames(C: np.ndarray, mean_normal: np.ndarray, vn: np.ndarray) -> np.ndarray:
    """Frames of voting tensors: along the crease, across it, the outward normal.

    The crease runs along the eigenvector of the smallest eigenvalue ``λ0`` (the
    normals of both sheets are orthogonal to it; on a band vertex ``λ0`` is well
    apart from ``λ1``). The normal is the ball's mean normal made orthogonal to it,
    not the eigenvector of ``λ2``: that one is the bisector of the two sheets' normals
    only for creases flatter than 90 degrees, the direction across for sharper ones,
    and either at 90 degrees, where rounding alone would choose (measured: crease
    types of the uneven block flipping with the processor's BLAS kernels).

    Parameters
    ----------
    C : (k, 6) float array
        Voting tensors.
    mean_normal : (k, 3) float array
        Area-weighted sums of the (outward) PCA normals over the same balls.
    vn : (k, 3) float array
        Outward unit vertex normals, where the mean normal vanishes.

    Returns
    -------
    (k, 3, 3) float array
        Columns along, across, normal; right-handed (``along = across × normal``).
    """
    along = sym3_eigenvector(C, sym3_eigenvalues(C)[:, 0])
    m = np.where((row_norms(mean_normal) > 0)[:, None], mean_normal, vn)
    normal = m - np.einsum("ij,ij->i", m, along)[:, None] * along
    normal /= np.maximum(row_norms(normal), 1e-300)[:, None]
    across = np.cross(normal, along)
    return np.stack([along, across, normal], axis=2)


def wedge_fits(X: np.ndarray, frame: np.ndarray, area: np.ndarray, tree: cKDTree,
               centres: np.ndarray, params: CreaseParams) -> WedgeFits:
    """Best wedge and quadric fits around ``centres`` (see the module's method, step 2).

    Parameters
    ----------
    X : (n, 3) float array
        Points in units of h_c.
    frame : (k, 3, 3) float array
        Frame of each centre (columns along, across, normal).
    area : (n,) float array
        Weights of the points.
    tree : cKDTree
        Of ``X``.
    centres : (k,) int array
    params : CreaseParams
        ``fit_radius`` and the offset scan's.

    Returns
    -------
    WedgeFits
    """
    k = len(centres)
    if k == 0:
        z = np.zeros(0)
        return WedgeFits(z, z, z, z, z, np.zeros(0, dtype=np.int64))
    pairs = cKDTree(X[centres]).sparse_distance_matrix(tree, params.fit_radius,
                                                       output_type="ndarray")
    row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    d = X[col] - X[centres[row]]
    s = np.einsum("ij,ij->i", d, frame[row, :, 0])
    t = np.einsum("ij,ij->i", d, frame[row, :, 1])
    z = np.einsum("ij,ij->i", d, frame[row, :, 2])
    return fit_wedges(row, t, s, z, area[col], k, params)


def fit_wedges(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray, w: np.ndarray,
               k: int, params: CreaseParams) -> WedgeFits:
    """Best wedge (over the offset scan) and quadric fits of heights over tangent frames.

    The five terms ``1, t, s², s, s t`` are shared; the sixth (``|t - δ|`` or ``t²``)
    enters by a rank-one update of their fit: with ``G`` their Gram matrix, ``β`` their
    coefficients and ``g = Σ w x u``, the residual drops by ``(Σ w u z - gᵀβ)² / (Σ w u²
    - gᵀ G⁻¹ g)``. The sums with ``|t - δ|`` for all offsets at once come from prefix
    sums over t-cells one offset step wide: ``Σ q |t - δ| = Σ q (t - δ) - 2 Σ_{t<δ} q
    (t - δ)``. So the scan costs one pass over the points, not one per offset.

    Parameters
    ----------
    row : (p,) int array
        The centre (0 … k-1) of every point.
    t, s, z : (p,) float arrays
        Coordinates across, along and height over the centre's tangent plane (h_c).
    w : (p,) float array
        Point weights.
    k : int
    params : CreaseParams
        ``offset_range``, ``offset_step`` and ``ridge``.

    Returns
    -------
    WedgeFits
    """
    half = round(params.offset_range / params.offset_step)
    offsets = params.offset_step * np.arange(-half, half + 1)
    K = len(offsets)
    m = _wedge_sums(row, t, s, z, w, k, offsets, params.offset_step)
    G = np.moveaxis(m.G, 0, -1)  # (5, 5, k): the batch last, as solve_spd wants it
    reg = params.ridge * np.maximum(np.einsum("aak->k", G) / 5.0, 1e-300)
    bx = m.bx
    beta = solve_spd(G, bx.T[:, None, :], reg)[:, 0].T  # (k, 5)
    weight = m.w
    rss_x = np.maximum(m.wzz - np.einsum("ka,ka->k", bx, beta), 0.0)

    def update(g: np.ndarray, uz: np.ndarray, uu: np.ndarray, rows: slice = slice(None)
               ) -> tuple[np.ndarray, np.ndarray]:
        """Residual and coefficient of a sixth term: g (k, M, 5), uz and uu (k, M), for
        the centres ``rows``."""
        r = uz - np.einsum("kma,ka->km", g, beta[rows])
        gi = solve_spd(G[:, :, rows], np.transpose(g, (2, 1, 0)), reg[rows])  # G^-1 g
        den = uu - np.einsum("kma,amk->km", g, gi)
        ok = den > 1e-12 * np.maximum(uu, 1e-300)  # else the term adds nothing new
        c = np.where(ok, r / np.where(ok, den, 1.0), 0.0)
        return np.maximum(rss_x[rows, None] - c * r, 0.0), c

    rss_q = update(m.g_q[:, None, :], m.wzt2[:, None], m.wt4[:, None])[0]
    # prefix sums over t-cells: cell c holds offsets[c-1] <= t < offsets[c]
    below, below_t = m.cells[0, :, :K], m.cells[1, :, :K]
    total, total_t = m.cells[0, :, K], m.cells[1, :, K]
    dl = offsets[None, :, None]
    uu = (m.wt2[:, None] - 2.0 * offsets[None, :] * m.wt[:, None]
          + offsets[None, :] ** 2 * weight[:, None])
    best = np.empty(k, dtype=np.int64)
    slope, rss_wedge = np.empty(k), np.empty(k)
    for a in range(0, k, _WEDGE_BLOCK):  # blocks of centres: the (k, K, 6) terms stay small
        b = slice(a, min(a + _WEDGE_BLOCK, k))
        absdev = ((total_t[b, None, :] - dl * total[b, None, :])
                  - 2.0 * (below_t[b] - dl * below[b]))
        rss_w, c2 = update(absdev[:, :, :5], absdev[:, :, 5], uu[b], b)
        # a wedge needs points on both sides of its offset: else |t - δ| is linear in t,
        # the fit is the plain 5-term one, and only rounding would tell the offsets apart
        side = below[b, :, 0]
        rss_w = np.where((side > 0) & (side < total[b, None, 0]), rss_w, np.inf)
        pick = np.argmin(rss_w, axis=1)
        at = np.arange(len(pick))
        best[b], slope[b], rss_wedge[b] = pick, c2[at, pick], rss_w[at, pick]
    return WedgeFits(offset=offsets[best], slope=slope, rss_wedge=rss_wedge,
                     rss_quadric=rss_q[:, 0], weight=weight, count=m.count)


@dataclass
class _WedgeSums:
    """The per-centre sums of :func:`fit_wedges` (``w`` the weights, ``b`` the five
    shared terms ``1, t, s², s, s t``): ``G`` (k, 5, 5) of ``w b_a b_b``, ``bx`` (k, 5)
    of ``w b_a z``, ``w``, ``wzz`` of ``w z z``, ``g_q`` (k, 5) of ``w b_a t²``, ``wzt2``,
    ``wt4``, ``wt2``, ``wt`` of ``w z t²``, ``w t² t²``, ``w t²``, ``w t``, the point
    ``count``, and ``cells`` (2, k, K + 1, 6): up to each t-cell (cell c holds
    ``offsets[c-1] <= t < offsets[c]``; a running sum over the cells) the sums of ``q``
    (``cells[0]``) and ``q t`` (``cells[1]``) for ``q`` = ``w b_0 … w b_4, w z``."""

    G: np.ndarray
    bx: np.ndarray
    w: np.ndarray
    wzz: np.ndarray
    g_q: np.ndarray
    wzt2: np.ndarray
    wt4: np.ndarray
    wt2: np.ndarray
    wt: np.ndarray
    count: np.ndarray
    cells: np.ndarray


def _wedge_sums(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray,
                w: np.ndarray, k: int, offsets: np.ndarray, step: float) -> _WedgeSums:
    """:class:`_WedgeSums` by bincounts over the points (``offsets`` ``step`` apart)."""
    K = len(offsets)

    def sums(values: np.ndarray) -> np.ndarray:
        return np.bincount(row, values, minlength=k)

    base = (np.ones_like(t), t, s * s, s, s * t)
    wb = [w * b for b in base]
    G = np.empty((k, 5, 5))
    for a in range(5):
        for b in range(a, 5):
            G[:, a, b] = G[:, b, a] = sums(wb[a] * base[b])
    t2 = t * t
    cell = np.clip(np.floor((t - offsets[0]) / step).astype(np.int64) + 1, 0, K)
    key = row * (K + 1) + cell
    cells = np.empty((2, k, K + 1, 6))
    for c, qc in enumerate([*wb, w * z]):
        for j, v in enumerate((qc, qc * t)):
            cells[j, :, :, c] = np.cumsum(
                np.bincount(key, v, minlength=k * (K + 1)).reshape(k, K + 1), axis=1)
    return _WedgeSums(G=G, bx=np.stack([sums(q * z) for q in wb], axis=1), w=sums(w),
                      wzz=sums(w * z * z), g_q=np.stack([sums(q * t2) for q in wb], axis=1),
                      wzt2=sums(w * z * t2), wt4=sums(w * t2 * t2), wt2=sums(w * t2),
                      wt=sums(w * t), count=np.bincount(row, minlength=k), cells=cells)


def suppress_non_maxima(X: np.ndarray, frame: np.ndarray, score: np.ndarray,
                        cand: np.ndarray, radius: float) -> np.ndarray:
    """Candidates that no better candidate beats from across (see the method, step 3).

    Parameters
    ----------
    X : (n, 3) float array
    frame : (n, 3, 3) float array
        Columns along, across, normal.
    score : (n,) float array
        Higher is better; ties go to the lower index.
    cand : (n,) bool array
    radius : float

    Returns
    -------
    (n,) bool array
        False for the candidates that lose (True elsewhere).
    """
    idx = np.flatnonzero(cand)
    keep = np.ones(len(X), dtype=bool)
    if len(idx) < 2:
        return keep
    pairs = cKDTree(X[idx]).query_pairs(radius, output_type="ndarray")
    a = idx[np.r_[pairs[:, 0], pairs[:, 1]]]
    b = idx[np.r_[pairs[:, 1], pairs[:, 0]]]
    d = X[b] - X[a]
    across = (np.abs(np.einsum("ij,ij->i", d, frame[a, :, 1]))
              >= np.abs(np.einsum("ij,ij->i", d, frame[a, :, 0])))
    beaten = across & ((score[b] > score[a]) | ((score[b] == score[a]) & (b < a)))
    keep[a[beaten]] = False
    return keep


def crease_edges(X: np.ndarray, edges: np.ndarray, along: np.ndarray, cand: np.ndarray,
                 rel_offset: np.ndarray, params: CreaseParams
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Edges between candidates that run along the crease, and every edge's path cost.

    Parameters
    ----------
    X : (n, 3) float array
    edges : (m, 2) int array
    along : (n, 3) float array
        Crease direction per vertex (sign free; zero off the band).
    cand : (n,) bool array
        Candidates (in the band).
    rel_offset : (n,) float array
        ``|δ|`` over the local edge length.
    params : CreaseParams
        ``along_cos``, ``offset_cost``, ``turn_cost``.

    Returns
    -------
    sel : (m,) bool array
    cost : (m,) float array
        ``L (1 + offset_cost (o0 + o1) + turn_cost (1 - cos))`` between band vertices,
        infinite elsewhere.
    """
    inner = np.flatnonzero(np.any(along[edges[:, 0]] != 0, axis=1)
                           & np.any(along[edges[:, 1]] != 0, axis=1))  # both ends in the band
    e0, e1 = edges[inner, 0], edges[inner, 1]
    d = X[e1] - X[e0]
    L = row_norms(d)
    a0, a1 = along[e0], along[e1]
    a = a0 + np.where(np.einsum("ij,ij->i", a0, a1) < 0, -1.0, 1.0)[:, None] * a1
    a /= np.maximum(row_norms(a)[:, None], 1e-300)
    cos = np.abs(np.einsum("ij,ij->i", d, a)) / np.maximum(L, 1e-300)
    sel = np.zeros(len(edges), dtype=bool)
    sel[inner] = cand[e0] & cand[e1] & (cos >= params.along_cos)
    cost = np.full(len(edges), np.inf)  # no path leaves the band
    cost[inner] = L * (1.0 + params.offset_cost * (rel_offset[e0] + rel_offset[e1])
                       + params.turn_cost * (1.0 - cos))
    return sel, cost


def clean_chains(sel: np.ndarray, X: np.ndarray, mesh: Topology, cand: np.ndarray,
                 band: np.ndarray, cost: np.ndarray, along: np.ndarray, params: CreaseParams
                 ) -> np.ndarray:
    """Bridge, break triangles and short cycles, prune spurs; ``params.passes`` times.

    Parameters
    ----------
    sel : (m,) bool array
        Crease edges.
    X : (n, 3) float array
        Points in units of h_c.
    mesh : Topology
        Its edges and edge faces.
    cand : (n,) bool array
        Candidates (bridges start and end there, and at the curves' vertices after
        the first pass).
    band : (n,) bool array
        Where bridges may pass.
    cost : (m,) float array
    along : (n, 3) float array
        Crease direction.
    params : CreaseParams

    Returns
    -------
    (m,) bool array
    """
    edges, p = mesh.ev, params
    for k in range(p.passes):
        kept = cand.copy()
        if k:  # the curves' vertices, bridged in from outside the candidates
            kept[edges[sel].ravel()] = True
        sel = curves.bridge_gaps(sel, X, edges, kept, band, cost, p.gap, along,
                                 ahead_cos=p.bridge_cos, loop_gap=p.loop_gap)
        sel = curves.break_triangles(sel, mesh.face_edges, cost)
        sel = curves.break_short_cycles(sel, edges, cost, p.cycle_edges)
        sel = curves.prune_spurs(sel, X, edges, p.spur, p.spur_rounds)
    return sel


def convex_edges(edges: np.ndarray, sel: np.ndarray, slope: np.ndarray, n: int,
                 rounds: int) -> np.ndarray:
    """Edges where the wedge slope, averaged along the curves, is negative (convex).

    Parameters
    ----------
    edges : (m, 2) int array
    sel : (m,) bool array
        The curves.
    slope : (n,) float array
        Wedge slope ``c2`` per vertex.
    n : int
    rounds : int
        Averaging rounds.

    Returns
    -------
    (m,) bool array
    """
    x = ring_average(edges[sel], slope, n, rounds)
    return x[edges[:, 0]] + x[edges[:, 1]] < 0


def dihedral_noise(V: np.ndarray, F: np.ndarray, edge_faces: np.ndarray,
                   sigma: float) -> np.ndarray:
    """Standard deviation (radians) of each edge's dihedral angle under vertex noise.

    Moving vertex ``i`` of a triangle by ``d`` along its normal tilts the normal by
    ``d / height_i``; with independent noise of standard deviation ``sigma`` the tilt's
    variance is ``sigma² Σ_i 1 / height_i²``, and the dihedral angle of an edge takes
    half of each of its two faces' (about ``2 sigma / h`` for equilateral triangles of
    side ``h``). Edges with one face get infinity (they never count).

    Parameters
    ----------
    V, F : arrays
    edge_faces : (m, 2) int array
        Face per side of each edge, -1 for none.
    sigma : float
        Noise per coordinate (:func:`voroskel.robust.noise.estimate_noise`).

    Returns
    -------
    (m,) float array
    """
    both = (edge_faces >= 0).all(axis=1)
    f = edge_faces[both]
    # only the faces of these edges (exact_creases asks for its few candidates)
    need = np.zeros(len(F), dtype=bool)
    need[f.ravel()] = True
    where = np.cumsum(need) - 1
    P = V[F[need]]
    e = np.roll(P, -1, axis=1) - np.roll(P, 1, axis=1)  # the edge opposite each corner
    area2 = row_norms(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    with np.errstate(divide="ignore", invalid="ignore"):
        # height_i = 2A / |opposite edge|: 1 / height_i² = |e_i|² / (2A)²
        g = np.einsum("fij,fij->f", e, e) / area2**2
    g = np.where(np.isfinite(g), g, np.inf)
    out = np.full(len(edge_faces), np.inf)
    out[both] = sigma * np.sqrt(0.5 * (g[where[f[:, 0]]] + g[where[f[:, 1]]]))
    return out


def exact_creases(mesh: Topology, sigma: float, params: CreaseParams
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Edges whose dihedral angle is a crease beyond doubt: ridge and ravine masks.

    An edge counts when its dihedral angle exceeds ``exact_angle`` and ``exact_z``
    times :func:`dihedral_noise`: on a clean mesh these are exactly the CAD creases,
    which the voting of :func:`detect_creases` (made for noise) may round off or break
    near corners; with noise the second bound closes the gate edge by edge, and the
    voting takes over. Convex (the opposite vertex below the other face's plane,
    outward orientation) is a ridge.

    Parameters
    ----------
    mesh : Topology
        An outward-oriented mesh.
    sigma : float
        Noise per coordinate.
    params : CreaseParams
        ``exact_angle`` and ``exact_z``.

    Returns
    -------
    ridge, ravine : (m,) bool arrays
    """
    V, F, edges, edge_faces = mesh.V, mesh.F, mesh.ev, mesh.ef
    n = mesh.face_normals
    norm = row_norms(n)
    ok_f = norm > 0
    n = n / np.where(ok_f, norm, 1.0)[:, None]
    both = (edge_faces >= 0).all(axis=1)
    f0 = np.where(both, edge_faces[:, 0], 0)
    f1 = np.where(both, edge_faces[:, 1], 0)
    both &= ok_f[f0] & ok_f[f1]
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", n[f0], n[f1]), -1.0, 1.0))
    # the noise bound and the side only where the angle bound holds: few edges
    cand = np.flatnonzero(both & (angle > np.radians(params.exact_angle)))
    cand = cand[angle[cand] > params.exact_z * dihedral_noise(V, F, edge_faces[cand], sigma)]
    # convex when the vertex of face 1 off the edge lies below face 0's plane
    off = F[f1[cand]].sum(axis=1) - edges[cand].sum(axis=1)
    below = np.einsum("ij,ij->i", V[off] - V[edges[cand, 0]], n[f0[cand]]) < 0
    ridge = np.zeros(len(edges), dtype=bool)
    ravine = np.zeros(len(edges), dtype=bool)
    ridge[cand[below]] = True
    ravine[cand[~below]] = True
    return ridge, ravine


def exact_gate(params: CreaseParams) -> float:
    """The noise level ``sigma / h_c`` up to which exact creases are taken whole.

    Where ``exact_z`` typical noise deviations of a dihedral angle (``2 sigma / h``)
    stay below half of ``exact_angle``, every crease of that angle passes the edge test
    of :func:`exact_creases` whole (0.0218 at the defaults). Between clean and noisy the
    edge test passes pieces of creases, and pieces displace the voting's whole curves
    (measured: the block at 0.25 % noise, F1 0.88 -> 0.67).
    """
    return float(np.radians(params.exact_angle) / 2.0 / (2.0 * params.exact_z))


def band_position(x: float, gate: float, band: float) -> float:
    """Where ``x`` lies in the band ``[gate / band, gate * band]``, on a log scale.

    0 at and below the band, 1 at and above it, 0.5 at the gate itself; with
    ``band == 1`` a step at the gate (0 up to it, 1 beyond).
    """
    if band <= 1.0 or gate <= 0.0:
        return 0.0 if x <= gate else 1.0
    if x <= gate / band:
        return 0.0
    if x >= gate * band:
        return 1.0
    return 0.5 * (1.0 + float(np.log(x / gate)) / float(np.log(band)))


def exact_fade(noise: NoiseEstimate, single_share: float, params: CreaseParams) -> float:
    """How far the exact creases have faded: 0 used whole, 1 not at all.

    The larger of the noise level's position in the band around :func:`exact_gate`
    and the single-edge share's position in the band around ``exact_max_single``
    (:func:`band_position`, both bands ``exact_band`` wide).
    """
    if not noise.h_c > 0:
        return 1.0
    return max(band_position(noise.sigma / noise.h_c, exact_gate(params), params.exact_band),
               band_position(single_share, params.exact_max_single, params.exact_band))


def fade_length(fade: float, params: CreaseParams) -> float:
    """The length (h_c) a connected piece of exact creases needs at ``fade``: 0 at 0,
    ``exact_fade_length`` at 0.5, growing without bound toward 1."""
    if fade <= 0.0:
        return 0.0
    if fade >= 1.0:
        return float("inf")
    return params.exact_fade_length * fade / (1.0 - fade)


def single_edge_share(edges: np.ndarray, mask: np.ndarray, n: int) -> float:
    """The share of the polylines of ``mask`` (split at junctions,
    :func:`voroskel.mesh.adjacency.polylines`) that are single edges (0 without any)."""
    lines = polylines(edges, mask, n)
    return sum(len(p) == 2 for p in lines) / len(lines) if lines else 0.0


def prefer_exact(creases: Creases, mesh: Topology, noise: NoiseEstimate,
                 params: CreaseParams | None = None) -> tuple[Creases, float]:
    """On a clean mesh, the exact creases and the voting's creases away from them.

    Exact creases fade out over a band around each gate instead of switching at one
    value (:func:`exact_fade`): inside it, only connected pieces of exact creases at
    least :func:`fade_length` long are used, so that a rounding-level change of the
    noise estimate changes at most a piece whose length is at that bound, never the
    method.

    Parameters
    ----------
    creases : Creases
        Of :func:`detect_creases` on this mesh.
    mesh, noise, params
        As for :func:`detect_creases`.

    Returns
    -------
    creases : Creases
        ``creases`` itself when no exact crease is used; else its curves with every
        used exact crease edge (:func:`exact_creases`) in place of the voting's edges
        within ``exact_clearance`` h_c of it, and ``crease_vertices`` to match.
    fade : float
        :func:`exact_fade` (1 when the noise alone rules exact creases out).
    """
    p = params or CreaseParams()
    edges, V = mesh.ev, mesh.V
    n = len(V)
    if exact_fade(noise, 0.0, p) >= 1.0:
        return creases, 1.0
    ridge, ravine = exact_creases(mesh, noise.sigma, p)
    exact = ridge | ravine
    if not exact.any():
        return creases, 1.0
    fade = exact_fade(noise, single_edge_share(edges, exact, n), p)
    if fade >= 1.0:
        return creases, fade
    if fade > 0.0:  # only the pieces long enough for this point of the band
        e = edges[exact]
        label = connected_labels(e, n)[e[:, 0]]
        length = np.bincount(label, mesh.edge_lengths[exact]) / noise.h_c
        long_enough = np.zeros(len(edges), dtype=bool)
        long_enough[np.flatnonzero(exact)[length[label] >= fade_length(fade, p)]] = True
        ridge, ravine = ridge & long_enough, ravine & long_enough
        exact = ridge | ravine
        if not exact.any():
            return creases, fade
    on = np.zeros(n, dtype=bool)
    on[edges[exact].ravel()] = True
    near = curves.within(V, on, p.exact_clearance * noise.h_c)
    away = ~(near[edges[:, 0]] | near[edges[:, 1]])
    ridge = ridge | (creases.ridge & away & ~ravine)
    ravine = ravine | (creases.ravine & away & ~ridge)
    vertices = np.zeros(n, dtype=bool)
    vertices[edges[ridge | ravine].ravel()] = True
    return (dataclasses.replace(creases, ridge=ridge, ravine=ravine, crease_vertices=vertices,
                                exact=on), fade)
