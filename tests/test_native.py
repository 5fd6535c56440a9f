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
from voroskel.params import Params
from voroskel.skeleton import poles, voronoi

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


# ---- chains -----------------------------------------------------------------------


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


# ---- poles -----------------------------------------------------------------------


def _tetrahedra(seed: int, n: int = 3000) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(n, 3)) + 3.0
    tet = voronoi.delaunay(P, "qhull")
    return P, tet.tets, tet.neighbors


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
    tol = Params().empty_ball_tolerance
    got, want = _both(poles._locally_delaunay, *args, tol)
    np.testing.assert_array_equal(want, [False])
    np.testing.assert_array_equal(got, want)
    none = _both(poles._locally_delaunay, *args[:5], np.zeros(0, dtype=np.int64), tol)
    assert none[0].dtype == bool and len(none[0]) == len(none[1]) == 0


_PIPELINE = """
import sys
import numpy as np
import voroskel
from voroskel.datasets import shapes
out = {}
for name, mesh in (("ellipsoid", shapes.ellipsoid(seed=3)), ("block", shapes.demo_shape())):
    r = voroskel.extract(mesh, voroskel.Params(method="paper", backend="qhull"))
    for k in ("v:pole_inner", "v:pole_outer", "v:normal", "e:ridge", "e:ravine"):
        out[f"{name} {k}"] = r.array(k)
    for side in ("inner", "outer"):
        for k in ("e:cos_phi", "e:kept", "v:distance"):
            out[f"{name} {side} {k}"] = getattr(r, side).array(k)
    out[f"{name} ridges"] = np.concatenate([*r.ridges, *r.ravines])
np.savez(sys.argv[1], **out)
"""


@pytest.mark.slow
def test_the_pipeline_gives_the_same_without_the_kernels(tmp_path: Path) -> None:
    # the paper's method: every stage of it that has a kernel is one of these (the
    # robust detectors' kernels have their own tests); Qhull, so the empty-ball check runs
    def run(flag: str) -> dict[str, np.ndarray]:
        env = {**os.environ, "VOROSKEL_KERNELS": flag}
        path = tmp_path / f"{flag}.npz"
        subprocess.run([sys.executable, "-c", _PIPELINE, str(path)], cwd=ROOT, env=env,
                       timeout=600, check=True)
        return dict(np.load(path))

    got, want = run("1"), run("0")
    assert got.keys() == want.keys()
    for key, a in got.items():
        if a.dtype.kind == "f":  # an absolute floor for coordinates that cancel to zero
            np.testing.assert_allclose(a, want[key], rtol=RTOL, atol=1e-12, err_msg=key)
        else:  # the feature lines and masks: the same
            np.testing.assert_array_equal(a, want[key], err_msg=key)


@pytest.mark.data
@pytest.mark.parametrize("name", ["mannequin_hoppe_open.off", "bunny_hoppe_closed.off"])
def test_the_kernels_on_real_meshes(data_dir: Path, name: str) -> None:
    # an open mesh (boundary fans) and a closed one, through every kept kernel
    from voroskel.mesh import read_mesh_arrays, repair_mesh

    V, F = read_mesh_arrays(data_dir / name)
    V, F = repair_mesh(V, F)[:2]
    got, want = _both(topology.check_clean, F, len(V))
    assert got is not None and want is not None
    for field in ("edges", "edge_faces", "twin"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
    np.testing.assert_array_equal(*_both(topology.face_components, got.edge_faces, len(F)))
    mask = np.random.default_rng(1).random(len(got.edges)) < 0.2
    for p, q in zip(*_both(adjacency.polylines, got.edges, mask, len(V), V), strict=True):
        np.testing.assert_array_equal(p, q)
    tet = voronoi.delaunay(V, "qhull")
    c, r, ok = voronoi.circumcenters(V, tet.tets)
    hn, on_hull = voronoi.hull_vertex_normals(V, tet.hull_facets)
    a, b = _both(poles.voronoi_poles, V, tet.tets, c, r, ok, hn, on_hull, tet.neighbors)
    assert a[4] == b[4]
    for x, y in zip(a[:4], b[:4], strict=True):
        np.testing.assert_allclose(x, y, rtol=RTOL)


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
