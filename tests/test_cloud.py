"""The point-cloud pipeline (voroskel.cloud) and ``voroskel extract`` on point clouds.

Truths come from the sampled analytic shapes (voroskel.datasets.point_shapes): the box's
exact distances to its 12 edges, the exact outward normals of the samplings.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from voroskel.cli import app as cli
from voroskel.cloud import CloudParams, extract_cloud, is_point_cloud_file
from voroskel.datasets.point_shapes import box_points, ellipsoid_points, torus_points
from voroskel.mesh.read import read_ply_elements
from voroskel.mesh.write import read_polylines_obj, write_ply
from voroskel.output import CLOUD_FILES
from voroskel.points.read import as_point_cloud

POINT_COLUMNS = ["x", "y", "z", "ridge", "ravine", "feature_strength", "nx", "ny", "nz"]


def _coverage(shape, ridge: np.ndarray) -> tuple[list[float], float]:
    """Per-edge recall (truth points within 1 spacing of an edge with a labelled point
    within 2 spacings) and precision (labelled points within 2 spacings of an edge)."""
    h = shape.spacing
    lab = ridge.astype(bool)
    tree = cKDTree(shape.points[lab])
    recall = []
    for e in range(12):
        near = (shape.feature_curve == e) & (shape.feature_distance <= h)
        d, _ = tree.query(shape.points[near])
        recall.append(float((d <= 2 * h).mean()))
    return recall, float((shape.feature_distance[lab] <= 2 * h).mean())


@pytest.mark.parametrize(("n", "seed"), [(3000, 0), (5000, 2)])
def test_box_ridge_points_cover_its_twelve_edges(n: int, seed: int) -> None:
    # measured: per-edge recall 0.70-0.92 at worst, 0.95 on average, precision 1.00
    s = box_points(n, seed=seed)
    r = extract_cloud(s.points)
    recall, precision = _coverage(s, r.ridge)
    assert min(recall) > 0.5, recall
    assert np.mean(recall) > 0.8, recall
    assert precision > 0.9
    assert r.ravine.sum() <= 0.005 * n  # a convex box has no ravine (measured 0)
    assert r.ridge.dtype == np.uint8 and set(np.unique(r.ridge)) <= {0, 1}
    # the strength: the crease measure over its seed strength, high on the edges
    fs = r.feature_strength
    assert fs.shape == (n,) and np.isfinite(fs).all()
    assert np.median(fs[r.ridge == 1]) > np.median(fs[r.ridge == 0])
    # estimated normals outward: they agree with the exact ones off the edges
    flat = s.feature_distance > 2 * s.spacing
    assert (np.einsum("ij,ij->i", r.normals[flat], s.normals[flat]) > 0.9).mean() > 0.95
    # polylines are chains of input indices of ridge points
    assert r.ridges and all(r.ridge[p].all() for p in r.ridges)
    summary = r.summary()
    assert summary["input_kind"] == "point cloud"
    assert summary["counts"]["ridge_points"] == int(r.ridge.sum())
    assert summary["params"]["subdivide"] == 0
    assert summary["labels"]["source"] == "points"
    # no reconstruction unless asked for
    assert r.result is None and len(r.faces) == 0
    assert not any("Cocone" in w for w in r.warnings)
    # one polyline per edge, give or take: 12 edges (measured 11-14 polylines)
    assert 8 <= len(r.ridges) <= 20, len(r.ridges)


def test_box_polylines_follow_the_edges_one_to_one() -> None:
    from voroskel.datasets.metrics import RAVINE, RIDGE
    from voroskel.datasets.point_shapes import evaluate_polylines

    s = box_points(8000, seed=3)
    r = extract_cloud(s.points)
    ev = evaluate_polylines(s.truth(), s.points, [*r.ridges, *r.ravines],
                            [RIDGE] * len(r.ridges) + [RAVINE] * len(r.ravines))
    # measured: matched F1 0.86, precision 0.94
    assert ev["f1_matched"] > 0.8 and ev["precision_matched"] > 0.9, ev


def test_reconstruct_adds_the_surface_and_the_papers_skeletons(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = box_points(3000, seed=1)
    src = tmp_path / "cloud.xyz"
    np.savetxt(src, s.points)
    out = tmp_path / "out"
    rc, stdout, err = _cli(capsys, src, "-o", out, "--reconstruct")
    assert rc == 0, err
    assert "in the Cocone surface" in stdout
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([*CLOUD_FILES, "surface.ply", "inner_skeleton.ply",
                            "outer_skeleton.ply"])
    surf = read_ply_elements(out / "surface.ply")
    assert {"face", "mesh_edge"} <= set(surf) and "index" in surf["vertex"]
    Vs = np.stack([surf["vertex"][c] for c in "xyz"], 1)
    np.testing.assert_array_equal(Vs, s.points[surf["vertex"]["index"]])
    inner = read_ply_elements(out / "inner_skeleton.ply")
    assert len(inner["face"]["vertex_indices"]) > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cloud_params"]["reconstruct"] is True
    assert summary["labels"]["source"] == "points"  # the labels stay the points' own
    # the paper's method labels the reconstruction's sharp skeletal edges
    out2 = tmp_path / "paper"
    rc, _, err = _cli(capsys, src, "-o", out2, "--preset", "paper")
    assert rc == 0, err
    s2 = json.loads((out2 / "summary.json").read_text())
    assert s2["labels"]["source"] == "surface" and (out2 / "surface.ply").is_file()
    # a cloud run repeats from its own summary, cloud parameters included
    out3 = tmp_path / "again"
    rc, _, err = _cli(capsys, src, "-o", out3, "--params", out / "summary.json")
    assert rc == 0, err
    assert (out3 / "surface.ply").is_file()
    for name in ("points.ply", "ridges.obj", "ravines.obj"):
        assert (out3 / name).read_bytes() == (out / name).read_bytes(), name


def test_smooth_shapes_orient_outward_and_warn_on_noise() -> None:
    s = torus_points(3000, seed=0)
    r = extract_cloud(s.points)
    assert (np.einsum("ij,ij->i", r.normals, s.normals) > 0.9).mean() > 0.95
    assert not any("looks noisy" in w for w in r.warnings)
    e = ellipsoid_points(3000, seed=0)
    for sigma in (0.01, 0.02):  # of the diagonal: 4 and 8 spacings
        rng = np.random.default_rng(0)
        rn = extract_cloud(e.points + rng.normal(0, sigma * e.diagonal, e.points.shape))
        assert any("looks noisy" in w for w in rn.warnings), (sigma, rn.warnings)
    assert not any("looks noisy" in w for w in extract_cloud(e.points).warnings)


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = cli.main(["extract", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_on_a_positions_only_ply_keeps_input_order_and_duplicates(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = box_points(4000, seed=1)
    rng = np.random.default_rng(5)
    order = rng.permutation(len(s.points))
    P = s.points[order]
    P = np.concatenate([P, P[17:18]])  # row 4000 duplicates row 17
    src = tmp_path / "cloud.ply"
    write_ply(src, P)
    out = tmp_path / "out"
    rc, stdout, err = _cli(capsys, src, "-o", out)
    assert rc == 0, err
    assert "4,001 points (4,000 distinct)" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(CLOUD_FILES)
    v = read_ply_elements(out / "points.ply")["vertex"]
    assert list(v) == POINT_COLUMNS
    assert v["ridge"].dtype == np.uint8 and v["feature_strength"].dtype == np.float32
    X = np.stack([v["x"], v["y"], v["z"]], 1)
    np.testing.assert_array_equal(X, P)
    for c in ("ridge", "ravine", "feature_strength", "nx", "ny", "nz"):
        assert v[c][4000] == v[c][17]
    # the labels belong to their rows: judged against the shuffled truth
    shuffled = type(s)(s.name, s.points[order], s.normals[order], s.area, s.spacing,
                       s.curves, s.feature_distance[order], s.feature_curve[order],
                       s.feature_label[order], s.residual)
    recall, precision = _coverage(shuffled, v["ridge"][:4000])
    assert min(recall) > 0.5 and precision > 0.9
    # polylines: their vertices are ridge points
    W, lines = read_polylines_obj(out / "ridges.obj")
    assert lines
    idx = cKDTree(X).query(W)[1]
    assert v["ridge"][idx].all()
    e = read_ply_elements(out / "ridges.ply")
    assert len(e["edge"]["vertex1"]) >= len(W) - len(lines)
    inner = read_ply_elements(out / "inner_poles.ply")["vertex"]
    assert {"radius", "index"} <= set(inner)
    assert (inner["index"] >= 0).all() and (inner["index"] < 4001).all()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["input_kind"] == "point cloud"
    assert sorted(Path(p).name for p in summary["outputs"].values()) == sorted(CLOUD_FILES)
    assert summary["counts"]["merged_duplicates"] == 1
    # an existing output folder is refused without --force, replaced with it
    rc, _, err = _cli(capsys, src, "-o", out)
    assert rc == 2 and "--force" in err and len(err.strip().splitlines()) == 1
    rc, _, err = _cli(capsys, src, "-o", out, "--force", "--quiet")
    assert rc == 0, err


@pytest.mark.parametrize("suffix", [".xyz", ".npy"])
def test_cli_reads_xyz_and_npy(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               suffix: str) -> None:
    s = ellipsoid_points(2000, seed=3)
    src = tmp_path / f"cloud{suffix}"
    if suffix == ".npy":
        np.save(src, s.points)
    else:
        np.savetxt(src, s.points)
    rc, stdout, err = _cli(capsys, src, "-o", tmp_path / "out")
    assert rc == 0, err
    assert stdout.startswith("2,000 points")
    v = read_ply_elements(tmp_path / "out" / "points.ply")["vertex"]
    np.testing.assert_allclose(np.stack([v["x"], v["y"], v["z"]], 1), s.points, atol=1e-12)
    N = np.stack([v["nx"], v["ny"], v["nz"]], 1)
    assert (np.einsum("ij,ij->i", N, s.normals) > 0.9).mean() > 0.95


def test_use_normals_takes_the_orientation_from_the_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = ellipsoid_points(2000, seed=4)
    src = tmp_path / "cloud.npy"
    np.save(src, np.concatenate([s.points, -s.normals], 1))  # every given normal flipped
    dots = {}
    for flag in ((), ("--use-normals",)):
        out = tmp_path / f"out{len(flag)}"
        rc, _, err = _cli(capsys, src, "-o", out, *flag)
        assert rc == 0, err
        v = read_ply_elements(out / "points.ply")["vertex"]
        N = np.stack([v["nx"], v["ny"], v["nz"]], 1)
        dots[bool(flag)] = np.einsum("ij,ij->i", N, s.normals)
    assert (dots[False] > 0.9).mean() > 0.95  # outward, from the points alone
    assert (dots[True] < -0.9).mean() > 0.95  # flipped, as given


def test_use_normals_turns_ridges_into_ravines_where_the_normals_turn() -> None:
    s = box_points(4000, seed=2)
    r = extract_cloud(s.points)
    cloud = as_point_cloud(s.points, normals=-s.normals)
    f = extract_cloud(cloud, use_normals=True)
    assert r.ridge.sum() > 100 and r.ravine.sum() <= 0.005 * len(s.points)
    # seen from inside, the box's edges are concave
    np.testing.assert_array_equal(f.ravine, r.ridge)
    np.testing.assert_array_equal(f.ridge, r.ravine)


@pytest.mark.parametrize(("rows", "words"), [
    (np.random.default_rng(0).normal(size=(4, 3)), "too few"),
    (np.c_[np.random.default_rng(0).normal(size=(50, 2)), np.zeros(50)], "coplanar"),
    (np.r_[np.random.default_rng(0).normal(size=(50, 3)), [[np.nan, 0, 0]]], "NaN"),
])
def test_bad_clouds_fail_in_one_line_with_exit_2(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str],
                                                 rows: np.ndarray, words: str) -> None:
    src = tmp_path / "bad.xyz"
    np.savetxt(src, rows)
    out = tmp_path / "out"
    rc, stdout, err = _cli(capsys, src, "-o", out)
    assert rc == 2
    assert words in err and len(err.strip().splitlines()) == 1
    assert stdout == ""
    assert err.startswith("voroskel: error: ")
    assert not out.exists()


def test_mesh_files_stay_on_the_mesh_path(tmp_path: Path) -> None:
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    write_ply(tmp_path / "mesh.ply", V, F)
    write_ply(tmp_path / "empty_faces.ply", V, np.zeros((0, 3), dtype=np.int64))
    write_ply(tmp_path / "points.ply", V)
    assert not is_point_cloud_file(tmp_path / "mesh.ply")
    assert is_point_cloud_file(tmp_path / "empty_faces.ply")
    assert is_point_cloud_file(tmp_path / "points.ply")
    no_z = tmp_path / "no_z.ply"  # an unusable PLY keeps the mesh reader's message
    no_z.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                     b"property float y\nend_header\n0 0\n")
    assert not is_point_cloud_file(no_z)
    assert is_point_cloud_file(tmp_path / "x.xyz")
    assert not is_point_cloud_file(tmp_path / "x.obj")


def test_a_failed_write_leaves_nothing_and_mesh_outputs_need_force(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from voroskel.errors import OutputError
    from voroskel.output import write_cloud_outputs
    from voroskel.points import orient

    r = extract_cloud(ellipsoid_points(1000, seed=1).points)
    out = tmp_path / "out"

    def broken(*args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(orient, "write_pole_clouds", broken)
    with pytest.raises(OutputError, match="could not be written"):
        write_cloud_outputs(r, out)
    assert list(out.iterdir()) == []  # no file, no staging folder
    monkeypatch.undo()
    (out / "inner_skeleton.ply").write_text("a mesh result's")
    with pytest.raises(OutputError, match="--force"):
        write_cloud_outputs(r, out)
    paths = write_cloud_outputs(r, out, force=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(CLOUD_FILES)  # stale one gone
    assert sorted(p.name for p in paths.values()) == sorted(CLOUD_FILES)


@pytest.mark.parametrize(("n", "triangles"), [(5, 0), (13, 2)])
def test_a_too_small_reconstruction_gives_no_lines_and_says_so(
        tmp_path: Path, n: int, triangles: int) -> None:
    from voroskel.output import write_cloud_outputs

    P = np.random.default_rng(n).normal(size=(n, 3))  # measured: 0 and 2 Cocone triangles
    r = extract_cloud(P, cloud_params=CloudParams(reconstruct=True))
    assert r.result is None and len(r.faces) == triangles
    assert any("no surface lines or skeleton" in w for w in r.warnings)
    if n < 10:
        assert any("no ridges or ravines" in w for w in r.warnings)
    assert not r.ridge.any() and not r.ravine.any()
    assert (r.feature_strength >= 0).all() and (r.feature_strength < 1).all()
    assert r.ridges == [] and r.ravines == []
    write_cloud_outputs(r, tmp_path / "out")
    if triangles:  # the bare Cocone triangles
        el = read_ply_elements(tmp_path / "out" / "surface.ply")
        assert len(el["face"]["vertex_indices"]) == triangles
    else:
        assert not (tmp_path / "out" / "surface.ply").exists()
    assert len(read_ply_elements(tmp_path / "out" / "points.ply")["vertex"]["x"]) == n


def test_min_crease_points_is_a_parameter_of_the_run() -> None:
    """Too few points for the crease labels: a warning naming the parameter's value."""
    from voroskel.params import Params

    X = box_points(n=60, seed=0).points
    few = extract_cloud(X, Params().replace(cloud_min_crease_points=100))
    assert any("at least 100" in w for w in few.warnings) and not few.ridge.any()
    assert few.summary()["params"]["cloud"]["min_crease_points"] == 100
    assert not any("at least" in w for w in extract_cloud(X).warnings)
