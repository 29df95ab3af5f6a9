"""The legend below a figure stays inside it however long the labels are."""

from __future__ import annotations

import numpy as np
import pytest

from tlharl import plots


@pytest.mark.parametrize("n", [1, 3, 5])
def test_legend_of_long_labels_lies_inside_the_figure(n):
    rng = np.random.default_rng(0)
    per = {
        f"TLHAQ(λ) Ankle (10 case bases) variant {i}": {k: rng.random((2, 30)) for k in range(3)}
        for i in range(n)
    }
    fig = plots.per_source_figure(
        per,
        metric="steps",
        title="robustness over case bases",
        reference={"Q(λ)": rng.random((4, 30))},
    )
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    width = fig.get_figwidth() * fig.dpi
    assert box.x0 >= 0 and box.x1 <= width


@pytest.mark.parametrize("n", [3, 11, 12])
def test_learning_curves_keep_their_axes_and_label_however_many_lines(n):
    """Each legend line below the axes makes the figure taller, so the axes keep their
    height and the y label stays on the figure (with 11 lines, acrobot-source-sweep's axes
    had shrunk to 1.7 in and its label ran off the top), and up to MAX_CURVES lines are
    told apart (the 11th was drawn as the 1st: same colour, same style)."""
    rng = np.random.default_rng(0)
    curves = {f"TLHAQ(λ) Ankle, source {i:,} (the paper's)": rng.random((3, 40)) for i in range(n)}
    fig = plots.learning_curve_figure(curves, metric="steps", episode_steps=1200, window=5)
    fig.canvas.draw()
    ax = fig.axes[0]
    label = ax.yaxis.label.get_window_extent()
    assert label.y0 >= 0 and label.y1 <= fig.get_figheight() * fig.dpi
    assert ax.get_window_extent().height / fig.dpi >= 2.6  # inches
    means = [line for line in ax.get_lines() if line.get_linewidth() == 1.6]
    assert len(means) == n == len({(ln.get_color(), ln.get_linestyle()) for ln in means})
