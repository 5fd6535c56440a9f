"""``voroskel batch`` and ``voroskel view`` on point clouds, beside meshes.

The cloud is a sampled box (voroskel.datasets.point_shapes), small enough to be fast; its
counts in the batch summary are checked against the files its folder holds.
"""

from __future__ import annotations

import sys
from pathlib import Path

import igl
import numpy as np
import pytest

from voroskel.cli import batch, main
from voroskel.datasets.point_shapes import box_points
from voroskel.datasets.shapes import icosphere
from voroskel.mesh.read import read_ply_elements
from voroskel.mesh.write import read_polylines_obj, write_ply

N_POINTS = 3000
FAST = ["-j", "2", "--subdivide", "0"]
#: The inputs and what batch makes of them.
INPUTS = {"box.xyz": ("ok", batch.CLOUD), "sub/boxply.ply": ("ok", batch.CLOUD),
          "broken.npy": ("failed", batch.CLOUD), "sphere.obj": ("ok", batch.MESH)}


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A box cloud as .xyz and as a PLY without faces, a cloud with a NaN row, a mesh."""
    d = tmp_path_factory.mktemp("clouds")
    (d / "sub").mkdir()
    P = box_points(N_POINTS, seed=0).points
    np.savetxt(d / "box.xyz", P)
    write_ply(d / "sub" / "boxply.ply", P, None)
    broken = P.copy()
    broken[17] = np.nan
    np.save(d / "broken.npy", broken)
    igl.write_triangle_mesh(str(d / "sphere.obj"), *icosphere(2))
    (d / "notes.txt").write_text("not an input\n")
    return d


def _rows(out: Path) -> dict[str, dict[str, str]]:
    return {r["file"]: r for r in batch.read_summary(out / batch.SUMMARY_NAME)}


def _mtimes(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if p.is_file()}


@pytest.fixture(scope="module")
def first_run(folder: Path, tmp_path_factory: pytest.TempPathFactory
              ) -> tuple[Path, int, dict[str, dict[str, str]]]:
    out = tmp_path_factory.mktemp("batch_out")
    rc = main(["batch", str(folder), "-o", str(out), *FAST])
    return out, rc, _rows(out)


def test_find_meshes_finds_the_cloud_suffixes(tmp_path: Path) -> None:
    for name in ("a.xyz", "b.PTS", "c.npy", "d.off", "e.txt", "f.csv"):
        (tmp_path / name).write_text("")
    assert [p.name for p in batch.find_meshes(tmp_path)] == ["a.xyz", "b.PTS", "c.npy",
                                                             "d.off"]


def test_a_mixed_folder_gives_one_row_per_input(
        folder: Path, first_run: tuple[Path, int, dict[str, dict[str, str]]]) -> None:
    _, rc, rows = first_run
    assert rc == 1  # the broken cloud
    assert sorted(rows) == sorted(INPUTS)
    for name, (status, kind) in INPUTS.items():
        assert (rows[name]["status"], rows[name]["kind"]) == (status, kind), rows[name]
    mesh = rows["sphere.obj"]
    assert int(mesh["vertices"]) == len(icosphere(2)[0]) == 162
    assert all(mesh[k] == "" for k in batch.CLOUD_COLUMNS)  # no cloud counts for a mesh


@pytest.mark.parametrize("name", ["box.xyz", "sub/boxply.ply"])
def test_the_cloud_row_counts_what_its_folder_holds(
        name: str, first_run: tuple[Path, int, dict[str, dict[str, str]]]) -> None:
    out, _, rows = first_run
    row = rows[name]
    sub = out / Path(name).with_suffix("")
    v = read_ply_elements(sub / "points.ply")["vertex"]
    ridge, ravine = np.asarray(v["ridge"]), np.asarray(v["ravine"])
    assert int(row["points"]) == len(ridge) == N_POINTS
    assert int(row["ridge_points"]) == int(ridge.sum())
    assert int(row["ravine_points"]) == int(ravine.sum())
    # measured 253 ridge points in 9 polylines, no ravine: the box's 12 convex edges
    assert 100 < int(row["ridge_points"]) < 400 and int(row["ravine_points"]) <= 15
    for kind in ("ridge", "ravine"):
        _, lines = read_polylines_obj(sub / f"{kind}s.obj")
        assert int(row[f"{kind}_polylines"]) == len(lines)
        edges = read_ply_elements(sub / f"{kind}s.ply").get("edge", {})
        assert int(row[f"{kind}_edges"]) == len(next(iter(edges.values()), []))
    assert 6 <= int(row["ridge_polylines"]) <= 24  # 12 edges, some joined at corners
    assert row["vertices"] == row["subdivision_rounds"] == ""
    assert float(row["seconds"]) > 0
    assert int(row["warnings"]) == 0 and row["first_warning"] == ""  # a clean box
    assert (sub / "inner_poles.ply").exists()
    assert not (sub / "surface.ply").exists()  # no reconstruction unless asked for


def test_the_broken_cloud_fails_in_its_row_only(
        first_run: tuple[Path, int, dict[str, dict[str, str]]]) -> None:
    out, _, rows = first_run
    bad = rows["broken.npy"]
    assert "NaN" in bad["error"] and "\n" not in bad["error"]
    assert bad["points"] == "" and not (out / "broken").exists()


def test_a_rerun_skips_the_finished_clouds_and_resumes_the_rest(
        folder: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(folder), "-o", str(out), *FAST]) == 1
    first = _rows(out)
    box_files = _mtimes(out / "box")
    capfd.readouterr()
    assert main(["batch", str(folder), "-o", str(out), *FAST]) == 1
    assert "4 inputs (1 mesh, 3 point clouds): 0 ok, 3 skipped" in capfd.readouterr().out
    again = _rows(out)
    assert _mtimes(out / "box") == box_files  # nothing recomputed, nothing rewritten
    for name in ("box.xyz", "sub/boxply.ply", "sphere.obj"):
        assert again[name]["status"] == "skipped"
        same = [k for k in batch.COLUMNS if k != "status"]
        assert [again[name][k] for k in same] == [first[name][k] for k in same]
    assert again["broken.npy"]["status"] == "failed"  # tried again, fails again
    # a cloud whose result was lost (or never finished) is the only one computed again
    for p in (out / "box").iterdir():
        p.unlink()
    (out / "box").rmdir()
    assert main(["batch", str(folder), "-o", str(out), *FAST]) == 1
    resumed = _rows(out)
    assert resumed["box.xyz"]["status"] == "ok"
    assert resumed["box.xyz"]["ridge_points"] == first["box.xyz"]["ridge_points"]
    assert resumed["sub/boxply.ply"]["status"] == resumed["sphere.obj"]["status"] == "skipped"


def test_other_cloud_settings_and_unfinished_results_are_refused(
        folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(folder), "-o", str(out), *FAST]) == 1
    files = _mtimes(out / "box")
    # --use-normals is a setting of the cloud: refused, not recomputed; the mesh skips
    assert main(["batch", str(folder), "-o", str(out), *FAST, "--use-normals"]) == 1
    rows = _rows(out)
    assert "without --use-normals" in rows["box.xyz"]["error"]
    assert rows["sphere.obj"]["status"] == "skipped"
    assert _mtimes(out / "box") == files
    # another parameter (subdivide does not count: a cloud is never subdivided)
    assert main(["batch", str(folder), "-o", str(out), "-j", "2", "--subdivide", "1",
                 "--min-vertices", "10"]) == 1
    rows = _rows(out)
    assert "other parameters" in rows["box.xyz"]["error"], rows["box.xyz"]
    assert "min_vertices" in rows["box.xyz"]["error"]
    assert "subdivide" not in rows["box.xyz"]["error"]
    (out / "box" / "points.ply").unlink()
    assert main(["batch", str(folder), "-o", str(out), *FAST]) == 1
    assert "unfinished result (no points.ply)" in _rows(out)["box.xyz"]["error"]
    assert main(["batch", str(folder), "-o", str(out), *FAST, "--force"]) == 1
    assert _rows(out)["box.xyz"]["status"] == "ok"
    assert (out / "box" / "points.ply").exists()


# --- view ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cloud_dir(first_run: tuple[Path, int, dict[str, dict[str, str]]]) -> Path:
    return first_run[0] / "box"


def _image(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def _white(img: np.ndarray) -> int:
    return int((img > 235).all(axis=2).sum())


def _grey(img: np.ndarray) -> int:
    """Pixels of the grey points (lit spheres: a range of greys, about neutral)."""
    neutral = img.max(axis=2) - img.min(axis=2) < 25
    return int((neutral & (img.min(axis=2) > 90) & (img.max(axis=2) < 200)).sum())


def test_a_cloud_folder_screenshot_shows_its_ridge_points_and_lines(
        cloud_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("pyvista")
    from voroskel.cli import viewer

    png = tmp_path / "box.png"
    assert main(["view", str(cloud_dir), "--screenshot", str(png), "--size", "300", "300",
                 "--no-legend"]) == 0
    img = _image(png)
    assert img.shape == (300, 300, 3)
    # the same scene without its labels and lines: the white is all the ridges'
    data = viewer.from_cloud_outdir(cloud_dir)
    assert data.ridge.sum() > 100 and len(data.ridges[1]) >= 6
    bare = viewer.CloudViewData(data.V, np.zeros_like(data.ridge), data.ravine,
                                data.normals, (data.V, []), data.ravines,
                                data.inner_poles, data.outer_poles)
    plain = tmp_path / "bare.png"
    viewer.screenshot(bare, plain, size=(300, 300), legend=False)
    assert _white(_image(plain)) == 0
    assert _white(img) > 1000  # measured 3,400: lines 3 pixels wide along the edges
    assert _grey(img) > 500 and _grey(_image(plain)) > _grey(img)  # the other points grey
    # the pole clouds add their colours
    poles = tmp_path / "poles.png"
    assert main(["view", str(cloud_dir), "--screenshot", str(poles), "--size", "300", "300",
                 "--no-legend", "--poles"]) == 0
    inner = np.array([int(viewer.INNER_COLOR[i:i + 2], 16) for i in (1, 3, 5)])
    near = lambda im: int((np.abs(im - inner).max(axis=2) < 40).sum())  # noqa: E731
    assert near(_image(poles)) > near(img) + 200


def test_a_cloud_file_is_viewed_through_the_cloud_path(
        folder: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pyvista")
    png = tmp_path / "xyz.png"
    assert main(["view", str(folder / "box.xyz"), "--screenshot", str(png), "--size", "200",
                 "200", "--no-legend"]) == 0
    assert _white(_image(png)) > 300
    capfd.readouterr()
    assert main(["view", str(folder / "box.xyz"), "--screenshot", str(tmp_path / "i.png"),
                 "--inner"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--inner" in err[0] and "--poles" in err[0]


def test_options_that_would_recompute_a_cloud_folder_are_refused(
        cloud_dir: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pyvista")
    png = tmp_path / "x.png"
    for extra in (["--strong-percentile", "2"], ["--use-normals"]):
        capfd.readouterr()
        assert main(["view", str(cloud_dir), "--screenshot", str(png), *extra]) == 2
        err = capfd.readouterr().err.strip().splitlines()
        assert len(err) == 1 and extra[0] in err[0] and "result folder" in err[0]
    assert not png.exists()


def test_a_cloud_folder_without_display_is_refused_in_one_line(
        cloud_dir: Path, monkeypatch: pytest.MonkeyPatch,
        capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pyvista")
    from voroskel.cli import viewer

    opened: list[object] = []
    monkeypatch.setattr(viewer, "_interactive", lambda *a, **k: opened.append(a[0]))
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capfd.readouterr()
    assert main(["view", str(cloud_dir)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "--screenshot" in err[0]
    assert opened == []
    monkeypatch.setenv("DISPLAY", ":0")
    assert main(["view", str(cloud_dir)]) == 0
    assert len(opened) == 1 and isinstance(opened[0], viewer.CloudViewData)
    assert len(opened[0].V) == N_POINTS
