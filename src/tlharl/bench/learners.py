"""Learner throughput: Q-learning and Watkins Q(λ) on FrozenLake 8x8 (slippery).

Compiled engine over tlharl's FrozenLake kernel beside the Python loop over
Gymnasium's FrozenLake-v1, with λ 0.9, γ 0.99, ε 0.1, α 0.1 (issue 2's
benchmark). One core; compile time excluded and reported apart.
"""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym

from tlharl.bench.timing import learner_row, machine, timed
from tlharl.envs.frozenlake import make_kernel
from tlharl.learn import LearnerConfig, run_session_gym

CONFIGS = {
    "q-learning": LearnerConfig(algo="q", alpha=0.1, gamma=0.99, epsilon=0.1),
    "watkins-q-lambda": LearnerConfig(
        algo="qlambda", alpha=0.1, gamma=0.99, epsilon=0.1, lam=0.9,
        trace_decay="gamma_lambda", cut="watkins",
    ),
}


def run(quick: bool = False) -> Iterator[dict]:
    yield {"bench": "machine", **machine()}
    kernel = make_kernel("8x8", is_slippery=True)
    episodes = 20_000 if quick else 200_000
    py_episodes = 200 if quick else 2_000
    for name, config in CONFIGS.items():
        yield learner_row(kernel, config, episodes, learner=name,
                          env="FrozenLake 8x8 slippery")
        env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True)
        run_session_gym(env, config, seed=0, episodes=2)
        seconds, result = timed(
            lambda c=config, e=env: run_session_gym(e, c, seed=1, episodes=py_episodes)
        )
        steps = int(result.metrics["steps"].sum())
        yield {
            "bench": "learner_steps", "learner": name, "impl": "python-loop+gymnasium",
            "env": "FrozenLake-v1 8x8 slippery", "steps": steps, "seconds": round(seconds, 4),
            "steps_per_s": round(steps / seconds),
        }
