"""The metrics on hand-made cases with known answers, and the small comparison run."""

# ruff: noqa: RUF001  (the report is written with σ, ×, – and − on purpose)

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

from analysis import compare
from voroskel.datasets import metrics
from voroskel.datasets.metrics import RAVINE, RIDGE, Truth, evaluate


def line_truth(length: float = 10.0, label: int = RIDGE) -> Truth:
    """One true segment from the origin along x, h = 1."""
    seg = np.array([[[0.0, 0.0, 0.0], [length, 0.0, 0.0]]])
    return Truth("line", seg, np.array([label]), h=1.0)


def chain(x0: float, x1: float, y: float = 0.0, n: int = 8, start: int = 0):
    """Vertices and edges of a straight chain of ``n`` edges from (x0, y) to (x1, y)."""
    x = np.linspace(x0, x1, n + 1)
    V = np.stack([x, np.full_like(x, y), np.zeros_like(x)], 1)
    E = np.stack([np.arange(n), np.arange(1, n + 1)], 1) + start
    return V, E


def two_chains(*specs):
    Vs, Es, k = [], [], 0
    for x0, x1, y in specs:
        V, E = chain(x0, x1, y, start=k)
        Vs.append(V)
        Es.append(E)
        k += len(V)
    return np.concatenate(Vs), np.concatenate(Es)


def test_half_on_half_off_gives_known_precision_and_recall() -> None:
    # detected: x in [0, 4] on the truth, and [0, 4] far away (y = 10);
    # tolerance 1: the true part within 1 of the detection is x in [0, 5]
    V, E = two_chains((0, 4, 0.0), (0, 4, 10.0))
    on = np.ones(len(E), bool)
    r = evaluate(line_truth(), V, E, on, ~on, tol=1.0)
    assert r["precision"] == pytest.approx(0.5, abs=1e-9)
    assert r["recall"] == pytest.approx(0.5, abs=0.03)  # sampling: within h/4
    assert r["f1"] == pytest.approx(0.5, abs=0.02)
    assert r["precision_ridge"] == pytest.approx(0.5, abs=1e-9)
    assert np.isnan(r["f1_ravine"])  # no true ravine
    # half the detected length is on the truth (distance 0), half at distance 10
    assert r["det_to_true_mean"] == pytest.approx(5.0, abs=0.05)
    assert r["det_to_true_p95"] == pytest.approx(10.0, abs=0.05)
    # the truth beyond x = 4 is up to 6 away from the detection
    assert r["true_to_det_mean"] == pytest.approx((0.4 * 0 + 0.6 * 3.0), abs=0.05)
    assert r["conf_ridge_as_ridge"] == pytest.approx(0.5, abs=1e-9)
    assert r["conf_ridge_as_none"] == pytest.approx(0.5, abs=1e-9)


def test_tolerance_decides_matching_of_an_offset_detection() -> None:
    V, E = chain(0, 10, y=1.5)  # parallel, 1.5 h away, full length
    on = np.ones(len(E), bool)
    far = evaluate(line_truth(), V, E, on, ~on, tol=1.0)
    near = evaluate(line_truth(), V, E, on, ~on, tol=2.0)
    assert far["precision"] == 0 and far["recall"] == 0 and far["f1"] == 0
    assert near["precision"] == pytest.approx(1.0) and near["recall"] == pytest.approx(1.0)
    assert near["det_to_true_mean"] == pytest.approx(1.5, abs=0.01)  # truth sampled at h/10
    assert near["true_to_det_p95"] == pytest.approx(1.5, abs=0.01)


def test_wrong_label_fails_typed_but_not_untyped_measures() -> None:
    V, E = chain(0, 10)
    on = np.ones(len(E), bool)
    r = evaluate(line_truth(label=RIDGE), V, E, ~on, on, tol=1.0)  # detected as ravine
    assert r["f1"] == 0 and r["precision"] == 0 and r["recall"] == 0
    assert r["f1_any"] == pytest.approx(1.0)
    assert r["conf_ravine_as_ridge"] == pytest.approx(1.0)
    assert r["label_confusion"] == pytest.approx(1.0)
    ok = evaluate(line_truth(label=RIDGE), V, E, on, ~on, tol=1.0)
    assert ok["f1"] == pytest.approx(1.0) and ok["label_confusion"] == 0


def test_typed_scores_pool_both_classes_by_length() -> None:
    # truth: a ridge [0, 10] at y = 0 and a ravine [0, 10] at y = 20;
    # detection: the ridge fully as ridge, the ravine's first half as ridge (wrong)
    seg = np.array([[[0, 0, 0], [10, 0, 0]], [[0, 20, 0], [10, 20, 0]]], float)
    truth = Truth("two", seg, np.array([RIDGE, RAVINE]), h=1.0)
    V, E = two_chains((0, 10, 0.0), (0, 5, 20.0))
    ridge = np.ones(len(E), bool)
    r = evaluate(truth, V, E, ridge, ~ridge, tol=0.5)
    assert r["precision"] == pytest.approx(10 / 15)
    assert r["recall"] == pytest.approx(10 / 20, abs=0.02)
    assert r["recall_ridge"] == pytest.approx(1.0) and r["recall_ravine"] == 0
    assert r["precision_any"] == pytest.approx(1.0)
    assert r["recall_any"] == pytest.approx(15.5 / 20, abs=0.02)  # ravine half + tol
    assert r["f1_ravine"] == 0


