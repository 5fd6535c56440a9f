"""The Delaunay tetrahedralization in a worker process, beside the caller's threads.

TetGen (through ``tetgenpy``) holds Python's interpreter lock for its whole run, so in
process no other thread moves meanwhile: the robust detectors, which need no Delaunay,
would wait for it. Here it runs in a new Python process (``python -m
voroskel._native.delaunay_worker``, spawned by :mod:`subprocess`, which execs: safe
with threads alive, unlike a fork of the caller), and the caller's threads keep the
other cores.

The points go to the worker and its arrays come back through anonymous in-memory files
(``memfd``, passed at the spawn): the points are written once, the result is pickled
with its arrays out of band and the caller's arrays are views of the mapped file (no
copy, no pickled array). The worker can be started before the points exist
(:func:`start`, then :meth:`Job.submit`), so that its start-up (Python, numpy and the
backend's imports, a few tenths of a second) overlaps the caller's reading of the mesh.
At the bunny after one Loop round (139k points) the points go in 1.3 ms and the 15 MB
of tetrahedra come back in about 10 ms; the robust method's whole run took 9-19 %
longer (median of 10-16 runs in turns, four series) with the Delaunay in process.

An exception raised in the worker is raised again in the caller; a worker killed by
``SIGKILL`` (what the out-of-memory killer sends) gives a :class:`MemoryError`, any other
death a :class:`ChildProcessError` with the end of what it wrote to its standard error.
The worker writes nothing to the terminal, ignores Ctrl-C (the caller ends it, through
:meth:`Job.close`) and is killed by the system when the thread that started it ends
(``PR_SET_PDEATHSIG``). Linux only (``memfd_create``); :func:`available` says whether it
can be used: callers run the Delaunay in process otherwise, or when spawning fails
(:class:`OSError`).
"""

from __future__ import annotations

