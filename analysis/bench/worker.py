"""One benchmark case in a process of its own: time every stage and the peak memory.

Run as ``python -m analysis.bench.worker MESH ROUNDS BACKEND JSON_OUT [--profile TXT]``.
A fresh process per case makes the peak resident memory (``ru_maxrss``) that of this
case alone. The pipeline runs with the paper's recipe (``--preset paper``, smoothing on)
and writes its
outputs to a temporary folder, which is timed as the ``write`` stage.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import voroskel
from voroskel.mesh import properties as prop


def run(mesh: str, rounds: int, backend: str, profile: str | None = None) -> dict:
    """Time one case; returns stage seconds, vertex and tetrahedron counts, peak MB."""
    # the paper's recipe: the size series times the skeleton pipeline; the robust
    # method is timed from files (analysis.bench.whole)
    params = voroskel.Params.preset("paper", subdivide=rounds, backend=backend)

    def progress(stage: str, seconds: float | None, message: str) -> None:
        if seconds is not None:
            print(f"    {stage:<16} {seconds:8.2f} s {message}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    if profile:
        import cProfile
        import io
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        result = voroskel.extract(mesh, params, progress=progress)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(15)
        Path(profile).write_text(buf.getvalue())
    else:
        result = voroskel.extract(mesh, params, progress=progress)
    timings = dict(result.timings)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        voroskel.write_outputs(result, tmp)
        timings["write"] = time.perf_counter() - t
    total = time.perf_counter() - t0
    s = result.summary()
    digest = hashlib.sha256()
    for name in (prop.V_POLE_INNER, prop.V_POLE_OUTER, prop.E_RIDGE, prop.E_RAVINE):
        digest.update(np.ascontiguousarray(result.array(name)).tobytes())
    return {
        "mesh": Path(mesh).name, "rounds": rounds, "backend": backend,
        "vertices": s["mesh"]["vertices"], "tetrahedra": s["mesh"]["tetrahedra"],
        "ridge_edges": s["features"]["ridge_edges"],
        "ravine_edges": s["features"]["ravine_edges"],
        "timings": timings, "total_s": total,
        # Linux reports ru_maxrss in KiB
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "output_sha256": digest.hexdigest(),
    }


def main(argv: list[str] | None = None) -> int:
    """Command-line entry of the worker."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("mesh")
    ap.add_argument("rounds", type=int)
    ap.add_argument("backend")
    ap.add_argument("out")
    ap.add_argument("--profile", default=None)
    a = ap.parse_args(argv)
    res = run(a.mesh, a.rounds, a.backend, a.profile)
    Path(a.out).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
