"""What the sub-edge curves cost a user: the whole process from a file, in turns.

    python -m analysis.lines_speed --data ../shared/data/meshes --out analysis/results \\
        [--before-python /path/to/venv-of-0.4/bin/python]

Runs ``voroskel extract FILE -o OUT -q`` as a fresh process on each mesh of
:data:`MESHES`, in turns (``--turns``): the sub-edge curves (the default), the same run
with ``--lines-placement edges`` (the curves through the input edges: the cost of the
sub-edge step itself), and, with ``--before-python``, another installation's
``python -m voroskel`` (an earlier version, e.g. 0.4.0: the cost of the whole change,
extra output files included). Wall clock and peak resident memory of each process
(``os.wait4``; the Delaunay worker's own memory is not included). Writes
``lines_speed.md`` and ``lines_speed.json``; the target (issue 24) is a robust whole
process at most 10 % slower than before.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import voroskel
from analysis.provenance import git_commit

#: Meshes of the data folder timed, smallest first: a CAD part, two scans.
MESHES = ("fandisk.obj", "bunny_hoppe_closed.off", "igea.ply")
TARGET = 1.10


def run_once(python: str, mesh: Path, extra: list[str]) -> tuple[float, float]:
    """Wall seconds and peak resident MB of one ``extract`` process."""
    out = Path(tempfile.mkdtemp(prefix="voroskel-speed-"))
    try:
        cmd = [python, "-m", "voroskel", "extract", str(mesh), "-o", str(out / "o"), "-q",
               *extra]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.read().decode()}")
        return wall, usage.ru_maxrss / 1024.0
    finally:
        shutil.rmtree(out, ignore_errors=True)


def measure(data: Path, turns: int, before: str | None, log: Any = print
            ) -> dict[str, Any]:
    """Every variant on every mesh, ``turns`` times in turns."""
    variants = {"sub-edge (0.5 default)": (sys.executable, []),
                "edge chains (--lines-placement edges)": (sys.executable,
                                                          ["--lines-placement", "edges"])}
    if before:
        variants["before (--before-python)"] = (before, [])
    rows = []
    for name in MESHES:
        mesh = data / name
        if not mesh.is_file():
            continue
        times: dict[str, list[float]] = {v: [] for v in variants}
        peaks: dict[str, list[float]] = {v: [] for v in variants}
        for turn in range(turns):
            for v, (py, extra) in variants.items():
                wall, peak = run_once(py, mesh, extra)
                times[v].append(wall)
                peaks[v].append(peak)
                log(f"{name} turn {turn + 1}: {v} {wall:.2f} s, {peak:.0f} MB")
        rows.append({"mesh": name, "variants": {
            v: {"median_s": float(np.median(times[v])), "min_s": float(np.min(times[v])),
                "peak_mb": float(np.max(peaks[v])), "runs_s": times[v]} for v in variants}})
    return {"command": "python -m analysis.lines_speed", "turns": turns,
            "before": before, "voroskel_version": voroskel.__version__,
            "commit": git_commit(), "rows": rows}


def markdown(rec: dict[str, Any]) -> str:
    """The report page of :func:`measure`."""
    names = list(rec["rows"][0]["variants"]) if rec["rows"] else []
    out = ["# What the sub-edge curves cost: the whole process from a file", "",
           f"Made by `{rec['command']}` from commit {rec['commit']} (voroskel "
           f"{rec['voroskel_version']}), {rec['turns']} turns per variant, in turns; "
           "median (fastest) wall seconds of a fresh `voroskel extract FILE -o OUT -q` "
           "process and its peak resident memory.", "",
           "| mesh | " + " | ".join(names) + " | sub-edge / edges | "
           + ("sub-edge / before |" if rec["before"] else ""),
           "|---|" + "---|" * (len(names) + 1 + bool(rec["before"]))]
    verdicts = []
    for r in rec["rows"]:
        v = r["variants"]
        cells = [f"{v[n]['median_s']:.2f} ({v[n]['min_s']:.2f}) s, {v[n]['peak_mb']:.0f} MB"
                 for n in names]
        sub = v[names[0]]["median_s"]
        ratio = sub / v[names[1]]["median_s"]
        line = f"| {r['mesh']} | " + " | ".join(cells) + f" | {ratio:.3f} |"
        if rec["before"]:
            rb = sub / v[names[2]]["median_s"]
            line += f" {rb:.3f} |"
            verdicts.append(f"- {r['mesh']}: {rb:.3f}x the earlier version "
                            f"(target ≤ {TARGET:.2f}x): {'met' if rb <= TARGET else 'missed'}")
        out.append(line)
    if verdicts:
        out += ["", f"Earlier version: `{rec['before']}`.", "", *verdicts]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.lines_speed",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, default=os.environ.get("VOROSKEL_DATA"),
                   help="folder of the real meshes (default: $VOROSKEL_DATA)")
    p.add_argument("--out", type=Path, default=Path("analysis/results"))
    p.add_argument("--turns", type=int, default=3)
    p.add_argument("--before-python", default=None,
                   help="the python of another installation to time as 'before'")
    a = p.parse_args(argv)
    if a.data is None or not Path(a.data).is_dir():
        print("analysis.lines_speed: error: no data folder (--data or $VOROSKEL_DATA)",
              file=sys.stderr)
        return 2
    rec = measure(Path(a.data), a.turns, a.before_python)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "lines_speed.json").write_text(json.dumps(rec, indent=1) + "\n")
    (a.out / "lines_speed.md").write_text(markdown(rec))
    print(f"wrote {a.out / 'lines_speed.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
