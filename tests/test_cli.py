"""Tests of the ``voroskel`` command line (voroskel.cli) and the files it writes.

``main(argv)`` is called in-process and returns the exit status; the console script
is run once in a subprocess. Meshes are small generated ones (an icosphere, a torus,
a flat grid) with ``--subdivide 0`` so that every run takes well under a second, and
the demo runs once per module. The written files are checked against each other and
against summary.json by parsing them here, independently of voroskel.
"""

from __future__ import annotations

import io
import itertools
import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial import cKDTree

import voroskel
from voroskel._native import delaunay_worker
from voroskel.cli import app as cli
from voroskel.datasets.shapes import icosphere, torus
from voroskel.output import OUTPUT_FILES
from voroskel.params import LEAVES, Params

REPO = Path(__file__).resolve().parents[1]
FAST = ["--subdivide", "0"]  # no -q: the tests read the result lines


# --------------------------------------------------------------------------------------
# helpers


def write_off(path: Path, V: np.ndarray, F: np.ndarray) -> Path:
    """An ASCII OFF file of triangles."""
    with open(path, "w") as fh:
        fh.write(f"OFF\n{len(V)} {len(F)} 0\n")
        fh.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in V.tolist())
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in F.tolist())
    return path


def flat_grid(n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A planar grid of triangles in z = 0 (no Delaunay tetrahedra exist)."""
    xs, ys = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    V = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    idx = np.arange(V.shape[0]).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return V, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


_NP = {"float": "f4", "double": "f8", "int": "i4", "uchar": "u1"}


def read_ply(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    """Header lines and one structured array per element of a voroskel PLY file."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert lines[:2] == ["ply", "format binary_little_endian 1.0"]
    elements: list[tuple[str, int, list[tuple[Any, ...]]]] = []
    for line in lines[2:-1]:
        w = line.split()
        if w[0] == "element":
            elements.append((w[1], int(w[2]), []))
        elif w[:2] == ["property", "list"]:
            elements[-1][2].extend([("n", "<u1"), (w[4], "<i4", (3,))])
        elif w[0] == "property":
            elements[-1][2].append((w[2], "<" + _NP[w[1]]))
    out, pos = {}, end
    for name, n, fields in elements:
        dt = np.dtype(fields)
        out[name] = np.frombuffer(data, dt, n, pos)
        pos += n * dt.itemsize
    assert pos == len(data), f"{path.name}: {len(data) - pos} bytes after the last element"
    return lines, out


def xyz(vertex: np.ndarray) -> np.ndarray:
    """(n, 3) positions of a PLY vertex element."""
    return np.stack([vertex["x"], vertex["y"], vertex["z"]], axis=1)


def read_obj_polylines(path: Path) -> tuple[np.ndarray, list[list[int]]]:
    """Vertices and 0-based ``l`` polylines of an OBJ file."""
    V, L = [], []
    for line in path.read_text().splitlines():
        w = line.split()
        if w and w[0] == "v":
            V.append([float(x) for x in w[1:4]])
        elif w and w[0] == "l":
            L.append([int(i) - 1 for i in w[1:]])
    return np.array(V).reshape(-1, 3), L


def snapshot(folder: Path) -> dict[str, tuple[bytes, int, int]]:
    """Content, inode and mtime of every file in a folder."""
    return {p.name: (p.read_bytes(), p.stat().st_ino, p.stat().st_mtime_ns)
            for p in sorted(folder.iterdir())}


def run(capfd: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """``main(argv)``: exit status, stdout and stderr (at the file-descriptor level)."""
    capfd.readouterr()
    code = cli.main(list(argv))
    out, err = capfd.readouterr()
    return code, out, err


def assert_one_line_error(err: str, *words: str) -> str:
    """stderr is a single line 'voroskel: error: ...' without a traceback."""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("voroskel: error: ")
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0]
    return lines[0]


# --------------------------------------------------------------------------------------
# fixtures


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The outputs of one ``voroskel demo`` run (without subdivision)."""
    out = tmp_path_factory.mktemp("demo") / "out"
    assert cli.main(["demo", "-o", str(out), *FAST]) == 0
    return out


@pytest.fixture(scope="module")
def summary(demo_dir: Path) -> dict[str, Any]:
    """The demo's summary.json."""
    return json.loads((demo_dir / "summary.json").read_text())


@pytest.fixture
def torus_off(tmp_path: Path) -> Path:
    """A small torus mesh file."""
    return write_off(tmp_path / "torus.off", *torus(n_major=40, n_minor=16))


# --------------------------------------------------------------------------------------
# demo outputs


def test_demo_writes_the_output_files(demo_dir: Path) -> None:
    """Exactly the documented files, no temporary leftovers, none empty."""
    assert len(OUTPUT_FILES) == 13
    assert sorted(p.name for p in demo_dir.iterdir()) == sorted(OUTPUT_FILES)
    for p in demo_dir.iterdir():
        assert p.stat().st_size > 0


def test_demo_summary_names_the_outputs(demo_dir: Path, summary: dict[str, Any]) -> None:
    """summary.json lists every output path, and runs with no subdivision as asked."""
    assert sorted(Path(p).name for p in summary["outputs"].values()) == sorted(OUTPUT_FILES)
    assert summary["mesh"]["subdivision_rounds"] == 0
    assert summary["params"]["subdivide"] == 0
    assert summary["voroskel_version"] == voroskel.__version__


def test_surface_ply_matches_summary(demo_dir: Path, summary: dict[str, Any]) -> None:
    """Vertex, face, edge and ridge/ravine counts of surface.ply are the summary's."""
    lines, el = read_ply(demo_dir / "surface.ply")
    for prop in ("nx", "ny", "nz", "radius_inner", "radius_outer"):
        assert f"property double {prop}" in lines
    assert {"property uchar ridge", "property uchar ravine"} <= set(lines)
    v, f, e = el["vertex"], el["face"], el["mesh_edge"]
    assert len(v) == summary["mesh"]["vertices"]
    assert len(f) == summary["mesh"]["faces"]
    assert len(e) == summary["mesh"]["edges"]
    assert int(e["ridge"].sum()) == summary["features"]["ridge_edges"]
    assert int(e["ravine"].sum()) == summary["features"]["ravine_edges"]
    assert summary["features"]["ridge_edges"] > 0 and summary["features"]["ravine_edges"] > 0
    # the edge element lists every edge of the faces once
    tri = f["vertex_indices"]
    face_edges = {tuple(sorted(p)) for t in tri for p in ((t[0], t[1]), (t[1], t[2]),
                                                           (t[2], t[0]))}
    listed = {tuple(sorted(p)) for p in zip(e["vertex1"], e["vertex2"], strict=True)}
    assert listed == face_edges and len(listed) == len(e)
    # normals are unit, radii are positive or the documented -1
    n = np.stack([v["nx"], v["ny"], v["nz"]], axis=1)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-9)
    for r in (v["radius_inner"], v["radius_outer"]):
        assert ((r > 0) | (r == -1)).all()


