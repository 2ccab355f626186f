"""Spinning elastic rocket: P-U stability map of Tomita's Eqs. (23).

Model ``spinning-rocket``, analysis ``boundary``.

Equations
---------
Tomita's Eqs. (23) in complex body-axis variables (lateral velocity xi,
angular velocity eta, first-mode bending displacement zeta), rewritten in the
time ``tau = omega_B t`` instead of the paper's ``T = U t / l`` (which is
singular at U = 0).  With ``p = P/omega_B`` (``spin``), ``s = U/(omega_B l)``
(``speed``) and ``D = d/dtau``, multiplying each of Eqs. (23) by ``s**2``::

    D^2 xi + [mu CL s + j p (1 + mu kf)] D xi - j (1 + mu Cm) s D eta
        + mu CLf s D zeta - mu CLfp s^2 zeta = 0
    mu (km p + j Cm s)/k^2 D xi + D^2 eta + [j (1 - i0) p + mu Cmd s/k^2] D eta
        + j mu Cmf s/k^2 D zeta - j mu Cmfp s^2/k^2 zeta = 0
    mu (CLf s + j kf fM p) D xi - j mu Cmf s D eta + D^2 zeta
        + (mu CLf2 s + 2 j p) D zeta + (1 - p^2 - mu CLffp s^2) zeta = 0

(``CL`` = ``CL_sum`` etc.).  These are the printed equations, parameter
``equations: tomita-printed`` (the default; every shipped paper figure).

``equations: whirl-corrected`` restores the whirl velocity of the bent,
spinning body that Tomita's Eqs. (17)-(18) drop (his own Eq. 3 keeps it):
the air sees the section centre move at ``(d/dT + j P_bar) zeta_bar``, not
``d zeta_bar/dT``, so the three aerodynamic bending-coupling terms of
Eqs. (23a)-(23c) become (T-time, then omega_B-time times ``s**2``)::

    (23a)  mu CLf D_T zeta        -> mu CLf (D_T + j P_bar) zeta
                                  =  mu CLf s D zeta + j mu CLf p s zeta
    (23b)  j mu Cmf/k^2 D_T zeta  -> j mu Cmf/k^2 (D_T + j P_bar) zeta
                                  =  j mu Cmf s/k^2 D zeta - mu Cmf p s/k^2 zeta
    (23c)  mu CLf2 D_T zeta       -> mu CLf2 (D_T + j P_bar) zeta
                                  =  mu CLf2 s D zeta + j mu CLf2 p s zeta

(``P_bar = P l/U = p/s``): only the zeta stiffness column changes.  With
i0 = kf = km = 0 every explicit spin term is then the change to rolling
axes (the spectrum at spin p is the P = 0 spectrum shifted by ``-j p``), so
the divergence speed is independent of spin and there is no whirl
instability at P > omega_B; see ``docs/models/spinning_rocket.md``
(Printed vs whirl-corrected equations) and
``docs/models/spinning_rocket_independent.md``.  The Magnus terms are the
same in both.

xi and eta appear only through their
derivatives, so the state ``x = (D xi, D eta, zeta, D zeta)`` gives a 4x4
complex first-order system ``D x = A x`` with no spurious zero roots; an
eigenvalue ``lambda`` of A is per unit of omega_B-time (``lambda_T`` of the
paper is ``lambda / s``).  At s = 0 the system is regular: its roots are
``-j p (1 + mu kf)``, ``-j p (1 - i0)`` and ``j (-p +/- 1)``.

Frames: ``frequency`` is ``Im(lambda)`` in the body frame; in inertial
(non-rolling) axes a body-frame complex amplitude carries ``exp(j p tau)``,
so ``frequency_inertial = Im(lambda) + p``.

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (23)-(85).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Literal

import numpy as np
import pydantic

from stabmap.models import spinning_rocket_closed_forms as closed
from stabmap.models.base import (
    STATUS_NONFINITE,
    STATUS_OK,
    Analysis,
    Coordinate,
    Finalized,
    Parameter,
    Variable,
)
from stabmap.numerics import polynomial
from stabmap.numerics.brackets import bisect_flag, find_brackets, pad_rows, row_intervals

# instability_mechanism codes (int8); the contract's instability_type merges
# flutter and whirl into 2 (see contract_type)
TYPE_NONE = 0
TYPE_DIVERGENCE = 1
TYPE_FLUTTER = 2
TYPE_WHIRL = 3

INSTABILITY_TYPES: dict[int, str] = {
    TYPE_NONE: "stable",
    TYPE_DIVERGENCE: "divergence: critical root (nearly) non-oscillatory in inertial space",
    TYPE_FLUTTER: "flutter: oscillatory critical root (rigid-body or bending flutter)",
    TYPE_WHIRL: "whirl: bending root whirling forward slower than the spin (P > omega_B)",
}

# The divergence root of a spinning rocket is not exactly static in inertial
# space (its frequency is O(mu p)); it is told from rigid-body flutter by
# comparing with the rigid weathercock frequency s sqrt(-mu Cm/k^2), and
# from whirl/bending flutter by comparing with the bending frequency (1).
_DIVERGENCE_FRACTION = 0.5
_BENDING_FRACTION = 0.5
_RIGID_FRACTION = 0.1

#: ``equations`` parameter values: Eqs. (23) as printed, or with the whirl
#: velocity j P zeta restored in the aerodynamic terms (see the module notes)
EQUATIONS_PRINTED = "tomita-printed"
EQUATIONS_WHIRL_CORRECTED = "whirl-corrected"
Equations = Literal["tomita-printed", "whirl-corrected"]

#: structured (non-scalar, never swept) parameters
STRUCTURED_NAMES: tuple[str, ...] = ("stations", "equations")

SUM_NAMES: tuple[str, ...] = (
    "CL_sum", "Cm_sum", "Cm_d_sum", "CL_f_sum", "CL_fp_sum", "CL_ffp_sum",
    "CL_f2_sum", "Cm_f_sum", "Cm_fp_sum",
)


class Station(pydantic.BaseModel):
    """One lifting station (nose, tail, ...) of the station description.

    ``CL`` lift coefficient; ``Cm`` its restoring-moment coefficient about
    the C.G., or ``arm`` d its distance ahead of the C.G. over l
    (``Cm = CL d``; give one, or both if consistent); ``mode`` f and
    ``mode_slope`` f' the bending mode and its slope d f/d(x/l) there.
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    name: str | None = None
    CL: float
    Cm: float | None = None
    arm: float | None = None
    mode: float
    mode_slope: float


