"""A user's FrozenLake 4x4 -> 8x8 transfer run as an experiment: its report says that the
suggestions walk into a hole and measures agreement with an oracle by role; and the HTML pages
of that report and of a quick run of a paper preset (``tlharl reproduce lambda-sweep
--quick``: the curves with unstable sessions, controls, t-figures) loaded in a real browser
(Debian's Chromium driven by Playwright, no browser download): no console error, every image
loads, every internal link resolves, a screenshot of the first screen."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from gymnasium.envs.toy_text.frozen_lake import MAPS

from test_transfer_rollout import four_by_four_q_star
from tlharl import report
from tlharl.cbr import build_case_base, save_case_base
from tlharl.envs.resolve import make_env, state_features
from tlharl.errors import TlharlWarning
from tlharl.experiments.runner import run_experiment
from tlharl.experiments.spec import ExperimentSpec
from tlharl.transfer import rollout as R


@pytest.fixture(scope="module")
def lake_transfer(tmp_path_factory):
    """A 2-session, 20-episode run: Q, HAQL with the 4x4 case base on the 8x8, an oracle."""
    folder = tmp_path_factory.mktemp("lake")
    source = make_env("tlharl/FrozenLake-v0", is_slippery=False)
    features = state_features(source)
    cb = build_case_base(
        four_by_four_q_star(), features, None, strategy="all", feature_names=features.names
    )
    save_case_base(cb, folder / "cb4.json")
    spec = ExperimentSpec.from_dict(
        {
            "name": "lake-8x8",
            "title": "4x4 to 8x8",
            "sessions": 2,
            "episodes": 20,
            "seed": 1,
            "metric": "goals",
            "better": "higher",
            "env": {
                "id": "tlharl/FrozenLake-v0",
                "options": {"map_name": "8x8", "is_slippery": False},
            },
            "learner": {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1},
            "algorithms": [
                {"name": "Q", "algo": "q"},
                {
                    "name": "HAQL 4x4 to 8x8",
                    "algo": "haql",
                    "provider": "casebase",
                    "provider_options": {"file": str(folder / "cb4.json")},
                },
                {
                    "name": "HAQL reference",
                    "algo": "haql",
                    "provider": "model-value-iteration",
                    "provider_options": {"episodes": 3000, "gamma": 0.99},
                    "role": "oracle",
                },
            ],
            "comparisons": [["HAQL 4x4 to 8x8", "Q"]],
        }
    )
    out = folder / "results"
    run_experiment(spec, out / spec.name, backend="serial", progress=False)
    files = report.report_dir(out)
    return out, files


def test_the_report_says_the_transferred_suggestions_walk_into_a_hole(lake_transfer):
    out, files = lake_transfer
    md = files.markdown.read_text(encoding="utf-8")
    exp = report.load_experiment_dir(out / "lake-8x8")
    by = {d.algorithm: d for d in exp.diagnostics}
    transfer = by["HAQL 4x4 to 8x8"]
    lake = make_env("tlharl/FrozenLake-v0", map_name="8x8", is_slippery=False)
    from tlharl.experiments.results.read import load_transfer

    table = load_transfer(out / "lake-8x8", exp_spec_key(out))
    (run,) = R.rollout(lake, table, seeds=[0])
    assert run.outcome == "terminated" and "".join(MAPS["8x8"])[run.end] == "H"
    line = (
        "Suggestion rollout of HAQL 4x4 to 8x8: following the suggestions from 1 start "
        "(5 rollouts): 5 terminated."
    )
    assert line in md
    row, column = divmod(run.end, 8)
    assert (
        "- from 0 (row 0 [fraction of height], column 0 [fraction of width]; start): terminates "
        f"without the goal at {run.end} (row {row / 7:.3g} [fraction of height], column "
        f"{column / 7:.3g} [fraction of width]; hole) after {run.steps} steps (each of 5 seeds)"
    ) in md
    assert transfer.rollout[0].endswith("5 terminated")
    # the oracle is found by its role, not its name, and its own rollout reaches the goal
    assert transfer.oracle == "HAQL reference" and by["HAQL reference"].oracle is None
    assert "HAQL reference (control)" in md
    assert any("reaches the goal" in x for x in by["HAQL reference"].rollout)
    # its optimal set was recorded: the agreement counts ties (at least the lowest-index reading)
    assert transfer.oracle_set and 0.0 <= transfer.agreement <= 1.0
    assert "suggestions in the oracle's optimal set" in md


def exp_spec_key(out: Path) -> str:
    from tlharl.experiments.results.read import read_spec

    return read_spec(out / "lake-8x8").algorithm("HAQL 4x4 to 8x8").transfer_key()


def _chromium() -> str | None:
    for candidate in (os.environ.get("TLHARL_CHROMIUM"), "chromium", "chromium-browser"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


@pytest.fixture(scope="module")
def quick_paper_run(tmp_path_factory):
    """`tlharl reproduce lambda-sweep --quick`, serial: a paper preset's report."""
    from tlharl.reproduce import reproduce

    out = tmp_path_factory.mktemp("quick") / "results-quick"
    # its unstable TLHAQ(λ=0.9) sessions: one warning line for the learner, after the run
    with pytest.warns(TlharlWarning, match=r"lambda-sweep: TLHAQ\(λ=0\.9\): \d+ of 8 sessions"):
        outcome = reproduce(["lambda-sweep"], out=out, quick=True, backend="serial", progress=False)
    return out, outcome.report


@pytest.mark.parametrize("run", ["lake_transfer", "quick_paper_run"])
def test_the_html_report_in_a_real_browser(request, tmp_path, run):
    sync_api = pytest.importorskip(
        "playwright.sync_api",
        reason="Playwright for Python is not installed "
        "(pip install playwright, or the `test` extra)",
    )
    executable = _chromium()
    if executable is None:
        pytest.skip("no Chromium on PATH (apt-get install chromium, or set TLHARL_CHROMIUM)")
    _out, files = request.getfixturevalue(run)  # the run, once the browser is there
    page_url = files.html.resolve().as_uri()
    errors: list[str] = []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=executable, args=["--no-sandbox", "--disable-gpu"]
        )
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(page_url, wait_until="load")
            images = page.evaluate(
                "Array.from(document.images).map("
                "i => [i.getAttribute('src'), i.complete, i.naturalWidth])"
            )
            links = page.evaluate(
                "Array.from(document.querySelectorAll('a[href]')).map(a => a.getAttribute('href'))"
            )
            anchors = set(
                page.evaluate(
                    "Array.from(document.querySelectorAll('[id], a[name]')).map("
                    "e => e.id || e.getAttribute('name'))"
                )
            )
            shot = tmp_path / "report_first_screen.png"
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    assert errors == []
    assert images, "the report shows no figure"
    assert len(links) > 1  # the contents list at least
    broken = [src for src, complete, width in images if not complete or width <= 0]
    assert broken == []
    for href in links:
        parsed = urlparse(href)
        if parsed.scheme in ("http", "https", "mailto"):
            continue  # not internal
        if href.startswith("#"):
            assert unquote(href[1:]) in anchors, f"dangling anchor {href}"
        else:
            target = files.html.parent / unquote(parsed.path)
            assert target.exists(), f"dangling link {href}"
            if parsed.fragment:
                assert target == files.html and parsed.fragment in anchors
    assert shot.stat().st_size > 0
    print(f"screenshot: {shot}")
