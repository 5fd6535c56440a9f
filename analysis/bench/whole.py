"""What a user runs, timed: ``voroskel extract FILE -o OUT`` as a process of its own.

The in-process series (:mod:`analysis.bench.worker`) times the pipeline on meshes it
subdivides in memory. A user starts from a file that is often dense already; this
module writes one dense mesh in the formats users have (ASCII OFF, binary PLY, OBJ),
runs the command line on each as a fresh process, per backend and per method, and
takes the wall-clock time and peak resident memory of that process (``os.wait4``)
together with the stage times it wrote to ``summary.json``. Start-up alone is
``python -m voroskel --version``.

The floor is CGAL's C++ Delaunay tetrahedralization with all circumcenters on the
same 139,262 points (:data:`CGAL_FLOOR_S`, measured on these machines: 0.71-0.91 s;
CGAL has no Python route here, so it cannot run in the same process table). The
CGAL-free ratios (each stage over this run's own Delaunay step) say the same without
it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: CGAL C++ Delaunay + circumcenters on the bunny after one Loop round (139,262 points),
#: the low end of what was measured on these machines (``../shared/DESIGN.md``).
CGAL_FLOOR_S = 0.71
#: The formats a user's file comes in, by suffix.
FORMATS = ("off", "ply", "obj")
#: Methods timed (presets).
METHODS = ("paper", "robust")
REPO = Path(__file__).resolve().parents[2]


def write_formats(V: np.ndarray, F: np.ndarray, folder: Path, stem: str) -> dict[str, Path]:
    """The mesh as ASCII OFF, binary PLY and ASCII OBJ files (full double precision)."""
    from voroskel.mesh.write import write_ply

    folder.mkdir(parents=True, exist_ok=True)
    off, ply, obj = (folder / f"{stem}.{suffix}" for suffix in FORMATS)
    with off.open("w") as fh:
        fh.write(f"OFF\n{len(V)} {len(F)} 0\n")
        np.savetxt(fh, V, fmt="%.17g")
        np.savetxt(fh, F, fmt="3 %d %d %d")
    write_ply(ply, V, F)
    with obj.open("w") as fh:
        np.savetxt(fh, V, fmt="v %.17g %.17g %.17g")
        np.savetxt(fh, F + 1, fmt="f %d %d %d")
    return {"off": off, "ply": ply, "obj": obj}


def timed_process(cmd: list[str]) -> tuple[float, float]:
    """Wall seconds and peak resident MB of one command run as a process of its own.

    Raises
    ------
    RuntimeError
        If the command fails (with its error output).
    """
    t0 = time.perf_counter()
    # stderr to a file: a pipe nobody reads could fill up and stall the child
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        code = os.waitstatus_to_exitcode(status)
        if code != 0:
            err.seek(0)
            text = err.read().decode(errors="replace").strip()
            raise RuntimeError(f"{' '.join(cmd)} failed ({code}): {text}")
    return wall, usage.ru_maxrss / 1024.0  # Linux: ru_maxrss in KiB


def startup_seconds(repeats: int = 3) -> float:
    """Fastest of a few ``python -m voroskel --version`` runs."""
    return min(timed_process([sys.executable, "-m", "voroskel", "--version"])[0]
               for _ in range(repeats))


def run_file(path: Path, backend: str, method: str, out: Path) -> dict:
    """One ``voroskel extract`` run on a file; its wall time, peak and stage times."""
    cmd = [sys.executable, "-m", "voroskel", "extract", str(path), "-o", str(out), "-q",
           "--backend", backend, "--preset", method]
    wall, peak = timed_process(cmd)
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    # the robust method's Delaunay runs in a worker process: ru_maxrss is the larger of
    # the two processes' peaks, and the worker's own memory comes on top (an upper bound)
    worker = s["mesh"].get("delaunay_worker")
    if worker:
        peak += worker["peak_extra_bytes"] / 2**20
    t = dict(s["timings_s"])
    return {"format": path.suffix.lstrip("."), "backend": backend, "method": method,
            "vertices": s["mesh"]["vertices"], "wall_s": wall, "peak_mb": peak,
            "timings": t, "ridge_edges": s["features"]["ridge_edges"],
            "ravine_edges": s["features"]["ravine_edges"]}


def run_series(V: np.ndarray, F: np.ndarray, backends: list[str], stem: str,
               repeats: int = 1) -> dict:
    """Every format x backend x method once (the fastest of ``repeats`` runs)."""
    rows = []
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        files = write_formats(V, F, tmp / "in", stem)
        for fmt in FORMATS:
            for b in backends:
                for m in METHODS:
                    runs = [run_file(files[fmt], b, m, tmp / f"out-{fmt}-{b}-{m}-{i}")
                            for i in range(repeats)]
                    best = min(runs, key=lambda r: r["wall_s"])
                    print(f"    whole process {fmt} {b} {m}: {best['wall_s']:.2f} s, "
                          f"{best['peak_mb']:.0f} MB", file=sys.stderr, flush=True)
                    rows.append(best)
    return {"rows": rows, "startup_s": startup_seconds(), "floor_s": CGAL_FLOOR_S,
            "repeats": repeats}


def non_delaunay(t: dict[str, float]) -> dict[str, float]:
    """The stages other than the Delaunay step; the two skeletons' stages are summed."""
    return {k: v for k, v in t.items() if k != "delaunay"}


