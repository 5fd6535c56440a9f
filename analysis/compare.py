"""Compare voroskel's ridges and ravines with curvature-extrema and threshold detectors.

Run ``python -m analysis.compare --data DIR`` (``--data`` defaults to ``$VOROSKEL_DATA``;
without a data folder only the analytic shapes run); the full run writes to
``analysis/results``. ``--quick`` runs a small version on one built-in shape (what the
test suite does) into a new temporary folder, or into ``--out DIR``. A run that is not
the full protocol (``--quick``, no data, other noise levels, seeds or tolerance) does
not replace a full report without ``--force``. It writes ``comparison.md`` (tables and
plots), ``results.csv`` and ``results.json`` (one row per shape, condition, noise
level, seed and method) and the PNG plots.

The **point-cloud part** (:mod:`analysis.compare_points`; ``--part points`` runs it
alone, ``--points DIR`` or ``$VOROSKEL_POINTS`` names the PCED benchmark folder) runs
the same noise sweep on point clouds sampled from the analytic shapes and scores
voroskel and our point detectors on the PCEDNet ABC benchmark against the published
methods' stored labels; its section closes ``comparison.md``.

Protocol
--------
* **Shapes and truth**: :mod:`voroskel.datasets.truth` (analytic shapes whose ridges are known
  in closed form: ellipsoid, lens, twin spheroids, peanut; the stepped block, a CAD-like
  solid of analytic pieces, with even and with uneven triangles; mechpart's tagged
  sharp edges; fandisk's creases).
* **Conditions**: Gaussian noise added to every vertex coordinate with standard
  deviation ``σ`` (in percent of the bounding-box diagonal; :data:`SIGMAS`), for
  :data:`SEEDS` seeds (``σ = 0`` once); one round of midpoint subdivision
  (``igl.upsample``: the same surface, four times the triangles); for the analytic
  shapes, a different tessellation of the same surface.
* **Judging noisy detections**: noise moves vertices, not indices, so every detected
  edge is judged where its vertices are on the *clean* surface (the truth's); for
  voroskel, which Loop-subdivides small meshes, the same subdivision applied to the
  clean vertices gives the clean position of every vertex of its surface (checked on
  every run; the row says ``judged_by`` which way it went). voroskel is judged by its
  curves (``ridge_lines``, ``ravine_lines``; 0.5+: sub-edge points on the input
  surface for the robust method): every point at the same barycentric coordinates of
  the same triangle of the clean mesh. The metric measures which part of the surface a
  method marks, not the noise displacement itself.
* **Metrics**: :mod:`voroskel.datasets.metrics`, tolerance :data:`TOL` average edge lengths of
  the input mesh. The headline is the one-to-one matched typed F1 (``f1_matched``:
  each unit of true length matched by at most one unit of detected length, closest
  pairs first, ridges only with ridges, ravines with ravines), which a band of
  parallel edges cannot game; the length-based F1 (``f1``) stands beside it, with the
  curve-quality measures of every detection (polylines, median length, single-edge
  and branching shares).
* **Fairness**: every method runs with one parameter set for all shapes and noise
  levels: voroskel once per preset, each with that preset's fixed parameters (its
  default, the robust method, and ``--preset paper``, the paper's recipe with Loop
  subdivision to 10,000 vertices), each baseline of :data:`voroskel.baselines.DETECTORS`
  with its record's default threshold. For each baseline the best F1 (matched and
  length-based, each maximised on its own) over the sweep of its record, chosen on the
  truth of each case, is reported too, as an upper bound that no real use can reach.
* **Time**: wall-clock seconds of each method on each mesh (same machine, one core
  busy per method, other jobs possibly running).
"""

# ruff: noqa: RUF001  (the report is written with σ, ×, – and − on purpose)

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import igl
import numpy as np

import voroskel
from analysis.provenance import git_commit
from voroskel.backends import resolve_backend
from voroskel.baselines import DETECTORS, Detector, common
from voroskel.datasets import truth as truths
from voroskel.datasets.metrics import Evaluator, Truth, curve_counts
from voroskel.lines.polyline import as_edges
from voroskel.mesh.adjacency import Topology
from voroskel.mesh.orientation import bbox_diagonal
from voroskel.presets import PRESETS

