"""The session engine: one or many independent training sessions of one learner.

A session is ``episodes`` episodes of one learner on one environment, from
a fresh Q̂ table and its own generators: the learner's is
``new_rng(seed, 0)`` and the environment's ``new_rng(seed, 1)``. Session
``i`` of a run with base seed ``b`` has ``seed = session_seed(b, i)``, so
sessions are independent and any one of them can be recomputed alone.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from tlharl.envs.base import KernelSpec
from tlharl.errors import ConfigError, DivergenceError, TlharlWarning
from tlharl.learn.config import LearnerConfig
from tlharl.learn.memory import check_memory
from tlharl.learn.metrics import check_record, empty_metrics
from tlharl.learn.policy_library import check_suggested_actions, session_library
from tlharl.learn.traces import TraceSet
from tlharl.rng import new_rng, session_seed
from tlharl.validate import integer

#: The verdicts of :func:`stability`: within the bound, beyond it, non-finite.
STABILITY = ("stable", "unstable", "diverged")
#: How far beyond :func:`growth_bound` max |Q̂| may go before a session is "unstable".
UNSTABLE_FACTOR = 10.0


def stability(max_abs_q: float, bound: float, factor: float = UNSTABLE_FACTOR) -> str:
    """A session's verdict from the largest |Q̂| it held and :func:`growth_bound`.

    ``"diverged"`` when ``max_abs_q`` is not finite (the loops stop such a
    session with :class:`~tlharl.errors.DivergenceError`), ``"unstable"`` when
    it exceeds ``factor`` × ``bound`` (a finite bound: γ < 1), else ``"stable"``.
    """
    if not math.isfinite(max_abs_q):
        return "diverged"
    if math.isfinite(bound) and max_abs_q > factor * bound:
        return "unstable"
    return "stable"


@dataclass
class SessionResult:
    """Per-episode metrics (name -> array over episodes), the final Q̂ table and the
    visit counts ``visits[s, a]`` (how often action ``a`` was taken in state ``s``).

    ``q_bound`` is :func:`growth_bound` of the session (the largest |Q̂| the rewards
    seen and γ allow; ∞ when unknown or γ = 1) and :attr:`stability` the verdict of
    :func:`stability` on the last ``max_abs_q``.
    """

    metrics: dict[str, np.ndarray]
    q: np.ndarray
    seed: int
    visits: np.ndarray | None = None
    q_bound: float = math.inf

    @property
    def stability(self) -> str:
        """The verdict (:data:`STABILITY`) of the last ``max_abs_q`` against ``q_bound``."""
        largest = self.metrics.get("max_abs_q")
        if largest is None or len(largest) == 0:
            return "stable"
        return stability(float(largest[-1]), self.q_bound)


@dataclass
class SessionsResult:
    """Metrics as ``[session, episode]`` arrays, Q̂ tables as ``(session, state, action)``;
    per session its :attr:`SessionResult.q_bound` and :attr:`SessionResult.stability`."""

    metrics: dict[str, np.ndarray]
    q: np.ndarray
    seeds: np.ndarray
    q_bound: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stability: list[str] = field(default_factory=list)


def learner_rng(seed: int) -> np.ndarray:
    """The learner's generator of a session (stream 0)."""
    return new_rng(seed, 0)


def environment_rng(seed: int) -> np.ndarray:
    """The environment's generator of a session (stream 1)."""
    return new_rng(seed, 1)


def initial_q(config: LearnerConfig, n_states: int, n_actions: int) -> np.ndarray:
    """A Q̂ table filled with ``config.q0``."""
    return np.full((n_states, n_actions), config.q0, dtype=np.float64)


def validate_q(q: np.ndarray, n_states: int, n_actions: int) -> np.ndarray:
    """A caller's Q̂ table, checked: float64, C-contiguous, writeable, ``(n_states, n_actions)``.

    The compiled code indexes it without bounds checks, so a wrong table is
    refused here rather than read or written past its end.
    """
    if (
        not isinstance(q, np.ndarray)
        or q.shape != (n_states, n_actions)
        or q.dtype != np.float64
        or not q.flags.c_contiguous
        or not q.flags.writeable
    ):
        raise ConfigError(
            f"q must be a writeable C-contiguous float64 array of shape ({n_states}, {n_actions}), "
            f"got {getattr(q, 'dtype', type(q).__name__)} {getattr(q, 'shape', '')}"
        )
    return q