def _parameters() -> tuple[Parameter, ...]:
    # Defaults: Tomita's Example 1 / Eq. (82); Magnus terms off (the paper
    # gives no values), slender body i0 = 0 (the paper's Eq. 42 limit).
    def sum_(name: str, default: float, long_name: str) -> Parameter:
        return Parameter(name, default, "1", long_name)

    return (
        Parameter("mu", 1.0e-3, "1", "density ratio rho S l / (2 M)", minimum=0.0,
                  exclusive_minimum=True),
        sum_("CL_sum", 10.0, "sum of lift coefficients, sum CL_i"),
        sum_("Cm_sum", -1.9, "sum of restoring-moment coefficients, sum Cm_i"),
        sum_("Cm_d_sum", 1.39, "sum Cm_i d_i"),
        sum_("CL_f_sum", 7.2, "sum CL_i f_i"),
        sum_("CL_fp_sum", -55.4, "sum CL_i f'_i"),
        sum_("CL_ffp_sum", -19.4, "sum CL_i f_i f'_i"),
        sum_("CL_f2_sum", 5.76, "sum CL_i f_i^2"),
        sum_("Cm_f_sum", -0.6, "sum Cm_i f_i"),
        sum_("Cm_fp_sum", 37.8, "sum Cm_i f'_i"),
        Parameter("gyration_sq", 0.1, "1", "squared radius of gyration k^2 = I0/(M l^2)",
                  minimum=0.0, exclusive_minimum=True),
        Parameter("magnus_force", 0.0, "1", "Magnus force coefficient k_f"),
        Parameter("magnus_moment", 0.0, "1", "Magnus moment coefficient k_m"),
        Parameter("magnus_mode", 0.0, "1",
                  "bending mode value f at the Magnus centre of pressure (Eq. 23c)"),
        Parameter("inertia_ratio", 0.0, "1", "inertia ratio i0 = I_x / I_0", minimum=0.0),
        Parameter("spin", 0.0, "1", "spin rate P / omega_B"),
        Parameter("speed", 1.0, "1", "flight speed U / (omega_B l)", minimum=0.0),
        Parameter("stations", None, "1",
                  "lifting stations (CL, Cm or arm, mode, mode_slope) forming the sums",
                  kind=object, sweepable=False, schema=list[Station] | None),
        Parameter("equations", EQUATIONS_PRINTED, "1",
                  "form of Eqs. (23): tomita-printed, or whirl-corrected (the aerodynamic "
                  "bending terms act on (d/dT + j P) zeta, Eqs. 17-18 restored)",
                  kind=object, sweepable=False, schema=Equations),
    )


PARAMETERS = _parameters()
_DEFAULTS = {parameter.name: parameter.default for parameter in PARAMETERS}


