"""The registries, the DESIGN.md parameter table and the shipped configs agree."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from stabmap.case import load_case
from stabmap.models import ANALYSES, get_analysis
from stabmap.plots import PLOTS, get_plotter

ROOT = Path(__file__).resolve().parents[2]

# The contract's parameter names (DESIGN.md, "Parameter names").
CONTRACT_PARAMETERS = {
    "beam-thrust": {"modes", "thrust", "control_gain", "sensor_station", "thrust_ratio",
                    "forcing_frequency", "longitudinal_frequency"},
    "wing-rock": {"alpha0_deg", "Ixx", "Iyy", "Izz", "Ixz", "span", "chord", "area",
                  "density", "airspeed", "aero", "initial_roll_deg", "initial_pitch_deg"},
    "spinning-rocket": {"mu", "CL_sum", "Cm_sum", "Cm_d_sum", "CL_f_sum", "CL_fp_sum",
                        "CL_ffp_sum", "CL_f2_sum", "Cm_f_sum", "Cm_fp_sum", "gyration_sq",
                        "magnus_force", "magnus_moment", "inertia_ratio", "spin", "speed"},
}
MODEL_DOCS = {"beam-thrust": "beam_thrust.md", "wing-rock": "wing_rock.md",
              "spinning-rocket": "spinning_rocket.md"}


@pytest.mark.parametrize("key", sorted(ANALYSES), ids="/".join)
def test_analysis_resolves_and_names_match(key: tuple[str, str]) -> None:
    analysis = get_analysis(*key)
    assert (analysis.model, analysis.name) == key
    assert callable(get_plotter(*key))


@pytest.mark.parametrize("key", sorted(ANALYSES), ids="/".join)
def test_contract_parameters_present(key: tuple[str, str]) -> None:
    names = {parameter.name for parameter in get_analysis(*key).parameters}
    missing = CONTRACT_PARAMETERS[key[0]] - names
    assert not missing, f"{key}: contract parameters missing: {sorted(missing)}"


@pytest.mark.parametrize("key", sorted(ANALYSES), ids="/".join)
def test_every_parameter_documented(key: tuple[str, str]) -> None:
    text = (ROOT / "docs" / "models" / MODEL_DOCS[key[0]]).read_text()
    undocumented = [p.name for p in get_analysis(*key).parameters
                    if not re.search(rf"`{re.escape(p.name)}`", text)]
    assert not undocumented, f"not in docs/models/{MODEL_DOCS[key[0]]}: {undocumented}"


def test_plot_registry_covers_every_analysis() -> None:
    assert set(PLOTS) == set(ANALYSES)


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")),
                         ids=lambda path: path.stem)
def test_shipped_config_validates(config: Path) -> None:
    case = load_case(config, working=ROOT)
    assert str(case.output_file).startswith("results/")
    assert case.size >= 1


def _pydantic_models(annotation: object, seen: set[type]) -> Iterator[type]:
    """Every pydantic model reachable from a type annotation (unions, lists,
    Annotated, nested fields)."""
    import typing

    import pydantic

    if isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel):
        if annotation in seen:
            return
        seen.add(annotation)
        yield annotation
        for field in annotation.model_fields.values():
            yield from _pydantic_models(field.annotation, seen)
        return
    for argument in typing.get_args(annotation):
        yield from _pydantic_models(argument, seen)


@pytest.mark.parametrize("key", sorted(ANALYSES), ids="/".join)
def test_every_schema_is_strict_and_finite(key: tuple[str, str]) -> None:
    """No lax pydantic model behind a case value (val10): lax, `yes` read as
    1.0 and '8.0' as 8.0, and inf or NaN passed for a coefficient or a
    tolerance.  One mechanism, declared on each model: a new one that forgets
    it fails here."""
    from stabmap.models.options import Options

    analysis = get_analysis(*key)
    schemas: list[object] = [parameter.schema_loader() if parameter.schema_loader else
                             parameter.schema for parameter in analysis.parameters]
    solver = analysis.solver_options
    schemas.append(solver.pydantic_model() if issubclass(solver, Options) else solver)
    seen: set[type] = set()
    models = [model for schema in schemas for model in _pydantic_models(schema, seen)]
    assert models  # at least the solver options
    for model in models:
        config = model.model_config
        assert config.get("strict") is True, model
        assert config.get("allow_inf_nan") is False, model
        assert config.get("extra") == "forbid", model
