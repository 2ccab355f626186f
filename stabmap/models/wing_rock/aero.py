"""Polynomial aerodynamic models for the two-degree-of-freedom wing-rock model.

An aerodynamic model is *data*: for each of the rolling-moment coefficient
``C_l`` and the pitching-moment coefficient ``C_m`` a list of terms, each a
coefficient polynomial in the nominal angle of attack α0 [rad] times a product
of integer powers of the nondimensional motion variables

==========================  ==========================================  =====
name                        meaning                                     symbol
==========================  ==========================================  =====
``sideslip``                sideslip angle [rad]                        β
``roll_rate``               b p / (2 V)                                 p̂
``sideslip_rate``           b β̇ / (2 V)                                 β̇ (scaled)
``sideslip_rate_dimensional``  β̇ [rad/s] (no scaling)                    β̇
``alpha``                   deviation of angle of attack from α0 [rad]  α
``pitch_rate``              c q / (2 V)                                 q̂
``alpha_rate``              c α̇ / (2 V)                                 α̇ (scaled)
==========================  ==========================================  =====

The paper's Appendix B generic fighter ships in two readings because the paper
does not say how β̇ is made nondimensional:

``appendix-b-uniform`` (default)
    every β̇ of Appendix B is b β̇ / 2V, the scaling that the printed onset
    α0 = 27.34 deg fixes for the linear −0.011 β̇ term.
``appendix-b-dimensional``
    the linear −0.011 β̇ term is b β̇ / 2V (the onset fixes it), while the
    α-dependent terms 1.6 α β̇ and −6.1 α² β̇ take β̇ in rad/s.

References
----------
Appendix B of the source paper (OCR text: the project seed ``001_5902ea7ec39d67da.txt``):
"Analysis of the Two-Degree-of-Freedom Wing Rock in Advanced Aircraft".
"""

from __future__ import annotations

from typing import Annotated, Literal

import pydantic
from pydantic_core import PydanticCustomError

MOTION_VARIABLES: tuple[str, ...] = (
    "sideslip",
    "roll_rate",
    "sideslip_rate",
    "sideslip_rate_dimensional",
    "alpha",
    "pitch_rate",
    "alpha_rate",
)

MotionVariable = Literal[
    "sideslip",
    "roll_rate",
    "sideslip_rate",
    "sideslip_rate_dimensional",
    "alpha",
    "pitch_rate",
    "alpha_rate",
]


#: Highest total degree of a term in the motion variables (the sum of its
#: powers).  Aerodynamic fits of wind-tunnel and flight data stop at cubic or
#: quintic terms (Appendix B: 3): beyond, a least-squares polynomial
#: oscillates between its data points and its coefficients are not
#: determined.  The work of a point grows with it (the simulation's monomial
#: table, equations.py ExactSystem): an exponent of 1e11 never finished one.
MAX_TERM_DEGREE = 5

#: Most coefficients of a polynomial in α0 (degree 9): Appendix B uses 4
#: (a cubic over 20-40 deg); higher degrees fit noise, not aerodynamics.
MAX_ALPHA_COEFFICIENTS = 10

# strict: a boolean or a quoted number is not a coefficient (YAML's `yes`
# would become 1.0); an integer is (YAML writes 1 for 1.0).  The tuple
# itself is lax: YAML gives a list.
_CONFIG = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class AeroTerm(pydantic.BaseModel):
    """One term ``P(α0) · Π v_k^{e_k}`` of a moment coefficient.

    ``coefficients`` are those of the polynomial P in ascending powers of
    α0 [rad], finite, at most :data:`MAX_ALPHA_COEFFICIENTS`; ``powers`` maps
    motion-variable names to positive exponents of total degree at most
    :data:`MAX_TERM_DEGREE` (an empty mapping is a constant term).
    """

    model_config = _CONFIG

    coefficients: Annotated[tuple[float, ...], pydantic.Strict(False)] = pydantic.Field(
        min_length=1, max_length=MAX_ALPHA_COEFFICIENTS)
    powers: dict[MotionVariable, Annotated[int, pydantic.Field(ge=1, le=MAX_TERM_DEGREE)]] = \
        pydantic.Field(default_factory=dict)

    @pydantic.field_validator("powers")
    @classmethod
    def _total_degree(cls, powers: dict[str, int]) -> dict[str, int]:
        if sum(powers.values()) > MAX_TERM_DEGREE:
            raise PydanticCustomError("aero", f"a term of total degree at most "
                                      f"{MAX_TERM_DEGREE} (the sum of its powers)")
        return powers


