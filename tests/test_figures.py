"""The figure machinery (paper_figures/) on a small built-in shape, so it cannot rot.

Every figure script runs on the three-lobed blob (and a small ellipsoid) in a
temporary folder; no data folder is needed. The full regeneration on the real
meshes is ``python -m paper_figures --data DIR`` and is not part of the test run.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

import voroskel
from paper_figures import FIGURES, SKIPPED
from paper_figures.__main__ import main, run, select
from paper_figures.common import Context
from paper_figures.gallery import fmt
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop

LEVEL = 3  # icosphere level of the blob: 642 vertices, a fraction of a second per run


def quiet(_: str) -> None:
    """Progress sink for the tests."""


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, dict[str, Any]]]:
    """All figures made once on the blob, with the gallery."""
    out = tmp_path_factory.mktemp("figures")
    ctx = Context.from_shapes(out, level=LEVEL, progress=quiet)
    records = run(ctx, FIGURES, out / "README.md")
    return out, {r["id"]: r for r in records}


def blob_run(**params: Any) -> voroskel.Result:
    """An independent pipeline run on the same blob (not through the figures' cache)."""
    # the figures' recipe and backend (on this symmetric blob backends may pick other,
    # equally valid tetrahedra)
    from paper_figures.common import BACKEND

    return voroskel.extract(shapes.demo_shape(LEVEL), voroskel.Params.preset(
        "paper", min_vertices=0, backend=BACKEND, **params))


def edge_chains_by_union_find(edges: np.ndarray) -> int:
    """Connected chains of edges (sharing vertices), counted without scipy."""
    parent: dict[int, int] = {}

    def find(x: int) -> int:
        parent.setdefault(x, x)
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in edges.tolist():
        parent[find(a)] = find(b)
    return len({find(a) for a, _ in edges.tolist()})


def test_every_figure_writes_a_sane_png_and_json(made: tuple[Path, dict]) -> None:
    out, recs = made
    assert len(recs) == len(FIGURES)
    for rid, rec in recs.items():
        png = out / rec["image"]
        assert png.is_file(), rid
        size = png.stat().st_size
        assert 5_000 < size < 400_000, (rid, size)
        img = np.asarray(Image.open(png).convert("RGB"))
        assert min(img.shape[:2]) >= 200, rid
        colours = np.unique(img.reshape(-1, 3), axis=0)
        assert len(colours) >= 16, (rid, len(colours))  # not blank, not a flat fill
        ink = (img.astype(int).sum(axis=2) < 740).mean()
        assert 0.02 < ink < 0.95, (rid, ink)
        saved = json.loads((out / f"{rid}.json").read_text(encoding="utf-8"))
        assert saved["caption"] and saved["numbers"] and saved["number"] == rec["number"]
        assert saved["image"] == rec["image"]


def test_histogram_threshold_is_the_percentile(made: tuple[Path, dict]) -> None:
    out, _ = made
    nums = json.loads((out / "fig12.json").read_text(encoding="utf-8"))["numbers"]
    r = blob_run(smooth_iterations=0, distance_filter=False)
    cos = r.inner.array(prop.E_COS_PHI)
    cos = cos[np.isfinite(cos)]
    n = len(cos)
    assert nums["interior edges with cos phi"] == n
    for key, p in (("T3% (T_strong)", 0.03), ("T5% (T_weak)", 0.05)):
        t = nums[key]
        eps = 1e-5 * max(1.0, abs(t))  # the JSON keeps 6 significant digits
        # a percentile splits the sorted values at p (ties, e.g. from the blob's
        # threefold symmetry, may sit on either side of it)
        assert (cos < t - eps).mean() <= p + 1.0 / n, key
        assert (cos <= t + eps).mean() >= p - 1.0 / n, key
    t3 = nums["T3% (T_strong)"]
    eps = 1e-5 * max(1.0, abs(t3))
    assert (cos < t3 - eps).sum() <= nums["strong edges"] <= (cos < t3 + eps).sum()
    assert nums["median cos phi"] == pytest.approx(np.median(cos), rel=1e-5, abs=1e-6)


def test_hysteresis_numbers_match_an_independent_recount(made: tuple[Path, dict]) -> None:
    out, _ = made
    nums = json.loads((out / "fig14.json").read_text(encoding="utf-8"))["numbers"]
    r = blob_run(smooth_iterations=0, distance_filter=False)
    ev = r.surface.ev_indices()
    cos = r.inner.array(prop.E_COS_PHI)
    finite = np.isfinite(cos)
    t_s, t_w = np.percentile(cos[finite], [3, 5])
    strong = finite & (np.nan_to_num(cos, nan=2.0) < t_s)
    weak = finite & (np.nan_to_num(cos, nan=2.0) < t_w)
    assert nums["strong edges"] == int(strong.sum())
    assert nums["weak edges (incl. strong)"] == int(weak.sum())
    # hysteresis by hand: weak chains (union-find) that hold a strong edge
    e = ev[weak]
    parent = np.arange(len(r.surface.points()))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in e.tolist():
        parent[find(a)] = find(b)
    seeded = {find(a) for a, _ in ev[strong].tolist()}
    kept = sum(find(a) in seeded for a, _ in e.tolist())
    assert nums["kept by hysteresis"] == kept
    assert nums["chains: strong only"] == edge_chains_by_union_find(ev[strong])
    assert nums["chains: after hysteresis"] == edge_chains_by_union_find(
        ev[r.inner.array(prop.E_HYSTERESIS)])


def test_ridge_counts_match_the_pipeline(made: tuple[Path, dict]) -> None:
    out, _ = made
    nums = json.loads((out / "fig18.json").read_text(encoding="utf-8"))["numbers"]
    for key, params in (("left", {"smooth_iterations": 0, "distance_filter": False}),
                        ("middle", {"distance_filter": False}), ("right", {})):
        r = blob_run(**params)
        assert nums[f"{key}: ridge edges"] == int(r.array(prop.E_RIDGE).sum())
        assert nums[f"{key}: ravine edges"] == int(r.array(prop.E_RAVINE).sum())
    r = blob_run()
    assert nums["right: inner T_dist (40 %)"] == pytest.approx(r.inner.thresholds["T_dist"],
                                                               rel=1e-5)


def test_gallery_shows_every_figure_and_the_skipped_one(made: tuple[Path, dict]) -> None:
    out, recs = made
    page = (out / "README.md").read_text(encoding="utf-8")
    for rec in recs.values():
        assert f"## Fig. {rec['number']}: {rec['title']}" in page
        assert rec["caption"] in page
    for n in SKIPPED:
        assert f"## Fig. {n}: skipped" in page and "Crust" in page
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page)
    assert len(links) == len(recs)
    for link in links:
        assert (out / link).is_file(), link
    numbers = [int(m) for m in re.findall(r"^## Fig\. (\d+):", page, flags=re.M)]
    assert numbers == sorted(numbers)
    assert "T3% (T_strong)" in page and "kept by hysteresis" in page


