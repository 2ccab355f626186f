"""Beal (1965), Part I: stability of a free-free beam under constant end thrust.

Every number the paper states for Part I, computed with the converged,
cross-checked Galerkin model.  Where the computation and a printed value
differ by more than the printed precision, the test holds the computed value
to the paper within a stated, explained tolerance and docs/validation.md
(beam-thrust section) records both numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import jv

from stabmap.models.beam_thrust.events import MECHANISM_COALESCENCE, MECHANISM_DIVERGENCE
from stabmap.models.beam_thrust.intervals import stability_intervals

SCAN = np.linspace(0.0, 1000.0, 4001)  # step 0.25: well below every region width


def critical(modes: int, gain: float = 0.0, station: float = 0.5,
             samples: np.ndarray = SCAN) -> dict[str, np.ndarray]:
    found = stability_intervals(modes, np.array([gain]), np.array([station]), samples,
                                rtol=1e-10)
    return {name: value[0] for name, value in found.items()}


def first_event(found: dict[str, np.ndarray], kind: int) -> float:
    """Thrust of the first spectrum event of the given kind, either direction."""
    return float(found["event_thrust"][np.abs(found["event_kind"]) == kind][0])


def silverberg_limit() -> float:
    """T̄ with J_{2/3}(2/3 √T̄) = 0, first zero (Silverberg, via Beal 1965 Eq. 23)."""
    return brentq(lambda t: jv(2.0 / 3.0, 2.0 / 3.0 * np.sqrt(t)), 10.0, 40.0, xtol=1e-13)


def test_beal1965_critical_thrust_n1():
    found = critical(1)
    # printed "81.4" (3 significant figures): half a unit of the last digit
    assert found["critical_thrust"] == pytest.approx(81.4, abs=0.05)
    # "the fundamental (and only) frequency reduces to zero"
    assert found["mechanism"] == MECHANISM_DIVERGENCE


def test_beal1965_critical_thrust_n5():
    found = critical(5)
    # printed "109.9": half a unit of the last digit
    assert found["critical_thrust"] == pytest.approx(109.9, abs=0.05)
    # "For N = 2 and higher, the first unstable root occurs as a result of
    # the coalescence of the first and second characteristic frequencies"
    assert found["mechanism"] == MECHANISM_COALESCENCE
    assert found["critical_omega_sq"] == pytest.approx(1.07, abs=0.02)  # between ω̄1², ω̄2²


def test_beal1965_critical_thrust_n4_within_0p1_percent_of_n5():
    n4, n5 = critical(4)["critical_thrust"], critical(5)["critical_thrust"]
    # the paper's own statement: "differs from the value found for N = 4 by less than 0.1%"
    assert abs(n4 - n5) / n5 < 1e-3


@pytest.mark.parametrize("modes", [2, 3, 6])
def test_beal1965_coalescence_for_n2_and_higher(modes):
    assert critical(modes)["mechanism"] == MECHANISM_COALESCENCE


def test_beal1965_critical_thrust_about_eleven_euler_loads():
    # "approximately eleven times the Euler buckling load" π² EI/l²
    assert critical(5)["critical_thrust"] / np.pi**2 == pytest.approx(11.0, abs=0.5)


def test_beal1965_higher_coalescences_n8():
    found = critical(8)
    births = found["event_thrust"][found["event_kind"] == 1]
    # three coalescences below 1000: modes 1/2 (critical), 3/4 and 5/6 (Fig. 3)
    assert births.size == 3
    # "coalescence of ... third and fourth bending modes occurs for T̄0 = 405":
    # computed 406.0.  Fig. 3 values are read where plotted curves meet; the
    # gap closes like a square root, so a reading is ~0.5 % uncertain.
    assert births[1] == pytest.approx(405.0, rel=5e-3)
    # "the next two higher modes coalesce for T̄0 = 870": computed 890.8 (N = 8)
    # and 881.3 (N = 20).  The printed value is 2.4 % low; kept as documented
    # discrepancy (docs/validation.md, beam-thrust); 3 % holds the figure.
    assert births[2] == pytest.approx(870.0, rel=3e-2)


def test_beal1965_higher_coalescences_are_pairwise():
    # "all of the higher modes of instability ... pairwise coalescence": at each
    # birth exactly one new complex pair appears, with N = 12
    found = critical(12)
    kinds = found["event_kind"][found["event_kind"] != 0]
    thrusts = found["event_thrust"][found["event_kind"] != 0]
    assert (kinds[thrusts < 1000.0][:3] == 1).all()


def test_silverberg_bessel_limit_value():
    # route 1 of the N → ∞ limit: the Bessel condition itself
    limit = silverberg_limit()
    # the paper prints 25.67 (Eq. 23); the first zero of J_{2/3} gives 25.638.
    # 0.15 % covers the difference (1965 Bessel tables); both are documented.
    assert limit == pytest.approx(25.67, rel=1.5e-3)


def test_beal1965_zero_crossing_converges_to_silverberg():
    # route 2: the Galerkin zero-frequency thrust with control, N → large
    limit = silverberg_limit()
    window = np.linspace(20.0, 40.0, 81)
    errors = []
    for modes in (5, 10, 20):
        found = critical(modes, gain=1.0, station=0.5, samples=window)
        errors.append(first_event(found, 2) - limit)
    # the Galerkin value approaches from above, error falling like ~N^-3
    assert errors[0] > errors[1] > errors[2] > 0
    assert errors[2] / limit < 2e-4


@pytest.mark.parametrize("gain", [0.25, 1.0, 3.0])
@pytest.mark.parametrize("station", [0.0, 0.2, 0.5, 0.8, 1.0])
def test_beal1965_zero_crossing_same_for_every_gain_and_station(gain, station):
    # "the lower-frequency curve becomes zero at the same value of T̄0 for all
    # values of Kθ and ξG": exact for any N (det F = 6T̄Kθ/λ1⁴ det H, H free
    # of Kθ, ξG), so only the located tolerance remains.  For large Kθ with a
    # rear sensor the root crosses zero upwards, out of a coalescence region
    # (events 1, -1, -2), at the same thrust.
    window = np.linspace(20.0, 40.0, 81)
    reference = first_event(critical(3, 1.0, 0.5, window), 2)
    assert first_event(critical(3, gain, station, window), 2) == pytest.approx(
        reference, rel=1e-8)


def test_beal1965_zero_crossing_n3_26p08():
    found = critical(3, gain=1.0, station=0.5)
    assert found["mechanism"] == MECHANISM_DIVERGENCE
    # printed "26.08"; computed 26.032 (0.19 % lower).  The paper's control-case
    # numbers carry about this much: its Silverberg value is 0.12 % off the
    # Bessel root, and it gives the N = 3 offset as "approximately 1.5 %".
    assert found["critical_thrust"] == pytest.approx(26.08, rel=3e-3)
    offset = found["critical_thrust"] / silverberg_limit() - 1.0
    assert offset == pytest.approx(0.015, abs=0.001)


def test_beal1965_fig6_zero_crossing_n2_27p5():
    found = critical(2, gain=1.0, station=0.5)
    assert found["mechanism"] == MECHANISM_DIVERGENCE
    # "ω(B) is reduced to zero at T̄0 = 27.5" (Fig. 6).  Computed 26.577, 3.4 %
    # lower, confirmed by the reduced symmetric matrix route and by the N → ∞
    # Bessel limit; kept as a documented discrepancy.  4 % holds the figure.
    assert found["critical_thrust"] == pytest.approx(27.5, rel=4e-2)
    # the paper's ordering holds: N = 2 above N = 3 above the limit
    assert found["critical_thrust"] > critical(3, 1.0, 0.5)["critical_thrust"] > 25.638


@pytest.mark.parametrize(("station", "region"), [(0.0, True), (0.2, True),
                                                 (0.5, False), (0.8, False)])
def test_beal1965_fig4_coalescence_region_with_control(station, region):
    # Fig. 4 (N = 2, Kθ = 1): "in curves a and b (ξG = 0 and 0.2) an unstable
    # region occurs ... as a result of frequency coalescence.  For ξG = 0.5 and
    # 0.8 this region of instability does not occur"
    found = critical(2, gain=1.0, station=station, samples=np.linspace(0.0, 30.0, 301))
    divergence = first_event(found, 2)
    onset = found["unstable_lo"][0]
    if region:
        assert found["onset_mechanism"][0] == MECHANISM_COALESCENCE
        assert found["end_mechanism"][0] == MECHANISM_COALESCENCE
        assert found["unstable_hi"][0] < divergence  # the region closes again
    else:
        assert onset == pytest.approx(divergence, rel=1e-12)
        assert found["mechanism"] == MECHANISM_DIVERGENCE


def test_beal1965_fig2_curves_for_n_above_2_indistinguishable():
    # "The difference between the curves for N > 2 cannot be detected when the
    # curves are plotted to the scale shown in the figure" (Fig. 2, ω̄ from 0 to
    # about 3): the two lowest frequencies of N = 3 and N = 5 below the critical
    # thrust differ by < 0.01 (a line width, 0.3 % of the axis); N = 2 visibly.
    from stabmap.models.beam_thrust.spectrum import constant_thrust_spectrum

    thrust = np.linspace(0.0, 105.0, 211)

    def lowest_two(modes: int) -> np.ndarray:
        spectrum = constant_thrust_spectrum(modes, thrust, 0.0 * thrust, 0.5 + 0.0 * thrust)
        vibratory = np.where(spectrum.vibratory, spectrum.values.real, np.nan)
        return np.sqrt(np.sort(vibratory, axis=1)[:, :2])

    n5 = lowest_two(5)
    assert np.max(np.abs(lowest_two(3) - n5)) < 0.01
    assert np.max(np.abs(lowest_two(2) - n5)) > 0.1


@pytest.mark.parametrize("gain", [0.25, 0.5, 1.0])
@pytest.mark.parametrize("station", [0.5, 0.8])
def test_beal1965_fig4_no_region_for_aft_sensor_over_gain_range(gain, station):
    # "For larger values of ξG (ξG = 0.5 and ξG = 0.8, for example) this region of
    # instability does not occur, at least for the range of values of Kθ
    # considered": below the zero crossing every root stays real
    found = critical(2, gain=gain, station=station, samples=np.linspace(0.0, 30.0, 121))
    assert found["mechanism"] == MECHANISM_DIVERGENCE
    coalescences = found["event_thrust"][np.abs(found["event_kind"]) == 1]
    assert (coalescences > found["critical_thrust"]).all()
