"""``voroskel batch``: the whole method on every mesh of a folder, in parallel.

Every ``.obj``, ``.off``, ``.ply`` and ``.stl`` file (suffix in any case) under the
folder, *recursively*, is one task; hidden files and folders (name starting with
``.``) and anything inside the output folder are skipped. Each task runs
:func:`voroskel.extract` and :func:`voroskel.write_outputs` into
``OUTDIR/<relative path without suffix>/`` (when two files differ only by suffix,
e.g. ``a.obj`` and ``a.off``, their folders keep the suffix: ``a_obj/``, ``a_off/``).

The tasks run in worker processes of this machine
(:class:`concurrent.futures.ProcessPoolExecutor`, one per CPU by default) or, with a
scheduler address, on a Dask distributed cluster (one task per mesh; the workers
need voroskel installed). A failing mesh never stops the batch: its row of
``OUTDIR/batch_summary.csv`` says ``failed`` with a one-line error.

``batch_summary.csv`` columns: ``file`` (path relative to the folder), ``status``
(``ok`` / ``failed``), ``error``, ``vertices`` (after subdivision),
``subdivision_rounds``, ``ridge_edges``, ``ravine_edges``, ``seconds`` (wall time of
the task, reading to writing). Rows are in file order.

Exit status of the command: 0 when every mesh succeeded, 1 when some failed, 2 when
the folder is missing or holds no mesh.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from voroskel.cli.options import add_common_options
from voroskel.errors import InputError, VoroskelError
from voroskel.mesh.read import SUPPORTED_SUFFIXES
from voroskel.mesh.write import atomic_write
from voroskel.params import Params

SUMMARY_NAME = "batch_summary.csv"
COLUMNS = ("file", "status", "error", "vertices", "subdivision_rounds", "ridge_edges",
           "ravine_edges", "seconds")

#: ``progress(done, total, failed, elapsed_seconds, row)``, called after each mesh.
BatchProgress = Callable[[int, int, int, float, dict[str, Any]], None]


def is_result_folder(folder: Path) -> bool:
    """True when ``folder`` holds a ``summary.json`` written by voroskel."""
    import json

    summary = folder / "summary.json"
    if not summary.is_file():
        return False
    try:
        return "voroskel_version" in json.loads(summary.read_text())
    except (OSError, ValueError, TypeError):
        return False


def find_meshes(folder: str | os.PathLike[str],
                exclude: str | os.PathLike[str] | None = None,
                skipped: list[Path] | None = None) -> list[Path]:
    """Every mesh file under ``folder``, recursively, sorted.

    Folders holding a voroskel result (:func:`is_result_folder`: the ``surface.ply``,
    skeletons and polylines of an earlier ``extract``) are not meshes to process and
    are skipped with everything below them.

    Parameters
    ----------
    folder : path-like
    exclude : path-like, optional
        A folder whose contents are skipped (the output folder).
    skipped : list, optional
        Receives the result folders that were skipped.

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
    known: dict[Path, bool] = {}  # folder -> holds a result (each summary read once)
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part.startswith(".") for part in rel.parts):
            continue
        if p.suffix.lower() not in SUPPORTED_SUFFIXES or not p.is_file():
            continue
        if skip is not None and p.resolve().is_relative_to(skip):
            continue
        held = [d for d in (p.parent, *p.parent.parents) if d.is_relative_to(root)]
        for d in held:
            if d not in known:
                known[d] = is_result_folder(d)
        result = next((d for d in held if known[d]), None)
        if result is not None:
            results.add(result)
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


def process_mesh(path: str, outdir: str, params: Params, force: bool = False,
                 label: str | None = None) -> dict[str, Any]:
    """Extract one mesh and write its outputs; never raises for a bad mesh.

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

    Returns
    -------
    dict
        A row of :data:`COLUMNS`: ``status`` is ``'ok'`` or ``'failed'`` with ``error``
        the one-line reason; the counts are None for a failed mesh.
    """
    from voroskel.output import write_outputs
    from voroskel.pipeline import extract

    t0 = time.perf_counter()
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(file=label or path, status="failed", error="")
    try:
        result = extract(path, params)
        write_outputs(result, outdir, force=force, inputs=(path,))
        s = result.summary()
        row.update(status="ok", vertices=s["mesh"]["vertices"],
                   subdivision_rounds=s["mesh"]["subdivision_rounds"],
                   ridge_edges=s["features"]["ridge_edges"],
                   ravine_edges=s["features"]["ravine_edges"])
    except MemoryError:
        row["error"] = "out of memory"
    except Exception as exc:
        row["error"] = _one_line(exc)
    row["seconds"] = round(time.perf_counter() - t0, 3)
    return row


def _failed(label: str, exc: BaseException) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(file=label, status="failed", error=f"worker lost: {_one_line(exc)}")
    return row


