"""The parameters object: one place for every number, its defaults and their reasons,
validation, the command line, and files that repeat a run."""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
from pathlib import Path

import pytest

from voroskel.errors import InputError
from voroskel.params import (
    FLAT,
    LEAVES,
    PARAM_FIELDS,
    CreaseParams,
    CrestParams,
    NoiseParams,
    Params,
    RobustParams,
)


def parse(*argv: str) -> Params:
    parser = argparse.ArgumentParser()
    Params.add_arguments(parser)
    return Params.from_namespace(parser.parse_args(list(argv)))


def test_paper_percentiles_follow_smoothing() -> None:
    assert Params(smooth_iterations=0).resolved_percentiles() == (3.0, 5.0)  # Fig. 13/14
    assert Params(smooth_iterations=5).resolved_percentiles() == (1.0, 3.0)  # Fig. 17
    assert Params(strong_percentile=2, weak_percentile=7).resolved_percentiles() == (2.0, 7.0)


def test_paper_distance_percentiles() -> None:
    p = Params()
    assert (p.inner_distance_percentile, p.outer_distance_percentile) == (40.0, 50.0)
    assert p.min_vertices == 10_000


def test_every_parameter_has_a_meaning_and_a_reason() -> None:
    assert len(FLAT) == len(LEAVES) >= 80  # the robust method's numbers are all here
    for name, f in LEAVES.items():
        assert len(f.metadata["help"]) > 15, name
        assert len(f.metadata["why"]) > 5, name
    for name, f in PARAM_FIELDS.items():
        if "group" in f.metadata:
            continue
        # the pipeline's fields: a section of the paper (2-4), optionally its figures
        section = f.metadata["section"]
        assert re.fullmatch(r"([2-4](, Fig\. \d+(/\d+)?)?|input|output)", section), name
        why = f.metadata["why"]
        assert any(w in why for w in ("paper", "ours", "Measured", "safeguard", "backend",
                                      "STL")), f"{name}: {why}"


def test_the_sections_hold_each_stage_and_flat_names_are_unique() -> None:
    p = Params()
    assert isinstance(p.robust, RobustParams)
    assert isinstance(p.robust.noise, NoiseParams)
    assert isinstance(p.robust.creases, CreaseParams)
    assert isinstance(p.robust.crests, CrestParams)
    assert FLAT["creases_pca_radius"] == ("robust", "creases", "pca_radius")
    assert FLAT["sensitivity"] == ("robust", "sensitivity")
    assert FLAT["smooth_step"] == ("smooth_step",)
    # one flat name per leaf: the paths are distinct and every leaf is reached
    assert len(set(FLAT.values())) == len(FLAT)
    assert set(p.to_flat()) == set(FLAT)


def test_command_line_options_round_trip() -> None:
    p = parse("--smooth-iterations", "3", "--no-distance-filter", "--backend", "qhull",
              "--strong-percentile", "2", "--sensitivity", "1.5", "--creases-pca-radius",
              "2.5", "--crests-rho-min", "5", "--noise-max-centres", "500")
    assert p == Params().replace(smooth_iterations=3, distance_filter=False,
                                 strong_percentile=2.0, backend="qhull", sensitivity=1.5,
                                 creases_pca_radius=2.5, crests_rho_min=5.0,
                                 noise_max_centres=500)
    assert p.robust.creases.pca_radius == 2.5 and p.robust.noise.max_centres == 500
    # options not given keep the defaults (they are absent from the namespace)
    assert parse() == Params()
    parser = argparse.ArgumentParser()
    Params.add_arguments(parser)
    helps = {a.dest: a.help for a in parser._actions}
    for name, f in LEAVES.items():
        assert f.metadata["help"].replace("%", "%%") in helps[name], name


def test_help_groups_the_robust_parameters_by_stage() -> None:
    parser = argparse.ArgumentParser()
    Params.add_arguments(parser)
    groups = {g.title: [a.dest for a in g._group_actions] for g in parser._action_groups}
    creases = next(v for k, v in groups.items() if "sharp creases" in k)
    crests = next(v for k, v in groups.items() if "smooth crests" in k)
    noise = next(v for k, v in groups.items() if "noise level" in k)
    assert set(creases) == {n for n in FLAT if n.startswith("creases_")}
    assert set(crests) == {n for n in FLAT if n.startswith("crests_")}
    assert set(noise) == {n for n in FLAT if n.startswith("noise_")}
    parser.format_help()  # every help string formats (a bare % would not)


@pytest.mark.parametrize("bad", [
    {"smooth_step": 0.0}, {"smooth_step": 1.5}, {"smooth_iterations": -1},
    {"subdivide": -1}, {"inner_distance_percentile": 120}, {"backend": "cgal?"},
    {"smooth_weights": "mean"}, {"strong_percentile": 10, "weak_percentile": 5},
    {"sensitivity": 0.0}, {"crests_rho_min": 10.0}, {"creases_band_strength": 0.1},
    {"noise_quantile": 0.0}, {"creases_exact_angle": 200.0}, {"crests_tukey": float("nan")},
    {"noise_rounds": 0}, {"merge_tolerance": -1.0},
])
def test_invalid_values_raise_input_error(bad: dict) -> None:
    with pytest.raises(InputError):
        Params().replace(**bad)