@pytest.mark.parametrize("side", ["inner", "outer"])
def test_skeleton_ply_matches_summary(demo_dir: Path, summary: dict[str, Any], side: str
                                      ) -> None:
    """Skeletal mesh files agree with the summary counts and with surface.ply."""
    _, surf = read_ply(demo_dir / "surface.ply")
    _, el = read_ply(demo_dir / f"{side}_skeleton.ply")
    counts = summary[side]["counts"]
    v, e = el["vertex"], el["skeletal_edge"]
    assert len(v) == counts["valid_vertices"]
    assert len(el["face"]) == counts["valid_faces"]
    assert len(e) == counts["edges_with_cos_phi"]
    for key in ("strong", "weak", "hysteresis", "kept"):
        assert int(e[key].sum()) == counts[f"{key}_edges"], key
    # strong edges are weak ones too; kept edges survived hysteresis
    assert not (e["strong"] & ~e["weak"]).any()
    assert not (e["kept"] & ~e["hysteresis"]).any()
    # the drawn lines are in surface.ply as counted (that they are the kept skeletal edges
    # in the paper's method is tested in test_architecture)
    feature = "ridge_edges" if side == "inner" else "ravine_edges"
    mask = surf["mesh_edge"]["ridge" if side == "inner" else "ravine"]
    assert int(mask.sum()) == summary["features"][feature]
    # each skeletal vertex names a distinct surface vertex, at the stated distance
    sv = v["surface_vertex"]
    assert len(np.unique(sv)) == len(sv) and sv.min() >= 0 and sv.max() < len(surf["vertex"])
    d = np.linalg.norm(xyz(v) - xyz(surf["vertex"])[sv], axis=1)
    np.testing.assert_allclose(v["distance"], d, rtol=1e-9, atol=1e-12)
    # and the surface vertices with a pole are exactly the skeletal vertices
    r = surf["vertex"][f"radius_{side}"]
    np.testing.assert_array_equal(np.sort(sv), np.flatnonzero(r != -1))
    assert np.abs(e["cos_phi"]).max() <= 1.0 + 1e-12


