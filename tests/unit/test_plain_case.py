"""A well-formed case read without pydantic (stabmap.case.plain) against the schema.

:func:`plain_spec` must accept a case structure only where the pydantic
:class:`CaseSpec` accepts it, with the same values and types; the whole
validated case (normalised form, hash) must not depend on which route read
it; and a pulsating run of a plain case must not import pydantic at all.
"""

from __future__ import annotations

import json
import math
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import pydantic
import pytest

from stabmap.case import plain, validation
from stabmap.case.plain import plain_spec
from stabmap.case.schema import CaseSpec
from stabmap.case.validation import load_case, load_case_text
from stabmap.errors import CaseError
from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions
from stabmap.models.options import Options

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
REGRESSION = sorted((ROOT / "tests" / "regression" / "cases").glob("*.yaml"))

BASE: dict[str, Any] = {
    "name": "chart", "model": "beam-thrust", "analysis": "pulsating",
    "parameters": {"modes": 2, "thrust_ratio": 0.1},
    "sweep": {"thrust": {"start": 0.5, "stop": 26.5, "num": 4},
              "forcing_frequency": {"values": [0.1, 0.2, 1]}},
    "solver": {"method": "floquet"},
    "output": {"file": "results/x.h5", "style": "paper", "figure_slice": {"thrust": 0.5}},
}

ODD_VALUES: list[Any] = [None, True, False, 0, 1, -3, 2.5, -0.0, math.inf, -math.inf, math.nan,
                         2**53, 2**53 + 1, 10**400, "1", "linear", "log", "paper", "slide", "",
                         [], [1, 2.5], [True], ["1"], (1, 2), {}, {"a": 1}, {1: 2}, b"x"]


def _mutated(rng: random.Random) -> Any:
    """BASE with one to three of its values replaced, removed or added to."""
    case = {key: (dict(value) if isinstance(value, dict) else value)
            for key, value in BASE.items()}
    case["sweep"] = {name: dict(axis) for name, axis in BASE["sweep"].items()}
    for _ in range(rng.randint(1, 3)):
        target = rng.choice(["top", "axis", "output", "remove", "extra"])
        value = rng.choice(ODD_VALUES)
        if target == "top":
            case[rng.choice(list(BASE) + ["other"])] = value
        elif target == "axis" and isinstance(case.get("sweep"), dict) and case["sweep"]:
            axis = case["sweep"][rng.choice(list(case["sweep"]))]
            if isinstance(axis, dict):
                axis[rng.choice(["start", "stop", "num", "step", "values", "spacing", "x"])] = \
                    value
        elif target == "output" and isinstance(case.get("output"), dict):
            key = rng.choice(["file", "figure", "style", "figure_slice", "dpi"])
            case["output"][key] = value if key != "figure_slice" or rng.random() < 0.5 \
                else {"thrust": value}
        elif target == "remove":
            case.pop(rng.choice(list(BASE)), None)
        elif isinstance(case.get("sweep"), dict):
            case["sweep"][rng.choice(["modes", 3, "gain"])] = rng.choice(
                [value, {"values": [value]}, {"start": value, "stop": 1.0, "num": 2}])
    return case


def _shape(spec: Any) -> Any:
    """Every value of a spec with its type (1 and 1.0 differ)."""
    if isinstance(spec, (plain.PlainSpec, plain.PlainAxis, plain.PlainOutput,
                         pydantic.BaseModel)):
        names = ("name", "model", "analysis", "parameters", "sweep", "solver", "output",
                 "start", "stop", "num", "step", "values", "spacing", "file", "figure",
                 "style", "figure_slice")
        return {name: _shape(getattr(spec, name)) for name in names if hasattr(spec, name)}
    if isinstance(spec, dict):
        return {key: _shape(value) for key, value in spec.items()}
    if isinstance(spec, list):
        return [_shape(value) for value in spec]
    return (type(spec).__name__, repr(spec))


def test_plain_spec_accepts_only_what_the_schema_accepts_with_its_values() -> None:
    rng = random.Random(7)
    cases = [BASE, {}, None, [], {"model": "beam-thrust"}] + [_mutated(rng) for _ in range(8000)]
    plain_count = refused = 0
    for case in cases:
        try:
            expected: Any = _shape(CaseSpec.model_validate(case))
        except pydantic.ValidationError:
            expected = None
        got = plain_spec(case)
        refused += expected is None
        if got is not None:
            plain_count += 1
            assert expected is not None, case
            assert _shape(got) == expected, case
    assert plain_count > 500 and refused > 500, (plain_count, refused)


