"""Properties that must hold on every valid input (hypothesis-generated meshes)."""

from __future__ import annotations

import igl
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

import voroskel
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def star_shapes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """A closed star-shaped surface: an icosphere with a random smooth radius."""
    level = draw(st.integers(2, 3))
    V, F = shapes.icosphere(level)
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(4, 3)) * draw(st.floats(0.5, 3.0))
    amp = rng.uniform(-0.25, 0.25, size=4) / 4 * draw(st.floats(0.2, 1.0))
    r = 1.0 + (amp[None, :] * np.sin(V @ k.T + rng.uniform(0, 6, 4))).sum(axis=1)
    return V * r[:, None], F


@st.composite
def rigid_motions(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    q = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    q = q / np.linalg.norm(q) if np.linalg.norm(q) > 1e-3 else np.array([1.0, 0, 0, 0])
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    t = np.array([draw(st.floats(-100, 100)) for _ in range(3)])
    s = draw(st.sampled_from([1e-3, 0.5, 1.0, 7.0, 1e3]))
    return R, t, s


P = voroskel.Params(subdivide=0)


@SETTINGS
@given(star_shapes(), rigid_motions())
def test_poles_move_with_the_mesh_and_features_stay(shape, motion) -> None:
    V, F = shape
    R, t, s = motion
    a = voroskel.extract((V, F), P)
    b = voroskel.extract((s * V @ R.T + t, F), P)
    for name in (prop.V_POLE_INNER, prop.V_POLE_OUTER):
        pa, pb = a.array(name), b.array(name)
        both = np.isfinite(pa).all(axis=1) & np.isfinite(pb).all(axis=1)
        # hull membership can flip for near-hull vertices under round-off
        assert both.sum() >= 0.98 * np.isfinite(pa).all(axis=1).sum()
        np.testing.assert_allclose((pb[both] - t) @ R / s, pa[both],
                                   atol=1e-6 * np.ptp(V), rtol=1e-6)
    for name in (prop.E_RIDGE, prop.E_RAVINE):
        ea, eb = a.array(name), b.array(name)
        # ties at the percentile thresholds may move an edge or two
        assert (ea != eb).sum() <= max(2, 0.02 * max(ea.sum(), 1))


@SETTINGS
@given(star_shapes())
def test_inner_poles_inside_outer_outside_and_balls_empty(shape) -> None:
    V, F = shape
    r = voroskel.extract((V, F), P)
    Vs = np.array(r.surface.points())
    Fs = r.surface.fv_indices()
    inner, outer = r.array(prop.V_POLE_INNER), r.array(prop.V_POLE_OUTER)
    iv, ov = r.array(prop.V_POLE_INNER_VALID), r.array(prop.V_POLE_OUTER_VALID)
    assert iv.all()  # closed surface: every vertex has an inner pole
    assert (igl.fast_winding_number(Vs, Fs, inner[iv]) > 0.5).mean() > 0.99
    if ov.any():
        assert (igl.fast_winding_number(Vs, Fs, outer[ov]) < 0.5).mean() > 0.99
    tree = cKDTree(Vs)
    for pts, rad, ok in ((inner, r.array(prop.V_RADIUS_INNER), iv),
                         (outer, r.array(prop.V_RADIUS_OUTER), ov)):
        if ok.any():
            nearest, _ = tree.query(pts[ok])
            assert (nearest >= rad[ok] * (1 - 1e-7)).all()


@SETTINGS
@given(star_shapes(), st.integers(0, 1), st.integers(0, 12),
       st.sampled_from(["uniform", "cotangent"]), st.booleans(),
       st.sampled_from(["paper", "robust"]))
def test_never_raises_and_outputs_have_documented_shapes(shape, rounds, iters, weights,
                                                         dist_filter, preset) -> None:
    V, F = shape
    params = voroskel.Params.preset(preset, subdivide=rounds, smooth_iterations=iters,
                                    smooth_weights=weights, distance_filter=dist_filter)
    r = voroskel.extract((V, F), params)
    n, m, f = r.surface.n_vertices(), r.surface.n_edges(), r.surface.n_faces()
    assert n == len(V) if rounds == 0 else n > len(V)
    for name, shape_ in ((prop.V_POLE_INNER, (n, 3)), (prop.V_RADIUS_INNER, (n,)),
                         (prop.V_NORMAL, (n, 3)), (prop.E_RIDGE, (m,))):
        assert r.array(name).shape == shape_
    assert r.array(prop.E_RIDGE).dtype == bool and r.array(prop.V_ON_HULL).dtype == bool
    for sk in (r.inner, r.outer):
        assert sk.array(prop.E_COS_PHI).shape == (m,)
        assert sk.array(prop.F_NORMAL).shape == (f, 3)
        cos = sk.array(prop.E_COS_PHI)
        assert (np.abs(cos[np.isfinite(cos)]) <= 1).all()
        kept, hyst = sk.array(prop.E_KEPT), sk.array(prop.E_HYSTERESIS)
        assert not (kept & ~hyst).any()
        if not dist_filter:
            np.testing.assert_array_equal(kept, hyst)
    for lines in (r.ridges, r.ravines):
        assert all(p.dtype.kind == "i" and len(p) >= 2 for p in lines)
    assert sum(len(p) - 1 for p in r.ridges) == r.array(prop.E_RIDGE).sum()
    if preset == "paper":  # the paper's ridges and ravines are the kept skeletal edges
        np.testing.assert_array_equal(r.array(prop.E_RIDGE), r.inner.array(prop.E_KEPT))
        np.testing.assert_array_equal(r.array(prop.E_RAVINE), r.outer.array(prop.E_KEPT))
    assert r.summary()["features"]["method"] == preset
