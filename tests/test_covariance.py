"""The Voronoi covariance measure against closed forms, and the VCM feature detector."""

from __future__ import annotations

import igl
import numpy as np
import pytest

from voroskel.baselines import common, vcm
from voroskel.baselines import covariance as vcov
from voroskel.datasets import shapes
from voroskel.datasets import truth as truths
from voroskel.errors import InputError
from voroskel.mesh.adjacency import Topology


def ball(R: float) -> np.ndarray:
    """∫_B x xᵀ over the ball of radius R: (1/3) ∫ |x|² I = (4π R⁵/15) I."""
    return 4 * np.pi * R**5 / 15 * np.eye(3)


def half_ball(R: float, d: float) -> np.ndarray:
    """Cell of 0 with a second sample at (0, 0, d), d < 2R: the ball minus the cap z > d/2.

    With a = d/2 and the cap's slices disks of radius ρ² = R² - z²:
    ∫_cap z² = π ∫_a^R z² (R² - z²) dz = π (2R⁵/15 - R² a³/3 + a⁵/5) and
    ∫_cap x² = ∫_a^R π ρ⁴/4 dz = (π/4)(8R⁵/15 - R⁴ a + 2R² a³/3 - a⁵/5).
    """
    a = d / 2
    cz = np.pi * (2 * R**5 / 15 - R**2 * a**3 / 3 + a**5 / 5)
    cx = np.pi / 4 * (8 * R**5 / 15 - R**4 * a + 2 * R**2 * a**3 / 3 - a**5 / 5)
    b = 4 * np.pi * R**5 / 15
    return np.diag([b - cx, b - cx, b - cz])


def column(R: float, h: float) -> np.ndarray:
    """∫ x xᵀ over the column [-h/2, h/2]² × ℝ cut by the ball of radius R ≥ h/√2.

    With a = h/2, polar coordinates over the 8 triangles 0 <= θ <= π/4,
    0 <= ρ <= a sec θ of the square, and J_k = ∫_0^{π/4} (R² - a² sec² θ)^{k/2} dθ:
    ∫ z² = (16/15)(π R⁵/4 - J_5) and ∫ x² = 8 (π R⁵/30 - R² J_3/3 + J_5/5).
    With t = tan θ, c² = R² - a², s1 = sqrt(R² - 2a²) and K_m = ∫_0^1 (c² - a²t²)^{m/2} dt,
    J_k = R² J_{k-2} - a² K_{k-2}, J_{-1} = atan(R/s1)/R, K_{-1} = asin(a/c)/a,
    K_1 = (s1 + (c²/a) asin(a/c))/2, K_3 = (5c² - 2a²) s1/8 + (3c⁴/(8a)) asin(a/c).
    """
    a = h / 2
    c2 = R * R - a * a
    s1 = np.sqrt(R * R - 2 * a * a)
    asn = np.arcsin(a / np.sqrt(c2))
    J1 = R * R * np.arctan(R / s1) / R - a * asn
    K1 = 0.5 * (s1 + c2 / a * asn)
    K3 = (5 * c2 - 2 * a * a) * s1 / 8 + 3 * c2 * c2 / (8 * a) * asn
    J3 = R * R * J1 - a * a * K1
    J5 = R * R * J3 - a * a * K3
    mz = 16 / 15 * (np.pi * R**5 / 4 - J5)
    mx = 8 * (np.pi * R**5 / 30 - R * R * J3 / 3 + J5 / 5)
    return np.diag([mx, mx, mz])


