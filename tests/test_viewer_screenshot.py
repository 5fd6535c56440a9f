"""``voroskel view``: no display, the image's legend, background, camera and grid of
views, and existing images (issue 22)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.cli import main, viewer
from voroskel.datasets import shapes

pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    r = voroskel.extract(shapes.demo_shape(4), voroskel.Params(method="paper"))
    out = tmp_path_factory.mktemp("view_shot")
    voroskel.write_outputs(r, out)
    return out


def image(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def one_error_line(capfd: pytest.CaptureFixture[str]) -> str:
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# --- row 8: no display -------------------------------------------------------------


def test_no_display_refuses_the_window_and_names_screenshot(
        outdir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capfd: pytest.CaptureFixture[str]) -> None:
    opened = []
    monkeypatch.setattr(viewer, "_interactive", lambda *a, **k: opened.append(a))
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capfd.readouterr()
    assert main(["view", str(outdir)]) != 0
    line = one_error_line(capfd)
    assert "no display" in line and "--screenshot" in line
    assert opened == []
    # the off-screen path needs no display
    png = tmp_path / "x.png"
    assert main(["view", str(outdir), "--screenshot", str(png), "--size", "200", "200"]) == 0
    assert image(png).shape == (200, 200, 3)
    # with an X or a Wayland session the window opens
    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.setenv(var, ":0" if var == "DISPLAY" else "wayland-0")
        assert main(["view", str(outdir)]) == 0
        monkeypatch.delenv(var)
    assert len(opened) == 2


# --- row 12: existing image --------------------------------------------------------


def test_an_existing_image_needs_force(outdir: Path, tmp_path: Path,
                                       capfd: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "x.png"
    png.write_bytes(b"not yet replaced")
    capfd.readouterr()
    assert main(["view", str(outdir), "--screenshot", str(png)]) == 2
    line = one_error_line(capfd)
    assert str(png) in line and "--force" in line
    assert png.read_bytes() == b"not yet replaced"
    assert main(["view", str(outdir), "--screenshot", str(png), "--size", "120", "100",
                 "--force"]) == 0
    assert image(png).shape == (100, 120, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]  # no temporary left
    # a folder that does not exist: one line, nothing made
    capfd.readouterr()
    missing = tmp_path / "nowhere" / "y.png"
    assert main(["view", str(outdir), "--screenshot", str(missing)]) == 2
    assert "does not exist" in one_error_line(capfd)
    assert not missing.parent.exists()


# --- row 12: legend and background -------------------------------------------------


def relative_luminance(rgb: np.ndarray) -> float:
    c = np.asarray(rgb, float) / 255.0
    c = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(c @ [0.2126, 0.7152, 0.0722])


def contrast(a: np.ndarray, b: np.ndarray) -> float:
    la, lb = sorted((relative_luminance(a), relative_luminance(b)))
    return (lb + 0.05) / (la + 0.05)


def test_the_legend_shows_both_line_colours_in_its_corner(
        outdir: Path, tmp_path: Path) -> None:
    shots = {}
    for name, extra in (("legend", []), ("none", ["--no-legend"])):
        png = tmp_path / f"{name}.png"
        assert main(["view", str(outdir), "--screenshot", str(png), "--size", "400",
                     "300", *extra]) == 0
        shots[name] = image(png)
    h, w = shots["legend"].shape[:2]
    x, y, lw, lh = viewer.legend_box((w, h))
    box = (slice(int((1 - y - lh) * h), int((1 - y) * h)), slice(int(x * w), int((x + lw) * w)))

    def counts(img: np.ndarray) -> tuple[int, int]:
        region = img[box]
        return (int((region > 225).all(axis=2).sum()), int((region < 40).all(axis=2).sum()))

    # the model may reach into the corner: count what the legend adds to it
    (white, black), (white0, black0) = counts(shots["legend"]), counts(shots["none"])
    assert white - white0 > 20 and black - black0 > 20  # "ridges" in white, "ravines" in black


def test_the_background_stands_apart_from_both_line_colours(
        outdir: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    import pyvista as pv

    bg = np.array(pv.Color(viewer.BACKGROUND_COLOR).int_rgb)
    for line in (viewer.RIDGE_COLOR, viewer.RAVINE_COLOR):
        assert contrast(bg, np.array(pv.Color(line).int_rgb)) > 4.0
    # and the surface stands apart from it as well
    assert contrast(bg, np.array(pv.Color(viewer.SURFACE_COLOR).int_rgb)) > 1.8
    png = tmp_path / "default.png"
    assert main(["view", str(outdir), "--screenshot", str(png), "--size", "200", "200"]) == 0
    assert np.abs(image(png)[-1, 0] - bg).max() <= 2
    png = tmp_path / "dark.png"
    assert main(["view", str(outdir), "--screenshot", str(png), "--size", "200", "200",
                 "--background", "#102030"]) == 0
    assert np.abs(image(png)[-1, 0] - [16, 32, 48]).max() <= 2
    capfd.readouterr()
    bad = tmp_path / "bad.png"
    assert main(["view", str(outdir), "--screenshot", str(bad), "--background",
                 "notacolour"]) == 2
    assert "--background" in one_error_line(capfd)
    assert not bad.exists()


# --- row 12: the camera faces the front -------------------------------------------


def turned_about_y(V: np.ndarray, degrees: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.radians(degrees)
    R = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    return V @ R.T, R


def box(ext: tuple[float, float, float], n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A closed box of the given extents, each face an n x n grid, outward winding."""
    V: list[np.ndarray] = []
    F: list[np.ndarray] = []
    u = np.linspace(-0.5, 0.5, n + 1)
    for axis in range(3):
        for sign in (-1.0, 1.0):
            a, b = [i for i in range(3) if i != axis]
            P = np.zeros(((n + 1) ** 2, 3))
            g = np.stack(np.meshgrid(u, u, indexing="ij"), -1).reshape(-1, 2)
            P[:, a], P[:, b], P[:, axis] = g[:, 0], g[:, 1], 0.5 * sign
            k = len(V) * (n + 1) ** 2
            idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1) + k
            q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]],
                         -1).reshape(-1, 4)
            tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
            # (a, b, axis) right-handed: counter-clockwise seen from +axis
            if (np.cross(np.eye(3)[a], np.eye(3)[b]) @ np.eye(3)[axis]) * sign < 0:
                tris = tris[:, ::-1]
            V.append(P * np.array(ext))
            F.append(tris)
    return np.concatenate(V), np.concatenate(F)


