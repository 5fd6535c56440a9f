"""A run repeats: from its own summary, with or without the compiled kernels, whatever
parameter is changed, and under other processor kernels of the BLAS."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

import voroskel
from voroskel import _native
from voroskel.cli import main
from voroskel.datasets import shapes
from voroskel.datasets import truth as truths
from voroskel.mesh.adjacency import Topology
from voroskel.mesh.write import write_ply
from voroskel.params import FLAT, LEAVES, Params, RobustParams
from voroskel.robust.detect import detect

ROOT = Path(__file__).resolve().parent.parent
COMPILED = _native.built("_crests")


def noisy(V: np.ndarray, pct: float, seed: int) -> np.ndarray:
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    return V + np.random.default_rng(seed).normal(size=V.shape) * (pct / 100 * diag)


def both_ways(mesh: Topology, params: RobustParams):
    out = []
    for flag in (True, False):
        with _native.use_compiled(flag):
            out.append(detect(mesh, params))
    return out


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 1.0


@pytest.fixture(scope="module")
def small_noisy_block() -> Topology:
    V, F, _ = truths.block_case(h=0.14)  # about 2,300 vertices: creases and crests
    return Topology.from_arrays(noisy(V, 0.25, 5), F)


def test_extract_repeats_a_run_from_its_own_summary(tmp_path: Path) -> None:
    V, F, _ = truths.lens_case(n_rings=16, n_around=64)
    mesh = tmp_path / "lens.ply"
    write_ply(mesh, noisy(V, 0.3, 2), F)
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["extract", str(mesh), "-o", str(first), "-q", "--subdivide", "0",
                 "--sensitivity", "1.3", "--crests-rho-min", "4.5", "--creases-gap", "3"]) == 0
    summary = json.loads((first / "summary.json").read_text())
    assert summary["voroskel_version"] == voroskel.__version__
    assert tuple(int(x) for x in voroskel.__version__.split(".")[:2]) >= (0, 2)
    assert summary["params"]["robust"]["crests"]["rho_min"] == 4.5
    # every parameter is recorded, by section
    assert Params.from_dict(summary["params"]).to_flat() == \
        Params().replace(subdivide=0, sensitivity=1.3, crests_rho_min=4.5,
                         creases_gap=3.0).to_flat()
    assert main(["extract", str(mesh), "-o", str(again), "-q", "--params",
                 str(first / "summary.json")]) == 0
    for name in ("ridges.ply", "ravines.ply", "ridges.obj", "ravines.obj", "surface.ply",
                 "ridge_lines.ply", "ravine_lines.ply", "ridge_lines.obj", "lines_surface.ply"):
        assert (first / name).read_bytes() == (again / name).read_bytes(), name
    assert json.loads((again / "summary.json").read_text())["params"] == summary["params"]


@pytest.mark.skipif(not COMPILED, reason="the compiled kernels are not built")
def test_every_robust_parameter_gives_the_same_lines_with_and_without_kernels(
        small_noisy_block: Topology) -> None:
    """Change each robust parameter in turn: the compiled and the numpy path still agree,
    so no parameter is lost (or fixed) on its way into compiled code."""
    base = Params()
    changed = 0
    for name, path in FLAT.items():
        if path[0] != "robust":
            continue
        value = getattr(base.robust, path[1]) if len(path) == 2 else \
            getattr(getattr(base.robust, path[1]), path[2])
        new = _changed(value, LEAVES[name].metadata)
        try:
            params = base.replace(**{name: new}).robust
        except Exception:  # a bound shared with another parameter: halve instead
            params = base.replace(**{name: _changed(value, LEAVES[name].metadata, 0.8)}).robust
        a, b = both_ways(small_noisy_block, params)
        assert jaccard(a.ridge, b.ridge) >= 0.99 and jaccard(a.ravine, b.ravine) >= 0.99, name
        changed += 1
    assert changed >= 70


def _changed(value: object, meta: dict, factor: float = 1.25) -> object:
    """Another valid value of a parameter."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, str):
        return next(c for c in meta["choices"] if c != value)
    if isinstance(value, int):
        return value + 1 if meta["high"] is None or value + 1 <= meta["high"] else value - 1
    v = float(value) * factor if value else 0.5
    if meta["high"] is not None:
        v = min(v, meta["high"])
    return v


