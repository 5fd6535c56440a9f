"""The robust ridges and ravines: a noise level, sharp creases, smooth crests, clean curves.

Not the paper's method (that is :mod:`voroskel.skeleton.sharpness` and
:mod:`voroskel.skeleton.features`
on the skeletal meshes) but what ``--method robust`` (the default) draws instead. The
paper's fixed percentile quota of sharp skeletal edges is always filled, with folds of
noisy poles once the mesh has a little noise, and caps the recall on CAD parts; here
every decision is relative to a noise level measured on the mesh.

Conventions
-----------
* The detectors run on the repaired **input** mesh, before Loop subdivision (which
  rounds off creases and adds no information), and their edges are then carried to
  the subdivided surface the skeletons use: a marked edge becomes its halves
  (:func:`voroskel.mesh.subdivision.refine_edge_mask`). The input is first given the
  outward orientation of the surface the poles were sorted by.
* Order: :func:`voroskel.robust.noise.estimate_noise` (σ̂ and the noise-corrected edge length
  h_c), :func:`voroskel.robust.creases.detect_creases` (sharp creases, by normal voting; on a
  clean mesh the exact dihedral-angle creases take the place of the voted ones near
  them, :func:`voroskel.robust.creases.prefer_exact`), then
  :func:`voroskel.robust.crests.detect_crests` (curvature extrema). Creases win: a crest edge
  with a vertex closer than ``crest_clearance`` h_c to a crease vertex is the
  crease's own rounding and is dropped; the pieces this leaves shorter than
  ``min_piece`` h_c go too.
* Parameters: :class:`voroskel.params.RobustParams`; its ``sensitivity`` is applied to the
  strength thresholds once, here (:meth:`~voroskel.params.RobustParams.scaled`).
* Ridges are convex, ravines concave (outward mesh); an edge may be both only where a
  crease and a crest of opposite kinds meet.
"""

from __future__ import annotations

import contextlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel.params import RobustParams
from voroskel.robust import curves

if TYPE_CHECKING:
    from voroskel.mesh.adjacency import Topology
    from voroskel.robust.noise import NoiseEstimate


@dataclass(frozen=True)
class RobustFeatures:
    """The robust ridges and ravines of one mesh, and what they were decided from.

    Attributes
    ----------
    ridge, ravine : (m,) bool arrays
        Per edge of the mesh the detectors ran on.
    noise : NoiseEstimate
    crease_ridge, crease_ravine, crest_ridge, crest_ravine : (m,) bool arrays
        The two detectors' own curves (before the merge).
    strength : (n,) float array
        Per vertex, how strongly it is on a crease or a crest, in units of the strength
        that seeds a line (:func:`feature_strength`).
    shift_ridge, shift_ravine : (n, 3) float arrays
        Per vertex of a ridge (ravine) edge, the step to where its detector fitted the
        feature (:func:`feature_shifts`); 0 elsewhere.
    pinned : (n,) bool array
        The vertices of exact creases, which lie on their crease.
    info : dict
        JSON-able numbers for the summary.
    """

    ridge: np.ndarray
    ravine: np.ndarray
    noise: NoiseEstimate
    crease_ridge: np.ndarray
    crease_ravine: np.ndarray
    crest_ridge: np.ndarray
    crest_ravine: np.ndarray
    info: dict[str, Any]
    strength: np.ndarray | None = None
    shift_ridge: np.ndarray | None = None
    shift_ravine: np.ndarray | None = None
    pinned: np.ndarray | None = None


