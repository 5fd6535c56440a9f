"""The point-cloud part of the comparison: the analytic shapes sampled, and the PCED benchmark.

Called by ``python -m analysis.compare`` (its ``--points`` and ``--part`` options); it
writes, into the comparison's output folder,

* ``points_sweep.json`` / ``points_sweep.csv``: the noise sweep on point versions of the
  analytic shapes (:mod:`voroskel.datasets.point_shapes`), one row per shape, noise
  level, seed and method;
* ``points_benchmark.json`` / ``points_benchmark.md``: the PCED benchmark
  (:mod:`analysis.points_benchmark`), when its folder is given;
* ``points_gallery.png``: a few benchmark models with the truth, voroskel and the best
  published method (:mod:`analysis.points_gallery`), when its folder is given;

and :func:`markdown` gives the section of ``comparison.md`` that sums them up.

Protocol of the sweep
---------------------
* **Clouds**: every shape of :data:`~voroskel.datasets.point_shapes.POINT_SHAPES`
  sampled with :data:`N_POINTS` points, Poisson-disk (:data:`BLUE_NOISE`), seed 0; the
  torus is the featureless control.
* **Noise**: the mesh comparison's levels (:data:`analysis.compare.SIGMAS`, percent of
  the bounding-box diagonal, per coordinate, :func:`~voroskel.datasets.point_shapes.
  isotropic_noise`), :data:`analysis.compare.SEEDS` seeds each; noisy point ``i`` is
  judged at clean point ``i``.
* **Methods**: voroskel on the positions only (:func:`voroskel.cloud.extract_cloud`,
  default parameters) and each detector of :data:`voroskel.baselines.points.
  POINT_DETECTORS` with its defaults.
* **Per-point scores** (every method): precision, recall and MCC of the sharp labels
  (``ridge or ravine``) against the points within :data:`LABEL_BAND` spacings of an
  exact feature curve, the PCED protocol on a truth we know exactly.
* **Curve scores** (voroskel, the only method that draws polylines): the one-to-one
  matched typed F1 of the mesh comparison (:mod:`voroskel.datasets.metrics`, tolerance
  :data:`analysis.compare.TOL` spacings, ``h`` = the spacing) of its ridge and ravine
  polylines through the points, and the mean distance from them to the exact curves.
"""

# ruff: noqa: RUF001  (the report is written with σ and – on purpose)

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from analysis.provenance import git_commit
from voroskel.datasets import point_shapes as ps
from voroskel.datasets.metrics import RAVINE, RIDGE, Evaluator

#: Points per analytic shape: the comparison's meshes have 2-10 thousand vertices, and a
#: cloud needs a few times more samples for the same spacing of the creases.
N_POINTS = 20000
#: Poisson-disk samples, as a scanner's keep a minimum distance: on i.i.d. samples the
#: median nearest-neighbour distance, the unit of our point baselines (PCA, VCM), is 0.43
#: of the spacing and the VCM labels nearly every point (measured: 19,714 of a torus's
#: 20,000); voroskel reads the spacing from the density and works on both.
BLUE_NOISE = True
#: Points of the quick run's one shape.
QUICK_POINTS = 3000
#: Shapes of the quick run.
QUICK_SHAPES = ("box",)
#: Half-width of the per-point truth, in spacings: PCED's truth is about one point wide
#: (7 % of its points), a band of one spacing in all, half a spacing either side.
LABEL_BAND = 0.5
#: Files this part writes (and replaces) in the output folder.
FILES = ("points_sweep.json", "points_sweep.csv", "points_benchmark.json",
         "points_benchmark.md", "points_gallery.png")