@pytest.mark.parametrize(("kind", "label"), [("ridges", "ridge"), ("ravines", "ravine")])
def test_polylines_cover_labelled_edges(demo_dir: Path, summary: dict[str, Any], kind: str,
                                        label: str) -> None:
    """ridges.obj / ravines.obj hold exactly the labelled edges of surface.ply, once each."""
    _, surf = read_ply(demo_dir / "surface.ply")
    W, lines = read_obj_polylines(demo_dir / f"{kind}.obj")
    assert len(lines) == summary["features"][f"{label}_polylines"]
    assert sum(len(p) - 1 for p in lines) == summary["features"][f"{label}_edges"]
    X = xyz(surf["vertex"])
    dist, idx = cKDTree(X).query(W)
    assert dist.max() < 1e-7 * np.ptp(X, axis=0).max()
    pairs = [tuple(sorted((int(idx[a]), int(idx[b])))) for p in lines
             for a, b in itertools.pairwise(p)]
    assert len(pairs) == len(set(pairs))
    e = surf["mesh_edge"]
    labelled = {tuple(sorted(map(int, q))) for q in
                zip(e["vertex1"][e[label] == 1], e["vertex2"][e[label] == 1], strict=True)}
    assert set(pairs) == labelled


def test_output_permissions_are_normal(demo_dir: Path) -> None:
    """The outputs have the permissions of any new file, 0666 & ~umask (not 0600)."""
    umask = os.umask(0o022)
    os.umask(umask)
    for p in demo_dir.iterdir():
        assert p.stat().st_mode & 0o777 == 0o666 & ~umask, p.name


# --------------------------------------------------------------------------------------
# existing outputs, --force, outputs that are inputs


def test_rerun_without_force_refused(demo_dir: Path, capfd: pytest.CaptureFixture[str]
                                     ) -> None:
    """A second run into the same folder exits 2 and touches nothing."""
    before = snapshot(demo_dir)
    code, _, err = run(capfd, "demo", "-o", str(demo_dir), *FAST)
    assert code == 2
    msg = assert_one_line_error(err, "--force")
    assert "surface.ply" in msg
    assert snapshot(demo_dir) == before


