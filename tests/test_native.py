"""The speed-only layer: each compiled kernel agrees with the numpy code at its call
site, and the Delaunay worker process gives what the Delaunay in process gives."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from voroskel import _native
from voroskel._native import delaunay_worker
from voroskel.datasets import shapes
from voroskel.errors import DegenerateInputError
from voroskel.mesh import adjacency, topology
from voroskel.skeleton import poles, smoothing, voronoi

ROOT = Path(__file__).resolve().parent.parent
RTOL = 1e-9
MODULES = ("_mesh", "_poles")


def _both(fn: Callable[..., Any], *args: Any) -> tuple[Any, Any]:
    """``fn(*args)`` with the compiled kernels, then with numpy."""
    with _native.use_compiled(True):
        compiled = fn(*args)
    with _native.use_compiled(False):
        reference = fn(*args)
    return compiled, reference


@pytest.fixture(autouse=True)
def _built(request: pytest.FixtureRequest) -> None:
    if "worker" not in request.node.name and not all(_native.built(m) for m in MODULES):
        pytest.skip("the compiled kernels are not built")


@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")),
                    reason="no C compiler here: the numpy path is the install")
def test_the_kernels_are_built_where_a_compiler_is() -> None:
    # a silently failed optional build would show here (`pip install -e .` builds them)
    for name in MODULES:
        assert _native.built(name), f"voroskel._native.{name} is not importable"
    assert _native.compiled("_mesh") is not None or not _native.enabled()
    with _native.use_compiled(False):
        assert _native.compiled("_mesh") is None


# ---- mesh topology ----------------------------------------------------------------


def _meshes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    V, F = shapes.torus(n_major=60, n_minor=24)
    holed = F[np.random.default_rng(0).random(len(F)) > 0.05]  # boundary, several fans
    Vb, Fb = shapes.demo_shape()
    return {"torus": (V, F), "holed": (V, holed), "block": (Vb, Fb),
            "empty": (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))}


@pytest.mark.parametrize("name", ["torus", "holed", "block", "empty"])
def test_the_edge_topology_is_the_sorted_one(name: str) -> None:
    V, F = _meshes()[name]
    got, want = _both(topology.check_clean, F, len(V))
    assert got is not None and want is not None
    for field in ("edges", "edge_faces", "twin"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
    assert got.boundary_edges == want.boundary_edges


def _pinched() -> tuple[np.ndarray, np.ndarray]:
    """Two tetrahedra's surfaces sharing one vertex: a closed fan beside another."""
    a = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    return np.zeros((7, 3)), np.vstack([a, np.where(a == 0, 0, a + 3)])


def test_unclean_meshes_are_unclean_both_ways() -> None:
    V, F = shapes.torus(n_major=12, n_minor=8)
    flipped = F.copy()
    flipped[3] = flipped[3, ::-1]  # a directed side repeats
    third = np.vstack([F, [[F[0, 0], F[0, 1], len(V)]]])  # a third triangle on an edge
    Vp, Fp = _pinched()
    for faces, n in ((flipped, len(V)), (third, len(V) + 1), (Fp, len(Vp))):
        assert _both(topology.check_clean, faces, n) == (None, None)
    # several open fans at a vertex are clean (OpenMesh holds them)
    two_fans = np.array([[0, 1, 2], [0, 3, 4]])
    got, want = _both(topology.check_clean, two_fans, 5)
    assert got is not None and want is not None
    np.testing.assert_array_equal(got.edges, want.edges)


def test_the_kernels_refuse_indices_past_the_vertices() -> None:
    mod = _native.compiled("_mesh")
    F = np.array([[0, 1, 2]], dtype=np.int32)
    with pytest.raises(ValueError, match="range"):
        mod.halfedge_twins(F, 2)
    with pytest.raises(ValueError, match="range"):
        mod.pair_components(np.array([[0, 5]]), 3)


