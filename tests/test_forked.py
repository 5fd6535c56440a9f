"""A call in a forked child process: its results, its errors, its end."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from voroskel._native import forked
from voroskel.errors import DegenerateInputError

pytestmark = pytest.mark.skipif(not forked.available(), reason="needs fork and memfd (Linux)")


def _arrays(n: int) -> dict[str, object]:
    rng = np.random.default_rng(n)
    return {"f": rng.normal(size=(n, 3)), "i": rng.integers(0, 9, size=(n, 4), dtype=np.int32),
            "empty": np.empty((0, 3), dtype=np.int64), "b": rng.random(n) < 0.5,
            "strided": rng.normal(size=(n, 6))[:, ::2], "n": n, "label": "x"}


def test_results_come_back_equal_and_writable() -> None:
    got, info = forked.call(_arrays, 1001)
    want = _arrays(1001)
    assert set(got) == set(want)
    for k, v in want.items():
        if isinstance(v, np.ndarray):
            assert got[k].dtype == v.dtype and got[k].shape == v.shape
            assert np.array_equal(got[k], v), k
        else:
            assert got[k] == v
    got["f"][0, 0] = 7.0  # a view of shared memory that the parent owns now
    assert got["f"][0, 0] == 7.0
    assert info.seconds >= 0


def test_arguments_are_inherited_not_copied_back() -> None:
    a = np.arange(10.0)

    def double_in_place(x: np.ndarray) -> float:
        x *= 2  # the child's copy
        return float(x.sum())

    total, _ = forked.call(double_in_place, a)
    assert total == 90.0
    assert np.array_equal(a, np.arange(10.0))  # the parent's is untouched


def _fail(kind: str) -> None:
    if kind == "input":
        raise DegenerateInputError("all vertices are coplanar: the points span no volume")
    if kind == "unpicklable":
        class Local(Exception):  # a class defined here cannot be pickled
            pass
        raise Local("a reason of its own")
    if kind == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if kind == "crash":
        os.kill(os.getpid(), signal.SIGSEGV)
    if kind == "exit":
        sys.exit(3)


def test_the_childs_exception_is_raised_in_the_parent() -> None:
    with pytest.raises(DegenerateInputError, match=r"^all vertices are coplanar"):
        forked.call(_fail, "input")


def test_an_unpicklable_exception_keeps_its_message() -> None:
    with pytest.raises(RuntimeError, match="Local: a reason of its own"):
        forked.call(_fail, "unpicklable")


@pytest.mark.parametrize("kind, error, words", [
    ("kill", MemoryError, r"was killed by signal 9 \(SIGKILL\) .*\(out of memory\?\)"),
    ("crash", ChildProcessError, r"was killed by signal 11 \(SIGSEGV\)"),
    ("exit", ChildProcessError, "exited with status 1"),
])
def test_a_child_that_dies_gives_a_clear_error(kind: str, error: type, words: str) -> None:
    with pytest.raises(error, match=f"^the child process running _fail {words}"):
        forked.call(_fail, kind)


def test_an_unpicklable_result_is_said() -> None:
    with pytest.raises(RuntimeError, match="result cannot be pickled"):
        forked.call(lambda: (lambda: 0))


def test_close_ends_a_child_whose_result_is_not_wanted() -> None:
    t0 = time.perf_counter()
    job = forked.start(time.sleep, 60)
    pid = job.pid
    job.close()
    assert time.perf_counter() - t0 < 10
    with pytest.raises(ChildProcessError):  # reaped: no zombie is left
        os.waitpid(pid, os.WNOHANG)
    with pytest.raises(RuntimeError, match="already taken or it was closed"):
        job.result()
    job.close()  # a second close does nothing


def test_the_child_exits_without_the_parents_cleanup(tmp_path) -> None:
    # a fresh interpreter whose exit handler and whose child both write to a log
    log = tmp_path / "log"
    script = (
        "import atexit, sys\n"
        "from voroskel._native import forked\n"
        f"log = {str(log)!r}\n"
        "atexit.register(lambda: open(log, 'a').write('cleanup\\n'))\n"
        "def child():\n"
        "    open(log, 'a').write('child\\n')\n"
        "    print('the child prints')\n"
        "    return 5\n"
        "print('before', end=' ')\n"
        "print(forked.call(child)[0])\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, env=env)
    assert out.stdout.split() == ["before", "5"]  # the child's print went nowhere
    assert log.read_text().split() == ["child", "cleanup"]  # the exit handler ran once


def _allocate(mb: int) -> int:
    a = np.ones(mb * 2**20 // 8)
    return int(a.sum())


def test_the_childs_own_memory_is_measured() -> None:
    _, small = forked.call(_allocate, 1)
    _, large = forked.call(_allocate, 96)
    # never below what the child allocated (the benchmark adds it to the parent's peak)
    assert large.peak_extra_bytes >= 96 * 2**20
    assert large.peak_extra_bytes - small.peak_extra_bytes >= 90 * 2**20
    assert small.peak_extra_bytes < 48 * 2**20


def test_the_parents_freed_heap_is_not_the_childs() -> None:
    # freed memory kept in the parent's heap is resident in the child at the fork; the
    # child gives it back first, and its peak must not count it
    from voroskel._native.allocator import reuse_freed_memory

    if not reuse_freed_memory():
        pytest.skip("glibc's malloc settings are not available here")
    big = np.ones(2**26)  # 512 MB, freed but kept in the heap
    big[::512] = 2.0
    del big
    _, info = forked.call(_allocate, 1)
    assert info.peak_extra_bytes < 48 * 2**20


def test_a_child_reaped_by_someone_else_still_gives_its_result() -> None:
    job = forked.start(_arrays, 50)
    os.waitpid(job.pid, 0)  # as a SIGCHLD handler of the caller's might
    got, _ = job.result()
    assert np.array_equal(got["f"], _arrays(50)["f"])
    job = forked.start(_fail, "exit")
    os.waitpid(job.pid, 0)
    with pytest.raises(ChildProcessError, match="running _fail ended before giving"):
        job.result()


def test_no_fork_where_children_are_reaped_unseen(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(signal, "getsignal", lambda s: signal.SIG_IGN)
    with pytest.raises(OSError, match="SIGCHLD is ignored"):
        forked.start(_arrays, 5)
