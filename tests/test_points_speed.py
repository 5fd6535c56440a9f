"""analysis.points_speed: the helpers' arithmetic, the smoke run's files, bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from analysis import points_speed as ps
from voroskel.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("k", [1.0, 2.0, 0.5])
def test_slope_of_exact_power_laws(k: float) -> None:
    n = [25000, 50000, 100000, 200000]
    assert ps.growth_slope(n, [3e-5 * x ** k for x in n]) == pytest.approx(k, abs=1e-9)


def test_slope_is_least_squares_and_undefined_for_one_size() -> None:
    # log2 n = 0, 1, 2 and log2 y = 0, 0, 2: the least-squares slope is 1.0 in log-log.
    assert ps.growth_slope([1, 2, 4], [1, 1, 4]) == pytest.approx(1.0)
    assert ps.growth_slope([1000], [2.0]) is None


def test_median_min() -> None:
    assert ps.median_min([4.0, 1.5, 9.0]) == (4.0, 1.5)
    assert ps.median_min([3.0, 1.0, 2.0, 10.0]) == (2.5, 1.0)
    with pytest.raises(ValueError):
        ps.median_min([])


def test_stage_medians() -> None:
    runs = [{"read": 0.1, "poles": 1.0}, {"read": 0.3, "poles": 2.0},
            {"read": 0.2, "poles": 9.0}]
    assert ps.stage_medians(runs) == {"read": pytest.approx(0.2), "poles": 2.0}


def test_parse_sizes() -> None:
    assert ps.parse_sizes(["4000", "2000"]) == [2000, 4000]
    for bad in (["3"], ["x"], ["2000", "2000"], []):
        with pytest.raises(InputError):
            ps.parse_sizes(bad)


def test_verdict_on_the_target_size() -> None:
    r = [ps.SizeResult(100_000, 4.9, 4.5, 1001.0, {}, [4.9]),
         ps.SizeResult(50_000, 2.0, 2.0, 10.0, {}, [2.0])]
    v = ps.verdict(r)
    assert v is not None and v["seconds_ok"] and not v["memory_ok"]
    assert ps.verdict(r[1:]) is None


@pytest.mark.parametrize("bad", ["3", "x"])
def test_bad_sizes_exit_2_with_one_line(tmp_path: Path, bad: str) -> None:
    out = tmp_path / "o"
    p = subprocess.run([sys.executable, "-m", "analysis.points_speed", "--out", str(out),
                        "--sizes", "2000", bad], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--sizes" in lines[0], p.stderr
    assert not out.exists()


def test_smoke_run_writes_both_files(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert ps.main(["--out", str(out), "--smoke"]) == 0
    report = json.loads((out / "points_speed.json").read_text(encoding="utf-8"))
    md = (out / "points_speed.md").read_text(encoding="utf-8")
    assert [r["points"] for r in report["results"]] == list(ps.SMOKE_SIZES)
    for r in report["results"]:
        assert len(r["seconds"]) == 1 and r["median_s"] == r["min_s"] == r["seconds"][0]
        # The whole process includes every stage it reports, and a Python process with
        # numpy and scipy loaded is tens of MB at least.
        assert r["median_s"] > sum(r["stages_s"].values()) > 0
        assert {"read", "poles", "creases"} <= set(r["stages_s"])
        assert 30 < r["peak_mb"] < 2000
        assert any(line.startswith(f"| {r['points']} |") for line in md.splitlines())
    rows = [line for line in md.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == len(ps.SMOKE_SIZES)
    assert math.isfinite(report["slope_seconds"]) and math.isfinite(report["slope_peak_mb"])
    n = [r["points"] for r in report["results"]]
    assert report["slope_seconds"] == pytest.approx(
        ps.growth_slope(n, [r["median_s"] for r in report["results"]]))
    assert report["target"] is None and "not measured" in md
    assert report["machine"]["python"] and report["machine"]["commit"]
