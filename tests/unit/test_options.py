"""Solver options without pydantic (stabmap.models.options) against pydantic.

The pulsating analysis's options were a pydantic model until the start-up
work of issue 13; ``_reference()`` below is that model as it was.
Over a few thousand solver mappings, plain and hostile, the Options class must
accept exactly what it accepted, with the same values and types, and refuse
the rest with the same first error (location, type, message, input): the
message a user sees is built from it.
"""

from __future__ import annotations

import math
import pickle
import random
from typing import Any, Literal

import pydantic
import pytest

from stabmap.models.base import NoSolverOptions
from stabmap.models.beam_thrust.pulsating_options import PulsatingOptions
from stabmap.models.options import Options, option


def _reference() -> type[pydantic.BaseModel]:
    """PulsatingOptions as the pydantic model it was (main 4192cbe), under its
    own name (pydantic's messages name the class), made strict and finite and
    ``max_z_error`` bounded (val10: ``true``, ``'100000'`` and inf had been
    accepted as numbers)."""

    class PulsatingOptions(pydantic.BaseModel):
        model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True,
                                           allow_inf_nan=False)

        method: Literal["floquet", "hill"] = "floquet"
        steps_per_radian: float = pydantic.Field(1.5, gt=0.0, le=100.0)
        minimum_steps: int = pydantic.Field(8, ge=2, le=10_000)
        extra_harmonics: int = pydantic.Field(8, ge=1, le=200)
        check_harmonics: int = pydantic.Field(4, ge=1, le=50)
        max_z_error: float = pydantic.Field(1e-7, gt=0.0, le=1e-3)
        refinements: int = pydantic.Field(3, ge=0, le=10)
        max_steps: int = pydantic.Field(100_000, ge=16, le=100_000_000)
        max_matrix_size: int = pydantic.Field(1200, ge=16, le=20_000)
        resonance_tolerance: float = pydantic.Field(1e-9, gt=0.0, lt=0.1)
        loci_order: int = pydantic.Field(1, ge=1, le=4)
        edge_tolerance: float = pydantic.Field(1e-8, gt=0.0, le=1e-2)
        search_samples: int = pydantic.Field(9, ge=3, le=1000)
        search_window: float = pydantic.Field(1.0, gt=0.0, le=20.0)
        search_iterations: int = pydantic.Field(40, ge=0, le=200)
        search_resolution: float = pydantic.Field(1e-6, gt=0.0, le=1e-2)
        max_intervals: int = pydantic.Field(24, ge=1, le=1000)

    return PulsatingOptions


PydanticPulsatingOptions = _reference()


def _candidates(field: Any) -> list[Any]:
    """Values at and around a field's bounds, of every YAML type and then some."""
    values: list[Any] = [True, False, None, "8", "1e-8", "floquet", "hill", "Floquet", "",
                         [1], {"a": 1}, math.inf, -math.inf, math.nan, -0.0, 0, 0.0,
                         10**20, 2**53, 2**53 + 1, -(2**53) - 1, 1.5, 8.0, 3, -1]
    for bound in (field.gt, field.ge, field.lt, field.le):
        if bound is None:
            continue
        values += [bound, int(bound) if float(bound).is_integer() else bound,
                   math.nextafter(bound, math.inf), math.nextafter(bound, -math.inf),
                   bound + 1, bound - 1]
    if isinstance(field.default, (int, float)) and not isinstance(field.default, bool):
        values += [field.default, float(field.default), field.default * 2]
    return values


def _mappings(count: int, seed: int) -> list[Any]:
    rng = random.Random(seed)
    fields = list(PulsatingOptions.model_fields.values())
    mappings: list[Any] = [{}, None, [], "floquet", {1: 2}, {"unknown": 1},
                           {"edge_tolerance": 1e-9, "unknown": 1}]
    for field in fields:
        mappings += [{field.name: value} for value in _candidates(field)]
    # values the reference accepts on their own, so that half the mappings are valid
    valid = {field.name: [value for value in _candidates(field)
                          if _accepted({field.name: value})] for field in fields}
    for turn in range(count):
        chosen = rng.sample(fields, rng.randint(2, 5))
        pool = valid if turn % 2 else {field.name: _candidates(field) for field in fields}
        mappings.append({field.name: rng.choice(pool[field.name]) for field in chosen})
    return mappings


