"""Keep freed memory in the process for reuse (glibc's ``malloc``), for the command line.

The stages allocate and free arrays of tens to hundreds of megabytes. glibc gives each
allocation above 32 MB its own ``mmap`` and returns it on ``free``, so the next array
of that size starts again on fresh pages, and every fresh page costs a page fault. On
the virtual machines this was measured on (``analysis/results/benchmark.md``) those
faults are expensive: the bunny after one Loop round spent 0.5-1.0 s of its 2.3-3.2 s
in the kernel, the Igea head after two rounds 24 s of 47 s. With the settings here
(no ``mmap`` for large blocks, no trimming of the heap, one arena) freed memory is
reused: 0.12-0.17 s and 6.5 s of system time, 1.9-2.1 s and 34 s in all, the same
peak memory.

The memory is not given back to the system until the process ends, which suits a
command that runs one job and exits; :mod:`voroskel.cli` calls
:func:`reuse_freed_memory` before any work (a library user may call it too). Set
``VOROSKEL_SYSTEM_MALLOC=1`` to keep the system's behaviour.
"""

from __future__ import annotations

import ctypes
import os
import sys

# mallopt parameters, from glibc's malloc.h
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_M_ARENA_MAX = -8
#: The largest trim threshold mallopt takes (an int): a heap keeps up to 2 GB free.
_TRIM = 2**31 - 1

_done = False


def reuse_freed_memory() -> bool:
    """Tell glibc to keep freed memory for reuse; True if it took the settings.

    A no-op returning False off glibc (macOS, Windows, musl), with
    ``VOROSKEL_SYSTEM_MALLOC=1``, or when the user set glibc's own ``MALLOC_*``
    variables. Call it before any thread starts: the single-arena setting applies to
    threads created afterwards (the two skeletons run in two threads).
    """
    global _done
    if _done:
        return True
    if (not sys.platform.startswith("linux")
            or os.environ.get("VOROSKEL_SYSTEM_MALLOC", "0") not in ("", "0")
            or any(k.startswith("MALLOC_") for k in os.environ)):
        return False
    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):  # not glibc
            return False
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    # mallopt returns 1 on success; any refusal leaves the rest as the system has them
    _done = bool(mallopt(_M_ARENA_MAX, 1) and mallopt(_M_TRIM_THRESHOLD, _TRIM)
                 and mallopt(_M_MMAP_MAX, 0))
    return _done
