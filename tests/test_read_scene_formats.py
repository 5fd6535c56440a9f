"""Reading glTF (``.gltf``, ``.glb``) and 3MF scenes through trimesh (issue 22).

The scene files are written here by trimesh from boxes of known size placed by known
transforms; the expected corners, counts, areas and volumes come from that geometry
(the box's corners are ``(+-a/2, +-b/2, +-c/2)``, moved by hand-written rotations and
translations), never from the reader under test.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.cli import app as cli
from voroskel.cli.batch import find_meshes
from voroskel.errors import MeshReadError
from voroskel.mesh import SUPPORTED_SUFFIXES, read_mesh_arrays
from voroskel.output import meshes_beside

trimesh = pytest.importorskip("trimesh")

EXTENTS = (1.0, 2.0, 3.0)
#: A quarter turn about z, (x, y, z) -> (-y, x, z), then a move by (10, 20, 30).
TURN_AND_MOVE = np.array([[0.0, -1, 0, 10], [1, 0, 0, 20], [0, 0, 1, 30], [0, 0, 0, 1]])
#: A mirror in x, then a move by (-5, 0, 0).
MIRROR = np.array([[-1.0, 0, 0, -5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def corners(extents: tuple[float, float, float]) -> np.ndarray:
    """The 8 corners of an axis-aligned box centred at the origin."""
    return np.array(list(itertools.product(*[(-e / 2, e / 2) for e in extents])))


def two_boxes() -> trimesh.Scene:
    """The box as it is, and the same box turned and moved (two nodes)."""
    scene = trimesh.Scene()
    box = trimesh.creation.box(extents=EXTENTS)
    scene.add_geometry(box, node_name="plain", geom_name="box")
    scene.add_geometry(box, node_name="turned", geom_name="box", transform=TURN_AND_MOVE)
    return scene


def needs_3mf(suffix: str) -> None:
    """Skip a 3MF case when trimesh's 3MF reader lacks its dependencies."""
    if suffix == ".3mf":
        pytest.importorskip("lxml", reason="3MF needs lxml (the scenes extra)")
        pytest.importorskip("networkx", reason="3MF needs networkx (the scenes extra)")


def export(scene: trimesh.Scene, path: Path) -> Path:
    """Write ``scene`` to ``path`` (the format from the suffix) and return the path."""
    needs_3mf(path.suffix)
    scene.export(str(path))
    return path


def signed_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Enclosed volume, positive when the triangles face outward."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def area(V: np.ndarray, F: np.ndarray) -> float:
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum() / 2)


def rows(A: np.ndarray) -> list[tuple[float, ...]]:
    """Rows of A, rounded, sorted: a multiset to compare point sets by."""
    return sorted(map(tuple, np.round(A, 9).tolist()))


SCENE_FORMATS = [".glb", ".gltf", ".3mf"]


def test_scene_suffixes_are_supported() -> None:
    assert {".glb", ".gltf", ".3mf"} <= set(SUPPORTED_SUFFIXES)


@pytest.mark.parametrize("suffix", SCENE_FORMATS)
def test_two_placed_boxes(tmp_path: Path, suffix: str) -> None:
    """Both boxes, each at its place, unmerged: 16 vertices, 24 outward triangles."""
    V, F = read_mesh_arrays(export(two_boxes(), tmp_path / f"scene{suffix}"))
    box = corners(EXTENTS)
    turned = box @ TURN_AND_MOVE[:3, :3].T + TURN_AND_MOVE[:3, 3]
    # the turned box by hand: x in 10 -+ 1, y in 20 -+ 0.5, z in 30 -+ 1.5
    assert rows(turned) == rows(np.array(list(itertools.product((9, 11), (19.5, 20.5),
                                                                (28.5, 31.5)))))
    assert V.dtype == np.float64 and F.dtype == np.int64
    assert V.shape == (16, 3) and F.shape == (24, 3)
    assert rows(V) == rows(np.concatenate([box, turned]))
    # each triangle on one box (no index crosses), both boxes whole and facing outward
    sides = (V[:, 0] > 5)[F]
    assert (sides.all(axis=1) | ~sides.any(axis=1)).all()
    assert signed_volume(V, F) == pytest.approx(2 * 1 * 2 * 3)
    assert area(V, F) == pytest.approx(2 * 2 * (1 * 2 + 2 * 3 + 1 * 3))


