"""The point-cloud part of the comparison (analysis.compare_points, compare --part points)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis import compare, compare_points
from voroskel.datasets import point_shapes as ps


@pytest.fixture(scope="module")
def quick_sweep() -> dict:
    return compare_points.sweep(True, (0.5,), 1, 2.0, log=lambda s: None)


def test_sweep_rows_score_every_method_on_the_box(quick_sweep: dict) -> None:
    rows = quick_sweep["rows"]
    methods = {"voroskel", "surface_variation", "vcm_points"}
    assert {r["method"] for r in rows} == methods
    assert {(r["sigma_pct"], r["seed"]) for r in rows} == {(0.0, 0), (0.5, 0)}
    clean = {r["method"]: r for r in rows if r["sigma_pct"] == 0}
    v = clean["voroskel"]
    # the box's twelve edges are found as polylines close to the exact edges
    assert v["f1_matched"] > 0.7
    assert v["det_to_true_mean"] < 0.5
    assert v["precision"] > 0.8 and v["mcc"] > 0.4
    assert 6 <= v["polylines"] <= 24  # 12 edges, some joined through corners
    # the per-point truth: half a spacing either side of the twelve edges
    shape = ps.box_points(compare_points.QUICK_POINTS, seed=0,
                          blue_noise=compare_points.BLUE_NOISE)
    truth = np.logical_or(*shape.labels(compare_points.LABEL_BAND))
    assert quick_sweep["shapes"]["box"]["true_points"] == int(truth.sum())
    frac = truth.mean()
    assert 0.04 < frac < 0.15  # about one point wide, as PCED's truth (7 %)


def test_the_section_reports_the_rows(quick_sweep: dict) -> None:
    md = compare_points.markdown({"sweep": quick_sweep, "benchmark": None})
    assert md.startswith("## Point clouds")
    v0 = next(r for r in quick_sweep["rows"]
              if r["method"] == "voroskel" and r["sigma_pct"] == 0)
    line = next(x for x in md.splitlines() if x.startswith("| box | voroskel MCC |"))
    assert line.split("|")[3].strip() == f"{v0['mcc']:.2f}"
    line = next(x for x in md.splitlines() if x.startswith("| box | voroskel F1 matched |"))
    assert line.split("|")[3].strip() == f"{v0['f1_matched']:.2f}"
    assert "PCEDNet" not in md  # no benchmark given


def _fake_benchmark(folder: Path) -> None:
    """Two box clouds in the PCED file format: truth within half a spacing of the edges;
    "PCPNet-ABC" stores the truth itself (MCC 1) and "EC-Net" every point (MCC 0)."""
    folder.mkdir()
    for k, name in enumerate(("0001", "0002")):
        shape = ps.box_points(2500, seed=k)
        truth = np.logical_or(*shape.labels(0.5))
        for s in ("clean", "noise4"):
            np.savez(folder / f"{name}_{s}.npz", points=shape.points,
                     normals=shape.normals, truth=truth, method_pcpnetabc=truth,
                     method_ecnet=np.ones_like(truth))


def test_compare_part_points_writes_and_merges_the_section(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    from analysis import points_benchmark

    bench = tmp_path / "pced"
    _fake_benchmark(bench)
    out = tmp_path / "out"
    # only voroskel of our detectors, to keep the test short
    real = points_benchmark.all_detectors
    monkeypatch.setattr(points_benchmark, "all_detectors",
                        lambda: {"voroskel": real()["voroskel"]})
    monkeypatch.setattr(compare_points, "gallery", lambda *a, **k: None)
    # a stored mesh part: the section is appended to its comparison.md
    rc = compare.main(["--quick", "--part", "points", "--out", str(out)])
    assert rc == 0
    assert (out / "points_sweep.json").is_file() and not (out / "comparison.md").exists()
    res = compare_points.run(out, bench, True, (0.5,), 1, 2.0, log=lambda s: None)
    med = {(r["method"], r["set"]): r for r in res["benchmark"]["medians"]}
    assert med[("pcpnetabc", "clean")]["mcc"] == pytest.approx(1.0)
    assert med[("ecnet", "clean")]["mcc"] == 0.0
    assert 0.3 < med[("voroskel", "clean")]["mcc"] <= 1.0
    stored = compare_points.load(out)
    assert stored is not None and stored["benchmark"] is not None
    md = compare_points.markdown(stored, out)
    assert "| PCPNet-ABC | published | 1.000 | 1.000 | 1.000 |" in md
    assert "(points_gallery.png)" not in md  # no gallery written


def test_part_points_rewrites_comparison_md_of_a_mesh_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert compare.main(["--quick", "--part", "meshes", "--out", str(out)]) == 0
    before = (out / "comparison.md").read_text()
    assert "## Point clouds" not in before
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert compare.main(["--quick", "--part", "points", "--out", str(out)]) == 0
    after = (out / "comparison.md").read_text()
    assert after.startswith(before.rstrip("\n"))
    assert "## Point clouds" in after and "| box | voroskel MCC |" in after
    assert json.loads((out / "results.json").read_text())["rows"] == rows  # kept


def test_a_missing_point_folder_is_one_line(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    rc = compare.main(["--part", "points", "--points", str(tmp_path / "nope"),
                       "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "does not exist" in err