@pytest.mark.skipif(not COMPILED, reason="the compiled kernels are not built")
def test_the_issue_case_changed_crest_parameters_agree_with_and_without_kernels() -> None:
    # reported against 0.1: 243 ridge edges compiled (the constants of the C code) and
    # 213 in numpy with kfield_tukey 1.5 and min_points 40
    V, F = shapes.ellipsoid(level=5, seed=3)
    mesh = Topology.from_arrays(noisy(V, 0.25, 1), F)
    params = Params().replace(crests_kfield_tukey=1.5, crests_min_points=40).robust
    a, b = both_ways(mesh, params)
    np.testing.assert_array_equal(a.ridge, b.ridge)
    np.testing.assert_array_equal(a.ravine, b.ravine)
    default = detect(mesh, RobustParams())
    assert (a.ridge != default.ridge).any()  # the parameters did reach the fits


@pytest.mark.skipif(not COMPILED, reason="the compiled kernels are not built")
@pytest.mark.parametrize("name", ["ellipsoid", "lens", "twin", "peanut", "block",
                                  "block_irregular"])
def test_comparison_shapes_give_the_same_lines_with_and_without_kernels(name: str) -> None:
    V, F, _ = {"ellipsoid": truths.ellipsoid_case, "lens": truths.lens_case,
               "twin": truths.twin_case, "peanut": truths.peanut_case,
               "block": truths.block_case,
               "block_irregular": lambda: truths.block_case(irregular=True)}[name]()
    for pct in (0.0, 0.5):
        mesh = Topology.from_arrays(noisy(V, pct, 0), F)
        for params in (RobustParams(), RobustParams(sensitivity=1.6)):
            a, b = both_ways(mesh, params)
            assert jaccard(a.ridge | a.ravine, b.ridge | b.ravine) >= 0.99, (pct, params)


@pytest.mark.parametrize("pct", [0.25, 1.0])
def test_more_sensitivity_draws_more_lines_and_keeps_the_others(pct: float) -> None:
    V, F, t = truths.block_case()
    mesh = Topology.from_arrays(noisy(V, pct, 3), F)
    lengths, mids = [], []
    for s in (0.5, 1.0, 2.0):
        f = detect(mesh, RobustParams(sensitivity=s))
        e = mesh.ev[f.ridge | f.ravine]
        lengths.append(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1).sum())
        mids.append(V[e].mean(axis=1))
    assert lengths[0] < lengths[1] < lengths[2]  # measured: 457 < 477 < 493 h at 0.25 %
    for fewer, more in itertools.pairwise(mids):
        d, _ = cKDTree(more).query(fewer)
        assert (d <= 2 * t.h).mean() > 0.95  # what a duller setting finds stays found


_BLAS_CASE = """
import hashlib, json, sys
import numpy as np
from voroskel.datasets import truth
from voroskel.mesh.adjacency import Topology
from voroskel.robust.detect import detect
V, F, _ = truth.block_case(irregular=True)
diag = float(np.linalg.norm(np.ptp(V, axis=0)))
V = V + np.random.default_rng(7).normal(size=V.shape) * (0.1 / 100 * diag)
f = detect(Topology.from_arrays(V, F))
print(json.dumps([hashlib.sha1(V.tobytes()).hexdigest(), hashlib.sha1(f.ridge).hexdigest(),
                  hashlib.sha1(f.ravine).hexdigest(), int(f.ridge.sum()), int(f.ravine.sum())]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="OpenBLAS core types (x86)")
def test_a_robust_case_gives_the_same_lines_under_two_blas_kernel_types() -> None:
    """The case the 0.1 comparison moved on: 756 against 764 ridge edges on two
    machines, and three different counts under three OPENBLAS_CORETYPE settings."""
    import platform

    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the core types named here are x86's")
    out = []
    for core in ("Haswell", "Prescott"):
        env = {**os.environ, "OPENBLAS_CORETYPE": core}
        proc = subprocess.run([sys.executable, "-c", _BLAS_CASE], capture_output=True,
                              text=True, env=env, cwd=ROOT, timeout=300)
        assert proc.returncode == 0, proc.stderr
        out.append(json.loads(proc.stdout))
    assert out[0] == out[1]


def test_the_scaled_thresholds_are_what_the_detectors_use() -> None:
    # the sensitivity applied once: the scaled set at sensitivity 1 is the same run
    V, F, _ = truths.lens_case(n_rings=12, n_around=48)
    mesh = Topology.from_arrays(noisy(V, 0.5, 1), F)
    scaled = RobustParams(sensitivity=1.7).scaled()
    a, b = detect(mesh, RobustParams(sensitivity=1.7)), detect(mesh, scaled)
    np.testing.assert_array_equal(a.ridge, b.ridge)
    np.testing.assert_array_equal(a.ravine, b.ravine)
    assert dataclasses.replace(scaled, sensitivity=1.0) == scaled