@pytest.mark.parametrize("seed", [0, 1])
def test_components_are_scipys(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 20000
    pairs = rng.integers(-5, n, size=(15000, 2))
    got, want = _both(topology.connected_labels, pairs, n)
    assert got.dtype == np.int32
    np.testing.assert_array_equal(got, want)
    empty = _both(topology.connected_labels, np.zeros((0, 2), dtype=np.int64), 4)
    np.testing.assert_array_equal(*empty)


# ---- chains, smoothing --------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("with_points", [False, True])
def test_polylines_are_the_graph_search_chains(seed: int, with_points: bool) -> None:
    V, F = shapes.torus(n_major=80, n_minor=30)
    ev = topology.edge_topology(F, len(V)).edges
    rng = np.random.default_rng(seed)
    # random edges (junctions, ends) plus whole rings (cycles)
    mask = (rng.random(len(ev)) < 0.3) | np.isclose(
        np.arctan2(V[ev, 1], V[ev, 0]), 0.0).all(axis=1)
    got, want = _both(adjacency.polylines, ev, mask, len(V), V if with_points else None)
    assert len(got) == len(want) > 10
    for p, q in zip(got, want, strict=True):
        np.testing.assert_array_equal(p, q)
    assert _both(adjacency.polylines, ev, np.zeros(len(ev), dtype=bool), len(V)) == ([], [])


@pytest.mark.parametrize("step", [0.5, 1.0, 0.3])
@pytest.mark.parametrize("iterations", [1, 6])
def test_uniform_smoothing_is_the_sparse_products(step: float, iterations: int) -> None:
    V, F = shapes.torus(n_major=60, n_minor=24)
    top = topology.edge_topology(F, len(V))
    rng = np.random.default_rng(7)
    X = V + 5.0 + rng.normal(scale=0.05, size=V.shape)  # off the origin: rtol is fair
    X[rng.random(len(V)) < 0.05] = np.nan  # undefined poles
    valid = np.isfinite(X[F]).all(axis=(1, 2)) & (rng.random(len(F)) > 0.1)
    got, want = _both(smoothing.laplacian_smooth, X, F, valid, iterations, step, "uniform",
                      top.edges, top.edge_faces)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got, want, rtol=RTOL)
    assert not np.allclose(got[np.isfinite(got)], X[np.isfinite(X)], rtol=1e-6)


# ---- circumcenters, poles -----------------------------------------------------------


def _tetrahedra(seed: int, n: int = 3000) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(n, 3)) + 3.0
    tet = voronoi.delaunay(P, "qhull")
    return P, tet.tets, tet.neighbors


