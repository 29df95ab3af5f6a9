"""The runner: every (algorithm, session) unit of an experiment, on one of three backends.

Unit ``(a, i)`` is session ``i`` of algorithm ``a``: a fresh learner run for
``spec.episodes`` episodes by :func:`tlharl.learn.run_session` with seed
``tlharl.rng.session_seed(spec.seed, i)`` — the same seed for every
algorithm, as the paper compares the algorithms over the same number of
independent sessions (Sect. 5). A unit (:mod:`.units`) depends on nothing
but its task, so the backends (:mod:`.backends`) — ``serial`` (this
process), ``processes`` (a ``ProcessPoolExecutor``, forkserver/spawn, all
cores; the default) and ``ray`` (a local or remote Ray cluster) — give
identical results.

Before any unit runs, every problem that bad input can cause is checked
(environment and options, learner parameters, heuristic providers) and each
HA learner's suggestion table is computed once in this process and stored
(:mod:`.providers`). Each finished unit is then written atomically by this
process (:mod:`.store`); a rerun into the same folder skips the finished
ones, and the merged ``results.parquet`` is identical to an uninterrupted
run's.
"""

from __future__ import annotations

import operator
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import gymnasium as gym
import numpy as np

from tlharl.envs.resolve import discrete_sizes, kernel_of, make_env
from tlharl.errors import (
    ConfigError,
    RunFault,
    SpecError,
    TlharlError,
    TlharlWarning,
    is_out_of_memory,
    out_of_memory,
)
from tlharl.experiments import backends
from tlharl.experiments.backends import check_backend, run_units
from tlharl.experiments.context import spec_folder
from tlharl.experiments.plan import check_plan
from tlharl.experiments.provider_registry import (
    compute_transfer,
    get_provider,
    resolvable_elsewhere,
)
from tlharl.experiments.results.layout import HEURISTICS_DIR
from tlharl.experiments.results.ledger import Ledger
from tlharl.experiments.results.write import ResultStore
from tlharl.experiments.spec import ExperimentSpec
from tlharl.experiments.units import ProviderJob, UnitTask, run_provider_job, warm_loops
from tlharl.interrupts import deferred_interrupts
from tlharl.rng import mix_seed, session_seed

#: Seed stream of the heuristic providers: provider seed = mix_seed(base, stream).
PROVIDER_STREAM = 0x48_45_55_52  # "HEUR"


# --------------------------------------------------------------------------- environments


def make_spec_env(spec: ExperimentSpec) -> gym.Env:
    """The spec's environment through the one route (:func:`tlharl.envs.resolve.make_env`).

    Raises:
        SpecError: unknown id, a ``module:`` that cannot be imported, a space
            tabular learners cannot use, or options the env rejects.
    """
    with spec_folder(spec.folder):
        try:
            return make_env(spec.env.id, **spec.env.options)
        except TlharlError as exc:
            raise SpecError(f"experiment {spec.name!r}, env {spec.env.id!r}: {exc}") from None


# --------------------------------------------------------------------------- the run


@dataclass
class RunSummary:
    """What a run did."""

    directory: Path
    results: Path
    units_total: int
    units_computed: int
    units_resumed: int
    seconds: float
    backend: str
    warnings: dict[str, dict[int, tuple[str, ...]]] = field(default_factory=dict)


def check_runnable(spec: ExperimentSpec) -> gym.Env:
    """Everything that can be checked without running: env, learners, providers.

    Returns the environment (:func:`make_spec_env`). Raises SpecError on the first problem.
    """
    env = make_spec_env(spec)
    for algorithm in spec.algorithms:
        algorithm.learner_config()
        if algorithm.provider is not None:
            try:
                with spec_folder(spec.folder):
                    get_provider(algorithm.provider)
            except SpecError as exc:
                raise SpecError(
                    f"experiment {spec.name!r}, algorithm {algorithm.name!r}: {exc}"
                ) from None
    return env


def provider_seed(spec: ExperimentSpec, source: int = 0) -> int:
    """The seed handed to a heuristic provider of an experiment for source ``source``.

    One seed for all providers of source 0, so providers that learn the same
    source task (the Acrobot's case base applied to the Hip and to the Ankle,
    or in the λ sweep) learn it once and share one case base, as in the paper;
    the tables still differ by provider and options. Source ``k >= 1`` of an
    algorithm with ``sources = K`` gets ``mix_seed(provider_seed(spec), k)``.
    """
    base = mix_seed(spec.seed, PROVIDER_STREAM)
    return base if source == 0 else mix_seed(base, source)


