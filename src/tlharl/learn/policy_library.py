"""The policy library of PRQL (Fernández & Veloso 2006, "Probabilistic policy reuse in a
reinforcement learning agent", AAMAS): which policy an episode reuses, and what it gained.

PRQL keeps a library {Π_Ω, Π_1 … Π_n}: Π_Ω is the policy being learned (plain ε-greedy on
Q̂), Π_1 … Π_n past policies (here suggestion tables from providers). Before each episode it
chooses one by a softmax over the reuse gains W_j,

    P(Π_j) = e^{τ W_j} / Σ_p e^{τ W_p},

runs the episode with it (π-reuse with ψ and υ for a past policy, ε-greedy for Π_Ω), and
updates the chosen policy's gain with the episode's discounted return R = Σ_h γ^h r_h,

    W_j ← (W_j U_j + R) / (U_j + 1),  U_j ← U_j + 1,

then the temperature τ ← τ + Δτ, so the choice turns greedier with every episode. All gains
start at 0 (Fernández & Veloso 2006). The choice draws one uniform number per
episode from its own generator, :data:`POLICY_STREAM` of :func:`tlharl.rng.new_rng` (the
learner's is stream 0, the environment's 1), so it moves no learner or environment draw.

Both session loops drive an ``algo = "prql"`` session with this library, one episode at a
time: the compiled :class:`tlharl.learn.session.Session` calls its loop once per episode
with the chosen table (all ``-1`` for Π_Ω: nothing reused, so the π-reuse loop is plain
ε-greedy on Q̂), the Python loop :func:`tlharl.learn.python_loop.run_session_gym` likewise;
both loops return R as the ``discounted_return`` metric.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tlharl.errors import ConfigError
from tlharl.rng import new_rng, uniform

#: Stream of :func:`tlharl.rng.new_rng` for PRQL's choice of the episode's policy.
POLICY_STREAM = 5
#: Index of Π_Ω (the policy being learned) in the library.
OMEGA = 0


def discounted_return(rewards: Sequence[float] | np.ndarray, gamma: float) -> float:
    """R = Σ_h γ^h r_h of one episode's rewards r_0, r_1, ..."""
    r = np.asarray(rewards, dtype=np.float64)
    return float(np.sum(r * gamma ** np.arange(r.size, dtype=np.float64)))


class PolicyLibrary:
    """Π_Ω and the past policies, their gains W, use counts U and the temperature τ.

    Args:
        policies: the past policies, each an int64 table of one target action per state
            (``-1``: no action there); Π_Ω is added as index :data:`OMEGA`.
        tau: the initial temperature τ ≥ 0 (0: a uniform choice).
        delta_tau: the increment Δτ ≥ 0 after each episode.
    """

    def __init__(self, policies: Sequence[np.ndarray], tau: float, delta_tau: float) -> None:
        if not np.isfinite(tau) or tau < 0 or not np.isfinite(delta_tau) or delta_tau < 0:
            raise ConfigError(
                f"tau and delta_tau must be finite numbers >= 0, got {tau!r} and {delta_tau!r}"
            )
        tables = [np.ascontiguousarray(p, dtype=np.int64) for p in policies]
        if any(t.ndim != 1 or t.shape != tables[0].shape for t in tables):
            raise ConfigError(
                "the past policies must be tables of one action per state, all of the same length"
            )
        self.policies = tables
        self.tau = float(tau)
        self.delta_tau = float(delta_tau)
        self.gains = np.zeros(len(tables) + 1)
        self.uses = np.zeros(len(tables) + 1, dtype=np.int64)
        self._omega: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.policies) + 1

    def probabilities(self) -> np.ndarray:
        """P(Π_j) = e^{τ W_j} / Σ_p e^{τ W_p} (computed from τW − max τW, so no overflow)."""
        z = self.tau * self.gains
        w = np.exp(z - z.max())
        return w / w.sum()

    def choose(self, rng: np.ndarray) -> int:
        """The index of the episode's policy: the first j with P_0 + … + P_j > u, u one
        uniform draw in [0, 1) from ``rng``."""
        u = uniform(rng)
        j = int(np.searchsorted(np.cumsum(self.probabilities()), u, side="right"))
        return min(j, len(self) - 1)

    def table(self, j: int, n_states: int) -> np.ndarray:
        """The suggestion table of policy ``j`` (all ``-1`` for Π_Ω: nothing reused)."""
        if j == OMEGA:
            if self._omega is None or self._omega.shape != (n_states,):
                self._omega = np.full(n_states, -1, dtype=np.int64)
            return self._omega
        return self.policies[j - 1]

    def update(self, j: int, episode_return: float) -> None:
        """W_j ← (W_j U_j + R) / (U_j + 1), U_j ← U_j + 1, then τ ← τ + Δτ."""
        self.gains[j] = (self.gains[j] * self.uses[j] + episode_return) / (self.uses[j] + 1)
        self.uses[j] += 1
        self.tau += self.delta_tau


def past_policies(suggested: np.ndarray, n_states: int, n_actions: int) -> list[np.ndarray]:
    """The past policies of a PRQL session: ``suggested`` is one suggestion table (one past
    policy, shape ``(n_states,)``) or a stack of them (``(n, n_states)``, n ≥ 1), each
    entry ``-1`` (no action in that state) or an action in ``[0, n_actions)``."""
    table = np.asarray(suggested)
    if table.ndim == 1:
        table = table[None, :]
    if (
        table.ndim != 2
        or table.shape[0] < 1
        or table.shape[1] != n_states
        or not np.issubdtype(table.dtype, np.integer)
    ):
        raise ConfigError(
            f"the past policies of 'prql' must be an integer array of shape ({n_states},) or "
            f"(n, {n_states}), one suggestion table per past policy; got {table.dtype} "
            f"{table.shape}"
        )
    check_suggested_actions(table, n_actions)
    return [np.ascontiguousarray(row, dtype=np.int64) for row in table]


def check_suggested_actions(table: np.ndarray, n_actions: int) -> None:
    """Refuse a suggestion table (or a stack of them) holding an entry that is neither
    ``-1`` (no suggestion) nor an action in ``[0, n_actions)``."""
    if table.size and (table.min() < -1 or table.max() >= n_actions):
        raise ConfigError(f"suggested actions must be -1 (none) or in [0, {n_actions - 1}]")


def session_library(
    config: Any, suggested: np.ndarray | None, seed: int, n_states: int, n_actions: int
) -> tuple[PolicyLibrary | None, np.ndarray | None]:
    """A session's PRQL library (its past policies ``suggested``, ``config.tau`` and
    ``config.delta_tau``) and the generator of its choices (stream :data:`POLICY_STREAM` of
    ``seed``); ``(None, None)`` for every learner but ``config.algo == "prql"``."""
    if config.algo != "prql":
        return None, None
    library = PolicyLibrary(
        past_policies(suggested, n_states, n_actions), config.tau, config.delta_tau
    )
    return library, new_rng(seed, POLICY_STREAM)
