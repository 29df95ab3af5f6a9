"""One experiment as the report sees it: its results, words, claims and figures.

:class:`ExperimentReport` is built from a spec and its results
(:func:`experiment_from_spec`) or from a stored experiment folder
(:func:`load_experiment_dir`); :func:`plot_experiment` draws its figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tlharl import plots, stats
from tlharl.claims import Claim
from tlharl.directions import BETTER
from tlharl.errors import ConfigError, FileFormatError, TlharlError
from tlharl.experiments.results.read import (
    read_meta,
    read_results,
    read_sources_index,
    read_spec,
    stored_runtime,
    stored_seeds,
)
from tlharl.report import stability
from tlharl.report.diagnostics import HeuristicDiagnostics, load_diagnostics
from tlharl.validate import choice


@dataclass(frozen=True)
class ExperimentReport:
    """Everything the report says about one experiment.

    Attributes:
        name: the experiment's name ("soccer-kilobot"); also names its figures.
        results: the results table (one row per algorithm, session, episode).
        metric: the results column the figures and claims use.
        direction: ``"higher"`` or ``"lower"`` is better for ``metric``.
        title, description: words for the section heading and its first paragraph.
        parameters: the spec as a (nested) mapping; shown flattened as a table.
        claims: the paper's claims about this experiment.
        comparisons: (A, B) pairs drawn as t-curves, T oriented "A better";
            empty: the pairs of the claims.
        base_seed: the run's base seed (session i uses ``session_seed(base_seed, i)``).
        seeds: explicit seeds per label, shown instead of the derived ones.
        runtime_s: wall time of the run, seconds.
        alpha, sided, window: the test's settings and the moving-average window.
        episode_steps: steps per episode (or its cap), for the axis labels.
        controls: algorithms that are controls (an oracle or a wrong heuristic), not
            the paper's; drawn in their own figure.
        oracles: the controls whose heuristic is the best policy at hand for the target.
        baselines: algorithms without a heuristic (Q-learning, Q(λ)).
        diagnostics: the heuristic diagnostics of every HA algorithm.
        choices: the modelling choices (``[[choices]]`` tables of the spec).
        source_records: algorithm -> the stored records of its heuristic sources
            (``heuristics/sources.json``: seed, coverage, the provider's diagnostics).
        figure_window: the figures' moving average (``window``, else
            :func:`tlharl.plots.default_window` of the episodes).
        run_warnings: algorithm -> session -> the warnings its unit raised during the
            run (``meta.json``; empty for runs recorded before they were kept).
    """

    name: str
    results: pd.DataFrame
    metric: str
    direction: str = "higher"
    title: str = ""
    description: str = ""
    parameters: Mapping[str, Any] = field(default_factory=dict)
    claims: Sequence[Claim] = ()
    comparisons: Sequence[tuple[str, str]] = ()
    base_seed: int | None = None
    seeds: Mapping[str, Sequence[int]] | None = None
    runtime_s: float | None = None
    alpha: float = 0.01
    sided: str = "two"
    window: int | None = None
    episode_steps: int | None = None
    controls: Sequence[str] = ()
    oracles: Sequence[str] = ()
    baselines: Sequence[str] = ()
    diagnostics: Sequence[HeuristicDiagnostics] = ()
    choices: Sequence[Mapping[str, Any]] = ()
    source_records: Mapping[str, Sequence[Mapping[str, Any]]] = field(default_factory=dict)
    run_warnings: Mapping[str, Mapping[int, Sequence[str]]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        choice("direction", self.direction, BETTER)
        stats._check_alpha(self.alpha)
        stats._check_sided(self.sided)
        stats._check_window(self.window)
        if not isinstance(self.results, pd.DataFrame):
            raise ConfigError("results must be a pandas DataFrame")

    @property
    def figure_window(self) -> int | None:
        if self.window is not None:
            return self.window
        return plots.default_window(int(self.results["episode"].max()))

    @property
    def paper_claims(self) -> bool:
        """Whether the experiment reproduces the paper (it has a claim citing a figure)."""
        return any(c.from_paper for c in self.claims)

    @property
    def sources(self) -> bool:
        """Whether the results record the case base each session used (several of them)."""
        if "source" not in self.results.columns:
            return False
        s = self.results["source"]
        return int(s[s.notna() & (s >= 0)].nunique()) >= 2

    @cached_property
    def session_stability(self) -> dict[str, stability.Stability]:
        """Every algorithm's session verdicts (:func:`.stability.session_stability`),
        computed once: the summary, the claims and each table read them."""
        return stability.session_stability(self.results)

    @cached_property
    def session_strata(self) -> dict[str, np.ndarray]:
        """Algorithm -> the case base each of its sessions used (in session order), for the
        algorithms whose sessions all record one; empty without several case bases. The
        strata of the stratified bootstraps, computed once."""
        if not self.sources:
            return {}
        out = {}
        first = self.results[self.results["episode"] == self.results["episode"].min()]
        for name, rows in first.groupby("algorithm", sort=False):
            src = rows.sort_values("session")["source"]
            if src.notna().all():
                out[str(name)] = src.to_numpy()
        return out

    def resolved_claims(self) -> list[Claim]:
        return [c.resolved(self.metric, self.direction, self.name) for c in self.claims]

    def pairs(self) -> list[tuple[str, str]]:
        """The comparisons: the spec's; without them, the claims' pairs and
        :meth:`default_pairs`."""
        if self.comparisons:
            return [tuple(p) for p in self.comparisons]
        out = self._claim_pairs()
        return out + [p for p in self.default_pairs() if p not in out]

    def _claim_pairs(self) -> list[tuple[str, str]]:
        out: list[tuple[str, str]] = []
        for c in self.claims:
            if (c.a, c.b) not in out:
                out.append((c.a, c.b))
        return out

    def default_pairs(self) -> list[tuple[str, str]]:
        """Without ``comparisons``: every learner with a heuristic or a transfer (not a
        control: those are compared anyway) against the first learner with neither."""
        if self.comparisons:
            return []
        names = [str(n) for n in pd.unique(self.results["algorithm"])]
        base = next((b for b in self.baselines if b in names), None)
        if base is None:
            return []
        return [(n, base) for n in names if n not in self.baselines and n not in self.controls]

    @property
    def comparison_note(self) -> str:
        """What the report says when the spec names no comparisons ("" when it does)."""
        if self.comparisons:
            return ""
        pairs = [p for p in self.default_pairs() if p not in self._claim_pairs()]
        if pairs:
            return (
                "The spec names no comparisons: each learner with a heuristic or a "
                f"transfer ({', '.join(a for a, _ in pairs)}) is "
                + ("also " if self.claims else "")
                + "compared with "
                f"{pairs[0][1]}, the first learner with neither."
            )
        if self.claims:
            return ""
        return (
            "Nothing to compare: the spec names no comparisons and no claims, and its "
            "learners do not include both a learner with a heuristic or a transfer and "
            "one without."
        )


def experiment_from_spec(
    spec: Any,
    results: pd.DataFrame,
    *,
    runtime_s: float | None = None,
    window: int | None = None,
) -> ExperimentReport:
    """An :class:`ExperimentReport` from an experiment spec object and its results.

    ``spec`` is read by attribute (``name``, ``title``, ``description``,
    ``metric``, ``better``, ``significance``, ``sided``, ``comparisons``,
    ``claims`` as dicts for :class:`Claim`, ``seed``, ``to_dict()``, and
    optionally ``env.options["max_steps"]`` or every algorithm's
    ``params["max_steps"]`` for the episode length), as
    :class:`tlharl.experiments.spec.ExperimentSpec` provides.
    """
    claims = []
    for i, c in enumerate(getattr(spec, "claims", ()) or ()):
        if isinstance(c, Claim):
            claims.append(c)
            continue
        try:
            claims.append(Claim(**dict(c)))
        except TypeError as exc:
            accepted = ", ".join(f.name for f in fields(Claim))
            raise ConfigError(f"claims[{i}]: {exc}; accepted keys: {accepted}") from None
    options = getattr(getattr(spec, "env", None), "options", {}) or {}
    steps = None
    for key in ("episode_steps", "max_steps"):
        if isinstance(options.get(key), int):
            steps = options[key]
            break
    algorithms = tuple(getattr(spec, "algorithms", ()))
    controls, oracles = control_algorithms(algorithms)
    baselines = tuple(a.name for a in algorithms if getattr(a, "provider", None) is None)
    limits = {getattr(a, "params", {}).get("max_steps") for a in algorithms}
    if len(limits) == 1 and isinstance(next(iter(limits)), int):
        steps = next(iter(limits))  # the learners' own episode limit overrides the env's
    return ExperimentReport(
        name=spec.name,
        results=results,
        metric=spec.metric,
        direction=spec.better,
        title=getattr(spec, "title", "") or "",
        description=getattr(spec, "description", "") or "",
        parameters=spec.to_dict(),
        claims=tuple(claims),
        comparisons=tuple(tuple(p) for p in (getattr(spec, "comparisons", ()) or ())),
        base_seed=getattr(spec, "seed", None),
        runtime_s=runtime_s,
        alpha=float(spec.significance),
        sided=spec.sided,
        window=window,
        episode_steps=steps,
        controls=controls,
        oracles=oracles,
        baselines=baselines,
        choices=tuple(dict(c) for c in (getattr(spec, "choices", ()) or ())),
    )


def control_algorithms(algorithms: Sequence[Any]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(controls, oracles) among ``algorithms``, from their spec ``role``: a control has
    ``role = "control"`` or ``"oracle"``, an oracle ``role = "oracle"``; the name plays no
    part."""
    controls = tuple(
        a.name for a in algorithms if getattr(a, "role", "main") in ("control", "oracle")
    )
    oracles = tuple(a.name for a in algorithms if getattr(a, "role", "main") == "oracle")
    return controls, oracles


