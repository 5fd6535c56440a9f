"""``voroskel batch``: the whole method on every mesh and point cloud of a folder, in parallel.

Every ``.obj``, ``.off``, ``.ply`` and ``.stl`` file (and ``.gltf``, ``.glb``, ``.3mf``
scenes, read with trimesh: :data:`voroskel.mesh.read.SUPPORTED_SUFFIXES`; suffix in any
case) under the folder, *recursively*, is one task; hidden files and folders (name starting with
``.``), anything inside the output folder and the outputs of an earlier voroskel result
(the files its ``summary.json`` lists under ``outputs``: ``surface.ply``, the skeletons,
the polylines) are skipped, while the meshes beside such a result are processed. Each
task runs :func:`voroskel.extract` and :func:`voroskel.write_outputs` into
``OUTDIR/<relative path without suffix>/`` (when two files differ only by suffix,
e.g. ``a.obj`` and ``a.off``, their folders keep the suffix: ``a_obj/``, ``a_off/``).
With ``--vtp`` each result also holds its VTK XML PolyData files
(:data:`voroskel.output.VTP_FILES`).

Point clouds are found beside the meshes: every ``.xyz``, ``.pts`` and ``.npy`` file,
and a ``.ply`` whose header has no faces (:func:`voroskel.cloud.is_point_cloud_file`).
Each runs :func:`voroskel.cloud.extract_cloud` (``--use-normals`` passed on) and
:func:`voroskel.output.write_cloud_outputs` into its folder, with the same reruns,
refusals and failure rows as a mesh; its parameters are the batch's with
``subdivide`` 0 (a cloud is never subdivided), and a finished cloud result is one of
the same cloud parameters and ``--use-normals`` as well. ``--vtp`` is not written for
clouds (said once).

A rerun does only what is left: a mesh whose output folder already holds a finished
result (every output its ``summary.json`` lists is there) of the same parameters, the
same voroskel version and the same input file (the recorded path, the file not
modified since; a recorded size or SHA-256 is compared too) is ``skipped``, not
recomputed (with ``--vtp``, only a result holding its VTP files: one without them is
refused, to be replaced with ``--force``); a folder holding anything else (another parameter set, an
unfinished result, another input) is refused at once, before any computing, with the
reason. ``--force`` recomputes and replaces everything. After a Ctrl-C, a rerun computes
only the meshes that had not finished.

The tasks run in worker processes of this machine
(:class:`concurrent.futures.ProcessPoolExecutor`, one per CPU by default) or, with a
scheduler address, on a Dask distributed cluster (one task per mesh; the workers
need voroskel installed). A failing mesh never stops the batch: its row of
``OUTDIR/batch_summary.csv`` says ``failed`` with a one-line error.

``batch_summary.csv`` columns: ``file`` (path relative to the folder), ``status``
(``ok`` / ``skipped`` / ``failed``), ``error``, ``vertices`` (after subdivision),
``subdivision_rounds``, ``ridge_edges``, ``ravine_edges``, ``seconds`` (wall time of
the task, reading to writing; for a skipped mesh, that of the run that made its result
when the earlier summary has it), ``warnings`` (how many warnings the run gave: repairs
of the mesh such as flipped or removed triangles, ...), ``first_warning``, then
``kind`` (``mesh`` or ``point cloud``, from the file, failed rows too) and the point
clouds' counts (empty for a mesh): ``points`` (input rows), ``ridge_points``,
``ravine_points``, ``ridge_polylines``, ``ravine_polylines``. A cloud's
``ridge_edges`` / ``ravine_edges`` count what its ``ridges.ply`` / ``ravines.ply``
hold (the polylines' steps); its ``vertices`` and ``subdivision_rounds`` stay empty.
Rows are in file order; the rows of an earlier run are kept for the files this run did
not produce a row for.

Exit status of the command: 0 when every input succeeded or was skipped, 1 when some
failed, 2 when the folder is missing or holds no mesh or point cloud.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import io
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path, PurePosixPath
from typing import Any

from voroskel._version import __version__
from voroskel.cli.options import add_common_options, add_output_options
from voroskel.errors import InputError, VoroskelError, counted
from voroskel.mesh.read import SUPPORTED_SUFFIXES
from voroskel.mesh.write import atomic_write
from voroskel.params import Params

SUMMARY_NAME = "batch_summary.csv"
# the cloud columns come last: the mesh columns keep their places for readers by position
CLOUD_COLUMNS = ("points", "ridge_points", "ravine_points", "ridge_polylines",
                 "ravine_polylines")
COLUMNS = ("file", "status", "error", "vertices", "subdivision_rounds", "ridge_edges",
           "ravine_edges", "seconds", "warnings", "first_warning", "kind", *CLOUD_COLUMNS)
#: The ``kind`` column.
MESH, CLOUD = "mesh", "point cloud"
#: Point-cloud suffixes batch looks for besides the meshes' (a ``.ply`` is either).
CLOUD_SUFFIXES = (".xyz", ".pts", ".npy")

#: ``progress(done, total, failed, elapsed_seconds, row)``, called after each mesh.
BatchProgress = Callable[[int, int, int, float, dict[str, Any]], None]


def _read_summary_json(folder: Path) -> dict[str, Any] | None:
    """The ``summary.json`` of ``folder`` if voroskel wrote it, else None."""
    try:
        s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return s if isinstance(s, dict) and "voroskel_version" in s else None


def _listed_outputs(summary: dict[str, Any]) -> list[str] | None:
    """The file names a summary lists under ``outputs``, or None if it lists none."""
    outputs = summary.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return None
    # the names only: the recorded paths are those of the run (a relative output
    # folder, a folder moved since)
    return [Path(v).name for v in outputs.values() if isinstance(v, str)]


def result_files(folder: str | os.PathLike[str]) -> frozenset[str] | None:
    """The names of the files of the voroskel result in ``folder``, or None if none.

    Those its ``summary.json`` lists under ``outputs``
    (:data:`voroskel.output.OUTPUT_FILES` for a summary without that list), and
    ``summary.json`` itself.
    """
    from voroskel.output import OUTPUT_FILES

    summary = _read_summary_json(Path(folder))
    if summary is None:
        return None
    return frozenset((_listed_outputs(summary) or list(OUTPUT_FILES)) + ["summary.json"])


def is_result_folder(folder: Path) -> bool:
    """True when ``folder`` holds a ``summary.json`` written by voroskel."""
    return result_files(folder) is not None


def input_kind(path: str | os.PathLike[str]) -> str:
    """:data:`CLOUD` for a point-cloud file (:func:`voroskel.cloud.is_point_cloud_file`:
    ``.xyz``, ``.pts``, ``.npy``, a PLY without faces), else :data:`MESH`."""
    from voroskel.cloud import is_point_cloud_file

    return CLOUD if is_point_cloud_file(path) else MESH


def find_meshes(folder: str | os.PathLike[str],
                exclude: str | os.PathLike[str] | None = None,
                skipped: list[Path] | None = None) -> list[Path]:
    """Every mesh and point-cloud file under ``folder``, recursively, sorted.

    Meshes by :data:`voroskel.mesh.read.SUPPORTED_SUFFIXES`, clouds by
    :data:`CLOUD_SUFFIXES` (and PLYs without faces, which the mesh suffixes find).

    The files of a voroskel result (:func:`result_files`: the ``surface.ply``,
    skeletons and polylines of an earlier ``extract``) are outputs, not meshes to
    process, and are left out; other meshes in the same folder or below it are kept.

    Parameters
    ----------
    folder : path-like
    exclude : path-like, optional
        A folder whose contents are skipped (the output folder).
    skipped : list, optional
        Receives the folders holding a result whose files were left out.

    Returns
    -------
    list of Path

    Raises
    ------
    InputError
        If ``folder`` is not a folder.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"{root}: no such folder")
    skip = Path(exclude).resolve() if exclude is not None else None
    found = []
    results: set[Path] = set()
    known: dict[Path, frozenset[str] | None] = {}  # folder -> its result's files
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part.startswith(".") for part in rel.parts):
            continue
        if p.suffix.lower() not in (*SUPPORTED_SUFFIXES, *CLOUD_SUFFIXES) or not p.is_file():
            continue
        if skip is not None and p.resolve().is_relative_to(skip):
            continue
        if p.parent not in known:  # each summary read once
            known[p.parent] = result_files(p.parent)
        own = known[p.parent]
        if own is not None and p.name in own:
            results.add(p.parent)
            continue
        found.append(p)
    if skipped is not None:
        skipped.extend(sorted(results))
    return sorted(found)


