"""The case-based heuristic (Bianchi et al. 2017, section 4 and Algorithm 4).

At each target state, Algorithm 4 "computes similarity" against the case
base; "if there is a case that can be reused" (its similarity passes the
threshold) the case's action is the suggested action ``π^H(s)`` of Eq. 6 /
Eq. 7, otherwise there is no heuristic and the learner acts ε-greedily.

For a discrete target, the suggestion depends on the state only, so it is
computed once for every state into an ``int64`` table of length ``n_states``
(``-1`` = no reusable case), which the compiled HAQL / HAQ(λ) learners read
(docs/architecture.md, contract 2): TLHAQL and TLHAQ(λ) then run at the speed
of HAQL and HAQ(λ). The learners turn the table into ``H(s, a)`` by Eq. 6
(``heuristic="eq6"``, margin η) or Eq. 7 (``heuristic="fixed"``, 10 / −1 in the
paper's experiment 1).

Per target state ``s`` with features ``f(s)``:
``x = state_mapping(f(s))`` (source problem space) → nearest case ``c`` →
if ``sim(x, c) >= threshold``: ``suggested[s] = action_mapping(A_c)`` else ``-1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tlharl.cbr.casebase import CaseBase
from tlharl.cbr.retrieval import Retriever
from tlharl.cbr.similarity import Similarity
from tlharl.errors import CaseBaseError, MappingError
from tlharl.transfer.mapping import ActionMapping, StateMapping


@dataclass(frozen=True)
class Suggestions:
    """A precomputed suggestion table and how it came about.

    Attributes:
        suggested: int64 ``(n_states,)``, the target action per state or ``-1``.
        case: int64 ``(n_states,)``, the reused case's index or ``-1``.
        similarity: float64 ``(n_states,)``, the similarity of the nearest case.
    """

    suggested: np.ndarray
    case: np.ndarray
    similarity: np.ndarray

    @property
    def coverage(self) -> float:
        """Fraction of target states with a suggestion."""
        return float(np.mean(self.suggested >= 0))


class CaseBasedHeuristic:
    """Case base + mappings + similarity threshold → suggested target actions.

    Args:
        case_base: cases in the source problem space.
        state_mapping: target features → source problem space; default the identity over
            the case base's feature names (source and target share the problem space).
        action_mapping: source action → target action; default the identity.
        similarity: distance, similarity and threshold; default plain Euclidean with
            threshold 0 (the nearest case is always reused).
        method: retrieval engine, see :class:`tlharl.cbr.retrieval.Retriever`.

    Raises:
        MappingError: the mappings do not fit the case base (feature count or names, number
            of source actions).
        CaseBaseError: the similarity's weights/scales do not fit the case base.
    """

    def __init__(
        self,
        case_base: CaseBase,
        state_mapping: StateMapping | None = None,
        action_mapping: ActionMapping | None = None,
        similarity: Similarity | None = None,
        method: str = "auto",
    ) -> None:
        if not isinstance(case_base, CaseBase):
            raise CaseBaseError(f"expected a CaseBase, got {type(case_base).__name__}")
        if state_mapping is None:
            state_mapping = StateMapping.identity(case_base.feature_names)
        if action_mapping is None:
            action_mapping = ActionMapping.identity(case_base.n_actions)
        state_mapping.check_source(case_base.feature_names, case_base.dim)
        if action_mapping.n_source != case_base.n_actions:
            raise MappingError(
                f"the action mapping is for {action_mapping.n_source} source actions, "
                f"the case base has {case_base.n_actions}"
            )
        self.case_base = case_base
        self.state_mapping = state_mapping
        self.action_mapping = action_mapping
        self.retriever = Retriever(case_base, similarity, method=method)

    @property
    def similarity(self) -> Similarity:
        return self.retriever.similarity

    def evaluate(self, target_features: np.ndarray) -> Suggestions:
        """Suggestions for rows of target features ``(m, target_dim)``."""
        problems = self.state_mapping.apply(target_features)
        case, sim = self.retriever.retrieve(problems)
        source_action = np.where(case >= 0, self.case_base.actions[np.maximum(case, 0)], -1)
        suggested = self.action_mapping.apply(source_action)
        return Suggestions(suggested=suggested, case=case, similarity=sim)

    def suggest(self, target_features: np.ndarray) -> np.ndarray:
        """The suggested target action per row of target features, ``-1`` where none."""
        return self.evaluate(target_features).suggested

    def evaluate_kernel(self, kernel: Any) -> Suggestions:
        """Suggestions for every discrete state of a target ``KernelSpec``.

        Raises:
            MappingError: the kernel has no ``features`` map, its features or action count
                disagree with the mappings.
        """
        if kernel.features is None:
            raise MappingError(
                f"target environment {kernel.name!r} has no features map to retrieve cases with"
            )
        if kernel.n_actions != self.action_mapping.n_target:
            raise MappingError(
                f"the action mapping maps to {self.action_mapping.n_target} target actions, "
                f"target environment {kernel.name!r} has {kernel.n_actions}"
            )
        feats = np.asarray(kernel.features(np.arange(kernel.n_states, dtype=np.int64)))
        if feats.ndim != 2 or feats.shape[0] != kernel.n_states:
            raise MappingError(
                f"{kernel.name!r}: features(states) returned shape {feats.shape}, "
                f"expected ({kernel.n_states}, d)"
            )
        self.state_mapping.check_target(kernel.feature_names, feats.shape[1])
        return self.evaluate(feats)

    def table(self, kernel: Any) -> np.ndarray:
        """The int64 suggestion table of length ``kernel.n_states`` (``-1`` = none)."""
        return self.evaluate_kernel(kernel).suggested


def suggestion_table(
    kernel: Any,
    case_base: CaseBase,
    state_mapping: StateMapping | None = None,
    action_mapping: ActionMapping | None = None,
    similarity: Similarity | None = None,
) -> np.ndarray:
    """One-call form: the ``suggested`` table a TLHAQL / TLHAQ(λ) learner is fed with."""
    return CaseBasedHeuristic(case_base, state_mapping, action_mapping, similarity).table(kernel)
