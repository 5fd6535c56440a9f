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
1. **Normal voting** (:func:`pca_votes`, :func:`crease_strength`,
   :func:`crease_frames`): the PCA normal ``n_p`` of the
   area-weighted vertices within :data:`PCA_RADIUS` of each vertex, then the tensor
   ``C_p = Σ A_q n_q n_qᵀ`` over the vertices ``q`` within :data:`VOTE_RADIUS`
   (``A_q`` the vertex area). With ``λ0 <= λ1 <= λ2`` its eigenvalues, the strength
   is ``m₂ = (λ1 - λ0) / (λ0 + λ1 + λ2)``: about 0 on a smooth sheet (one normal), large
   where two normals meet; subtracting ``λ0`` removes most of the isotropic noise
   floor. The eigenvector of ``λ2`` (signed by the mesh normal) is the normal, that of
   ``λ1`` the direction *across* the crease, their cross product the direction
   *along* it. Vertices with ``m₂ >`` :data:`T_LOW` form the **band**.
2. **Wedge fit** (:func:`wedge_fits`): at every band vertex, heights ``z`` of the
   vertices within :data:`FIT_RADIUS` over the tangent frame (``t`` across, ``s``
   along), area-weighted least squares of the wedge ``z = c0 + c1 t + c2 |t - δ| +
   c3 s² + c4 s + c5 s t`` for every offset ``δ`` of the scan
   (:data:`OFFSET_RANGE`, :data:`OFFSET_STEP`), and of the quadric (``t²`` in place of
   ``|t - δ|``); an offset counts only with points on both of its sides. The best
   ``δ`` places the crease inside the band; ``c2 < 0`` there means convex. A vertex
   is a **candidate** when ``|δ|`` is at most :data:`MAX_OFFSET` of its local edge
   length (the crease passes through it) and the wedge fits better than the quadric
   (it is a crease, not a tight bend), or, where the fit has too few points to
   decide anything (:data:`MIN_FIT_POINTS`), always, with ``δ = 0``; fits that leave
   no residual at all (:data:`PLANAR_RSS`) are planar and never candidates.
3. **Non-maximum suppression**: a candidate goes when another one within
   :data:`NMS_RADIUS`, lying more across than along from it, is nearer its own crease
   (smaller ``|δ|`` relative to the local edge length).
4. **Crease edges**: mesh edges between candidates within 60 degrees
   (:data:`ALONG_COS`) of the crease direction.
5. **Chains** (:mod:`voroskel.robust.curves`), :data:`PASSES` times: bridge gaps of cost up
   to :data:`GAP` through the band, break full triangles and cycles of at most
   :data:`CYCLE_EDGES` edges, prune spurs up to :data:`SPUR`. The cost of an edge is
   its length times ``1 +`` :data:`OFFSET_COST` ``(o0 + o1) +`` :data:`TURN_COST`
   ``(1 - cos)``, ``o`` the end points' ``|δ|`` over their local edge length and
   ``cos`` the edge's alignment with the crease: paths follow the crease vertices.
   Then hysteresis (a curve must reach ``m₂ >`` :data:`T_HIGH` somewhere) and pieces
   shorter than :data:`MIN_LENGTH` go.
6. **Types**: ridge where the wedge slope ``c2``, averaged twice over each vertex and
   its curve neighbours (:data:`TYPE_SMOOTHING`), is negative at the edge, ravine
   otherwise.
7. **Exact creases on clean meshes** (:func:`prefer_exact`, ours, after the study):
   the voting is made for noise and rounds off or breaks CAD creases near corners (the
   clean stepped block: recall 0.73). When the noise level is far below what a
   30-degree dihedral angle could be confused with (:func:`is_clean`,
   :data:`EXACT_GATE`), every edge whose dihedral angle exceeds :data:`EXACT_ANGLE`
   and :data:`EXACT_Z` standard deviations of its noise (:func:`dihedral_noise`) is a
   crease (:func:`exact_creases`, convex = ridge), in place of the voted edges near
   it, provided those edges form curves (:func:`curve_like`; on clean scans they are
   scattered folds). Measured (one-to-one typed F1, clean): block 0.87 -> 0.995,
   uneven block 0.73 -> 0.98, mechpart 0.80 -> 0.90, fandisk 0.82 -> 0.91; smooth
   shapes unchanged.
   Used edge by edge on noisy meshes instead of behind the gate, it lost (block at
   0.25 %: 0.88 -> 0.67; mechpart at 0.1 %: 0.77 -> 0.68).