def _accepted(data: dict[str, Any]) -> bool:
    try:
        PydanticPulsatingOptions.model_validate(data)
    except pydantic.ValidationError:
        return False
    return True


def _typed(values: dict[str, Any]) -> dict[str, tuple[type, Any]]:
    return {key: (type(value), repr(value)) for key, value in values.items()}


def _first_error(error: pydantic.ValidationError) -> tuple[Any, ...]:
    first = error.errors()[0]
    return (first["type"], first["loc"], first["msg"], repr(first.get("input")),
            error.error_count())


def _outcome(model: Any, data: Any) -> Any:
    """The typed values ``model`` validates ``data`` into, or its first error."""
    try:
        return _typed(model.model_validate(data).model_dump())
    except pydantic.ValidationError as error:
        return _first_error(error)


def test_options_accept_and_refuse_as_the_pydantic_model_did() -> None:
    decided_fast = refused = 0
    for data in _mappings(3000, seed=13):
        expected = _outcome(PydanticPulsatingOptions, data)
        got = _outcome(PulsatingOptions, data)
        assert got == expected, data
        fast = PulsatingOptions.fast_values(data)
        if fast is not None:
            decided_fast += 1
            assert isinstance(expected, dict) and _typed(fast) == expected, data
        refused += not isinstance(expected, dict)
    # both routes exercised, and many refusals among them
    assert decided_fast > 500 and refused > 1000, (decided_fast, refused)


def test_options_dump_as_the_pydantic_model_did_in_both_modes() -> None:
    data = {"method": "hill", "edge_tolerance": 1e-9, "minimum_steps": 12,
            "max_z_error": 1e-4, "search_window": 2}
    reference = PydanticPulsatingOptions.model_validate(data)
    options = PulsatingOptions.model_validate(data)
    for mode in ("python", "json"):
        assert list(options.model_dump(mode=mode).items()) == \
            list(reference.model_dump(mode=mode).items())
    assert list(PulsatingOptions.model_fields) == list(PydanticPulsatingOptions.model_fields)
    for name, field in PulsatingOptions.model_fields.items():
        assert field.annotation == PydanticPulsatingOptions.model_fields[name].annotation


def test_options_are_frozen_comparable_hashable_and_pickle() -> None:
    options = PulsatingOptions(edge_tolerance=1e-9)
    assert options.edge_tolerance == 1e-9 and options.method == "floquet"
    with pytest.raises(TypeError, match="frozen"):
        options.edge_tolerance = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError, match="frozen"):
        del options.method
    again = pickle.loads(pickle.dumps(options))
    assert again == options and hash(again) == hash(options) and type(again) is PulsatingOptions
    assert options != PulsatingOptions() and PulsatingOptions() == PulsatingOptions()
    assert "edge_tolerance=1e-09" in repr(options)
    with pytest.raises(pydantic.ValidationError):
        PulsatingOptions(edge_tolerance=-1.0)
    assert NoSolverOptions() == NoSolverOptions.model_validate({})
    with pytest.raises(pydantic.ValidationError, match="Extra inputs are not permitted"):
        NoSolverOptions.model_validate({"steps": 1})


def test_an_options_field_is_a_number_or_a_name() -> None:
    with pytest.raises(TypeError, match="float, int or a Literal"):
        class Listed(Options):  # noqa: F841 - refused while it is declared
            samples: list = option([1, 2])  # type: ignore[type-arg]


# --------------------------------------------------------------------------
# The pydantic surface Case.solver had (review of c6c409a): stabmap.api.load
# hands a case's solver options to callers, who used the pydantic model's API
# --------------------------------------------------------------------------


def test_model_validate_returns_an_instance_it_is_given_as_pydantic_did() -> None:
    """pydantic's model_validate returns an instance of the class unchanged;
    the Options route refused it ("Input should be a valid dictionary")."""
    options = PulsatingOptions(method="hill", edge_tolerance=1e-9)
    assert PydanticPulsatingOptions.model_validate(
        PydanticPulsatingOptions(method="hill")).method == "hill"
    assert PulsatingOptions.model_validate(options) is options
    assert NoSolverOptions.model_validate(NoSolverOptions()) == NoSolverOptions()
    # another class's instance is still refused with pydantic's message
    with pytest.raises(pydantic.ValidationError, match="valid dictionary or instance"):
        PulsatingOptions.model_validate(NoSolverOptions())


