"""The ``boundary`` analysis: growth rate and mechanism on the P-U grid, located boundaries.

``finalize`` locates the stability boundary along each row of the grid and
overlays the paper's closed forms (:mod:`stabmap.models.spinning_rocket.closed_forms`).

References
----------
B. Tomita, "On the dynamic stability of rockets", Aeronautical Research
Institute, University of Tokyo (1964), Eqs. (23)-(85).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from stabmap.models.base import (
    STABLE_FLAGS,
    STATUS_NONFINITE,
    STATUS_OK,
    Analysis,
    Coordinate,
    Finalized,
    Variable,
)
from stabmap.models.spinning_rocket import closed_forms as closed
from stabmap.models.spinning_rocket.classification import (
    INSTABILITY_MECHANISM_FLAGS,
    INSTABILITY_TYPE_FLAGS,
    _weathercock,
    classify,
    contract_type,
)
from stabmap.models.spinning_rocket.equations import characteristic_coefficients, equation_matrices
from stabmap.models.spinning_rocket.parameters import (
    EQUATIONS_PRINTED,
    PARAMETERS,
    STRUCTURED_NAMES,
    SUM_NAMES,
    BoundarySolver,
    check_sweep,
    prepare,
)
from stabmap.models.spinning_rocket.roots import ROOT_METHODS, rigid_block_roots
from stabmap.models.spinning_rocket.vehicle import (
    axis_coordinates,
    bending_mode,
    nondimensional_points,
    speed_scale,
    vehicle_attributes,
)
from stabmap.numerics.brackets import bisect_flag, find_brackets, pad_rows, row_intervals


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
    points = nondimensional_points(points)  # a structure's m/s and rad/s -> s and p
    spin = np.asarray(points["spin"], dtype=float)
    speed = np.asarray(points["speed"], dtype=float)
    # an extreme mu overflows products on the way (the quartic's
    # coefficients, the rigid block's discriminant): non-finite values are
    # handled (fallback roots, status 2), so no warnings on the terminal
    with np.errstate(over="ignore", invalid="ignore"):
        return _evaluate(points, solver, spin, speed)


def _evaluate(points: Mapping[str, Any], solver: BoundarySolver, spin: np.ndarray,
              speed: np.ndarray) -> dict[str, np.ndarray]:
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
        Variable("stable", "1", "every exponent with real part <= stability_tolerance",
                 dtype="int8", fill=-1, flags={-1: "not_computed", **STABLE_FLAGS}),
        Variable("frequency", "1",
                 "body-frame frequency Im(lambda)/omega_B of the least stable root"),
        Variable("frequency_inertial", "1",
                 "inertial-frame frequency (Im(lambda) + P)/omega_B of the least stable root"),
        Variable("instability_type", "1", "type of instability (contract codes)",
                 dtype="int8", fill=-1, flags=INSTABILITY_TYPE_FLAGS),
        Variable("instability_mechanism", "1", "mechanism of instability (docs/models)",
                 dtype="int8", fill=-1, flags=INSTABILITY_MECHANISM_FLAGS),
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

    # a structure case: the axes (and every edge) are in m/s and rad/s
    mode = bending_mode(params)
    speed_unit, spin_unit = ("m s-1", "rad s-1") if mode is not None else ("1", "1")
    speed_text, spin_text = (("U [m/s]", "P [rad/s]") if mode is not None
                             else ("U/(omega_B l)", "P/omega_B"))
    if mode is not None:
        out.attributes.update(vehicle_attributes(mode))
        out.coordinates.extend(axis_coordinates(params, axes))
        for name, scale in (("speed", speed_scale(mode)), ("spin", mode.angular_frequency)):
            if name in axes:
                out.variables[f"{name}_nondimensional"] = np.asarray(axes[name]) / scale
                add(Variable(f"{name}_nondimensional", "1",
                             "speed U/(omega_B l)" if name == "speed" else "spin P/omega_B",
                             dims=(name,), grid=False))
    if "speed" in axes:
        others, rows = _other_rows(axes, "speed")
        lo, hi = _edges(params, axes, "speed", unstable_grid, solver, evaluate)
        shape = tuple(axes[name].size for name in others)
        count = lo.shape[1]
        out.variables["unstable_lo"] = lo.reshape(shape + (count,))
        out.variables["unstable_hi"] = hi.reshape(shape + (count,))
        out.coordinates.append(Coordinate("interval", np.arange(count, dtype=np.int32), "1",
                                          "index of an unstable interval along speed"))
        dims = tuple(others) + ("interval",)
        add(Variable("unstable_lo", speed_unit,
                     f"lower edge {speed_text} of an unstable interval", dims=dims, grid=False))
        add(Variable("unstable_hi", speed_unit,
                     f"upper edge {speed_text} of an unstable interval", dims=dims, grid=False))
        critical_speed = lo[:, 0].reshape(shape) if shape else lo[0, 0]
        out.variables["critical_speed"] = np.asarray(critical_speed)
        add(Variable("critical_speed", speed_unit,
                     f"lowest speed {speed_text} at which the rocket is unstable",
                     dims=tuple(others), grid=False))
    if "spin" in axes:
        others, _ = _other_rows(axes, "spin")
        lo_spin, _ = _edges(params, axes, "spin", unstable_grid, solver, evaluate)
        # intervals come sorted along the axis: the first edge is the lowest
        critical_spin = lo_spin[:, 0]
        shape = tuple(axes[name].size for name in others)
        out.variables["critical_spin"] = critical_spin.reshape(shape)
        add(Variable("critical_spin", spin_unit,
                     f"lowest spin {spin_text} (in the swept range) at which the rocket is "
                     "unstable", dims=tuple(others), grid=False))
    if closed_forms and ("spin" in axes or "speed" in axes):
        if mode is None:
            _overlays(params, axes, solver, out, safe)
        else:
            _overlays_si(params, axes, solver, out, safe, speed_scale(mode),
                         mode.angular_frequency)
    return out


def _overlays_si(params: Mapping[str, Any], axes: Mapping[str, np.ndarray],
                 solver: BoundarySolver, out: Finalized, safe: _ClosedForms,
                 speed_unit: float, spin_unit: float) -> None:
    """The closed-form overlays of a structure case, computed nondimensional, stored in SI."""
    scaled = {name: np.asarray(values) / (speed_unit if name == "speed" else spin_unit)
              for name, values in axes.items() if name in ("speed", "spin")}
    first = len(out.descriptions)
    _overlays(params, scaled, solver, out, safe)
    for coordinate in list(out.coordinates):
        if coordinate.name in ("overlay_spin", "overlay_speed"):
            spin_axis = coordinate.name == "overlay_spin"
            out.coordinates[out.coordinates.index(coordinate)] = Coordinate(
                coordinate.name, coordinate.values * (spin_unit if spin_axis else speed_unit),
                "rad s-1" if spin_axis else "m s-1",
                "spin P of overlays" if spin_axis else "speed U of overlays")
    for index in range(first, len(out.descriptions)):
        description = out.descriptions[index]
        speed_valued = description.dims == ("overlay_spin",)
        out.variables[description.name] = out.variables[description.name] * (
            speed_unit if speed_valued else spin_unit)
        out.descriptions[index] = Variable(
            description.name, "m s-1" if speed_valued else "rad s-1",
            description.long_name.replace("[speed U/(omega_B l)]", "[speed U, m/s]")
            .replace("[spin P/omega_B]", "[spin P, rad/s]"),
            dims=description.dims, grid=False)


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
    check_sweep=check_sweep,
    finalize_stage="locating edges and closed-form boundaries",
    prepare=prepare,
    status_codes=STATUS_CODES,
    description="P-U stability map of a spinning elastic rocket (Tomita 1964, Eqs. 23)",
)
