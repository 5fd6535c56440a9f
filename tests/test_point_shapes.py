"""Point versions of the analytic shapes: exact surfaces, area-uniform counts, exact truth,
noise and the matched metric on polylines (voroskel.datasets.point_shapes)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial import cKDTree

from voroskel.datasets import point_shapes as ps
from voroskel.datasets import shapes
from voroskel.datasets.metrics import RAVINE, RIDGE
from voroskel.errors import InputError

N = 20000


@pytest.fixture(scope="module", params=[False, True], ids=["iid", "blue"])
def sampled(request: pytest.FixtureRequest) -> dict[str, ps.PointShape]:
    return {name: f(N, seed=4, blue_noise=request.param) for name, f in ps.POINT_SHAPES.items()}


def _num_grad(f, p: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    g = np.stack([(f(p + eps * e) - f(p - eps * e)) / (2 * eps) for e in np.eye(3)], 1)
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def test_points_lie_on_the_exact_surfaces(sampled: dict[str, ps.PointShape]) -> None:
    for name, s in sampled.items():
        assert s.points.shape == s.normals.shape == (N, 3), name
        assert np.abs(s.residual(s.points)).max() < 1e-12, name
        assert np.abs(np.linalg.norm(s.normals, axis=1) - 1).max() < 1e-12, name
        if name == "box":  # normal: the axis of the face the point is on, outward
            h = np.abs(s.points).max(0)
            on = np.abs(np.abs(s.points) - h) < 1e-15
            assert (on.sum(1) >= 1).all()
            assert np.allclose(s.normals, np.where(on, np.sign(s.points), 0) *
                               (np.abs(s.normals) > 0.5))
        elif name == "block":  # on the boundary: just inside along -n, just outside along n
            eps = 1e-7
            assert _in_block(s.points - eps * s.normals).all()
            assert not _in_block(s.points + eps * s.normals).any()
        elif name == "peanut":  # the residual is a distance: eps along n is eps away
            eps, few = 1e-4, slice(0, 3000)  # (a Gauss-Legendre integral per point)
            for sign in (-1, 1):
                got = s.residual(s.points[few] + sign * eps * s.normals[few]) * np.pi
                assert np.abs(got - eps).max() < 1e-10
            # outward: the meridian is a graph rho = R(z) (its tangent never turns up)
            mer = shapes.PeanutMeridian()
            r, z = mer.rz(np.linspace(0, 2 * np.pi, 20001))
            band = np.abs(s.points[:, 2]) < 0.9 * z[0]
            P, nrm = s.points[band], s.normals[band]
            for sign, inside in ((-1, True), (1, False)):
                Q = P + sign * 1e-4 * nrm
                R = np.interp(Q[:, 2], z[::-1], r[::-1])
                assert ((np.hypot(Q[:, 0], Q[:, 1]) < R) == inside).all()
        else:  # parallel to the numerical gradient of the implicit equation, outward
            g = _num_grad(s.residual, s.points)
            assert np.einsum("ij,ij->i", g, s.normals).min() > 1 - 1e-6, name
    # the lens and the twins keep to their sides of z = 0 (the caps, not whole spheroids)
    lens = sampled["lens"]
    h = 0.8 * np.cos(np.pi / 3)
    assert ((np.abs(lens.points[:, 2]) + h) >= h - 1e-15).all()
    assert ((lens.points[:, 2] >= 0) == (lens.normals[:, 2] >= 0)).all()
    twin = sampled["twin"]
    up = twin.points[:, 2] > 0
    assert np.allclose((twin.points[up, :2] ** 2).sum(1) + (twin.points[up, 2] - 0.4) ** 2
                       / 0.64, 1.0, atol=1e-12)
    assert abs(up.mean() - 0.5) < 4 * np.sqrt(0.25 / N)


def _in_block(P: np.ndarray) -> np.ndarray:
    """Inside the stepped block's solid (BlockDims defaults), written out independently."""
    x, y, z = P.T
    rho = np.hypot(x - 1.0, y - 1.2)
    tall = (x >= 2) & (x <= 4) & (z <= 2) & (z <= 2 - (x - 3.4) * np.tan(np.radians(40)))
    ledge = (x >= 0) & (x <= 2) & (z <= 1) & (rho > 0.35) & ((rho > 0.6) | (z < 0.65))
    return (y >= 0) & (y <= 2.4) & (z >= 0) & (tall | ledge)