def validate_suggested(suggested: np.ndarray | None, n_states: int, n_actions: int) -> np.ndarray:
    """The suggestion table as int64 of length ``n_states`` (−1 = none), checked."""
    if suggested is None:
        return np.full(n_states, -1, dtype=np.int64)
    table = np.asarray(suggested)
    if table.shape != (n_states,) or not np.issubdtype(table.dtype, np.integer):
        raise ConfigError(
            f"suggested must be an integer array of shape ({n_states},), "
            f"got {table.dtype} {table.shape}"
        )
    check_suggested_actions(table, n_actions)
    return np.ascontiguousarray(table, dtype=np.int64)


def validate_state_values(
    values: np.ndarray | None, n_states: int, name: str, low: float = -np.inf, high: float = np.inf
) -> np.ndarray:
    """A per-state float table (``weights`` or ``potential``) as float64 ``(n_states,)``;
    ``None`` gives zeros (unused by the learner)."""
    if values is None:
        return np.zeros(n_states, dtype=np.float64)
    table = np.asarray(values)
    if table.shape != (n_states,) or table.dtype.kind not in "fiu":
        raise ConfigError(
            f"{name} must be {n_states} numbers (one per state), got {table.dtype} {table.shape}"
        )
    table = np.ascontiguousarray(table, dtype=np.float64)
    if not np.all(np.isfinite(table)) or (table.size and (table.min() < low or table.max() > high)):
        raise ConfigError(f"{name} must be finite numbers in [{low:g}, {high:g}]")
    return table


def check_transfer_inputs(
    config: LearnerConfig,
    suggested: np.ndarray | None,
    q: np.ndarray | None,
    weights: np.ndarray | None,
    potential: np.ndarray | None,
) -> None:
    """The inputs a learner beyond the paper cannot run without (one-line ConfigError)."""
    if config.algo == "pi_reuse" and suggested is None:
        raise ConfigError("algo 'pi_reuse' needs the reused policy (suggested) from a source")
    if config.algo == "prql" and suggested is None:
        raise ConfigError("algo 'prql' needs the past policies (suggested) from a source")
    if config.algo == "qreuse" and q is None:
        raise ConfigError("algo 'qreuse' needs the mapped source Q table (q) from a source")
    if config.algo == "shaping" and potential is None:
        raise ConfigError("algo 'shaping' needs a potential (mapped source values) from a source")
    if config.uses_heuristic and config.h_weight == "similarity" and weights is None:
        raise ConfigError("h_weight 'similarity' needs the reused cases' similarities (weights)")


def _check_episodes(episodes: int) -> int:
    return integer("episodes", episodes, low=1)


def describe(config: LearnerConfig) -> str:
    """The learner and the parameters that decide its stability, for error lines."""
    text = f"{config.algo} (alpha {config.alpha:g}, gamma {config.gamma:g}"
    if config.uses_traces:
        text += f", lambda {config.lam:g}, trace_decay {config.trace_decay}, traces {config.traces}"
    return text + ")"


def divergence_error(config: LearnerConfig, episode: int, step: int) -> DivergenceError:
    """The one-line error of a Q̂ that became non-finite in ``episode`` (1-based) at ``step``."""
    hint = "lower alpha"
    if config.uses_traces:
        hint += ", lower lam or use trace_decay=gamma_lambda"
    if config.gamma >= 1.0:
        hint += ", or use gamma < 1"
    return DivergenceError(
        f"Q table became non-finite in episode {episode} (step {step}) of "
        f"{describe(config)}; {hint}"
    )


def growth_bound(config: LearnerConfig, reward_bound: float, start: float = 0.0) -> float:
    """The largest |Q̂| the rewards seen and γ allow: max(|q0|, start, max|r| / (1 − γ)).

    ``start`` is max |Q̂| of a table the session continued from; ∞ for γ = 1.
    One-step updates (Eq. 2, α ≤ 1) never leave this bound; traces of Eq. 3
    read literally (e > 1) can, and that is the growth this warns about.
    """
    if config.gamma >= 1.0:
        return math.inf
    return max(abs(config.q0), start, reward_bound / (1.0 - config.gamma))


def warn_on_growth(
    largest: float,
    config: LearnerConfig,
    reward_bound: float,
    start: float = 0.0,
    factor: float = UNSTABLE_FACTOR,
) -> bool:
    """Warn (:class:`TlharlWarning`) when ``largest`` (the session's ``max_abs_q``) makes
    it "unstable" (:func:`stability`)."""
    bound = growth_bound(config, reward_bound, start)
    if stability(largest, bound, factor) != "unstable":
        return False
    warnings.warn(
        f"|Q| reached {largest:.3g}, beyond {factor:g}x the bound {bound:.3g} that the "
        f"rewards (|r| <= {reward_bound:g}) and gamma allow, in {describe(config)}: "
        "the learner is growing explosively",
        TlharlWarning,
        stacklevel=3,
    )
    return True


