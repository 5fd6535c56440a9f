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
import subprocess
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from voroskel.io import atomic_write

#: A baseline "beats" voroskel when its F1 is higher by more than this.
MARGIN = 0.005


def _group(rows: list[dict[str, Any]], key: str = "f1"
           ) -> dict[tuple[str, str, float, str], list[float]]:
    g: dict[tuple[str, str, float, str], list[float]] = defaultdict(list)
    for r in rows:
        g[(r["shape"], r["condition"], float(r["sigma_pct"]), r["method"])].append(
            float(r[key]) if r[key] is not None else float("nan"))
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


def plot_f1(results: dict[str, Any], path: Path, key: str = "f1",
            title: str = "typed F1") -> None:
    """F1 against σ, one panel per shape, one line per method (dotted: tuned bound)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results["rows"] if r["condition"] == "noise"]
    shapes = _shapes(results)
    g = _group(rows, key)
    gt = _group(rows, "tuned_f1")
    sigmas = sorted({float(r["sigma_pct"]) for r in rows})
    palette = ["k", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple",
               "tab:brown", "tab:pink"]
    colors = {m: palette[i % len(palette)] for i, m in enumerate(_records(results))}
    tuned = set(_baselines(results))
    fig, axes = plt.subplots(1, len(shapes), figsize=(3.2 * len(shapes), 3.2), squeeze=False,
                             sharey=True)
    for ax, shape in zip(axes[0], shapes, strict=True):
        for m in _methods(results, rows):
            ms = [_ms(g[(shape, "noise", s, m)]) for s in sigmas]
            ax.errorbar(sigmas, [a for a, _ in ms], yerr=[b for _, b in ms], color=colors[m],
                        marker="o", ms=3, lw=1.5, capsize=2, label=_label(results, m))
            if m in tuned and key == "f1":
                mt = [_ms(gt[(shape, "noise", s, m)])[0] for s in sigmas]
                ax.plot(sigmas, mt, color=colors[m], ls=":", lw=1,
                        label=f"{_label(results, m)} (tuned bound)")
        ax.set_title(shape)
        ax.set_xlabel("σ (% of bbox diagonal)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(title)
    axes[0][-1].legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.part.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def markdown(results: dict[str, Any]) -> str:
    """The report (see the module conventions)."""
    cfg = results["config"]
    rows = results["rows"]
    shapes = _shapes(results)
    methods = _methods(results, rows)
    baselines = _baselines(results)
    names = {m: _label(results, m) for m in _records(results)}
    noise = [r for r in rows if r["condition"] == "noise"]
    sigmas = sorted({float(r["sigma_pct"]) for r in noise})
    smax = max(sigmas)
    g = _group(rows)
    gt = _group(rows, "tuned_f1")
    out: list[str] = []

    def w(text: str) -> None:
        # every block (heading, paragraph, list item, table) stands on its own
        out.append(text.strip("\n") + "\n\n")

    w("# Ridges and ravines: voroskel against curvature-extrema and threshold detectors\n")
    w(f"Generated by `{cfg['command']}` on {_dt.date.today().isoformat()} "
      f"(voroskel {cfg['voroskel_version']}, commit {_git_commit()}) in "
      f"{results['runtime_s']:.0f} s. Every number below is computed from "
      "`results.csv` / `results.json` (one row per shape, condition, noise level, seed "
      "and method); the protocol is in the docstring of `analysis/compare.py`, the "
      "metrics in `analysis/metrics.py`, the truths in `analysis/truth.py`.\n")
    w("## Protocol in brief\n")
    w(f"- **Metric**: precision, recall and F1 by *length* of feature curves, a detected "
      f"point matching a true curve within **{cfg['tol_h']:g} average edge lengths** "
      "(h) of the input mesh. *Typed* F1 (the headline) matches ridges with ridges and "
      "ravines with ravines; *untyped* F1 ignores the labels.\n")
    w(f"- **Noise**: Gaussian, per coordinate, σ = {', '.join(f'{s:g}' for s in sigmas)} % "
      f"of the bounding-box diagonal, {cfg['seeds']} seeds per σ > 0. Detections are "
      "judged at the clean positions of their vertices (for voroskel: its Loop "
      "subdivision applied to the clean vertices), so the metric measures *which part "
      "of the surface* is marked, not the displacement of the noise itself.\n")
    w("- **Remeshing**: one round of midpoint subdivision (same surface, 4× the "
      "triangles; voroskel then skips its own Loop subdivision when the mesh has "
      "10,000 vertices or more), and for the analytic shapes a different tessellation.\n")
    w("- **Fairness**: one parameter set per method for every mesh and noise level: "
      "voroskel with its defaults (the paper's, Loop subdivision included); baselines "
      "with the defaults below. For each baseline the **tuned** F1 is the best over a "
      "sweep of its threshold chosen *on the truth of each case*: an upper bound no "
      "real use can reach, not a result.\n")
    recs = _records(results)
    w(_table(["method", "fixed parameters", "tuned sweep (upper bound only)"], [
        [rec["label"], rec["summary"], ", ".join(f"{x:g}" for x in rec["sweep"]) or "–"]
        for rec in recs.values()]))
    w("\n## Shapes and ground truth\n")
    w(_table(["shape", "vertices", "true length (h)", "truth"],
             [[s, f"{v['vertices']:,}", f"{v['true_length_h']:.0f}", v["description"]]
              for s, v in results["shapes"].items()]))

    def f1_table(sigma: float) -> str:
        body = []
        for s in shapes:
            vals = {m: _ms(g[(s, "noise", sigma, m)]) for m in methods}
            best = max((v[0] for v in vals.values() if math.isfinite(v[0])), default=np.nan)
            cells = []
            for m in methods:
                c = _fmt(*vals[m])
                cells.append(f"**{c}**" if math.isfinite(vals[m][0]) and
                             vals[m][0] >= best - 1e-9 else c)
            vk = vals.get("voroskel", (np.nan, np.nan))[0]
            bb = max(baselines, key=lambda m: vals.get(m, (-1.0, 0))[0]
                     if m in vals and math.isfinite(vals[m][0]) else -1.0)
            diff = vals[bb][0] - vk if bb in vals else np.nan
            verdict = (f"yes: {names[bb]} (+{diff:.2f})" if diff > MARGIN else
                       f"no ({diff:+.2f})" if math.isfinite(diff) else "–")
            body.append([s, *cells, verdict])
        return _table(["shape", *[names[m] for m in methods],
                       "a baseline beats voroskel?"], body)

    w("\n## Main result: typed F1, fixed parameters\n")
    w("Best per row in bold. The last column compares voroskel with the best baseline "
      f"of that row (a margin of more than {MARGIN} counts).\n")
    w("\n### σ = 0 (clean meshes)\n")
    w(f1_table(0.0))
    w(f"\n### σ = {smax:g} % of the diagonal (mean ± std over {cfg['seeds']} seeds)\n")
    w(f1_table(smax))
    w("\n### Every case where a baseline beats voroskel\n")
    beats = []
    for s in shapes:
        for cond, sig in sorted({(r["condition"], float(r["sigma_pct"])) for r in rows
                                 if r["shape"] == s}, key=lambda cs: (cs[0] != "noise", cs)):
            vk = _ms(g[(s, cond, sig, "voroskel")])[0]
            for m in baselines:
                b = _ms(g[(s, cond, sig, m)])[0]
                if math.isfinite(b) and math.isfinite(vk) and b > vk + MARGIN:
                    where = f"σ = {sig:g} %" if cond == "noise" else cond
                    beats.append([s, where, names[m], f"{b:.2f}", f"{vk:.2f}"])
    w(_table(["shape", "condition", "baseline", "baseline F1", "voroskel F1"], beats)
      if beats else "None: voroskel's F1 is never lower than a baseline's by more than "
      f"{MARGIN}.\n")

    w("\n## Summary per shape\n")
    w("Best method (fixed parameters) on the clean mesh and at the highest noise, and the "
      "most stable one: the highest mean typed F1 over all σ > 0 runs.\n")
    body = []
    noisy_sigmas = [sg for sg in sigmas if sg > 0]
    for s in shapes:
        def best_at(sg: float, s: str = s) -> str:
            vals = {m: _ms(g[(s, "noise", sg, m)])[0] for m in methods}
            vals = {m: v for m, v in vals.items() if math.isfinite(v)}
            if not vals:
                return "–"
            top = max(vals.values())
            tied = [names[m] for m, v in vals.items() if v >= top - 1e-9]
            return f"{' = '.join(tied)} ({top:.2f})"
        mean_noisy = {m: float(np.mean([_ms(g[(s, "noise", sg, m)])[0] for sg in noisy_sigmas]))
                      for m in methods} if noisy_sigmas else {}
        stable = max(mean_noisy, key=mean_noisy.get) if mean_noisy else None
        body.append([s, best_at(0.0), best_at(smax),
                     f"{names[stable]} ({mean_noisy[stable]:.2f})" if stable else "–",
                     _fmt(mean_noisy.get("voroskel", float("nan")))])
    w(_table(["shape", "best at σ = 0", f"best at σ = {smax:g} %", "most stable (mean F1, σ > 0)",
              "voroskel (mean F1, σ > 0)"], body))
    n_stable = sum(1 for row in body if row[3].startswith("voroskel"))
    w(f"On the paper's claim: voroskel is the most stable method on {n_stable} of "
      f"{len(body)} shapes here (fixed parameters, typed F1 averaged over σ > 0).\n")

    w("\n## Stability under noise\n")
    w("![typed F1 against noise](f1_vs_sigma.png)\n\n"
      "Solid: fixed parameters (error bars: std over seeds); dotted: the tuned upper "
      "bound of each baseline. Untyped F1: [f1_any_vs_sigma.png](f1_any_vs_sigma.png).\n")
    for s in shapes:
        body = [[names[m], *[_fmt(*_ms(g[(s, "noise", sg, m)])) for sg in sigmas]]
                for m in methods]
        w(f"\n**{s}**: typed F1 against σ (% of the diagonal)\n\n")
        w(_table(["method", *[f"σ = {sg:g}" for sg in sigmas]], body))

    w("\n## Remeshing and subdivision (σ = 0)\n")
    conds = [c for c in ("midpoint", "retessellated") if any(r["condition"] == c for r in rows)]
    body = []
    for s in shapes:
        for m in methods:
            cells = [_fmt(*_ms(g[(s, "noise", 0.0, m)]))]
            cells += [_fmt(*_ms(g[(s, c, 0.0, m)])) for c in conds]
            body.append([s, names[m], *cells])
    w("Typed F1 on the mesh as given, after one midpoint subdivision, and on another "
      "tessellation of the same analytic surface (– where not applicable).\n\n")
    w(_table(["shape", "method", "as given", *conds], body))

    w("\n## Details at σ = 0\n")
    w("Precision and recall (typed; untyped in brackets), distances in h: detected → "
      "true (mean / 95th percentile) and true → detected, and the share of matched "
      "length whose ridge/ravine label disagrees with the nearest true curve.\n\n")
    keys = ("precision", "recall", "f1", "precision_any", "recall_any", "f1_any",
            "det_to_true_mean", "det_to_true_p95", "true_to_det_mean", "true_to_det_p95",
            "label_confusion")
    gk = {k: _group(rows, k) for k in keys}

    def detail_table(sigma: float) -> str:
        body = []
        for s in shapes:
            for m in methods:
                v = {k: _ms(gk[k][(s, "noise", sigma, m)])[0] for k in keys}
                body.append([s, names[m],
                             f"{_fmt(v['precision'])} ({_fmt(v['precision_any'])})",
                             f"{_fmt(v['recall'])} ({_fmt(v['recall_any'])})",
                             f"{_fmt(v['f1'])} ({_fmt(v['f1_any'])})",
                             f"{_fmt(v['det_to_true_mean'])} / {_fmt(v['det_to_true_p95'])}",
                             f"{_fmt(v['true_to_det_mean'])} / {_fmt(v['true_to_det_p95'])}",
                             _fmt(v["label_confusion"])])
        return _table(["shape", "method", "precision", "recall", "F1", "det → true",
                       "true → det", "label confusion"], body)

    w(detail_table(0.0))
    w(f"\nThe same at σ = {smax:g} % (means over seeds):\n\n")
    w(detail_table(smax))

    w("\n## Tuned upper bound of the baselines\n")
    w("**Not a fair result**: the threshold is chosen per case by looking at the truth. "
      "Fixed → tuned typed F1 (tuned threshold; for σ > 0 the most frequent one over "
      "the seeds).\n\n")
    gth = _group(rows, "tuned_threshold")
    body = []
    for s in shapes:
        for m in [m for m in methods if m != "voroskel"]:
            cells = []
            for sg in (0.0, smax):
                th = gth[(s, "noise", sg, m)]
                mode = max(set(th), key=th.count) if th else float("nan")
                cells.append(f"{_fmt(_ms(g[(s, 'noise', sg, m)])[0])} → "
                             f"{_fmt(_ms(gt[(s, 'noise', sg, m)])[0])} ({mode:g})")
            vk = [_fmt(_ms(g[(s, "noise", sg, "voroskel")])[0]) for sg in (0.0, smax)]
            body.append([s, names[m], *cells, " / ".join(vk)])
    w(_table(["shape", "baseline", "σ = 0", f"σ = {smax:g} %", "voroskel (σ = 0 / max)"], body))

    w("\n## Time\n")
    w("Wall-clock seconds per run on the mesh as given (σ = 0), and the mean over all "
      "runs of that shape; voroskel's includes its Loop subdivision and Delaunay "
      "tetrahedralization, the baselines' their curvature estimation. Vertices: of "
      "the mesh the method worked on.\n\n")
    gtime = _group(rows, "time_s")
    gverts = _group(rows, "method_vertices")
    body = []
    for s in shapes:
        cells = []
        for m in methods:
            t0 = _ms(gtime[(s, "noise", 0.0, m)])[0]
            allt = [float(r["time_s"]) for r in rows if r["shape"] == s and r["method"] == m]
            nv = _ms(gverts[(s, "noise", 0.0, m)])[0]
            cells.append(f"{t0:.2f} / {np.mean(allt):.2f} ({nv:,.0f} v)")
        body.append([s, *cells])
    w(_table(["shape", *[names[m] for m in methods]], body))

    w("\n## Caveats\n")
    w("- fandisk's truth is *defined* by the dihedral angle (> 15°) on the clean mesh, "
      "so the dihedral detector is favoured there at σ = 0 (its fixed threshold, 30°, "
      "misses the softer creases; tuned at 15° it is perfect by construction).\n"
      "- mechpart's tagged edges are nearly all 70–110° creases (every untagged edge is "
      "below 10°): an easy case for the dihedral detector on the clean mesh.\n"
      "- The analytic truths are exact curves; the ellipsoid's and the twin spheroids' "
      "equators are smooth ridges (curvature extrema) that no dihedral threshold can "
      "find on a fine mesh, so the dihedral detector scores low there by design.\n"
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
    plot_f1(results, out / "f1_vs_sigma.png")
    plot_f1(results, out / "f1_any_vs_sigma.png", key="f1_any", title="untyped F1")
    with atomic_write(out / "comparison.md", "w") as fh:
        fh.write(markdown(results))