def test_options_repr_and_str_are_the_pydantic_models() -> None:
    data = {"method": "hill", "edge_tolerance": 1e-9, "max_z_error": 1e-4}
    reference = PydanticPulsatingOptions.model_validate(data)
    options = PulsatingOptions.model_validate(data)
    assert repr(options) == repr(reference)
    assert str(options) == str(reference)
    assert repr(NoSolverOptions()) == "NoSolverOptions()" and str(NoSolverOptions()) == ""


def test_options_iterate_and_copy_as_the_pydantic_model_did() -> None:
    data = {"method": "hill", "minimum_steps": 12}
    reference = PydanticPulsatingOptions.model_validate(data)
    options = PulsatingOptions.model_validate(data)
    assert list(options) == list(reference)
    changed = options.model_copy(update={"edge_tolerance": 1e-9})
    expected = reference.model_copy(update={"edge_tolerance": 1e-9})
    assert type(changed) is PulsatingOptions and changed.model_dump() == expected.model_dump()
    assert options.model_dump()["edge_tolerance"] == 1e-8  # the original unchanged
    assert options.model_copy() == options and options.model_copy(deep=True) == options


def test_options_fields_are_inherited_in_pydantic_order() -> None:
    """A subclass keeps its bases' fields (pydantic's order: the bases' first,
    an overridden field where the base declared it)."""

    class Base(Options):
        method: Literal["a", "b"] = "a"
        steps: int = option(8, ge=2)

    class Derived(Base):
        tolerance: float = option(1e-8, gt=0.0)
        steps: int = option(10, ge=3)  # type: ignore[assignment]

    class PydanticBase(pydantic.BaseModel):
        model_config = pydantic.ConfigDict(extra="forbid", frozen=True)
        method: Literal["a", "b"] = "a"
        steps: int = pydantic.Field(8, ge=2)

    class PydanticDerived(PydanticBase):
        tolerance: float = pydantic.Field(1e-8, gt=0.0)
        steps: int = pydantic.Field(10, ge=3)

    assert list(Derived.model_fields) == list(PydanticDerived.model_fields)
    for data in ({}, {"method": "b"}, {"steps": 3}, {"steps": 2}, {"tolerance": 1},
                 {"method": "c"}):
        expected = _outcome(PydanticDerived, data)
        got = _outcome(Derived, data)
        assert got == expected, data


def test_an_options_field_without_a_default_is_required_as_in_pydantic() -> None:
    """``steps: int`` (or ``option(...)``) is required, as pydantic reads it;
    the fast route gave it the default None."""

    class Required(Options):
        steps: int
        tolerance: float = option(..., gt=0.0)

    class PydanticRequired(pydantic.BaseModel):
        model_config = pydantic.ConfigDict(extra="forbid", frozen=True)
        steps: int
        tolerance: float = pydantic.Field(..., gt=0.0)

    for data in ({}, {"steps": 3}, {"tolerance": 1.0}, {"steps": 3, "tolerance": 1.0}):
        expected = _outcome(PydanticRequired, data)
        got = _outcome(Required, data)
        assert got == expected, data
    assert Required.fast_values({"steps": 3}) is None


def test_the_pydantic_model_is_built_once_under_threads(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """Threads asking for the pydantic model at once get one model, built once."""
    import threading
    import time

    class Fresh(Options):
        steps: int = option(8, ge=2)

    built = []
    create_model = pydantic.create_model

    def slow_create_model(*args: Any, **kwargs: Any) -> Any:
        built.append(1)
        time.sleep(0.05)  # widens the window between the check and the store
        return create_model(*args, **kwargs)

    monkeypatch.setattr(pydantic, "create_model", slow_create_model)
    models: list[Any] = []
    threads = [threading.Thread(target=lambda: models.append(Fresh.pydantic_model()))
               for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(built) == 1 and all(model is models[0] for model in models)
