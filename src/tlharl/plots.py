"""Figures of an experiment: learning curves and Welch-t curves, PNG and SVG.

Two kinds of figure, after the paper (Bianchi et al. 2017):

* learning curves (Figs. 3, 7, 9): the mean over sessions per episode with a
  confidence band, one line per algorithm, optionally smoothed by a trailing
  moving average (:func:`tlharl.stats.moving_average`);
* t-statistic curves (Figs. 4, 8, 10): Welch's T of Eq. 8 per episode,
  oriented so that positive means "A better than B", with the critical value
  at the chosen significance drawn dotted (the paper's dotted line; two-sided
  by default, see :mod:`tlharl.stats`).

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
from tlharl.errors import ConfigError
from tlharl.files import atomic_file

__all__ = [
    "FORMATS",
    "METRIC_LABELS",
    "learning_curve_figure",
    "metric_label",
    "plot_learning_curves",
    "plot_t_curve",
    "save_figure",
    "slug",
    "t_curve_figure",
]

#: Accepted output formats.
FORMATS = ("png", "svg")

#: What each metric means on a figure's y axis (docs/architecture.md, contract 2).
METRIC_LABELS = {
    "goals": "goals per episode",
    "steps": "steps to reach the goal",
    "return": "return per episode",
    "events": "events per episode (end stops, falls …)",
    "terminated": "share of episodes ending in an absorbing state",
    "max_delta_q": "largest |ΔQ| in the episode",
}


def metric_label(metric: str, episode_steps: int | None = None) -> str:
    """The y-axis label of ``metric``: "goals per episode (3,000 steps)" …

    ``episode_steps`` (the episode length, Sect. 5.1: 3,000 steps) is added to
    the ``goals`` label, where it says what an episode is.
    """
    label = METRIC_LABELS.get(metric, metric)
    if metric == "goals" and episode_steps is not None:
        label = f"{label} ({int(episode_steps):,} steps)"
    return label


def slug(text: str) -> str:
    """A file-name-safe version of ``text`` ("TLHAQ(λ) vs Q(λ)" -> "tlhaq-l-vs-q-l")."""
    s = re.sub(r"[^a-z0-9]+", "-", text.lower().replace("λ", "l")).strip("-")
    return s or "figure"


def _check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    if isinstance(formats, str):
        formats = (formats,)
    out = tuple(formats)
    if not out or any(f not in FORMATS for f in out):
        raise ConfigError(f"formats must be a non-empty subset of {list(FORMATS)}, got {formats!r}")
    return out


def _new_figure(width: float = 7.0, height: float = 4.2) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width, height), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.grid(True, alpha=0.3)
    return fig, ax


def _wrap(title: str, width: int = 78) -> str:
    """A long title broken into lines that fit the figure's width."""
    return "\n".join(textwrap.wrap(title, width)) or title


def save_figure(fig: Figure, stem: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``fig`` to ``stem.png`` / ``stem.svg`` atomically; return the paths."""
    formats = _check_formats(formats)
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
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
) -> Figure:
    """The learning-curve figure (Figs. 3, 7, 9) of ``curves``.

    ``curves`` maps an algorithm's label to its ``[session, episode]`` array
    of ``metric``. One line per algorithm (the mean over sessions, after the
    optional moving average ``window``) with a shaded ``confidence`` band
    (``band="t"`` or ``"bootstrap"`` with ``rng``; ``confidence=None`` draws
    no band). Episodes are numbered from 1 on the x axis.
    """
    if not curves:
        raise ConfigError("curves must hold at least one algorithm")
    fig, ax = _new_figure()
    n_sessions = []
    for i, (name, x) in enumerate(curves.items()):
        color = f"C{i % 10}"
        if confidence is None:
            b = stats.t_band(x, window=window)
            low = high = None
        else:
            b = stats.mean_band(x, confidence, band, window, rng)
            low, high = b.low, b.high
        episodes = np.arange(1, b.mean.size + 1)
        ax.plot(episodes, b.mean, color=color, lw=1.6, label=f"{name} (n = {b.n})")
        if low is not None and np.isfinite(low).any():
            ax.fill_between(episodes, low, high, color=color, alpha=0.2, lw=0)
        n_sessions.append(b.n)
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel or metric_label(metric, episode_steps))
    note = []
    if confidence is not None:
        kind = "t-interval" if band == "t" else "bootstrap"
        note.append(f"band: {confidence:.0%} CI of the mean ({kind})")
    if window and window > 1:
        note.append(f"moving average over {window} episodes")
    sessions = ", ".join(sorted({str(n) for n in n_sessions}))
    head = title or f"Learning curves: mean of {sessions} sessions"
    ax.set_title(_wrap(head) + ("\n" + "; ".join(note) if note else ""), fontsize=10)
    ax.legend(loc="best", fontsize=9)
    return fig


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
    if direction not in ("higher", "lower"):
        raise ConfigError(f"direction must be 'higher' or 'lower', got {direction!r}")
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
        episodes, crit, color="k", ls=":", lw=1.4,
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
    ax.legend(loc="best", fontsize=9)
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