def output_dirs(files: Sequence[Path], folder: Path, outdir: Path) -> list[Path]:
    """The output folder of each file: ``outdir / relative path without suffix``.

    Files whose relative paths differ only by suffix keep it, as ``name_suffix``.
    """
    rel = [f.relative_to(folder) for f in files]
    stems = [r.with_suffix("") for r in rel]
    seen: dict[Path, int] = {}
    for s in stems:
        seen[s] = seen.get(s, 0) + 1
    return [outdir / (s if seen[s] == 1 else s.with_name(f"{s.name}_{r.suffix[1:]}"))
            for r, s in zip(rel, stems, strict=True)]


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    msg = text[0] if text else ""
    if isinstance(exc, VoroskelError):
        return msg or type(exc).__name__
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _row_from_summary(summary: dict[str, Any], label: str, status: str) -> dict[str, Any]:
    """A row of :data:`COLUMNS` from a mesh's or a point cloud's summary (``seconds``
    left unknown).

    Raises
    ------
    KeyError, TypeError
        If the summary lacks the counts.
    """
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    warnings = summary.get("warnings") or []
    row.update(file=label, status=status, error="", warnings=len(warnings),
               first_warning=" ".join(str(warnings[0]).split()) if warnings else "")
    if summary.get("input_kind") == CLOUD:
        counts = summary["counts"]
        # what its ridges.ply / ravines.ply hold
        row.update(kind=CLOUD, **{k: counts[k] for k in CLOUD_COLUMNS},
                   ridge_edges=counts.get("ridge_edges", 0),
                   ravine_edges=counts.get("ravine_edges", 0))
        return row
    row.update(kind=MESH, vertices=summary["mesh"]["vertices"],
               subdivision_rounds=summary["mesh"]["subdivision_rounds"],
               ridge_edges=summary["features"]["ridge_edges"],
               ravine_edges=summary["features"]["ravine_edges"])
    return row


