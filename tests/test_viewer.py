"""The viewer's data and off-screen rendering (the window itself needs a display)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.cli import main
from voroskel.cli.viewer import feature_edges, from_outdir, from_result, shown_lines
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop

pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    # the paper's method: its lines are the skeletons' sharp edges, which the viewer redraws
    r = voroskel.extract(shapes.demo_shape(4), voroskel.Params(method="paper"))
    out = tmp_path_factory.mktemp("view")
    voroskel.write_outputs(r, out)
    return r, out


def edge_set(e: np.ndarray) -> set[tuple[int, int]]:
    return {tuple(sorted(map(int, x))) for x in e}


@pytest.mark.parametrize("source", ["result", "outdir"])
def test_recomputed_features_match_the_run(run, source: str) -> None:
    r, out = run
    data = from_result(r) if source == "result" else from_outdir(out)
    ev = r.mesh.ev_indices()
    n = len(data.V)
    ridges = feature_edges(data.inner, n, data.strong_percentile, data.weak_percentile)
    ravines = feature_edges(data.outer, n, data.strong_percentile, data.weak_percentile)
    assert edge_set(ridges) == edge_set(ev[r.array(prop.E_RIDGE)])
    assert edge_set(ravines) == edge_set(ev[r.array(prop.E_RAVINE)])


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory: pytest.TempPathFactory):
    r = voroskel.extract(shapes.demo_shape(4), voroskel.Params(method="robust"))
    out = tmp_path_factory.mktemp("view_robust")
    voroskel.write_outputs(r, out)
    return r, out


@pytest.mark.parametrize("source", ["result", "outdir"])
def test_robust_results_show_their_stored_lines(robust_run, source: str) -> None:
    r, out = robust_run
    data = from_result(r) if source == "result" else from_outdir(out)
    assert data.method == "robust"
    ev = r.edges
    ridges, ravines = shown_lines(data, 20.0, 30.0)  # the percentiles do not apply
    assert edge_set(ridges) == edge_set(ev[r.array(prop.E_RIDGE)])
    assert edge_set(ravines) == edge_set(ev[r.array(prop.E_RAVINE)])
    # while the skeletons' sharp edges at the percentiles are another set
    paper = feature_edges(data.inner, len(data.V), data.strong_percentile,
                          data.weak_percentile)
    assert edge_set(paper) != edge_set(ridges)


def test_percentiles_are_refused_for_a_robust_folder(robust_run, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    _, out = robust_run
    png = tmp_path / "x.png"
    assert main(["view", str(out), "--screenshot", str(png), "--strong-percentile",
                 "20"]) == 2
    assert "robust method" in capsys.readouterr().err
    assert not png.exists()


def test_sliders_move_the_thresholds(run) -> None:
    r, _ = run
    data = from_result(r)
    n = len(data.V)
    few = feature_edges(data.inner, n, 0.5, 1.0)
    many = feature_edges(data.inner, n, 5.0, 10.0)
    assert len(few) < len(feature_edges(data.inner, n, 1.0, 3.0)) < len(many)


def test_screenshot_from_outdir_and_mesh(run, tmp_path: Path) -> None:
    from PIL import Image

    _, out = run
    png = tmp_path / "view.png"
    assert main(["view", str(out), "--screenshot", str(png), "--inner"]) == 0
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape[0] >= 500 and img.shape[1] >= 500
    colours = {tuple(c) for c in img.reshape(-1, 3)[::7]}
    assert len(colours) > 200  # shaded, not flat
    dark = (img.sum(axis=2) < 60).mean()
    assert 0.0005 < dark < 0.2  # the black ravine lines are drawn, not the whole image
    mesh = tmp_path / "blob.off"
    V, F = shapes.demo_shape(3)
    mesh.write_text(f"OFF\n{len(V)} {len(F)} 0\n"
                    + "".join(f"{float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in V)
                    + "".join(f"3 {a} {b} {c}\n" for a, b, c in F))
    png2 = tmp_path / "mesh.png"
    assert main(["view", str(mesh), "--screenshot", str(png2), "--subdivide", "0"]) == 0
    assert png2.stat().st_size > 10_000


def test_percentile_options_apply_to_a_result_folder(run, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     capfd: pytest.CaptureFixture[str]) -> None:
    from voroskel.cli import viewer

    _, out = run
    seen = []
    monkeypatch.setattr(viewer, "screenshot", lambda data, path, **kw: seen.append(data) or
                        Path(path))
    png = tmp_path / "v.png"
    assert main(["view", str(out), "--screenshot", str(png), "--strong-percentile", "20",
                 "--weak-percentile", "30"]) == 0
    assert (seen[-1].strong_percentile, seen[-1].weak_percentile) == (20.0, 30.0)
    # and they change what is drawn: more ridges at the looser thresholds
    n = len(seen[-1].V)
    assert len(feature_edges(seen[-1].inner, n, 20, 30)) > len(
        feature_edges(seen[-1].inner, n, 1, 3))
    # options that cannot apply to computed skeletons are refused in one line
    capfd.readouterr()
    assert main(["view", str(out), "--screenshot", str(png), "--smooth-iterations", "3"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--smooth-iterations" in err[0] and "cannot apply" in err[0]


def test_up_axis_and_cameras() -> None:
    from voroskel.cli.viewer import camera_direction, up_axis

    tall_y = np.array([[0, 0, 0], [1, 3, 0.5]], float)
    tall_z = np.array([[0, 0, 0], [1, 0.5, 3]], float)
    assert up_axis(tall_y) == 1 and up_axis(tall_z) == 2 and up_axis(tall_z, "x") == 0
    d, up = camera_direction(tall_y, "front")
    np.testing.assert_allclose(d, [0, 0, 1], atol=1e-12)  # a Y-up model faces +z
    np.testing.assert_allclose(up, [0, 1, 0])
    d, _ = camera_direction(tall_z, "top")
    assert d[2] > 0.99  # from above
    d, _ = camera_direction(tall_y, "iso")
    assert (d > 0).all() and abs(np.linalg.norm(d) - 1) < 1e-12
    d, _ = camera_direction(tall_y, "front", azimuth=90, elevation=0)
    np.testing.assert_allclose(d, [1, 0, 0], atol=1e-12)
    with pytest.raises(voroskel.InputError, match="camera"):
        camera_direction(tall_y, "below")


@pytest.mark.parametrize("camera", ["front", "top", "iso"])
def test_screenshot_frames_the_model_quietly(run, tmp_path: Path, camera: str,
                                             capfd: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    _, out = run
    png = tmp_path / f"{camera}.png"
    capfd.readouterr()
    assert main(["view", str(out), "--screenshot", str(png), "--camera", camera,
                 "--size", "400", "300", "--line-width", "4"]) == 0
    err = capfd.readouterr().err
    assert err == ""  # no VTK warnings on the terminal
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape == (300, 400, 3)
    background = (np.abs(img - img[0, 0]).sum(axis=2) < 10)
    filled = ~background
    rows, cols = np.flatnonzero(filled.any(axis=1)), np.flatnonzero(filled.any(axis=0))
    # the model spans most of the frame in at least one direction, and is centred
    assert max(np.ptp(rows) / 300, np.ptp(cols) / 400) > 0.7
    assert abs(cols.mean() - 200) < 60 and abs(rows.mean() - 150) < 60


# --- issue 24: the curves, on their own surface, coloured by kind or strength ---------


def write_off(path: Path, V: np.ndarray, F: np.ndarray) -> Path:
    path.write_text(f"OFF\n{len(V)} {len(F)} 0\n"
                    + "".join(f"{float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in V)
                    + "".join(f"3 {a} {b} {c}\n" for a, b, c in F))
    return path


@pytest.fixture(scope="module")
def curve_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``voroskel extract`` (robust, the default) on the lens (one ridge circle) and on
    the block (17 ridges and 2 ravines, measured), and the block with --preset paper."""
    from voroskel.datasets import truth

    d = tmp_path_factory.mktemp("curves")
    out = {}
    for name, (V, F, _), extra in (
            ("lens", truth.lens_case(n_rings=12, n_around=48), []),
            ("block", truth.block_case(), []),
            ("block_paper", truth.block_case(), ["--preset", "paper"])):
        mesh = write_off(d / f"{name}.off", V, F)
        assert main(["extract", str(mesh), "-o", str(d / name), "-q", *extra]) == 0
        out[name] = d / name
    return out


