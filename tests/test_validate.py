"""The shared numeric checks behind every constructor's one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tlharl.errors import ConfigError, MappingError
from tlharl.validate import integer, real


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
def test_real_accepts_exactly_the_stated_interval(x):
    inside = 0.0 < x <= 1.0
    if inside:
        assert real("alpha", x, low=0.0, high=1.0, low_open=True) == x
    else:
        with pytest.raises(ConfigError, match=r"alpha must be in \(0, 1\], got"):
            real("alpha", x, low=0.0, high=1.0, low_open=True)


@pytest.mark.parametrize(
    ("value", "message"),
    [(True, "must be a number"), ("1", "must be a number"), (math.nan, "must be finite"),
     (math.inf, "must be finite"), (-1.0, "must be > 0 m, got -1")],
)
def test_real_messages(value, message):
    with pytest.raises(ConfigError, match=message):
        real("length", value, low=0.0, low_open=True, unit="m")


def test_integer_bounds_types_and_error_class():
    assert integer("n", np.int64(3)) == 3
    for bad in (0, 2.0, True):
        with pytest.raises(ConfigError, match="n must be an integer >= 1"):
            integer("n", bad)
    with pytest.raises(MappingError, match=r"k must be an integer in \[1, 5\], got 6"):
        integer("k", 6, high=5, error=MappingError)