def _compile_notice(kernel: KernelSpec) -> None:
    sys.stderr.write(
        f"tlharl: compiling the learner's loop for {kernel.name} "
        "(once per machine; later runs load it from the cache)...\n"
    )
    sys.stderr.flush()


class Session:
    """One training session in the compiled loop, advanced a block of episodes at a time.

    Holds the Q̂ table, both generators, the trace set and the kernel's state,
    so ``run(a)`` then ``run(b)`` gives exactly what ``run(a + b)`` gives.
    Within ``run`` the compiled loop returns to Python every few tenths of a
    second (``block_seconds``), even in mid-episode, so Ctrl-C stops it; the
    result does not depend on where it paused.

    ``record_visits=False`` skips the visit counts (``visits`` is then
    ``None``); ``record=("h_decided", "suggested_steps")`` adds those metrics
    (:data:`~tlharl.learn.metrics.OPTIONAL_METRICS`) for HA learners.
    ``on_compile(kernel)`` is called before a compilation that the disk cache
    cannot spare (default: a note on standard error; ``None``: silent).

    Beyond the paper: ``weights`` (per state, in [0, 1]) scale ξ for
    ``h_weight="similarity"``; ``potential`` (per state) is Φ of ``"shaping"``;
    ``xi_decay="visits"`` records the visit counts whatever ``record_visits`` says.
    For ``algo="prql"`` ``suggested`` holds the past policies (one table, or a stack
    ``(n, n_states)`` of them: :func:`~tlharl.learn.policy_library.past_policies`) and
    ``run`` drives the episodes one at a time (:attr:`library`: the choice of each episode's
    policy, its gains W and uses U); the ``policy`` metric says which one each episode used.
    """

    #: target wall time of one compiled call between two returns to Python
    block_seconds: float = 0.2

    def __init__(
        self,
        kernel: KernelSpec,
        config: LearnerConfig,
        seed: int,
        suggested: np.ndarray | None = None,
        q: np.ndarray | None = None,
        record_visits: bool = True,
        record: Iterable[str] = (),
        on_compile: Callable[[KernelSpec], None] | None = _compile_notice,
        weights: np.ndarray | None = None,
        potential: np.ndarray | None = None,
    ) -> None:
        from tlharl.learn.loopgen import loop_key, loop_module

        check_transfer_inputs(config, suggested, q, weights, potential)
        record_visits = record_visits or config.uses_visit_decay  # ξ(s) reads the counts
        record = check_record(record)
        check_memory(
            kernel.name, kernel.n_states, kernel.n_actions, config.uses_traces, record_visits
        )
        if q is None:
            q = initial_q(config, kernel.n_states, kernel.n_actions)
        else:
            validate_q(q, kernel.n_states, kernel.n_actions)
        self.kernel = kernel
        self.config = config
        self.seed = seed
        self.q = q
        self._start = float(np.abs(q).max()) if q.size else 0.0
        #: the optional metrics this session records (HA learners only)
        self.recorded = record if config.uses_heuristic else ()
        self.h_decided = "h_decided" in self.recorded
        self.h_tie_broken = "h_tie_broken" in self.recorded
        self.visits = (
            np.zeros((kernel.n_states, kernel.n_actions), dtype=np.int64) if record_visits else None
        )
        #: PRQL's library (Fernández & Veloso 2006); None for every other learner
        self.library, self._policy_rng = session_library(
            config, suggested, seed, kernel.n_states, kernel.n_actions
        )
        if self.library is not None:
            suggested = None  # the episode's table is chosen before each episode
        self.suggested = validate_suggested(suggested, kernel.n_states, kernel.n_actions)
        n = kernel.n_states if config.uses_traces else 0
        self._traces = TraceSet.empty(n, kernel.n_actions if n else 0)
        self._state = np.zeros(kernel.state_size)
        self._learner_rng = learner_rng(seed)
        self._env_rng = environment_rng(seed)
        self.weights = validate_state_values(weights, kernel.n_states, "weights", 0.0, 1.0)
        self.potential = validate_state_values(potential, kernel.n_states, "potential")
        self._hp = config.hyper_vector()
        self._budget = 1 << 15
        self.episodes_done = 0
        self.reward_bound = 0.0
        # the environment's limit holds; a learner may ask for shorter episodes (as under
        # Gymnasium's TimeLimit, which the Python loop meets in the kernel's face)
        self._max_steps = min(config.max_steps or kernel.max_steps, kernel.max_steps)
        self._key = loop_key(
            config,
            record_visits,
            self.h_decided,
            env_words=kernel.step_words is not None,
            record_suggested_steps="suggested_steps" in self.recorded,
            record_h_tie_broken=self.h_tie_broken,
        )
        self._module = m = loop_module(self._key, kernel.reset, kernel.step, kernel.step_words)
        # the episode in progress between calls, in the loop's own layout
        self._carry_i = np.zeros(m.N_CARRY_I, dtype=np.int64)
        self._carry_f = np.zeros(m.N_CARRY_F, dtype=np.float64)
        self._carry_f[m.CF_XI] = config.xi  # the episode's ξ (xi_decay="episodes")
        self._carry_f[m.CF_QMAX] = self._start  # max_abs_q counts the starting table
        self._on_compile = on_compile

    def _call(self, episodes: int, budget: int, out: dict[str, np.ndarray]) -> int:
        traces = self._traces
        visits = self.visits if self.visits is not None else _NO_VISITS
        return self._module.run_block(
            self.kernel.params,
            self._state,
            self.q,
            visits,
            self.suggested,
            self._hp,
            self._learner_rng,
            self._env_rng,
            traces.keys,
            traces.values,
            traces.pos,
            traces.count,
            self._carry_i,
            self._carry_f,
            episodes,
            self._max_steps,
            budget,
            out["steps"],
            out["return"],
            out["goals"],
            out["events"],
            out["terminated"],
            out["max_delta_q"],
            out.get("h_decided", _NO_COUNT),
            out.get("suggested_steps", _NO_COUNT),
            self.weights,
            self.potential,
            out["max_abs_q"],
            out.get("h_tie_broken", _NO_COUNT),
            out["discounted_return"],
        )

    def compile(self) -> float:
        """Compile (or load from the disk cache) the loop now; returns the seconds it took."""
        from tlharl.learn.loopgen import needs_compiling

        if self._on_compile is not None and needs_compiling(self._module):
            self._on_compile(self.kernel)
        start = time.perf_counter()
        self._carry_i[self._module.C_EPISODE] = 0
        self._call(0, 0, empty_metrics(0, self.recorded))
        return time.perf_counter() - start

    def run(self, episodes: int) -> dict[str, np.ndarray]:
        """Run ``episodes`` more episodes; returns their metrics.

        Raises :class:`~tlharl.errors.DivergenceError` at the first update
        that makes Q̂ non-finite, and warns when |Q̂| grows far beyond the
        bound the rewards and γ allow.
        """
        episodes = _check_episodes(episodes)
        metrics = empty_metrics(episodes, self.recorded, self.config.algo)
        if not self._module.run_block.signatures:
            self.compile()
        library = self.library
        if library is None:
            self._advance(0, episodes, metrics)
        else:  # PRQL: the episode's policy, then the episode, then its gain
            n_states = self.kernel.n_states
            for episode in range(episodes):
                j = library.choose(self._policy_rng)
                self.suggested = library.table(j, n_states)
                self._advance(episode, episode + 1, metrics)
                library.update(j, float(metrics["discounted_return"][episode]))
                metrics["policy"][episode] = j
        self.episodes_done += episodes
        self.reward_bound = float(self._carry_f[self._module.CF_RMAX])
        warn_on_growth(self.max_abs_q, self.config, self.reward_bound, self._start)
        return metrics

    def _advance(self, first: int, end: int, metrics: dict[str, np.ndarray]) -> None:
        """Run episodes ``first`` … ``end - 1`` of ``metrics`` in the compiled loop, returning to
        Python between blocks of steps."""
        self._carry_i[self._module.C_EPISODE] = first
        while True:
            start = time.perf_counter()
            status = self._call(end, self._budget, metrics)
            if status == self._module.DONE:
                break
            if status == self._module.DIVERGED:
                carry, m = self._carry_i, self._module
                raise divergence_error(
                    self.config,
                    self.episodes_done + int(carry[m.C_EPISODE]) + 1,
                    int(carry[m.C_FAIL_T]),
                )
            # paused: back in Python (a pending Ctrl-C is raised here); size the next block
            elapsed = time.perf_counter() - start
            scale = self.block_seconds / max(elapsed, 1e-6)
            self._budget = int(min(max(self._budget * min(scale, 8.0), 1 << 10), 1 << 28))

    @property
    def max_abs_q(self) -> float:
        """The largest |Q̂| the table has held so far (the last ``max_abs_q``)."""
        return float(self._carry_f[self._module.CF_QMAX])

    @property
    def q_bound(self) -> float:
        """:func:`growth_bound` of the rewards seen so far (∞ for γ = 1)."""
        return growth_bound(self.config, self.reward_bound, self._start)

    def result(self, metrics: dict[str, np.ndarray]) -> SessionResult:
        """The :class:`SessionResult` of this session with the episodes' ``metrics``."""
        return SessionResult(
            metrics=metrics, q=self.q, seed=self.seed, visits=self.visits, q_bound=self.q_bound
        )


