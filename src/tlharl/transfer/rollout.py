"""A suggestion rollout: where the suggestions lead when followed greedily (our addition).

Coverage and agreement say *which* states a suggestion table covers and how
often it names a good action; they do not say where following it leads. A
transfer whose suggestions step into a hole, or send the agent back and forth
between two cells, can cover every state and still be useless or harmful to
the HA learner (Eqs. 5–7 push it towards the suggestion). This module follows
a table from each start the environment gives and says what happened:

* ``"goal"`` — the goal was reached (the kernel's ``FLAG_GOAL``; on an env
  without a kernel its goal rule, :mod:`tlharl.envs.describe`), after N steps;
* ``"loop"`` — the agent came back to an earlier state *exactly* (a proven
  cycle, named by its states): on a kernel the whole physical state and the
  env's generator repeat; on a Gymnasium env that publishes its model
  (``env.unwrapped.P``, the toy-text envs) the observation repeats and every
  step of the cycle has one outcome. A stochastic env never "loops" here: its
  generator moves on, so it ends some other way;
* ``"terminated"`` — the episode ended without the goal (a hole, a fall,
  an end of episode by the env that is not its time limit);
* ``"no suggestion"`` — a state without a suggestion was reached (there the
  HA learner is plain ε-greedy on Q̂);
* ``"step cap"`` — the env's time limit or the rollout's cap came first.

Starts are what the env's reset gives for seeds ``0 .. seeds − 1`` (the
kernel's ``reset`` with ``new_rng(seed, 1)``, the env generator stream the
learners use; Gymnasium's ``reset(seed=seed)``); a start reached from several
seeds is reported once, with its outcomes over those seeds.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tlharl.envs.base import FLAG_GOAL, FLAG_RESTART, FLAG_TERMINATED, FLAG_TRUNCATED, KernelSpec
from tlharl.rng import new_rng

#: What a rollout can end in (module docstring).
OUTCOMES = ("goal", "loop", "terminated", "no suggestion", "step cap")
#: Seeds tried by default (starts and, on a stochastic env, its randomness).
DEFAULT_SEEDS = 5
#: Largest rollout by default, whatever the env's own limit (a report stays quick).
DEFAULT_CAP = 2000


@dataclass(frozen=True)
class Rollout:
    """One rollout of a suggestion table.

    Attributes:
        seed: the reset seed; start: the start state.
        outcome: one of :data:`OUTCOMES`.
        steps: the steps taken (for a loop: until the state repeated).
        end: the last state reached (the goal, the terminal or unsuggested state,
            the state at the cap, the state where the loop closed).
        cycle: the states of the loop in visiting order (``()`` otherwise).
        cap: the step cap that applied.
    """

    seed: int
    start: int
    outcome: str
    steps: int
    end: int
    cycle: tuple[int, ...] = ()
    cap: int = 0


def _check_table(table: np.ndarray, n_states: int) -> np.ndarray:
    table = np.asarray(table, dtype=np.int64).ravel()
    if table.size != n_states:
        raise ValueError(f"the suggestion table has {table.size} states, the env {n_states}")
    return table


def _ended(
    seed: int,
    start: int,
    t: int,
    obs: int,
    limit: int,
    *,
    goal: bool,
    terminated: bool,
    truncated: bool,
) -> Rollout | None:
    """The rollout's end when step ``t + 1`` reached the goal, ended the episode otherwise
    (a hole, a fall, a restart) or hit the environment's own step cap; ``None`` if none."""
    if goal:
        return Rollout(seed, start, "goal", t + 1, obs, cap=limit)
    if terminated:
        return Rollout(seed, start, "terminated", t + 1, obs, cap=limit)
    if truncated:
        return Rollout(seed, start, "step cap", t + 1, obs, cap=t + 1)
    return None


