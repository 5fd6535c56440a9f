"""Time every stage of voroskel and its peak memory over a size series; write a report.

    python -m analysis.bench --data ../shared/data/meshes   # writes analysis/results
    python -m analysis.bench --smoke        # a small built-in shape, to a temporary folder

The series is the closed Stanford bunny (34,817 vertices) and the Igea head (134,345)
with 0, 1 and 2 Loop rounds, for every Delaunay backend installed. Each case runs in a
process of its own (:mod:`analysis.bench.worker`) so its peak resident memory is its
own. The report (``benchmark.md``), the raw numbers (``benchmark.json``), a log-log plot
of time against vertex count per stage (``benchmark.png``) and the profile of the
139k-vertex case go to the output folder. A run that is not the whole series
(``--smoke``, fewer rounds or backends, ``--no-whole``) does not replace a full report
without ``--force``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from analysis.bench import whole as whole_process
from analysis.provenance import git_commit
from voroskel.backends import available_backends
from voroskel.pipeline import STAGES

SERIES = (("bunny_hoppe_closed.off", (0, 1, 2)), ("igea.ply", (0, 1, 2)))
ALL_STAGES = (*STAGES, "write")
PROFILE_CASE = ("bunny_hoppe_closed.off", 1)  # 139,262 vertices
CGAL_S = 0.71  # CGAL C++ Delaunay with circumcenters on that case, measured here


def run_case(mesh: Path, rounds: int, backend: str, tmp: Path, profile: Path | None = None
             ) -> dict:
    """Run one case in a subprocess; returns the worker's numbers."""
    out = tmp / f"{mesh.stem}-{rounds}-{backend}.json"
    cmd = [sys.executable, "-m", "analysis.bench.worker", str(mesh), str(rounds), backend,
           str(out)]
    if profile:
        cmd += ["--profile", str(profile)]
    subprocess.run(cmd, check=True, cwd=Path(__file__).resolve().parents[2])
    return json.loads(out.read_text())