def _figure_stems(exp: ExperimentReport, fig_dir: Path) -> dict[str, Path]:
    """File stems of the experiment's figures, unique even when two names slug alike."""
    base = plots.slug(exp.name)
    stems = {"curves": fig_dir / f"{base}_curves"}
    if exp.controls:
        stems["controls"] = fig_dir / f"{base}_controls"
    if exp.sources:
        stems["robustness"] = fig_dir / f"{base}_case-bases"
    used = {p.name for p in stems.values()}
    for a, b in exp.pairs():
        name = f"{base}_t_{plots.slug(a)}-vs-{plots.slug(b)}"
        unique, i = name, 2
        while unique in used:
            unique, i = f"{name}-{i}", i + 1
        used.add(unique)
        stems[f"t:{a}|{b}"] = fig_dir / unique
    return stems


def plot_experiment(
    exp: ExperimentReport,
    out_dir: str | Path,
    formats: Sequence[str] = plots.FORMATS,
) -> dict[str, list[Path]]:
    """Draw the experiment's figures into ``out_dir``.

    Returns ``{"curves": [...], "t:A|B": [...], ...}``: the learning curves
    (``NAME_curves.png/svg``) and one t-curve per pair
    (``NAME_t_A-vs-B.png/svg``). Pairs naming an algorithm missing from the
    results, or with fewer than 2 sessions, are skipped.
    """
    curves = stats.to_arrays(exp.results, exp.metric)
    stems = _figure_stems(exp, Path(out_dir))
    title = exp.title or exp.name
    window = exp.figure_window
    flagged = unstable_sessions(exp)
    common = dict(
        metric=exp.metric,
        episode_steps=exp.episode_steps,
        window=window,
        formats=formats,
        unstable=flagged,
    )
    figs: dict[str, list[Path]] = {}
    main = {k: v for k, v in curves.items() if k not in exp.controls} or curves
    if len(main) > plots.MAX_CURVES:  # a sweep: one readable ranking, not a tangle of curves
        figs["curves"] = plots.plot_ranking(
            main,
            stems["curves"],
            metric=exp.metric,
            direction=exp.direction,
            episode_steps=exp.episode_steps,
            formats=formats,
            unstable=flagged,
            title=f"{title}: {len(main)} algorithms ranked",
        )
    else:
        figs["curves"] = plots.plot_learning_curves(
            main, stems["curves"], title=f"{title}: learning curves", **common
        )
    if exp.controls:
        ctrl = {k: v for k, v in curves.items() if k in exp.controls or k in exp.baselines}
        figs["controls"] = plots.plot_learning_curves(
            ctrl,
            stems["controls"],
            dashed=tuple(exp.controls),
            title=f"{title}: CONTROLS (dashed; not the paper's algorithms) beside the "
            "learners without a heuristic",
            **common,
        )
    if exp.sources:
        per = per_source_curves(exp)
        if per:
            fig = plots.per_source_figure(
                per,
                metric=exp.metric,
                episode_steps=exp.episode_steps,
                window=window,
                reference={k: curves[k] for k in exp.baselines if k in curves},
                title=f"{title}: robustness over case bases",
            )
            figs["robustness"] = plots.save_figure(fig, stems["robustness"], formats)
    for a, b in exp.pairs():
        if a not in curves or b not in curves:
            continue
        if curves[a].shape[0] < 2 or curves[b].shape[0] < 2:
            continue
        figs[f"t:{a}|{b}"] = plots.plot_t_curve(
            curves[a],
            curves[b],
            stems[f"t:{a}|{b}"],
            name_a=a,
            name_b=b,
            direction=exp.direction,
            alpha=exp.alpha,
            sided=exp.sided,
            window=exp.window,
            title=f"{title}: Welch's t-test, {a} vs {b}"
            + (" (control)" if a in exp.controls or b in exp.controls else "")
            + (
                " — uses unstable sessions"
                if flagged.get(a, np.zeros(1)).any() or flagged.get(b, np.zeros(1)).any()
                else ""
            ),
            formats=formats,
        )
    return figs