def test_trimesh_before_load_scene(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Early trimesh 4 releases have no ``load_scene``: ``load(force="scene")`` reads the same."""
    path = export(two_boxes(), tmp_path / "scene.glb")
    monkeypatch.delattr(trimesh, "load_scene")
    V, F = read_mesh_arrays(path)
    turned = corners(EXTENTS) @ TURN_AND_MOVE[:3, :3].T + TURN_AND_MOVE[:3, 3]
    assert F.shape == (24, 3) and rows(V) == rows(np.concatenate([corners(EXTENTS), turned]))


@pytest.mark.parametrize("suffix", SCENE_FORMATS)
def test_mirrored_box_keeps_facing_outward(tmp_path: Path, suffix: str) -> None:
    """A mirroring transform reverses the triangles (else the box would face inward)."""
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box(extents=EXTENTS), node_name="m",
                       transform=MIRROR)
    V, F = read_mesh_arrays(export(scene, tmp_path / f"mirror{suffix}"))
    assert rows(V) == rows(corners(EXTENTS) * [-1, 1, 1] + [-5, 0, 0])
    assert signed_volume(V, F) == pytest.approx(6.0)


def test_points_and_lines_are_left_out(tmp_path: Path) -> None:
    scene = two_boxes()
    scene.add_geometry(trimesh.PointCloud(np.random.default_rng(0).random((7, 3))),
                       geom_name="points")
    scene.add_geometry(trimesh.load_path(np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])),
                       geom_name="line")
    V, F = read_mesh_arrays(export(scene, tmp_path / "mixed.glb"))
    assert V.shape == (16, 3) and F.shape == (24, 3)


def assert_read_error(path: Path, *words: str) -> str:
    """``read_mesh_arrays(path)`` raises a one-line MeshReadError starting with the path."""
    with pytest.raises(MeshReadError) as info:
        read_mesh_arrays(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: ")
    for w in words:
        assert w in msg, msg
    return msg


def test_points_and_lines_only_hold_no_triangle(tmp_path: Path) -> None:
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.PointCloud(np.random.default_rng(0).random((7, 3))),
                       geom_name="points")
    scene.add_geometry(trimesh.load_path(np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])),
                       geom_name="line")
    assert_read_error(export(scene, tmp_path / "cloud.glb"), "no triangles")


@pytest.mark.parametrize("suffix", SCENE_FORMATS)
def test_empty_and_garbage_scene_files(tmp_path: Path, suffix: str) -> None:
    needs_3mf(suffix)
    empty = tmp_path / f"empty{suffix}"
    empty.touch()
    assert_read_error(empty, "empty")
    text = tmp_path / f"text{suffix}"
    text.write_text("this is no scene\n")
    assert_read_error(text, "cannot be read", suffix[1:].upper())
    noise = tmp_path / f"noise{suffix}"
    noise.write_bytes(np.random.default_rng(1).bytes(3000))
    assert_read_error(noise, "cannot be read", suffix[1:].upper())


def test_gltf_with_a_missing_buffer_names_it(tmp_path: Path) -> None:
    path = export(two_boxes(), tmp_path / "scene.gltf")
    buffers = sorted(tmp_path.glob("*.bin"))
    assert buffers  # the export keeps its buffers beside the .gltf
    buffers[0].unlink()
    assert_read_error(path, "cannot be read", "missing", buffers[0].name)


@pytest.mark.parametrize("suffix", SCENE_FORMATS)
def test_without_trimesh_the_error_names_the_extra(
    tmp_path: Path, suffix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = export(two_boxes(), tmp_path / f"scene{suffix}")
    monkeypatch.setitem(sys.modules, "trimesh", None)  # `import trimesh` now fails
    assert_read_error(path, "needs trimesh", "pip install '.[scenes]'")


@pytest.mark.parametrize("missing", ["lxml", "networkx"])
def test_3mf_without_its_dependencies_names_the_extra(
    tmp_path: Path, missing: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "scene.3mf"
    path.write_bytes(b"PK\x03\x04 not read: the dependency check comes first")
    monkeypatch.setitem(sys.modules, missing, None)
    if missing == "lxml":
        monkeypatch.setitem(sys.modules, "lxml.etree", None)
    assert_read_error(path, "needs lxml and networkx", missing, "pip install '.[scenes]'")


def test_extract_runs_on_a_glb(tmp_path: Path) -> None:
    result = voroskel.extract(export(two_boxes(), tmp_path / "scene.glb"))
    report = result.report
    assert (report.input_vertices, report.input_faces) == (16, 24)
    assert report.merged_duplicate_vertices == 0 and report.components == 2
    # the surface stays within the two boxes' bounds (Loop rounds only shrink it)
    lo = np.minimum(corners(EXTENTS).min(0), [9, 19.5, 28.5])
    hi = np.maximum(corners(EXTENTS).max(0), [11, 20.5, 31.5])
    assert (result.vertices >= lo - 1e-9).all() and (result.vertices <= hi + 1e-9).all()
    # and covers both: beyond each box's centre on its far side
    assert result.vertices[:, 0].max() > 10.5 and result.vertices[:, 0].min() < -0.25


def test_cli_without_trimesh_is_one_line_and_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    path = export(two_boxes(), tmp_path / "scene.glb")
    out = tmp_path / "out"
    monkeypatch.setitem(sys.modules, "trimesh", None)
    capfd.readouterr()
    code = cli.main(["extract", str(path), "-o", str(out)])
    err = capfd.readouterr().err
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "scene.glb" in lines[0] and "pip install '.[scenes]'" in lines[0]
    assert not out.exists()


def test_folders_find_scene_files(tmp_path: Path) -> None:
    """batch's search and extract's check of its output folder see scene files too."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("a.glb", "b.gltf", "c.3mf", "d.GLB"):
        (src / name).write_bytes(b"x")
    (src / "b.bin").write_bytes(b"x")  # a glTF buffer: no mesh of its own
    want = ["a.glb", "b.gltf", "c.3mf", "d.GLB"]
    assert sorted(p.name for p in find_meshes(src)) == want
    assert sorted(p.name for p in meshes_beside(src)) == want