def _schema_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every case through pydantic, as before stabmap.case.plain and Options."""
    monkeypatch.setattr(validation, "plain_spec", lambda data: None)
    monkeypatch.setattr(validation, "plain_structured", lambda schema, value: False)
    monkeypatch.setattr(Options, "fast_values", classmethod(lambda cls, data: None))


@pytest.mark.parametrize("case_file", CONFIGS + REGRESSION, ids=lambda p: p.stem)
def test_a_case_is_the_same_by_either_route(case_file: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    fast = load_case(case_file)
    _schema_only(monkeypatch)
    slow = load_case(case_file)
    assert fast.normalised() == slow.normalised() and fast.sha256 == slow.sha256
    assert fast.solver == slow.solver and type(fast.solver) is type(slow.solver)
    assert (fast.output_file, fast.figure_file, fast.name) == \
        (slow.output_file, slow.figure_file, slow.name)


# case_sha256 of the regression cases as main 4192cbe (every case through
# pydantic) computed them: a run interrupted before this change resumes after it
# only if its hash is unchanged.  (The stored maps hold older hashes: the
# normalised case gained solver settings since they were written.)
EARLIER_HASHES = {
    "beal_constant_small": "4c51b619b1e7bf85",
    "beal_pulsating_small": "787e20a251136596",
    "tomita_small": "c45a886be98e10b5",
    "wingrock_small": "593a40d1dc8d56be",
}


@pytest.mark.parametrize("case_file", REGRESSION, ids=lambda p: p.stem)
def test_case_hash_is_the_one_of_the_pydantic_route_before(case_file: Path, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    monkeypatch.chdir(tmp_path)
    assert load_case(case_file).sha256[:16] == EARLIER_HASHES[case_file.stem]


def test_a_pulsating_run_of_a_plain_case_imports_no_pydantic(tmp_path: Path) -> None:
    case = tmp_path / "chart.yaml"
    case.write_text("model: beam-thrust\nanalysis: pulsating\n"
                    "parameters: {modes: 2, basis: free-free}\n"
                    "sweep: {thrust: {values: [10.0]}, forcing_frequency: {values: [1.0]}}\n"
                    "solver: {method: floquet, edge_tolerance: 1.0e-8}\n")
    script = ("import atexit, sys\n"
              "atexit.register(lambda: print(sorted(m for m in sys.modules if m.startswith("
              "('pydantic', 'stabmap.case.schema')) and m != 'pydantic.plugin._loader'), "
              "flush=True))\n"
              "from stabmap.cli_run import main\n"
              f"sys.argv = ['stabmap', 'run', {str(case)!r}, '-o', "
              f"{str(tmp_path / 'chart.h5')!r}, '--no-plot', '--quiet']\n"
              "main()\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path)
    assert done.returncode in (0, 3), done.stderr
    assert done.stdout.splitlines()[-1] == "[]"


def test_a_refusal_still_names_the_field(tmp_path: Path) -> None:
    """Cases the plain routes leave to pydantic keep pydantic's messages."""
    case = tmp_path / "chart.yaml"
    case.write_text("model: beam-thrust\nanalysis: pulsating\nparameters: {modes: 2}\n"
                    "sweep: {thrust: {values: [10.0]}, forcing_frequency: {values: [1.0]}}\n"
                    "solver: {edge_tolerance: 1.0}\n")
    with pytest.raises(Exception, match=r"solver\.edge_tolerance: expected less than or "
                                         r"equal to 0\.01; got 1\.0"):
        load_case(case, working=tmp_path)


# YAML spellings of a solver value: YAML 1.2 and 1.1 numbers, explicit tags,
# bounds and their neighbours, huge, signed-zero and non-finite values
YAML_VALUES = ["1", "0", "-0", "-0.0", "+1", "8.0", "1e-8", "1E-8", "1.e-3", ".5", "1_0.5",
               "0x10", "0o17", "017", "1:30", "1_000", ".inf", "-.inf", ".nan", "!!float 1",
               "!!float '1e-8'", "!!int 8", "!!int '0x10'", "!!str 8", "'8'", "!!bool true",
               "yes", "on", "~", "''", "floquet", "hill", "Floquet", "!!str hill", "[1]", "{}",
               "2001-12-14", "!!binary aGk=", "9007199254740992", "9007199254740993",
               "100000000000000000000", "1e400", "4.9e-324", "0.1", "0.09999999999999999",
               "0.01", "0.010000000000000002", "100", "100.0", "100.00000000000001", "20.0",
               "16", "15", "200", "201", "!!float 0x10", "!!bool maybe"]


def _outcome(text: str, working: Path) -> Any:
    try:
        case = load_case_text(text, "c.yaml", working=working)
    except CaseError as error:
        return str(error)
    return (case.sha256, json.dumps(case.normalised(), sort_keys=True),
            [(name, type(value).__name__, repr(value))
             for name, value in case.solver.model_dump().items()])


def test_yaml_solver_values_are_read_as_by_the_schema_alone(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every YAML spelling of every pulsating solver setting: the same
    acceptance, values, types, hash and one-line refusal by either route."""
    head = ("model: beam-thrust\nanalysis: pulsating\nparameters: {modes: 2}\n"
            "sweep: {thrust: {values: [10.0]}, forcing_frequency: {values: [1.0]}}\n")
    texts = [head + f"solver:\n  {name}: {value}\n"
             for name in list(PulsatingOptions.model_fields) + ["unknown"]
             for value in YAML_VALUES]
    fast = [_outcome(text, tmp_path) for text in texts]
    _schema_only(monkeypatch)
    slow = [_outcome(text, tmp_path) for text in texts]
    for text, got, expected in zip(texts, fast, slow, strict=True):
        assert got == expected, text
    accepted = sum(not isinstance(outcome, str) for outcome in fast)
    assert 100 < accepted < len(texts) - 300, accepted
