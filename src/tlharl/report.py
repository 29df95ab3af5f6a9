"""The report of a reproduction: Markdown and HTML with figures, parameters and claims.

For every experiment the report shows the learning curves and Welch-t curves
(:mod:`tlharl.plots`), a summary of the measured metric per algorithm, every
parameter of the spec, the seeds, the runtime, and a table that sets each of
the paper's claims beside what this run measured, for example

    TLHAQL better than HAQL — paper: from episode 50 — here: from episode 37,
    p < 0.01 (two-sided) at every episode from 37 on — supported

The measured side is computed from the results by :func:`evaluate_claim`,
never typed in; the claims themselves are data (:class:`Claim`, kept in the
experiment presets). The HTML is generated from the same content as the
Markdown, uses no network resource (inline CSS) and refers to the figures
by relative paths. Every file is written atomically (temporary file +
``os.replace``).
"""

from __future__ import annotations

import html
import math
import os
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from tlharl import plots, stats
from tlharl.errors import ConfigError
from tlharl.files import write_text
from tlharl.rng import session_seed

__all__ = [
    "CLAIM_KINDS",
    "Claim",
    "ClaimResult",
    "ExperimentReport",
    "ReportFiles",
    "claims_table",
    "evaluate_claim",
    "experiment_dirs",
    "experiment_from_spec",
    "load_experiment_dir",
    "plot_dir",
    "plot_experiment",
    "render_html",
    "render_markdown",
    "report_dir",
    "write_report",
]

#: The kinds of claim :func:`evaluate_claim` can measure (episodes are 1-based):
#: ``better_from``: A is significantly better than B at every episode from N to
#: the last (Sect. 5.1, "better than HAQL from the 50th episode onwards");
#: ``better_up_to``: the end N of the stretch of significance that opens the run
#: (gaps of at most ``stats.UP_TO_MAX_GAP`` episodes, ending before B is ever
#: significantly better; Sect. 5.2, "statistically superior … up to the 200th episode");
#: ``better_throughout_first``: A is significantly better at every one of the
#: first N episodes.
CLAIM_KINDS = ("better_from", "better_up_to", "better_throughout_first")

_KIND_TEXT = {
    "better_from": "from episode {n} on",
    "better_up_to": "up to episode {n}",
    "better_throughout_first": "throughout the first {n} episodes",
}