def unstable_sessions(exp: ExperimentReport) -> dict[str, np.ndarray]:
    """algorithm -> boolean per session (in session order): not "stable" in the results'
    ``stability`` column; where it is not recorded, the sessions that raised a warning
    during the run (tlharl's one session warning is Q̂ growing beyond 10× the bound the
    rewards and γ allow, the test of "unstable"). Other algorithms are left out."""
    out = {}
    for algo, rows in exp.results.groupby("algorithm", sort=False):
        sessions = np.sort(pd.unique(rows["session"]))
        if "stability" in rows.columns and rows["stability"].notna().all():
            verdict = rows.groupby("session", sort=True)["stability"].first()
            out[str(algo)] = (verdict != "stable").to_numpy()
        elif exp.run_warnings.get(str(algo)):  # not recorded: the sessions that warned
            out[str(algo)] = np.isin(sessions, list(exp.run_warnings[str(algo)]))
    return out


def per_source_curves(exp: ExperimentReport) -> dict[str, dict[int, np.ndarray]]:
    """algorithm -> case-base index -> ``[session, episode]`` of the sessions that used it
    (algorithms whose sessions used several case bases; the results' ``source`` column)."""
    if "source" not in exp.results.columns:
        return {}
    out: dict[str, dict[int, np.ndarray]] = {}
    for algo, rows in exp.results.groupby("algorithm", sort=False):
        src = rows["source"]
        if src.isna().any() or (src < 0).any() or src.nunique() < 2:
            continue
        by = {}
        for k, sub in rows.groupby("source", sort=True):
            by[int(k)] = stats.to_arrays(sub, exp.metric)[str(algo)]
        out[str(algo)] = by
    return out