def used_sources(spec: ExperimentSpec, algorithm) -> range:
    """The heuristic sources the sessions of ``algorithm`` use (at most ``sessions``)."""
    return range(min(algorithm.sources, spec.sessions))


@dataclass
class _TransferPlan:
    """Where each transfer of an experiment comes from, decided before any is computed.

    ``stored`` holds the transfers found in the results folder, by heuristic key;
    ``missing`` the (algorithm, key) pairs still to compute, by case-base source;
    ``remote`` the sources computed in a pool of processes (the others are
    computed in this process meanwhile).
    """

    stored: dict[str, Any]
    missing: dict[int, list[tuple[Any, str]]]
    remote: list[int]

    @classmethod
    def of(
        cls, spec: ExperimentSpec, store: ResultStore, sizes: tuple[int, int], workers: int
    ) -> _TransferPlan:
        stored: dict[str, Any] = {}
        missing: dict[int, list[tuple[Any, str]]] = {}
        seen: set[str] = set()
        for algorithm, source, key in _transfer_sources(spec):
            if key in seen:
                continue
            seen.add(key)
            prior = _stored_prior(spec, *sizes, store, algorithm, source, key)
            if prior is not None:
                stored[key] = prior
            else:
                missing.setdefault(source, []).append((algorithm, key))
        remote = sorted(
            s
            for s, group in missing.items()
            if s != 0 and workers > 1 and all(resolvable_elsewhere(a.provider) for a, _ in group)
        )
        return cls(stored, missing, remote if len(remote) >= 2 else [])  # one job: no faster

    @property
    def local(self) -> list[int]:
        """The sources computed in this process."""
        return sorted(s for s in self.missing if s not in self.remote)


def _transfer_sources(spec: ExperimentSpec):
    """``(algorithm, source, key)`` of every heuristic source the sessions use, in order."""
    for algorithm in spec.algorithms:
        for source in used_sources(spec, algorithm):
            key = algorithm.transfer_key(source)
            if key is not None:
                yield algorithm, source, key


def _transfers(
    spec: ExperimentSpec, env: gym.Env, store: ResultStore, workers: int = 1
) -> dict[tuple[int, int], dict[str, Any]]:
    """What each (algorithm index, case-base source) takes from its transfer: the
    session inputs of :func:`_transfer_inputs`, checked before any unit runs.

    Stored transfers (:class:`~tlharl.transfer.result.Transfer`) are reused
    (:class:`_TransferPlan`). The others are computed by their providers: those
    of case-base source 0 (the experiment's shared case base) in this process,
    and, with ``workers > 1``, those of the other sources (``sources = K``) in a
    pool of processes at the same time, one job per source. A provider gives the
    same table wherever it runs (its seed is the source's), so the results do
    not depend on ``workers``.
    """
    sizes = discrete_sizes(env)
    plan = _TransferPlan.of(spec, store, sizes, workers)
    priors = dict(plan.stored)
    jobs = [_provider_job(spec, store, s, plan.missing[s]) for s in plan.remote]
    results = backends.PoolMap(run_provider_job, jobs, workers) if jobs else None
    try:
        for source in plan.local:  # here, while the pool computes the others
            for algorithm, key in plan.missing[source]:
                prior = _local_prior(spec, env, store, algorithm, source, key)
                priors[key] = _save_prior(spec, sizes[0], store, algorithm, source, key, prior)
        for index, found in _reraising(spec, plan, results or ()):
            source = plan.remote[index]
            for (algorithm, key), prior in zip(plan.missing[source], found, strict=True):
                priors[key] = _save_prior(spec, sizes[0], store, algorithm, source, key, prior)
    finally:
        if results is not None:
            results.close()
        for source in plan.remote:  # what the pool's providers wrote is this run's
            for _, key in plan.missing[source]:
                store.ledger.adopt(store.transfer_paths(key)[1])
    store.write_sources_index(_action_names(env))
    return _session_inputs(spec, priors, sizes[1])


