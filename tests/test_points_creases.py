"""Sharp points of point clouds without a surface (voroskel.points.creases)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.grids import cube_grid
from voroskel.datasets import point_shapes as ps
from voroskel.errors import InputError
from voroskel.points import creases as pc

N = 8000


@pytest.fixture(scope="module")
def box() -> ps.PointShape:
    # blue noise: an even sampling like a scanner's and the benchmark's
    return ps.box_points(N, seed=0, blue_noise=True)


@pytest.fixture(scope="module")
def box_found(box: ps.PointShape) -> pc.PointCreases:
    return pc.detect_point_creases(box.points)


def test_the_cube_edges_are_found_within_the_half_width(box, box_found) -> None:
    r = box_found
    hc = r.noise.h_c
    assert r.noise.sigma < 1e-6 * hc and r.scale == 1.0  # clean: the mesh method's radii
    near = box.feature_distance <= pc.PointCreaseParams().half_width * hc
    # measured 0.82 (seed 0) and 0.86 (seed 1); the misses are points at 0.4-0.5 h_c
    # whose offset scan rounds them just past the half-width
    assert r.sharp[near].mean() >= 0.78
    # the points well inside the half-width are all found but a few near corners
    assert r.sharp[box.feature_distance <= 0.2 * hc].mean() >= 0.9
    # precision against the half-width (measured 0.95) and one spacing (0.985)
    assert near[r.sharp].mean() >= 0.9
    assert (box.feature_distance <= hc)[r.sharp].mean() >= 0.97
    # every edge is found along its length, and all of it is convex
    for c in range(12):
        on = near & (box.feature_curve == c)
        assert r.sharp[on].mean() >= 0.6
    assert r.ridge.sum() > 200 and r.ravine.sum() == 0


def test_the_score_is_the_half_width_over_the_distance(box_found) -> None:
    r = box_found
    np.testing.assert_array_equal(r.sharp, r.score >= 1.0)
    on = r.sharp & (r.distance > 0.05)
    np.testing.assert_allclose(r.score[on], 0.5 / r.distance[on])
    assert np.all(r.distance[r.sharp] <= 0.5 + 1e-12)
    # the crease angle of a box is 90 degrees
    assert np.median(r.angle[r.sharp & (r.distance < 0.3)]) == pytest.approx(90.0, abs=8.0)


def test_the_normals_point_outward(box, box_found) -> None:
    ok = np.einsum("ij,ij->i", box_found.normals, box.normals) > 0.5
    assert ok[box.feature_distance > 3 * box_found.noise.h_c].mean() > 0.999


def test_exact_grid_cube_has_every_edge_and_corner_point() -> None:
    m = 13
    P, dist = cube_grid(m)
    r = pc.detect_point_creases(P)
    corner = np.all((P < 1e-9) | (P > 1 - 1e-9), axis=1)
    assert corner.sum() == 8
    assert r.ridge[(dist == 0) & ~corner].all()  # every edge point but the corners
    # measured: the wedge of a corner is ill-posed on a grid (the spacing is 1.10 grid
    # steps there): the 8 corners are missed and their 24 diagonal face neighbours,
    # one step from two edges, are labelled instead; nothing else
    near_corner = np.min(np.linalg.norm(P[:, None, :] - P[corner][None], axis=2),
                         axis=1) * (m - 1) <= 1.5
    assert not r.sharp[(dist > 0) & ~near_corner].any()
    assert r.sharp[(dist > 0) & near_corner].sum() <= 24


def test_the_concave_creases_of_the_block_are_ravines() -> None:
    blk = ps.block_points(N, seed=0, blue_noise=True)
    r = pc.detect_point_creases(blk.points)
    ridge, ravine = blk.labels(r.noise.h_c / blk.spacing)  # within one h_c
    # measured: 51 of 52 found ravine points typed ravine, 345 of 345 ridge points ridge
    assert r.sharp[ravine].sum() >= 30
    assert r.ravine[ravine].sum() >= 0.9 * r.sharp[ravine].sum()
    assert r.ridge[ridge].sum() >= 0.98 * r.sharp[ridge].sum()
    assert r.sharp[ridge].sum() >= 250


@pytest.mark.parametrize("make", [ps.ellipsoid_points, ps.torus_points])
def test_smooth_shapes_have_almost_no_sharp_points(make) -> None:
    s = make(N, seed=0, blue_noise=True)
    assert pc.detect_point_creases(s.points).sharp.mean() <= 0.01  # measured: 0
    noisy = ps.normal_noise(s, 0.3 * pc.point_noise(s.points).h / s.diagonal, seed=3)
    assert pc.detect_point_creases(noisy).sharp.mean() <= 0.01


def test_scale_and_translation_free(box, box_found) -> None:
    moved = pc.detect_point_creases(box.points * 123.4 + np.array([1e4, -50.0, 3.0]))
    np.testing.assert_array_equal(moved.ridge, box_found.ridge)
    np.testing.assert_array_equal(moved.ravine, box_found.ravine)
    # the score of a point off the labels may move where a ball's edge passes through a
    # point (rounding; measured: 1 of 8000)
    same = np.isclose(moved.score, box_found.score, atol=1e-8)
    assert same.mean() >= 0.999 and same[box_found.sharp].all()
    assert moved.noise.h_c == pytest.approx(123.4 * box_found.noise.h_c, rel=1e-9)


def test_noise_along_the_normal_of_a_third_of_a_spacing(box, box_found) -> None:
    hc = box_found.noise.h_c
    noisy = ps.normal_noise(box, 0.3 * hc / box.diagonal, seed=5)
    r = pc.detect_point_creases(noisy)
    # the noise estimate finds the noise (measured 1.04 of it) and the radii grow
    assert r.noise.sigma / (0.3 * hc) == pytest.approx(1.0, abs=0.2)
    assert r.scale == pytest.approx(1.0 + r.noise.sigma / r.noise.h_c)
    assert r.scale > 1.2
    near = box.feature_distance <= 0.5 * hc
    # measured: recall 0.67 within the half-width (0.69 with seed 1), precision 0.81
    # within one spacing and 0.87 within two; still convex
    assert r.sharp[near].mean() >= 0.55
    assert (box.feature_distance <= hc)[r.sharp].mean() >= 0.7
    assert r.ravine.sum() <= 0.05 * r.ridge.sum()


def test_the_noise_estimate_of_a_clean_and_a_noisy_plane() -> None:
    rng = np.random.default_rng(2)
    P = np.c_[rng.random((3000, 2)) * 10.0, np.zeros(3000)]
    clean = pc.point_noise(P)
    # the tangent-plane spacing of a plane is its spacing (centres without a normal aside)
    assert clean.sigma < 1e-9 * clean.h and clean.h_c == pytest.approx(clean.h, rel=0.02)
    P[:, 2] = rng.normal(scale=0.5 * clean.h, size=len(P))
    noisy = pc.point_noise(P)
    # the tangent-plane spacing ignores the noise that lengthens the 3D distances
    # (measured: 3D 1.075 of the clean spacing, tangent 1.036)
    assert noisy.h > 1.05 * clean.h and noisy.h_c == pytest.approx(clean.h, rel=0.05)
    assert noisy.h_c < noisy.h
    assert noisy.sigma == pytest.approx(0.5 * clean.h, rel=0.2)


def test_bad_input_is_a_one_line_input_error() -> None:
    for P, msg in [(np.zeros((20, 2)), "shape"), (np.array([[0.0, 0.0, np.nan]] * 20), "finite"),
                   (np.zeros((4, 3)), "at least"), (np.ones((20, 3)), "coincide"),
                   (np.array([["a", "b", "c"]] * 20), "numbers")]:
        with pytest.raises(InputError, match=msg) as exc:
            pc.detect_point_creases(P)
        assert "\n" not in str(exc.value)
    for kw in ({"half_width": 0.0}, {"noise_quantile": 100.0}, {"max_scale": 0.5},
               {"min_points": -1}, {"band_strength": 2.0}):
        with pytest.raises(InputError):
            pc.PointCreaseParams(**kw)


def test_every_parameter_has_its_reason() -> None:
    why = pc.PointCreaseParams().why()
    assert len(why) == len(pc.PointCreaseParams.__dataclass_fields__)
    assert all(len(w) > 20 for w in why.values())
