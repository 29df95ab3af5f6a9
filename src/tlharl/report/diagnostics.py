"""Heuristic diagnostics: what the suggestions of an HA learner were, and what they did.

For every HA algorithm (TLHAQL, TLHAQ(λ), HAQL, the controls) the report
shows what explains whether transfer helps:

* **coverage** — the share of the target's states with a suggestion (from the
  stored suggestion table, ``heuristics/<key>.npy``, ``-1`` = none) and, when
  the results hold the per-episode column ``suggested_steps`` (steps taken in
  a state with a suggestion), the share of the visits;
* **the share of steps the heuristic decided**, in two parts (Eq. 5): the
  steps where ξH *overrode* Q̂ — the per-episode metric ``h_decided``, greedy
  steps in a suggested state whose action is not an argmax of Q̂ alone — and
  the steps where it *broke Q̂'s tie* — ``h_tie_broken``, greedy steps in a
  suggested state where the suggestion was one of Q̂'s tied argmaxes and H
  chose it; each over ``steps`` and, about, over the greedy steps
  ``(1 − ε) · steps``;
* **agreement with the oracle** — where an oracle control exists (an
  algorithm with ``role = "oracle"``), the share of the states both cover
  where this table's suggestion is in the oracle's *optimal set* (ties
  included: :mod:`tlharl.transfer.agreement`; the oracle provider's
  ``optimal_actions.npy`` in its work folder, or its table alone when it wrote
  none), and the same share over all the oracle's states;
* **a suggestion rollout** — the suggestions followed greedily from each
  start the env gives (:mod:`tlharl.transfer.rollout`): goal, loop (its
  states), termination without the goal, a state without a suggestion, or the
  step cap;
* **the action distribution** of the suggestions (states per action);
* facts the provider recorded about its source run (``*.source.json`` in the
  provider's folder: episodes, stabilisation …) and any scalar it wrote in
  the table's provenance record.

Absent inputs give ``None`` ("not recorded"), never a guess.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tlharl.documents import loads_json
from tlharl.errors import FileFormatError, TlharlError
from tlharl.files import check_folders, read_npy
from tlharl.transfer.agreement import OPTIMAL_FILE, agreement

#: Provenance keys every suggestion table has (the rest are the provider's own facts).
_STANDARD_KEYS = ("provider", "options", "seed", "states", "suggested_states")


@dataclass(frozen=True)
class HeuristicDiagnostics:
    """The diagnostics of one suggestion table (one HA algorithm, one case base).

    Attributes:
        algorithm: the algorithm's label; source: the case base's index (None: the only one).
        provider: the heuristic provider's name.
        states, suggested_states: the target's states, those with a suggestion.
        action_counts: action name -> states suggesting it.
        oracle: the oracle control compared with (None: none in the experiment).
        agreement: share of the states both cover whose suggestion is in the
            oracle's optimal set.
        oracle_match: share of the oracle's states where this table's suggestion
            is in the oracle's optimal set (no suggestion: outside).
        oracle_tied: share of the oracle's states with several optimal actions.
        oracle_set: whether the oracle recorded its optimal set (False: its table
            alone, one action per state).
        visit_share: steps in a suggested state over all steps (None: not recorded).
        decided_share: ``h_decided`` (H overrode Q̂) over all steps (None: not recorded).
        greedy_decided_share: ``h_decided`` over the expected greedy steps
            (1 − ε of all steps).
        tie_share: ``h_tie_broken`` (H broke Q̂'s tie) over all steps (None: not recorded).
        greedy_tie_share: ``h_tie_broken`` over the expected greedy steps.
        rollout: the suggestion rollout's summary lines (empty: not computed).
        facts: scalars the provider recorded (source run, provenance).
    """

    algorithm: str
    provider: str
    states: int
    suggested_states: int
    action_counts: Mapping[str, int]
    source: int | None = None
    oracle: str | None = None
    agreement: float | None = None
    oracle_match: float | None = None
    oracle_tied: float | None = None
    oracle_set: bool = False
    visit_share: float | None = None
    decided_share: float | None = None
    greedy_decided_share: float | None = None
    tie_share: float | None = None
    greedy_tie_share: float | None = None
    rollout: tuple[str, ...] = ()
    facts: Mapping[str, Any] = field(default_factory=dict)

    @property
    def coverage(self) -> float:
        """Share of the target's states with a suggestion."""
        return self.suggested_states / self.states if self.states else 0.0


def table_diagnostics(
    algorithm: str,
    provider: str,
    table: np.ndarray,
    action_names: Sequence[str] | None = None,
    *,
    oracle: tuple[str, np.ndarray] | None = None,
    source: int | None = None,
) -> HeuristicDiagnostics:
    """Coverage, action distribution and oracle agreement of one suggestion table.

    ``oracle`` is ``(name, optimal)``: the oracle's optimal set ``[n_states, n_actions]``
    (bool) or its table ``[n_states]`` (one action per state, ``-1`` = none)."""
    t = np.asarray(table, dtype=np.int64).ravel()
    has = t >= 0
    n_actions = len(action_names) if action_names else int(t.max(initial=-1)) + 1
    counts = np.bincount(t[has], minlength=n_actions)
    names = list(action_names) if action_names else [str(i) for i in range(counts.size)]
    names += [str(i) for i in range(len(names), counts.size)]
    found = None
    oracle_name = None
    if oracle is not None and np.asarray(oracle[1]).shape[0] == t.size:
        o = np.asarray(oracle[1])
        oracle_name = oracle[0]
        found = agreement(t, o if o.ndim == 2 else o.ravel())
    return HeuristicDiagnostics(
        algorithm=algorithm,
        provider=provider,
        states=int(t.size),
        suggested_states=int(has.sum()),
        action_counts={names[i]: int(c) for i, c in enumerate(counts)},
        source=source,
        oracle=oracle_name,
        agreement=None if found is None else found.in_set,
        oracle_match=None if found is None else found.coverage_in_set,
        oracle_tied=None if found is None else found.tied,
        oracle_set=oracle is not None and np.asarray(oracle[1]).ndim == 2,
    )


def step_shares(
    results: pd.DataFrame, algorithm: str, epsilon: float | None = None
) -> dict[str, float | None]:
    """``visit_share``, ``decided_share`` / ``greedy_decided_share`` (H overrode Q̂) and
    ``tie_share`` / ``greedy_tie_share`` (H broke Q̂'s tie) of ``algorithm`` from the
    results' optional ``suggested_steps``, ``h_decided`` and ``h_tie_broken`` columns."""
    rows = results.loc[results["algorithm"] == algorithm]
    steps = float(rows["steps"].sum()) if "steps" in rows else 0.0
    out: dict[str, float | None] = {
        "visit_share": None,
        "decided_share": None,
        "greedy_decided_share": None,
        "tie_share": None,
        "greedy_tie_share": None,
    }
    if steps <= 0:
        return out
    if "suggested_steps" in rows and rows["suggested_steps"].notna().all():
        out["visit_share"] = float(rows["suggested_steps"].sum()) / steps
    for column, share, greedy in (
        ("h_decided", "decided_share", "greedy_decided_share"),
        ("h_tie_broken", "tie_share", "greedy_tie_share"),
    ):
        if column in rows and rows[column].notna().all():
            count = float(rows[column].sum())
            out[share] = count / steps
            if epsilon is not None and epsilon < 1.0:
                out[greedy] = min(1.0, count / ((1.0 - epsilon) * steps))
    return out


def _scalars(record: Mapping[str, Any], skip: Sequence[str] = ()) -> dict[str, Any]:
    out = {}
    for k, v in record.items():
        if k in skip:
            continue
        if (
            isinstance(v, bool | int | str)
            or v is None
            or (isinstance(v, float) and math.isfinite(v))
        ):
            out[str(k)] = v
    return out


def _read_json(path: Path, root: Path | None = None) -> dict[str, Any]:
    from tlharl.experiments.results.read import read_small

    try:
        data = loads_json(read_small(path, "no such record", root), str(path), allow_nan=True)
    except (OSError, FileFormatError):  # unreadable, too deep, integers beyond 64 bits
        return {}
    return data if isinstance(data, dict) else {}


Stored = tuple[int | None, np.ndarray, dict, Path]


def stored_tables(directory: Path, spec: Any, algorithm: Any) -> list[Stored]:
    """The suggestion tables an HA algorithm used: ``(source, table, provenance, file)`` each,
    one per case-base source its sessions used, read by :mod:`tlharl.experiments.results.read`
    (header checked before any data: a planted file claiming a gigantic table is never loaded)."""
    from tlharl.experiments.results.read import (
        load_transfer,
        transfer_paths,
        transfer_provenance,
    )

    out: list[Stored] = []
    for source in range(min(getattr(algorithm, "sources", 1), spec.sessions)):
        key = algorithm.transfer_key(source)
        if key is None:
            break
        table = load_transfer(directory, key)
        if table is None:
            continue
        record = transfer_provenance(directory, key)
        src = record.get("source")
        out.append(
            (
                src if isinstance(src, int) and not isinstance(src, bool) else None,
                table,
                record,
                transfer_paths(directory, key)[0],
            )
        )
    return out


def _source_facts(directory: Path, workdir: Path) -> dict[str, Any]:
    facts: dict[str, Any] = {}
    try:  # never read through a planted link (the workdir, or heuristics/ above it)
        check_folders(workdir / "x", directory, reading=True)
    except FileFormatError:
        return facts
    if workdir.is_dir():
        for path in sorted(workdir.glob("*.source.json")):
            facts.update(_scalars(_read_json(path, directory), ("recipe",)))
    return facts


def _optimal_set(
    directory: Path, workdir: Path, n_states: int, n_actions: int | None
) -> np.ndarray | None:
    """The oracle's optimal set its provider wrote (header checked first, no link followed),
    or None."""
    path = workdir / OPTIMAL_FILE
    if not path.exists() and not path.is_symlink():
        return None
    try:
        optimal = read_npy(path, [(n_states, n_actions)], kinds="b", root=directory)
    except (OSError, ValueError):  # FileFormatError is a ValueError
        return None
    return optimal if optimal.shape[1] >= 1 else None


def rollout_lines(env: Any, table: np.ndarray) -> tuple[str, ...]:
    """The suggestion rollout of ``table`` on ``env``
    (:func:`tlharl.transfer.rollout.report_lines`); empty when the env cannot run it."""
    from tlharl.transfer.rollout import report_lines

    try:
        return tuple(report_lines(env, table))
    except (TlharlError, ValueError, TypeError):
        return ()


def load_diagnostics(
    directory: Path,
    spec: Any,
    results: pd.DataFrame,
    action_names: Sequence[str] | None,
    oracle_names: Sequence[str] = (),
    env: Any = None,
) -> list[HeuristicDiagnostics]:
    """The diagnostics of every HA algorithm of a stored experiment (spec order); with
    ``env`` (the experiment's target, built), each table's suggestion rollout."""
    tables = {
        a.name: stored_tables(directory, spec, a)
        for a in spec.algorithms
        if getattr(a, "provider", None)
    }
    oracle = None
    for name in oracle_names:
        if tables.get(name):
            _, table, _, path = tables[name][0]
            optimal = _optimal_set(
                directory,
                path.with_suffix(""),
                table.size,
                len(action_names) if action_names else None,
            )
            oracle = (name, table if optimal is None else optimal)
            break
    rollouts: dict[bytes, tuple[str, ...]] = {}
    out = []
    for a in spec.algorithms:
        if not tables.get(a.name):
            continue
        shares = step_shares(results, a.name, a.params.get("epsilon"))
        for source, table, record, path in tables[a.name]:
            d = table_diagnostics(
                a.name,
                a.provider,
                table,
                action_names,
                oracle=None if oracle is None or oracle[0] == a.name else oracle,
                source=source,
            )
            facts = _scalars(record, (*_STANDARD_KEYS, "source"))
            facts.update(_source_facts(directory, path.with_suffix("")))  # provider's folder
            key = np.asarray(table, dtype=np.int64).tobytes()
            if env is not None and key not in rollouts:
                rollouts[key] = rollout_lines(env, table)
            out.append(
                HeuristicDiagnostics(
                    **{**d.__dict__, **shares, "facts": facts, "rollout": rollouts.get(key, ())}
                )
            )
    return out
