"""Compare two stored results variable by variable (``stabmap compare``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stabmap.result import Result


@dataclass
class Difference:
    """How one variable differs between two results."""

    name: str
    message: str
    worst: float = 0.0
    count: int = 0


@dataclass
class ComparisonReport:
    """Outcome of :func:`compare_results`."""

    rtol: float
    atol: float
    compared: int = 0
    differences: list[Difference] = field(default_factory=list)
    # how the two cases differ (model, analysis, fixed parameters, axes,
    # solver), reported before the data: the likely reason the data differ
    case_differences: list[str] = field(default_factory=list)

    @property
    def equal(self) -> bool:
        """The data agree within tolerance (the exit code); case differences
        are reported first but do not decide it: two cases may agree."""
        return not self.differences

    def text(self) -> str:
        lines = [f"cases differ: {item}" for item in self.case_differences]
        head = (f"{self.compared} variables compared (rtol={self.rtol:g}, "
                f"atol={self.atol:g}): ")
        if not self.differences:
            return "\n".join(lines + [head + "equal"])
        ranked = sorted(self.differences, key=lambda d: -d.worst)
        lines += [head + f"{len(ranked)} differ"]
        lines += [f"  {d.name}: {d.message}" for d in ranked]
        return "\n".join(lines)


def _shown(value: Any) -> str:
    text = json.dumps(value, sort_keys=True) if not isinstance(value, str) else value
    return text if len(text) <= 60 else text[:57] + "..."


def parameter_labels(model: str, analysis: str) -> dict[str, str]:
    """Each parameter's ``long_name`` (with its paper symbol), or nothing for
    a model this version does not know."""
    from stabmap.models import ANALYSES, get_analysis

    if (model, analysis) not in ANALYSES:
        return {}
    return {p.name: p.long_name for p in get_analysis(model, analysis).parameters}


def case_differences(first: Result, second: Result) -> list[str]:
    """What differs between the two cases that made the results, most
    fundamental first: model, analysis, fixed parameters, axes, solver."""
    found = []
    for key in ("model", "analysis"):
        a, b = first.attrs.get(key), second.attrs.get(key)
        if a != b:
            found.append(f"{key} {a} (A) vs {b} (B)")
    if found:  # another model or analysis: its parameters are not comparable
        return found
    labels = parameter_labels(str(first.attrs.get("model")), str(first.attrs.get("analysis")))
    for name in sorted(set(first.parameters) | set(second.parameters)):
        a, b = first.parameters.get(name), second.parameters.get(name)
        if a != b:
            label = labels.get(name, "")
            found.append(f"parameter {name} = {_shown(a)} (A) vs {_shown(b)} (B)"
                         + (f" ({label})" if label else ""))
    if tuple(first.axes) != tuple(second.axes):
        found.append(f"sweep axes {', '.join(first.axes)} (A) vs {', '.join(second.axes)} (B)")
    solver_a, solver_b = first.attrs.get("solver", {}), second.attrs.get("solver", {})
    if isinstance(solver_a, dict) and isinstance(solver_b, dict):
        for name in sorted(set(solver_a) | set(solver_b)):
            if solver_a.get(name) != solver_b.get(name):
                found.append(f"solver.{name} = {_shown(solver_a.get(name))} (A) vs "
                             f"{_shown(solver_b.get(name))} (B)")
    return found


def _numeric(name: str, a: np.ndarray, b: np.ndarray, rtol: float, atol: float,
             coordinates: dict[str, np.ndarray]) -> Difference | None:
    a64, b64 = a.astype(float), b.astype(float)
    same_nan = np.isnan(a64) == np.isnan(b64)
    both = ~np.isnan(a64) & ~np.isnan(b64)
    equal_inf = np.isinf(a64) & (a64 == b64)
    with np.errstate(invalid="ignore"):
        excess = np.abs(a64 - b64) - (atol + rtol * np.abs(b64))
    bad = ~same_nan | (both & ~equal_inf & ~(excess <= 0))
    if not bad.any():
        return None
    finite = bad & np.isfinite(a64) & np.isfinite(b64)
    if finite.any():  # the largest finite difference
        scale = np.where(finite, np.abs(a64 - b64), -1.0)
        flat = int(np.argmax(scale))
    else:  # only NaN/inf patterns differ: the first such value, ranked first
        flat = int(np.argmax(bad))
    index = np.unravel_index(flat, a.shape) if a.ndim else ()
    worst = float(abs(a64[index] - b64[index])) if finite.any() else np.inf
    where = ", ".join(f"{dim}={coordinates[dim][i]:g}" if dim in coordinates and
                      coordinates[dim].dtype.kind in "fiu" else f"{dim}[{i}]"
                      for dim, i in zip(coordinates.get("__dims__", ()), index, strict=False))
    head = f"{int(bad.sum())} of {bad.size} values differ; "
    detail = f"worst |A-B| = {worst:.3g}" if finite.any() else "non-finite values differ"
    message = (head + f"{detail} (A={a64[index]:.10g}, B={b64[index]:.10g}) at "
               f"{where or index}")
    if (~same_nan).any():
        message += f"; NaN pattern differs at {int((~same_nan).sum())} values"
    return Difference(name, message, worst, int(bad.sum()))


def compare_results(first: Result, second: Result, rtol: float = 1e-9,
                    atol: float = 1e-12) -> ComparisonReport:
    """Compare every data variable and coordinate of two results."""
    report = ComparisonReport(rtol, atol)
    report.case_differences = case_differences(first, second)
    names = sorted(set(first.data) | set(second.data))
    for name in names:
        if name not in first.data or name not in second.data:
            side = "B" if name not in second.data else "A"
            report.differences.append(Difference(name, f"missing in {side}", np.inf))
            continue
        a, b = first.data[name], second.data[name]
        report.compared += 1
        if a.shape != b.shape or first.dims[name] != second.dims[name]:
            report.differences.append(Difference(
                name, f"shape {first.dims[name]}{a.shape} vs {second.dims[name]}{b.shape}",
                np.inf))
            continue
        if a.dtype.kind in "fiub" and b.dtype.kind in "fiub":
            coordinates = {dim: first.data[dim] for dim in first.dims[name]
                           if dim in first.data}
            coordinates["__dims__"] = first.dims[name]  # type: ignore[assignment]
            difference = _numeric(name, a, b, rtol, atol, coordinates)
            if difference is not None:
                report.differences.append(difference)
        elif not np.array_equal(a, b):
            count = int(np.count_nonzero(a != b))
            report.differences.append(Difference(name, f"{count} values differ", np.inf,
                                                 count))
    return report
