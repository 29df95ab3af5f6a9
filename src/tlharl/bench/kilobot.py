"""Kilobot arena throughput (issue 5, item 7): kernel steps/s, compile time apart.

Three measurements on the default arena (:mod:`tlharl.envs.kilobot`):

* ``kernel_steps``: the compiled ``kilobot_step`` driven by a compiled loop
  with uniformly random actions (the environment alone, no learner);
* ``learner_steps``: Q-learning in the compiled engine over the kernel
  (episodes of 3,000 steps);
* ``gym_steps``: the Gymnasium face stepped from Python (the Python loop's cost).

The first call of each compiled piece is timed apart as ``compile_s`` (a
Numba cache load when the cache is warm) and excluded from the rates.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numba import njit

from tlharl.bench.timing import timed
from tlharl.envs.base import FLAG_GOAL
from tlharl.envs.kilobot import KilobotArenaEnv, kilobot_reset, kilobot_step, make_kernel
from tlharl.learn import LearnerConfig, run_session
from tlharl.rng import new_rng, randint


@njit(cache=True)
def drive(params, state, rng, steps):
    """``steps`` random actions through the kernel; returns the number of goals."""
    kilobot_reset(params, state, rng)
    goals = 0
    for _ in range(steps):
        _, _, flags = kilobot_step(params, state, randint(rng, 4), rng)
        if flags & FLAG_GOAL:
            goals += 1
    return goals


def run(quick: bool = False) -> Iterator[dict]:
    kernel = make_kernel()
    state = np.zeros(kernel.state_size)
    steps = 300_000 if quick else 3_000_000
    compile_s, _ = timed(lambda: drive(kernel.params, state, new_rng(0, 1), 1))
    drive(kernel.params, state, new_rng(1, 1), 10_000)  # warm-up
    seconds, goals = timed(lambda: drive(kernel.params, state, new_rng(2, 1), steps))
    yield {
        "bench": "kernel_steps", "env": "Kilobot arena", "impl": "compiled",
        "steps": steps, "seconds": round(seconds, 4), "steps_per_s": round(steps / seconds),
        "compile_s": round(compile_s, 3), "goals": int(goals),
    }

    config = LearnerConfig(algo="q", alpha=0.1, gamma=0.9, epsilon=0.15)
    episodes = 10 if quick else 100
    compile_s, _ = timed(lambda: run_session(kernel, config, seed=0, episodes=1))
    seconds, result = timed(lambda: run_session(kernel, config, seed=1, episodes=episodes))
    n = int(result.metrics["steps"].sum())
    yield {
        "bench": "learner_steps", "learner": "q-learning", "env": "Kilobot arena",
        "impl": "compiled", "steps": n, "seconds": round(seconds, 4),
        "steps_per_s": round(n / seconds), "compile_s": round(compile_s, 3),
        "goals_per_episode": round(float(result.metrics["goals"].mean()), 2),
    }

    env = KilobotArenaEnv()
    gym_steps = 20_000 if quick else 200_000
    actions = np.random.default_rng(0).integers(0, 4, size=gym_steps)

    def loop() -> int:
        env.reset(seed=0)
        for a in actions:
            env.step(int(a))
        return gym_steps

    env.reset(seed=0)
    for a in actions[:10]:  # warm-up
        env.step(int(a))
    seconds, _ = timed(loop)
    yield {
        "bench": "gym_steps", "env": "tlharl/KilobotArena-v0", "impl": "python-loop+gymnasium",
        "steps": gym_steps, "seconds": round(seconds, 4),
        "steps_per_s": round(gym_steps / seconds),
    }