def _voroskel_row(shape: ps.PointShape, P: np.ndarray, truth_lab: np.ndarray,
                  tol: float) -> dict[str, Any]:
    """voroskel on the cloud ``P``: per-point scores and the curve scores of its lines."""
    import voroskel
    from voroskel.cloud import extract_cloud

    t0 = time.perf_counter()
    res = extract_cloud(P, voroskel.Params())
    dt = time.perf_counter() - t0
    row: dict[str, Any] = {"method": "voroskel", "seconds": dt,
                           **_label_row((res.ridge | res.ravine).astype(bool), truth_lab)}
    chains = [*res.ridges, *res.ravines]
    labels = [RIDGE] * len(res.ridges) + [RAVINE] * len(res.ravines)
    V = shape.points  # judged at the clean positions (same indices)
    edges, ridge, ravine = ps.polyline_edges(chains, labels, len(V))
    ev = Evaluator(shape.truth(), V, edges, tol)
    m = ev.matched_scores(ridge, ravine)
    d = ev.distances(ridge, ravine)
    row.update(f1_matched=m["f1_matched"], precision_matched=m["precision_matched"],
               recall_matched=m["recall_matched"], f1_matched_any=m["f1_matched_any"],
               det_to_true_mean=d["det_to_true_mean"],
               true_to_det_mean=d["true_to_det_mean"],
               polylines=len(chains), warnings=len(res.warnings))
    return row


def _label_row(pred: np.ndarray, truth_lab: np.ndarray) -> dict[str, Any]:
    s = ps.label_scores(pred, truth_lab)
    return {"precision": s["precision"], "recall": s["recall"], "mcc": s["mcc"],
            "predicted_points": int(np.sum(pred))}


def sweep(quick: bool, sigmas: tuple[float, ...], seeds: int, tol: float,
          log: Callable[[str], None] = print) -> dict[str, Any]:
    """The noise sweep on the sampled analytic shapes (module docstring).

    Returns
    -------
    dict
        ``config``, ``shapes`` and ``rows`` (what ``points_sweep.json`` holds).
    """
    from voroskel.baselines.points import POINT_DETECTORS

    t_start = time.perf_counter()
    names = QUICK_SHAPES if quick else tuple(ps.POINT_SHAPES)
    n = QUICK_POINTS if quick else N_POINTS
    rows: list[dict[str, Any]] = []
    shapes: dict[str, Any] = {}
    for name in names:
        shape = ps.POINT_SHAPES[name](n, seed=0, blue_noise=BLUE_NOISE)
        truth_lab = np.logical_or(*shape.labels(LABEL_BAND))
        shapes[name] = {"description": shape.description, "points": len(shape.points),
                        "spacing": shape.spacing, "curves": len(shape.curves),
                        "true_points": int(truth_lab.sum())}
        conds = [(0.0, 0)] + [(s, k) for s in sigmas if s > 0 for k in range(seeds)]
        for sigma, seed in conds:
            t0 = time.perf_counter()
            P = ps.isotropic_noise(shape, sigma / 100.0, seed=1000 + seed) if sigma > 0 \
                else shape.points
            base = {"shape": name, "sigma_pct": sigma, "seed": seed, "points": len(P)}
            case = [{**base, **_voroskel_row(shape, P, truth_lab, tol)}]
            for det in POINT_DETECTORS.values():
                t1 = time.perf_counter()
                lab = det.detect(P)
                case.append({**base, "method": det.name,
                             "seconds": time.perf_counter() - t1,
                             **_label_row(lab.labels, truth_lab)})
            rows += case
            log(f"points {name:9s} σ={sigma:.2f}% seed {seed}: " + "  ".join(
                f"{r['method']} MCC {r['mcc']:.2f}" for r in case)
                + f"  F1 matched {case[0]['f1_matched']:.2f}"
                f"  ({time.perf_counter() - t0:.1f} s)")
    return {"config": {"quick": quick, "sigmas_pct": [0.0, *[s for s in sigmas if s > 0]],
                       "seeds": seeds, "tol_h": tol, "n_points": n,
                       "label_band": LABEL_BAND, "noise": "isotropic",
                       "sampling": "blue noise" if BLUE_NOISE else "i.i.d.",
                       "methods": {"voroskel": "voroskel.cloud.extract_cloud, defaults",
                                   **{d.name: d.label for d in POINT_DETECTORS.values()}},
                       "commit": git_commit()},
            "shapes": shapes, "rows": rows,
            "runtime_s": time.perf_counter() - t_start}


