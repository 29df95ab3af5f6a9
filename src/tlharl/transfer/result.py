"""What a transfer hands the target learner: suggestions, their similarity, mapped source values.

The paper's TLHAQL needs only the suggestion table π^H(s) (Algorithm 4).
The transfer baselines and variants beside it need more of the same
retrieval (Bianchi et al. 2017 do not use these; our additions):

* the **similarity** of the case reused in each state, for the
  similarity-weighted heuristic (H scaled by it);
* the **mapped source action values** ``Q_S(χ_X(s), χ_A(a))`` in target
  actions, for three learners: Q̂ initialised from them (``qinit``,
  value-function transfer by initialisation); Q-value reuse (``qreuse``,
  Taylor, Stone & Liu 2007), Q(s, a) = Q_S(χ_X(s), χ_A(a)) + Q_T(s, a) with
  the source frozen and the TD error applied to Q_T; and the potential
  ``Φ(s) = max_a Q_S`` of potential-based reward shaping (Ng, Harada &
  Russell 1999; Brys et al. 2015).

A source action maps to a target action by ``χ_A``; a target action reached
by several source actions takes the largest of their known values, one
reached by none, or only by actions the source never tried (NaN in the
case), has no value (NaN). A target state whose nearest case fails the
similarity threshold has no values at all, exactly as it has no suggestion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tlharl.errors import CaseBaseError, ConfigError
from tlharl.transfer.heuristic import CaseBasedHeuristic


@dataclass(frozen=True)
class Transfer:
    """A transfer's output for one target task.

    Attributes:
        suggested: int64 ``(n_states,)``, the suggested target action or ``-1``.
        similarity: float64 ``(n_states,)`` in ``[0, 1]``, the similarity of the
            case reused in each state (0 where none is), or ``None``.
        q: float64 ``(n_states, n_actions)``, mapped source action values (NaN: none),
            or ``None`` when the source gave no values.
    """

    suggested: np.ndarray
    similarity: np.ndarray | None = None
    q: np.ndarray | None = None

    def __post_init__(self) -> None:
        given = np.asarray(self.suggested)
        if given.ndim != 1 or not (given.size == 0 or np.issubdtype(given.dtype, np.integer)):
            # np.ascontiguousarray would make a scalar a one-state table and truncate floats
            raise ConfigError(
                f"suggested must be a 1-d integer array (one action or -1 per state), "
                f"got {given.dtype} of shape {given.shape}"
            )
        s = np.ascontiguousarray(given, dtype=np.int64)
        n = s.shape[0]
        object.__setattr__(self, "suggested", s)
        if self.similarity is not None:
            w = np.ascontiguousarray(self.similarity, dtype=np.float64)
            if w.shape != (n,) or not np.all((w >= 0.0) & (w <= 1.0)):
                raise ConfigError(f"similarity must be {n} numbers in [0, 1]")
            object.__setattr__(self, "similarity", w)
        if self.q is not None:
            q = np.ascontiguousarray(self.q, dtype=np.float64)
            if q.ndim != 2 or q.shape[0] != n or np.any(np.isinf(q)):
                raise ConfigError(f"q must be a finite-or-NaN table with {n} rows")
            object.__setattr__(self, "q", q)

    @property
    def n_states(self) -> int:
        return int(self.suggested.shape[0])

    def weights(self) -> np.ndarray:
        """The per-state weight of the similarity-weighted heuristic (``similarity`` where a
        case is reused, 0 elsewhere)."""
        if self.similarity is None:
            raise ConfigError(
                "this transfer gives no similarities (h_weight = 'similarity' "
                "needs a case-based provider)"
            )
        return np.where(self.suggested >= 0, self.similarity, 0.0)

    def initial_q(self, q0: float, n_actions: int) -> np.ndarray:
        """Q̂ of ``qinit`` at the start: the mapped source values, ``q0`` where there are
        none."""
        q = self._values(n_actions)
        return np.ascontiguousarray(np.where(np.isnan(q), q0, q), dtype=np.float64)

    def reused_q(self, q0: float, n_actions: int) -> np.ndarray:
        """Q = Q_S + Q_T of ``qreuse`` at the start (Taylor, Stone & Liu 2007): Q_T = ``q0``
        plus the frozen mapped source value, which adds nothing where there is none.

        The learner keeps the sum in its one table: Q_S is frozen, so an update of the
        sum by the TD error of the sum (Eq. 2 with Q = Q_S + Q_T for the action choice and
        the bootstrap) is exactly the update of Q_T, and Q_T = Q − Q_S at any time
        (:meth:`target_part`, up to the rounding of one subtraction)."""
        q = self._values(n_actions)
        return np.ascontiguousarray(q0 + np.where(np.isnan(q), 0.0, q), dtype=np.float64)

    def target_part(self, q: np.ndarray) -> np.ndarray:
        """Q_T = Q − Q_S of a ``qreuse`` table (the frozen source part taken off)."""
        values = self._values(q.shape[1])
        return np.asarray(q, dtype=np.float64) - np.where(np.isnan(values), 0.0, values)

    def potential(self, n_actions: int) -> np.ndarray:
        """Φ(s) = max over the mapped source values of ``s`` (0 where there are none)."""
        q = self._values(n_actions)
        has = ~np.all(np.isnan(q), axis=1)
        phi = np.zeros(q.shape[0])
        phi[has] = np.nanmax(q[has], axis=1)
        return phi

    def _values(self, n_actions: int) -> np.ndarray:
        if self.q is None:
            raise ConfigError(
                "this transfer gives no source action values (qinit, qreuse and "
                "shaping need a provider whose cases hold Q values)"
            )
        if self.q.shape[1] != n_actions:
            raise ConfigError(
                f"the transfer's values have {self.q.shape[1]} actions, the target has {n_actions}"
            )
        return self.q


def transfer_from_heuristic(
    heuristic: CaseBasedHeuristic, kernel: Any, features: np.ndarray | None = None
) -> Transfer:
    """Suggestions, similarities and mapped source values of a case-based heuristic on
    every state of ``kernel`` (see the module docstring); ``features`` replaces the
    kernel's own feature rows (one per state) when given."""
    if features is None:
        found = heuristic.evaluate_kernel(kernel)
    else:
        found = heuristic.evaluate(features)
    cb = heuristic.case_base
    q = None
    if cb.q_values is not None:
        table = heuristic.action_mapping.table
        q = np.full((kernel.n_states, kernel.n_actions), np.nan)
        used = np.flatnonzero(found.case >= 0)
        src = cb.q_values[found.case[used]]  # (m, n_source_actions)
        for a_s, a_t in enumerate(table):
            if a_t < 0:
                continue
            q[used, a_t] = np.fmax(q[used, a_t], src[:, a_s])  # NaN (none or untried) loses
    elif len(cb) == 0:  # pragma: no cover - a CaseBase is never empty
        raise CaseBaseError("empty case base")
    similarity = np.where(found.case >= 0, np.clip(found.similarity, 0.0, 1.0), 0.0)
    return Transfer(found.suggested, similarity, q)
