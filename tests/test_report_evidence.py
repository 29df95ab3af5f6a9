"""The report's evidence: stability first, run-level rows, default comparisons, seeds."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest

from tlharl import plots, report
from tlharl.claims import Claim
from tlharl.report import document, sections
from tlharl.report.experiment import ExperimentReport, unstable_sessions

SESSIONS, EPISODES = 10, 40


def _frame(
    curves: dict[str, np.ndarray],
    metric: str = "steps",
    stability: dict[str, list[str]] | None = None,
    max_abs_q: dict[str, np.ndarray] | None = None,
) -> pd.DataFrame:
    parts = []
    for algo, x in curves.items():
        s, e = np.meshgrid(np.arange(x.shape[0]), np.arange(x.shape[1]), indexing="ij")
        part = pd.DataFrame(
            {"algorithm": algo, "session": s.ravel(), "episode": e.ravel() + 1, metric: x.ravel()}
        )
        if stability is not None:
            part["stability"] = np.repeat(stability[algo], x.shape[1])
            part["max_abs_q"] = (max_abs_q or {}).get(algo, np.full(x.shape, 50.0)).ravel()
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _unstable_experiment(**kw) -> ExperimentReport:
    rng = np.random.default_rng(0)
    q = rng.normal(500.0, 30.0, (SESSIONS, EPISODES))
    tl = q - 100.0 + rng.normal(0.0, 10.0, (SESSIONS, EPISODES))
    verdicts = {"Q": ["stable"] * SESSIONS, "TLHAQ(λ=0.9)": ["unstable"] * 7 + ["stable"] * 3}
    big = np.full((SESSIONS, EPISODES), 50.0)
    big[3, 20] = 4.2e13
    df = _frame({"Q": q, "TLHAQ(λ=0.9)": tl}, stability=verdicts, max_abs_q={"TLHAQ(λ=0.9)": big})
    claim = Claim(
        a="TLHAQ(λ=0.9)", b="Q", kind="better_throughout_first", paper_episode=20, figure="Fig. 10b"
    )
    return ExperimentReport(
        name="sweep",
        results=df,
        metric="steps",
        direction="lower",
        baselines=("Q",),
        claims=(claim,),
        base_seed=2017,
        **kw,
    )


UNSTABLE = "7 of 10 sessions of TLHAQ(λ=0.9) unstable: |Q̂| up to 4.2e13"


def test_unstable_sessions_are_counted_first_and_qualify_every_reading(tmp_path):
    exp = _unstable_experiment()
    assert sections.flags(exp) == [UNSTABLE]
    evs = sections.comparison_evidence(exp)
    claims = report.evaluate_claims(exp)
    items = sections.summary_blocks(exp, claims, evs)[1][1]
    assert items[0] == UNSTABLE
    assert items[1].startswith(
        "TLHAQ(λ=0.9) vs Q (7 of 10 sessions of TLHAQ(λ=0.9) unstable): per episode,"
    )
    assert claims[0].caveat == "7 of 10 sessions of TLHAQ(λ=0.9) unstable"
    assert claims[0].verdict_text == ("supported — 7 of 10 sessions of TLHAQ(λ=0.9) unstable")
    assert items[2].startswith(
        "Claim “TLHAQ(λ=0.9) better than Q throughout the first 20 "
        "episodes”: per "
        "episode (the paper's reading) supported — 7 of 10 sessions"
    )
    files = report.write_report(tmp_path, [exp], formats=("png",))
    md = files.markdown.read_text(encoding="utf-8")
    # before anything else: right after the title and its framing sentence
    assert md.index("## Check first") < md.index("| item | value |")
    assert f"- sweep: {UNSTABLE}" in md


def test_every_table_that_uses_unstable_sessions_says_so():
    """The comparisons' tables (per episode and on session means) carry the caveat of their
    summary sentence; the metrics and aggregates tables count an algorithm's unstable
    sessions beside its name; a stable algorithm's rows are unchanged."""
    exp = _unstable_experiment()
    evs = sections.comparison_evidence(exp)
    tables = [b for b in sections.evidence_blocks(exp, evs) if b[0] == "table"]
    tables += [b for b in sections.metrics_blocks(exp) if b[0] == "table"]
    tables += [b for b in sections.aggregate_blocks(exp) if b[0] == "table"]
    assert len(tables) == 4
    pair = "TLHAQ(λ=0.9) vs Q (7 of 10 sessions of TLHAQ(λ=0.9) unstable)"
    per_episode, run_level, metrics, aggregates = (t[2] for t in tables)
    assert [row[0] for row in per_episode] == [pair]
    assert [row[0] for row in run_level] == [pair, pair]  # the whole run and the window
    assert sorted(row[0] for row in metrics) == ["Q", "TLHAQ(λ=0.9) (7 of 10 sessions unstable)"]
    assert sorted(row[1] for row in aggregates) == [
        "Q",
        "TLHAQ(λ=0.9) (7 of 10 sessions unstable)",
    ]


def test_the_bound_is_named_when_recorded():
    exp = _unstable_experiment()
    df = exp.results.assign(q_bound=1e4)
    assert sections.flags(ExperimentReport(name="b", results=df, metric="steps")) == [
        UNSTABLE + " (bound 1e4)"
    ]
    diverged = df.assign(stability=np.where(df["session"] == 9, "diverged", df["stability"]))
    diverged.loc[diverged["algorithm"] == "Q", "stability"] = "stable"
    assert sections.flags(ExperimentReport(name="d", results=diverged, metric="steps")) == [
        "7 of 10 sessions of TLHAQ(λ=0.9) unstable; 1 of 10 sessions of TLHAQ(λ=0.9) diverged "
        "(Q̂ non-finite): |Q̂| up to 4.2e13 (bound 1e4)"
    ]


