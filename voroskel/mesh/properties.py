"""Names of the mesh properties voroskel attaches, in one place, and array helpers.

Following pmp-library's scheme, names start with ``v:`` (vertex), ``e:`` (edge) or
``f:`` (face). Properties are stored on OpenMesh meshes as whole numpy arrays through
``set_vertex_property_array`` and friends; the owner of the mesh owns them.

Surface mesh (``result.surface``)

Units: "length" is the unit of the input mesh's coordinates (voroskel never rescales);
directions are unit vectors and cosines are unitless.

============================  ======  ======  ==========================================
name                          shape   unit    meaning
============================  ======  ======  ==========================================
``v:normal``                  (n, 3)  --      unit vertex normal, oriented outward
``v:pole_inner``              (n, 3)  length  inner Voronoi pole; NaN where undefined
``v:pole_outer``              (n, 3)  length  outer Voronoi pole; NaN where undefined
``v:pole_inner_valid``        (n,)    bool    inner pole defined
``v:pole_outer_valid``        (n,)    bool    outer pole defined (False on the hull)
``v:radius_inner``            (n,)    length  distance vertex to inner pole (medial-ball
                                              radius)
``v:radius_outer``            (n,)    length  distance vertex to outer pole; NaN where
                                              undefined
``v:on_hull``                 (n,)    bool    vertex on the convex hull (unbounded cell)
``v:feature_strength``        (n,)    --      robust method: how strongly the vertex is on
                                              a crease or crest, 1 where a line would be
                                              seeded (robust.detect.feature_strength)
``e:ridge``                   (m,)    bool    edge under a kept inner sharp skeletal edge
``e:ravine``                  (m,)    bool    edge under a kept outer sharp skeletal edge
============================  ======  ======  ==========================================

Skeletal meshes (``result.inner.mesh`` and ``result.outer.mesh``): same vertex,
edge and face indices as the surface.

============================  ======  ======  ==========================================
``v:valid``                   (n,)    bool    the pole exists (position is NaN otherwise)
``v:distance``                (n,)    length  distance of the (smoothed) skeletal vertex
                                              to its surface vertex
``f:valid``                   (f,)    bool    all three poles exist (the triangle is part
                                              of the skeletal mesh)
``f:normal``                  (f, 3)  --      unit normal oriented toward the surface
                                              (NaN if not valid or of zero area)
``e:cos_phi``                 (m,)    --      cos phi = n1 . n2 of the two adjacent
                                              skeletal triangles, in [-1, 1]; NaN on
                                              boundary edges or next to invalid faces
``e:strong``                  (m,)    bool    cos_phi < T_strong
``e:weak``                    (m,)    bool    cos_phi < T_weak
``e:hysteresis``              (m,)    bool    weak edge whose chain holds a strong edge
``e:kept``                    (m,)    bool    hysteresis edge that passes the distance
                                              filter: the feature edges
============================  ======  ======  ==========================================

``n``, ``m`` and ``f`` count the surface's vertices, edges and faces (after repair and
subdivision). OpenMesh stores bool properties as float64; :func:`get_array` gives bool.

The same names are used outside OpenMesh: :mod:`voroskel.interop` attaches them as
trimesh vertex/face attributes and pyvista point/cell data (a skeletal mesh converted
there is compacted to its valid vertices and faces, plus an int ``surface_vertex``
index per vertex), and the thresholds ``T_strong``, ``T_weak`` (unitless, like
cos phi) and ``T_dist`` (length) are in ``result.inner.thresholds`` and
``result.outer.thresholds``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from voroskel.errors import InputError

if TYPE_CHECKING:  # the functions only call the mesh's methods: no import needed
    import openmesh as om

#: The two skeletons, in the order every loop over them uses.
SIDES = ("inner", "outer")

# surface
V_NORMAL = "v:normal"
V_POLE_INNER = "v:pole_inner"
V_POLE_OUTER = "v:pole_outer"
V_POLE_INNER_VALID = "v:pole_inner_valid"
V_POLE_OUTER_VALID = "v:pole_outer_valid"
V_RADIUS_INNER = "v:radius_inner"
V_RADIUS_OUTER = "v:radius_outer"
V_ON_HULL = "v:on_hull"
V_FEATURE_STRENGTH = "v:feature_strength"
E_RIDGE = "e:ridge"
E_RAVINE = "e:ravine"
# skeletal meshes
V_VALID = "v:valid"
V_DISTANCE = "v:distance"
F_VALID = "f:valid"
F_NORMAL = "f:normal"
E_COS_PHI = "e:cos_phi"
E_STRONG = "e:strong"
E_WEAK = "e:weak"
E_HYSTERESIS = "e:hysteresis"
E_KEPT = "e:kept"

_GET = {
    "v": "vertex_property_array",
    "e": "edge_property_array",
    "f": "face_property_array",
}
_SET = {
    "v": "set_vertex_property_array",
    "e": "set_edge_property_array",
    "f": "set_face_property_array",
}
_COUNT = {"v": "n_vertices", "e": "n_edges", "f": "n_faces"}

# OpenMesh keeps property arrays as float64; these come back as bool.
BOOL_PROPERTIES = frozenset({
    V_POLE_INNER_VALID, V_POLE_OUTER_VALID, V_ON_HULL, E_RIDGE, E_RAVINE,
    V_VALID, F_VALID, E_STRONG, E_WEAK, E_HYSTERESIS, E_KEPT,
})


def set_array(mesh: om.TriMesh, name: str, values: np.ndarray) -> None:
    """Store a whole per-element array as property ``name`` of ``mesh``.

    Parameters
    ----------
    mesh : openmesh.TriMesh
    name : str
        A property name; its prefix (``v:``, ``e:``, ``f:``) picks the element kind.
    values : numpy.ndarray
        First dimension equal to the number of elements of that kind. Booleans are
        stored as float64 by OpenMesh; :func:`get_array` restores bool for the
        names in :data:`BOOL_PROPERTIES`.
    """
    kind = name[0]
    n = getattr(mesh, _COUNT[kind])()
    values = np.asarray(values)
    if values.shape[0] != n:
        raise InputError(f"{name}: {values.shape[0]} values for {n} elements")
    getattr(mesh, _SET[kind])(name, np.ascontiguousarray(values))


def get_array(mesh: om.TriMesh, name: str) -> np.ndarray:
    """The whole per-element array stored as property ``name`` (a copy).

    Raises
    ------
    KeyError
        If the mesh has no such property.
    """
    kind = name[0]
    has = {"v": mesh.has_vertex_property, "e": mesh.has_edge_property,
           "f": mesh.has_face_property}[kind]
    if not has(name):
        raise KeyError(f"mesh has no property {name!r}")
    arr = np.array(getattr(mesh, _GET[kind])(name))
    return arr.astype(bool) if name in BOOL_PROPERTIES else arr