def test_block_truth_is_the_meshed_blocks_creases(sampled: dict[str, ps.PointShape]) -> None:
    s = sampled["block"]
    _, _, creases = shapes.stepped_block(h=0.3)
    assert [c.name for c in s.curves] == [c.name for c in creases]
    for mine, theirs in zip(s.curves, creases, strict=True):
        assert mine.label == (RIDGE if theirs.convex else RAVINE), mine.name
        dense = theirs.points
        assert np.abs(mine.distance(dense)).max() < 1e-12, mine.name
        assert mine.length() == pytest.approx(np.linalg.norm(np.diff(dense, axis=0), axis=1)
                                              .sum(), rel=1e-6), mine.name
    truth = s.truth()
    assert truth.length(RIDGE) == pytest.approx(45.93, abs=0.005)
    assert truth.length(RAVINE) == pytest.approx(6.17, abs=0.005)
    # area: a fine mesh's faces (its chords on the bore lose ~3e-5), and the share of
    # the end face y = 0 and of the bottom (with the bore's hole)
    V, F, _ = shapes.stepped_block(h=0.05)
    tri = V[F]
    cr = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ar = 0.5 * np.linalg.norm(cr, axis=1)
    assert s.area == pytest.approx(ar.sum(), rel=1e-4)
    un = cr / (2 * ar[:, None])
    for normal in ([0, -1, 0], [0, 0, -1]):
        p = ar[np.abs(un - normal).max(1) < 1e-9].sum() / ar.sum()
        got = (np.abs(s.normals - normal).max(1) < 1e-12).mean()
        assert abs(got - p) < 4 * _se(p), normal
    _, ravine = s.labels(1.0)
    assert set(np.unique(s.feature_curve[ravine])) == {5, 23}  # step-inner, floor corner


def test_seeded_and_counted() -> None:
    a, b = ps.lens_points(500, seed=7), ps.lens_points(500, seed=7)
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(a.points, ps.lens_points(500, seed=8).points)
    blue = ps.ellipsoid_points(1234, seed=2, blue_noise=True)
    assert len(blue.points) == 1234
    d, _ = cKDTree(blue.points).query(blue.points, k=2)
    assert d[:, 1].min() >= 0.6 * blue.spacing * (1 - 1e-12)  # the Poisson-disk radius


def _se(p: float) -> float:
    return float(np.sqrt(p * (1 - p) / N))


