"""Shapes with known ridges and ravines: analytic ones, and two CAD meshes with tagged creases.

Conventions
-----------
Every ``*_case`` function returns ``(V, F, truth)``: an outward-oriented triangle mesh
and its :class:`voroskel.datasets.metrics.Truth` (labelled true curves, and ``h``, the average
edge length of the mesh, the unit of tolerances). Ridges are convex features, ravines
concave ones (:mod:`voroskel.baselines.common`).

Analytic shapes, their ridges derived
--------------------------------------
**Ellipsoid** ``x²/a² + y²/b² + z²/c² = 1``, ``a > b > c``: the ridge is the principal
section ``z = 0``, the ellipse ``(a cos t, b sin t, 0)``; there is no ravine.
Write ``A, B, C = a², b², c²``. Every surface point lies on two confocal quadrics
``x²/(A-λ) + y²/(B-λ) + z²/(C-λ) = 1`` with ``λ = u ∈ [C, B]`` and ``λ = v ∈ [B, A]``;
the curves ``v = const`` and ``u = const`` are its lines of curvature (Dupin), and
the principal curvatures are (checked numerically against the shape operator of the
implicit surface in ``tests/test_baselines.py``)

    k_max = sqrt(ABC) / (u^{3/2} v^{1/2}),    k_min = sqrt(ABC) / (v^{3/2} u^{1/2}),

``k_max`` belonging to the direction in which ``u`` changes. Since ``u < v``,
``k_max > k_min > 0``: the surface is convex, ``k_max > |k_min|`` everywhere and no
point can satisfy the ravine condition ``k_min < -|k_max|``. Along its curvature line
``k_max`` is strictly decreasing in ``u``, so its only extrema are where ``u`` itself
is extremal, on the boundary of ``[C, B]``. From
``z² = C (u - C)(v - C) / ((A - C)(B - C))`` the boundary ``u = C`` is exactly
``z = 0``, where ``u - C`` grows like ``z²``: ``k_max`` has a strict **maximum**
across ``z = 0`` (a ridge, with ``k_max = sqrt(AB) / (C sqrt(v))``, ``a/c²`` at
``(±a, 0, 0)``). The other boundary ``u = B`` (part of ``y = 0`` between the four
umbilics) is a minimum of ``k_max``, not a ridge. This is also the rim of the medial
disk, where voroskel finds it.

**Lens** (:func:`voroskel.datasets.shapes.lens`): two mirrored caps of the oblate spheroid
``(x² + y²)/a² + (z + h)²/c² = 1`` (``a > c``) meeting in the sharp circular crease
``x² + y² = (a sin θ)², z = 0``: convex, the only ridge. Each cap is convex (no
ravine) and lies above the spheroid's equator ``z = -h``; on it ``k_max`` is the
meridian curvature (it exceeds the parallel one on an oblate spheroid), which grows
monotonically from the pole toward the equator: no extremum, so no smooth ridge.

**Twin spheroids** (:func:`twin_spheroids`): the union of two equal oblate spheroids
``(x² + y²)/a² + (z ∓ d)²/c² = 1``, ``a > c > d > 0``. Their surfaces cross in the
circle ``x² + y² = a² (1 - d²/c²)``, ``z = 0``, a sharp **concave** crease (the
surface turns toward its outward normal there): the only **ravine** (everything else
is convex). Each half contains its spheroid's equator ``x² + y² = a², z = ±d``, a
smooth **ridge**: by the mirror symmetry of the spheroid in its equatorial plane the
principal directions there are the meridian and the parallel; the meridian curvature
``a/c²`` exceeds the parallel one ``1/a`` (``a > c``), so it is ``k_max``, and the
meridian ellipse (semi-axes ``a > c``) is most curved at the ends of its major axis:
a strict maximum of ``k_max`` along its own direction. These three circles are the
whole truth.

**Peanut** (:func:`voroskel.datasets.shapes.peanut`): a closed surface of revolution about the
z axis whose meridian is given by its curvature as a function of arc length ``s``
(its natural equation, :class:`voroskel.datasets.shapes.PeanutMeridian`), ``s`` from the north
pole (0) through the neck (``S``) to the south pole (``2S``). With ``x = π s/S`` and
``u = cos x``, ``k(s) = k0 + A ∫_u^1 (v - u_r) Q(v) dv``, ``Q(v) = ((1 - v)/2)^m + q``,
a cosine series; the tangent angle ``θ(s) = ∫_0^s k`` is then a sine series in closed
form, and ``r(s) = ∫_0^s cos θ``, ``z(s) = ∫_s^S sin θ`` (integrals of entire
functions, by Gauss-Legendre to rounding). ``k0`` makes the tangent turn by ``π/2``
from the pole to the neck, so it is vertical there, and ``k(S + t) = k(S - t)``, so
the meridian is the mirror image of itself in ``z = 0`` and closes smoothly
(``k`` is even about both poles too). A surface of revolution has the principal
curvatures ``k_m = k(s)`` along the meridian (the meridian's curvature) and
``k_p = sin θ / r`` along the parallel (the normal ``(sin θ, cos θ)`` in ``(r, z)``
against the radius; ``k(0)`` at the poles, which are umbilics); the parallels and
meridians are its lines of curvature and ``k_p`` is constant along every parallel.
Since ``dk/ds = (π/S) A sin x (u - u_r) Q(u)`` with ``Q > 0``, ``k_m`` is critical
only at the poles (minima), at ``u = u_r`` (maxima) and at the neck (a minimum):

* the parallels ``s_r = (S/π) arccos u_r`` and ``2S - s_r`` are **ridges**: there
  ``k_max = k_m = 2.2886 > k_p = 0.6798 > 0`` (defaults ``S = π``, ``u_r = -0.3``,
  ``A = 26.3``, ``m = 2``, ``q = 0.02``: ``s_r = 1.8755``, the circles of radius
  ``1.43433`` at ``z = ±0.84704``), and ``k_max`` has a strict maximum along its
  own curvature line, the meridian;
* the neck ``s = S`` (radius ``r_n = 0.58612``, ``z = 0``) is a **ravine**:
  ``k_min = k_m = -2.9119 < -k_p = -1/r_n = -1.7061 = -|k_max|``, a strict minimum
  of ``k_min`` along the meridian.

Nothing else is: where ``k_m`` is the larger curvature, ``k_max`` is critical along
its line only at the poles (minima, not ridges) and at ``s_r``; where it is the
smaller, ``k_min`` is critical only at the neck, and where ``k_p`` is the smaller
one ``k_min = k_p > 0`` fails the ravine condition. Where ``k_p`` is the larger,
``k_max = k_p`` is constant along its curvature line (the parallel): no strict
extremum, so no ridge, but a degenerate case; with ``|k_m| < k_p`` (the ridge
condition on magnitudes) this is only the band ``2.4415 < s < 2.5661`` around each
of the meridian's inflections (``z`` from ``±0.4616`` to ``±0.4123``, about a
sixtieth of the meridian), where detectors may find spurious lines. The poles are
umbilics with ``k_m`` only slowly increasing away from them (``k = 0.2792`` at the
pole): nearly umbilic caps, where principal directions are ill-conditioned.

**Stepped block** (:func:`voroskel.datasets.shapes.stepped_block`, :class:`BlockDims`): the
extrusion along ``y`` (width 2.4) of an L-shaped profile in ``(x, z)``: a ledge
``0 <= x <= 2`` of height 1 and a tall part ``2 <= x <= 4`` of height 2 whose outer
top edge carries a chamfer 0.6 wide sloping at 40 degrees; a vertical bore of
radius 0.35 runs through the ledge at ``(1, 1.2)``, widened from the ledge's top by
a counterbore of radius 0.6 and depth 0.35. Every face is a plane or a cylinder, so
every crease is exactly a segment or a circle, and its label and turning angle
follow from the two faces' outward normals and on which side the material lies:
along ``y``, the seven profile corners (90-degree ridges, the chamfer's 50 and 40
degree ridges, and the step's inner corner, a concave 90-degree **ravine**); the
profile's outline on both end faces (14 ridges, 90 degrees); the bore's two rims
and the counterbore's rim on the ledge (ridges, 90 degrees: the material is on one
side of both faces) and the counterbore floor's outer corner (a **ravine**, 90
degrees: the material fills three quadrants around it). Lengths: ridges 45.93,
ravines 6.17 (the step's inner corner, 2.4, and the floor circle, ``2π 0.6``).
Meshed faces are flat, so the mesh's dihedral angle along a crease is its exact
turning angle on the straight creases (within a few degrees on the circles, whose
triangles are chords), and no flat face has one above zero; only the cylinders'
edges bend (below 25 degrees).

CAD meshes (from the data folder)
---------------------------------
**mechpart.off**: its 904 edges tagged ``{sharp}`` in Hoppe's ``mechpart.recon.m``
(``mechpart_sharp_edges.txt``), each labelled ridge or ravine by its convexity on the
mesh. **fandisk.obj**: its creases, the edges whose dihedral angle exceeds
:data:`FANDISK_CREASE_DEG` on the clean mesh (the histogram of the angles is empty
between 12.5 and 17.5 degrees, so the split is unambiguous), labelled by convexity.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from voroskel.baselines.common import average_edge_length
from voroskel.baselines.dihedral import edge_dihedral
from voroskel.datasets import shapes
from voroskel.datasets.metrics import RAVINE, RIDGE, Truth
from voroskel.mesh import read_mesh_arrays
from voroskel.mesh.adjacency import Topology

#: Dihedral angle (degrees) above which a fandisk edge is a crease of the truth.
FANDISK_CREASE_DEG = 15.0


def _circle(radius: float, z: float = 0.0, n: int = 4096) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.full_like(t, z)], axis=1)


def ellipsoid_case(a: float = 3.0, b: float = 2.0, c: float = 1.0, level: int = 4,
                   seed: int = 3) -> tuple[np.ndarray, np.ndarray, Truth]:
    """Ellipsoid on a randomly turned icosphere; ridge: the ellipse ``z = 0``."""
    V, F = shapes.ellipsoid(a, b, c, level=level, seed=seed)
    t = np.linspace(0.0, 2 * np.pi, 8193)
    ring = np.stack([a * np.cos(t), b * np.sin(t), 0 * t], axis=1)
    truth = Truth.from_polylines("ellipsoid", [ring], [], average_edge_length(V, F),
                                 f"ellipsoid {a}:{b}:{c}; ridge: the section z = 0 "
                                 "(maximum of k_max, closed form)")
    return V, F, truth


def lens_case(n_rings: int = 24, n_around: int = 96, crease_angle: float = np.pi / 3
              ) -> tuple[np.ndarray, np.ndarray, Truth]:
    """Lens of :func:`voroskel.datasets.shapes.lens`; ridge: its crease circle."""
    a = 1.0
    V, F, _ = shapes.lens(a=a, c=0.8, crease_angle=crease_angle, n_rings=n_rings,
                          n_around=n_around)
    truth = Truth.from_polylines("lens", [_circle(a * np.sin(crease_angle))], [],
                                 average_edge_length(V, F),
                                 "lens; ridge: its sharp convex crease circle")
    return V, F, truth


def twin_spheroids(a: float = 1.0, c: float = 0.8, d: float = 0.4, n_rings: int = 32,
                   n_around: int = 96) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Union of the spheroids ``(x² + y²)/a² + (z ∓ d)²/c² <= 1``, ``0 < d < c``.

    Each half is the part beyond ``z = 0`` of one spheroid, more than half of it, so
    the two meet at the concave crease circle of radius ``a sqrt(1 - d²/c²)`` in
    ``z = 0``. Rings are spaced evenly in the polar parameter ``t`` of the upper
    spheroid, ``(a sin t cos φ, a sin t sin φ, d + c cos t)``, ``0 < t <= t_c`` with
    ``cos t_c = -d/c``; the lower half is the mirror image, sharing the crease ring.

    Returns
    -------
    V, F : arrays
        Outward oriented.
    crease : (n_around,) int array
        The vertices of the crease circle.
    """
    t_c = np.arccos(-d / c)
    t = np.linspace(0.0, t_c, n_rings + 1)[1:]
    phi = np.arange(n_around) * (2 * np.pi / n_around)
    ring = np.stack([a * np.sin(t)[:, None] * np.cos(phi), a * np.sin(t)[:, None] * np.sin(phi),
                     (d + c * np.cos(t))[:, None] + 0 * phi], axis=-1)
    ring[-1, :, 2] = 0.0  # exactly on the crease plane
    lower = ring[:-1].copy()
    lower[..., 2] *= -1
    V = np.concatenate([[[0, 0, d + c]], ring.reshape(-1, 3), lower.reshape(-1, 3),
                        [[0, 0, -(d + c)]]])
    n_up = 1 + n_rings * n_around

    def ring_idx(cap: str, k: int) -> np.ndarray:
        if cap == "up" or k == n_rings - 1:
            return 1 + k * n_around + np.arange(n_around)
        return n_up + k * n_around + np.arange(n_around)

    nxt = np.roll(np.arange(n_around), -1)
    faces = []
    for cap, pole in (("up", 0), ("down", len(V) - 1)):
        rows = [ring_idx(cap, k) for k in range(n_rings)]
        r0 = rows[0]
        f = [np.stack([np.full(n_around, pole), r0, r0[nxt]], 1)]
        for p, q in itertools.pairwise(rows):  # per ring, not per vertex
            f += [np.stack([p, q, q[nxt]], 1), np.stack([p, q[nxt], p[nxt]], 1)]
        f = np.concatenate(f)
        faces.append(f if cap == "up" else f[:, ::-1])
    return V.astype(np.float64), np.concatenate(faces).astype(np.int64), ring_idx("up",
                                                                                n_rings - 1)


