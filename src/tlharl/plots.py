"""Figures of an experiment: learning curves and Welch-t curves, PNG and SVG.

Two kinds of figure, after the paper (Bianchi et al. 2017):

* learning curves (Figs. 3, 7, 9): the mean over sessions per episode with a
  confidence band, one line per algorithm, optionally smoothed by a trailing
  moving average (:func:`tlharl.stats.moving_average`);
* t-statistic curves (Figs. 4, 8, 10): Welch's T of Eq. 8 per episode,
  oriented so that positive means "A better than B", with the critical value
  at the chosen significance drawn dotted (the paper's dotted line; two-sided
  by default, see :mod:`tlharl.stats`).

Honesty rules every figure follows: the y label says what is counted and,
for ``steps``, the episode cap when most episodes hit it ("steps per
episode, cap 1,200"); confidence bands are clipped to the range the metric
can take (no negative steps, no share above 1); long runs are smoothed by
default (:func:`default_window`, said in the title); the legend sits below
the axes, where it covers no curve.

Everything is pure: arrays in, files out, the written paths returned. Figures
are drawn on a bare :class:`matplotlib.figure.Figure` with the Agg canvas
(``pyplot`` and its global state are never touched), written atomically
(temporary file + ``os.replace``), and SVGs carry no date and a fixed hash
salt so that the same data give the same bytes.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tlharl import stats
from tlharl.directions import BETTER
from tlharl.documents import printable
from tlharl.errors import ConfigError
from tlharl.files import atomic_file
from tlharl.learn.metrics import METRIC_LABELS  # the y-axis words, from the one metrics table
from tlharl.validate import choice

__all__ = [
    "FORMATS",
    "METRIC_LABELS",
    "default_window",
    "feasible_range",
    "learning_curve_figure",
    "metric_label",
    "per_source_figure",
    "plot_learning_curves",
    "plot_t_curve",
    "save_figure",
    "slug",
    "t_curve_figure",
]

#: Accepted output formats.
FORMATS = ("png", "svg")


def metric_label(
    metric: str, episode_steps: int | None = None, capped_share: float | None = None
) -> str:
    """The y-axis label of ``metric``: "goals per episode (3,000 steps)" …

    ``episode_steps`` (the episode length or cap, Sect. 5.1: 3,000 steps) is
    added to the ``goals`` label, where it says what an episode is. For
    ``steps``, ``capped_share`` (the share of episodes that ran to the cap)
    decides the wording: "steps per episode, cap 1,200" when at least half
    did (most episodes then measure the cap, not a time to the goal),
    "steps to reach the goal (cap 1,200)" otherwise.
    """
    label = METRIC_LABELS.get(metric, metric)
    if metric == "goals" and episode_steps is not None:
        label = f"{label} ({int(episode_steps):,} steps)"
    if metric == "steps" and episode_steps is not None:
        if capped_share is not None and capped_share >= 0.5:
            label = f"steps per episode, cap {int(episode_steps):,} ({capped_share:.0%} hit it)"
        else:
            label = f"steps to reach the goal (cap {int(episode_steps):,})"
    return label


def feasible_range(metric: str, episode_steps: int | None = None) -> tuple[float, float]:
    """The values ``metric`` can take: steps in [0, cap], shares in [0, 1], counts >= 0."""
    if metric == "steps":
        return 0.0, float(episode_steps) if episode_steps else np.inf
    if metric in ("terminated", "success", "h_decided_share"):
        return 0.0, 1.0
    if metric in (
        "goals",
        "events",
        "max_delta_q",
        "max_abs_q",
        "h_decided",
        "h_tie_broken",
        "suggested_steps",
    ):
        return 0.0, np.inf
    return -np.inf, np.inf


def default_window(episodes: int) -> int | None:
    """The moving-average window of a figure when none is asked for: none below 200
    episodes, else episodes / 40 (10 for 400 episodes)."""
    return None if episodes < 200 else max(5, episodes // 40)


#: Longest slug: a longer one is cut and ends in a digest of the whole text (names stay unique).
MAX_SLUG = 60


def slug(text: str) -> str:
    """A file-name-safe version of ``text`` ("TLHAQ(λ) vs Q(λ)" -> "tlhaq-l-vs-q-l"), at most
    :data:`MAX_SLUG` characters."""
    s = re.sub(r"[^a-z0-9]+", "-", text.lower().replace("λ", "l")).strip("-")
    if len(s) > MAX_SLUG:
        import hashlib

        digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        s = s[: MAX_SLUG - 9].rstrip("-") + "-" + digest
    return s or "figure"


def _check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    if isinstance(formats, str):
        formats = (formats,)
    out = tuple(formats)
    if not out or any(f not in FORMATS for f in out):
        raise ConfigError(f"formats must be a non-empty subset of {list(FORMATS)}, got {formats!r}")
    return out


#: Characters of 8-point legend text (with its line sample) that fit one inch of figure.
LEGEND_CHARS_PER_INCH = 12.0


#: Height (inches) a figure grows by for each line of legend text beyond
#: :data:`LEGEND_FREE_LINES`, so that its axes keep their height.
LEGEND_LINE_INCH = 0.16
LEGEND_FREE_LINES = 3


def _legend_layout(fig: Figure, labels: Sequence[str]) -> tuple[list[str], int, int]:
    """The legend's labels wrapped to the figure's width, its columns (at most 3, as many
    as the longest label lets fit) and its lines of text (the tallest entry of each row)."""
    room = int(fig.get_figwidth() * LEGEND_CHARS_PER_INCH)
    wrapped = ["\n".join(textwrap.wrap(t, room - 6)) or t for t in labels]
    longest = max(len(line) for t in wrapped for line in t.split("\n"))
    ncols = max(1, min(3, len(wrapped), room // (longest + 6)))
    heights = [t.count("\n") + 1 for t in wrapped]
    lines = sum(max(heights[i : i + ncols]) for i in range(0, len(heights), ncols))
    return wrapped, ncols, lines


def _legend_below(fig: Figure, ax: Axes, *, grow: bool = False) -> None:
    """The legend below the axes (outside them: it covers no curve), in as many columns
    (at most 3) as the longest label lets fit the figure's width, long labels wrapped.

    ``grow``: make ``fig`` taller by :data:`LEGEND_LINE_INCH` per legend line beyond
    :data:`LEGEND_FREE_LINES` first, so that a long legend does not squeeze the axes and
    push the y label off the figure."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        labels, ncols, lines = _legend_layout(fig, labels)
        if grow:
            extra = LEGEND_LINE_INCH * max(0, lines - LEGEND_FREE_LINES)
            fig.set_figheight(fig.get_figheight() + extra)
        fig.legend(
            handles, labels, loc="outside lower center", fontsize=8, ncols=ncols, frameon=False
        )


