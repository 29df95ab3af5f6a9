"""The grid-world kernel used by the end-to-end transfer tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tlharl  # noqa: F401 - registers the environments
from tlharl.envs import FLAG_GOAL, FLAG_TERMINATED
from tlharl.envs.gridworld import make_kernel
from tlharl.errors import ConfigError
from tlharl.rng import new_rng


def walk(kernel, actions, seed=0):
    state = np.zeros(kernel.state_size)
    rng = new_rng(seed, 1)
    obs = [kernel.reset(kernel.params, state, rng)]
    out = []
    for a in actions:
        o, r, f = kernel.step(kernel.params, state, a, rng)
        obs.append(o)
        out.append((r, f))
    return obs, out


def test_moves_bumps_and_goal():
    k = make_kernel(4, 3, start=(0, 0), goal=(3, 2), step_reward=-1.0, goal_reward=5.0)
    # up, up, up (bump at y = 2), left (bump at x = 0), right x3 -> goal at (3, 2)
    obs, out = walk(k, [0, 0, 0, 3, 1, 1, 1])
    assert obs == [0, 4, 8, 8, 8, 9, 10, 11]
    assert [r for r, _ in out] == [-1.0] * 6 + [5.0]
    assert [f for _, f in out][:-1] == [0] * 6
    assert out[-1][1] == FLAG_TERMINATED | FLAG_GOAL
    obs, _ = walk(k, [2, 3])  # down and left from the origin: stay
    assert obs == [0, 0, 0]


def test_features_are_scaled_coordinates():
    k = make_kernel(5, 3)
    f = k.features(np.arange(15))
    assert f.shape == (15, 2) and f.min() == 0.0 and f.max() == 1.0
    np.testing.assert_allclose(f[7], [2 / 4, 1 / 2])  # s = 7 -> (x, y) = (2, 1)
    np.testing.assert_allclose(f[14], [1.0, 1.0])
    with pytest.raises(ConfigError, match="states"):
        k.features(np.array([15]))


def test_random_start_is_uniform_over_non_goal_cells():
    k = make_kernel(3, 3, start=None, goal=(1, 1))
    state = np.zeros(2)
    rng = new_rng(5, 1)
    counts = np.bincount([k.reset(k.params, state, rng) for _ in range(9000)], minlength=9)
    assert counts[4] == 0
    others = np.delete(counts, 4)
    expected = 9000 / 8
    assert float(np.sum((others - expected) ** 2 / expected)) < 24.3  # chi2, 7 dof, p = 0.001


def test_slip_replaces_actions_sometimes():
    k = make_kernel(1000, 1000, start=(0, 500), slip=0.5)  # no border within reach on the right
    obs, _ = walk(k, [1] * 400, seed=3)
    moves = np.diff(obs)
    # right with probability 0.5 + 0.5 / 4 = 0.625 (sd of the mean over 400: 0.024)
    assert 0.55 < np.mean(moves == 1) < 0.70
    obs0, _ = walk(make_kernel(20, 20, start=(10, 10)), [1] * 5)
    assert list(np.diff(obs0)) == [1] * 5


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 1}, "width"),
        ({"height": 1001}, "height"),
        ({"goal": (5, 0)}, "goal"),
        ({"start": (1, 1), "goal": (1, 1)}, "differ"),
        ({"start": "a"}, "start"),
        ({"slip": 1.5}, "slip"),
        ({"step_reward": float("nan")}, "step_reward"),
        ({"max_steps": 0}, "max_steps"),
    ],
)
def test_options_are_validated(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        make_kernel(**kwargs)


def test_gymnasium_face():
    env = gym.make("tlharl/GridWorld-v0", width=3, height=2, max_steps=4)
    k = env.unwrapped.kernel
    assert k.n_states == 6 and k.n_actions == 4 and k.max_steps == 4
    obs, _ = env.reset(seed=1)
    assert obs == 0
    obs, r, term, trunc, info = env.step(1)
    assert (obs, r, term, trunc) == (1, -1.0, False, False)
    env.step(1)
    obs, r, term, _, info = env.step(0)
    assert obs == 5 and term and info["goal"]
