"""Running one call in a forked child process, its numpy results handed back in memory.

TetGen (through ``tetgenpy``) holds Python's interpreter lock for the whole
tetrahedralization, so no other thread of the process runs meanwhile. The robust
method has a second core's worth of work that needs no Delaunay (its detectors): run
in a forked child, the tetrahedralization leaves the parent's threads free.

The child inherits the parent's memory (copy-on-write: the points are not copied),
makes the call and writes its result into an anonymous in-memory file (``memfd``),
pickled with its arrays out of band; the parent maps that file and the arrays are
views of it (no copy). An exception raised in the child is raised again in the
parent; a child killed by a signal gives a :class:`ChildProcessError` naming it, or a
:class:`MemoryError` for ``SIGKILL`` (what the kernel's out-of-memory killer sends).

The child writes nothing to the terminal (its output goes to ``/dev/null``) and exits
without any of the parent's clean-up (``atexit`` handlers, buffered output). Linux only
(``fork`` and ``memfd_create``); :func:`available` says whether it can be used, and
callers run the call in process otherwise.
"""

from __future__ import annotations

import ctypes  # here, not in the child: it imports nothing (see start)
import mmap
import os
import pickle
import signal
import struct
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: Offset alignment of the arrays in the result file (a cache line).
_ALIGN = 64
#: The result file's head: the length of the pickle, the number of buffers.
_HEAD = struct.Struct("<QQ")
#: prctl option asking the kernel to signal the child when its parent dies.
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class ChildInfo:
    """What the child process used.

    Attributes
    ----------
    seconds : float
        Wall time of the call in the child.
    peak_extra_bytes : int
        The child's own memory at its peak, beyond the pages it still shares with the
        parent (those are counted in the parent): the larger of its private pages at
        the end of the call and its peak resident size above that at the fork. Added
        to the parent's peak, it bounds the two processes' peak together from above.
    """

    seconds: float
    peak_extra_bytes: int