# ---------------------------------------------------------------- document model

# A document is a list of blocks, rendered twice (Markdown, HTML):
#   ("h", level, text) | ("p", text) | ("table", header, rows) | ("img", src, alt)


def _existing_figures(
    exp: ExperimentReport, fig_dir: Path, formats: Sequence[str]
) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    for key, s in _figure_stems(exp, fig_dir).items():
        paths = [s.with_name(s.name + "." + f) for f in formats]
        paths = [p for p in paths if p.exists()]
        if paths:
            out[key] = paths
    return out


def load_experiment_dir(directory: str | Path, *, window: int | None = None) -> ExperimentReport:
    """An :class:`ExperimentReport` from one stored experiment folder."""
    directory = Path(directory)
    spec = read_spec(directory)
    results = read_results(directory)
    meta = read_meta(directory)
    # every algorithm on the spec's grid, checked before anything is drawn
    cells = results.groupby("algorithm", sort=False).size()
    expected = {a.name: spec.sessions * spec.episodes for a in spec.algorithms}
    for name, count in expected.items():
        if int(cells.get(name, 0)) != count:
            raise FileFormatError(
                f"{directory}: results hold {int(cells.get(name, 0))} rows of {name!r}, the spec "
                f"needs {count} ({spec.sessions} sessions x {spec.episodes} episodes)"
            )
    exp = experiment_from_spec(spec, results, runtime_s=stored_runtime(meta), window=window)
    env = _target_env(spec)
    action_names, cap = _kernel_facts(meta, env)
    extra: dict[str, Any] = {}
    if exp.episode_steps is None and cap is not None:
        extra["episode_steps"] = cap
    extra["diagnostics"] = tuple(
        load_diagnostics(directory, spec, results, action_names, exp.oracles, env)
    )
    extra["source_records"] = read_sources_index(directory)
    seeds = stored_seeds(directory, spec)
    if seeds:
        extra["seeds"] = seeds
    extra["run_warnings"] = _run_warnings(meta)
    return replace(exp, **extra)


