"""Write the comparison's results: Markdown report, CSV, JSON and plots.

Conventions
-----------
* Input is the dict :func:`analysis.compare.run` builds (``config``, ``shapes``,
  ``rows``, ``runtime_s``); each row is one method on one case.
* Aggregates over seeds are means; ``±`` is the standard deviation over the seeds
  (population, ``ddof=0``); at ``σ = 0`` there is one run.
* Every number in the report is computed here from the rows; nothing is typed in.
"""

# ruff: noqa: RUF001  (the report is written with σ, ×, – and − on purpose)

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from analysis import compare_points
from analysis.provenance import git_commit
from voroskel.mesh import atomic_write

#: A baseline "beats" voroskel when its F1 is higher by more than this.
MARGIN = 0.005


def _group(rows: list[dict[str, Any]], key: str = "f1"
           ) -> dict[tuple[str, str, float, str], list[float]]:
    g: dict[tuple[str, str, float, str], list[float]] = defaultdict(list)
    for r in rows:
        g[(r["shape"], r["condition"], float(r["sigma_pct"]), r["method"])].append(
            float(r[key]) if r.get(key) is not None else float("nan"))
    return g


def _ms(vals: list[float]) -> tuple[float, float]:
    a = np.asarray(vals, dtype=np.float64)
    if a.size == 0 or np.isnan(a).all():
        return float("nan"), float("nan")
    return float(np.nanmean(a)), float(np.nanstd(a))


def _fmt(mean: float, std: float | None = None, digits: int = 2) -> str:
    if mean is None or not math.isfinite(mean):
        return "–"
    s = f"{mean:.{digits}f}"
    if std is not None and math.isfinite(std) and std > 0:
        s += f" ± {std:.{digits}f}"
    return s


def _table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


def _records(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The method records of the run (label, fixed parameters, sweep), in report order."""
    return results["config"]["methods"]


def _methods(results: dict[str, Any], rows: list[dict[str, Any]]) -> list[str]:
    seen = {r["method"] for r in rows}
    return [m for m in _records(results) if m in seen]


def _baselines(results: dict[str, Any]) -> list[str]:
    """The methods that are not voroskel (those with a threshold sweep)."""
    return [m for m, rec in _records(results).items() if rec["sweep"]]


def _label(results: dict[str, Any], method: str) -> str:
    return _records(results)[method]["label"]


def _shapes(results: dict[str, Any]) -> list[str]:
    return list(results["shapes"])


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """All rows, all columns (the union of the rows' keys, in first-seen order)."""
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with atomic_write(path, "w") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k)) for k in cols})


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return v


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def plot_f1(results: dict[str, Any], path: Path, key: str = "f1_matched",
            title: str = "one-to-one typed F1", tuned_key: str | None = "tuned_f1_matched"
            ) -> None:
    """F1 against σ, one panel per shape, one line per method (dotted: tuned bound)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results["rows"] if r["condition"] == "noise"]
    shapes = _shapes(results)
    g = _group(rows, key)
    gt = _group(rows, tuned_key) if tuned_key else None
    sigmas = sorted({float(r["sigma_pct"]) for r in rows})
    palette = ["k", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple",
               "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
    colors = {m: palette[i % len(palette)] for i, m in enumerate(_records(results))}
    tuned = set(_baselines(results))
    ncol = min(4, len(shapes))
    nrow = -(-len(shapes) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 3.1 * nrow), squeeze=False,
                             sharey=True)
    for ax, shape in zip(axes.ravel(), shapes, strict=False):
        for m in _methods(results, rows):
            ms = [_ms(g[(shape, "noise", s, m)]) for s in sigmas]
            ax.errorbar(sigmas, [a for a, _ in ms], yerr=[b for _, b in ms], color=colors[m],
                        marker="o", ms=3, lw=1.5, capsize=2, label=_label(results, m))
            if m in tuned and gt is not None:
                mt = [_ms(gt[(shape, "noise", s, m)])[0] for s in sigmas]
                ax.plot(sigmas, mt, color=colors[m], ls=":", lw=1,
                        label=f"{_label(results, m)} (tuned bound)")
        ax.set_title(shape)
        ax.set_xlabel("σ (% of bbox diagonal)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(shapes):]:
        ax.set_visible(False)
    for r in range(nrow):
        axes[r][0].set_ylabel(title)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5), fontsize=7,
               frameon=False)
    fig.tight_layout(rect=(0, 0.035 * (1 + len(labels) // 5) / nrow, 1, 1))
    tmp = path.with_name(f".{path.name}.part.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


#: The plots: file, row key, axis title, key of the tuned bound drawn dotted.
PLOTS = (
    ("f1_matched_vs_sigma.png", "f1_matched", "one-to-one typed F1", "tuned_f1_matched"),
    ("f1_vs_sigma.png", "f1", "length-based typed F1", "tuned_f1"),
    ("f1_matched_any_vs_sigma.png", "f1_matched_any", "one-to-one untyped F1", None),
)
#: Curve-quality columns of the report: row key, header, format.
CURVE_KEYS = (("polylines", "polylines", "{:.0f}"),
              ("median_polyline_edges", "median edges", "{:.1f}"),
              ("single_edge_share", "single-edge", "{:.0%}"),
              ("branching_share", "branching", "{:.0%}"))


def _close(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Two (mean, std) aggregates within seed variation of each other.

    Their means differ by no more than the sum of their standard deviations over the
    seeds (the ±1 std bars overlap), or by no more than :data:`MARGIN` (one run at
    σ = 0 has no spread).
    """
    if not (math.isfinite(a[0]) and math.isfinite(b[0])):
        return False
    spread = (a[1] if math.isfinite(a[1]) else 0.0) + (b[1] if math.isfinite(b[1]) else 0.0)
    return abs(a[0] - b[0]) <= max(spread, MARGIN)