#: Noise levels, percent of the bounding-box diagonal (per-coordinate std).
SIGMAS = (0.0, 0.1, 0.25, 0.5, 1.0)
#: Seeds per non-zero noise level.
SEEDS = 3
#: The small run (``--quick``, the test suite): one built-in shape, two noise levels.
QUICK_SIGMAS = (0.0, 0.5)
QUICK_SEEDS = 1
#: Matching tolerance, in average edge lengths of the input mesh.
TOL = 2.0
#: voroskel's methods: one per preset (``voroskel.presets.PRESETS``), paper first.
VOROSKEL_METHODS = {f"voroskel_{name}": name
                    for name in sorted(PRESETS, key=lambda n: n != "paper")}
#: Every method of the comparison: voroskel's, then the baselines of the registry.
METHODS = (*VOROSKEL_METHODS, *DETECTORS)


def voroskel_summary(params: voroskel.Params) -> str:
    """voroskel's fixed parameters in words, read from ``params``."""
    if params.method == "robust":
        sub = (f"Loop subdivision to ≥ {params.min_vertices:,} vertices for the skeletons; "
               if params.subdivide is None else "")
        return (f"{sub}ridges and ravines by the robust method on the input mesh "
                "(voroskel.robust: noise estimated from the mesh, creases by PCA normal "
                "voting and a wedge fit, exact dihedral creases on clean meshes, crests by "
                "noise-adapted curvature fits, clean curves), one fixed parameter set")
    strong, weak = params.resolved_percentiles()
    backend = resolve_backend(params.backend)
    if backend != params.backend:
        backend = f"{params.backend} ({backend})"
    smooth = (f"{params.smooth_iterations} smoothing iterations (step {params.smooth_step:g}, "
              f"{params.smooth_weights} weights)" if params.smoothing else "no smoothing")
    dist = (f"distance filter {params.inner_distance_percentile:g}/"
            f"{params.outer_distance_percentile:g} %" if params.distance_filter
            else "no distance filter")
    return (f"Loop subdivision to ≥ {params.min_vertices:,} vertices, {smooth}, hysteresis "
            f"T{strong:g}%/T{weak:g}%, {dist}, backend {backend}")


def method_records(params: voroskel.Params) -> dict[str, dict[str, Any]]:
    """Label, fixed parameters and sweep of every method, as the report needs them."""
    out: dict[str, dict[str, Any]] = {}
    for method, preset in VOROSKEL_METHODS.items():
        p = voroskel.Params.preset(preset, **{k: v for k, v in params.to_dict().items()
                                              if k in ("backend",)})
        out[method] = {"label": f"voroskel ({preset})", "summary": voroskel_summary(p),
                       "threshold_name": "", "default": None, "sweep": [],
                       "params": p.to_dict()}
    for name, det in DETECTORS.items():
        out[name] = {"label": det.label, "summary": det.summary,
                     "threshold_name": det.threshold_name, "default": det.default,
                     "sweep": list(det.sweep), "params": dict(det.params)}
    return out


@dataclass
class Shape:
    """A mesh with its truth, and how to build other tessellations of the same surface."""

    name: str
    V: np.ndarray
    F: np.ndarray
    truth: Truth
    retessellate: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None


@dataclass
class Case:
    """One input to every method: a mesh, where its vertices are judged, and its truth."""

    shape: str
    condition: str  # 'noise', 'midpoint', 'retessellated'
    sigma_pct: float
    seed: int
    V: np.ndarray
    F: np.ndarray
    V_judge: np.ndarray
    truth: Truth