def test_unstable_sessions_are_marked_in_the_curves():
    exp = _unstable_experiment()
    flagged = unstable_sessions(exp)
    assert flagged["TLHAQ(λ=0.9)"].tolist() == [True] * 7 + [False] * 3
    assert not flagged["Q"].any()
    curves = {k: v for k, v in sections.stats.to_arrays(exp.results, "steps").items()}
    fig = plots.learning_curve_figure(curves, metric="steps", unstable=flagged)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["Q (n = 10)", "TLHAQ(λ=0.9) (n = 10; 7 unstable, dotted)"]
    dotted = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == ":"]
    assert len(dotted) == 7


def test_run_level_rows_for_the_run_and_the_claims_window():
    exp = _unstable_experiment()
    (ev,) = sections.comparison_evidence(exp)
    assert [(r.first, r.last) for r in ev.runs] == [(1, EPISODES), (1, 20)]
    assert all(r.paired for r in ev.runs)  # base seed known: sessions share seeds
    blocks = sections.evidence_blocks(exp, [ev])
    run_table = next(b for b in blocks if b[0] == "table" and b[1][1] == "episodes")
    assert [row[1] for row in run_table[2]] == ["1–40 (whole run)", "1–20"]
    text = " ".join(b[1] for b in blocks if b[0] == "p")
    assert "session_seed(base seed, i) = mix_seed(base seed, i)" in text


def test_older_results_say_stability_was_not_recorded():
    rng = np.random.default_rng(1)
    df = _frame({"Q": rng.normal(5, 1, (4, 20)), "HAQL": rng.normal(5, 1, (4, 20))})
    exp = ExperimentReport(
        name="old", results=df, metric="steps", direction="lower", baselines=("Q",)
    )
    items = sections.summary_blocks(exp, [], sections.comparison_evidence(exp))[1][1]
    assert items[0] == (
        "Numerical stability not recorded for Q, HAQL (results from before it was recorded)."
    )
    assert sections.flags(exp) == []


def test_without_comparisons_every_learner_with_knowledge_meets_the_first_without():
    rng = np.random.default_rng(2)
    df = _frame({n: rng.normal(5, 1, (4, 20)) for n in ("Q", "Q(λ)", "HAQL", "TLHAQL")})
    exp = ExperimentReport(
        name="mine", results=df, metric="steps", direction="lower", baselines=("Q", "Q(λ)")
    )
    assert exp.pairs() == [("HAQL", "Q"), ("TLHAQL", "Q")]
    assert exp.comparison_note == (
        "The spec names no comparisons: each learner with a "
        "heuristic or a transfer (HAQL, TLHAQL) is compared with Q, "
        "the first learner with neither."
    )
    items = sections.summary_blocks(exp, [], sections.comparison_evidence(exp))[1][1]
    assert exp.comparison_note in items
    assert sum(i.startswith(("HAQL vs Q:", "TLHAQL vs Q:")) for i in items) == 2
    only = ExperimentReport(
        name="flat",
        results=df[df["algorithm"].isin(["Q", "Q(λ)"])],
        metric="steps",
        direction="lower",
        baselines=("Q", "Q(λ)"),
    )
    assert only.pairs() == []
    assert only.comparison_note == (
        "Nothing to compare: the spec names no comparisons and no claims, and its learners do "
        "not include both a learner with a heuristic or a transfer and one without."
    )
    assert only.comparison_note in sections.summary_blocks(only, [], [])[1][1]
    named = ExperimentReport(
        name="n", results=df, metric="steps", baselines=("Q",), comparisons=(("TLHAQL", "HAQL"),)
    )
    assert named.pairs() == [("TLHAQL", "HAQL")] and named.comparison_note == ""


def test_a_verdict_is_never_repeated():
    rng = np.random.default_rng(3)
    x = rng.normal(5, 1, (6, 30))
    df = _frame({"Q": x, "HAQL": x + rng.normal(0, 1, x.shape)})
    claim = Claim(a="HAQL", b="Q", kind="better_from", paper_episode=5)
    exp = ExperimentReport(
        name="r", results=df, metric="steps", direction="lower", baselines=("Q",), claims=(claim,)
    )
    (r,) = report.evaluate_claims(exp)
    assert r.verdict == "not observed"
    item = sections._claim_item(r)
    assert "not observed (not observed)" not in item
    assert item.startswith(
        "Claim “HAQL better than Q from episode 5 on”: per episode (the "
        "paper's reading) not observed (HAQL significantly better in "
    )
    assert "; second reading, on session means over episodes 5–30: not significant" in item
    _header, rows = document.claims_table([r])
    assert rows[0][3] != rows[0][4]


def test_seeds_are_said_to_be_shared():
    assert "Session i of every algorithm uses the same seed" in document.SHARED_SEEDS


@pytest.mark.parametrize(
    "value, text", [(4.2e13, "4.2e13"), (4e13, "4e13"), (1.5e5, "1.5e5"), (123.456, "123")]
)
def test_large_numbers_are_short(value, text):
    from tlharl.report.stability import sci

    assert sci(value) == text


def test_a_claim_that_cannot_be_computed_says_why():
    rng = np.random.default_rng(4)
    df = _frame({"Q": rng.normal(5, 1, (4, 20))})
    claim = Claim(a="HAQL", b="Q", kind="better_from", paper_episode=5)
    exp = ExperimentReport(name="m", results=df, metric="steps", claims=(claim,))
    (r,) = report.evaluate_claims(exp)
    assert sections._claim_item(r) == (
        "Claim “HAQL better than Q from episode 5 on”: per episode (the paper's reading) not "
        "computable (algorithm 'HAQL' is not in the results (present: Q))."
    )