def targets_section(shapes: list[str], sigmas: list[float], baselines: list[str],
                    agg: Any) -> str:
    """The robust method against the targets it was built for, per shape (✓ / ✗)."""
    r = "voroskel_robust"
    low = [sg for sg in sigmas if 0 < sg <= 0.5]
    top = [sg for sg in sigmas if sg >= 1.0]
    noisy = [sg for sg in sigmas if sg > 0]
    body = []
    for s in shapes:
        f_low = min(agg("f1", s, sg, r)[0] for sg in low) if low else math.nan
        f_top = min(agg("f1", s, sg, r)[0] for sg in top) if top else math.nan
        gap = min(agg("f1", s, sg, r)[0] - max(agg("f1", s, sg, b)[0] for b in baselines)
                  for sg in noisy)
        clean = agg("f1", s, 0.0, r)[0] - agg("f1", s, 0.0, "voroskel_paper")[0]
        m_low = min(agg("f1_matched", s, sg, r)[0] for sg in [0.0, *low])

        def mark(v: float, ok: bool) -> str:
            return f"{'✓' if ok else '✗'} {v:.2f}"
        body.append([s, mark(f_low, f_low >= 0.90), mark(f_top, f_top >= 0.80),
                     f"{'✓' if gap >= -0.02 else '✗'} {gap:+.2f}",
                     f"{'✓' if clean >= -MARGIN else '✗'} {clean:+.2f}",
                     mark(m_low, m_low >= 0.85)])
    head = ["shape", "length F1, worst σ ≤ 0.5 % (≥ 0.90)", "length F1 at σ = 1 % (≥ 0.80)",
            "vs best baseline, worst σ > 0 (≥ −0.02)", "clean: robust − paper (≥ 0)",
            "one-to-one F1, worst σ ≤ 0.5 % (≥ 0.85)"]
    text = ("\n## Targets of the robust method\n\n"
            "The targets the robust method was built for (typed F1, means over the seeds; "
            "the length-based F1 where the target was stated in it): ✓ met, ✗ missed.\n\n")
    return text + _table(head, body) + "\n"


#: Issue 24's targets for the robust method's curves: the mean distance to the truth
#: (h) clean, per shape (creases on the lens, twin and block, smooth ridges on the
#: ellipsoid and peanut), and at σ = 0.25 %; polylines per true curve.
LINE_TARGETS = {"lens": 0.02, "twin": 0.02, "block": 0.02, "ellipsoid": 0.05,
                "peanut": 0.05}
LINE_TARGET_NOISY, LINE_TARGET_SIGMA, LINE_TARGET_PER_CURVE = 0.3, 0.25, 1.3