def run(out: Path, points_data: Path | None, quick: bool, sigmas: tuple[float, ...],
        seeds: int, tol: float, log: Callable[[str], None] = print) -> dict[str, Any]:
    """The whole point part: the sweep, and with ``points_data`` the benchmark and its
    gallery; writes its files into ``out`` and returns ``{"sweep": ..., "benchmark":
    ...}`` (``benchmark`` None without data)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sw = sweep(quick, sigmas, seeds, tol, log)
    write_sweep(sw, out)
    bench = None
    if points_data is not None:
        from analysis import points_benchmark

        bench = points_benchmark.run(points_data, out, log=log)
        gallery(points_data, out, log)
    return {"sweep": sw, "benchmark": bench}


def gallery(points_data: Path, out: Path, log: Callable[[str], None] = print) -> None:
    """The benchmark gallery (:mod:`analysis.points_gallery`) into ``out``."""
    from analysis import points_gallery

    rows = points_gallery.benchmark_rows(points_data, log=False)
    path = out / "points_gallery.png"
    points_gallery.render_gallery(rows, path)
    log(f"wrote {path}")


def write_sweep(sw: dict[str, Any], out: Path) -> None:
    """``points_sweep.json`` and ``points_sweep.csv``."""
    from analysis.report import _jsonable

    (out / "points_sweep.json").write_text(
        json.dumps(_jsonable(sw), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    keys: list[str] = []
    for r in sw["rows"]:
        keys += [k for k in r if k not in keys]
    with open(out / "points_sweep.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in sw["rows"]:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def load(out: Path) -> dict[str, Any] | None:
    """The point part stored in ``out`` (None when it has no ``points_sweep.json``)."""
    path = Path(out) / "points_sweep.json"
    if not path.is_file():
        return None
    parts: dict[str, Any] = {"sweep": json.loads(path.read_text(encoding="utf-8")),
                             "benchmark": None}
    bpath = Path(out) / "points_benchmark.json"
    if bpath.is_file():
        parts["benchmark"] = json.loads(bpath.read_text(encoding="utf-8"))
    return parts


# --- the report section ----------------------------------------------------------------


def _mean(vals: list[float]) -> float:
    v = [x for x in vals if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else float("nan")


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "–" if x is None or not np.isfinite(x) else format(x, fmt)


def markdown(parts: dict[str, Any], out: Path | None = None) -> str:
    """The "Point clouds" section of ``comparison.md``."""
    sw, bench = parts["sweep"], parts.get("benchmark")
    lines = ["## Point clouds", ""]
    if bench is not None:
        lines += _benchmark_lines(bench, out)
    lines += _sweep_lines(sw)
    return "\n".join(lines) + "\n"


def _benchmark_lines(bench: dict[str, Any], out: Path | None) -> list[str]:
    cfg = bench["config"]
    sizes = ", ".join(f"{s}: {len(m)} models" for s, m in cfg["models"].items())
    lines = ["### The PCEDNet ABC benchmark (development split)", "",
             f"Someone else's benchmark: CAD point clouds of the ABC dataset with per-point "
             f"sharp-edge truth and the stored labels of six published detectors (the "
             f"PCEDNet supplement; `{cfg['data']}`, {sizes}; commit `{cfg['commit']}`). "
             "Per model precision, recall and MCC of the per-point labels, the median over "
             "the models (the supplement's protocol). voroskel and our baselines read the "
             "positions only, one parameter set for every model and both sets; our sharp "
             "labels are `ridge or ravine`. Per-model tables and the tuned upper bounds: "
             "[points_benchmark.md](points_benchmark.md).", "",
             "| method | kind | " + " | ".join(
                 f"{s} P | {s} R | {s} MCC" for s in cfg["sets"]) + " |",
             "|---|---|" + "---|---|---|" * len(cfg["sets"])]
    med = {(r["method"], r["set"]): r for r in bench["medians"]}
    methods: list[tuple[str, str, str]] = []
    for r in bench["medians"]:
        if r["kind"] == "upper_bound":
            continue
        key = (r["method"], r["label"], r["kind"])
        if key not in methods:
            methods.append(key)
    for m, label, kind in methods:
        cells = []
        for s in cfg["sets"]:
            r = med.get((m, s))
            cells += [_f(r["precision"]), _f(r["recall"]), _f(r["mcc"])] if r else ["–"] * 3
        lines.append(f"| {label} | {kind} | " + " | ".join(cells) + " |")
    lines.append("")
    if out is None or (Path(out) / "points_gallery.png").is_file():
        lines += ["![truth, voroskel and the best published method on benchmark models]"
                  "(points_gallery.png)", ""]
    return lines


def _sweep_lines(sw: dict[str, Any]) -> list[str]:
    cfg = sw["config"]
    rows = sw["rows"]
    sigmas = cfg["sigmas_pct"]
    methods = list(cfg["methods"])
    lines = ["### The analytic shapes as point clouds", "",
             f"Each shape sampled with {cfg['n_points']:,} points on its exact surface "
             f"({cfg.get('sampling', 'i.i.d.')} sampling), noise per coordinate as in the mesh "
             "comparison, "
             f"{cfg['seeds']} seeds per level, judged at the clean points. MCC of the "
             f"per-point sharp labels against the points within {cfg['label_band']:g} "
             "spacings of an exact curve (mean over seeds), and for voroskel, whose lines "
             "are polylines through the points, the one-to-one matched typed F1 of the "
             f"mesh comparison (tolerance {cfg['tol_h']:g} spacings) and the mean distance "
             "of its lines to the exact curves in spacings. The torus has no feature "
             "curve (its MCC is 0 at best; its row shows the sharp points found).", ""]
    head = ["shape", "measure"] + [f"σ {s:g} %" for s in sigmas]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def cell(shape: str, method: str, sigma: float, key: str, fmt: str = ".2f") -> str:
        vals = [r.get(key) for r in rows if r["shape"] == shape and r["method"] == method
                and float(r["sigma_pct"]) == float(sigma)]
        return _f(_mean(vals), fmt)

    for shape in sw["shapes"]:
        for m in methods:
            key = "predicted_points" if shape == "torus" else "mcc"
            what = "sharp points" if shape == "torus" else "MCC"
            fmt = ".0f" if shape == "torus" else ".2f"
            lines.append(f"| {shape} | {m} {what} | "
                         + " | ".join(cell(shape, m, s, key, fmt) for s in sigmas) + " |")
        if shape != "torus":
            lines.append(f"| {shape} | voroskel F1 matched | "
                         + " | ".join(cell(shape, "voroskel", s, "f1_matched")
                                      for s in sigmas) + " |")
            lines.append(f"| {shape} | voroskel distance (h) | "
                         + " | ".join(cell(shape, "voroskel", s, "det_to_true_mean")
                                      for s in sigmas) + " |")
    lines += ["", "Means over the shapes with feature curves:", "",
              "| measure | " + " | ".join(f"σ {s:g} %" for s in sigmas) + " |",
              "|---|" + "---|" * len(sigmas)]
    featured = [s for s in sw["shapes"] if sw["shapes"][s]["curves"] > 0]
    for m in methods:
        vals = [_mean([r["mcc"] for r in rows if r["method"] == m and r["shape"] in featured
                       and float(r["sigma_pct"]) == float(s)]) for s in sigmas]
        lines.append(f"| {m} MCC | " + " | ".join(_f(v, ".2f") for v in vals) + " |")
    vals = [_mean([r["f1_matched"] for r in rows if r["method"] == "voroskel"
                   and r["shape"] in featured and float(r["sigma_pct"]) == float(s)])
            for s in sigmas]
    lines.append("| voroskel F1 matched | " + " | ".join(_f(v, ".2f") for v in vals) + " |")
    lines += ["", f"Sweep run time {sw['runtime_s']:.0f} s; rows in "
              "[points_sweep.csv](points_sweep.csv).", ""]
    return lines
