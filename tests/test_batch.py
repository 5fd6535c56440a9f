"""``voroskel batch``: a folder of meshes in worker processes or on a Dask cluster."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import igl
import numpy as np
import pytest

import voroskel
from voroskel.cli import batch, main
from voroskel.datasets.shapes import demo_shape, icosphere, torus
from voroskel.mesh import properties as prop
from voroskel.output import read_outputs

MESHES = {"torus.off": "ok", "sphere.obj": "ok", "sub/blob.obj": "ok",
          "garbage.ply": "failed", "sub/deeper/flat.off": "failed"}
PARAMS = voroskel.Params(subdivide=0)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three good meshes (one in a subfolder), a garbage file, a coplanar mesh, a non-mesh."""
    d = tmp_path_factory.mktemp("meshes")
    (d / "sub" / "deeper").mkdir(parents=True)
    igl.write_triangle_mesh(str(d / "torus.off"), *torus(n_major=40, n_minor=16))
    igl.write_triangle_mesh(str(d / "sphere.obj"), *icosphere(3))
    igl.write_triangle_mesh(str(d / "sub" / "blob.obj"), *demo_shape(3))
    (d / "garbage.ply").write_text("this is not a mesh\n")
    g = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0)), -1).reshape(-1, 2)
    quads = (np.arange(4)[:, None] * 5 + np.arange(4)).ravel()
    F = np.concatenate([np.c_[quads, quads + 1, quads + 6], np.c_[quads, quads + 6, quads + 5]])
    igl.write_triangle_mesh(str(d / "sub" / "deeper" / "flat.off"), np.c_[g, np.zeros(25)], F)
    (d / "notes.txt").write_text("not a mesh suffix: skipped\n")
    (d / ".hidden.off").write_text("hidden: skipped\n")
    return d


@pytest.fixture(scope="module")
def direct(folder: Path) -> dict[str, Any]:
    """Ridge and ravine counts of a direct ``voroskel.extract`` of each good file."""
    out = {}
    for name, status in MESHES.items():
        if status == "ok":
            f = voroskel.extract(folder / name, PARAMS).summary()["features"]
            out[name] = (f["ridge_edges"], f["ravine_edges"])
    assert sum(r for r, _ in out.values()) > 0  # the comparison means something
    return out


def _check_batch(folder: Path, out: Path, rc: int, direct: dict[str, Any]) -> None:
    assert rc == 1  # because of the two bad files
    rows = batch.read_summary(out / batch.SUMMARY_NAME)
    assert [r["file"] for r in rows] == sorted(MESHES)
    assert list(rows[0]) == list(batch.COLUMNS)
    by = {r["file"]: r for r in rows}
    for name, status in MESHES.items():
        r = by[name]
        assert r["status"] == status
        sub = out / Path(name).with_suffix("")
        if status == "failed":
            assert r["error"] and "\n" not in r["error"]
            assert r["vertices"] == ""
            assert not sub.exists()
            continue
        assert r["error"] == ""
        assert float(r["seconds"]) >= 0
        assert int(r["subdivision_rounds"]) == 0
        res = read_outputs(sub)
        assert int(r["vertices"]) == len(res["surface"]["V"])
        want = direct[name]
        assert (int(r["ridge_edges"]), int(r["ravine_edges"])) == want
        assert (res["surface"][prop.E_RIDGE].sum(), res["surface"][prop.E_RAVINE].sum()) == want
    assert "cannot be read" in by["garbage.ply"]["error"]
    assert "coplanar" in by["sub/deeper/flat.off"]["error"]


def test_batch_in_processes(folder: Path, direct: dict[str, Any], tmp_path: Path,
                            capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    rc = main(["batch", str(folder), "-o", str(out), "--jobs", "2", "--subdivide", "0"])
    _check_batch(folder, out, rc, direct)
    cap = capfd.readouterr()
    assert "5 meshes: 3 ok, 2 failed" in cap.out  # the bar itself shows on a terminal only
    assert "garbage.ply" in cap.err and "flat.off" in cap.err


def test_batch_on_dask(folder: Path, direct: dict[str, Any], tmp_path: Path,
                       monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("distributed")
    # the workers import voroskel from this checkout even when it is not installed
    root = str(Path(voroskel.__file__).resolve().parents[1])
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        p for p in (root, os.environ.get("PYTHONPATH")) if p))
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rc = main(["batch", str(folder), "-o", str(out), "--scheduler",
                   cluster.scheduler_address, "--subdivide", "0", "-q"])
    _check_batch(folder, out, rc, direct)


def test_api_progress_and_rerun(folder: Path, tmp_path: Path) -> None:
    seen: list[tuple[int, int, int]] = []
    rows = batch.run_batch(folder, tmp_path, PARAMS, jobs=1,
                           progress=lambda d, t, f, s, row: seen.append((d, t, f)))
    assert [d for d, _, _ in seen] == [1, 2, 3, 4, 5]
    assert {t for _, t, _ in seen} == {5}
    assert seen[-1][2] == 2
    assert [r["status"] for r in rows] == [MESHES[r["file"]] for r in rows]
    # a second run keeps the finished meshes (their counts from their summaries) and
    # tries the failed ones again; progress counts only what it computes
    seen.clear()
    again = batch.run_batch(folder, tmp_path, PARAMS, jobs=1,
                            progress=lambda d, t, f, s, row: seen.append((d, t, f)))
    assert [r["status"] for r in again] == [
        "skipped" if MESHES[r["file"]] == "ok" else "failed" for r in again]
    assert {t for _, t, _ in seen} == {2}
    counts = ("vertices", "ridge_edges", "ravine_edges", "seconds")
    assert [[r[k] for k in counts] for r in rows if r["status"] == "ok"] == [
        [float(r[k]) for k in counts] for r in again if r["status"] == "skipped"]
    forced = batch.run_batch(folder, tmp_path, PARAMS, jobs=1, force=True)
    assert [r["status"] for r in forced] == [r["status"] for r in rows]


