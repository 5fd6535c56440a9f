"""The point-cloud benchmark harness (analysis.points_benchmark) and our point baselines
(voroskel.baselines.points)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from analysis import points_benchmark as pb
from tests.grids import cube_grid
from voroskel.baselines import points as bp
from voroskel.errors import InputError

BENCH = Path("/work/shared/data/points/pced-abc")
needs_bench = pytest.mark.skipif(not (BENCH / "SOURCES.md").is_file(),
                                 reason="the PCEDNet benchmark folder is not here")


# --- the scores ------------------------------------------------------------------------


def test_mcc_precision_recall_by_hand() -> None:
    truth = np.array([1, 1, 1, 0, 0, 0, 0, 0], dtype=bool)
    pred = np.array([1, 1, 0, 1, 0, 0, 0, 0], dtype=bool)
    # TP 2, FN 1, FP 1, TN 4: (2·4 - 1·1) / sqrt(3·3·5·5) = 7/15
    assert pb.confusion(truth, pred) == (2, 1, 1, 4)
    s = pb.scores(truth, pred)
    assert s["mcc"] == pytest.approx(7 / 15, abs=1e-12)
    assert s["precision"] == pytest.approx(2 / 3) and s["recall"] == pytest.approx(2 / 3)
    # TP 1, FN 2, FP 3, TN 2: (1·2 - 3·2) / sqrt(4·3·5·4) = -4/sqrt(240)
    pred2 = np.array([1, 0, 0, 1, 1, 1, 0, 0], dtype=bool)
    assert pb.mcc(truth, pred2) == pytest.approx(-4 / np.sqrt(240), abs=1e-12)
    assert pb.mcc(truth, truth) == 1.0
    assert pb.mcc(truth, ~truth) == -1.0


def test_mcc_degenerate_cases_are_zero() -> None:
    truth = np.array([1, 0, 0, 1, 0], dtype=bool)
    none, every = np.zeros(5, bool), np.ones(5, bool)
    assert pb.mcc(truth, none) == 0.0  # no predicted positives
    assert pb.mcc(truth, every) == 0.0  # no predicted negatives (FEE on two models)
    assert pb.mcc(none, truth) == 0.0  # no true positives
    assert pb.mcc(every, truth) == 0.0  # no true negatives
    assert pb.scores(truth, none) == {"precision": 0.0, "recall": 0.0, "mcc": 0.0}
    assert pb.scores(truth, every)["recall"] == 1.0
    assert pb.scores(truth, every)["precision"] == pytest.approx(0.4)
    with pytest.raises(InputError, match="shape"):
        pb.mcc(truth, np.zeros(4, bool))


def test_mcc_is_the_pearson_correlation_of_the_labels() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        t = rng.random(500) < 0.1
        p = t ^ (rng.random(500) < 0.08)
        assert pb.mcc(t, p) == pytest.approx(np.corrcoef(t, p)[0, 1], abs=1e-12)


def test_medians_count_only_the_models_a_method_has() -> None:
    rows = [{"set": "clean", "method": m, "label": m, "kind": "published", "seconds": None,
             "precision": p, "recall": r, "mcc": c}
            for m, p, r, c in (("a", 0.1, 0.5, 0.2), ("a", 0.3, 0.7, 0.9), ("a", 0.2, 0.6, 0.4),
                               ("b", 0.5, 0.5, 0.5), ("b", 0.7, 0.9, 0.1))]
    med = {r["method"]: r for r in pb.medians(rows)}
    assert med["a"]["models"] == 3 and med["b"]["models"] == 2
    assert (med["a"]["precision"], med["a"]["recall"], med["a"]["mcc"]) == (0.2, 0.6, 0.4)
    assert med["b"]["mcc"] == pytest.approx(0.3) and med["b"]["recall"] == pytest.approx(0.7)
    assert med["a"]["seconds_total"] is None


# --- the published table ---------------------------------------------------------------


def _sources_table() -> dict[tuple[str, str], tuple[float, int]]:
    """MCC and model count of each (set, label) read from SOURCES.md's table."""
    text = (BENCH / "SOURCES.md").read_text()
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    header = next(ln for ln in lines if ln.startswith("| set |"))
    labels = [c.strip() for c in header.strip("|").split("|")][1:]
    out = {}
    for ln in lines:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if not cells[0].endswith(", MCC"):
            continue
        for label, cell in zip(labels, cells[1:], strict=True):
            m = re.fullmatch(r"([0-9.]+)(?: \((\d+) models\))?", cell)
            if m:
                out[(cells[0].removesuffix(", MCC"), label)] = (
                    float(m.group(1)), int(m.group(2) or 9))
    return out