def report_lines(whole: dict, floor_case: bool) -> list[str]:
    """The Markdown section of the whole-process runs."""
    rows, floor = whole["rows"], whole["floor_s"]
    lines = ["## From a file to the outputs (what a user runs)", "",
             "`voroskel extract FILE -o OUT -q --backend B --preset M` as a "
             "fresh process on each file (wall clock and peak resident memory of that "
             "process; for the robust method plus the peak memory its Delaunay child "
             "process did not share with it, an upper bound; stage seconds from its "
             "`summary.json`; the fastest of "
             f"{whole.get('repeats', 'the')} runs). "
             f"`x floor` is over CGAL's C++ Delaunay + circumcenters, {floor} s on the same "
             "points (measured on these machines; not runnable here). `/ Del.` is each "
             "stage over this run's own Delaunay step (CGAL-free). The skeleton stages of "
             "the two sides run in two threads and are summed.", "",
             f"Start-up (`python -m voroskel --version`): {whole['startup_s']:.2f} s.", ""]
    stages = ["load", "subdivide", "delaunay", "circumcenters", "orient", "poles", "skeleton",
              "smoothing", "sharpness", "distance filter", "noise", "creases", "crests",
              "features", "write"]
    head = ["format", "backend", "method", "wall s", "x floor", "peak MB",
            *stages, "non-Del. sum", "non-Del. / Del."]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        t = r["timings"]
        other = sum(non_delaunay(t).values())
        cells = [r["format"], r["backend"], r["method"], f"{r['wall_s']:.2f}",
                 f"{r['wall_s'] / floor:.1f}" if floor_case else "-", f"{r['peak_mb']:.0f}",
                 *(f"{t[s]:.2f}" if s in t else "-" for s in stages),
                 f"{other:.2f}", f"{other / t['delaunay']:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if floor_case:
        lines += targets(whole)
    return lines


def targets(whole: dict) -> list[str]:
    """The speed targets of the whole process, each with its measured value."""
    rows, floor = whole["rows"], whole["floor_s"]

    def verdict(ok: bool) -> str:
        return "met" if ok else "**missed**"

    out = ["### Targets (the bunny after one Loop round, 139,262 vertices)", ""]
    fast = [r for r in rows if r["backend"] == "tetgen"] or rows
    for m, limit in (("paper", 2.0), ("robust", 2.5)):
        for fmt in ("off", "ply"):
            rs = [r for r in fast if r["method"] == m and r["format"] == fmt]
            if rs:
                x = rs[0]["wall_s"] / floor
                out.append(f"- whole process, {m}, {fmt.upper()}, {rs[0]['backend']}: "
                           f"{rs[0]['wall_s']:.2f} s = {x:.1f}x the floor (target ≤ "
                           f"{limit}x): {verdict(x <= limit)}")
    peak = max(r["peak_mb"] for r in fast)
    out.append(f"- peak memory: {peak:.0f} MB (target ≤ 1024): {verdict(peak <= 1024)}")
    paper = [r for r in fast if r["method"] == "paper" and r["format"] == "ply"]
    robust = [r for r in fast if r["method"] == "robust" and r["format"] == "ply"]
    if paper and robust:
        x = robust[0]["wall_s"] / paper[0]["wall_s"]
        out.append(f"- robust over paper mode (PLY): {x:.2f}x (target ≤ 2x): "
                   f"{verdict(x <= 2.0)}")
    if paper:
        t = paper[0]["timings"]
        per = {k: v for k, v in non_delaunay(t).items() if k != "write"}
        worst = max(per, key=per.get)
        out.append(f"- every non-Delaunay stage ≤ 0.1 s: the largest is {worst} "
                   f"{per[worst]:.2f} s: {verdict(per[worst] <= 0.1)}; their sum "
                   f"{sum(per.values()):.2f} s (target ≤ 0.5): "
                   f"{verdict(sum(per.values()) <= 0.5)}")
        out.append(f"- read + repair (load): {t['load']:.2f} s (target ≤ 0.15): "
                   f"{verdict(t['load'] <= 0.15)}")
    out.append(f"- start-up: {whole['startup_s']:.2f} s (target ≤ 0.3): "
               f"{verdict(whole['startup_s'] <= 0.3)}")
    return [*out, ""]
