"""The benchmark machinery, on a small built-in shape (the full run is its own command)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_smoke_benchmark_writes_a_consistent_report(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "analysis.bench", "--smoke", "--max-rounds", "1",
                           "--out", str(tmp_path)], cwd=REPO, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "benchmark.json").read_text())
    cases = data["cases"]
    from voroskel.backends import available_backends

    assert {c["backend"] for c in cases} == set(available_backends())
    assert sorted({c["rounds"] for c in cases}) == [0, 1]
    for c in cases:
        t = c["timings"]
        assert {"load", "delaunay", "poles", "smoothing", "write"} <= set(t)
        # the skeleton stages of the inner and outer side overlap in two threads (their
        # times are summed); the others run one after another within the total
        serial = ("load", "subdivide", "delaunay", "circumcenters", "orient", "poles",
                  "features", "write")
        assert sum(t[s] for s in serial) <= c["total_s"] * 1.05
        assert c["peak_mb"] > 10
    # Loop subdivision multiplies the vertex count by about four
    v = {(c["backend"], c["rounds"]): c["vertices"] for c in cases}
    for b in available_backends():
        assert 3.5 < v[(b, 1)] / v[(b, 0)] < 4.5
    assert all(data["deterministic"].values())
    md = (tmp_path / "benchmark.md").read_text()
    assert "## Machine" in md and "## Scaling" in md and "| delaunay |" in md
    from analysis.provenance import git_commit

    assert f"Made from commit {git_commit()} of voroskel" in md
    assert (tmp_path / "benchmark.png").stat().st_size > 10_000
    # what a user runs: the command line on files, per format, backend and method
    whole = data["whole_process"]
    combos = {(r["format"], r["backend"], r["method"]) for r in whole["rows"]}
    assert combos == {(f, b, m) for f in ("off", "ply", "obj")
                      for b in available_backends() for m in ("paper", "robust")}
    for r in whole["rows"]:
        t = r["timings"]
        # a fresh process: start-up and reading come on top of the stages it timed
        assert r["wall_s"] > t["load"] + t["delaunay"] + t["poles"]
        assert r["peak_mb"] > 10
        assert ("crests" in t) == (r["method"] == "robust")
    assert 0 < whole["startup_s"] < min(r["wall_s"] for r in whole["rows"])
    assert "## From a file to the outputs" in md
