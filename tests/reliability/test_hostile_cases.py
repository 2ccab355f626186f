"""Hostile and malformed case files: exit 2, fast, one line, no output.

Every fixture in ``cases/`` is listed here with the line, the YAML path and a
fragment of the expected value the message must name.  Each is run through
``stabmap validate`` and ``stabmap run`` in-process (typer's CliRunner), and a
representative one of each kind also as a real subprocess, timed.
"""

from __future__ import annotations

import resource
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stabmap.case import load_case, load_yaml
from stabmap.cli import app
from tests.toy_model import CLI

CASES = Path(__file__).parent / "cases"

# fixture -> (line or None where no line is known, YAML path or None, fragment
# of what was expected)
HOSTILE: dict[str, tuple[int | None, str | None, str]] = {
    # unknown keys (typos)
    "unknown_top_key": (4, "paramters", "unknown key; expected one of: analysis, model"),
    "unknown_axis_key": (5, "sweep.a.nmu", "expected one of: num, spacing, start, step"),
    "unknown_solver_key": (7, "solver.dealy", "expected one of: delay, finalize_delay"),
    "unknown_parameter": (6, "parameters.bb", "expected one of: a, b, count"),
    "unknown_output_key": (7, "output.fiel",
                           "expected one of: figure, figure_slice, file, style"),
    "unknown_model": (2, "model", "expected one of: beam-thrust"),
    "unknown_analysis": (2, "analysis", "expected one of: map"),
    "unknown_sweep_axis": (5, "sweep.alpha", "expected one of: a, b, count"),
    # wrong types
    "wrong_type_parameter": (4, "parameters.b", "expected a number; got 'fast'"),
    "wrong_type_bool_parameter": (5, "parameters.b", "expected a number; got True"),
    "wrong_type_num": (4, "sweep.a.num", "expected a valid integer; got 'ten'"),
    "wrong_type_float_num": (5, "sweep.a.num", "expected a valid integer; got 4.5"),
    "wrong_type_sweep": (4, "sweep", "expected a valid dictionary"),
    "wrong_type_solver": (6, "solver.harmonics", "expected a valid integer"),
    "wrong_type_integer_parameter": (5, "parameters.count", "expected an integer; got 1.5"),
    "wrong_type_bool_axis": (6, "sweep.a.start", "expected a valid number; got True"),
    "wrong_type_quoted_number": (5, "sweep.a.values[1]", "expected a valid number; got '4'"),
    "wrong_type_bool_solver": (6, "solver.delay", "expected a valid number; got True"),
    "not_a_mapping": (1, None, "expected a mapping with model, analysis"),
    # missing required fields
    "missing_sweep": (1, "sweep", "required field missing; expected"),
    "missing_model": (1, "model", "expected one of: beam-thrust"),
    "missing_analysis": (1, "analysis", "expected one of: map"),
    "missing_axis_stop": (4, "sweep.a", "expected {values: [...]} or {start, stop, num}"),
    # out of range values
    "negative_modes": (5, "parameters.modes", "expected an integer >= 1; got -2"),
    "sensor_station_above_one": (6, "parameters.sensor_station",
                                 "expected a number <= 1; got 1.5"),
    "sensor_station_negative": (5, "parameters.sensor_station",
                                "expected a number >= 0; got -0.1"),
    "sensor_station_swept_outside": (7, "sweep.sensor_station",
                                     "expected a number <= 1; got 1.2"),
    "out_of_range_parameter": (5, "parameters.b", "expected a number >= 0; got -1.0"),
    "num_zero": (4, "sweep.a.num", "expected an integer >= 1; got 0"),
    "num_negative": (4, "sweep.a.num", "expected an integer >= 1; got -3"),
    "stop_below_start": (5, "sweep.a.step", "expected a step of the sign of stop - start"),
    "step_zero": (4, "sweep.a.step", "expected a finite non-zero step"),
    "num_and_step": (4, "sweep.a", "expected exactly one of num or step"),
    "values_not_monotonic": (4, "sweep.a", "expected strictly monotonic"),
    "nan_parameter": (4, "parameters.b", "expected a finite number; got nan"),
    "log_spacing_nonpositive": (4, "sweep.a.spacing", "expected start > 0 and stop > 0"),
    "too_many_axes": (3, "sweep", "expected 1 to 3 axes; got 4"),
    "bad_name": (1, "name", "expected letters, digits"),
    # numbers at the edge of floating point (issue 10: tracebacks before)
    "step_span_overflow": (4, "sweep.a", "expected at most 5000000 points; got about"),
    "step_span_underflow": (4, "sweep.a", "expected at most 5000000 points; got about"),
    "huge_integer_parameter": (6, "parameters.b", "expected a finite number (at most about "
                               "1.8e308); got an integer of 330 digits"),
    "huge_num": (4, "sweep.a.num", "expected at most 5000000 points; got an integer of "
                 "300 digits"),
    "nan_in_values": (4, "sweep.a.values[1]", "expected a number; got NaN"),
    # a model's solver option used as given: reversed, NaN, infinite or huge
    # ends scanned nothing and the file said "no onset" (exit 0, status 0)
    # although roll_damping changes sign between 25 and 30 deg
    **{f"onset_search_{kind}": (8, "solver.onset_search_deg",
                                "expected two finite ascending angles [lower, upper] in degree "
                                f"with 0 < lower < upper < 90 (the range of alpha0_deg); got {got}")
       for kind, got in (("reversed", "[40.0, 20.0]"), ("huge", "[-1e+308, 1e+308]"))},
    # a NaN or infinite end is refused by the options' finiteness, naming the end
    "onset_search_nan": (8, "solver.onset_search_deg[0]", "expected a finite number; got nan"),
    "onset_search_infinite": (8, "solver.onset_search_deg[1]",
                              "expected a finite number; got inf"),
    # names and paths that no file system holds (issue 10)
    "name_too_long": (1, "name", "expected at most 239"),
    "output_path_too_long": (6, "output.file", "expected at most 4032"),
    "output_newline": (6, "output.file", "control character '\\n'; expected a path of "
                       "printable characters"),
    # grids too large to allocate
    "grid_too_large": (4, "sweep", "expected a smaller sweep"),
    "axis_too_large": (4, "sweep.a.num", "expected at most 5000000 points"),
    "step_too_fine": (5, "sweep.a", "expected at most 5000000 points"),
    # YAML hazards
    "duplicate_key": (5, "parameters.b", "duplicate key; expected each key once"),
    "duplicate_top_key": (5, "sweep", "duplicate key; expected each key once"),
    "billion_laughs": (3, "b[0]", "aliases (*a) are not allowed; expected each value"),
    "alias_in_case": (6, "parameters.a", "aliases (*two) are not allowed"),
    "merge_key": (3, "parameters", "expected plain string keys"),
    "python_object_tag": (4, "parameters.b", "python/object/apply:os.system' is not allowed"),
    "python_name_tag": (1, "model", "python/name:os.system' is not allowed"),
    "custom_tag": (4, "sweep.a", "'!range' is not allowed; expected plain YAML values"),
    "invalid_yaml": (5, None, "not valid YAML"),
    "nested_too_deep": (6, None, "nested more than 64 levels deep; expected a small case"),
    "nested_too_deep_999": (6, None, "nested more than 64 levels deep; expected a small"),
    # output paths
    "output_escapes_parent": (6, "output.file", "leaves the working directory; expected"),
    "output_escapes_absolute": (6, "output.file", "leaves the working directory; expected"),
    "output_escapes_nested": (7, "output.file", "leaves the working directory; expected"),
    "figure_escapes": (7, "output.figure", "leaves the working directory; expected"),
    "output_directory_slash": (6, "output.file", "is a directory; expected a file path"),
    "output_directory_dot": (6, "output.file", "is a directory; expected a file path"),
    "output_existing_directory": (7, "output.file", "is a directory; expected a file path"),
    "figure_is_output": (8, "output.figure", "is also the output file; expected a different"),
    "output_is_case_file": (7, "output.file", "is the case file itself; expected a different"),
    # not a case at all
    "empty": (None, None, "the case file is empty; expected a mapping"),
    "comments_only": (None, None, "the case file is empty; expected a mapping"),
    "non_utf8": (3, None, "is not UTF-8; expected UTF-8 text"),
}
VALID = {"float_without_point"}
NEEDS_BEAM_THRUST = {"negative_modes", "sensor_station_above_one", "sensor_station_negative",
                     "sensor_station_swept_outside"}