def load_shapes(data: Path | None, quick: bool = False) -> list[Shape]:
    """The benchmark shapes: analytic ones always, the CAD meshes when ``data`` is given."""
    if quick:
        V, F, t = truths.lens_case(n_rings=12, n_around=48)
        return [Shape("lens", V, F, t, lambda: truths.lens_case(n_rings=15, n_around=40)[:2])]
    out = []
    V, F, t = truths.ellipsoid_case(level=4, seed=3)
    out.append(Shape("ellipsoid", V, F, t,
                     lambda: truths.ellipsoid_case(level=4, seed=11)[:2]))
    V, F, t = truths.lens_case()
    out.append(Shape("lens", V, F, t, lambda: truths.lens_case(n_rings=31, n_around=80)[:2]))
    V, F, t = truths.twin_case()
    out.append(Shape("twin", V, F, t, lambda: truths.twin_case(n_rings=41, n_around=80)[:2]))
    V, F, t = truths.peanut_case()
    out.append(Shape("peanut", V, F, t, truths.peanut_retessellated))
    V, F, t = truths.block_case()
    out.append(Shape("block", V, F, t, truths.block_retessellated))
    V, F, t = truths.block_case(irregular=True)
    out.append(Shape("block_irregular", V, F, t,
                     lambda: truths.block_retessellated(irregular=True)))
    if data is not None:
        for fn in (truths.mechpart_case, truths.fandisk_case):
            V, F, t = fn(data)
            out.append(Shape(t.name, V, F, t))
    return out


def cases(shape: Shape, sigmas: tuple[float, ...], seeds: int) -> Iterator[Case]:
    """Noisy copies, the midpoint-subdivided mesh and another tessellation of a shape."""
    diag = bbox_diagonal(shape.V)
    for sigma in sigmas:
        for seed in range(seeds if sigma > 0 else 1):
            rng = np.random.default_rng(1000 * seed + 7)
            V = shape.V + rng.normal(size=shape.V.shape) * (sigma / 100.0 * diag)
            yield Case(shape.name, "noise", sigma, seed, V, shape.F, shape.V, shape.truth)
    Vu, Fu = igl.upsample(shape.V, shape.F)
    Vu, Fu = np.asarray(Vu, dtype=np.float64), np.asarray(Fu, dtype=np.int64)
    yield Case(shape.name, "midpoint", 0.0, 0, Vu, Fu, Vu, shape.truth)
    if shape.retessellate is not None:
        Vr, Fr = shape.retessellate()
        yield Case(shape.name, "retessellated", 0.0, 0, Vr, Fr, Vr, shape.truth)


def voroskel_judge_positions(result: voroskel.Result, case: Case) -> tuple[np.ndarray, str]:
    """Clean positions of voroskel's surface vertices, and how they were found.

    libigl's Loop subdivision, which voroskel uses, keeps the input's vertices first
    and is linear in the positions: subdividing the clean vertices with the same
    triangles gives the clean counterpart of every subdivided vertex. We check that
    subdividing the actual input reproduces voroskel's surface; if not (a repair
    changed the mesh), its own positions are used.
    """
    own = np.array(result.vertices)
    rounds = int(result.stats.get("subdivision_rounds", 0))
    if rounds:
        expect = np.asarray(igl.loop(case.V, case.F, rounds)[0])
    else:
        expect = case.V
    diag = bbox_diagonal(case.V)
    if expect.shape == own.shape and np.abs(expect - own).max() <= 1e-9 * diag:
        if case.V_judge is case.V:
            return own, "own"
        judge = np.asarray(igl.loop(case.V_judge, case.F, rounds)[0]) if rounds \
            else case.V_judge
        return judge, "clean (loop of clean vertices)" if rounds else "clean"
    return own, "own (mesh changed by repair)"


def voroskel_lines(result: voroskel.Result, case: Case
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str,
                              list[np.ndarray]]:
    """voroskel's curves (:attr:`voroskel.Result.ridge_lines` and ``ravine_lines``) as
    segments judged on the clean surface: every point at the same barycentric
    coordinates of the same triangle of the clean mesh.

    The robust method's curves lie on the repaired input: when the repair kept the
    vertices (checked), the clean input with the result's triangles is that surface
    without noise; the paper's lie on its processed surface, whose clean counterpart
    :func:`voroskel_judge_positions` gives.

    Returns
    -------
    P, edges, ridge, ravine, how, placed
        :func:`voroskel.lines.polyline.as_edges` of the placed curves, how they were
        placed, and each curve's placed points.
    """
    lines = [*result.ridge_lines, *result.ravine_lines]
    if result.lines_on == "input":
        own = np.asarray(result.line_vertices)
        diag = bbox_diagonal(case.V)
        if own.shape == case.V.shape and np.abs(own - case.V).max() <= 1e-9 * diag:
            how = "own" if case.V_judge is case.V else "clean (same triangle, same barycentric)"
            judge = case.V_judge
        else:
            judge, how = own, "own (mesh changed by repair)"
        F = np.asarray(result.line_faces)
    else:
        judge, how = voroskel_judge_positions(result, case)
        F = np.asarray(result.faces)
    placed = [line.placed(judge, F) for line in lines]
    P, E, ridge, ravine = as_edges(lines, placed)
    return P, E, ridge, ravine, how, placed