def process_mesh(path: str, outdir: str, params: Params, force: bool = False,
                 label: str | None = None, vtp: bool = False,
                 use_normals: bool = False) -> dict[str, Any]:
    """Extract one mesh or point cloud and write its outputs; never raises for a bad input.

    The task function of the worker processes and of Dask (importable at module level).

    Parameters
    ----------
    path : str
        Mesh file.
    outdir : str
        Its output folder.
    params : Params
    force : bool
        Replace existing outputs.
    label : str, optional
        The ``file`` column (default: ``path``).
    vtp : bool
        Also write the VTP files (:func:`voroskel.output.write_outputs`; meshes only).
    use_normals : bool
        Point clouds: orient by the normals stored in the file
        (:func:`voroskel.cloud.extract_cloud`); ignored for a mesh.

    Returns
    -------
    dict
        A row of :data:`COLUMNS`: ``status`` is ``'ok'`` or ``'failed'`` with ``error``
        the one-line reason; the counts are None for a failed input.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(file=label or path, status="failed", error="")
    try:
        kind = row["kind"] = input_kind(path)
        if kind == CLOUD:
            from voroskel.cloud import extract_cloud
            from voroskel.output import write_cloud_outputs

            cloud = extract_cloud(path, params, use_normals=use_normals)
            write_cloud_outputs(cloud, outdir, force=force, inputs=(path,))
            row = _row_from_summary(cloud.summary(), label or path, "ok")
        else:
            from voroskel.output import write_outputs
            from voroskel.pipeline import extract

            result = extract(path, params)
            write_outputs(result, outdir, force=force, inputs=(path,), vtp=vtp)
            row = _row_from_summary(result.summary(), label or path, "ok")
    except MemoryError:
        row["error"] = "out of memory"
    except Exception as exc:
        row["error"] = _one_line(exc)
    row["seconds"] = round(time.perf_counter() - t0, 3)
    return row


#: What an output folder holds for a mesh (:func:`result_state`).
EMPTY, FINISHED, OTHER = "empty", "finished", "other"


def result_state(outdir: str | os.PathLike[str], mesh: str | os.PathLike[str],
                 params: Params, vtp: bool = False, use_normals: bool = False
                 ) -> tuple[str, str, dict[str, Any] | None]:
    """What the output folder of ``mesh`` (a mesh or a point cloud) holds, for a rerun.

    Parameters
    ----------
    outdir : path-like
        The input's output folder.
    mesh : path-like
        The input file; a point cloud (:func:`input_kind`) is compared with a cloud
        result: its outputs (:data:`voroskel.output.CLOUD_FILES`), ``params`` (its
        ``cloud`` section too) with ``subdivide`` 0, and ``use_normals``. A mesh's
        result is compared without the ``cloud`` section, which no mesh reads.
    params : Params
        The parameters of this run.
    vtp : bool
        This run writes the VTP files: a mesh result without them is not finished for it
        (one with them is finished for a run without). Clouds have none.
    use_normals : bool
        This run's ``--use-normals`` (clouds only).

    Returns
    -------
    state : str
        :data:`EMPTY` (no output file), :data:`FINISHED` (a finished result of the
        same parameters, voroskel version and input: nothing to do) or :data:`OTHER`
        (outputs that are not that: replacing them needs ``force``).
    reason : str
        For :data:`OTHER`, what the folder holds, as a phrase.
    summary : dict or None
        For :data:`FINISHED`, the result's summary.
    """
    from voroskel.output import VTP_FILES

    out, src = Path(outdir), Path(mesh)
    cloud = input_kind(src) == CLOUD
    present = [n for n in _output_names(cloud) if (out / n).exists()]
    if not present:
        return EMPTY, "", None
    summary = _read_summary_json(out)
    if summary is None:
        return OTHER, f"already holds {', '.join(present)} without a voroskel summary.json", None
    listed = _listed_outputs(summary)
    if listed is None:
        return OTHER, "holds a voroskel result whose summary.json lists no outputs", None
    missing = [n for n in listed if not (out / n).exists()]
    if missing:
        return OTHER, f"holds an unfinished result (no {', '.join(missing)})", None
    if (summary.get("input_kind") == CLOUD) != cloud:
        theirs_kind, mine = (MESH, CLOUD) if cloud else (CLOUD, MESH)
        return OTHER, f"holds the result of a {theirs_kind}, not of this {mine}", None
    if vtp and not cloud and not set(VTP_FILES) <= set(listed):
        return OTHER, "holds a result written without --vtp (no VTP files)", None
    made_by = summary.get("voroskel_version")
    if made_by != __version__:
        return OTHER, f"holds a result of voroskel {made_by} (this is {__version__})", None
    try:
        theirs = Params.from_summary(summary)
    except (KeyError, TypeError, AttributeError, InputError):
        return OTHER, "holds a result whose parameters cannot be read", None
    if cloud:
        if bool(summary.get("use_normals")) != use_normals:
            return OTHER, (f"holds a result made {'without' if use_normals else 'with'} "
                           "--use-normals"), None
        params = params.replace(subdivide=0)  # as extract_cloud runs it
    else:  # the cloud's parameters do not touch a mesh's outputs
        params = dataclasses.replace(params, cloud=theirs.cloud)
    if theirs != params:
        a, b = theirs.to_flat(), params.to_flat()
        diff = [f"{k} {a[k]!r} there, {b[k]!r} now" for k in a if a[k] != b[k]]
        more = f" and {len(diff) - 3} more" if len(diff) > 3 else ""
        return OTHER, f"holds a result of other parameters ({'; '.join(diff[:3])}{more})", None
    reason = _other_input(summary.get("input"), src, (out / "summary.json").stat().st_mtime)
    if reason:
        return OTHER, reason, None
    return FINISHED, "", summary


def _output_names(cloud: bool) -> tuple[str, ...]:
    """The files that count as outputs in the folder of a mesh (every mesh output, VTP
    included) or of a point cloud (those and :data:`voroskel.output.CLOUD_FILES`)."""
    from voroskel.output import CLOUD_FILES, output_files

    names = output_files(vtp=True)
    return tuple(dict.fromkeys((*CLOUD_FILES, *names))) if cloud else names


def _other_input(recorded: Any, mesh: Path, made: float) -> str:
    """Why the result whose summary records ``recorded`` as its input, written at
    ``made`` (seconds), is not that of ``mesh`` as it is now; ``''`` if it is.

    ``recorded`` is the path the run was given (a string), or a mapping with that
    ``path`` and, when recorded, the file's ``size`` and ``sha256``. A recorded path
    that does not exist from here (relative to another working folder, a folder moved
    since) must at least name a file of the same name.
    """
    info = recorded if isinstance(recorded, dict) else {"path": recorded}
    path = info.get("path")
    if not isinstance(path, str) or not path:
        return "holds a result whose summary.json does not name its input"
    rec = Path(path)
    try:
        same = os.path.samefile(rec, mesh) if rec.exists() else rec.name == mesh.name
    except OSError:
        same = False
    if not same:
        return f"holds the result of another input ({path})"
    st = mesh.stat()
    changed = st.st_mtime > made
    if isinstance(info.get("size"), int) and info["size"] != st.st_size:
        changed = True
    if isinstance(info.get("sha256"), str) and not changed:
        import hashlib

        digest = hashlib.sha256()
        with open(mesh, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
        changed = digest.hexdigest() != info["sha256"]
    return f"holds the result of an earlier {mesh.name} (the file changed since)" if changed else ""


def _failed(label: str, exc: BaseException) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(file=label, status="failed", error=f"worker lost: {_one_line(exc)}")
    return row


def _run_local(tasks: list[tuple[str, str, str]], params: Params, force: bool,
               jobs: int, vtp: bool = False, use_normals: bool = False
               ) -> Iterable[tuple[int, dict[str, Any]]]:
    import multiprocessing
    from concurrent.futures import as_completed

    # spawn: no fork of a parent that may hold threads (numpy, the circumcenter pool);
    # the workers ignore Ctrl-C, which only the parent handles
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_ignore_sigint)
    try:
        futures = {pool.submit(process_mesh, p, o, params, force, lab, vtp, use_normals): i
                   for i, (p, o, lab) in enumerate(tasks)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                yield i, fut.result()
            except Exception as exc:  # the worker process died (killed, segfault)
                yield i, _failed(tasks[i][2], exc)
    except BaseException:  # Ctrl-C (or the caller stopped): drop what has not finished
        _stop(pool)
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _finished_row(outdir: Path, label: str, since: float) -> dict[str, Any] | None:
    """The row of a mesh whose outputs this batch completed (``summary.json`` written
    after ``since``, wall-clock seconds), or None; its seconds are unknown."""
    summary = outdir / "summary.json"
    try:
        if summary.stat().st_mtime < since:
            return None
        return _row_from_summary(json.loads(summary.read_text(encoding="utf-8")), label, "ok")
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _remove_unfinished(outdir: Path, cloud: bool = False) -> None:
    """Remove the output files of an unfinished result (no ``summary.json``) that this
    run wrote into ``outdir``, a folder that held no outputs when it started (of a
    mesh, or with ``cloud`` of a point cloud: :func:`_output_names`)."""
    if (outdir / "summary.json").exists():
        return
    for name in _output_names(cloud):
        with contextlib.suppress(OSError):
            (outdir / name).unlink()


def _ignore_sigint() -> None:
    """Initialise a worker: Ctrl-C is the parent's."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued tasks and end the running ones at once."""
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14
    if terminate is not None:
        terminate()
        return
    # shutdown forgets the worker processes: take them first
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()  # an unfinished mesh leaves only its hidden staging folder
    for proc in procs:
        proc.join(timeout=2)