def test_rerun_gives_identical_numbers_and_images(made: tuple[Path, dict],
                                                  tmp_path: Path) -> None:
    out, _ = made
    ctx = Context.from_shapes(tmp_path, level=LEVEL, progress=quiet)
    run(ctx, ["fig12_histogram", "fig14_hysteresis"], None)
    for rid in ("fig12", "fig14"):
        assert (tmp_path / f"{rid}.json").read_bytes() == (out / f"{rid}.json").read_bytes()
    for name in ("fig12_histogram.png", "fig14_hysteresis.png"):
        a = np.asarray(Image.open(out / name).convert("RGB"), dtype=np.int16)
        b = np.asarray(Image.open(tmp_path / name).convert("RGB"), dtype=np.int16)
        assert a.shape == b.shape
        assert np.abs(a - b).mean() < 0.5, name  # fixed camera, fixed seeds


def test_command_line_selection_and_missing_data(tmp_path: Path) -> None:
    assert select(["fig12", "fig04_voronoi_2d"]) == ["fig04_voronoi_2d", "fig12_histogram"]
    assert select(None) == list(FIGURES)
    with pytest.raises(SystemExit):
        select(["fig07"])
    assert main(["--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2


def test_number_formatting() -> None:
    assert fmt(10883) == "10,883"
    assert fmt(-0.96544971) == "-0.9654"
    assert fmt(24.243975) == "24.24"
    assert fmt(0.0096684) == "0.009668"
    assert fmt(12345.6) == "12,346"
    assert fmt(None) == "-" and fmt(True) == "yes"


# --- the committed outputs are what the command writes ------------------------------------

COMMITTED = Path(__file__).resolve().parents[1] / "paper_figures" / "images"


def test_committed_record_of_a_generated_figure_is_what_the_writer_writes(
        tmp_path: Path) -> None:
    # Fig. 5 is made from a generated ellipsoid, the same one the data run uses: the
    # writer's JSON must be the committed file byte for byte (a parameter added to
    # Params without regenerating the figures fails here)
    from paper_figures.common import _ellipsoid_source

    ctx = Context(out=tmp_path, sources={"ellipsoid": _ellipsoid_source(3)}, progress=quiet)
    run(ctx, ["fig05_ellipsoid_poles"], None)
    assert (tmp_path / "fig05.json").read_text(encoding="utf-8") == \
        (COMMITTED / "fig05.json").read_text(encoding="utf-8")


def test_committed_record_of_a_data_figure_is_what_the_writer_writes(
        data_dir: Path, tmp_path: Path) -> None:
    # Fig. 12 on the real mannequin, as `python -m paper_figures --data DIR` makes it
    ctx = Context.from_data(data_dir, tmp_path, progress=quiet)
    run(ctx, ["fig12_histogram"], None)
    assert (tmp_path / "fig12.json").read_text(encoding="utf-8") == \
        (COMMITTED / "fig12.json").read_text(encoding="utf-8")


def test_committed_gallery_is_the_page_of_the_committed_records() -> None:
    from paper_figures.gallery import gallery_text, load_records

    page = (COMMITTED.parent / "README.md").read_text(encoding="utf-8")
    assert gallery_text(load_records(COMMITTED), "images") == page


def test_paper_figures_record_no_robust_parameters(made: tuple[Path, dict]) -> None:
    # the paper's method never reads Params.robust: its 84 numbers are not the figures'
    _, recs = made
    runs = []
    for rec in recs.values():
        params = rec["params"]
        nested = [v for v in params.values() if isinstance(v, dict)]
        runs += [(rec["id"], p) for p in [params, *nested] if "subdivide" in p]
    assert len(runs) >= 16  # every figure of a pipeline run (fig04 is 2D: none)
    for fig, p in runs:
        assert p["method"] == "paper" and "robust" not in p, fig