def test_circumcenters_are_the_numpy_ones() -> None:
    P, tets, _ = _tetrahedra(0)
    # degenerate ones: a flat tetrahedron and one with a repeated corner
    P = np.vstack([P, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]])
    n = len(P)
    tets = np.vstack([tets, [[n - 4, n - 3, n - 2, n - 1], [0, 0, 1, 2]]]).astype(np.int32)
    (c, r, ok), (c0, r0, ok0) = _both(voronoi.circumcenters, P, tets, 1e-10, 512)
    np.testing.assert_array_equal(ok, ok0)
    assert not ok[-2:].any() and ok.mean() > 0.99
    np.testing.assert_allclose(c, c0, rtol=RTOL)  # NaN where NaN
    np.testing.assert_allclose(r, r0, rtol=RTOL)
    empty = _both(voronoi.circumcenters, P, np.zeros((0, 4), dtype=np.int32))
    assert all(len(a) == 0 for a in (*empty[0], *empty[1]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_poles_are_the_numpy_ones(seed: int) -> None:
    P, tets, nb = _tetrahedra(seed)
    c, r, ok = voronoi.circumcenters(P, tets)
    rng = np.random.default_rng(seed)
    r = r * np.where(rng.random(len(r)) < 0.1, 1.5, 1.0)  # some fail the empty-ball check
    hull = voronoi.delaunay(P, "qhull").hull_facets
    hn, on_hull = voronoi.hull_vertex_normals(P, hull)
    got, want = _both(poles.voronoi_poles, P, tets, c, r, ok, hn, on_hull, nb)
    assert got[4] == want[4] and want[4]["non_delaunay_tetrahedra"] > 0
    for a, b in zip(got[:4], want[:4], strict=True):
        np.testing.assert_allclose(a, b, rtol=RTOL)
    plus, plus_dir, minus, usable, _ = want
    N = rng.normal(size=P.shape)
    N /= np.linalg.norm(N, axis=1)[:, None]  # normals far from the poles: many fall back
    (pg, fg), (pw, fw) = _both(poles.classify_poles, P, N, plus, plus_dir, minus, on_hull,
                               tets, c, r, usable)
    assert fg == fw > 100
    for name in ("inner", "outer", "radius_inner", "radius_outer"):
        np.testing.assert_allclose(getattr(pg, name), getattr(pw, name), rtol=RTOL)
    np.testing.assert_array_equal(pg.inner_valid, pw.inner_valid)


def test_farthest_breaks_ties_to_the_lowest_tetrahedron() -> None:
    mod = _native.compiled("_poles")
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 4], [3, 1, 2, 4]], dtype=np.int32)
    r = np.array([1.0, 2.0, 2.0])
    np.testing.assert_array_equal(mod.farthest(6, tets, r), poles._farthest(6, tets, r))
    np.testing.assert_array_equal(mod.farthest(6, tets, r), [1, 1, 1, 2, 1, -1])
    np.testing.assert_array_equal(mod.farthest(6, tets, np.array([1.0, np.nan, np.inf])),
                                  [0, 0, 0, 0, -1, -1])  # non-finite radii never win
    np.testing.assert_array_equal(mod.farthest(3, tets[:0], r[:0]), [-1, -1, -1])
    with pytest.raises(ValueError, match="length"):
        mod.farthest(2, tets, np.ones(2))


def test_the_local_delaunay_check_of_a_neighbour_that_does_not_name_it_back() -> None:
    # numpy's argmax over no match gives corner 0 of the neighbour: here inside the
    # sphere of tetrahedron 0 (radius 1 about the origin), where its corner 3 is not
    P = np.array([[0.5, 0, 0], [3, 0, 0], [0, 3, 0], [0, 0, 3], [5, 5, 5]], dtype=float)
    tets = np.array([[1, 2, 3, 4], [0, 1, 2, 4]], dtype=np.int32)
    nb = np.array([[1, -1, -1, -1], [-1, -1, -1, -1]], dtype=np.int32)
    args = (P, tets, nb, np.zeros((2, 3)), np.array([1.0, 1.0]), np.array([0]))
    got, want = _both(poles._locally_delaunay, *args)
    np.testing.assert_array_equal(want, [False])
    np.testing.assert_array_equal(got, want)
    none = _both(poles._locally_delaunay, *args[:5], np.zeros(0, dtype=np.int64))
    assert none[0].dtype == bool and len(none[0]) == len(none[1]) == 0