def test_area_uniform(sampled: dict[str, ps.PointShape]) -> None:
    # torus: its outer half (x² + y² > R²) has 1/2 + r/(pi R) of the area
    t = sampled["torus"]
    p = 0.5 + 0.6 / (np.pi * 2.0)
    assert abs((np.hypot(t.points[:, 0], t.points[:, 1]) > 2.0).mean() - p) < 4 * _se(p)
    assert t.area == pytest.approx(4 * np.pi**2 * 2.0 * 0.6, rel=1e-14)
    # box 2 x 2 x 2: a sixth on every face
    b = sampled["box"]
    face = np.argmax(np.abs(b.points), 1) * 2 + (b.points[np.arange(N), np.argmax(
        np.abs(b.points), 1)] > 0)
    assert np.abs(np.bincount(face, minlength=6) / N - 1 / 6).max() < 4 * _se(1 / 6)
    # lens: the polar cap t < pi/6 of its upper cap (t < pi/3), by quadrature of the
    # spheroid's area element 2 pi a sin t sqrt(a² cos² t + c² sin² t)
    a, c = 1.0, 0.8
    dA = lambda t: 2 * np.pi * a * np.sin(t) * np.hypot(a * np.cos(t), c * np.sin(t))  # noqa: E731
    p = quad(dA, 0, np.pi / 6)[0] / quad(dA, 0, np.pi / 3)[0]
    lp = sampled["lens"].points
    up = lp[:, 2] > 0
    polar = np.hypot(lp[up, 0], lp[up, 1]) < a * np.sin(np.pi / 6)
    assert abs(polar.mean() - p) < 4 * np.sqrt(p * (1 - p) / up.sum())
    assert sampled["lens"].area == pytest.approx(2 * quad(dA, 0, np.pi / 3)[0], rel=1e-12)
    # ellipsoid 3:2:1: the band |z| < 1/2 and the area, from a fine icosphere mesh
    V, F = shapes.ellipsoid(level=7)
    tri = V[F]
    ar = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    p = ar[np.abs(tri[:, :, 2].mean(1)) < 0.5].sum() / ar.sum()
    e = sampled["ellipsoid"]
    assert abs((np.abs(e.points[:, 2]) < 0.5).mean() - p) < 4 * _se(p)
    assert e.area == pytest.approx(ar.sum(), rel=2e-4)  # the mesh's chords lose ~1e-4
    # peanut: the band |z| < 0.6 (the neck) and the area, from a fine ring mesh
    V, F = shapes.peanut(255, 512)
    tri = V[F]
    ar = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    p = ar[np.abs(tri[:, :, 2].mean(1)) < 0.6].sum() / ar.sum()
    pn = sampled["peanut"]
    assert abs((np.abs(pn.points[:, 2]) < 0.6).mean() - p) < 4 * _se(p)
    assert pn.area == pytest.approx(ar.sum(), rel=2e-4)


def test_cube_truth_gives_twelve_edge_lines(sampled: dict[str, ps.PointShape]) -> None:
    s = sampled["box"]
    P = s.points
    # independently: a point of the box surface is hypot(1 - |p_i|, 1 - |p_j|) from the
    # edge along the third axis on the side of its signs
    d = np.stack([np.hypot(1 - np.abs(P[:, i]), 1 - np.abs(P[:, j]))
                  for i, j in ((1, 2), (0, 2), (0, 1))], 1)
    assert np.abs(s.feature_distance - d.min(1)).max() < 1e-12
    t = 1.5
    ridge, ravine = s.labels(t)
    assert not ravine.any()
    groups = s.feature_curve[ridge]
    assert sorted(np.unique(groups)) == list(range(12))
    for k in range(12):
        g = P[ridge][groups == k]
        axis = int(np.argmax(np.ptp(g, 0)))  # each group runs along one axis, the length
        # it covers its edge, but for the corners (nearer to the other edges there)
        hist = np.histogram(g[:, axis], bins=18, range=(-0.9, 0.9))[0]
        assert (hist > 0).all()
        others = [i for i in range(3) if i != axis]
        assert np.ptp(g[:, others], 0).max() <= t * s.spacing * (1 + 1e-12)
        assert np.allclose(np.abs(g[:, others]).max(1), 1.0)  # on a face of the edge
    # count: per face the band within w of its border, 4 L w - 4 w² (L = 2); blue noise
    # thins the creases (disks reach across them), so only i.i.d. points have this law
    if cKDTree(P).query(P, k=2)[0][:, 1].min() < 0.5 * s.spacing:
        w = t * s.spacing
        p = 6 * (8 * w - 4 * w * w) / s.area
        assert abs(ridge.mean() - p) < 4 * _se(p)


