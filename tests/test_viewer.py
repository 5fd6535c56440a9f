"""The viewer's data and off-screen rendering (the window itself needs a display)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel import properties as prop
from voroskel import shapes
from voroskel.cli import main
from voroskel.viewer import feature_edges, from_outdir, from_result

pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    r = voroskel.extract(shapes.demo_shape(4))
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
