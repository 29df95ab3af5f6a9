"""Experiment specs: what to run, how many times, and what to test.

An experiment (Bianchi et al. 2017, Sect. 5) is one environment, several
learners — Q-learning, Q(λ), HAQL, HAQ(λ); TLHAQL and TLHAQ(λ) are the HA
learners fed with a case-based suggestion table — each run for ``sessions``
independent training sessions of ``episodes`` episodes, one metric compared
episode by episode with Welch's t (Eq. 8) at a significance level.

A spec is written as TOML (or chosen by preset name, :mod:`.presets`)::

    name = "frozenlake-demo"           # [a-z0-9][a-z0-9._-]*: also the folder name
    title = "..."                      # optional, for the report
    description = "..."                # optional
    sessions = 30
    episodes = 200
    seed = 2017                        # base seed; session i uses session_seed(seed, i)
    metric = "goals"                   # one of tlharl.learn's per-episode metrics
    better = "higher"                  # or "lower"
    significance = 0.01                # in (0, 0.5]
    sided = "two"                      # "two" | "one" (see tlharl.stats)
    comparisons = [["HAQL", "Q"]]      # pairs (first, second): T = (first − second) / SE

    [quick]                            # the reduced scale of --quick (optional)
    sessions = 6
    episodes = 40

    [env]
    id = "tlharl/FrozenLake-v0"
    options = { map_name = "4x4" }     # keyword arguments of the domain's make_kernel

    [learner]                          # defaults for every algorithm (optional)
    alpha = 0.1
    gamma = 0.9

    [[algorithms]]
    name = "HAQL"                      # the label in tables and figures
    algo = "haql"                      # one of tlharl.learn.config.ALGORITHMS
    provider = "model-value-iteration" # heuristic or transfer source (algorithms that need one)
    provider_options = { episodes = 200 }
    params = { eta = 1.0 }             # tlharl.learn.LearnerConfig parameters
    role = "main"                      # "main" (default) | "control" | "oracle" | "variant"
    sources = 1                        # HA learners: independent heuristic sources, see below

    [[claims]]                         # handed to tlharl.claims.Claim(**claim)
    ...

    [[choices]]                        # modelling choices, shown in the report (optional)
    topic = "goal region"              # what was chosen
    paper = ""                         # what the paper says ("": it is silent)
    here = "|angle| < 5 deg"           # what this experiment does
    rationale = "..."                  # why
    deviation = false                  # true: "here" departs from what the paper says

``role`` says how a report reads an algorithm: ``"main"`` (default: the
experiment's own algorithms, e.g. the paper's), ``"control"`` (a positive or
negative control such as a wrong heuristic, drawn apart and never read as one
of the experiment's algorithms), ``"oracle"`` (a control whose suggestions are
the best policy at hand for the target: an optimal one where it has an exact
model, else e.g. a majority vote of long Q-learning runs; every other
suggestion table's agreement is measured against it, against its optimal
*set* when its provider writes one as
``optimal_actions.npy`` in its work folder, :mod:`tlharl.transfer.agreement`)
or ``"variant"`` (an alternative reading or modelling choice reported beside
the main ones). The name plays no part. It changes no result and is not part
of the run identity.

``sources = K`` (algorithms with a provider only, 1 to :data:`.sections.MAX_SOURCES`, default 1)
asks for K independent heuristic sources: the provider runs K times, source
``k`` with seed ``provider_seed`` for ``k = 0`` (so source 0 is the
experiment's single shared case base) and ``mix_seed(provider_seed, k)``
otherwise, each giving its own suggestion table; session ``i`` uses table
``i mod K``. Results carry a ``source`` column: that index, or ``-1`` for a
learner without a heuristic (Q-learning, Q(λ)).

PRQL (``algo = "prql"``, Fernández & Veloso 2006) reuses a *library* of past policies; its
past policies are the algorithm's sources (ours, where the paper leaves open where a library
comes from): with ``sources = K`` every session's library is {Π_Ω, Π_1 … Π_K}, Π_k the table
of source k − 1 (its ``source`` column is then ``-1``, and the per-episode ``policy`` column
says which one each episode reused: 0 for Π_Ω, k for Π_k). Past policies from different
providers or options are not combined in one library yet.

Learner parameters that do not apply to an algorithm (``lam`` for Q-learning,
``eta`` for Q(λ), ...) are refused when written on the algorithm and skipped
when they come from ``[learner]``. The canonical dict form
(:meth:`ExperimentSpec.to_dict`) has every default merged in, so two spellings
of the same experiment compare, hash and store alike.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tlharl.directions import BETTER, SIDES
from tlharl.documents import check_document, loads_toml
from tlharl.errors import FileFormatError, SpecError
from tlharl.experiments.sections import (
    MAX_EPISODES,
    MAX_SESSIONS,
    AlgorithmSpec,
    EnvSpec,
    Scale,
    Where,
    canonical_json,
    kind,
    read_algorithms,
    read_choices,
    read_comparisons,
    read_env,
)
from tlharl.files import read_regular
from tlharl.learn.metrics import METRICS as LEARNER_METRICS
from tlharl.validate import is_number

#: Per-episode metrics recorded by the learners (:data:`tlharl.learn.metrics.METRICS`).
METRICS = tuple(LEARNER_METRICS)

_NAME = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")
#: Keys of a spec's top level (the sections' keys are in :mod:`.sections`).
TOP_KEYS = (
    "name",
    "title",
    "description",
    "sessions",
    "episodes",
    "seed",
    "metric",
    "better",
    "significance",
    "sided",
    "comparisons",
    "quick",
    "env",
    "learner",
    "algorithms",
    "claims",
    "choices",
)
_MAX_SEED = 2**63 - 1


# --------------------------------------------------------------------------- the spec


@dataclass(frozen=True)
class ExperimentSpec:
    """A validated experiment (see the module docstring for the TOML form).

    Build one with :func:`load_spec`, :func:`loads_spec`,
    :meth:`ExperimentSpec.from_dict` or :func:`tlharl.experiments.presets.get_preset`.
    """

    name: str
    env: EnvSpec
    algorithms: tuple[AlgorithmSpec, ...]
    sessions: int
    episodes: int
    seed: int = 0
    metric: str = "return"
    better: str = "higher"
    significance: float = 0.01
    sided: str = "two"
    comparisons: tuple[tuple[str, str], ...] = ()
    claims: tuple[dict[str, Any], ...] = ()
    choices: tuple[dict[str, Any], ...] = ()
    quick: Scale | None = None
    title: str = ""
    description: str = ""
    #: The folder of the spec file (``None`` for specs not read from a file): its
    #: ``module:function`` references import from there and relative paths resolve
    #: against it (:mod:`tlharl.experiments.context`). Not part of the run identity.
    folder: Path | None = field(default=None, compare=False)

    # ------------------------------------------------------------ construction

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], source: str = "spec", folder: str | Path | None = None
    ) -> ExperimentSpec:
        """Validate a dict (as read from TOML) and build the spec.

        Each top-level value is read by its reader in :data:`_SCALARS` (a key left
        out takes its field's default here, the one place the defaults are
        written), then each section by its reader.

        Raises:
            SpecError: one line naming the source, the key and what is accepted.
        """
        w = Where(source)
        check_document(data, source, SpecError)  # depth and integer range, before any walk
        top = w.table(data, "")
        w.keys(top, TOP_KEYS, "top level")
        for required in _REQUIRED:
            if required not in top:
                raise w.error("", f"missing required key {required!r}")
        defaults = _defaults()
        values: dict[str, Any] = {
            key: read(w, top.get(key, defaults.get(key)), key) for key, read in _SCALARS.items()
        }
        values["quick"] = _read_quick(w, top.get("quick"), values)
        values["env"] = read_env(w, top["env"])
        values["algorithms"] = read_algorithms(w, top["algorithms"], top.get("learner", {}))
        names = [a.name for a in values["algorithms"]]
        values["comparisons"] = read_comparisons(w, top.get("comparisons", []), names)
        values["claims"] = _read_claims(w, top.get("claims", []))
        values["choices"] = read_choices(w, top.get("choices", []))
        return cls(**values, folder=None if folder is None else Path(folder).resolve())

    # ------------------------------------------------------------ forms

    def to_dict(self) -> dict[str, Any]:
        """The canonical dict form: every default merged in, JSON- and TOML-able.

        ``ExperimentSpec.from_dict(spec.to_dict()) == spec``.
        """
        out: dict[str, Any] = {"name": self.name}
        if self.title:
            out["title"] = self.title
        if self.description:
            out["description"] = self.description
        out.update(
            sessions=self.sessions,
            episodes=self.episodes,
            seed=self.seed,
            metric=self.metric,
            better=self.better,
            significance=self.significance,
            sided=self.sided,
            comparisons=[list(c) for c in self.comparisons],
        )
        if self.quick is not None:
            out["quick"] = {"sessions": self.quick.sessions, "episodes": self.quick.episodes}
        out["env"] = {"id": self.env.id, "options": dict(self.env.options)}
        out["algorithms"] = [a.to_dict() for a in self.algorithms]
        out["claims"] = [dict(c) for c in self.claims]
        if self.choices:
            out["choices"] = [dict(c) for c in self.choices]
        return out

    def run_identity(self) -> dict[str, Any]:
        """The part of the spec that determines the results (not the report's wording).

        Two specs with equal run identities produce identical results tables;
        stored results may be resumed only under the same run identity.
        """
        d = self.to_dict()
        for algorithm in d["algorithms"]:  # how a report reads it changes no result
            algorithm.pop("role")
            if algorithm.get("sources") == 1:  # the identity of specs written before `sources`
                algorithm.pop("sources")
        return {k: d[k] for k in ("env", "algorithms", "seed", "sessions", "episodes")}

    def digest(self) -> str:
        """SHA-256 (hex) of the canonical JSON of :meth:`run_identity`."""
        return hashlib.sha256(canonical_json(self.run_identity()).encode()).hexdigest()

    def to_json(self) -> str:
        """The canonical dict as indented JSON (key order as in :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=True) + "\n"

    def to_toml(self) -> str:
        """The canonical dict as TOML, readable back by :func:`loads_spec`."""
        from tlharl.experiments.toml_writer import dumps

        return dumps(self.to_dict())

    # ------------------------------------------------------------ queries and variants

    @property
    def algorithm_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.algorithms)

    def algorithm(self, name: str) -> AlgorithmSpec:
        """The algorithm called ``name`` (SpecError naming the accepted ones)."""
        for a in self.algorithms:
            if a.name == name:
                return a
        raise SpecError(
            f"experiment {self.name!r} has no algorithm {name!r}; "
            f"accepted: {', '.join(self.algorithm_names)}"
        )

    def with_scale(
        self, sessions: int | None = None, episodes: int | None = None
    ) -> ExperimentSpec:
        """A copy with other session/episode counts (``None`` keeps the current one)."""
        w = Where(f"experiment {self.name!r}")
        return dataclasses.replace(
            self,
            sessions=self.sessions
            if sessions is None
            else w.count(sessions, "sessions", maximum=MAX_SESSIONS),
            episodes=self.episodes
            if episodes is None
            else w.count(episodes, "episodes", maximum=MAX_EPISODES),
        )

    def quick_scale(self) -> ExperimentSpec:
        """The reduced-scale copy declared by ``[quick]`` (the spec itself when none is)."""
        if self.quick is None:
            return self
        return self.with_scale(self.quick.sessions, self.quick.episodes)