def test_feature_distances_independent(sampled: dict[str, ps.PointShape]) -> None:
    """Exact distances against brute force on dense samples of the curves: never below
    them, and above by at most half their spacing."""
    for name, line in (("lens", lambda t: np.stack([np.sin(np.pi / 3) * np.cos(t),
                                                     np.sin(np.pi / 3) * np.sin(t), 0 * t], 1)),
                       ("ellipsoid", lambda t: np.stack([3 * np.cos(t), 2 * np.sin(t), 0 * t],
                                                        1))):
        s = sampled[name]
        # brute force: the nearest of 40000 samples (the curves lie in z = 0, so the
        # distance is hypot(in-plane distance, z); within a bound, as a point near a
        # circle's centre is equally far from all samples: slow), then the nearest of
        # 201 parameters around it
        t = np.linspace(0, 2 * np.pi, 40001)[:-1]
        near, k = cKDTree(line(t)[:, :2]).query(s.points[:, :2], distance_upper_bound=0.3)
        ok = np.isfinite(near)
        assert ok.mean() > 0.2, name
        tt = t[k[ok], None] + np.linspace(-1, 1, 201) * (t[1] - t[0])
        q = line(tt.ravel()).reshape(*tt.shape, 3)
        brute = np.linalg.norm(q - s.points[ok, None], axis=2).min(1)
        step = np.linalg.norm(np.diff(q, axis=1), axis=2).max()
        diff = brute - s.feature_distance[ok]
        assert diff.min() > -1e-12, name
        assert diff.max() < step / 2, name
        assert s.feature_distance[~ok].min() > 0.3 - 1e-12, name
    # the ellipse's distance in special places: its centre (the minor semi-axis), a
    # point on the major axis inside the evolute's cusp, points on the curve
    d = ps.ellipse_distance_2d(np.array([0.0, 1.0, 3.0, 0.0]), np.array([0.0, 0.0, 0.0, 2.0]),
                               3.0, 2.0)
    x0 = 9 * 1.0 / 5  # nearest point (a² x / (a² - b²), b sqrt(1 - ...)) for x = 1
    assert d == pytest.approx([2.0, np.hypot(1 - x0, 2 * np.sqrt(1 - (x0 / 3) ** 2)), 0, 0],
                              abs=1e-12)
    # the twins: the crease is the ravine, the equators the ridges
    tw = sampled["twin"]
    r, v = tw.labels(1.0)
    assert np.allclose(np.abs(tw.points[r, 2]), 0.4, atol=1.5 * tw.spacing)
    assert np.abs(tw.points[v, 2]).max() <= 1.0 * tw.spacing
    assert not np.isfinite(sampled["torus"].feature_distance).any()


def test_metric_adapter_scores_truth_and_shifted_copies() -> None:
    for f in (ps.lens_points, ps.twin_points, ps.box_points, ps.block_points,
              ps.peanut_points, ps.ellipsoid_points):
        s = f(4000, seed=1)
        truth = s.truth()
        V, chains, labels = ps.truth_polylines(s)
        exact = ps.evaluate_polylines(truth, V, chains, labels)
        assert exact["f1_matched"] > 1 - 1e-9, s.name
        far = ps.evaluate_polylines(truth, V + 2.5 * s.spacing * np.ones(3), chains, labels)
        # at least 2.5 > tol = 2 spacings away (on the block a few shifted pieces come
        # near another of its creases, 0.036 of the length)
        assert far["f1_matched"] < (0.05 if s.name == "block" else 1e-9), s.name
        part = ps.evaluate_polylines(truth, V + [3 * s.spacing, 0, 0], chains, labels)
        assert 0.2 < part["f1_matched"] < 0.95, s.name
        swapped = ps.evaluate_polylines(truth, V, chains, [1 - lab for lab in labels])
        # typed: nothing but where ridges meet the ravines (the block's ravine ends)
        assert swapped["f1_matched"] < (0.05 if s.name == "block" else 1e-9), s.name
        assert swapped["f1_matched_any"] > 1 - 1e-9


