"""The parameters object: the paper's defaults and validation."""

from __future__ import annotations

import argparse
import json
import re

import pytest

from voroskel.errors import InputError
from voroskel.params import PARAM_FIELDS, Params


def test_paper_percentiles_follow_smoothing() -> None:
    assert Params(smooth_iterations=0).resolved_percentiles() == (3.0, 5.0)  # Fig. 13/14
    assert Params(smooth_iterations=5).resolved_percentiles() == (1.0, 3.0)  # Fig. 17
    assert Params(strong_percentile=2, weak_percentile=7).resolved_percentiles() == (2.0, 7.0)


def test_paper_distance_percentiles() -> None:
    p = Params()
    assert (p.inner_distance_percentile, p.outer_distance_percentile) == (40.0, 50.0)
    assert p.min_vertices == 10_000


def test_every_field_says_where_its_default_comes_from() -> None:
    for name, f in PARAM_FIELDS.items():
        # a section of the paper (2-4), optionally its figures
        assert re.fullmatch(r"[2-4](, Fig\. \d+(/\d+)?)?", f.metadata["section"]), name
        text = f.metadata["help"]
        assert "paper" in text or "ours" in text, f"{name}: says neither paper nor ours"


def test_command_line_options_round_trip() -> None:
    parser = argparse.ArgumentParser()
    Params.add_arguments(parser)
    ns = parser.parse_args(["--smooth-iterations", "3", "--no-distance-filter",
                            "--backend", "qhull", "--strong-percentile", "2"])
    p = Params.from_namespace(ns)
    assert p == Params(smooth_iterations=3, distance_filter=False, strong_percentile=2.0,
                       backend="qhull")
    # options not given keep the field defaults (they are absent from the namespace)
    assert Params.from_namespace(parser.parse_args([])) == Params()
    helps = {a.dest: a.help for a in parser._actions}
    for name, f in PARAM_FIELDS.items():
        assert f.metadata["help"] in helps[name] and f.metadata["section"] in helps[name]


@pytest.mark.parametrize("bad", [
    {"smooth_step": 0.0}, {"smooth_step": 1.5}, {"smooth_iterations": -1},
    {"subdivide": -1}, {"inner_distance_percentile": 120}, {"backend": "cgal?"},
    {"smooth_weights": "mean"}, {"strong_percentile": 10, "weak_percentile": 5},
])
def test_invalid_values_raise_input_error(bad: dict) -> None:
    with pytest.raises(InputError):
        Params(**bad)


def test_to_dict_is_json_and_has_resolved_percentiles() -> None:
    d = Params().to_dict()
    json.dumps(d)
    assert d["strong_percentile_used"] == 1.0 and d["weak_percentile_used"] == 3.0


def test_presets() -> None:
    from voroskel.presets import DEFAULT_PRESET, PRESETS

    # the dataclass defaults are the default preset, and every preset is valid
    assert Params() == Params.preset(DEFAULT_PRESET)
    for name in PRESETS:
        assert Params.preset(name).method in ("robust", "paper")
    paper = Params.preset("paper")
    assert paper.method == "paper"
    # the paper preset keeps every paper default
    for name, f in PARAM_FIELDS.items():
        if name != "method":
            assert getattr(paper, name) == f.default, name
    assert Params.preset("paper", smooth_iterations=0).resolved_percentiles() == (3.0, 5.0)
    with pytest.raises(InputError, match="unknown preset"):
        Params.preset("fast")


def test_preset_option_then_other_options() -> None:
    parser = argparse.ArgumentParser()
    Params.add_arguments(parser)
    p = Params.from_namespace(parser.parse_args(["--preset", "paper", "--smooth-iterations",
                                                 "0"]))
    assert p == Params.preset("paper", smooth_iterations=0)
    assert Params.from_namespace(parser.parse_args(["--method", "paper"])).method == "paper"