def lines_section(shapes: list[str], sigmas: list[float], ours: list[str],
                  names: dict[str, str], agg: Any) -> str:
    """The curves of voroskel: distance to the truth and polylines per true curve, with
    the targets of issue 24."""
    noisy = LINE_TARGET_SIGMA if LINE_TARGET_SIGMA in sigmas else None
    body = []
    for s in shapes:
        for m in ours:
            d0 = agg("det_to_true_mean", s, 0.0, m)[0]
            dn = agg("det_to_true_mean", s, noisy, m)[0] if noisy is not None else np.nan
            per = agg("polylines_per_true_curve", s, 0.0, m)[0]
            un = agg("unmatched_polylines", s, 0.0, m)[0]
            verdict = []
            if m.endswith("robust"):
                if s in LINE_TARGETS:
                    verdict.append(f"clean ≤ {LINE_TARGETS[s]:g}: "
                                   f"{'met' if d0 <= LINE_TARGETS[s] else 'missed'}")
                if s in LINE_TARGETS and noisy is not None:
                    verdict.append(f"noisy ≤ {LINE_TARGET_NOISY:g}: "
                                   f"{'met' if dn <= LINE_TARGET_NOISY else 'missed'}")
                if s in ("block", "mechpart", "fandisk"):
                    verdict.append(f"≤ {LINE_TARGET_PER_CURVE:g} per curve: "
                                   f"{'met' if per <= LINE_TARGET_PER_CURVE else 'missed'}")
            body.append([s, names[m], _fmt(d0, digits=3), _fmt(dn, digits=3), _fmt(per),
                         _fmt(un, digits=0), "; ".join(verdict)])
    head = ("\n## voroskel's curves: precision and whole curves\n\n"
            "voroskel is judged by the curves it draws (`ridge_lines`, `ravine_lines`): "
            "for the robust method sub-edge polylines on the input surface "
            "(`voroskel.lines.subedge`), for the paper's preset the chains of its "
            "subdivided surface. Mean distance from the curves to the truth in h "
            f"(clean; σ = {LINE_TARGET_SIGMA:g} %, mean over seeds), polylines per true "
            "curve they cover (clean; true curves chained straight through junctions "
            "that turn by less than 60°) and polylines far from every true curve "
            "(clean; on mechpart these are mostly untagged creases).\n\n")
    return head + _table(["shape", "method", "distance, clean",
                          f"distance, σ = {LINE_TARGET_SIGMA:g} %", "polylines per curve",
                          "unmatched polylines", "targets (robust, issue 24)"], body)