def test_all_ok_exits_0(folder: Path, tmp_path: Path) -> None:
    d = tmp_path / "good"
    d.mkdir()
    (d / "t.off").write_bytes((folder / "torus.off").read_bytes())
    assert main(["batch", str(d), "-o", str(tmp_path / "out"), "-j", "1",
                 "--subdivide", "0", "-q"]) == 0


@pytest.mark.parametrize("kind", ["missing", "empty"])
def test_missing_or_empty_folder_exits_2(tmp_path: Path, kind: str,
                                         capfd: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "in"
    if kind == "empty":
        d.mkdir()
        (d / "readme.txt").write_text("no meshes\n")
    assert main(["batch", str(d), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert ("no such folder" if kind == "missing" else "no mesh files") in capfd.readouterr().err


def test_output_folder_inside_input_is_skipped(folder: Path, tmp_path: Path) -> None:
    d = tmp_path / "in"
    d.mkdir()
    (d / "t.off").write_bytes((folder / "torus.off").read_bytes())
    (d / "out" / "old").mkdir(parents=True)
    (d / "out" / "old" / "x.off").write_bytes((folder / "torus.off").read_bytes())
    assert batch.find_meshes(d, exclude=d / "out") == [d / "t.off"]
    assert len(batch.find_meshes(d)) == 2


def test_output_dirs_keep_clashing_suffixes(tmp_path: Path) -> None:
    files = [tmp_path / "a.obj", tmp_path / "a.off", tmp_path / "s" / "b.PLY"]
    assert batch.output_dirs(files, tmp_path, Path("o")) == [
        Path("o/a_obj"), Path("o/a_off"), Path("o/s/b")]


def test_folders_holding_results_are_skipped_and_said(tmp_path: Path,
                                                      capfd: pytest.CaptureFixture[str]
                                                      ) -> None:
    src = tmp_path / "scans"
    src.mkdir()
    igl.write_triangle_mesh(str(src / "torus.off"), *torus(n_major=40, n_minor=16))
    # an earlier `extract -o scans/done`: surface.ply and friends inside the folder
    assert main(["extract", str(src / "torus.off"), "-o", str(src / "done"), "-q",
                 "--subdivide", "0"]) == 0
    skipped: list[Path] = []
    assert batch.find_meshes(src, skipped=skipped) == [src / "torus.off"]
    assert skipped == [src / "done"]
    capfd.readouterr()
    assert main(["batch", str(src), "-o", str(tmp_path / "out"), "-q", "-j", "1",
                 "--subdivide", "0"]) == 0
    err = capfd.readouterr().err
    assert f"voroskel result in {src / 'done'}" in err and "not meshes" in err
    rows = batch.read_summary(tmp_path / "out" / batch.SUMMARY_NAME)
    assert [r["file"] for r in rows] == ["torus.off"]


@pytest.mark.slow
def test_ctrl_c_stops_the_batch_and_keeps_what_finished(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    src = tmp_path / "scans"
    src.mkdir()
    for k in range(12):  # each takes a few seconds: Loop rounds and a dense Delaunay
        igl.write_triangle_mesh(str(src / f"m{k:02d}.off"),
                                *torus(n_major=40 + k, n_minor=16))
    out = tmp_path / "out"
    # a shell that starts jobs in the background ignores SIGINT for them: undo that
    proc = subprocess.Popen(
        [sys.executable, "-m", "voroskel", "batch", str(src), "-o", str(out), "-j", "2",
         "--min-vertices", "20000", "-q"], stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    summary = out / batch.SUMMARY_NAME
    t0 = time.time()
    # wait until one mesh has finished (its outputs are in place), then press Ctrl-C
    while not any(out.glob("m*/summary.json")) and time.time() - t0 < 120:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    t_int = time.time()
    _, err = proc.communicate(timeout=60)
    assert time.time() - t_int < 5, "the batch kept running after Ctrl-C"
    assert proc.returncode == 130
    assert "interrupted" in err and "Traceback" not in err
    rows = batch.read_summary(summary)
    done = {r["file"] for r in rows}
    assert 1 <= len(done) < 12
    for r in rows:  # every row is a finished mesh with its outputs
        assert r["status"] == "ok"
        assert (out / Path(r["file"]).stem / "summary.json").is_file()
    # nothing half written: no staging folder left behind
    assert not list(out.rglob(".voroskel-*"))


def test_an_interrupt_keeps_the_row_of_a_mesh_whose_outputs_are_complete(
        tmp_path: Path) -> None:
    import json
    import os
    import time

    folder = tmp_path / "m00"
    folder.mkdir()
    summary = {"mesh": {"vertices": 1234, "subdivision_rounds": 1},
               "features": {"ridge_edges": 5, "ravine_edges": 7}}
    (folder / "summary.json").write_text(json.dumps(summary))
    since = time.time() - 60
    row = batch._finished_row(folder, "m00.off", since)
    assert row is not None and row["status"] == "ok" and row["file"] == "m00.off"
    assert (row["vertices"], row["ridge_edges"], row["ravine_edges"]) == (1234, 5, 7)
    assert row["seconds"] is None  # not measured: the worker's answer never came
    # a summary from before the batch started is an earlier run's, not this one's
    old = since - 3600
    os.utime(folder / "summary.json", (old, old))
    assert batch._finished_row(folder, "m00.off", since) is None
    assert batch._finished_row(tmp_path / "missing", "x.off", since) is None
