"""The suggestion rollout (tlharl.transfer.rollout) and the oracle's optimal set
(tlharl.transfer.agreement): hand-built grids whose suggestions loop, reach the goal or walk
into a hole, and a user's FrozenLake 4x4 -> 8x8 transfer through ``tlharl casebase``."""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import MAPS

from tlharl.cli.casebase import add_parser
from tlharl.envs.base import KernelSpec
from tlharl.envs.frozenlake import make_kernel
from tlharl.envs.gridworld import make_kernel as grid_kernel
from tlharl.envs.resolve import make_env, state_kinds
from tlharl.transfer import rollout as R
from tlharl.transfer.agreement import agreement, as_optimal_set, optimal_set_of_q

UP, RIGHT, DOWN, LEFT = range(4)  # the grid world's actions


def run_cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="tlharl")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.handler(args)


def test_a_grid_whose_suggestions_loop_between_two_cells():
    kernel = grid_kernel(width=4, height=4)  # start (0, 0), goal (3, 3), deterministic
    table = np.full(16, RIGHT)
    table[1] = LEFT  # (1, 0) sends the agent back to (0, 0)
    runs = R.rollout_kernel(kernel, table, seeds=range(3))
    assert [(r.outcome, r.steps, r.cycle, r.start) for r in runs] == [("loop", 2, (0, 1), 0)] * 3
    assert R.describe(runs) == ["from 0: loops after 2 steps: 0 → 1 → 0 (each of 3 seeds)"]
    assert R.summary(runs) == "following the suggestions from 1 start (3 rollouts): 3 loop"


def test_a_suggestion_into_a_wall_is_a_one_state_loop():
    kernel = grid_kernel(width=3, height=3)
    table = np.full(9, LEFT)  # at (0, 0) "left" bumps into the border
    (run,) = R.rollout_kernel(kernel, table, seeds=[4])
    assert (run.outcome, run.steps, run.cycle) == ("loop", 1, (0,))
    assert R.describe([run]) == [
        "from 0: is stuck after 1 step at 0: its suggestion leaves it there"
    ]


def test_a_grid_whose_suggestions_reach_the_goal():
    kernel = grid_kernel(width=4, height=4)
    x = np.arange(16) % 4
    table = np.where(x < 3, RIGHT, UP)  # along the bottom row, then up the last column
    (run,) = R.rollout_kernel(kernel, table, seeds=[0])
    assert (run.outcome, run.steps, run.end) == ("goal", 6, 15)
    assert R.describe([run]) == ["from 0: reaches the goal in 6 steps"]


def test_random_starts_are_reported_per_start_and_a_gap_is_named():
    kernel = grid_kernel(width=3, height=3, start=None)  # a uniform non-goal start per seed
    table = np.full(9, RIGHT)
    table[[2, 5]] = UP
    table[4] = -1  # the centre has no suggestion
    runs = R.rollout_kernel(kernel, table, seeds=range(20))
    starts = {r.start for r in runs}
    assert len(starts) > 1 and 8 not in starts
    for r in runs:
        row, col = divmod(r.start, 3)
        if r.start == 4 or (row == 1 and col == 0):  # the centre, or the cell left of it
            assert (r.outcome, r.end) == ("no suggestion", 4)
        else:
            assert r.outcome == "goal" and r.steps == (2 - col) + (2 - row)
    lines = R.describe(runs)
    assert len(lines) == len(starts)


def test_a_slippery_lake_never_loops_and_is_reported_over_its_seeds():
    env = make_env("tlharl/FrozenLake-v0")  # slippery 4x4
    table = np.full(16, 0)  # always "left": the agent slides about the first column
    runs = R.rollout(env, table, seeds=range(8), cap=50)
    assert {r.outcome for r in runs} <= {"terminated", "step cap", "goal"}
    assert len(R.describe(runs)) == 1  # one start, its seeds counted together