@pytest.mark.parametrize("shape", ["thin box", "flat ellipsoid"])
@pytest.mark.parametrize("turn", [0.0, 35.0])
def test_the_front_view_looks_along_the_thin_axis(shape: str, turn: float) -> None:
    if shape == "thin box":
        V, F = box((0.3, 3.0, 2.0))
    else:
        V, F = shapes.icosphere(4)
        V = V * [0.2, 2.0, 1.5]
    V, R = turned_about_y(V, turn)
    thin = R @ [1.0, 0.0, 0.0]
    assert viewer.up_axis(V) == 1
    front = viewer.front_direction(V, F, 1)
    assert abs(front @ thin) > 0.999
    d, up = viewer.camera_direction(V, "front", F=F)
    assert abs(d @ thin) > 0.999 and up @ [0, 1, 0] == 1
    # iso: 45 degrees to the right of the front, 30 above
    d, _ = viewer.camera_direction(V, "iso", F=F)
    assert abs(np.degrees(np.arcsin(d[1])) - 30) < 1e-6
    assert abs(d @ front - np.cos(np.radians(30)) * np.cos(np.radians(45))) < 1e-6


def dome(toward: float) -> tuple[np.ndarray, np.ndarray]:
    """A half ellipsoid bulging toward ``toward`` * x, closed by a flat disc at x = 0."""
    V, F = shapes.icosphere(4)
    x = V[:, 0] * toward
    V = V.copy()
    V[:, 0] = np.where(x > 0, 0.5 * V[:, 0], 0.0)
    return V * [1.0, 2.0, 1.5], F


