"""The robust method's per-vertex feature strength: on the surface, in surface.ply."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import voroskel
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop
from voroskel.mesh.read import read_ply_elements
from voroskel.mesh.subdivision import loop_subdivide_arrays, refine_vertex_values
from voroskel.mesh.topology import edge_topology
from voroskel.output import read_outputs, write_outputs


def test_a_new_vertex_takes_the_mean_of_its_edge() -> None:
    V, F = shapes.icosphere(1)
    n = len(V)
    values = np.random.default_rng(0).normal(size=n)
    Vf, Ff = loop_subdivide_arrays(V, F, 1)
    fine = edge_topology(Ff, len(Vf)).edges
    got = refine_vertex_values(n, fine, values)
    assert len(got) == len(Vf) == n + len(edge_topology(F, n).edges)
    np.testing.assert_array_equal(got[:n], values)
    for j in range(n, len(Vf)):  # its two old neighbours, found edge by edge
        old = [int(a if b == j else b) for a, b in fine if j in (a, b) and min(a, b) < n]
        assert len(old) == 2
        assert got[j] == 0.5 * (values[old[0]] + values[old[1]])


def test_strength_is_high_on_the_lines_and_low_off_them() -> None:
    # the ellipsoid's crests: its whole surface is anisotropic, the lines only are strong
    r = voroskel.extract(shapes.ellipsoid())
    s = r.array(prop.V_FEATURE_STRENGTH)
    assert s.shape == (len(r.vertices),) and np.isfinite(s).all() and (s >= 0).all()
    on = np.unique(r.edges[r.array(prop.E_RIDGE) | r.array(prop.E_RAVINE)].ravel())
    off = np.setdiff1d(np.arange(len(s)), on)
    assert len(on) > 50
    assert np.median(s[on]) > 1.0 > np.percentile(s[off], 95)
    # a sphere has no feature: nothing near the strength of a seed
    sphere = voroskel.extract(shapes.icosphere(4)).array(prop.V_FEATURE_STRENGTH)
    assert sphere.max() < 0.2


def test_strength_is_written_and_read_back(tmp_path: Path) -> None:
    V, F, _ = shapes.stepped_block(h=0.1)
    r = voroskel.extract((V, F), subdivide=1)  # detected on the input, carried once
    s = r.array(prop.V_FEATURE_STRENGTH)
    assert len(s) == len(r.vertices) > len(V)
    write_outputs(r, tmp_path / "o")
    el = read_ply_elements(tmp_path / "o" / "surface.ply")
    np.testing.assert_allclose(el["vertex"]["feature_strength"], s, rtol=1e-6)
    np.testing.assert_allclose(read_outputs(tmp_path / "o").array(prop.V_FEATURE_STRENGTH),
                               s, rtol=1e-6)
    # the paper's recipe has no such field, and its surface.ply no column
    p = voroskel.extract((V, F), preset="paper", subdivide=0)
    assert prop.V_FEATURE_STRENGTH not in p.arrays
    write_outputs(p, tmp_path / "p")
    assert "feature_strength" not in read_ply_elements(tmp_path / "p" / "surface.ply")["vertex"]