def _row(case: Case, method: str) -> dict[str, Any]:
    return {"shape": case.shape, "condition": case.condition, "sigma_pct": case.sigma_pct,
            "seed": case.seed, "method": method, "input_vertices": len(case.V)}


def run_case(case: Case, tol: float = TOL) -> list[dict[str, Any]]:
    """Every method on one case: its scores, tuned upper bound and time."""
    rows = []
    for method, preset in VOROSKEL_METHODS.items():  # each preset, fixed parameters
        t0 = time.perf_counter()
        res = voroskel.extract((case.V, case.F), voroskel.Params.preset(preset))
        dt = time.perf_counter() - t0
        feat = common.from_voroskel(res, dt)
        P, E, ridge, ravine, how, placed = voroskel_lines(res, case)
        ev = Evaluator(case.truth, P, E, tol)
        row = _row(case, method)
        row.update(ev.evaluate(ridge, ravine))
        row.update(curve_counts(case.truth, placed, tol))
        row.update(time_s=dt, method_vertices=len(feat.V), judged_by=how,
                   threshold_name="", threshold=float("nan"), tuned_f1=float("nan"),
                   tuned_threshold=float("nan"), tuned_f1_matched=float("nan"),
                   tuned_threshold_matched=float("nan"), **feat.counts())
        robust = res.stats.get("robust", {})
        row.update(noise_sigma_over_h=robust.get("noise_sigma_over_h", float("nan")))
        rows.append(row)
        del res
    # the baselines on the input mesh; one evaluator per edge set (they share one)
    evaluators: dict[bytes, Evaluator] = {}
    mesh = Topology.from_arrays(case.V, case.F)  # one adjacency, shared by every detector
    for det in DETECTORS.values():
        t0 = time.perf_counter()
        prep = det.prepare(mesh)
        feat = prep.select(det.default)
        dt = time.perf_counter() - t0
        key = np.ascontiguousarray(prep.edges).tobytes()
        if key not in evaluators:
            evaluators[key] = Evaluator(case.truth, case.V_judge, prep.edges, tol)
        ev = evaluators[key]
        sweep = []
        for t in det.sweep:
            masks = prep.masks(t)
            sweep.append((t, ev.scores(*masks)["f1"], ev.matched_scores(*masks)["f1_matched"]))
        rows.append(_baseline_row(case, det, feat, ev, dt, sweep))
    return rows


def _baseline_row(case: Case, det: Detector, feat: common.Features, ev: Evaluator, dt: float,
                  sweep: list[tuple[float, float, float]]) -> dict[str, Any]:
    row = _row(case, det.name)
    row.update(ev.evaluate(feat.ridge, feat.ravine))
    best_t, best_f1, _ = max(sweep, key=lambda s: s[1])
    best_tm, _, best_f1m = max(sweep, key=lambda s: s[2])
    row.update(time_s=dt, method_vertices=len(feat.V), judged_by="clean"
               if case.V_judge is not case.V else "own",
               threshold_name=det.threshold_name, threshold=float(det.default),
               tuned_f1=float(best_f1), tuned_threshold=float(best_t),
               tuned_f1_matched=float(best_f1m), tuned_threshold_matched=float(best_tm),
               **feat.counts())
    return row


