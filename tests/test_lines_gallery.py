"""analysis.lines_gallery on small built-in shapes: the image's layout, the lines in it,
and the JSON's numbers against the Results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import voroskel
from analysis import lines_gallery as lg
from voroskel.datasets.truth import block_case, lens_case
from voroskel.lines.polyline import Polyline

PANEL = 200


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, list[lg.Case]]:
    Vb, Fb, _ = block_case()
    Vl, Fl, _ = lens_case(n_rings=12, n_around=48)
    rows = [lg.Case("block", (Vb, Fb), ((0.6, -0.8, 0.7), (0.0, 0.0, 1.0)), zoom=True),
            lg.Case("lens", (Vl, Fl), ((0.4, -1.0, 0.7), (0.0, 0.0, 1.0)))]
    out = tmp_path_factory.mktemp("lines_gallery")
    rec = lg.make(rows, out, log=lambda _: None, panel=PANEL)
    return out, rec, rows


def _boxes(rec: dict) -> list[list[tuple[int, int, int, int]]]:
    """Each panel's pixels, as paper_figures.common.compose lays them out."""
    title_h = int(lg.TITLE_SIZE * 1.6)
    W = rec["size"][0]
    boxes, y = [], 0
    for row in rec["rows"]:
        n = len(row["panels"])
        x = (W - (n * PANEL + (n - 1) * lg.GAP)) // 2
        boxes.append([(x + k * (PANEL + lg.GAP), y + title_h,
                       x + k * (PANEL + lg.GAP) + PANEL, y + title_h + PANEL)
                      for k in range(n)])
        y += PANEL + title_h + lg.GAP
    return boxes


def _share(img: Image.Image, box: tuple[int, int, int, int], hue: str) -> float:
    """Share of a panel's pixels that are clearly red (or blue): the lines, not the grey
    surface or the white background."""
    a = np.asarray(img.convert("RGB").crop(box)).astype(int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    mask = (r > g + 60) & (r > b + 60) if hue == "red" else (b > r + 50) & (b > g + 10)
    return float(mask.mean())


def test_image_layout_and_record(made: tuple[Path, dict, list[lg.Case]]) -> None:
    out, rec, _ = made
    png, js = out / lg.IMAGE, out / lg.RECORD
    assert png.is_file() and js.is_file()
    assert json.loads(js.read_text()) == json.loads(json.dumps(rec))
    # CAD row: two whole panels and two close-ups; the lens row: two
    assert [len(r["panels"]) for r in rec["rows"]] == [4, 2]
    assert [p["panel"] for p in rec["rows"][0]["panels"]] == [
        "0.4: edge chains", "0.5: sub-edge curves", "zoom, 0.4: edge chains",
        "zoom, 0.5: sub-edge curves"]
    title_h = int(lg.TITLE_SIZE * 1.6)
    expect = (4 * PANEL + 3 * lg.GAP, 2 * (PANEL + title_h) + lg.GAP + lg.LEGEND_H)
    with Image.open(png) as img:
        assert img.size == expect == tuple(rec["size"])
        img.load()
        boxes = _boxes(rec)
        # the block's ridges show red in all four of its panels, its ravines blue in the
        # whole-part ones; the lens's crease circle is red in both
        for box in boxes[0] + boxes[1]:
            assert _share(img, box, "red") > 0.001
        for box in boxes[0][:2]:
            assert _share(img, box, "blue") > 0.0002
        # the white gap between panels is not drawn on
        x1 = boxes[0][0][2]
        gap = np.asarray(img.convert("RGB").crop((x1, boxes[0][0][1], x1 + lg.GAP,
                                                  boxes[0][0][3])))
        assert (gap == 255).all()
        # the colour bars: both maps' dark ends are in the legend strip
        strip = img.crop((0, img.height - lg.LEGEND_H, img.width, img.height))
        assert _share(strip, (0, 0, *strip.size), "red") > 0.005
        assert _share(strip, (0, 0, *strip.size), "blue") > 0.005


def test_numbers_agree_with_the_results(made: tuple[Path, dict, list[lg.Case]]) -> None:
    _, rec, rows = made
    for case, row in zip(rows, rec["rows"], strict=True):
        r = voroskel.extract(case.mesh)  # deterministic: the same run as make()'s
        chains, curves = row["panels"][0], row["panels"][1]
        assert chains["polylines"] == len(r.ridges) + len(r.ravines) > 0
        assert curves["polylines"] == len(r.ridge_lines) + len(r.ravine_lines) > 0
        assert (curves["ridges"], curves["ravines"]) == (len(r.ridge_lines),
                                                          len(r.ravine_lines))
        V = np.asarray(r.vertices)
        e = np.asarray(r.edges)
        h_sub = float(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1).mean())
        med = np.median([np.linalg.norm(np.diff(V[ch], axis=0), axis=1).sum()
                         for ch in (*r.ridges, *r.ravines)])
        # mean edge length by triangle sides and by edges agree on a closed mesh
        assert chains["median_length_h"] == pytest.approx(med / h_sub, rel=1e-3)
        LV, LF = np.asarray(r.line_vertices), np.asarray(r.line_faces)
        h_in = float(np.linalg.norm(LV[LF] - LV[LF[:, [1, 2, 0]]], axis=2).mean())
        lens = [p.length for p in (*r.ridge_lines, *r.ravine_lines)]
        assert curves["median_length_h"] == pytest.approx(np.median(lens) / h_in, rel=1e-5)
        assert chains["median_length_input_h"] == pytest.approx(med / h_in, rel=1e-5)
        s = [p.strength for p in (*r.ridge_lines, *r.ravine_lines)]
        assert curves["strength_max"] == pytest.approx(max(s), rel=1e-5)
        for p in row["panels"]:
            assert p["extract_seconds"] > 0 and p["render_seconds"] > 0
    zoom = rec["rows"][0]["panels"][2]
    assert zoom["zoom_radius_h"] == lg.ZOOM_RADIUS_H and len(zoom["zoom_center"]) == 3
    assert rec["strength_scale"]["vmin"] <= min(
        p["strength_min"] for row in rec["rows"] for p in row["panels"][1:2])


