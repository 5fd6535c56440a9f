"""Score point-cloud sharp-edge detectors on the PCEDNet benchmark (ABC point clouds).

Run ``python -m analysis.points_benchmark --data DIR --out OUT``; ``DIR`` is the
benchmark folder (``/work/shared/data/points/pced-abc``, described by its
``SOURCES.md``). It writes ``OUT/points_benchmark.md`` (the tables) and
``OUT/points_benchmark.json`` (config, one row per model, set and method, the medians).

Protocol (the PCEDNet supplement's, as ``SOURCES.md`` states it)
-----------------------------------------------------------------
* **Data**: every ``MODEL_SET.npz`` of the folder, ``SET`` in :data:`SETS` (``clean``,
  ``noise4``): ``points`` (the only input a detector gets: ``normals`` are never read,
  they reveal the creases), ``truth`` (per-point sharp-edge label) and the stored labels
  ``method_*`` of the published detectors (:data:`PUBLISHED`). A method absent from a
  file had no output for that model: it is left out of that model's rows, so its
  median is over fewer models, and the report says how many (PCEDNet on ``noise4``: 8).
* **Scores**: per model, precision, recall and the Matthews correlation coefficient
  (:func:`scores`) of the per-point labels against ``truth``; the summary of a method
  on a set is the **median over models** of each score, each median taken on its own.
* **Our baselines**: every detector of :data:`voroskel.baselines.points.POINT_DETECTORS`,
  from the positions only, one default parameter set for all models and both sets
  (chosen a priori, not on these models). For each, the best MCC over its record's
  threshold sweep, chosen on the truth of each model, is reported too, labelled as an
  upper bound that no real use can reach (P and R at that threshold).
* **Time**: wall-clock seconds of each of our detectors per model (same machine, other
  jobs possibly running); the published methods' times are not in the supplement.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.provenance import git_commit
from voroskel.baselines.points import POINT_DETECTORS, PointDetector, PointLabels
from voroskel.errors import InputError

#: The benchmark's point sets, in report order.
SETS = ("clean", "noise4")
#: The published methods stored in the files: key suffix of ``method_*`` -> label, in
#: the order of ``SOURCES.md``'s table.
PUBLISHED = {
    "pcpnetabc": "PCPNet-ABC",
    "abc": "PCEDNet-ABC",
    "pced": "PCEDNet",
    "ecnet": "EC-Net",
    "ca": "covariance",
    "fee": "FEE",
}


@dataclass(frozen=True)
class VoroskelCloudParams:
    """voroskel on a point cloud (:func:`voroskel.cloud.extract_cloud`): one fixed set."""

    preset: str = field(default="robust", metadata={
        "why": "voroskel's default method with every default: one parameter set for "
               "every cloud, nothing chosen on the benchmark"})


def _run_voroskel(P: np.ndarray, params: VoroskelCloudParams) -> PointLabels:
    """A sharp point is one voroskel labels ridge or ravine; the score, for the tuned
    upper bound, is the crease method's ``half_width / distance`` (labels: score >= 1)."""
    import voroskel
    from voroskel.cloud import extract_cloud

    res = extract_cloud(P, voroskel.Params.preset(params.preset))
    labels = (res.ridge | res.ravine).astype(bool)
    if res.creases is not None:  # per distinct point: back to the input rows
        score = np.asarray(res.creases.score, dtype=float)[res.cloud.inverse]
        threshold = 1.0
    else:
        score, threshold = labels.astype(float), 1.0
    return PointLabels(method="voroskel", labels=labels, score=score,
                       threshold=threshold, params=asdict(params),
                       timings={k: float(v) for k, v in res.timings.items()})


#: voroskel itself, scored beside our baselines (it lives above the baselines' layer,
#: so its record is made here).
VOROSKEL = PointDetector(
    name="voroskel", label="voroskel (robust creases on the points)",
    defaults=VoroskelCloudParams(), run=_run_voroskel,
    score_name="half_width_over_distance",
    # half-widths from one spacing (0.5) down to a quarter (2.0)
    sweep=(0.5, 0.625, 0.75, 0.875, 1.0, 1.25, 1.5, 2.0),
    summary="voroskel.cloud.extract_cloud with its defaults: the robust crease method on "
            "KD-tree balls of the points (normal voting, wedge fits; no surface), a point "
            "sharp within half a spacing of its fitted crease line")