def _run_warnings(meta: Mapping[str, Any]) -> dict[str, dict[int, tuple[str, ...]]]:
    """The units' warnings recorded in ``meta.json``'s runs (malformed entries skipped)."""
    out: dict[str, dict[int, tuple[str, ...]]] = {}
    for run in meta.get("runs", []) or []:
        found = run.get("warnings") if isinstance(run, Mapping) else None
        if not isinstance(found, Mapping):
            continue
        for name, by in found.items():
            if not isinstance(by, Mapping):
                continue
            for session, messages in by.items():
                if str(session).isdigit() and isinstance(messages, list):
                    out.setdefault(str(name), {})[int(session)] = tuple(str(m) for m in messages)
    return out


def _target_env(spec: Any) -> Any:
    """The experiment's environment, built from installed code only (None otherwise).

    An id of the ``module:Id`` form, or a ``features = "module:function"`` option, names
    code a received folder may have planted beside it: such an env is never built (its
    stored facts are used, and the suggestion rollout is left out). tlharl's own ids and
    registered Gymnasium ids are built from the installed packages.
    """
    from tlharl.envs.resolve import make_env

    options = dict(spec.env.options)
    if ":" in spec.env.id or "features" in options:
        return None
    try:
        return make_env(spec.env.id, **options)
    except (TlharlError, TypeError, ValueError, OSError):
        return None


def _kernel_facts(meta: Mapping[str, Any], env: Any) -> tuple[tuple[str, ...] | None, int | None]:
    """The environment's action names and episode limit: as the run stored them in
    ``meta.json``, else from ``env``'s kernel, else a Gymnasium env's names where it has
    them (:func:`tlharl.envs.describe.action_names`; None, None when none tells)."""
    from tlharl.envs.describe import action_names
    from tlharl.envs.resolve import kernel_of

    stored = meta.get("env")
    if isinstance(stored, Mapping):
        raw = stored.get("action_names")
        names = (
            tuple(str(n) for n in raw)
            if isinstance(raw, list) and raw and all(isinstance(n, str) for n in raw)
            else None
        )
        cap = stored.get("max_steps")
        return names, cap if isinstance(cap, int) and not isinstance(
            cap, bool
        ) and cap > 0 else None
    kernel = None if env is None else kernel_of(env)
    if kernel is None:
        return (None if env is None else action_names(env)), None
    names = tuple(str(n) for n in getattr(kernel, "action_names", ()) or ()) or None
    cap = getattr(kernel, "max_steps", None)
    return names, int(cap) if isinstance(cap, int | np.integer) and cap > 0 else None
