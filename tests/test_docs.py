"""The documentation site builds offline with warnings as errors, and has its pages."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
FIGURES = ROOT / "paper_figures" / "images"


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    html = out / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-b", "html",
         "-d", str(out / "doctrees"), str(DOCS), str(html)],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"sphinx failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    assert "WARNING" not in proc.stderr, proc.stderr
    return html


def _modules() -> list[str]:
    names = ["voroskel"]
    for p in sorted((ROOT / "voroskel").rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(part.startswith("_") for part in parts[1:]):
            continue
        names.append(".".join(parts))
    return sorted(set(names))


def test_index_and_pages_exist(site: Path) -> None:
    for page in ("index", "api", "reproduce", "comparison", "cli", "usage", "walkthrough",
                 "py-modindex"):
        assert (site / f"{page}.html").is_file(), page
    index = (site / "index.html").read_text(encoding="utf-8")
    for page in ("api.html", "reproduce.html", "comparison.html", "cli.html", "usage.html",
                 "walkthrough.html"):
        assert page in index, f"index does not link {page}"


def test_api_documents_every_public_module(site: Path) -> None:
    api = (site / "api.html").read_text(encoding="utf-8")
    modules = _modules()
    assert {"voroskel.pipeline", "voroskel.skeleton.poles",
            "voroskel.baselines.dihedral"} <= set(modules)
    for name in modules:
        page = site / "api" / f"{name}.html"
        assert page.is_file(), f"no API page for {name}"
        assert f'id="module-{name}"' in page.read_text(encoding="utf-8"), name
        assert f"api/{name}.html" in api, f"API index does not link {name}"
    # members come from the docstrings, numpy sections rendered by napoleon
    pipeline = (site / "api" / "voroskel.pipeline.html").read_text(encoding="utf-8")
    assert 'id="voroskel.pipeline.extract"' in pipeline
    assert "Parameters" in pipeline
    poles = (site / "api" / "voroskel.skeleton.poles.html").read_text(encoding="utf-8")
    assert 'id="voroskel.skeleton.poles.voronoi_poles"' in poles
    assert 'id="voroskel.skeleton.poles.classify_poles"' in poles


def test_params_page_shows_every_option_help(site: Path) -> None:
    import dataclasses
    import html as html_lib

    from voroskel.params import Params

    page = html_lib.unescape((site / "api" / "voroskel.params.html").read_text(encoding="utf-8"))
    text = re.sub(r"<[^>]+>", "", page)
    text = re.sub(r"\s+", " ", text)
    for f in dataclasses.fields(Params):
        assert re.sub(r"\s+", " ", f.metadata["help"]) in text, f.name


def test_reproduce_page_has_every_figure_and_its_numbers(site: Path) -> None:
    html = (site / "reproduce.html").read_text(encoding="utf-8")
    images = sorted(p.name for p in FIGURES.glob("*.png"))
    assert len(images) >= 15
    shown = set(re.findall(r'<img[^>]*src="_images/([^"]+)"', html))
    for name in images:
        assert name in shown, f"{name} not embedded"
        assert (site / "_images" / name).is_file(), f"{name} not copied"
    # the numbers are those of the committed JSON records
    fig01 = json.loads((FIGURES / "fig01.json").read_text(encoding="utf-8"))
    assert fig01["numbers"]["vertices after Loop subdivision"] == 10883
    assert "10,883" in html
    fig12 = json.loads((FIGURES / "fig12.json").read_text(encoding="utf-8"))
    assert f"{fig12['numbers']['strong edges']:,}" in html
    for rec in (fig01, fig12):
        assert rec["title"].split(",")[0] in html


def test_comparison_page_has_the_report_and_its_plots(site: Path) -> None:
    html = (site / "comparison.html").read_text(encoding="utf-8")
    source = (ROOT / "analysis" / "results" / "comparison.md").read_text(encoding="utf-8")
    for heading in re.findall(r"^## (.+)$", source, flags=re.M):
        assert heading.split(":")[0].split("(")[0].strip() in html, heading
    assert re.search(r'<img[^>]*src="_images/f1_matched_vs_sigma\.png"', html)
    assert (site / "_images" / "f1_matched_vs_sigma.png").is_file()
    assert "f1_vs_sigma.png" in html


def _text(site: Path, page: str) -> str:
    import html as html_lib

    raw = html_lib.unescape((site / f"{page}.html").read_text(encoding="utf-8"))
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", raw))


def test_cli_page_has_every_command_and_option(site: Path) -> None:
    import argparse

    from voroskel.cli import build_parser

    text = _text(site, "cli")
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) >= {"extract", "demo", "batch", "view", "plot"}
    for name, p in sub.choices.items():
        assert f"voroskel {name}" in text, name
        for action in p._actions:
            for opt in action.option_strings:
                assert opt in text, (name, opt)


def test_usage_page_has_the_outputs_and_input_tables(site: Path) -> None:
    text = _text(site, "usage")
    for words in ("surface.ply", "ridges.ply", "What each reader keeps", "_ply_raw",
                  "NaN or infinite coordinates", "refused", "voroskel batch", "voroskel view"):
        assert words in text, words


def test_walkthrough_is_rendered_with_its_outputs(site: Path) -> None:
    pytest.importorskip("nbclient")
    html = (site / "walkthrough.html").read_text(encoding="utf-8")
    images = re.findall(r'<img[^>]*src="_images/(cell\d+\.png)"', html)
    assert len(images) >= 4
    text = _text(site, "walkthrough")
    assert "ridges:" in text and "ravines:" in text  # the printed results are there


def test_walkthrough_page_names_the_mesh_it_ran_on(site: Path) -> None:
    pytest.importorskip("nbclient")
    import os

    text = _text(site, "walkthrough")
    assert "walkthrough-shape:" not in text  # the probe cell is not on the page
    if os.environ.get("VOROSKEL_DATA"):
        assert "stage by stage, on mannequin_hoppe_open.off" in text
        assert "It ran on mannequin_hoppe_open.off, read from the data folder" in text
    else:
        assert "stage by stage, on demo_shape" in text and "was not set" in text


def _tiny_notebook(folder: Path, load: str) -> Path:
    """A two-cell notebook whose loading cell sets ``name``, ``path``, ``V0``, ``F0``."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("# Its own title, on the mannequin head\n\nText."),
                nbformat.v4.new_code_cell(load)]
    path = folder / "tiny.ipynb"
    nbformat.write(nb, path)
    return path