def summary_lines(out: Path) -> dict:
    import json

    return json.loads((out / "summary.json").read_text())["features"]["lines"]


def check_against_summary(curves, lines: dict) -> None:
    for kind in ("ridges", "ravines"):
        got, want = getattr(curves, kind), lines[kind]
        assert len(got) == len(want)
        assert [len(x) for x in got] == [w["points"] for w in want]
        assert [x.closed for x in got] == [w["closed"] for w in want]
        np.testing.assert_allclose([x.length for x in got], [w["length"] for w in want],
                                   rtol=1e-6, atol=2e-6)
        want_s = [np.nan if w["strength"] is None else w["strength"] for w in want]
        # strengths are float32 in the PLY, rounded to 4 decimals in the summary
        np.testing.assert_allclose([x.strength for x in got], want_s, rtol=1e-6, atol=1e-4)


@pytest.mark.parametrize("name", ["lens", "block", "block_paper"])
def test_folder_curves_are_the_summarys_lines(curve_dirs: dict[str, Path], name: str
                                              ) -> None:
    from voroskel.cli.viewer import folder_curves

    out = curve_dirs[name]
    lines = summary_lines(out)
    curves = folder_curves(out)
    assert curves.source == "lines"
    check_against_summary(curves, lines)
    # on their own surface: the input (robust) or the processed one (paper)
    assert curves.V is not None and curves.F is not None
    assert (len(curves.V), len(curves.F)) == (lines["surface_vertices"],
                                              lines["surface_faces"])
    if name == "block":
        assert len(curves.ridges) > 1 and len(curves.ravines) > 0
        assert np.isfinite(curves.strengths()).all()
    # each point lies where its face and barycentric coordinates put it
    for x in (*curves.ridges, *curves.ravines):
        assert x.faces is not None
        np.testing.assert_allclose(x.placed(curves.V, curves.F), x.points, atol=1e-9)