def twin_case(n_rings: int = 32, n_around: int = 96) -> tuple[np.ndarray, np.ndarray, Truth]:
    """Twin spheroids; ridges: the two equators; ravine: the concave crease circle."""
    a, c, d = 1.0, 0.8, 0.4
    V, F, _ = twin_spheroids(a, c, d, n_rings, n_around)
    truth = Truth.from_polylines("twin", [_circle(a, d), _circle(a, -d)],
                                 [_circle(a * np.sqrt(1 - d * d / (c * c)))],
                                 average_edge_length(V, F),
                                 "two fused oblate spheroids; ridges: their equators (smooth, "
                                 "closed form); ravine: their sharp concave crease circle")
    return V, F, truth


def _labelled_edges(V: np.ndarray, F: np.ndarray, edges: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """RIDGE/RAVINE label of given edges by convexity on ``(V, F)``."""
    mesh = Topology.from_arrays(V, F)
    _, _, convex = edge_dihedral(mesh)
    lo, hi = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
    pos = mesh.edge_between(lo, hi)
    if (pos < 0).any():
        raise ValueError("some truth edges are not edges of the mesh")
    return np.stack([lo, hi], 1), np.where(convex[pos], RIDGE, RAVINE)


def mechpart_case(data: Path) -> tuple[np.ndarray, np.ndarray, Truth]:
    """mechpart.off with its 904 tagged sharp edges, split by convexity."""
    V, F = read_mesh_arrays(Path(data) / "mechpart.off")
    tagged = np.loadtxt(Path(data) / "mechpart_sharp_edges.txt", dtype=np.int64, comments="#")
    edges, labels = _labelled_edges(V, F, tagged.reshape(-1, 2))
    truth = Truth.from_edges("mechpart", V, edges, labels, average_edge_length(V, F),
                             f"mechpart.off: {len(edges)} tagged sharp edges "
                             f"({int((labels == RIDGE).sum())} convex = ridge, "
                             f"{int((labels == RAVINE).sum())} concave = ravine)")
    return V, F, truth


def fandisk_case(data: Path) -> tuple[np.ndarray, np.ndarray, Truth]:
    """fandisk.obj with its creases (dihedral angle > 15 degrees), split by convexity."""
    V, F = read_mesh_arrays(Path(data) / "fandisk.obj")
    e, ang, convex = edge_dihedral(Topology.from_arrays(V, F))
    sharp = np.nan_to_num(ang) > FANDISK_CREASE_DEG
    labels = np.where(convex[sharp], RIDGE, RAVINE)
    truth = Truth.from_edges("fandisk", V, e[sharp], labels, average_edge_length(V, F),
                             f"fandisk.obj: {int(sharp.sum())} crease edges with dihedral "
                             f"angle > {FANDISK_CREASE_DEG:g} deg on the clean mesh "
                             f"({int((labels == RIDGE).sum())} convex = ridge, "
                             f"{int((labels == RAVINE).sum())} concave = ravine)")
    return V, F, truth


def block_case(h: float = 0.1, irregular: bool = False, seed: int = 0
               ) -> tuple[np.ndarray, np.ndarray, Truth]:
    """Stepped block (:func:`voroskel.datasets.shapes.stepped_block`); its exact creases,
    by convexity.

    ``irregular`` gives the uneven CAD-like triangles (named ``block_irregular``).
    """
    V, F, creases = shapes.stepped_block(h=h, irregular=irregular, seed=seed)
    ridges = [c.points for c in creases if c.convex]
    ravines = [c.points for c in creases if not c.convex]
    name = "block_irregular" if irregular else "block"
    kind = "uneven (0.3-3 h) triangles" if irregular else "even triangles"
    truth = Truth.from_polylines(name, ridges, ravines, average_edge_length(V, F),
                                 f"stepped block with a chamfer and a counterbored bore, "
                                 f"{kind}; ridges: {len(ridges)} convex creases (90, 50 and "
                                 f"40 deg); ravines: the step's inner corner and the "
                                 f"counterbore floor's corner (90 deg), all exact")
    return V, F, truth


def block_retessellated(irregular: bool = False, seed: int = 0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Another tessellation of :func:`block_case`'s solid (for ``Shape.retessellate``).

    The even one at ``h = 0.115`` instead of 0.1, or the uneven one with ``seed + 1``.
    """
    if irregular:
        V, F, _ = shapes.stepped_block(h=0.1, irregular=True, seed=seed + 1)
    else:
        V, F, _ = shapes.stepped_block(h=0.115)
    return V, F


def peanut_case(n_rings: int = 63, n_around: int = 96, n_points: int | None = None,
                seed: int = 0) -> tuple[np.ndarray, np.ndarray, Truth]:
    """Peanut (:func:`voroskel.datasets.shapes.peanut`); ridges: the two lobes' parallels of
    maximal meridian curvature; ravine: the neck (closed form, see above)."""
    mer = shapes.PeanutMeridian()
    V, F = shapes.peanut(n_rings, n_around, n_points=n_points, seed=seed, meridian=mer)
    r, z = mer.rz(np.array([mer.ridge_s, mer.S]))
    truth = Truth.from_polylines("peanut", [_circle(r[0], z[0]), _circle(r[0], -z[0])],
                                 [_circle(r[1], 0.0)], average_edge_length(V, F),
                                 "smooth surface of revolution with two lobes; ridges: the "
                                 "parallels of maximal meridian curvature; ravine: the "
                                 "neck (closed form)")
    return V, F, truth


def peanut_retessellated(n_points: int = 5000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Another tessellation of the peanut (for ``Shape.retessellate``): irregular, no rings."""
    return shapes.peanut(n_points=n_points, seed=seed)