The parameters are the robust crease study's (its PCA variant), chosen on the seed-0
noisy cases of lens, twin, mechpart, fandisk and block and held out on the rest; one
fixed set for every mesh, the only adaptive quantities being ``h_c`` and the local
edge length. The rules for degenerate fits (too few points, planar, one-sided
offsets) and for PCA balls without a plane are this port's: the study left them to
rounding. Measured one-to-one typed F1 (crease only; lens, twin's ravine, mechpart,
fandisk, block, block_irregular; 3 seeds): 0.89 clean, 0.87 at 0.1 %, 0.84 at
0.25 %, 0.69 at 0.5 %, 0.45 at 1 % noise (of the bounding-box diagonal).

Cost: the ball queries are one KD-tree pair query per radius (3 and 2 ``h_c`` for all
vertices, 2.5 for the band, 1 among the candidates); sums over balls are sparse
products; eigenvalues are in closed form (:func:`eigenvalues3`); the offset scan costs
one pass over the fit pairs for all offsets at once (:func:`fit_wedges`); the chain
clean-up searches all chain ends at once. About 1 s for 139k vertices (one core).

Examples
--------
>>> from voroskel.datasets import shapes
>>> from voroskel.robust.noise import estimate_noise
>>> from voroskel.mesh.topology import edge_topology
>>> V, F, _ = shapes.lens(n_rings=24, n_around=96)
>>> topo = edge_topology(F, len(V))
>>> found = detect_creases(V, F, topo.edges, topo.edge_faces,
...                        estimate_noise(V, F, topo.edges))
>>> int(found.ridge.sum()), int(found.ravine.sum())  # the rim: 96 edges, convex
(96, 0)
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from voroskel._native import kernels
from voroskel.mesh.adjacency import hysteresis
from voroskel.mesh.orientation import face_normals, row_norms
from voroskel.robust import curves
from voroskel.robust.noise import NoiseEstimate

