"""Every number that can change an output, with its default and why it is that.

The paper is Yoshizawa, Belyaev, Seidel, "A 3D Voronoi-based Skeleton and Associated
Surface Features", Pacific Graphics 2002; section and figure numbers below refer to
it. The robust method's numbers (``Params.robust``: :mod:`voroskel.robust`) are ours;
each says which study or measurement chose it.

One object, :class:`Params`, frozen: the pipeline's own fields (the skeleton, the
paper's sharp edges), the section :class:`RobustParams`, itself grouped by stage
(:class:`NoiseParams`, :class:`CreaseParams`, :class:`CrestParams`), and the section
:class:`CloudParams` of point clouds (:func:`voroskel.cloud.extract_cloud`), grouped
likewise (:class:`PointParams`, :class:`CoconeParams`, :class:`PointCreaseParams`,
:class:`PointCurveParams`; the mesh pipeline reads none of it). Functions receive
the part they need explicitly; compiled code receives the values as arguments. Every
field has a ``help`` (what it means) and a ``why`` (where its default comes from).

* The command line is generated from these fields (:meth:`Params.add_arguments`): one
  ``--option`` per field, in one argument group per section, with the field's help;
  a field ``x`` of a robust stage ``s`` is ``--s-x`` (``--creases-pca-radius``), the
  robust method's own fields have their plain names (``--sensitivity``); the point
  clouds' keep their section's (``--cloud-labels``, ``--cloud-creases-half-width``).
* ``summary.json`` records every field (:meth:`Params.to_dict`), and
  :meth:`Params.from_file` reads that summary (or a JSON file of parameters, nested or
  flat, complete or not) back: a run repeats from its own summary.
* Keyword changes take the same flat names (:meth:`Params.replace`):
  ``Params().replace(sensitivity=1.5, crests_rho_min=5.0)``.

This module imports no geometry library, so building the command line stays fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from voroskel.backends import AUTO_ORDER, BACKEND_CHOICES, BACKENDS, get_backend
from voroskel.errors import InputError


def _f(default: Any, help: str, why: str, *, kind: type | None = None,
       optional: bool = False, choices: tuple[str, ...] | None = None,
       low: float | None = None, high: float | None = None, above: float | None = None,
       below: float | None = None, registry: bool = False, section: str = "") -> Any:
    """A parameter field: its meaning (``help``), the reason for its default (``why``),
    its type and its bounds (``low <= x <= high``, ``above < x < below``; ``optional``:
    None allowed; ``registry``: the choices are a registry's, which checks the value
    itself)."""
    meta = {"help": help, "why": why, "kind": kind or type(default), "optional": optional,
            "choices": choices, "low": low, "high": high, "above": above, "below": below,
            "registry": registry, "section": section}
    return field(default=default, metadata=meta)


def _group(cls: type, help: str) -> Any:
    """A nested section of parameters (a frozen dataclass of fields)."""
    return field(default_factory=cls, metadata={"group": cls, "help": help})


# --------------------------------------------------------------------------- robust


@dataclass(frozen=True)
class NoiseParams:
    """The noise level and the edge-length scale (:mod:`voroskel.robust.noise`)."""

    fit_radius: float = _f(
        1.75, "Quadric fit radius of the noise estimate, in edge lengths.",
        "About two rings: enough points (about 11) for six terms, small enough that "
        "curvature barely shows.", above=0.0)
    quantile: float = _f(
        25.0, "Percentile of the per-centre fit variances taken as the noise variance.",
        "A low percentile skips creases and corners, where the quadric cannot follow "
        "the surface; the chi-square correction makes pure noise come back as itself.",
        above=0.0, high=100.0)
    min_points: int = _f(
        9, "Fits with fewer points are not used.",
        "Three residual degrees of freedom for the six terms; fewer are too noisy.",
        low=7)
    rounds: int = _f(
        2, "Estimation rounds; each after the first fits at the corrected scale.",
        "Noise lengthens the edges, so the first round's radius is too large; a second "
        "round at the corrected scale settles it (a third moves sigma by < 1 %).", low=1)
    max_centres: int = _f(
        10_000, "Largest number of fit centres (a fixed-seed sample beyond it).",
        "A percentile of 10,000 fits is that of all vertices within 1 % (measured on "
        "the comparison shapes); bounds the cost.", low=1)
    seed: int = _f(0, "Seed of the sample of fit centres.",
                   "Any fixed seed: the estimate is deterministic for a mesh.", low=0)
    ridge: float = _f(
        1e-9, "Relative Tikhonov term of the 6 x 6 normal equations.",
        "Keeps degenerate neighbourhoods finite, far below any residual that counts.",
        low=0.0)


@dataclass(frozen=True)
class CreaseParams:
    """Sharp creases by normal voting and a wedge fit (:mod:`voroskel.robust.creases`).

    Radii and lengths are in the noise-corrected mean edge length ``h_c``.
    """

    pca_radius: float = _f(
        3.0, "Radius of the ball whose area-weighted PCA gives each vertex's normal (h_c).",
        "Enough vertices (about 30) for a stable normal under noise (the crease study, "
        "issue 11).", above=0.0)
    vote_radius: float = _f(
        2.0, "Radius of the normal-voting tensor (h_c).",
        "The tensor must see the normals of both sheets of a crease (crease study).",
        above=0.0)
    band_strength: float = _f(
        0.02, "Crease measure m2 above which a vertex is in the band (before sensitivity).",
        "Above the noise floor of smooth sheets, about 0.01 at 0.5 % noise (crease "
        "study).", low=0.0, high=1.0)
    seed_strength: float = _f(
        0.05, "Hysteresis seed: every crease curve must reach this m2 (before sensitivity).",
        "A curve must pass a vertex sure of a crease; 2.5 times the band (crease study).",
        low=0.0, high=1.0)
    fit_radius: float = _f(
        2.5, "Radius of the wedge fits (h_c).",
        "Two to three rings on each side of the crease (crease study).", above=0.0)
    offset_range: float = _f(
        2.0, "Crease offsets scanned either side of a band vertex (h_c).",
        "The crease may lie two edges off the band vertex (crease study).", above=0.0)
    offset_step: float = _f(
        0.125, "Step of the offset scan (h_c).",
        "Finer than the acceptance below (three quarters of an edge).", above=0.0)
    max_offset: float = _f(
        0.75, "A candidate's crease lies within this fraction of its local edge length.",
        "The crease passes through the vertex, up to rounding of the scan (crease study).",
        above=0.0)
    nms_radius: float = _f(
        1.0, "Non-maximum suppression radius across the crease (h_c).",
        "One crease vertex per edge across (crease study).", low=0.0)
    along_cos: float = _f(
        0.5, "Crease edges run within this cosine (60 degrees) of the crease direction.",
        "Lets a crease follow a mesh whose edges are not aligned with it (crease study).",
        low=-1.0, high=1.0)
    gap: float = _f(
        2.5, "Largest bridge cost between chain ends (h_c).",
        "Gaps of about two edges are closed (crease study).", low=0.0)
    bridge_cos: float = _f(
        0.5, "A bridge leaves a chain end within this cosine (60 degrees) of its last edge.",
        "Ahead of the chain, not back along it (crease study).", low=-1.0, high=1.0)
    loop_gap: float = _f(
        1.5, "A bridge closing a chain into a loop spans more than this (median edges).",
        "Shorter closures are the chain's own neighbours, not a loop (crease study).",
        low=0.0)
    spur: float = _f(3.0, "Longest spur pruned (h_c).",
                     "Spurs of up to three edges are noise (crease study).", low=0.0)
    spur_rounds: int = _f(2, "Spur pruning rounds.",
                          "Removing one spur can expose another; two rounds settle it.",
                          low=0)
    cycle_edges: int = _f(
        12, "Cycles of at most this many edges + 1 are broken.",
        "Noise loops; real closed creases of the comparison shapes are longer.", low=2)
    passes: int = _f(
        2, "Bridge-and-clean passes.",
        "The second bridges the ends the first pruning left (crease study).", low=1)
    min_length: float = _f(2.0, "Crease pieces shorter than this are dropped (h_c).",
                           "Two edges: shorter pieces are specks (crease study).", low=0.0)
    offset_cost: float = _f(
        1.0, "Path cost per unit of relative offset of an edge's end points.",
        "Paths keep to the crease vertices (crease study).", low=0.0)
    turn_cost: float = _f(
        2.0, "Path cost per unit of (1 - cos) to the crease direction.",
        "Paths do not zigzag (crease study).", low=0.0)
    type_smoothing: int = _f(
        2, "Averaging rounds of the wedge slope along a curve before typing it.",
        "A curve's type does not flicker from vertex to vertex (crease study).", low=0)
    local_length_rounds: int = _f(
        2, "Averaging rounds of each vertex's local edge length over its ring.",
        "Uneven meshes: a vertex's own edges alone vary too much (crease study).", low=0)
    min_fit_points: int = _f(
        7, "Wedge fits with fewer points are taken as lying on their crease.",
        "Fewer leave no residual degree of freedom (big CAD triangles, whose vertices "
        "lie on their creases).", low=0)
    planar_rss: float = _f(
        1e-12, "Fits with a quadric residual below this (h_c^2 per unit weight) are planar.",
        "An RMS residual of 1e-6 h_c: no crease in reach; rounding would decide.",
        low=0.0)
    ridge: float = _f(1e-13, "Relative Tikhonov term of the 5-term wedge normal equations.",
                      "Keeps degenerate fits finite, far below the planar residual.",
                      low=0.0)
    collinear: float = _f(
        1e-6, "PCA balls flatter than this (lambda1 / lambda2) vote with their triangles.",
        "Nearly collinear points span no plane (a vertex of an uneven mesh with one to "
        "three neighbours in its ball).", low=0.0)
    exact_angle: float = _f(
        30.0, "Smallest dihedral angle (degrees) of an exact crease edge.",
        "The usual CAD feature angle.", above=0.0, high=180.0)
    exact_z: float = _f(
        6.0, "An exact crease edge's dihedral angle exceeds this many standard deviations "
        "of the angle noise alone would give it.",
        "Six standard deviations: no noise-made edge on a mesh of 10^5 edges.", low=0.0)
    exact_clearance: float = _f(
        1.5, "Voted crease edges this close to an exact crease (h_c) give way to it.",
        "The same crease found less precisely, one or two edges off.", low=0.0)
    exact_max_single: float = _f(
        0.1, "Exact creases count as curves when at most this share of their polylines "
        "are single edges.", "Measured: 0 on every CAD part and analytic shape, "
        "0.45-0.62 on clean scans (Igea, spot, mannequin, the raw bunny), whose sharp "
        "dihedral angles are scattered folds.", low=0.0, high=1.0)
    exact_band: float = _f(
        1.25, "Exact creases fade out across this factor either side of each gate (noise "
        "and curve share): long exact pieces first, none beyond the band.",
        "A switch at one value turns a rounding-level change of the noise estimate into a "
        "different method; 1.25 keeps every comparison shape and scan measured outside "
        "the band but the raw bunny (noise gate 1.05), whose curve share is far outside.",
        low=1.0)
    exact_fade_length: float = _f(
        8.0, "Inside the band, the length (h_c) an exact crease piece needs at the band's "
        "middle (it grows without bound toward the band's noisy end).",
        "Eight edges: whole creases pass, the pieces the edge test leaves at moderate "
        "noise do not.", above=0.0)


@dataclass(frozen=True)
class CrestParams:
    """Smooth crests, curvature extrema at a scale set by the noise
    (:mod:`voroskel.robust.crests`). Lengths are in ``h_c``."""

    rho_coef: float = _f(
        9.5, "Fit radius coefficient: rho = rho_coef (sigma/h)^rho_power h, clipped.",
        "Calibrated on the crest study's tuning shapes (issue 12): 4 h clean, about 6 h "
        "at 0.25 % noise, 8 h at 1 %.", above=0.0)
    rho_power: float = _f(
        0.25, "Power of the noise in the fit radius.",
        "The noise's position error falls like rho^-4 while the shape's bias grows like "
        "rho^2.", low=0.0)
    rho_min: float = _f(4.0, "Smallest fit radius (h).",
                        "Below 4 h creases fragment on clean meshes (twin: F1 0.73).",
                        above=0.0)
    rho_max: float = _f(9.0, "Largest fit radius (h).",
                        "Beyond it nearby creases bias the crests more than noise does.",
                        above=0.0)
    kfield_ratio: float = _f(
        1.6, "Kernel radius of the crest-field fit over the fit radius.",
        "A wider, flatter weight for the derivative of k (helped the noisy twin).",
        above=0.0)
    tukey: float = _f(4.685, "Tukey constant of the curvature fit's robust weights.",
                      "95 % efficiency under Gaussian residuals.", above=0.0)
    robust_floor: float = _f(
        0.1, "Floor of the robust residual scale (h).",
        "A clean mesh still has rounding and model error.", low=0.0)
    kfield_tukey: float = _f(3.0, "Tukey cut of the crest-field fit, in its RMS residuals.",
                             "The crest study's value.", above=0.0)
    quadric_rounds: int = _f(
        1, "Tukey rounds of the curvature fit after its plain fit.",
        "The study had two: a second moves its results less than a 1 % change of rho, "
        "for 10 % of the time.", low=0)
    kfield_rounds: int = _f(1, "Tukey rounds of the crest-field fit.",
                            "As for the curvature fit.", low=0)
    c_k: float = _f(9.0, "Curvature noise of one fit: std(k) = c_k sigma h / rho^3.",
                    "Measured: 8.5-9.4 on the ellipsoid, 7-8 on the twin.", above=0.0)
    sigma_floor: float = _f(0.02, "Noise floor of the strength, in h.",
                            "Clean meshes still have discretization noise.", low=0.0)
    weak_strength: float = _f(
        2.0, "Strength (k1 - k2) / std(k) both ends of a crest edge need (before "
        "sensitivity).", "Two standard deviations (crest study).", low=0.0)
    strong_strength: float = _f(
        4.0, "Strength some edge of a kept crest line needs (before sensitivity).",
        "Four standard deviations (crest study).", low=0.0)
    min_length: float = _f(2.0, "Shortest kept crest line, in fit radii.",
                           "Shorter lines are noise at the fit's own scale.", low=0.0)
    t_tol: float = _f(
        0.1, "Slack of the crossing test, in edge projections.",
        "A crest through a vertex counts on both of its sides (the peanut's neck lies "
        "exactly on a vertex ring).", low=0.0)
    spur: float = _f(3.0, "Spurs up to this long are pruned (h).", "As for creases.",
                     low=0.0)
    spur_rounds: int = _f(2, "Spur pruning rounds.", "As for creases.", low=0)
    gap_h: float = _f(3.0, "Gaps up to max(gap_h h, gap_rho rho) between chain ends close.",
                      "Three edges, or one fit radius (crest study).", low=0.0)
    gap_rho: float = _f(1.0, "The gap bound in fit radii: gaps up to max(gap_h h, gap_rho "
                        "rho) close.", "One fit radius: the crest field is smooth at that "
                        "scale (crest study).", low=0.0)
    gap_cos: float = _f(
        0.7, "Two chain ends join when both crest directions point at the other end "
        "within this cosine (about 45 degrees).", "Crest study.", low=-1.0, high=1.0)
    gap_samples: int = _f(12, "Samples of the straight segment of a closed gap.",
                          "One per quarter edge for the longest gap.", low=1)
    thin_rounds: int = _f(3, "Thinning rounds at junctions (each removes one layer of "
                          "rungs).", "Ladders of the noisy twin are three rungs deep.",
                          low=0)
    across_cos: float = _f(
        0.5, "Edges at a junction running across the crest by more than this cosine may go.",
        "30 degrees off the crest line (crest study).", low=-1.0, high=1.0)
    ridge: float = _f(1e-7, "Relative Tikhonov term of the 6 x 6 fit systems.",
                      "Near-degenerate neighbourhoods stay finite.", low=0.0)
    min_points: int = _f(6, "Fewest points a curvature fit needs.",
                         "The quadric has six terms.", low=1)


@dataclass(frozen=True)
class LineParams:
    """The robust method's sub-edge polylines on the input surface
    (:mod:`voroskel.lines.subedge`). Lengths are in ``h_c``."""

    placement: str = _f(
        "subedge", "Where the polylines run: 'subedge' (each point moved to the crest or "
        "crease the detectors fitted, smoothed, projected onto the triangles) or 'edges' "
        "(the chains of input-mesh edges, as 0.4 drew them).",
        "Issue 24: edge chains lie up to half an edge off a crest; the fits know better.",
        choices=("subedge", "edges"))
    max_shift: float = _f(
        1.0, "Largest move of a line point from its vertex toward the fitted feature (h_c).",
        "A chain vertex lies within an edge of its feature (the crest crossing test and "
        "the crease offset test accept no more); a larger step is a fit's outlier.",
        low=0.0)
    smooth_rounds: int = _f(
        2, "Rounds of smoothing along each line, each followed by a projection onto the "
        "surface; ends, junctions and exact creases stay.",
        "Two rounds take the staircase of per-vertex fits out (noise) and move a curve of "
        "radius R by about 0.5 h^2 / R (h the edge length) at most.", low=0)
    smooth_creases: bool = _f(
        False, "Smooth the points of crease lines too (by default only crest lines are "
        "smoothed; crease points stay where their wedge fit put them).",
        "Measured (issue 24, one-to-one F1, 3 seeds): smoothing crease points lost 0.03-0.04 "
        "on fandisk at 0.5 % noise and the block at 1 %; the wedge fit already averages "
        "over its ball.")
    smooth_weight: float = _f(
        0.5, "Weight of the neighbours' mean in one smoothing round.",
        "Half: the fastest decay of the zigzag between vertices without overshooting.",
        low=0.0, high=1.0)
    gap: float = _f(
        3.0, "Line ends at most this far apart (h_c) join when both point at each other.",
        "The crest detector's own gap bound (gap_h): three edges.", low=0.0)
    gap_cos: float = _f(
        0.7, "Two line ends join when each one's direction points at the other within this "
        "cosine (about 45 degrees).", "The crest detector's gap_cos.", low=0.0, high=1.0)
    end_edges: int = _f(
        3, "Edges back from a line end over which its direction is taken for the joins.",
        "Three edges: one edge's direction is the mesh's zigzag, more bends with the "
        "curve.", low=1)
    min_strength: float = _f(
        2.0, "Polylines whose strength (the feature strength integrated over their length, "
        "in edge lengths at the seed threshold) is below this go (divided by the "
        "sensitivity).",
        "Two edge lengths at the seed threshold: a line that is neither longer nor stronger "
        "than that is a speck.", low=0.0)


@dataclass(frozen=True)
class RobustParams:
    """The robust ridges and ravines (:mod:`voroskel.robust`): one knob and the stages.

    ``sensitivity`` moves every strength threshold at once: creases' band and seed
    (m2) and crests' weak and strong strengths are divided by it, so 2 draws more and
    fainter lines, 0.5 fewer and surer ones; 1 is the calibrated default
    (:meth:`scaled`). The exact creases of clean meshes keep their angle: scaled too,
    a smaller angle let the facets of curved CAD faces in and broke the creases' curve
    test (measured: the clean block's lines fell from 507 to 406 edge lengths at 2).
    """

    sensitivity: float = _f(
        1.0, "One knob for more (> 1) or fewer (< 1) lines: every strength threshold of "
        "the robust detectors is divided by it.",
        "1 is the calibrated parameter set of the crease and crest studies.", above=0.0)
    crest_clearance: float = _f(
        2.0, "Crest edges this close to a crease vertex (h_c) are the crease's rounding.",
        "Two edges: the crest fit's own radius sees the crease from there.", low=0.0)
    min_piece: float = _f(
        4.0, "Crest pieces left shorter than this (h_c) after the clearance go.",
        "Four edges: shorter remnants are the crease's rounding too.", low=0.0)
    through_junction_deg: float = _f(
        60.0, "Polylines run straight through a junction between its two edges that turn "
        "least, if by less than this (degrees).",
        "A T gives one through-line and a branch, a crossing two through-lines.",
        low=0.0, high=180.0)
    sparse_rounds: int = _f(
        2, "From this many Loop rounds on, a robust run warns that the input was sparse.",
        "The paper's mannequin (689 vertices) needs two rounds; its detail a few input "
        "edges wide is then below the detectors' scale.", low=0)
    noise: NoiseParams = _group(NoiseParams, "noise level and scale")
    creases: CreaseParams = _group(CreaseParams, "sharp creases")
    crests: CrestParams = _group(CrestParams, "smooth crests")
    lines: LineParams = _group(LineParams, "sub-edge polylines")

    def scaled(self) -> RobustParams:
        """These parameters with the sensitivity applied to the strength thresholds."""
        s = self.sensitivity
        if s == 1.0:
            return self
        cr, ct = self.creases, self.crests
        return dataclasses.replace(
            self, sensitivity=1.0,
            creases=dataclasses.replace(cr, band_strength=cr.band_strength / s,
                                        seed_strength=cr.seed_strength / s),
            crests=dataclasses.replace(ct, weak_strength=ct.weak_strength / s,
                                       strong_strength=ct.strong_strength / s),
            lines=dataclasses.replace(self.lines,
                                      min_strength=self.lines.min_strength / s))


# --------------------------------------------------------------------------- point clouds

#: Shared by the mesh pipeline (``Params.degenerate_tolerance``, ``empty_ball_rounds``)
#: and the poles of a point cloud (:class:`PointParams`): the same Delaunay, the same
#: safeguards.
_DEGENERATE_TOLERANCE = 1e-10
_EMPTY_BALL_ROUNDS = 20
#: Why the point balls are 5/6 of the mesh method's: in density spacings
#: (``spacing_neighbors``) the mesh radii gave a median MCC of 0.60 on the clean PCED
#: development clouds, 5/6 of them 0.81 (noise4: 0.21, 0.22): CAD parts have walls and
#: steps one or two spacings wide, which the larger balls straddle; on sampled analytic
#: shapes both sizes find the same creases.
_SMALLER = "5/6 of the mesh method's ball, measured on the PCED development clouds"
#: Section class -> its path in :class:`Params` (filled below, for the messages of
#: :func:`_check_section`).
_SECTION_PATHS: dict[type, tuple[str, ...]] = {}


def _check_section(obj: Any) -> None:
    """Check a point-cloud section's own values against their bounds, so a section made
    on its own (``PointCreaseParams(half_width=0)``) is refused as inside :class:`Params`.

    Raises
    ------
    InputError
        Naming the first bad value by its flat name (``cloud_creases_half_width``).
    """
    path = _SECTION_PATHS.get(type(obj), ())
    for f in dataclasses.fields(obj):
        if "group" not in f.metadata:
            _check(_flat_name((*path, f.name)) if path else f.name, getattr(obj, f.name),
                   f.metadata)


@dataclass(frozen=True)
class PointParams:
    """The poles and their orientation of a point cloud (:mod:`voroskel.points.poles`,
    :mod:`voroskel.points.orient`)."""

    degenerate_tolerance: float = _f(
        _DEGENERATE_TOLERANCE, "A tetrahedron of the points' Delaunay flatter than this "
        "(6|vol| / (|b||c||d|)) has no reliable circumcenter and gives no pole.",
        "The mesh pipeline's value (degenerate_tolerance): flat tetrahedra of cospherical "
        "points sit at 1e-16, real ones far above.", low=0.0)
    merge_tolerance: float = _f(
        1e-9, "Points nearer than this many bounding-box diagonals are one point when a "
        "cloud is read.",
        "The Delaunay needs distinct points, and scanners repeat samples at rounding "
        "distance.", low=0.0)
    max_checks: int = _f(
        _EMPTY_BALL_ROUNDS, "Rounds of the empty-ball check of an inexact backend's "
        "(Qhull's) poles.",
        "The mesh pipeline's empty_ball_rounds: meshes settle after 2-3 rounds; 20 only "
        "bounds a pathological input.", low=1)
    neighbors: int = _f(
        10, "Neighbours per point of the graph whose spanning tree orients the pole lines.",
        "Enough that a sample's graph is connected across its gaps, few enough that it "
        "does not reach across thin parts (Hoppe et al. 1992 use about this many).", low=1)
    plane_weight: float = _f(
        0.0, "Weight of an edge's departure from the tangent planes, added to its "
        "orientation-tree weight 1 - |a_ij| (0: off).",
        "Keeps Hoppe's rule from crossing between the facing sheets of thin parts, whose "
        "lines are parallel too; off: the edge rule needs none.", low=0.0)
    orientation_rule: str = _f(
        "edge", "How neighbours' pole lines agree in the orientation tree: 'edge' (the "
        "normal projected on their edge) or 'hoppe' (Hoppe's plain dot product).",
        "The edge rule is reliable across creases, where the two sheets' normals differ.",
        choices=("edge", "hoppe"))

    def __post_init__(self) -> None:
        _check_section(self)


@dataclass(frozen=True)
class CoconeParams:
    """The Cocone reconstruction of a point cloud (:mod:`voroskel.points.cocone`)."""

    theta: float = _f(
        math.pi / 8, "Half-opening of the cocone around the estimated tangent plane, in "
        "radians.",
        "The paper's pi/8 (Amenta, Choi, Dey, Leekha), which its proof needs for samples "
        "of density 0.05 (it works in practice far beyond that).",
        above=0.0, high=math.pi / 2)
    sharp_gap: float = _f(
        1.5 * math.pi, "An edge whose incident candidate triangles leave a dihedral gap "
        "above this (radians) is sharp, and its triangles are pruned.",
        "The paper's 3 pi/2: all incident triangles within a quarter turn of each other.",
        above=0.0, high=2 * math.pi)
    boundary_rounds: int = _f(
        1, "Rounds of pruning in which an edge of one candidate triangle counts as sharp "
        "too (later rounds prune only edges of two or more triangles within a quarter "
        "turn).",
        "The paper's rule, for closed surfaces, prunes so in every round; one round "
        "removes the dangling flaps of the candidates, more erode every hole left at an "
        "undersampled crease ring by ring (all rounds: a sampled box loses every "
        "triangle).", low=0)
    max_prune_rounds: int = _f(
        1000, "Most rounds of sharp-edge pruning (each removes the triangles at the sharp "
        "edges of the last).",
        "A hole erodes one ring per round, so this only bounds the work.", low=0)

    def __post_init__(self) -> None:
        _check_section(self)


@dataclass(frozen=True)
class PointCreaseParams:
    """The crease labels of a cloud's points (:func:`voroskel.points.creases.
    detect_point_creases`); lengths in spacings ``h_c``.

    One fixed set for every cloud; the fields shared with the mesh method keep its
    values (:class:`CreaseParams`, the crease study's), except the four ball radii (5/6
    of the mesh method's, said in each).
    """

    pca_radius: float = _f(
        2.5, "Radius of the ball whose PCA gives each point's normal, in spacings h_c.",
        _SMALLER + " (the mesh method's 3.0 at its PCA ball)", above=0.0)
    vote_radius: float = _f(
        1.67, "Radius of the normal-voting tensor of a point, in spacings h_c.",
        _SMALLER + " (the mesh method's 2.0: it must still see the normals of both sheets "
        "of a crease)", above=0.0)
    fit_radius: float = _f(
        2.08, "Radius of the wedge fits, in spacings h_c.",
        _SMALLER + " (the mesh method's 2.5: two to three rows of points on each side of "
        "the crease)", above=0.0)
    offset_range: float = _f(
        1.67, "Crease offsets scanned either side of a band point, in spacings h_c.",
        _SMALLER + " (the mesh method's 2.0)", above=0.0)
    offset_step: float = _f(
        CreaseParams.offset_step, "Step of the offset scan, in spacings h_c.",
        "The mesh method's step, a quarter of the half-width below.", above=0.0)
    band_strength: float = _f(
        CreaseParams.band_strength, "Crease measure m2 above which a point is in the band "
        "(before the sensitivity).",
        "The mesh method's band: m2 above the noise floor of smooth sheets.",
        low=0.0, high=1.0)
    seed_strength: float = _f(
        0.08, "Hysteresis seed: every crease piece must pass a point of this m2 (before "
        "the sensitivity).",
        "A piece must pass a point sure of a crease; the points' m2 floor is higher than "
        "a mesh's (0.05): measured maxima 0.05-0.07 on the sampled ellipsoid, torus and "
        "peanut at noise of 0.3 spacings (0.07-0.08 at 0.5), against a median 0.11 on a "
        "box's edges; PCED dev MCC 0.813 / 0.218 either way.", low=0.0, high=1.0)
    half_width: float = _f(
        0.5, "A point is sharp when the crease its wedge fit places is at most this far "
        "from it, in spacings h_c.",
        "The truth of sharp points is one point wide: the points on the edge, the next "
        "row about one spacing off (0.87 h on a hexagonal sampling); half a spacing is "
        "the midpoint between them.", above=0.0)
    max_score: float = _f(
        10.0, "Largest score of a point (half_width over its distance to the crease): the "
        "feature strength of the points nearest their crease line.",
        "Within a twentieth of a spacing a point is on its crease: closer, rounding of the "
        "positions alone would move a score of 1 / distance.", above=1.0)
    link_radius: float = _f(
        2.0, "Sharp points within this distance (h_c) are linked into one crease piece.",
        "Sharp points of one crease are within about a spacing of each other along it; "
        "two spacings bridge single misses.", above=0.0)
    min_points: int = _f(
        4, "Crease pieces of fewer sharp points are dropped.",
        "A piece of crease shorter than about four spacings is a speck (the mesh method "
        "drops pieces under two edges; points are denser along a line than a mesh's "
        "crease vertices).", low=1)
    density_neighbors: int = _f(
        0, "Density weights: 0 weighs every point alike, k > 0 weighs each point by the "
        "area it stands for (from its k-th neighbour distance).",
        "0: uniform weights, the samples at hand being even (measured with k = 8 on the "
        "PCED dev models: clean MCC 0.845 either way, noise4 0.226 against 0.217).", low=0)
    spacing_neighbors: int = _f(
        12, "The spacing h is read from the distance to this k-th neighbour.",
        "The spacing is read from the density, the distance to the k-th neighbour (two "
        "rings of a lattice): the nearest-neighbour distance depends on the sampling "
        "pattern (on an i.i.d. sample its median is 0.43 of the lattice spacing of the "
        "same density, on a grid 1.0).", low=1)
    min_fit_points: int = _f(
        CreaseParams.min_fit_points, "Wedge fits with fewer points are taken as lying on "
        "their crease.",
        "The mesh method's: fewer points leave no residual degree of freedom, the band "
        "decides.", low=0)
    planar_rss: float = _f(
        CreaseParams.planar_rss, "Wedge fits with a quadric residual below this (h_c^2 per "
        "unit weight) are planar.",
        "The mesh method's: fits without residual are planar, rounding would decide.",
        low=0.0)
    collinear: float = _f(
        CreaseParams.collinear, "PCA balls flatter than this (lambda1 / lambda2) do not "
        "vote.",
        "The mesh method's: such balls span no plane (and points have no triangles to "
        "fall back on).", low=0.0)
    ridge: float = _f(
        CreaseParams.ridge, "Relative Tikhonov term of the 5-term wedge normal equations.",
        "The mesh method's: keeps degenerate fits finite, far below the planar residual.",
        low=0.0)
    orient_neighbors: int = _f(
        10, "Neighbours per point of the graph that orients the crease method's normals.",
        "k of the orientation graph, as the point poles' orientation (Hoppe et al. 1992 "
        "use about this many).", low=1)
    noise_fit_radius: float = _f(
        2.5, "Quadric fit radius of the points' noise estimate, in spacings h.",
        "About 20 points for the six quadric terms (the mesh estimate's 1.75 edges hold "
        "about 11 vertices; points are not linked, so a wider ball steadies the "
        "residual).", above=0.0)
    noise_quantile: float = _f(
        25.0, "Percentile of the per-centre fit variances taken as the points' noise "
        "variance.",
        "The mesh estimate's percentile: skips creases and corners, where the quadric "
        "cannot follow.", above=0.0, below=100.0)
    noise_min_points: int = _f(
        9, "Noise fits with fewer points are not used.",
        "The mesh estimate's: three residual degrees of freedom for the six terms.", low=7)
    noise_rounds: int = _f(
        2, "Rounds of the noise estimate; each after the first fits at the corrected "
        "scale.", "The mesh estimate's: the second round fits at the corrected scale.",
        low=1)
    noise_centres: int = _f(
        10_000, "Largest number of noise-fit centres (a fixed-seed sample beyond it).",
        "The mesh estimate's bound on fit centres.", low=1)
    noise_gain: float = _f(
        1.0, "The ball radii grow by 1 + noise_gain sigma / h_c (at most max_scale).",
        "Radii grow by 1 + sigma / h_c: at PCED's noise4 (sigma about 0.6 h) by 1.6, so "
        "the normals and fits average 2.5 times the points; clean clouds keep the "
        "radii.", low=0.0)
    max_scale: float = _f(
        2.0, "Largest growth factor of the ball radii under noise.",
        "Beyond twice the radii the balls span neighbouring creases of CAD parts more "
        "often than noise hurts.", low=1.0)

    def __post_init__(self) -> None:
        _check_section(self)

    def why(self) -> dict[str, str]:
        """Each field's reason."""
        return {f.name: f.metadata["why"] for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class PointCurveParams:
    """How labelled points are chained into polylines (:mod:`voroskel.points.curves`;
    lengths in spacings ``h``)."""

    link_radius: float = _f(
        4.5, "Labelled points within this distance (spacings h) may be linked.",
        "A band half a spacing either side of a line holds a point per spacing of it on "
        "average, with gaps of 2-3.4 spacings on i.i.d. samples (measured on a box edge); "
        "on the sampled shapes 2.5 / 3.5 / 4.5 gave 39 / 28 / 18 polylines for the box's "
        "12 edges.", above=0.0)
    max_turn_deg: float = _f(
        45.0, "A link runs within this angle (degrees) of the curve direction at both its "
        "ends.",
        "A link must run along the curve: a link across two parallel creases is at 90 "
        "degrees to both.", low=0.0, high=180.0)
    max_offset: float = _f(
        1.0, "A link passes within this distance (h) of the curve axis at both its ends.",
        "The point band is one spacing wide, while parallel creases of a thin CAD wall "
        "lie 1.3 spacings apart or more (PCED model 7038).", above=0.0)
    cycle_edges: int = _f(
        12, "A chain of more than this many links whose two ends are within link_radius "
        "closes into a loop.",
        "A closed curve is at least a dozen links round (a circle of radius 2 spacings); "
        "shorter chains do not close.", low=1)
    spur_length: float = _f(
        3.0, "Side branches up to this long (h) are pruned.",
        "The side branches of a band one to two points wide are one or two links long.",
        low=0.0)
    spur_rounds: int = _f(3, "Rounds of spur pruning.",
                          "Removing one spur can expose another behind it.", low=0)
    min_length: float = _f(
        4.0, "Polylines shorter than this (h) are dropped.",
        "A curve shorter than four spacings is a speck, as the point detector's own "
        "min_points.", low=0.0)
    through_deg: float = _f(
        45.0, "A polyline runs straight through a junction where it turns by less than "
        "this (degrees).",
        "The mesh chains' rule (through_junction_deg is 60 there).", low=0.0, high=180.0)

    def __post_init__(self) -> None:
        _check_section(self)

    def to_dict(self) -> dict[str, object]:
        """The fields as a plain dict (for ``summary.json``)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CloudParams:
    """The point-cloud pipeline (:func:`voroskel.cloud.extract_cloud`): where the labels
    come from, the reconstruction, the warnings, and a section per stage."""

    labels: str = _f(
        "points", "Where the point labels come from: 'points' (the robust crease method "
        "on the points' own neighbourhoods, no surface needed) or 'surface' (the mesh "
        "pipeline's lines on the Cocone reconstruction, smooth crests too; always so "
        "with --method paper, whose sharp edges are those of the skeletal meshes).",
        "Measured on the PCED development clouds: median MCC 0.81 clean / 0.22 noisy "
        "from the points, 0.52 / 0.12 through the Cocone.",
        choices=("points", "surface"))
    reconstruct: bool = _f(
        False, "Also reconstruct the Cocone surface and run the mesh pipeline on it (the "
        "paper's skeletal meshes of the cloud, surface.ply); --reconstruct sets it, "
        "labels 'surface' implies it.",
        "Off by default: it costs 40 % of a 100k-point run, and its crease labels are "
        "worse.")
    min_triangles: int = _f(
        4, "Fewest reconstruction triangles the mesh pipeline is run on.",
        "Four make the smallest closed surface (a tetrahedron); fewer hold no ridge worth "
        "a line.", low=1)
    noise_warning: float = _f(
        0.25, "The points' noise estimate sigma / h_c above which a warning says their "
        "crease labels are less reliable.",
        "0.00 on the nine clean PCED development clouds, 0.44-0.87 on their noisy copies.",
        low=0.0)
    surface_noise_warning: float = _f(
        0.2, "The robust noise estimate sigma / h of the reconstruction above which a "
        "warning says its lines are unreliable.",
        "On the nine PCED development clouds it measured 0-0.17 clean and 0.22-0.41 under "
        "the benchmark's noise (but 0 on two noisy ones, whose reconstruction broke up "
        "too far to fit: hence also fragment_warning).", low=0.0)
    min_crease_points: int = _f(
        10, "Fewest distinct points the crease labels run on (fewer: a warning and no "
        "ridges or ravines).",
        "The labels' balls of a few spacings must hold a plane's worth of neighbours on "
        "each side of a crease; below ten points none does.", low=5)
    fragment_warning: float = _f(
        0.4, "Boundary edges of the reconstruction per point above which the same warning "
        "says it has fallen apart.",
        "0.02-0.22 on the clean PCED development clouds and 0.06 on a clean sampled box, "
        "0.66-1.0 on the noisy ones (with surface_noise_warning: all nine noisy clouds "
        "warned, no clean one).", low=0.0)
    points: PointParams = _group(PointParams, "poles and their orientation")
    cocone: CoconeParams = _group(CoconeParams, "the Cocone reconstruction")
    creases: PointCreaseParams = _group(PointCreaseParams, "crease labels of the points")
    curves: PointCurveParams = _group(PointCurveParams, "polylines through the points")

    def __post_init__(self) -> None:
        _check_section(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CloudParams:
        """Cloud parameters from a nested dict (a summary's ``params.cloud``, or a
        0.4-era summary's ``cloud_params``); the keys left out keep their defaults.

        Raises
        ------
        InputError
            Naming the keys that are not cloud parameters, or the first bad value.
        """
        if not isinstance(d, dict):
            raise InputError(f"cloud parameters are a JSON object, got {d!r}")
        return Params.from_dict({"cloud": d}).cloud


# --------------------------------------------------------------------------- the whole


@dataclass(frozen=True)
class Params:
    """Parameters of the whole pipeline: the method (robust by default), the input, the
    paper's skeleton and sharp edges, the robust method's section and the point clouds'.

    Percentiles are given in percent (``3.0`` means 3 %). ``None`` for a percentile
    means "the paper's choice for the current smoothing setting" and is resolved by
    :meth:`resolved_percentiles`; the value actually used is reported in the summary.
    """

    # --- Section 4: how ridges and ravines are found --------------------------------
    method: str = _f(
        "robust",
        "How ridges and ravines are found: 'robust' (ours: a noise level estimated "
        "from the mesh, sharp creases by normal voting and a wedge fit, smooth crests by "
        "noise-adapted curvature fits, clean one-edge curves; the skeletons are computed "
        "as in the paper) or 'paper' (the paper's sharp skeletal edges, Figs. 13-18). "
        "--preset paper gives the paper's whole recipe.",
        "Measured: the paper's recipe collapses under vertex noise of 0.1 % of the "
        "diagonal (analysis/results/comparison.md).",
        choices=("robust", "paper"), section="4")
    # --- input ---------------------------------------------------------------------------
    merge_tolerance: float = _f(
        1e-12, "Vertices closer than this many bounding-box diagonals are merged when a "
        "mesh is read and repaired.",
        "STL files store every triangle on its own; rounding of their shared corners "
        "stays far below it, distinct vertices far above it.", low=0.0, section="input")
    # --- Section 3: sampling density -------------------------------------------------
    subdivide: int | None = _f(
        None,
        "Loop subdivision rounds. Default: as many as needed to reach --min-vertices; "
        "0 turns subdivision off.",
        "The paper subdivides the 689-vertex mannequin twice, to 10,883 vertices (Fig. 10).",
        kind=int, optional=True, low=0, high=8, section="3, Fig. 10")
    min_vertices: int = _f(
        10_000,
        "With automatic subdivision, subdivide a mesh with fewer vertices than this "
        "until it has at least this many.",
        "The poles approximate the skeleton only for dense sampling; 10,000 is ours, the "
        "paper's mannequin reaches 10,883.", low=0, section="3, Fig. 10")
    # --- Section 2: Voronoi poles ------------------------------------------------------
    backend: str = _f(
        "auto",
        "Delaunay tetrahedralization backend (not in the paper): 'auto' (the default): "
        "the fastest exact one installed, in the order "
        + ", ".join(AUTO_ORDER) + "; "
        + "; ".join(f"'{b.name}': {b.summary}" for b in BACKENDS.values())
        + ". All give the same tetrahedra on general input.",
        "The same poles from every backend; the fastest saves time only.",
        choices=BACKEND_CHOICES, registry=True, section="2")
    degenerate_tolerance: float = _f(
        _DEGENERATE_TOLERANCE,
        "Tetrahedra whose volume relative to the product of the three edge lengths at a "
        "corner is below this have no reliable circumcenter and are ignored when "
        "choosing poles.",
        "A numerical safeguard, not in the paper: flat tetrahedra of cospherical points "
        "(thousands on symmetric input) sit at 1e-16, real ones far above.",
        low=0.0, section="2")
    # --- what a result says of itself ---------------------------------------------------
    few_lines_per_sqrt_vertex: float = _f(
        0.5, "A result with fewer feature edges than this times the square root of its "
        "vertex count warns that it has almost no lines.",
        "Lines grow as the square root of a surface's vertices. Measured: 1.5-22 on the "
        "bundled shapes and the real meshes, both methods; 0.06 for the paper's recipe "
        "on a CAD part where it found 6 edges.", low=0.0, section="output")
    sharp_dihedral_deg: float = _f(
        30.0, "Dihedral angle (degrees) over which an input edge counts as sharp "
        "(summary mesh.sharp_input_edges, the almost-no-lines advice).",
        "A choice of ours: well above the 5-15 degrees between the triangles of a "
        "smooth scan, well below a machined part's 90.", above=0.0, high=180.0, section="output")
    cad_sharp_share: float = _f(
        0.01, "Share of sharp input edges from which the almost-no-lines warning of the "
        "paper's recipe names the robust default (the input is CAD-like).",
        "A choice of ours: a few crease curves on a part of 10k edges.", low=0.0, high=1.0,
        section="output")
    empty_ball_tolerance: float = _f(
        1e-6, "A point is inside a pole's ball (so the pole's tetrahedron is not "
        "Delaunay, and is dropped) when nearer its centre than (1 - this) times the "
        "radius; the check runs for backends without exact predicates (Qhull).",
        "A numerical safeguard: far above the rounding of a circumradius (1e-12 "
        "relative), far below a real "
        "violation: Qhull's merged facets miss by 1e-3 and more.", low=0.0, high=0.5,
        section="2")
    empty_ball_rounds: int = _f(
        _EMPTY_BALL_ROUNDS, "Rounds of the empty-ball check (each drops the tetrahedra that "
        "fail it and chooses the poles again).",
        "Measured: the bunny and the mechanical part settle after 2-3 rounds; 20 only "
        "bounds a pathological input.", low=1, section="2")
    # --- Section 4: Laplacian smoothing flow ---------------------------------------------
    smooth_iterations: int = _f(
        10, "Iterations of the Laplacian smoothing flow on the skeletal meshes; 0 turns "
        "smoothing off.", "The paper gives no count (Fig. 15); 10 is ours.",
        low=0, section="4, Fig. 15")
    smooth_step: float = _f(
        0.5, "Step size (the 'positive scale factor') of the Laplacian smoothing flow, "
        "in (0, 1].", "The paper gives no value; 0.5 is ours.",
        above=0.0, high=1.0, section="4, Fig. 15")
    smooth_weights: str = _f(
        "uniform", "Laplacian weights: 'uniform' (the average of the neighbours) or "
        "'cotangent' (libigl's cotmatrix, normalised per vertex).",
        "The paper's 'average of the neighboring vertices'.",
        choices=("uniform", "cotangent"), section="4")
    # --- Section 4: sharp skeletal edges, hysteresis -----------------------------------
    strong_percentile: float | None = _f(
        None, "Strong sharp edges: cos(phi) below this percentile of all interior "
        "skeletal edges. Default 3 without smoothing, 1 with it.",
        "The paper's Fig. 13 (3 %) and Fig. 17 (1 %, after smoothing).",
        kind=float, optional=True, low=0.0, high=100.0, section="4, Fig. 13/17")
    weak_percentile: float | None = _f(
        None, "Weak sharp edges, kept when their chain holds a strong edge (hysteresis). "
        "Default 5 without smoothing, 3 with it.",
        "The paper's Fig. 14 (5 %) and Fig. 17 (3 %, after smoothing).",
        kind=float, optional=True, low=0.0, high=100.0, section="4, Fig. 14/17")
    # --- Section 4: distance filter ----------------------------------------------------
    distance_filter: bool = _f(
        True, "Keep only sharp edges whose skeletal vertices are close to their surface "
        "vertices; --no-distance-filter turns it off.", "The paper's Fig. 18, right.",
        section="4, Fig. 18")
    inner_distance_percentile: float = _f(
        40.0, "T_dist for the inner skeleton: percentile of the skeletal vertex to surface "
        "vertex distances.", "The paper: 40.", low=0.0, high=100.0, section="4, Fig. 18")
    outer_distance_percentile: float = _f(
        50.0, "T_dist for the outer skeleton.", "The paper: 50.", low=0.0, high=100.0,
        section="4, Fig. 18")
    # --- the robust method -------------------------------------------------------------
    robust: RobustParams = _group(RobustParams, "the robust method")
    # --- point clouds ------------------------------------------------------------------
    cloud: CloudParams = _group(CloudParams, "point clouds")

    def __post_init__(self) -> None:
        self.validate()

    # ----------------------------------------------------------------- checks, views

    def validate(self) -> None:
        """Raise :class:`~voroskel.errors.InputError` naming the first bad value."""
        for name, value, f in self.leaves():
            _check(name, value, f.metadata)
        get_backend(self.backend)
        strong, weak = self.resolved_percentiles()
        if weak < strong:
            raise InputError(
                f"weak_percentile ({weak}) must be >= strong_percentile ({strong}): "
                "weak edges include the strong ones")
        ct = self.robust.crests
        if ct.rho_max < ct.rho_min:
            raise InputError(f"crests_rho_max ({ct.rho_max}) must be >= crests_rho_min "
                             f"({ct.rho_min})")
        cr = self.robust.creases
        if cr.seed_strength < cr.band_strength:
            raise InputError(f"creases_seed_strength ({cr.seed_strength}) must be >= "
                             f"creases_band_strength ({cr.band_strength})")
        if ct.strong_strength < ct.weak_strength:
            raise InputError(f"crests_strong_strength ({ct.strong_strength}) must be >= "
                             f"crests_weak_strength ({ct.weak_strength})")
        pc = self.cloud.creases
        if pc.seed_strength < pc.band_strength:
            raise InputError(f"cloud_creases_seed_strength ({pc.seed_strength}) must be >= "
                             f"cloud_creases_band_strength ({pc.band_strength})")

    @property
    def smoothing(self) -> bool:
        """True when the Laplacian smoothing flow runs."""
        return self.smooth_iterations > 0

    def resolved_percentiles(self) -> tuple[float, float]:
        """The (strong, weak) percentiles in use: the paper's pair for the smoothing setting.

        Returns
        -------
        tuple of float
            (3, 5) without smoothing, (1, 3) with it, unless set explicitly.
        """
        strong_default, weak_default = (1.0, 3.0) if self.smoothing else (3.0, 5.0)
        strong = strong_default if self.strong_percentile is None else self.strong_percentile
        weak = weak_default if self.weak_percentile is None else self.weak_percentile
        return float(strong), float(weak)

    def distance_percentile(self, side: str) -> float:
        """T_dist's percentile for the ``'inner'`` or ``'outer'`` skeleton."""
        if side not in ("inner", "outer"):
            raise InputError(f"side must be 'inner' or 'outer', got {side!r}")
        return getattr(self, f"{side}_distance_percentile")

    def leaves(self) -> Iterator[tuple[str, Any, dataclasses.Field]]:
        """Every parameter as ``(flat name, value, field)``, in declaration order."""
        for name, path in FLAT.items():
            obj: Any = self
            for part in path:
                obj = getattr(obj, part)
            yield name, obj, LEAVES[name]

    # ----------------------------------------------------------------- changes, files

    def replace(self, **changes: Any) -> Params:
        """A copy with some parameters changed, by flat name or by section (validated).

        ``replace(sensitivity=2, creases_pca_radius=2.5)`` and
        ``replace(robust={"creases": {"pca_radius": 2.5}})`` are the same kind of change.

        Raises
        ------
        InputError
            If a name is not a parameter, or a value is invalid.
        """
        tree = self.to_dict(derived=False)
        _merge(tree, _nest(changes), "")
        return Params.from_dict(tree)

    def to_dict(self, derived: bool = True) -> dict[str, Any]:
        """Every parameter as nested plain JSON-able values (the summary's ``params``).

        With ``derived``, also the values in use that follow from them:
        ``strong_percentile_used``, ``weak_percentile_used`` and, under ``robust``,
        ``thresholds_used`` (the strength thresholds after the sensitivity).
        """
        d = dataclasses.asdict(self)
        if derived:
            d["strong_percentile_used"], d["weak_percentile_used"] = self.resolved_percentiles()
            s = self.robust.scaled()
            d["robust"]["thresholds_used"] = {
                "creases_band_strength": s.creases.band_strength,
                "creases_seed_strength": s.creases.seed_strength,
                "crests_weak_strength": s.crests.weak_strength,
                "crests_strong_strength": s.crests.strong_strength,
                "lines_min_strength": s.lines.min_strength}
        return d

    def to_flat(self) -> dict[str, Any]:
        """Every parameter by its flat name (the option names, with ``_``)."""
        return {name: value for name, value, _ in self.leaves()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Params:
        """Parameters from nested (as :meth:`to_dict` writes) or flat names; the missing
        ones keep their defaults, the derived ``*_used`` values are ignored.

        Raises
        ------
        InputError
            Naming every key that is not a parameter, or the first invalid value.
        """
        tree = _nest(d)
        unknown: list[str] = []
        built = _build(cls, tree, (), unknown)
        if unknown:
            raise InputError(f"not a parameter: {', '.join(unknown)} (see voroskel extract "
                             "--help)")
        return built

    @classmethod
    def from_file(cls, path: str | Path) -> Params:
        """Parameters from a JSON file: a ``summary.json`` of an earlier run (its
        ``params``) or a JSON object of parameters, nested or flat.

        Raises
        ------
        InputError
            If the file cannot be read, is not JSON or holds unknown or invalid values.
        """
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InputError(f"{p}: cannot read the parameter file ({exc.strerror})") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{p}: not a JSON parameter file ({exc})") from None
        if not isinstance(data, dict):
            raise InputError(f"{p}: a parameter file holds a JSON object of parameters")
        try:
            return cls.from_summary(data) if isinstance(data.get("params"), dict) else \
                cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{p}: {exc}") from None

    @classmethod
    def from_summary(cls, summary: dict[str, Any]) -> Params:
        """The parameters a ``summary.json`` (as a dict) records: its ``params``; the
        summary of a point cloud by voroskel 0.4.0, whose ``params`` held no ``cloud``
        section, gives its separate ``cloud_params`` as that section.

        Raises
        ------
        InputError
            If the parameters are missing, unknown or invalid.
        """
        params = summary.get("params")
        if not isinstance(params, dict):
            raise InputError("the summary records no parameters")
        if "cloud" not in params and isinstance(summary.get("cloud_params"), dict):
            params = {**params, "cloud": summary["cloud_params"]}
        return cls.from_dict(params)

    @classmethod
    def preset(cls, name: str, **changes: Any) -> Params:
        """The parameters of a named preset (:data:`voroskel.presets.PRESETS`), changed.

        Raises
        ------
        InputError
            If the preset is unknown or a change is invalid.
        """
        from voroskel.presets import get_preset

        return cls.from_dict(get_preset(name).values).replace(**changes)

    # ----------------------------------------------------------------- command line

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add ``--preset``, ``--params`` and one ``--option`` per parameter to ``parser``,
        in one argument group per section, with each field's help and why.

        Options left out on the command line are absent from the parsed namespace
        (``argparse.SUPPRESS``), so :meth:`from_namespace` keeps the starting value.
        """
        from voroskel.presets import DEFAULT_PRESET, PRESETS

        start = parser.add_argument_group("starting point")
        start.add_argument(
            "--preset", choices=tuple(PRESETS), default=argparse.SUPPRESS,
            help="start from a named parameter set, then apply the options below: "
            + "; ".join(f"'{p.name}': {p.summary}" for p in PRESETS.values())
            + f" (default: {DEFAULT_PRESET})")
        start.add_argument(
            "--params", metavar="FILE", default=argparse.SUPPRESS,
            help="start from the parameters of a JSON file instead: the summary.json of an "
            "earlier run repeats that run; a JSON object of some parameters (nested as in "
            "a summary, or by the option names with '_') changes those")
        groups: dict[str, argparse._ArgumentGroup] = {}
        for name, path in FLAT.items():
            title = _GROUP_TITLES[path[:-1]]
            if title not in groups:
                groups[title] = parser.add_argument_group(title)
            _add_option(groups[title], name, LEAVES[name])

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> Params:
        """The parameters given on a command line built with :meth:`add_arguments`.

        Raises
        ------
        InputError
            If ``--preset`` and ``--params`` are both given, or a value is invalid.
        """
        given = {k: getattr(ns, k) for k in FLAT if hasattr(ns, k)}
        if hasattr(ns, "params"):
            if hasattr(ns, "preset"):
                raise InputError("--preset and --params both give the starting parameters: "
                                 "use one")
            return cls.from_file(ns.params).replace(**given)
        if hasattr(ns, "preset"):
            return cls.preset(ns.preset, **given)
        return cls().replace(**given)


# --------------------------------------------------------------------------- machinery


def _walk(cls: type, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...],
                                                                      dataclasses.Field]]:
    for f in dataclasses.fields(cls):
        if "group" in f.metadata:
            yield from _walk(f.metadata["group"], (*path, f.name))
        else:
            yield (*path, f.name), f


def _flat_name(path: tuple[str, ...]) -> str:
    """``('robust', 'creases', 'pca_radius')`` -> ``creases_pca_radius``; the robust
    method's own fields keep their names (``sensitivity``), the pipeline's too; the point
    clouds' keep their prefix (``('cloud', 'creases', 'pca_radius')`` ->
    ``cloud_creases_pca_radius``)."""
    return "_".join(path[1:] if path[0] == "robust" else path)


#: Flat name -> path of attributes, in declaration order.
FLAT: dict[str, tuple[str, ...]] = {_flat_name(p): p for p, _ in _walk(Params)}
#: Flat name -> dataclass field (its metadata holds help, why, kind and bounds).
LEAVES: dict[str, dataclasses.Field] = {_flat_name(p): f for p, f in _walk(Params)}
#: The pipeline's own fields by name (the sections' fields are in :data:`FLAT`).
PARAM_FIELDS: dict[str, dataclasses.Field] = {f.name: f for f in dataclasses.fields(Params)}
_GROUP_TITLES = {
    (): "the method, the input and the skeleton (both methods compute the paper's "
        "skeletons; the paper's section in brackets; the sharp-edge percentiles and the "
        "distance filter serve --method paper)",
    ("robust",): "robust method (ours): the sensitivity knob and the merge of its detectors",
    ("robust", "noise"): "robust method, noise level (voroskel.robust.noise)",
    ("robust", "creases"): "robust method, sharp creases (voroskel.robust.creases; "
                           "lengths in edge lengths h_c)",
    ("robust", "crests"): "robust method, smooth crests (voroskel.robust.crests; "
                          "lengths in edge lengths h)",
    ("robust", "lines"): "robust method, sub-edge polylines on the input surface "
                         "(voroskel.lines.subedge; lengths in edge lengths h_c)",
    ("cloud",): "point clouds (voroskel.cloud): where the labels come from, the "
                "reconstruction, the warnings",
    ("cloud", "points"): "point clouds, poles and their orientation (voroskel.points.poles, "
                         "voroskel.points.orient)",
    ("cloud", "cocone"): "point clouds, Cocone reconstruction (voroskel.points.cocone; "
                         "angles in radians)",
    ("cloud", "creases"): "point clouds, crease labels of the points "
                          "(voroskel.points.creases; lengths in spacings h_c)",
    ("cloud", "curves"): "point clouds, polylines through the labelled points "
                         "(voroskel.points.curves; lengths in spacings h)",
}
_SECTION_PATHS.update({f.metadata["group"]: path for path, f in (
    (("cloud",), PARAM_FIELDS["cloud"]),
    *((("cloud", g.name), g) for g in dataclasses.fields(CloudParams) if "group" in g.metadata))})
#: Keys a summary writes beside the parameters: derived, never read back.
_DERIVED = {"strong_percentile_used", "weak_percentile_used", "thresholds_used"}


def _nest(d: dict[str, Any]) -> dict[str, Any]:
    """Flat names (``creases_pca_radius``) to nested keys; nested keys stay."""
    out: dict[str, Any] = {}
    for key, value in d.items():
        if key in FLAT and len(FLAT[key]) > 1:
            node = out
            for part in FLAT[key][:-1]:
                node = node.setdefault(part, {})
            node[FLAT[key][-1]] = value
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            _merge(out[key], value, key)
        else:
            out[key] = value
    return out


def _merge(into: dict[str, Any], changes: dict[str, Any], where: str) -> None:
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value, f"{where}{key}.")
        else:
            into[key] = value


def _build(cls: type, tree: dict[str, Any], path: tuple[str, ...], unknown: list[str]) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in tree.items():
        if key in _DERIVED:
            continue
        f = fields.get(key)
        if f is None:
            unknown.append(".".join((*path, key)))
        elif "group" in f.metadata:
            if not isinstance(value, dict):
                raise InputError(f"{'.'.join((*path, key))} must be a section of parameters, "
                                 f"got {value!r}")
            kwargs[key] = _build(f.metadata["group"], value, (*path, key), unknown)
        else:
            kwargs[key] = _coerce(_flat_name((*path, key)), value, f.metadata)
    return None if unknown else cls(**kwargs)


def _coerce(name: str, value: Any, meta: dict[str, Any]) -> Any:
    """A value read from JSON or a keyword, as its field's type (ints stay exact)."""
    kind = meta["kind"]
    if value is None and meta["optional"]:
        return None
    if kind is bool:
        if isinstance(value, bool):
            return value
    elif kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    elif kind is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind is str and isinstance(value, str):
        return value
    raise InputError(f"{name} must be {'a number' if kind in (int, float) else kind.__name__}"
                     f"{' or null' if meta['optional'] else ''}, got {value!r}")


def _check(name: str, value: Any, meta: dict[str, Any]) -> None:
    """One value against its field's bounds and choices."""
    if value is None:
        if not meta["optional"]:
            raise InputError(f"{name} must be given")
        return
    if meta["choices"] is not None and not meta["registry"] and value not in meta["choices"]:
        raise InputError(f"{name} must be one of {', '.join(map(repr, meta['choices']))}, "
                         f"got {value!r}")
    if meta["kind"] in (int, float):
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"{name} must be a finite number, got {value}")
        low, high, above, below = meta["low"], meta["high"], meta["above"], meta["below"]
        if low is not None and value < low:
            raise InputError(f"{name} must be >= {low:g}, got {value}")
        if high is not None and value > high:
            raise InputError(f"{name} must be <= {high:g}, got {value}")
        if above is not None and not value > above:
            raise InputError(f"{name} must be > {above:g}, got {value}")
        if below is not None and not value < below:
            raise InputError(f"{name} must be < {below:g}, got {value}")


def _add_option(group: argparse._ArgumentGroup, name: str, f: dataclasses.Field) -> None:
    meta = f.metadata
    sec = f" [sec. {meta['section']}]" if meta["section"] and meta["section"] != "input" else ""
    kw: dict[str, Any] = {"dest": name, "default": argparse.SUPPRESS}
    if meta["kind"] is bool:
        kw["action"] = argparse.BooleanOptionalAction
        default = "on" if f.default else "off"
    else:
        kw["type"] = meta["kind"]
        if meta["choices"] is not None:
            kw["choices"] = meta["choices"]
        else:
            kw["metavar"] = meta["kind"].__name__.upper()
        default = "auto" if f.default is None else f"{f.default:g}" \
            if isinstance(f.default, float) else f"{f.default}"
    text = f"{meta['help']}{sec} (default: {default}; {meta['why']})"
    kw["help"] = text.replace("%", "%%")  # argparse formats help strings with %
    group.add_argument("--" + name.replace("_", "-"), **kw)
