"""The whole method end to end, on analytic shapes and on the paper's models."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel._native import delaunay_worker
from voroskel.datasets import shapes
from voroskel.mesh import mesh_from_arrays
from voroskel.mesh import properties as prop
from voroskel.pipeline import ROBUST_STAGES, STAGES


@pytest.fixture(scope="module", params=["paper", "robust"])
def lens_result(request):
    """The lens by each method: the paper's sharp skeletal edges and the robust lines."""
    V, F, crease = shapes.lens()
    return V, crease, voroskel.extract((V, F), preset=request.param, subdivide=0)


def test_lens_crease_is_found_as_a_ridge(lens_result) -> None:
    V, crease, r = lens_result
    ev = r.surface.ev_indices()
    on = np.zeros(len(V), bool)
    on[crease] = True
    crease_edges = on[ev].all(axis=1)
    ridge = prop.get_array(r.surface, prop.E_RIDGE)
    recall = (ridge & crease_edges).sum() / crease_edges.sum()
    assert recall > 0.9
    # the ridge edges lie on or next to the crease: within two edge lengths
    rc = np.hypot(*V[crease[0], :2])
    dist = np.hypot(np.hypot(V[:, 0], V[:, 1]) - rc, V[:, 2])
    h = np.linalg.norm(V[ev[:, 0]] - V[ev[:, 1]], axis=1).mean()
    assert (dist[ev[ridge]].max(axis=1) < 2 * h).mean() > 0.95
    # a convex lens has no ravine; its crease is one loop, split only where a stray
    # edge joins it, so the polylines are few and long
    assert prop.get_array(r.surface, prop.E_RAVINE).sum() == 0
    assert (ridge & ~crease_edges).sum() <= 0.05 * crease_edges.sum()
    assert sum(len(p) - 1 for p in r.ridges) == ridge.sum()
    assert sum(len(p) - 1 for p in r.ridges if len(p) > 5) > 0.9 * crease_edges.sum()


@pytest.mark.parametrize("preset", ["paper", "robust"])
def test_ellipsoid_ridges_lie_on_its_equator(preset: str) -> None:
    # paper: the rim of the medial disk maps to the z = 0 section, the ellipsoid's ridge;
    # robust: the same section as the maximum of k_max along its direction
    V, F = shapes.ellipsoid(seed=3)
    r = voroskel.extract((V, F), preset=preset)
    assert r.params.method == preset
    ev = r.surface.ev_indices()
    ridge = prop.get_array(r.surface, prop.E_RIDGE)
    assert ridge.sum() > 100
    z = np.abs(np.array(r.surface.points())[ev[ridge]][:, :, 2]).max(axis=1)
    assert (z < 0.1).mean() > 0.95  # c = 1: within 10 % of the half-height
    # the rim is long: ridges reach all around it
    ang = np.arctan2(V[ev[ridge][:, 0], 1] / 2, V[ev[ridge][:, 0], 0] / 3)
    assert len(np.unique(np.floor((ang + np.pi) / (2 * np.pi) * 12))) == 12


def test_result_structure_and_summary(lens_result) -> None:
    V, _, r = lens_result
    s = r.summary()
    json.dumps(s, allow_nan=False)
    assert s["mesh"]["vertices"] == len(V)
    for side in ("inner", "outer"):
        sk = getattr(r, side)
        t = s[side]["thresholds"]
        assert t["strong_percentile"] == 1.0 and t["weak_percentile"] == 3.0
        cos = sk.array(prop.E_COS_PHI)
        finite = cos[np.isfinite(cos)]
        if finite.size:
            assert np.mean(finite < t["T_strong"]) == pytest.approx(0.01, abs=0.01)
            c = s[side]["counts"]
            assert c["strong_edges"] <= c["weak_edges"]
            assert c["kept_edges"] <= c["hysteresis_edges"] <= c["weak_edges"]
        # skeletal meshes share the surface's indices
        np.testing.assert_array_equal(sk.mesh.ev_indices(), r.surface.ev_indices())
        assert sk.mesh.n_faces() == r.surface.n_faces()
    assert set(s["timings_s"]) >= {"delaunay", "poles", "smoothing", "sharpness"}
    assert s["features"]["ridge_edges"] == int(prop.get_array(r.surface, prop.E_RIDGE).sum())


