"""A picture of the point-cloud benchmark: truth, voroskel and the best published method.

Run ``python -m analysis.points_gallery --data DIR --out OUT`` (``DIR`` the benchmark
folder of :mod:`analysis.points_benchmark`); it writes ``OUT/points_gallery.png``: one
row per model and set, columns *truth | voroskel | best published*, every panel of a
row seen by the same camera.

* **Colours**: in the truth panel the sharp points are dark blue, the others light
  grey. In a method's panel a true positive is dark blue too (so the panel reads as
  the truth with the errors marked), a false positive orange, a false negative light
  red, a true negative light grey; a legend under the grid says so. Each panel is
  captioned with the method and its MCC on that model
  (:func:`analysis.points_benchmark.mcc`).
* **Best published**: per set, the published method with the highest median MCC over
  the folder's models (:func:`analysis.points_benchmark.medians` of the stored labels),
  taken from the data, not written here.
* **Default models**: three, spanning easy to hard for the best published method on the
  first set asked for (``clean`` by default): the models ranked by that method's MCC,
  and the first, the middle and the last taken (ties broken by name). ``--models``
  names them instead.
* **Deterministic**: fixed views from the points' own extent, no random numbers; the
  same data and code give the same picture.

:func:`render_gallery` draws rows the caller made (points, truth, labels of any
methods), so a script that already has labels draws them without recomputing.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from analysis.points_benchmark import (
    PUBLISHED,
    SETS,
    Model,
    all_detectors,
    load_benchmark,
    mcc,
    medians,
    score_model,
)
from voroskel.errors import InputError

# Colours of the four outcomes; the truth's sharp points share the true positives' one.
TP_COLOR = "#173f8a"     # dark blue: sharp and found (and sharp, in the truth panel)
FP_COLOR = "#ff8c00"     # orange: found, not sharp
FN_COLOR = "#ff7a7a"     # light red: sharp, missed
REST_COLOR = "#d4d4d4"   # light grey: not sharp, not found

#: Final panel size in pixels (width, height).
PANEL = (480, 420)
#: Pixels between panels, and the caption's font size (as paper_figures.common.compose).
GAP = 8
TITLE_SIZE = 18
#: Height of the legend strip under the grid.
LEGEND_H = 44
#: A camera: direction from the model toward it, and its up vector.
View = tuple[tuple[float, float, float], tuple[float, float, float]]
#: How many default models (easy, medium, hard).
DEFAULT_MODELS = 3


@dataclass
class GalleryRow:
    """One row of the gallery: one cloud, its truth and the labels of some methods.

    Attributes
    ----------
    model : str
        The model's name, for the captions.
    set : str
        The point set (``clean``, ``noise4``), for the captions.
    points : (n, 3) float array
    truth : (n,) bool array
    methods : list of (label, (n,) bool array)
        One panel each, in order, after the truth's.
    view : (direction, up), optional
        The camera's direction from the model and up vector; default :func:`row_view`
        of the points (pass one view to rows of the same model in several sets, so
        they are seen alike).
    """

    model: str
    set: str
    points: np.ndarray
    truth: np.ndarray
    methods: list[tuple[str, np.ndarray]] = field(default_factory=list)
    view: View | None = None


@dataclass(frozen=True)
class GalleryLayout:
    """Where :func:`render_gallery` put things in the image.

    Attributes
    ----------
    size : (width, height)
    boxes : list of lists of (x0, y0, x1, y1)
        Each panel's pixels (captions excluded), per row, truth first.
    mcc : list of lists of float
        The MCC written under each method panel (``nan`` for the truth panel).
    """

    size: tuple[int, int]
    boxes: list[list[tuple[int, int, int, int]]]
    mcc: list[list[float]]


# --- the picture ---------------------------------------------------------------------


def _check_row(row: GalleryRow) -> tuple[np.ndarray, np.ndarray]:
    P = np.asarray(row.points, dtype=np.float64)
    t = np.asarray(row.truth, dtype=bool)
    where = f"{row.model} {row.set}"
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0:
        raise InputError(f"{where}: points have shape {P.shape}, not (n, 3) with n > 0")
    if t.shape != (len(P),):
        raise InputError(f"{where}: truth has shape {t.shape}, not ({len(P)},)")
    for label, lab in row.methods:
        if np.shape(lab) != (len(P),):
            raise InputError(f"{where}: {label} labels have shape {np.shape(lab)}, "
                             f"not ({len(P)},)")
    return P, t


def row_view(points: np.ndarray) -> View:
    """The row's view (direction toward the camera, up): the viewer's ``iso`` camera,
    its up axis chosen from the points (:func:`voroskel.cli.viewer.camera_direction`)."""
    from voroskel.cli.viewer import camera_direction

    d, up = camera_direction(points, "iso", "auto")
    return (float(d[0]), float(d[1]), float(d[2])), (float(up[0]), float(up[1]), float(up[2]))


def _point_sizes(P: np.ndarray, view: View,
                 size: tuple[int, int], margin: float) -> tuple[float, float]:
    """Sphere diameters in pixels for the grey and the coloured points.

    The grey ones are a little wider than the median spacing on screen, so the front
    surface closes and hides the back one; the coloured ones wider still, so they show
    above their grey neighbours.
    """
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(P).query(P, k=2)
    spacing = float(np.median(dist[:, 1]))
    d = np.asarray(view[0]) / np.linalg.norm(view[0])
    up = np.asarray(view[1]) - d * (np.asarray(view[1]) @ d)
    up /= np.linalg.norm(up)
    right = np.cross(d, up)
    aspect = size[0] / size[1]
    half = max(float(np.ptp(P @ right)) / 2 / aspect, float(np.ptp(P @ up)) / 2) * margin
    px = spacing * size[1] / (2 * max(half, 1e-300))  # one spacing on screen
    grey = float(np.clip(1.25 * px, 2.0, 14.0))
    return grey, float(np.clip(1.6 * px, 3.5, 18.0))


def _panel(P: np.ndarray, groups: Sequence[tuple[np.ndarray, str]],
           view: View, size: tuple[int, int]) -> Image.Image:
    """One panel: the grey points, then each coloured group, from ``view``."""
    from paper_figures import common as c

    margin = 1.06
    grey, strong = _point_sizes(P, view, size, margin)
    sc = c.Scene(size)
    rest = np.ones(len(P), dtype=bool)
    for mask, _ in groups:
        rest &= ~mask
    sc.points(P[rest], REST_COLOR, size=grey)
    for mask, color in groups:
        sc.points(P[mask], color, size=strong)
    sc.look(P, view, margin=margin)  # the whole cloud frames it: one camera per row
    return sc.image()


def outcome_masks(truth: np.ndarray, labels: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True positives, false positives and false negatives as bool masks."""
    t = np.asarray(truth, dtype=bool)
    p = np.asarray(labels, dtype=bool)
    return t & p, ~t & p, t & ~p


