"""Transfer's checks: what a transfer hands the learner is refused in one line when wrong."""

from __future__ import annotations

import numpy as np
import pytest

from tlharl.errors import ConfigError
from tlharl.transfer.result import Transfer


def test_shapes_and_ranges_are_checked():
    with pytest.raises(ConfigError, match="1-d"):
        Transfer(np.zeros((2, 2), dtype=np.int64))
    # a scalar is not a one-state table, and a float table is not truncated to actions
    with pytest.raises(ConfigError, match="1-d integer array"):
        Transfer(np.int64(3))
    with pytest.raises(ConfigError, match="got float64 of shape"):
        Transfer(np.array([1.7, 0.0]))
    with pytest.raises(ConfigError, match=r"similarity must be 2 numbers in \[0, 1\]"):
        Transfer(np.zeros(2, dtype=np.int64), similarity=np.array([0.5, 1.5]))
    with pytest.raises(ConfigError, match="similarity"):
        Transfer(np.zeros(2, dtype=np.int64), similarity=np.array([-0.1, 0.5]))
    with pytest.raises(ConfigError, match="similarity"):
        Transfer(np.zeros(2, dtype=np.int64), similarity=np.array([0.5]))
    with pytest.raises(ConfigError, match="similarity must be 2 numbers"):  # one too many
        Transfer(np.zeros(2, dtype=np.int64), similarity=np.array([0.5, 0.5, 0.5]))
    with pytest.raises(ConfigError, match="with 2 rows"):
        Transfer(np.zeros(2, dtype=np.int64), q=np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="finite-or-NaN"):
        Transfer(np.zeros(2, dtype=np.int64), q=np.array([[0.0, np.inf], [0.0, 0.0]]))
    with pytest.raises(ConfigError, match="finite-or-NaN"):
        Transfer(np.zeros(2, dtype=np.int64), q=np.zeros(2))
    # the edges of the ranges are accepted
    p = Transfer(
        np.array([0, -1]), similarity=np.array([0.0, 1.0]), q=np.array([[np.nan, 1.0], [2.0, 3.0]])
    )
    assert p.n_states == 2 and p.suggested.dtype == np.int64


def test_weights_are_the_similarity_where_a_case_is_reused():
    p = Transfer(np.array([2, -1, 0]), similarity=np.array([0.5, 0.9, 1.0]))
    np.testing.assert_array_equal(p.weights(), [0.5, 0.0, 1.0])
    with pytest.raises(ConfigError, match="no similarities"):
        Transfer(np.array([0])).weights()


def test_values_are_needed_and_must_fit_the_target():
    bare = Transfer(np.array([0, 1]))
    for method in (
        bare.potential,
        lambda n: bare.initial_q(0.0, n),
        lambda n: bare.reused_q(0.0, n),
    ):
        with pytest.raises(ConfigError, match="no source action values"):
            method(2)
    p = Transfer(np.array([0, 1]), q=np.zeros((2, 3)))
    with pytest.raises(ConfigError, match="3 actions, the target has 4"):
        p.initial_q(0.0, 4)


def test_values_by_hand():
    p = Transfer(np.array([0, 1]), q=np.array([[np.nan, np.nan], [-1.0, 4.0]]))
    np.testing.assert_array_equal(p.potential(2), [0.0, 4.0])
    np.testing.assert_array_equal(p.initial_q(2.0, 2), [[2.0, 2.0], [-1.0, 4.0]])
    np.testing.assert_array_equal(p.reused_q(2.0, 2), [[2.0, 2.0], [1.0, 6.0]])
    np.testing.assert_array_equal(
        p.target_part(np.array([[2.0, 2.0], [1.0, 6.0]])), np.full((2, 2), 2.0)
    )
