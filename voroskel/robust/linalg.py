"""Small dense linear algebra, batched over many tiny systems, in plain array arithmetic.

The robust detectors solve thousands of 5 x 5 and 6 x 6 least-squares systems and
decompose thousands of symmetric 3 x 3 tensors. LAPACK (``np.linalg.solve``, ``inv``,
``eigh``) would do it, but through OpenBLAS, which picks processor-specific kernels at
start-up: the same input then rounds differently on different machines, and a
thresholded decision downstream can flip (measured: ``OPENBLAS_CORETYPE=Haswell`` and
``Prescott`` gave different crease lines on the same mesh). Here every result is a fixed
sequence of additions, multiplications, divisions and square roots over arrays, the
same on every machine, and vectorized over the batch, which is also faster for systems
this small.

Conventions
-----------
* The batch axis is **last**: matrices are ``(d, d, c)``, right-hand sides
  ``(d, r, c)``, so every scalar step of the algorithm is one operation on ``(c,)`` or
  ``(r, c)`` arrays. Callers with the batch first pass ``np.moveaxis`` views.
* Symmetric 3 x 3 tensors are ``(c, 6)`` rows of their components
  ``xx, yy, zz, xy, xz, yz``.
"""

from __future__ import annotations

import numpy as np


def solve_spd(M: np.ndarray, B: np.ndarray, reg: np.ndarray | float) -> np.ndarray:
    """Solve the symmetric positive semi-definite systems ``(M + reg I) x = b``.

    A Cholesky factorization written out entry by entry over the batch; ``reg`` (per
    system, or one number) is added to the diagonal and is also the floor of every
    pivot, so singular systems stay finite.

    Parameters
    ----------
    M : (d, d, c) float array
        Only the lower triangle is read.
    B : (d, r, c) float array
    reg : (c,) float array or float
        Non-negative.

    Returns
    -------
    (d, r, c) float array

    Examples
    --------
    >>> M = np.array([[4.0, 2.0], [2.0, 3.0]])[:, :, None]
    >>> x = solve_spd(M, np.array([[2.0], [1.0]])[:, :, None], 0.0)
    >>> np.allclose(x[:, 0, 0], [0.5, 0.0])
    True
    """
    d = M.shape[0]
    reg = np.asarray(reg, dtype=np.float64) + 1e-300  # a zero matrix still divides
    L: list[list[np.ndarray]] = [[M[0, 0]] * d for _ in range(d)]
    inv: list[np.ndarray] = [reg] * d
    for a in range(d):
        for b in range(a + 1):
            s = M[a, b] + reg if a == b else M[a, b]
            for k in range(b):
                s = s - L[a][k] * L[b][k]
            if a == b:
                L[a][a] = np.sqrt(np.maximum(s, reg))
                inv[a] = 1.0 / L[a][a]
            else:
                L[a][b] = s * inv[b]
    y: list[np.ndarray] = [B[0]] * d
    for a in range(d):  # forward: L y = b
        s = B[a]
        for k in range(a):
            s = s - L[a][k] * y[k]
        y[a] = s * inv[a]
    x: list[np.ndarray] = [B[0]] * d
    for a in range(d - 1, -1, -1):  # backward: L^T x = y
        s = y[a]
        for k in range(a + 1, d):
            s = s - L[k][a] * x[k]
        x[a] = s * inv[a]
    return np.stack(x)


def sym3_eigenvalues(S: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues of symmetric 3 x 3 tensors, in closed form.

    The trigonometric solution of the characteristic cubic (Smith 1961). Its error is
    about ``1e-8`` of the largest eigenvalue where two eigenvalues nearly coincide, and
    near rounding elsewhere.

    Parameters
    ----------
    S : (c, 6) float array
        Components xx, yy, zz, xy, xz, yz.

    Returns
    -------
    (c, 3) float array
    """
    a, b, c, d, e, f = S.T
    q = (a + b + c) / 3.0
    a, b, c = a - q, b - q, c - q
    p = np.sqrt((a * a + b * b + c * c + 2.0 * (d * d + e * e + f * f)) / 6.0)
    safe = np.where(p > 0, p, 1.0)
    a, b, c, d, e, f = a / safe, b / safe, c / safe, d / safe, e / safe, f / safe
    half_det = 0.5 * (a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e))
    phi = np.arccos(np.clip(half_det, -1.0, 1.0)) / 3.0
    top = q + 2.0 * p * np.cos(phi)
    low = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.stack([low, 3.0 * q - low - top, top], axis=1)


def sym3_eigenvector(S: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Unit eigenvectors of symmetric 3 x 3 tensors for simple eigenvalues ``lam``.

    ``S - lam I`` has rank two: its rows span the plane orthogonal to the eigenvector,
    and the longest cross product of two of them is the most accurate normal to it.

    Parameters
    ----------
    S : (c, 6) float array
        Components xx, yy, zz, xy, xz, yz.
    lam : (c,) float array

    Returns
    -------
    (c, 3) float array
        Sign arbitrary; zero where ``S - lam I`` vanishes (no direction is defined).
    """
    a, b, c, d, e, f = S.T
    r0 = np.stack([a - lam, d, e], axis=1)
    r1 = np.stack([d, b - lam, f], axis=1)
    r2 = np.stack([e, f, c - lam], axis=1)
    cand = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=1)
    norm2 = np.einsum("nkc,nkc->nk", cand, cand)
    pick = np.argmax(norm2, axis=1)  # ties: the first candidate, the same everywhere
    rows = np.arange(len(S))
    best = norm2[rows, pick]
    scale = np.where(best > 0, 1.0 / np.sqrt(np.where(best > 0, best, 1.0)), 0.0)
    return cand[rows, pick] * scale[:, None]


def outer6(u: np.ndarray) -> np.ndarray:
    """(c, 3) vectors -> (c, 6) components of ``u u^T``."""
    x, y, z = u.T
    return np.stack([x * x, y * y, z * z, x * y, x * z, y * z], axis=1)
