"""Every installed backend gives Qhull's tetrahedralization and poles (the reference)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import voroskel
from voroskel.backends import BACKENDS, available_backends
from voroskel.datasets import shapes
from voroskel.errors import DegenerateInputError
from voroskel.mesh import properties as prop
from voroskel.skeleton import voronoi

#: Every registered backend but the reference; the installed ones run, the others skip.
OTHERS = [pytest.param(name, marks=pytest.mark.skipif(
    name not in available_backends(), reason=f"{name}: {BACKENDS[name].install}"))
    for name in BACKENDS if name != "qhull"]


def tet_set(t: np.ndarray) -> set[tuple[int, ...]]:
    return set(map(tuple, np.sort(t, axis=1).tolist()))


@pytest.mark.parametrize("backend", OTHERS)
def test_same_tetrahedra_as_qhull_on_random_points(backend: str) -> None:
    pts = np.random.default_rng(0).normal(size=(3000, 3))
    a, b = voronoi.delaunay(pts, "qhull"), voronoi.delaunay(pts, backend)
    assert tet_set(a.tets) == tet_set(b.tets)
    assert tet_set(a.hull_facets) == tet_set(b.hull_facets)


@pytest.mark.parametrize("backend", [*OTHERS, "qhull"])
def test_neighbors_are_opposite_their_corner(backend: str) -> None:
    pts = np.random.default_rng(1).uniform(size=(500, 3))
    t = voronoi.delaunay(pts, backend)
    if t.neighbors is None:  # only the check of an inexact backend's poles needs them
        assert t.exact
        return
    for k in range(4):
        has = t.neighbors[:, k] >= 0
        face = np.delete(t.tets[has], k, axis=1)
        nb = t.tets[t.neighbors[has, k]]
        assert (face[:, :, None] == nb[:, None, :]).any(axis=2).all()


@pytest.mark.parametrize("backend", OTHERS)
def test_coincident_points_are_mapped_back_and_reported(backend: str) -> None:
    pts = np.random.default_rng(2).normal(size=(300, 3))
    pts = np.vstack([pts[:10], pts[:3], pts[10:]])  # duplicates in the middle
    t = voronoi.delaunay(pts, backend)
    assert len(t.missing) == 3
    # every listed tetrahedron is still Delaunay in the caller's numbering
    c, r, ok = voronoi.circumcenters(pts, t.tets)
    d = np.linalg.norm(pts[None, :, :] - c[ok][:, None, :], axis=2)
    assert (d >= r[ok][:, None] * (1 - 1e-9)).all()


@pytest.mark.parametrize("backend", [*OTHERS, "qhull"])
def test_degenerate_input_refused_before_the_backend(backend: str) -> None:
    flat = np.c_[np.random.default_rng(3).uniform(size=(40, 2)), np.zeros(40)]
    with pytest.raises(DegenerateInputError, match="coplanar"):
        voronoi.delaunay(flat, backend)


@pytest.mark.parametrize("backend", [*OTHERS, "qhull"])
def test_symmetric_input_gives_exact_poles(backend: str) -> None:
    V, F = shapes.ellipsoid(level=4)
    r = voroskel.extract((V, F), voroskel.Params(subdivide=0, backend=backend))
    d = shapes.ellipsoid_medial_distance(r.array(prop.V_POLE_INNER))
    assert r.array(prop.V_POLE_INNER_VALID).all()
    assert d.max() < 0.01 * r.stats["bbox_diagonal"]


@pytest.mark.data
@pytest.mark.parametrize("name", ["bunny_hoppe_closed.off", "mannequin_hoppe_open.off",
                                  "mechpart.off"])
@pytest.mark.parametrize("backend", OTHERS)
def test_same_poles_as_qhull_on_real_meshes(data_dir, name: str, backend: str) -> None:
    rq = voroskel.extract(data_dir / name, voroskel.Params(backend="qhull"))
    rt = voroskel.extract(data_dir / name, voroskel.Params(backend=backend))
    interior = ~rq.array(prop.V_ON_HULL)
    np.testing.assert_array_equal(rq.array(prop.V_ON_HULL), rt.array(prop.V_ON_HULL))
    for p in (prop.V_POLE_INNER, prop.V_POLE_OUTER):
        np.testing.assert_array_equal(rq.array(p)[interior], rt.array(p)[interior])
    np.testing.assert_array_equal(rq.array(prop.E_RIDGE), rt.array(prop.E_RIDGE))
    np.testing.assert_array_equal(rq.array(prop.E_RAVINE), rt.array(prop.E_RAVINE))


@pytest.mark.parametrize("backend", [*OTHERS, "qhull"])
def test_runs_are_deterministic(backend: str) -> None:
    V, F = shapes.torus(n_major=60, n_minor=24, jitter=0.3)
    p = voroskel.Params(subdivide=0, backend=backend)
    a, b = voroskel.extract((V, F), p), voroskel.extract((V, F), p)
    for name in (prop.V_POLE_INNER, prop.V_POLE_OUTER, prop.E_RIDGE, prop.E_RAVINE):
        np.testing.assert_array_equal(a.array(name), b.array(name))


@pytest.mark.parametrize("backend", OTHERS)
def test_nearly_coplanar_points_give_one_clear_error(backend: str,
                                                     capfd: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)
    flat = np.c_[rng.uniform(size=(500, 2)), rng.normal(size=500) * 1e-9]
    with pytest.raises(DegenerateInputError, match="too close to degenerate"):
        voronoi.delaunay(flat, backend)
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # no library chatter on the terminal


def test_qhull_failures_are_said_in_words(monkeypatch: pytest.MonkeyPatch) -> None:
    from scipy.spatial import QhullError

    def fail(*a, **k):
        raise QhullError("QH6271 qhull topology error (qh_check_dupridge): wide merge ...")

    import scipy.spatial

    # the backend imports Delaunay from scipy.spatial when it runs
    monkeypatch.setattr(scipy.spatial, "Delaunay", fail)
    with pytest.raises(DegenerateInputError) as exc:
        voronoi.delaunay(np.random.default_rng(0).normal(size=(50, 3)), "qhull")
    msg = str(exc.value)
    assert "too close to degenerate" in msg and "QH6271" in msg and "dupridge" not in msg


def test_a_missing_backend_package_is_said_before_reading(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel import backends

    fake = backends.Backend("fake", "voroskel.skeleton.voronoi:delaunay_qhull", "no_such_pkg_xyz",
                            "pip install no-such", exact=True, summary="a test")
    monkeypatch.setitem(backends.BACKENDS, "fake", fake)
    with pytest.raises(voroskel.InputError, match="no_such_pkg_xyz"):
        # the file does not exist: had it been read first, that would be the error
        voroskel.extract("/nonexistent/mesh.off", voroskel.Params(backend="fake"))


@pytest.mark.parametrize("name", available_backends())
def test_a_backend_lists_every_module_it_imports_when_it_runs(name: str) -> None:
    # the Delaunay worker imports them as it starts, before the points come: one the
    # function imported itself would make the worker's start-up not overlap the caller
    script = (
        "import sys, numpy as np\n"
        "from voroskel.backends import BACKENDS\n"
        f"b = BACKENDS[{name!r}]\n"
        "fn = b.load()\n"
        "for m in b.imports:\n"
        "    __import__(m)\n"
        "points = np.random.default_rng(0).random((60, 3))\n"
        "before = set(sys.modules)\n"
        "fn(points)\n"
        "print(' '.join(sorted(set(sys.modules) - before)))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == []
