"""A result folder read back is a read-only Result with the same accessors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import voroskel
from voroskel.datasets import shapes
from voroskel.mesh import properties as prop
from voroskel.output import read_outputs, write_outputs
from voroskel.result import Result


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Path]:
    V, F, _ = shapes.stepped_block(h=0.1)  # ridges and ravines both
    r = voroskel.extract((V, F), subdivide=0)
    out = tmp_path_factory.mktemp("res") / "out"
    write_outputs(r, out)
    return r, out


def test_read_back_has_the_accessors_of_a_result(written: tuple[Result, Path]) -> None:
    r, out = written
    back = read_outputs(out)
    assert isinstance(back, Result)
    np.testing.assert_allclose(back.vertices, r.vertices, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(back.faces, r.faces)
    np.testing.assert_array_equal(back.edges, r.edges)
    np.testing.assert_array_equal(back.edge_faces, r.edge_faces)
    for name in (prop.E_RIDGE, prop.E_RAVINE):
        np.testing.assert_array_equal(back.array(name), r.array(name))
        assert back.array(name).any()
    assert [p.tolist() for p in back.ridges] == [p.tolist() for p in r.ridges]
    assert [p.tolist() for p in back.ravines] == [p.tolist() for p in r.ravines]
    assert back.params == r.params
    assert back.summary() == json.loads((out / "summary.json").read_text())
    assert back.warnings == back.summary()["warnings"]
    assert back.report.components == r.report.components
    for side in ("inner", "outer"):
        a, b = back.skeleton(side), r.skeleton(side)
        for name in (prop.V_VALID, prop.F_VALID, prop.E_KEPT, prop.E_STRONG,
                     prop.E_HYSTERESIS):
            np.testing.assert_array_equal(a.array(name), b.array(name), err_msg=name)
        np.testing.assert_allclose(a.array(prop.E_COS_PHI), b.array(prop.E_COS_PHI),
                                   atol=1e-6, equal_nan=True)
        ok = b.array(prop.V_VALID)
        np.testing.assert_allclose(a.points[ok], b.points[ok], atol=1e-6)
        assert np.isnan(a.points[~ok]).all()
        assert a.counts == b.counts
        assert a.thresholds.keys() == b.thresholds.keys()


def test_read_back_is_read_only_and_says_what_it_lacks(written: tuple[Result, Path]
                                                       ) -> None:
    _, out = written
    back = read_outputs(out)
    with pytest.raises(ValueError):
        back.array(prop.E_RIDGE)[0] = True
    with pytest.raises(ValueError):
        back.skeleton("inner").points[0, 0] = 1.0
    with pytest.raises(voroskel.InputError, match=r"holds no 'v:pole_inner' .*\(it holds "
                       r"e:ravine, e:ridge, v:feature_strength, v:normal"):
        back.array(prop.V_POLE_INNER)
    # the summary is a copy: changing it changes nothing stored
    s = back.summary()
    s["features"]["ridge_edges"] = -1
    assert back.summary()["features"]["ridge_edges"] > 0


def test_the_keys_of_earlier_versions_still_work(written: tuple[Result, Path]) -> None:
    r, out = written
    back = read_outputs(out)
    assert set(back.keys()) == {"surface", "inner", "outer", "ridges", "ravines", "summary"}
    assert "summary" in back and "surface" in back
    np.testing.assert_array_equal(back["surface"][prop.E_RIDGE], r.array(prop.E_RIDGE))
    assert back["summary"]["mesh"]["vertices"] == len(r.vertices)
    assert len(back["inner"]["V"]) == int(r.skeleton("inner").array(prop.V_VALID).sum())


def test_a_folder_whose_files_do_not_belong_together_is_refused(
        written: tuple[Result, Path], tmp_path: Path) -> None:
    _, out = written
    # another mesh's skeleton beside this surface
    other = voroskel.extract(shapes.icosphere(3), subdivide=0)
    mixed = tmp_path / "mixed"
    write_outputs(other, mixed)
    (mixed / "surface.ply").write_bytes((out / "surface.ply").read_bytes())
    with pytest.raises(voroskel.InputError, match="not a complete folder written by"):
        read_outputs(mixed)
