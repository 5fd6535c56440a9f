"""Whole-process speed and memory of ``voroskel extract`` on point clouds.

What a user runs is ``voroskel extract cloud.ply -o out/``; this benchmark times
exactly that, one process per run, so interpreter start-up, imports, reading the PLY
and writing every output count. The target (the point-cloud issue): a 100k-point cloud
from a file in at most 5 s, a peak resident memory of at most 1 GB, and a cost that
grows linearly with the number of points.

Method
------
* Clouds of one analytic shape (:data:`voroskel.datasets.point_shapes.POINT_SHAPES`,
  i.i.d. area-uniform sampling, ``seed=0``) are written as binary positions-only PLY
  files into a temporary folder (removed afterwards, never in the repository).
* Each run is its own child process (``python -m voroskel extract PLY -o OUT --force
  -q``). The wall time is measured around the child; its peak memory is the
  ``ru_maxrss`` that :func:`os.wait4` returns for that one child (``RUSAGE_CHILDREN``
  would be the maximum over every child so far).
* One untimed warm-up run on the smallest cloud first, so the first timed size does
  not pay for a cold file cache of the interpreter and the package.
* The sizes are interleaved in turns (A, B, C, A, B, C, ...) so a change of the
  machine's load spreads over all sizes rather than biasing one. Per size: the median
  and the minimum seconds, the maximum peak memory, and the median of each stage's
  seconds from the run's ``summary.json`` (``timings_s``).
* Growth: the least-squares slope of ``log(median seconds)`` against ``log(n)``
  (1.0 is linear, 2.0 quadratic), and the same for the peak memory. Start-up and
  import costs are constant, so on small sizes the time slope is below 1.

Output: ``OUT/points_speed.md`` (table, slopes, the verdict on the 100k target, the
machine) and ``OUT/points_speed.json``.

Usage::

    python -m analysis.points_speed --out DIR [--sizes 25000 50000 100000 200000]
        [--repeats 3] [--shape block] [--smoke]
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
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from analysis.provenance import git_commit
from voroskel import __version__
from voroskel.datasets.point_shapes import POINT_SHAPES
from voroskel.errors import InputError
from voroskel.mesh.write import write_ply

#: Default cloud sizes: two below and one above the 100k target, a factor 8 in all.
DEFAULT_SIZES = (25000, 50000, 100000, 200000)
#: ``--smoke``: small clouds, one repeat (for the tests).
SMOKE_SIZES = (2000, 4000)
#: Fewer points than this are refused: the crease method's neighbourhoods need a cloud.
MIN_POINTS = 500
#: The issue's target for a 100k-point cloud.
TARGET_POINTS = 100_000
TARGET_SECONDS = 5.0
TARGET_MB = 1000.0


class RunError(RuntimeError):
    """A child ``voroskel extract`` failed."""


@dataclass
class Run:
    """One timed child process.

    Attributes
    ----------
    seconds : float
        Wall time from the child's start to its exit.
    peak_mb : float
        The child's peak resident memory in MB (``10**6`` bytes).
    timings : dict of str to float
        The stage seconds of its ``summary.json`` (``timings_s``).
    """

    seconds: float
    peak_mb: float
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class SizeResult:
    """Summary of the repeats of one cloud size.

    Attributes
    ----------
    points : int
        Points in the cloud.
    median_s, min_s : float
        Median and minimum wall seconds over the repeats.
    peak_mb : float
        Maximum peak memory over the repeats, MB.
    stages_s : dict of str to float
        Median seconds of each stage over the repeats.
    seconds : list of float
        Every repeat's wall seconds, in run order.
    """

    points: int
    median_s: float
    min_s: float
    peak_mb: float
    stages_s: dict[str, float]
    seconds: list[float]


# --- small helpers (unit-tested) ------------------------------------------------------------


def parse_sizes(values: Sequence[str]) -> list[int]:
    """Cloud sizes from the command line: integers ``>= MIN_POINTS``, distinct.

    Parameters
    ----------
    values : sequence of str

    Returns
    -------
    list of int
        The sizes, ascending.

    Raises
    ------
    InputError
        A value that is not an integer, below :data:`MIN_POINTS`, or repeated.
    """
    sizes = []
    for v in values:
        try:
            n = int(v)
        except ValueError:
            raise InputError(f"--sizes {v!r}: not an integer") from None
        if n < MIN_POINTS:
            raise InputError(f"--sizes {v}: at least {MIN_POINTS} points per cloud")
        sizes.append(n)
    if not sizes:
        raise InputError("--sizes: no size given")
    if len(set(sizes)) != len(sizes):
        raise InputError("--sizes: a size is repeated")
    return sorted(sizes)


def median_min(samples: Sequence[float]) -> tuple[float, float]:
    """Median and minimum of a non-empty sample.

    Parameters
    ----------
    samples : sequence of float

    Returns
    -------
    (float, float)
        The median (mean of the two middle values for an even count) and the minimum.

    Examples
    --------
    >>> median_min([3.0, 1.0, 2.0, 10.0])
    (2.5, 1.0)
    """
    a = np.asarray(samples, dtype=float)
    if a.size == 0:
        raise ValueError("no samples")
    return float(np.median(a)), float(a.min())


def growth_slope(n: Sequence[float], y: Sequence[float]) -> float | None:
    """Least-squares slope of ``log y`` against ``log n``: the exponent ``k`` of ``y ~ n^k``.

    Parameters
    ----------
    n : sequence of float
        Sizes, positive.
    y : sequence of float
        Costs, positive, one per size.

    Returns
    -------
    float or None
        The slope; None with fewer than two distinct sizes (no slope is defined).

    Examples
    --------
    >>> round(growth_slope([1e3, 1e4, 1e5], [2e-3, 2e-2, 2e-1]), 6)
    1.0
    """
    x = np.log(np.asarray(n, dtype=float))
    ly = np.log(np.asarray(y, dtype=float))
    if x.shape != ly.shape:
        raise ValueError("one cost per size")
    if np.unique(x).size < 2:
        return None
    return float(np.polyfit(x, ly, 1)[0])


def stage_medians(timings: Sequence[dict[str, float]]) -> dict[str, float]:
    """Median seconds of each stage over runs, keeping the stages' order of the first run.

    Parameters
    ----------
    timings : sequence of dict of str to float
        The ``timings_s`` of each run.

    Returns
    -------
    dict of str to float
    """
    names = list(dict.fromkeys(k for t in timings for k in t))
    return {k: float(np.median([t[k] for t in timings if k in t])) for k in names}


# --- measurement ----------------------------------------------------------------------------


def extract_command(ply: Path, out: Path) -> list[str]:
    """The command a user runs on a cloud, with this interpreter."""
    return [sys.executable, "-m", "voroskel", "extract", str(ply), "-o", str(out),
            "--force", "-q"]


def run_child(cmd: list[str], log: Path) -> tuple[float, float]:
    """Run ``cmd`` as one child; its wall seconds and its own peak memory in MB.

    Parameters
    ----------
    cmd : list of str
    log : Path
        Receives the child's stderr (shown when it fails).

    Returns
    -------
    (float, float)
        Seconds and peak resident MB of this child (and any children it waited for).

    Raises
    ------
    RunError
        The child exited with a non-zero status.
    """
    with open(log, "wb") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=err)
        # wait4, not Popen.wait: it returns this child's rusage alone.
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        lines = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()
        raise RunError(f"exit {proc.returncode}: {lines[-1] if lines else '(no output)'}")
    # ru_maxrss is in KiB on Linux.
    return seconds, usage.ru_maxrss * 1024 / 1e6


def write_clouds(shape: str, sizes: Sequence[int], folder: Path) -> dict[int, Path]:
    """Binary positions-only PLY clouds of ``shape``, one per size, in ``folder``."""
    make = POINT_SHAPES[shape]
    paths = {}
    for n in sizes:
        pts = make(n, seed=0).points
        if len(pts) != n:
            raise RunError(f"{shape}: asked for {n} points, the sampler gave {len(pts)}")
        paths[n] = folder / f"{shape}_{n}.ply"
        write_ply(paths[n], pts)
    return paths


def measure(sizes: Sequence[int], repeats: int, shape: str, verbose: bool = True
            ) -> list[SizeResult]:
    """Time ``voroskel extract`` on clouds of ``sizes``, ``repeats`` interleaved turns.

    Parameters
    ----------
    sizes : sequence of int
    repeats : int
    shape : str
        A key of :data:`~voroskel.datasets.point_shapes.POINT_SHAPES`.
    verbose : bool
        Print one line per run.

    Returns
    -------
    list of SizeResult
        One per size, in the order of ``sizes``.
    """
    runs: dict[int, list[Run]] = {n: [] for n in sizes}
    with tempfile.TemporaryDirectory(prefix="voroskel_points_speed_") as tmp:
        folder = Path(tmp)
        clouds = write_clouds(shape, sizes, folder)
        smallest = min(sizes)
        run_child(extract_command(clouds[smallest], folder / "warmup"), folder / "warmup.log")
        for turn in range(repeats):
            for n in sizes:
                out = folder / f"out_{n}"
                seconds, peak = run_child(extract_command(clouds[n], out),
                                          folder / f"run_{n}.log")
                summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
                runs[n].append(Run(seconds, peak, dict(summary.get("timings_s", {}))))
                if verbose:
                    print(f"turn {turn + 1}/{repeats}  {n:>8d} points  {seconds:7.2f} s  "
                          f"{peak:7.0f} MB", flush=True)
    results = []
    for n in sizes:
        med, lo = median_min([r.seconds for r in runs[n]])
        results.append(SizeResult(n, med, lo, max(r.peak_mb for r in runs[n]),
                                  stage_medians([r.timings for r in runs[n]]),
                                  [r.seconds for r in runs[n]]))
    return results


# --- report ---------------------------------------------------------------------------------


def machine_info() -> dict[str, object]:
    """CPU model, core counts, memory, load, Python, voroskel and the git commit."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        for line in Path("/proc/meminfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("MemTotal:"):
                mem_gb = round(int(line.split()[1]) * 1024 / 1e9, 1)
                break
    except (OSError, ValueError):
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {"cpu": cpu, "cores": os.cpu_count(), "usable_cores": usable,
            "memory_gb": mem_gb,
            "load_average": [round(x, 2) for x in os.getloadavg()],
            "platform": platform.platform(), "python": platform.python_version(),
            "voroskel": __version__, "commit": git_commit()}