def _run_dask(tasks: list[tuple[str, str, str]], params: Params, force: bool,
              scheduler: Any, vtp: bool = False, use_normals: bool = False
              ) -> Iterable[tuple[int, dict[str, Any]]]:
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler needs Dask distributed: pip install '.[batch]' in "
                         "the voroskel checkout") from None
    own = isinstance(scheduler, str)
    try:
        client = distributed.Client(scheduler) if own else scheduler
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot connect to the Dask scheduler {scheduler}: "
                         f"{_one_line(exc)}") from None
    try:
        futures = [client.submit(process_mesh, p, o, params, force, lab, vtp, use_normals,
                                 pure=False)
                   for p, o, lab in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in distributed.as_completed(futures):
            i = index[fut.key]
            try:
                yield i, fut.result()
            except Exception as exc:  # the worker died or the task was lost
                yield i, _failed(tasks[i][2], exc)
    finally:
        if own:
            client.close()


def write_summary(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str]) -> None:
    """Write the rows as ``batch_summary.csv`` (atomically)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r[k]) for k in COLUMNS})
    with atomic_write(path, "w") as fh:
        fh.write(buf.getvalue())


def read_summary(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a ``batch_summary.csv`` (values as strings)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _earlier_rows(path: Path) -> dict[str, dict[str, Any]]:
    """The rows of an earlier ``batch_summary.csv`` by file; none if unreadable."""
    try:
        rows = read_summary(path)
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}
    return {r["file"]: r for r in rows if r.get("file")}


def _file_order(label: str) -> tuple[str, ...]:
    """Sort key of a ``file`` column: the order of :func:`find_meshes`."""
    return PurePosixPath(label).parts


def _merged(rows: Sequence[dict[str, Any] | None], tasks: Sequence[tuple[str, str, str]],
            earlier: dict[str, dict[str, Any]], drop: Iterable[str] = ()
            ) -> list[dict[str, Any]]:
    """This run's rows, and the earlier rows of the files it has none for (except
    those of ``drop``), in file order."""
    mine = {t[2]: r for t, r in zip(tasks, rows, strict=True) if r is not None}
    gone = set(drop)
    kept = {k: r for k, r in earlier.items() if k not in mine and k not in gone}
    return [r for _, r in sorted({**kept, **mine}.items(), key=lambda kv: _file_order(kv[0]))]


def _skipped_row(summary: dict[str, Any], label: str,
                 earlier: dict[str, Any] | None) -> dict[str, Any]:
    """The row of a mesh whose finished result is kept; the earlier run's seconds."""
    try:
        row = _row_from_summary(summary, label, "skipped")
    except (KeyError, TypeError, AttributeError):  # a summary without the counts
        row = dict.fromkeys(COLUMNS)
        row.update(file=label, status="skipped", error="",
                   kind=CLOUD if summary.get("input_kind") == CLOUD else MESH)
    if earlier and earlier.get("status") in ("ok", "skipped") and earlier.get("seconds"):
        row["seconds"] = earlier["seconds"]
    return row


