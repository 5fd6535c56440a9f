"""Clean curves on hand-made labellings of flat grids and of analytic shapes."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.metrics import curve_quality
from voroskel import curves, shapes
from voroskel.pipeline import Topology


def grid(nx: int = 40, ny: int = 20) -> Topology:
    """A flat grid of unit squares split by alternating diagonals."""
    x, y = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    a = (i * (ny + 1) + j).ravel()
    b, c, d = a + (ny + 1), a + (ny + 1) + 1, a + 1
    flip = ((i + j) % 2 == 0).ravel()
    t1 = np.where(flip[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(flip[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return Topology.from_arrays(V, np.concatenate([t1, t2]).astype(np.int64))


def edges_where(t: Topology, cond) -> np.ndarray:
    """Edges whose two end points satisfy ``cond(x, y)``."""
    ok = cond(t.V[:, 0], t.V[:, 1])
    return ok[t.ev].all(axis=1)


def quality(t: Topology, mask: np.ndarray) -> dict:
    return curve_quality(t.ev, mask, len(t.V))


def clean(t: Topology, mask: np.ndarray, **kw) -> np.ndarray:
    return curves.clean_curves(mask, t.V, t.F, t.ev, t.ef, **kw)


def test_a_band_three_edges_wide_becomes_one_line() -> None:
    t = grid()
    band = edges_where(t, lambda x, y: (x >= 5) & (x <= 35) & (y >= 9) & (y <= 11))
    q0 = quality(t, band)
    assert q0["branching_share"] > 0.5
    out = clean(t, band)
    q = quality(t, out)
    assert q["polylines"] == 1 and q["branching_share"] == 0
    # it runs along the band, in its middle, nearly its whole length
    mid = t.V[t.ev[out]].mean(axis=1)
    assert np.abs(mid[:, 1] - 10).max() <= 1.0
    assert np.ptp(mid[:, 0]) > 25
    assert out.sum() <= 40  # about one edge per unit of length, not a band


def test_thinning_follows_the_strongest_vertices() -> None:
    t = grid()
    band = edges_where(t, lambda x, y: (x >= 5) & (x <= 35) & (y >= 8) & (y <= 12))
    crest = -np.abs(t.V[:, 1] - 9)  # the strongest row is y = 9, off the middle
    out = curves.thin(band, t.V, t.F, t.ev, t.ef, strength=crest)
    mid = t.V[t.ev[out]].mean(axis=1)
    assert np.median(np.abs(mid[:, 1] - 9)) < 0.5


def test_a_ladder_becomes_one_line() -> None:
    t = grid()
    rails = edges_where(t, lambda x, y: (y >= 9) & (y <= 10) & (x >= 5) & (x <= 35))
    out = clean(t, rails)
    q = quality(t, out)
    assert q["polylines"] == 1 and q["single_edge_share"] == 0
    assert out.sum() <= 40


def test_a_short_gap_is_closed_and_a_long_one_is_not() -> None:
    t = grid()
    two = edges_where(t, lambda x, y: (y == 10) & (((x >= 5) & (x <= 18))
                                                   | ((x >= 21) & (x <= 35))))
    out = clean(t, two)
    assert quality(t, out)["polylines"] == 1
    far = edges_where(t, lambda x, y: (y == 10) & (((x >= 1) & (x <= 14))
                                                   | ((x >= 27) & (x <= 39))))
    out = clean(t, far)
    assert quality(t, out)["polylines"] == 2
    np.testing.assert_array_equal(out, far)  # already clean: nothing changes


def test_gaps_are_closed_only_ahead_of_a_curve_end() -> None:
    t = grid()
    # a line ending at x = 18 and a parallel line 3 away beside it (not ahead)
    side = edges_where(t, lambda x, y: ((y == 10) & (x >= 5) & (x <= 18))
                       | ((y == 13) & (x >= 5) & (x <= 18)))
    np.testing.assert_array_equal(clean(t, side), side)


def test_short_fragments_are_dropped() -> None:
    t = grid()
    line = edges_where(t, lambda x, y: (y == 10) & (x >= 5) & (x <= 35))
    speck = edges_where(t, lambda x, y: (y == 3) & (x >= 20) & (x <= 22))
    out = clean(t, line | speck)
    np.testing.assert_array_equal(out, line)
    out = clean(t, line | speck, params=curves.CurveParams(min_length=1.0))
    np.testing.assert_array_equal(out, line | speck)


def test_a_junction_survives() -> None:
    t = grid()
    tee = edges_where(t, lambda x, y: ((y == 10) & (x >= 5) & (x <= 35))
                      | ((x == 20) & (y >= 10) & (y <= 19)))
    out = clean(t, tee)
    np.testing.assert_array_equal(out, tee)


def test_a_broken_loop_is_closed() -> None:
    V, F, crease = shapes.lens(n_rings=20, n_around=96)
    t = Topology.from_arrays(V, F)
    on = np.zeros(len(V), dtype=bool)
    on[crease] = True
    ring = on[t.ev].all(axis=1)
    broken = ring.copy()
    gap = on[t.ev].all(axis=1) & np.isin(t.ev, crease[10:12]).any(axis=1)
    broken[gap] = False
    assert quality(t, broken)["polylines"] == 1  # a path, no longer a loop
    out = clean(t, broken)
    deg = np.bincount(t.ev[out].ravel(), minlength=len(V))
    assert (deg[deg > 0] == 2).all()  # a loop again
    assert out.sum() >= ring.sum() - 1


def test_empty_and_wrong_masks() -> None:
    t = grid(5, 5)
    assert not clean(t, np.zeros(len(t.ev), bool)).any()
    from voroskel.errors import InputError

    with pytest.raises(InputError, match="edges"):
        clean(t, np.zeros(3, bool))
