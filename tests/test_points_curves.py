"""Polylines through labelled points (voroskel.points.curves)."""

from __future__ import annotations

import numpy as np
import pytest

from voroskel.points.curves import PointCurveParams, point_polylines


def _band(t: np.ndarray, curve, rng: np.random.Generator, width: float = 0.5) -> np.ndarray:
    """Points along ``curve(t)`` jittered across by up to ``width`` (a labelled band one
    point wide), i.i.d. spacing along it."""
    P = curve(t)
    return P + rng.uniform(-width / 2, width / 2, size=P.shape) * np.array([0.0, 1.0, 1.0])


def _steps(chains: list[np.ndarray], P: np.ndarray) -> np.ndarray:
    return np.concatenate([np.linalg.norm(np.diff(P[c], axis=0), axis=1) for c in chains])


def test_a_jittered_line_is_one_polyline_through_its_gaps() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 60, 60))  # one point per unit on average, gaps up to ~4
    P = _band(t, lambda s: np.stack([s, np.zeros_like(s), np.zeros_like(s)], 1), rng)
    chains = point_polylines(P, np.ones(len(P), bool), 1.0)
    assert len(chains) == 1
    c = chains[0]
    # ordered along the line, from one end to the other, nearly every point on it
    assert abs(P[c[0], 0] - P[c[-1], 0]) > 55
    assert len(set(c.tolist())) >= 0.8 * len(P)  # one-point side steps are pruned
    assert _steps(chains, P).max() <= PointCurveParams().link_radius


def test_a_circle_closes() -> None:
    rng = np.random.default_rng(1)
    R = 15.0
    a = np.sort(rng.uniform(0, 2 * np.pi, 120))
    P = np.stack([R * np.cos(a), R * np.sin(a), np.zeros_like(a)], 1)
    P[:, :2] *= (1 + rng.uniform(-0.01, 0.01, len(a)))[:, None]
    chains = point_polylines(P, np.ones(len(P), bool), 1.0)
    assert len(chains) == 1
    assert chains[0][0] == chains[0][-1]  # closed: it repeats its first point


def test_parallel_creases_of_a_thin_wall_stay_apart() -> None:
    # two lines 1.3 spacings apart (a CAD wall): links across run at 90 degrees to both
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 40.0)
    A = np.stack([t, np.zeros_like(t), np.zeros_like(t)], 1)
    B = A + [0.5, 1.3, 0.0]
    P = np.concatenate([A, B]) + rng.normal(scale=0.03, size=(80, 3))
    chains = point_polylines(P, np.ones(len(P), bool), 1.0)
    assert len(chains) == 2
    for c in chains:  # each chain stays on its own line
        assert len(np.unique(c >= 40)) == 1


def test_spurs_and_specks_go_and_only_labelled_points_are_used() -> None:
    t = np.arange(0.0, 30.0)
    line = np.stack([t, np.zeros_like(t), np.zeros_like(t)], 1)
    spur = np.array([[15.0, 1.0, 0.0], [15.0, 2.0, 0.0]])  # a two-spacing side branch
    speck = np.array([[100.0, 0.0, 0.0], [101.0, 0.0, 0.0]])  # shorter than min_length
    off = np.array([[5.0, 0.1, 0.0]])  # an unlabelled point on the line
    P = np.concatenate([line, spur, speck, off])
    mask = np.ones(len(P), bool)
    mask[-1] = False
    chains = point_polylines(P, mask, 1.0, PointCurveParams(max_turn_deg=90.0,
                                                           max_offset=3.0))
    assert len(chains) == 1
    used = set(np.concatenate(chains).tolist())
    assert used == set(range(30))  # the line only: no spur, no speck, no unlabelled point


def test_scale_free_and_empty_cases() -> None:
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 40, 40))
    P = _band(t, lambda s: np.stack([s, 0.2 * s, np.zeros_like(s)], 1), rng)
    a = point_polylines(P, np.ones(len(P), bool), 1.0)
    b = point_polylines(P * 0.01 + 7.0, np.ones(len(P), bool), 0.01)
    assert [x.tolist() for x in a] == [x.tolist() for x in b]
    assert point_polylines(P, np.zeros(len(P), bool), 1.0) == []
    assert point_polylines(P[:1], np.ones(1, bool), 1.0) == []
    assert point_polylines(P, np.ones(len(P), bool), 0.0) == []


def test_every_parameter_has_its_reason() -> None:
    from dataclasses import fields

    for f in fields(PointCurveParams):
        assert len(f.metadata["why"]) > 20, f.name
    assert PointCurveParams().to_dict()["link_radius"] == pytest.approx(4.5)
