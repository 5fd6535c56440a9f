"""A corpus of bad and unusual inputs, each with its one documented outcome.

Every case is generated here. An input is either *processed* (with the repairs it
needs, reported as warnings and in the summary) or *refused* (a one-line error
naming the problem, exit status 2 from the command line, a specific exception from
the Python API, no output left behind). Processed inputs must give finite outputs
that read back to what was computed.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.cli import main
from voroskel.datasets import shapes
from voroskel.errors import DegenerateInputError, InputError, MeshReadError
from voroskel.mesh import properties as prop
from voroskel.mesh.properties import SIDES
from voroskel.output import OUTPUT_FILES, compact_skeleton, read_outputs, surface_export

FAST = ["--subdivide", "0"]  # no -q: the tests read the warnings


def write_off(path: Path, V: np.ndarray, F: list | np.ndarray) -> Path:
    lines = ["OFF", f"{len(V)} {len(F)} 0"]
    lines += [" ".join(repr(float(x)) for x in v) for v in V]
    lines += [f"{len(f)} " + " ".join(str(int(i)) for i in f) for f in F]
    path.write_text("\n".join(lines) + "\n")
    return path


def small_torus() -> tuple[np.ndarray, np.ndarray]:
    return shapes.torus(2.0, 0.6, n_major=48, n_minor=20, jitter=0.2)


# ------------------------------------------------------------------ refused inputs

def _empty(p: Path) -> Path:
    f = p / "empty.off"
    f.write_bytes(b"")
    return f


def _missing(p: Path) -> Path:
    return p / "nothing_here.obj"


def _truncated(p: Path) -> Path:
    f = write_off(p / "t.off", *small_torus())
    f.write_text(f.read_text()[:200])
    return f


def _binary_truncated_stl(p: Path) -> Path:
    f = p / "cut.stl"
    f.write_bytes(b"\0" * 80 + struct.pack("<I", 1000) + b"\0" * 100)
    return f


def _png_named_ply(p: Path) -> Path:
    f = p / "image.ply"
    f.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4)
    return f


def _wrong_suffix(p: Path) -> Path:
    f = p / "mesh.txt"
    f.write_text("not a mesh\n")
    return f


def _nan(p: Path) -> Path:
    V, F = small_torus()
    V[5, 1] = np.nan
    return write_off(p / "nan.off", V, F)


def _inf(p: Path) -> Path:
    V, F = small_torus()
    V[7, 2] = np.inf
    return write_off(p / "inf.off", V, F)


def _four_vertices(p: Path) -> Path:
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    return write_off(p / "tet.off", V, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def _coplanar(p: Path) -> Path:
    x, y = np.meshgrid(np.arange(6.0), np.arange(6.0))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(36)]
    idx = np.arange(36).reshape(6, 6)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return write_off(p / "flat.off", V, np.r_[np.c_[a, b, c], np.c_[a, c, d]])


def _collinear(p: Path) -> Path:
    V = np.outer(np.arange(8.0), [1.0, 2.0, 3.0])
    return write_off(p / "line.off", V, [[i, i + 1, i + 2] for i in range(6)])


REFUSED: list[tuple[str, Callable[[Path], Path], type[Exception], str, list[str]]] = [
    ("empty file", _empty, MeshReadError, "empty", []),
    ("missing file", _missing, MeshReadError, "no such file", []),
    ("truncated OFF", _truncated, MeshReadError, "cannot be read", []),
    ("truncated binary STL", _binary_truncated_stl, MeshReadError, "cut.stl", []),
    ("PNG bytes named .ply", _png_named_ply, MeshReadError, "cannot be read", []),
    ("wrong suffix", _wrong_suffix, MeshReadError, "unsupported format", []),
    ("NaN coordinate", _nan, InputError, "NaN or infinite", []),
    ("infinite coordinate", _inf, InputError, "NaN or infinite", []),
    ("4 vertices, no subdivision", _four_vertices, DegenerateInputError, "too few", []),
    ("coplanar", _coplanar, DegenerateInputError, "coplanar", ["--subdivide", "1"]),
    ("collinear", _collinear, InputError, "zero area", []),
]


@pytest.mark.parametrize(("name", "make", "exc", "words", "extra"), REFUSED,
                         ids=[r[0] for r in REFUSED])
def test_refused_by_the_api(tmp_path: Path, name: str, make: Callable, exc: type, words: str,
                            extra: list[str]) -> None:
    path = make(tmp_path)
    params = voroskel.Params(subdivide=1 if extra else 0)
    with pytest.raises(exc, match=words) as info:
        voroskel.extract(path, params)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("name", "make", "exc", "words", "extra"), REFUSED,
                         ids=[r[0] for r in REFUSED])
def test_refused_by_the_command(tmp_path: Path, capsys: pytest.CaptureFixture, name: str,
                                make: Callable, exc: type, words: str, extra: list[str]) -> None:
    path = make(tmp_path)
    out = tmp_path / "out"
    code = main(["extract", str(path), "-o", str(out), *FAST, *extra])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("voroskel: error:")
    assert words in lines[0]
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())  # nothing left behind


def test_refusal_leaves_existing_outputs_untouched(tmp_path: Path) -> None:
    out = tmp_path / "out"
    good = write_off(tmp_path / "good.off", *small_torus())
    assert main(["extract", str(good), "-o", str(out), *FAST]) == 0
    before = {f: (out / f).read_bytes() for f in OUTPUT_FILES}
    assert main(["extract", str(_nan(tmp_path)), "-o", str(out), "--force", *FAST]) == 2
    assert {f: (out / f).read_bytes() for f in OUTPUT_FILES} == before


def test_tiny_mesh_is_subdivided_by_default(tmp_path: Path) -> None:
    # with the default density rule a tetrahedron is refined, not refused
    r = voroskel.extract(_four_vertices(tmp_path))
    assert r.stats["subdivision_rounds"] > 0
    assert r.surface.n_vertices() >= voroskel.Params().min_vertices


# ---------------------------------------------------------------- processed inputs

def _tori_apart() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    return np.vstack([V, V + [8.0, 0, 0]]), np.vstack([F, F + len(V)])


def _nested_spheres() -> tuple[np.ndarray, np.ndarray]:
    V, F = shapes.icosphere(3)
    R = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    return np.vstack([V * 2.0, (V @ R.T) * 0.7]), np.vstack([F, F + len(V)])


def _exact_duplicates() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    n = len(V)
    # every face gets its own copy of its first vertex: n extra coincident points
    Vd = np.vstack([V, V[F[:, 0]]])
    Fd = F.copy()
    Fd[:, 0] = n + np.arange(len(F))
    return Vd, Fd


def _near_duplicates() -> tuple[np.ndarray, np.ndarray]:
    V, F = _exact_duplicates()
    n = len(small_torus()[0])
    V[n:] += 1e-13 * np.random.default_rng(0).normal(size=(len(V) - n, 3))
    return V, F


def _unreferenced() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    return np.vstack([V, [[50.0, 50, 50], [-40.0, 3, 1]]]), F


def _degenerate_triangles() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    n = len(V)
    V = np.vstack([V, (V[F[0, 0]] + V[F[0, 1]]) / 2])  # a point on an edge
    return V, np.vstack([F, [[F[0, 0], F[0, 1], n], [3, 3, 4]]])


def _nonmanifold_edge() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    n = len(V)
    a, b = F[0, 0], F[0, 1]
    V = np.vstack([V, (V[a] + V[b]) / 2 + [0, 0, 0.3]])
    return V, np.vstack([F, [[a, b, n]]])  # a third triangle on edge (a, b)


def _nonmanifold_vertex() -> tuple[np.ndarray, np.ndarray]:
    # two tetrahedra touching at one vertex (a closed "bowtie")
    T = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    Ft = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    V = np.vstack([T, -T[1:]])
    F2 = Ft.copy()
    F2[F2 > 0] += 3
    return V, np.vstack([Ft, F2[:, ::-1]])


def _inconsistent() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    F = F.copy()
    flip = np.random.default_rng(1).uniform(size=len(F)) < 0.2
    F[flip] = F[flip][:, ::-1]
    return V, F


def _inverted() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    return V, F[:, ::-1]


def _with_holes() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    c = V[F].mean(axis=1)
    holes = ((np.linalg.norm(c - [2.6, 0, 0], axis=1) < 0.3)
             | (np.linalg.norm(c - [0, -2.6, 0], axis=1) < 0.3))
    return V, F[~holes]


def _quads() -> tuple[np.ndarray, np.ndarray]:
    return small_torus()  # written as quads by the file-based test below


def _huge() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    return V * 1e8 + 3e8, F


def _tiny() -> tuple[np.ndarray, np.ndarray]:
    V, F = small_torus()
    return V * 1e-8 - 2e-8, F


def _icosphere() -> tuple[np.ndarray, np.ndarray]:
    return shapes.icosphere(4)


def _self_intersecting() -> tuple[np.ndarray, np.ndarray]:
    # two tori crossing each other, as one file
    V, F = small_torus()
    W = V[:, [0, 2, 1]] + [2.0, 0, 0]
    return np.vstack([V, W]), np.vstack([F, F[:, ::-1] + len(V)])


PROCESSED: list[tuple[str, Callable[[], tuple[np.ndarray, np.ndarray]], str]] = [
    ("components apart", _tori_apart, ""),
    ("nested components", _nested_spheres, ""),
    ("exact duplicate vertices", _exact_duplicates, "merged"),
    ("duplicates within 1e-12", _near_duplicates, "merged"),
    ("unreferenced vertices", _unreferenced, "no triangle uses"),
    ("zero-area triangles", _degenerate_triangles, "zero-area"),
    ("non-manifold edge", _nonmanifold_edge, "non-manifold"),
    ("non-manifold vertex", _nonmanifold_vertex, "non-manifold"),
    ("inconsistent orientation", _inconsistent, "flipped"),
    ("fully inverted", _inverted, "flipped 1 inward-facing"),
    ("open with holes", _with_holes, ""),
    ("huge coordinates", _huge, ""),
    ("tiny coordinates", _tiny, ""),
    ("symmetric icosphere", _icosphere, ""),
    ("self-intersecting", _self_intersecting, ""),
]


@pytest.mark.parametrize(("name", "make", "warning"), PROCESSED, ids=[r[0] for r in PROCESSED])
def test_processed_with_documented_repairs(tmp_path: Path, capsys: pytest.CaptureFixture,
                                           name: str, make: Callable, warning: str) -> None:
    V, F = make()
    path = write_off(tmp_path / "in.off", V, F)
    out = tmp_path / "out"
    assert main(["extract", str(path), "-o", str(out), *FAST]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    res = read_outputs(out)
    s = res["summary"]
    if warning:
        assert any(warning in w for w in s["warnings"]), s["warnings"]
        assert "voroskel: warning: " in err
    # no NaN anywhere in what was written
    for part in ("surface", "inner", "outer"):
        for key, arr in res[part].items():
            if key not in (prop.V_RADIUS_INNER, prop.V_RADIUS_OUTER):
                assert np.isfinite(np.asarray(arr, dtype=float)).all(), (part, key)
    assert np.isfinite(res["surface"]["V"]).all()
    assert len(res["surface"]["F"]) == s["mesh"]["faces"]


def test_processed_results_do_not_depend_on_scale() -> None:
    V, F = small_torus()
    p = voroskel.Params(subdivide=0)
    base = voroskel.extract((V, F), p)
    for Vs, s, t in ((_huge()[0], 1e8, 3e8), (_tiny()[0], 1e-8, -2e-8)):
        r = voroskel.extract((Vs, F), p)
        np.testing.assert_array_equal(r.array(prop.E_RIDGE), base.array(prop.E_RIDGE))
        np.testing.assert_array_equal(r.array(prop.E_RAVINE), base.array(prop.E_RAVINE))
        np.testing.assert_allclose((r.array(prop.V_POLE_INNER) - t) / s,
                                   base.array(prop.V_POLE_INNER), atol=1e-9)


def test_repairs_give_the_clean_result() -> None:
    # duplicates, inconsistent and inverted windings are repaired to exactly the clean mesh
    p = voroskel.Params(subdivide=0)
    clean = voroskel.extract(small_torus(), p)
    for make in (_inconsistent, _inverted, _exact_duplicates, _near_duplicates, _unreferenced):
        r = voroskel.extract(make(), p)
        assert r.surface.n_vertices() == clean.surface.n_vertices(), make.__name__
        np.testing.assert_allclose(np.sort(r.array(prop.V_RADIUS_INNER)),
                                   np.sort(clean.array(prop.V_RADIUS_INNER)), rtol=1e-9)
        assert r.array(prop.E_RIDGE).sum() == clean.array(prop.E_RIDGE).sum(), make.__name__


def test_nested_inner_sphere_is_oriented_outward_and_reported() -> None:
    r = voroskel.extract(_nested_spheres(), voroskel.Params(subdivide=0))
    n = len(shapes.icosphere(3)[0])
    normals = r.array(prop.V_NORMAL)
    V = np.array(r.surface.points())
    assert (np.einsum("ij,ij->i", normals, V) > 0).all()  # both spheres point away from 0
    # the inner sphere's own inner poles are at its centre
    assert np.linalg.norm(r.array(prop.V_POLE_INNER)[n:], axis=1).max() < 0.05


def test_quads_and_polygons_in_files(tmp_path: Path) -> None:
    V, F = small_torus()
    n_major, n_minor = 48, 20
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    q = lambda a, b: (a % n_major) * n_minor + (b % n_minor)  # noqa: E731
    quads = np.stack([q(i, j), q(i + 1, j), q(i + 1, j + 1), q(i, j + 1)], -1).reshape(-1, 4)
    path = write_off(tmp_path / "quads.off", V, quads)
    r = voroskel.extract(path, voroskel.Params(subdivide=0))
    assert r.surface.n_faces() == 2 * len(quads)
    assert r.report.boundary_edges == 0
    tri = voroskel.extract((V, F), voroskel.Params(subdivide=0))
    np.testing.assert_allclose(r.array(prop.V_POLE_INNER), tri.array(prop.V_POLE_INNER))


def test_round_trip_of_outputs(tmp_path: Path) -> None:
    r = voroskel.extract(shapes.demo_shape(4))
    voroskel.write_outputs(r, tmp_path)
    back = read_outputs(tmp_path)
    # the folder on disk and the result in memory give the same arrays by the same keys
    mem = {"surface": surface_export(r), **{side: compact_skeleton(r, side) for side in SIDES}}
    for part, arrays in mem.items():
        keys = set(arrays) - ({prop.F_NORMAL} if part != "surface" else set())
        assert set(back[part]) == keys, part
        for k in keys:
            np.testing.assert_array_equal(back[part][k], arrays[k], err_msg=f"{part} {k}")
    np.testing.assert_array_equal(back["surface"]["edges"], r.mesh.ev_indices())
    for side in SIDES:
        sk, b = r.skeleton(side), back[side]
        np.testing.assert_array_equal(b["surface_vertex"], np.flatnonzero(sk.array(prop.V_VALID)))
        # the skeletal edges, mapped back to surface indices, carry the same labels
        ev = b["surface_vertex"][b["edges"]]
        key = {tuple(e): k for k, e in enumerate(sk.mesh.ev_indices().tolist())}
        rows = np.array([key[tuple(e)] for e in ev.tolist()])
        np.testing.assert_array_equal(b[prop.E_COS_PHI], sk.array(prop.E_COS_PHI)[rows])
        np.testing.assert_array_equal(b[prop.E_KEPT], sk.array(prop.E_KEPT)[rows])
    assert [p.tolist() for p in back["ridges"]] == [p.tolist() for p in r.ridges]
    assert [p.tolist() for p in back["ravines"]] == [p.tolist() for p in r.ravines]


def test_parallel_writers_write_the_same_bytes(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """The files written by two threads at once are those one thread writes."""
    import voroskel.output

    r = voroskel.extract(shapes.demo_shape(4))
    folders = {}
    for writers in (1, 2):
        monkeypatch.setattr(voroskel.output, "WRITERS", writers)
        folders[writers] = tmp_path / f"w{writers}"
        voroskel.write_outputs(r, folders[writers])
    for name in OUTPUT_FILES:
        a, b = (folders[w] / name for w in (1, 2))
        if name == "summary.json":  # names its own folder
            a, b = (f.read_text().replace(str(f.parent), "") for f in (a, b))
            assert a == b
        else:
            assert a.read_bytes() == b.read_bytes(), name


def test_failing_writer_leaves_no_output(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """A disk error in one writer thread: one OutputError, and none of the files."""
    import errno

    import voroskel.output
    from voroskel.errors import OutputError

    r = voroskel.extract(shapes.demo_shape(4))
    real = voroskel.output.compact_skeleton

    def full_disk(result: voroskel.Result, side: str) -> dict[str, np.ndarray]:
        if side == "outer":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(result, side)

    monkeypatch.setattr(voroskel.output, "compact_skeleton", full_disk)
    out = tmp_path / "out"
    with pytest.raises(OutputError, match="No space left on device"):
        voroskel.write_outputs(r, out)
    assert list(out.iterdir()) == []


def test_input_is_never_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    path = write_off(out / "in.off", *small_torus())
    before = path.read_bytes()
    link = out / "surface.ply"
    link.symlink_to(path)
    assert main(["extract", str(path), "-o", str(out), "--force", *FAST]) == 2
    assert path.read_bytes() == before


@pytest.mark.data
@pytest.mark.parametrize("name", ["mannequin_hoppe_open.off", "venus-original.off"])
def test_self_intersecting_data_meshes_are_processed(data_dir: Path, name: str) -> None:
    # SOURCES.md: 7 and 44 intersecting face pairs
    r = voroskel.extract(data_dir / name, voroskel.Params(subdivide=0))
    assert r.array(prop.V_POLE_INNER_VALID).mean() > 0.99
    assert r.summary()["features"]["ridge_edges"] > 0


@pytest.mark.parametrize(("name", "make", "exc", "words", "extra"), REFUSED,
                         ids=[r[0] for r in REFUSED])
def test_every_refusal_of_a_file_names_it(tmp_path: Path, name: str, make: Callable,
                                          exc: type, words: str, extra: list[str]) -> None:
    path = make(tmp_path)
    with pytest.raises(exc) as info:
        voroskel.extract(path, voroskel.Params(subdivide=1 if extra else 0))
    assert str(info.value).startswith(str(path))


def test_one_bad_vertex_is_said_in_the_singular(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"1 vertex has NaN"):
        voroskel.extract(_nan(tmp_path), voroskel.Params(subdivide=0))


def test_an_open_mesh_says_so_in_one_line(tmp_path: Path,
                                          capsys: pytest.CaptureFixture) -> None:
    from voroskel.mesh.repair import repair_mesh

    V, F = shapes.icosphere(3)
    # two holes on opposite sides: the face nearest each pole removed
    c = V[F].mean(axis=1)
    gone = [int(np.argmax(c[:, 2])), int(np.argmin(c[:, 2]))]
    Fo = np.delete(F, gone, axis=0)
    _, _, report = repair_mesh(V, Fo)
    assert (report.boundary_edges, report.boundary_loops) == (6, 2)
    assert report.warnings[-1].startswith("open mesh: 6 boundary edges in 2 loops; ")
    # one hole of two neighbouring triangles: one loop of four edges
    shared = np.flatnonzero(np.isin(F, F[gone[0]]).sum(axis=1) == 2)[0]
    _, _, one = repair_mesh(V, np.delete(F, [gone[0], shared], axis=0))
    assert (one.boundary_edges, one.boundary_loops) == (4, 1)
    assert "4 boundary edges in 1 loop;" in one.warnings[-1]
    # a closed mesh says nothing of it
    _, _, closed = repair_mesh(V, F)
    assert closed.boundary_loops == 0 and not closed.warnings
    path = write_off(tmp_path / "holes.off", V, Fo)
    assert main(["extract", str(path), "-o", str(tmp_path / "o"), *FAST]) == 0
    err = capsys.readouterr().err
    assert "voroskel: warning: open mesh: 6 boundary edges in 2 loops" in err
