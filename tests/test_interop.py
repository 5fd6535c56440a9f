"""trimesh and pyvista objects in (``voroskel.extract``) and out (``voroskel.interop``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import voroskel
from voroskel import interop
from voroskel.datasets.shapes import torus
from voroskel.errors import InputError
from voroskel.mesh import as_arrays
from voroskel.mesh import properties as prop

trimesh = pytest.importorskip("trimesh")
pv = pytest.importorskip("pyvista")

PARAMS = voroskel.Params(subdivide=0)


@pytest.fixture(scope="module")
def arrays() -> tuple[np.ndarray, np.ndarray]:
    return torus(n_major=40, n_minor=16)


@pytest.fixture(scope="module")
def result(arrays: tuple[np.ndarray, np.ndarray]) -> Any:
    return voroskel.extract(arrays, PARAMS)


def _same_result(a: Any, b: Any) -> None:
    np.testing.assert_array_equal(a.mesh.points(), b.mesh.points())
    np.testing.assert_array_equal(a.mesh.fv_indices(), b.mesh.fv_indices())
    for name in (prop.E_RIDGE, prop.E_RAVINE, prop.V_POLE_INNER, prop.V_RADIUS_OUTER):
        np.testing.assert_array_equal(a.array(name), b.array(name))
    np.testing.assert_array_equal(a.inner.array(prop.E_COS_PHI), b.inner.array(prop.E_COS_PHI))


def test_extract_from_trimesh_equals_arrays(arrays: Any, result: Any) -> None:
    V, F = arrays
    tm = trimesh.Trimesh(vertices=V, faces=F, process=False)
    _same_result(voroskel.extract(tm, PARAMS), result)


def test_extract_from_pyvista_equals_arrays(arrays: Any, result: Any) -> None:
    V, F = arrays
    poly = pv.PolyData.from_regular_faces(V, F)
    _same_result(voroskel.extract(poly, PARAMS), result)


def test_as_arrays_of_objects(arrays: Any) -> None:
    V, F = arrays
    for obj in (trimesh.Trimesh(vertices=V, faces=F, process=False),
                pv.PolyData.from_regular_faces(V, F)):
        V2, F2 = as_arrays(obj)
        assert V2.dtype == np.float64 and F2.dtype == np.int64
        np.testing.assert_array_equal(V2, V)
        np.testing.assert_array_equal(F2, F)


@pytest.mark.parametrize("make", [
    lambda: pv.Cube(),                        # quads
    lambda: pv.Line(),                        # no faces at all
    lambda: pv.Sphere().strip(),              # triangle strips
], ids=["quads", "lines", "strips"])
def test_non_triangle_polydata_refused(make: Any) -> None:
    with pytest.raises(InputError):
        as_arrays(make())


def test_triangulated_polydata_accepted() -> None:
    V, F = as_arrays(pv.Cube().triangulate())
    assert F.shape == (12, 3) and V.shape == (8, 3)


def test_unknown_object_refused() -> None:
    with pytest.raises(InputError, match="got object"):
        as_arrays(object())


def test_surface_arrays_are_the_result_arrays(result: Any) -> None:
    V, F = interop.surface_arrays(result)
    assert V is result.vertices and F is result.faces
    assert not V.flags.writeable and not F.flags.writeable
    np.testing.assert_array_equal(V, result.mesh.points())
    np.testing.assert_array_equal(F, result.mesh.fv_indices())


@pytest.mark.parametrize("which", interop.WHICH)
def test_trimesh_round_trip(result: Any, which: str) -> None:
    tm = interop.to_trimesh(result, which)
    if which == "surface":
        V, F = interop.surface_arrays(result)
        np.testing.assert_array_equal(tm.vertices, V)
        np.testing.assert_array_equal(tm.faces, F)
        for name in interop.SURFACE_VERTEX_PROPERTIES:
            np.testing.assert_array_equal(tm.vertex_attributes[name], result.array(name))
        np.testing.assert_allclose(tm.vertex_normals, result.array(prop.V_NORMAL))
        np.testing.assert_array_equal(tm.metadata["edges"][prop.E_RIDGE],
                                      result.array(prop.E_RIDGE))
        # and back in: the converted surface is the same surface
        np.testing.assert_array_equal(as_arrays(tm)[1], F)
    else:
        a = voroskel.output.compact_skeleton(result, which)
        V, F, sv = a["V"], a["F"], a["surface_vertex"]
        sk = result.skeleton(which)
        np.testing.assert_array_equal(tm.vertices, V)
        np.testing.assert_array_equal(tm.faces, F)
        np.testing.assert_array_equal(tm.vertex_attributes["surface_vertex"], sv)
        # a skeletal vertex sits at its surface vertex's smoothed pole
        np.testing.assert_array_equal(tm.vertices, sk.points[sv])
        np.testing.assert_array_equal(tm.vertex_attributes[prop.V_DISTANCE],
                                      sk.array(prop.V_DISTANCE)[sv])
        assert np.isfinite(tm.vertices).all()
        assert len(tm.faces) == sk.array(prop.F_VALID).sum()
        # unit normals, NaN only on the triangles a pole collapsed to zero area
        n = tm.face_attributes[prop.F_NORMAL]
        area = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
        has = np.isfinite(n).all(axis=1)
        np.testing.assert_allclose(np.linalg.norm(n[has], axis=1), 1.0)
        assert (area[~has] < 1e-12 * np.ptp(result.vertices)).all()
        assert has.mean() > 0.9
        kept = tm.metadata["edges"][prop.E_KEPT]
        assert kept.sum() == sk.counts["kept_edges"]


@pytest.mark.parametrize("which", interop.WHICH)
def test_pyvista_round_trip(result: Any, which: str) -> None:
    poly = interop.to_pyvista(result, which)
    tm = interop.to_trimesh(result, which)
    assert poly.is_all_triangles
    np.testing.assert_array_equal(poly.points, tm.vertices)
    np.testing.assert_array_equal(poly.regular_faces, tm.faces)
    for k, v in tm.vertex_attributes.items():
        assert poly.point_data[k].dtype == np.asarray(v).dtype
        np.testing.assert_array_equal(poly.point_data[k], v)
    for k, v in tm.face_attributes.items():
        np.testing.assert_array_equal(poly.cell_data[k], v)
    V2, F2 = as_arrays(poly)
    np.testing.assert_array_equal(V2, tm.vertices)
    np.testing.assert_array_equal(F2, tm.faces)


def test_feature_lines(result: Any) -> None:
    lines = interop.feature_lines_pyvista(result)
    ridge, ravine = result.array(prop.E_RIDGE), result.array(prop.E_RAVINE)
    assert ridge.sum() + ravine.sum() > 0
    assert lines.n_lines == ridge.sum() + ravine.sum()
    assert lines.cell_data[prop.E_RIDGE].sum() == ridge.sum()
    assert (lines.cell_data[prop.E_RIDGE] ^ lines.cell_data[prop.E_RAVINE]).all()
    ev = result.mesh.ev_indices()
    cells = lines.lines.reshape(-1, 3)
    assert (cells[:, 0] == 2).all()
    sv = lines.point_data["surface_vertex"]
    got = np.sort(sv[cells[:, 1:]], axis=1)
    want = np.sort(ev[lines.cell_data["edge"]], axis=1)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(lines.points, result.mesh.points()[sv])
    is_ridge_cell = lines.cell_data[prop.E_RIDGE]
    assert ridge[lines.cell_data["edge"][is_ridge_cell]].all()
    assert ravine[lines.cell_data["edge"][~is_ridge_cell]].all()


def test_bad_which(result: Any) -> None:
    with pytest.raises(InputError):
        interop.to_trimesh(result, "middle")
