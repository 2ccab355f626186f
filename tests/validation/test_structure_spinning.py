"""spinning-rocket with a ``structure``: the SI case equals the nondimensional one it implies.

The vehicle route (mode, C.G., k², μ and sums from the structure and the
aerodynamic stations; speed in m/s, spin in rad/s) must give, point for point, the
growth rates of the paper's nondimensional case written with the same sums at
U/(ω_B l) and P/ω_B.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap.case import load_case_text
from stabmap.errors import CaseError
from stabmap.models import structure as st
from stabmap.store import write_result
from stabmap.sweep.engine import Engine

VEHICLE = """\
  structure:
    length: 6.0
    stations: [0.0, 1.0, 5.0, 6.0]
    bending_stiffness: [2.0e4, 6.0e4, 6.0e4, 4.0e4]
    mass_per_length: [15.0, 30.0, 30.0, 25.0]
    point_masses:
      - {station: 5.8, mass: 40.0, rotary_inertia: 2.0}
      - {station: 0.8, mass: 20.0}
  aerodynamics:
    air_density: 1.0
    reference_area: 0.08
    stations:
      - {name: nose, position: 0.6, CL: 2.0}
      - {name: fins, position: 5.7, CL: 8.0}
"""


def _run(work: Path, text: str) -> dict:
    case = load_case_text(text, "case.yaml", working=work)
    path = work / case.output_file
    engine = Engine(case, jobs=1)
    write_result(engine.run(path), path)
    engine.discard_checkpoint()
    with h5py.File(path, "r") as handle:
        return {"attrs": dict(handle.attrs), "case": case,
                **{name: (handle[name][()], dict(handle[name].attrs)) for name in handle}}


def test_structure_case_equals_its_nondimensional_case(tmp_path: Path) -> None:
    si = _run(tmp_path, "name: si\nmodel: spinning-rocket\nanalysis: boundary\nparameters:\n"
              + VEHICLE + "sweep:\n  spin: {values: [0.0, 10.0, 30.0]}\n"
              "  speed: {values: [50.0, 300.0, 500.0]}\n")
    assert si["speed"][1]["units"] == "m s-1" and si["spin"][1]["units"] == "rad s-1"
    omega = si["attrs"]["bending_frequency"]
    scale = si["attrs"]["speed_scale"]
    assert scale == pytest.approx(omega * 6.0, rel=1e-14)
    fixed = si["case"].fixed
    sums = "".join(f"  {name}: {float(fixed[name])!r}\n" for name in (
        "mu", "gyration_sq", "CL_sum", "Cm_sum", "Cm_d_sum", "CL_f_sum", "CL_fp_sum",
        "CL_ffp_sum", "CL_f2_sum", "Cm_f_sum", "Cm_fp_sum"))
    plain = _run(tmp_path, "name: plain\nmodel: spinning-rocket\nanalysis: boundary\n"
                 "parameters:\n" + sums + "sweep:\n"
                 f"  spin: {{values: {[0.0, float(10.0 / omega), float(30.0 / omega)]}}}\n"
                 f"  speed: {{values: {[float(v / scale) for v in (50.0, 300.0, 500.0)]}}}\n")
    # same equations at the same nondimensional points; the axis values went
    # through a division and a repr: 1e-12
    np.testing.assert_allclose(si["growth_rate"][0], plain["growth_rate"][0], rtol=1e-12,
                               atol=1e-14)
    np.testing.assert_array_equal(si["instability_type"][0], plain["instability_type"][0])
    np.testing.assert_allclose(si["speed_nondimensional"][0], plain["speed"][0], rtol=1e-15)
    # the located divergence speed in m/s is the nondimensional one times ω_B l (bisection
    # width 1e-8 in each case's own axis units)
    np.testing.assert_allclose(si["critical_speed"][0], plain["critical_speed"][0] * scale,
                               rtol=1e-8)


def test_vehicle_derives_tomita_parameters() -> None:
    case = load_case_text("model: spinning-rocket\nanalysis: boundary\nparameters:\n" + VEHICLE
                          + "sweep:\n  speed: {values: [1.0, 2.0]}\n", "case.yaml")
    structure = case.fixed["structure"]
    mode = st.first_bending_mode(structure)
    model = st.build(structure)
    assert model.total_mass == pytest.approx(22.5 + 120 + 27.5 + 60, rel=1e-14)
    assert case.fixed["mu"] == pytest.approx(1.0 * 0.08 * 6.0 / (2 * model.total_mass),
                                             rel=1e-14)
    assert case.fixed["gyration_sq"] == pytest.approx(
        model.pitch_inertia / (model.total_mass * 36.0), rel=1e-14)
    f, fp = mode.values(np.array([0.6, 5.7]))
    arm = (model.centre_of_mass - np.array([0.6, 5.7])) / 6.0
    assert case.fixed["Cm_d_sum"] == pytest.approx(2 * arm[0] ** 2 + 8 * arm[1] ** 2, rel=1e-12)
    assert case.fixed["CL_fp_sum"] == pytest.approx(2 * fp[0] + 8 * fp[1], rel=1e-12)


@pytest.mark.parametrize(("extra", "message"), [
    ("  mu: 0.002\n", "parameters.mu: derived from the structure"),
    ("  stations: [{CL: 2.0, arm: 0.4, mode: 1.0, mode_slope: 1.0}]\n",
     "parameters.stations: the structure and aerodynamics give"),
])
def test_vehicle_refuses_what_it_derives(extra: str, message: str) -> None:
    with pytest.raises(CaseError, match=message):
        load_case_text("model: spinning-rocket\nanalysis: boundary\nparameters:\n" + VEHICLE
                       + extra + "sweep:\n  speed: {values: [1.0, 2.0]}\n", "case.yaml")


def test_station_off_the_body_is_named() -> None:
    text = VEHICLE.replace("position: 5.7", "position: 6.5")
    with pytest.raises(CaseError, match=r"parameters.aerodynamics.stations\[1\].position"):
        load_case_text("model: spinning-rocket\nanalysis: boundary\nparameters:\n" + text
                       + "sweep:\n  speed: {values: [1.0, 2.0]}\n", "case.yaml")
    without = VEHICLE.split("  aerodynamics:")[0]
    with pytest.raises(CaseError, match="needs parameters.aerodynamics"):
        load_case_text("model: spinning-rocket\nanalysis: boundary\nparameters:\n" + without
                       + "sweep:\n  speed: {values: [1.0, 2.0]}\n", "case.yaml")
