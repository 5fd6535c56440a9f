"""What :func:`voroskel.extract` returns: the surface, both skeletons, the features.

Conventions
-----------
* Every array of a result is **read-only** (``flags.writeable`` is False) and no two
  properties share one array object: copy an array before changing it. This keeps a
  result consistent with its summary and its written files.
* Per-element results are stored by property name (:mod:`voroskel.mesh.properties`) in
  ``arrays``; ``result.array(name)`` and ``result.skeleton(side).array(name)`` read
  them. The OpenMesh meshes (``result.surface``, ``result.skeleton(side).mesh``) carry
  the same arrays as properties, attached on first access.
* ``result.edges`` is the surface's edge array in OpenMesh edge order: the index of
  every ``e:`` property, for the surface and both skeletal meshes alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from voroskel._version import __version__
from voroskel.errors import InputError, counted
from voroskel.mesh import properties as prop
from voroskel.mesh.repair import MeshReport
from voroskel.params import Params

if TYPE_CHECKING:  # the meshes are built on first use, and OpenMesh loaded then
    import openmesh as om

    from voroskel.lines.polyline import Polyline


def read_only(a: np.ndarray) -> np.ndarray:
    """``a`` itself, marked read-only (callers pass arrays they own)."""
    a.flags.writeable = False
    return a


@dataclass(repr=False)
class SkeletonResult:
    """One skeletal mesh (inner or outer) and what was measured on it.

    Attributes
    ----------
    side : {'inner', 'outer'}
    points : (n, 3) float array
        Skeletal vertex positions after smoothing (NaN where the pole is undefined).
    faces : (f, 3) int array
        The surface's triangles.
    thresholds : dict
        ``T_strong``, ``T_weak``, ``T_dist`` and the percentiles they come from.
    counts : dict
        Valid vertices and triangles, interior edges with a cos phi, and the strong,
        weak, hysteresis and kept edges.
    arrays : dict
        Every per-element result by property name (see :mod:`voroskel.mesh.properties`).
    """

    side: str
    points: np.ndarray
    faces: np.ndarray
    thresholds: dict[str, float]
    counts: dict[str, int]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    _mesh: om.TriMesh | None = field(default=None)

    @property
    def mesh(self) -> om.TriMesh:
        """The skeletal mesh as an OpenMesh ``TriMesh`` carrying every property.

        Same vertex, edge and face indices as the surface. Built on first access
        (with the properties of :attr:`arrays`), since the pipeline itself works on
        the arrays and most runs never need the half-edge structure.
        """
        if self._mesh is None:
            from voroskel.skeleton.skeletal import skeletal_mesh_from_arrays

            self._mesh = skeletal_mesh_from_arrays(self.points, self.faces, self.arrays)
        return self._mesh

    def array(self, name: str) -> np.ndarray:
        """A per-element result by property name (read-only; see
        :mod:`voroskel.mesh.properties`)."""
        return self.arrays[name]

    def __repr__(self) -> str:
        c = self.counts
        return (f"SkeletonResult({self.side}: {counted(c.get('valid_vertices', 0), 'pole')}, "
                f"{counted(c.get('valid_faces', 0), 'triangle')}, "
                f"{counted(c.get('kept_edges', 0), 'kept edge')})")


@dataclass(repr=False)
class Result:
    """Everything :func:`voroskel.extract` computed.

    Attributes
    ----------
    vertices : (n, 3) float array
    faces : (f, 3) int array
        The (repaired, subdivided, outward-oriented) surface's vertex positions and
        triangles; :attr:`mesh` is the same surface as an OpenMesh ``TriMesh``.
    edges : (m, 2) int array
        Its edges in OpenMesh order: the index of every ``e:`` property.
    edge_faces : (m, 2) int array
        The two triangles of every edge, -1 on the boundary.
    inner, outer : SkeletonResult
    ridges, ravines : list of int arrays
        Polylines of surface vertex indices.
    params : Params
    report : MeshReport
        What the input check found and repaired.
    stats : dict
        Vertex counts, subdivision rounds, Delaunay statistics.
    timings : dict
        Seconds per stage.
    arrays : dict
        The surface's per-element results by property name: ``v:normal``,
        ``v:pole_inner``, ``v:pole_outer``, ``v:pole_inner_valid``,
        ``v:pole_outer_valid``, ``v:radius_inner``, ``v:radius_outer``, ``v:on_hull``,
        ``e:ridge``, ``e:ravine``.
    ridge_lines, ravine_lines : list of Polyline
        The feature curves (:class:`voroskel.lines.polyline.Polyline`) with a strength
        each: for the robust method sub-edge curves on the input surface
        (:mod:`voroskel.lines.subedge`), for the paper's the chains of
        :attr:`ridges` / :attr:`ravines`. Their ``faces`` and ``bary`` index
        :attr:`line_faces`.
    line_vertices, line_faces : arrays
        The surface the lines lie on: the repaired, outward-oriented input for the robust
        method (:attr:`lines_on` ``"input"``; the very arrays of :attr:`vertices` and
        :attr:`faces` when nothing was subdivided), :attr:`vertices` / :attr:`faces`
        for the paper's (``"surface"``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    edge_faces: np.ndarray
    inner: SkeletonResult
    outer: SkeletonResult
    ridges: list[np.ndarray]
    ravines: list[np.ndarray]
    params: Params
    report: MeshReport
    stats: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    ridge_lines: list[Polyline] = field(default_factory=list)
    ravine_lines: list[Polyline] = field(default_factory=list)
    line_vertices: np.ndarray | None = None
    line_faces: np.ndarray | None = None
    _mesh: om.TriMesh | None = field(default=None)
    _attached: bool = field(default=False)

    @property
    def lines_on(self) -> str:
        """Which surface the curves lie on: ``"input"`` (the robust method) or
        ``"surface"`` (the paper's, on :attr:`vertices`)."""
        return "input" if self.params.method == "robust" else "surface"

    @property
    def mesh(self) -> om.TriMesh:
        """The surface as an OpenMesh ``TriMesh`` without properties (built on first use).

        Its vertices, triangles and edges have the indices of :attr:`vertices`,
        :attr:`faces` and :attr:`edges` (the pipeline works on those arrays and never
        needs the half-edge structure itself).
        """
        if self._mesh is None:
            from voroskel.mesh.adapters import mesh_from_arrays

            self._mesh = mesh_from_arrays(self.vertices, self.faces)
        return self._mesh

    @property
    def surface(self) -> om.TriMesh:
        """The surface ``TriMesh``, with every ``v:`` and ``e:`` property attached.

        The properties are copied onto the mesh on first access (OpenMesh stores them
        element by element, which costs more than the rest of a small run); use
        :attr:`mesh`, :attr:`vertices` and :meth:`array` when the arrays suffice.
        """
        if not self._attached:
            for name, val in self.arrays.items():
                prop.set_array(self.mesh, name, val)
            self._attached = True
        return self.mesh

    def array(self, name: str) -> np.ndarray:
        """A per-element result on the surface by property name (read-only)."""
        return self.arrays[name]

    def skeleton(self, side: str) -> SkeletonResult:
        """The inner or the outer skeleton.

        Raises
        ------
        InputError
            If ``side`` is neither ``'inner'`` nor ``'outer'``.
        """
        if side == "inner":
            return self.inner
        if side == "outer":
            return self.outer
        raise InputError(f"side must be 'inner' or 'outer', got {side!r}")

    @property
    def warnings(self) -> list[str]:
        """Every repair and oddity met on the way."""
        return list(self.report.warnings)

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: counts, every threshold used, timings per stage."""

        def finite(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        def side(s: SkeletonResult) -> dict[str, Any]:
            return {"thresholds": {k: finite(v) for k, v in s.thresholds.items()},
                    "counts": s.counts}

        return {
            "voroskel_version": __version__,
            "input": self.stats.get("input"),
            "mesh": {**self.report.to_dict(), **{k: v for k, v in self.stats.items()
                                                 if k not in ("input", "robust")}},
            "params": self.params.to_dict(),
            "inner": side(self.inner),
            "outer": side(self.outer),
            "features": {
                "method": self.params.method,
                **({"robust": self.stats["robust"]} if "robust" in self.stats else {}),
                "ridge_edges": int(self.array(prop.E_RIDGE).sum()),
                "ravine_edges": int(self.array(prop.E_RAVINE).sum()),
                "ridge_polylines": len(self.ridges),
                "ravine_polylines": len(self.ravines),
                "lines": lines_summary(self),
            },
            "warnings": self.warnings,
            "timings_s": {k: round(v, 4) for k, v in self.timings.items()},
        }

    def __repr__(self) -> str:
        f = self.summary()["features"]
        return (f"Result({counted(len(self.vertices), 'vertex', 'vertices')}, "
                f"{counted(len(self.faces), 'triangle')}; {feature_counts(f)}; "
                f"inner={self.inner!r}, outer={self.outer!r})")


def lines_summary(result: Result) -> dict[str, Any]:
    """The ``features.lines`` section of a summary: which surface the curves lie on,
    their counts and each one's strength, length and closedness."""
    out: dict[str, Any] = {"on": result.lines_on,
                           "surface_vertices": 0 if result.line_vertices is None
                           else len(result.line_vertices),
                           "surface_faces": 0 if result.line_faces is None
                           else len(result.line_faces)}
    from voroskel.lines.polyline import records

    out["ridges"], out["ravines"] = records(result.ridge_lines), records(result.ravine_lines)
    return out