def _local_prior(
    spec: ExperimentSpec, env: gym.Env, store: ResultStore, algorithm, source: int, key: str
) -> Any:
    """One transfer computed by its provider in this process (errors name the algorithm)."""
    with store.provider_workdir(key) as workdir:
        try:
            with spec_folder(spec.folder):
                return compute_transfer(
                    algorithm.provider,
                    env,
                    algorithm.provider_options,
                    provider_seed(spec, source),
                    workdir,
                )
        except SpecError as exc:
            raise SpecError(
                f"experiment {spec.name!r}, algorithm {algorithm.name!r}: {exc}"
            ) from exc.__cause__
        except Exception as exc:
            if not is_out_of_memory(exc):
                raise
            raise out_of_memory(
                exc,
                f"experiment {spec.name!r}, algorithm "
                f"{algorithm.name!r}, heuristic provider "
                f"{algorithm.provider!r}",
            ) from exc


def _session_inputs(
    spec: ExperimentSpec, priors: dict[str, Any], n_actions: int
) -> dict[tuple[int, int], dict[str, Any]]:
    """The session inputs of each (algorithm index, source) from its transfer."""
    inputs: dict[tuple[int, int], dict[str, Any]] = {}
    for a, algorithm in enumerate(spec.algorithms):
        for source in used_sources(spec, algorithm):
            key = algorithm.transfer_key(source)
            if key is None:
                continue
            try:
                inputs[(a, source)] = _transfer_inputs(algorithm, priors[key], n_actions)
            except ConfigError as exc:
                raise SpecError(
                    f"experiment {spec.name!r}, algorithm {algorithm.name!r} "
                    f"(provider {algorithm.provider!r}): {exc}"
                ) from None
    return inputs


def _provider_job(
    spec: ExperimentSpec, store: ResultStore, source: int, group: list[tuple[Any, str]]
) -> ProviderJob:
    calls = []
    for algorithm, key in group:
        workdir = store.make_workdir(key)
        calls.append(
            (
                algorithm.provider,
                dict(algorithm.provider_options),
                provider_seed(spec, source),
                str(workdir),
            )
        )
    return ProviderJob(
        spec.env.id,
        dict(spec.env.options),
        None if spec.folder is None else str(spec.folder),
        tuple(calls),
    )


def _reraising(spec: ExperimentSpec, plan: _TransferPlan, results):
    """The pool's results, with a provider's SpecError named after its experiment and
    algorithms, and a dead worker as one :class:`~tlharl.errors.RunFault`."""
    from concurrent.futures.process import BrokenProcessPool

    names = ", ".join(repr(a.name) for s in plan.remote for a, _ in plan.missing[s])
    try:
        yield from results
    except SpecError as exc:
        raise SpecError(f"experiment {spec.name!r}, algorithms {names}: {exc}") from exc
    except BrokenProcessPool as exc:
        raise RunFault(
            f"experiment {spec.name!r}, algorithms {names}: {backends.WORKER_DIED}"
        ) from exc


def _action_names(env: gym.Env) -> tuple[str, ...]:
    """The action names of a tlharl env's kernel, else a Gymnasium env's where it has them
    (:func:`tlharl.envs.describe.action_names`), else ``()``."""
    from tlharl.envs.describe import action_names

    kernel = kernel_of(env)
    return tuple(kernel.action_names) if kernel is not None else (action_names(env) or ())


def _env_facts(env: gym.Env) -> tuple[tuple[str, ...], int | None]:
    """(action names, episode limit) of the env, stored for the report (:meth:`record_env`)."""
    kernel = kernel_of(env)
    cap = getattr(kernel, "max_steps", None) if kernel is not None else None
    return _action_names(env), int(cap) if isinstance(cap, int | np.integer) and cap > 0 else None


