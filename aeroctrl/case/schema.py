"""A small declarative validator for the TOML tables of case files and controller specifications.

A table is described by a mapping ``key -> Field``. :func:`parse_table` checks every key of a
table against it (unknown keys are errors, with a suggestion for misspellings), converts the
values and fills in defaults, raising :class:`aeroctrl.errors.CaseError` with one line that names
the dotted key, the bad value and what is allowed.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import CaseError

REQUIRED = object()
"""Sentinel default: the key must be given."""


@dataclass(frozen=True)
class Field:
    """Description of one key of a table.

    Parameters
    ----------
    kind
        One of ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"strs"`` (a string or a list
        of strings, returned as a tuple), ``"floats"`` (a number or a list of numbers,
        returned as a tuple of floats), ``"vector3"`` (three numbers), ``"table"`` (a
        sub-table, returned unchanged for the caller to parse) or ``"tables"`` (a list of tables).
    default
        Value used when the key is absent; :data:`REQUIRED` makes the key mandatory.
    doc
        One-line description with units, used in error messages and documentation.
    positive, nonnegative
        Numeric bounds (applied to every element of ``"floats"``).
    low, high
        Inclusive numeric bounds.
    choices
        Allowed values of a ``"str"`` field.
    length
        Allowed lengths of a ``"floats"`` list, e.g. ``(1, 2)``. Without it a ``"floats"``
        field takes one number or a non-empty list, and an empty list only if its default is
        the empty tuple (its "none", e.g. a controller spec's ``limits.input_max_deg``).
    """

    kind: str
    default: Any = REQUIRED
    doc: str = ""
    positive: bool = False
    nonnegative: bool = False
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    length: tuple[int, ...] | None = None


MAX_SHOWN = 120
"""Longest value shown in an error message (characters); longer ones are abridged."""


def _fmt(value: Any) -> str:
    text = repr(value) if isinstance(value, str) else str(value)
    if len(text) > MAX_SHOWN or "\n" in text:
        size = f"{len(value)} characters" if isinstance(value, str) else (
            f"{len(value)} items" if isinstance(value, list | tuple | dict) else
            f"{len(text)} characters")
        text = text.replace("\n", " ")[:MAX_SHOWN - 5] + f"... ({size})"
    return text


MAX_NAME_LENGTH = 200
"""Longest name (case, surface, control surface, spec) accepted (characters)."""


def check_name(value: str, source: str, key: str) -> None:
    """Check a name: at most :data:`MAX_NAME_LENGTH` characters, no control characters
    (NUL, newline...). Names are labels: the file names made from them are slugs
    (:func:`aeroctrl.io.safe_name`).

    Parameters
    ----------
    value
        The name.
    source
        File name (or ``"<dict>"``).
    key
        Its dotted key.
    """
    check(len(value) <= MAX_NAME_LENGTH, source, key, value,
          f"must have at most {MAX_NAME_LENGTH} characters")
    check(all(c.isprintable() for c in value), source, key, value,
          "must not contain control characters (NUL, tab, newline...)")


def _bound_text(f: Field) -> str:
    if f.positive:
        return "a positive"
    if f.nonnegative:
        return "a non-negative"
    return "a"


def is_number(value: Any, integer: bool = False) -> bool:
    """Whether ``value`` is a real number (an integer with ``integer``): any
    :class:`numbers.Real` (:class:`numbers.Integral`), numpy scalars included, but not a bool.

    Parameters
    ----------
    value
        The value.
    integer
        Require an integer.
    """
    kind = numbers.Integral if integer else numbers.Real
    return isinstance(value, kind) and not isinstance(value, bool)


def _number(value: Any, f: Field, key: str, source: str, integer: bool) -> float | int:
    bad_type = not is_number(value, integer)
    noun = "integer" if integer else "number"
    if bad_type:
        article = _bound_text(f)
        if article == "a" and integer:
            article = "an"
        raise CaseError(f"{source}: {key} = {_fmt(value)}: must be {article} {noun}")
    if not math.isfinite(value):
        raise CaseError(f"{source}: {key} = {_fmt(value)}: must be finite")
    if f.positive and value <= 0:
        raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a positive {noun}")
    if f.nonnegative and value < 0:
        raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a non-negative {noun}")
    if (f.low is not None and value < f.low) or (f.high is not None and value > f.high):
        lo = "-inf" if f.low is None else _fmt(f.low)
        hi = "inf" if f.high is None else _fmt(f.high)
        opening = "["
        if f.low is None and (f.positive or f.nonnegative):
            opening, lo = ("(" if f.positive else "["), "0"
        raise CaseError(f"{source}: {key} = {_fmt(value)}: must lie in {opening}{lo}, {hi}]")
    return int(value) if integer else float(value)


def convert(value: Any, f: Field, key: str, source: str) -> Any:
    """Check and convert one value against its field; raise :class:`CaseError` if it is bad.

    Parameters
    ----------
    value
        The parsed TOML value.
    f
        Its field description.
    key
        Dotted key of the value, for error messages.
    source
        File name (or ``"<dict>"``), for error messages.
    """
    if f.kind == "float":
        return _number(value, f, key, source, integer=False)
    if f.kind == "int":
        return _number(value, f, key, source, integer=True)
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise CaseError(f"{source}: {key} = {_fmt(value)}: must be true or false")
        return value
    if f.kind == "str":
        if not isinstance(value, str):
            allowed = f" (one of {', '.join(f.choices)})" if f.choices else ""
            raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a string{allowed}")
        if f.choices is not None and value not in f.choices:
            raise CaseError(
                f"{source}: {key} = {_fmt(value)}: allowed values are {', '.join(f.choices)}"
            )
        return value
    if f.kind == "strs":
        items = list(value) if isinstance(value, list | tuple) else [value]
        if not all(isinstance(v, str) for v in items):
            raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a string or a list of "
                            "strings")
        return tuple(items)
    if f.kind in ("floats", "vector3"):
        items = list(value) if isinstance(value, list | tuple) else [value]
        lengths = (3,) if f.kind == "vector3" else f.length
        if lengths is not None and len(items) not in lengths:
            allowed = " or ".join(str(n) for n in lengths)
            raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a list of {allowed} numbers")
        if not items and f.default != ():
            raise CaseError(f"{source}: {key} = []: must be one number or a non-empty list")
        return tuple(_number(v, f, key, source, integer=False) for v in items)
    if f.kind == "table":
        if not isinstance(value, Mapping):
            raise CaseError(f"{source}: {key} = {_fmt(value)}: must be a table")
        return value
    if f.kind == "tables":
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise CaseError(f"{source}: {key}: must be an array of tables ([[{key}]])")
        return value
    raise ValueError(f"unknown field kind {f.kind!r}")  # programming error, not bad input


def parse_table(
    table: Mapping[str, Any], fields: Mapping[str, Field], where: str, source: str
) -> dict[str, Any]:
    """Validate a table against its fields and return the converted values with defaults.

    Parameters
    ----------
    table
        The parsed TOML table.
    fields
        The allowed keys and their descriptions.
    where
        Dotted prefix of the table in the file (``""`` for the top level, ``"aero"``, ...).
    source
        File name (or ``"<dict>"``) used in error messages.
    """
    if not isinstance(table, Mapping):
        raise CaseError(f"{source}: {where or 'case'}: must be a table")
    prefix = f"{where}." if where else ""
    for key in table:
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise CaseError(
                f"{source}: unknown key {prefix + key!r}{hint} "
                f"(allowed in {where or 'the top level'}: {', '.join(fields)})"
            )
    out: dict[str, Any] = {}
    for key, f in fields.items():
        if key in table:
            out[key] = convert(table[key], f, prefix + key, source)
        elif f.default is REQUIRED:
            raise CaseError(f"{source}: missing key {prefix}{key} ({f.doc})")
        else:
            out[key] = f.default
    return out


def check(condition: bool, source: str, key: str, value: Any, message: str) -> None:
    """Raise a one-line :class:`CaseError` unless ``condition`` holds.

    Parameters
    ----------
    condition
        What must hold.
    source
        File name (or ``"<dict>"``).
    key
        Dotted key at fault.
    value
        Its value.
    message
        What is wrong or allowed, ending the line ``source: key = value: message``.
    """
    if not condition:
        raise CaseError(f"{source}: {key} = {_fmt(value)}: {message}")


def describe(fields: Mapping[str, Field]) -> list[tuple[str, str, str]]:
    """Rows ``(key, default, doc)`` for documentation tables.

    Parameters
    ----------
    fields
        The keys of a table and their descriptions; a required key's default reads
        ``"required"``.
    """
    rows = []
    for key, f in fields.items():
        if f.default is REQUIRED:
            default = "required"
        elif isinstance(f.default, bool):
            default = str(f.default).lower()
        else:
            default = _fmt(f.default)
        rows.append((key, default, f.doc))
    return rows