def verdict(results: Sequence[SizeResult]) -> dict[str, object] | None:
    """Whether the :data:`TARGET_POINTS` cloud meets the time and memory targets.

    Returns
    -------
    dict or None
        ``seconds_ok`` (median within :data:`TARGET_SECONDS`), ``memory_ok`` (peak
        within :data:`TARGET_MB`) and the numbers; None when that size was not run.
    """
    for r in results:
        if r.points == TARGET_POINTS:
            return {"points": r.points, "median_s": r.median_s, "peak_mb": r.peak_mb,
                    "seconds_ok": r.median_s <= TARGET_SECONDS,
                    "memory_ok": r.peak_mb <= TARGET_MB}
    return None


def _fmt_slope(s: float | None) -> str:
    return "n/a (one size)" if s is None else f"{s:.2f}"


def render_markdown(report: dict) -> str:
    """The Markdown page of a report (the dict written to ``points_speed.json``)."""
    m = report["machine"]
    lines = ["# Point clouds: whole-process speed and memory", "",
             f"`voroskel extract cloud.ply -o out/ --force -q`, one process per run, "
             f"on the `{report['shape']}` shape (i.i.d. sampling, seed 0), "
             f"{report['repeats']} repeat(s) per size in interleaved turns after one "
             f"untimed warm-up run. Peak = the child's maximum resident set (os.wait4); "
             f"outside stages = median seconds minus the stages' medians (interpreter "
             f"start-up, imports, writing the outputs).",
             "",
             "| points | median s | min s | peak MB | stage seconds (median) | outside stages s |",
             "|---:|---:|---:|---:|---|---:|"]
    for r in report["results"]:
        stages = ", ".join(f"{k} {v:.2f}" for k, v in r["stages_s"].items())
        # What the stages do not time: start-up, imports, writing the outputs.
        outside = r["median_s"] - sum(r["stages_s"].values())
        lines.append(f"| {r['points']} | {r['median_s']:.2f} | {r['min_s']:.2f} | "
                     f"{r['peak_mb']:.0f} | {stages} | {outside:.2f} |")
    lines += ["", f"Growth exponent (least-squares slope of log cost vs log n; "
                  f"1.0 = linear): time {_fmt_slope(report['slope_seconds'])}, "
                  f"peak memory {_fmt_slope(report['slope_peak_mb'])}. The constant "
                  f"start-up and import cost pulls the time slope below 1 on small sizes.",
              ""]
    v = report["target"]
    if v is None:
        lines.append(f"Target ({TARGET_POINTS} points in <= {TARGET_SECONDS:g} s, "
                     f"<= {TARGET_MB / 1000:g} GB): not measured (no {TARGET_POINTS}-point run).")
    else:
        lines.append(f"Target, {TARGET_POINTS} points: median {v['median_s']:.2f} s "
                     f"(<= {TARGET_SECONDS:g} s: {'yes' if v['seconds_ok'] else 'NO'}), "
                     f"peak {v['peak_mb']:.0f} MB (<= {TARGET_MB / 1000:g} GB: "
                     f"{'yes' if v['memory_ok'] else 'NO'}).")
    lines += ["", "## Machine", "",
              f"- CPU: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable), "
              f"memory {m['memory_gb']} GB",
              f"- load average at start (1, 5, 15 min): "
              f"{', '.join(str(x) for x in m['load_average'])}",
              f"- {m['platform']}, Python {m['python']}, voroskel {m['voroskel']}, "
              f"commit {m['commit']}", ""]
    return "\n".join(lines)