def rollout_kernel(
    kernel: KernelSpec,
    table: np.ndarray,
    seeds: Iterable[int] = range(DEFAULT_SEEDS),
    cap: int | None = None,
) -> list[Rollout]:
    """Follow ``table`` on a compiled kernel from each seed's start (module docstring)."""
    table = _check_table(table, kernel.n_states)
    limit = min(kernel.max_steps, cap or DEFAULT_CAP)
    out = []
    for seed in seeds:
        rng = new_rng(int(seed), 1)
        state = np.zeros(kernel.state_size, dtype=np.float64)
        obs = int(kernel.reset(kernel.params, state, rng))
        start = obs
        path = [obs]
        seen = {(obs, state.tobytes(), rng.tobytes()): 0}
        result = None
        for t in range(limit):
            action = int(table[obs])
            if action < 0:
                result = Rollout(int(seed), start, "no suggestion", t, obs, cap=limit)
                break
            nxt, _reward, flags = kernel.step(kernel.params, state, action, rng)
            obs = int(nxt)
            path.append(obs)
            result = _ended(
                int(seed),
                start,
                t,
                obs,
                limit,
                goal=bool(flags & FLAG_GOAL),
                terminated=bool(flags & (FLAG_TERMINATED | FLAG_RESTART)),
                truncated=bool(flags & FLAG_TRUNCATED),
            )
            if result is None:
                key = (obs, state.tobytes(), rng.tobytes())
                if key in seen:
                    first = seen[key]
                    result = Rollout(
                        int(seed), start, "loop", t + 1, obs, tuple(path[first : t + 1]), cap=limit
                    )
                seen[key] = t + 1
            if result is not None:
                break
        out.append(result or Rollout(int(seed), start, "step cap", limit, obs, cap=limit))
    return out


def _certain(model: Any, obs: int, action: int) -> bool:
    """Whether the published model gives ``(obs, action)`` a single outcome."""
    try:
        outcomes = {(int(s), bool(done)) for p, s, _r, done in model[obs][action] if p > 0}
    except (KeyError, IndexError, TypeError, ValueError):
        return False
    return len(outcomes) == 1


def rollout_env(
    env: Any,
    table: np.ndarray,
    goal: Callable[[float, bool, dict], bool],
    seeds: Iterable[int] = range(DEFAULT_SEEDS),
    cap: int | None = None,
) -> list[Rollout]:
    """Follow ``table`` on a Gymnasium env with ``Discrete`` spaces (module docstring);
    ``goal(reward, terminated, info)`` says whether a transition reached the goal."""
    table = _check_table(table, int(env.observation_space.n))
    model = getattr(env.unwrapped, "P", None)
    limit = cap or DEFAULT_CAP
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        obs = start = int(obs)
        path = [obs]
        seen = {obs: 0}
        uncertain = -1  # the last step whose outcome the model does not fix
        result = None
        for t in range(limit):
            action = int(table[obs])
            if action < 0:
                result = Rollout(int(seed), start, "no suggestion", t, obs, cap=limit)
                break
            if model is None or not _certain(model, obs, action):
                uncertain = t
            nxt, reward, terminated, truncated, info = env.step(action)
            obs = int(nxt)
            path.append(obs)
            result = _ended(
                int(seed),
                start,
                t,
                obs,
                limit,
                goal=goal(float(reward), bool(terminated), info),
                terminated=bool(terminated),
                truncated=bool(truncated),
            )
            if result is None and obs in seen and seen[obs] > uncertain:
                first = seen[obs]
                result = Rollout(
                    int(seed), start, "loop", t + 1, obs, tuple(path[first : t + 1]), cap=limit
                )
            seen[obs] = t + 1
            if result is not None:
                break
        out.append(result or Rollout(int(seed), start, "step cap", limit, obs, cap=limit))
    return out


def rollout(
    env: Any, table: np.ndarray, seeds: Iterable[int] = range(DEFAULT_SEEDS), cap: int | None = None
) -> list[Rollout]:
    """:func:`rollout_kernel` on a tlharl env's kernel, else :func:`rollout_env`."""
    from tlharl.envs.resolve import goal_rule, kernel_of

    kernel = kernel_of(env)
    if kernel is not None:
        return rollout_kernel(kernel, table, seeds, cap)
    return rollout_env(env, table, goal_rule(env), seeds, cap)


# ------------------------------------------------------------------ sentences


def state_labels(
    names: Sequence[str],
    values: np.ndarray,
    max_features: int = 4,
    kinds: Sequence[str] = (),
) -> Callable[[int], str]:
    """``label(s)``: ``"s (row 0.714 [fraction of height], column 0.286 [fraction of
    width]; hole)"`` from the case features ``"name [unit]"``, each value with its unit
    (a value read without it can mislead: a row 0.714 is no row), and what the state is
    (``kinds``, where the env says it); the index alone when there are more than
    ``max_features`` features (the kind still said)."""
    split = [(n.split(" [")[0], n[len(n.split(" [")[0]) :]) for n in names]

    def label(s: int) -> str:
        kind = kinds[s] if 0 <= s < len(kinds) and kinds[s] else ""
        if not split or len(split) > max_features or not 0 <= s < len(values):
            return f"{s} ({kind})" if kind else str(s)
        parts = ", ".join(
            f"{n} {float(v):.3g}{unit}" for (n, unit), v in zip(split, values[s], strict=True)
        )
        return f"{s} ({parts}; {kind})" if kind else f"{s} ({parts})"

    return label


