"""Checks of numeric options, shared by every constructor that takes them.

Each returns the value as a plain ``float`` or ``int`` or raises ``error``
(:class:`tlharl.errors.ConfigError` by default) with a one-line message that
names the option and what is accepted, e.g. ``alpha must be in (0, 1], got 2``.
Booleans are refused where a number is expected.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tlharl.errors import ConfigError, TlharlError


def _range_text(low: float, high: float, low_open: bool, high_open: bool) -> str:
    if math.isinf(low) and math.isinf(high):
        return "finite"
    if math.isinf(high):
        return f"{'>' if low_open else '>='} {low:g}"
    if math.isinf(low):
        return f"{'<' if high_open else '<='} {high:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def real(
    name: str,
    value: Any,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    error: type[TlharlError] = ConfigError,
) -> float:
    """A finite number within the given bounds (closed unless ``*_open``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise error(f"{name} must be a number, got {value!r}")
    v = float(value)
    accepted = _range_text(low, high, low_open, high_open) + (f" {unit}" if unit else "")
    if not math.isfinite(v):
        raise error(f"{name} must be finite, got {v}")
    if v < low or v > high or (low_open and v == low) or (high_open and v == high):
        raise error(f"{name} must be {accepted}, got {v:g}")
    return v


def integer(
    name: str,
    value: Any,
    *,
    low: int = 1,
    high: int | None = None,
    error: type[TlharlError] = ConfigError,
) -> int:
    """An integer in ``[low, high]`` (no upper bound when ``high`` is ``None``)."""
    accepted = f">= {low}" if high is None else f"in [{low}, {high}]"
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise error(f"{name} must be an integer {accepted}, got {value!r}")
    v = int(value)
    if v < low or (high is not None and v > high):
        raise error(f"{name} must be an integer {accepted}, got {v}")
    return v


def rows(
    name: str, value: Any, width: int, *, expected: str = "", error: type[TlharlError] = ConfigError
) -> np.ndarray:
    """A float64 ``(m, width)`` array of finite numbers (a single row may be 1-d).

    ``name`` is the plural of what a column holds ("target features");
    ``expected`` describes the columns in the message (e.g. their names).
    """
    x = np.asarray(value)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != width:
        raise error(f"expects {width} {name}{expected} (shape (m, {width})), "
                    f"got shape {np.shape(value)}")
    if x.dtype.kind not in "fiu":
        raise error(f"{name} must be numbers, got dtype {x.dtype}")
    x = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(x)):
        raise error(f"{name} must be finite (no NaN or infinity)")
    return x
