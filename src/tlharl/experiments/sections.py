"""The parts of an experiment spec and the checks that read each section of its TOML.

:mod:`.spec` holds the spec itself (:class:`~tlharl.experiments.spec.ExperimentSpec`,
its format in the module docstring, loading); this module holds its records —
:class:`EnvSpec`, :class:`AlgorithmSpec`, :class:`Scale` — and the readers of the
``[env]``, ``[learner]`` + ``[[algorithms]]``, ``comparisons`` and ``[[choices]]``
sections, each raising a one-line :class:`~tlharl.errors.SpecError` that names the
file, the key and what is accepted (:class:`Where`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from tlharl.errors import ConfigError, SpecError
from tlharl.learn.config import ALGORITHMS, LearnerConfig, applies, parameter_defaults
from tlharl.validate import did_you_mean, is_integer, is_number, unknown

#: The learner algorithms, from the one table :data:`tlharl.learn.config.ALGORITHMS`.
ALGOS = tuple(ALGORITHMS)
#: Keys of a ``[[choices]]`` table (a modelling choice shown in the report).
CHOICE_KEYS = ("topic", "paper", "here", "rationale", "deviation")
ALGORITHM_KEYS = ("name", "algo", "provider", "provider_options", "params", "role", "sources")
#: Roles an algorithm may play in a report (see the module docstring).
ROLES = ("main", "control", "oracle", "variant")
#: Largest ``sources`` an algorithm accepts (each source is a whole source-task run).
MAX_SOURCES = 1000

#: Largest episode count (and other counts) a spec accepts (a guard against typos like 10**12).
MAX_COUNT = 10_000_000
#: Largest session count a spec or ``--sessions`` accepts: every session is a unit the runner
#: plans and a Parquet file it writes (the paper runs 30). The run's whole plan is then checked
#: against memory and disk (:mod:`tlharl.experiments.plan`).
MAX_SESSIONS = 100_000
#: Largest episode count a spec or ``--episodes`` accepts.
MAX_EPISODES = MAX_COUNT


# --------------------------------------------------------------------------- helpers


class Where:
    """Builds SpecError messages that say which file and which key is wrong."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, where: str, problem: str) -> SpecError:
        return SpecError(
            f"{self.source}: {where}: {problem}" if where else f"{self.source}: {problem}"
        )

    def table(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(where, f"must be a table, got {kind(value)}")
        for key in value:
            if not isinstance(key, str):
                raise self.error(where, f"keys must be strings, got {key!r}")
        return dict(value)

    def keys(self, table: Mapping[str, Any], accepted: tuple[str, ...], where: str) -> None:
        """Refuse the first key not in ``accepted`` (:func:`tlharl.validate.unknown`'s message,
        with the closest accepted keys)."""
        for key in table:
            if key not in accepted:
                raise self.error(where, unknown("key", key, accepted))

    def string(self, value: Any, where: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str):
            raise self.error(where, f"must be a string, got {kind(value)}")
        if choices is not None and value not in choices:
            raise self.error(
                where,
                f"must be one of {', '.join(choices)}; got {value!r}{did_you_mean(value, choices)}",
            )
        return value

    def count(self, value: Any, where: str, minimum: int = 1, maximum: int = MAX_COUNT) -> int:
        if not is_integer(value):
            raise self.error(where, f"must be an integer >= {minimum}, got {kind(value)}")
        if value < minimum:
            raise self.error(where, f"must be an integer >= {minimum}, got {value}")
        if value > maximum:
            raise self.error(where, f"must be an integer <= {maximum}, got {value}")
        return value

    def plain(self, value: Any, where: str) -> Any:
        """A JSON-able copy of a TOML value (no dates, finite or infinite floats kept)."""
        if isinstance(value, Mapping):
            return {k: self.plain(v, f"{where}.{k}") for k, v in self.table(value, where).items()}
        if isinstance(value, list | tuple):
            return [self.plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, float) and math.isnan(value):
            raise self.error(where, "nan is not accepted (it equals nothing, not even itself)")
        if isinstance(value, bool | int | float | str):
            return value
        raise self.error(
            where,
            f"values must be strings, numbers, booleans, arrays or tables, got {kind(value)}",
        )


def kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int | float):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return "an array"
    return type(value).__name__