#: PCA ball radius (h_c): enough vertices (≈ 30) for a stable normal under noise.
PCA_RADIUS = 3.0
#: Voting radius (h_c): the tensor sees the normals of both sheets of a crease.
VOTE_RADIUS = 2.0
#: Band threshold on m₂: above the noise floor of smooth sheets (≈ 0.01 at 0.5 %).
T_LOW = 0.02
#: Hysteresis seed on m₂: every curve must pass a vertex this sure of a crease.
T_HIGH = 0.05
#: Wedge fit radius (h_c): two to three rings each side of the crease.
FIT_RADIUS = 2.5
#: Offsets scanned (h_c) either side: the crease may lie two edges off the band vertex.
OFFSET_RANGE = 2.0
#: Step of the offset scan (h_c): finer than the half-edge acceptance below.
OFFSET_STEP = 0.125
#: A candidate's crease is within this fraction of its local edge length.
MAX_OFFSET = 0.75
#: Non-maximum suppression radius (h_c): one crease vertex per edge across.
NMS_RADIUS = 1.0
#: Crease edges run within 60 degrees of the crease direction (cosine).
ALONG_COS = 0.5
#: Largest bridge cost (h_c): gaps of about two edges are closed.
GAP = 2.5
#: Longest spur pruned (h_c).
SPUR = 3.0
#: Cycles of at most this many edges + 1 are broken (noise loops, not real curves).
CYCLE_EDGES = 12
#: Bridge-and-clean passes: the second bridges the ends the first pruning left.
PASSES = 2
#: Pieces shorter than this (h_c) are dropped.
MIN_LENGTH = 2.0
#: Path cost per unit of relative offset of an end point: paths keep to the crease.
OFFSET_COST = 1.0
#: Path cost per unit of (1 - cos) to the crease direction: paths do not zigzag.
TURN_COST = 2.0
#: Averaging rounds of the wedge slope along a curve before typing.
TYPE_SMOOTHING = 2
#: Fits with fewer points have no residual degree of freedom (uneven meshes, big
#: triangles): they can neither test nor place a crease, so a band vertex with such a
#: fit is taken as lying on its crease (CAD meshes put vertices on their creases).
MIN_FIT_POINTS = 7
#: Fits whose quadric residual is below this (per unit weight, h_c²; an RMS residual of
#: 1e-6 h_c) are planar, or have too few points to tell: no crease in reach (rounding
#: would decide between wedge and quadric at random).
PLANAR_RSS = 1e-12
#: Relative Tikhonov term of the 5-term normal equations: keeps degenerate
#: neighbourhoods finite while biasing residuals far below PLANAR_RSS.
RIDGE = 1e-13
#: Centres per block of the offset scan's last step (its terms are K × 6 per centre).
WEDGE_BLOCK = 1024
#: PCA balls flatter than this (λ1 / λ2: nearly collinear points, too few vertices to
#: span a plane) vote with their triangles' normals instead.
COLLINEAR = 1e-6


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
    """

    ridge: np.ndarray
    ravine: np.ndarray
    strength: np.ndarray
    crease_vertices: np.ndarray
    candidates: np.ndarray
    timings: dict[str, float] = field(default_factory=dict, compare=False)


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


def detect_creases(V: np.ndarray, F: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                   noise: NoiseEstimate) -> Creases:
    """Sharp creases of a clean, outward-oriented mesh (see the module conventions).

    Parameters
    ----------
    V : (n, 3) float array
    F : (f, 3) int array
    edges, edge_faces : (m, 2) int arrays
        The mesh's edges and their faces, OpenMesh order
        (:func:`voroskel.mesh.topology.edge_topology`).
    noise : NoiseEstimate
        Of this mesh (:func:`voroskel.robust.noise.estimate_noise`).

    Returns
    -------
    Creases
        Timings (s) under ``"normals"`` (PCA normals), ``"voting"``, ``"wedge"``,
        ``"candidates"`` (offset test, suppression, crease edges), ``"chains"`` and
        ``"types"``.
    """
    clock = _Clock()
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64)
    n = len(V)
    none = np.zeros(len(edges), dtype=bool)
    if n == 0 or len(F) == 0 or noise.h_c <= 0:
        return Creases(none, none.copy(), np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))
    X = (V - V.mean(axis=0)) / noise.h_c
    area, vn = _vertex_areas_normals(X, F)
    L = row_norms(X[edges[:, 1]] - X[edges[:, 0]])
    local = local_edge_length(edges, L, n) / L.mean()  # relative: noise inflates both alike
    tree = cKDTree(X, balanced_tree=False, compact_nodes=False)
    # one query for both balls: the smaller one's pairs are the larger one's filtered
    wide = max(PCA_RADIUS, VOTE_RADIUS)
    pairs = tree.query_pairs(wide, output_type="ndarray")

    def ball(radius: float) -> np.ndarray:
        return pairs if radius == wide else pairs_within(X, pairs, radius)

    votes = pca_votes(X, F, area, tree, PCA_RADIUS, ball(PCA_RADIUS))
    clock.lap("normals")
    C = ball_sums(tree, VOTE_RADIUS, votes, ball(VOTE_RADIUS))
    strength = crease_strength(C)
    band = strength > T_LOW
    bidx = np.flatnonzero(band)
    frame = np.zeros((n, 3, 3))  # only the band needs one
    frame[bidx] = crease_frames(C[bidx], vn[bidx])
    clock.lap("voting")
    fits = wedge_fits(X, frame[bidx], area, tree, bidx)
    clock.lap("wedge")
    offset = np.zeros(n)
    slope = np.zeros(n)
    offset[bidx], slope[bidx] = fits.offset, fits.slope
    rel = np.abs(offset) / local  # how far off its crease a vertex is, in its own edges
    cand = np.zeros(n, dtype=bool)
    few = fits.count < MIN_FIT_POINTS  # nothing to test: on its crease, as the band says
    rel[bidx[few]] = 0.0
    cand[bidx] = few | ((rel[bidx] <= MAX_OFFSET) & (fits.rss_wedge < fits.rss_quadric)
                        & (fits.rss_quadric > PLANAR_RSS * fits.weight))
    cand &= suppress_non_maxima(X, frame, -rel, cand, NMS_RADIUS)
    along = np.where(band[:, None], frame[:, :, 0], 0.0)
    sel, cost = crease_edges(X, edges, along, cand, rel)
    clock.lap("candidates")
    sel = clean_chains(sel, X, edges, edge_faces, cand, band, cost, along)
    strong = sel & ((strength[edges[:, 0]] > T_HIGH) | (strength[edges[:, 1]] > T_HIGH))
    sel = hysteresis(edges, strong, sel, n)
    sel = curves.drop_short(sel, X, edges, MIN_LENGTH)
    clock.lap("chains")
    convex = convex_edges(edges, sel, slope, n)
    ridge, ravine = sel & convex, sel & ~convex
    on = np.zeros(n, dtype=bool)
    on[edges[sel].ravel()] = True
    clock.lap("types")
    return Creases(ridge=ridge, ravine=ravine, strength=strength, crease_vertices=on,
                   candidates=cand, timings=clock.laps)


class _Clock:
    """Seconds between successive laps."""

    def __init__(self) -> None:
        self.t = time.perf_counter()
        self.laps: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.laps[name] = now - self.t
        self.t = now


def _vertex_areas_normals(X: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric vertex areas and unit area-weighted vertex normals."""
    n = len(X)
    fn = face_normals(X, F)
    fa = 0.5 * row_norms(fn)
    area = np.zeros(n)
    vn = np.zeros((n, 3))
    for k in range(3):
        area += np.bincount(F[:, k], fa / 3.0, minlength=n)
        for c in range(3):
            vn[:, c] += np.bincount(F[:, k], fn[:, c], minlength=n)
    length = row_norms(vn)
    return area, vn / np.where(length > 0, length, 1.0)[:, None]


