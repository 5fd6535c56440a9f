"""The package's structure: imports run downward, one registry per extension point,
one honest result type."""

from __future__ import annotations

import ast
import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel import backends
from voroskel.cli import app as cli
from voroskel.datasets import shapes
from voroskel.errors import InputError
from voroskel.mesh import properties as prop
from voroskel.params import PARAM_FIELDS, Params
from voroskel.skeleton import voronoi
from voroskel.skeleton.skeletal import valid_faces

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("igl", "openmesh", "scipy", "matplotlib", "pyvista", "trimesh")


# --- imports ---------------------------------------------------------------------------


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_the_command_line_starts_without_geometry_libraries() -> None:
    code = ("import sys, contextlib, io\n"
            "import voroskel.cli as c\n"
            "c.build_parser()\n"
            "for argv in (['--version'], ['--help'], ['extract', '--help'], ['batch', '--help'],"
            " ['view', '--help'], ['plot', '--help']):\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        try:\n"
            "            c.main(argv)\n"
            "        except SystemExit:\n"
            "            pass\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n")
    proc = _run(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_python_dash_m_voroskel_is_the_command() -> None:
    proc = subprocess.run([sys.executable, "-m", "voroskel", "--version"], capture_output=True,
                          text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"voroskel {voroskel.__version__}"
    proc = subprocess.run([sys.executable, "-m", "voroskel", "extract"], capture_output=True,
                          text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and "usage: voroskel extract" in proc.stderr


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


#: The package's layers, lowest first: a module imports from its own layer and the ones
#: below, never above. The foundation (parameters, presets, the backend registry,
#: errors, version) loads no geometry library; the paper's skeleton and the robust
#: detectors both stand on the mesh layer and not on each other; point clouds (points)
#: reuse the skeleton's Delaunay and poles.
LAYERS = ("foundation", "_native", "mesh", "skeleton|robust", "lines", "points", "baselines",
          "datasets", "top", "cli")
FOUNDATION = {"_version", "errors", "backends", "params", "presets"}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "voroskel":
        return None
    if len(parts) == 1 or parts[1] not in {*FOUNDATION, "_native", "mesh", "skeleton",
                                            "robust", "lines", "points", "baselines",
                                            "datasets", "cli"}:
        return "top"
    return "foundation" if parts[1] in FOUNDATION else parts[1]


def _rank(layer: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if layer in names.split("|"))


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def test_imports_run_downward_only() -> None:
    wrong = []
    for path in sorted((ROOT / "voroskel").rglob("*.py")):
        me = _module_name(path)
        if me.endswith("__main__"):
            continue
        mine = _layer(me)
        assert mine is not None
        for used in _imports(path) - {"voroskel"}:  # the root itself: its names are checked
            theirs = _layer(used)
            if theirs is None or theirs == mine:
                continue
            if _rank(theirs) >= _rank(mine):  # above, or a sibling of the same rank
                wrong.append(f"{me} ({mine}) imports {used} ({theirs})")
    assert wrong == []


def test_the_package_has_few_top_level_modules_and_its_sub_packages() -> None:
    top = sorted(p.stem for p in (ROOT / "voroskel").glob("*.py"))
    assert len(top) <= 15, top
    subs = sorted(p.parent.name for p in (ROOT / "voroskel").glob("*/__init__.py"))
    assert {"mesh", "skeleton", "robust", "baselines", "_native", "cli", "datasets"} <= set(subs)


def test_a_broken_subcommand_module_is_not_hidden(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", (*cli.SUBCOMMAND_MODULES, "voroskel.nope"))
    with pytest.raises(ImportError):
        cli.build_parser()


def test_version_lives_in_a_leaf_module() -> None:
    assert _imports(ROOT / "voroskel" / "_version.py") == set()
    assert voroskel.__version__ == voroskel._version.__version__
    # every module takes it from there, never from the package root
    for path in sorted((ROOT / "voroskel").rglob("*.py")):
        if path.name != "__init__.py" or path.parent.name != "voroskel":
            assert "voroskel.__version__" not in _imports(path), path


def test_package_exports_every_error() -> None:
    for name in ("VoroskelError", "InputError", "MeshReadError", "DegenerateInputError",
                 "OutputError"):
        assert issubclass(getattr(voroskel, name), voroskel.VoroskelError)
        assert name in voroskel.__all__


# --- registries ------------------------------------------------------------------------


def test_backend_choices_come_from_the_registry() -> None:
    assert PARAM_FIELDS["backend"].metadata["choices"] == ("auto", *backends.BACKENDS)
    assert set(backends.available_backends()) <= set(backends.BACKENDS)
    assert "qhull" in backends.available_backends()
    for b in backends.BACKENDS.values():
        assert b.summary in PARAM_FIELDS["backend"].metadata["help"]


def test_auto_is_the_fastest_exact_backend_installed(monkeypatch: pytest.MonkeyPatch
                                                     ) -> None:
    assert Params().backend == "auto"
    want = "tetgen" if backends.BACKENDS["tetgen"].available() else "qhull"
    assert backends.resolve_backend("auto") == want
    assert backends.get_backend("auto") is backends.BACKENDS[want]
    # without TetGen's package, auto falls back to Qhull, which is always there
    monkeypatch.setattr(backends.importlib.util, "find_spec",
                        lambda name, *a: None if name == "tetgenpy" else object())
    assert backends.resolve_backend("auto") == "qhull"
    r = voroskel.extract(shapes.icosphere(2), Params(subdivide=0))
    assert r.summary()["mesh"]["delaunay_backend"] == "qhull"
    assert r.summary()["params"]["backend"] == "auto"


def test_the_summary_names_the_backend_that_ran() -> None:
    for name in backends.available_backends():
        r = voroskel.extract(shapes.icosphere(2), Params(subdivide=0, backend=name))
        assert r.summary()["mesh"]["delaunay_backend"] == name


def test_unknown_backend_is_an_input_error() -> None:
    pts = np.random.default_rng(0).normal(size=(20, 3))
    with pytest.raises(InputError, match="unknown Delaunay backend 'nope'"):
        voronoi.delaunay(pts, "nope")
    with pytest.raises(InputError, match="nope"):
        Params(backend="nope")


def test_backend_without_its_package_names_the_install(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = backends.Backend("fake", "voroskel.skeleton.voronoi:delaunay_qhull",
                            "no_such_package_xyz",
                            "pip install no-such-package", exact=True, summary="a test")
    monkeypatch.setitem(backends.BACKENDS, "fake", fake)
    assert "fake" not in backends.available_backends()
    with pytest.raises(InputError, match="pip install no-such-package"):
        voronoi.delaunay(np.random.default_rng(0).normal(size=(20, 3)), "fake")


def test_a_registered_backend_is_used_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    # one entry is all it takes: here Qhull under another name
    alias = backends.Backend("alias", "voroskel.skeleton.voronoi:delaunay_qhull", None, "-",
                             exact=False, summary="a test")
    monkeypatch.setitem(backends.BACKENDS, "alias", alias)
    pts = np.random.default_rng(1).normal(size=(50, 3))
    a, b = voronoi.delaunay(pts, "alias"), voronoi.delaunay(pts, "qhull")
    np.testing.assert_array_equal(a.tets, b.tets)


# --- the result ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def result() -> voroskel.Result:
    return voroskel.extract(shapes.torus(n_major=48, n_minor=20, jitter=0.2),
                            Params(subdivide=0))


def _all_arrays(r: voroskel.Result) -> dict[str, np.ndarray]:
    out = {f"surface {k}": v for k, v in r.arrays.items()}
    out.update(vertices=r.vertices, edges=r.edges, edge_faces=r.edge_faces)
    for side in ("inner", "outer"):
        sk = r.skeleton(side)
        out.update({f"{side} {k}": v for k, v in sk.arrays.items()})
        out[f"{side} points"] = sk.points
    return out


def test_result_arrays_are_read_only(result: voroskel.Result) -> None:
    for name, a in {**_all_arrays(result), "faces": result.faces}.items():
        assert not a.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0
    assert all(not p.flags.writeable for p in result.ridges + result.ravines)


def test_no_two_result_arrays_share_memory(result: voroskel.Result) -> None:
    arrays = _all_arrays(result)
    for (na, a), (nb, b) in itertools.combinations(arrays.items(), 2):
        assert not np.shares_memory(a, b), (na, nb)


@pytest.fixture(scope="module")
def paper_result() -> voroskel.Result:
    return voroskel.extract(shapes.torus(n_major=48, n_minor=20, jitter=0.2),
                            Params.preset("paper", subdivide=0))


def test_paper_ridges_are_the_inner_kept_edges_but_not_the_same_array(
        paper_result: voroskel.Result) -> None:
    r = paper_result
    np.testing.assert_array_equal(r.array(prop.E_RIDGE), r.inner.array(prop.E_KEPT))
    np.testing.assert_array_equal(r.array(prop.E_RAVINE), r.outer.array(prop.E_KEPT))
    assert r.array(prop.E_RIDGE) is not r.inner.array(prop.E_KEPT)


def test_edges_are_openmesh_order(result: voroskel.Result) -> None:
    np.testing.assert_array_equal(result.edges, result.mesh.ev_indices())
    np.testing.assert_array_equal(result.edge_faces, result.mesh.ef_indices())
    np.testing.assert_array_equal(result.vertices, result.mesh.points())
    np.testing.assert_array_equal(result.faces, result.mesh.fv_indices())


def test_skeleton_by_side(result: voroskel.Result) -> None:
    assert result.skeleton("inner") is result.inner
    assert result.skeleton("outer") is result.outer
    with pytest.raises(InputError, match="side"):
        result.skeleton("middle")


def test_valid_face_has_one_meaning(result: voroskel.Result) -> None:
    from voroskel.output import compact_skeleton

    for side in ("inner", "outer"):
        sk = result.skeleton(side)
        valid = valid_faces(sk.array(prop.V_VALID), result.faces)
        np.testing.assert_array_equal(sk.array(prop.F_VALID), valid)
        assert sk.counts["valid_faces"] == valid.sum()
        assert len(compact_skeleton(result, side)["F"]) == valid.sum()
        # invalid triangles have no normal; valid ones have one unless of zero area
        n_ok = np.isfinite(sk.array(prop.F_NORMAL)).all(axis=1)
        assert not (n_ok & ~valid).any()


def test_repr_is_short(result: voroskel.Result) -> None:
    text = repr(result)
    assert "\n" not in text and len(text) < 400
    assert f"{len(result.vertices):,} vertices" in text
    assert "kept edges" in repr(result.inner)


# --- errors ----------------------------------------------------------------------------


def test_bad_arguments_of_stage_functions_are_input_errors(result: voroskel.Result) -> None:
    from voroskel.pipeline import process_skeleton
    from voroskel.skeleton import sharpness, smoothing

    X, F = result.inner.points, result.faces
    valid = np.ones(len(F), dtype=bool)
    with pytest.raises(InputError, match="weights"):
        smoothing.laplacian_smooth(X, F, valid, 2, 0.5, "mean")
    with pytest.raises(InputError, match="step"):
        smoothing.laplacian_smooth(X, F, valid, 2, 0.0)
    with pytest.raises(InputError, match="side"):
        sharpness.skeletal_normals(X, result.vertices, F, valid, "middle")
    with pytest.raises(InputError, match="side"):
        Params().distance_percentile("middle")
    from voroskel.skeleton.poles import Poles

    poles = Poles(*(np.zeros((3, 3)),) * 2, *(np.ones(3, bool),) * 2, *(np.ones(3),) * 2,
                  np.zeros(3, bool))
    with pytest.raises(InputError, match="side"):
        process_skeleton(result.mesh, poles, "middle", Params())


def test_smoothing_weights_are_the_params_choices() -> None:
    from voroskel.skeleton import smoothing

    assert PARAM_FIELDS["smooth_weights"].metadata["choices"] == smoothing.WEIGHTS


def test_library_tests_do_not_import_the_analysis_scripts() -> None:
    # the shapes and truths both need live in voroskel.datasets; only the tests of the
    # analysis scripts themselves import analysis/
    of_analysis = {"test_bench.py", "test_comparison.py", "test_paper_vs_robust.py",
                   "test_points_benchmark.py", "test_points_gallery.py",
                   "test_compare_points.py", "test_points_speed.py", "test_lines_gallery.py",
                   "test_lines_speed.py"}
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        if path.name not in of_analysis:
            assert not any(m == "analysis" or m.startswith("analysis.")
                           for m in _imports(path)), path.name