def available() -> bool:
    """True on Linux, where :func:`call` forks (otherwise callers run in process)."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and hasattr(os, "memfd_create"))


def call(fn: Callable[..., Any], *args: Any) -> tuple[Any, ChildInfo]:
    """``fn(*args)`` computed in a forked child process (:func:`start`, then wait).

    Returns
    -------
    result
        ``fn(*args)``; its arrays are writable views of shared memory.
    info : ChildInfo

    Raises
    ------
    Exception
        Whatever ``fn`` raised in the child.
    ChildProcessError
        If the child died without a result.
    MemoryError
        If it was killed by ``SIGKILL``, as the out-of-memory killer does.
    """
    with start(fn, *args) as job:
        return job.result()


def start(fn: Callable[..., Any], *args: Any) -> Job:
    """Start ``fn(*args)`` in a forked child process and return at once.

    The child gets a copy of the calling thread only, so it must not wait for a lock
    another thread held at the fork: ``fn`` must import nothing (import its modules
    first) and take no lock a thread of the caller's may hold. The child's own steps
    import nothing and write to new streams.

    Parameters
    ----------
    fn : callable
        Its result must pickle (numpy arrays, dataclasses of them, numbers).
    *args
        Inherited by the child as they are (not pickled).

    Returns
    -------
    Job
        Its :meth:`Job.result` waits for the child; use it as a context manager (or
        call :meth:`Job.close`) so that a child nobody waits for is ended.

    Raises
    ------
    OSError
        If the system refuses the fork, or the process ignores ``SIGCHLD`` (its
        children are reaped unseen): run the call in process then.
    """
    if signal.getsignal(signal.SIGCHLD) == signal.SIG_IGN:
        raise OSError("SIGCHLD is ignored: the child would be reaped before its result "
                      "could be waited for")
    fd = os.memfd_create("voroskel-result", os.MFD_CLOEXEC)
    try:
        for stream in (sys.stdout, sys.stderr):  # None without a console
            if stream is not None:
                stream.flush()
        parent = os.getpid()
        with warnings.catch_warnings():
            # Python >= 3.12 warns when other threads exist (a progress display, the BLAS
            # library's workers): the child runs only fn and never takes their locks
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
    except BaseException:
        os.close(fd)
        raise
    if pid == 0:  # the child: never returns
        _child(fd, parent, fn, args)
    return Job(pid, fd, getattr(fn, "__name__", "the call"))


class Job:
    """A child process started by :func:`start`."""

    def __init__(self, pid: int, fd: int, name: str) -> None:
        self.pid, self.fd, self.name = pid, fd, name

    def result(self) -> tuple[Any, ChildInfo]:
        """Wait for the child; its result and what it used (see :func:`call`)."""
        if self.fd < 0:
            raise RuntimeError("the job's result was already taken or it was closed")
        status: int | None
        try:
            _, status = os.waitpid(self.pid, 0)
        except ChildProcessError:  # reaped by a SIGCHLD handler of the caller's
            status = None  # the result file says whether the child finished
        except BaseException:  # interrupted (Ctrl-C): the child goes too
            self.close()
            raise
        try:
            return _result(self.fd, status, self.name)
        finally:
            os.close(self.fd)
            self.fd = -1

    def close(self) -> None:
        """End the child if its result was not taken (nothing if it was)."""
        if self.fd < 0:
            return
        _kill(self.pid)
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> Job:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except (ProcessLookupError, ChildProcessError):
        pass


def _result(fd: int, status: int | None, name: str) -> tuple[Any, ChildInfo]:
    """The child's pickled ``(ok, value, info)``, its arrays mapped from ``fd``
    (``status`` None: unknown, the child was reaped by someone else)."""
    size = os.fstat(fd).st_size
    mm = mmap.mmap(fd, size) if size >= _HEAD.size else None
    # the head is written last: a zero length there is a child that did not finish
    n_pickle, n_buffers = _HEAD.unpack_from(mm, 0) if mm is not None else (0, 0)
    if status is not None and os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        message = (f"the child process running {name} was killed by signal {sig} "
                   f"({signal.Signals(sig).name}) before giving its result")
        if sig == signal.SIGKILL:  # what the kernel's out-of-memory killer sends
            raise MemoryError(message + " (out of memory?)")
        raise ChildProcessError(message)
    if n_pickle == 0 or (status is not None and os.waitstatus_to_exitcode(status) != 0):
        how = ("ended" if status is None
               else f"exited with status {os.waitstatus_to_exitcode(status)}")
        raise ChildProcessError(f"the child process running {name} {how} before giving "
                                "its result")
    assert mm is not None
    table = struct.unpack_from(f"<{2 * n_buffers}Q", mm, _HEAD.size)
    start = _HEAD.size + 16 * n_buffers
    view = memoryview(mm)
    buffers = [view[table[2 * i]: table[2 * i] + table[2 * i + 1]] for i in range(n_buffers)]
    ok, value, info = pickle.loads(view[start: start + n_pickle], buffers=buffers)
    del view, buffers  # the arrays hold their own views: mm lives as long as they do
    if not ok:
        raise value
    return value, info


def _child(fd: int, parent: int, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
    """Run ``fn`` and write its pickled result into ``fd``; exit without cleanup."""
    code = 0
    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C ends the child at once
        _die_with_parent(parent)
        _quiet_streams()
        _release_free_heap()
        _reset_peak()
        rss0 = _status_kb("VmRSS")
        t0 = time.perf_counter()
        try:
            out: tuple[bool, Any] = (True, fn(*args))
        except Exception as exc:  # raised again in the parent
            out = (False, exc)
        info = ChildInfo(seconds=time.perf_counter() - t0,
                         peak_extra_bytes=1024 * max(_private_kb(), _status_kb("VmHWM") - rss0))
        _write(fd, (*out, info))
    except BaseException:  # nothing of the parent's (atexit, buffered output) may run
        code = 1
    finally:
        os._exit(code)


def _write(fd: int, obj: Any) -> None:
    """``obj`` pickled (protocol 5) with its buffers out of band, each at an aligned offset."""
    raws: list[memoryview] = []
    try:
        data = pickle.dumps(obj, protocol=5, buffer_callback=lambda b: raws.append(b.raw()))
    except Exception as exc:  # keep the message of an unpicklable exception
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
    for i, raw in enumerate(raws):
        _pwrite_all(fd, raw, table[2 * i])
    # the head last: until it is written the file reads as no result
    head = _HEAD.pack(len(data), len(raws)) + struct.pack(f"<{len(table)}Q", *table)
    _pwrite_all(fd, head + data, 0)


def _aligned(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def _pwrite_all(fd: int, data: bytes | memoryview, offset: int) -> None:
    view = memoryview(data).cast("B")
    while len(view):
        n = os.pwrite(fd, view, offset)
        view, offset = view[n:], offset + n


def _status_kb(field: str) -> int:
    """A ``kB`` field of ``/proc/self/status`` (0 if absent)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _quiet_streams() -> None:
    """Send the child's output (Python's and C's) to ``/dev/null``, through new stream
    objects: the parent's may be locked by a thread the child does not have."""
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    os.close(null)
    sys.stdout = sys.stderr = open(1, "w", closefd=False)  # lives until _exit


def _release_free_heap() -> None:
    """Give back the free part of the heap inherited from the parent (glibc).

    Otherwise the call reuses it, and every page it writes there is copied from the
    parent's, which is slower than a fresh page and doubles it in memory.
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def _reset_peak() -> None:
    """Start the peak resident size (``VmHWM``) afresh, after :func:`_release_free_heap`:
    the child's peak so far is the resident size it had at the fork, the parent's freed
    heap included, which it has just given back."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def _private_kb() -> int:
    """Memory only this process maps (``/proc/self/smaps_rollup``; 0 if absent).

    It counts the copies of pages the child wrote that it had shared with the parent
    (freed memory of the parent's heap reused), which the resident size does not: the
    page was resident before the copy and is after. Freed memory stays in the heap of
    a process that reuses it (:mod:`voroskel._native.allocator`), so at the end of the call
    this is the call's peak.
    """
    total = 0
    try:
        with open("/proc/self/smaps_rollup") as f:
            for line in f:
                if line.startswith(("Private_Clean:", "Private_Dirty:")):
                    total += int(line.split()[1])
    except OSError:
        pass
    return total


def _die_with_parent(parent: int) -> None:
    """Ask for SIGKILL when the parent dies (no orphan keeps computing)."""
    try:
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