_NO_VISITS = np.zeros((0, 0), dtype=np.int64)
_NO_COUNT = np.zeros(0, dtype=np.int64)


def run_session(
    kernel: KernelSpec,
    config: LearnerConfig,
    seed: int,
    episodes: int,
    suggested: np.ndarray | None = None,
    q: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
    block: int | None = None,
    record_visits: bool = True,
    record: Iterable[str] = (),
    on_compile: Callable[[KernelSpec], None] | None = _compile_notice,
    weights: np.ndarray | None = None,
    potential: np.ndarray | None = None,
) -> SessionResult:
    """Run one session of ``episodes`` episodes in the compiled loop.

    ``suggested`` is the heuristic's suggestion table (−1: no suggestion);
    it is ignored by the learners without a heuristic. ``q`` continues from
    a given table (it is updated in place); by default a fresh one. With
    ``progress``, the episodes run in blocks of ``block`` (default: about a
    fiftieth of the session) and ``progress(n)`` is called after each block;
    the result does not depend on the blocks. ``record_visits``, ``record``
    and ``on_compile`` are those of :class:`Session`.

    One seed, one result:

    >>> from tlharl.envs.frozenlake import make_kernel
    >>> kernel = make_kernel("4x4", is_slippery=False)
    >>> config = LearnerConfig("q", alpha=0.5, gamma=0.9, epsilon=0.2)
    >>> first = run_session(kernel, config, seed=7, episodes=30, on_compile=None)
    >>> first.q.shape, first.metrics["steps"].shape
    ((16, 4), (30,))
    >>> again = run_session(kernel, config, seed=7, episodes=30, on_compile=None)
    >>> bool((first.q == again.q).all())
    True
    """
    episodes = _check_episodes(episodes)
    session = Session(
        kernel, config, seed, suggested, q, record_visits, record, on_compile, weights, potential
    )
    if progress is None:
        return session.result(session.run(episodes))
    session.compile()
    block = max(1, block or episodes // 50)
    parts = []
    done = 0
    while done < episodes:
        n = min(block, episodes - done)
        parts.append(session.run(n))
        done += n
        progress(n)
    return session.result({name: np.concatenate([p[name] for p in parts]) for name in parts[0]})


def run_sessions(
    kernel: KernelSpec,
    config: LearnerConfig,
    sessions: int,
    episodes: int,
    seed: int = 0,
    suggested: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
    record: Iterable[str] = (),
) -> SessionsResult:
    """Run ``sessions`` independent sessions serially (see :mod:`tlharl.experiments`
    for parallel backends); returns ``[session, episode]`` metric arrays."""
    sessions = integer("sessions", sessions, low=1)
    episodes = _check_episodes(episodes)
    check_memory(
        kernel.name,
        kernel.n_states,
        kernel.n_actions,
        config.uses_traces,
        visits=False,
        episodes=episodes,
        sessions=sessions + 1,
    )
    seeds = np.array([session_seed(seed, i) for i in range(sessions)], dtype=np.int64)
    metrics: dict[str, np.ndarray] = {}
    qs = np.zeros((sessions, kernel.n_states, kernel.n_actions))
    bounds = np.zeros(sessions)
    verdicts = []
    for i, s_seed in enumerate(seeds):
        result = run_session(
            kernel, config, int(s_seed), episodes, suggested, record_visits=False, record=record
        )
        for name, values in result.metrics.items():
            if name not in metrics:
                metrics[name] = np.zeros((sessions, episodes), dtype=values.dtype)
            metrics[name][i] = values
        qs[i] = result.q
        bounds[i] = result.q_bound
        verdicts.append(result.stability)
        if progress is not None:
            progress(1)
    return SessionsResult(metrics=metrics, q=qs, seeds=seeds, q_bound=bounds, stability=verdicts)
