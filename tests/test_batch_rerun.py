"""``voroskel batch`` run again: finished meshes skipped, refusals up front, resuming
after an interrupt, meshes beside an earlier result, the warnings column (issue 22)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import igl
import numpy as np
import pytest

import voroskel
from voroskel.cli import batch, main
from voroskel.datasets.shapes import icosphere, torus

FAST = ["--subdivide", "0"]  # no -q: some tests read the totals line


def _torus() -> tuple[np.ndarray, np.ndarray]:
    return torus(n_major=40, n_minor=16)


@pytest.fixture
def scans(tmp_path: Path) -> Path:
    """Two small closed meshes, as .off and .ply."""
    d = tmp_path / "scans"
    d.mkdir()
    igl.write_triangle_mesh(str(d / "ring.off"), *_torus())
    igl.write_triangle_mesh(str(d / "ball.ply"), *icosphere(3))
    return d


def _mtimes(out: Path) -> dict[str, int]:
    return {p.relative_to(out).as_posix(): p.stat().st_mtime_ns
            for p in out.rglob("*") if p.is_file() and p.name != batch.SUMMARY_NAME}


def _rows(out: Path) -> dict[str, dict[str, str]]:
    return {r["file"]: r for r in batch.read_summary(out / batch.SUMMARY_NAME)}


def test_a_rerun_skips_the_finished_meshes_and_keeps_their_rows(
        scans: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(scans), "-o", str(out), "-j", "2", *FAST]) == 0
    first, files = _rows(out), _mtimes(out)
    assert {r["status"] for r in first.values()} == {"ok"}
    capfd.readouterr()
    assert main(["batch", str(scans), "-o", str(out), "-j", "2", *FAST]) == 0
    assert "2 meshes: 0 ok, 2 skipped" in capfd.readouterr().out
    assert _mtimes(out) == files  # nothing recomputed, nothing rewritten
    again = _rows(out)
    assert sorted(again) == sorted(first)
    for name, row in again.items():
        assert row["status"] == "skipped" and row["error"] == ""
        for k in ("vertices", "subdivision_rounds", "ridge_edges", "ravine_edges", "seconds"):
            assert row[k] == first[name][k], k
    # --force recomputes them all
    for s in out.glob("*/summary.json"):
        os.utime(s, ns=(1, 1))  # an old date, to see the file rewritten
    assert main(["batch", str(scans), "-o", str(out), "-j", "2", "--force", *FAST]) == 0
    assert {r["status"] for r in _rows(out).values()} == {"ok"}
    assert all(s.stat().st_mtime_ns > 1 for s in out.glob("*/summary.json"))
    assert len(list(out.glob("*/summary.json"))) == 2


def test_other_parameters_are_refused_before_computing(
        scans: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 0
    files = _mtimes(out)
    capfd.readouterr()
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", "--subdivide", "1",
                 "-q"]) == 1
    err = capfd.readouterr().err
    rows = _rows(out)
    for name in ("ring.off", "ball.ply"):
        r = rows[name]
        assert r["status"] == "failed"
        assert "other parameters" in r["error"] and "subdivide 0 there, 1 now" in r["error"]
        assert "--force" in r["error"]
        assert r["seconds"] == ""  # refused, not computed
        assert name in err
    assert _mtimes(out) == files


def test_a_changed_input_is_refused(scans: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 0
    made = (out / "ring" / "summary.json").stat().st_mtime
    V, F = _torus()
    igl.write_triangle_mesh(str(scans / "ring.off"), V * 2.0, F)
    os.utime(scans / "ring.off", (made + 10, made + 10))  # whatever the clock's grain
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 1
    rows = _rows(out)
    assert rows["ball.ply"]["status"] == "skipped"
    assert rows["ring.off"]["status"] == "failed"
    assert "changed since" in rows["ring.off"]["error"]


def test_an_unfinished_result_is_refused(scans: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 0
    (out / "ring" / "ridges.obj").unlink()
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 1
    r = _rows(out)["ring.off"]
    assert r["status"] == "failed" and "unfinished" in r["error"]
    assert "ridges.obj" in r["error"]


def test_earlier_rows_of_meshes_not_rerun_are_kept(scans: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 0
    first = _rows(out)
    (scans / "ring.off").rename(tmp_path / "ring.off")  # out of this run's folder
    igl.write_triangle_mesh(str(scans / "a_new.off"), *icosphere(2))
    assert main(["batch", str(scans), "-o", str(out), "-j", "1", *FAST]) == 0
    rows = batch.read_summary(out / batch.SUMMARY_NAME)
    assert [r["file"] for r in rows] == ["a_new.off", "ball.ply", "ring.off"]
    assert rows[2] == first["ring.off"]
    assert [r["status"] for r in rows[:2]] == ["ok", "skipped"]


def test_an_interrupted_batch_resumes_with_what_is_left(tmp_path: Path) -> None:
    src = tmp_path / "scans"
    src.mkdir()
    names = [f"m{k}.off" for k in range(4)]
    for k, name in enumerate(names):
        igl.write_triangle_mesh(str(src / name), *torus(n_major=36 + 2 * k, n_minor=14))
    out = tmp_path / "out"
    out.mkdir()
    params = voroskel.Params(subdivide=0)
    # rows of an earlier run whose outputs are gone: they must not survive
    batch.write_summary([{"file": n, "status": "ok"} for n in names], out / batch.SUMMARY_NAME)

    def stop(done: int, total: int, failed: int, s: float, row: dict) -> None:
        # the others as a worker stopped while moving its files in leaves them
        for n in names:
            if n != row["file"]:
                (out / Path(n).stem).mkdir(exist_ok=True)
                (out / Path(n).stem / "surface.ply").write_text("half\n")
        raise KeyboardInterrupt  # Ctrl-C as the first mesh is in

    with pytest.raises(KeyboardInterrupt):
        batch.run_batch(src, out, params, jobs=1, progress=stop)
    kept = _rows(out)
    assert 1 <= len(kept) < len(names)
    assert {r["status"] for r in kept.values()} == {"ok"}
    for n in names:  # a finished result, or no outputs at all
        assert (n in kept) == (out / Path(n).stem / "summary.json").is_file()
        if n not in kept:
            assert not (out / Path(n).stem / "surface.ply").exists()
    files = _mtimes(out)
    computed: list[str] = []
    rows = batch.run_batch(src, out, params, jobs=1,
                           progress=lambda d, t, f, s, row: computed.append(row["file"]))
    assert sorted(computed) == sorted(set(names) - set(kept))
    assert {r["file"]: r["status"] for r in rows} == {
        n: "skipped" if n in kept else "ok" for n in names}
    # the meshes done before the interrupt were left as they were
    assert {k: v for k, v in _mtimes(out).items() if k.split("/")[0] + ".off" in kept} == {
        k: v for k, v in files.items() if k.split("/")[0] + ".off" in kept}
    assert sorted(_rows(out)) == names
    assert not list(out.rglob(".voroskel-*"))


def test_meshes_beside_an_earlier_result_are_processed(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "scans"
    src.mkdir()
    igl.write_triangle_mesh(str(src / "eight.off"), *_torus())
    igl.write_triangle_mesh(str(src / "ball.obj"), *icosphere(3))
    # `voroskel extract scans/eight.off -o scans`: the result beside its input
    assert main(["extract", str(src / "eight.off"), "-o", str(src), *FAST]) == 0
    assert (src / "surface.ply").is_file()
    capfd.readouterr()
    out = tmp_path / "b"
    assert main(["batch", str(src), "-o", str(out), "-j", "1", *FAST]) == 0
    err = capfd.readouterr().err
    assert f"voroskel result in {src}" in err
    rows = batch.read_summary(out / batch.SUMMARY_NAME)
    assert [(r["file"], r["status"]) for r in rows] == [("ball.obj", "ok"), ("eight.off", "ok")]


def test_find_meshes_leaves_out_only_the_files_a_result_lists(tmp_path: Path) -> None:
    d = tmp_path / "done"
    d.mkdir()
    for name in ("surface.ply", "inner_skeleton.ply", "ridges.obj", "mine.ply", "x.off"):
        (d / name).write_text("mesh\n")
    (d / "sub").mkdir()
    (d / "sub" / "surface.ply").write_text("mesh\n")  # no result there: an input
    summary = {"voroskel_version": "0", "outputs": {
        "surface": "elsewhere/surface.ply", "inner_skeleton": "elsewhere/inner_skeleton.ply",
        "ridges": "elsewhere/ridges.obj", "summary": "elsewhere/summary.json"}}
    (d / "summary.json").write_text(json.dumps(summary))
    skipped: list[Path] = []
    found = batch.find_meshes(tmp_path, skipped=skipped)
    assert found == [d / "mine.ply", d / "sub" / "surface.ply", d / "x.off"]
    assert skipped == [d]
    # a summary that lists no outputs: the standard output names are its files
    (d / "summary.json").write_text(json.dumps({"voroskel_version": "0"}))
    assert batch.find_meshes(d) == [d / "mine.ply", d / "sub" / "surface.ply", d / "x.off"]


def test_the_recorded_input_is_compared(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mesh = tmp_path / "scans" / "ring.off"
    mesh.parent.mkdir()
    mesh.write_bytes(b"OFF\n0 0 0\n")
    made = mesh.stat().st_mtime + 5
    assert batch._other_input(str(mesh), mesh, made) == ""
    # a relative path recorded from another working folder: the same name is enough
    monkeypatch.chdir(tmp_path)
    assert batch._other_input("scans/ring.off", mesh, made) == ""
    assert batch._other_input("elsewhere/ring.off", mesh, made) == ""
    assert "another input" in batch._other_input("elsewhere/other.off", mesh, made)
    other = tmp_path / "scans" / "other.off"
    other.write_bytes(b"OFF\n0 0 0\n")
    assert "another input" in batch._other_input(str(other), mesh, made)
    assert "does not name" in batch._other_input(None, mesh, made)
    assert "changed since" in batch._other_input(str(mesh), mesh, mesh.stat().st_mtime - 5)
    # a recorded size or hash is compared too
    import hashlib

    digest = hashlib.sha256(mesh.read_bytes()).hexdigest()
    size = mesh.stat().st_size
    assert batch._other_input({"path": str(mesh), "size": size, "sha256": digest},
                              mesh, made) == ""
    assert "changed since" in batch._other_input({"path": str(mesh), "size": size + 1},
                                                 mesh, made)
    assert "changed since" in batch._other_input({"path": str(mesh), "sha256": "0" * 64},
                                                 mesh, made)


def test_warnings_are_a_column_and_counted(tmp_path: Path,
                                           capfd: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "bad"
    src.mkdir()
    V, F = _torus()
    flipped = F.copy()
    flipped[::7] = flipped[::7, ::-1]  # every 7th triangle turned inside out
    n_flipped = len(range(0, len(F), 7))
    igl.write_triangle_mesh(str(src / "flipped.off"), V, flipped)
    igl.write_triangle_mesh(str(src / "clean.off"), V, F)
    out = tmp_path / "b"
    assert main(["batch", str(src), "-o", str(out), "-j", "1", *FAST]) == 0
    assert "2 meshes: 2 ok, 0 failed; 1 with warnings" in capfd.readouterr().out
    rows = _rows(out)
    assert rows["clean.off"]["warnings"] == "0" and rows["clean.off"]["first_warning"] == ""
    bad = rows["flipped.off"]
    assert int(bad["warnings"]) >= 1
    assert f"flipped {n_flipped} triangles" in bad["first_warning"]
    # a skipped mesh keeps its warnings
    assert main(["batch", str(src), "-o", str(out), "-j", "1", *FAST]) == 0
    assert "1 with warnings" in capfd.readouterr().out
    again = _rows(out)["flipped.off"]
    assert again["status"] == "skipped"
    assert (again["warnings"], again["first_warning"]) == (bad["warnings"], bad["first_warning"])


def test_quiet_batch_prints_errors_only(tmp_path: Path,
                                        capfd: pytest.CaptureFixture[str]) -> None:
    from voroskel.cli import main
    from voroskel.datasets import shapes
    from voroskel.mesh.write import write_ply

    src = tmp_path / "in"
    src.mkdir()
    write_ply(src / "one.ply", *shapes.icosphere(2))
    (src / "bad.off").write_text("OFF\n3 1 0\n")  # cut short
    out = tmp_path / "out"
    assert main(["batch", str(src), "-o", str(out), "-q", "--subdivide", "0"]) == 1
    o, e = capfd.readouterr()
    assert o == ""  # no totals line
    assert e.strip().splitlines() == [ln for ln in e.strip().splitlines()
                                      if ln.startswith("voroskel: failed: ")]
    assert "bad.off" in e
    # without -q: the totals, its numbers in the right form
    assert main(["batch", str(src), "-o", str(tmp_path / "o2"), "--subdivide", "0"]) == 1
    assert "2 meshes: 1 ok, 1 failed" in capfd.readouterr().out
    one = tmp_path / "single"
    one.mkdir()
    write_ply(one / "one.ply", *shapes.icosphere(2))
    assert main(["batch", str(one), "-o", str(tmp_path / "o3"), "--subdivide", "0"]) == 0
    assert "1 mesh: 1 ok, 0 failed" in capfd.readouterr().out
