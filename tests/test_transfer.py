"""Inter-task mappings and the case-based heuristic (tlharl.transfer)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tlharl.cbr import CaseBase, Similarity, build_from_kernel
from tlharl.envs.gridworld import make_kernel
from tlharl.errors import CaseBaseError, ConfigError, MappingError
from tlharl.learn import LearnerConfig, run_session
from tlharl.transfer import (
    ActionMapping,
    CaseBasedHeuristic,
    FeatureLink,
    StateMapping,
    suggestion_table,
    unit_scale,
)


# -- unit conversions -------------------------------------------------------------------------
def test_unit_scale():
    assert unit_scale("deg", "rad") == pytest.approx(math.pi / 180)
    assert unit_scale("rad", "degrees") == pytest.approx(180 / math.pi)
    assert unit_scale("cm", "m") == pytest.approx(0.01)
    assert unit_scale("m", "cm") == 100.0
    assert unit_scale("mm", "mm") == 1.0
    with pytest.raises(MappingError, match="no conversion"):
        unit_scale("kg", "m")


# -- StateMapping -----------------------------------------------------------------------------
def humanoid_like_mapping() -> StateMapping:
    """Acrobot-style source (rad) from a target in degrees and cm, one fixed feature."""
    return StateMapping(
        ["theta1", "dtheta1", "dist"],
        ["hip [deg]", "ankle [deg]", "d [cm]"],
        [
            FeatureLink("dist", "d [cm]", scale=unit_scale("cm", "m")),
            FeatureLink("theta1", "hip [deg]", scale=unit_scale("deg", "rad"), offset=0.5),
            FeatureLink("dtheta1", value=0.0),
        ],
    )


def test_state_mapping_apply_hand_computed():
    m = humanoid_like_mapping()
    out = m.apply(np.array([[90.0, 10.0, 250.0], [-180.0, 0.0, 0.0]]))
    np.testing.assert_allclose(out, [[math.pi / 2 + 0.5, 0.0, 2.5], [-math.pi + 0.5, 0.0, 0.0]])
    assert m.source_dim == 3 and m.target_dim == 3
    assert m.apply([90.0, 10.0, 250.0]).shape == (1, 3)


def test_state_mapping_round_trip_through_json():
    m = humanoid_like_mapping()
    text = json.dumps(m.to_dict())
    back = StateMapping.from_dict(json.loads(text))
    assert back == m
    x = np.random.default_rng(0).normal(size=(7, 3))
    np.testing.assert_array_equal(back.apply(x), m.apply(x))


@settings(max_examples=30, deadline=None)
@given(
    scale=st.floats(-100, 100).filter(lambda v: abs(v) > 1e-3),
    offset=st.floats(-100, 100),
    x=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=10),
)
def test_state_mapping_is_affine_and_invertible(scale, offset, x):
    m = StateMapping(["s"], ["t"], [FeatureLink("s", "t", scale=scale, offset=offset)])
    back = StateMapping.from_dict(json.loads(json.dumps(m.to_dict())))
    y = back.apply(np.array(x)[:, None])[:, 0]
    np.testing.assert_allclose(y, scale * np.array(x) + offset)
    inv = StateMapping(
        ["t"], ["s"], [FeatureLink("t", "s", scale=1 / scale, offset=-offset / scale)]
    )
    np.testing.assert_allclose(inv.apply(y[:, None])[:, 0], x, atol=1e-6 * (1 + abs(offset)))


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: StateMapping(["a", "b"], ["t"], [FeatureLink("a", "t")]), "without a link"),
        (lambda: StateMapping(["a"], ["t"], [FeatureLink("a", "t")] * 2), "linked twice"),
        (lambda: StateMapping(["a"], ["t"], [FeatureLink("a", "u")]), "unknown target"),
        (lambda: StateMapping(["a"], ["t"], [FeatureLink("b", "t")]), "unknown source"),
        (lambda: StateMapping(["a", "a"], ["t"], []), "duplicate"),
        (lambda: StateMapping([], ["t"], []), "at least one"),
        (lambda: FeatureLink("a"), "target feature or a fixed value"),
        (lambda: FeatureLink("a", "t", value=1.0), "exclude"),
        (lambda: FeatureLink("a", "t", scale=0.0), "non-zero"),
        (lambda: FeatureLink("a", "t", scale=float("nan")), "finite"),
        (lambda: FeatureLink("a", value=float("inf")), "finite"),
        (lambda: StateMapping.from_dict({"links": []}), "keys"),
        (
            lambda: StateMapping.from_dict(
                {"source_features": ["a"], "target_features": ["t"], "links": [{"sauce": "a"}]}
            ),
            "unknown feature-link keys",
        ),
    ],
)
def test_state_mapping_rejects(make, match):
    with pytest.raises(MappingError, match=match):
        make()


def test_state_mapping_rejects_wrong_target_rows():
    m = humanoid_like_mapping()
    with pytest.raises(MappingError, match="expects 3 target features"):
        m.apply(np.zeros((2, 2)))
    with pytest.raises(MappingError, match="finite"):
        m.apply(np.array([[np.nan, 0.0, 0.0]]))


# -- ActionMapping ----------------------------------------------------------------------------
def test_action_mapping_apply_and_round_trip():
    m = ActionMapping(3, 7, [4, -1, 0])
    np.testing.assert_array_equal(m.apply([0, 1, 2, -1, 2]), [4, -1, 0, -1, 0])
    back = ActionMapping.from_dict(json.loads(json.dumps(m.to_dict())))
    assert back == m
    named = ActionMapping.from_names(
        ["+1", "0", "-1"], ["none", "hip+", "hip-"], {"+1": "hip+", "-1": "hip-"}
    )
    np.testing.assert_array_equal(named.table, [1, -1, 2])
    np.testing.assert_array_equal(ActionMapping.identity(4).apply([3, 0]), [3, 0])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: ActionMapping(3, 2, [0, 1, 2]), r"in \[0, 1\]"),
        (lambda: ActionMapping(3, 2, [0, 1]), "3 integers"),
        (lambda: ActionMapping(2, 2, [0.5, 1]), "integers"),
        (lambda: ActionMapping(2, 2, [0, -2]), "-1"),
        (lambda: ActionMapping(0, 2, []), "n_source"),
        (lambda: ActionMapping.from_names(["a"], ["x"], {"b": "x"}), "unknown source"),
        (lambda: ActionMapping.from_names(["a"], ["x"], {"a": "y"}), "unknown target"),
        (lambda: ActionMapping.from_dict({"n_source": 1, "n_target": 1, "table": [True]}), "list"),
        (lambda: ActionMapping(2, 2, [0, 1]).apply([2]), "source actions"),
    ],
)
def test_action_mapping_rejects(make, match):
    with pytest.raises(MappingError, match=match):
        make()


# -- the case-based heuristic -----------------------------------------------------------------
def reference_table(kernel, cb, state_map, action_map, threshold):
    """Independent per-state loop: map, nearest by full scan (lowest index on ties), cut."""
    out = np.full(kernel.n_states, -1, dtype=np.int64)
    feats = kernel.features(np.arange(kernel.n_states))
    for s in range(kernel.n_states):
        x = state_map.apply(feats[s])[0]
        d = [math.dist(x, c) for c in cb.problems]
        best = min(range(len(d)), key=lambda i: (round(d[i], 12), i))
        if 1.0 / (1.0 + d[best]) >= threshold:
            out[s] = action_map.table[cb.actions[best]]
    return out


@pytest.mark.parametrize("threshold", [0.0, 0.9, 0.95, 1.0])
def test_suggestion_table_matches_reference(threshold):
    src = make_kernel(5, 5)
    tgt = make_kernel(10, 10)
    q = np.random.default_rng(2).normal(size=(25, 4))
    cb = build_from_kernel(q, src, 8, seed=4)
    sm = StateMapping.identity(cb.feature_names)
    am = ActionMapping(4, 4, [1, 2, 3, 0])
    table = suggestion_table(tgt, cb, sm, am, Similarity(threshold))
    assert table.dtype == np.int64 and table.shape == (100,)
    np.testing.assert_array_equal(table, reference_table(tgt, cb, sm, am, threshold))
    if threshold == 0.0:
        assert np.all(table >= 0)
    if threshold == 1.0:  # exact matches only: target cells on the source's lattice
        exact = {(0, 0), (9, 0), (0, 9), (9, 9)}  # i/9 == j/4 only at the ends
        cells = {(s % 10, s // 10) for s in np.flatnonzero(table >= 0)}
        srcs = {(s % 5 * 9 // 4, s // 5 * 9 // 4) for s in cb.source_states}
        assert cells == exact & srcs


def test_mirrored_mapping_mirrors_the_suggestions():
    """Goal in the top-left instead of the top-right: x -> 1 - x and right <-> left."""
    src = make_kernel(5, 5)
    q = np.random.default_rng(7).normal(size=(25, 4))
    cb = build_from_kernel(q, src, 10, seed=1)
    plain = suggestion_table(make_kernel(9, 9), cb)
    mirror_states = StateMapping(
        ["x", "y"],
        ["x", "y"],
        [FeatureLink("x", "x", scale=-1.0, offset=1.0), FeatureLink("y", "y")],
    )
    mirror_actions = ActionMapping(4, 4, [0, 3, 2, 1])  # up, right->left, down, left->right
    mirrored = suggestion_table(make_kernel(9, 9, goal=(0, 8)), cb, mirror_states, mirror_actions)
    grid = plain.reshape(9, 9)  # [y, x]
    expect = np.vectorize(lambda a: [0, 3, 2, 1][a])(grid[:, ::-1])
    np.testing.assert_array_equal(mirrored.reshape(9, 9), expect)


def test_heuristic_rejects_mismatches():
    src = make_kernel(5, 5)
    cb = build_from_kernel(np.random.default_rng(0).normal(size=(25, 4)), src, 5)
    three = StateMapping(
        ["x", "y", "z"],
        ["x", "y"],
        [FeatureLink("x", "x"), FeatureLink("y", "y"), FeatureLink("z", value=0.0)],
    )
    with pytest.raises(MappingError, match="3 source features"):
        CaseBasedHeuristic(cb, three)
    renamed = StateMapping(["u", "v"], ["x", "y"], [FeatureLink("u", "x"), FeatureLink("v", "y")])
    with pytest.raises(MappingError, match="differ"):
        CaseBasedHeuristic(cb, renamed)
    with pytest.raises(MappingError, match="3 source actions, the case base has 4"):
        CaseBasedHeuristic(cb, action_mapping=ActionMapping(3, 3, [0, 1, 2]))
    # target side: action space and feature count
    h = CaseBasedHeuristic(cb, action_mapping=ActionMapping(4, 5, [0, 1, 2, 4]))
    with pytest.raises(MappingError, match="5 target actions"):
        h.table(make_kernel(6, 6))
    wide = StateMapping(["x", "y"], ["x", "y", "z"], [FeatureLink("x", "x"), FeatureLink("y", "z")])
    with pytest.raises(MappingError, match="3 target features"):
        CaseBasedHeuristic(cb, wide).table(make_kernel(6, 6))
    with pytest.raises(CaseBaseError):
        CaseBasedHeuristic("not a case base")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="threshold"):
        CaseBasedHeuristic(cb, similarity=Similarity(1.01))


def test_source_action_without_counterpart_suggests_nothing():
    cb = CaseBase([[0.0, 0.0], [1.0, 1.0]], [0, 1], 2, feature_names=["x", "y"])
    table = suggestion_table(make_kernel(3, 3), cb, action_mapping=ActionMapping(2, 4, [2, -1]))
    # cell (0,0) -> case 0 -> action 2; cell (2,2) -> case 1 -> none
    assert table[0] == 2 and table[8] == -1


def test_no_similar_case_falls_back_to_epsilon_greedy():
    """Algorithm 4: where no case passes the threshold, TLHAQL *is* Q-learning.

    With threshold 1 (exact matches only) and no case on the target's lattice, the
    table is all -1 and an HAQL session must reproduce Q-learning's session exactly
    (same seed: same random draws, same Q table, same metrics).
    """
    cb = CaseBase([[0.3, 0.3], [0.7, 0.1]], [1, 0], 4, feature_names=["x", "y"])
    tgt = make_kernel(6, 6)
    table = suggestion_table(tgt, cb, similarity=Similarity(1.0))
    assert np.all(table == -1)
    kw = {"alpha": 0.5, "gamma": 0.9, "epsilon": 0.2}
    q_run = run_session(tgt, LearnerConfig(algo="q", **kw), seed=11, episodes=20)
    tl_run = run_session(
        tgt, LearnerConfig(algo="haql", **kw), seed=11, episodes=20, suggested=table
    )
    np.testing.assert_array_equal(tl_run.q, q_run.q)
    np.testing.assert_array_equal(tl_run.metrics["steps"], q_run.metrics["steps"])
    # and a table that suggests somewhere does change the run
    some = suggestion_table(tgt, cb, similarity=Similarity(0.0))
    other = run_session(tgt, LearnerConfig(algo="haql", **kw), seed=11, episodes=20, suggested=some)
    assert not np.array_equal(other.metrics["steps"], q_run.metrics["steps"])