def local_edge_length(edges: np.ndarray, L: np.ndarray, n: int, rounds: int = 2
                      ) -> np.ndarray:
    """Mean length of each vertex's edges, averaged ``rounds`` times over its 1-ring.

    Parameters
    ----------
    edges : (m, 2) int array
    L : (m,) float array
        Edge lengths.
    n : int
    rounds : int
        Averaging rounds (each over the vertex and its neighbours).

    Returns
    -------
    (n,) float array
        (The mean edge length where a vertex has no edges.)
    """
    deg = np.bincount(edges.ravel(), minlength=n)
    total = np.bincount(edges[:, 0], L, n) + np.bincount(edges[:, 1], L, n)
    out = np.where(deg > 0, total / np.maximum(deg, 1), L.mean() if len(L) else 0.0)
    return ring_average(edges, out, n, rounds)


def ring_average(edges: np.ndarray, x: np.ndarray, n: int, rounds: int) -> np.ndarray:
    """``x`` averaged ``rounds`` times over each vertex and its neighbours along ``edges``.

    Parameters
    ----------
    edges : (m, 2) int array
    x : (n,) float array
    n : int
    rounds : int

    Returns
    -------
    (n,) float array
    """
    ring = sp.coo_matrix((np.ones(2 * len(edges)),
                          (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                         shape=(n, n)).tocsr() + sp.identity(n, format="csr")
    size = np.asarray(ring.sum(axis=1)).ravel()
    for _ in range(rounds):
        x = (ring @ x) / size
    return x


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
    if kernels.AVAILABLE:  # the same sums in one pass
        return kernels.pair_sums(pairs, Q)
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
    if kernels.AVAILABLE:  # the same test in one pass
        return kernels.pairs_within(X, pairs, radius)
    d = X[pairs[:, 0]] - X[pairs[:, 1]]
    return pairs[(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]
                 <= radius * radius]


def _symmetric(S: np.ndarray) -> np.ndarray:
    """(n, 6) components xx, yy, zz, xy, xz, yz -> (n, 3, 3)."""
    xx, yy, zz, xy, xz, yz = S.T
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1),
                     np.stack([xz, yz, zz], -1)], -2)


def _outer6(u: np.ndarray) -> np.ndarray:
    """(n, 3) -> (n, 6) components of ``u uᵀ``."""
    x, y, z = u.T
    return np.stack([x * x, y * y, z * z, x * y, x * z, y * z], axis=1)


