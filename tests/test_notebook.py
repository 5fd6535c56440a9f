"""The pipeline walkthrough notebook runs top to bottom and shows its figures."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "notebooks" / "pipeline_walkthrough.ipynb"


def test_notebook_is_committed_without_outputs() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 10
    assert all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.slow
def test_notebook_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                       request: pytest.FixtureRequest) -> None:
    work = tmp_path / NOTEBOOK.name
    shutil.copy(NOTEBOOK, work)
    # the kernel is a child process: it gets the data folder and this checkout
    data = request.config.getoption("--data") or os.environ.get("VOROSKEL_DATA")
    if data:
        monkeypatch.setenv("VOROSKEL_DATA", str(Path(data).resolve()))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(work, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError on the first failing cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4, f"{len(images)} images"
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "ridges:" in text and "ravines:" in text
    # the stage-by-stage run (the notebook asserts it equals extract's) prints the
    # features that an independent run of the whole method finds
    import voroskel
    from voroskel.datasets.shapes import demo_shape

    mannequin = Path(data) / "mannequin_hoppe_open.off" if data else None
    if mannequin is not None and mannequin.is_file():
        assert "689 -> 10,883 vertices" in text  # the paper's numbers (Fig. 10)
        s = voroskel.extract(mannequin, voroskel.Params.preset("paper")).summary()["features"]
    else:
        assert "using the built-in demo shape" in text
        s = voroskel.extract(demo_shape(level=3), voroskel.Params.preset("paper")).summary()[
            "features"]
    assert (f"ridges: {s['ridge_edges']:,} edges in {s['ridge_polylines']} polylines; "
            f"ravines: {s['ravine_edges']:,} edges in {s['ravine_polylines']} polylines") in text
    assert s["ridge_edges"] > 0 and s["ravine_edges"] > 0
