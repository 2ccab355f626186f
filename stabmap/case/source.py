"""Case text: read it, parse its YAML safely, and say where each value was written.

The YAML is refused with a one-line :class:`~stabmap.errors.CaseError` for
aliases, custom tags, duplicate keys, node and depth bombs; numbers follow
YAML 1.2.  :class:`_Source` maps each YAML path to its line for the messages
of the whole package.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from stabmap.errors import CaseError

MAX_CASE_BYTES = 1_000_000
MAX_YAML_NODES = 200_000  # far beyond any real case; stops node bombs cold
MAX_YAML_DEPTH = 64  # a case nests 4 levels; deeper input would exhaust the stack
# Python's default limit on converting decimal digits to an int (CVE-2020-10735):
# fixed here, so that a case reads the same whatever the interpreter's setting
MAX_INTEGER_DIGITS = 4300


# --------------------------------------------------------------------------
# YAML: safe, line-aware, strict
# --------------------------------------------------------------------------


class _CaseLoader(yaml.SafeLoader):
    """SafeLoader whose numbers follow YAML 1.2: ``1e-6`` is a float, ``017``
    is seventeen (not octal 15) and ``1:30`` is a string (not sexagesimal 90)."""


_NUMBER_TAGS = ("tag:yaml.org,2002:float", "tag:yaml.org,2002:int")
_CaseLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag not in _NUMBER_TAGS]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:int",
    re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"),
)


class _LongInteger(yaml.constructor.ConstructorError):
    """A decimal integer beyond Python's limit on converting digits (4300):
    refused by :func:`_construct`, which knows the YAML path."""

    def __init__(self, digits: int, mark: yaml.Mark) -> None:
        super().__init__(None, None, f"an integer of {digits} digits", mark)
        self.digits = digits


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    """YAML 1.2 core integers: decimal (leading zeros allowed), 0o octal, 0x hex."""
    text = str(loader.construct_scalar(node))
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    digits = len(text.lstrip("+-"))
    if digits > MAX_INTEGER_DIGITS and text.lstrip("+-").isdigit():
        raise _LongInteger(digits, node.start_mark)
    try:
        return int(text, 10)
    except ValueError:  # an explicit !!int on a non-integer: not a plain value
        raise yaml.constructor.ConstructorError(
            None, None, f"expected an integer; got {text!r}", node.start_mark) from None


_CaseLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    """PyYAML's float, refused in one line where an explicit ``!!float`` tags
    other text (``!!float 0x10``): PyYAML raised ValueError or IndexError."""
    try:
        return float(loader.construct_yaml_float(node))  # type: ignore[attr-defined]
    except (ValueError, IndexError):
        raise yaml.constructor.ConstructorError(
            None, None, f"expected a number; got {loader.construct_scalar(node)!r}",
            node.start_mark) from None


def _construct_bool(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> bool:
    """PyYAML's bool, refused in one line where an explicit ``!!bool`` tags
    other text (``!!bool maybe``): PyYAML raised KeyError."""
    try:
        return bool(loader.construct_yaml_bool(node))  # type: ignore[attr-defined]
    except KeyError:
        raise yaml.constructor.ConstructorError(
            None, None, f"expected true or false; got {loader.construct_scalar(node)!r}",
            node.start_mark) from None


_CaseLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)
_CaseLoader.add_constructor("tag:yaml.org,2002:bool", _construct_bool)
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)

if getattr(yaml, "__with_libyaml__", False):
    from yaml.cyaml import CParser

    class _FastCaseLoader(CParser, _CaseLoader):  # type: ignore[misc]
        """The same loader on libyaml's parser: a bomb of many plain nodes is
        scanned in a fraction of a second instead of tens of seconds."""

        def __init__(self, stream: str) -> None:
            CParser.__init__(self, stream)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)

    _LOADER: type = _FastCaseLoader
else:  # pragma: no cover - PyYAML built without libyaml
    _LOADER = _CaseLoader

_STANDARD_TAGS = {
    "tag:yaml.org,2002:" + name
    for name in ("str", "int", "float", "bool", "null", "map", "seq")
}


@dataclass
class _Source:
    """The case text and where each YAML path was written."""

    path: str
    lines: dict[tuple[Any, ...], int] = field(default_factory=dict)

    def where(self, location: Sequence[Any]) -> str:
        key = tuple(location)
        while key and key not in self.lines:
            key = key[:-1]
        line = self.lines.get(key)
        return f"{self.path}:{line}" if line else self.path


def _shown(value: Any, limit: int = 40) -> str:
    """A value for a message: a 300-digit integer is not printed in full."""
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's 4300-digit limit (written 0x...)
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    if len(text) <= limit:
        return text
    if isinstance(value, int) and not isinstance(value, bool):
        return f"an integer of {len(text.lstrip('-'))} digits"
    return text[:limit - 3] + "..."


def _fail(source: _Source, location: Sequence[Any], message: str) -> CaseError:
    dotted = _dotted(location)
    prefix = f"{source.where(location)}: "
    return CaseError(prefix + (f"{dotted}: {message}" if dotted else message))


def _field_error(source: _Source, message: str) -> CaseError:
    """A model's ``"dotted.path: message"`` refusal, with the line of that path."""
    path, separator, rest = message.partition(": ")
    if separator and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", path):
        return _fail(source, tuple(path.split(".")), rest)
    return CaseError(f"{source.path}: {message}")


