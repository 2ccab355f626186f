"""The cubic model of Eq. (16), by exact truncated expansion of the equations of motion.

Never transcribed from the paper's Appendix A (which has misprints, see
``docs/models/wing_rock.md``).

References
----------
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabmap.models.wing_rock.aero import (
    AeroModel,
)
from stabmap.models.wing_rock.equations import (
    LATERAL_VARIABLES,
    PITCH_MONOMIALS,
    ROLL_MONOMIALS,
    Vehicle,
    accelerations,
)


@dataclass(frozen=True)
class CubicModel:
    """Coefficients of Eq. (16), batched over α0.

    Attributes
    ----------
    omega_sq, roll_damping
        ω² [1/s²] and μ̃ [1/s] of φ̈ + ω²φ = μ̃φ̇ + Σ c̃_k (monomial k).
    pitch_frequency_sq, pitch_damping
        Ω² [1/s²] and ν̃ [1/s] of θ̈ + Ω²θ = ν̃θ̇ + Σ d̃_k (monomial k).
    roll, pitch
        c̃1..c̃14 and d̃1..d̃16, arrays of shape (14, n) and (16, n), in the order of
        :data:`ROLL_MONOMIALS` / :data:`PITCH_MONOMIALS`.
    """

    omega_sq: np.ndarray
    roll_damping: np.ndarray
    pitch_frequency_sq: np.ndarray
    pitch_damping: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(np.where(self.omega_sq > 0, self.omega_sq, np.nan))

    @property
    def pitch_frequency(self) -> np.ndarray:
        return np.sqrt(np.where(self.pitch_frequency_sq > 0, self.pitch_frequency_sq, np.nan))


def cubic_model(aero: AeroModel, vehicle: Vehicle, alpha0: np.ndarray) -> CubicModel:
    """Eq. (16) coefficients from the equations of motion by exact expansion.

    Parameters
    ----------
    aero, vehicle
        Aerodynamic model and aircraft data.
    alpha0
        Nominal angle of attack [rad], shape (n,).
    """
    alpha0 = np.atleast_1d(np.asarray(alpha0, dtype=float))
    roll, pitch = accelerations(aero, vehicle, alpha0, 3)
    shape = alpha0.shape
    return CubicModel(
        omega_sq=-roll.coefficient((1, 0, 0, 0), shape),
        roll_damping=roll.coefficient((0, 1, 0, 0), shape),
        pitch_frequency_sq=-pitch.coefficient((0, 0, 1, 0), shape),
        pitch_damping=pitch.coefficient((0, 0, 0, 1), shape),
        roll=np.array([roll.coefficient(e, shape) for e in ROLL_MONOMIALS]),
        pitch=np.array([pitch.coefficient(e, shape) for e in PITCH_MONOMIALS]),
    )


def constant_terms(aero: AeroModel) -> list[str]:
    """Terms without motion variables: they would move the equilibrium off the origin."""
    return [
        f"aero.{label}[{index}]: constant term; expected every term to multiply a motion "
        "variable (the nominal attitude must be an equilibrium)"
        for label, terms in (
            ("rolling_moment", aero.rolling_moment),
            ("pitching_moment", aero.pitching_moment),
        )
        for index, term in enumerate(terms)
        if not term.powers
    ]


def asymmetric_terms(aero: AeroModel) -> list[str]:
    """Terms that break the lateral mirror symmetry (φ, β, p) -> −(φ, β, p).

    A symmetric aircraft has C_l odd and C_m even in the lateral variables.  Such
    terms are allowed (Appendix B as printed has one, 0.4 β c q / 2V in C_m), but
    they have no slot in Eq. (16) and hence no effect on the cubic MTS results.
    """
    found = []
    for label, terms, parity in (
        ("rolling_moment", aero.rolling_moment, 1),
        ("pitching_moment", aero.pitching_moment, 0),
    ):
        for index, term in enumerate(terms):
            lateral = sum(p for v, p in term.powers.items() if v in LATERAL_VARIABLES)
            if term.powers and lateral % 2 != parity:
                found.append(f"aero.{label}[{index}]")
    return found