# ---------------------------------------------------------------- claims


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims about two algorithms, as data.

    Build from a preset's ``[[claims]]`` table with ``Claim(**table)``.

    Attributes:
        a: the algorithm claimed better (its label in the results).
        b: the algorithm it is compared with.
        kind: one of :data:`CLAIM_KINDS`.
        paper_episode: the episode number the paper gives (1-based: "the 50th episode").
        text: the paper's words, quoted.
        figure: where the paper shows it ("Fig. 4b").
        metric: the results column compared; ``None``: the experiment's metric.
        direction: ``"higher"`` or ``"lower"`` is better; ``None``: the experiment's.
        experiment: the experiment's name; ``None``: the experiment it is listed in.
    """

    a: str
    b: str
    kind: str
    paper_episode: int
    text: str = ""
    figure: str = ""
    metric: str | None = None
    direction: str | None = None
    experiment: str | None = None

    def __post_init__(self) -> None:
        for name in ("a", "b"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v:
                raise ConfigError(f"claim {name} must be a non-empty algorithm name, got {v!r}")
        if self.a == self.b:
            raise ConfigError(f"claim a and b must differ, both are {self.a!r}")
        if self.kind not in CLAIM_KINDS:
            raise ConfigError(f"claim kind must be one of {list(CLAIM_KINDS)}, got {self.kind!r}")
        pe = self.paper_episode
        if isinstance(pe, bool) or not isinstance(pe, int | np.integer) or pe < 1:
            raise ConfigError(f"claim paper_episode must be an integer >= 1, got {pe!r}")
        if self.direction not in (None, "higher", "lower"):
            raise ConfigError(
                f"claim direction must be 'higher', 'lower' or None, got {self.direction!r}"
            )
        for name in ("text", "figure"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(f"claim {name} must be a string")

    def resolved(self, metric: str, direction: str, experiment: str) -> Claim:
        """A copy with ``metric``, ``direction`` and ``experiment`` filled where unset."""
        return replace(
            self,
            metric=self.metric or metric,
            direction=self.direction or direction,
            experiment=self.experiment or experiment,
        )

    @property
    def paper_text(self) -> str:
        """The claim in short words: "TLHAQL better than HAQL from episode 50 on"."""
        return f"{self.a} better than {self.b} " + _KIND_TEXT[self.kind].format(
            n=self.paper_episode
        )


Verdict = Literal["supported", "weaker", "not observed", "not computable"]


@dataclass(frozen=True)
class ClaimResult:
    """What this run measured for a :class:`Claim`.

    Attributes:
        claim: the claim (metric, direction and experiment resolved).
        measured_episode: the measured counterpart of ``claim.paper_episode``
            (1-based), ``None`` when not observed.
        verdict: ``"supported"`` — observed at least as strongly as the paper
            says (from an episode no later than the paper's, or up to / for an
            episode no earlier); ``"weaker"`` — observed, less strongly;
            ``"not observed"``; ``"not computable"`` (an algorithm or the
            metric is missing, or fewer than 2 sessions).
        p_max: the largest p-value over the episodes the measurement covers
            (from N on; episode N; episodes 1…N), ``None`` when not observed.
        n_significant: episodes where A is significantly better than B.
        n_reversed: episodes where B is significantly better than A.
        n_episodes: episodes compared.
        alpha, sided, window: the test's settings.
        detail: one sentence in words (also the reason when not computable).
    """

    claim: Claim
    measured_episode: int | None
    verdict: Verdict
    p_max: float | None
    n_significant: int
    n_reversed: int
    n_episodes: int
    alpha: float
    sided: str
    window: int | None
    detail: str

    @property
    def measured_text(self) -> str:
        """"from episode 37 on, p < 0.01" or "not observed"."""
        if self.measured_episode is None:
            return self.verdict
        where = _KIND_TEXT[self.claim.kind].format(n=self.measured_episode)
        return f"{where}, p < {self.alpha:g}"


def _pick_curves(results: Any, metric: str) -> dict[str, np.ndarray]:
    if isinstance(results, pd.DataFrame):
        return stats.to_arrays(results, metric)
    return stats.as_curves(results, metric)


def evaluate_claim(
    claim: Claim,
    results: pd.DataFrame | Mapping[str, Any],
    *,
    alpha: float = 0.01,
    sided: str = "two",
    window: int | None = None,
) -> ClaimResult:
    """Measure ``claim`` on ``results`` with Welch's t per episode (Eq. 8).

    ``results`` is a results table (one row per algorithm, session, episode),
    a mapping algorithm -> ``[session, episode]`` array of the claim's metric,
    or algorithm -> {metric: array}. The claim needs ``metric`` and
    ``direction`` (see :meth:`Claim.resolved`). An episode counts as "A
    better" when Welch's T in A's favour exceeds :func:`tlharl.stats.critical_value`
    at ``alpha`` (``sided``, two-sided by default), after the optional moving
    average ``window``.
    """
    if not isinstance(claim, Claim):
        raise ConfigError(f"claim must be a tlharl.report.Claim, got {type(claim).__name__}")
    if claim.metric is None or claim.direction is None:
        raise ConfigError("claim metric and direction must be set (use Claim.resolved)")
    alpha = stats._check_alpha(alpha)
    sided = stats._check_sided(sided)

    def not_computable(reason: str, n_episodes: int = 0) -> ClaimResult:
        return ClaimResult(claim, None, "not computable", None, 0, 0, n_episodes, alpha, sided,
                           window, reason)

    try:
        curves = _pick_curves(results, claim.metric)
    except ConfigError as exc:
        return not_computable(str(exc))
    for name in (claim.a, claim.b):
        if name not in curves:
            return not_computable(
                f"algorithm {name!r} is not in the results (present: {', '.join(curves)})"
            )
    a, b = curves[claim.a], curves[claim.b]
    if a.shape[0] < 2 or b.shape[0] < 2:
        return not_computable("Welch's t needs >= 2 sessions of each algorithm", a.shape[1])
    if a.shape[1] != b.shape[1]:
        return not_computable(
            f"{claim.a} has {a.shape[1]} episodes, {claim.b} has {b.shape[1]}", 0
        )
    # Orient the test so that "higher" always means "A better".
    w = stats.welch(a, b, window) if claim.direction == "higher" else stats.welch(b, a, window)
    better = stats.significant(w, alpha, sided, "higher")
    worse = stats.significant(w, alpha, sided, "lower")
    p = w.p_two if sided == "two" else w.p_greater
    n = int(w.t.size)

    if claim.kind == "better_from":
        idx = stats.better_from(better)
        measured = None if idx is None else idx + 1
        covered = slice(idx, None) if idx is not None else None
        supported = measured is not None and measured <= claim.paper_episode
    elif claim.kind == "better_up_to":
        idx = stats.better_up_to(better, worse)
        measured = None if idx is None else idx + 1
        covered = slice(idx, idx + 1) if idx is not None else None
        supported = measured is not None and measured >= claim.paper_episode
    else:  # better_throughout_first
        count = stats.better_throughout_first(better)
        measured = count or None
        covered = slice(0, count) if count else None
        supported = measured is not None and measured >= claim.paper_episode

    p_max = float(np.max(p[covered])) if covered is not None else None
    if measured is None:
        verdict: Verdict = "not observed"
    else:
        verdict = "supported" if supported else "weaker"
    side = "two-sided" if sided == "two" else "one-sided"
    sig = int(better.sum())
    detail = (
        f"{claim.a} significantly better than {claim.b} ({claim.metric}, "
        f"{claim.direction} is better; Welch's t, {side}, alpha = {alpha:g}) "
        f"in {sig} of {n} episodes"
    )
    if measured is not None:
        detail += "; " + _KIND_TEXT[claim.kind].format(n=measured)
        if claim.kind == "better_up_to":
            detail += f" (significant in {int(better[:measured].sum())} of episodes 1–{measured})"
        detail += f", largest p there {p_max:.2g}"
    if worse.any():
        detail += f"; {claim.b} significantly better in {int(worse.sum())} episodes"
    if window and window > 1:
        detail += f"; moving average over {window} episodes"
    return ClaimResult(claim, measured, verdict, p_max, sig, int(worse.sum()), n, alpha, sided,
                       window, detail)


# ---------------------------------------------------------------- experiments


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
        episode_steps: steps per episode, for the "goals per episode (N steps)" label.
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

    def __post_init__(self) -> None:
        if self.direction not in ("higher", "lower"):
            raise ConfigError(f"direction must be 'higher' or 'lower', got {self.direction!r}")
        stats._check_alpha(self.alpha)
        stats._check_sided(self.sided)
        stats._check_window(self.window)
        if not isinstance(self.results, pd.DataFrame):
            raise ConfigError("results must be a pandas DataFrame")

    def resolved_claims(self) -> list[Claim]:
        return [c.resolved(self.metric, self.direction, self.name) for c in self.claims]

    def pairs(self) -> list[tuple[str, str]]:
        if self.comparisons:
            return [tuple(p) for p in self.comparisons]
        out: list[tuple[str, str]] = []
        for c in self.claims:
            if (c.a, c.b) not in out:
                out.append((c.a, c.b))
        return out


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
    limits = {
        getattr(a, "params", {}).get("max_steps") for a in getattr(spec, "algorithms", ())
    }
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
    )


def _figure_stems(exp: ExperimentReport, fig_dir: Path) -> dict[str, Path]:
    """File stems of the experiment's figures, unique even when two names slug alike."""
    base = plots.slug(exp.name)
    stems = {"curves": fig_dir / f"{base}_curves"}
    used = {stems["curves"].name}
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
    figs: dict[str, list[Path]] = {}
    figs["curves"] = plots.plot_learning_curves(
        curves,
        stems["curves"],
        metric=exp.metric,
        title=f"{title}: learning curves",
        episode_steps=exp.episode_steps,
        window=exp.window,
        formats=formats,
    )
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
            title=f"{title}: Welch's t-test, {a} vs {b}",
            formats=formats,
        )
    return figs