def test_nothing_detected() -> None:
    V, E = chain(0, 10)
    off = np.zeros(len(E), bool)
    r = evaluate(line_truth(), V, E, off, off)
    assert np.isnan(r["precision"]) and r["recall"] == 0 and r["f1"] == 0
    assert np.isnan(r["det_to_true_mean"]) and np.isnan(r["true_to_det_mean"])


def test_evaluator_scores_agree_with_one_shot_evaluation() -> None:
    V, E = two_chains((0, 4, 0.0), (2, 9, 0.7), (0, 10, 5.0))
    rng = np.random.default_rng(0)
    ev = metrics.Evaluator(line_truth(), V, E, tol=1.0)
    for _ in range(5):
        ridge, ravine = rng.random(len(E)) < 0.5, rng.random(len(E)) < 0.3
        a = ev.scores(ridge, ravine)
        b = evaluate(line_truth(), V, E, ridge, ravine, tol=1.0)
        for k, v in a.items():
            assert v == pytest.approx(b[k], nan_ok=True)


def test_sampling_weights_sum_to_the_length() -> None:
    P0 = np.array([[0, 0, 0], [1, 1, 1]], float)
    P1 = np.array([[3, 4, 0], [1, 1, 1.05]], float)
    p, w, owner = metrics.sample_segments(P0, P1, 0.5)
    np.testing.assert_allclose(p[owner == 0][[0, -1]], [[0.15, 0.2, 0], [2.85, 3.8, 0]])
    assert w[owner == 0].sum() == pytest.approx(5.0)
    assert w[owner == 1].sum() == pytest.approx(0.05)
    assert (owner == 0).sum() == 10 and (owner == 1).sum() == 1


# --- the small comparison run --------------------------------------------------------


COMMITTED = Path(compare.__file__).resolve().parent / "results"