def eigenvalues3(S: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues of symmetric 3 × 3 matrices, in closed form.

    The trigonometric solution (Smith 1961): vectorized and several times faster than
    a batched ``eigh``; its error is about ``1e-8`` of the largest eigenvalue where two
    eigenvalues nearly coincide, far below every threshold here.

    Parameters
    ----------
    S : (n, 6) float array
        Components xx, yy, zz, xy, xz, yz.

    Returns
    -------
    (n, 3) float array
    """
    a, b, c, d, e, f = S.T
    q = (a + b + c) / 3.0
    a, b, c = a - q, b - q, c - q
    p = np.sqrt((a * a + b * b + c * c + 2.0 * (d * d + e * e + f * f)) / 6.0)
    safe = np.where(p > 0, p, 1.0)
    a, b, c, d, e, f = a / safe, b / safe, c / safe, d / safe, e / safe, f / safe
    half_det = 0.5 * (a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e))
    phi = np.arccos(np.clip(half_det, -1.0, 1.0)) / 3.0
    top = q + 2.0 * p * np.cos(phi)
    low = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.stack([low, 3.0 * q - low - top, top], axis=1)


def eigenvector3(S: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Unit eigenvectors of symmetric 3 × 3 matrices for simple eigenvalues ``lam``.

    The largest cross product of two rows of ``S - lam I`` (which has rank two).

    Parameters
    ----------
    S : (n, 6) float array
        Components xx, yy, zz, xy, xz, yz.
    lam : (n,) float array

    Returns
    -------
    (n, 3) float array
        Sign arbitrary.
    """
    a, b, c, d, e, f = S.T
    r0 = np.stack([a - lam, d, e], axis=1)
    r1 = np.stack([d, b - lam, f], axis=1)
    r2 = np.stack([e, f, c - lam], axis=1)
    cand = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=1)
    norm2 = np.einsum("nkc,nkc->nk", cand, cand)
    pick = np.argmax(norm2, axis=1)
    rows = np.arange(len(S))
    return cand[rows, pick] / np.sqrt(np.maximum(norm2[rows, pick], 1e-300))[:, None]


def pca_votes(X: np.ndarray, F: np.ndarray, area: np.ndarray, tree: cKDTree,
              radius: float, pairs: np.ndarray | None = None) -> np.ndarray:
    """Each vertex's vote ``A_p n_p n_pᵀ``, ``n_p`` its PCA normal.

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
    tree : cKDTree
        Of ``X``.
    radius : float
    pairs : (m, 2) int array, optional
        The pairs within ``radius``, if known (see :func:`ball_sums`).

    Returns
    -------
    (n, 6) float array
        Components xx, yy, zz, xy, xz, yz.
    """
    Q = np.concatenate([area[:, None], area[:, None] * X, area[:, None] * _outer6(X)], axis=1)
    S = ball_sums(tree, radius, Q, pairs)
    W = np.maximum(S[:, 0], 1e-300)
    mean = S[:, 1:4] / W[:, None]
    cov = S[:, 4:] / W[:, None] - _outer6(mean)
    lam = eigenvalues3(cov)
    votes = area[:, None] * _outer6(eigenvector3(cov, lam[:, 0]))
    flat = np.flatnonzero(lam[:, 1] <= COLLINEAR * np.maximum(lam[:, 2], 1e-300))
    if len(flat):
        on = np.isin(F, flat).any(axis=1)
        fn = face_normals(X, F[on])
        fa = row_norms(fn)
        fv = _outer6(fn / np.maximum(fa, 1e-300)[:, None]) * (fa / 6.0)[:, None]  # A_f / 3
        own = np.zeros((len(X), 6))
        for k in range(3):
            for c in range(6):
                own[:, c] += np.bincount(F[on, k], fv[:, c], minlength=len(X))
        votes[flat] = own[flat]
    return votes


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
    lam = np.maximum(eigenvalues3(C), 0.0)
    total = lam.sum(axis=1)
    return np.where(total > 0, (lam[:, 1] - lam[:, 0]) / np.where(total > 0, total, 1.0), 0.0)