def canonical_json(data: Any) -> str:
    return json.dumps(
        data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=True
    )


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class Scale:
    """A number of sessions and of episodes per session."""

    sessions: int
    episodes: int


@dataclass(frozen=True)
class EnvSpec:
    """A Gymnasium id (tlharl's, any registered one, or ``"module:Id"``) and its options.

    The options are ``gymnasium.make``'s keyword arguments (for tlharl's ids
    those of the domain's ``make_kernel``), plus tlharl's own ``features`` and
    ``goal`` for envs without a kernel (:mod:`tlharl.envs.resolve`). The id is
    checked when the experiment is made runnable, not on reading (a
    ``module:`` is imported only then).
    """

    id: str
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class AlgorithmSpec:
    """One learner of an experiment.

    Attributes:
        name: the label in tables and figures ("TLHAQL", "Q(λ)", ...).
        algo: one of :data:`tlharl.learn.config.ALGORITHMS` (seven: the paper's four
            and three transfer baselines).
        params: every ``LearnerConfig`` parameter that applies to ``algo``
            (defaults merged in).
        provider: the heuristic provider of an HA learner
            (:mod:`tlharl.experiments.provider_registry`),
            ``None`` for Q-learning and Q(λ).
        provider_options: the provider's options.
        role: ``"main"``, ``"control"``, ``"oracle"`` (a control whose table is the
            best policy at hand for the target) or ``"variant"`` (:mod:`.spec`'s docstring).
        sources: the number of independent heuristic sources (1 for learners
            without a heuristic).
    """

    name: str
    algo: str
    params: dict[str, Any]
    provider: str | None = None
    provider_options: dict[str, Any] = field(default_factory=dict)
    role: str = "main"
    sources: int = 1

    @property
    def control(self) -> bool:
        """Whether this algorithm is a control (``role = "control"`` or ``"oracle"``), not
        one of the experiment's own algorithms."""
        return self.role in ("control", "oracle")

    @property
    def oracle(self) -> bool:
        """Whether this algorithm is the oracle control (``role = "oracle"``): the one the
        report measures every suggestion table's agreement against."""
        return self.role == "oracle"

    @property
    def library(self) -> bool:
        """Whether every session uses all the sources at once: PRQL's library of past
        policies, Π_1 … Π_K the tables of sources 0 … K − 1 (ours: Fernández & Veloso 2006
        reuse a library of past policies; which ones form it is the spec's choice)."""
        return self.algo == "prql"

    def source_of(self, session: int) -> int:
        """The heuristic source session ``session`` uses (``-1``: no heuristic, or PRQL with
        several sources: each session's library holds them all)."""
        if self.provider is None or (self.library and self.sources > 1):
            return -1
        return session % self.sources

    def uses_source(self, session: int, source: int) -> bool:
        """Whether session ``session`` uses heuristic source ``source``."""
        if self.provider is None:
            return False
        return source < self.sources if self.library else session % self.sources == source

    def learner_config(self):
        """The ``tlharl.learn.LearnerConfig`` of this algorithm."""
        try:
            return LearnerConfig(algo=self.algo, **self.params)
        except ConfigError as exc:
            raise SpecError(f"algorithm {self.name!r}: {exc}") from None

    def transfer_key(self, source: int = 0) -> str | None:
        """Canonical text of heuristic source ``source``; equal keys share one suggestion table.

        Source 0's key is the same with or without ``sources``, so a robustness
        algorithm's first source and the single shared one are one table.
        """
        if self.provider is None:
            return None
        key: dict[str, Any] = {"provider": self.provider, "options": self.provider_options}
        if source:
            key["source"] = int(source)
        return canonical_json(key)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "algo": self.algo}
        if self.provider is not None:
            out["provider"] = self.provider
            out["provider_options"] = dict(self.provider_options)
            out["sources"] = self.sources
        out["params"] = dict(self.params)
        out["role"] = self.role
        return out


