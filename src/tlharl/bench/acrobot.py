"""Acrobot throughput (issue 4, item 6): compiled kernel steps/s beside Gymnasium Acrobot-v1.

Measurements, all in one run so that the ratio compares like with like:

* ``acrobot_step`` / ``tlharl-compiled``: the compiled ``acrobot_step`` driven
  by a compiled loop with uniformly random actions (the environment alone, no
  learner), for the swing-up task with Gymnasium's arithmetic (bit-for-bit
  Acrobot-v1), the same with the fast arithmetic, and the balance task
  (four RK4 substeps per action, fast arithmetic);
* ``acrobot_step`` / ``gymnasium``: ``gymnasium.make("Acrobot-v1")`` stepped
  from Python with random actions (resets included);
* ``acrobot_step`` / ``tlharl-face``: tlharl's Gymnasium face stepped from Python;
* ``acrobot_ratio``: compiled swing-up steps/s over Gymnasium's (target ≥ 100);
* ``learner_steps``: Q(λ) in the compiled engine on the balance task.

The first call of each compiled piece is timed apart as ``compile_s`` (a
Numba cache load when the cache is warm) and excluded from the rates.
"""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import numpy as np
from numba import njit

from tlharl.bench.timing import timed
from tlharl.envs.acrobot import AcrobotEnv, acrobot_reset, acrobot_step, make_kernel
from tlharl.envs.base import FLAG_GOAL
from tlharl.rng import new_rng, randint


@njit(cache=True)
def drive(params, state, rng, steps, max_steps, n_actions):
    """``steps`` uniformly random actions through the kernel, resetting at a goal or the limit.

    Returns the number of goals reached.
    """
    acrobot_reset(params, state, rng)
    goals = 0
    t = 0
    for _ in range(steps):
        _, _, flags = acrobot_step(params, state, randint(rng, n_actions), rng)
        t += 1
        if flags & FLAG_GOAL:
            goals += 1
        if flags or t >= max_steps:
            acrobot_reset(params, state, rng)
            t = 0
    return goals


def _compiled(label: str, steps: int, **options) -> dict:
    kernel = make_kernel(**options)
    state = np.zeros(kernel.state_size)
    p, limit, n = kernel.params, kernel.max_steps, kernel.n_actions
    compile_s, _ = timed(lambda: drive(p, state, new_rng(0, 1), 1, limit, n))
    drive(p, state, new_rng(1, 1), 10_000, limit, n)  # warm-up
    seconds, goals = timed(lambda: drive(p, state, new_rng(2, 1), steps, limit, n))
    return {
        "bench": "acrobot_step",
        "impl": "tlharl-compiled",
        "variant": label,
        "steps": steps,
        "seconds": round(seconds, 4),
        "steps_per_s": round(steps / seconds),
        "compile_s": round(compile_s, 3),
        "goals": int(goals),
    }


def _python_loop(env: gym.Env, steps: int) -> float:
    """Seconds for ``steps`` random actions on a Gymnasium env, resetting at episode ends."""
    actions = np.random.default_rng(0).integers(0, 3, size=steps)
    env.reset(seed=0)
    for a in actions[:100]:  # warm-up
        env.step(int(a))

    def loop() -> None:
        env.reset(seed=1)
        for a in actions:
            _, _, terminated, truncated, _ = env.step(int(a))
            if terminated or truncated:
                env.reset()

    seconds, _ = timed(loop)
    return seconds


def run(quick: bool = False) -> Iterator[dict]:
    """Yield one dict per measurement (see the module docstring)."""
    steps = 300_000 if quick else 3_000_000
    exact = _compiled("swingup, Gymnasium arithmetic", steps, task="swingup")
    yield exact
    fast = _compiled("swingup, fast arithmetic", steps, task="swingup", exact_gymnasium=False)
    yield fast
    yield _compiled("balance, 4 RK4 substeps per action", steps // 2, task="balance")

    gym_steps = 20_000 if quick else 100_000
    seconds = _python_loop(gym.make("Acrobot-v1"), gym_steps)
    gym_rate = gym_steps / seconds
    yield {
        "bench": "acrobot_step",
        "impl": "gymnasium",
        "variant": "Acrobot-v1 via gymnasium.make, Python loop",
        "steps": gym_steps,
        "seconds": round(seconds, 4),
        "steps_per_s": round(gym_rate),
    }
    seconds = _python_loop(AcrobotEnv("swingup"), gym_steps)
    yield {
        "bench": "acrobot_step",
        "impl": "tlharl-face",
        "variant": "tlharl/Acrobot-v0 swingup face, Python loop",
        "steps": gym_steps,
        "seconds": round(seconds, 4),
        "steps_per_s": round(gym_steps / seconds),
    }
    yield {
        "bench": "acrobot_ratio",
        "compiled_exact_over_gymnasium": round(exact["steps_per_s"] / gym_rate, 1),
        "compiled_fast_over_gymnasium": round(fast["steps_per_s"] / gym_rate, 1),
        "target": 100,
    }

    from tlharl.learn import LearnerConfig, run_session

    kernel = make_kernel("balance")
    config = LearnerConfig(algo="qlambda", alpha=0.1, gamma=0.9, epsilon=0.15, lam=0.3)
    episodes = 20 if quick else 200
    compile_s, _ = timed(lambda: run_session(kernel, config, seed=0, episodes=1))
    seconds, result = timed(lambda: run_session(kernel, config, seed=1, episodes=episodes))
    n = int(result.metrics["steps"].sum())
    yield {
        "bench": "learner_steps",
        "learner": "q(lambda)",
        "env": "Acrobot balance",
        "impl": "compiled",
        "episodes": episodes,
        "steps": n,
        "seconds": round(seconds, 4),
        "steps_per_s": round(n / seconds),
        "compile_s": round(compile_s, 3),
        "goals_per_episode": round(float(result.metrics["goals"].mean()), 3),
    }