def run_batch(
    folder: str | os.PathLike[str],
    outdir: str | os.PathLike[str],
    params: Params | None = None,
    jobs: int | None = None,
    scheduler: Any = None,
    progress: BatchProgress | None = None,
    force: bool = False,
    warn: Callable[[str], None] | None = None,
    vtp: bool = False,
    use_normals: bool = False,
) -> list[dict[str, Any]]:
    """Run the method on every mesh and point cloud of ``folder`` and write
    ``batch_summary.csv``.

    A mesh whose output folder holds a finished result of the same parameters, version
    and input (:func:`result_state`) is skipped; one whose folder holds other outputs
    fails at once without being computed, unless ``force``. On Ctrl-C the queued
    meshes are cancelled and the running ones stopped at once; the finished ones keep
    their outputs and their rows in ``batch_summary.csv`` (so that a rerun does the
    rest), and the ``KeyboardInterrupt`` goes on to the caller.

    Parameters
    ----------
    folder : path-like
        Searched recursively (see the module docstring).
    outdir : path-like
        Created if missing; each mesh writes to its own subfolder.
    params : Params, optional
        The same parameters for every mesh (paper defaults).
    jobs : int, optional
        Worker processes on this machine (default: the CPU count). Ignored with
        ``scheduler``.
    scheduler : str or distributed.Client, optional
        Address of a Dask scheduler (or a connected client): run the tasks there.
    progress : callable, optional
        :data:`BatchProgress`, called after each mesh computed (skipped and refused
        meshes are not counted in its totals).
    force : bool
        Recompute every mesh and replace existing outputs.
    warn : callable, optional
        Gets one line for every folder whose result's files were left out as inputs.
    vtp : bool
        Also write each mesh's VTP files (:data:`voroskel.output.VTP_FILES`; point
        clouds have none: ``warn`` says so once).
    use_normals : bool
        Point clouds: orient by the normals stored in their files
        (:func:`voroskel.cloud.extract_cloud`); meshes ignore it.

    Returns
    -------
    list of dict
        One row per mesh of this run in file order (see :data:`COLUMNS`); the summary
        file also keeps the earlier rows of files this run has no row for.

    Raises
    ------
    InputError
        If ``folder`` is missing or holds no mesh file, or ``jobs`` is below 1.
    """
    params = params or Params()
    root, out = Path(folder), Path(outdir)
    skipped: list[Path] = []
    files = find_meshes(root, exclude=out, skipped=skipped)
    for d in skipped:
        if warn:
            warn(f"skipped the files of the voroskel result in {d} (those its summary.json "
                 "lists as outputs): they are not meshes to process")
    if not files:
        raise InputError(f"{root}: no mesh files ({', '.join(SUPPORTED_SUFFIXES)}) or point "
                         f"clouds ({', '.join(CLOUD_SUFFIXES)}, .ply without faces) found")
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    out.mkdir(parents=True, exist_ok=True)
    if vtp and warn and any(input_kind(f) == CLOUD for f in files):
        warn("--vtp is not written for point clouds yet: their folders hold the cloud "
             "outputs only")
    dirs = output_dirs(files, root, out)
    tasks = [(str(f), str(d), f.relative_to(root).as_posix())
             for f, d in zip(files, dirs, strict=True)]
    earlier = _earlier_rows(out / SUMMARY_NAME)
    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    todo: list[int] = []
    for i, (f, d, label) in enumerate(tasks):
        state, reason, summary = ((EMPTY, "", None) if force
                                  else result_state(d, f, params, vtp, use_normals))
        if state == FINISHED and summary is not None:
            rows[i] = _skipped_row(summary, label, earlier.get(label))
        elif state == OTHER:  # refused now rather than after computing it
            rows[i] = dict.fromkeys(COLUMNS)
            rows[i].update(file=label, status="failed", kind=input_kind(f),
                           error=f"{d}: {reason}; use --force to replace it")
        else:
            todo.append(i)
    if todo:
        run = [tasks[i] for i in todo]
        if scheduler is not None:
            stream = _run_dask(run, params, force, scheduler, vtp, use_normals)
        else:
            stream = _run_local(run, params, force, min(jobs or os.cpu_count() or 1, len(run)),
                                vtp, use_normals)
        started = time.time()
        t0 = time.perf_counter()
        done = failed = 0
        try:
            for j, row in stream:
                rows[todo[j]] = row
                done += 1
                failed += row["status"] != "ok"
                if progress:
                    progress(done, len(todo), failed, time.perf_counter() - t0, row)
        except KeyboardInterrupt:
            # an interrupt outside the stream (in progress) leaves it open: stop its
            # workers before looking at what they wrote
            close = getattr(stream, "close", None)
            if close is not None:
                close()
            # what finished keeps its outputs and its rows; the rest was never written. A
            # mesh whose outputs were in place before its worker's answer came back gets
            # its row from its own summary.
            for i in todo:
                if rows[i] is None:
                    rows[i] = _finished_row(Path(tasks[i][1]), tasks[i][2], started)
            # a mesh started in a folder without outputs and not finished has no row
            # (an earlier one would describe outputs that are not there) and no outputs:
            # a worker stopped while moving its files into place leaves some without
            # summary.json, which a rerun would refuse
            unfinished = [i for i in todo if rows[i] is None and not force]
            for i in unfinished:
                _remove_unfinished(Path(tasks[i][1]), input_kind(tasks[i][0]) == CLOUD)
            write_summary(_merged(rows, tasks, earlier, [tasks[i][2] for i in unfinished]),
                          out / SUMMARY_NAME)
            for i in todo:
                for stage in Path(tasks[i][1]).glob(".voroskel-*"):
                    shutil.rmtree(stage, ignore_errors=True)
            raise
    write_summary(_merged(rows, tasks, earlier), out / SUMMARY_NAME)
    return [r for r in rows if r is not None]