def crease_frames(C: np.ndarray, vn: np.ndarray) -> np.ndarray:
    """Frames of voting tensors: along the crease, across it, the outward normal.

    Parameters
    ----------
    C : (k, 6) float array
        Voting tensors.
    vn : (k, 3) float array
        Outward vertex normals, to sign the normal (the eigenvector of ``λ2``).

    Returns
    -------
    (k, 3, 3) float array
        Columns along (``across × normal``), across (the eigenvector of ``λ1``), normal;
        right-handed.
    """
    vec = np.linalg.eigh(_symmetric(C))[1]
    normal = vec[:, :, 2] * np.where(np.einsum("ij,ij->i", vec[:, :, 2], vn) < 0, -1.0,
                                     1.0)[:, None]
    across = vec[:, :, 1]
    return np.stack([np.cross(across, normal), across, normal], axis=2)


def wedge_fits(X: np.ndarray, frame: np.ndarray, area: np.ndarray, tree: cKDTree,
               centres: np.ndarray) -> WedgeFits:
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

    Returns
    -------
    WedgeFits
    """
    k = len(centres)
    if k == 0:
        z = np.zeros(0)
        return WedgeFits(z, z, z, z, z, np.zeros(0, dtype=np.int64))
    pairs = cKDTree(X[centres]).sparse_distance_matrix(tree, FIT_RADIUS,
                                                       output_type="ndarray")
    row, col = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    d = X[col] - X[centres[row]]
    s = np.einsum("ij,ij->i", d, frame[row, :, 0])
    t = np.einsum("ij,ij->i", d, frame[row, :, 1])
    z = np.einsum("ij,ij->i", d, frame[row, :, 2])
    return fit_wedges(row, t, s, z, area[col], k)


def fit_wedges(row: np.ndarray, t: np.ndarray, s: np.ndarray, z: np.ndarray, w: np.ndarray,
               k: int) -> WedgeFits:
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

    Returns
    -------
    WedgeFits
    """
    offsets = np.linspace(-OFFSET_RANGE, OFFSET_RANGE,
                          round(2 * OFFSET_RANGE / OFFSET_STEP) + 1)
    K = len(offsets)
    if kernels.AVAILABLE:  # the same sums in one pass over the points
        m = _WedgeSums(**kernels.wedge_sums(row, t, s, z, w, k, K, offsets[0], OFFSET_STEP))
    else:
        m = _wedge_sums(row, t, s, z, w, k, offsets)
    G = m.G
    trace = np.trace(G, axis1=1, axis2=2) / 5.0
    G += (RIDGE * np.maximum(trace, 1e-300))[:, None, None] * np.eye(5)
    Ginv = np.linalg.inv(G)
    bx = m.bx
    beta = np.einsum("kab,kb->ka", Ginv, bx)
    weight = m.w
    rss_x = np.maximum(m.wzz - np.einsum("ka,ka->k", bx, beta), 0.0)

    def update(g: np.ndarray, uz: np.ndarray, uu: np.ndarray, rows: slice = slice(None)
               ) -> tuple[np.ndarray, np.ndarray]:
        """Residual and coefficient of a sixth term: g (k, M, 5), uz and uu (k, M), for
        the centres ``rows``."""
        r = uz - (g @ beta[rows, :, None])[:, :, 0]
        den = uu - np.einsum("kma,kma->km", g, g @ Ginv[rows])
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
    for a in range(0, k, WEDGE_BLOCK):  # blocks of centres: the (k, K, 6) terms stay small
        b = slice(a, min(a + WEDGE_BLOCK, k))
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
                w: np.ndarray, k: int, offsets: np.ndarray) -> _WedgeSums:
    """:class:`_WedgeSums` by numpy bincounts (the reference of ``kernels.wedge_sums``)."""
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
    cell = np.clip(np.floor((t - offsets[0]) / OFFSET_STEP).astype(np.int64) + 1, 0, K)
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
                 rel_offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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

    Returns
    -------
    sel : (m,) bool array
    cost : (m,) float array
        ``L (1 + OFFSET_COST (o0 + o1) + TURN_COST (1 - cos))`` between band vertices,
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
    sel[inner] = cand[e0] & cand[e1] & (cos >= ALONG_COS)
    cost = np.full(len(edges), np.inf)  # no path leaves the band
    cost[inner] = L * (1.0 + OFFSET_COST * (rel_offset[e0] + rel_offset[e1])
                       + TURN_COST * (1.0 - cos))
    return sel, cost