def test_noise_and_judging_at_clean_positions() -> None:
    s = ps.lens_points(N, seed=3)
    D = s.diagonal
    sigma = 0.0027 / ps.HALF_NORMAL_MEDIAN  # PCED's median displacement of 0.27 %
    Q = ps.normal_noise(s, sigma, seed=5)
    d = Q - s.points
    along = np.einsum("ij,ij->i", d, s.normals)
    assert np.abs(d - along[:, None] * s.normals).max() < 1e-15
    assert np.median(np.abs(along)) / D == pytest.approx(0.0027, rel=0.03)
    assert np.array_equal(Q, ps.normal_noise(s, sigma, seed=5))
    iso = ps.isotropic_noise(s, 0.01, seed=5) - s.points
    assert iso.std(0) / D == pytest.approx([0.01] * 3, rel=0.03)
    assert np.array_equal(ps.normal_noise(s, 0.0), s.points)
    # a chain through noisy points is scored where the points were before the noise
    r, _ = s.labels(0.5)
    idx = np.flatnonzero(r)
    idx = idx[np.argsort(np.arctan2(s.points[idx, 1], s.points[idx, 0]))]
    chain = [np.append(idx, idx[0])]
    clean = ps.evaluate_polylines(s.truth(), s.points, chain, [RIDGE])
    judged = ps.evaluate_polylines(s.truth(), s.judge_at_clean(np.arange(N)), chain, [RIDGE])
    assert judged.keys() == clean.keys() and clean["recall_matched"] > 0.99
    assert np.allclose(list(judged.values()), list(clean.values()), equal_nan=True)
    noisy = ps.evaluate_polylines(s.truth(), Q, chain, [RIDGE])
    assert noisy["precision_matched"] < clean["precision_matched"]


def test_label_scores() -> None:
    truth = np.array([1, 1, 1, 0, 0, 0, 0, 0], dtype=bool)
    pred = np.array([1, 1, 0, 1, 0, 0, 0, 0], dtype=bool)
    out = ps.label_scores(pred, truth)  # tp 2, fp 1, fn 1, tn 4
    assert out["precision"] == pytest.approx(2 / 3) and out["recall"] == pytest.approx(2 / 3)
    assert out["mcc"] == pytest.approx((2 * 4 - 1 * 1) / np.sqrt(3 * 3 * 5 * 5))
    assert ps.label_scores(truth, truth)["mcc"] == pytest.approx(1.0)
    assert ps.label_scores(~truth, truth)["mcc"] == pytest.approx(-1.0)
    none = ps.label_scores(np.zeros(8, dtype=bool), truth)
    assert none["mcc"] == 0.0 and np.isnan(none["precision"]) and none["recall"] == 0.0
    # on the box: the points within 1.5 spacings of an edge, judged at 1 spacing
    s = ps.box_points(5000, seed=2)
    wide, exact = np.logical_or(*s.labels(1.5)), np.logical_or(*s.labels(1.0))
    out = ps.label_scores(wide, exact)
    assert out["recall"] == 1.0 and 0.5 < out["precision"] < 0.8 and out["fn"] == 0


def test_poisson_disk_thinning_is_sequential_dart_throwing() -> None:
    rng = np.random.default_rng(0)
    P = rng.uniform(size=(3000, 3)) * [1, 1, 0.05]
    r = 0.03
    kept: list[int] = []
    for i in range(len(P)):  # the plain sequential definition (test only)
        if not kept or np.linalg.norm(P[kept] - P[i], axis=1).min() >= r:
            kept.append(i)
    got = ps.poisson_disk_thin(P, r, 10)
    assert list(got) == kept[:10]
    assert list(ps.poisson_disk_thin(P, r, len(kept))) == kept
    with pytest.raises(ps.PointShapeError):
        ps.poisson_disk_thin(P, r, len(kept) + 1)


@pytest.mark.parametrize("call", [lambda: ps.lens_points(4), lambda: ps.ellipsoid_points(
    100, a=1.0, b=2.0, c=3.0), lambda: ps.torus_points(100, R=1.0, r=0.6),
    lambda: ps.box_points(100, size=(1.0, -1.0, 1.0)), lambda: ps.normal_noise(
    ps.lens_points(10), -0.1), lambda: ps.polyline_edges([np.array([0, 99])], [RAVINE], 10),
    lambda: ps.twin_points(100, d=0.9), lambda: ps.label_scores(np.zeros(3), np.zeros(4))])
def test_one_line_errors(call) -> None:
    with pytest.raises(InputError) as err:
        call()
    assert "\n" not in str(err.value)