def _dotted(location: Sequence[Any]) -> str:
    text = ""
    for part in location:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _construct(node: yaml.Node, loader: _CaseLoader, source: _Source,
               location: tuple[Any, ...], counter: list[int]) -> Any:
    counter[0] += 1
    if counter[0] > MAX_YAML_NODES:
        raise _fail(source, location, f"more than {MAX_YAML_NODES} YAML nodes; "
                    "expected a small case file")
    source.lines.setdefault(location, node.start_mark.line + 1)
    if node.tag not in _STANDARD_TAGS:
        raise _fail(source, location, f"YAML tag {node.tag!r} is not allowed; "
                    "expected plain YAML values")
    if isinstance(node, yaml.MappingNode):
        result: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == \
                    "tag:yaml.org,2002:merge":
                raise _fail(source, location, "expected plain string keys (no merge keys)")
            key = str(loader.construct_scalar(key_node))
            if key in result:
                source.lines[location + (key,)] = key_node.start_mark.line + 1
                raise _fail(source, location + (key,), "duplicate key; "
                            "expected each key once")
            source.lines[location + (key,)] = key_node.start_mark.line + 1
            result[key] = _construct(value_node, loader, source, location + (key,), counter)
        return result
    if isinstance(node, yaml.SequenceNode):
        return [_construct(item, loader, source, location + (index,), counter)
                for index, item in enumerate(node.value)]
    try:
        return loader.construct_object(node, deep=True)
    except _LongInteger as error:
        raise _fail(source, location, f"expected an integer of at most "
                    f"{MAX_INTEGER_DIGITS} digits; got one of {error.digits} "
                    "digits") from None


def _refuse_aliases(text: str, source: _Source) -> None:
    """Scan the event stream (nothing is built) and refuse the first alias,
    naming the YAML path where it was written."""
    # each open collection: [is_mapping, current key or index, expecting a key]
    stack: list[list[Any]] = []
    nodes = 0
    for event in yaml.parse(text, Loader=_LOADER):
        node_event = isinstance(event, (yaml.ScalarEvent, yaml.AliasEvent,
                                        yaml.MappingStartEvent, yaml.SequenceStartEvent))
        nodes += node_event
        if nodes > MAX_YAML_NODES:  # refused before anything is built
            raise CaseError(f"{source.path}:{event.start_mark.line + 1}: more than "
                            f"{MAX_YAML_NODES} YAML nodes; expected a small case file")
        if not node_event:
            if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                stack.pop()
                _advance(stack)
            continue
        top = stack[-1] if stack else None
        is_key = top is not None and top[0] and top[2]
        if isinstance(event, yaml.AliasEvent):
            location = [entry[1] for entry in stack if entry[1] is not None]
            if is_key:
                location = location[:-1] if top and top[1] is not None else location
            line = event.start_mark.line + 1
            where = _dotted(location)
            raise CaseError(f"{source.path}:{line}: {where + ': ' if where else ''}YAML "
                            f"aliases (*{event.anchor}) are not allowed; expected each "
                            "value written out")
        if is_key and top is not None:
            if not isinstance(event, yaml.ScalarEvent):  # a mapping or list as a key
                where = _dotted([entry[1] for entry in stack if entry[1] is not None])
                raise CaseError(f"{source.path}:{event.start_mark.line + 1}: "
                                f"{where + ': ' if where else ''}expected plain string "
                                "keys")
            top[1] = getattr(event, "value", "?")
            top[2] = False
            continue
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)) and \
                len(stack) >= MAX_YAML_DEPTH:  # refused before anything is built
            raise CaseError(f"{source.path}:{event.start_mark.line + 1}: nested more than "
                            f"{MAX_YAML_DEPTH} levels deep; expected a small case file")
        if isinstance(event, yaml.MappingStartEvent):
            stack.append([True, None, True])
        elif isinstance(event, yaml.SequenceStartEvent):
            stack.append([False, 0, False])
        else:
            _advance(stack)


def _advance(stack: list[list[Any]]) -> None:
    """A value was completed in the innermost collection."""
    if not stack:
        return
    top = stack[-1]
    if top[0]:
        top[2] = True
    else:
        top[1] += 1


def load_yaml(text: str, path: str = "<case>") -> tuple[Any, _Source]:
    """Parse case text safely: no aliases, no custom tags, no duplicate keys.

    Returns the plain Python value and the line map used in messages.
    """
    source = _Source(path)
    try:
        _refuse_aliases(text, source)
        loader = _LOADER(text)
        try:
            node = loader.get_single_node()
            if node is None:
                raise CaseError(f"{path}: the case file is empty; expected a mapping "
                                "with model, analysis, parameters and sweep")
            return _construct(node, loader, source, (), [0]), source
        finally:
            loader.dispose()
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        if "nesting depth" in str(problem):  # libyaml's own limit, met before ours
            raise CaseError(f"{where}: nested more than {MAX_YAML_DEPTH} levels deep; "
                            "expected a small case file") from None
        raise CaseError(f"{where}: not valid YAML ({problem})") from None


def read_case_text(path: str | Path) -> str:
    """Read a case file as UTF-8 text, with a one-line error otherwise."""
    file = Path(path)
    if file.is_dir():
        raise CaseError(f"{path}: is a directory; expected a case file (YAML)")
    if not file.is_file():
        raise CaseError(f"{path}: no such case file")
    size = file.stat().st_size  # before reading: a 3 GB file is not read at all
    if size > MAX_CASE_BYTES:
        raise CaseError(f"{path}: {size} bytes; expected a case file under "
                        f"{MAX_CASE_BYTES} bytes")
    with open(file, "rb") as handle:
        data = handle.read(MAX_CASE_BYTES + 1)  # it may have grown since the stat
    if len(data) > MAX_CASE_BYTES:
        raise CaseError(f"{path}: more than {MAX_CASE_BYTES} bytes; expected a case file "
                        f"under {MAX_CASE_BYTES} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        raise CaseError(f"{path}:{line}: byte {error.start} is not UTF-8; expected UTF-8 "
                        "text") from None
