"""The point-benchmark gallery (analysis/points_gallery.py) on small synthetic clouds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyvista")

from PIL import Image

from analysis import points_gallery as g
from analysis.points_benchmark import Model
from voroskel.errors import InputError

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "points" / "pced-abc"
SMALL = (160, 140)


def _cube(m: int = 14) -> tuple[np.ndarray, np.ndarray]:
    """An even sampling of the unit cube's surface; truth: the points on its 12 edges."""
    u = np.linspace(0.0, 1.0, m)
    a, b = (x.ravel() for x in np.meshgrid(u, u, indexing="ij"))
    faces = []
    for axis in range(3):
        for side in (0.0, 1.0):
            cols = [a, b]
            cols.insert(axis, np.full_like(a, side))
            faces.append(np.column_stack(cols))
    P = np.unique(np.round(np.vstack(faces), 12), axis=0)
    on_edge = ((P == 0.0) | (P == 1.0)).sum(axis=1) >= 2
    return P, on_edge


def _hue_classes(img: np.ndarray) -> dict[str, int]:
    """Pixels of each outcome's colour in an RGB array, by hue among saturated, lit
    pixels (shading changes the lightness of the spheres, not their hue; the darkest
    shadows share palette entries across hues)."""
    hsv = np.asarray(Image.fromarray(img).convert("HSV"), dtype=float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    colored = (sat > 0.25) & (val > 0.4)
    return {"tp": int(np.count_nonzero(colored & (hue > 200) & (hue < 235))),
            "fp": int(np.count_nonzero(colored & (hue > 22) & (hue < 40))),
            "fn": int(np.count_nonzero(colored & ((hue < 8) | (hue > 350))))}


def _crop(png: Path, box: tuple[int, int, int, int]) -> np.ndarray:
    return np.asarray(Image.open(png).convert("RGB").crop(box))


def test_the_palette_hues_are_the_ones_the_test_reads() -> None:
    # a 1-pixel image of each colour, so a change of palette shows here first
    for color, key in ((g.TP_COLOR, "tp"), (g.FP_COLOR, "fp"), (g.FN_COLOR, "fn")):
        px = np.array(Image.new("RGB", (1, 1), color))
        counts = _hue_classes(px)
        assert counts[key] == 1 and sum(counts.values()) == 1, color
    assert _hue_classes(np.array(Image.new("RGB", (1, 1), g.REST_COLOR))) == {
        "tp": 0, "fp": 0, "fn": 0}


def test_each_panel_shows_its_outcomes_and_no_others(tmp_path: Path) -> None:
    P, t = _cube()
    assert 0.1 < t.mean() < 0.3  # edges are a minority, as on the benchmark
    rows = [g.GalleryRow("cube", "clean", P, t,
                         [("perfect", t.copy()), ("all wrong", ~t),
                          ("nothing", np.zeros_like(t))])]
    png = tmp_path / "g.png"
    layout = g.render_gallery(rows, png, panel=SMALL)
    assert Image.open(png).size == layout.size
    counts = [_hue_classes(_crop(png, box)) for box in layout.boxes[0]]
    truth, perfect, wrong, nothing = counts
    floor = 50  # pixels: a few spheres at this size
    assert truth["tp"] > floor and truth["fp"] == 0 and truth["fn"] == 0
    assert perfect["tp"] > floor and perfect["fp"] == 0 and perfect["fn"] == 0
    assert wrong["fp"] > floor and wrong["fn"] > floor and wrong["tp"] == 0
    assert nothing["fn"] > floor and nothing["tp"] == 0 and nothing["fp"] == 0
    # the same camera: the perfect panel shows the truth's sharp points where the
    # truth panel does
    a, b = (_crop(png, layout.boxes[0][k]) for k in (0, 1))
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2
    assert layout.mcc[0][1] == pytest.approx(1.0)
    assert layout.mcc[0][2] == pytest.approx(-1.0)
    assert layout.mcc[0][3] == 0.0
    assert np.isnan(layout.mcc[0][0])


def test_only_false_positives_give_orange_and_no_blue(tmp_path: Path) -> None:
    P, t = _cube()
    none_true = np.zeros_like(t)
    rows = [g.GalleryRow("cube", "noise4", P, none_true, [("all FP", t)])]
    png = tmp_path / "fp.png"
    layout = g.render_gallery(rows, png, panel=SMALL)
    c = _hue_classes(_crop(png, layout.boxes[0][1]))
    assert c["fp"] > 50 and c["tp"] == 0 and c["fn"] == 0


def test_the_grid_size_follows_rows_and_columns(tmp_path: Path) -> None:
    P, t = _cube(8)
    row = g.GalleryRow("cube", "clean", P, t, [("a", t), ("b", ~t)])
    one = g.render_gallery([row], tmp_path / "one.png", panel=(200, 90))
    two = g.render_gallery([row, row], tmp_path / "two.png", panel=(200, 90))
    title_h = int(g.TITLE_SIZE * 1.6)
    assert one.size == (3 * 200 + 2 * g.GAP, 90 + title_h + g.LEGEND_H)
    assert two.size == (3 * 200 + 2 * g.GAP, 2 * (90 + title_h) + g.GAP + g.LEGEND_H)
    img = Image.open(tmp_path / "two.png").convert("RGB")
    assert img.size == two.size
    # the legend's swatches keep their exact colours (no shared palette merging them)
    legend = np.asarray(img)[-g.LEGEND_H:].reshape(-1, 3)
    for color in (g.TP_COLOR, g.FP_COLOR, g.FN_COLOR, g.REST_COLOR):
        rgb = np.array(Image.new("RGB", (1, 1), color)).reshape(3)
        assert np.count_nonzero((legend == rgb).all(axis=1)) >= 64  # an 8-pixel square
    assert two.boxes[1][2] == (2 * (200 + g.GAP), 90 + 2 * title_h + g.GAP,
                               3 * 200 + 2 * g.GAP, 2 * (90 + title_h) + g.GAP)


def test_the_same_rows_give_the_same_image(tmp_path: Path) -> None:
    P, t = _cube(8)
    row = g.GalleryRow("cube", "clean", P, t, [("a", ~t)])
    g.render_gallery([row], tmp_path / "a.png", panel=(100, 90))
    g.render_gallery([row], tmp_path / "b.png", panel=(100, 90))
    a = np.asarray(Image.open(tmp_path / "a.png").convert("RGB"))
    b = np.asarray(Image.open(tmp_path / "b.png").convert("RGB"))
    assert np.array_equal(a, b)


def test_bad_rows_are_refused(tmp_path: Path) -> None:
    P, t = _cube(6)
    with pytest.raises(InputError, match="no row"):
        g.render_gallery([], tmp_path / "x.png")
    with pytest.raises(InputError, match="labels have shape"):
        g.render_gallery([g.GalleryRow("c", "clean", P, t, [("m", t[:-1])])],
                         tmp_path / "x.png")
    with pytest.raises(InputError, match="does not exist"):
        g.render_gallery([g.GalleryRow("c", "clean", P, t)], tmp_path / "no" / "x.png")


def _model(name: str, truth: np.ndarray, **methods: np.ndarray) -> Model:
    return Model(name, "clean", np.zeros((len(truth), 3)), truth, dict(methods))


def test_best_published_and_default_models_come_from_the_labels() -> None:
    rng = np.random.default_rng(3)
    t = rng.random(400) < 0.2
    flip = [rng.random(400) < q for q in (0.02, 0.1, 0.3, 0.05)]
    # pcpnetabc is better on every model than ecnet, so it is the best
    models = [_model(n, t, pcpnetabc=t ^ f, ecnet=t ^ (rng.random(400) < 0.4))
              for n, f in zip(("a", "b", "c", "d"), flip, strict=True)]
    key, med = g.best_published(models)
    assert key == "pcpnetabc"
    ranked = sorted(models, key=lambda m: -g.mcc(m.truth, m.methods["pcpnetabc"]))
    assert [m.name for m in ranked] == ["a", "d", "b", "c"]
    assert med == pytest.approx(np.median([g.mcc(m.truth, m.methods[key]) for m in models]))
    # easy, middle, hard: the first, the 2nd of 4 (rounded index 1.5 -> 2), the last
    assert g.default_models(models, key) == ["a", "b", "c"]
    assert g.default_models(models, key, 2) == ["a", "c"]


def test_the_command_refuses_bad_input_in_one_line(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert g.main(["--data", str(tmp_path / "none"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "does not exist" in err
    assert not (tmp_path / "o").exists()
    assert g.main(["--data", str(tmp_path), "--out", str(tmp_path / "o"),
                   "--sets", "clean,dirty"]) == 2
    assert "unknown set 'dirty'" in capsys.readouterr().err


@pytest.mark.skipif(not DATA.is_dir(), reason="the PCED benchmark folder is absent")
def test_the_benchmark_picks_its_best_published_method_from_the_data() -> None:
    from analysis.points_benchmark import load_benchmark

    bench = load_benchmark(DATA)
    assert g.best_published(bench["clean"])[0] == "pcpnetabc"
    assert g.best_published(bench["noise4"])[0] == "ecnet"
    assert g.default_models(bench["clean"], "pcpnetabc") == ["7043", "7023", "7038"]