def test_one_existing_output_is_enough_to_refuse(tmp_path: Path, torus_off: Path,
                                                 capfd: pytest.CaptureFixture[str]) -> None:
    """Even a single existing output blocks the run, and nothing else is written."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "ravines.obj").write_text("mine\n")
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), *FAST)
    assert code == 2
    assert_one_line_error(err, "ravines.obj")
    assert [p.name for p in out.iterdir()] == ["ravines.obj"]
    assert (out / "ravines.obj").read_text() == "mine\n"


def test_existing_outputs_refused_before_computing(
    tmp_path: Path, torus_off: Path, monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    """The output check comes before the (long) pipeline: nothing is computed in vain."""
    calls: list[Any] = []
    monkeypatch.setattr("voroskel.pipeline.extract", lambda *a, **k: calls.append(a))
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), *FAST)
    assert code == 2
    assert_one_line_error(err, "--force")
    assert calls == []


def test_force_replaces_outputs(tmp_path: Path, torus_off: Path,
                                capfd: pytest.CaptureFixture[str]) -> None:
    """With --force every old output is replaced by a new, valid one."""
    out = tmp_path / "out"
    out.mkdir()
    for name in OUTPUT_FILES:
        (out / name).write_bytes(b"old content")
    (out / "notes.txt").write_text("not an output")
    code, stdout, _ = run(capfd, "extract", str(torus_off), "-o", str(out), "--force", *FAST)
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUT_FILES, "notes.txt"])
    assert (out / "notes.txt").read_text() == "not an output"
    for name in OUTPUT_FILES:
        assert (out / name).read_bytes() != b"old content"
    summary = json.loads((out / "summary.json").read_text())
    _, el = read_ply(out / "surface.ply")
    assert len(el["vertex"]) == summary["mesh"]["vertices"] == 40 * 16
    assert "outputs written to" in stdout


@pytest.mark.parametrize("force", [False, True])
def test_output_that_is_the_input_refused(tmp_path: Path, force: bool,
                                          capfd: pytest.CaptureFixture[str]) -> None:
    """``-o`` where surface.ply is the input mesh is refused, even with --force."""
    out = tmp_path / "out"
    out.mkdir()
    mesh = write_off(tmp_path / "m.off", *torus(n_major=40, n_minor=16))
    voroskel.mesh.write_ply(out / "surface.ply", *voroskel.mesh.read_mesh_arrays(mesh))
    before = snapshot(out)
    args = ["extract", str(out / "surface.ply"), "-o", str(out), *FAST]
    code, _, err = run(capfd, *([*args, "--force"] if force else args))
    assert code == 2
    assert_one_line_error(err, "input")
    assert snapshot(out) == before


def test_output_that_is_the_input_by_another_name(tmp_path: Path,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    """The same file reached through a symbolic link is still the input."""
    out = tmp_path / "out"
    out.mkdir()
    mesh = tmp_path / "mesh.ply"
    V, F = icosphere(2)
    voroskel.mesh.write_ply(mesh, V, F)
    (out / "surface.ply").symlink_to(mesh)
    code, _, err = run(capfd, "extract", str(mesh), "-o", str(out), "--force", *FAST)
    assert code == 2
    assert_one_line_error(err, "input")
    assert voroskel.mesh.read_mesh_arrays(mesh)[1].shape == F.shape


def test_output_folder_is_a_file(tmp_path: Path, torus_off: Path,
                                 capfd: pytest.CaptureFixture[str]) -> None:
    """An output 'folder' that is a file is refused."""
    target = tmp_path / "file"
    target.write_text("x")
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(target), *FAST)
    assert code == 2
    assert_one_line_error(err, "not a folder")


# --------------------------------------------------------------------------------------
# input errors


def _missing(tmp: Path) -> Path:
    return tmp / "missing.off"


def _empty(tmp: Path) -> Path:
    p = tmp / "empty.off"
    p.touch()
    return p


def _txt(tmp: Path) -> Path:
    return write_off(tmp / "mesh.txt", *icosphere(1))


def _coplanar(tmp: Path) -> Path:
    return write_off(tmp / "flat.off", *flat_grid())


def _garbage_ply(tmp: Path) -> Path:
    p = tmp / "garbage.ply"
    p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n"
                  b"property float x\nend_header\n\x00\x01")
    return p


def _truncated_stl(tmp: Path) -> Path:
    p = tmp / "cut.stl"
    p.write_bytes(b"\0" * 80 + (1000).to_bytes(4, "little") + b"\0" * 100)
    return p


INPUT_ERRORS: dict[str, tuple[Callable[[Path], Path], str]] = {
    "missing": (_missing, "no such file"),
    "empty": (_empty, "empty"),
    "txt": (_txt, "unsupported format"),
    "coplanar": (_coplanar, "coplanar"),
    "garbage-ply": (_garbage_ply, "cannot be read"),
    "truncated-stl": (_truncated_stl, "cannot be read"),
}


@pytest.mark.parametrize("case", sorted(INPUT_ERRORS))
def test_input_error_one_line_exit_2(tmp_path: Path, case: str,
                                     capfd: pytest.CaptureFixture[str]) -> None:
    """Bad input: exit 2, one 'voroskel: error:' line naming the problem, no output."""
    make, words = INPUT_ERRORS[case]
    mesh = make(tmp_path)
    out = tmp_path / "out"
    code, stdout, err = run(capfd, "extract", str(mesh), "-o", str(out), *FAST)
    assert code == 2
    assert_one_line_error(err, words)
    assert stdout == ""
    assert not out.exists() or list(out.iterdir()) == []


@pytest.mark.parametrize("case", ["missing", "coplanar"])
def test_input_error_with_progress_display(tmp_path: Path, case: str,
                                           capfd: pytest.CaptureFixture[str]) -> None:
    """Without -q the progress lines come first; the error is still one final line."""
    make, words = INPUT_ERRORS[case]
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(make(tmp_path)), "-o", str(out),
                       "--subdivide", "0")
    assert code == 2
    lines = err.splitlines()
    assert [ln for ln in lines if ln.startswith("voroskel: error:")] == [lines[-1]]
    assert words in lines[-1]
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize(("option", "value", "field"), [
    ("--smooth-step", "5", "smooth_step"),
    ("--smooth-step", "0", "smooth_step"),
    ("--subdivide", "9", "subdivide"),
    ("--min-vertices", "-1", "min_vertices"),
    ("--inner-distance-percentile", "101", "inner_distance_percentile"),
])
def test_parameter_error_exit_2(tmp_path: Path, torus_off: Path, option: str, value: str,
                                field: str, capfd: pytest.CaptureFixture[str]) -> None:
    """A parameter out of range is an input error: exit 2, one line naming it."""
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), "-q", option, value)
    assert code == 2
    assert_one_line_error(err, field)
    assert not out.exists()


def test_inconsistent_percentiles_exit_2(tmp_path: Path, torus_off: Path,
                                         capfd: pytest.CaptureFixture[str]) -> None:
    """weak below strong is refused before anything runs."""
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(tmp_path / "o"), "-q",
                       "--strong-percentile", "4", "--weak-percentile", "2")
    assert code == 2
    assert_one_line_error(err, "weak_percentile")


@pytest.mark.parametrize("argv", [
    ["extract", "m.off", "-o", "o", "--smooth-step", "abc"],
    ["extract", "m.off"],  # -o is required
    ["extract", "m.off", "-o", "o", "--backend", "nope"],
    ["frobnicate"],
    [],
])
def test_usage_errors_exit_2(argv: list[str], capfd: pytest.CaptureFixture[str]) -> None:
    """Malformed command lines are argparse usage errors with status 2."""
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    assert "usage:" in capfd.readouterr().err


# --------------------------------------------------------------------------------------
# help and version


@pytest.mark.parametrize("command", ["extract", "demo"])
def test_help_lists_every_parameter(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """``--help`` has an option per parameter, robust ones included, with its help text,
    its default and the reason for it."""
    with pytest.raises(SystemExit) as info:
        cli.main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    squeezed = "".join(out.split())
    assert len(LEAVES) >= 80
    for name, f in LEAVES.items():
        option = "--" + name.replace("_", "-")
        assert option in out, option
        assert "".join(f.metadata["help"].split()) in squeezed, name
        assert "".join(f.metadata["why"].split()) in squeezed, name
        if f.metadata["section"] not in ("", "input"):
            assert f"[sec.{''.join(f.metadata['section'].split())}]" in squeezed, name
        if isinstance(f.default, bool):
            assert "--no-" + name.replace("_", "-") in out
        elif f.default is None:
            assert "(default:auto;" in squeezed
        else:
            shown = f"{f.default:g}" if isinstance(f.default, float) else str(f.default)
            assert f"{option}" in out and f"(default:{shown};" in squeezed, name
        for choice in f.metadata.get("choices") or ():
            assert choice in out
    for group in ("robust method, noise level", "robust method, sharp creases",
                  "robust method, smooth crests"):
        assert group in out


def test_help_options_set_the_parameters(tmp_path: Path, torus_off: Path) -> None:
    """Each non-default value given on the command line reaches summary.json params."""
    out = tmp_path / "out"
    argv = ["extract", str(torus_off), "-o", str(out), *FAST,
            "--smooth-iterations", "3", "--smooth-step", "0.25", "--smooth-weights",
            "cotangent", "--strong-percentile", "2", "--weak-percentile", "4",
            "--no-distance-filter", "--outer-distance-percentile", "30"]
    assert cli.main(argv) == 0
    p = json.loads((out / "summary.json").read_text())["params"]
    assert (p["smooth_iterations"], p["smooth_step"], p["smooth_weights"]) == (3, 0.25,
                                                                               "cotangent")
    assert (p["strong_percentile"], p["weak_percentile"]) == (2.0, 4.0)
    assert p["distance_filter"] is False and p["outer_distance_percentile"] == 30.0
    assert p["inner_distance_percentile"] == Params().inner_distance_percentile


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    """``--version`` prints the package version."""
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"voroskel {voroskel.__version__}"


# --------------------------------------------------------------------------------------
# interruptions and internal errors


def test_interrupt_during_extract(tmp_path: Path, torus_off: Path,
                                  monkeypatch: pytest.MonkeyPatch,
                                  capfd: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C while computing: status 130, a one-line notice, no output folder."""
    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("voroskel.pipeline.extract", interrupted)
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), *FAST)
    assert code == 130
    assert err.strip().startswith("voroskel: interrupted")
    assert not out.exists()