def all_detectors() -> dict[str, PointDetector]:
    """Every detector the benchmark can run: voroskel first, then the baselines of
    :data:`voroskel.baselines.points.POINT_DETECTORS` (read when called)."""
    return {"voroskel": VOROSKEL, **POINT_DETECTORS}

#: Keys of a benchmark file besides the ``method_*`` labels (``normals`` is never read).
REQUIRED_KEYS = ("points", "truth")


# --- loading ---------------------------------------------------------------------------


@dataclass
class Model:
    """One point cloud of the benchmark in one set.

    Attributes
    ----------
    name : str
        The model's number (``"0133"``).
    set : str
        ``"clean"`` or ``"noise4"``.
    points : (n, 3) float array
    truth : (n,) bool array
    methods : dict
        Published method key (:data:`PUBLISHED`) -> (n,) bool labels, only those stored.
    """

    name: str
    set: str
    points: np.ndarray
    truth: np.ndarray
    methods: dict[str, np.ndarray] = field(default_factory=dict)


def load_model(path: Path) -> Model:
    """Read one ``MODEL_SET.npz`` (its ``normals`` are not loaded).

    Raises
    ------
    InputError
        When the name is not ``MODEL_SET.npz``, a key is missing, or shapes disagree.
    """
    path = Path(path)
    name, _, set_ = path.stem.rpartition("_")
    if not name or set_ not in SETS:
        raise InputError(f"{path.name}: not a benchmark file name (MODEL_SET.npz, SET one of "
                         f"{', '.join(SETS)})")
    try:
        with np.load(path) as z:
            keys = set(z.files)
            missing = [k for k in REQUIRED_KEYS if k not in keys]
            if missing:
                raise InputError(f"{path.name}: missing {', '.join(missing)}")
            points = np.asarray(z["points"], dtype=np.float64)
            truth = np.asarray(z["truth"], dtype=bool)
            methods = {m: np.asarray(z[f"method_{m}"], dtype=bool)
                       for m in PUBLISHED if f"method_{m}" in keys}
    except (OSError, ValueError) as exc:
        raise InputError(f"{path.name}: cannot read: {exc}") from exc
    n = len(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{path.name}: points have shape {points.shape}, not (n, 3)")
    bad = [k for k, a in (("truth", truth), *methods.items()) if a.shape != (n,)]
    if bad:
        raise InputError(f"{path.name}: {', '.join(bad)} not one label per point ({n})")
    return Model(name, set_, points, truth, methods)


def load_benchmark(data: Path, sets: Iterable[str] = SETS) -> dict[str, list[Model]]:
    """Every model of the folder per set, sorted by name.

    Raises
    ------
    InputError
        When the folder does not exist or holds no file of a set.
    """
    data = Path(data)
    if not data.is_dir():
        raise InputError(f"benchmark folder {data} does not exist")
    out: dict[str, list[Model]] = {}
    for s in sets:
        files = sorted(data.glob(f"*_{s}.npz"))
        if not files:
            raise InputError(f"{data}: no *_{s}.npz file")
        out[s] = [load_model(f) for f in files]
    return out


# --- scores ----------------------------------------------------------------------------


def confusion(truth: np.ndarray, pred: np.ndarray) -> tuple[int, int, int, int]:
    """True positives, false positives, false negatives, true negatives."""
    t = np.asarray(truth, dtype=bool)
    p = np.asarray(pred, dtype=bool)
    if t.shape != p.shape:
        raise InputError(f"labels of shape {p.shape} against truth of shape {t.shape}")
    tp = int(np.count_nonzero(t & p))
    fp = int(np.count_nonzero(~t & p))
    fn = int(np.count_nonzero(t & ~p))
    return tp, fp, fn, int(t.size) - tp - fp - fn


def mcc(truth: np.ndarray, pred: np.ndarray) -> float:
    """Matthews correlation coefficient of bool labels ``pred`` against ``truth``.

    ``(TP·TN - FP·FN) / sqrt((TP+FP)(TP+FN)(TN+FP)(TN+FN))``, in ``[-1, 1]``.
    **Convention**: when a factor of the denominator is 0 (no predicted positives, no
    predicted negatives, no true positives or no true negatives) the MCC is 0, the
    limit scikit-learn's ``matthews_corrcoef`` also takes: such labels carry no
    information about the truth. (FEE labels every point of two models sharp; their 0
    is what reproduces the supplement's median.)
    """
    tp, fp, fn, tn = (float(x) for x in confusion(truth, pred))
    den = (tp + fp) * (tp + fn) * (tn + fp) * (tn + fn)
    return 0.0 if den == 0 else float((tp * tn - fp * fn) / np.sqrt(den))


def scores(truth: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """Precision, recall and MCC of one model's labels.

    Precision is 0 when nothing is predicted, recall 0 when nothing is true (the same
    zero-division convention as :func:`mcc`).
    """
    tp, fp, fn, _ = confusion(truth, pred)
    return {"precision": tp / (tp + fp) if tp + fp else 0.0,
            "recall": tp / (tp + fn) if tp + fn else 0.0,
            "mcc": mcc(truth, pred)}


def best_over_thresholds(truth: np.ndarray, score: np.ndarray,
                         thresholds: Iterable[float]) -> dict[str, float]:
    """The threshold of ``score >= t`` with the highest MCC, with its P, R and MCC."""
    best: dict[str, float] | None = None
    for t in thresholds:
        s = scores(truth, score >= t)
        if best is None or s["mcc"] > best["mcc"]:
            best = {**s, "threshold": float(t)}
    if best is None:
        raise InputError("no threshold to sweep")
    return best


def medians(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Median P, R, MCC (and median and total seconds where timed) per set and method.

    Rows are grouped by ``(set, method)`` in first-seen order; a model without a row
    for a method does not count (``models`` says how many did).
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["set"], r["method"]), []).append(r)
    out = []
    for (s, m), rs in groups.items():
        rec: dict[str, Any] = {"set": s, "method": m, "label": rs[0]["label"],
                               "kind": rs[0]["kind"], "models": len(rs)}
        for k in ("precision", "recall", "mcc"):
            rec[k] = float(np.median([r[k] for r in rs]))
        secs = [r["seconds"] for r in rs if r.get("seconds") is not None]
        rec["seconds_median"] = float(np.median(secs)) if secs else None
        rec["seconds_total"] = float(np.sum(secs)) if secs else None
        out.append(rec)
    return out


# --- the run ---------------------------------------------------------------------------


def score_model(model: Model, detectors: Iterable[PointDetector]) -> list[dict[str, Any]]:
    """Rows of one model: each published method stored, each detector and its upper bound."""
    base = {"model": model.name, "set": model.set, "points": len(model.points),
            "true_points": int(model.truth.sum())}
    rows = [{**base, "method": m, "label": PUBLISHED[m], "kind": "published",
             "seconds": None, **scores(model.truth, lab)}
            for m, lab in model.methods.items()]
    for det in detectors:
        t0 = time.perf_counter()
        out = det.detect(model.points)
        dt = time.perf_counter() - t0
        rows.append({**base, "method": det.name, "label": det.label, "kind": "ours",
                     "seconds": dt, "threshold": out.threshold,
                     "predicted_points": int(out.labels.sum()),
                     **scores(model.truth, out.labels)})
        if not det.sweep:  # labels not made by a threshold: no upper bound to sweep
            continue
        ub = best_over_thresholds(model.truth, out.score, det.sweep)
        rows.append({**base, "method": f"{det.name}_upper_bound",
                     "label": f"{det.label}, tuned per model (upper bound)",
                     "kind": "upper_bound", "seconds": None, **ub})
    return rows


def run(data: Path, out: Path, detectors: Iterable[str] | None = None,
        sets: Iterable[str] = SETS, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Score the published methods and our detectors; write the report to ``out``.

    Parameters
    ----------
    data : Path
        The benchmark folder.
    out : Path
        Output folder (created).
    detectors : iterable of str, optional
        Names of :func:`all_detectors` (voroskel and the baselines; default: all).
    sets : iterable of str
        Of :data:`SETS`.

    Returns
    -------
    dict
        What ``points_benchmark.json`` holds: ``config``, ``rows``, ``medians``,
        ``runtime_s``.
    """
    t_start = time.perf_counter()
    known = all_detectors()
    names = list(known) if detectors is None else list(detectors)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError(f"unknown point detector {unknown[0]!r} (known: "
                         f"{', '.join(known)})")
    dets = [known[n] for n in names]
    bench = load_benchmark(data, sets)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for s, models in bench.items():
        for m in models:
            t0 = time.perf_counter()
            mrows = score_model(m, dets)
            rows += mrows
            log(f"{s:6s} {m.name} ({len(m.points):,} points): " + "  ".join(
                f"{r['method']} {r['mcc']:.3f}" for r in mrows if r["kind"] == "ours")
                + f"  ({time.perf_counter() - t0:.1f} s)")
    results = {
        "config": {
            "command": "python -m analysis.points_benchmark",
            "data": str(data), "sets": list(bench),
            "models": {s: [m.name for m in ms] for s, ms in bench.items()},
            "detectors": {d.name: {"label": d.label, "summary": d.summary,
                                   "params": d.default_params(), "why": d.why(),
                                   "score": d.score_name, "sweep": list(d.sweep)}
                          for d in dets},
            "published": PUBLISHED,
            "commit": git_commit(),
        },
        "rows": rows,
        "medians": medians(rows),
    }
    results["runtime_s"] = time.perf_counter() - t_start
    write_report(results, out)
    log(f"wrote {out / 'points_benchmark.md'} in {results['runtime_s']:.0f} s")
    return results


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "\u2013" if x is None else format(x, fmt)  # an en dash, as SOURCES.md


def report_markdown(results: dict[str, Any]) -> str:
    """The tables of ``points_benchmark.md``."""
    cfg = results["config"]
    sizes = ", ".join(f"{s}: {len(m)} models" for s, m in cfg["models"].items())
    lines = ["# Sharp points on the PCEDNet ABC benchmark", "",
             f"Data: `{cfg['data']}` ({sizes}); commit `{cfg['commit']}`; whole run "
             f"{results['runtime_s']:.0f} s.", "",
             "Per model precision (P), recall (R) and Matthews correlation coefficient (MCC) "
             "of the per-point labels against the truth; the **median over the models** of "
             "each (the supplement's protocol). A published method missing from a model's "
             "file is left out of its median (*models* says how many counted). Our "
             "detectors read the positions only, with one a-priori parameter set for all "
             "models and both sets; their *tuned per model* rows take, on each model, the "
             "threshold of the sweep with the best MCC against that model's truth: an upper "
             "bound no real use reaches, not a result.", ""]
    for s in cfg["sets"]:
        lines += [f"## {s}", "",
                  "| method | kind | median P | median R | median MCC | models | "
                  "median s / model | total s |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in (r for r in results["medians"] if r["set"] == s):
            lines.append(f"| {r['label']} | {r['kind'].replace('_', ' ')} | "
                         f"{_f(r['precision'])} | {_f(r['recall'])} | {_f(r['mcc'])} | "
                         f"{r['models']} | {_f(r['seconds_median'], '.2f')} | "
                         f"{_f(r['seconds_total'], '.1f')} |")
        lines.append("")
        lines += _per_model_table(results, s)
    lines += ["## Our detectors", ""]
    for name, d in cfg["detectors"].items():
        lines += [f"* **{d['label']}** (`{name}`): {d['summary']}."]
        lines += [f"  * `{k}` = {d['params'][k]!r}: {why}" for k, why in d["why"].items()]
    lines.append("")
    return "\n".join(lines)


def _per_model_table(results: dict[str, Any], set_: str) -> list[str]:
    """MCC of every model (columns) and method (rows) of one set."""
    rows = [r for r in results["rows"] if r["set"] == set_]
    models = results["config"]["models"][set_]
    mcc_of = {(r["method"], r["model"]): r["mcc"] for r in rows}
    lines = [f"MCC per model ({set_}):", "",
             "| method | " + " | ".join(models) + " |",
             "|---|" + "---|" * len(models)]
    for r in (r for r in results["medians"] if r["set"] == set_):
        cells = [_f(mcc_of.get((r["method"], m))) for m in models]
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def write_report(results: dict[str, Any], out: Path) -> None:
    """Write ``points_benchmark.md`` and ``points_benchmark.json`` into ``out``."""
    out = Path(out)
    (out / "points_benchmark.json").write_text(json.dumps(results, indent=1) + "\n",
                                               encoding="utf-8")
    (out / "points_benchmark.md").write_text(report_markdown(results), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m analysis.points_benchmark --data DIR --out DIR``."""
    p = argparse.ArgumentParser(prog="python -m analysis.points_benchmark",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", type=Path, required=True,
                   help="the benchmark folder (MODEL_SET.npz files and SOURCES.md)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--detectors", nargs="+", default=None, choices=list(all_detectors()),
                   help="our detectors to run (default: all)")
    p.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS),
                   help=f"point sets (default: {' '.join(SETS)})")
    a = p.parse_args(argv)
    try:
        run(a.data, a.out, a.detectors, a.sets, log=lambda s: print(s, flush=True))
    except InputError as exc:
        print(f"analysis.points_benchmark: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
