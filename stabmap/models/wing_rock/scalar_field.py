"""Straight-line plain-float code for one point's exact equations and their Jacobian.

The shooting numerics evaluate f(x) and Df(x) of one α0 at one state (4,) about
a hundred thousand times per bifurcation diagram, where numpy's per-call
overhead would dominate.  A loop over the monomials in plain Python floats
(the previous form) spends most of its time in the interpreter's loop and list
handling; here the loop is unrolled once per monomial structure into Python
source (one assignment per product, one sum per output) and compiled, with the
coefficients passed in as arguments, so that every α0 of the same aerodynamic
model shares one compiled function.

The arithmetic is exactly that of the loop, operation for operation, in the
same order: powers ``x ** p``, monomials as left-to-right products over the
four variables, sums in monomial order starting from ``0.0``, derivative
factors ``e * x ** (e - 1)`` times the other variables' powers in increasing
variable order.  Factors ``x ** 0 = 1.0`` are left out (multiplying by 1.0 is
exact in IEEE arithmetic), and so are terms whose coefficient is 0.0 (adding
the resulting ±0.0 to the running sum is exact, see :func:`compiled_field`),
so results are bitwise those of the loop
(``tests/unit/test_wing_rock.py`` holds this).

Equations (paper Eqs. 13-14)::

    f̂k = Σ_m c_km φ^a φ̇^b θ^c θ̇^d   (k = 1, 2)
    φ̈ = (m22 f̂1 − n1 φ f̂2) / D,  θ̈ = (f̂2 − n2 φ f̂1) / D,
    m22 = 1 + (n2/n3) φ²,  D = m22 − n1 n2 φ².
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache

import numpy as np

Exponents = tuple[tuple[int, int, int, int], ...]
Zeros = tuple[tuple[bool, ...], tuple[bool, ...]]  # coefficients of f̂1, f̂2 that are 0.0
# (x (4,) as floats, coefficients (c1_0, c2_0, c1_1, c2_1, ...), (r, n1, n2)) -> ...
ScalarFunction = Callable[[Sequence[float], Sequence[float], Sequence[float]], object]

_MASS_MATRIX = """\
    phi = x0
    m22 = 1.0 + r * phi * phi
    det = m22 - n1 * n2 * phi * phi
"""


def _power(variable: int, exponent: int) -> str:
    return f"p{variable}_{exponent}"


def _product(factors: list[str]) -> str:
    """Left-to-right product; ``1.0`` when every factor was an exact 1.0."""
    return " * ".join(factors) if factors else "1.0"


def _sum(terms: list[str]) -> str:
    """``0.0 + t0 + t1 + ...``: the loop's accumulation, term order kept."""
    return " + ".join(["0.0"] + terms)


