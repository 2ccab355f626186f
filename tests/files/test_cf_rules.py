"""Our own check of the CF-1.10 rules stabmap's files follow (no checker needed).

The rules, as documented in docs/files.md:

1. Root attributes ``Conventions = "CF-1.10"`` and non-empty ``title``,
   ``history``, ``source``, ``references`` (the paper, by title).
2. Every variable has ``long_name`` and, unless it holds labels (strings),
   ``units`` in UDUNITS syntax from the vocabulary below (``degree``, never
   ``deg``; ``1`` for nondimensional values).
3. Categorical variables carry ``flag_values`` (of the variable's type) and
   ``flag_meanings`` (as many words, of letters, digits and ``_-.+@``),
   never a code table in ``long_name``.
4. Integer coordinates are int32; an index coordinate (an integer dimension
   that is not a sweep axis) counts from 0.
5. Labels are string coordinates, not ``;``-joined root attributes; a
   dimension is never named like a data variable of another model
   (``frequency`` is spinning-rocket's data variable).
6. A variable restated in SI units (``N``, ``Hz`` with a ``structure``) says
   so in its ``long_name`` too: no nondimensional ratio (``Omega/omega_1``,
   ``T0 l^2/EI``) is left in it.
7. The one root attribute holding a code table is ``status_codes``: a JSON
   copy of ``status``'s ``flag_values``/``flag_meanings`` (the same codes,
   each meaning's ``flag_meaning`` word the flag's), named in docs/files.md.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from stabmap.store import flag_meaning
from tests.files.conftest import CASE_NAMES

# UDUNITS names used by stabmap (a unit string is these, with integer powers).
UNIT_WORDS = {"1", "s", "rad", "degree", "m", "kg", "N", "Hz", "Pa"}
UNIT_TOKEN = re.compile(r"^(?P<word>[A-Za-z]+|1)(?P<power>-?[0-9]+)?$")
FLAG_WORD = re.compile(r"^[A-Za-z0-9_.+@-]+$")
# every categorical variable stabmap writes (codes, not quantities)
CATEGORICAL = {"status", "stable", "mechanism", "onset_mechanism", "end_mechanism",
               "event_kind", "region_type", "instability_type", "instability_mechanism",
               "branch_stable", "bifurcation_kind"}
CODE_TABLE = re.compile(r"\b0\s*[:=]?\s*(none|stable|ok)\b.*\b1\b", re.IGNORECASE)
# the nondimensional quantities of the uniform models, wrong beside SI units
NONDIMENSIONAL = re.compile(r"omega_1|omega_\(i\)/omega|l\^2/EI")
# the root attributes that may hold a code table (each one a copy of flags)
ROOT_CODE_TABLES = {"status_codes": "status"}
DOCS = Path(__file__).parents[2] / "docs"


def _text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _units_ok(units: str) -> bool:
    tokens = units.split()
    return bool(tokens) and all(
        (match := UNIT_TOKEN.match(token)) is not None and match["word"] in UNIT_WORDS
        for token in tokens)


@pytest.mark.parametrize("name", CASE_NAMES)
def test_cf_rules(results: dict[str, Path], name: str) -> None:
    problems: list[str] = []
    with h5py.File(results[name], "r") as handle:
        attrs = {key: handle.attrs[key] for key in handle.attrs}
        if _text(attrs.get("Conventions", "")) != "CF-1.10":
            problems.append("root Conventions is not CF-1.10")
        for key in ("title", "history", "source", "references"):
            if not _text(attrs.get(key, "")).strip():
                problems.append(f"root {key} missing or empty")
        for key, value in attrs.items():
            if key.endswith("_labels") or (isinstance(value, (str, bytes))
                                           and key != "case_yaml" and ";" in _text(value)
                                           and key.endswith("labels")):
                problems.append(f"root attribute {key}: labels belong in a string coordinate")
        axes = [_text(axis) for axis in np.atleast_1d(attrs["axes"])]
        for variable_name, dataset in handle.items():
            variable_attrs = dataset.attrs
            if "long_name" not in variable_attrs:
                problems.append(f"{variable_name}: no long_name")
            is_text = dataset.dtype.kind in "OSU"
            if not is_text:
                units = _text(variable_attrs.get("units", ""))
                if not _units_ok(units):
                    problems.append(f"{variable_name}: units {units!r} not UDUNITS syntax "
                                    f"from {sorted(UNIT_WORDS)}")
                long_name = _text(variable_attrs.get("long_name", ""))
                if units != "1" and NONDIMENSIONAL.search(long_name):
                    problems.append(f"{variable_name}: units {units!r} but the long_name "
                                    f"{long_name!r} names a nondimensional quantity")
            if variable_name in CATEGORICAL:
                if "flag_values" not in variable_attrs or "flag_meanings" not in variable_attrs:
                    problems.append(f"{variable_name}: categorical without flag_values/"
                                    "flag_meanings")
                elif CODE_TABLE.search(_text(variable_attrs["long_name"])):
                    problems.append(f"{variable_name}: code table in long_name")
            if "flag_meanings" in variable_attrs:
                words = _text(variable_attrs["flag_meanings"]).split(" ")
                values = np.atleast_1d(variable_attrs["flag_values"])
                if len(words) != len(values) or not all(FLAG_WORD.match(w) for w in words):
                    problems.append(f"{variable_name}: flag_meanings not CF words, one per "
                                    "flag value")
                if values.dtype != dataset.dtype:
                    problems.append(f"{variable_name}: flag_values {values.dtype} vs "
                                    f"{dataset.dtype}")
            if dataset.is_scale and dataset.dtype.kind in "iu":
                if dataset.dtype != np.int32:
                    problems.append(f"{variable_name}: integer coordinate {dataset.dtype}, "
                                    "expected int32")
                if variable_name not in axes and not np.array_equal(
                        dataset[()], np.arange(dataset.shape[0])):
                    problems.append(f"{variable_name}: index coordinate does not count "
                                    "from 0")
            if variable_name == "frequency" and dataset.is_scale:
                problems.append("frequency is a dimension (spinning-rocket's data variable)")
    assert not problems, "\n".join(problems)


def _code_table(value: object) -> dict[str, str] | None:
    """``value`` as a code table (a JSON object from integer codes to meanings), or None."""
    try:
        table = json.loads(_text(value))
    except ValueError:
        return None
    if not isinstance(table, dict) or not table:
        return None
    if not all(re.fullmatch(r"-?[0-9]+", str(key)) for key in table):
        return None
    return {str(key): str(meaning) for key, meaning in table.items()}


@pytest.mark.parametrize("name", CASE_NAMES)
def test_root_code_tables_duplicate_the_flags(results: dict[str, Path], name: str) -> None:
    with h5py.File(results[name], "r") as handle:
        tables = {key: table for key in handle.attrs
                  if (table := _code_table(handle.attrs[key])) is not None}
        assert set(tables) == set(ROOT_CODE_TABLES), "root attributes holding a code table"
        for key, variable_name in ROOT_CODE_TABLES.items():
            flags = handle[variable_name].attrs
            codes = [int(code) for code in tables[key]]
            assert codes == np.atleast_1d(flags["flag_values"]).tolist(), key
            assert [flag_meaning(text) for text in tables[key].values()] == _text(
                flags["flag_meanings"]).split(" "), key


def test_files_doc_names_the_root_code_tables() -> None:
    # docs/files.md's rules must say what the file does (rule 7 once said no
    # root attribute held a code table while every file had status_codes)
    text = (DOCS / "files.md").read_text()
    rule = re.search(r"^7\. .*?(?=\n\S|\n\n|\Z)", text, re.MULTILINE | re.DOTALL)
    assert rule is not None and "root attribute" in rule[0], "docs/files.md rule 7"
    for key, variable_name in ROOT_CODE_TABLES.items():
        assert f"`{key}`" in rule[0] and f"`{variable_name}`" in rule[0], rule[0]


@pytest.mark.parametrize("name", [name for name in CASE_NAMES
                                  if name.startswith("beam_thrust_pulsating")])
def test_pulsating_chart_frequencies_say_their_units(results: dict[str, Path],
                                                    name: str) -> None:
    # the chart's frequency-valued products: Omega/omega_1 without a
    # structure, Hz (f, the forcing_frequency axis) with one
    hertz = name.endswith("_structure")
    with h5py.File(results[name], "r") as handle:
        for variable_name in ("unstable_lo", "unstable_hi", "locus_frequency", "locus_width",
                              "constant_frequency"):
            attrs = handle[variable_name].attrs
            long_name = _text(attrs["long_name"])
            assert _text(attrs["units"]) == ("Hz" if hertz else "1"), variable_name
            assert bool(NONDIMENSIONAL.search(long_name)) is not hertz, (variable_name,
                                                                          long_name)
