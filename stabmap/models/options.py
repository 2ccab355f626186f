"""Solver options of numbers and names, validated without importing pydantic.

A run pays for pydantic at start-up (pydantic_core and pydantic's modules:
0.15-0.18 s of a 0.45-0.55 s one-point chart on the project's machine,
docs/performance.md).  An analysis whose solver options are plain bounded
numbers and fixed names declares them on an :class:`Options` subclass, in
pydantic's own syntax::

    class PulsatingOptions(Options):
        method: Literal["floquet", "hill"] = "floquet"
        edge_tolerance: float = option(1e-8, gt=0.0, le=1e-2)

A case whose ``solver`` mapping holds only such values, each of its field's
type and inside its bounds, is validated here.  Anything else (a value out of
bounds, a string where a number goes, an unknown key, inf or NaN, an integer
written as ``8.0``) is handed to a pydantic model built from the same
declarations (:meth:`Options.pydantic_model`), strict and finite, which
refuses it with pydantic's message or accepts it with pydantic's conversion
(an integer beyond 2**53 for a float).  The fast route accepts a mapping only
where pydantic would accept it and give the same values
(``tests/unit/test_options.py`` holds the two routes together).
"""

from __future__ import annotations

import copy
import math
import threading
import typing
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

# Integers whose float is exact: pydantic converts an int to float for a float
# field; beyond 2**53 the fast route leaves the conversion to pydantic.
_EXACT_INTEGER = 2**53

# pydantic_model() of every class: one build even when threads ask at once
# (reentrant: a build that needs another class's model does not wait on itself)
_BUILD_LOCK = threading.RLock()


@dataclass(frozen=True)
class Option:
    """One declared option: its type, default and bounds (``gt``, ``ge``, ``lt``, ``le``).

    ``annotation`` is ``float``, ``int`` or a ``Literal`` of strings (what
    pydantic's ``FieldInfo.annotation`` holds, read the same way by the case
    validation); ``choices`` the Literal's names.  ``default`` is ``...``
    (pydantic's mark) for a required field.
    """

    name: str
    annotation: Any
    default: Any
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    @property
    def required(self) -> bool:
        return self.default is ...

    @property
    def choices(self) -> tuple[str, ...] | None:
        if typing.get_origin(self.annotation) is typing.Literal:
            return typing.get_args(self.annotation)
        return None

    def fast_value(self, value: Any) -> tuple[bool, Any]:
        """``(True, the value pydantic would store)``, or ``(False, None)`` where
        the fast route does not decide (pydantic then refuses or converts)."""
        choices = self.choices
        if choices is not None:
            return (True, value) if type(value) is str and value in choices else (False, None)
        if self.annotation is int:
            if type(value) is not int:  # a bool, 8.0, "8": pydantic decides
                return False, None
            number: float | int = value
        elif self.annotation is float:
            if type(value) is int and abs(value) <= _EXACT_INTEGER:
                number = float(value)
            elif type(value) is float and math.isfinite(value):
                number = value
            else:
                return False, None
        else:
            return False, None
        return (True, number) if self._inside(number) else (False, None)

    def _inside(self, number: float) -> bool:
        return ((self.gt is None or number > self.gt) and (self.ge is None or number >= self.ge)
                and (self.lt is None or number < self.lt)
                and (self.le is None or number <= self.le))


def option(default: Any, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None) -> Any:
    """An option's default and bounds, as ``pydantic.Field(default, gt=..., ...)``
    (``option(...)``: required, as ``pydantic.Field(...)``)."""
    return _Declared(default, gt, ge, lt, le)


@dataclass(frozen=True)
class _Declared:
    default: Any
    gt: float | None
    ge: float | None
    lt: float | None
    le: float | None


