"""``voroskel plot``: the histograms of a result folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import voroskel
from voroskel.cli import main, plots
from voroskel.datasets import shapes


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plot")
    voroskel.write_outputs(voroskel.extract(shapes.demo_shape(3), voroskel.Params(
        method="paper")), out)
    return out


def test_plot_writes_both_histograms(outdir: Path, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(outdir), "--dest", str(tmp_path)]) == 0
    assert capsys.readouterr().out.count("wrote ") == 2
    for name in plots.PLOT_FILES:
        img = np.asarray(Image.open(tmp_path / name).convert("L"))
        assert img.shape[0] > 300 and img.shape[1] > 800
        assert (img < 128).mean() > 0.01  # something is drawn
    # the threshold lines are drawn in red: the cos phi figure has red pixels
    rgb = np.asarray(Image.open(tmp_path / plots.PLOT_FILES[0]).convert("RGB")).astype(int)
    red = (rgb[..., 0] > 150) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)
    assert red.sum() > 200


def test_plot_refuses_a_folder_without_a_result(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a complete folder written by voroskel extract" in err[0]