def _line_style(i: int, dashed: bool) -> tuple[str, str]:
    """Colour and line style of the ``i``-th curve: the ten colours of Matplotlib's cycle,
    then the same colours dash-dotted (a control dashed), so that no two curves of one
    figure (up to :data:`MAX_CURVES`) look alike."""
    return f"C{i % 10}", "--" if dashed else ("-" if i < 10 else "-.")


def _new_figure(width: float = 7.0, height: float = 4.2) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width, height), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.grid(True, alpha=0.3)
    return fig, ax


#: Lines of a wrapped title kept (a longer title ends in an ellipsis).
MAX_TITLE_LINES = 4


def _wrap(title: str, width: int = 78) -> str:
    """A long title broken into lines that fit the figure's width (at most
    :data:`MAX_TITLE_LINES`, the last ending in "…" when text was left out)."""
    lines = textwrap.wrap(title, width, max_lines=MAX_TITLE_LINES, placeholder=" …")
    return "\n".join(lines) or title[:width]


def plain_text(text: str) -> str:
    """``text`` shown as typed: every ``$`` escaped, so Matplotlib never reads it as
    mathtext (a spec's ``$\\frac$`` would otherwise end the run in a parser error), and
    control characters replaced (:func:`tlharl.documents.printable`: no font has them)."""
    return printable(text).replace("$", r"\$")