def test_the_touching_tetrahedra_are_the_flagged_corners() -> None:
    mod = _native.compiled("_poles")
    rng = np.random.default_rng(5)
    tets = rng.integers(0, 500, (4000, 4)).astype(np.int32)
    flags = rng.random(500) < 0.01
    want = np.unique(np.flatnonzero(flags[tets.ravel()]) // 4)
    assert len(want) > 10
    np.testing.assert_array_equal(mod.touching(tets, flags.view(np.int8)), want)
    assert len(mod.touching(tets, np.zeros(500, dtype=np.int8))) == 0
    with pytest.raises(ValueError, match="range"):
        mod.touching(tets, flags[:100].view(np.int8))  # corners past the last flag


# ---- the Delaunay worker process ------------------------------------------------------

needs_worker = pytest.mark.skipif(not delaunay_worker.available(),
                                  reason="the worker process needs Linux")


def _children() -> set[int]:
    """The pids of this process's children."""
    me = os.getpid()
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == me:
                    out.add(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


@needs_worker
@pytest.mark.parametrize("backend", ["qhull", "tetgen"])
def test_the_worker_gives_the_tetrahedralization_in_process(backend: str) -> None:
    if backend == "tetgen":
        pytest.importorskip("tetgenpy")
    V, _ = shapes.ellipsoid(seed=3)
    want = voronoi.delaunay(V, backend)
    with voronoi.delaunay_in_child(V, backend) as job:
        got, info = job.result()
    for field in ("tets", "hull_facets", "missing", "neighbors"):
        a, b = getattr(got, field), getattr(want, field)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
    assert (got.n_points, got.exact) == (want.n_points, want.exact)
    assert info.seconds > 0 and info.peak_extra_bytes > 10 * 2**20


@needs_worker
def test_the_worker_can_start_before_its_points() -> None:
    V, _ = shapes.ellipsoid(seed=1)
    with voronoi.start_delaunay_worker("qhull") as job:
        time.sleep(0.05)
        got, _ = job.submit(V).result()
    np.testing.assert_array_equal(got.tets, voronoi.delaunay(V, "qhull").tets)
    with voronoi.start_delaunay_worker("qhull"):
        pass  # never given points: closed without a word


@needs_worker
def test_an_error_in_the_worker_is_raised_again() -> None:
    flat = np.c_[np.random.default_rng(0).random((50, 2)), np.zeros(50)]
    with pytest.raises(DegenerateInputError) as in_process:
        voronoi.delaunay(flat, "qhull")
    with pytest.raises(DegenerateInputError) as in_worker:
        with voronoi.delaunay_in_child(flat, "qhull") as job:
            job.result()
    assert str(in_worker.value) == str(in_process.value)


@needs_worker
def test_a_killed_worker_is_out_of_memory_and_leaves_nothing_behind() -> None:
    before = _children()
    V, _ = shapes.ellipsoid(seed=3)
    with voronoi.start_delaunay_worker("qhull") as job:
        os.kill(job.pid, signal.SIGKILL)
        with pytest.raises(MemoryError, match="SIGKILL"):
            job.submit(V).result()
    with voronoi.start_delaunay_worker("qhull") as job:
        os.kill(job.pid, signal.SIGTERM)
        with pytest.raises(ChildProcessError, match="SIGTERM"):
            job.submit(V).result()
    assert _children() <= before


@needs_worker
def test_a_crashing_worker_prints_nothing(capfd: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PYTHONFAULTHANDLER", "1")  # the worker dumps its stack on a crash
    V, _ = shapes.ellipsoid(seed=3)
    with voronoi.start_delaunay_worker("qhull") as job:
        time.sleep(1.5)  # up and waiting for its points, its fault handler on
        os.kill(job.pid, signal.SIGSEGV)
        with pytest.raises(ChildProcessError, match="SIGSEGV") as crash:
            job.submit(V).result()
    assert "Fatal Python error" in str(crash.value)  # in its log, handed to the caller
    out, err = capfd.readouterr()
    assert "Fatal Python error" not in out + err


@needs_worker
def test_ctrl_c_ends_the_worker() -> None:
    script = ("import numpy as np, sys\n"
              "from voroskel.skeleton import voronoi\n"
              "P = np.random.default_rng(0).random((300000, 3))\n"
              "job = voronoi.delaunay_in_child(P, 'qhull')\n"
              "print(job.pid, flush=True)\n"
              "with job:\n    job.result()\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stdout is not None
    worker = int(proc.stdout.readline())
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "KeyboardInterrupt" in err
    _gone(worker)


@needs_worker
def test_the_worker_dies_with_its_parent() -> None:
    script = ("import numpy as np, time\n"
              "from voroskel.skeleton import voronoi\n"
              "job = voronoi.start_delaunay_worker('qhull')\n"
              "print(job.pid, flush=True)\n"
              "time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            text=True, cwd=ROOT)
    assert proc.stdout is not None
    worker = int(proc.stdout.readline())
    proc.kill()
    proc.wait()
    _gone(worker)


def _gone(pid: int) -> None:
    """Wait until ``pid`` no longer runs (a zombie of another parent counts as gone)."""
    for _ in range(200):
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return
        if state == "Z":
            return
        time.sleep(0.05)
    raise AssertionError(f"the worker {pid} still runs")