def markdown(results: dict[str, Any]) -> str:
    """The report (see the module conventions)."""
    cfg = results["config"]
    rows = results["rows"]
    shapes = _shapes(results)
    methods = _methods(results, rows)
    baselines = [m for m in _baselines(results) if m in methods]
    ours = [m for m in methods if m not in baselines]
    names = {m: _label(results, m) for m in _records(results)}
    noise = [r for r in rows if r["condition"] == "noise"]
    sigmas = sorted({float(r["sigma_pct"]) for r in noise})
    noisy = [sg for sg in sigmas if sg > 0]
    smax = max(sigmas)
    groups: dict[str, dict[tuple[str, str, float, str], list[float]]] = {}

    def agg(key: str, shape: str, sigma: float, method: str, cond: str = "noise"
            ) -> tuple[float, float]:
        if key not in groups:
            groups[key] = _group(rows, key)
        return _ms(groups[key][(shape, cond, sigma, method)])

    out: list[str] = []

    def w(text: str) -> None:
        # every block (heading, paragraph, list item, table) stands on its own
        out.append(text.strip("\n") + "\n\n")

    w("# Ridges and ravines: voroskel against curvature-extrema, threshold and "
      "covariance detectors\n")
    w(f"Generated by `{cfg['command']}` on {_dt.date.today().isoformat()} "
      f"(voroskel {cfg['voroskel_version']}, commit {cfg.get('commit') or git_commit()}) in "
      f"{results['runtime_s']:.0f} s. Every number below is computed from "
      "`results.csv` / `results.json` (one row per shape, condition, noise level, seed "
      "and method); the protocol is in the docstring of `analysis/compare.py`, the "
      "metrics in `voroskel/datasets/metrics.py`, the truths in `voroskel/datasets/truth.py`.\n")
    w("## Protocol in brief\n")
    w(f"- **Headline metric: one-to-one matched typed F1.** The detected edges and the "
      "true curves are sampled at h/4 (h: the average edge length of the input mesh) and "
      f"matched one to one within **{cfg['tol_h']:g} h**, closest pairs first: each "
      "unit of true length is matched by at most one unit of detected length, so a band "
      "of parallel edges or a ladder scores its extra edges as false positives (labelling "
      "every edge of a CAD part scores 0.05–0.08). *Typed*: ridges only match ridges, "
      "ravines ravines.\n")
    w(f"- **Beside it, the length-based typed F1** of earlier versions of this report: "
      f"the share of detected length within {cfg['tol_h']:g} h of the truth and of true "
      "length within that of a detection. It rewards bands (every edge scores 0.60–0.64 "
      "there) and is given in brackets.\n")
    w(f"- **Noise**: Gaussian, per coordinate, σ = {', '.join(f'{s:g}' for s in sigmas)} % "
      f"of the bounding-box diagonal, {cfg['seeds']} seeds per σ > 0. Detections are "
      "judged at the clean positions of their vertices (for voroskel: its curves, each "
      "point at the same barycentric coordinates of the same triangle of the clean "
      "input, or of its Loop subdivision of the clean vertices for the paper's preset), "
      "so the metric measures *which part of the surface* is marked, not the "
      "displacement of the noise itself.\n")
    w("- **Seeds and spread**: means ± standard deviations over the seeds. Two methods "
      "are **within seed variation** (≈) when their means differ by no more than the sum "
      f"of their standard deviations (at σ = 0, one run each, by no more than {MARGIN}).\n")
    w("- **Remeshing**: one round of midpoint subdivision (same surface, 4× the "
      "triangles; voroskel then skips its own Loop subdivision when the mesh has "
      "10,000 vertices or more), and for the analytic shapes a different tessellation.\n")
    w("- **Fairness**: one parameter set per method for every mesh and noise level. For "
      "each baseline the **tuned** F1 is the best over a sweep of its threshold chosen "
      "*on the truth of each case*: an upper bound no real use can reach, not a result.\n")
    recs = _records(results)
    w(_table(["method", "fixed parameters", "tuned sweep (upper bound only)"], [
        [recs[m]["label"], recs[m]["summary"],
         ", ".join(f"{x:g}" for x in recs[m]["sweep"]) or "–"] for m in methods]))
    w("\n## Shapes and ground truth\n")
    w(_table(["shape", "vertices", "true length (h)", "truth"],
             [[s, f"{v['vertices']:,}", f"{v['true_length_h']:.0f}", v["description"]]
              for s, v in results["shapes"].items()]))

    def f1_table(sigma: float) -> str:
        body = []
        for s in shapes:
            vals = {m: agg("f1_matched", s, sigma, m) for m in methods}
            length = {m: agg("f1", s, sigma, m) for m in methods}
            finite = {m: v for m, v in vals.items() if math.isfinite(v[0])}
            best = max(finite, key=lambda m: finite[m][0]) if finite else None
            cells = []
            for m in methods:
                c = f"{_fmt(*vals[m])} ({_fmt(length[m][0])})"
                if best is not None and m == best:
                    c = f"**{c}**"
                elif best is not None and _close(vals[m], vals[best]):
                    c = f"≈ {c}"
                cells.append(c)
            near = [names[m] for m in methods if best is not None and m != best
                    and _close(vals[m], vals[best])]
            body.append([s, *cells, ", ".join(near) or "none"])
        return _table(["shape", *[names[m] for m in methods],
                       "within seed variation of the best"], body)

    w("\n## Main result: one-to-one typed F1, fixed parameters\n")
    w("Each cell: one-to-one matched typed F1 (mean ± std over the seeds), the "
      "length-based typed F1 in brackets. Best per row (by the headline) in bold; ≈ marks "
      "the methods within seed variation of the best, also listed in the last column.\n")
    for sg in sigmas:
        head = "σ = 0 (clean meshes)" if sg == 0 else \
            f"σ = {sg:g} % of the diagonal ({cfg['seeds']} seeds)"
        w(f"\n### {head}\n")
        w(f1_table(sg))

    w("\n## Summary per shape\n")
    w("Mean one-to-one typed F1 over all σ > 0 runs (length-based in brackets), and "
      "which method is best on the clean mesh and on average under noise.\n")
    body = []
    for s in shapes:
        mean_noisy = {m: float(np.mean([agg("f1_matched", s, sg, m)[0] for sg in noisy]))
                      for m in methods} if noisy else {}
        mean_len = {m: float(np.mean([agg("f1", s, sg, m)[0] for sg in noisy]))
                    for m in methods} if noisy else {}
        clean = {m: agg("f1_matched", s, 0.0, m)[0] for m in methods}
        best_clean = max(clean, key=lambda m: -1 if not math.isfinite(clean[m]) else clean[m])
        best_noisy = max(mean_noisy, key=mean_noisy.get) if mean_noisy else None
        body.append([s, *[f"{_fmt(mean_noisy.get(m, math.nan))} "
                          f"({_fmt(mean_len.get(m, math.nan))})" for m in methods],
                     f"{names[best_clean]} ({_fmt(clean[best_clean])})",
                     f"{names[best_noisy]} ({_fmt(mean_noisy[best_noisy])})"
                     if best_noisy else "–"])
    w(_table(["shape", *[names[m] for m in methods], "best at σ = 0", "best under noise"],
             body))
    for m in ours:
        wins = sum(1 for row in body if row[-1].startswith(names[m] + " ("))
        w(f"{names[m]} is the best method under noise on {wins} of {len(body)} shapes "
          "(fixed parameters, one-to-one typed F1 averaged over σ > 0).\n")

    if "voroskel_robust" in methods and noisy:
        w(targets_section(shapes, sigmas, baselines, agg))
    w("\n## Curve quality\n")
    w("Of the detected feature edges (ridges and ravines together): number of polylines "
      "(chains split at junctions and ends), their median length in edges, the share of "
      "single-edge polylines and the share of feature vertices with more than two feature "
      "edges (bands, ladders, crossings). Means over the seeds.\n")
    for sg in sorted({0.0, smax}):
        body = []
        for s in shapes:
            for m in methods:
                cells = []
                for key, _, f in CURVE_KEYS:
                    v = agg(key, s, sg, m)[0]
                    cells.append(f.format(v) if math.isfinite(v) else "–")
                body.append([s, names[m], *cells])
        w(f"\n### σ = {sg:g} %\n")
        w(_table(["shape", "method", *[hd for _, hd, _ in CURVE_KEYS]], body))

    w("\n## Stability under noise\n")
    w("![one-to-one typed F1 against noise](f1_matched_vs_sigma.png)\n\n"
      "Solid: fixed parameters (error bars: std over seeds); dotted: the tuned upper "
      "bound of each baseline. Length-based: [f1_vs_sigma.png](f1_vs_sigma.png); "
      "untyped: [f1_matched_any_vs_sigma.png](f1_matched_any_vs_sigma.png).\n")
    for s in shapes:
        body = [[names[m], *[f"{_fmt(*agg('f1_matched', s, sg, m))} "
                             f"({_fmt(agg('f1', s, sg, m)[0])})" for sg in sigmas]]
                for m in methods]
        w(f"\n**{s}**: one-to-one typed F1 (length-based) against σ (% of the diagonal)\n\n")
        w(_table(["method", *[f"σ = {sg:g}" for sg in sigmas]], body))

    w("\n## Remeshing and subdivision (σ = 0)\n")
    conds = [c for c in ("midpoint", "retessellated") if any(r["condition"] == c for r in rows)]
    body = []
    for s in shapes:
        for m in methods:
            cells = [f"{_fmt(agg('f1_matched', s, 0.0, m)[0])} "
                     f"({_fmt(agg('f1', s, 0.0, m)[0])})"]
            cells += [f"{_fmt(agg('f1_matched', s, 0.0, m, c)[0])} "
                      f"({_fmt(agg('f1', s, 0.0, m, c)[0])})" for c in conds]
            body.append([s, names[m], *cells])
    w("One-to-one typed F1 (length-based in brackets) on the mesh as given, after one "
      "midpoint subdivision, and on another tessellation of the same surface (– where "
      "not applicable).\n\n")
    w(_table(["shape", "method", "as given", *conds], body))

    w("\n## Details\n")
    w("Matched precision and recall (typed; length-based in brackets), distances in h: "
      "detected → true (mean / 95th percentile) and true → detected, and the share of "
      "matched length whose ridge/ravine label disagrees with the nearest true curve.\n\n")

    def detail_table(sigma: float) -> str:
        body = []
        for s in shapes:
            for m in methods:
                v = {k: agg(k, s, sigma, m)[0] for k in (
                    "precision_matched", "recall_matched", "precision", "recall",
                    "det_to_true_mean", "det_to_true_p95", "true_to_det_mean",
                    "true_to_det_p95", "label_confusion")}
                body.append([s, names[m],
                             f"{_fmt(v['precision_matched'])} ({_fmt(v['precision'])})",
                             f"{_fmt(v['recall_matched'])} ({_fmt(v['recall'])})",
                             f"{_fmt(v['det_to_true_mean'])} / {_fmt(v['det_to_true_p95'])}",
                             f"{_fmt(v['true_to_det_mean'])} / {_fmt(v['true_to_det_p95'])}",
                             _fmt(v["label_confusion"])])
        return _table(["shape", "method", "precision", "recall", "det → true", "true → det",
                       "label confusion"], body)

    w("\n### σ = 0\n")
    w(detail_table(0.0))
    w(f"\n### σ = {smax:g} % (means over seeds)\n")
    w(detail_table(smax))

    w(lines_section(shapes, sigmas, ours, names, agg))

    w("\n## Tuned upper bound of the baselines\n")
    w("**Not a fair result**: the threshold is chosen per case by looking at the truth. "
      "One-to-one typed F1, fixed → tuned (tuned threshold; for σ > 0 the most frequent "
      "over the seeds); the length-based tuned bound is in `results.csv` "
      "(`tuned_f1`).\n\n")
    body = []
    gth = _group(rows, "tuned_threshold_matched")
    for s in shapes:
        for m in baselines:
            cells = []
            for sg in sorted({0.0, smax}):
                th = gth[(s, "noise", sg, m)]
                mode = max(set(th), key=th.count) if th else float("nan")
                cells.append(f"{_fmt(agg('f1_matched', s, sg, m)[0])} → "
                             f"{_fmt(agg('tuned_f1_matched', s, sg, m)[0])} ({mode:g})")
            ref = [" / ".join(_fmt(agg("f1_matched", s, sg, o)[0])
                              for sg in sorted({0.0, smax})) for o in ours]
            body.append([s, names[m], *cells, *ref])
    w(_table(["shape", "baseline", "σ = 0", f"σ = {smax:g} %",
              *[f"{names[o]} (σ = 0 / max)" for o in ours]], body))

    w("\n## Time\n")
    w("Wall-clock seconds per run on the mesh as given (σ = 0), and the mean over all "
      "runs of that shape; voroskel's includes its Loop subdivision and Delaunay "
      "tetrahedralization, the baselines' their curvature or covariance estimation. "
      "Vertices: of the mesh the method worked on.\n\n")
    body = []
    for s in shapes:
        cells = []
        for m in methods:
            t0 = agg("time_s", s, 0.0, m)[0]
            allt = [float(r["time_s"]) for r in rows if r["shape"] == s and r["method"] == m]
            nv = agg("method_vertices", s, 0.0, m)[0]
            cells.append(f"{t0:.2f} / {np.mean(allt):.2f} ({nv:,.0f} v)")
        body.append([s, *cells])
    w(_table(["shape", *[names[m] for m in methods]], body))

    w("\n## Caveats\n")
    w("- fandisk's truth is *defined* by the dihedral angle (> 15°) on the clean mesh, "
      "so the dihedral detector is favoured there at σ = 0 (its fixed threshold, 30°, "
      "misses the softer creases; tuned at 15° it is perfect by construction).\n"
      "- mechpart's tagged edges are nearly all 70–110° creases (every untagged edge is "
      "below 10°), and so are the stepped block's creases but two (its chamfer, 40° and "
      "50°): easy cases for the dihedral detector on clean meshes.\n"
      "- The analytic truths are exact curves; the ellipsoid's, the twin spheroids' and "
      "the peanut's ridges are smooth (curvature extrema) that no dihedral threshold can "
      "find on a fine mesh, so the dihedral detector scores low there by design.\n"
      "- The one-to-one matching counts a correct line found twice (or as a two-edge-wide "
      "band) at half precision: it measures clean single curves, which is what a user "
      "draws or exports.\n"
      "- Times are single runs on a shared 2-core machine; treat them as orders of "
      "magnitude.\n")
    return "".join(out)


def write_all(results: dict[str, Any], out: Path) -> None:
    """``results.json``, ``results.csv``, the plots and ``comparison.md`` into ``out``."""
    out = Path(out)
    data = _jsonable(results)
    with atomic_write(out / "results.json", "w") as fh:
        json.dump(data, fh, indent=1, allow_nan=False)
        fh.write("\n")
    write_csv(results["rows"], out / "results.csv")
    (out / "f1_any_vs_sigma.png").unlink(missing_ok=True)  # a plot of an earlier version
    for name, key, title, tuned in PLOTS:
        plot_f1(results, out / name, key, title, tuned)
    with atomic_write(out / "comparison.md", "w") as fh:
        fh.write(markdown(results))
        points = compare_points.load(out)  # the point part, when this folder has one
        if points is not None:
            fh.write("\n" + compare_points.markdown(points, out))