def test_interrupt_while_writing_leaves_no_partial_output(
    tmp_path: Path, torus_off: Path, monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    """Ctrl-C after some files are written: none of them is left (as the notice says)."""
    import voroskel.output

    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(voroskel.output, "write_polylines_obj", interrupted)
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), *FAST)
    assert code == 130
    assert "no partial output" in err
    assert not out.exists() or list(out.iterdir()) == []


def test_interrupt_while_forcing_keeps_old_outputs(
    tmp_path: Path, torus_off: Path, monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    """An interrupted --force run leaves the previous outputs complete and unchanged."""
    import voroskel.output

    out = tmp_path / "out"
    assert cli.main(["extract", str(torus_off), "-o", str(out), *FAST]) == 0
    before = snapshot(out)

    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(voroskel.output, "write_json", interrupted)
    code, _, _ = run(capfd, "extract", str(torus_off), "-o", str(out), "--force", *FAST)
    assert code == 130
    assert snapshot(out) == before


def test_internal_error_one_line_exit_1(tmp_path: Path, torus_off: Path,
                                        monkeypatch: pytest.MonkeyPatch,
                                        capfd: pytest.CaptureFixture[str]) -> None:
    """A bug of ours: exit 1 with one line; --debug shows the exception instead."""
    def broken(*args: Any, **kwargs: Any) -> None:
        raise ZeroDivisionError("boom")

    monkeypatch.setattr("voroskel.pipeline.extract", broken)
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), *FAST)
    assert code == 1
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("voroskel: internal error: ")
    assert "ZeroDivisionError: boom" in lines[0] and "--debug" in lines[0]
    with pytest.raises(ZeroDivisionError):
        cli.main(["extract", str(torus_off), "-o", str(out), "--debug", *FAST])