def test_values_of_the_wrong_type_are_refused() -> None:
    with pytest.raises(InputError, match="noise_min_points must be a number"):
        Params().replace(noise_min_points="nine")
    with pytest.raises(InputError, match="distance_filter must be bool"):
        Params.from_dict({"distance_filter": 1})
    # integers written as 9.0 by some tool stay exact integers
    assert Params.from_dict({"noise_min_points": 9.0}).robust.noise.min_points == 9


def test_to_dict_is_json_and_has_the_values_in_use() -> None:
    d = Params().to_dict()
    json.dumps(d)
    assert d["strong_percentile_used"] == 1.0 and d["weak_percentile_used"] == 3.0
    assert d["robust"]["creases"]["pca_radius"] == 3.0
    used = Params().replace(sensitivity=2.0).to_dict()["robust"]["thresholds_used"]
    assert used["creases_band_strength"] == pytest.approx(0.01)
    assert used["crests_weak_strength"] == pytest.approx(1.0)


def test_a_summary_round_trips_every_parameter(tmp_path: Path) -> None:
    p = Params.preset("paper").replace(smooth_step=0.25, sensitivity=1.7, crests_gap_cos=0.6)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({"voroskel_version": "x", "params": p.to_dict()}))
    assert Params.from_file(path) == p
    # a plain object of some parameters, flat or nested, changes only those
    part = tmp_path / "some.json"
    part.write_text(json.dumps({"sensitivity": 0.5, "robust": {"crests": {"rho_max": 8.0}}}))
    q = Params.from_file(part)
    assert q == Params().replace(sensitivity=0.5, crests_rho_max=8.0)


def test_bad_parameter_files_say_what_is_wrong(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    with pytest.raises(InputError, match="cannot read"):
        Params.from_file(path)
    path.write_text("{not json")
    with pytest.raises(InputError, match="not a JSON parameter file"):
        Params.from_file(path)
    path.write_text("[1, 2]")
    with pytest.raises(InputError, match="JSON object"):
        Params.from_file(path)
    path.write_text(json.dumps({"smoothness": 3, "robust": {"creases": {"radius": 1}}}))
    with pytest.raises(InputError, match=r"smoothness, robust\.creases\.radius"):
        Params.from_file(path)
    path.write_text(json.dumps({"smooth_step": 2.0}))
    with pytest.raises(InputError, match="smooth_step must be <= 1"):
        Params.from_file(path)


def test_params_option_starts_from_a_file_and_options_change_it(tmp_path: Path) -> None:
    path = tmp_path / "summary.json"
    base = Params.preset("paper").replace(smooth_iterations=4)
    path.write_text(json.dumps({"params": base.to_dict()}))
    assert parse("--params", str(path)) == base
    assert parse("--params", str(path), "--smooth-step", "0.3") == base.replace(smooth_step=0.3)
    with pytest.raises(InputError, match="--preset and --params"):
        parse("--params", str(path), "--preset", "paper")


def test_sensitivity_moves_every_strength_threshold_at_once() -> None:
    r = RobustParams()
    assert r.scaled() is r  # 1: the calibrated set as it is
    s = RobustParams(sensitivity=2.0).scaled()
    assert s.sensitivity == 1.0
    assert s.creases.band_strength == r.creases.band_strength / 2
    assert s.creases.seed_strength == r.creases.seed_strength / 2
    assert s.creases.exact_angle == r.creases.exact_angle  # not a strength: see the doc
    assert s.crests.weak_strength == r.crests.weak_strength / 2
    assert s.crests.strong_strength == r.crests.strong_strength / 2
    # and nothing else
    for sec in ("noise", "creases", "crests"):
        a, b = getattr(r, sec), getattr(s, sec)
        moved = {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}
        assert moved <= {"band_strength", "seed_strength", "weak_strength", "strong_strength"}


def test_presets() -> None:
    from voroskel.presets import DEFAULT_PRESET, PRESETS

    # the dataclass defaults are the default preset, and every preset is valid
    assert Params() == Params.preset(DEFAULT_PRESET)
    for name in PRESETS:
        assert Params.preset(name).method in ("robust", "paper")
    paper = Params.preset("paper")
    assert paper.method == "paper"
    # the paper preset keeps every other default
    flat, default = paper.to_flat(), Params().to_flat()
    assert {k for k in flat if flat[k] != default[k]} == {"method"}
    assert Params.preset("paper", smooth_iterations=0).resolved_percentiles() == (3.0, 5.0)
    with pytest.raises(InputError, match="unknown preset"):
        Params.preset("fast")


def test_preset_option_then_other_options() -> None:
    assert parse("--preset", "paper", "--smooth-iterations", "0") == \
        Params.preset("paper", smooth_iterations=0)
    assert parse("--method", "paper").method == "paper"