# one of each kind, also run as a real subprocess and timed
SUBPROCESS = ["unknown_top_key", "wrong_type_parameter", "missing_sweep", "negative_modes",
              "sensor_station_above_one", "num_zero", "stop_below_start", "grid_too_large",
              "duplicate_key", "billion_laughs", "python_object_tag",
              "output_escapes_parent", "output_existing_directory", "empty", "non_utf8",
              "step_span_overflow", "huge_integer_parameter", "nested_too_deep_999",
              "name_too_long"]
# Promise: exit 2 in under a second.  Measured as CPU time (user + system) of
# the subprocess, which includes the interpreter start and the imports of
# numpy, pydantic, yaml and typer (about 0.35 s on an idle core): CPU time is
# what the process costs whatever else the machine runs, so the test does not
# flake on a loaded CI runner.  Wall time gets a loose bound that catches hangs.
SUBPROCESS_CPU_SECONDS = 1.0
# In-process the work is parsing and validation only: milliseconds.
IN_PROCESS_CPU_SECONDS = 1.0
HANG_SECONDS = 10.0


def _need_model(name: str) -> None:
    """Beam-thrust fixtures become real tests as soon as the model imports."""
    if name in NEEDS_BEAM_THRUST:
        pytest.importorskip("stabmap.models.beam_thrust")
        from stabmap.models import get_analysis

        try:
            get_analysis("beam-thrust", "constant")
        except (ImportError, AttributeError):
            pytest.skip("beam-thrust 'constant' not importable yet")