def test_kept_edges_pass_the_distance_threshold(lens_result) -> None:
    _, _, r = lens_result
    for sk in (r.inner, r.outer):
        kept = sk.array(prop.E_KEPT)
        d = sk.array(prop.V_DISTANCE)
        ev = sk.mesh.ev_indices()
        assert (d[ev[kept]] < sk.thresholds["T_dist"]).all()
        assert not (kept & ~sk.array(prop.E_HYSTERESIS)).any()


def test_invalid_poles_exclude_their_triangles() -> None:
    V, F = shapes.torus(n_major=60, n_minor=24, jitter=0.2)
    r = voroskel.extract((V, F), voroskel.Params(subdivide=0))
    out = r.outer
    valid_v = out.array(prop.V_VALID)
    assert 0 < valid_v.sum() < len(V)
    valid_f = out.array(prop.F_VALID)
    Fs = out.mesh.fv_indices()
    assert not valid_f[~valid_v[Fs].all(axis=1)].any()
    cos = out.array(prop.E_COS_PHI)
    ef = out.mesh.ef_indices()
    touching_invalid = ~(valid_f[ef].all(axis=1) & (ef >= 0).all(axis=1))
    assert np.isnan(cos[touching_invalid]).all()


def test_accepts_openmesh_and_arrays_alike() -> None:
    V, F = shapes.torus(n_major=40, n_minor=16)
    p = voroskel.Params(subdivide=0)
    a = voroskel.extract((V, F), p)
    b = voroskel.extract(mesh_from_arrays(V, F), p)
    np.testing.assert_array_equal(prop.get_array(a.surface, prop.E_RIDGE),
                                  prop.get_array(b.surface, prop.E_RIDGE))


def test_deterministic() -> None:
    V, F = shapes.demo_shape(4)
    a = voroskel.extract((V, F))
    b = voroskel.extract((V, F))
    for name in (prop.E_RIDGE, prop.E_RAVINE):
        np.testing.assert_array_equal(prop.get_array(a.surface, name),
                                      prop.get_array(b.surface, name))
    assert [p.tolist() for p in a.ridges] == [p.tolist() for p in b.ridges]


@pytest.mark.parametrize("preset", ["paper", "robust"])
def test_demo_shape_ridges_on_lobe_crests_ravines_in_valleys(preset: str) -> None:
    # radius 1 + 0.35 cos(3 lon)(1 - z²): convex crests along the meridians lon = 0,
    # ±120°, concave valleys along lon = ±60°, 180°
    r = voroskel.extract(shapes.demo_shape(), preset=preset)
    for name, offset in ((prop.E_RIDGE, 0.0), (prop.E_RAVINE, np.pi / 3)):
        mid = r.vertices[r.edges[r.array(name)]].mean(axis=1)
        lon = np.arctan2(mid[:, 1], mid[:, 0]) - offset
        off_meridian = np.abs((3 * lon + np.pi) % (2 * np.pi) - np.pi) / 3
        assert len(mid) > 100, name
        assert np.mean(off_meridian < np.radians(20)) > 0.85, name
        # all three crests (valleys) are found, each with a long share of the edges
        which = np.round(lon / (2 * np.pi / 3)).astype(int) % 3
        share = np.bincount(which[off_meridian < np.radians(20)], minlength=3) / len(mid)
        assert share.min() > 0.2, (name, share)


def test_progress_callback_sees_every_stage() -> None:
    seen: list[tuple[str, float | None]] = []
    voroskel.extract(shapes.torus(n_major=40, n_minor=16),
                     voroskel.Params.preset("paper", subdivide=0),
                     progress=lambda s, t, m: seen.append((s, t)))
    started = [s for s, t in seen if t is None]
    ended = [s for s, t in seen if t is not None]
    assert sorted(started) == sorted(ended)  # the two skeletons' threads interleave
    # every stage of the paper's method is reported, in run order (the skeleton
    # stages once per side); the robust method's own stages only with it
    expected = [s for s in STAGES if s not in ROBUST_STAGES]
    assert set(ended) == set(expected)
    first = sorted(set(ended), key=ended.index)
    assert first == expected


@pytest.mark.data
def test_mannequin_two_rounds_gives_paper_count(data_dir) -> None:
    r = voroskel.extract(data_dir / "mannequin_hoppe_open.off",  # default: auto density
                         voroskel.Params(method="paper"))
    s = r.summary()
    assert s["mesh"]["input_vertices"] == 689
    assert s["mesh"]["subdivision_rounds"] == 2
    assert s["mesh"]["vertices"] == 10_883
    assert s["mesh"]["boundary_edges"] == 21  # the open neck, kept open
    assert s["features"]["ridge_edges"] > 0 and s["features"]["ravine_edges"] > 0
    # every threshold that was used is reported
    for side in ("inner", "outer"):
        assert all(v is not None for v in s[side]["thresholds"].values())


