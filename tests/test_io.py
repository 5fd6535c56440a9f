"""Tests of voroskel.mesh: reading OBJ/OFF/PLY/STL, repairing raw meshes, writing results.

Every mesh file here is written by the test itself into ``tmp_path``. The expected
values come from the hand-made geometry (a pentagonal "tower": a prism with a
pyramid roof, whose faces are pentagons, quads and triangles), never from the code
under test. The scene formats (glTF, 3MF) are tested in test_read_scene_formats.py.
"""

from __future__ import annotations

import json
import os
import re
import stat
import struct
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest
import trimesh

from voroskel.errors import InputError, MeshReadError
from voroskel.mesh import (
    atomic_write,
    check_arrays,
    load_mesh,
    read_mesh_arrays,
    repair_mesh,
    write_json,
    write_ply,
    write_polylines_obj,
)

# --------------------------------------------------------------------------------------
# hand-made geometry

HEIGHT, APEX = 1.5, 2.5


def tower() -> tuple[np.ndarray, list[list[int]]]:
    """A closed, outward pentagonal prism with a pyramid roof, as polygons.

    Vertices 0-4 are the bottom pentagon (z = 0), 5-9 the top one (z = HEIGHT),
    10 the apex. Faces: the bottom pentagon, five side quads, five roof triangles.
    """
    a = 2 * np.pi * np.arange(5) / 5
    ring = np.stack([np.cos(a), np.sin(a), np.zeros(5)], axis=1)
    V = np.concatenate([ring, ring + np.array([0.0, 0.0, HEIGHT]), [[0, 0, APEX]]])
    polys = [[4, 3, 2, 1, 0]]  # bottom, seen from below: clockwise from above
    polys += [[i, (i + 1) % 5, 5 + (i + 1) % 5, 5 + i] for i in range(5)]
    polys += [[5 + i, 5 + (i + 1) % 5, 10] for i in range(5)]
    return V, polys


def tower_volume() -> float:
    """Volume of :func:`tower` from the formulas of prism and pyramid."""
    pentagon = 2.5 * np.sin(2 * np.pi / 5)  # circumradius 1
    return pentagon * HEIGHT + pentagon * (APEX - HEIGHT) / 3


def fan(polys: Sequence[Sequence[int]]) -> np.ndarray:
    """Fan triangles of polygons (the test's own triangulation, for STL files)."""
    return np.array([[p[0], p[i], p[i + 1]] for p in polys for i in range(1, len(p) - 1)])


def vector_area(P: np.ndarray) -> np.ndarray:
    """Vector area of a closed polygon (n, 3): half the sum of p_i x p_(i+1)."""
    return 0.5 * np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)