# ---------------------------------------------------------------- document model

# A document is a list of blocks, rendered twice (Markdown, HTML):
#   ("h", level, text) | ("p", text) | ("table", header, rows) | ("img", src, alt)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping) and v:
            out.extend(_flatten(v, key))
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            for i, x in enumerate(v):
                label = x.get("name") if isinstance(x.get("name"), str) else str(i)
                out.extend(_flatten(x, f"{key}[{label}]"))
        else:
            out.append((key, _fmt_value(v)))
    return out


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}" if math.isfinite(v) else str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{}" if not v else ", ".join(f"{k} = {_fmt_value(x)}" for k, x in v.items())
    if v is None:
        return "none"
    return str(v)


def _fmt_num(x: float) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"


def _fmt_time(seconds: float | None) -> str:
    if seconds is None:
        return "not recorded"
    if seconds < 120:
        return f"{seconds:.1f} s"
    return f"{seconds / 60:.1f} min ({seconds:.0f} s)"


def _summary_rows(exp: ExperimentReport) -> tuple[list[str], list[list[str]]]:
    curves = stats.to_arrays(exp.results, exp.metric)
    header = ["algorithm", "sessions", "episodes", f"mean {exp.metric}, first 10 %",
              f"mean {exp.metric}, last 10 %", f"mean {exp.metric}, all"]
    rows = []
    for name, x in curves.items():
        k = max(1, x.shape[1] // 10)
        rows.append([name, str(x.shape[0]), str(x.shape[1]), _fmt_num(float(x[:, :k].mean())),
                     _fmt_num(float(x[:, -k:].mean())), _fmt_num(float(x.mean()))])
    return header, rows


def claims_table(results: Sequence[ClaimResult]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the claims table (paper beside this run)."""
    header = ["figure", "claim", "paper", "here", "verdict", "details"]
    rows = []
    for r in results:
        c = r.claim
        rows.append([
            c.figure or "",
            f"{c.a} better than {c.b} ({c.metric}, {c.direction} is better)",
            _KIND_TEXT[c.kind].format(n=c.paper_episode)
            + (f" — “{c.text}”" if c.text else ""),
            r.measured_text,
            r.verdict,
            r.detail,
        ])
    return header, rows


def _seed_rows(exp: ExperimentReport) -> tuple[list[str], list[list[str]]] | None:
    if exp.seeds:
        header = ["label", "seeds"]
        return header, [[k, ", ".join(str(int(s)) for s in v)] for k, v in exp.seeds.items()]
    if exp.base_seed is None:
        return None
    sessions = sorted(int(s) for s in pd.unique(exp.results["session"]))
    header = ["session", "seed = session_seed(base, session)"]
    return header, [[str(s), str(session_seed(int(exp.base_seed), s))] for s in sessions]


def _versions() -> list[list[str]]:
    import matplotlib
    import scipy

    import tlharl

    return [
        ["tlharl", tlharl.__version__],
        ["Python", platform.python_version()],
        ["numpy", np.__version__],
        ["scipy", scipy.__version__],
        ["pandas", pd.__version__],
        ["matplotlib", matplotlib.__version__],
        ["platform", platform.platform()],
    ]


def _document(
    title: str,
    exps: Sequence[ExperimentReport],
    figures: Mapping[str, Mapping[str, list[Path]]],
    claim_results: Mapping[str, list[ClaimResult]],
    rel_root: Path,
    runtime_s: float | None,
    notes: Sequence[str],
) -> list[tuple]:
    doc: list[tuple] = [("h", 1, title)]
    doc.append(("p", "Reproduction of Bianchi et al., “Transfer Learning Heuristically "
                     "Accelerated Algorithm: a Case Study with Real Robots” (J. Intell. Robot. "
                     "Syst., 2017) with tlharl. Every number below is computed from the stored "
                     "results of this run."))
    for note in notes:
        doc.append(("p", note))
    total = runtime_s if runtime_s is not None else (
        sum(e.runtime_s for e in exps) if exps and all(e.runtime_s is not None for e in exps)
        else None
    )
    info = [
        ["experiments", ", ".join(e.name for e in exps)],
        ["total runtime", _fmt_time(total)],
        *_versions(),
    ]
    doc.append(("table", ["item", "value"], info))
    all_claims = [r for e in exps for r in claim_results.get(e.name, [])]
    if all_claims:
        doc.append(("h", 2, "The paper's claims and this run"))
        sided = {r.sided for r in all_claims}
        doc.append(("p", "An episode counts as “A better than B” when Welch's T (Eq. 8) in A's "
                         "favour exceeds the critical value of Student's t at the "
                         "Welch–Satterthwaite degrees of freedom "
                         f"({' / '.join(sorted(s + '-sided' for s in sided))} at the "
                         "significance shown). “supported”: observed at least as strongly as "
                         "the paper states; “weaker”: observed less strongly; episodes are "
                         "numbered from 1."))
        header, rows = claims_table(all_claims)
        # the overview leaves out the details column; each experiment's section has it
        doc.append(("table", ["experiment", *header[:-1]],
                    [[r.claim.experiment or "", *row[:-1]]
                     for r, row in zip(all_claims, rows, strict=True)]))
    for exp in exps:
        doc.append(("h", 2, f"{exp.title or exp.name} ({exp.name})" if exp.title else exp.name))
        if exp.description:
            doc.append(("p", exp.description))
        label = plots.metric_label(exp.metric, exp.episode_steps)
        doc.append(("p", f"Metric: {exp.metric} — {label}; "
                         f"{exp.direction} is better. Runtime: {_fmt_time(exp.runtime_s)}. "
                         f"Significance level {exp.alpha:g}, "
                         f"{'two' if exp.sided == 'two' else 'one'}-sided"
                         + (f"; moving average over {exp.window} episodes" if exp.window
                            and exp.window > 1 else "") + "."))
        header, rows = _summary_rows(exp)
        doc.append(("table", header, rows))
        figs = figures.get(exp.name, {})
        for key, paths in figs.items():
            png = [p for p in paths if p.suffix == ".png"] or paths
            rel = os.path.relpath(png[0], rel_root).replace(os.sep, "/")
            if key == "curves":
                alt = f"{exp.name}: learning curves of {exp.metric}"
            else:
                a, b = key[2:].split("|", 1)
                alt = f"{exp.name}: Welch's t, {a} vs {b}"
            doc.append(("img", rel, alt))
        if claim_results.get(exp.name):
            doc.append(("h", 3, "Claims"))
            header, rows = claims_table(claim_results[exp.name])
            doc.append(("table", header, rows))
        if exp.parameters:
            doc.append(("h", 3, "Parameters"))
            doc.append(("table", ["parameter", "value"],
                        [list(kv) for kv in _flatten(exp.parameters)]))
        seeds = _seed_rows(exp)
        if seeds is not None:
            doc.append(("h", 3, "Seeds"))
            doc.append(("p", f"Base seed: {exp.base_seed}." if exp.base_seed is not None else ""))
            doc.append(("table", *seeds))
    return doc


def _md_cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Sequence[tuple]) -> str:
    """Render a block list as Markdown."""
    out: list[str] = []
    for block in doc:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2])
        elif kind == "p":
            if block[1]:
                out.append(block[1])
            else:
                continue
        elif kind == "table":
            header, rows = block[1], block[2]
            out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
            out.append("|" + "|".join(" --- " for _ in header) + "|")
            out.extend("| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows)
        elif kind == "img":
            out.append(f"![{_md_cell(block[2])}]({block[1]})")
        out.append("")
    return "\n".join(out)


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
img { max-width: 100%; display: block; margin: 0.8em 0; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
"""


def render_html(doc: Sequence[tuple]) -> str:
    """Render the same block list as a standalone HTML page (no external resource)."""
    esc = html.escape
    title = next((b[2] for b in doc if b[0] == "h"), "tlharl report")
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{esc(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>"]
    for block in doc:
        kind = block[0]
        if kind == "h":
            out.append(f"<h{block[1]}>{esc(block[2])}</h{block[1]}>")
        elif kind == "p":
            if block[1]:
                out.append(f"<p>{esc(block[1])}</p>")
        elif kind == "table":
            out.append("<table>")
            out.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in block[1]) + "</tr>")
            for row in block[2]:
                out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>")
            out.append("</table>")
        elif kind == "img":
            out.append(f'<img src="{esc(block[1], quote=True)}" alt="{esc(block[2], quote=True)}">')
    out += ["</body>", "</html>", ""]
    return "\n".join(out)


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, text)


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`write_report` wrote, and the claims it evaluated."""

    markdown: Path
    html: Path
    figures: list[Path]
    claims: list[ClaimResult]


def write_report(
    out_dir: str | Path,
    experiments: Sequence[ExperimentReport],
    *,
    title: str = "tlharl: reproduction of Bianchi et al. 2017",
    runtime_s: float | None = None,
    figures_dir: str = "figures",
    formats: Sequence[str] = plots.FORMATS,
    draw: bool = True,
    notes: Sequence[str] = (),
    stem: str = "report",
) -> ReportFiles:
    """Write ``report.md`` and ``report.html`` (and the figures) into ``out_dir``.

    Figures go to ``out_dir/figures_dir`` (redrawn unless ``draw`` is False,
    in which case existing files of the expected names are referenced). The
    claims of every experiment are evaluated with :func:`evaluate_claim` at
    the experiment's significance, sidedness and window.
    """
    if not experiments:
        raise ConfigError("experiments must hold at least one ExperimentReport")
    names = [e.name for e in experiments]
    if len(set(names)) != len(names):
        raise ConfigError(f"experiment names must be unique, got {names}")
    out_dir = Path(out_dir)
    fig_dir = out_dir / figures_dir
    figures: dict[str, dict[str, list[Path]]] = {}
    claim_results: dict[str, list[ClaimResult]] = {}
    for exp in experiments:
        if draw:
            figures[exp.name] = plot_experiment(exp, fig_dir, formats)
        else:
            figures[exp.name] = _existing_figures(exp, fig_dir, formats)
        claim_results[exp.name] = [
            evaluate_claim(c, exp.results, alpha=exp.alpha, sided=exp.sided, window=exp.window)
            for c in exp.resolved_claims()
        ]
    doc = _document(title, experiments, figures, claim_results, out_dir, runtime_s, notes)
    md_path, html_path = out_dir / f"{stem}.md", out_dir / f"{stem}.html"
    _write_text(md_path, render_markdown(doc))
    _write_text(html_path, render_html(doc))
    return ReportFiles(
        markdown=md_path,
        html=html_path,
        figures=[p for f in figures.values() for ps in f.values() for p in ps],
        claims=[r for e in experiments for r in claim_results[e.name]],
    )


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


# ---------------------------------------------------------------- stored results
# The logic of `tlharl plot DIR` and `tlharl report DIR`: DIR is one experiment
# folder of tlharl.experiments.store (it holds spec.json) or a folder whose
# sub-folders are such experiment folders (the layout of `tlharl reproduce --out DIR`).


def experiment_dirs(directory: str | Path) -> list[Path]:
    """The experiment folders in ``directory``: itself, or its sub-folders holding results
    (sub-folders of runs that have not finished yet are passed over).

    Raises:
        FileFormatError: ``directory`` is no folder or holds no experiment folder.
    """
    from tlharl.errors import FileFormatError
    from tlharl.experiments.store import RESULTS_FILE, SPEC_FILE

    directory = Path(directory)
    if not directory.is_dir():
        raise FileFormatError(f"{directory}: no such folder")
    if (directory / SPEC_FILE).is_file():
        return [directory]
    subs = sorted(p for p in directory.iterdir() if p.is_dir() and (p / SPEC_FILE).is_file()
                  and (p / RESULTS_FILE).is_file())  # an unfinished run has no results yet
    if not subs:
        raise FileFormatError(
            f"{directory}: no tlharl results here ({SPEC_FILE} neither in it nor in a sub-folder)"
        )
    return subs


def _stored_seeds(directory: Path, spec: Any) -> dict[str, list[int]] | None:
    """Seeds recorded in the unit files' metadata, per algorithm (None if unreadable)."""
    import pyarrow.parquet as pq

    from tlharl.experiments.store import UNITS_DIR

    names = [a.name for a in spec.algorithms]
    found: dict[str, dict[int, int]] = {}
    for path in sorted((directory / UNITS_DIR).glob("*.parquet")):
        try:
            kv = pq.read_metadata(path).metadata or {}
            a, s = (int(v) for v in kv[b"tlharl.unit"].decode().split("/"))
            seed = int(kv[b"tlharl.seed"].decode())
        except Exception:  # a damaged unit file only loses its seed in the report
            continue
        if 0 <= a < len(names):
            found.setdefault(names[a], {})[s] = seed
    if not found:
        return None
    per_algo = {k: [v[s] for s in sorted(v)] for k, v in found.items()}
    distinct = {tuple(v) for v in per_algo.values()}
    if len(distinct) == 1 and len(per_algo) == len(names):
        return {"every algorithm (sessions 0, 1, …)": list(next(iter(distinct)))}
    return {f"{k} (sessions 0, 1, …)": v for k, v in per_algo.items()}


def _stored_runtime(meta: Mapping[str, Any]) -> float | None:
    total = 0.0
    seen = False
    for run in meta.get("runs", []) or []:
        if not isinstance(run, Mapping):
            continue
        for key in ("seconds", "runtime_s", "wall_s", "elapsed_s"):
            v = run.get(key)
            if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
                total += float(v)
                seen = True
                break
    return total if seen else None


def load_experiment_dir(directory: str | Path, *, window: int | None = None) -> ExperimentReport:
    """An :class:`ExperimentReport` from one stored experiment folder."""
    from tlharl.errors import FileFormatError
    from tlharl.experiments.store import read_meta, read_results, read_spec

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
    exp = experiment_from_spec(spec, results, runtime_s=_stored_runtime(meta), window=window)
    seeds = _stored_seeds(directory, spec)
    return replace(exp, seeds=seeds) if seeds else exp


def plot_dir(
    directory: str | Path,
    *,
    window: int | None = None,
    formats: Sequence[str] = plots.FORMATS,
    figures_dir: str = "figures",
) -> list[Path]:
    """Redraw the figures of every experiment in ``directory`` into ``directory/figures``."""
    directory = Path(directory)
    exps = [load_experiment_dir(d, window=window) for d in experiment_dirs(directory)]
    out: list[Path] = []
    for exp in exps:  # all loaded and checked first: a bad folder draws nothing
        figs = plot_experiment(exp, directory / figures_dir, formats)
        out.extend(p for ps in figs.values() for p in ps)
    return out


def report_dir(
    directory: str | Path,
    *,
    window: int | None = None,
    formats: Sequence[str] = plots.FORMATS,
) -> ReportFiles:
    """Write ``report.md``/``report.html`` (and figures) for the results in ``directory``."""
    directory = Path(directory)
    exps = [load_experiment_dir(d, window=window) for d in experiment_dirs(directory)]
    return write_report(directory, exps, formats=formats)