def test_gymnasium_env_loops_only_where_its_model_is_deterministic():
    table = np.full(16, 2)  # "right" everywhere ...
    table[1] = 0  # ... but "left" in cell 1: back and forth between 0 and 1
    plain = make_env("FrozenLake-v1", is_slippery=False)
    runs = R.rollout(plain, table, seeds=range(2))
    assert [(r.outcome, r.cycle) for r in runs] == [("loop", (0, 1))] * 2
    slippery = make_env("FrozenLake-v1")
    runs = R.rollout(slippery, table, seeds=range(6), cap=30)
    assert "loop" not in {r.outcome for r in runs}


def four_by_four_q_star(gamma: float = 0.95) -> np.ndarray:
    """Q* of the deterministic 4x4 lake by value iteration on Gymnasium's exact model."""
    model = gym.make("FrozenLake-v1", is_slippery=False).unwrapped.P
    q = np.zeros((16, 4))
    for _ in range(100):
        v = q.max(axis=1)
        q = np.array(
            [
                [
                    sum(p * (r + gamma * v[s2] * (not done)) for p, s2, r, done in model[s][a])
                    for a in range(4)
                ]
                for s in range(16)
            ]
        )
    return q


def test_a_users_four_by_four_transfer_walks_into_a_hole_of_the_eight_by_eight(tmp_path, capsys):
    q_file, cb, out = tmp_path / "q4.npz", tmp_path / "cb.json", tmp_path / "s8.npz"
    np.savez(q_file, q=four_by_four_q_star())
    lake = ["--env", "tlharl/FrozenLake-v0", "-o", "is_slippery=false"]
    assert (
        run_cli(["casebase", "build", str(q_file), *lake, "--strategy", "all", "--out", str(cb)])
        == 0
    )
    # on its own lake the case base reaches the goal ...
    assert run_cli(["casebase", "suggest", str(cb), *lake, "--out", str(tmp_path / "s4.npz")]) == 0
    text = capsys.readouterr().out
    start = "from 0 (row 0 [fraction of height], column 0 [fraction of width]; start)"
    assert f"{start}: reaches the goal in 6 steps (each of 5 seeds)" in text
    # ... on the 8x8 it walks into a hole, and says so
    assert (
        run_cli(["casebase", "suggest", str(cb), *lake, "-o", "map_name=8x8", "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    suggested = np.load(out)["suggested"]
    (run,) = R.rollout(
        make_env("tlharl/FrozenLake-v0", map_name="8x8", is_slippery=False), suggested, seeds=[0]
    )
    assert run.outcome == "terminated"
    assert "".join(MAPS["8x8"])[run.end] == "H"  # a hole
    assert "rollout: following the suggestions from 1 start (5 rollouts): 5 terminated" in text
    row, column = divmod(run.end, 8)  # the cell of the hole, as the lake's features give it
    assert (
        f"{start}: terminates without the goal at {run.end} (row {row / 7:.3g} [fraction of "
        f"height], column {column / 7:.3g} [fraction of width]; hole) after {run.steps} steps "
        "(each of 5 seeds)"
    ) in text
    meta = json.loads(str(np.load(out)["meta"]))
    assert meta["rollout"][0].endswith("5 terminated")


def test_optimal_set_agreement_counts_ties():
    table = np.array([1, 1, 2, -1])
    optimal = np.array(
        [
            [True, True, False],  # s0: 0 and 1 tie; the table says 1
            [True, False, False],  # s1: only 0; the table says 1
            [False, False, False],  # s2: no preference
            [False, False, True],
        ]
    )  # s3: 2; no suggestion
    found = agreement(table, optimal)
    assert found.in_set == 0.5  # s0 in, s1 out (s2 uncovered, s3 unsuggested)
    assert found.coverage_in_set == pytest.approx(1 / 3)  # of s0, s1, s3
    assert found.tied == pytest.approx(1 / 3)  # s0
    assert found.first_only == 0.0  # the lowest-index reading calls s0 wrong
    np.testing.assert_array_equal(
        as_optimal_set(np.array([2, -1]), 3), [[False, False, True], [False, False, False]]
    )
    q = np.array([[1.0, 1.0, 0.0], [0.0, 2.0, 2.0 - 1e-12]])
    np.testing.assert_array_equal(optimal_set_of_q(q), [[True, True, False], [False, True, True]])


def test_outcomes_over_seeds_are_counted_together_with_their_step_range():
    runs = [
        R.Rollout(0, 3, "terminated", 7, 19, cap=100),
        R.Rollout(1, 3, "goal", 12, 15, cap=100),
        R.Rollout(2, 3, "terminated", 21, 19, cap=100),
        R.Rollout(3, 3, "step cap", 100, 4, cap=100),
        R.Rollout(4, 5, "no suggestion", 0, 5, cap=100),
    ]
    assert R.describe(runs) == [
        "from 3: terminates without the goal at 19 after 7–21 steps (2 of 4 seeds); "
        "reaches the goal in 12 steps (1 of 4 seeds); hits the step cap (100 steps) "
        "(1 of 4 seeds)",
        "from 5: has no suggestion there",
    ]
    assert R.describe(runs, limit=1) == [R.describe(runs)[0], "… 1 more start"]
    assert R.summary(runs) == (
        "following the suggestions from 2 starts (5 rollouts): "
        "1 goal, 2 terminated, 1 no suggestion, 1 step cap"
    )


def test_rollout_seeds_are_checked_and_zero_skips_the_rollout(tmp_path, capsys):
    from tlharl.errors import ConfigError

    q_file, cb = tmp_path / "q4.npz", tmp_path / "cb.json"
    np.savez(q_file, q=four_by_four_q_star())
    lake = ["--env", "tlharl/FrozenLake-v0", "-o", "is_slippery=false"]
    assert (
        run_cli(["casebase", "build", str(q_file), *lake, "--strategy", "all", "--out", str(cb)])
        == 0
    )
    out = tmp_path / "s.npz"
    with pytest.raises(ConfigError, match=r"--rollout-seeds must be an integer in \[0, 1000\]"):
        run_cli(["casebase", "suggest", str(cb), *lake, "--rollout-seeds", "-1", "--out", str(out)])
    assert not out.exists()
    capsys.readouterr()
    assert (
        run_cli(["casebase", "suggest", str(cb), *lake, "--rollout-seeds", "0", "--out", str(out)])
        == 0
    )
    assert "rollout:" not in capsys.readouterr().out
    assert "rollout" not in json.loads(str(np.load(out)["meta"]))


def test_labels_keep_the_features_units_and_say_what_a_state_is():
    """A value without its unit misleads (the 8x8 lake's row 5 is "row 0.714" in fractions of
    its height); where the env says what a state is (FrozenLake's tiles), the label says it."""
    names = ("row [fraction of height]", "column [fraction of width]")
    values = np.array([[0.0, 0.0], [5 / 7, 2 / 7]])
    label = R.state_labels(names, values, kinds=("start", "hole"))
    assert label(0) == "0 (row 0 [fraction of height], column 0 [fraction of width]; start)"
    assert label(1) == "1 (row 0.714 [fraction of height], column 0.286 [fraction of width]; hole)"
    assert R.state_labels(("state",), np.array([[3.0]]))(0) == "0 (state 3)"  # no unit given
    assert R.state_labels(("a", "b"), values, max_features=1, kinds=("", "hole"))(1) == "1 (hole)"
    assert R.state_labels((), values)(1) == "1"


def test_both_lakes_name_their_tiles():
    tlharl_lake = make_env("tlharl/FrozenLake-v0", map_name="8x8", is_slippery=False)
    gym_lake = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False)
    tiles = {"S": "start", "F": "frozen", "H": "hole", "G": "goal"}
    expected = tuple(tiles[c] for c in "".join(MAPS["8x8"]))
    assert state_kinds(tlharl_lake) == expected == state_kinds(gym_lake)
    assert state_kinds(gym.make("CliffWalking-v1")) == ()
    kernel = make_kernel("4x4")
    with pytest.raises(ValueError, match="state_kinds must name every state or none"):
        KernelSpec(**{**kernel.__dict__, "state_kinds": ("hole",)})
