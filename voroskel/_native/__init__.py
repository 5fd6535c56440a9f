"""What exists only for speed: the compiled kernels, and the Delaunay beside the detectors.

Nothing here changes an output beyond rounding. Every kernel is a Cython function
(``voroskel/_native/*.pyx``, built at install time where a C compiler is present) with
a numpy counterpart in the module that calls it; the numpy code is the readable
reference, and the tests check that the two agree within a relative 1e-9 and give the
same feature lines. Parameters reach a kernel as arguments, never as constants of its
own.

A caller asks for a compiled module by name and falls back to its numpy code when it
gets None::

    mod = _native.compiled("_mesh")
    out = mod.halfedge_twins(...) if mod is not None else _halfedge_twins_numpy(...)

``VOROSKEL_KERNELS=0`` in the environment, or :func:`use_compiled` (False) in the
process, makes every caller take its numpy code.
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from types import ModuleType

_enabled = os.environ.get("VOROSKEL_KERNELS", "1") != "0"
_cache: dict[str, ModuleType | None] = {}


def _load(name: str) -> ModuleType | None:
    if name not in _cache:
        try:
            _cache[name] = importlib.import_module(f"voroskel._native.{name}")
        except ImportError:  # not built (no compiler at install time)
            _cache[name] = None
    return _cache[name]


def compiled(name: str) -> ModuleType | None:
    """The compiled module ``voroskel._native.<name>``, or None.

    None where it was not built or the compiled kernels are switched off
    (:func:`use_compiled`, ``VOROSKEL_KERNELS=0``): the caller then runs its numpy code.
    """
    return _load(name) if _enabled else None


def built(name: str) -> bool:
    """Whether ``voroskel._native.<name>`` was built (whether or not it is switched on)."""
    return _load(name) is not None


def enabled() -> bool:
    """Whether callers use the compiled kernels that were built."""
    return _enabled


@contextlib.contextmanager
def use_compiled(flag: bool) -> Iterator[None]:
    """Inside the ``with`` block, callers use the compiled kernels (True) or numpy (False).

    Process-wide (every thread), so that the comparison of both paths in one process
    covers the stages that run in threads; not meant for concurrent use.
    """
    global _enabled
    before, _enabled = _enabled, bool(flag)
    try:
        yield
    finally:
        _enabled = before
