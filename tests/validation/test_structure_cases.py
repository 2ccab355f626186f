"""beam-thrust cases with a ``structure``, run end to end (case file -> engine -> HDF5).

The uniform structure l = 1, EI = 1, m = 1 has every reference equal to 1, so its
SI outputs are the uniform model's nondimensional numbers; a physical uniform
structure scales them by EI/l² (thrust) and ω1/2π (Hz).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from stabmap.case import load_case_text
from stabmap.cli import app
from stabmap.models.base import STATUS_SINGULAR
from stabmap.numerics.beam_modes import free_free_eigenvalues
from stabmap.store import write_result
from stabmap.sweep.engine import Engine

UNIT = """\
    length: 1.0
    stations: [0.0, 1.0]
    bending_stiffness: [1.0, 1.0]
    mass_per_length: [1.0, 1.0]
"""
# 10 m, EI = 5e6 N m², 50 kg/m: EI/l² = 5e4 N, ω1 = λ1² √(EI/(m l⁴)) = 22.37 rad/s
PHYSICAL = """\
    length: 10.0
    stations: [0.0, 10.0]
    bending_stiffness: [5.0e6, 5.0e6]
    mass_per_length: [50.0, 50.0]
"""


def _run(work: Path, text: str) -> dict:
    case = load_case_text(text, "case.yaml", working=work)
    path = work / case.output_file
    engine = Engine(case, jobs=1)
    write_result(engine.run(path), path)
    engine.discard_checkpoint()
    with h5py.File(path, "r") as handle:
        return {"attrs": dict(handle.attrs),
                **{name: (handle[name][()], dict(handle[name].attrs)) for name in handle}}


def _critical(structure: str, name: str) -> str:
    return (f"name: {name}\nmodel: beam-thrust\nanalysis: critical\nparameters:\n"
            f"  structure:\n{structure}  sensor_station: 0.5\n"
            "sweep:\n  control_gain: {values: [0.0, 1.0]}\nsolver: {max_thrust: 120}\n")


def test_uniform_structure_case_gives_beal_critical_thrusts(tmp_path: Path) -> None:
    out = _run(tmp_path, _critical(UNIT, "unit"))
    critical, attrs = out["critical_thrust"]
    assert attrs["units"] == "N"
    # converged values of docs/validation.md; 1e-6: the tolerance
    np.testing.assert_allclose(critical, [109.6891920, 25.6381814], rtol=1e-6)
    np.testing.assert_array_equal(out["mechanism"][0], [1, 2])  # coalescence, divergence


def test_physical_structure_case_is_in_newtons(tmp_path: Path) -> None:
    out = _run(tmp_path, _critical(PHYSICAL, "physical"))
    nondimensional = out["critical_thrust_nondimensional"][0]
    np.testing.assert_allclose(nondimensional, [109.6891920, 25.6381814], rtol=1e-6)
    # T = T̄ EI/l², computed once: exact up to the product's rounding
    np.testing.assert_allclose(out["critical_thrust"][0], nondimensional * 5e4, rtol=1e-14)
    assert out["attrs"]["reference_thrust"] == pytest.approx(5e4, rel=1e-14)
    assert out["attrs"]["reference_bending_stiffness"] == pytest.approx(5e6, rel=1e-14)
    assert out["attrs"]["reference_mass_per_length"] == pytest.approx(50.0, rel=1e-14)
    assert out["attrs"]["reference_length"] == 10.0


def test_constant_analysis_writes_hertz_and_newtons(tmp_path: Path) -> None:
    text = ("name: hz\nmodel: beam-thrust\nanalysis: constant\nparameters:\n"
            f"  structure:\n{PHYSICAL}"
            "sweep:\n  thrust: {start: 0.0, stop: 6.0e6, num: 31}\n")
    out = _run(tmp_path, text)
    assert out["thrust"][1]["units"] == "N"
    frequency, attrs = out["frequency"]
    assert attrs["units"] == "Hz"
    omega1 = free_free_eigenvalues(3) ** 2 * np.sqrt(5e6 / (50.0 * 10.0**4))
    # T = 0, K_theta = 0: rigid rotation (0) then the free-free modes; 1e-7 (FE, h^4)
    np.testing.assert_allclose(np.sort(frequency[0])[1:4], omega1 / (2 * np.pi), rtol=1e-7)
    # the critical thrust inside the axis, in N (109.689 EI/l² = 5.484e6 N)
    assert out["critical_thrust"][0] == pytest.approx(109.6891920 * 5e4, rel=1e-6)
    assert out["critical_thrust"][1]["units"] == "N"


def test_pulsating_structure_case_flags_axial_resonance(tmp_path: Path) -> None:
    # EA = 1e4, m = 1, l = 1: first axial resonance ω_L = 100π rad/s = 50 Hz
    text = ("name: pulse\nmodel: beam-thrust\nanalysis: pulsating\nparameters:\n"
            f"  structure:\n{UNIT}    axial_stiffness: [1.0e4, 1.0e4]\n"
            "  modes: 3\n  thrust: 5.0\n  control_gain: 0.5\n"
            "sweep:\n  forcing_frequency: {values: [1.0, 50.0, 60.0]}\n")
    out = _run(tmp_path, text)
    assert out["forcing_frequency"][1]["units"] == "Hz"
    np.testing.assert_array_equal(out["status"][0], [0, STATUS_SINGULAR, 0])
    assert out["attrs"]["critical_thrust"] == pytest.approx(25.6381814, rel=1e-5)


@pytest.mark.parametrize(("change", "message"), [
    ("stations: [0.0, 2.0, 2.0, 10.0, 12.0]",
     "parameters.structure.stations[2]: expected ascending stations, > 2.0; got 2.0"),
    ("bending_stiffness: [2.0e6, -6.0e6, 8.0e6, 8.0e6, 5.0e6]",
     "parameters.structure.bending_stiffness[1]: expected greater than 0; got -6000000.0"),
    ("mass_per_length: [40.0, 90.0, 110.0, 100.0]",
     "parameters.structure.mass_per_length: expected 5 values, one per station; got 4"),
])
def test_bad_structure_is_one_line_exit_2(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                          change: str, message: str) -> None:
    good = {"stations": "stations: [0.0, 2.0, 6.0, 10.0, 12.0]",
            "bending_stiffness": "bending_stiffness: [2.0e6, 6.0e6, 8.0e6, 8.0e6, 5.0e6]",
            "mass_per_length": "mass_per_length: [40.0, 90.0, 110.0, 100.0, 70.0]"}
    body = {key: (change if change.startswith(key) else line) for key, line in good.items()}
    text = ("model: beam-thrust\nanalysis: critical\nparameters:\n  structure:\n"
            "    length: 12.0\n" + "".join(f"    {line}\n" for line in body.values())
            + "sweep:\n  control_gain: {values: [0.0, 1.0]}\n")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text(text)
    result = CliRunner().invoke(app, ["run", "bad.yaml"])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(message), result.stderr
    assert not (tmp_path / "results").exists()


def test_structure_refuses_the_uniform_longitudinal_frequency(tmp_path: Path) -> None:
    text = ("model: beam-thrust\nanalysis: pulsating\nparameters:\n"
            f"  structure:\n{UNIT}  longitudinal_frequency: 3.0\n"
            "sweep:\n  forcing_frequency: {values: [1.0, 2.0]}\n")
    with pytest.raises(Exception, match="parameters.longitudinal_frequency: not used with a "
                                        "structure"):
        load_case_text(text, "case.yaml", working=tmp_path)


def _locus_key_texts(work: Path, text: str) -> list[str]:
    from stabmap.plots.beam_thrust_pulsating import draw_pulsating, figure_options
    from stabmap.store import read_result

    case = load_case_text(text, "case.yaml", working=work)
    path = work / case.output_file
    engine = Engine(case, jobs=1)
    write_result(engine.run(path), path)
    result = read_result(path)
    figure = draw_pulsating(result, figure_options(result))
    return [entry.get_text() for legend in figure.legends for entry in legend.get_texts()]


@pytest.mark.parametrize("structure, forcing, symbol", [
    (True, "$f$ = ", "f_{(1)}"), (False, r"$\bar\Omega$ = ", r"\omega_{(1)}")])
def test_locus_key_speaks_the_axis_symbol(tmp_path: Path, structure: bool, forcing: str,
                                          symbol: str) -> None:
    """A structure's chart is in Hz (f): its key says f = 2f_(1), not Ω̄ = 2ω(1)."""
    parameters = (f"  structure:\n{PHYSICAL}" if structure
                  else "  longitudinal_frequency: 100.0\n")
    frequencies = "{start: 1.0, stop: 40.0, num: 6}" if structure else \
        "{start: 0.5, stop: 5.0, num: 6}"
    thrusts = "{values: [1.0e5, 2.0e5]}" if structure else "{values: [5.0, 10.0]}"
    text = ("name: key\nmodel: beam-thrust\nanalysis: pulsating\nparameters:\n"
            f"{parameters}  modes: 2\n  thrust_ratio: 0.1\n"
            f"sweep:\n  thrust: {thrusts}\n  forcing_frequency: {frequencies}\n")
    loci = [entry for entry in _locus_key_texts(tmp_path, text) if " = $" in entry]
    assert loci, "no locus in the key"
    assert all(forcing in entry for entry in loci), loci
    assert any(symbol in entry for entry in loci), loci
