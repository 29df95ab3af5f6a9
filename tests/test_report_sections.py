"""Tests of the report's explaining sections: framing from the spec, controls, heuristic
diagnostics, robustness over case bases and modelling choices."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tlharl import report
from tlharl.claims import Claim
from tlharl.experiments.runner import run_experiment
from tlharl.experiments.spec import ExperimentSpec
from tlharl.report import sections
from tlharl.report.diagnostics import table_diagnostics

USER_SPEC = {
    "name": "my-lake",
    "title": "My lake study",
    "sessions": 3,
    "episodes": 30,
    "seed": 3,
    "metric": "goals",
    "env": {"id": "tlharl/FrozenLake-v0"},
    "learner": {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1},
    "algorithms": [
        {"name": "Q", "algo": "q"},
        {
            "name": "HAQL",
            "algo": "haql",
            "provider": "model-value-iteration",
            "provider_options": {"episodes": 300, "gamma": 0.99},
        },
        {
            "name": "HAQL oracle",
            "algo": "haql",
            "provider": "model-value-iteration",
            "provider_options": {"episodes": 3000, "gamma": 0.99},
            "role": "oracle",
        },
    ],
    "comparisons": [["HAQL", "Q"]],
    "claims": [{"a": "HAQL", "b": "Q", "kind": "better_from", "paper_episode": 10}],
    "choices": [
        {
            "topic": "model episodes",
            "here": "300 random episodes",
            "rationale": "a deliberately poor model",
        }
    ],
}


@pytest.fixture(scope="module")
def user_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("user")
    spec = ExperimentSpec.from_dict(USER_SPEC)
    run_experiment(spec, out / spec.name, backend="serial", progress=False)
    files = report.report_dir(out)
    return out, files, files.markdown.read_text(encoding="utf-8")


def test_a_users_experiment_has_its_own_title_and_no_paper_section(user_report):
    _out, files, md = user_report
    assert md.startswith("# My lake study\n")
    assert "Bianchi" not in md and "reproduction" not in md.lower()
    assert "The paper's claims" not in md
    assert "### Claims of this experiment" in md
    page = files.html.read_text(encoding="utf-8")
    assert "<title>My lake study</title>" in page and "Bianchi" not in page


def test_controls_have_their_own_labelled_figure_and_comparison(user_report):
    out, _files, md = user_report
    assert "### Controls" in md and "not the paper's algorithms" in md
    assert "(figures/my-lake_controls.png)" in md
    assert (out / "figures" / "my-lake_controls.png").stat().st_size > 0
    assert "HAQL oracle (control)" in md
    assert "HAQL oracle vs Q" in md  # every control against the learner without a heuristic


def test_diagnostics_from_the_stored_tables(user_report):
    out, _files, md = user_report
    exp = report.load_experiment_dir(out / "my-lake")
    by = {d.algorithm: d for d in exp.diagnostics}
    assert set(by) == {"HAQL", "HAQL oracle"}
    d = by["HAQL"]
    assert d.states == 16 and 0 < d.suggested_states <= 16
    assert sum(d.action_counts.values()) == d.suggested_states
    assert d.oracle == "HAQL oracle" and 0.0 <= d.agreement <= 1.0
    assert by["HAQL oracle"].oracle is None  # not compared with itself
    assert f"{d.suggested_states:,} of 16" in md
    assert "### Modelling choices" in md and "a deliberately poor model" in md
    assert "the paper is silent: our choice" in md


def test_table_diagnostics_hand_computed():
    table = np.array([0, 1, -1, 2, 2, -1])
    oracle = np.array([0, 2, 1, 2, -1, -1])
    d = table_diagnostics("T", "p", table, ("a", "b", "c"), oracle=("O", oracle))
    assert (d.states, d.suggested_states) == (6, 4) and d.coverage == pytest.approx(4 / 6)
    assert d.action_counts == {"a": 1, "b": 1, "c": 2}
    # both suggest in states 0, 1, 3: same action in 0 and 3
    assert d.agreement == pytest.approx(2 / 3)
    # the oracle suggests in 0, 1, 2, 3: the table matches in 0 and 3
    assert d.oracle_match == pytest.approx(2 / 4)


def _frame(curves, sources=None):
    parts = []
    for algo, x in curves.items():
        s, e = np.meshgrid(np.arange(x.shape[0]), np.arange(x.shape[1]), indexing="ij")
        part = pd.DataFrame(
            {"algorithm": algo, "session": s.ravel(), "episode": e.ravel() + 1, "steps": x.ravel()}
        )
        if sources is not None:
            part["source"] = sources.get(algo, np.full(x.shape[0], -1))[s.ravel()]
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def test_robustness_counts_the_case_bases_either_way(tmp_path):
    rng = np.random.default_rng(0)
    k, per = 4, 5
    base = rng.normal(500.0, 10.0, size=(20, 40))
    shift = np.repeat([-100.0, -100.0, 100.0, 0.0], per)  # two better, one worse, one equal
    tl = rng.normal(500.0, 10.0, size=(20, 40)) + shift[:, None]
    src = {"TLHAQ": np.repeat(np.arange(k), per)}
    exp = report.ExperimentReport(
        name="robust",
        results=_frame({"TLHAQ": tl, "Q": base}, src),
        metric="steps",
        direction="lower",
        comparisons=(("TLHAQ", "Q"),),
        baselines=("Q",),
        claims=(Claim(a="TLHAQ", b="Q", kind="better_from", paper_episode=1, figure="Fig. 1"),),
    )
    assert exp.sources
    blocks = sections.robustness_blocks(exp)
    text = [b[1] for b in blocks if b[0] == "p"]
    assert (
        "TLHAQ vs Q: 2 of 4 case bases give TLHAQ a significant advantage, 1 a significant "
        "disadvantage." in text
    )
    table = next(b for b in blocks if b[0] == "table")
    assert [r[-1] for r in table[2]] == [
        "TLHAQ better",
        "TLHAQ better",
        "Q better",
        "indistinguishable",
    ]
    files = report.write_report(tmp_path, [exp], formats=("png",))
    md = files.markdown.read_text(encoding="utf-8")
    assert "### Robustness over case bases" in md and "robust_case-bases.png" in md
    assert md.startswith("# tlharl: reproduction of Bianchi et al. 2017")  # a paper claim
    # aggregates are stratified by case base, and what that interval leaves out is said
    assert "strata: the case base each session used" in md
    note = sections.conditional_bootstrap_note(exp)
    assert note.startswith(" Where sessions use several case bases (4 for TLHAQ)")
    assert md.count("leaves out the spread between them") == 2  # session means, aggregates
    one_source = report.ExperimentReport(
        name="one",
        results=_frame({"TLHAQ": tl, "Q": base}, {"TLHAQ": np.zeros(20, dtype=np.int64)}),
        metric="steps",
    )
    assert sections.conditional_bootstrap_note(one_source) == ""


@pytest.mark.parametrize("direction", ["lower", "higher"])
def test_aggregates_rank_every_method_best_first(direction):
    rng = np.random.default_rng(1)
    curves = {
        name: rng.normal(mean, 5.0, size=(12, 30))
        for name, mean in (("A", 300.0), ("B", 100.0), ("C", 200.0))
    }
    exp = report.ExperimentReport(
        name="rank", results=_frame(curves), metric="steps", direction=direction
    )
    table = next(b for b in sections.aggregate_blocks(exp) if b[0] == "table")
    assert table[1][:2] == ["rank", "algorithm"]
    order = [row[1] for row in table[2]]
    assert order == (["B", "C", "A"] if direction == "lower" else ["A", "C", "B"])
    assert [row[0] for row in table[2]] == ["1", "2", "3"]


def test_h_shares_split_into_overrode_and_broke_the_tie():
    from tlharl.report.diagnostics import HeuristicDiagnostics, step_shares

    results = pd.DataFrame(
        {
            "algorithm": ["A", "A", "B"],
            "steps": [10, 10, 5],
            "h_decided": [2, 4, 1],
            "h_tie_broken": [5, 3, None],
            "suggested_steps": [8, 8, 5],
        }
    )
    shares = step_shares(results, "A", epsilon=0.2)
    assert shares["visit_share"] == pytest.approx(16 / 20)
    assert shares["decided_share"] == pytest.approx(6 / 20)
    assert shares["greedy_decided_share"] == pytest.approx(6 / (0.8 * 20))
    assert shares["tie_share"] == pytest.approx(8 / 20)
    assert shares["greedy_tie_share"] == pytest.approx(8 / (0.8 * 20))
    older = step_shares(results, "B", epsilon=0.2)  # a null count: not recorded, never a guess
    assert older["tie_share"] is None and older["decided_share"] == pytest.approx(1 / 5)
    d = HeuristicDiagnostics(
        algorithm="A",
        provider="p",
        states=4,
        suggested_states=2,
        action_counts={"left": 2},
        oracle="O",
        agreement=1.0,
        oracle_match=0.5,
        oracle_tied=0.75,
        oracle_set=True,
        rollout=(
            "following the suggestions from 1 start (1 rollout): 1 loop",
            "from 0: loops after 2 steps: 0 → 1 → 0",
        ),
        **shares,
    )
    exp = report.ExperimentReport(
        name="e", results=results, metric="steps", direction="lower", diagnostics=(d,)
    )
    blocks = sections.diagnostics_blocks(exp)
    table = next(b for b in blocks if b[0] == "table")
    assert table[1][5:8] == [
        "steps where H overrode Q̂ (≈ of greedy steps)",
        "steps where H broke Q̂'s tie (≈ of greedy steps)",
        "suggestions in the oracle's optimal set (states both cover / oracle's states)",
    ]
    assert table[2][0][5:8] == [
        "30.0 % (≈ 37.5 %)",
        "40.0 % (≈ 50.0 %)",
        "100.0 % / 50.0 % (O; several optimal actions in 75.0 % of its states)",
    ]
    texts = [b[1] for b in blocks if b[0] == "p"]
    assert (
        "Suggestion rollout of A: following the suggestions from 1 start (1 rollout): 1 loop."
    ) in texts
    assert ("ul", ["from 0: loops after 2 steps: 0 → 1 → 0"]) in blocks


def test_metrics_table_shows_both_shares_of_h():
    steps = np.full((2, 3), 10.0)
    df = _frame({"HAQL": steps, "Q": steps})
    df["h_decided"] = np.where(df["algorithm"] == "HAQL", 2.0, np.nan)
    df["h_tie_broken"] = np.where(df["algorithm"] == "HAQL", 5.0, np.nan)
    exp = report.ExperimentReport(
        name="e", results=df, metric="steps", direction="lower", baselines=("Q",)
    )
    table = next(b for b in sections.metrics_blocks(exp) if b[0] == "table")
    assert table[1][-2:] == [
        "share of steps where H overrode Q̂",
        "share of steps where H broke Q̂'s tie",
    ]
    rows = {r[0]: r for r in table[2]}
    assert rows["HAQL"][-2:] == ["0.2 (0.2 → 0.2)", "0.5 (0.5 → 0.5)"]
    assert rows["Q"][-2:] == ["—", "—"]