def _legend(width: int) -> Image.Image:
    """The colour key: a swatch and a word for each outcome, centred."""
    from paper_figures import common as c

    items = [(TP_COLOR, "sharp (truth) / true positive"), (FP_COLOR, "false positive"),
             (FN_COLOR, "false negative"), (REST_COLOR, "not sharp")]
    img = Image.new("RGB", (width, LEGEND_H), "white")
    draw = ImageDraw.Draw(img)
    pt = TITLE_SIZE - 2
    while True:  # a narrow grid gets a smaller key, never a clipped one
        font, sw, pad = c._font(pt), pt + 2, 10
        total = sum(sw + 6 + draw.textlength(t, font=font) + 3 * pad
                    for _, t in items) - 3 * pad
        if total <= width - 8 or pt <= 8:
            break
        pt -= 1
    x = max(0.0, (width - total) / 2)
    y = (LEGEND_H - sw) // 2
    for color, text in items:
        draw.rectangle([x, y, x + sw, y + sw], fill=color, outline="#808080")
        draw.text((x + sw + 6, y - 1), text, fill="black", font=font)
        x += sw + 6 + draw.textlength(text, font=font) + 3 * pad
    return img


def render_gallery(rows: Sequence[GalleryRow], out_png: str | Path,
                   panel: tuple[int, int] = PANEL) -> GalleryLayout:
    """Draw the rows as a grid of point renders and write it as a PNG.

    Parameters
    ----------
    rows : sequence of GalleryRow
        One row each: the truth's panel, then one per method, all from the camera of
        :func:`row_view` of the row's points.
    out_png : path-like
        The image (its folder must exist); written whole or not at all.
    panel : (width, height)
        Each panel's size in pixels.

    Returns
    -------
    GalleryLayout
        The image's size, each panel's box and each caption's MCC.

    Raises
    ------
    InputError
        When there is no row, or points and labels disagree in shape.
    """
    from paper_figures import common as c
    from voroskel.mesh.cstreams import silenced_c_output
    from voroskel.mesh.write import atomic_write

    if not rows:
        raise InputError("no row to draw")
    out = Path(out_png)
    if not out.parent.is_dir():
        raise InputError(f"{out}: the folder {out.parent} does not exist")
    images: list[list[Image.Image]] = []
    titles: list[list[str]] = []
    scores: list[list[float]] = []
    for row in rows:
        P, t = _check_row(row)
        view = row_view(P) if row.view is None else row.view
        with silenced_c_output():  # VTK's warnings (no X server, ...) are not for the user
            imgs = [_panel(P, [(t, TP_COLOR)], view, panel)]
        tit = [f"{row.model} {row.set}: truth, {int(t.sum()):,} of {len(t):,} sharp"]
        sc = [float("nan")]
        for label, lab in row.methods:
            tp, fp, fn = outcome_masks(t, lab)
            # the errors last, so a false point is never hidden under a right one
            with silenced_c_output():
                imgs.append(_panel(P, [(tp, TP_COLOR), (fn, FN_COLOR), (fp, FP_COLOR)],
                                   view, panel))
            m = mcc(t, lab)
            tit.append(f"{label}: MCC {m:.3f}")
            sc.append(m)
        images.append(imgs)
        titles.append(tit)
        scores.append(sc)
    grid = c.compose(images, titles, gap=GAP, title_size=TITLE_SIZE)
    canvas = Image.new("RGB", (grid.width, grid.height + LEGEND_H), "white")
    canvas.paste(grid, (0, 0))
    canvas.paste(_legend(grid.width), (0, grid.height))
    # the boxes as compose lays them out: rows stacked, each row centred
    title_h = int(TITLE_SIZE * 1.6)
    boxes: list[list[tuple[int, int, int, int]]] = []
    y = 0
    for imgs in images:
        row_w = sum(im.width for im in imgs) + GAP * (len(imgs) - 1)
        x = (grid.width - row_w) // 2
        bx = []
        for im in imgs:
            bx.append((x, y + title_h, x + im.width, y + title_h + im.height))
            x += im.width + GAP
        boxes.append(bx)
        y += max(im.height for im in imgs) + title_h + GAP
    # RGB, not paper_figures' 256-colour palette: a shared palette merges the shades
    # of the outcome colours (light red turned tan), and the colours are the point
    with atomic_write(out) as fh:
        canvas.save(fh, format="PNG", optimize=True)
    return GalleryLayout(size=canvas.size, boxes=boxes, mcc=scores)


