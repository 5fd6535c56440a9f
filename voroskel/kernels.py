"""Optional compiled kernels for the loops numpy cannot do in one pass.

``voroskel._kernels`` is a small C extension built at install time where a C compiler
is present (``setup.py``; it is optional: without it, or with ``VOROSKEL_KERNELS=0``
in the environment, voroskel runs the numpy code that stays the reference). Each
kernel gives bit-identical results to its numpy counterpart, which the tests check.
"""

from __future__ import annotations

import os

import numpy as np

try:
    from voroskel import _kernels
except ImportError:  # a plain install without a compiler
    _kernels = None

#: Whether the compiled kernels are used (installed and not switched off).
AVAILABLE: bool = _kernels is not None and os.environ.get("VOROSKEL_KERNELS", "1") != "0"

_EMPTY = np.empty(0)


def farthest(
    n: int, tets: np.ndarray, radii: np.ndarray, side: int = 0,
    centers: np.ndarray | None = None, points: np.ndarray | None = None,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """Index of the incident tetrahedron of largest finite radius per point, -1 if none.

    Ties go to the lowest tetrahedron index. With ``side`` -1 (or +1) a tetrahedron
    counts for its corner ``v`` only where ``(c_t - v) . d_v`` is negative (positive),
    ``c_t`` its centre and ``d_v = directions[v]``: the compiled counterpart of
    :func:`voroskel.poles._farthest` with the masks of :func:`voroskel.poles._sides`.

    Parameters
    ----------
    n : int
        Number of points.
    tets : (m, 4) int array
    radii : (m,) float array
        Non-finite where a tetrahedron may not be chosen.
    side : {0, -1, 1}
    centers : (m, 3) float array, optional
        Needed when ``side`` is not 0, as are ``points`` and ``directions`` (n, 3).

    Returns
    -------
    (n,) int64 array
    """
    if _kernels is None:
        raise RuntimeError("voroskel._kernels is not built")
    best = np.full(n, -1, dtype=np.int64)
    args = [np.ascontiguousarray(tets, dtype=np.int32),
            np.ascontiguousarray(radii, dtype=np.float64), best]
    if side:
        if centers is None or points is None or directions is None:
            raise ValueError("a side test needs centers, points and directions")
        args += [np.ascontiguousarray(a, dtype=np.float64)
                 for a in (centers, points, directions)]
    else:
        args += [_EMPTY, _EMPTY, _EMPTY]
    _kernels.farthest(*args, int(np.sign(side)))
    return best