def test_walkthrough_page_says_which_shape_it_loaded(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("nbclient")
    sys.path.insert(0, str(DOCS))
    try:
        import build_pages
    finally:
        sys.path.remove(str(DOCS))
    from voroskel.datasets.shapes import demo_shape

    # a file from the data folder: the page names that file, whatever its name
    V, F = demo_shape(1)
    mesh = tmp_path / "little_blob.off"
    mesh.write_text(f"OFF\n{len(V)} {len(F)} 0\n"
                    + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in V.tolist())
                    + "".join(f"3 {a} {b} {c}\n" for a, b, c in F.tolist()))
    monkeypatch.setenv("VOROSKEL_DATA", str(tmp_path))
    nb = _tiny_notebook(tmp_path, (
        "import os\nfrom pathlib import Path\nfrom voroskel import mesh as vio\n"
        "path = Path(os.environ['VOROSKEL_DATA']) / 'little_blob.off'\n"
        "V0, F0 = vio.read_mesh_arrays(path)\nname = path.name\nprint(name)"))
    page = build_pages.walkthrough_page(nb)
    assert page.startswith("# Walkthrough: the pipeline stage by stage, on `little_blob.off`\n")
    assert (f"It ran on `little_blob.off`, read from the data folder `$VOROSKEL_DATA` "
            f"({len(V):,} vertices, {len(F):,} triangles).") in page
    assert "Its own title" not in page and "Text." in page  # the page's title replaces it
    assert build_pages.SHAPE_MARK not in page
    # no data folder: the built-in shape, and the page says so and why
    monkeypatch.delenv("VOROSKEL_DATA")
    nb = _tiny_notebook(tmp_path, (
        "from voroskel.datasets import shapes\npath = None\n"
        "V0, F0 = shapes.demo_shape(level=1)\nname = 'demo_shape'"))
    page = build_pages.walkthrough_page(nb)
    assert page.startswith("# Walkthrough: the pipeline stage by stage, on `demo_shape`\n")
    assert "a built-in shape" in page and "`$VOROSKEL_DATA` was not set" in page