def build_report(results: Sequence[SizeResult], shape: str, repeats: int,
                 machine: dict[str, object]) -> dict:
    """The JSON-ready report of a measurement."""
    n = [r.points for r in results]
    return {"shape": shape, "repeats": repeats,
            "results": [asdict(r) for r in results],
            "slope_seconds": growth_slope(n, [r.median_s for r in results]),
            "slope_peak_mb": growth_slope(n, [r.peak_mb for r in results]),
            "target": verdict(results), "machine": machine}


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m analysis.points_speed --out DIR``."""
    p = argparse.ArgumentParser(prog="python -m analysis.points_speed",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True,
                   help="output folder (created): points_speed.md and points_speed.json")
    # Strings, checked by parse_sizes: a bad value is one line, not argparse's usage.
    p.add_argument("--sizes", nargs="+", default=None,
                   help=f"cloud sizes (default: {' '.join(map(str, DEFAULT_SIZES))})")
    p.add_argument("--repeats", default="3", help="runs per size (default: 3)")
    p.add_argument("--shape", default="block",
                   help=f"one of {', '.join(POINT_SHAPES)} (default: block)")
    p.add_argument("--smoke", action="store_true",
                   help=f"sizes {' '.join(map(str, SMOKE_SIZES))}, one repeat (for tests)")
    a = p.parse_args(argv)
    try:
        if a.out.exists() and not a.out.is_dir():
            raise InputError(f"--out {a.out}: not a folder")
        if a.shape not in POINT_SHAPES:
            raise InputError(f"--shape {a.shape!r}: not one of {', '.join(POINT_SHAPES)}")
        try:
            repeats = int(a.repeats)
        except ValueError:
            raise InputError(f"--repeats {a.repeats!r}: not an integer") from None
        if repeats < 1:
            raise InputError(f"--repeats {repeats}: at least 1")
        if a.smoke:
            if a.sizes is not None:
                raise InputError("--smoke sets its own sizes; give --sizes or --smoke")
            sizes, repeats = list(SMOKE_SIZES), 1
        else:
            sizes = parse_sizes(a.sizes) if a.sizes is not None else list(DEFAULT_SIZES)
        # Before the runs, so an unwritable folder fails at once, not after minutes.
        try:
            a.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {a.out}: cannot create: {exc.strerror}") from None
    except InputError as exc:
        print(f"analysis.points_speed: error: {exc}", file=sys.stderr)
        return 2
    machine = machine_info()
    try:
        results = measure(sizes, repeats, a.shape)
    except RunError as exc:
        print(f"analysis.points_speed: error: voroskel extract failed: {exc}", file=sys.stderr)
        return 1
    report = build_report(results, a.shape, repeats, machine)
    (a.out / "points_speed.json").write_text(json.dumps(report, indent=2) + "\n",
                                             encoding="utf-8")
    md = a.out / "points_speed.md"
    md.write_text(render_markdown(report), encoding="utf-8")
    print(f"wrote {md} and {a.out / 'points_speed.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