import importlib
import mmap
import os
import pickle
import resource
import signal
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: The result file's head: the pickle's length, the number of buffers (the buffers'
#: offsets and lengths follow, then the pickle).
_HEAD = struct.Struct("<QQ")
#: Offset alignment of the buffers in the result file (a cache line).
_ALIGN = 64
#: prctl option asking the kernel to signal the worker when its parent dies.
_PR_SET_PDEATHSIG = 1
#: The worker's message once the result file is written.
_DONE = b"done\n"
#: The folder holding the caller's voroskel package: the worker's working directory,
#: so that ``-m`` imports the same package (its first import path is that directory).
_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class WorkerInfo:
    """What the worker used.

    Attributes
    ----------
    seconds : float
        Wall time of the tetrahedralization in the worker.
    peak_extra_bytes : int
        The worker's peak resident size (its own process: Python, numpy, the backend
        and its result), to add to the caller's peak for both processes' together.
    """

    seconds: float
    peak_extra_bytes: int


def available() -> bool:
    """True where the worker can run (Linux: ``memfd_create``, a Python executable)."""
    return (sys.platform.startswith("linux") and hasattr(os, "memfd_create")
            and bool(sys.executable))


def start(backend: str = "tetgen") -> Job:
    """Spawn a worker for ``backend`` (a key of :data:`voroskel.backends.BACKENDS`).

    It imports the backend and waits for :meth:`Job.submit`. Use the job as a context
    manager (or call :meth:`Job.close`) so that a worker nobody waits for is ended.

    Raises
    ------
    OSError
        If the system refuses the process (run the Delaunay in process then).
    """
    fds: list[int] = []
    log = tempfile.TemporaryFile()  # the worker's stderr: read only if it fails
    try:
        fds += [os.memfd_create("voroskel-points"), os.memfd_create("voroskel-result")]
        proc = subprocess.Popen(
            [sys.executable, "-m", "voroskel._native.delaunay_worker", str(fds[0]),
             str(fds[1]), str(os.getpid()), backend],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, pass_fds=fds,
            cwd=_ROOT)
    except BaseException:
        for fd in fds:
            os.close(fd)
        log.close()
        raise
    return Job(proc, fds[0], fds[1], log)


class Job:
    """A worker process from :func:`start`."""

    def __init__(self, proc: subprocess.Popen[bytes], points_fd: int, result_fd: int,
                 log: Any) -> None:
        self.proc, self.points_fd, self.result_fd, self.log = proc, points_fd, result_fd, log
        self.pid = proc.pid
        self._submitted = False

    def submit(self, points: np.ndarray) -> Job:
        """Hand the worker its (n, 3) points and return at once; returns the job."""
        if self._submitted or self.result_fd < 0:
            raise RuntimeError("the worker already has its points or was closed")
        P = np.ascontiguousarray(points, dtype=np.float64)
        if P.ndim != 2 or P.shape[1] != 3:
            raise ValueError(f"points must be (n, 3), got {P.shape}")
        _pwrite_all(self.points_fd, memoryview(P).cast("B"), 0)
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(struct.pack("<Q", len(P)))
            self.proc.stdin.close()
        except BrokenPipeError:  # it died already: result() says how
            pass
        self._submitted = True
        return self

    def result(self) -> tuple[Any, WorkerInfo]:
        """Wait for the worker: its Tetrahedralization and what it used.

        Raises
        ------
        Exception
            Whatever the Delaunay raised in the worker (its type and message).
        MemoryError
            If the worker was killed by ``SIGKILL``, as the out-of-memory killer does.
        ChildProcessError
            If it died otherwise before giving its result.
        """
        if not self._submitted or self.result_fd < 0:
            raise RuntimeError("submit the points first; a result is taken once")
        assert self.proc.stdout is not None
        try:
            done = self.proc.stdout.read() == _DONE  # until the worker closes it
            status = self.proc.wait()
        except BaseException:  # interrupted (Ctrl-C): the worker goes too
            self.close()
            raise
        try:
            if not done or status != 0:
                raise self._death(status)
            ok, value, info = _load(self.result_fd)
        finally:
            self._release()
        if not ok:
            raise value
        return value, info

    def _death(self, status: int) -> Exception:
        what = f"the Delaunay worker process (pid {self.pid})"
        if status < 0:
            try:
                name = f" ({signal.Signals(-status).name})"
            except ValueError:  # a signal Python has no name for
                name = ""
            how = f"was killed by signal {-status}{name}"
        else:
            how = f"exited with status {status}"
        message = f"{what} {how} before giving its result"
        if status == -signal.SIGKILL:  # what the out-of-memory killer sends
            return MemoryError(message + " (out of memory?)")
        self.log.seek(0)
        tail = self.log.read()[-2000:].decode(errors="replace").strip()
        return ChildProcessError(message + (f"; it wrote:\n{tail}" if tail else ""))

    def close(self) -> None:
        """End the worker if its result was not taken (nothing if it was)."""
        if self.result_fd < 0:
            return
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._release()

    def _release(self) -> None:
        for f in (self.proc.stdin, self.proc.stdout):
            if f is not None and not f.closed:
                try:
                    f.close()
                except BrokenPipeError:
                    pass
        os.close(self.points_fd)
        os.close(self.result_fd)
        self.points_fd = self.result_fd = -1
        self.log.close()

    def __enter__(self) -> Job:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _load(fd: int) -> tuple[bool, Any, WorkerInfo]:
    """The worker's ``(ok, value, info)`` from its result file, arrays as views of it."""
    mm = mmap.mmap(fd, os.fstat(fd).st_size)
    n_pickle, n_buffers = _HEAD.unpack_from(mm, 0)
    table = struct.unpack_from(f"<{2 * n_buffers}Q", mm, _HEAD.size)
    at = _HEAD.size + 16 * n_buffers
    view = memoryview(mm)
    buffers = [view[table[2 * i]: table[2 * i] + table[2 * i + 1]] for i in range(n_buffers)]
    out = pickle.loads(view[at: at + n_pickle], buffers=buffers)
    del view, buffers  # the arrays keep their own views: the map lives as long as they do
    return out


def _dump(fd: int, obj: tuple[bool, Any, WorkerInfo]) -> None:
    """``obj`` pickled (protocol 5) into ``fd``, its buffers out of band and aligned."""
    raws: list[memoryview] = []
    try:
        data = pickle.dumps(obj, protocol=5, buffer_callback=lambda b: raws.append(b.raw()))
    except Exception as exc:  # an unpicklable exception: keep its message
        raws.clear()
        ok, value, info = obj
        why = (f"{type(value).__name__}: {value}" if not ok
               else f"its result cannot be pickled ({type(exc).__name__}: {exc})")
        data = pickle.dumps((False, RuntimeError(why), info), protocol=5)
    offset = _aligned(_HEAD.size + 16 * len(raws) + len(data))
    table = []
    for raw in raws:
        table += [offset, raw.nbytes]
        offset = _aligned(offset + raw.nbytes)
    head = _HEAD.pack(len(data), len(raws)) + struct.pack(f"<{len(table)}Q", *table)
    _pwrite_all(fd, head + data, 0)
    for i, raw in enumerate(raws):
        _pwrite_all(fd, raw, table[2 * i])


def _aligned(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def _pwrite_all(fd: int, data: bytes | memoryview, offset: int) -> None:
    view = memoryview(data).cast("B")
    while len(view):
        n = os.pwrite(fd, view, offset)
        view, offset = view[n:], offset + n


def _die_with_parent(parent: int) -> None:
    """Ask for SIGKILL when the parent dies; exit if it is gone already."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:
        os._exit(1)


def _serve(points_fd: int, result_fd: int, backend: str, done: Any) -> None:
    """The worker: wait for the points, tetrahedralize, write the result file."""
    from voroskel.backends import get_backend

    b = get_backend(backend)
    fn = b.load()
    for module in b.imports:  # the backend's imports before the points come
        importlib.import_module(module)
    head = sys.stdin.buffer.read(8)
    if len(head) < 8:  # the caller closed the job without points
        return
    (n,) = struct.unpack("<Q", head)
    points = np.empty((n, 3))
    buf, got = memoryview(points).cast("B"), 0
    while got < len(buf):
        got += os.preadv(points_fd, [buf[got:]], got) or _short_read()
    t0 = time.perf_counter()
    try:
        out: tuple[bool, Any] = (True, fn(points))
    except Exception as exc:  # raised again in the caller
        out = (False, exc)
    seconds = time.perf_counter() - t0
    peak = 1024 * resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux
    _dump(result_fd, (*out, WorkerInfo(seconds=seconds, peak_extra_bytes=peak)))
    done.write(_DONE)
    done.flush()


def _short_read() -> int:
    raise EOFError("the points file is shorter than its header says")


def main(argv: list[str]) -> None:
    """``python -m voroskel._native.delaunay_worker POINTS_FD RESULT_FD PARENT BACKEND``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's to handle
    _die_with_parent(int(argv[2]))
    # the protocol keeps its own copy of stdout; fd 1 (C code's prints too) goes to the
    # log, which the caller reads only if the worker fails
    done = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    _serve(int(argv[0]), int(argv[1]), argv[3], done)


if __name__ == "__main__":
    # through the package's module, so that what it pickles names that module
    from voroskel._native.delaunay_worker import main as _main

    _main(sys.argv[1:])