# --- the benchmark's rows --------------------------------------------------------------


def best_published(models: Sequence[Model]) -> tuple[str, float]:
    """The published method with the highest median MCC over ``models`` (one set), and
    that median; ties go to the first in :data:`PUBLISHED` order."""
    rows = [r for m in models for r in score_model(m, [])]
    meds = [r for r in medians(rows) if r["kind"] == "published"]
    if not meds:
        raise InputError("no published method stored in these models")
    order = {k: i for i, k in enumerate(PUBLISHED)}
    best = min(meds, key=lambda r: (-r["mcc"], order[r["method"]]))
    return str(best["method"]), float(best["mcc"])


def default_models(models: Sequence[Model], method: str, count: int = DEFAULT_MODELS
                   ) -> list[str]:
    """``count`` models from easy to hard for ``method``: ranked by its MCC (best first,
    ties by name), the first, the last and evenly spaced ones between."""
    scored = sorted((-mcc(m.truth, m.methods[method]), m.name) for m in models
                     if method in m.methods)
    if not scored:
        raise InputError(f"no model stores {method}")
    idx = np.unique(np.round(np.linspace(0, len(scored) - 1, count)).astype(int))
    return [scored[i][1] for i in idx]


def benchmark_rows(data: Path, models: Sequence[str] | None = None,
                   sets: Sequence[str] = SETS, log: bool = True) -> list[GalleryRow]:
    """Rows for the gallery: voroskel run on each chosen cloud, the best published
    method's stored labels beside it; model by model, each in every set."""
    unknown = [s for s in sets if s not in SETS]
    if unknown:
        raise InputError(f"unknown set {unknown[0]!r} (known: {', '.join(SETS)})")
    if not sets:
        raise InputError("no set asked for")
    bench = load_benchmark(data, sets)
    best = {s: best_published(bench[s]) for s in sets}
    if models is None:
        models = default_models(bench[sets[0]], best[sets[0]][0])
    for s in sets:
        have = {m.name for m in bench[s]}
        missing = [m for m in models if m not in have]
        if missing:
            raise InputError(f"model {missing[0]} not in {data} ({s}: "
                             f"{', '.join(sorted(have))})")
    voroskel = all_detectors()["voroskel"]
    rows = []
    for name in models:
        view: View | None = None
        for s in sets:
            m = next(x for x in bench[s] if x.name == name)
            # the first set's view for all: the noise changes the extent a little,
            # which may flip the viewer's up axis between the sets of one model
            view = row_view(m.points) if view is None else view
            key, med = best[s]
            if key not in m.methods:
                raise InputError(f"{name} {s}: has no stored {PUBLISHED[key]} labels")
            labels = voroskel.detect(m.points).labels
            if log:
                print(f"{name} {s} ({len(m.points):,} points): voroskel MCC "
                      f"{mcc(m.truth, labels):.3f}, {PUBLISHED[key]} (best published, "
                      f"median {med:.3f}) MCC {mcc(m.truth, m.methods[key]):.3f}",
                      flush=True)
            rows.append(GalleryRow(name, s, m.points, m.truth,
                                   [("voroskel", labels),
                                    (f"{PUBLISHED[key]} (best published)",
                                     m.methods[key])], view))
    return rows


def _csv(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m analysis.points_gallery --data DIR --out DIR``."""
    p = argparse.ArgumentParser(prog="python -m analysis.points_gallery",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", type=Path, required=True,
                   help="the benchmark folder (MODEL_SET.npz files and SOURCES.md)")
    p.add_argument("--out", type=Path, required=True,
                   help="output folder (created); the image is OUT/points_gallery.png")
    p.add_argument("--models", type=_csv, default=None,
                   help="comma-separated model names, e.g. 0133,7023 (default: three "
                        "spanning easy to hard for the best published method)")
    p.add_argument("--sets", type=_csv, default=list(SETS),
                   help=f"comma-separated point sets (default: {','.join(SETS)})")
    a = p.parse_args(argv)
    try:
        if a.out.exists() and not a.out.is_dir():
            raise InputError(f"--out {a.out}: not a folder")
        rows = benchmark_rows(a.data, a.models, a.sets)
        a.out.mkdir(parents=True, exist_ok=True)
        png = a.out / "points_gallery.png"
        layout = render_gallery(rows, png)
    except InputError as exc:
        print(f"analysis.points_gallery: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {png} ({layout.size[0]} x {layout.size[1]} pixels)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