def run_batch_command(args: argparse.Namespace) -> int:
    """``voroskel batch``: returns 0 if every input succeeded or was skipped, else 1."""
    from voroskel.cli import progress as display

    params = Params.from_namespace(args)
    bar = display.batch(sys.stderr, 0, args.quiet)
    try:
        rows = run_batch(args.folder, args.output, params, jobs=args.jobs,
                         scheduler=args.scheduler, progress=bar, force=args.force,
                         warn=lambda m: print(f"voroskel: {m}", file=sys.stderr),
                         vtp=args.vtp, use_normals=args.use_normals)
    finally:
        if bar is not None:
            bar.close()
    count = {s: sum(r["status"] == s for r in rows) for s in ("ok", "skipped", "failed")}
    for r in rows:
        if r["status"] == "failed":
            print(f"voroskel: failed: {r['file']}: {r['error']}", file=sys.stderr)
    if args.quiet:  # errors only: the failures above, the rest is in the summary
        return 1 if count["failed"] else 0
    warned = sum(1 for r in rows if r.get("warnings") not in (None, "", 0, "0"))
    clouds = sum(r.get("kind") == CLOUD for r in rows)
    line = counted(len(rows), "mesh", "meshes")
    if clouds:  # a folder of meshes keeps its line
        line = (f"{counted(len(rows), 'input')} ({counted(len(rows) - clouds, 'mesh', 'meshes')}"
                f", {counted(clouds, 'point cloud')})")
    line += f": {count['ok']} ok"
    if count["skipped"]:
        line += f", {count['skipped']} skipped (finished by an earlier run)"
    line += f", {count['failed']} failed"
    if warned:
        line += f"; {warned} with warnings (see the warnings column)"
    print(f"{line}; summary in {Path(args.output) / SUMMARY_NAME}")
    return 1 if count["failed"] else 0