def signed_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Signed volume enclosed by triangles (divergence theorem)."""
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6)


def assert_triangulates(V: np.ndarray, F: np.ndarray, Vp: np.ndarray,
                        polys: Sequence[Sequence[int]]) -> None:
    """``F`` triangulates ``polys`` in file order: each polygon's triangles use only its
    vertices and add up to its vector area (so they cover it, with its orientation)."""
    assert F.shape == (sum(len(p) - 2 for p in polys), 3)
    assert F.dtype.kind == "i"
    start = 0
    for p in polys:
        block = F[start : start + len(p) - 2]
        start += len(p) - 2
        assert set(block.ravel()) <= set(p)
        tri_area = sum(vector_area(V[t]) for t in block)
        np.testing.assert_allclose(tri_area, vector_area(Vp[p]), atol=1e-6)


def assert_closed_oriented(F: np.ndarray) -> None:
    """Every directed edge occurs once and its reverse occurs too."""
    d = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    assert len(np.unique(d, axis=0)) == len(d)
    assert {tuple(e) for e in d} == {tuple(e) for e in d[:, ::-1]}


# --------------------------------------------------------------------------------------
# writers of the test's own files


def write_obj_file(path: Path, V: np.ndarray, polys: Sequence[Sequence[int]]) -> None:
    """OBJ with comments, texture/normal indices on some faces and a negative index."""
    lines = ["# tower", "o tower"]
    lines += [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in V]
    lines += ["vt 0 0", "vn 0 0 1"]
    for k, p in enumerate(polys):
        if k % 3 == 1:
            lines.append("f " + " ".join(f"{i + 1}/1/1" for i in p))
        elif k % 3 == 2:
            lines.append("f " + " ".join(f"{i - len(V)}" for i in p))  # relative indices
        else:
            lines.append("f " + " ".join(str(i + 1) for i in p))
    path.write_text("\n".join(lines) + "\n")


def write_off_file(path: Path, V: np.ndarray, polys: Sequence[Sequence[int]]) -> None:
    """ASCII OFF."""
    lines = ["OFF", f"{len(V)} {len(polys)} 0"]
    lines += [f"{float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in V]
    lines += [f"{len(p)} " + " ".join(map(str, p)) for p in polys]
    path.write_text("\n".join(lines) + "\n")


def ply_bytes(V: np.ndarray, polys: Sequence[Sequence[int]], fmt: str,
              index_name: str = "vertex_indices", extras: bool = True) -> bytes:
    """A PLY file written independently of voroskel.

    ``fmt`` is ``ascii``, ``binary_little_endian`` or ``binary_big_endian``. With
    ``extras``, vertices carry uchar colours and a float quality (mixed types) and an
    ``edge`` element with a colour follows the faces, which a mesh reader must skip.
    """
    n = len(V)
    head = ["ply", f"format {fmt} 1.0", "comment made by test_io", "obj_info nothing",
            f"element vertex {n}", "property float x", "property float y", "property float z"]
    if extras:
        head += ["property uchar red", "property uchar green", "property uchar blue",
                 "property float quality"]
    head += [f"element face {len(polys)}", f"property list uchar int {index_name}"]
    edges = [(0, 1), (1, 2)]
    if extras:
        head += [f"element edge {len(edges)}", "property int vertex1", "property int vertex2",
                 "property uchar red"]
    head.append("end_header")
    header = ("\n".join(head) + "\n").encode("ascii")
    colour = [(10, 20, 30)] * n
    if fmt == "ascii":
        rows = []
        for i, (x, y, z) in enumerate(V.astype(np.float32)):
            extra = f" {colour[i][0]} {colour[i][1]} {colour[i][2]} {0.5 * i}" if extras else ""
            rows.append(f"{float(x)!r} {float(y)!r} {float(z)!r}{extra}")
        rows += [f"{len(p)} " + " ".join(map(str, p)) for p in polys]
        if extras:
            rows += [f"{a} {b} 255" for a, b in edges]
        return header + ("\n".join(rows) + "\n").encode("ascii")
    e = "<" if fmt == "binary_little_endian" else ">"
    body = b""
    for i, (x, y, z) in enumerate(V):
        body += struct.pack(f"{e}3f", x, y, z)
        if extras:
            body += struct.pack(f"{e}3Bf", *colour[i], 0.5 * i)
    for p in polys:
        body += struct.pack(f"{e}B{len(p)}i", len(p), *p)
    if extras:
        for a, b in edges:
            body += struct.pack(f"{e}iiB", a, b, 255)
    return header + body


def write_stl_ascii(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    """ASCII STL: every triangle with its own three vertices."""
    out = ["solid tower"]
    for t in F:
        out += ["  facet normal 0 0 0", "    outer loop"]
        out += [f"      vertex {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in V[t]]
        out += ["    endloop", "  endfacet"]
    out.append("endsolid tower")
    path.write_text("\n".join(out) + "\n")


def write_stl_binary(path: Path, V: np.ndarray, F: np.ndarray, header: bytes) -> None:
    """Binary STL with the given 80-byte header."""
    body = b"".join(struct.pack("<3f", 0, 0, 0) + V[t].astype("<f4").tobytes() + b"\0\0"
                    for t in F)
    path.write_bytes(header.ljust(80, b" ") + struct.pack("<I", len(F)) + body)


# --------------------------------------------------------------------------------------
# reading


def test_read_obj_triangulates_polygons(tmp_path: Path) -> None:
    """OBJ polygons (with v/vt/vn and relative indices) become fan triangles in order."""
    V0, polys = tower()
    path = tmp_path / "tower.obj"
    write_obj_file(path, V0, polys)
    V, F = read_mesh_arrays(path)
    assert V.dtype == np.float64 and F.dtype == np.int64
    np.testing.assert_array_equal(V, V0)
    assert_triangulates(V, F, V0, polys)
    assert_closed_oriented(F)
    assert signed_volume(V, F) == pytest.approx(tower_volume(), rel=1e-12)


def test_read_off_triangulates_polygons(tmp_path: Path) -> None:
    """OFF pentagons, quads and triangles become triangles, vertices as stored."""
    V0, polys = tower()
    path = tmp_path / "tower.off"
    write_off_file(path, V0, polys)
    V, F = read_mesh_arrays(path)
    np.testing.assert_array_equal(V, V0)
    assert_triangulates(V, F, V0, polys)
    assert signed_volume(V, F) == pytest.approx(tower_volume(), rel=1e-12)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("extras", [True, False])
def test_read_ply_mixed_polygons(tmp_path: Path, fmt: str, extras: bool) -> None:
    """PLY faces of mixed sizes are triangulated; extra properties and elements skipped.

    (libigl's PLY reader aborted the whole process on such files.)
    """
    V0, polys = tower()
    path = tmp_path / "tower.ply"
    path.write_bytes(ply_bytes(V0, polys, fmt, extras=extras))
    V, F = read_mesh_arrays(path)
    np.testing.assert_array_equal(V, V0.astype(np.float32).astype(np.float64))
    assert_triangulates(V, F, V, polys)
    assert_closed_oriented(F)
    assert signed_volume(V, F) == pytest.approx(tower_volume(), rel=1e-6)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_read_ply_all_quads(tmp_path: Path, fmt: str) -> None:
    """A PLY of quads only (one list length) gives two triangles per quad, not garbage."""
    V0 = np.array([[x, y, 0.0] for y in range(3) for x in range(3)])
    quads = [[y * 3 + x, y * 3 + x + 1, y * 3 + x + 4, y * 3 + x + 3]
             for y in range(2) for x in range(2)]
    path = tmp_path / "grid.ply"
    path.write_bytes(ply_bytes(V0, quads, fmt, index_name="vertex_index"))
    V, F = read_mesh_arrays(path)
    np.testing.assert_array_equal(V, V0)
    assert_triangulates(V, F, V0, quads)
    assert np.abs(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])).sum() == 8.0


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_read_ply_triangles(tmp_path: Path, fmt: str) -> None:
    """A triangle-only PLY comes back with exactly the stored faces."""
    V0, polys = tower()
    tris = fan(polys)
    path = tmp_path / "tris.ply"
    path.write_bytes(ply_bytes(V0, tris.tolist(), fmt))
    V, F = read_mesh_arrays(path)
    np.testing.assert_array_equal(F, tris)
    np.testing.assert_array_equal(V, V0.astype(np.float32))


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary-solid-header"])
def test_read_stl_soup_and_repair(tmp_path: Path, kind: str) -> None:
    """STL stores each triangle on its own: 3 vertices per triangle, then merged."""
    V0, polys = tower()
    V0 = V0.astype(np.float32).astype(np.float64)  # exact in both STL kinds
    tris = fan(polys)
    path = tmp_path / "tower.stl"
    if kind == "ascii":
        write_stl_ascii(path, V0, tris)
    else:
        header = b"solid but binary" if kind == "binary-solid-header" else b"binary stl"
        write_stl_binary(path, V0, tris, header)
    V, F = read_mesh_arrays(path)
    assert V.shape == (3 * len(tris), 3)
    np.testing.assert_allclose(V[F], V0[tris], rtol=0, atol=1e-7)
    V2, F2, report = repair_mesh(V, F)
    assert len(V2) == len(V0)
    assert report.merged_duplicate_vertices == 3 * len(tris) - len(V0)
    assert report.boundary_edges == 0 and report.flipped_faces == 0
    assert_closed_oriented(F2)
    # same triangles, by coordinates
    as_set = lambda X, T: {tuple(map(tuple, X[t])) for t in T}  # noqa: E731
    assert as_set(V2, F2) == as_set(V0, tris)
    assert signed_volume(V2, F2) == pytest.approx(tower_volume(), rel=1e-6)


def test_read_suffix_is_case_insensitive(tmp_path: Path) -> None:
    """``.OFF`` is read like ``.off``."""
    V0, polys = tower()
    path = tmp_path / "TOWER.OFF"
    write_off_file(path, V0, polys)
    V, F = read_mesh_arrays(path)
    assert len(V) == 11 and len(F) == 18


def test_load_mesh_returns_repaired_trimesh(tmp_path: Path) -> None:
    """``load_mesh`` reads, merges an STL soup and gives an OpenMesh TriMesh."""
    V0, polys = tower()
    path = tmp_path / "tower.stl"
    write_stl_ascii(path, V0, fan(polys))
    mesh = load_mesh(path)
    assert (mesh.n_vertices(), mesh.n_faces(), mesh.n_edges()) == (11, 18, 27)


# --------------------------------------------------------------------------------------
# read errors


def assert_read_error(path: Path, *words: str) -> MeshReadError:
    """``read_mesh_arrays(path)`` raises a one-line MeshReadError naming the file."""
    with pytest.raises(MeshReadError) as info:
        read_mesh_arrays(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert path.name in msg
    for w in words:
        assert w in msg
    return info.value


def test_mesh_read_error_is_input_error() -> None:
    """Callers that catch InputError (the CLI) also catch read errors."""
    assert issubclass(MeshReadError, InputError)
    assert issubclass(MeshReadError, ValueError)


def test_missing_file(tmp_path: Path) -> None:
    """A file that does not exist."""
    err = assert_read_error(tmp_path / "nothing.off", "no such file")
    assert isinstance(err, InputError)


def test_folder_is_not_a_file(tmp_path: Path) -> None:
    """A folder named like a mesh."""
    (tmp_path / "folder.obj").mkdir()
    assert_read_error(tmp_path / "folder.obj", "not a file")


@pytest.mark.parametrize("suffix", [".obj", ".off", ".ply", ".stl"])
def test_empty_file(tmp_path: Path, suffix: str) -> None:
    """A zero-byte file of every supported kind."""
    path = tmp_path / f"empty{suffix}"
    path.touch()
    assert_read_error(path, "empty")


@pytest.mark.parametrize("name", ["tower.txt", "tower", "tower.off.bak", "tower.dae"])
def test_wrong_suffix(tmp_path: Path, name: str) -> None:
    """Valid OFF content under an unsupported name is refused by its suffix."""
    V0, polys = tower()
    path = tmp_path / name
    write_off_file(path, V0, polys)
    assert_read_error(path, "unsupported format")


@pytest.mark.parametrize("suffix", [".obj", ".off", ".ply", ".stl"])
@pytest.mark.parametrize("content", ["text", "bytes"])
def test_garbage_file(tmp_path: Path, suffix: str, content: str) -> None:
    """Text or random bytes that are no mesh."""
    path = tmp_path / f"garbage{suffix}"
    if content == "text":
        path.write_text("this is not a mesh\nat all\n")
    else:
        path.write_bytes(np.random.default_rng(7).bytes(3000))
    assert_read_error(path)


def _truncated_files(tmp_path: Path) -> Iterator[Path]:
    V0, polys = tower()
    tris = fan(polys)
    off = tmp_path / "full.off"
    write_off_file(off, V0, polys)
    text = off.read_text().splitlines()
    yield _write(tmp_path / "cut_vertices.off", "\n".join(text[:6]) + "\n")
    yield _write(tmp_path / "cut_faces.off", "\n".join(text[: 2 + len(V0) + 3]) + "\n")
    for fmt in ("ascii", "binary_little_endian", "binary_big_endian"):
        full = ply_bytes(V0, polys, fmt, extras=False)
        yield _write(tmp_path / f"cut_{fmt}.ply", full[: len(full) - 9])
        head = full[: full.index(b"end_header")]
        yield _write(tmp_path / f"header_only_{fmt}.ply", head)
    stl = tmp_path / "full.stl"
    write_stl_binary(stl, V0, tris, b"binary")
    yield _write(tmp_path / "cut_binary.stl", stl.read_bytes()[:-30])
    write_stl_ascii(stl, V0, tris)
    lines = stl.read_text().splitlines()
    yield _write(tmp_path / "cut_ascii.stl", "\n".join(lines[:12]) + "\n      vertex 1 0\n")


def _write(path: Path, data: str | bytes) -> Path:
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


def test_truncated_files(tmp_path: Path) -> None:
    """Files cut short (in the vertices, the faces, the header) are read errors."""
    paths = list(_truncated_files(tmp_path))
    assert len(paths) == 10
    for path in paths:
        assert_read_error(path)


@pytest.mark.parametrize("suffix", [".obj", ".off", ".ply"])
def test_face_indexes_missing_vertex(tmp_path: Path, suffix: str) -> None:
    """A face that names a vertex past the end of the vertex list."""
    V0 = np.eye(3)
    path = tmp_path / f"bad{suffix}"
    if suffix == ".obj":
        path.write_text("v 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 9\n")
    elif suffix == ".off":
        path.write_text("OFF\n3 2 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 7\n")
    else:
        path.write_bytes(ply_bytes(V0, [[0, 1, 2], [0, 1, 7]], "binary_little_endian"))
    assert_read_error(path, "do not exist")


def test_points_without_faces(tmp_path: Path) -> None:
    """A vertex list without triangles is refused (nothing to process)."""
    path = tmp_path / "points.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    assert_read_error(path, "no triangles")


# --------------------------------------------------------------------------------------
# repair


def octahedron() -> tuple[np.ndarray, np.ndarray]:
    """Closed outward octahedron: 6 vertices, 8 faces, volume 4/3."""
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return V, F


def test_octahedron_is_what_the_tests_assume() -> None:
    """Sanity check of the hand-made mesh used below."""
    V, F = octahedron()
    assert_closed_oriented(F)
    assert signed_volume(V, F) == pytest.approx(4 / 3)


def test_repair_clean_mesh_unchanged() -> None:
    """A clean mesh passes through with no warning."""
    V, F = octahedron()
    V2, F2, report = repair_mesh(V, F)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)
    assert report.warnings == []
    assert (report.input_vertices, report.input_faces) == (6, 8)
    assert report.components == 1 and report.boundary_edges == 0
    json.dumps(report.to_dict())


def test_repair_merges_soup() -> None:
    """A triangle soup (STL) becomes the shared-vertex octahedron, first occurrences kept."""
    V, F = octahedron()
    soup_V, soup_F = V[F].reshape(-1, 3), np.arange(24).reshape(8, 3)
    V2, F2, report = repair_mesh(soup_V, soup_F)
    assert report.merged_duplicate_vertices == 18
    assert len(V2) == 6
    # vertices in the order of their first appearance in the soup
    _, first = np.unique(soup_V, axis=0, return_index=True)
    np.testing.assert_array_equal(V2, soup_V[np.sort(first)])
    np.testing.assert_array_equal(V2[F2], V[F])
    assert_closed_oriented(F2)
    assert any("merged 18 duplicate vertices" in w for w in report.warnings)
    assert len(report.warnings) == 1


def test_repair_merge_keeps_first_position() -> None:
    """Duplicates map to the first occurrence, which keeps its place."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1]], float)
    F = np.array([[0, 1, 3], [2, 3, 5], [4, 0, 5]])
    V2, F2, report = repair_mesh(V, F)
    np.testing.assert_array_equal(V2, V[[0, 1, 3, 5]])
    np.testing.assert_array_equal(V2[F2], V[F])
    assert report.merged_duplicate_vertices == 2


def test_repair_merges_near_duplicates_and_drops_repeated_triangles() -> None:
    """Vertices 1e-14 diagonals apart are one; a triangle repeated (either winding) goes."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1e-14, 0, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2], [4, 2, 1]])
    V2, F2, report = repair_mesh(V, F)
    assert len(V2) == 4 and report.merged_duplicate_vertices == 1
    assert len(F2) == 4 and report.removed_duplicate_faces == 1
    assert any("repeat another" in w for w in report.warnings)


def test_repair_drops_degenerate_triangles() -> None:
    """Repeated-index and zero-area (collinear) triangles are dropped."""
    V, F = octahedron()
    V = np.concatenate([V, [[2, 0, 0]]])  # collinear with vertices 0 and 1
    bad = np.array([[0, 0, 2], [4, 5, 5], [1, 0, 6]])
    F_in = np.concatenate([F[:3], bad[:2], F[3:], bad[2:]])
    V2, F2, report = repair_mesh(V, F_in)
    assert report.removed_degenerate_faces == 3
    assert any("removed 3 zero-area triangles" in w for w in report.warnings)
    # vertex 6 is used only by the zero-area triangle: it goes too
    assert report.removed_unreferenced_vertices == 1
    np.testing.assert_array_equal(V2, V[:6])
    np.testing.assert_array_equal(F2, F)
    assert len(report.warnings) == 2


def test_repair_keeps_tiny_but_proper_triangles() -> None:
    """Small triangles with a real area are no degenerate ones."""
    V, F = octahedron()
    _, F2, report = repair_mesh(V * 1e-6, F)
    assert len(F2) == 8 and report.removed_degenerate_faces == 0


def test_repair_drops_unreferenced_vertices() -> None:
    """Vertices no triangle uses are removed and the faces renumbered."""
    V, F = octahedron()
    extra = np.array([[5, 5, 5], [6, 6, 6], [7, 7, 7]], float)
    V_in = np.concatenate([extra[:1], V[:3], extra[1:], V[3:]])  # unused at 0, 4, 5
    remap = np.array([1, 2, 3, 6, 7, 8])
    V2, F2, report = repair_mesh(V_in, remap[F])
    assert report.removed_unreferenced_vertices == 3
    assert any("removed 3 vertices that no triangle uses" in w for w in report.warnings)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


def test_repair_orients_flipped_faces() -> None:
    """A flipped minority is turned back and reported."""
    V, F = octahedron()
    F_in = F.copy()
    F_in[[1, 6]] = F_in[[1, 6]][:, ::-1]
    _, F2, report = repair_mesh(V, F_in)
    np.testing.assert_array_equal(F2, F)
    assert report.flipped_faces == 2
    assert any("flipped 2 triangles" in w for w in report.warnings)


def test_repair_reports_every_repair() -> None:
    """Duplicates, degenerate triangles, unused vertices and flips at once: four warnings."""
    V, F = octahedron()
    V_in = np.concatenate([V, V[:1], [[9, 9, 9]]])  # 6 duplicates 0, 7 unused
    F_in = np.concatenate([F, [[0, 6, 2]]])  # zero area after the merge
    F_in[0] = [6, 4, 2]  # uses the duplicate, and flipped
    V2, F2, report = repair_mesh(V_in, F_in)
    assert report.merged_duplicate_vertices == 1
    assert report.removed_degenerate_faces == 1
    assert report.removed_unreferenced_vertices == 1
    assert report.flipped_faces == 1
    assert len(report.warnings) == 4
    np.testing.assert_array_equal(V2, V)
    assert signed_volume(V2, F2) == pytest.approx(4 / 3)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_repair_refuses_non_finite(bad: float) -> None:
    """NaN or infinite coordinates are an InputError, not a silent repair."""
    V, F = octahedron()
    V[3, 1] = bad
    with pytest.raises(InputError, match="NaN or infinite"):
        repair_mesh(V, F)


def test_repair_refuses_meshes_without_triangles() -> None:
    """No triangles, or only zero-area ones, is an InputError."""
    V, _ = octahedron()
    with pytest.raises(InputError, match="no triangles"):
        repair_mesh(V, np.zeros((0, 3), dtype=np.int64))
    with pytest.raises(InputError, match="zero area"):
        repair_mesh(V, np.array([[0, 1, 1], [2, 2, 2]]))


def test_repair_reports_boundary_and_components() -> None:
    """Two disjoint components, one of them open."""
    V, F = octahedron()
    V_in = np.concatenate([V, V + 10])
    F_in = np.concatenate([F, F[:-1] + 6])  # second copy misses a face: 3 boundary edges
    _, _, report = repair_mesh(V_in, F_in)
    assert report.components == 2
    assert report.boundary_edges == 3
    assert report.nonmanifold_edges == 0


def test_check_arrays_refuses_bad_shapes() -> None:
    """Shapes, index types and ranges are checked with InputError."""
    V, F = octahedron()
    with pytest.raises(InputError, match="vertices"):
        check_arrays(V[:, :2], F)
    with pytest.raises(InputError, match="triangles"):
        check_arrays(V, F[:, :2])
    with pytest.raises(InputError, match="integers"):
        check_arrays(V, F.astype(float))
    with pytest.raises(InputError, match="do not exist"):
        check_arrays(V, F + 1)
    with pytest.raises(InputError, match="do not exist"):
        check_arrays(V, F - 1)


# --------------------------------------------------------------------------------------
# writing PLY


_NP = {"float": "f4", "double": "f8", "int": "i4", "uchar": "u1", "char": "i1",
       "short": "i2", "ushort": "u2", "uint": "u4"}


def parse_ply(path: Path) -> tuple[list[str], dict[str, np.ndarray], bytes]:
    """Parse a binary little-endian PLY written by voroskel, independently of it.

    Returns the header lines, a structured array per element and any trailing bytes.
    Only ``face`` may have a list property, and only triangles are accepted.
    """
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert lines[0] == "ply" and lines[1] == "format binary_little_endian 1.0"
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for line in lines[2:-1]:
        w = line.split()
        if w[0] == "element":
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and w[1] == "list":
            assert (w[2], w[3]) == ("uchar", "int")
            elements[-1][2].append(("count", "<u1"))
            elements[-1][2].append((w[4], ("<i4", (3,))))  # type: ignore[arg-type]
        elif w[0] == "property":
            elements[-1][2].append((w[2], "<" + _NP[w[1]]))
        else:
            assert w[0] == "comment"
    out: dict[str, np.ndarray] = {}
    pos = end
    for name, n, props in elements:
        dt = np.dtype([(k, *t) if isinstance(t, tuple) else (k, t) for k, t in props])
        out[name] = np.frombuffer(data, dt, n, pos)
        pos += n * dt.itemsize
    return lines, out, data[pos:]


@pytest.fixture
def ply_case() -> dict[str, np.ndarray]:
    """Vertices, faces, edges and properties of every supported kind."""
    rng = np.random.default_rng(3)
    V, F = octahedron()
    V = V * 2.5 + rng.normal(size=V.shape)
    edges = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]),
                              axis=1), axis=0)
    return {
        "V": V, "F": F, "edges": edges,
        "radius": rng.uniform(-1, 1, len(V)),                     # float64 -> double
        "flag": np.array([True, False, True, True, False, False]),  # bool -> uchar
        "index": np.arange(len(V), dtype=np.int64) * 7 - 3,        # int64 -> int
        "q": rng.uniform(size=len(V)).astype(np.float32),           # float32 -> float
        "ridge": np.arange(len(edges)) % 3 == 0,
        "cos_phi": rng.uniform(-1, 1, len(edges)),
    }


def _write_case(path: Path, c: dict[str, np.ndarray], edge_data: bool = True) -> None:
    write_ply(path, c["V"], c["F"],
              vertex_data={"radius": c["radius"], "flag": c["flag"], "index": c["index"],
                           "q": c["q"]},
              edges=c["edges"],
              edge_data={"ridge": c["ridge"], "cos_phi": c["cos_phi"]} if edge_data else None,
              comments=["voroskel test", "second comment"])


def test_write_ply_header_and_body(tmp_path: Path, ply_case: dict[str, np.ndarray]) -> None:
    """The header declares every element and property with its type; the body holds them."""
    c = ply_case
    path = tmp_path / "case.ply"
    _write_case(path, c)
    lines, el, rest = parse_ply(path)
    n, m, k = len(c["V"]), len(c["F"]), len(c["edges"])
    assert lines == [
        "ply", "format binary_little_endian 1.0",
        "comment voroskel test", "comment second comment",
        f"element vertex {n}",
        "property double x", "property double y", "property double z",
        "property double radius", "property uchar flag", "property int index",
        "property float q",
        f"element face {m}", "property list uchar int vertex_indices",
        f"element edge {k}", "property int vertex1", "property int vertex2",
        "property uchar ridge", "property double cos_phi",
        "end_header",
    ]
    assert rest == b""
    v = el["vertex"]
    np.testing.assert_array_equal(np.stack([v["x"], v["y"], v["z"]], axis=1), c["V"])
    np.testing.assert_array_equal(v["radius"], c["radius"])
    np.testing.assert_array_equal(v["flag"], c["flag"].astype(np.uint8))
    np.testing.assert_array_equal(v["index"], c["index"])
    np.testing.assert_array_equal(v["q"], c["q"])
    assert (el["face"]["count"] == 3).all()
    np.testing.assert_array_equal(el["face"]["vertex_indices"], c["F"])
    e = el["edge"]
    np.testing.assert_array_equal(np.stack([e["vertex1"], e["vertex2"]], axis=1), c["edges"])
    np.testing.assert_array_equal(e["ridge"], c["ridge"].astype(np.uint8))
    np.testing.assert_array_equal(e["cos_phi"], c["cos_phi"])


def test_write_ply_trimesh_load(tmp_path: Path, ply_case: dict[str, np.ndarray]) -> None:
    """``trimesh.load(process=False)`` reads the vertices, faces and vertex properties.

    The edge element is written without extra properties here: trimesh.load cannot
    build its path from a binary edge element that has more than vertex1/vertex2
    (see the next test for those).
    """
    c = ply_case
    path = tmp_path / "case.ply"
    _write_case(path, c, edge_data=False)
    mesh = trimesh.load(path, process=False)
    np.testing.assert_array_equal(mesh.vertices, c["V"])
    np.testing.assert_array_equal(mesh.faces, c["F"])
    raw = mesh.metadata["_ply_raw"]["vertex"]["data"]
    np.testing.assert_array_equal(raw["radius"], c["radius"])
    np.testing.assert_array_equal(raw["flag"], c["flag"])
    np.testing.assert_array_equal(raw["index"], c["index"])
    np.testing.assert_array_equal(raw["q"], c["q"])
    assert signed_volume(mesh.vertices, mesh.faces) == pytest.approx(
        signed_volume(c["V"], c["F"]))


def test_write_ply_trimesh_parser_edge_properties(
    tmp_path: Path, ply_case: dict[str, np.ndarray]
) -> None:
    """trimesh's PLY parser reads the custom ``edge`` element properties back."""
    ply = pytest.importorskip("trimesh.exchange.ply")
    if not (hasattr(ply, "_parse_header") and hasattr(ply, "_ply_binary")):
        pytest.skip("this trimesh has no PLY parser functions")
    c = ply_case
    path = tmp_path / "case.ply"
    _write_case(path, c)
    with open(path, "rb") as fh:
        elements, is_ascii, _ = ply._parse_header(fh)
        assert not is_ascii
        ply._ply_binary(elements, fh)
    e = elements["edge"]["data"]
    np.testing.assert_array_equal(np.stack([e["vertex1"], e["vertex2"]], axis=1), c["edges"])
    np.testing.assert_array_equal(e["ridge"], c["ridge"])
    np.testing.assert_array_equal(e["cos_phi"], c["cos_phi"])
    v = elements["vertex"]["data"]
    np.testing.assert_array_equal(v["flag"], c["flag"])


def test_write_ply_read_back_by_voroskel(tmp_path: Path, ply_case: dict[str, np.ndarray]
                                         ) -> None:
    """Our own outputs (mixed property types, an edge element) can be read as input."""
    c = ply_case
    path = tmp_path / "case.ply"
    _write_case(path, c)
    V, F = read_mesh_arrays(path)
    np.testing.assert_array_equal(V, c["V"])
    np.testing.assert_array_equal(F, c["F"])


def test_write_ply_points_and_edges_only(tmp_path: Path) -> None:
    """Without faces the file has vertex and edge elements only."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5]])
    path = tmp_path / "lines.ply"
    write_ply(path, V, edges=np.array([[0, 1], [1, 2]]))
    lines, el, _ = parse_ply(path)
    assert not any(line.startswith("element face") for line in lines)
    assert "element edge 2" in lines
    np.testing.assert_array_equal(el["edge"]["vertex2"], [1, 2])


def test_write_ply_empty_elements(tmp_path: Path) -> None:
    """Zero faces and zero edges are still valid elements."""
    path = tmp_path / "empty.ply"
    write_ply(path, np.zeros((0, 3)), np.zeros((0, 3), int), edges=np.zeros((0, 2), int),
              edge_data={"kept": np.zeros(0, bool)})
    lines, _, rest = parse_ply(path)
    assert {"element vertex 0", "element face 0", "element edge 0"} <= set(lines)
    assert rest == b""


def test_write_ply_refuses_bad_input_and_leaves_no_file(tmp_path: Path) -> None:
    """Non-finite coordinates or a property of the wrong length: error, no file."""
    V, F = octahedron()
    bad = V.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        write_ply(tmp_path / "nan.ply", bad, F)
    with pytest.raises(ValueError, match="expected shape"):
        write_ply(tmp_path / "short.ply", V, F, vertex_data={"a": np.zeros(5)})
    with pytest.raises(ValueError, match="expected shape"):
        write_ply(tmp_path / "edges.ply", V, F, edges=np.array([[0, 1]]),
                  edge_data={"a": np.zeros(2)})
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------
# writing OBJ polylines and JSON


def parse_obj_lines(path: Path) -> tuple[list[str], np.ndarray, list[list[int]]]:
    """Comments/objects, vertices and ``l`` lines (0-based) of an OBJ file."""
    other, verts, lines = [], [], []
    for line in path.read_text().splitlines():
        w = line.split()
        if w[0] == "v":
            verts.append([float(x) for x in w[1:]])
        elif w[0] == "l":
            lines.append([int(i) - 1 for i in w[1:]])
        else:
            other.append(line)
    return other, np.array(verts).reshape(-1, 3), lines


def test_write_polylines_obj(tmp_path: Path) -> None:
    """Only used vertices are written; each polyline is one ``l`` line, in order."""
    rng = np.random.default_rng(5)
    V = rng.normal(size=(12, 3)) * 100
    polys = [np.array([2, 5, 7]), np.array([7, 1]), np.array([3, 4, 11, 3])]
    path = tmp_path / "ridges.obj"
    write_polylines_obj(path, V, polys, "ridges")
    other, W, lines = parse_obj_lines(path)
    assert other[0].startswith("#") and "3 polylines" in other[0]
    assert "o ridges" in other
    assert len(W) == len({int(i) for p in polys for i in p}) == 7
    assert [len(q) for q in lines] == [len(p) for p in polys]
    for p, q in zip(polys, lines, strict=True):
        np.testing.assert_allclose(W[q], V[p], rtol=1e-8)
    assert lines[2][0] == lines[2][-1]  # a closed loop stays closed


def test_write_polylines_obj_empty(tmp_path: Path) -> None:
    """No polylines: a valid file without vertices or lines."""
    path = tmp_path / "ravines.obj"
    write_polylines_obj(path, np.zeros((4, 3)), [], "ravines")
    other, W, lines = parse_obj_lines(path)
    assert len(W) == 0 and lines == []
    assert "o ravines" in other


def test_write_json_converts_numpy(tmp_path: Path) -> None:
    """numpy scalars and arrays and paths become plain JSON."""
    path = tmp_path / "s.json"
    write_json(path, {"a": np.int64(3), "b": np.float32(0.5), "c": np.arange(3),
                      "d": Path("x/y"), "e": np.bool_(True)})
    assert json.loads(path.read_text()) == {"a": 3, "b": 0.5, "c": [0, 1, 2], "d": "x/y",
                                            "e": True}


def test_write_json_refuses_nan_and_leaves_no_file(tmp_path: Path) -> None:
    """NaN is not JSON: the error leaves neither the file nor a temporary one."""
    with pytest.raises(ValueError):
        write_json(tmp_path / "s.json", {"x": float("nan")})
    with pytest.raises(TypeError):
        write_json(tmp_path / "s.json", {"x": object()})
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------
# atomic writes


@pytest.fixture
def umask_022() -> Iterator[int]:
    """Run with umask 022 (restored afterwards)."""
    old = os.umask(0o022)
    try:
        yield 0o022
    finally:
        os.umask(old)


def test_atomic_write_success(tmp_path: Path, umask_022: int) -> None:
    """The content arrives under the final name only, with 0666 & ~umask permissions."""
    target = tmp_path / "out.bin"
    with atomic_write(target) as fh:
        fh.write(b"abc")
        assert not target.exists()  # nothing under the final name before the end
        assert len(list(tmp_path.iterdir())) == 1
    assert target.read_bytes() == b"abc"
    assert list(tmp_path.iterdir()) == [target]
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_atomic_write_respects_umask(tmp_path: Path) -> None:
    """Another umask gives other permissions (not the 0600 of a temporary file)."""
    old = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "t.txt", "w") as fh:
            fh.write("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "t.txt").stat().st_mode) == 0o640


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_atomic_write_failure_leaves_nothing(tmp_path: Path, exc: type[BaseException]) -> None:
    """An error (or Ctrl-C) in the body leaves no file and no temporary file."""
    target = tmp_path / "out.ply"
    with pytest.raises(exc):
        with atomic_write(target) as fh:
            fh.write(b"partial")
            raise exc()
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_failure_keeps_old_file(tmp_path: Path) -> None:
    """A failed rewrite leaves the previous file as it was."""
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(target, "w") as fh:
            fh.write("new")
            raise RuntimeError
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_writers_make_normal_permissions(tmp_path: Path, umask_022: int) -> None:
    """PLY, OBJ and JSON outputs are 0644 under umask 022, like any new file."""
    V, F = octahedron()
    write_ply(tmp_path / "a.ply", V, F)
    write_polylines_obj(tmp_path / "b.obj", V, [np.array([0, 1])], "ridges")
    write_json(tmp_path / "c.json", {"a": 1})
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["a.ply", "b.obj", "c.json"]
    for p in tmp_path.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p.name
        assert not re.match(r"\..*\.part$", p.name)


def test_repair_finds_an_opposite_copy_in_an_otherwise_clean_mesh() -> None:
    """Two triangles on the same three vertices, wound against each other, make a clean
    two-sided pillow (every side has its twin): the repeat still goes."""
    V, F = octahedron()
    V = np.concatenate([V, [[3, 0, 0], [4, 0, 0], [3, 1, 0]]])
    n = len(V)
    F = np.concatenate([F, [[n - 3, n - 2, n - 1], [n - 3, n - 1, n - 2]]])
    _, F2, report = repair_mesh(V, F)
    assert report.removed_duplicate_faces == 1 and len(F2) == len(F) - 1
    np.testing.assert_array_equal(F2[-1], [n - 3, n - 2, n - 1])  # the first one stays
    _, F3, clean = repair_mesh(V, F[:-1])  # without the copy nothing is repaired
    assert clean.removed_duplicate_faces == 0 and len(F3) == len(F) - 1
