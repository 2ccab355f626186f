"""Validation says the real reason, refuses what an analysis does not use,
and warns (or, with --strict, refuses) outside documented validity ranges."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from stabmap.case import load_case_text
from stabmap.cli import app
from stabmap.errors import CaseError

CRITICAL = """\
model: beam-thrust
analysis: critical
parameters: {sensor_station: 0.5}
sweep:
  control_gain: {values: [0.0, 1.0]}
solver: {max_thrust: 150.0}
"""
CONSTANT = """\
model: beam-thrust
analysis: constant
sweep:
  thrust: {start: 0.0, stop: 10.0, num: 3}
"""
WING_ROCK = """\
model: wing-rock
analysis: amplitude
sweep:
  alpha0_deg: {start: 20.0, stop: 60.0, num: 3}
solver: {simulate: false, continuation: {enabled: false}}
"""


def test_sweeping_thrust_under_critical_names_the_reason() -> None:
    text = CRITICAL.replace("control_gain: {values: [0.0, 1.0]}",
                            "thrust: {values: [1.0, 2.0]}")
    with pytest.raises(CaseError, match=r"sweep\.thrust: critical scans "
                                        r"thrust itself \(set solver\.max_thrust\); expected "
                                        "it left out"):
        load_case_text(text, "c.yaml")


def test_fixed_thrust_under_critical_is_refused_not_ignored() -> None:
    text = CRITICAL.replace("{sensor_station: 0.5}", "{sensor_station: 0.5, thrust: 50}")
    with pytest.raises(CaseError, match=r"c\.yaml:3: parameters\.thrust: critical scans "
                                        r"thrust itself \(set solver\.max_thrust\); "
                                        "expected it left out"):
        load_case_text(text, "c.yaml")


def test_pulsation_under_constant_has_no_effect() -> None:
    swept = CONSTANT + "  thrust_ratio: {values: [0.1, 0.2]}\n"
    with pytest.raises(CaseError, match=r"sweep\.thrust_ratio: has no effect on this "
                                        "analysis"):
        load_case_text(swept, "c.yaml")
    fixed = CONSTANT.replace("analysis: constant\n",
                             "analysis: constant\nparameters: {forcing_frequency: 2.0}\n")
    with pytest.raises(CaseError, match=r"parameters\.forcing_frequency: has no effect"):
        load_case_text(fixed, "c.yaml")


def test_unused_parameters_are_not_stored_as_used() -> None:
    case = load_case_text(CONSTANT, "c.yaml")
    stored = case.normalised()["parameters"]
    assert not {"thrust_ratio", "forcing_frequency", "longitudinal_frequency"} & set(stored)
    assert {"modes", "control_gain", "sensor_station", "basis"} <= set(stored)
    critical = load_case_text(CRITICAL, "c.yaml").normalised()["parameters"]
    assert "thrust" not in critical


def test_alpha0_beyond_the_aero_fit_warns_and_strict_refuses() -> None:
    case = load_case_text(WING_ROCK, "w.yaml")
    assert len(case.warnings) == 1
    assert case.warnings[0] == (
        "w.yaml:4: sweep.alpha0_deg: 20 .. 60 leaves 20 .. 40 [degree], the range the "
        "model's data are documented for (the paper's Appendix B aerodynamic fit)")
    with pytest.raises(CaseError, match=r"sweep\.alpha0_deg: 20 \.\. 60 leaves 20 \.\. 40 "
                                        r".*expected values inside it \(--strict\)"):
        load_case_text(WING_ROCK, "w.yaml", strict=True)
    inside = WING_ROCK.replace("stop: 60.0", "stop: 40.0")
    assert load_case_text(inside, "w.yaml", strict=True).warnings == ()


def test_own_aero_data_is_not_held_to_the_appendix_b_range() -> None:
    own = WING_ROCK.replace("sweep:", """parameters:
  aero:
    rolling_moment: [{coefficients: [-0.01], powers: {roll_rate: 1}}]
    pitching_moment: [{coefficients: [-0.1], powers: {alpha: 1}}]
sweep:""")
    assert load_case_text(own, "w.yaml").warnings == ()


def test_cli_prints_the_warning_and_strict_exits_2(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "w.yaml").write_text(WING_ROCK)
    shown = CliRunner().invoke(app, ["validate", "w.yaml"])
    assert shown.exit_code == 0, shown.output
    assert shown.stderr.startswith("warning: w.yaml:4: sweep.alpha0_deg: 20 .. 60 leaves")
    strict = CliRunner().invoke(app, ["validate", "w.yaml", "--strict"])
    assert strict.exit_code == 2
    assert strict.stderr.count("\n") == 1 and "(--strict)" in strict.stderr
    refused = CliRunner().invoke(app, ["run", "w.yaml", "--strict", "--no-plot"])
    assert refused.exit_code == 2 and not (tmp_path / "results").exists()