def _steps(low: int, high: int | None = None) -> str:
    if high is None or high == low:
        return f"{low} step" + ("" if low == 1 else "s")
    return f"{low}–{high} steps"


def _phrase(
    outcome: str,
    end: int | None,
    cycle: tuple[int, ...],
    steps: Sequence[int],
    cap: int,
    label: Callable[[int], str],
) -> str:
    n = _steps(min(steps), max(steps))
    if outcome == "goal":
        return f"reaches the goal in {n}"
    if outcome == "loop":
        if len(cycle) == 1:
            return f"is stuck after {n} at {label(cycle[0])}: its suggestion leaves it there"
        ring = " → ".join(label(s) for s in (*cycle, cycle[0]))
        return f"loops after {n}: {ring}"
    if outcome == "terminated":
        return f"terminates without the goal at {label(end)} after {n}"
    if outcome == "no suggestion":
        if max(steps) == 0:
            return "has no suggestion there"
        return f"reaches {label(end)}, which has no suggestion, after {n}"
    return f"hits the step cap ({_steps(cap)})"


def describe(
    rollouts: Sequence[Rollout], label: Callable[[int], str] = str, limit: int | None = None
) -> list[str]:
    """One line per start: what the suggestions did from it, over its seeds (rollouts
    ending alike — same outcome, same terminal / unsuggested state, same cycle — are
    counted together with their range of steps); at most ``limit`` starts, then a line
    counting the others."""
    by_start: dict[int, list[Rollout]] = {}
    for r in rollouts:
        by_start.setdefault(r.start, []).append(r)
    lines = []
    for start, runs in by_start.items():
        groups: dict[tuple, list[Rollout]] = {}
        for r in runs:
            end = r.end if r.outcome in ("terminated", "no suggestion") else None
            groups.setdefault((r.outcome, end, r.cycle), []).append(r)
        ranked = sorted(groups.items(), key=lambda kv: -len(kv[1]))
        phrases = [
            (_phrase(o, e, c, [r.steps for r in g], max(r.cap for r in g), label), len(g))
            for (o, e, c), g in ranked
        ]
        head = f"from {label(start)}"
        if len(phrases) == 1:
            tail = f" (each of {len(runs)} seeds)" if len(runs) > 1 else ""
            lines.append(f"{head}: {phrases[0][0]}{tail}")
        else:
            lines.append(
                f"{head}: " + "; ".join(f"{p} ({k} of {len(runs)} seeds)" for p, k in phrases)
            )
    if limit is not None and len(lines) > limit:
        rest = len(lines) - limit
        lines = [*lines[:limit], f"… {rest} more start{'s' if rest != 1 else ''}"]
    return lines


def summary(rollouts: Sequence[Rollout]) -> str:
    """One line: how many rollouts ended in each outcome."""
    n = len(rollouts)
    starts = len({r.start for r in rollouts})
    counts = Counter(r.outcome for r in rollouts)
    parts = [f"{counts[o]} {o}" for o in OUTCOMES if counts[o]]
    return (
        f"following the suggestions from {starts} start{'s' if starts != 1 else ''} "
        f"({n} rollout{'s' if n != 1 else ''}): " + ", ".join(parts)
    )


def report_lines(
    env: Any,
    table: np.ndarray,
    seeds: int = DEFAULT_SEEDS,
    cap: int | None = None,
    limit: int | None = 10,
) -> list[str]:
    """:func:`summary` then :func:`describe` of the rollouts of ``table`` on ``env``,
    states labelled by their case features and what they are (:func:`state_labels`)."""
    from tlharl.envs.resolve import state_features, state_kinds

    runs = rollout(env, table, range(seeds), cap)
    features = state_features(env)
    label = state_labels(features.names, features.values, kinds=state_kinds(env))
    return [summary(runs), *describe(runs, label, limit)]
