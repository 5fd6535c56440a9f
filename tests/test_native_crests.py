"""The compiled crest fits (voroskel/_native/_crests.pyx) against their numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from voroskel import _native
from voroskel.datasets import truth as truths
from voroskel.mesh.adjacency import Topology
from voroskel.params import CrestParams
from voroskel.robust import crests
from voroskel.robust.noise import estimate_noise

pytestmark = pytest.mark.skipif(not _native.built("_crests"), reason="kernels not built")


def fields(V: np.ndarray, F: np.ndarray, params: CrestParams
           ) -> tuple[crests.CrestField, crests.CrestField]:
    mesh = Topology.from_arrays(V, F)
    noise = estimate_noise(mesh)
    rho = crests.fit_radius(noise.sigma, noise.h_c, params)
    robust = float(np.hypot(noise.sigma, params.robust_floor * noise.h_c))
    out = []
    for flag in (True, False):
        with _native.use_compiled(flag):
            out.append(crests.crest_field(V, mesh.vertex_normals, cKDTree(V), rho, robust,
                                          params))
    return out[0], out[1]


def noisy(V: np.ndarray, pct: float, seed: int) -> np.ndarray:
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    return V + np.random.default_rng(seed).normal(size=V.shape) * (pct / 100 * diag)


@pytest.mark.parametrize("case", ["ellipsoid", "block_irregular", "flipped"])
@pytest.mark.parametrize("params", [CrestParams(), CrestParams(
    kfield_tukey=1.5, min_points=40, quadric_rounds=2, kfield_rounds=2, tukey=3.0,
    kfield_ratio=1.3, ridge=1e-5)], ids=["default", "changed"])
def test_the_compiled_fits_are_the_numpy_fits(case: str, params: CrestParams) -> None:
    if case == "ellipsoid":
        V, F, _ = truths.ellipsoid_case(level=4, seed=3)
        V = noisy(V, 0.25, 1)
    else:
        V, F, _ = truths.block_case(irregular=True)
        V = noisy(V, 0.1, 2)
        if case == "flipped":  # inward normals: the signs and the sheet test turn over
            F = F[:, ::-1].copy()
    a, b = fields(V, F, params)
    # where a principal direction is defined: the curvatures apart by more than rounding
    defined = np.abs(b.k1 - b.k2) > 1e-6 * np.abs(b.k1).max()
    assert defined.mean() > 0.5
    np.testing.assert_allclose(a.k1, b.k1, rtol=1e-9, atol=1e-9 * np.abs(b.k1).max())
    np.testing.assert_allclose(a.k2, b.k2, rtol=1e-9, atol=1e-9 * np.abs(b.k2).max())
    # directions are lines: compare them up to their sign, and the derivatives with it
    for d_a, d_b, e_a, e_b, s_a, s_b in ((a.d1, b.d1, a.e1, b.e1, a.k1ss, b.k1ss),
                                         (a.d2, b.d2, a.e2, b.e2, a.k2ss, b.k2ss)):
        sign = np.where(np.einsum("ij,ij->i", d_a, d_b) < 0, -1.0, 1.0)
        np.testing.assert_allclose((d_a * sign[:, None])[defined], d_b[defined], rtol=0,
                                   atol=1e-7)
        for x_a, x_b, signed in ((e_a, e_b, True), (s_a, s_b, False)):
            x_a = x_a * sign if signed else x_a
            scale = np.abs(x_b[defined]).max()
            close = np.abs(x_a - x_b)[defined] <= 1e-6 * scale
            assert close.mean() > 0.999, (case, close.mean())


def test_the_ball_rows_are_the_sparse_matrix_rows() -> None:
    X = np.random.default_rng(0).random((5000, 3))
    tree = cKDTree(X)
    a = crests._ball(tree, len(X), 0.08)
    with _native.use_compiled(False):
        b = crests._ball(tree, len(X), 0.08)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    # every point's row holds itself and exactly its neighbours within the radius
    i = 123
    row = set(a[1][a[0][i]:a[0][i + 1]].tolist())
    assert row == set(tree.query_ball_point(X[i], 0.08))