class Options:
    """Base of solver options validated without pydantic (see the module's text).

    Instances are frozen, compare by their values and pickle (they travel to
    worker processes).  ``model_fields``, ``model_validate`` and
    ``model_dump`` are those of a pydantic model, as the case validation, the
    case hash and the CLI use them.
    """

    model_fields: ClassVar[dict[str, Option]] = {}
    _pydantic: ClassVar[Any] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        hints = typing.get_type_hints(cls)
        # the bases' fields first, an overridden one where its base declared
        # it: pydantic's inheritance and order
        fields: dict[str, Option] = {}
        for base in reversed(cls.__mro__[1:]):
            fields.update(base.__dict__.get("model_fields", {}))
        for name in cls.__dict__.get("__annotations__", {}):
            if typing.get_origin(hints[name]) is ClassVar:
                continue
            # no default: required, as pydantic reads ``steps: int``
            declared = cls.__dict__.get(name, ...)
            if not isinstance(declared, _Declared):
                declared = _Declared(declared, None, None, None, None)
            annotation = hints[name]
            if annotation not in (int, float) and typing.get_origin(annotation) is not \
                    typing.Literal:
                raise TypeError(f"{cls.__name__}.{name}: an Options field is float, int or "
                                f"a Literal of names; got {annotation!r}")
            fields[name] = Option(name, annotation, declared.default, declared.gt,
                                  declared.ge, declared.lt, declared.le)
            if name in cls.__dict__:
                delattr(cls, name)  # the instance holds the value
        cls.model_fields = fields
        cls._pydantic = None

    def __init__(self, **values: Any) -> None:
        validated = type(self)._validated_values(values)
        for name, value in validated.items():
            object.__setattr__(self, name, value)

    @classmethod
    def model_validate(cls, data: Any) -> Self:
        """The options of the mapping ``data``; raises pydantic's ``ValidationError``
        where pydantic refuses it.  An instance of the class is returned as it
        is (pydantic's ``revalidate_instances="never"``)."""
        if isinstance(data, cls):
            return data
        return _rebuild(cls, cls._validated_values(data))

    @classmethod
    def _validated_values(cls, data: Any) -> dict[str, Any]:
        fast = cls.fast_values(data)
        if fast is not None:
            return fast
        model = cls.pydantic_model().model_validate(data)
        return {name: getattr(model, name) for name in cls.model_fields}

    @classmethod
    def fast_values(cls, data: Any) -> dict[str, Any] | None:
        """Every field's value, or None where pydantic must decide."""
        if type(data) is not dict:
            return None
        if any(field.required and name not in data for name, field in cls.model_fields.items()):
            return None  # pydantic's "Field required"
        values = {name: field.default for name, field in cls.model_fields.items()}
        for key, value in data.items():
            field = cls.model_fields.get(key) if type(key) is str else None
            if field is None:
                return None
            accepted, values[key] = field.fast_value(value)
            if not accepted:
                return None
        return values

    @classmethod
    def pydantic_model(cls) -> Any:
        """The pydantic model of the same declarations (built on first use)."""
        with _BUILD_LOCK:
            if cls._pydantic is None:
                cls._pydantic = cls._build_pydantic_model()
        return cls._pydantic

    @classmethod
    def _build_pydantic_model(cls) -> Any:
        import pydantic

        definitions: dict[str, Any] = {}
        for name, field in cls.model_fields.items():
            bounds = {key: getattr(field, key) for key in ("gt", "ge", "lt", "le")
                      if getattr(field, key) is not None}
            definitions[name] = (field.annotation, pydantic.Field(field.default, **bounds))
        return pydantic.create_model(
            # strict: a boolean or a quoted number is no number (an int is a
            # float: YAML writes 1 for 1.0); finite: inf or NaN is no setting
            cls.__name__, __config__=pydantic.ConfigDict(extra="forbid", frozen=True,
                                                         strict=True, allow_inf_nan=False),
            __doc__=cls.__doc__, __module__=cls.__module__, **definitions)

    def model_dump(self, mode: str = "python") -> dict[str, Any]:
        """The values by field, in declaration order (numbers and names: the
        same in pydantic's ``python`` and ``json`` modes)."""
        return {name: getattr(self, name) for name in self.model_fields}

    def model_copy(self, *, update: Mapping[str, Any] | None = None,
                   deep: bool = False) -> Self:
        """A copy with ``update``'s values, not validated (pydantic's ``model_copy``)."""
        values = self.model_dump()
        values.update(update or {})
        return _rebuild(type(self), copy.deepcopy(values) if deep else values)

    def __iter__(self) -> Iterator[tuple[str, Any]]:
        """``(name, value)`` by field, as a pydantic model iterates (``dict(options)``)."""
        yield from self.model_dump().items()

    def __setattr__(self, name: str, value: Any) -> None:
        raise TypeError(f"{type(self).__name__} is frozen: {name} cannot be set")

    def __delattr__(self, name: str) -> None:
        raise TypeError(f"{type(self).__name__} is frozen: {name} cannot be deleted")

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.model_dump() == other.model_dump()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self), tuple(self.model_dump().items())))

    def __str__(self) -> str:
        # pydantic's: the fields apart by spaces, without the class name
        return " ".join(f"{name}={value!r}" for name, value in self.model_dump().items())

    def __repr__(self) -> str:
        shown = ", ".join(f"{name}={value!r}" for name, value in self.model_dump().items())
        return f"{type(self).__name__}({shown})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), self.model_dump()))


_Built = typing.TypeVar("_Built", bound=Options)


def _rebuild(cls: type[_Built], values: Mapping[str, Any]) -> _Built:
    instance = cls.__new__(cls)
    for name, value in values.items():
        object.__setattr__(instance, name, value)
    return instance