# --------------------------------------------------------------------------- loading


# --------------------------------------------------------------------------- readers


def _defaults() -> dict[str, Any]:
    """The spec's defaults, from :class:`ExperimentSpec`'s fields."""
    return {
        f.name: f.default
        for f in dataclasses.fields(ExperimentSpec)
        if f.default is not dataclasses.MISSING
    }


def _read_name(w: Where, value: Any, key: str) -> str:
    name = w.string(value, key)
    if not _NAME.match(name):
        raise w.error(
            key,
            "must match [a-z0-9][a-z0-9._-]* (at most 64 characters; it "
            f"names the output folder), got {name!r}",
        )
    return name


def _read_significance(w: Where, value: Any, key: str) -> float:
    if not is_number(value) or not 0.0 < value <= 0.5:
        raise w.error(key, f"must be a number in (0, 0.5], got {kind(value)}")
    return float(value)


#: Top-level key -> its reader ``(where, value, key) -> value``, in reading order.
_SCALARS: dict[str, Callable[[Where, Any, str], Any]] = {
    "name": _read_name,
    "title": Where.string,
    "description": Where.string,
    "sessions": lambda w, v, k: w.count(v, k, maximum=MAX_SESSIONS),
    "episodes": lambda w, v, k: w.count(v, k, maximum=MAX_EPISODES),
    "seed": lambda w, v, k: w.count(v, k, minimum=0, maximum=_MAX_SEED),
    "metric": lambda w, v, k: w.string(v, k, METRICS),
    "better": lambda w, v, k: w.string(v, k, BETTER),
    "significance": _read_significance,
    "sided": lambda w, v, k: w.string(v, k, SIDES),
}
#: The keys a spec must give: the fields of :class:`ExperimentSpec` without a default.
_REQUIRED = tuple(
    key
    for key in TOP_KEYS
    if key
    in {
        f.name
        for f in dataclasses.fields(ExperimentSpec)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }
)


