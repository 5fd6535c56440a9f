"""The point-cloud parameters are the section ``Params.cloud``: on the command line
(``--cloud-*``), in ``summary.json`` and back through ``--params``, validated like the
others."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from voroskel.cli import main
from voroskel.cli.app import build_parser
from voroskel.datasets.point_shapes import box_points
from voroskel.errors import InputError
from voroskel.params import (
    FLAT,
    LEAVES,
    CloudParams,
    CoconeParams,
    Params,
    PointCreaseParams,
    PointCurveParams,
    PointParams,
)

#: The cloud's leaves: 7 of its own, 6 poles/orientation, 4 Cocone, 25 crease labels,
#: 8 polylines.
N_CLOUD = 50


@pytest.fixture(scope="module")
def box(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cloud") / "box.npy"
    np.save(path, box_points(3000, seed=0).points)
    return path


def _run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    capsys.readouterr()
    rc = main(["extract", *map(str, argv), "-q"])
    return rc, capsys.readouterr().err


def test_the_cloud_section_has_flat_names_and_the_old_import_paths() -> None:
    from voroskel import cloud
    from voroskel.points import cocone, creases, curves, poles

    p = Params().replace(cloud_creases_half_width=0.4)
    assert p.cloud.creases.half_width == 0.4
    assert p.robust.creases.pca_radius == 3.0  # the mesh method's section is untouched
    assert FLAT["cloud_creases_pca_radius"] == ("cloud", "creases", "pca_radius")
    assert FLAT["cloud_labels"] == ("cloud", "labels")
    names = [n for n in FLAT if FLAT[n][0] == "cloud"]
    assert len(names) == N_CLOUD and all(n.startswith("cloud_") for n in names)
    for name in names:
        meta = LEAVES[name].metadata
        assert len(meta["help"]) > 15 and len(meta["why"]) > 15, name
    assert (cloud.CloudParams, poles.PointParams, cocone.CoconeParams,
            creases.PointCreaseParams, curves.PointCurveParams) == (
        CloudParams, PointParams, CoconeParams, PointCreaseParams, PointCurveParams)
    # the defaults that were numpy expressions or other modules' constants
    assert CoconeParams().theta == pytest.approx(np.pi / 8, abs=0)
    assert CoconeParams().sharp_gap == pytest.approx(1.5 * np.pi, abs=0)
    from voroskel.points.read import MERGE_TOLERANCE

    assert PointParams().merge_tolerance == MERGE_TOLERANCE
    assert PointParams().degenerate_tolerance == Params().degenerate_tolerance
    assert PointParams().max_checks == Params().empty_ball_rounds
    # a section made on its own is checked too, named by its flat name
    with pytest.raises(InputError, match="cloud_creases_half_width must be > 0"):
        PointCreaseParams(half_width=0.0)
    with pytest.raises(InputError, match="cloud_labels must be one of"):
        CloudParams(labels="mesh")
    assert CloudParams.from_dict({"creases": {"half_width": 0.3}}).creases.half_width == 0.3


def test_every_cloud_option_is_on_the_extract_command_line() -> None:
    parser = build_parser()
    ex = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in ex.choices["extract"]._actions}
    for name in FLAT:
        if name.startswith("cloud_"):
            assert LEAVES[name].metadata["help"].replace("%", "%%") in helps[name], name
    args = parser.parse_args(["extract", "x.npy", "-o", "o", "--cloud-creases-half-width",
                              "0.3", "--cloud-labels", "surface", "--cloud-curves-spur-rounds",
                              "1"])
    p = Params.from_namespace(args)
    assert (p.cloud.creases.half_width, p.cloud.labels, p.cloud.curves.spur_rounds) == \
        (0.3, "surface", 1)


def test_a_cloud_option_changes_the_run_is_recorded_and_repeats(
        capsys: pytest.CaptureFixture[str], box: Path, tmp_path: Path) -> None:
    default, narrow, again = tmp_path / "default", tmp_path / "narrow", tmp_path / "again"
    assert _run(capsys, box, "-o", default)[0] == 0
    rc, err = _run(capsys, box, "-o", narrow, "--cloud-creases-half-width", "0.2")
    assert rc == 0, err
    d = json.loads((default / "summary.json").read_text())
    s = json.loads((narrow / "summary.json").read_text())
    assert d["params"]["cloud"]["creases"]["half_width"] == 0.5
    assert s["params"]["cloud"]["creases"]["half_width"] == 0.2
    # the 0.4.0 key stays, the same dict
    assert s["cloud_params"] == s["params"]["cloud"]
    # a narrower band labels fewer points sharp (measured on this box: 253 -> 128)
    assert s["counts"]["ridge_points"] < 0.8 * d["counts"]["ridge_points"]
    assert (narrow / "points.ply").read_bytes() != (default / "points.ply").read_bytes()
    # the summary repeats the run, byte for byte
    rc, err = _run(capsys, box, "-o", again, "--params", narrow / "summary.json")
    assert rc == 0, err
    for name in ("points.ply", "ridges.obj", "ravines.obj"):
        assert (again / name).read_bytes() == (narrow / name).read_bytes(), name
    assert json.loads((again / "summary.json").read_text())["params"] == s["params"]


def test_reconstruct_is_the_cloud_section_and_old_summaries_still_repeat(
        capsys: pytest.CaptureFixture[str], box: Path, tmp_path: Path) -> None:
    first = tmp_path / "first"
    assert _run(capsys, box, "-o", first, "--reconstruct")[0] == 0
    s = json.loads((first / "summary.json").read_text())
    assert s["params"]["cloud"]["reconstruct"] is True and (first / "surface.ply").is_file()
    # a summary of voroskel 0.4.0 held the cloud's parameters beside params only
    old = {**s, "params": {k: v for k, v in s["params"].items() if k != "cloud"}}
    path = tmp_path / "old_summary.json"
    path.write_text(json.dumps(old))
    assert Params.from_file(path).cloud.reconstruct is True
    assert Params.from_file(path) == Params.from_dict(s["params"])


@pytest.mark.parametrize(("argv", "says"), [
    (["--cloud-creases-half-width", "-1"], "cloud_creases_half_width must be > 0, got -1"),
    (["--cloud-creases-noise-quantile", "100"], "cloud_creases_noise_quantile must be < 100"),
    (["--cloud-creases-band-strength", "0.5"], "cloud_creases_seed_strength (0.08) must be "
     ">= cloud_creases_band_strength (0.5)"),
    (["--cloud-min-triangles", "0"], "cloud_min_triangles must be >= 1"),
])
def test_an_invalid_cloud_value_fails_in_one_line(
        capsys: pytest.CaptureFixture[str], box: Path, tmp_path: Path, argv: list[str],
        says: str) -> None:
    rc, err = _run(capsys, box, "-o", tmp_path / "out", *argv)
    assert rc == 2
    assert err.count("\n") == 1 and says in err, err
    assert not (tmp_path / "out").exists()  # refused before any stage ran


def test_an_invalid_cloud_value_in_a_parameter_file_fails_in_one_line(
        capsys: pytest.CaptureFixture[str], box: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"cloud": {"curves": {"link_radius": 0}}}))
    rc, err = _run(capsys, box, "-o", tmp_path / "out", "--params", bad)
    assert rc == 2 and err.count("\n") == 1
    assert "bad.json: cloud_curves_link_radius must be > 0, got 0" in err, err
    bad.write_text(json.dumps({"cloud": {"creases": {"widht": 1}}}))
    rc, err = _run(capsys, box, "-o", tmp_path / "out", "--params", bad)
    assert rc == 2 and "not a parameter: cloud.creases.widht" in err, err


def test_a_mesh_run_records_the_cloud_section_and_ignores_it(tmp_path: Path) -> None:
    from voroskel.cli.batch import FINISHED, result_state
    from voroskel.datasets import shapes
    from voroskel.mesh.write import write_ply

    V, F = shapes.icosphere(2)
    mesh = tmp_path / "ball.ply"
    write_ply(mesh, V, F)
    out = tmp_path / "ball"
    assert main(["extract", str(mesh), "-o", str(out), "-q", "--subdivide", "0"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["params"]["cloud"] == dataclasses.asdict(CloudParams())
    # the cloud's parameters do not touch a mesh's outputs: a rerun with other ones
    # finds the mesh's result finished
    other = Params().replace(subdivide=0, cloud_creases_half_width=0.3)
    assert result_state(out, mesh, other)[0] == FINISHED
    assert result_state(out, mesh, other.replace(smooth_step=0.25))[0] != FINISHED