def feature_strength(edges: np.ndarray, crease_m2: np.ndarray, crest_anisotropy: np.ndarray,
                     crest_edges: np.ndarray, params: RobustParams) -> np.ndarray:
    """Per vertex, how strongly it lies on a crease or a crest, in units of the strength
    a line's seed needs (1 there; the thresholds as scaled by the sensitivity).

    The crease measure m2 is a field that peaks on creases, so it counts everywhere; the
    crest anisotropy ``(k1 - k2) / sigma_k`` is high on any elongated surface (the whole
    of an ellipsoid), so it counts only on the vertices of crest lines.

    Parameters
    ----------
    edges : (m, 2) int array
    crease_m2 : (n,) float array
        :attr:`voroskel.robust.creases.Creases.strength`.
    crest_anisotropy : (n,) float array
        :attr:`voroskel.robust.crests.Crests.strength`.
    crest_edges : (m,) bool array
        The crest lines (ridges and ravines) kept after the merge.
    params : RobustParams
        After :meth:`~voroskel.params.RobustParams.scaled`.
    """
    crest = np.zeros(len(crease_m2))
    on = np.unique(edges[crest_edges].ravel())
    crest[on] = crest_anisotropy[on] / params.crests.strong_strength
    return np.maximum(crease_m2 / params.creases.seed_strength, crest)


def feature_shifts(edges: np.ndarray, n: int, crease: np.ndarray, crest: np.ndarray,
                   crease_shift: np.ndarray | None, crest_shift: np.ndarray | None
                   ) -> np.ndarray:
    """Per vertex of one kind's edges, the step to its feature: the crest field's on
    crest vertices, the wedge fit's on crease vertices (creases win where both are).

    Parameters
    ----------
    edges : (m, 2) int array
    n : int
    crease, crest : (m,) bool arrays
        The kind's crease edges and its crest edges kept by the merge.
    crease_shift, crest_shift : (n, 3) float arrays or None
        :attr:`voroskel.robust.creases.Creases.shift`,
        :attr:`voroskel.robust.crests.Crests.shift_ridge` (or ``shift_ravine``).
    """
    out = np.zeros((n, 3))
    for mask, shift in ((crest, crest_shift), (crease, crease_shift)):
        if shift is not None and mask.any():
            v = np.unique(edges[mask].ravel())
            out[v] = shift[v]
    return out


def merge(mesh: Topology, noise: NoiseEstimate, creases: Any, crests: Any,
          params: RobustParams) -> tuple[np.ndarray, np.ndarray]:
    """Creases, and the crests that are not a crease's rounding (see the conventions).

    Parameters
    ----------
    mesh : Topology
    noise : NoiseEstimate
    creases : Creases
        ``ridge``, ``ravine`` masks and ``crease_vertices`` (n,) bool.
    crests : Crests
        ``ridge``, ``ravine`` masks.
    params : RobustParams
        ``crest_clearance`` and ``min_piece``.

    Returns
    -------
    ridge, ravine : (m,) bool arrays
    """
    V, edges = mesh.V, mesh.ev
    near = curves.within(V, creases.crease_vertices, params.crest_clearance * noise.h_c)
    clear = ~(near[edges[:, 0]] | near[edges[:, 1]])
    out = []
    for crease, crest in ((creases.ridge, crests.ridge), (creases.ravine, crests.ravine)):
        kept = curves.drop_short(crest & clear, V, edges, params.min_piece * noise.h_c)
        out.append(crease | kept)
    return out[0], out[1]