# --------------------------------------------------------------------------- sections


def read_env(w: Where, raw: Any) -> EnvSpec:
    env = w.table(raw, "env")
    w.keys(env, ("id", "options"), "env")
    if "id" not in env:
        raise w.error("env", "missing required key 'id'")
    env_id = w.string(env["id"], "env.id").strip()
    if not env_id:
        raise w.error("env.id", "must name a Gymnasium id (e.g. tlharl/FrozenLake-v0, Taxi-v4)")
    options = w.plain(w.table(env.get("options", {}), "env.options"), "env.options")
    return EnvSpec(id=env_id, options=options)


#: Defaults of an algorithm's optional keys, from :class:`AlgorithmSpec` (written once there).
_ALGORITHM_DEFAULTS = {f.name: f.default for f in fields(AlgorithmSpec) if f.default is not MISSING}


def read_algorithms(w: Where, raw: Any, raw_defaults: Any) -> tuple[AlgorithmSpec, ...]:
    """The ``[[algorithms]]`` tables, each with the ``[learner]`` defaults merged in."""
    defaults = _read_learner_defaults(w, raw_defaults)
    if not isinstance(raw, list) or not raw:
        raise w.error("algorithms", "must be a non-empty array of tables ([[algorithms]])")
    out: list[AlgorithmSpec] = []
    for i, item in enumerate(raw):
        spec = _read_algorithm(w, f"algorithms[{i}]", item, defaults)
        if spec.name in (a.name for a in out):
            raise w.error(f"algorithms[{i}].name", f"algorithm {spec.name!r} is defined twice")
        out.append(spec)
    return tuple(out)


def _read_learner_defaults(w: Where, raw: Any) -> dict[str, Any]:
    """The ``[learner]`` table: parameters every algorithm takes unless it sets its own."""
    declared = parameter_defaults()
    table = w.table(raw, "learner")
    w.keys(table, tuple(declared), "learner")
    return {k: read_parameter(w, k, v, declared[k], f"learner.{k}") for k, v in table.items()}


def _read_algorithm(w: Where, where: str, item: Any, defaults: dict[str, Any]) -> AlgorithmSpec:
    """One ``[[algorithms]]`` table; its ranges are :class:`LearnerConfig`'s."""
    table = w.table(item, where)
    w.keys(table, ALGORITHM_KEYS, where)
    for required in ("name", "algo"):
        if required not in table:
            raise w.error(where, f"missing required key {required!r}")
    name = w.string(table["name"], f"{where}.name").strip()
    if not name or len(name) > 64 or any(not ch.isprintable() for ch in name):
        raise w.error(f"{where}.name", f"must be 1-64 printable characters, got {name!r}")
    where = f"algorithm {name!r}"
    algo = w.string(table["algo"], f"{where}.algo", ALGOS)
    params = _read_params(w, where, algo, table.get("params", {}), defaults)
    provider, provider_options = _read_provider(w, where, algo, table)
    role = table.get("role", _ALGORITHM_DEFAULTS["role"])
    sources = table.get("sources", _ALGORITHM_DEFAULTS["sources"])
    spec = AlgorithmSpec(
        name=name,
        algo=algo,
        params=params,
        provider=provider,
        provider_options=provider_options,
        role=w.string(role, f"{where}.role", ROLES),
        sources=w.count(sources, f"{where}.sources", maximum=MAX_SOURCES),
    )
    try:
        LearnerConfig(algo=algo, **params)
    except ConfigError as exc:
        raise w.error(f"{where}.params", str(exc)) from None
    return spec


def _read_params(
    w: Where, where: str, algo: str, raw: Any, defaults: dict[str, Any]
) -> dict[str, Any]:
    """Every parameter that applies to ``algo``: its own, else ``[learner]``'s, else the
    declared default; one that does not apply is refused when written on the algorithm."""
    declared = parameter_defaults()
    given = w.table(raw, f"{where}.params")
    w.keys(given, tuple(declared), f"{where}.params")
    params: dict[str, Any] = {}
    for key, default in declared.items():
        if not applies(key, algo):
            if key in given:
                raise w.error(f"{where}.params.{key}", f"does not apply to algo {algo!r}")
            continue
        value = given.get(key, defaults.get(key, default))
        if value is None:  # a default of None (max_steps: the env's own) is left out
            continue
        params[key] = read_parameter(w, key, value, default, f"{where}.params.{key}")
    return params


