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

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from tlharl import plots
from tlharl.claims import ClaimResult, evaluate_claim
from tlharl.errors import ConfigError
from tlharl.experiments.results.read import experiment_dirs
from tlharl.files import check_owned, make_folders, record_owned, write_text
from tlharl.report import stability
from tlharl.report.document import _document, render_html, render_markdown
from tlharl.report.experiment import (
    ExperimentReport,
    _existing_figures,
    _figure_stems,
    experiment_from_spec,
    load_experiment_dir,
    plot_experiment,
)
from tlharl.report.summary import build_summary, render_summary, summary_json

__all__ = [
    "ExperimentReport",
    "ReportFiles",
    "experiment_from_spec",
    "load_experiment_dir",
    "plot_dir",
    "plot_experiment",
    "render_html",
    "render_markdown",
    "report_dir",
    "write_report",
]


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, text)


def _figure_paths(
    exps: Sequence[ExperimentReport], fig_dir: Path, formats: Sequence[str]
) -> list[Path]:
    """Every figure file drawing ``exps`` writes (checked before the first is drawn)."""
    return [
        stem.with_name(stem.name + "." + f)
        for exp in exps
        for stem in _figure_stems(exp, fig_dir).values()
        for f in formats
    ]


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
    title: str | None = None,
    runtime_s: float | None = None,
    figures_dir: str = "figures",
    formats: Sequence[str] = plots.FORMATS,
    draw: bool = True,
    notes: Sequence[str] = (),
    stem: str = "report",
) -> ReportFiles:
    """Write ``report.md`` and ``report.html`` (and the figures) into ``out_dir``, and
    the run's summary, ``summary.json`` and ``summary.md`` (:mod:`tlharl.report.summary`:
    the summary tables, the claim verdicts and the gains over sources).

    ``title`` ``None``: from the experiments (:func:`~tlharl.report.document.document_title`:
    the paper's reproduction only when every experiment cites the paper).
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
    md_path, html_path = out_dir / f"{stem}.md", out_dir / f"{stem}.html"
    summary_paths = [out_dir / "summary.json", out_dir / "summary.md"]
    # files already there that tlharl did not write are refused before anything is drawn
    drawn = _figure_paths(experiments, fig_dir, plots._check_formats(formats)) if draw else []
    if not out_dir.is_dir():  # a missing folder holds nothing to refuse
        make_folders(out_dir, out_dir.parent)
    check_owned(out_dir, [md_path, html_path, *summary_paths, *drawn], claim=True)
    if draw:
        make_folders(fig_dir, out_dir)
    figures: dict[str, dict[str, list[Path]]] = {}
    claim_results: dict[str, list[ClaimResult]] = {}
    for exp in experiments:
        if draw:
            figures[exp.name] = plot_experiment(exp, fig_dir, formats)
        else:
            figures[exp.name] = _existing_figures(exp, fig_dir, formats)
        claim_results[exp.name] = evaluate_claims(exp)
    doc = _document(title, experiments, figures, claim_results, out_dir, runtime_s, notes)
    _write_text(md_path, render_markdown(doc))
    _write_text(html_path, render_html(doc))
    summary = build_summary(experiments, claim_results)
    _write_text(summary_paths[0], summary_json(summary))
    _write_text(summary_paths[1], render_summary(summary))
    record_owned(
        out_dir,
        [
            md_path,
            html_path,
            *summary_paths,
            *(p for f in figures.values() for ps in f.values() for p in ps if draw),
        ],
        settled=drawn,
    )
    return ReportFiles(
        markdown=md_path,
        html=html_path,
        figures=[p for f in figures.values() for ps in f.values() for p in ps],
        claims=[r for e in experiments for r in claim_results[e.name]],
    )


def evaluate_claims(exp: ExperimentReport) -> list[ClaimResult]:
    """Every claim of ``exp`` evaluated (:func:`evaluate_claim`, paired where the sessions
    share seeds), each qualified when it uses unstable sessions."""
    from tlharl.report.sections import shared_seeds

    stab = exp.session_stability
    return [
        replace(
            evaluate_claim(
                c,
                exp.results,
                alpha=exp.alpha,
                sided=exp.sided,
                window=exp.window,
                paired=shared_seeds(exp, c.a, c.b),
            ),
            caveat=stability.caveat(stab, c.a, c.b, warned=exp.run_warnings),
        )
        for c in exp.resolved_claims()
    ]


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
    fig_dir = directory / figures_dir
    check_owned(directory, _figure_paths(exps, fig_dir, plots._check_formats(formats)), claim=True)
    make_folders(fig_dir, directory)
    out: list[Path] = []
    for exp in exps:  # all loaded and checked first: a bad folder draws nothing
        figs = plot_experiment(exp, fig_dir, formats)
        out.extend(p for ps in figs.values() for p in ps)
    record_owned(
        directory, out, settled=_figure_paths(exps, fig_dir, plots._check_formats(formats))
    )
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