@pytest.mark.parametrize("toward", [1.0, -1.0])
def test_the_camera_sees_the_side_more_surface_faces(toward: float) -> None:
    V, F = dome(toward)
    front = viewer.front_direction(V, F, viewer.up_axis(V))
    # the dome, not the flat disc behind it
    np.testing.assert_allclose(front, [toward, 0.0, 0.0], atol=1e-6)


def test_a_mirror_symmetric_figure_is_seen_face_on() -> None:
    # a "head": a sphere, wider front to back (x) than across (z), and a nose toward +x
    V, F = shapes.icosphere(4)
    V = V * [1.2, 1.5, 1.0]
    nose = (V[:, 0] > 0.9) & (np.abs(V[:, 1]) < 0.4) & (np.abs(V[:, 2]) < 0.3)
    V[nose, 0] += 0.4
    assert viewer.up_axis(V) == 1
    # across z the figure is a mirror image of itself; the least variance is along z
    front = viewer.front_direction(V, F, 1)
    np.testing.assert_allclose(front, [1.0, 0.0, 0.0], atol=1e-6)


def test_the_screenshot_shows_the_thin_box_face_on(tmp_path: Path) -> None:
    V, F = box((0.3, 3.0, 2.0))
    empty = viewer.SideData(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64),
                            np.zeros((0, 2), dtype=np.int64), np.zeros(0),
                            np.full(len(V), np.nan), float("nan"))
    normals = np.zeros_like(V)
    data = viewer.ViewData(V, F, normals, empty, empty, 1.0, 3.0, False)
    png = tmp_path / "box.png"
    viewer.screenshot(data, png, size=(300, 300), camera="front", legend=False)
    img = image(png)
    filled = np.abs(img - img[-1, 0]).sum(axis=2) > 10
    cols = np.flatnonzero(filled.any(axis=0))
    # the 2 x 3 face: two thirds as wide as tall (edge on, the box would be a tenth)
    assert 0.55 < np.ptp(cols) / np.ptp(np.flatnonzero(filled.any(axis=1))) < 0.75


# --- row 12: a grid of views -------------------------------------------------------


@pytest.mark.parametrize(("n", "shape"), [(1, (1, 1)), (2, (1, 2)), (3, (2, 2)),
                                          (4, (2, 2)), (6, (2, 3))])
def test_grid_shape(n: int, shape: tuple[int, int]) -> None:
    assert viewer.grid_shape(n) == shape


def test_views_put_a_grid_of_turning_views_in_one_image(
        outdir: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "grid.png"
    assert main(["view", str(outdir), "--screenshot", str(png), "--size", "160", "120",
                 "--views", "4", "--no-legend"]) == 0
    img = image(png)
    assert img.shape == (240, 320, 3)
    bg = img[-1, 0]
    cells = [img[r * 120:(r + 1) * 120, c * 160:(c + 1) * 160] for r in (0, 1)
             for c in (0, 1)]
    masks = [np.abs(cell - bg).sum(axis=2) > 10 for cell in cells]
    for m in masks:  # the model in every cell
        assert 0.1 < m.mean() < 0.9
    # four different views, not one copied: the silhouettes differ
    assert all((masks[i] != masks[j]).mean() > 0.01 for i in range(4) for j in range(i))
    capfd.readouterr()
    assert main(["view", str(outdir), "--screenshot", str(tmp_path / "z.png"),
                 "--views", "0"]) == 2
    assert "--views" in one_error_line(capfd)
    assert not (tmp_path / "z.png").exists()


@pytest.mark.parametrize(("name", "front"), [
    # looked up in renders from the four sides: the face is toward -z (Y-up), -y (Z-up)
    ("max-planck_5k.obj", (0.0, 0.0, -1.0)),
    ("mannequin_11k.off", (0.0, -1.0, 0.0)),
])
def test_real_heads_are_seen_face_on(data_dir: Path, name: str,
                                     front: tuple[float, float, float]) -> None:
    from voroskel.mesh import read_mesh_arrays

    V, F = read_mesh_arrays(data_dir / name)
    V = np.asarray(V, dtype=np.float64)
    d = viewer.front_direction(V, np.asarray(F), viewer.up_axis(V))
    assert d @ front > 0.99
