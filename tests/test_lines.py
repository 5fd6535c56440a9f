"""Sub-edge feature lines (issue 24): the Polyline type, closest points on triangles, the
robust curves on the input surface, their files, and the curve metrics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.datasets import truth as truths
from voroskel.datasets.metrics import Evaluator, Truth, curve_counts, true_curves
from voroskel.lines.polyline import Polyline, as_edges, line_quality, line_strength
from voroskel.lines.project import closest_on_triangles, project_near
from voroskel.lines.subedge import join_ends
from voroskel.mesh.adjacency import Topology
from voroskel.params import Params


def _brute_closest(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                   ) -> float:
    """Squared distance to a fine barycentric grid of the triangle (an upper bound
    within (edge/400)^2 of the truth)."""
    t = np.linspace(0.0, 1.0, 401)
    u, v = np.meshgrid(t, t)
    keep = u + v <= 1.0
    u, v = u[keep], v[keep]
    q = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    return float(((q - p) ** 2).sum(axis=1).min())


def test_closest_point_on_a_triangle_matches_a_dense_search() -> None:
    rng = np.random.default_rng(0)
    P, A, B, C = (rng.normal(size=(40, 3)) for _ in range(4))
    bary, d2 = closest_on_triangles(P, A, B, C)
    assert np.all(bary >= -1e-12) and np.allclose(bary.sum(axis=1), 1.0)
    q = bary[:, :1] * A + bary[:, 1:2] * B + bary[:, 2:] * C
    np.testing.assert_allclose(((q - P) ** 2).sum(axis=1), d2, rtol=1e-9, atol=1e-12)
    for i in range(len(P)):
        brute = _brute_closest(P[i], A[i], B[i], C[i])
        assert d2[i] <= brute + 1e-12  # never farther than any point of the triangle
        assert d2[i] >= brute - 0.05 * np.sqrt(brute) - 1e-6  # and not much closer


def test_closest_point_of_a_point_above_a_triangle_is_its_foot() -> None:
    A, B, C = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    bary, d2 = closest_on_triangles(np.array([[0.2, 0.3, 0.7]]), A, B, C)
    np.testing.assert_allclose(bary, [[0.5, 0.2, 0.3]])
    np.testing.assert_allclose(d2, [0.49])


def test_projection_stays_on_the_sheet_of_its_vertex() -> None:
    """Two parallel squares 0.1 apart: a point nearer the other sheet still lands on the
    sheet of its own vertex (the local triangles only)."""
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    V = np.concatenate([sq, sq + [0, 0, 0.1]])
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]])
    mesh = Topology.from_arrays(V, F)
    Q = np.array([[0.5, 0.5, 0.09]])  # nearer the upper sheet
    faces, _, pts = project_near(Q, np.array([0]), V, F, mesh.ring)
    assert faces[0] in (0, 1)
    np.testing.assert_allclose(pts, [[0.5, 0.5, 0.0]], atol=1e-12)


def test_a_polyline_is_placed_by_its_barycentric_coordinates() -> None:
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    bary = np.array([[0.5, 0.5, 0.0], [0.2, 0.3, 0.5]])
    pts = bary @ V
    line = Polyline(points=pts, kind="ridge", faces=np.array([0, 0]), bary=bary)
    np.testing.assert_allclose(line.placed(V, F), pts)
    np.testing.assert_allclose(line.placed(2.0 * V + 1.0, F), 2.0 * pts + 1.0)
    with pytest.raises(ValueError):
        Polyline(points=pts, kind="crest")


def test_line_strength_integrates_over_length_in_edge_lengths() -> None:
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    assert line_strength(pts, np.array([1.0, 1.0, 3.0]), 0.5) == pytest.approx(
        (1.0 * 1 + 2.0 * 2) / 0.5)


def test_ends_join_across_a_gap_only_when_they_point_at_each_other() -> None:
    x = np.arange(12, dtype=float)
    V = np.stack([x, np.zeros(12), np.zeros(12)], axis=1)
    V = np.concatenate([V, [[5.0, 3.0, 0.0], [5.0, 6.0, 0.0]]])
    e = np.array([[i, i + 1] for i in range(4)] + [[i, i + 1] for i in range(6, 11)]
                 + [[12, 13]])
    pairs = join_ends(V, e, len(V), gap=3.5, gap_cos=0.7, through_deg=60.0,
                      end_edges=3)
    # 4 -> 6 (aligned, 2 apart) joins; the perpendicular chain 12-13 does not
    assert {tuple(sorted(p)) for p in pairs.tolist()} == {(4, 6)}
    assert len(join_ends(V, e, len(V), gap=1.5, gap_cos=0.7, through_deg=60.0,
                      end_edges=3)) == 0


def test_curve_counts_tell_broken_curves_and_strays() -> None:
    t = np.linspace(0, 10, 101)
    a = np.stack([t, 0 * t, 0 * t], axis=1)
    b = np.stack([t, 0 * t + 20, 0 * t], axis=1)
    truth = Truth.from_polylines("two", [a, b], [], h=0.1)
    assert len(true_curves(truth)) == 2
    c = curve_counts(truth, [a[:50], a[50:], b, a + [0, 50, 0]], tol=2.0)
    assert c["true_curves"] == 2 and c["matched_polylines"] == 3
    assert c["polylines_per_true_curve"] == pytest.approx(1.5)
    assert c["unmatched_polylines"] == 1


def test_line_quality_counts_single_segments_and_branching() -> None:
    pts = np.zeros((3, 3))
    pts[:, 0] = [0, 1, 2]
    lines = [Polyline(points=pts, kind="ridge", index=np.array([0, 1, 2])),
             Polyline(points=pts[:2], kind="ridge", index=np.array([1, 5])),
             Polyline(points=pts[:2], kind="ridge", index=np.array([6, 7]))]
    q = line_quality(lines, h=1.0)
    assert q["polylines"] == 3 and q["median_length_h"] == pytest.approx(1.0)
    assert q["single_segment_share"] == pytest.approx(2 / 3)
    assert q["branching_share"] == pytest.approx(1 / 6)  # vertex 1: two passes and an end


# ------------------------------------------------------------------ the robust curves


def _distance_h(r: voroskel.Result, truth: Truth) -> float:
    lines = [*r.ridge_lines, *r.ravine_lines]
    P, E, ridge, ravine = as_edges(lines)
    return Evaluator(truth, P, E, 2.0).distances(ridge, ravine)["det_to_true_mean"]


@pytest.fixture(scope="module")
def ellipsoid() -> tuple[np.ndarray, np.ndarray, Truth]:
    return truths.ellipsoid_case(level=4, seed=3)


def test_robust_lines_lie_on_the_input_surface(ellipsoid: tuple) -> None:
    V, F, _ = ellipsoid
    r = voroskel.extract((V, F))
    assert r.lines_on == "input" and len(r.vertices) > len(V)  # the skeleton subdivided
    np.testing.assert_array_equal(r.line_vertices, V)
    assert r.ridge_lines and all(np.isfinite(x.strength) for x in r.ridge_lines)
    for line in r.ridge_lines:
        assert np.all(line.bary >= -1e-12) and np.allclose(line.bary.sum(axis=1), 1.0)
        np.testing.assert_allclose(line.placed(r.line_vertices, r.line_faces), line.points,
                                   atol=1e-12)


def test_sub_edge_lines_are_closer_to_a_smooth_ridge_than_edge_chains(ellipsoid: tuple
                                                                      ) -> None:
    """The ellipsoid's ridge z = 0 (a random icosphere): measured 0.017 h sub-edge,
    0.081 h for the chains of the same input edges (0.083 h on the subdivided surface
    in 0.4)."""
    V, F, truth = ellipsoid
    sub = _distance_h(voroskel.extract((V, F), subdivide=0), truth)
    edges = _distance_h(voroskel.extract((V, F), subdivide=0, lines_placement="edges"),
                        truth)
    assert sub <= 0.03 and edges >= 0.06


def test_exact_creases_stay_exact_on_the_input() -> None:
    """The lens rim is a ring of input vertices: its curve is drawn there (0.011 h:
    the truth's own sampling), not on the Loop-rounded surface (0.146 h in 0.4)."""
    V, F, truth = truths.lens_case()
    r = voroskel.extract((V, F))
    assert len(r.ridge_lines) == 1 and r.ridge_lines[0].closed
    assert _distance_h(r, truth) <= 0.02


def test_clean_block_has_one_polyline_per_crease() -> None:
    V, F, truth = truths.block_case()
    r = voroskel.extract((V, F))
    lines = [x.points for x in (*r.ridge_lines, *r.ravine_lines)]
    c = curve_counts(truth, lines)
    assert c["unmatched_polylines"] == 0
    assert c["polylines_per_true_curve"] <= 1.3


def test_min_strength_drops_weak_lines_and_sensitivity_scales_it(ellipsoid: tuple) -> None:
    V, F, _ = ellipsoid
    r = voroskel.extract((V, F), subdivide=0)
    top = max(x.strength for x in r.ridge_lines)
    none = voroskel.extract((V, F), subdivide=0, lines_min_strength=2 * top)
    assert none.ridge_lines == [] and not none.array("e:ridge").any()
    back = voroskel.extract((V, F), subdivide=0, lines_min_strength=2 * top, sensitivity=4.0)
    assert len(back.ridge_lines) == len(r.ridge_lines)
    assert Params().replace(sensitivity=2.0).to_dict()["robust"]["thresholds_used"][
        "lines_min_strength"] == pytest.approx(Params().robust.lines.min_strength / 2)


def test_paper_preset_curves_are_its_surface_chains() -> None:
    V, F, _ = truths.lens_case(n_rings=12, n_around=48)
    r = voroskel.extract((V, F), preset="paper", subdivide=1)
    assert r.lines_on == "surface"
    assert [len(x) for x in r.ridge_lines] == [len(c) for c in r.ridges]
    for line, chain in zip(r.ridge_lines, r.ridges, strict=True):
        np.testing.assert_array_equal(line.points, r.vertices[chain])
        np.testing.assert_allclose(line.placed(r.vertices, r.faces), line.points)


# ------------------------------------------------------------------ files


@pytest.fixture(scope="module")
def lens_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from voroskel.cli import main

    V, F, _ = truths.lens_case(n_rings=12, n_around=48)
    src = tmp_path_factory.mktemp("lines") / "lens.off"
    with open(src, "w") as fh:
        fh.write(f"OFF\n{len(V)} {len(F)} 0\n")
        fh.writelines(f"{x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V)
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in F)
    out = src.parent / "out"
    assert main(["extract", str(src), "-o", str(out), "-q"]) == 0
    return out


def test_line_files_load_in_trimesh_and_pyvista(lens_out: Path) -> None:
    import pyvista as pv
    import trimesh

    summary = json.loads((lens_out / "summary.json").read_text())
    lines = summary["features"]["lines"]
    assert lines["on"] == "input" and len(lines["ridges"]) >= 1
    path = trimesh.load(lens_out / "ridge_lines.ply")
    assert isinstance(path, trimesh.path.Path3D)
    assert len(path.entities) == len(lines["ridges"])
    poly = pv.read(lens_out / "ridge_lines.obj")
    assert poly.n_lines == len(lines["ridges"])
    text = (lens_out / "ridge_lines.obj").read_text()
    assert f"strength {lines['ridges'][0]['strength']:.6g}" in text


def test_line_points_sit_on_lines_surface_at_their_barycentric_coordinates(lens_out: Path
                                                                           ) -> None:
    from voroskel.mesh.read import read_ply_elements

    el = read_ply_elements(lens_out / "ridge_lines.ply")
    surf = read_ply_elements(lens_out / "lines_surface.ply")
    v = el["vertex"]
    S = np.stack([surf["vertex"][k] for k in ("x", "y", "z")], axis=1)
    F = np.asarray(surf["face"]["vertex_indices"])
    P = np.stack([v[k] for k in ("x", "y", "z")], axis=1)
    bary = np.stack([v["bary0"], v["bary1"], v["bary2"]], axis=1)
    np.testing.assert_allclose(np.einsum("kj,kjd->kd", bary, S[F[v["face"]]]), P,
                               atol=1e-6)
    header = (lens_out / "lines_surface.ply").read_bytes().split(b"end_header")[0]
    assert b"repaired, outward-oriented input" in header
    assert b"Loop subdivision round" in (lens_out / "surface.ply").read_bytes()[:2000]


def test_point_cloud_curves_are_the_same_polyline_type(tmp_path: Path) -> None:
    """A sampled box: its polylines through the points are Polylines with a strength,
    written in the same curve files as a mesh's."""
    import trimesh

    from voroskel.cloud import extract_cloud
    from voroskel.datasets.point_shapes import box_points
    from voroskel.output import write_cloud_outputs

    r = extract_cloud(box_points(n=6000, seed=0).points)
    assert len(r.ridge_lines) == len(r.ridges) > 0
    for line, chain in zip(r.ridge_lines, r.ridges, strict=True):
        assert isinstance(line, Polyline) and line.kind == "ridge" and line.strength > 0
        np.testing.assert_array_equal(line.index, chain)
        np.testing.assert_array_equal(line.points, r.points[chain])
    write_cloud_outputs(r, tmp_path / "out")
    path = trimesh.load(tmp_path / "out" / "ridge_lines.ply")
    assert isinstance(path, trimesh.path.Path3D) and len(path.entities) == len(r.ridges)
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())["lines"]["ridges"]
    assert [x["points"] for x in stored] == [len(c) for c in r.ridges]