def drawn(actor):
    """What an actor's mapper draws (pyvista feeds coloured meshes through a filter)."""
    import pyvista as pv

    alg = actor.mapper.GetInputAlgorithm()
    alg.Update()
    return pv.wrap(alg.GetOutputDataObject(0))


def test_the_viewer_draws_the_curves_on_their_surface(curve_dirs: dict[str, Path]) -> None:
    import pyvista as pv

    from voroskel.cli.viewer import build_scene, drawn_surface

    out = curve_dirs["block"]
    data = from_outdir(out)
    lines = summary_lines(out)
    SV = drawn_surface(data)[0]
    assert len(SV) == lines["surface_vertices"] != len(data.V)  # input, not subdivided
    for mode in ("kind", "strength"):
        pl = pv.Plotter(off_screen=True)
        try:
            actors = build_scene(data, pl, color_lines=mode)
            assert drawn(actors["surface"]).n_points == len(SV)
            for kind in ("ridges", "ravines"):
                mesh = drawn(actors[kind])
                want = lines[kind]
                assert mesh.n_cells == len(want)  # one cell per curve, not per edge
                assert mesh.n_points == sum(w["points"] for w in want)
                np.testing.assert_allclose(mesh.cell_data["strength"],
                                           [w["strength"] for w in want], atol=1e-4,
                                           rtol=1e-6)
            if mode == "strength":
                # two colour maps: one strength gets two colours, one per kind
                lut = [actors[k].mapper.lookup_table for k in ("ridges", "ravines")]
                s = float(np.median(data.curves.strengths()))
                assert np.abs(np.subtract(lut[0].map_value(s), lut[1].map_value(s))
                              ).max() > 0.3
                assert set(pl.scalar_bars.keys()) == {"ridge strength", "ravine strength"}
            else:
                assert not pl.scalar_bars.keys()
        finally:
            pl.close()