def _source(exponents: Exponents, with_jacobian: bool, zeros: Zeros) -> str:
    top = max([max(e) for e in exponents] + [1])
    lines = ["def field(x, coefficients, ratios):",
             "    x0, x1, x2, x3 = x",
             "    r, n1, n2 = ratios"]
    names = ", ".join(f"a{m}, b{m}" for m in range(len(exponents)))
    lines.append(f"    {names}, = coefficients")
    for variable in range(4):
        for power in range(1, top + 1):
            lines.append(f"    {_power(variable, power)} = x{variable} ** {power}")
    f1_terms, f2_terms = [], []
    d1_terms: list[list[str]] = [[] for _ in range(4)]
    d2_terms: list[list[str]] = [[] for _ in range(4)]
    for m, exponent in enumerate(exponents):
        factors = [_power(i, e) for i, e in enumerate(exponent) if e]
        if zeros[0][m] and zeros[1][m]:
            continue
        lines.append(f"    m{m} = {_product(factors)}")
        uses_a, uses_b = not zeros[0][m], not zeros[1][m]
        if not (uses_a or uses_b):
            continue
        f1_terms += [f"a{m} * m{m}"] if uses_a else []
        f2_terms += [f"b{m} * m{m}"] if uses_b else []
        if not with_jacobian:
            continue
        for j, e in enumerate(exponent):
            if not e:
                continue
            # rest = e * x_j ** (e - 1), then times the other factors in variable order
            first = [] if e == 1 else [f"{e} * {_power(j, e - 1)}"]
            others = [_power(i, k) for i, k in enumerate(exponent) if i != j and k]
            lines.append(f"    r{m}_{j} = {_product(first + others)}")
            d1_terms[j] += [f"a{m} * r{m}_{j}"] if uses_a else []
            d2_terms[j] += [f"b{m} * r{m}_{j}"] if uses_b else []
    lines.append(f"    f1 = {_sum(f1_terms)}")
    lines.append(f"    f2 = {_sum(f2_terms)}")
    lines.append(_MASS_MATRIX.rstrip("\n"))
    if not with_jacobian:
        lines.append("    return (x1, (m22 * f1 - n1 * phi * f2) / det, x3,"
                     " (f2 - n2 * phi * f1) / det)")
        return "\n".join(lines) + "\n"
    for j in range(4):
        lines.append(f"    d1_{j} = {_sum(d1_terms[j])}")
        lines.append(f"    d2_{j} = {_sum(d2_terms[j])}")
    lines += [
        "    phi_ddot = (m22 * f1 - n1 * phi * f2) / det",
        "    theta_ddot = (f2 - n2 * phi * f1) / det",
        "    d_det = 2 * (r - n1 * n2) * phi",
    ]
    rows_1, rows_3 = [], []
    for j in range(4):
        lines.append(f"    g1_{j} = m22 * d1_{j} - n1 * phi * d2_{j}")
        lines.append(f"    g2_{j} = d2_{j} - n2 * phi * d1_{j}")
        if j == 0:
            lines.append("    g1_0 += 2 * r * phi * f1 - n1 * f2 - phi_ddot * d_det")
            lines.append("    g2_0 += -n2 * f1 - theta_ddot * d_det")
        rows_1.append(f"g1_{j} / det")
        rows_3.append(f"g2_{j} / det")
    lines.append(f"    return (x1, phi_ddot, x3, theta_ddot), ({', '.join(rows_1)}), "
                 f"({', '.join(rows_3)})")
    return "\n".join(lines) + "\n"


@lru_cache(maxsize=8)
def compiled_field(exponents: Exponents, with_jacobian: bool,
                   zeros: Zeros | None = None) -> ScalarFunction:
    """The compiled f (``with_jacobian=False``) or Df of one monomial structure.

    Parameters
    ----------
    exponents
        Monomial exponents of (φ, φ̇, θ, θ̇), in the order of the coefficients.
    with_jacobian
        False: ``field(x, coefficients, ratios) -> (φ̇, φ̈, θ̇, θ̈)``;
        True: ``-> (f, row 1, row 3)``: f as above (the same operations, hence
        the same values) and rows 1 and 3 of Df, each (∂/∂φ, ∂/∂φ̇, ∂/∂θ, ∂/∂θ̇)
        (rows 0 and 2 are the constant e_2 and e_4).

    Notes
    -----
    ``coefficients`` interleaves f̂1 and f̂2 per monomial, ``ratios`` is
    (n2/n3, n1, n2); all plain floats.  ``zeros`` marks coefficients that
    are exactly 0.0 for every α0 the function will serve: their terms are
    left out, which is exact (a running sum that starts ``0.0 + ...`` is
    never -0.0, so adding ``0.0 * m = ±0.0`` leaves it bitwise unchanged for
    finite m; an infinite monomial would give NaN instead of inf, in states
    no step is accepted at).
    """
    namespace: dict[str, object] = {}
    if zeros is None:
        zeros = ((False,) * len(exponents), (False,) * len(exponents))
    source = _source(exponents, with_jacobian, zeros)
    exec(compile(source, "<wing-rock field>", "exec"), namespace)  # noqa: S102
    return namespace["field"]  # type: ignore[return-value]


def jacobian_matrix(row_1: Sequence[float], row_3: Sequence[float]) -> np.ndarray:
    """Df (4, 4) from the two nontrivial rows returned by the compiled Jacobian."""
    return np.array([(0.0, 1.0, 0.0, 0.0), row_1, (0.0, 0.0, 0.0, 1.0), row_3])