def _read_quick(w: Where, raw: Any, values: dict[str, Any]) -> Scale | None:
    """``[quick]``: the reduced scale of ``--quick`` (each count defaults to the full one)."""
    if raw is None:
        return None
    q = w.table(raw, "quick")
    w.keys(q, ("sessions", "episodes"), "quick")
    return Scale(
        sessions=w.count(
            q.get("sessions", values["sessions"]), "quick.sessions", maximum=MAX_SESSIONS
        ),
        episodes=w.count(
            q.get("episodes", values["episodes"]), "quick.episodes", maximum=MAX_EPISODES
        ),
    )


def _read_claims(w: Where, raw: Any) -> tuple[dict[str, Any], ...]:
    """``[[claims]]``: plain tables, checked as :class:`tlharl.claims.Claim` by the report."""
    if not isinstance(raw, list):
        raise w.error("claims", f"must be an array of tables, got {kind(raw)}")
    return tuple(w.plain(w.table(c, f"claims[{i}]"), f"claims[{i}]") for i, c in enumerate(raw))


def loads_spec(text: str, source: str = "spec", folder: str | Path | None = None) -> ExperimentSpec:
    """Parse and validate a spec from TOML text (``folder``: where its references resolve)."""
    data = loads_toml(text, source, SpecError)  # depth and integer limits, one-line errors
    return ExperimentSpec.from_dict(data, source=source, folder=folder)


#: Largest spec file read (bytes).
MAX_SPEC_BYTES = 16 * 1024 * 1024


def load_spec(path: str | Path) -> ExperimentSpec:
    """Read and validate a spec TOML file.

    >>> from importlib.resources import files
    >>> spec = load_spec(str(files("tlharl.experiments") / "presets" / "frozenlake-demo.toml"))
    >>> spec.name, spec.metric, spec.better
    ('frozenlake-demo', 'goals', 'higher')
    >>> spec.algorithm_names[:2]
    ('Q', 'Q(λ)')
    """
    path = Path(path)
    try:
        raw = read_regular(path, MAX_SPEC_BYTES)
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the spec file: {exc.strerror or exc}") from None
    except FileFormatError as exc:
        raise SpecError(str(exc)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    return loads_spec(text, source=str(path), folder=path.parent)
