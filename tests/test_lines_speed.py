"""The whole-process timing of the curves (analysis.lines_speed): its report from a
record, and one real run on a small file."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from analysis import lines_speed
from voroskel.datasets import truth as truths
from voroskel.mesh.write import write_ply


def test_report_states_the_ratios_and_the_verdict() -> None:
    rec = {"command": "x", "commit": "abc", "voroskel_version": "0.5.0", "turns": 2,
           "before": "/old/python",
           "rows": [{"mesh": "m.ply", "variants": {
               "sub-edge (0.5 default)": {"median_s": 1.1, "min_s": 1.0, "peak_mb": 100},
               "edge chains (--lines-placement edges)": {"median_s": 1.0, "min_s": 1.0,
                                                         "peak_mb": 90},
               "before (--before-python)": {"median_s": 0.9, "min_s": 0.9,
                                            "peak_mb": 80}}}]}
    page = lines_speed.markdown(rec)
    assert "| 1.100 | 1.222 |" in page
    assert "1.222x the earlier version (target ≤ 1.10x): missed" in page


def test_one_turn_on_a_small_mesh(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    V, F, _ = truths.lens_case(n_rings=10, n_around=40)
    write_ply(tmp_path / "lens.ply", V, F)
    monkeypatch.setattr(lines_speed, "MESHES", ("lens.ply",))
    rec = lines_speed.measure(tmp_path, 1, sys.executable, log=lambda s: None)
    (row,) = rec["rows"]
    assert set(row["variants"]) == {"sub-edge (0.5 default)",
                                    "edge chains (--lines-placement edges)",
                                    "before (--before-python)"}
    for v in row["variants"].values():
        assert v["median_s"] > 0 and v["peak_mb"] > 10 and len(v["runs_s"]) == 1