def _as_plain_text(fig: Figure) -> None:
    """Every title, axis label and legend entry of ``fig`` drawn as plain text (no mathtext,
    control characters replaced); tick labels from strings go through :func:`plain_text`
    where they are set."""
    texts = list(fig.texts)
    for legend in fig.legends:
        texts += legend.get_texts()
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        if ax.get_legend() is not None:
            texts += ax.get_legend().get_texts()
    for text in texts:
        text.set_parse_math(False)
        text.set_text(printable(text.get_text()))


def save_figure(fig: Figure, stem: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``fig`` to ``stem.png`` / ``stem.svg`` atomically; return the paths."""
    formats = _check_formats(formats)
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    _as_plain_text(fig)
    paths = []
    for fmt in formats:
        path = stem.with_name(stem.name + "." + fmt)
        with atomic_file(path) as fh, mpl.rc_context({"svg.hashsalt": "tlharl"}):
            meta = {"Date": None} if fmt == "svg" else {"Software": None}
            fig.savefig(fh, format=fmt, metadata=meta)
        paths.append(path)
    return paths


def learning_curve_figure(
    curves: Mapping[str, np.ndarray],
    *,
    metric: str,
    ylabel: str | None = None,
    title: str | None = None,
    episode_steps: int | None = None,
    confidence: float | None = 0.95,
    band: str = "t",
    window: int | None = None,
    rng: np.random.Generator | None = None,
    bounds: tuple[float, float] | None = None,
    dashed: Sequence[str] = (),
    note: str = "",
    unstable: Mapping[str, np.ndarray] | None = None,
) -> Figure:
    """The learning-curve figure (Figs. 3, 7, 9) of ``curves``.

    ``curves`` maps an algorithm's label to its ``[session, episode]`` array
    of ``metric``. One line per algorithm (the mean over sessions, after the
    optional moving average ``window``) with a shaded ``confidence`` band
    (``band="t"`` or ``"bootstrap"`` with ``rng``; ``confidence=None`` draws
    no band), clipped to ``bounds`` (default :func:`feasible_range`).
    Algorithms named in ``dashed`` (controls) are drawn dashed. ``unstable``
    maps an algorithm to a boolean per session (Q̂ beyond 10× the bound the
    rewards and γ allow): those sessions are drawn one by one as thin dotted
    lines, and the legend counts them. Episodes are numbered from 1 on the x
    axis; the legend is below the axes.
    """
    if not curves:
        raise ConfigError("curves must hold at least one algorithm")
    lo_b, hi_b = bounds if bounds is not None else feasible_range(metric, episode_steps)
    fig, ax = _new_figure(height=4.6)
    n_sessions = []
    capped = []
    for i, (name, x) in enumerate(curves.items()):
        color, style = _line_style(i, name in dashed)
        if confidence is None:
            b = stats.t_band(x, window=window)
            low = high = None
        else:
            b = stats.mean_band(x, confidence, band, window, rng)
            low, high = np.clip(b.low, lo_b, hi_b), np.clip(b.high, lo_b, hi_b)
        episodes = np.arange(1, b.mean.size + 1)
        flagged = np.asarray((unstable or {}).get(name, np.zeros(b.n, bool)), dtype=bool)
        label = f"{name} (n = {b.n}"
        if flagged.any():
            label += f"; {int(flagged.sum())} unstable, dotted"
            for row in stats.moving_average(np.asarray(x, dtype=np.float64)[flagged], window):
                ax.plot(episodes, np.clip(row, lo_b, hi_b), color=color, lw=0.5, ls=":", alpha=0.6)
        ax.plot(
            episodes,
            b.mean,
            color=color,
            lw=1.6,
            ls=style,
            label=label + ")",
        )
        if low is not None and np.isfinite(low).any():
            ax.fill_between(episodes, low, high, color=color, alpha=0.2, lw=0)
        n_sessions.append(b.n)
        if metric == "steps" and episode_steps:
            capped.append(np.asarray(x) >= episode_steps)
    share = float(np.mean(np.concatenate([c.ravel() for c in capped]))) if capped else None
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel or metric_label(metric, episode_steps, share))
    notes = [note] if note else []
    if confidence is not None:
        kind = "t-interval" if band == "t" else "bootstrap"
        notes.append(f"band: {confidence:.0%} CI of the mean ({kind})")
    if window and window > 1:
        notes.append(f"moving average over {window} episodes")
    sessions = ", ".join(sorted({str(n) for n in n_sessions}))
    head = title or f"Learning curves: mean of {sessions} sessions"
    ax.set_title(_wrap(head) + ("\n" + "; ".join(notes) if notes else ""), fontsize=10)
    _legend_below(fig, ax, grow=True)
    return fig


def per_source_figure(
    per_source: Mapping[str, Mapping[int, np.ndarray]],
    *,
    metric: str,
    reference: Mapping[str, np.ndarray] | None = None,
    title: str,
    episode_steps: int | None = None,
    window: int | None = None,
) -> Figure:
    """Robustness over case bases: for each algorithm, one thin line per case base
    (the mean of the sessions that used it) and a thick pooled mean; ``reference``
    algorithms (no case base) as thick black-ish lines."""
    if not per_source:
        raise ConfigError("per_source must hold at least one algorithm")
    # taller with every legend line beyond three, so that the axes keep their height
    fig, ax = _new_figure(height=4.6 + 0.25 * max(0, len(per_source) + len(reference or {}) - 3))
    for i, (name, by_source) in enumerate(per_source.items()):
        color = f"C{i % 10}"
        for x in by_source.values():
            m = stats.moving_average(np.asarray(x, dtype=np.float64), window).mean(axis=0)
            ax.plot(np.arange(1, m.size + 1), m, color=color, lw=0.6, alpha=0.45)
        pooled = np.concatenate([np.asarray(x, dtype=np.float64) for x in by_source.values()])
        m = stats.moving_average(pooled, window).mean(axis=0)
        ax.plot(
            np.arange(1, m.size + 1),
            m,
            color=color,
            lw=2.0,
            label=f"{name}: pooled over {len(by_source)} case bases (thin: each)",
        )
    for j, (name, x) in enumerate((reference or {}).items()):
        m = stats.moving_average(np.asarray(x, dtype=np.float64), window).mean(axis=0)
        ax.plot(
            np.arange(1, m.size + 1),
            m,
            color=f"{0.1 + 0.25 * j:.2f}",
            lw=2.0,
            ls="--",
            label=f"{name} (no case base)",
        )
    ax.set_xlabel("episode")
    ax.set_ylabel(metric_label(metric, episode_steps))
    sub = "mean over sessions per case base" + (
        f"; moving average over {window} episodes" if window and window > 1 else ""
    )
    ax.set_title(_wrap(title) + "\n" + sub, fontsize=10)
    _legend_below(fig, ax)
    return fig


#: Above this many algorithms one figure of curves cannot be read: draw a ranking instead.
MAX_CURVES = 12


def ranking_figure(
    curves: Mapping[str, np.ndarray],
    *,
    metric: str,
    title: str,
    direction: str = "higher",
    episode_steps: int | None = None,
    confidence: float = 0.95,
    unstable: Mapping[str, np.ndarray] | None = None,
) -> Figure:
    """Many algorithms at once (a sensitivity sweep): each one's mean over its sessions
    of the per-session mean of ``metric`` over the run (the area under the learning
    curve divided by the episodes), with a ``confidence`` t-interval, best at the top."""
    if not curves:
        raise ConfigError("curves must hold at least one algorithm")
    rows = []
    for name, x in curves.items():
        band = stats.t_band(np.asarray(x, dtype=np.float64).mean(axis=1)[:, None], confidence)
        mean = float(band.mean[0])
        half = float(np.nan_to_num(band.high[0] - mean))  # one session: no interval
        flagged = int(np.sum((unstable or {}).get(name, ())))
        rows.append((mean, half, name + (f" ({flagged} unstable)" if flagged else ""), band.n))
    rows.sort(key=lambda r: r[0], reverse=direction == "higher")
    fig, ax = _new_figure(height=max(3.0, 0.16 * len(rows) + 1.4))
    y = np.arange(len(rows))[::-1]
    means = np.array([r[0] for r in rows])
    halves = np.array([r[1] for r in rows])
    ax.errorbar(means, y, xerr=halves, fmt="o", ms=3, lw=0.8, color="C0", capsize=0)
    ax.set_yticks(y, [plain_text(f"{r[2]} (n = {r[3]})") for r in rows], fontsize=6)
    ax.set_xlabel(f"mean {metric_label(metric, episode_steps)} over the run")
    ax.set_title(
        _wrap(title, 60) + f"\nbest at the top; bars: {confidence:.0%} t-interval over sessions",
        fontsize=10,
    )
    return fig


def plot_ranking(
    curves: Mapping[str, np.ndarray],
    stem: str | Path,
    *,
    metric: str,
    formats: Sequence[str] = FORMATS,
    **kwargs,
) -> list[Path]:
    """Draw :func:`ranking_figure` and write it to ``stem.{png,svg}``."""
    return save_figure(ranking_figure(curves, metric=metric, **kwargs), stem, formats)


def plot_learning_curves(
    curves: Mapping[str, np.ndarray],
    stem: str | Path,
    *,
    metric: str,
    formats: Sequence[str] = FORMATS,
    **kwargs,
) -> list[Path]:
    """Draw :func:`learning_curve_figure` and write it to ``stem.{png,svg}``."""
    fig = learning_curve_figure(curves, metric=metric, **kwargs)
    return save_figure(fig, stem, formats)


def t_curve_figure(
    a: np.ndarray,
    b: np.ndarray,
    *,
    name_a: str,
    name_b: str,
    direction: str = "higher",
    alpha: float = 0.01,
    sided: str = "two",
    window: int | None = None,
    title: str | None = None,
) -> Figure:
    """Welch's T per episode of A against B with the threshold line (Figs. 4, 8, 10).

    ``direction`` says which way is better for the metric: ``"higher"``
    (goals) plots T(A − B), ``"lower"`` (steps) plots T(B − A), so that in
    both cases a curve above the dotted threshold means "A significantly
    better than B at level ``alpha``". Episodes where T is infinite (both
    groups constant and different) are left as gaps.
    """
    choice("direction", direction, BETTER)
    w = stats.welch(a, b, window) if direction == "higher" else stats.welch(b, a, window)
    crit = stats.critical_value(w.df, alpha, sided)
    fig, ax = _new_figure()
    episodes = np.arange(1, w.t.size + 1)
    t_plot = np.where(np.isfinite(w.t), w.t, np.nan)
    if direction == "higher":
        label = f"T = (mean {name_a} − mean {name_b}) / se"
    else:
        label = f"T = (mean {name_b} − mean {name_a}) / se"
    ax.plot(episodes, t_plot, color="C0", lw=1.6, label=label)
    side = "two-sided" if sided == "two" else "one-sided"
    ax.plot(
        episodes,
        crit,
        color="k",
        ls=":",
        lw=1.4,
        label=f"threshold at {alpha * 100:g} % significance ({side})",
    )
    if sided == "two":  # the other side of the two-sided test: B significantly better
        ax.plot(episodes, -crit, color="k", ls=":", lw=1.0, alpha=0.6)
    ax.set_xlabel("episode")
    ax.set_ylabel("Welch's T (Eq. 8)")
    head = title or f"Welch's t-test: {name_a} vs {name_b}"
    sub = f"above the dotted line: {name_a} significantly better"
    if sided == "two":
        sub += f"; below the lower one: {name_b}"
    if window and window > 1:
        sub += f"; moving average over {window} episodes"
    ax.set_title(_wrap(head) + "\n" + sub, fontsize=10)
    _legend_below(fig, ax)
    return fig


def plot_t_curve(
    a: np.ndarray,
    b: np.ndarray,
    stem: str | Path,
    *,
    name_a: str,
    name_b: str,
    formats: Sequence[str] = FORMATS,
    **kwargs,
) -> list[Path]:
    """Draw :func:`t_curve_figure` and write it to ``stem.{png,svg}``."""
    fig = t_curve_figure(a, b, name_a=name_a, name_b=name_b, **kwargs)
    return save_figure(fig, stem, formats)