def test_view_colours_the_curves_by_kind_or_strength(
        curve_dirs: dict[str, Path], tmp_path: Path,
        capfd: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    out = curve_dirs["lens"]
    shots = {}
    for mode in ("kind", "strength"):
        png = tmp_path / f"{mode}.png"
        assert main(["view", str(out), "--screenshot", str(png), "--size", "300", "300",
                     "--line-width", "4", "--color-lines", mode]) == 0
        assert png.is_file()
        shots[mode] = np.asarray(Image.open(png).convert("RGB")).astype(int)
    kind, strength = shots["kind"], shots["strength"]
    assert kind.shape == strength.shape == (300, 300, 3)
    assert (np.abs(kind - strength).sum(axis=2) > 30).mean() > 0.002
    # kind: the ridge circle white; strength: in the warm map (red to yellow: full red,
    # no blue), which the kind image does not have
    warm = lambda img: int(((img[..., 0] > 230) & (img[..., 2] < 40)  # noqa: E731
                            & (img[..., 1] < 200)).sum())
    assert warm(strength) > 300 and warm(kind) == 0
    white = lambda img: int((img > 235).all(axis=2).sum())  # noqa: E731
    assert white(kind) > white(strength) + 300
    # the default is kind
    png = tmp_path / "default.png"
    assert main(["view", str(out), "--screenshot", str(png), "--size", "300", "300",
                 "--line-width", "4"]) == 0
    default = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert np.array_equal(default, kind)
    capfd.readouterr()
    with pytest.raises(SystemExit):  # argparse: not a choice
        main(["view", str(out), "--screenshot", str(tmp_path / "x.png"),
              "--color-lines", "width"])
    assert "--color-lines" in capfd.readouterr().err


def test_a_folder_without_curve_files_falls_back_to_the_edges(
        curve_dirs: dict[str, Path], tmp_path: Path,
        capfd: pytest.CaptureFixture[str]) -> None:
    import shutil

    from scipy.spatial import cKDTree

    from voroskel.cli.viewer import drawn_surface, folder_curves
    from voroskel.mesh.write import read_polylines_obj

    old = tmp_path / "old"  # as voroskel 0.4 wrote it
    shutil.copytree(curve_dirs["block"], old)
    for name in ("ridge_lines.ply", "ridge_lines.obj", "ravine_lines.ply",
                 "ravine_lines.obj", "lines_surface.ply"):
        (old / name).unlink()
    curves = folder_curves(old)
    assert curves.source == "edges" and curves.V is None
    for kind in ("ridge", "ravine"):
        W, chains = read_polylines_obj(old / f"{kind}s.obj")
        got = getattr(curves, f"{kind}s")
        assert len(got) == len(chains) > 0
        for x, c in zip(got, chains, strict=True):
            np.testing.assert_array_equal(x.points, W[c])
            assert np.isnan(x.strength)
    data = from_outdir(old)
    # edge chains: through vertices of surface.ply, unlike the curves of the same run
    tree = cKDTree(data.V)
    assert max(tree.query(x.points)[0].max() for x in curves.ridges) < 1e-6  # OBJ: 9 digits
    assert max(tree.query(x.points)[0].max()
               for x in folder_curves(curve_dirs["block"]).ridges) > 1e-3
    assert drawn_surface(data)[0] is data.V  # surface.ply's surface
    png = tmp_path / "old.png"
    assert main(["view", str(old), "--screenshot", str(png), "--size", "200", "200"]) == 0
    assert png.is_file()
    capfd.readouterr()
    png = tmp_path / "old_strength.png"
    assert main(["view", str(old), "--screenshot", str(png), "--color-lines",
                 "strength"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ridge_lines.ply" in err[0] and "--color-lines kind" in err[0]
    assert not png.exists()


def test_the_paper_lines_have_no_strength_to_colour(
        curve_dirs: dict[str, Path], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]) -> None:
    from voroskel.cli import viewer

    out = curve_dirs["block_paper"]
    png = tmp_path / "p.png"
    capfd.readouterr()
    assert main(["view", str(out), "--screenshot", str(png), "--color-lines",
                 "strength"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "paper" in err[0] and not png.exists()
    # refused before the pipeline runs on a mesh
    ran = []
    monkeypatch.setattr("voroskel.pipeline.extract", lambda *a, **k: ran.append(a))
    mesh = write_off(tmp_path / "blob.off", *shapes.demo_shape(2))
    assert main(["view", str(mesh), "--preset", "paper", "--screenshot", str(png),
                 "--color-lines", "strength"]) == 2
    assert ran == [] and "paper" in capfd.readouterr().err
    # the paper's curves are drawn at the run's percentiles; others redraw the edges
    seen = []
    monkeypatch.setattr(viewer, "screenshot", lambda data, path, **kw: seen.append(data)
                        or Path(path))
    assert main(["view", str(out), "--screenshot", str(png)]) == 0
    assert seen[-1].curves is not None and seen[-1].curves.source == "lines"
    assert main(["view", str(out), "--screenshot", str(png), "--strong-percentile", "5",
                 "--weak-percentile", "9"]) == 0
    assert seen[-1].curves is None


def test_an_in_memory_result_draws_its_curves(tmp_path: Path) -> None:
    from voroskel.cli.viewer import drawn_surface
    from voroskel.datasets import truth

    V, F, _ = truth.lens_case(n_rings=12, n_around=48)
    r = voroskel.extract((V, F))
    data = from_result(r)
    assert data.curves is not None and data.curves.source == "lines"
    assert len(data.curves.ridges) == len(r.ridge_lines) == 1
    assert data.curves.ridges[0].strength == r.ridge_lines[0].strength > 0
    assert drawn_surface(data)[0] is r.line_vertices  # the input surface (robust)
    # and `voroskel view MESH` colours them by strength
    mesh = write_off(tmp_path / "lens.off", V, F)
    png = tmp_path / "mesh.png"
    assert main(["view", str(mesh), "--screenshot", str(png), "--size", "200", "200",
                 "--color-lines", "strength"]) == 0
    assert png.stat().st_size > 1000


def test_cloud_folders_keep_their_scene_and_colour_by_strength(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    import json
    import shutil

    from PIL import Image

    from voroskel.cli.viewer import CloudViewData, from_cloud_outdir
    from voroskel.datasets.point_shapes import box_points

    cloud = tmp_path / "box.xyz"
    np.savetxt(cloud, box_points(1500, seed=0).points)
    out = tmp_path / "box"
    assert main(["extract", str(cloud), "-o", str(out), "-q"]) == 0
    data = from_cloud_outdir(out)
    assert isinstance(data, CloudViewData) and data.ridge_strength is not None
    lines = json.loads((out / "summary.json").read_text())["lines"]
    np.testing.assert_allclose(data.ridge_strength,
                               [w["strength"] for w in lines["ridges"]], atol=1e-4)
    shots = {}
    for mode in ("kind", "strength"):
        png = tmp_path / f"{mode}.png"
        assert main(["view", str(out), "--screenshot", str(png), "--size", "250", "250",
                     "--color-lines", mode]) == 0
        shots[mode] = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert (np.abs(shots["kind"] - shots["strength"]).sum(axis=2) > 30).mean() > 0.002
    # a cloud folder from before the curve files: drawn as before, no strengths
    old = tmp_path / "old"
    shutil.copytree(out, old)
    for name in ("ridge_lines.ply", "ridge_lines.obj", "ravine_lines.ply",
                 "ravine_lines.obj"):
        (old / name).unlink()
    assert from_cloud_outdir(old).ridge_strength is None
    png = tmp_path / "old.png"
    assert main(["view", str(old), "--screenshot", str(png), "--size", "250", "250"]) == 0
    np.testing.assert_array_equal(np.asarray(Image.open(png).convert("RGB")), shots["kind"])
    capfd.readouterr()
    assert main(["view", str(old), "--screenshot", str(tmp_path / "s.png"),
                 "--color-lines", "strength"]) == 2
    assert "ridge_lines.ply" in capfd.readouterr().err