def _stored_prior(
    spec: ExperimentSpec,
    n_states: int,
    n_actions: int,
    store: ResultStore,
    algorithm,
    source: int,
    key: str,
) -> Any:
    """The stored transfer of one (algorithm, source), or ``None`` when it must be computed.

    Raises:
        SpecError: the stored one was made with another provider seed.
    """
    from tlharl.transfer.result import Transfer

    seed = provider_seed(spec, source)
    table = store.load_transfer(key, n_states)
    values = store.load_values(key, n_states, n_actions) if table is not None else None
    provenance = store.transfer_provenance(key) if table is not None else {}
    stored_seed = provenance.get("seed")
    if table is not None and "seed" not in provenance:
        raise SpecError(
            f"experiment {spec.name!r}: the stored heuristic of {algorithm.name!r} has no "
            f"readable provenance record ({HEURISTICS_DIR}/{key}.json: missing, not a regular "
            "file, or without its seed), so resuming cannot check how it was made. Use "
            "--fresh or another --out folder"
        )
    if table is not None and stored_seed != seed:
        raise SpecError(
            f"experiment {spec.name!r}: the stored heuristic of {algorithm.name!r} was made "
            f"with provider seed {stored_seed}, this tlharl uses {seed}; resuming would mix "
            "them. Use another --out folder"
        )
    if table is not None and values is not None and table.shape == (n_states,):
        return Transfer(table, values.get("similarity"), values.get("q"))
    return None


def _save_prior(
    spec: ExperimentSpec,
    n_states: int,
    store: ResultStore,
    algorithm,
    source: int,
    key: str,
    prior: Any,
) -> Any:
    """Store a computed transfer (table with provenance, and its float arrays)."""
    store.save_transfer(
        key,
        prior.suggested,
        {
            "provider": algorithm.provider,
            "options": algorithm.provider_options,
            "source": source,
            "seed": provider_seed(spec, source),
            "states": int(n_states),
            "suggested_states": int(np.count_nonzero(prior.suggested >= 0)),
        },
    )
    store.save_values(
        key, {k: v for k, v in (("similarity", prior.similarity), ("q", prior.q)) if v is not None}
    )
    return prior


def _transfer_inputs(algorithm: Any, prior: Any, n_actions: int) -> dict[str, Any]:
    """The session inputs an algorithm takes from its transfer (suggestions, weights, Q̂,
    potential); ConfigError when the transfer lacks what the algorithm needs."""
    config = algorithm.learner_config()
    out: dict[str, Any] = {"suggested": np.ascontiguousarray(prior.suggested, dtype=np.int64)}
    if config.uses_heuristic and config.h_weight == "similarity":
        out["weights"] = prior.weights()
    if config.algo == "qinit":
        out["q"] = prior.initial_q(config.q0, n_actions)
    if config.algo == "qreuse":
        out["q"] = prior.reused_q(config.q0, n_actions)
    if config.algo == "shaping":
        out["potential"] = config.shaping_scale * prior.potential(n_actions)
    return out


class UnitPlan(Sequence[UnitTask]):
    """Every unit of an experiment, session-major, each task built when it is asked for.

    Item ``i`` is session ``i // A`` of algorithm ``i % A`` (``A`` algorithms), so
    a partial run covers all algorithms. Nothing per unit is kept: a plan of a
    million units costs what one task does, and the backends draw the tasks as
    they submit them (:mod:`.backends`).
    """

    def __init__(
        self,
        spec: ExperimentSpec,
        inputs: dict[tuple[int, int], dict[str, Any]],
        libraries: dict[int, dict[str, Any]],
    ) -> None:
        self.spec, self._inputs, self._libraries = spec, inputs, libraries
        self._n = len(spec.algorithms)

    def __len__(self) -> int:
        return self._n * self.spec.sessions

    def where(self, index: int) -> tuple[int, int]:
        """(algorithm index, session) of item ``index`` (no task built)."""
        session, a = divmod(index, self._n)
        return a, session

    @overload
    def __getitem__(self, index: int) -> UnitTask: ...
    @overload
    def __getitem__(self, index: slice) -> list[UnitTask]: ...
    def __getitem__(self, index: int | slice) -> UnitTask | list[UnitTask]:
        if isinstance(index, slice):
            return [self[i] for i in range(len(self))[index]]
        index = operator.index(index)
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError(f"unit {index} of a plan of {len(self)}")
        a, session = self.where(index)
        spec, algorithm = self.spec, self.spec.algorithms[a]
        source = max(0, algorithm.source_of(session))
        given = self._libraries[a] if a in self._libraries else self._inputs.get((a, source), {})
        return UnitTask(
            algorithm_index=a,
            session=session,
            seed=session_seed(spec.seed, session),
            episodes=spec.episodes,
            env_id=spec.env.id,
            env_options=dict(spec.env.options),
            algo=algorithm.algo,
            params=dict(algorithm.params),
            folder=None if spec.folder is None else str(spec.folder),
            **given,
        )