def clean_chains(sel: np.ndarray, X: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                 cand: np.ndarray, band: np.ndarray, cost: np.ndarray, along: np.ndarray
                 ) -> np.ndarray:
    """Bridge, break triangles and short cycles, prune spurs; :data:`PASSES` times.

    Parameters
    ----------
    sel : (m,) bool array
        Crease edges.
    X : (n, 3) float array
        Points in units of h_c.
    edges, edge_faces : (m, 2) int arrays
    cand : (n,) bool array
        Candidates (bridges start and end there, and at the curves' vertices after
        the first pass).
    band : (n,) bool array
        Where bridges may pass.
    cost : (m,) float array
    along : (n, 3) float array
        Crease direction.

    Returns
    -------
    (m,) bool array
    """
    for k in range(PASSES):
        kept = cand.copy()
        if k:  # the curves' vertices, bridged in from outside the candidates
            kept[edges[sel].ravel()] = True
        sel = curves.bridge_gaps(sel, X, edges, kept, band, cost, GAP, along)
        sel = curves.break_triangles(sel, edges, edge_faces, cost)
        sel = curves.break_short_cycles(sel, edges, cost, CYCLE_EDGES)
        sel = curves.prune_spurs(sel, X, edges, SPUR)
    return sel


def convex_edges(edges: np.ndarray, sel: np.ndarray, slope: np.ndarray, n: int
                 ) -> np.ndarray:
    """Edges where the wedge slope, averaged along the curves, is negative (convex).

    Parameters
    ----------
    edges : (m, 2) int array
    sel : (m,) bool array
        The curves.
    slope : (n,) float array
        Wedge slope ``c2`` per vertex.
    n : int

    Returns
    -------
    (m,) bool array
    """
    x = ring_average(edges[sel], slope, n, TYPE_SMOOTHING)
    return x[edges[:, 0]] + x[edges[:, 1]] < 0


#: Smallest dihedral angle (degrees) of an exact crease edge: the usual CAD threshold.
EXACT_ANGLE = 30.0
#: An exact crease edge's dihedral angle must also exceed this many standard deviations
#: of the dihedral angle that the estimated noise alone gives that edge.
EXACT_Z = 6.0
#: Exact creases are used only on a clean mesh: where :data:`EXACT_Z` typical noise
#: deviations of a dihedral angle (``2 sigma / h``) stay below half of
#: :data:`EXACT_ANGLE`, so that every crease of that angle passes the edge test whole.
#: Between clean and noisy the edge test passes pieces of creases, and pieces displace
#: the voting's whole curves (measured: the block at 0.25 % noise, 0.88 -> 0.67).
EXACT_GATE = np.radians(EXACT_ANGLE) / 2.0 / (2.0 * EXACT_Z)  # in sigma / h, 0.0218
#: Voting crease edges this close (in h_c) to an exact crease vertex are the same
#: crease, found less precisely.
EXACT_CLEARANCE = 1.5
#: Exact creases are used only when they are curves themselves: at most this share of
#: their polylines (split at junctions) are single edges, the bound voroskel holds
#: its own clean curves to. Measured: 0 on every CAD part and analytic shape; 0.45-0.62
#: on clean scans (Igea, spot, mannequin_11k, the raw Stanford bunny), whose sharp
#: dihedral angles are scattered folds of the scan, not creases.
EXACT_MAX_SINGLE = 0.1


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