def _run_local(tasks: list[tuple[str, str, str]], params: Params, force: bool,
               jobs: int) -> Iterable[tuple[int, dict[str, Any]]]:
    import multiprocessing
    from concurrent.futures import as_completed

    # spawn: no fork of a parent that may hold threads (numpy, the circumcenter pool);
    # the workers ignore Ctrl-C, which only the parent handles
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_ignore_sigint)
    try:
        futures = {pool.submit(process_mesh, p, o, params, force, lab): i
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
    import json

    summary = outdir / "summary.json"
    try:
        if summary.stat().st_mtime < since:
            return None
        s = json.loads(summary.read_text(encoding="utf-8"))
        row: dict[str, Any] = dict.fromkeys(COLUMNS)
        row.update(file=label, status="ok", error="", vertices=s["mesh"]["vertices"],
                   subdivision_rounds=s["mesh"]["subdivision_rounds"],
                   ridge_edges=s["features"]["ridge_edges"],
                   ravine_edges=s["features"]["ravine_edges"])
        return row
    except (OSError, ValueError, KeyError, TypeError):
        return None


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
              scheduler: Any) -> Iterable[tuple[int, dict[str, Any]]]:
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
        futures = [client.submit(process_mesh, p, o, params, force, lab, pure=False)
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
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def run_batch(
    folder: str | os.PathLike[str],
    outdir: str | os.PathLike[str],
    params: Params | None = None,
    jobs: int | None = None,
    scheduler: Any = None,
    progress: BatchProgress | None = None,
    force: bool = False,
    warn: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the method on every mesh of ``folder`` and write ``batch_summary.csv``.

    On Ctrl-C the queued meshes are cancelled and the running ones stopped at once;
    the finished ones keep their outputs and their rows in ``batch_summary.csv``, and
    the ``KeyboardInterrupt`` goes on to the caller.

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
        :data:`BatchProgress`, called after each mesh.
    force : bool
        Replace existing outputs (without it a mesh whose folder holds outputs fails).
    warn : callable, optional
        Gets one line for every folder skipped because it holds a voroskel result.

    Returns
    -------
    list of dict
        One row per mesh in file order (see :data:`COLUMNS`).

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
            warn(f"skipped {d}: it holds a voroskel result, not meshes to process")
    if not files:
        raise InputError(f"{root}: no mesh files ({', '.join(SUPPORTED_SUFFIXES)}) found")
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    out.mkdir(parents=True, exist_ok=True)
    dirs = output_dirs(files, root, out)
    tasks = [(str(f), str(d), f.relative_to(root).as_posix())
             for f, d in zip(files, dirs, strict=True)]
    if scheduler is not None:
        stream = _run_dask(tasks, params, force, scheduler)
    else:
        n = min(jobs or os.cpu_count() or 1, len(tasks))
        stream = _run_local(tasks, params, force, n)
    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    started = time.time()
    t0 = time.perf_counter()
    done = failed = 0
    try:
        for i, row in stream:
            rows[i] = row
            done += 1
            failed += row["status"] != "ok"
            if progress:
                progress(done, len(tasks), failed, time.perf_counter() - t0, row)
    except KeyboardInterrupt:
        # what finished keeps its outputs and its rows; the rest was never written. A
        # mesh whose outputs were in place before its worker's answer came back gets
        # its row from its own summary.
        for i, (_, d, label) in enumerate(tasks):
            if rows[i] is None:
                rows[i] = _finished_row(Path(d), label, started)
        write_summary([r for r in rows if r is not None], out / SUMMARY_NAME)
        for d in dirs:
            for stage in Path(d).glob(".voroskel-*"):
                shutil.rmtree(stage, ignore_errors=True)
        raise
    final = [r for r in rows if r is not None]
    write_summary(final, out / SUMMARY_NAME)
    return final


def run_batch_command(args: argparse.Namespace) -> int:
    """``voroskel batch``: returns 0 if every mesh succeeded, 1 if some failed."""
    from voroskel.cli import progress as display

    params = Params.from_namespace(args)
    bar = display.batch(sys.stderr, 0, args.quiet)
    try:
        rows = run_batch(args.folder, args.output, params, jobs=args.jobs,
                         scheduler=args.scheduler, progress=bar, force=args.force,
                         warn=lambda m: print(f"voroskel: {m}", file=sys.stderr))
    finally:
        if bar is not None:
            bar.close()
    bad = [r for r in rows if r["status"] != "ok"]
    for r in bad:
        print(f"voroskel: failed: {r['file']}: {r['error']}", file=sys.stderr)
    print(f"{len(rows)} meshes: {len(rows) - len(bad)} ok, {len(bad)} failed; "
          f"summary in {Path(args.output) / SUMMARY_NAME}")
    return 1 if bad else 0


def register(sub: Any) -> None:
    """Add the ``batch`` command to the subparsers of ``voroskel``."""
    p = sub.add_parser(
        "batch", help="run the method on every mesh of a folder, in parallel",
        description="Run the whole method on every .obj/.off/.ply/.stl file under DIR "
        "(recursively; hidden files skipped) in parallel worker processes, writing each "
        "mesh's outputs to OUTDIR/<relative path without suffix>/ and one row per mesh "
        f"to OUTDIR/{SUMMARY_NAME}. A failing mesh is reported and the batch goes on. "
        "Exit status: 0 all ok, 1 some failed, 2 DIR missing or without meshes.",
    )
    p.add_argument("folder", metavar="DIR", help="folder of meshes (searched recursively)")
    p.add_argument("-o", "--output", metavar="OUTDIR", required=True,
                   help="output folder (created if missing)")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on the Dask distributed cluster of this scheduler "
                   "(e.g. tcp://host:8786) instead of local processes")
    add_common_options(p)
    p.set_defaults(func=run_batch_command)