def _read_provider(
    w: Where, where: str, algo: str, table: dict[str, Any]
) -> tuple[str | None, dict[str, Any]]:
    """``(provider, provider_options)`` of an algorithm that needs one, else ``(None, {})``
    (and a provider key on another algorithm is refused)."""
    if not ALGORITHMS[algo].needs_provider:
        for key in ("provider", "provider_options", "sources"):
            if key in table:
                raise w.error(
                    f"{where}.{key}",
                    f"algo {algo!r} uses no heuristic (only "
                    f"{', '.join(a for a, i in ALGORITHMS.items() if i.needs_provider)} do)",
                )
        return None, {}
    provider = table.get("provider")
    if provider is None:
        raise w.error(
            where, f'algo {algo!r} needs a heuristic or transfer source: set provider = "NAME"'
        )
    provider = w.string(provider, f"{where}.provider")
    if not provider:
        raise w.error(f"{where}.provider", "must not be empty")
    raw = table.get("provider_options", {})
    options = w.plain(w.table(raw, f"{where}.provider_options"), f"{where}.provider_options")
    return provider, options


def read_parameter(w: Where, key: str, value: Any, default: Any, where: str) -> Any:
    """Type-check one learner parameter against its default's type; floats canonical."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise w.error(where, f"must be a boolean, got {kind(value)}")
        return value
    if isinstance(default, float):
        if not is_number(value):
            raise w.error(where, f"must be a number, got {kind(value)}")
        if not math.isfinite(value):
            raise w.error(where, f"must be finite, got {value}")
        return float(value)
    if isinstance(default, str):
        return w.string(value, where)
    if default is None or isinstance(default, int):  # max_steps: int or None
        return w.count(value, where)
    return w.plain(value, where)


def read_comparisons(w: Where, raw: Any, names: list[str]) -> tuple[tuple[str, str], ...]:
    if not isinstance(raw, list):
        raise w.error("comparisons", f"must be an array of [first, second] pairs, got {kind(raw)}")
    out: list[tuple[str, str]] = []
    for i, pair in enumerate(raw):
        where = f"comparisons[{i}]"
        if (
            not isinstance(pair, list)
            or len(pair) != 2
            or not all(isinstance(p, str) for p in pair)
        ):
            raise w.error(where, f"must be a pair of algorithm names [first, second], got {pair!r}")
        for p in pair:
            if p not in names:
                raise w.error(
                    where,
                    f"names algorithm {p!r}, which is not in the spec; "
                    f"accepted: {', '.join(names)}",
                )
        if pair[0] == pair[1]:
            raise w.error(where, f"compares {pair[0]!r} with itself")
        if tuple(pair) in out:
            raise w.error(where, f"comparison {pair!r} is listed twice")
        out.append((pair[0], pair[1]))
    return tuple(out)


def read_choices(w: Where, raw: Any) -> tuple[dict[str, Any], ...]:
    """The ``[[choices]]`` tables: topic, here and rationale required, paper and deviation
    optional."""
    if not isinstance(raw, list):
        raise w.error("choices", f"must be an array of tables, got {kind(raw)}")
    out = []
    for i, item in enumerate(raw):
        where = f"choices[{i}]"
        table = w.table(item, where)
        w.keys(table, CHOICE_KEYS, where)
        choice: dict[str, Any] = {}
        for key in ("topic", "paper", "here", "rationale"):
            if key not in table and key != "paper":
                raise w.error(where, f"missing required key {key!r}")
            choice[key] = w.string(table.get(key, ""), f"{where}.{key}")
        deviation = table.get("deviation", False)
        if not isinstance(deviation, bool):
            raise w.error(f"{where}.deviation", f"must be a boolean, got {kind(deviation)}")
        choice["deviation"] = deviation
        out.append(choice)
    return tuple(out)