def test_stronger_curves_are_darker() -> None:
    colors = lg.StrengthColors([2.0, 3000.0])
    assert (colors.vmin, colors.vmax) == (1.0, 10000.0)
    pts = np.zeros((2, 3))
    for kind in ("ridge", "ravine"):
        weak = colors(Polyline(pts, kind, strength=3.0))
        strong = colors(Polyline(pts, kind, strength=2000.0))
        assert sum(strong) < sum(weak) - 0.3
    # ridges warm, ravines cool
    r, b = colors(Polyline(pts, "ridge", 100.0)), colors(Polyline(pts, "ravine", 100.0))
    assert r[0] > r[2] and b[2] > b[0]
    assert colors(Polyline(pts, "ridge")) == (0.5, 0.5, 0.5)  # no strength: grey


def test_zoom_finds_the_staircase() -> None:
    """The close-up is on a curve, at a ball where the chain is longer than the curve,
    seen from the side the whole view sees."""
    Vb, Fb, _ = block_case()
    r = voroskel.extract((Vb, Fb))
    view = ((0.6, -0.8, 0.7), (0.0, 0.0, 1.0))
    z = lg.pick_zoom([r], view)
    toward = np.asarray(view[0]) / np.linalg.norm(view[0])
    assert np.asarray(z.view[0]) @ toward > 0.3
    spots = lg.staircase_spots(r, z.radius)
    assert spots and all(s[0] > 0.5 for s in spots)
    assert max(s[0] for s in spots) > 1.0  # the chain wiggles somewhere
    # the centre lies on a curve
    d = min(np.linalg.norm(p.points - z.center, axis=1).min()
            for p in (*r.ridge_lines, *r.ravine_lines))
    assert d < 1e-9
