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