def feature_counts(features: dict[str, Any]) -> str:
    """"12 ridge edges in 3 polylines, 1 ravine edge in 1 polyline" from the
    ``features`` section of a summary."""
    return ", ".join(
        f"{counted(features[f'{kind}_edges'], f'{kind} edge')} in "
        f"{counted(features[f'{kind}_polylines'], 'polyline')}" for kind in ("ridge", "ravine"))


@dataclass(repr=False)
class StoredResult(Result):
    """A result read back from the folder ``voroskel extract`` wrote
    (:func:`voroskel.output.read_outputs`): read-only, with the accessors of
    :class:`Result`.

    Differences from a computed result: :meth:`summary` is the stored ``summary.json``
    as written (the run's own timings and counts); :meth:`array` knows the arrays the
    files hold (on the surface ``v:normal``, ``v:radius_inner``, ``v:radius_outer``,
    ``e:ridge``, ``e:ravine``; on each skeleton the smoothed poles, ``v:valid``,
    ``v:distance``, ``f:valid`` and the ``e:`` properties of its sharp edges), and says
    so for any other; the skeletons' points are the stored (smoothed) poles.

    For code written against earlier versions, where ``read_outputs`` returned a
    dict, the same keys still work: ``res["surface"]``, ``res["inner"]``,
    ``res["outer"]``, ``res["ridges"]``, ``res["ravines"]``, ``res["summary"]``.
    """

    folder: str = ""
    stored: dict[str, Any] = field(default_factory=dict)
    files: dict[str, Any] = field(default_factory=dict)

    def array(self, name: str) -> np.ndarray:
        """A stored per-element array of the surface by property name (read-only).

        Raises
        ------
        InputError
            If the result folder does not hold it (naming those it holds).
        """
        if name not in self.arrays:
            raise InputError(f"{self.folder}: a result folder holds no {name!r} for the "
                             f"surface (it holds {', '.join(sorted(self.arrays))})")
        return self.arrays[name]

    @property
    def warnings(self) -> list[str]:
        """The warnings the run recorded."""
        return list(self.stored.get("warnings", []))

    def summary(self) -> dict[str, Any]:
        """The stored ``summary.json`` (a copy)."""
        import copy

        return copy.deepcopy(self.stored)

    def __getitem__(self, key: str) -> Any:
        if key == "summary":
            return self.summary()
        return self.files[key]

    def __contains__(self, key: object) -> bool:
        return key == "summary" or key in self.files

    def keys(self) -> list[str]:
        """The keys of the dict that ``read_outputs`` returned before 0.3.0."""
        return [*self.files, "summary"]

    def __repr__(self) -> str:
        return f"StoredResult({self.folder}: {feature_counts(self.stored['features'])})"