class _Todo(Sequence[UnitTask]):
    """The items ``indices`` of a :class:`UnitPlan`, in that order, built on demand."""

    def __init__(self, plan: Sequence[UnitTask], indices: np.ndarray) -> None:
        self._plan, self._indices = plan, indices

    def __len__(self) -> int:
        return len(self._indices)

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return [self._plan[int(i)] for i in self._indices[index]]
        return self._plan[int(self._indices[index])]


def unit_tasks(spec: ExperimentSpec, inputs: dict[tuple[int, int], dict[str, Any]]) -> UnitPlan:
    """Every unit of ``spec``, session-major (so a partial run covers all algorithms), as a
    lazy :class:`UnitPlan` (each task is built when it is drawn).

    ``inputs`` holds each (algorithm index, case-base source)'s session inputs
    (:func:`_transfers`); session ``i`` of an algorithm with ``sources = K`` uses
    source ``i mod K``.
    """
    libraries = {a: _library(spec, a, inputs) for a, al in enumerate(spec.algorithms) if al.library}
    return UnitPlan(spec, inputs, libraries)


def _library(
    spec: ExperimentSpec, a: int, inputs: dict[tuple[int, int], dict[str, Any]]
) -> dict[str, Any]:
    """PRQL's session inputs: the past policies of every source of algorithm ``a``, stacked
    (one row per source, Π_1 … Π_K; :func:`tlharl.learn.policy_library.past_policies`)."""
    rows = [inputs[(a, s)]["suggested"] for s in used_sources(spec, spec.algorithms[a])]
    return {"suggested": np.stack(rows)}


def run_experiment(
    spec: ExperimentSpec,
    directory: str | Path,
    *,
    backend: str = "processes",
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    fresh: bool = False,
) -> RunSummary:
    """Run (or resume) ``spec`` into ``directory`` and merge its results.

    Args:
        spec: the experiment.
        directory: its folder (created; see :mod:`.results.layout` for the layout).
        backend: ``"serial"``, ``"processes"`` or ``"ray"``.
        address: a Ray cluster address (``--backend ray`` only); ``None`` starts
            a local instance with ``workers`` CPUs.
        workers: parallel workers (default: every core of this machine).
        progress: show a progress bar (tqdm, on stderr) with the ETA over units.
        fresh: recompute a folder that holds results (of this spec or from other
            inputs); the old results are replaced once the first new unit is written.

    A run stopped before its first unit is written (bad input, a provider that
    fails, Ctrl-C) removes what it created and nothing else (:mod:`.results.ledger`).

    Raises:
        SpecError: the spec cannot run (see :func:`check_runnable`) or the folder
            holds other results; ConfigError: a bad backend, address or worker count;
            RunFault: a worker died or memory ran out (the finished units are kept).
        KeyboardInterrupt: after Ctrl-C; the finished units are kept and a
            rerun resumes.
    """
    workers = check_backend(backend, address, workers)
    check_plan(spec, directory)  # units x rows x bytes against memory and disk, up front
    env = check_runnable(spec)
    ledger = Ledger()
    run = _Run(spec, backend, workers)
    try:
        with ResultStore.open(directory, spec, ledger=ledger, fresh=fresh) as store:
            store.record_env(*_env_facts(env))
            inputs = _transfers(spec, env, store, workers if backend == "processes" else 1)
            results = run.units(store, unit_tasks(spec, inputs), address, progress)
    except BaseException as exc:
        if run.computed == 0:  # nothing to resume from: leave no file of this run behind
            ledger.undo()
        fault = _as_fault(spec, exc)
        if fault is exc:
            raise
        raise fault from exc
    return RunSummary(
        directory=Path(directory),
        results=results,
        units_total=run.total,
        units_computed=run.computed,
        units_resumed=run.resumed,
        seconds=time.perf_counter() - run.t0,
        backend=backend,
        warnings=run.caught,
    )