@pytest.mark.data
def test_mannequin_without_smoothing_uses_3_and_5_percent(data_dir) -> None:
    r = voroskel.extract(data_dir / "mannequin_hoppe_open.off",
                         voroskel.Params(smooth_iterations=0))
    t = r.inner.thresholds
    assert (t["strong_percentile"], t["weak_percentile"]) == (3.0, 5.0)
    cos = r.inner.array(prop.E_COS_PHI)
    finite = cos[np.isfinite(cos)]
    assert np.mean(finite < t["T_strong"]) == pytest.approx(0.03, abs=0.002)
    assert np.mean(finite < t["T_weak"]) == pytest.approx(0.05, abs=0.002)
    # sharp skeletal edges fold back: the strongest are far from flat
    assert t["T_strong"] < 0.5


def test_several_components_each_get_their_own_skeleton() -> None:
    # two disjoint tori, the second shifted and inverted: both are handled, the
    # inverted one is turned outward and reported
    V1, F1 = shapes.torus(2.0, 0.6, n_major=80, n_minor=32, jitter=0.2)
    shift = np.array([10.0, 0.0, 0.0])
    V = np.vstack([V1, V1 + shift])
    F = np.vstack([F1, F1[:, ::-1] + len(V1)])
    r = voroskel.extract((V, F), voroskel.Params(subdivide=0))
    assert r.report.components == 2
    assert r.report.flipped_components == 1
    assert any("flipped 1" in w for w in r.warnings)
    inner = r.array(prop.V_POLE_INNER)
    assert r.array(prop.V_POLE_INNER_VALID).all()
    first = shapes.torus_core_distance(inner[: len(V1)])
    second = shapes.torus_core_distance(inner[len(V1):] - shift)
    assert max(first.max(), second.max()) < 0.01


def test_open_mesh_is_processed_and_stays_open() -> None:
    # the upper half of a torus (cut at z = 0): boundary edges are kept, and the
    # inner poles of the remaining vertices still lie near the core circle
    V, F = shapes.torus(2.0, 0.6, n_major=120, n_minor=48, jitter=0.2)
    keep = (V[F][:, :, 2] > 0.05).all(axis=1)
    r = voroskel.extract((V, F[keep]), voroskel.Params(subdivide=0))
    assert r.report.boundary_edges > 0
    assert (r.surface.ef_indices() < 0).any()
    iv = r.array(prop.V_POLE_INNER_VALID)
    assert iv.mean() > 0.95
    core = shapes.torus_core_distance(r.array(prop.V_POLE_INNER)[iv])
    assert np.median(core) < 0.01


def test_keyword_parameters() -> None:
    V, F = shapes.torus(n_major=40, n_minor=16)
    a = voroskel.extract((V, F), subdivide=0, method="paper")
    b = voroskel.extract((V, F), voroskel.Params(subdivide=0, method="paper"))
    assert a.params == b.params
    np.testing.assert_array_equal(a.array(prop.E_RIDGE), b.array(prop.E_RIDGE))
    c = voroskel.extract((V, F), preset="paper", subdivide=0)
    assert c.params == a.params
    d = voroskel.extract((V, F), subdivide=0, sensitivity=2.0, crests_rho_min=5.0)
    assert d.params.robust.sensitivity == 2.0 and d.params.robust.crests.rho_min == 5.0
    with pytest.raises(voroskel.InputError, match=r"not a parameter: subdivisions"):
        voroskel.extract((V, F), subdivisions=0)
    with pytest.raises(voroskel.InputError, match="params or preset"):
        voroskel.extract((V, F), voroskel.Params(), preset="paper")