def exact_creases(V: np.ndarray, F: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                  sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Edges whose dihedral angle is a crease beyond doubt: ridge and ravine masks.

    An edge counts when its dihedral angle exceeds :data:`EXACT_ANGLE` and
    :data:`EXACT_Z` times :func:`dihedral_noise`: on a clean mesh these are exactly the
    CAD creases, which the voting of :func:`detect_creases` (made for noise) may
    round off or break near corners; with noise the second bound closes the gate edge by
    edge, and the voting takes over. Convex (the opposite vertex below the other face's
    plane, outward orientation) is a ridge.

    Parameters
    ----------
    V, F : arrays
        An outward-oriented mesh.
    edges, edge_faces : (m, 2) int arrays
        OpenMesh order (:func:`voroskel.mesh.topology.edge_topology`).
    sigma : float
        Noise per coordinate.

    Returns
    -------
    ridge, ravine : (m,) bool arrays
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n = face_normals(V, F)
    norm = row_norms(n)
    ok_f = norm > 0
    n = n / np.where(ok_f, norm, 1.0)[:, None]
    both = (edge_faces >= 0).all(axis=1)
    f0 = np.where(both, edge_faces[:, 0], 0)
    f1 = np.where(both, edge_faces[:, 1], 0)
    both &= ok_f[f0] & ok_f[f1]
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", n[f0], n[f1]), -1.0, 1.0))
    # the noise bound and the side only where the angle bound holds: few edges
    cand = np.flatnonzero(both & (angle > np.radians(EXACT_ANGLE)))
    cand = cand[angle[cand] > EXACT_Z * dihedral_noise(V, F, edge_faces[cand], sigma)]
    # convex when the vertex of face 1 off the edge lies below face 0's plane
    off = F[f1[cand]].sum(axis=1) - edges[cand].sum(axis=1)
    below = np.einsum("ij,ij->i", V[off] - V[edges[cand, 0]], n[f0[cand]]) < 0
    ridge = np.zeros(len(edges), dtype=bool)
    ravine = np.zeros(len(edges), dtype=bool)
    ridge[cand[below]] = True
    ravine[cand[~below]] = True
    return ridge, ravine


def is_clean(noise: NoiseEstimate) -> bool:
    """Whether the mesh is clean enough for :func:`exact_creases` (:data:`EXACT_GATE`)."""
    return noise.h_c > 0 and noise.sigma / noise.h_c <= EXACT_GATE


def curve_like(edges: np.ndarray, mask: np.ndarray, n: int) -> bool:
    """Whether at most :data:`EXACT_MAX_SINGLE` of the polylines of ``mask`` (split at
    junctions, :func:`voroskel.mesh.adjacency.polylines`) are single edges."""
    from voroskel.mesh.adjacency import polylines

    lines = polylines(edges, mask, n)
    single = sum(len(p) == 2 for p in lines)
    return single <= EXACT_MAX_SINGLE * len(lines)


def prefer_exact(creases: Creases, V: np.ndarray, F: np.ndarray, edges: np.ndarray,
                 edge_faces: np.ndarray, noise: NoiseEstimate) -> Creases:
    """On a clean mesh, the exact creases and the voting's creases away from them.

    Parameters
    ----------
    creases : Creases
        Of :func:`detect_creases` on this mesh.
    V, F, edges, edge_faces, noise
        As for :func:`detect_creases`.

    Returns
    -------
    Creases
        ``creases`` itself when the mesh is not clean (:func:`is_clean`), has no exact
        crease or its exact creases are not curves (:func:`curve_like`: the scattered
        folds of a clean scan); else its curves with every exact crease edge
        (:func:`exact_creases`) in place of the voting's edges within
        :data:`EXACT_CLEARANCE` h_c of it, and ``crease_vertices`` to match.
    """
    if not is_clean(noise):
        return creases
    ridge, ravine = exact_creases(V, F, edges, edge_faces, noise.sigma)
    exact = ridge | ravine
    if not exact.any() or not curve_like(edges, exact, len(V)):
        return creases
    n = len(V)
    on = np.zeros(n, dtype=bool)
    on[edges[exact].ravel()] = True
    near = curves.within(V, on, EXACT_CLEARANCE * noise.h_c)
    away = ~(near[edges[:, 0]] | near[edges[:, 1]])
    ridge = ridge | (creases.ridge & away & ~ravine)
    ravine = ravine | (creases.ravine & away & ~ridge)
    vertices = np.zeros(n, dtype=bool)
    vertices[edges[ridge | ravine].ravel()] = True
    return dataclasses.replace(creases, ridge=ridge, ravine=ravine, crease_vertices=vertices)