def rel(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Relative Frobenius error of (stacks of) tensors A against B."""
    return np.linalg.norm(A - B, axis=(-2, -1)) / np.linalg.norm(B, axis=(-2, -1))


def assert_same_quadrature(A: np.ndarray, B: np.ndarray, R: float, s: float) -> None:
    """Tensors equal up to rounding, but for rare grid points on a bisector within float32
    precision, which may go to either side (at most two such points per sample)."""
    diff = np.abs(A - B).max(axis=(1, 2))
    assert np.mean(diff <= 1e-9 * R**5) >= 0.999
    assert diff.max() <= 2 * s**3 * R**2


def rotation(seed: int) -> np.ndarray:
    Q, Rm = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    Q *= np.sign(np.diag(Rm))
    return Q if np.linalg.det(Q) > 0 else -Q


def plane_grid(n: int, h: float = 1.0) -> np.ndarray:
    g = (np.arange(n) - n // 2) * h
    return np.stack(np.meshgrid(g, g, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)


def right_angle(h: float = 1.0) -> np.ndarray:
    """Two half-planes z = 0, y >= 0 and y = 0, z >= 0 on grids of step h: a 90° crease."""
    x, t = np.arange(-6, 7) * h, np.arange(0, 9) * h
    A = np.stack(np.meshgrid(x, t, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)
    B = np.stack(np.meshgrid(x, [0.0], t[1:], indexing="ij"), axis=-1).reshape(-1, 3)
    return np.concatenate([A, B])


def cube(rounds: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The unit cube, outward, its faces split evenly by midpoint subdivision."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    V, F = igl.upsample(V, F, rounds)
    return np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)


# --- closed forms --------------------------------------------------------------------


def test_closed_forms_agree_with_numerical_integration() -> None:
    from scipy import integrate

    R, h, d = 2.0, 1.0, 1.3
    a = h / 2
    mz = integrate.dblquad(lambda y, x: 2 / 3 * (R * R - x * x - y * y) ** 1.5, -a, a, -a, a)
    mx = integrate.dblquad(lambda y, x: x * x * 2 * np.sqrt(R * R - x * x - y * y), -a, a,
                           -a, a)
    np.testing.assert_allclose(np.diag(column(R, h)), [mx[0], mx[0], mz[0]], rtol=1e-9)
    z2 = integrate.quad(lambda z: z * z * np.pi * (R * R - z * z), -R, d / 2)[0]
    x2 = integrate.quad(lambda z: np.pi * (R * R - z * z) ** 2 / 4, -R, d / 2)[0]
    np.testing.assert_allclose(np.diag(half_ball(R, d)), [x2, x2, z2], rtol=1e-12)
    np.testing.assert_allclose(half_ball(R, 2 * R), ball(R), rtol=1e-12)  # no cut left


def test_isolated_points_get_the_whole_ball() -> None:
    R = 0.7
    P = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, -3.0, 5.0]])  # > 2R apart
    cov, empty = vcov.voronoi_covariance(P, R, return_empty=True)
    assert not empty.any()
    assert rel(cov, ball(R)).max() < 0.02  # measured 0.4-0.9 % at the default s = R/8


def test_two_points_cut_the_ball_at_their_bisector() -> None:
    R, d = 2.0, 1.3
    Q = rotation(1)
    P = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, d]]) @ Q.T + [0.3, -1.0, 2.0]
    cov = vcov.voronoi_covariance(P, R)
    expected = Q @ half_ball(R, d) @ Q.T  # the same for both, by symmetry
    assert rel(cov, expected).max() < 0.02  # measured 0.7 %


def test_planar_grid_cells_are_columns_with_lambda2_along_the_normal() -> None:
    h, R = 1.0, 2.0
    P = plane_grid(9, h)
    inner = (np.abs(P[:, :2]) < 4).all(axis=1)  # every sample with its four neighbours
    ref = column(R, h)
    errs = {}
    for f in (4, 8):
        cov = vcov.voronoi_covariance(P, R, h / f)[inner]
        errs[f] = rel(cov, ref)
    # s = h/4 (the default for R = 2h): 2.0 % mean, 4.4 % max; s = h/8: 0.4 %, 1.1 %
    assert errs[4].mean() < 0.03 and errs[4].max() < 0.06
    assert errs[8].mean() < 0.4 * errs[4].mean()  # the quadrature converges
    lam, vec = np.linalg.eigh(cov)
    np.testing.assert_allclose(np.abs(vec[:, 2, 2]), 1.0, atol=1e-3)  # λ2 along z
    assert (np.abs(lam[:, :2] - ref[0, 0]) < 0.05 * ref[0, 0]).all()  # tangential, s = h/8
    assert (vcov.feature_measure(cov) < 0.07).all()  # flat: 0.058 exactly


def test_a_right_angle_crease_has_a_large_measure_only_on_the_crease() -> None:
    h = 1.0
    P = right_angle(h)
    cov = vcov.vcm(P, 2 * h, h)
    m = vcov.feature_measure(cov)
    mid = np.abs(P[:, 0]) <= 3  # away from the ends of the sheets
    crease = mid & (P[:, 1] == 0) & (P[:, 2] == 0)
    far = mid & (np.maximum(P[:, 1], P[:, 2]) >= 4) & (np.maximum(P[:, 1], P[:, 2]) <= 6)
    assert crease.sum() == 7
    assert (m[crease] > 0.3).all()  # 0.34
    assert (m[far] < 0.07).all()  # 0.058, the flat value
    # on the crease the normal is the bisector of the two planes' normals
    N = vcov.vcm_normals(cov[crease])
    np.testing.assert_allclose(np.abs(N @ np.array([0.0, 1.0, 1.0]) / 2**0.5), 1.0, atol=0.01)


# --- degenerate configurations ----------------------------------------------------------


def test_grid_regular_and_coincident_points_give_no_nan() -> None:
    g = np.arange(4.0)
    P = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)  # cospherical
    P2 = np.concatenate([P, P[:5]])  # five samples doubled
    cov, empty = vcov.voronoi_covariance(P2, 1.5, 0.1, return_empty=True)
    assert np.isfinite(cov).all() and not empty.any()
    np.testing.assert_allclose(cov, np.swapaxes(cov, 1, 2))
    assert (np.linalg.eigvalsh(cov) > -1e-12).all()
    # coincident samples share their cell equally
    np.testing.assert_allclose(cov[len(P):], cov[:5])
    np.testing.assert_allclose(2 * cov[:5], vcov.voronoi_covariance(P, 1.5, 0.1)[:5])
    # an interior lattice point: its cell is the unit cube (the ball of 1.5 contains it)
    inner = (P == 1).all(axis=1) | (P == 2).all(axis=1)
    assert rel(cov[:len(P)][inner], np.eye(3) / 12).max() < 0.04  # 1.5 %, 0.8 %
    m = vcov.feature_measure(vcov.convolve(cov, P2, 1.0))
    assert np.isfinite(m).all()


def test_a_cell_smaller_than_the_grid_is_flagged_and_zero() -> None:
    eps = 1e-4
    P = np.concatenate([[[0.0, 0.0, 0.0]], eps * np.vstack([np.eye(3), -np.eye(3)])])
    cov, empty = vcov.voronoi_covariance(P, 1.0, return_empty=True)
    assert empty[0] and not empty[1:].any()
    assert (cov[0] == 0).all()
    assert vcov.feature_measure(cov)[0] == 0.0
    assert (vcov.vcm_normals(cov)[0] == 0).all()
    assert np.isfinite(vcov.feature_measure(cov)).all()


# --- invariance ---------------------------------------------------------------------


def test_translation_and_scaling_are_exact_rotation_within_the_quadrature_error() -> None:
    V, F = shapes.icosphere(3)
    h = common.average_edge_length(V, F)
    R = 2 * h
    cov = vcov.voronoi_covariance(V, R)
    # the grid follows the centroid and scales with R (s = R/8): the same grid points
    assert_same_quadrature(vcov.voronoi_covariance(V + [5.0, -3.0, 1.0], R), cov, R, R / 8)
    np.testing.assert_allclose(vcov.voronoi_covariance(2.0 * V, 2 * R), 32.0 * cov,
                               rtol=1e-12)  # scaling by 2 is exact in floating point
    # a rotation changes the grid: two quadratures of one tensor (median 3.4 %)
    Q = rotation(7)
    covQ = vcov.voronoi_covariance(V @ Q.T, R)
    assert np.median(rel(covQ, Q @ cov @ Q.T)) < 0.05
    # after the convolution the measure and the normals barely move (0.005, 0.9994)
    cc, ccQ = vcov.convolve(cov, V, h), vcov.convolve(covQ, V @ Q.T, h)
    dm = np.abs(vcov.feature_measure(cc) - vcov.feature_measure(ccQ))
    assert dm.max() < 0.015
    dots = np.abs((vcov.vcm_normals(cc) @ Q.T * vcov.vcm_normals(ccQ)).sum(axis=1))
    assert dots.min() > 0.998


def test_blocks_give_exactly_the_nearest_sample_quadrature_of_the_whole_grid() -> None:
    from scipy.spatial import cKDTree

    V, F = shapes.icosphere(2)
    V = V * [1.0, 0.8, 0.6]  # not cospherical
    h = common.average_edge_length(V, F)
    for R, s in ((2 * h, h / 4), (1.3 * h, h / 5)):
        # every grid point of the bounding box, assigned by a KD-tree query
        origin = V.mean(axis=0)
        Y = (V - origin) @ vcov.GRID_ROTATION
        lo = np.floor((Y.min(0) - R) / s - vcov.GRID_SHIFT).astype(int) - 1
        hi = np.ceil((Y.max(0) + R) / s - vcov.GRID_SHIFT).astype(int) + 1
        g = np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)],
                                 indexing="ij"), axis=-1).reshape(-1, 3)
        X = ((g + vcov.GRID_SHIFT) * s) @ vcov.GRID_ROTATION.T + origin
        d, j = cKDTree(V).query(X, distance_upper_bound=R)
        D = X[d <= R] - V[j[d <= R]]
        expected = np.zeros((len(V), 3, 3))
        np.add.at(expected, j[d <= R], D[:, :, None] * D[:, None, :] * s**3)
        assert_same_quadrature(vcov.voronoi_covariance(V, R, s, chunk=1 << 14), expected, R, s)


# --- convolution and eigen-analysis -------------------------------------------------------


def test_convolve_sums_the_tensors_within_the_radius() -> None:
    rng = np.random.default_rng(3)
    P = rng.uniform(size=(60, 3))
    P[5] = P[4]  # coincident pair
    cov = rng.normal(size=(60, 3, 3))
    r = 0.25
    d = np.linalg.norm(P[:, None] - P[None], axis=2)
    expected = np.einsum("ij,jkl->ikl", (d <= r).astype(float), cov)
    np.testing.assert_allclose(vcov.convolve(cov, P, r), expected, atol=1e-12)
    out0 = vcov.convolve(cov, P, 0.0)  # only the sample itself and its copies
    np.testing.assert_allclose(out0[6:], cov[6:])
    np.testing.assert_allclose(out0[4], cov[4] + cov[5])


def test_feature_measure_and_normals_of_known_tensors() -> None:
    Q = rotation(2)
    cov = np.stack([Q @ np.diag([1.0, 2.0, 3.0]) @ Q.T, np.zeros((3, 3)), np.eye(3)])
    np.testing.assert_allclose(vcov.feature_measure(cov), [2 / 6, 0.0, 1 / 3])
    N = vcov.vcm_normals(cov, reference=np.tile(-Q[:, 2], (3, 1)))
    np.testing.assert_allclose(N[0], -Q[:, 2], atol=1e-12)  # turned to the reference
    assert (N[1] == 0).all()


# --- the detector ---------------------------------------------------------------------


def test_detector_finds_the_cube_edges_as_ridges() -> None:
    V, F = cube(3)
    det = vcm.prepare(Topology.from_arrays(V, F))
    f = det.select()
    code = np.where(np.isclose(V, 0), -1, np.where(np.isclose(V, 1), 1, 0))
    a, b = code[f.edges[:, 0]], code[f.edges[:, 1]]
    truth = ((a == b) & (a != 0)).sum(1) >= 2
    assert truth.sum() == 12 * 2**3
    assert f.ridge[truth].all() and f.ravine.sum() == 0
    # the band is narrow: every feature vertex is within one edge of a cube edge
    dist = np.sort(np.minimum(V, 1 - V), axis=1)[:, 1]
    on = np.zeros(len(V), bool)
    on[f.edges[f.ridge].ravel()] = True
    assert dist[on].max() <= det.params["h"]
    assert np.isfinite(det.measure).all() and det.params["empty_cells"] == 0


def test_detector_finds_the_lens_crease_as_a_ridge() -> None:
    V, F, crease = shapes.lens(n_rings=20, n_around=64)
    f = vcm.detect(V, F)
    topo = Topology.from_arrays(V, F)
    ring = topo.edge_between(crease, np.roll(crease, -1))
    assert (ring >= 0).all()
    assert f.ridge[ring].mean() >= 0.95 and not f.ravine[ring].any()
    assert f.ravine.sum() == 0
    # everything found hugs the crease (z = 0)
    z = np.abs(V[f.edges[f.ridge]][:, :, 2]).max()
    assert z <= 2 * f.params["h"]
    for key in ("offset_radius_h", "convolution_radius_h", "threshold", "h", "empty_cells"):
        assert key in f.params
    assert {"covariance", "convolution", "eigen", "typing", "select", "total"} <= set(f.timings)


def test_detector_types_the_concave_crease_of_twin_spheroids_as_a_ravine() -> None:
    V, F, crease = truths.twin_spheroids(n_rings=16, n_around=48)
    det = vcm.prepare(Topology.from_arrays(V, F))
    ridge, ravine = det.masks()
    ring = Topology.from_arrays(V, F).edge_between(crease, np.roll(crease, -1))
    assert ravine[ring].mean() >= 0.95
    assert ridge.sum() == 0  # the smooth equators are no sharp features
    assert (det.height[crease] > 0).all()  # the neighbourhood rises above the tangent plane


def test_thresholds_are_cheap_and_nested() -> None:
    V, F = cube(2)
    det = vcm.prepare(Topology.from_arrays(V, F))
    prev = None
    for t in vcm.DETECTOR.sweep:
        ridge, ravine = det.masks(t)
        feature = ridge | ravine
        if prev is not None:
            assert not (feature & ~prev).any()  # a higher threshold keeps a subset
        prev = feature
    f = vcm.DETECTOR.detect(V, F)
    np.testing.assert_array_equal(f.ridge, det.masks(vcm.DEFAULT_THRESHOLD)[0])
    assert f.method == "vcm" and f.params["threshold"] == vcm.DEFAULT_THRESHOLD
    np.testing.assert_array_equal(f.edges, det.edges)


def test_invalid_radii_are_rejected() -> None:
    with pytest.raises(InputError):
        vcov.voronoi_covariance(np.zeros((2, 3)), 0.0)
    with pytest.raises(InputError):
        vcov.voronoi_covariance(np.zeros((2, 3)), 1.0, spacing=-1.0)