def machine() -> dict:
    """Cores, memory, processor, Python and package versions."""
    info = {"cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform()}
    try:
        mem = Path("/proc/meminfo").read_text().split("\n")[0].split()[1]
        info["memory_gib"] = round(int(mem) / 2**20, 1)
        cpu = [ln for ln in Path("/proc/cpuinfo").read_text().splitlines()
               if ln.startswith("model name")]
        info["cpu"] = cpu[0].split(":", 1)[1].strip() if cpu else "?"
    except OSError:
        pass
    import voroskel

    info["voroskel"] = voroskel.__version__
    info["commit"] = git_commit()
    from voroskel import _native

    # the compiled kernels (voroskel/_native/*.pyx) change the seconds below, not the outputs
    built = [m for m in ("_mesh", "_poles", "_crests") if _native.built(m)]
    info["compiled kernels"] = (", ".join(built) if built and _native.enabled()
                                else "no (numpy path)")
    for pkg in ("numpy", "scipy", "openmesh", "libigl", "tetgenpy"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = "not installed"
    return info


def slopes(rows: list[dict]) -> dict[str, float]:
    """Log-log slope of time against vertex count per stage (least squares)."""
    out = {}
    n = np.array([r["vertices"] for r in rows], dtype=float)
    rounds = np.array([r["rounds"] for r in rows])
    for stage in ALL_STAGES:
        t = np.array([r["timings"].get(stage, np.nan) for r in rows], dtype=float)
        ok = np.isfinite(t) & (t > 1e-3)  # below a millisecond the clock dominates
        if stage == "subdivide":  # without a round there is nothing to time
            ok &= rounds > 0
        if ok.sum() >= 3:
            out[stage] = float(np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)[0])
    return out


def plot(rows: list[dict], path: Path) -> None:
    """Log-log time against vertices, one panel per backend, one line per stage."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    backends = sorted({r["backend"] for r in rows})
    meshes = sorted({r["mesh"] for r in rows})
    styles = ["-", ":", "--", "-."]
    colors = plt.get_cmap("tab20")(np.linspace(0, 1, len(ALL_STAGES) + 1))
    fig, axes = plt.subplots(1, len(backends), figsize=(6.5 * len(backends), 5.5),
                             squeeze=False, sharey=True)
    for ax, b in zip(axes[0], backends, strict=True):
        for mi, mesh in enumerate(meshes):
            rs = sorted((r for r in rows if r["backend"] == b and r["mesh"] == mesh),
                        key=lambda r: r["vertices"])
            n = [r["vertices"] for r in rs]
            ls = styles[mi % len(styles)]
            for si, stage in enumerate(ALL_STAGES):
                t = [max(r["timings"].get(stage, 0.0), 1e-4) for r in rs]
                ax.loglog(n, t, ls, marker="o", ms=3, color=colors[si],
                          lw=2.4 if stage == "delaunay" else 1.1,
                          label=stage if mi == 0 else None)
            ax.loglog(n, [r["total_s"] for r in rs], ls, color="k", lw=1.8,
                      label="total" if mi == 0 else None)
        for mi, mesh in enumerate(meshes):  # legend entries for the line styles
            ax.plot([], [], styles[mi % len(styles)], color="0.4", label=mesh)
        ax.set_title(f"backend {b}")
        ax.set_xlabel("vertices after subdivision")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("seconds")
    axes[0][-1].legend(fontsize=7, ncol=2, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(rows: list[dict], info: dict, profiles: dict[str, str], deterministic: dict,
           path: Path, whole: dict | None = None, floor_case: bool = False) -> None:
    """Write the Markdown report."""
    lines = ["# voroskel benchmark", "",
             "Regenerate with `python -m analysis.bench --data ../shared/data/meshes "
             "--out analysis/results` (about ten minutes; every case in its own process).",
             "", f"Made from commit {info.get('commit', 'unknown')} of voroskel "
             f"{info.get('voroskel', '?')} on {time.strftime('%Y-%m-%d')}.",
             "", "## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in info.items()]
    lines.append("")
    if whole:
        lines += whole_process.report_lines(whole, floor_case)
    lines += ["## Seconds per stage, in process", "",
              "The paper's recipe (`--preset paper`: Laplacian smoothing on, distance filter "
              "on; the robust method is timed from files above), outputs written "
              "to a temporary folder (`write`). The stages from `skeleton` to `distance "
              "filter` run for the inner and outer skeleton in two threads at once: their "
              "times are summed over both, so the columns can add up to more than the "
              "wall-clock `total`. Peak = peak resident memory of the process.",
              ""]
    head = ["mesh", "rounds", "backend", "vertices", "tets", *ALL_STAGES, "total",
            "non-Delaunay / Delaunay", "peak MB"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        t = r["timings"]
        other = r["total_s"] - t["delaunay"]  # wall clock: two stages overlap
        cells = [r["mesh"], str(r["rounds"]), r["backend"], f"{r['vertices']:,}",
                 f"{r['tetrahedra']:,}", *(f"{t.get(s, 0.0):.2f}" for s in ALL_STAGES),
                 f"{r['total_s']:.2f}", f"{other / t['delaunay']:.2f}",
                 f"{r['peak_mb']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Scaling", "",
              "Log-log slope of time against vertex count (1 = linear), over the six "
              "sizes of each backend:", ""]
    backends = sorted({r["backend"] for r in rows})
    per = {b: slopes([r for r in rows if r["backend"] == b]) for b in backends}
    lines += ["| stage | " + " | ".join(backends) + " |", "|---|" + "---|" * len(backends)]
    for stage in ALL_STAGES:
        lines.append(f"| {stage} | " + " | ".join(
            f"{per[b][stage]:.2f}" if stage in per[b] else "-" for b in backends) + " |")
    lines += ["", "![time against vertices](benchmark.png)", "",
              "## In-process numbers and the size targets", ""]
    name, k = PROFILE_CASE
    for r in rows:
        if r["mesh"] == name and r["rounds"] == k:
            t = r["timings"]
            other = r["total_s"] - t["delaunay"]  # wall clock: two stages overlap
            lines.append(
                f"- {r['backend']}, bunny after one round subdivided in memory "
                f"({r['vertices']:,} vertices): Delaunay {t['delaunay']:.2f} s, everything "
                f"else together {other:.2f} s ({other / t['delaunay']:.2f} of it), total "
                f"{r['total_s']:.2f} s = {r['total_s'] / CGAL_S:.1f}x CGAL's {CGAL_S} s, "
                f"peak {r['peak_mb']:.0f} MB.")
    big = [r for r in rows if r["vertices"] > 1_500_000]
    for r in big:
        fast = r["backend"] == "tetgen"
        verdict = ("met" if r["total_s"] <= 25 and r["peak_mb"] <= 2048 else "**missed**")
        lines.append(f"- {r['backend']}, {r['mesh']} after {r['rounds']} rounds "
                     f"({r['vertices']:,} vertices): {r['total_s']:.1f} s, peak "
                     f"{r['peak_mb'] / 1024:.2f} GB, "
                     f"{r['peak_mb'] * 2**20 / r['vertices']:.0f} bytes per vertex"
                     + (f" (target ≤ 25 s and ≤ 2 GB: {verdict})." if fast else "."))
    sl = {b: slopes([r for r in rows if r["backend"] == b]) for b in backends}
    for b, per_stage in sl.items():
        worst = max((s for s in per_stage if s != "delaunay"), key=per_stage.get,
                    default=None)
        if worst:
            lines.append(f"- {b}: steepest non-Delaunay stage {worst}, slope "
                         f"{per_stage[worst]:.2f} (target ≤ 1.1: "
                         f"{'met' if per_stage[worst] <= 1.1 else '**missed**'}).")
    lines += ["", "## Determinism", ""]
    lines += [f"- {b}: two runs of the same case gave "
              f"{'identical' if same else 'DIFFERENT'} poles and features (SHA-256 of the "
              "arrays)." for b, same in deterministic.items()]
    for b, text in profiles.items():
        lines += ["", f"## Profile of the 139k case, backend {b} (cProfile, by own time)", "",
                  "```", *text.strip().splitlines()[:40], "```"]
    path.write_text("\n".join(lines) + "\n")


def smoke_mesh(tmp: Path) -> Path:
    """A small built-in shape written as OFF, for the smoke run."""
    from voroskel.datasets.shapes import demo_shape

    V, F = demo_shape(3)
    p = tmp / "blob.off"
    rows = [f"{x:.17g} {y:.17g} {z:.17g}" for x, y, z in V]
    rows += [f"3 {a} {b} {c}" for a, b, c in F]
    p.write_text(f"OFF\n{len(V)} {len(F)} 0\n" + "\n".join(rows) + "\n")
    return p


#: Where the full run writes (the committed report), relative to the working folder.
DEFAULT_OUT = Path("analysis/results")
#: Largest Loop round count of the full series.
MAX_ROUNDS = max(max(rounds) for _, rounds in SERIES)


def holds_full_report(folder: Path) -> bool:
    """Whether ``folder`` holds the report of a full benchmark (by ``benchmark.json``).

    A report says so in its ``run`` record; one written before that record existed is
    full when it timed a mesh other than the smoke run's blob.
    """
    path = folder / "benchmark.json"
    if not path.is_file():
        return False
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if "run" in data:
            return bool(data["run"]["full"])
        return any(c["mesh"] != "blob.off" for c in data["cases"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return True  # a benchmark.json we cannot read is still someone's result: keep it


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the series, write the report."""
    ap = argparse.ArgumentParser(prog="python -m analysis.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    env = os.environ.get("VOROSKEL_DATA")
    ap.add_argument("--data", default=env,
                    help="folder of the real meshes (default: $VOROSKEL_DATA, "
                         f"{'now ' + env if env else 'not set'})")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"report folder (default: {DEFAULT_OUT}; with --smoke a new "
                         "temporary folder, printed)")
    ap.add_argument("--backends", nargs="*", default=None,
                    help="backends to run (default: all installed: "
                         f"{' '.join(available_backends())})")
    ap.add_argument("--max-rounds", type=int, default=MAX_ROUNDS,
                    help=f"largest Loop round count (default: {MAX_ROUNDS})")
    ap.add_argument("--smoke", action="store_true",
                    help="a quick run on a small built-in shape, no data needed "
                         "(default: off)")
    ap.add_argument("--no-whole", action="store_true",
                    help="skip the whole-process runs from files (default: off)")
    ap.add_argument("--repeats", type=int, default=4,
                    help="whole-process runs per case, the fastest kept (these VMs vary by "
                         "a quarter between runs) (default: 4)")
    ap.add_argument("--force", action="store_true",
                    help="let a partial run (--smoke, fewer rounds or backends, --no-whole) "
                         "replace the full report in OUT (default: off)")
    a = ap.parse_args(argv)
    backends = a.backends or available_backends()
    if not a.smoke:
        missing = ([] if not a.data else
                   [m for m, _ in SERIES if not (Path(a.data) / m).is_file()])
        if not a.data or missing:
            print("analysis.bench: error: " + (
                "give --data DIR or set VOROSKEL_DATA (or use --smoke)" if not a.data
                else f"data folder {a.data} has no {', '.join(missing)}"), file=sys.stderr)
            return 2
    full = (not a.smoke and a.max_rounds >= MAX_ROUNDS and not a.no_whole
            and set(backends) >= set(available_backends()))
    if a.out is not None:
        out = a.out
    elif a.smoke:  # a small run never lands on the committed report by default
        out = Path(tempfile.mkdtemp(prefix="voroskel-bench-smoke-"))
        print(f"--smoke without --out: writing to {out}", file=sys.stderr, flush=True)
    else:
        out = DEFAULT_OUT
    if not full and not a.force and holds_full_report(out):
        why = "--smoke" if a.smoke else "fewer rounds or backends, or --no-whole"
        print(f"analysis.bench: error: {out} holds the full report; a partial run ({why}) "
              "does not replace it: give another --out, or --force", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    profiles: dict[str, str] = {}
    deterministic: dict[str, bool] = {}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        if a.smoke:
            series = [(smoke_mesh(tmp), (0, 1, 2))]
        else:
            series = [(Path(a.data) / m, rs) for m, rs in SERIES]
        t_all = time.perf_counter()
        for mesh, rounds in series:
            for k in rounds:
                if k > a.max_rounds:
                    continue
                for b in backends:
                    print(f"[{time.perf_counter() - t_all:7.1f} s] {mesh.name}, {k} rounds, "
                          f"backend {b}", file=sys.stderr, flush=True)
                    rows.append(run_case(mesh, k, b, tmp))
                    if (mesh.name, k) == PROFILE_CASE:  # profiled in a run of its own
                        prof = tmp / f"profile-{b}.txt"
                        run_case(mesh, k, b, tmp, prof)
                        profiles[b] = prof.read_text()
        whole = None
        if not a.no_whole:
            from voroskel.mesh.read import read_mesh_arrays
            from voroskel.mesh.subdivision import loop_subdivide_arrays

            if a.smoke:
                V, F = read_mesh_arrays(series[0][0])
                stem = "blob"
            else:  # the bunny after one Loop round: 139,262 vertices, dense already
                V, F = loop_subdivide_arrays(*read_mesh_arrays(Path(a.data) / PROFILE_CASE[0]),
                                             PROFILE_CASE[1])
                stem = "bunny1"
            print(f"[{time.perf_counter() - t_all:7.1f} s] whole process from files, "
                  f"{len(V):,} vertices", file=sys.stderr, flush=True)
            whole = whole_process.run_series(V, F, backends, stem, a.repeats)
        first = series[0][0]
        for b in backends:  # the smallest case once more: same output?
            again = run_case(first, 0, b, tmp)
            ref = next(r for r in rows if r["backend"] == b and r["rounds"] == 0
                       and r["mesh"] == first.name)
            deterministic[b] = again["output_sha256"] == ref["output_sha256"]
    info = machine()
    run = {"full": full, "smoke": a.smoke, "max_rounds": a.max_rounds, "backends": backends,
           "whole": not a.no_whole}
    (out / "benchmark.json").write_text(json.dumps({"machine": info, "run": run, "cases": rows,
                                                    "deterministic": deterministic,
                                                    "whole_process": whole}, indent=1))
    plot(rows, out / "benchmark.png")
    report(rows, info, profiles, deterministic, out / "benchmark.md", whole,
           floor_case=not a.smoke)
    print(f"report written to {out / 'benchmark.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