def register(sub: Any) -> None:
    """Add the ``batch`` command to the subparsers of ``voroskel``."""
    p = sub.add_parser(
        "batch", help="run the method on every mesh and point cloud of a folder, in parallel",
        description="Run the whole method on every .obj/.off/.ply/.stl (and, with the "
        "'scenes' extra, .gltf/.glb/.3mf) file and every point cloud (.xyz/.pts/.npy, .ply "
        "without faces) under DIR "
        "(recursively; hidden files skipped) in parallel worker processes, writing each "
        "input's outputs to OUTDIR/<relative path without suffix>/ and one row per input "
        f"to OUTDIR/{SUMMARY_NAME}. A failing mesh is reported and the batch goes on. "
        "A rerun skips the meshes whose folder holds a finished result of the same "
        "parameters and input (after a Ctrl-C it does only what is left); --force "
        "recomputes them. Exit status: 0 all ok or skipped, 1 some failed, 2 DIR missing "
        "or without meshes.",
    )
    p.add_argument("folder", metavar="DIR",
                   help="folder of meshes and point clouds (searched recursively)")
    p.add_argument("-o", "--output", metavar="OUTDIR", required=True,
                   help="output folder (created if missing)")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on the Dask distributed cluster of this scheduler "
                   "(e.g. tcp://host:8786) instead of local processes")
    p.add_argument("--use-normals", action="store_true",
                   help="point clouds: orient the normals by the normals stored in each "
                   "file (as extract --use-normals); meshes ignore it")
    add_output_options(p)
    add_common_options(p)
    p.set_defaults(func=run_batch_command)