def digest(folder: Path) -> dict[str, str]:
    """SHA-256 of every file of a folder, by name."""
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.iterdir()) if f.is_file()}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``python -m analysis.compare --quick`` as a user types it: no --out."""
    base = tmp_path_factory.mktemp("tmp")
    before = digest(COMMITTED)
    mp = pytest.MonkeyPatch()
    mp.setattr(tempfile, "tempdir", str(base))  # where mkdtemp makes its folders
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            assert compare.main(["--quick"]) == 0
    finally:
        mp.undo()
    made = [d for d in base.iterdir() if d.is_dir()]
    assert len(made) == 1 and made[0].name.startswith("voroskel-compare-quick-")
    out = made[0]
    # the folder is named to the user, and the committed full report is left alone
    assert printed.getvalue().splitlines()[0] == f"--quick without --out: writing to {out}"
    assert digest(COMMITTED) == before
    return out, json.loads((out / "results.json").read_text())


def test_quick_run_writes_consistent_outputs(quick) -> None:
    out, _ = quick
    for name in ("comparison.md", "results.csv", "results.json", "f1_matched_vs_sigma.png",
                 "f1_vs_sigma.png", "f1_matched_any_vs_sigma.png"):
        assert (out / name).stat().st_size > 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    data = json.loads((out / "results.json").read_text())
    n_cases = len(compare.QUICK_SIGMAS) + 2  # noise levels, midpoint, retessellated
    assert len(rows) == len(data["rows"]) == n_cases * len(compare.METHODS)
    assert {r["method"] for r in rows} == set(compare.METHODS)
    for r, j in zip(rows, data["rows"], strict=True):
        assert r["method"] == j["method"] and r["shape"] == j["shape"]
        assert float(r["f1"]) == pytest.approx(j["f1"], abs=1e-5)
        assert float(r["f1_matched"]) == pytest.approx(j["f1_matched"], abs=1e-5)
        # the tuned sweep contains the fixed threshold: it can only be as good or better
        if not r["method"].startswith("voroskel"):
            assert float(r["tuned_f1"]) >= float(r["f1"]) - 1e-9
            assert float(r["tuned_f1_matched"]) >= float(r["f1_matched"]) - 1e-9
        # F1 is the harmonic mean of the pooled precision and recall, both metrics;
        # one-to-one matching can only lower precision and recall
        for suffix in ("", "_matched"):
            prec, rc = float(r[f"precision{suffix}"] or 0), float(r[f"recall{suffix}"])
            assert float(r[f"f1{suffix}"]) == pytest.approx(
                0 if prec + rc == 0 else 2 * prec * rc / (prec + rc), abs=1e-5)
        assert float(r["recall_matched"]) <= float(r["recall"]) + 0.01
        # curve quality is in the CSV for every method
        assert r["polylines"] != "" and float(r["polylines"]) >= 0
    # noisy inputs are judged at clean positions (voroskel: via its Loop subdivision)
    for r in rows:
        if float(r["sigma_pct"]) > 0:
            assert r["judged_by"].startswith("clean"), r


def test_quick_report_tables_match_the_csv(quick) -> None:
    out, _ = quick
    md = (out / "comparison.md").read_text()
    rows = list(csv.DictReader(open(out / "results.csv")))
    clean = {r["method"]: r for r in rows
             if r["condition"] == "noise" and float(r["sigma_pct"]) == 0}
    section = md.split("### σ = 0 (clean meshes)")[1].split("###")[0]
    line = next(ln for ln in section.splitlines() if ln.startswith("| lens "))
    cells = [c.strip() for c in line.strip("|").split("|")]
    n = len(compare.METHODS)
    values = [c.replace("*", "").replace("≈", "").strip() for c in cells[1:1 + n]]
    # each cell: the one-to-one F1, the length-based one in brackets
    assert values == [f"{float(clean[m]['f1_matched']):.2f} ({float(clean[m]['f1']):.2f})"
                      for m in compare.METHODS]
    # the best by the headline is bold, and the last column names the near ones
    # (methods tied at the CSV's precision: the report's full precision picks one)
    top = max(float(clean[m]["f1_matched"]) for m in compare.METHODS)
    bold = [m for m in compare.METHODS if cells[1 + compare.METHODS.index(m)].startswith("**")]
    assert len(bold) == 1 and float(clean[bold[0]]["f1_matched"]) >= top - 1e-6
    best = bold[0]
    near = [m for m in compare.METHODS if m != best
            and abs(float(clean[m]["f1_matched"]) - float(clean[best]["f1_matched"])) <= 0.005]
    labels = compare.method_records(compare.voroskel.Params())
    assert cells[-1] == (", ".join(labels[m]["label"] for m in near) or "none")
    assert "upper bound" in md and "## Curve quality" in md
    assert re.search(r"\| lens \| .*\(\d", md)  # time table has vertex counts


def test_comparison_methods_come_from_the_detector_registry() -> None:
    from voroskel.baselines import DETECTORS
    from voroskel.params import Params

    assert compare.METHODS == ("voroskel_paper", "voroskel_robust", *DETECTORS)
    rec = compare.method_records(Params())
    assert list(rec) == list(compare.METHODS)
    for name, det in DETECTORS.items():
        assert rec[name]["label"] == det.label and rec[name]["sweep"] == list(det.sweep)
        assert rec[name]["params"] == det.params  # every fixed number is recorded
    # voroskel's prose is read from Params, not typed in
    assert "≥ 1,234 vertices" in compare.voroskel_summary(Params(min_vertices=1234))


# --- the command line: where it writes, what it refuses, what --help says ------------


def full_config() -> dict:
    """The ``config`` of a full run, as ``results.json`` records it."""
    return {"command": "python -m analysis.compare", "data": "meshes",
            "sigmas_pct": list(compare.SIGMAS), "seeds": compare.SEEDS,
            "tol_h": compare.TOL, "quick": False}


def test_a_partial_run_does_not_replace_a_full_report(tmp_path: Path, capsys,
                                                      monkeypatch) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps({"config": full_config(), "rows": []}))
    before = digest(folder)
    monkeypatch.delenv("VOROSKEL_DATA", raising=False)
    for argv, why in ((["--quick"], "--quick"),
                      ([], "no data folder"),
                      (["--data", str(tmp_path), "--seeds", "1"], "other --sigmas")):
        assert compare.main([*argv, "--out", str(folder)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and why in err, err
        assert f"{folder} holds the full report" in err and "--force" in err
        assert digest(folder) == before  # nothing written
    # the committed report is refused the same way
    if compare.holds_full_report(COMMITTED):
        assert compare.main(["--quick", "--out", str(COMMITTED)]) == 2
        assert "holds the full report" in capsys.readouterr().err


def test_which_reports_count_as_full(tmp_path: Path, quick) -> None:
    out, _ = quick
    assert not compare.holds_full_report(out)  # a quick run's report may be rewritten
    assert not compare.holds_full_report(tmp_path)  # nothing there
    assert compare.is_full_protocol(full_config())
    for change in ({"quick": True}, {"data": None}, {"seeds": 1}, {"tol_h": 3.0},
                   {"sigmas_pct": [0.0, 0.5]}):
        assert not compare.is_full_protocol({**full_config(), **change}), change
    (tmp_path / "results.json").write_text("{not json")
    assert compare.holds_full_report(tmp_path)  # unreadable: kept, not overwritten


def test_help_shows_every_default_and_the_robust_default(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        compare.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m analysis.compare")
    options = re.split(r"\n  (?=--)", text.split("\noptions:\n", 1)[1])[1:]
    names = [o.split()[0] for o in options]
    assert {"--data", "--out", "--quick", "--seeds", "--sigmas", "--tol", "--rewrite",
            "--force"} <= set(names)
    for o in options:
        assert "(default: " in " ".join(o.split()), o
    flat = " ".join(text.split())
    assert "default: analysis/results; with --quick a new temporary folder" in flat
    # voroskel's default is the robust method; the paper's recipe is a preset
    assert "with its defaults (the paper's" not in flat
    assert "its default, the robust method, and ``--preset paper``, the paper's recipe" in flat
