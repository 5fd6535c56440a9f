"""``--vtp``: the result as VTK XML PolyData, read back with VTK's reader (ParaView's) and
``pyvista.read``, compared with the result's own arrays (issue 22)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import igl
import numpy as np
import pytest

import voroskel
from voroskel.cli import batch, main
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop
from voroskel.output import OUTPUT_FILES, VTP_FILES, read_outputs, write_outputs

pv = pytest.importorskip("pyvista")
vtk = pytest.importorskip("vtk")

FAST = ("--subdivide", "0", "--min-vertices", "0")


def read(path: Path) -> Any:
    """The file through VTK's XML reader, failing on any error or warning it reports,
    then as pyvista reads it."""
    reader = vtk.vtkXMLPolyDataReader()
    events: list[str] = []
    for event in ("ErrorEvent", "WarningEvent"):
        reader.AddObserver(event, lambda _o, e: events.append(e))
    reader.SetFileName(str(path))
    reader.Update()
    assert events == [] and reader.GetErrorCode() == 0, f"{path.name}: {events}"
    return pv.read(path)


def cells(flat: np.ndarray) -> list[np.ndarray]:
    """VTK's ``[n, i1, ..., in, n, ...]`` cell list as index arrays."""
    out, i = [], 0
    while i < len(flat):
        out.append(np.asarray(flat[i + 1 : i + 1 + flat[i]]))
        i += 1 + flat[i]
    return out


@pytest.fixture(scope="module")
def block(tmp_path_factory: pytest.TempPathFactory) -> tuple[voroskel.Result, Path]:
    """The stepped block (ridges and ravines, robust method) written with ``vtp``."""
    V, F, _ = shapes.stepped_block(h=0.1)
    r = voroskel.extract((V, F), voroskel.Params(subdivide=0))
    out = tmp_path_factory.mktemp("vtp") / "out"
    write_outputs(r, out, vtp=True)
    return r, out