def detect(mesh: Topology, params: RobustParams | None = None, stage: Any = None
           ) -> RobustFeatures:
    """Robust ridges and ravines of a clean, outward-oriented mesh.

    Parameters
    ----------
    mesh : Topology
        Its edges in OpenMesh order (:mod:`voroskel.mesh.topology`); the masks index them.
        The detectors share its adjacency (built once, on first use).
    params : RobustParams, optional
        Default: ``RobustParams()``.
    stage : callable, optional
        ``stage(name)`` returns a context manager timing that part (the pipeline's
        timer); names ``"noise"``, ``"creases"``, ``"crests"``, ``"merge"``. The creases
        and the crests are found in two threads at once, so their times overlap.

    Returns
    -------
    RobustFeatures
    """
    from voroskel.robust.creases import detect_creases, prefer_exact
    from voroskel.robust.crests import detect_crests
    from voroskel.robust.noise import estimate_noise

    given = params or RobustParams()
    p = given.scaled()
    timed = stage or (lambda name: contextlib.nullcontext())
    with timed("noise"):
        noise = estimate_noise(mesh, p.noise)
    # what the detectors share, built once before the two threads ask for it
    for name in ("vertex_normals", "vertex_areas", "edge_lengths", "face_edges", "ring"):
        getattr(mesh, name)

    def crests() -> Any:
        with timed("crests"):
            return detect_crests(mesh, noise, p.crests)

    # the two detectors are independent: the crests (compiled fits, numpy releasing the
    # GIL) in a thread beside the creases; the same results either way
    with ThreadPoolExecutor(1) as pool:
        crest_job = pool.submit(crests)
        with timed("creases"):
            voted = detect_creases(mesh, noise, p.creases)
            cr, fade = prefer_exact(voted, mesh, noise, p.creases)
        ct = crest_job.result()
    with timed("merge"):
        ridge, ravine = merge(mesh, noise, cr, ct, p)
    info = {
        "noise_sigma": float(noise.sigma), "noise_sigma_over_h": float(noise.sigma / noise.h),
        "mean_edge_length": float(noise.h), "corrected_edge_length": float(noise.h_c),
        "exact_crease_fade": float(fade),
        "clean_mesh_exact_creases": bool(cr is not voted),
        "crease_ridge_edges": int(cr.ridge.sum()), "crease_ravine_edges": int(cr.ravine.sum()),
        "crest_ridge_edges": int(ct.ridge.sum()), "crest_ravine_edges": int(ct.ravine.sum()),
        "crest_fit_radius": float(ct.rho),
        "detected_on_vertices": len(mesh.V),
    }
    n, ev = len(mesh.V), mesh.ev
    return RobustFeatures(ridge=ridge, ravine=ravine, noise=noise, crease_ridge=cr.ridge,
                          crease_ravine=cr.ravine, crest_ridge=ct.ridge,
                          crest_ravine=ct.ravine, info=info,
                          strength=feature_strength(
                              mesh.ev, voted.strength, ct.strength,
                              (ct.ridge | ct.ravine) & (ridge | ravine), p),
                          shift_ridge=feature_shifts(ev, n, cr.ridge, ct.ridge & ridge,
                                                     cr.shift, ct.shift_ridge),
                          shift_ravine=feature_shifts(ev, n, cr.ravine, ct.ravine & ravine,
                                                      cr.shift, ct.shift_ravine),
                          pinned=cr.exact if cr.exact is not None else np.zeros(n, bool))


def align_orientation(Vc: np.ndarray, Fc: np.ndarray, components: np.ndarray,
                      fine_normals: np.ndarray) -> np.ndarray:
    """Flip the components of the coarse mesh whose normals oppose the fine surface's.

    Loop subdivision keeps the coarse vertices first, so vertex ``v`` of the coarse
    mesh is vertex ``v`` of the fine one; a component is flipped when most of its
    vertices' normals point against the fine normals there (the outward orientation
    was decided on the fine surface).

    Parameters
    ----------
    Vc, Fc : arrays
        The coarse mesh.
    components : (fc,) int array
        Component of every coarse triangle.
    fine_normals : (nf, 3) float array
        Outward unit vertex normals of the fine surface.

    Returns
    -------
    (fc, 3) int array
    """
    from voroskel.mesh.orientation import vertex_normals

    n = vertex_normals(Vc, Fc)
    agree = np.einsum("ij,ij->i", n, fine_normals[: len(Vc)]) >= 0
    votes = np.zeros((int(components.max()) + 1, 2))
    for k in range(3):  # corners of each triangle vote for their component
        np.add.at(votes, (components, agree[Fc[:, k]].astype(int)), 1.0)
    flip = (votes[:, 0] > votes[:, 1])[components]
    if not flip.any():
        return Fc
    out = Fc.copy()
    out[flip] = out[flip][:, ::-1]
    return out
