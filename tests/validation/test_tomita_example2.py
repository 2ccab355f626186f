"""Tomita (1964) Example 2 (Figs. 7-8), shipped with the mode of a uniform body.

Fig. 3's mode data are not in the text; the configs use the first free-free mode
of a uniform body at the nose (xi = 0.1, d_N = 0.4) and tail (xi = 0.5 - d_T)
stations, with the printed CL_N = 2, CL_T = 8, mu = 1e-3, 1/k^2 = 10.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from stabmap.case import load_case_text
from stabmap.numerics.beam_modes import free_free_modes
from stabmap.store import write_result
from stabmap.sweep.engine import Engine

ROOT = Path(__file__).resolve().parents[2]
TAIL_ARMS = (-0.45, -0.40, -0.35, -0.30, -0.25, -0.20)


def _config(arm: float) -> Path:
    return ROOT / "configs" / f"tomita_example2_dT{round(-arm * 100):02d}.yaml"


@pytest.mark.parametrize("arm", TAIL_ARMS)
def test_example2_stations_are_the_uniform_mode(arm: float) -> None:
    data = yaml.safe_load(_config(arm).read_text())
    parameters = data["parameters"]
    assert parameters["mu"] == 1e-3 and parameters["gyration_sq"] == 0.1
    nose, tail = parameters["stations"]
    assert (nose["CL"], nose["arm"], tail["CL"], tail["arm"]) == (2.0, 0.4, 8.0, arm)
    for station, xi in ((nose, 0.1), (tail, 0.5 - arm)):
        # written with repr: equal to the closed form up to its own rounding
        assert station["mode"] == pytest.approx(free_free_modes(1, xi)[0], rel=1e-14)
        assert station["mode_slope"] == pytest.approx(-free_free_modes(1, xi, 1)[0],
                                                      rel=1e-14)


# P = 0 critical speed U/(omega_B l) and its kind, measured: divergence while the
# tail sits where f and f' have opposite signs, flutter once f_T < 0 (d_T > -0.28)
EXPECTED = {-0.45: 2.9478974, -0.40: 3.0952841, -0.35: 3.3413735, -0.30: 3.7957616,
            -0.25: 2.7463038, -0.20: 2.6096180}


@pytest.mark.parametrize("arm", TAIL_ARMS)
def test_example2_nonspinning_critical_speed_matches_closed_forms(tmp_path: Path,
                                                                   arm: float) -> None:
    data = yaml.safe_load(_config(arm).read_text())
    data["sweep"] = {"spin": {"values": [0.0]}, "speed": {"start": 0.0, "stop": 6.0, "num": 61}}
    data["output"] = {"file": "results/p0.h5", "figure": "results/p0.png"}
    case = load_case_text(yaml.safe_dump(data), "case.yaml", working=tmp_path)
    path = tmp_path / case.output_file
    engine = Engine(case, jobs=1)
    write_result(engine.run(path), path)
    with h5py.File(path, "r") as handle:
        critical = float(handle["critical_speed"][0])
        # the kind just above the edge (the grid point after it)
        above = int(np.searchsorted(handle["speed"][()], critical))
        kind = int(handle["instability_type"][()].ravel()[above])  # spin has one value
        closed = (float(handle.attrs["divergence_speed_exact"]) if kind == 1
                  else float(handle.attrs["flutter_speed_eq32_low"]))
    assert kind == (1 if arm <= -0.30 else 2)
    # the located edge (bisection to 1e-8) against the exact P = 0 closed form
    # (divergence: root of A0; flutter: Eq. 32 with the exact quartic), 1e-7
    assert critical == pytest.approx(closed, rel=1e-7)
    assert critical == pytest.approx(EXPECTED[arm], rel=1e-7)