def test_a_written_folder_reads_back_with_its_curves(lens_out: Path) -> None:
    from voroskel.output import read_outputs

    stored = read_outputs(lens_out)
    summary = json.loads((lens_out / "summary.json").read_text())["features"]["lines"]
    assert stored.lines_on == "input"
    assert [x.closed for x in stored.ridge_lines] == [x["closed"] for x in summary["ridges"]]
    assert [len(x) for x in stored.ridge_lines] == [x["points"] for x in summary["ridges"]]
    for line, rec in zip(stored.ridge_lines, summary["ridges"], strict=True):
        assert line.strength == pytest.approx(rec["strength"], rel=1e-6)
        assert line.length == pytest.approx(rec["length"], rel=1e-6)
        np.testing.assert_allclose(line.placed(stored.line_vertices, stored.line_faces),
                                   line.points, atol=1e-6)


def test_crease_points_are_not_smoothed_unless_asked() -> None:
    """The noisy lens (a crease): its points do not depend on the smoothing rounds
    unless lines_smooth_creases is on."""
    V, F, _ = truths.lens_case(n_rings=16, n_around=64)
    V = V + np.random.default_rng(3).normal(size=V.shape) * 0.004

    def points(**kw: object) -> np.ndarray:
        r = voroskel.extract((V, F), subdivide=0, **kw)
        return np.concatenate([x.points for x in r.ridge_lines])

    np.testing.assert_array_equal(points(lines_smooth_rounds=0),
                                  points(lines_smooth_rounds=5))
    a = points(lines_smooth_rounds=0, lines_smooth_creases=True)
    b = points(lines_smooth_rounds=5, lines_smooth_creases=True)
    assert a.shape != b.shape or np.abs(a - b).max() > 1e-6
