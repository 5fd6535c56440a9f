"""Converting a :class:`~voroskel.result.Result` to trimesh and pyvista objects.

The other direction needs nothing from here: :func:`voroskel.extract` takes a
``trimesh.Trimesh`` or a triangle ``pyvista.PolyData`` as it is
(:func:`voroskel.mesh.as_arrays`).

trimesh and pyvista are optional dependencies, imported only inside the functions
that build their objects. Properties are attached under the names of
:mod:`voroskel.mesh.properties` (``v:normal``, ``f:normal``, ``e:ridge``, ...), whose table
gives their shapes and units:

* the surface keeps every vertex, with every ``v:`` property as vertex
  (point) data; the ``e:`` properties live on edges, which neither library has as
  elements, so they go to ``metadata["edges"]`` (trimesh) or to the line cells of
  :func:`feature_lines_pyvista`;
* a skeletal mesh keeps only its vertices with a pole and its valid triangles
  (trimesh and pyvista do not accept NaN positions), as in ``inner_skeleton.ply``
  (:func:`voroskel.output.compact_skeleton`); its vertex data are ``surface_vertex``
  (index of the surface vertex of each skeletal vertex) and ``v:distance``, its face
  (cell) data ``f:normal``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voroskel.errors import InputError
from voroskel.mesh import properties as prop
from voroskel.output import SKELETON_EDGE_PROPERTIES, compact_skeleton
from voroskel.result import Result

WHICH = ("surface", "inner", "outer")

#: Surface vertex properties attached as vertex / point data, in table order.
SURFACE_VERTEX_PROPERTIES = (
    prop.V_NORMAL, prop.V_POLE_INNER, prop.V_POLE_OUTER, prop.V_POLE_INNER_VALID,
    prop.V_POLE_OUTER_VALID, prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER, prop.V_ON_HULL,
)


def surface_arrays(result: Result) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)`` of the processed surface of a result: ``result.vertices``, ``result.faces``.

    Returns
    -------
    V : (n, 3) float64 array
    F : (f, 3) int64 array
        Both read-only (copy them before changing them).
    """
    return result.vertices, result.faces


def _check_which(which: str) -> None:
    if which not in WHICH:
        raise InputError(f"which must be one of {', '.join(WHICH)}, got {which!r}")


def _mesh_data(result: Result, which: str) -> dict[str, Any]:
    """Vertices, faces, vertex data, face data and edge data of one mesh of a result."""
    _check_which(which)
    if which == "surface":
        edge_data = {"edges": result.edges, prop.E_RIDGE: result.array(prop.E_RIDGE),
                     prop.E_RAVINE: result.array(prop.E_RAVINE)}
        return {"V": result.vertices, "F": result.faces,
                "point": {k: result.array(k) for k in SURFACE_VERTEX_PROPERTIES},
                "cell": {}, "edge": edge_data}
    a = compact_skeleton(result, which)
    return {"V": a["V"], "F": a["F"],
            "point": {"surface_vertex": a["surface_vertex"],
                      prop.V_DISTANCE: a[prop.V_DISTANCE]},
            "cell": {prop.F_NORMAL: a[prop.F_NORMAL]},
            "edge": {"edges": a["edges"], **{k: a[k] for k in SKELETON_EDGE_PROPERTIES}}}


def to_trimesh(result: Result, which: str = "surface") -> Any:
    """The surface or a skeletal mesh of a result as a ``trimesh.Trimesh``.

    Parameters
    ----------
    result : Result
    which : {'surface', 'inner', 'outer'}

    Returns
    -------
    trimesh.Trimesh
        Built with ``process=False`` (vertices neither merged nor reordered, so
        indices match the result). ``vertex_attributes`` and ``face_attributes`` hold
        the properties (see the module docstring); ``metadata["edges"]`` holds
        ``edges`` ((m, 2) vertex indices) and the edge properties. The surface's
        ``vertex_normals`` are ``v:normal`` (outward).

    Raises
    ------
    InputError
        If ``which`` is not one of the three names.
    """
    import trimesh

    d = _mesh_data(result, which)
    kw: dict[str, Any] = {}
    if which == "surface":
        kw["vertex_normals"] = d["point"][prop.V_NORMAL]
    mesh = trimesh.Trimesh(vertices=d["V"], faces=d["F"], process=False, validate=False,
                           vertex_attributes=dict(d["point"]), face_attributes=dict(d["cell"]),
                           metadata={"edges": d["edge"], "voroskel": which}, **kw)
    return mesh


def to_pyvista(result: Result, which: str = "surface") -> Any:
    """The surface or a skeletal mesh of a result as a triangle ``pyvista.PolyData``.

    Parameters
    ----------
    result : Result
    which : {'surface', 'inner', 'outer'}

    Returns
    -------
    pyvista.PolyData
        Point data and cell data hold the vertex and face properties (see the module
        docstring; boolean arrays come back as bool). The edge properties of the
        surface are the cells of :func:`feature_lines_pyvista`.

    Raises
    ------
    InputError
        If ``which`` is not one of the three names.
    """
    import pyvista as pv

    d = _mesh_data(result, which)
    poly = pv.PolyData.from_regular_faces(np.asarray(d["V"], dtype=np.float64), d["F"])
    for k, v in d["point"].items():
        poly.point_data[k] = v
    for k, v in d["cell"].items():
        poly.cell_data[k] = v
    return poly


def feature_lines_pyvista(result: Result) -> Any:
    """Ridge and ravine edges of the surface as line cells of a ``pyvista.PolyData``.

    Parameters
    ----------
    result : Result

    Returns
    -------
    pyvista.PolyData
        Only the surface vertices on a feature edge, with point data
        ``surface_vertex`` (their surface index); one two-point line cell per ridge
        edge, then one per ravine edge (an edge that is both appears twice), with
        cell data ``e:ridge`` and ``e:ravine`` (bool, exactly one of them True) and
        ``edge`` (index of the surface edge, OpenMesh edge order).
    """
    import pyvista as pv

    ev = result.edges
    ridge_e = np.flatnonzero(result.array(prop.E_RIDGE))
    ravine_e = np.flatnonzero(result.array(prop.E_RAVINE))
    edge = np.concatenate([ridge_e, ravine_e])
    used, local = np.unique(ev[edge], return_inverse=True)
    local = local.reshape(-1, 2)
    lines = np.column_stack([np.full(len(edge), 2, dtype=np.int64), local]).ravel()
    V = result.vertices[used]
    poly = pv.PolyData(V, lines=lines) if len(edge) else pv.PolyData(V)
    poly.point_data["surface_vertex"] = used
    if len(edge):
        is_ridge = np.arange(len(edge)) < len(ridge_e)
        poly.cell_data[prop.E_RIDGE] = is_ridge
        poly.cell_data[prop.E_RAVINE] = ~is_ridge
        poly.cell_data["edge"] = edge
    return poly
