"""The lazy unit plan and the bounded submission window (issue 24: units are generated lazily)."""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Sequence

import numpy as np
import pytest

from tlharl.experiments.backends import PoolMap
from tlharl.experiments.runner import unit_tasks, used_sources
from tlharl.experiments.spec import loads_spec
from tlharl.experiments.units import UnitTask
from tlharl.rng import session_seed

SPEC = """
name = "plan"
sessions = {sessions}
episodes = 3
seed = 5

[env]
id = "tlharl/GridWorld-v0"
options = {{ width = 4, height = 4, slip = 0.1 }}

[[algorithms]]
name = "Q"
algo = "q"
params = {{ alpha = 0.3 }}

[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
sources = 3

[[algorithms]]
name = "PRQL"
algo = "prql"
provider = "model-value-iteration"
sources = 2
"""


def _inputs(spec) -> dict[tuple[int, int], dict[str, np.ndarray]]:
    """A distinct table per (algorithm, source) of the algorithms with a provider."""
    inputs = {}
    for a, algorithm in enumerate(spec.algorithms):
        if algorithm.provider is None:
            continue
        for s in used_sources(spec, algorithm):
            inputs[(a, s)] = {
                "suggested": np.full(16, 10 * a + s, dtype=np.int64),
                "weights": np.linspace(0.0, 1.0 + s, 16),
            }
    return inputs


def _eager(spec, inputs) -> list[UnitTask]:
    """The runner's plan as it was built before (every task at once), written out again."""
    tasks = []
    for session in range(spec.sessions):
        for a, algorithm in enumerate(spec.algorithms):
            if algorithm.library:
                rows = [inputs[(a, s)]["suggested"] for s in used_sources(spec, algorithm)]
                given = {"suggested": np.stack(rows)}
            else:
                given = inputs.get((a, max(0, algorithm.source_of(session))), {})
            tasks.append(
                UnitTask(
                    algorithm_index=a,
                    session=session,
                    seed=session_seed(spec.seed, session),
                    episodes=spec.episodes,
                    env_id=spec.env.id,
                    env_options=dict(spec.env.options),
                    algo=algorithm.algo,
                    params=dict(algorithm.params),
                    folder=None,
                    **given,
                )
            )
    return tasks


def _same(one: UnitTask, other: UnitTask) -> bool:
    for f in dataclasses.fields(UnitTask):
        x, y = getattr(one, f.name), getattr(other, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (
                isinstance(x, np.ndarray)
                and isinstance(y, np.ndarray)
                and x.dtype == y.dtype
                and np.array_equal(x, y)
            ):
                return False
        elif type(x) is not type(y) or x != y:
            return False
    return True


def test_the_plan_holds_the_eager_lists_tasks_in_the_same_order():
    spec = loads_spec(SPEC.format(sessions=7), source="plan-test")
    inputs = _inputs(spec)
    plan, expected = unit_tasks(spec, inputs), _eager(spec, inputs)
    assert not isinstance(plan, list) and isinstance(plan, Sequence)
    assert len(plan) == len(expected) == 21
    assert all(_same(p, e) for p, e in zip(plan, expected, strict=True))  # iteration
    assert all(_same(plan[i], expected[i]) for i in (0, 1, 2, 5, 20, -1, -21))  # indexing
    assert [(t.algorithm_index, t.session) for t in plan[3:9:2]] == [(0, 1), (2, 1), (1, 2)]
    assert plan[4].suggested[0] == 11 and plan[7].suggested[0] == 12  # HAQL: session mod 3
    assert plan[5].suggested.shape == (2, 16)  # PRQL: the library of both sources
    for bad in (21, -22):
        with pytest.raises(IndexError):
            plan[bad]


def test_the_pool_serves_a_list_shorter_than_its_window():
    pool = PoolMap(operator.neg, [4, 5], 2)
    try:
        assert sorted(pool) == [(0, -4), (1, -5)]
    finally:
        pool.close()