@needs_bench
def test_published_medians_reproduce_the_sources_table() -> None:
    table = _sources_table()
    assert len(table) == 10 and table[("noise4", "PCEDNet")] == (0.299, 8)
    bench = pb.load_benchmark(BENCH)
    assert [len(bench[s]) for s in pb.SETS] == [9, 9]
    rows = [r for s in pb.SETS for m in bench[s] for r in pb.score_model(m, [])]
    med = {(r["set"], r["label"]): r for r in pb.medians(rows)}
    for key, (value, models) in table.items():
        assert med[key]["mcc"] == pytest.approx(value, abs=1e-3), key
        assert med[key]["models"] == models, key
    # "–" in the table: covariance and FEE have no noise4 output at all
    assert ("noise4", "covariance") not in med and ("noise4", "FEE") not in med
    # PCEDNet's missing noise4 model is 6944
    assert [m.name for m in bench["noise4"] if "pced" not in m.methods] == ["6944"]


# --- our baselines ---------------------------------------------------------------------


def _crease_ball(angle_deg: float, n: int = 200_000) -> np.ndarray:
    """Uniform samples of the unit ball's trace on a crease: two half-discs hinged on x."""
    rng = np.random.default_rng(0)
    rad = np.sqrt(rng.random(n))
    phi = rng.random(n) * np.pi  # half-disc: t >= 0
    s, t = rad * np.cos(phi), rad * np.sin(phi)
    half = np.radians(angle_deg) / 2
    side = np.where(rng.random(n) < 0.5, 1.0, -1.0)
    return np.stack([s, side * t * np.cos(half), t * np.sin(half)], axis=1)


@pytest.mark.parametrize("angle", [10.0, 30.0, 90.0, 150.0])
def test_crease_surface_variation_matches_a_sampled_crease(angle: float) -> None:
    X = _crease_ball(angle)
    lam = np.linalg.eigvalsh(np.cov(X.T))
    want = lam[0] / lam.sum()
    assert bp.crease_surface_variation(angle) == pytest.approx(want, rel=0.02)
    assert bp.crease_surface_variation(30.0) == pytest.approx(0.00959, abs=1e-5)


@pytest.mark.parametrize("name", list(bp.POINT_DETECTORS))
def test_point_detectors_find_the_edges_of_acube_grid(name: str) -> None:
    P, dist = cube_grid()
    out = bp.POINT_DETECTORS[name].detect(P)
    assert out.labels.shape == (len(P),) and out.labels.dtype == bool
    assert out.score.shape == (len(P),)
    np.testing.assert_array_equal(out.labels, out.score >= out.threshold)
    assert out.labels[dist == 0].all()  # every point on the 12 edges
    assert not out.labels[dist >= 3].any()  # none three steps away from them
    assert out.timings["total"] > 0
    if name == "vcm_points":
        assert out.params["h"] == pytest.approx(1 / 12)