def _reversed(mesh: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    V, F = mesh
    return V, F[:, ::-1].copy()


@pytest.mark.skipif(not delaunay_worker.available(), reason="the worker needs Linux")
@pytest.mark.parametrize("case, flipped, beside", [
    ("outward", 0, True),  # the detectors' early run beside the Delaunay is kept
    ("inward", 1, False),  # the orientation flips their mesh: they run again
    ("inward, subdivided", 1, False),  # ... flips the input the fine surface came from
])
def test_robust_detectors_beside_the_delaunay_change_nothing(
        case: str, flipped: int, beside: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    V, F, _ = shapes.stepped_block(h=0.1)  # creases of both kinds
    mesh = _reversed((V, F)) if "inward" in case else (V, F)
    params = voroskel.Params(method="robust", subdivide=None if "subdivided" in case else 0)
    seen: list[str] = []
    early = voroskel.extract(mesh, params, progress=lambda s, t, m: seen.append(s))
    monkeypatch.setattr(delaunay_worker, "available", lambda: False)
    plain = voroskel.extract(mesh, params)
    assert (early.stats["subdivision_rounds"] > 0) == ("subdivided" in case)
    assert early.report.flipped_components == plain.report.flipped_components == flipped
    assert early.stats["robust"]["detected_beside_delaunay"] is beside
    assert plain.stats["robust"]["detected_beside_delaunay"] is False
    assert early.stats["delaunay_worker"]["peak_extra_bytes"] > 0
    assert "delaunay_worker" not in plain.stats
    for name in (prop.V_POLE_INNER, prop.V_POLE_OUTER, prop.V_NORMAL, prop.E_RIDGE,
                 prop.E_RAVINE):
        np.testing.assert_array_equal(early.array(name), plain.array(name), err_msg=name)
    assert early.array(prop.E_RIDGE).any() and early.array(prop.E_RAVINE).any()
    assert early.stats["robust"] == {**plain.stats["robust"],
                                     "detected_beside_delaunay": beside}
    # the robust stages were timed once each, from the run that counted
    assert set(early.timings) == set(plain.timings)
    if beside:  # they started while the Delaunay was running
        assert seen.index("noise") < seen.index("circumcenters")


@pytest.mark.skipif(not delaunay_worker.available(), reason="the worker needs Linux")
def test_a_delaunay_error_in_the_worker_is_the_same_error(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    # a closed mesh squashed flat: it repairs, but its points span no volume
    V, F = shapes.icosphere(3)
    V = V * [1.0, 1.0, 0.0]
    errors = []
    for beside in (True, False):
        monkeypatch.setattr(delaunay_worker, "available", lambda beside=beside: beside)
        with pytest.raises(voroskel.InputError) as info:
            voroskel.extract((V, F), voroskel.Params(method="robust", subdivide=0))
        errors.append((type(info.value), str(info.value)))
    assert errors[0] == errors[1]
    # the Delaunay step's own error, raised in the worker and again in the caller
    assert "coplanar" in errors[0][1] and errors[0][0] is voroskel.DegenerateInputError


@pytest.mark.skipif(not delaunay_worker.available(), reason="the worker needs Linux")
def test_a_refused_worker_runs_the_delaunay_in_process(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    import errno

    V, F, _ = shapes.stepped_block(h=0.1)
    params = voroskel.Params(method="robust", subdivide=0)
    want = voroskel.extract((V, F), params)

    def refused(backend: str) -> None:
        raise OSError(errno.EAGAIN, "Resource temporarily unavailable")

    monkeypatch.setattr(delaunay_worker, "start", refused)
    got = voroskel.extract((V, F), params)
    assert "delaunay_worker" in want.stats
    assert "delaunay_worker" not in got.stats
    assert got.stats["robust"]["detected_beside_delaunay"] is False
    for name in (prop.V_POLE_INNER, prop.E_RIDGE, prop.E_RAVINE):
        np.testing.assert_array_equal(got.array(name), want.array(name))
    assert got.timings["delaunay"] > 0


def _worker_children() -> list[int]:
    """Pids of this process's living Delaunay workers."""
    me, found = os.getpid(), []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == me and b"delaunay_worker" in cmd:
            found.append(int(entry))
    return found


@pytest.mark.skipif(not delaunay_worker.available(), reason="the worker needs Linux")
def test_the_worker_started_before_reading_ends_with_a_bad_file(tmp_path: Path) -> None:
    # the robust method starts its Delaunay worker before it reads the mesh: a file
    # that cannot be read must not leave it behind
    started: list[delaunay_worker.Job] = []
    real = delaunay_worker.start

    def spy(backend: str) -> delaunay_worker.Job:
        started.append(real(backend))
        return started[-1]

    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")  # cut short
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(delaunay_worker, "start", spy)
        with pytest.raises(voroskel.InputError):
            voroskel.extract(bad, voroskel.Params(method="robust"))
    assert len(started) == 1  # it was started ...
    assert started[0].proc.poll() is not None  # ... and has ended
    assert started[0].pid not in _worker_children()


def test_each_robust_stage_is_reported_once() -> None:
    # the merge of creases and crests was timed as a second "crests" stage
    V, F, _ = shapes.stepped_block(h=0.1)
    seen: list[str] = []
    voroskel.extract((V, F), subdivide=0, progress=lambda s, t, m: seen.append(s)
                     if t is None else None)
    for name in ROBUST_STAGES:
        assert seen.count(name) == 1, (name, seen)
    assert "merge" in ROBUST_STAGES


def test_a_subdivision_that_cannot_fit_is_refused_before_any_work(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    from voroskel.cli import app
    from voroskel.pipeline import check_memory, memory_available, memory_estimate

    # the estimate follows the measured bytes per vertex of each backend and method
    p = voroskel.Params(backend="qhull")
    assert memory_estimate(2_000_000, p) > memory_estimate(1_000_000, p)
    assert (memory_estimate(10**6, p) > memory_estimate(10**6, p.replace(method="paper")))
    # 12 GB needed where 8 are left: refused, naming both
    with pytest.raises(voroskel.InputError, match=r"would make 4,000,000 vertices, needing "
                       r"about \d+\.\d GB of memory \(qhull, robust method\) where 8\.0 GB"):
        check_memory(4_000_000, 3, p.replace(subdivide=3), available=8 * 2**30)
    check_memory(1000, 1, p, available=8 * 2**30)  # what fits passes
    avail = memory_available()
    assert avail is None or 0 < avail < 2**50
    # the command line: the bunny's sample subdivided eight times, refused at once
    V, F = shapes.icosphere(3)
    mesh = tmp_path / "ico.off"
    mesh.write_text(f"OFF\n{len(V)} {len(F)} 0\n"
                    + "".join(f"{x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V)
                    + "".join(f"3 {a} {b} {c}\n" for a, b, c in F))
    out = tmp_path / "out"
    for extra in (["--subdivide", "8"], ["--min-vertices", "2000000000"]):
        code = app.main(["extract", str(mesh), "-o", str(out), *extra])
        err = capfd.readouterr().err
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1 and "8 Loop rounds" in err
        assert "41,943,042 vertices" in err and "GB is available" in err  # 10 4^11 + 2
        assert not out.exists()


def test_a_result_with_almost_no_lines_says_so() -> None:
    from voroskel.pipeline import few_lines_warning, sharp_edge_count

    # a cube of 12 triangles: its 12 edges meet at 90 degrees, the 6 diagonals at 0
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    from voroskel.mesh.topology import edge_topology

    assert sharp_edge_count(V, F, edge_topology(F, 8).edge_faces) == 12
    robust_p, paper_p = voroskel.Params(), voroskel.Params.preset("paper")
    # 10,000 vertices: lines grow as the square root, fewer than 50 edges are few
    assert few_lines_warning(10_000, 50, 0, 30_000, robust_p) is None
    robust = few_lines_warning(10_000, 6, 0, 30_000, robust_p)
    assert robust.startswith("almost no lines for a mesh of this size: 6 feature edges "
                             "on 10,000 vertices") and "--sensitivity" in robust
    cad = few_lines_warning(10_000, 6, 600, 30_000, paper_p)  # 2 % of the edges sharp
    assert "600 sharp edges" in cad and "--method robust" in cad
    smooth = few_lines_warning(10_000, 6, 30, 30_000, paper_p)
    assert "sharp edges" not in smooth and "--method robust" in smooth
    # the thresholds are parameters: a stricter bound, a lower CAD share
    assert few_lines_warning(10_000, 50, 0, 30_000,
                             robust_p.replace(few_lines_per_sqrt_vertex=0.6)) is not None
    assert "30 sharp edges" in few_lines_warning(10_000, 6, 30, 30_000,
                                                 paper_p.replace(cad_sharp_share=0.001))
    assert sharp_edge_count(V, F, edge_topology(F, 8).edge_faces, angle_deg=95.0) == 0
    # a sphere has no ridges: the robust default says so, in the result and its summary
    r = voroskel.extract(shapes.icosphere(4))
    assert not r.array(prop.E_RIDGE).any() and not r.array(prop.E_RAVINE).any()
    assert any(w.startswith("almost no lines") for w in r.warnings)
    assert r.summary()["mesh"]["sharp_input_edges"] == 0
    # a shape with lines does not
    V, F, _ = shapes.stepped_block(h=0.1)
    assert not any("almost no lines" in w for w in voroskel.extract((V, F)).warnings)
