"""Reading JSON and TOML text that may be hostile: one-line errors, never a traceback.

Every document tlharl reads (experiment specs, case bases, a results
folder's ``spec.json`` and ``meta.json``, a Q file's metadata, ``-o`` option
values) goes through :func:`loads_json` or :func:`loads_toml`, which turn
every failure of the parser into the caller's :class:`~tlharl.errors.TlharlError`
and then check the parsed document, without recursion, for what would break
the code that walks it:

* nesting deeper than :data:`MAX_DEPTH` (the parsers and any recursive walk
  raise ``RecursionError`` on thousands of levels);
* integers outside the 64-bit range (``float()`` of such an integer raises
  ``OverflowError``; the parsers refuse more than 4300 digits with a bare
  ``ValueError``);
* strings (values and keys) holding a lone surrogate (JSON's ``"\\udcff"``),
  which no UTF-8 file can hold: writing a report of such a title would fail.

Nothing here executes code: :mod:`json` and :mod:`tomllib` only.
"""

from __future__ import annotations

import json
import math
import tomllib
from typing import Any

from tlharl.errors import FileFormatError, TlharlError

#: Deepest nesting of arrays and tables/objects accepted in a document.
MAX_DEPTH = 32
#: Integers in a document must lie in [-2**63, 2**63 - 1] (NumPy's int64).
INT_MIN, INT_MAX = -(2**63), 2**63 - 1


def check_document(data: Any, source: str, error: type[TlharlError] = FileFormatError) -> Any:
    """``data`` itself if no value nests deeper than :data:`MAX_DEPTH` and every integer
    fits in 64 bits; else ``error`` with a one-line message naming ``source``.

    The walk is iterative, so it is safe on any depth a parser produced.
    """
    stack: list[tuple[Any, int]] = [(data, 0)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict | list | tuple):
            if depth >= MAX_DEPTH:
                raise error(f"{source}: nested more than {MAX_DEPTH} levels deep")
            items = value.values() if isinstance(value, dict) else value
            stack.extend((item, depth + 1) for item in items)
            if isinstance(value, dict):
                stack.extend((key, depth + 1) for key in value)
        elif isinstance(value, int) and not isinstance(value, bool):
            if not INT_MIN <= value <= INT_MAX:
                raise error(
                    f"{source}: out-of-range integer of {value.bit_length()} bits "
                    "(integers must fit in 64 bits)"
                )
        elif isinstance(value, str) and not _utf8_safe(value):
            raise error(
                f"{source}: a string holds a lone surrogate (\\ud800-\\udfff), which "
                "is not text; strings must be valid Unicode"
            )
    return data


#: Characters a shown string never carries: control characters (terminal escapes, NUL,
#: carriage returns; tab and line feed are kept) and the bidirectional overrides and
#: isolates that make text display in another order than it reads.
_UNPRINTABLE = {
    **{c: "\ufffd" for c in range(0x20) if c not in (0x09, 0x0A)},
    **{c: "\ufffd" for c in range(0x7F, 0xA0)},
    **{c: "\ufffd" for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A))},
}


def printable(text: str) -> str:
    """``text`` with every control character (but tab and line feed) and every
    bidirectional override replaced by U+FFFD: what a report, a page or a figure shows of
    a string from a spec (``"\\x1b[31m"`` can recolour no terminal, NUL ends no file)."""
    return text.translate(_UNPRINTABLE)


def _utf8_safe(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-finite number {name} is not accepted")


def _finite(text: str) -> float:
    value = float(text)
    if value in (math.inf, -math.inf):
        raise ValueError(
            f"number {text[:20]} overflows to infinity (NaN or infinite values are not accepted)"
        )
    return value


def loads_json(
    text: str | bytes,
    source: str,
    error: type[TlharlError] = FileFormatError,
    *,
    allow_nan: bool = False,
) -> Any:
    """Parse JSON text and :func:`check_document` it.

    ``allow_nan`` accepts ``NaN``, ``Infinity`` and ``-Infinity`` (refused by default).

    Raises:
        error: invalid JSON, nesting too deep, an integer too long or out of range,
            or (unless ``allow_nan``) a non-finite constant.
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise error(f"{source}: not UTF-8 text") from None
    kwargs = {} if allow_nan else {"parse_constant": _reject_constant, "parse_float": _finite}
    try:
        data = json.loads(text, **kwargs)
    except json.JSONDecodeError as exc:
        raise error(
            f"{source}: invalid or truncated JSON ({exc.msg} at line {exc.lineno}, "
            f"column {exc.colno})"
        ) from None
    except RecursionError:
        raise error(f"{source}: nested more than {MAX_DEPTH} levels deep") from None
    except ValueError as exc:  # a constant refused above, or more than 4300 digits
        raise error(f"{source}: {_number_problem(exc)}") from None
    return check_document(data, source, error)


def loads_toml(text: str, source: str, error: type[TlharlError] = FileFormatError) -> dict:
    """Parse TOML text and :func:`check_document` it.

    Raises:
        error: invalid TOML, nesting too deep, or an integer too long or out of range.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: nested more than {MAX_DEPTH} levels deep") from None
    except ValueError as exc:  # int() of more than 4300 digits
        raise error(f"{source}: {_number_problem(exc)}") from None
    return check_document(data, source, error)


def _number_problem(exc: ValueError) -> str:
    text = str(exc)
    if "digits" in text:
        return "a number has too many digits (integers must fit in 64 bits)"
    return text.splitlines()[0] if text else "invalid number"