@pytest.mark.parametrize("name", list(bp.POINT_DETECTORS))
def test_point_detectors_are_scale_and_translation_free(name: str) -> None:
    P, _ = cube_grid(9)
    # jittered by 1e-4 steps: on an exact grid the k-th nearest neighbour is a tie that
    # rounding breaks either way
    P = P + np.random.default_rng(4).normal(scale=1e-4 / 8, size=P.shape)
    det = bp.POINT_DETECTORS[name]
    a, b = det.detect(P), det.detect(P * 37.5 + np.array([1e3, -2.0, 5.0]))
    # the VCM's quadrature grid follows the scale, but a grid point next to a bisector
    # of the jittered points may go either way (well within its 0.006 quadrature error)
    tol = 2e-3 if name == "vcm_points" else 1e-9
    np.testing.assert_allclose(a.score, b.score, atol=tol)
    assert np.mean(abs(a.score - b.score) > 1e-9) < 0.02  # only a few points move


def test_surface_variation_of_a_plane_and_a_sphere() -> None:
    rng = np.random.default_rng(1)
    plane = np.c_[rng.random((400, 2)), np.zeros(400)]
    assert bp.surface_variation(plane, 16).max() < 1e-12
    sph = rng.normal(size=(3000, 3))
    sph /= np.linalg.norm(sph, axis=1, keepdims=True)
    sv = bp.surface_variation(sph, 16)
    # a cap of angular radius a (16 of 3000 points: area fraction 16/3000) has
    # λ0/Σλ ≈ a² / 24 for small a (normal variance a⁴/48 over tangential a²/2)
    a2 = 4 * 16 / 3000
    assert np.median(sv) == pytest.approx(a2 / 24, rel=0.35)
    assert not bp.POINT_DETECTORS["surface_variation"].detect(sph).labels.any()


def test_every_default_has_its_reason() -> None:
    for det in bp.POINT_DETECTORS.values():
        why = det.why()
        assert set(why) == set(det.default_params()) and all(len(w) > 20 for w in why.values())
        assert list(det.sweep) == sorted(det.sweep)


def test_point_errors_are_one_line_input_errors() -> None:
    det = bp.POINT_DETECTORS["surface_variation"]
    cases = [(np.zeros((10, 2)), "shape"), (np.array([[0, 0, np.nan]] * 20), "finite"),
             (np.random.default_rng(0).random((4, 3)), "at least")]
    for P, msg in cases:
        for d in bp.POINT_DETECTORS.values():
            with pytest.raises(InputError, match=msg) as exc:
                d.detect(P)
            assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="all points coincide"):
        bp.POINT_DETECTORS["vcm_points"].detect(np.ones((10, 3)))
    with pytest.raises(InputError, match="k must be"):
        bp.SurfaceVariationParams(k=2)
    with pytest.raises(InputError, match="threshold"):
        bp.VCMPointsParams(threshold=0.7)
    assert det.detect(np.random.default_rng(0).random((30, 3))).labels.shape == (30,)


# --- the harness -----------------------------------------------------------------------


def _fake_benchmark(folder: Path) -> None:
    P, dist = cube_grid(9)
    truth = dist == 0
    rng = np.random.default_rng(2)
    for name in ("0001", "0002"):
        for s in pb.SETS:
            Q = P + (rng.normal(scale=0.002, size=P.shape) if s == "noise4" else 0.0)
            arrays = {"points": Q, "normals": np.full_like(P, np.nan), "truth": truth,
                      "method_ecnet": truth ^ (rng.random(len(P)) < 0.05)}
            if name == "0001":
                arrays["method_pced"] = truth
            np.savez(folder / f"{name}_{s}.npz", **arrays)


