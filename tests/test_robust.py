"""The robust method: merging creases and crests, and carrying edges through Loop rounds."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import voroskel
from voroskel.datasets import shapes, truth
from voroskel.datasets.metrics import Evaluator
from voroskel.mesh import subdivision
from voroskel.mesh.adjacency import Topology
from voroskel.mesh.topology import edge_topology
from voroskel.params import RobustParams
from voroskel.robust import detect as robust
from voroskel.robust.noise import NoiseEstimate


def test_refine_edge_mask_gives_the_halves_of_marked_edges() -> None:
    V, F, crease = shapes.lens(n_rings=8, n_around=24)
    coarse = edge_topology(F, len(V))
    on = np.zeros(len(V), bool)
    on[crease] = True
    mask = on[coarse.edges].all(axis=1)
    (V1, F1), = subdivision.loop_levels(V, F, 1)
    fine = edge_topology(F1, len(V1))
    out = subdivision.refine_edge_mask(coarse.edges, len(V), fine.edges, mask)
    assert out.sum() == 2 * mask.sum()
    # each fine edge joins an old crease vertex to the new vertex on a crease edge
    e = fine.edges[out]
    old = np.where(e[:, 0] < len(V), e[:, 0], e[:, 1])
    assert on[old].all()
    # and the fine crease edges chain into one closed loop
    deg = np.bincount(e.ravel(), minlength=len(V1))
    assert (deg[deg > 0] == 2).all()


def test_merge_drops_crests_next_to_a_crease() -> None:
    # a strip of vertices along x; a crease on 0..10 and crests beside it and far away
    x = np.arange(40.0)
    V = np.stack([x, np.zeros(40), np.zeros(40)], axis=1)
    E = np.stack([np.arange(39), np.arange(1, 40)], axis=1)
    crease_v = np.zeros(40, bool)
    crease_v[:11] = True
    creases = SimpleNamespace(ridge=np.arange(39) < 10, ravine=np.zeros(39, bool),
                              crease_vertices=crease_v)
    crest = (np.arange(39) >= 8) & (np.arange(39) < 39)
    crests = SimpleNamespace(ridge=crest, ravine=np.zeros(39, bool))
    noise = NoiseEstimate(sigma=0.0, h=1.0, h_c=1.0)
    mesh = Topology(V=V, F=np.zeros((0, 3), np.int64), ev=E, ef=np.full((39, 2), -1),
                    face_normals=np.zeros((0, 3)))
    ridge, ravine = robust.merge(mesh, noise, creases, crests, RobustParams())
    # the crest's part within 2 h_c of a crease vertex goes; the rest stays
    np.testing.assert_array_equal(ridge, (np.arange(39) < 10) | (np.arange(39) >= 12))
    assert not ravine.any()


def test_align_orientation_flips_only_components_that_disagree() -> None:
    V, F = shapes.icosphere(2)
    n = len(V)
    Fc = np.vstack([F, F[:, ::-1] + n])  # the second sphere inside out
    Vc = np.vstack([V, V + [3, 0, 0]])
    comp = np.repeat([0, 1], len(F))
    from voroskel.mesh.orientation import vertex_normals

    outward = np.vstack([vertex_normals(V, F), vertex_normals(V, F)])
    out = robust.align_orientation(Vc, Fc, comp, outward)
    np.testing.assert_array_equal(out[: len(F)], F)
    np.testing.assert_array_equal(out[len(F):], F + n)


def _score(r: voroskel.Result, t) -> dict:
    return Evaluator(t, r.vertices, r.edges, 2.0).evaluate(r.array("e:ridge"),
                                                           r.array("e:ravine"))


@pytest.mark.parametrize("case", ["lens", "twin"])
def test_robust_extract_finds_the_truth(case: str) -> None:
    V, F, t = getattr(truth, f"{case}_case")()
    r = voroskel.extract((V, F), method="robust", subdivide=0)
    s = _score(r, t)
    assert s["f1_matched"] > 0.9, s["f1_matched"]
    assert r.summary()["features"]["method"] == "robust"
    info = r.summary()["features"]["robust"]
    assert info["noise_sigma_over_h"] < 0.05  # clean
    assert r.timings.keys() >= {"noise", "creases", "crests"}


def test_robust_extract_on_a_subdivided_mesh_marks_its_fine_edges() -> None:
    V, F, _ = truth.lens_case(n_rings=12, n_around=48)  # 1,058 vertices: Loop-subdivided
    r = voroskel.extract((V, F), method="robust")
    assert r.stats["subdivision_rounds"] >= 1
    assert r.summary()["features"]["robust"]["detected_on_vertices"] == len(V)
    ridge = r.array("e:ridge")
    assert ridge.sum() > 0 and not r.array("e:ravine").any()
    # every ridge edge lies on the crease circle (z = 0, radius sin 60 deg)
    mid = r.vertices[r.edges[ridge]].mean(axis=1)
    rad = np.hypot(mid[:, 0], mid[:, 1])
    assert np.abs(mid[:, 2]).max() < 0.05 and np.abs(rad - np.sin(np.pi / 3)).max() < 0.05


def test_robust_holds_under_noise_where_the_paper_does_not() -> None:
    V, F, t = truth.lens_case()
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    noisy = V + np.random.default_rng(1).normal(size=V.shape) * (0.25 / 100 * diag)
    judged = {}
    for method in ("robust", "paper"):
        r = voroskel.extract((noisy, F), method=method, subdivide=0)
        judged[method] = Evaluator(t, V, r.edges, 2.0).matched_scores(
            r.array("e:ridge"), r.array("e:ravine"))["f1_matched"]
    assert judged["robust"] > 0.85 and judged["robust"] > judged["paper"] + 0.3


def test_a_coarse_input_is_said_to_be_coarse_for_the_robust_detectors() -> None:
    import voroskel
    from voroskel.datasets import shapes

    V, F = shapes.icosphere(2)  # 162 vertices: two or more Loop rounds to 10,000
    r = voroskel.extract((V, F), voroskel.Params(method="robust"))
    assert r.stats["subdivision_rounds"] >= 2
    assert any("robust detectors ran on the input's 162 vertices" in w for w in r.warnings)
    dense = voroskel.extract(shapes.icosphere(5), voroskel.Params(method="robust"))
    assert not any("robust detectors" in w for w in dense.warnings)
    paper = voroskel.extract((V, F), voroskel.Params(method="paper"))
    assert not any("robust detectors" in w for w in paper.warnings)


def test_the_pipeline_draws_exactly_what_the_detectors_find() -> None:
    # the detectors run in a thread beside the skeletons: the same lines as a direct call
    from voroskel.robust import detect as robust

    V, F, _ = truth.twin_case()
    r = voroskel.extract((V, F), method="robust", subdivide=0)
    direct = robust.detect(Topology.from_arrays(r.vertices, r.faces), RobustParams())
    np.testing.assert_array_equal(r.array("e:ridge"), direct.ridge)
    np.testing.assert_array_equal(r.array("e:ravine"), direct.ravine)
    assert direct.ridge.any() and direct.ravine.any()