@pytest.mark.skipif(not delaunay_worker.available(), reason="the worker needs Linux")
def test_a_delaunay_killed_for_memory_is_said_in_one_line(
        tmp_path: Path, torus_off: Path, monkeypatch: pytest.MonkeyPatch,
        capfd: pytest.CaptureFixture[str]) -> None:
    """The robust method's Delaunay worker killed as the out-of-memory killer does."""
    import signal

    start = delaunay_worker.start

    def killed(backend: str) -> delaunay_worker.Job:
        job = start(backend)
        os.kill(job.pid, signal.SIGKILL)
        return job

    monkeypatch.setattr(delaunay_worker, "start", killed)
    out = tmp_path / "out"
    code, _, err = run(capfd, "extract", str(torus_off), "-o", str(out), "--method",
                       "robust", *FAST)
    assert code == 1
    assert err.strip().splitlines() == [
        "voroskel: error: out of memory (try fewer --min-vertices or --subdivide 0)"]
    assert not out.exists() or list(out.iterdir()) == []


# --------------------------------------------------------------------------------------
# other runs


def test_demo_default_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without -o the demo writes to ./voroskel-demo."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["demo", *FAST]) == 0
    assert sorted(p.name for p in (tmp_path / "voroskel-demo").iterdir()) == \
        sorted(OUTPUT_FILES)


def test_extract_icosphere_and_stdout(tmp_path: Path, capfd: pytest.CaptureFixture[str]
                                      ) -> None:
    """A sphere runs through; stdout reports its vertex count and lists the files."""
    mesh = write_off(tmp_path / "ico.off", *icosphere(3))
    out = tmp_path / "out"
    code, stdout, err = run(capfd, "extract", str(mesh), "-o", str(out), *FAST)
    assert code == 0
    assert all(ln.startswith("voroskel: warning: ") for ln in err.splitlines())
    assert stdout.startswith("642 vertices (0 Loop rounds)")
    from voroskel.backends import resolve_backend

    assert f"(robust method, {resolve_backend('auto')})" in stdout.splitlines()[0]
    for name in OUTPUT_FILES:
        assert f"  {name}" in stdout.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["input"] == str(mesh)
    assert summary["mesh"]["vertices"] == 642