def _report_warnings(spec: ExperimentSpec, caught: dict[str, dict[int, tuple[str, ...]]]) -> None:
    """One warning line per learner whose units warned, after the progress bar."""
    for name, by_session in caught.items():
        first = min(by_session)
        warnings.warn(
            f"{spec.name}: {name}: {len(by_session)} of {spec.sessions} sessions "
            f"warned (the report's summary counts them); session {first}: "
            f"{by_session[first][0]}",
            TlharlWarning,
            stacklevel=4,
        )


class _Run:
    """The units of one run: what is left to compute, computing it, recording the run."""

    def __init__(self, spec: ExperimentSpec, backend: str, workers: int) -> None:
        self.spec, self.backend, self.workers = spec, backend, workers
        self.t0 = time.perf_counter()
        self.total = self.computed = self.resumed = 0
        #: the units' TlharlWarnings, per algorithm and session
        self.caught: dict[str, dict[int, tuple[str, ...]]] = {}

    def units(
        self, store: ResultStore, plan: UnitPlan, address: str | None, progress: bool
    ) -> Path:
        """Compute the units not yet stored, record the run, merge; the results file.

        Only the plan's indices are kept (the units still to compute); the backends
        build each task as they submit it."""
        present = store.unit_names()  # listed once: a resume of many units asks no file
        left = (i for i in range(len(plan)) if not store.unit_done(*plan.where(i), present))
        todo = _Todo(plan, np.fromiter(left, dtype=np.int64))
        self.total, self.resumed = len(plan), len(plan) - len(todo)
        if self.backend != "serial":  # compile once here, not once per worker
            warm_loops(_first_of_each(todo, len(self.spec.algorithms)))
        bar = _progress_bar(self.spec, self.total, self.resumed, progress)
        try:
            for a, s, seed, metrics, messages in run_units(
                self.backend, todo, self.workers, address
            ):
                with deferred_interrupts():  # a unit on disk is a unit counted (kept)
                    store.write_unit(a, s, seed, metrics)
                    self.computed += 1
                bar.update(1)
                if messages:
                    self.caught.setdefault(self.spec.algorithms[a].name, {})[s] = messages
        finally:
            bar.close()
            _report_warnings(self.spec, self.caught)
            if self.computed or self.resumed == self.total:
                self._record(store)
        return store.merge()

    def _record(self, store: ResultStore) -> None:
        seconds = time.perf_counter() - self.t0
        store.record_run(
            {
                "started": time.strftime(
                    "%Y-%m-%dT%H:%M:%S%z", time.localtime(time.time() - seconds)
                ),
                "backend": self.backend,
                "workers": self.workers if self.backend != "serial" else 1,
                "units_computed": self.computed,
                "units_resumed": self.resumed,
                "complete": self.resumed + self.computed == self.total,
                "seconds": round(seconds, 3),
                # the units' TlharlWarnings, per algorithm and session: the report's "Check
                # first" names them
                "warnings": {
                    name: {str(k): list(v) for k, v in by.items()}
                    for name, by in self.caught.items()
                },
            }
        )


def _first_of_each(todo: Sequence[UnitTask], algorithms: int) -> list[UnitTask]:
    """The first task of each algorithm in ``todo``: every kind of unit
    :func:`~tlharl.experiments.units.warm_loops` compiles (a unit's loop depends on its
    algorithm's learner, env and kind of transfer inputs, the same for all its sessions)."""
    first: dict[int, UnitTask] = {}
    for task in todo:
        first.setdefault(task.algorithm_index, task)
        if len(first) == algorithms:
            break
    return list(first.values())


def _as_fault(spec: ExperimentSpec, exc: BaseException) -> BaseException:
    """``exc`` as the one-line error the command prints: a dead worker or exhausted memory
    named after the experiment; anything else unchanged."""
    where = f"experiment {spec.name!r}"
    if isinstance(exc, RunFault) and not str(exc).startswith("experiment "):
        return RunFault(f"{where}: {exc}")
    if isinstance(exc, TlharlError | KeyboardInterrupt) or not isinstance(exc, Exception):
        return exc
    return out_of_memory(exc, where) if is_out_of_memory(exc) else exc


def _progress_bar(spec: ExperimentSpec, total: int, done: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=done,
        desc=spec.name,
        unit="unit",
        disable=not enabled,
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.05,
        postfix={"episodes/unit": spec.episodes},
    )