def _workspace(tmp_path: Path, name: str) -> tuple[Path, Path]:
    """A clean working directory holding only the fixture."""
    work = tmp_path / "work"
    work.mkdir()
    case = work / f"{name}.yaml"
    shutil.copyfile(CASES / f"{name}.yaml", case)
    if name == "output_existing_directory":
        (work / "taken.h5").mkdir()
    return work, case


def _listing(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _check_message(stderr: str, name: str) -> None:
    line, field, expected = HOSTILE[name]
    lines = [text for text in stderr.splitlines() if text.strip()]
    assert len(lines) == 1, f"{name}: expected one line, got:\n{stderr}"
    message = lines[0]
    assert "Traceback" not in stderr
    assert message.startswith(f"error: {name}.yaml"), message
    if line is not None:
        assert message.startswith(f"error: {name}.yaml:{line}: "), message
    if field is not None:
        assert f": {field}: " in message, message
    assert expected in message, message
    assert "expected" in message, message


def test_every_fixture_is_listed() -> None:
    on_disk = {path.stem for path in CASES.glob("*.yaml")}
    assert on_disk == set(HOSTILE) | VALID


@pytest.mark.parametrize("name", sorted(HOSTILE))
@pytest.mark.parametrize("command", ["validate", "run"])
def test_hostile_case_in_process(name: str, command: str, tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _need_model(name)
    work, case = _workspace(tmp_path, name)
    before = _listing(tmp_path)
    monkeypatch.chdir(work)
    started, cpu_started = time.perf_counter(), time.process_time()
    result = CliRunner().invoke(app, [command, case.name] +
                                (["--no-plot"] if command == "run" else []))
    elapsed, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    _check_message(result.stderr, name)
    assert cpu < IN_PROCESS_CPU_SECONDS and elapsed < HANG_SECONDS
    assert _listing(tmp_path) == before  # no output, no checkpoint, no results/
    assert not Path("/tmp/stabmap-escaped.h5").exists()


@pytest.mark.parametrize("name", SUBPROCESS)
def test_hostile_case_subprocess(name: str, tmp_path: Path, record_property) -> None:
    _need_model(name)
    work, case = _workspace(tmp_path, name)
    before = _listing(tmp_path)
    before_children = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    process = subprocess.run([*CLI, "run", case.name], cwd=work, capture_output=True,
                             text=True, timeout=30)
    elapsed = time.perf_counter() - started
    after_children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after_children.ru_utime - before_children.ru_utime
           + after_children.ru_stime - before_children.ru_stime)
    assert process.returncode == 2, process.stderr
    assert process.stdout == ""
    _check_message(process.stderr, name)
    record_property("exit_2_cpu_seconds", round(cpu, 3))
    assert cpu < SUBPROCESS_CPU_SECONDS, f"{name}: exit 2 took {cpu:.2f} s of CPU"
    assert elapsed < HANG_SECONDS
    assert _listing(tmp_path) == before


def test_float_without_decimal_point_loads_as_float(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    shutil.copyfile(CASES / "float_without_point.yaml", tmp_path / "case.yaml")
    case = load_case("case.yaml")
    assert type(case.fixed["b"]) is float and case.fixed["b"] == 1e-6
    assert case.solver.delay == 1e-6
    assert case.axes["a"].tolist() == [1.0, 2.0, 30.0]
    data, _ = load_yaml("x: 1e-6\ny: 2E3\nz: -1e+2\nw: 1.5e-3\nv: 12\n")
    assert data == {"x": 1e-6, "y": 2000.0, "z": -100.0, "w": 1.5e-3, "v": 12}
    assert [type(data[k]) for k in "xyzwv"] == [float] * 4 + [int]
    result = CliRunner().invoke(app, ["validate", "case.yaml"])
    assert result.exit_code == 0, result.output


# --------------------------------------------------------------------------
# Structured values and solver options of the real models (issue val10):
# NaN, inf, booleans and quoted numbers inside a structure, a station list,
# an aerodynamic model or a nested solver mapping, unbounded exponents and
# tolerances.  Each was accepted (and ran, or hung) before.
# --------------------------------------------------------------------------

def _spin(parameters: str = "", solver: str = "") -> str:
    return ("model: spinning-rocket\nanalysis: boundary\n" + parameters +
            "sweep: {spin: {start: 0.0, stop: 1.5, num: 4}, "
            "speed: {start: 0.0, stop: 4.0, num: 4}}\n" + solver)


def _stations(nose_cl: str) -> str:
    return ("parameters:\n  stations:\n"
            f"    - {{name: nose, CL: {nose_cl}, Cm: 0.9, mode: 1.2, mode_slope: 11.50625}}\n"
            "    - {name: tail, CL: 8.0, Cm: -2.8, mode: 0.6, mode_slope: -9.8015625}\n")


def _wing(term: str = "{coefficients: [0.0, -0.295, 0.1975], powers: {sideslip: 1}}",
          solver: str = "{simulate: false, continuation: {enabled: false}}") -> str:
    return ("model: wing-rock\nanalysis: amplitude\nparameters:\n  aero:\n"
            f"    rolling_moment:\n      - {term}\n"
            "      - {coefficients: [-0.22, 0.63, -0.797, 0.975], powers: {roll_rate: 1}}\n"
            "    pitching_moment:\n      - {coefficients: [-0.68], powers: {alpha: 1}}\n"
            "sweep: {alpha0_deg: {values: [30.0]}}\n"
            f"solver: {solver}\n")


def _beam(structure: str | None = None, solver: str = "") -> str:
    given = "" if structure is None else f"  structure: {structure}\n"
    return ("model: beam-thrust\nanalysis: pulsating\nparameters:\n" + given +
            "  modes: 2\n  thrust_ratio: 0.1\n"
            "sweep: {thrust: {start: 1.0e5, stop: 2.0e5, num: 2}, "
            "forcing_frequency: {start: 50, stop: 100, num: 2}}\n" + solver)


def _structure(length: str = "1.0", stations: str = "[0.0, 0.5, 1.0]",
               mass: str = "[10.0, 10.0, 10.0]", points: str = "") -> str:
    return (f"{{length: {length}, stations: {stations}, "
            f"bending_stiffness: [1.0e6, 1.0e6, 1.0e6], mass_per_length: {mass}{points}}}")


def _beam_solver(option: str) -> str:
    return ("model: beam-thrust\nanalysis: pulsating\nparameters: {modes: 2, thrust_ratio: 0.1}\n"
            "sweep: {thrust: {start: 1.0, stop: 2.0, num: 2}, "
            "forcing_frequency: {start: 1.0, stop: 2.0, num: 2}}\n"
            f"solver: {{{option}}}\n")


# name -> (case text, YAML path the message names, fragment of what was expected)
MODEL_CASES: dict[str, tuple[str, str, str]] = {
    # 1. NaN and inf, and tolerances so large that they switch the check off
    "tolerances_inf": (_spin(solver="solver: {boundary_tolerance: .inf, "
                             "stability_tolerance: .inf}\n"),
                       "solver.stability_tolerance", "expected a finite number; got inf"),
    "boundary_tolerance_inf": (_spin(solver="solver: {boundary_tolerance: .inf}\n"),
                               "solver.boundary_tolerance", "expected a finite number"),
    "boundary_tolerance_above_step": (
        _spin(solver="solver: {boundary_tolerance: 0.5}\n"), "solver.boundary_tolerance",
        "expected less than the smallest grid step of speed (1.33333) and spin (0.5); got 0.5"),
    "stability_tolerance_large": (_spin(solver="solver: {stability_tolerance: 0.01}\n"),
                                  "solver.stability_tolerance",
                                  "expected less than or equal to 0.000001; got 0.01"),
    "eq85_nan": (_spin(solver="solver: {eq85_constant: .nan}\n"), "solver.eq85_constant",
                 "expected a finite number; got nan"),
    "eq85_inf": (_spin(solver="solver: {eq85_constant: .inf}\n"), "solver.eq85_constant",
                 "expected a finite number; got inf"),
    "eq85_large": (_spin(solver="solver: {eq85_constant: 5.0}\n"), "solver.eq85_constant",
                   "expected less than or equal to 1; got 5.0"),
    "station_cl_nan": (_spin(_stations(".nan")), "parameters.stations[0].CL",
                       "expected a finite number; got nan"),
    "station_cl_inf": (_spin(_stations(".inf")), "parameters.stations[0].CL",
                       "expected a finite number; got inf"),
    "aero_coefficient_nan": (_wing("{coefficients: [.nan, -0.295], powers: {sideslip: 1}}"),
                             "parameters.aero.rolling_moment[0].coefficients[0]",
                             "expected a finite number; got nan"),
    "aero_coefficient_inf": (_wing("{coefficients: [.inf, -0.295], powers: {sideslip: 1}}"),
                             "parameters.aero.rolling_moment[0].coefficients[0]",
                             "expected a finite number; got inf"),
    "max_duration_inf": (_wing(solver="{simulation: {max_duration: .inf}}"),
                         "solver.simulation.max_duration", "expected a finite number"),
    "segment_above_max_duration": (_wing(solver="{simulation: {segment: 1.0e5}}"),
                                   "solver.simulation.segment",
                                   "expected less than or equal to 3600"),
    "max_z_error_inf": (_beam_solver("max_z_error: .inf"), "solver.max_z_error",
                        "expected a finite number; got inf"),
    "max_z_error_large": (_beam_solver("max_z_error: 0.5"), "solver.max_z_error",
                          "expected less than or equal to 0.001; got 0.5"),
    # the union branches pydantic names (aero's tagged `model`, `list[Station]`)
    # are no part of the YAML path
    "station_missing_slope": (_spin("parameters:\n  stations:\n    - {CL: 2.0, Cm: 0.9, "
                                    "mode: 1.2}\n"), "parameters.stations[0].mode_slope",
                              "required field missing"),
    "aero_missing_coefficients": (_wing("{powers: {sideslip: 1}}"),
                                  "parameters.aero.rolling_moment[0].coefficients",
                                  "required field missing"),
    # 2. booleans and quoted strings where a number is due
    "structure_length_bool": (_beam(_structure(length="true")), "parameters.structure.length",
                              "expected a valid number; got True"),
    "structure_mass_yes": (_beam(_structure(mass="[yes, 10.0, 10.0]")),
                           "parameters.structure.mass_per_length[0]",
                           "expected a valid number; got True"),
    "structure_length_quoted": (_beam(_structure(length="'8.0'")),
                                "parameters.structure.length",
                                "expected a valid number; got '8.0'"),
    "structure_station_quoted": (_beam(_structure(stations="[0.0, '0.5', 1.0]")),
                                 "parameters.structure.stations[1]",
                                 "expected a valid number; got '0.5'"),
    "point_mass_quoted": (_beam(_structure(points=", point_masses: [{station: 0.5, "
                                           "mass: '15'}]")),
                          "parameters.structure.point_masses[0].mass",
                          "expected a valid number; got '15'"),
    "station_cl_yes": (_spin(_stations("yes")), "parameters.stations[0].CL",
                       "expected a valid number; got True"),
    "station_cl_quoted": (_spin(_stations("'2.0'")), "parameters.stations[0].CL",
                          "expected a valid number; got '2.0'"),
    "aero_coefficient_yes": (_wing("{coefficients: [yes, -0.295], powers: {sideslip: 1}}"),
                             "parameters.aero.rolling_moment[0].coefficients[0]",
                             "expected a valid number; got True"),
    "aero_coefficient_quoted": (_wing("{coefficients: ['0.0', -0.295], powers: {sideslip: 1}}"),
                                "parameters.aero.rolling_moment[0].coefficients[0]",
                                "expected a valid number; got '0.0'"),
    "aero_power_bool": (_wing("{coefficients: [0.0, -0.295], powers: {sideslip: true}}"),
                        "parameters.aero.rolling_moment[0].powers.sideslip",
                        "expected a valid integer; got True"),
    "simulate_quoted": (_wing(solver="{simulate: 'no'}"), "solver.simulate",
                        "expected a valid boolean; got 'no'"),
    "simulate_zero": (_wing(solver="{simulate: 0}"), "solver.simulate",
                      "expected a valid boolean; got 0"),
    "continuation_enabled_quoted": (_wing(solver="{continuation: {enabled: 'off'}}"),
                                    "solver.continuation.enabled",
                                    "expected a valid boolean; got 'off'"),
    "onset_search_quoted": (_wing(solver="{onset_search_deg: ['20', '40']}"),
                            "solver.onset_search_deg[0]", "expected a valid number; got '20'"),
    "onset_search_bool": (_wing(solver="{onset_search_deg: [true, 40]}"),
                          "solver.onset_search_deg[0]", "expected a valid number; got True"),
    "segment_bool": (_wing(solver="{simulation: {segment: true}}"),
                     "solver.simulation.segment", "expected a valid number; got True"),
    "max_steps_quoted": (_beam_solver("max_steps: '100000'"), "solver.max_steps",
                         "expected a valid integer; got '100000'"),
    "loci_order_quoted": (_beam_solver("loci_order: '2'"), "solver.loci_order",
                          "expected a valid integer; got '2'"),
    "edge_tolerance_quoted": (_beam_solver("edge_tolerance: '1e-8'"), "solver.edge_tolerance",
                              "expected a valid number; got '1e-8'"),
    # 3. an exponent that no aerodynamic fit has (the run never finished a point)
    "aero_power_huge": (_wing("{coefficients: [0.0, -0.295], powers: {sideslip: 100000000000}}"),
                        "parameters.aero.rolling_moment[0].powers.sideslip",
                        "expected less than or equal to 5"),
    "aero_term_degree": (_wing("{coefficients: [0.0, -0.295], powers: {sideslip: 4, "
                               "roll_rate: 4}}"),
                         "parameters.aero.rolling_moment[0].powers",
                         "expected a term of total degree at most 5 (the sum of its powers); "
                         "got {'sideslip': 4, 'roll_rate': 4}"),
    "aero_coefficients_too_many": (_wing("{coefficients: [" + ", ".join(["0.1"] * 12) +
                                         "], powers: {sideslip: 1}}"),
                                   "parameters.aero.rolling_moment[0].coefficients",
                                   "should have at most 10 items after validation, not 12"),
    # 4. a list or a mapping for analysis (a TypeError before)
    "analysis_list": ("model: spinning-rocket\nanalysis: [boundary]\n"
                      "sweep: {spin: {values: [0.0]}}\n", "analysis",
                      "expected one of: boundary; got ['boundary']"),
    "analysis_mapping": ("model: spinning-rocket\nanalysis: {a: 1}\n"
                         "sweep: {spin: {values: [0.0]}}\n", "analysis",
                         "expected one of: boundary; got {'a': 1}"),
    "model_list": ("model: [spinning-rocket]\nanalysis: boundary\n"
                   "sweep: {spin: {values: [0.0]}}\n", "model",
                   "expected one of: beam-thrust, spinning-rocket, "),
    # 6. messages
    "modes_5000_digits": ("model: beam-thrust\nanalysis: constant\nparameters:\n  modes: " +
                          "9" * 5000 + "\nsweep: {thrust: {values: [1.0]}}\n",
                          "parameters.modes", "expected an integer of at most 4300 digits; "
                          "got one of 5000"),
    "modes_hex_huge": ("model: beam-thrust\nanalysis: constant\nparameters:\n  modes: 0x" +
                       "f" * 4000 + "\nsweep: {thrust: {values: [1.0]}}\n", "parameters.modes",
                       "expected an integer <= 40; got an integer of about 4817 digits"),
    "max_steps_hex_huge": (_beam_solver("max_steps: 0x" + "f" * 4000), "solver.max_steps",
                           "expected less than or equal to 100000000; got an integer of "
                           "about 4817 digits"),
    "nested_unknown_key": (_wing(solver="{continuation: {enabled: false, foo: 1}}"),
                           "solver.continuation.foo",
                           "unknown key; expected one of: asymmetric_branch, atol, enabled, "
                           "max_points, period_doubled_branch, rtol, step_deg, tolerance"),
}


@pytest.mark.parametrize("name", sorted(MODEL_CASES))
@pytest.mark.parametrize("command", ["validate", "run"])
def test_hostile_model_case(name: str, command: str, tmp_path: Path,
                            monkeypatch: pytest.MonkeyPatch) -> None:
    text, field, expected = MODEL_CASES[name]
    work = tmp_path / "work"
    work.mkdir()
    (work / f"{name}.yaml").write_text(text)
    before = _listing(tmp_path)
    monkeypatch.chdir(work)
    started = time.perf_counter()
    result = CliRunner().invoke(app, [command, f"{name}.yaml"] +
                                (["--no-plot"] if command == "run" else []))
    assert time.perf_counter() - started < HANG_SECONDS
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    lines = [text for text in result.stderr.splitlines() if text.strip()]
    assert len(lines) == 1, result.stderr
    assert len(lines[0]) < 400, lines[0]  # one short line, not a 5000-digit echo
    assert lines[0].startswith(f"error: {name}.yaml:"), lines[0]
    assert f": {field}: " in lines[0], lines[0]
    assert expected in lines[0], lines[0]
    assert _listing(tmp_path) == before


def test_directory_given_as_the_case_file(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "cases").mkdir()
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["validate", "cases"])
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: cases: is a directory; expected a case file "
                                     "(YAML)")