def test_console_script_subprocess(tmp_path: Path) -> None:
    """``python -m voroskel.cli extract`` as a separate process, its stderr not a terminal."""
    mesh = write_off(tmp_path / "torus.off", *torus(n_major=40, n_minor=16))
    out = tmp_path / "out"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, "-m", "voroskel.cli", "extract", str(mesh), "-o", str(out),
         "--subdivide", "0", "--min-vertices", "0"],
        capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    # not on a terminal: no progress display, nothing on stderr for a clean mesh
    assert proc.stderr == ""
    assert f"outputs written to {out.resolve()}/:" in proc.stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUT_FILES)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mesh"]["vertices"] == 640


@pytest.mark.parametrize("name", ["surface.ply", "inner_skeleton.ply", "outer_skeleton.ply"])
def test_outputs_open_in_trimesh_and_pyvista(demo_dir: Path, name: str) -> None:
    """The PLY outputs load as triangle meshes in trimesh and pyvista."""
    import pyvista as pv
    import trimesh

    _, el = read_ply(demo_dir / name)
    m = trimesh.load(demo_dir / name, process=False)
    assert isinstance(m, trimesh.Trimesh)
    assert m.faces.shape == (len(el["face"]), 3)
    assert m.vertices.shape == (len(el["vertex"]), 3)
    raw = m.metadata["_ply_raw"]
    assert ("mesh_edge" if name == "surface.ply" else "skeletal_edge") in raw
    p = pv.read(demo_dir / name)
    assert p.n_points == len(el["vertex"]) and p.n_cells == len(el["face"])