class AeroModel(pydantic.BaseModel):
    """Rolling- and pitching-moment coefficient models (lists of terms)."""

    model_config = _CONFIG

    rolling_moment: Annotated[tuple[AeroTerm, ...], pydantic.Strict(False)]
    pitching_moment: Annotated[tuple[AeroTerm, ...], pydantic.Strict(False)]


def _term(coefficients: tuple[float, ...], **powers: int) -> AeroTerm:
    return AeroTerm.model_validate({"coefficients": coefficients, "powers": powers})


def _appendix_b(alpha_dependent_sideslip_rate: str) -> AeroModel:
    """Appendix B generic fighter; the variable of the 1.6αβ̇, −6.1α²β̇ terms is named."""
    rate = alpha_dependent_sideslip_rate
    rolling = (
        _term((0.0, -0.295, 0.1975), sideslip=1),
        _term((-0.22, 0.63, -0.797, 0.975), roll_rate=1),
        _term((0.4,), sideslip=2, roll_rate=1),
        _term((-0.075,), roll_rate=3),
        _term((-1.42,), sideslip=1, roll_rate=2),
        _term((-0.011,), sideslip_rate=1),
        _term((-0.08,), alpha=1, sideslip=1),
        _term((0.236,), alpha=2, sideslip=1),
        _term((0.56,), alpha=1, roll_rate=1),
        _term((0.09,), alpha=2, roll_rate=1),
        AeroTerm.model_validate({"coefficients": (1.6,), "powers": {"alpha": 1, rate: 1}}),
        AeroTerm.model_validate({"coefficients": (-6.1,), "powers": {"alpha": 2, rate: 1}}),
        _term((0.5,), sideslip=1, pitch_rate=1),
        _term((30.0,), alpha=1, sideslip=1, pitch_rate=1),
    )
    pitching = (
        _term((-0.68,), alpha=1),
        _term((-2.0,), pitch_rate=1),
        _term((-0.75,), alpha=2),
        _term((-3.75,), alpha=3),
        _term((0.7,), pitch_rate=3),
        _term((0.58,), alpha=1, pitch_rate=1),
        _term((3.564,), alpha=2, pitch_rate=1),
        _term((0.4,), sideslip=1, pitch_rate=1),
        _term((-4.01,), sideslip=2),
        _term((0.26,), alpha=1, sideslip=2),
        _term((0.1,), sideslip=1, roll_rate=1),
        _term((0.5,), alpha=1, sideslip=1, roll_rate=1),
    )
    return AeroModel(rolling_moment=rolling, pitching_moment=pitching)


PRESETS: dict[str, AeroModel] = {
    "appendix-b-uniform": _appendix_b("sideslip_rate"),
    "appendix-b-dimensional": _appendix_b("sideslip_rate_dimensional"),
}

DEFAULT_PRESET = "appendix-b-uniform"

PresetName = Literal["appendix-b-uniform", "appendix-b-dimensional"]


def _kind(value: object) -> str:
    return "preset" if isinstance(value, str) else "model"


# The schema of the ``aero`` Parameter: a preset name or a full model.  The
# discriminator picks the branch by type, so a typo inside term lists is reported
# against the term lists (not as "expected a preset name").
AeroSpecification = Annotated[
    Annotated[PresetName, pydantic.Tag("preset")] | Annotated[AeroModel, pydantic.Tag("model")],
    pydantic.Discriminator(_kind),
]


def resolve_aero(value: str | AeroModel | dict) -> AeroModel:
    """Return the :class:`AeroModel` named or given by a case's ``aero`` value.

    Raises
    ------
    ValueError
        On an unknown preset name (the message lists the valid ones).
    """
    if isinstance(value, AeroModel):
        return value
    if isinstance(value, str):
        if value not in PRESETS:
            raise ValueError(
                f"aero: unknown preset {value!r}; expected one of {sorted(PRESETS)} "
                "or a mapping with rolling_moment and pitching_moment term lists"
            )
        return PRESETS[value]
    return AeroModel.model_validate(value)