class BoundarySolver(pydantic.BaseModel):
    """Solver options of the ``boundary`` analysis.

    method
        ``quartic``: determinant-expanded quartic solved in closed form
        (Ferrari, Newton-polished, companion eigenvalues near multiple
        roots); ``eigenvalues``: LAPACK eigenvalues of the 4x4 state matrix.
        The two routes agree to ~1e-11 (tests hold them together).
    stability_tolerance
        Largest real part (per unit omega_B-time) still counted stable: the
        U = 0 line and decoupled bending modes are exactly neutral, and their
        computed real parts are ~1e-16; an edge moves by this tolerance over
        the slope of the growth rate (~1e-4 per unit speed at the least).
    boundary_tolerance
        Width in ``speed`` (and ``spin``) to which every edge is bisected.
    overlay_points
        Number of points of each closed-form overlay curve.
    eq85_constant
        The constant K of Eq. (85) (the paper: 0.1-0.2).
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    method: Literal["quartic", "eigenvalues"] = "quartic"
    stability_tolerance: float = pydantic.Field(1e-12, ge=0.0)
    boundary_tolerance: float = pydantic.Field(1e-8, gt=0.0)
    overlay_points: int = pydantic.Field(201, ge=2, le=100_000)
    eq85_constant: float = 0.15


def station_sums(stations: list[Station]) -> dict[str, float]:
    """Force and moment sums of Eqs. (23) from a list of lifting stations.

    ``Cm_i = CL_i d_i``; ``Cm_d_sum = sum Cm_i d_i``; the mode sums use
    ``f_i`` and ``f'_i`` (Tomita's Example 1: CL_N = 2, CL_T = 8,
    Cm_N = 0.9, Cm_T = -2.8 give sum CL = 10, sum Cm = -1.9).

    Raises
    ------
    ValueError
        ``"parameters.stations[i].Cm: ..."`` when a station's Cm and arm
        disagree or neither can give the arm.
    """
    sums = dict.fromkeys(SUM_NAMES, 0.0)
    for index, station in enumerate(stations):
        where = f"parameters.stations[{index}]"
        if station.Cm is None and station.arm is None:
            raise ValueError(f"{where}: expected Cm or arm; got neither")
        if station.arm is not None:
            arm = station.arm
            moment = station.CL * arm
            if station.Cm is not None and not np.isclose(station.Cm, moment,
                                                         rtol=1e-9, atol=1e-12):
                raise ValueError(f"{where}.Cm: {station.Cm!r} disagrees with CL*arm = "
                                 f"{moment!r}; expected one of them or consistent values")
        else:
            moment = float(station.Cm)  # type: ignore[arg-type]
            if station.CL == 0.0 and moment != 0.0:
                raise ValueError(f"{where}.arm: needed for a pure moment (CL = 0); "
                                 "expected arm")
            arm = moment / station.CL if station.CL != 0.0 else 0.0
        f, fp = station.mode, station.mode_slope
        sums["CL_sum"] += station.CL
        sums["Cm_sum"] += moment
        sums["Cm_d_sum"] += moment * arm
        sums["CL_f_sum"] += station.CL * f
        sums["CL_fp_sum"] += station.CL * fp
        sums["CL_ffp_sum"] += station.CL * f * fp
        sums["CL_f2_sum"] += station.CL * f * f
        sums["Cm_f_sum"] += moment * f
        sums["Cm_fp_sum"] += moment * fp
    return sums


def prepare(fixed: dict[str, Any]) -> dict[str, Any]:
    """Form the sums from ``stations`` when given (the engine's prepare hook).

    Rule: with ``stations`` the nine sums come from the stations.  A sum also
    written in the case must equal the station value (relative 1e-9) unless
    it is at its default, and no sum may be a sweep axis.  Errors name the
    station or parameter path.
    """
    stations = fixed.get("stations")
    if not stations:
        return fixed
    sums = station_sums(list(stations))
    for name, value in sums.items():
        if name not in fixed:
            raise ValueError(f"parameters.stations: {name} is swept; expected the sums "
                             "from the stations or a sweep without stations")
        given = fixed[name]
        if given != _DEFAULTS[name] and not np.isclose(given, value, rtol=1e-9, atol=1e-12):
            raise ValueError(f"parameters.{name}: {given!r} conflicts with the stations, "
                             f"which give {value!r}; expected one description")
        fixed[name] = value
    return fixed


def equation_matrices(params: Mapping[str, Any], spin: np.ndarray,
                      speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Damping and stiffness matrices of Eqs. (23) in omega_B-time.

    Parameters
    ----------
    params
        Scalars or arrays broadcasting to ``spin`` (names as the Parameters).
    spin, speed
        ``P/omega_B`` and ``U/(omega_B l)``, shape (n,).

    Returns
    -------
    damping, stiffness
        Complex arrays of shape (n, 3, 3) in ``D^2 q + C D q + K q = 0`` with
        ``q = (xi, eta, zeta)``; columns 0 and 1 of K vanish identically.

    Notes
    -----
    ``params["equations"]`` (default ``"tomita-printed"``) selects Eqs. (23)
    as printed or ``"whirl-corrected"``: the aerodynamic bending-coupling
    terms of (23a)-(23c) then act on ``(D + j p) zeta`` (omega_B-time), which
    adds ``j p`` times their damping entry to the zeta stiffness column.
    """
    p, s = np.broadcast_arrays(np.atleast_1d(np.asarray(spin, dtype=float)),
                               np.atleast_1d(np.asarray(speed, dtype=float)))
    n = p.shape[0]

    def get(name: str) -> np.ndarray:
        return np.broadcast_to(np.asarray(params[name], dtype=float), (n,))

    mu, k2 = get("mu"), get("gyration_sq")
    CL, Cm, Cmd = get("CL_sum"), get("Cm_sum"), get("Cm_d_sum")
    CLf, CLfp, CLffp, CLf2 = get("CL_f_sum"), get("CL_fp_sum"), get("CL_ffp_sum"), get("CL_f2_sum")
    Cmf, Cmfp = get("Cm_f_sum"), get("Cm_fp_sum")
    kf, km = get("magnus_force"), get("magnus_moment")
    fM, i0 = get("magnus_mode"), get("inertia_ratio")
    j = 1j
    C = np.zeros((n, 3, 3), dtype=complex)
    K = np.zeros((n, 3, 3), dtype=complex)
    # Eq. (23a), lateral force
    C[:, 0, 0] = mu * CL * s + j * p * (1.0 + mu * kf)
    C[:, 0, 1] = -j * (1.0 + mu * Cm) * s
    C[:, 0, 2] = mu * CLf * s
    K[:, 0, 2] = -mu * CLfp * s**2
    # Eq. (23b), pitching/yawing moment over I0
    C[:, 1, 0] = mu * (km * p + j * Cm * s) / k2
    C[:, 1, 1] = j * (1.0 - i0) * p + mu * Cmd * s / k2
    C[:, 1, 2] = j * mu * Cmf * s / k2
    K[:, 1, 2] = -j * mu * Cmfp * s**2 / k2
    # Eq. (23c), first bending mode (Coriolis 2jp, centrifugal -p^2)
    C[:, 2, 0] = mu * (CLf * s + j * kf * fM * p)
    C[:, 2, 1] = -j * mu * Cmf * s
    C[:, 2, 2] = mu * CLf2 * s + 2.0 * j * p
    K[:, 2, 2] = 1.0 - p**2 - mu * CLffp * s**2
    equations = params.get("equations", EQUATIONS_PRINTED)
    if equations == EQUATIONS_WHIRL_CORRECTED:
        # Eqs. (17)-(18) with the whirl velocity: mu sum CL f, j mu sum Cm f/k^2
        # and mu sum CL f^2 multiply (d/dT + j P_bar) zeta_bar, i.e. (D + j p) zeta
        # in omega_B-time; the Magnus terms are unchanged
        K[:, 0, 2] += j * p * (mu * CLf * s)
        K[:, 1, 2] += j * p * (j * mu * Cmf * s / k2)
        K[:, 2, 2] += j * p * (mu * CLf2 * s)
    elif equations != EQUATIONS_PRINTED:
        raise ValueError(f"parameters.equations: expected {EQUATIONS_PRINTED!r} or "
                         f"{EQUATIONS_WHIRL_CORRECTED!r}; got {equations!r}")
    return C, K


def state_matrix(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """4x4 first-order matrix for ``x = (D xi, D eta, zeta, D zeta)``.

    Parameters
    ----------
    damping, stiffness
        From :func:`equation_matrices`, shape (n, 3, 3).

    Returns
    -------
    numpy.ndarray
        Shape (n, 4, 4), complex: ``D x = A x``.
    """
    n = damping.shape[0]
    A = np.zeros((n, 4, 4), dtype=complex)
    rows = (0, 1, 3)  # the rows holding D xi, D eta, D zeta derivatives
    for equation, row in enumerate(rows):
        A[:, row, 0] = -damping[:, equation, 0]
        A[:, row, 1] = -damping[:, equation, 1]
        A[:, row, 2] = -stiffness[:, equation, 2]
        A[:, row, 3] = -damping[:, equation, 2]
    A[:, 2, 3] = 1.0
    return A


def characteristic_coefficients(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Quartic characteristic polynomial of Eqs. (23) by determinant expansion.

    The independent route: the 3x3 polynomial matrix with columns
    ``lambda e_k + C[:, k]`` for xi and eta (their equations' common factor
    lambda removed: no spurious zero roots) and ``lambda^2 e_2 + C[:, 2]
    lambda + K[:, 2]`` for zeta, expanded along the zeta column in
    polynomial arithmetic (no eigenvalue solver).

    Returns
    -------
    numpy.ndarray
        Ascending complex coefficients, shape (n, 5), monic (omega_B-time).
    """
    n = damping.shape[0]
    # column entries as polynomials: linear (c0 + c1 lambda) for xi, eta
    lin0 = [(damping[:, i, 0], 1.0 if i == 0 else 0.0) for i in range(3)]
    lin1 = [(damping[:, i, 1], 1.0 if i == 1 else 0.0) for i in range(3)]
    total = np.zeros((n, 5), dtype=complex)
    for row, sign in ((0, 1.0), (1, -1.0), (2, 1.0)):
        j, k = [i for i in range(3) if i != row]
        # minor = lin0[j] lin1[k] - lin0[k] lin1[j], a quadratic
        (a0, a1), (b0, b1) = lin0[j], lin1[k]
        (c0, c1), (d0, d1) = lin0[k], lin1[j]
        minor = (a0 * b0 - c0 * d0, a0 * b1 + a1 * b0 - c0 * d1 - c1 * d0, a1 * b1 - c1 * d1)
        entry: tuple[Any, Any, Any] = (stiffness[:, row, 2], damping[:, row, 2],
                                       1.0 if row == 2 else 0.0)
        for power_entry, e in enumerate(entry):
            for power_minor, m in enumerate(minor):
                total[:, power_entry + power_minor] += sign * e * m
    return total


def characteristic_coefficients_leibniz(damping: np.ndarray,
                                        stiffness: np.ndarray) -> np.ndarray:
    """Same quartic by the generic Leibniz determinant of numerics.polynomial."""
    n = damping.shape[0]
    entries = np.zeros((n, 3, 3, 3), dtype=complex)
    for column in (0, 1):
        entries[:, :, column, 0] = damping[:, :, column]
        entries[:, column, column, 1] = 1.0
    entries[:, :, 2, 0] = stiffness[:, :, 2]
    entries[:, :, 2, 1] = damping[:, :, 2]
    entries[:, 2, 2, 2] = 1.0
    return polynomial.trim_leading(polynomial.determinant(entries), 2)


def eigenvalues(params: Mapping[str, Any], spin: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Characteristic exponents (per unit omega_B-time), shape (n, 4)."""
    damping, stiffness = equation_matrices(params, spin, speed)
    return np.linalg.eigvals(state_matrix(damping, stiffness))


def rigid_block_roots(damping: np.ndarray) -> np.ndarray:
    """Roots of the rigid-body block alone (bending coupling removed), (n, 2).

    ``D (a, b) = -C[:2, :2] (a, b)``: the quadratic
    ``lambda^2 + tr C lambda + det C = 0`` (Eq. 36 in omega_B-time).
    """
    trace = damping[:, 0, 0] + damping[:, 1, 1]
    det = damping[:, 0, 0] * damping[:, 1, 1] - damping[:, 0, 1] * damping[:, 1, 0]
    root = np.sqrt(trace**2 - 4.0 * det + 0j)
    return np.stack([(-trace + root) / 2.0, (-trace - root) / 2.0], axis=1)


def _roots_by_quartic(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    def structured(rows: np.ndarray) -> np.ndarray:
        # near-multiple roots (U -> 0, where the rigid roots -jp(1 + mu kf) and
        # -jp(1 - i0) meet): the state matrix is nearly triangular there and
        # its eigenvalues stay exact where polynomial roots lose half the digits
        return np.linalg.eigvals(state_matrix(damping[rows], stiffness[rows]))

    coefficients = characteristic_coefficients(damping, stiffness)
    return polynomial.quartic_roots(coefficients, fallback=structured)


def _roots_by_eigenvalues(damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    return np.linalg.eigvals(state_matrix(damping, stiffness))


# solver.method -> characteristic exponents of a batch, shape (n, 4)
ROOT_METHODS = {"quartic": _roots_by_quartic, "eigenvalues": _roots_by_eigenvalues}


def classify(root: np.ndarray, spin: np.ndarray, weathercock: np.ndarray,
             rigid_roots: np.ndarray, unstable: np.ndarray) -> np.ndarray:
    """instability_mechanism of critical roots (see ``INSTABILITY_TYPES``).

    Rules, in order (``omega_I`` inertial frequency, ``w_c`` the rigid
    weathercock frequency ``s sqrt(-mu Cm/k^2)``):

    1. rigid-body root (within ``0.1 w_c`` of a root of the rigid block
       alone, the bending coupling being O(mu)): flutter, unless exactly
       static (``|omega_I| <= 1e-9``: a statically unstable rigid body);
    2. otherwise divergence if ``|omega_I| <= 0.5 w_c`` (the exactly static
       root at P = 0 and its O(mu P) continuation at P > 0);
    3. otherwise whirl if ``|omega_I| >= 0.5`` (a bending-frequency root)
       whirling forward slower than the spin, ``0 < omega_I / p < 1``;
    4. otherwise flutter.
    """
    inertial = root.imag + spin
    distance = np.abs(rigid_roots - root[:, None]).min(axis=1)
    rigid = distance <= _RIGID_FRACTION * weathercock + 1e-12
    static = np.abs(inertial) <= 1e-9 * (1.0 + np.abs(spin))
    divergence = static | (~rigid & (np.abs(inertial) <= _DIVERGENCE_FRACTION * weathercock))
    whirl = (~divergence & ~rigid & (np.abs(inertial) >= _BENDING_FRACTION)
             & (inertial * (inertial - spin) < 0))
    kind = np.full(root.shape, TYPE_FLUTTER, dtype=np.int8)
    kind[divergence] = TYPE_DIVERGENCE
    kind[whirl] = TYPE_WHIRL
    kind[~unstable] = TYPE_NONE
    return kind


def contract_type(mechanism: np.ndarray) -> np.ndarray:
    """The contract's ``instability_type`` (0 none, 1 divergence, 2 flutter or
    whirl) from the finer ``instability_mechanism`` codes."""
    return np.where(mechanism == TYPE_WHIRL, TYPE_FLUTTER, mechanism).astype(np.int8)


def _weathercock(params: Mapping[str, Any], speed: np.ndarray) -> np.ndarray:
    stiffness = -np.asarray(params["mu"]) * np.asarray(params["Cm_sum"]) / np.asarray(
        params["gyration_sq"])
    return np.asarray(speed) * np.sqrt(np.maximum(stiffness, 0.0))


def evaluate(points: Mapping[str, Any], solver: BoundarySolver) -> dict[str, np.ndarray]:
    """Growth rate, stability, critical frequencies and type at a batch of points.

    Parameters
    ----------
    points
        Every scalar parameter as an array of shape (n,) (and ``stations``).
    solver
        :class:`BoundarySolver`.

    Returns
    -------
    dict
        ``growth_rate`` max Re(lambda) [1 per omega_B-time], ``stable``,
        ``frequency`` Im(lambda) of that root in the body frame and
        ``frequency_inertial`` in inertial axes [rad per omega_B-time],
        ``instability_type`` (contract codes), ``instability_mechanism``, ``status``.
    """
    spin = np.asarray(points["spin"], dtype=float)
    speed = np.asarray(points["speed"], dtype=float)
    n = spin.shape[0]
    damping, stiffness = equation_matrices(points, spin, speed)
    finite = np.isfinite(damping).all(axis=(1, 2)) & np.isfinite(stiffness).all(axis=(1, 2))
    roots = np.full((n, 4), np.nan, dtype=complex)
    if finite.any():
        roots[finite] = ROOT_METHODS[solver.method](damping[finite], stiffness[finite])
    real = np.where(np.isfinite(roots.real), roots.real, -np.inf)
    # a conjugate pair (P = 0) ties in real part: of the roots within rounding
    # of the largest real part, the one of largest inertial frequency is taken
    near = real >= real.max(axis=1, keepdims=True) - 1e-10
    inertial = np.where(near, roots.imag + spin[:, None], -np.inf)
    index = np.argmax(np.where(np.isfinite(inertial), inertial, -np.inf), axis=1)
    index = np.where(near.any(axis=1), index, 0)
    critical = roots[np.arange(n), index]
    growth = critical.real
    status = np.where(np.isfinite(growth), STATUS_OK, STATUS_NONFINITE).astype(np.int8)
    unstable = growth > solver.stability_tolerance
    kind = classify(critical, spin, _weathercock(points, speed), rigid_block_roots(damping),
                    unstable)
    return {
        "growth_rate": growth,
        "stable": (~unstable & np.isfinite(growth)).astype(np.int8),
        "frequency": critical.imag,
        "frequency_inertial": critical.imag + spin,
        "instability_type": contract_type(kind),
        "instability_mechanism": kind,
        "status": status,
    }


def outputs(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray],
            solver: BoundarySolver) -> list[Variable]:
    """Per-point variables of ``boundary``."""
    return [
        Variable("growth_rate", "1",
                 "largest real part of the characteristic exponents per unit omega_B t"),
        Variable("stable", "1", "1 if every exponent has real part <= stability_tolerance",
                 dtype="int8", fill=-1),
        Variable("frequency", "1",
                 "body-frame frequency Im(lambda)/omega_B of the least stable root"),
        Variable("frequency_inertial", "1",
                 "inertial-frame frequency (Im(lambda) + P)/omega_B of the least stable root"),
        Variable("instability_type", "1",
                 "0 none, 1 divergence, 2 flutter or whirl (contract codes)",
                 dtype="int8", fill=-1),
        Variable("instability_mechanism", "1",
                 "0 none, 1 divergence, 2 flutter, 3 whirl (see docs/models)",
                 dtype="int8", fill=-1),
    ]


# --------------------------------------------------------------------------
# finalize: located edges, critical curves, closed-form overlays


def _other_rows(axes: Mapping[str, np.ndarray], along: str) -> tuple[list[str], int]:
    others = [name for name in axes if name != along]
    rows = int(np.prod([axes[name].size for name in others])) if others else 1
    return others, rows


def _row_points(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray], along: str,
                row: np.ndarray, x: np.ndarray) -> dict[str, Any]:
    """Points for ``evaluate`` at abscissae x (along one axis) on given rows."""
    others, _ = _other_rows(axes, along)
    shape = tuple(axes[name].size for name in others)
    points: dict[str, Any] = {k: v for k, v in fixed.items()}
    n = x.shape[0]
    for name, value in fixed.items():
        if name not in STRUCTURED_NAMES:
            points[name] = np.full(n, value, dtype=float)
    if others:
        unravelled = np.unravel_index(row, shape)
        for name, index in zip(others, unravelled, strict=True):
            points[name] = axes[name][index]
    points[along] = x
    return points


def _grid_along(grid: np.ndarray, axes: Mapping[str, np.ndarray], along: str) -> np.ndarray:
    """Move the ``along`` axis last and flatten the others into rows."""
    names = list(axes)
    moved = np.moveaxis(grid, names.index(along), -1)
    return moved.reshape(-1, axes[along].size)


def _edges(fixed: Mapping[str, Any], axes: Mapping[str, np.ndarray], along: str,
           unstable_grid: np.ndarray, solver: BoundarySolver,
           evaluate_batch: Any) -> tuple[np.ndarray, np.ndarray]:
    """Unstable intervals along one axis for every row, bisected to tolerance."""
    x = np.asarray(axes[along], dtype=float)
    flags = _grid_along(unstable_grid, axes, along)
    brackets = find_brackets(x, flags)

    def predicate(row: np.ndarray, values: np.ndarray) -> np.ndarray:
        if values.size == 0:
            return np.zeros(0, dtype=bool)
        result = evaluate_batch(_row_points(fixed, axes, along, row, values))
        return np.asarray(result["stable"]) == 0

    refined = bisect_flag(predicate, brackets, solver.boundary_tolerance)
    edge = 0.5 * (refined.lower + refined.upper)
    starts, ends = row_intervals(x, flags, refined, edge)
    width = max(1, max(len(v) for v in starts))
    return pad_rows(starts, width), pad_rows(ends, width)


def finalize(axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any], solver: BoundarySolver,
             grid: Mapping[str, np.ndarray], evaluate: Any) -> Finalized:
    """Edges along ``speed``, Ucr(P), Pcr(U) and the closed-form overlays."""
    out = Finalized()
    params = dict(fixed)
    unstable_grid = np.asarray(grid["stable"]) == 0
    add = out.descriptions.append
    # which form of Eqs. (23) made the map (the overlays are always the paper's)
    out.attributes["equations"] = str(params.get("equations", EQUATIONS_PRINTED))

    # closed forms need every vehicle parameter fixed (one curve per chart)
    vehicle = SUM_NAMES + ("mu", "gyration_sq", "magnus_force", "magnus_moment",
                           "magnus_mode", "inertia_ratio")
    closed_forms = all(name in params for name in vehicle)
    safe = _ClosedForms(out)
    if closed_forms:
        _closed_form_attributes(params, out, safe)
    else:
        out.attributes["overlays"] = ("not computed: a vehicle parameter is swept ("
                                      + ", ".join(n for n in vehicle if n not in params) + ")")

    if "speed" in axes:
        others, rows = _other_rows(axes, "speed")
        lo, hi = _edges(params, axes, "speed", unstable_grid, solver, evaluate)
        shape = tuple(axes[name].size for name in others)
        count = lo.shape[1]
        out.variables["unstable_lo"] = lo.reshape(shape + (count,))
        out.variables["unstable_hi"] = hi.reshape(shape + (count,))
        out.coordinates.append(Coordinate("interval", np.arange(count), "1",
                                          "index of an unstable interval along speed"))
        dims = tuple(others) + ("interval",)
        add(Variable("unstable_lo", "1", "lower edge U/(omega_B l) of an unstable interval",
                     dims=dims, grid=False))
        add(Variable("unstable_hi", "1", "upper edge U/(omega_B l) of an unstable interval",
                     dims=dims, grid=False))
        critical_speed = lo[:, 0].reshape(shape) if shape else lo[0, 0]
        out.variables["critical_speed"] = np.asarray(critical_speed)
        add(Variable("critical_speed", "1",
                     "lowest speed U/(omega_B l) at which the rocket is unstable",
                     dims=tuple(others), grid=False))
    if "spin" in axes:
        others, _ = _other_rows(axes, "spin")
        lo_spin, _ = _edges(params, axes, "spin", unstable_grid, solver, evaluate)
        # intervals come sorted along the axis: the first edge is the lowest
        critical_spin = lo_spin[:, 0]
        shape = tuple(axes[name].size for name in others)
        out.variables["critical_spin"] = critical_spin.reshape(shape)
        add(Variable("critical_spin", "1",
                     "lowest spin P/omega_B (in the swept range) at which the rocket is unstable",
                     dims=tuple(others), grid=False))
    if closed_forms and ("spin" in axes or "speed" in axes):
        _overlays(params, axes, solver, out, safe)
    return out


class _ClosedForms:
    """Evaluates closed forms for finalize: NaN and a recorded reason, never a raise.

    A closed form divides by sums the user may set to 0 (``Cm_sum = 0``, a
    neutrally stable rocket) or overflows in Python floats (``mu = 1e160``):
    it is then not evaluable.  Finalize runs after every point is computed
    and again on every ``--resume``, so it must not raise; the value is NaN
    and the file's ``closed_form_failures`` attribute names the closed form
    and the error.
    """

    def __init__(self, out: Finalized) -> None:
        self.out = out
        self.reasons: dict[str, str] = {}

    def __call__(self, name: str, function: Callable[..., Any], *args: Any,
                 shape: tuple[int, ...] = (), **kwargs: Any) -> Any:
        try:
            with np.errstate(all="ignore"):
                return function(*args, **kwargs)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            self.reasons.setdefault(name, f"{type(error).__name__}: {error}")
            self.out.attributes["closed_form_failures"] = "; ".join(
                f"{key}: {value}" for key, value in self.reasons.items())
            return np.full(shape, np.nan) if shape else float("nan")


def _closed_form_attributes(params: Mapping[str, Any], out: Finalized,
                            safe: _ClosedForms) -> None:
    exact = safe("divergence_speed_exact", closed.divergence_speed_exact, params)
    eq29 = safe("divergence_speed_eq29", closed.divergence_speed_eq29, params)
    mu = float(params["mu"])
    rows = safe("flutter_F1", _p0_quartic_of_w, params, shape=(4, 2))
    F1, F2 = safe("flutter_F1", closed.flutter_coefficients_eq30, rows, mu, shape=(2,))
    flutter1, flutter2 = safe("flutter_speed_eq32", closed.flutter_speeds_eq32, F1, F2, mu,
                              shape=(2,))
    with np.errstate(all="ignore"):
        discriminant = float(np.float64(F1) ** 2 - 4.0 * np.float64(F2))
    out.attributes.update({
        "divergence_speed_exact": exact,
        "divergence_speed_eq29": eq29,
        "flutter_F1": float(F1),
        "flutter_F1_squared_minus_4F2": discriminant,
        "flutter_speed_eq32_low": float(flutter1),
        "flutter_speed_eq32_high": float(flutter2),
        "rigid_flutter_ratio_eq40": safe("rigid_flutter_ratio_eq40",
                                         closed.rigid_flutter_ratio_eq40, params),
        "rigid_flutter_ratio_corrected": safe("rigid_flutter_ratio_corrected",
                                              closed.rigid_flutter_ratio_eq40, params,
                                              corrected=True),
        "rigid_flutter_ratio_eq42": safe("rigid_flutter_ratio_eq42",
                                         closed.rigid_flutter_ratio_eq42, params),
        "whirl_spin_eq47": 1.0,
        "spin_scale_PcrU0": 1.0,
        "speed_scale_UcrP0": exact,
        "instability_mechanism_codes": "; ".join(f"{k} {v}" for k, v in INSTABILITY_TYPES.items()),
    })


def _p0_quartic_of_w(params: Mapping[str, Any]) -> np.ndarray:
    """Exact P = 0 quartic in T-time, each A_k as (intercept, slope) in w.

    From the determinant route at two speeds: A_k (T-time) = a_k / s^(4-k)
    and each is linear in w = omega_bar^2 = 1/s^2 (w enters one entry).
    """
    speeds = np.array([1.0, 2.0])
    damping, stiffness = equation_matrices(params, np.zeros(2), speeds)
    tau = characteristic_coefficients(damping, stiffness).real
    powers = 4 - np.arange(5)
    T = tau / speeds[:, None] ** powers[None, :]
    w = 1.0 / speeds**2
    slope = (T[1] - T[0]) / (w[1] - w[0])
    intercept = T[0] - slope * w[0]
    return np.stack([intercept[:4], slope[:4]], axis=1)


def _overlays(params: Mapping[str, Any], axes: Mapping[str, np.ndarray],
              solver: BoundarySolver, out: Finalized, safe: _ClosedForms) -> None:
    count = solver.overlay_points
    spin_values = axes.get("spin", np.array([0.0, 1.0]))
    speed_values = axes.get("speed", np.array([0.0, 3.0]))
    spin = np.linspace(min(0.0, float(np.min(spin_values))), float(np.max(spin_values)), count)
    speed = np.linspace(min(0.0, float(np.min(speed_values))), float(np.max(speed_values)), count)
    out.coordinates.append(Coordinate("overlay_spin", spin, "1", "spin P/omega_B of overlays"))
    out.coordinates.append(Coordinate("overlay_speed", speed, "1",
                                      "speed U/(omega_B l) of overlays"))
    exact = out.attributes.get("divergence_speed_exact", np.nan)
    ratio40 = out.attributes.get("rigid_flutter_ratio_eq40", np.nan)
    ratio_c = out.attributes.get("rigid_flutter_ratio_corrected", np.nan)
    shape = (count,)
    with np.errstate(all="ignore"):
        rigid40, rigid_c = ratio40 * spin, ratio_c * spin
    curves: dict[str, tuple[np.ndarray, str, str]] = {
        "overlay_divergence_eq29": (np.full(count, out.attributes.get(
                                        "divergence_speed_eq29", np.nan)),
                                    "overlay_spin", "Eq. (29) divergence speed (P = 0)"),
        "overlay_divergence_exact": (np.full(count, exact), "overlay_spin",
                                     "exact P = 0 divergence speed (root of exact A0)"),
        "overlay_rigid_eq40": (rigid40, "overlay_spin",
                               "Eq. (40) rigid-body flutter speed, as printed"),
        "overlay_rigid_corrected": (rigid_c, "overlay_spin",
                                    "rigid-body flutter speed re-derived from Eq. (37)"),
        "overlay_rigid_eq42": (safe("overlay_rigid_eq42", lambda: closed.rigid_flutter_ratio_eq42(
                                   params) * spin, shape=shape), "overlay_spin",
                               "Eq. (42) rigid-body flutter speed (i0 -> 0)"),
        "overlay_low_speed_eq52": (safe("overlay_low_speed_eq52",
                                        lambda: closed.low_speed_ratio_eq52(params) * spin,
                                        shape=shape), "overlay_spin",
                                   "Eq. (52) low-speed rigid-body critical speed"),
        "overlay_small_spin_eq69": (safe("overlay_small_spin_eq69", closed.small_spin_rigid_eq69,
                                         params, spin, shape=shape), "overlay_spin",
                                    "Eq. (69) A-type speed, small spin"),
        "overlay_small_spin_eq70": (safe("overlay_small_spin_eq70",
                                         closed.small_spin_divergence_eq70, params, spin,
                                         shape=shape),
                                    "overlay_spin", "Eq. (70) B-type speed, small spin"),
        "overlay_empirical_eq84": (safe("overlay_empirical_eq84", closed.empirical_eq84, spin,
                                        1.0, exact, shape=shape), "overlay_spin",
                                   "Eq. (84) empirical (P/P0)^1.5 + (U/U0)^1.5 = 1"),
        "overlay_empirical_eq85": (safe("overlay_empirical_eq85", closed.empirical_eq85, params,
                                        spin, solver.eq85_constant, shape=shape),
                                   "overlay_spin", "Eq. (85) empirical rigid-body boundary"),
        "overlay_whirl_eq54": (safe("overlay_whirl_eq54", closed.whirl_spin_eq54, params, speed,
                                    shape=shape), "overlay_speed",
                               "Eq. (54) whirl spin P/omega_B at low speed"),
    }
    for name, (values, dim, long_name) in curves.items():
        out.variables[name] = np.asarray(values, dtype=float)
        units_note = "speed U/(omega_B l)" if dim == "overlay_spin" else "spin P/omega_B"
        out.descriptions.append(Variable(name, "1", f"{long_name} [{units_note}]",
                                         dims=(dim,), grid=False))


STATUS_CODES: dict[int, str] = {}

BOUNDARY = Analysis(
    model="spinning-rocket",
    name="boundary",
    parameters=PARAMETERS,
    outputs=outputs,
    evaluate=evaluate,
    solver_options=BoundarySolver,
    finalize=finalize,
    prepare=prepare,
    status_codes=STATUS_CODES,
    description="P-U stability map of a spinning elastic rocket (Tomita 1964, Eqs. 23)",
)