@pytest.mark.parametrize("where", ["under a file", "unwritable"])
def test_output_folder_that_cannot_be_made(tmp_path: Path, torus_off: Path, where: str,
                                           capfd: pytest.CaptureFixture[str]) -> None:
    out = torus_off / "sub" if where == "under a file" else Path("/proc/voroskel-test/out")
    before = sorted(tmp_path.rglob("*"))
    assert cli.main(["extract", str(torus_off), "-o", str(out), *FAST]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("voroskel: error: ")
    assert "cannot be created" in err[0] and "Traceback" not in err[0]
    assert sorted(tmp_path.rglob("*")) == before  # nothing written


@pytest.mark.parametrize("kind", ["ridges", "ravines"])
def test_feature_lines_load_as_lines_in_trimesh_and_pyvista(demo_dir: Path,
                                                           summary: dict[str, Any],
                                                           kind: str) -> None:
    """ridges.ply is lines for trimesh, ridges.obj lines for pyvista; both the same edges."""
    import pyvista as pv
    import trimesh

    n_edges = summary["features"][f"{kind[:-1]}_edges"]
    assert n_edges > 0
    path = trimesh.load(demo_dir / f"{kind}.ply")
    assert isinstance(path, trimesh.path.Path3D)
    segs = sum(len(e.points) - 1 for e in path.entities)
    assert segs == n_edges
    poly = pv.read(demo_dir / f"{kind}.obj")
    assert poly.n_lines == summary["features"][f"{kind[:-1]}_polylines"]
    assert poly.lines.size - poly.n_lines == n_edges + poly.n_lines  # points per line
    # the same vertices in both files
    np.testing.assert_allclose(np.unique(path.vertices, axis=0),
                               np.unique(np.asarray(poly.points, dtype=float), axis=0),
                               atol=1e-6)


def test_what_each_reader_keeps_is_what_the_readme_says(demo_dir: Path) -> None:
    """pyvista keeps positions, triangles and normals of surface.ply; trimesh keeps every
    property in metadata['_ply_raw']; the README's outputs section says exactly this."""
    import pyvista as pv
    import trimesh

    p = pv.read(demo_dir / "surface.ply")
    assert "Normals" in p.point_data and "radius_inner" not in p.point_data
    raw = trimesh.load(demo_dir / "surface.ply", process=False).metadata["_ply_raw"]
    assert "radius_inner" in raw["vertex"]["data"].dtype.names
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert "pyvista.read" in readme and "_ply_raw" in readme


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_display_on_a_terminal_shows_both_skeletons() -> None:
    from voroskel.cli import progress as display

    assert display.stages(io.StringIO()) is None  # not a terminal: quiet
    assert display.stages(_Terminal(), quiet=True) is None
    term = _Terminal()
    prog = display.stages(term)
    voroskel.extract(torus(n_major=40, n_minor=16), voroskel.Params(subdivide=0),
                     progress=prog)
    prog.close()
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", term.getvalue()).replace("\r", "\n")
    for stage in ("load", "delaunay", "poles", "smoothing", "features"):
        assert re.search(rf"^  {stage}\s+\d+\.\d\d s", text, re.M), stage
    assert "(inner" in text and "(outer" in text  # the two threads each say their side


def test_batch_bar_counts_files() -> None:
    from voroskel.cli import progress as display

    term = _Terminal()
    bar = display.batch(term, 0)
    for k in range(1, 4):
        bar(k, 3, k // 3, 1.0 * k, {"file": f"m{k}.off", "status": "ok"})
    bar.close()
    text = term.getvalue()
    assert "3/3" in text and "m3.off: ok" in text and "1 failed" in text


def test_quiet_prints_errors_only(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    # a mesh that needs a repair (so there is a warning to hold back) and a sparse one
    V, F = icosphere(2)
    F = F.copy()
    F[:7] = F[:7, ::-1]  # seven triangles against their neighbours: flipped back
    mesh = write_off(tmp_path / "flipped.off", V, F)
    code, stdout, err = run(capfd, "extract", str(mesh), "-o", str(tmp_path / "a"),
                            "--subdivide", "0")
    assert code == 0 and "flipped 7 triangles" in err and "vertices" in stdout
    code, stdout, err = run(capfd, "extract", str(mesh), "-o", str(tmp_path / "b"),
                            "--subdivide", "0", "-q")
    assert (code, stdout, err) == (0, "", "")
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert any("flipped 7 triangles" in w for w in summary["warnings"])
    # an error still says itself
    code, stdout, err = run(capfd, "extract", str(tmp_path / "missing.off"), "-o",
                            str(tmp_path / "c"), "-q")
    assert code == 2 and stdout == "" and err.startswith("voroskel: error: ")
    assert len(err.strip().splitlines()) == 1


def test_counts_in_messages_take_their_number(tmp_path: Path,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    from voroskel.errors import counted
    from voroskel.result import feature_counts

    assert counted(1, "edge") == "1 edge" and counted(0, "edge") == "0 edges"
    assert counted(1234, "vertex", "vertices") == "1,234 vertices"
    f = {"ridge_edges": 1, "ridge_polylines": 1, "ravine_edges": 12, "ravine_polylines": 3}
    assert feature_counts(f) == "1 ridge edge in 1 polyline, 12 ravine edges in 3 polylines"
    # a coarse mesh subdivided once: "1 Loop round", not "1 Loop rounds"
    mesh = write_off(tmp_path / "ico.off", *icosphere(2))
    code, stdout, _ = run(capfd, "extract", str(mesh), "-o", str(tmp_path / "o"),
                          "--subdivide", "1")
    assert code == 0
    assert stdout.startswith("642 vertices (1 Loop round), "), stdout


def test_an_output_folder_holding_meshes_is_said(tmp_path: Path,
                                                 capfd: pytest.CaptureFixture[str]) -> None:
    scans = tmp_path / "scans"
    scans.mkdir()
    eight = write_off(scans / "eight.off", *icosphere(2))
    write_off(scans / "other.off", *icosphere(1))
    code, _, err = run(capfd, "extract", str(eight), "-o", str(scans), *FAST)
    assert code == 0
    warned = [ln for ln in err.splitlines() if "mesh file" in ln]
    assert len(warned) == 1 and "holds 2 mesh files (eight.off, other.off)" in warned[0]
    # a folder of outputs only says nothing; -q says nothing at all
    code, _, err = run(capfd, "extract", str(eight), "-o", str(tmp_path / "o"), *FAST)
    assert code == 0 and "mesh file" not in err
    code, _, err = run(capfd, "extract", str(eight), "-o", str(scans), *FAST, "-q", "-f")
    assert code == 0 and err == ""


def test_help_and_docstrings_say_the_default_is_robust(capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    with pytest.raises(SystemExit):
        cli.main(["extract", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    # the pipeline's own group no longer presents itself as the paper's method
    assert "paper's method and the skeleton" not in text
    assert "defaults from the paper" not in text
    assert "--method {robust,paper}" in text and "(default: robust;" in text
    import voroskel

    first = voroskel.extract.__doc__.strip().splitlines()[0]
    assert "paper" not in first.lower()
    assert "robust" in voroskel.extract.__doc__ and "the default" in voroskel.extract.__doc__