@pytest.fixture(scope="module")
def block_off(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A coarse stepped block as a mesh file, for the command line."""
    V, F, _ = shapes.stepped_block(h=0.3)
    path = tmp_path_factory.mktemp("mesh") / "block.off"
    igl.write_triangle_mesh(str(path), V, F)
    return path


def test_surface_vtp(block: tuple[voroskel.Result, Path]) -> None:
    """Triangles only, with the normals, both radii (NaN kept) and the feature strength."""
    r, out = block
    m = read(out / "surface.vtp")
    assert (m.n_points, m.n_faces, m.n_lines) == (len(r.vertices), len(r.faces), 0)
    np.testing.assert_allclose(m.points, r.vertices, rtol=0, atol=0)
    np.testing.assert_array_equal(m.regular_faces, r.faces)
    np.testing.assert_array_equal(m.point_data["Normals"], r.array(prop.V_NORMAL))
    assert m.point_data.active_normals_name == "Normals"
    for name in ("radius_inner", "radius_outer", "feature_strength"):
        np.testing.assert_array_equal(m.point_data[name], r.array(f"v:{name}"))  # NaN = NaN
    outer = m.point_data["radius_outer"]
    # undefined outer poles are NaN, as in the result, never surface.ply's -1
    assert np.isnan(outer).sum() == np.isnan(r.array(prop.V_RADIUS_OUTER)).sum() > 100
    assert not (outer == -1).any()
    assert set(m.cell_data) == set()


def test_polylines_vtp(block: tuple[voroskel.Result, Path]) -> None:
    """One polyline cell per ridge / ravine over the vertices they use, each once."""
    r, out = block
    for code, kind in enumerate(("ridges", "ravines"), start=1):
        lines = getattr(r, kind)
        assert len(lines) > 1
        m = read(out / f"{kind}.vtp")
        sv = m.point_data["surface_vertex"]
        used = np.unique(np.concatenate(lines))
        assert m.n_points == len(used) < sum(map(len, lines))  # junctions shared
        assert (m.n_lines, m.n_faces) == (len(lines), 0)
        got = [sv[c] for c in cells(m.lines)]
        assert len(got) == len(lines)
        for a, b in zip(got, lines, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(m.points, r.vertices[sv])
        np.testing.assert_array_equal(m.cell_data["polyline_id"], np.arange(len(lines)))
        np.testing.assert_array_equal(m.cell_data["kind"], np.full(len(lines), code))


@pytest.mark.parametrize("side", ["inner", "outer"])
def test_skeleton_vtp(block: tuple[voroskel.Result, Path], side: str) -> None:
    """The defined poles, valid triangles and kept sharp edges of one skeleton."""
    r, out = block
    sk = r.skeleton(side)
    valid = sk.array(prop.V_VALID)
    kept = sk.array(prop.E_KEPT)
    m = read(out / f"{side}_skeleton.vtp")
    sv = m.point_data["surface_vertex"]
    np.testing.assert_array_equal(sv, np.flatnonzero(valid))
    np.testing.assert_array_equal(m.points, sk.points[valid])
    np.testing.assert_array_equal(m.point_data["distance"], sk.array(prop.V_DISTANCE)[valid])
    assert m.n_faces == sk.array(prop.F_VALID).sum() > 0
    assert m.n_lines == kept.sum() > 0
    np.testing.assert_array_equal(sv[m.regular_faces], r.faces[sk.array(prop.F_VALID)])
    np.testing.assert_array_equal(sv[np.stack(cells(m.lines))], r.edges[kept])
    # cell data runs over the lines first, then the triangles
    np.testing.assert_array_equal(
        m.cell_data["kept_edge"], np.r_[np.ones(kept.sum()), np.zeros(m.n_faces)])


def test_empty_files_and_paper_method(tmp_path: Path) -> None:
    """No ridge, no outer pole: files of no cells that still read; the paper's method
    has no feature strength to write."""
    r = voroskel.extract(shapes.icosphere(2), preset="paper", subdivide=0)
    assert len(r.ridges) == 0 and not r.skeleton("outer").array(prop.V_VALID).any()
    write_outputs(r, tmp_path, vtp=True)
    for name in ("ridges.vtp", "ravines.vtp", "outer_skeleton.vtp"):
        m = read(tmp_path / name)
        assert (m.n_points, m.n_cells) == (0, 0)
    surface = read(tmp_path / "surface.vtp")
    assert surface.n_faces == 320
    assert "feature_strength" not in surface.point_data
    assert "radius_inner" in surface.point_data


def test_write_outputs_lists_vtp_and_reads_back(block: tuple[voroskel.Result, Path]) -> None:
    """summary.json lists the VTP files with the others; the folder still reads back."""
    r, out = block
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(Path(p).name for p in summary["outputs"].values()) == \
        sorted([*OUTPUT_FILES, *VTP_FILES])
    assert summary["outputs"]["surface_vtp"] == str(out / "surface.vtp")
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUT_FILES, *VTP_FILES])
    assert len(read_outputs(out).ridges) == len(r.ridges)


# the command line


def test_extract_vtp(tmp_path: Path, block_off: Path, capfd: pytest.CaptureFixture[str]
                     ) -> None:
    """``extract --vtp`` writes, lists and prints the VTP files beside the others."""
    out = tmp_path / "out"
    assert main(["extract", str(block_off), "-o", str(out), "--vtp", *FAST]) == 0
    stdout = capfd.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUT_FILES, *VTP_FILES])
    summary = json.loads((out / "summary.json").read_text())
    assert {Path(p).name for p in summary["outputs"].values()} >= set(VTP_FILES)
    for name in VTP_FILES:
        assert f"  {name}" in stdout.splitlines()
    m = read(out / "surface.vtp")
    assert m.n_points == summary["mesh"]["vertices"]


def test_extract_without_vtp_writes_none(tmp_path: Path, block_off: Path) -> None:
    """Without --vtp the folder holds the usual files only; a forced run without it
    removes the VTP files of the result it replaces."""
    out = tmp_path / "out"
    assert main(["extract", str(block_off), "-o", str(out), "-q", *FAST]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUT_FILES)
    assert main(["extract", str(block_off), "-o", str(out), "-q", "--vtp", "--force",
                 *FAST]) == 0
    assert all((out / n).exists() for n in VTP_FILES)
    assert main(["extract", str(block_off), "-o", str(out), "-q", "--force", *FAST]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUT_FILES)


@pytest.mark.parametrize("vtp", [True, False])
def test_existing_vtp_refused_without_force(tmp_path: Path, block_off: Path, vtp: bool,
                                            capfd: pytest.CaptureFixture[str]) -> None:
    """A folder holding a VTP output is refused like one holding surface.ply, in one line,
    before anything is written; --force replaces it."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "ridges.vtp").write_bytes(b"old")
    args = ["extract", str(block_off), "-o", str(out), *(["--vtp"] if vtp else []), *FAST]
    assert main(args) == 2
    err = capfd.readouterr().err
    assert len(err.splitlines()) == 1 and "ridges.vtp" in err and "--force" in err
    assert [p.name for p in out.iterdir()] == ["ridges.vtp"]
    assert (out / "ridges.vtp").read_bytes() == b"old"
    assert main([*args, "--force", "-q"]) == 0
    assert (out / "ridges.vtp").exists() == vtp
    if vtp:
        assert read(out / "ridges.vtp").n_lines > 0


# batch


def test_batch_vtp(tmp_path: Path, block_off: Path, capfd: pytest.CaptureFixture[str]
                   ) -> None:
    """``batch --vtp`` passes it to each mesh; the result is finished for a rerun with
    or without --vtp, and a result without the VTP files is refused for --vtp."""
    folder = tmp_path / "meshes"
    folder.mkdir()
    mesh = folder / block_off.name
    mesh.write_bytes(block_off.read_bytes())
    out = tmp_path / "out"
    args = ["batch", str(folder), "-o", str(out), "-j", "1", "-q", *FAST]
    assert main([*args, "--vtp"]) == 0
    res = out / "block"
    assert sorted(p.name for p in res.iterdir()) == sorted([*OUTPUT_FILES, *VTP_FILES])
    summary = json.loads((res / "summary.json").read_text())
    assert {Path(p).name for p in summary["outputs"].values()} >= set(VTP_FILES)
    assert read(res / "inner_skeleton.vtp").n_points > 0
    for extra in (["--vtp"], []):  # finished either way: nothing recomputed
        assert main([*args, *extra]) == 0
        rows = batch.read_summary(out / batch.SUMMARY_NAME)
        assert [r["status"] for r in rows] == ["skipped"]
    # the same mesh written without VTP files: not finished for --vtp, refused at once
    plain = tmp_path / "plain"
    params = voroskel.Params(subdivide=0, min_vertices=0)
    write_outputs(voroskel.extract(str(mesh), params), plain)
    assert batch.result_state(plain, mesh, params)[0] == batch.FINISHED
    state, reason, _ = batch.result_state(plain, mesh, params, vtp=True)
    assert state == batch.OTHER and "--vtp" in reason
    capfd.readouterr()


def test_unfinished_vtp_files_removed(tmp_path: Path) -> None:
    """VTP files moved into place by a run stopped before summary.json are removed like
    the others."""
    (tmp_path / "surface.ply").write_bytes(b"partial")
    (tmp_path / "ridges.vtp").write_bytes(b"partial")
    (tmp_path / "notes.vtp").write_bytes(b"not ours")
    batch._remove_unfinished(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.vtp"]


def test_writer_refuses_bad_cells_and_arrays(tmp_path: Path) -> None:
    """An index outside the points, offsets that do not end the connectivity, an array
    of the wrong length: one-line InputErrors, and no file left."""
    from voroskel.errors import InputError
    from voroskel.mesh.vtk_xml import triangle_cells, write_vtp

    P = np.zeros((3, 3))
    path = tmp_path / "x.vtp"
    bad = [dict(polys=triangle_cells(np.array([[0, 1, 3]]))),
           dict(lines=(np.array([0, 1, 2]), np.array([2]))),
           dict(point_data={"r": np.zeros(2)}),
           dict(polys=triangle_cells(np.array([[0, 1, 2]])), cell_data={"k": np.zeros(2)}),
           dict(point_data={"r": np.zeros(3)}, normals="Normals")]
    for kw in bad:
        with pytest.raises(InputError) as exc:
            write_vtp(path, P, **kw)
        assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="non-finite"):
        write_vtp(path, np.full((1, 3), np.nan))
    assert list(tmp_path.iterdir()) == []


def test_failed_vtp_leaves_no_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A VTP file that cannot be written (a full disk) fails the whole result: nothing
    is moved into place, no staging folder is left."""
    from voroskel import output
    from voroskel.errors import OutputError

    real = output.write_vtp

    def full_disk(path: Path, *a: Any, **k: Any) -> None:
        if Path(path).name == "ravines.vtp":
            raise OSError(28, "No space left on device")
        real(path, *a, **k)

    monkeypatch.setattr(output, "write_vtp", full_disk)
    r = voroskel.extract(shapes.icosphere(2), subdivide=0)
    with pytest.raises(OutputError, match="No space left"):
        write_outputs(r, tmp_path / "out", vtp=True)
    assert list((tmp_path / "out").iterdir()) == []


def test_demo_vtp(tmp_path: Path) -> None:
    """``demo --vtp`` writes them too."""
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out), "--vtp", "-q", *FAST]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUT_FILES, *VTP_FILES])
    assert read(out / "ridges.vtp").n_lines > 0