def run(out: Path, data: Path | None, quick: bool = False,
        sigmas: tuple[float, ...] | None = None, seeds: int | None = None, tol: float = TOL,
        log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the whole comparison and write the report, CSV, JSON and plots to ``out``.

    ``sigmas`` and ``seeds`` default to :data:`SIGMAS`, :data:`SEEDS` (or the
    ``QUICK_*`` values with ``quick``).

    Returns
    -------
    dict
        What ``results.json`` holds: ``config``, ``shapes``, ``rows``, ``runtime_s``.
    """
    from analysis import report

    t_start = time.perf_counter()
    sigmas = tuple(sigmas) if sigmas is not None else (QUICK_SIGMAS if quick else SIGMAS)
    seeds = int(seeds) if seeds is not None else (QUICK_SEEDS if quick else SEEDS)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    shapes = load_shapes(data, quick)
    all_cases = [c for s in shapes for c in cases(s, sigmas, seeds)]
    log(f"{len(shapes)} shapes, {len(all_cases)} cases, {len(METHODS)} methods -> {out}")
    rows: list[dict[str, Any]] = []
    for k, case in enumerate(all_cases, 1):
        t0 = time.perf_counter()
        case_rows = run_case(case, tol)
        rows += case_rows
        summary = "  ".join(f"{r['method']} {r['f1_matched']:.2f}/{r['f1']:.2f}"
                            for r in case_rows)
        log(f"[{k:3d}/{len(all_cases)}] {case.shape:9s} {case.condition:13s} "
            f"σ={case.sigma_pct:.2f}% seed {case.seed}: F1 matched/length {summary}  "
            f"({time.perf_counter() - t0:.1f} s)")
    results = {
        "config": {
            "command": "python -m analysis.compare" + (" --quick" if quick else ""),
            "data": str(data) if data is not None else None,
            "sigmas_pct": list(sigmas), "seeds": seeds, "tol_h": tol, "quick": quick,
            "methods": method_records(voroskel.Params()),
            "voroskel_version": voroskel.__version__,
            "commit": git_commit(),  # when the run starts: the code that made the rows
        },
        "shapes": {s.name: {"description": s.truth.description, "vertices": len(s.V),
                            "faces": len(s.F), "h": s.truth.h,
                            "true_length_h": s.truth.length() / s.truth.h}
                   for s in shapes},
        "rows": rows,
    }
    results["runtime_s"] = time.perf_counter() - t_start
    report.write_all(results, out)
    log(f"wrote {out / 'comparison.md'} in {results['runtime_s']:.0f} s")
    return results


#: Where the full run writes (the committed report), relative to the working folder.
DEFAULT_OUT = Path("analysis/results")


def is_full_protocol(config: dict[str, Any]) -> bool:
    """Whether a run's ``config`` (as in ``results.json``) is the whole comparison.

    The whole comparison is every shape (a data folder given), :data:`SIGMAS`,
    :data:`SEEDS` and :data:`TOL`; ``--quick`` or any other choice is a partial run.
    """
    return (not config.get("quick", False) and config.get("data") is not None
            and [float(x) for x in config.get("sigmas_pct", ())] == list(SIGMAS)
            and config.get("seeds") == SEEDS and config.get("tol_h") == TOL)


def holds_full_report(folder: Path) -> bool:
    """Whether ``folder`` holds the report of a full run (by its ``results.json``)."""
    path = folder / "results.json"
    if not path.is_file():
        return False
    try:
        return is_full_protocol(json.loads(path.read_text(encoding="utf-8"))["config"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return True  # a results.json we cannot read is still someone's result: keep it


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m analysis.compare [--data DIR] [--out DIR] [--quick]``."""
    p = argparse.ArgumentParser(prog="python -m analysis.compare", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    env = os.environ.get("VOROSKEL_DATA")
    p.add_argument("--data", default=env,
                   help="folder of the real meshes (default: $VOROSKEL_DATA, "
                        f"{'now ' + env if env else 'not set'}); without it only the "
                        "analytic shapes run")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output folder (default: {DEFAULT_OUT}; with --quick a new "
                        "temporary folder, printed)")
    p.add_argument("--quick", action="store_true",
                   help="small run on one built-in shape, no data needed (default: off)")
    p.add_argument("--seeds", type=int, default=None,
                   help=f"seeds per noise level (default: {SEEDS}; {QUICK_SEEDS} with --quick)")
    p.add_argument("--sigmas", type=float, nargs="+", default=None,
                   help="noise levels in percent of the bounding-box diagonal (default: "
                        f"{' '.join(map(str, SIGMAS))}; {' '.join(map(str, QUICK_SIGMAS))} "
                        "with --quick)")
    p.add_argument("--tol", type=float, default=TOL,
                   help=f"matching tolerance in average edge lengths (default: {TOL:g})")
    penv = os.environ.get("VOROSKEL_POINTS")
    p.add_argument("--points", default=penv,
                   help="folder of the PCED point benchmark (default: $VOROSKEL_POINTS, "
                        f"{'now ' + penv if penv else 'not set'}); without it the point "
                        "part runs the sampled analytic shapes only")
    p.add_argument("--part", choices=("all", "meshes", "points"), default="all",
                   help="run the mesh part, the point-cloud part or both (default: all); "
                        "one part alone keeps the other's stored results in OUT and "
                        "rewrites comparison.md from both")
    p.add_argument("--rewrite", action="store_true",
                   help="only rewrite the report and plots from OUT/results.json "
                        "(default: off)")
    p.add_argument("--force", action="store_true",
                   help="let a partial run (--quick, no data, other --sigmas, --seeds or "
                        "--tol) replace the full report in OUT (default: off)")
    a = p.parse_args(argv)
    if a.rewrite:
        from analysis import report

        out = a.out or DEFAULT_OUT
        try:
            results = json.loads((out / "results.json").read_text())
        except (OSError, ValueError) as exc:
            print(f"analysis.compare: error: cannot read {out / 'results.json'}: {exc}",
                  file=sys.stderr)
            return 2
        report.write_all(results, out)
        print(f"rewrote {out / 'comparison.md'}")
        return 0
    data = Path(a.data) if a.data and not a.quick else None
    if data is not None and not data.is_dir():
        print(f"analysis.compare: error: data folder {data} does not exist", file=sys.stderr)
        return 2
    sigmas = tuple(a.sigmas) if a.sigmas else None
    full = is_full_protocol({"quick": a.quick, "data": data,
                             "sigmas_pct": sigmas or SIGMAS,
                             "seeds": SEEDS if a.seeds is None else a.seeds,
                             "tol_h": a.tol})
    if a.out is not None:
        out = a.out
    elif a.quick:  # a small run never lands on the committed report by default
        out = Path(tempfile.mkdtemp(prefix="voroskel-compare-quick-"))
        print(f"--quick without --out: writing to {out}", flush=True)
    else:
        out = DEFAULT_OUT
    if not full and not a.force and holds_full_report(out):
        why = ("--quick" if a.quick else "no data folder (analytic shapes only)"
               if data is None else "other --sigmas, --seeds or --tol")
        print(f"analysis.compare: error: {out} holds the full report; a partial run "
              f"({why}) does not replace it: give another --out, or --force",
              file=sys.stderr)
        return 2
    points = Path(a.points) if a.points and not a.quick else None
    if points is not None and not points.is_dir():
        print(f"analysis.compare: error: point benchmark folder {points} does not exist",
              file=sys.stderr)
        return 2
    log = lambda s: print(s, flush=True)  # noqa: E731
    seeds = a.seeds if a.seeds is not None else (QUICK_SEEDS if a.quick else SEEDS)
    psigmas = sigmas or (QUICK_SIGMAS if a.quick else SIGMAS)
    if a.part in ("all", "points"):
        from analysis import compare_points

        try:
            compare_points.run(out, points, a.quick, psigmas, seeds, a.tol, log=log)
        except voroskel.InputError as exc:
            print(f"analysis.compare: error: {exc}", file=sys.stderr)
            return 2
    if a.part in ("all", "meshes"):
        run(out, data, a.quick, sigmas, a.seeds, a.tol, log=log)
    else:
        from analysis import report

        try:
            results = json.loads((out / "results.json").read_text())
        except (OSError, ValueError):
            print(f"wrote the point part to {out}; no mesh results.json there, so no "
                  "comparison.md", flush=True)
            return 0
        report.write_all(results, out)
        print(f"rewrote {out / 'comparison.md'} with the point part", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