def test_the_harness_writes_its_tables(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    data.mkdir()
    _fake_benchmark(data)
    seen: list[np.ndarray] = []
    sv = bp.POINT_DETECTORS["surface_variation"]
    spy = bp.PointDetector(**{**sv.__dict__, "run": lambda P, p: (seen.append(P),
                                                                  sv.run(P, p))[1]})
    monkeypatch.setitem(bp.POINT_DETECTORS, "surface_variation", spy)
    out = tmp_path / "out"
    # the fake clouds are no surfaces: the baselines only (voroskel has its own test)
    res = pb.run(data, out, detectors=list(bp.POINT_DETECTORS), log=lambda s: None)
    # the detectors get the points, nothing else (the NaN normals would show)
    assert len(seen) == 4 and all(np.isfinite(P).all() for P in seen)
    med = {(r["set"], r["method"]): r for r in res["medians"]}
    assert med[("clean", "pced")]["models"] == 1 and med[("clean", "pced")]["mcc"] == 1.0
    assert med[("clean", "ecnet")]["models"] == 2
    for s in pb.SETS:
        for name in bp.POINT_DETECTORS:
            assert med[(s, name)]["models"] == 2 and med[(s, name)]["seconds_total"] > 0
            ub = med[(s, f"{name}_upper_bound")]
            assert ub["mcc"] >= med[(s, name)]["mcc"] - 1e-12
    rows = [r for r in res["rows"] if r["method"] == "ecnet" and r["set"] == "clean"]
    want = np.median([pb.mcc(np.load(data / f"{r['model']}_clean.npz")["truth"],
                             np.load(data / f"{r['model']}_clean.npz")["method_ecnet"])
                      for r in rows])
    assert med[("clean", "ecnet")]["mcc"] == pytest.approx(want)
    md = (out / "points_benchmark.md").read_text()
    assert "## clean" in md and "## noise4" in md and "upper bound" in md
    assert "| PCEDNet | 1.000 | \u2013 |" in md  # per model: 0002 has no PCEDNet labels
    assert "| PCEDNet | published | 1.000 | 1.000 | 1.000 | 1 |" in md
    stored = json.loads((out / "points_benchmark.json").read_text())
    assert stored["medians"] == json.loads(json.dumps(res["medians"]))
    assert set(stored["config"]["detectors"]) == set(bp.POINT_DETECTORS)


def test_harness_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        pb.load_benchmark(tmp_path / "nope")
    with pytest.raises(InputError, match=r"no \*_clean\.npz"):
        pb.load_benchmark(tmp_path)
    np.savez(tmp_path / "0001_clean.npz", points=np.zeros((3, 3)))
    with pytest.raises(InputError, match="missing truth"):
        pb.load_model(tmp_path / "0001_clean.npz")
    np.savez(tmp_path / "0002_clean.npz", points=np.zeros((3, 3)), truth=np.zeros(4, bool))
    with pytest.raises(InputError, match="truth not one label per point"):
        pb.load_model(tmp_path / "0002_clean.npz")
    with pytest.raises(InputError, match="not a benchmark file name"):
        pb.load_model(tmp_path / "0001_other.npz")
    assert pb.main(["--data", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2


def test_voroskel_is_scored_beside_the_baselines() -> None:
    from voroskel.datasets.point_shapes import box_points

    assert next(iter(pb.all_detectors())) == "voroskel"
    assert set(bp.POINT_DETECTORS) < set(pb.all_detectors())
    box = box_points(3000, seed=0)
    truth = np.logical_or(*box.labels(1.0))  # within one spacing of an edge
    out = pb.VOROSKEL.detect(box.points)
    assert out.labels.shape == truth.shape and out.labels.dtype == bool
    s = pb.scores(truth, out.labels)
    # the cube's edges are found (a broken path gives MCC near 0)
    assert s["precision"] > 0.8 and s["mcc"] > 0.5, s
    assert np.isfinite(out.score).all()
    # its labels are its score's threshold: the sweep gives the tuned upper bound
    np.testing.assert_array_equal(out.labels, out.score >= out.threshold)
    assert pb.VOROSKEL.sweep and 1.0 in pb.VOROSKEL.sweep
    assert pb.VOROSKEL.why() == {"preset": pb.VoroskelCloudParams.__dataclass_fields__[
        "preset"].metadata["why"]}
