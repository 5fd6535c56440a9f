"""Reading point clouds (voroskel.points.read): the formats, the duplicate merge and the
one-line errors for clouds that cannot give a Delaunay tetrahedralization."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from voroskel.errors import InputError
from voroskel.mesh.write import write_ply
from voroskel.points import (
    PointCloudError,
    as_point_cloud,
    as_points,
    read_point_cloud,
    read_points,
)


@pytest.fixture
def cloud() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    P = rng.uniform(-1, 1, (40, 3))
    N = rng.normal(size=(40, 3))
    return P, N / np.linalg.norm(N, axis=1)[:, None]


def _error(path_or_array: object) -> str:
    with pytest.raises(PointCloudError) as info:
        if isinstance(path_or_array, Path):
            read_points(path_or_array)
        else:
            as_points(path_or_array)
    msg = str(info.value)
    assert "\n" not in msg and isinstance(info.value, InputError)
    return msg


# --- formats -----------------------------------------------------------------------------


def test_xyz_with_normals_and_comments(tmp_path: Path, cloud: tuple[np.ndarray, ...]) -> None:
    P, N = cloud
    rows = [" ".join(repr(float(x)) for x in row) for row in np.hstack([P, N])]
    text = "# a scan\n" + "\n".join(rows[:10]) + "\n\n" + "  # gap\n" + "\n".join(
        r + "  # trailing" for r in rows[10:]) + "\n"
    (tmp_path / "c.xyz").write_text(text)
    got, normals = read_points(tmp_path / "c.xyz")
    np.testing.assert_array_equal(got, P)  # repr round-trips the doubles exactly
    np.testing.assert_array_equal(normals, N)


def test_pts_with_a_count_line_and_extra_columns(tmp_path: Path,
                                                 cloud: tuple[np.ndarray, ...]) -> None:
    P, _ = cloud
    extra = np.hstack([P, np.ones((len(P), 4))])  # intensity and colour: positions only
    np.savetxt(tmp_path / "c.pts", extra, header=str(len(P)), comments="", fmt="%.17g")
    got, normals = read_points(tmp_path / "c.pts")
    np.testing.assert_array_equal(got, P)
    assert normals is None
    np.savetxt(tmp_path / "d.PTS", P, fmt="%.17g")  # without the count line, any case
    np.testing.assert_array_equal(read_points(tmp_path / "d.PTS")[0], P)


def test_ply_vertex_only_ascii(tmp_path: Path, cloud: tuple[np.ndarray, ...]) -> None:
    P, _ = cloud
    head = (f"ply\nformat ascii 1.0\ncomment points\nelement vertex {len(P)}\n"
            "property float x\nproperty float y\nproperty float z\nend_header\n")
    body = "\n".join(" ".join(f"{x:.6f}" for x in row) for row in P)
    (tmp_path / "c.ply").write_text(head + body + "\n")
    got, normals = read_points(tmp_path / "c.ply")
    np.testing.assert_allclose(got, P, atol=5e-7)
    assert normals is None


def test_ply_binary_with_an_empty_face_element_and_normals(
        tmp_path: Path, cloud: tuple[np.ndarray, ...]) -> None:
    P, N = cloud
    write_ply(tmp_path / "c.ply", P, np.zeros((0, 3), dtype=np.int32),
              vertex_data={"nx": N[:, 0], "ny": N[:, 1], "nz": N[:, 2], "q": np.ones(len(P))})
    got, normals = read_points(tmp_path / "c.ply")
    np.testing.assert_array_equal(got, P)
    np.testing.assert_array_equal(normals, N)


def test_a_ply_mesh_is_not_a_point_cloud(tmp_path: Path, cloud: tuple[np.ndarray, ...]
                                         ) -> None:
    write_ply(tmp_path / "m.ply", cloud[0], np.array([[0, 1, 2], [1, 2, 3]]))
    assert "has 2 faces: a mesh, not a point cloud" in _error(tmp_path / "m.ply")


def test_npy_positions_and_positions_with_normals(tmp_path: Path,
                                                  cloud: tuple[np.ndarray, ...]) -> None:
    P, N = cloud
    np.save(tmp_path / "a.npy", P.astype(np.float32))
    np.save(tmp_path / "b.npy", np.hstack([P, N]))
    got, normals = read_points(tmp_path / "a.npy")
    assert got.dtype == np.float64 and normals is None
    np.testing.assert_array_equal(got, P.astype(np.float32))
    got, normals = read_points(tmp_path / "b.npy")
    np.testing.assert_array_equal(got, P)
    np.testing.assert_array_equal(normals, N)
    np.save(tmp_path / "c.npy", P[:, :2])
    assert "expected an (n, 3) or (n, 6) numeric array, got float64 (40, 2)" in _error(
        tmp_path / "c.npy")


def test_as_points_takes_any_array_like(cloud: tuple[np.ndarray, ...]) -> None:
    P, _ = cloud
    got = as_points(P.tolist())
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, P)
    assert "shape (n, 3), got (40, 2)" in _error(P[:, :2])


# --- duplicates --------------------------------------------------------------------------


def test_duplicates_are_merged_and_counted(tmp_path: Path, cloud: tuple[np.ndarray, ...]
                                           ) -> None:
    P, N = cloud
    rows = np.vstack([P[:3], P, P[5:7]])  # rows 3..5 and 43..44 repeat earlier rows
    near = P[8] + 1e-12  # nearer than the merge tolerance: the same point to Delaunay
    rows = np.vstack([rows, near])
    normals = np.vstack([N[:3], -N, N[5:7], N[8]])
    c = as_point_cloud(rows, normals, name="scan")
    assert c.n_merged == 6 and c.n_input == 46 and len(c.points) == 40
    np.testing.assert_array_equal(c.points, P)  # the first row of each point, in order
    np.testing.assert_array_equal(c.index, np.r_[0, 1, 2, 6:43])
    np.testing.assert_array_equal(c.points[c.inverse], np.vstack([P[:3], P, P[5:7], P[8]]))
    np.testing.assert_array_equal(c.normals[:3], N[:3])  # the first row's normals
    np.testing.assert_array_equal(c.normals[3:], -N[3:])
    np.save(tmp_path / "d.npy", rows)
    assert read_point_cloud(tmp_path / "d.npy").n_merged == 6
    # merged to fewer than five: the message gives both counts
    msg = _error(np.vstack([P[:4]] * 3))
    assert msg == "points: 4 points (4 distinct points of 12) are too few for a 3D Delaunay " \
                  "tetrahedralization (need 5)"


# --- errors ------------------------------------------------------------------------------


def test_too_few_points(tmp_path: Path) -> None:
    np.savetxt(tmp_path / "four.xyz", np.eye(4, 3))
    msg = _error(tmp_path / "four.xyz")
    assert msg.endswith("four.xyz: 4 points are too few for a 3D Delaunay "
                        "tetrahedralization (need 5)")


def test_coplanar_and_collinear(cloud: tuple[np.ndarray, ...]) -> None:
    P = cloud[0].copy()
    P[:, 2] = 2 * P[:, 0] - P[:, 1] + 3  # a tilted plane
    assert "all 40 points are coplanar: they span no volume" in _error(P)
    t = np.linspace(0, 1, 30)[:, None]
    assert "all 30 points are collinear" in _error(t * [1.0, 2.0, -1.0] + [5, 5, 5])


def test_nan_and_inf(tmp_path: Path, cloud: tuple[np.ndarray, ...]) -> None:
    P = cloud[0].copy()
    P[3, 1], P[7, 0] = np.nan, np.inf
    assert _error(P) == "points: 2 points of 40 have NaN or infinite coordinates"
    np.savetxt(tmp_path / "n.xyz", P)
    assert _error(tmp_path / "n.xyz").endswith(
        "n.xyz: 2 points of 40 have NaN or infinite coordinates")


def test_empty_missing_and_unparsable_files(tmp_path: Path) -> None:
    (tmp_path / "e.xyz").write_text("# nothing\n\n")
    assert _error(tmp_path / "e.xyz").endswith("e.xyz: empty file (no points)")
    (tmp_path / "c.pts").write_text("12\n")
    assert "empty file (no points after the count line)" in _error(tmp_path / "c.pts")
    assert _error(tmp_path / "missing.xyz").endswith("missing.xyz: no such file")
    (tmp_path / "bad.xyz").write_text("1 2 3\n4 5 x\n")
    assert "bad.xyz: not a table of numbers" in _error(tmp_path / "bad.xyz")
    (tmp_path / "ragged.xyz").write_text("1 2 3\n4 5 6 7\n")
    assert "not a table of numbers" in _error(tmp_path / "ragged.xyz")
    (tmp_path / "two.xyz").write_text("1 2\n3 4\n")
    assert "expected at least 3 columns (x y z), got 2" in _error(tmp_path / "two.xyz")
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 9\n"
                                       b"property float x\nend_header\n1 2\n")
    assert "bad.ply: not a valid PLY file" in _error(tmp_path / "bad.ply")
    (tmp_path / "empty.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 0\n"
                                         b"property float x\nproperty float y\n"
                                         b"property float z\nend_header\n")
    assert _error(tmp_path / "empty.ply").endswith("empty.ply: no points")
    (tmp_path / "bad.npy").write_bytes(b"not numpy")
    assert "bad.npy: not a valid .npy file" in _error(tmp_path / "bad.npy")
    (tmp_path / "c.obj").write_text("v 0 0 0\n")
    assert "unknown point-cloud format '.obj'" in _error(tmp_path / "c.obj")


def test_the_merge_tolerance_is_a_parameter() -> None:
    from voroskel.points.poles import PointParams

    rng = np.random.default_rng(3)
    P = rng.normal(size=(50, 3))
    diag = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))
    near = np.vstack([P, P[:1] + [1e-8 * diag, 0.0, 0.0]])  # 1e-8 diagonals from row 0
    assert as_point_cloud(near).n_merged == 0  # the default merges below 1e-9
    merged = as_point_cloud(near, merge_tolerance=1e-7)
    assert merged.n_merged == 1 and merged.inverse[-1] == merged.inverse[0]
    assert PointParams().merge_tolerance == 1e-9
