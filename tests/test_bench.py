"""The benchmark machinery, on a small built-in shape (the full run is its own command)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.bench import __main__ as bench

REPO = Path(__file__).resolve().parents[1]
COMMITTED = REPO / "analysis" / "results"


def digest(folder: Path) -> dict[str, str]:
    """SHA-256 of every file of a folder, by name."""
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.iterdir()) if f.is_file()}


def test_smoke_benchmark_writes_a_consistent_report(tmp_path: Path) -> None:
    # as a user types it, without --out: a new temporary folder, named on stderr
    before = digest(COMMITTED)
    proc = subprocess.run([sys.executable, "-m", "analysis.bench", "--smoke", "--max-rounds", "1"],
                          cwd=REPO, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "TMPDIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    made = [d for d in tmp_path.iterdir() if d.name.startswith("voroskel-bench-smoke-")]
    assert len(made) == 1
    tmp_path = made[0]
    assert f"--smoke without --out: writing to {tmp_path}" in proc.stderr.splitlines()
    assert digest(COMMITTED) == before  # the committed report is left alone
    data = json.loads((tmp_path / "benchmark.json").read_text())
    assert data["run"]["full"] is False and data["run"]["smoke"] is True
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


def test_a_partial_run_does_not_replace_a_full_report(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    # a report written before the run record existed: full, for it timed real meshes
    (folder / "benchmark.json").write_text(json.dumps(
        {"cases": [{"mesh": "igea.ply"}, {"mesh": "bunny_hoppe_closed.off"}]}))
    before = digest(folder)
    data = tmp_path / "meshes"  # the refusal comes before any mesh is read
    data.mkdir()
    for name, _ in bench.SERIES:
        (data / name).touch()
    for argv, why in ((["--smoke"], "--smoke"),
                      (["--data", str(data), "--max-rounds", "1"], "fewer rounds"),
                      (["--data", str(data), "--no-whole"], "--no-whole")):
        assert bench.main([*argv, "--out", str(folder)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and why in err, err
        assert f"{folder} holds the full report" in err and "--force" in err
        assert digest(folder) == before  # nothing written
    if bench.holds_full_report(COMMITTED):  # the committed report is refused the same way
        assert bench.main(["--smoke", "--out", str(COMMITTED)]) == 2
        assert "holds the full report" in capsys.readouterr().err


def test_which_reports_count_as_full(tmp_path: Path) -> None:
    assert not bench.holds_full_report(tmp_path)  # nothing there
    path = tmp_path / "benchmark.json"
    path.write_text(json.dumps({"cases": [{"mesh": "blob.off"}]}))
    assert not bench.holds_full_report(tmp_path)  # an old smoke run
    path.write_text(json.dumps({"run": {"full": False}, "cases": [{"mesh": "igea.ply"}]}))
    assert not bench.holds_full_report(tmp_path)  # the run record decides
    path.write_text(json.dumps({"run": {"full": True}, "cases": []}))
    assert bench.holds_full_report(tmp_path)
    path.write_text("{not json")
    assert bench.holds_full_report(tmp_path)  # unreadable: kept, not overwritten


def test_help_names_the_command_and_every_default(capsys) -> None:
    import re

    with pytest.raises(SystemExit) as exc:
        bench.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m analysis.bench ")
    options = re.split(r"\n  (?=--)", text.split("\noptions:\n", 1)[1])[1:]
    assert {o.split()[0] for o in options} >= {"--data", "--out", "--backends",
                                              "--max-rounds", "--smoke", "--no-whole",
                                              "--repeats", "--force"}
    for o in options:
        assert "(default: " in " ".join(o.split()), o
    assert "default: analysis/results; with --smoke a new temporary folder" in \
        " ".join(text.split())


def test_a_missing_data_folder_is_one_line(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.delenv("VOROSKEL_DATA", raising=False)
    out = tmp_path / "out"
    assert bench.main(["--out", str(out)]) == 2
    assert capsys.readouterr().err == ("analysis.bench: error: give --data DIR or set "
                                       "VOROSKEL_DATA (or use --smoke)\n")
    assert bench.main(["--data", str(tmp_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f"analysis.bench: error: data folder {tmp_path} has no "
                   "bunny_hoppe_closed.off, igea.ply\n")
    assert not out.exists()  # nothing written
