"""The run's summary (summary.json / summary.md), the README's generated results section,
and the run-level gain over heuristic sources, by hand and against SciPy."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from tlharl import report
from tlharl.claims import Claim
from tlharl.report import readme
from tlharl.report.sources import gain_blocks, source_gain
from tlharl.report.summary import build_summary, fmt, render_summary


def _frame(curves, sources=None):
    parts = []
    for algo, x in curves.items():
        s, e = np.meshgrid(np.arange(x.shape[0]), np.arange(x.shape[1]), indexing="ij")
        part = pd.DataFrame(
            {
                "algorithm": algo,
                "session": s.ravel(),
                "episode": e.ravel() + 1,
                "steps": x.ravel().astype(float),
            }
        )
        if sources is not None:
            part["source"] = sources.get(algo, np.full(x.shape[0], -1))[s.ravel()]
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _sweep():
    # Q: run means 100, 110, 90, 100; TL: 2 sources x 2 sessions, run means 80, 90 | 60, 70
    q = np.array([[100.0, 100.0], [110.0, 110.0], [90.0, 90.0], [100.0, 100.0]])
    tl = np.array([[70.0, 90.0], [60.0, 80.0], [90.0, 90.0], [70.0, 70.0]])
    src = {"TL": np.array([0, 1, 0, 1])}  # session i uses source i mod 2
    return report.ExperimentReport(
        name="sweep",
        results=_frame({"Q": q, "TL": tl}, src),
        metric="steps",
        direction="lower",
        baselines=("Q",),
        comparisons=(("TL", "Q"),),
        source_records={
            "TL": [
                {
                    "source": 0,
                    "diagnostics": {"source": {"source_episodes": 9000, "stopped_by": "cap"}},
                },
                {"source": 1, "diagnostics": {"runs_seed": 5, "agreement_with_headline_vote": 0.4}},
            ]
        },
    )


def test_source_gain_by_hand_and_its_intervals_against_scipy():
    (g,) = source_gain(_sweep())
    # source 0: sessions 0 and 2 (run means 80, 90) -> 85; source 1: 70, 70 -> 70; Q: 100
    assert g.per_source == {0: pytest.approx(15.0), 1: pytest.approx(30.0)}
    assert g.mean == pytest.approx(22.5) and g.pooled == pytest.approx(22.5)
    t = sps.t.ppf(0.975, 1)
    assert (g.low, g.high) == (pytest.approx(22.5 - t * 7.5), pytest.approx(22.5 + t * 7.5))
    ra, rb = np.array([80.0, 70.0, 90.0, 70.0]), np.array([100.0, 110.0, 90.0, 100.0])
    ci = sps.ttest_ind(-ra, -rb, equal_var=False).confidence_interval(0.95)
    assert (g.pooled_low, g.pooled_high) == (pytest.approx(ci.low), pytest.approx(ci.high))
    rows = next(b for b in gain_blocks(_sweep()) if b[0] == "table")[2]
    assert rows[0][3] == ("9,000 (cap); seed 5, agrees with the headline vote in 40 % of states")
    rec = {
        "source": {
            "source_episodes": 20000,
            "stopped_by": "plateau",
            "source_steps_at_9000": 465.04,
            "source_steps_last_500": 270.0,
        }
    }
    from tlharl.report.sources import _source_length

    assert _source_length({"diagnostics": rec}) == (
        "20,000 (plateau; mean steps 465 at 9,000 → 270 at the end)"
    )


def test_fmt_is_one_rule_for_every_number():
    assert [fmt(30.94), fmt(30.96), fmt(99.94), fmt(100.4), fmt(1006.6), fmt(None)] == [
        "30.9",
        "31.0",
        "99.9",
        "100",
        "1007",
        "—",
    ]


def _exp_with_chance():
    q = np.full((3, 10), 3.0)
    r = np.full((3, 10), 11.0)
    tl = np.full((3, 10), 6.0)
    tl[:, 0] = 3.0
    params = {
        "algorithms": [
            {"name": "TL", "provider": "p", "role": "main"},
            {"name": "HAQL", "provider": "h"},
            {"name": "Random", "params": {"epsilon": 1.0}, "role": "control"},
        ]
    }
    return report.ExperimentReport(
        name="chance",
        results=_frame(
            {
                "TL": tl + np.arange(3)[:, None] * 0.1,
                "HAQL": q + np.arange(3)[:, None] * 0.1,
                "Random": r + np.arange(3)[:, None] * 0.1,
            }
        ),
        metric="steps",
        direction="higher",
        controls=("Random",),
        baselines=("Random",),
        parameters=params,
        title="Chance",
        claims=(Claim(a="TL", b="HAQL", kind="better_from", paper_episode=5, figure="Fig. 4b"),),
    )


def test_summary_marks_a_supported_claim_resting_on_a_baseline_below_chance(tmp_path):
    files = report.write_report(tmp_path, [_exp_with_chance()], formats=("png",))
    assert files.claims[0].verdict == "supported"
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    (e,) = summary["experiments"]
    assert e["random_control"] == "Random"
    assert [r["algorithm"] for r in e["rows"]] == ["TL", "HAQL", "Random"]
    assert e["rows"][0]["first_10pct"] == pytest.approx(3.1)  # episode 1 of 10 = first 10 %
    assert e["rows"][0]["last_10pct"] == pytest.approx(6.1)
    assert e["claims"][0]["note"] == (
        "HAQL scores below uniform random play (3.1 against "
        "11.1 steps per episode): the claim rests on a baseline "
        "below chance"
    )
    md = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert md == render_summary(summary)
    assert "| Random (control) | 3 | 11.1 | 11.1 | 11.1 |" in md
    assert "supported — HAQL scores below uniform random play" in md
    page = files.markdown.read_text(encoding="utf-8")
    assert (
        "- Fig. 4b: supported, but HAQL scores below uniform random play (3.1 against "
        "11.1 steps per episode): the claim rests on a baseline below chance."
    ) in page


def test_readme_section_is_replaced_between_the_markers_and_nothing_else(tmp_path):
    summary = build_summary([_sweep()], {})
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    page = tmp_path / "README.md"
    page.write_text(
        f"# x\n\nbefore\n\n{readme.BEGIN}\nold\n{readme.END}\n\nafter\n", encoding="utf-8"
    )
    record = tmp_path / "docs" / "summary.json"
    assert (
        readme.main(
            [
                str(run),
                "--readme",
                str(page),
                "--record",
                str(record),
                "--command",
                "tlharl reproduce sweep",
            ]
        )
        == 0
    )
    text = page.read_text(encoding="utf-8")
    assert text.startswith("# x\n\nbefore\n\n") and text.endswith(f"{readme.END}\n\nafter\n")
    stored = json.loads(record.read_text(encoding="utf-8"))
    assert stored["made_by"]["command"] == "tlharl reproduce sweep"
    assert readme.section(text) == render_summary(stored)
    assert "Run-level gain over Q" in text and "| TL | 15.0, 30.0 |" in text


def test_readme_without_a_summary_or_markers_is_one_line(tmp_path, capsys):
    assert readme.main([str(tmp_path), "--readme", str(tmp_path / "R.md")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "summary.json" in err
    with pytest.raises(Exception, match="no results markers"):
        readme.section("no markers here")


def test_provider_facts_and_tables_are_listed_once_per_shared_table():
    from tlharl.report.sources import provider_fact_blocks

    diag = {
        "facts": [["coverage", "22.3%"]],
        "tables": [{"title": "reused", "header": ["case", "n"], "rows": [["a", 3]]}],
    }
    exp = report.ExperimentReport(
        name="f",
        results=_frame({"Q": np.ones((2, 3))}),
        metric="steps",
        source_records={
            "A": [{"source": 0, "diagnostics": diag}],
            "B": [{"source": 0, "diagnostics": diag}],
            "C": [{"source": 0, "diagnostics": {"coverage": 1.0}}],
        },
    )
    blocks = provider_fact_blocks(exp)
    assert ("p", "A, B:") in blocks
    assert ("table", ["item", "value"], [["coverage", "22.3%"]]) in blocks
    assert ("table", ["case", "n"], [["a", "3"]]) in blocks
    assert ("p", "reused (A, B):") in blocks
    assert not any(b[0] == "p" and "C" in b[1] for b in blocks)


def test_the_paper_section_says_what_was_simulated_in_place_of_which_robot():
    from tlharl.report.document import simulated_blocks

    choice = {
        "topic": "simulated in place of the real robot",
        "paper": "a DARwIn-OP",
        "here": "a MuJoCo model",
        "rationale": "Not tested here: the real robot.",
    }
    exps = [
        report.ExperimentReport(
            name=n, results=_frame({"Q": np.ones((2, 3))}), metric="steps", choices=(choice,)
        )
        for n in ("a", "b")
    ]
    blocks = simulated_blocks(exps)
    assert blocks[1] == (
        "ul",
        ["In place of a DARwIn-OP: a MuJoCo model (a, b). Not tested here: the real robot."],
    )
    assert (
        simulated_blocks(
            [
                report.ExperimentReport(
                    name="c", results=_frame({"Q": np.ones((2, 3))}), metric="steps"
                )
            ]
        )
        == []
    )


def _unstable_sweep():
    """TLHAQ(λ=0.9) 100 steps better than TLHAQL in every episode (exact: no noise in the
    difference), 2 of its 4 sessions unstable; a claim "better up to episode 5"."""
    rng = np.random.default_rng(7)
    base = rng.normal(500.0, 10.0, (4, 10))
    df = _frame({"TLHAQL": base, "TLHAQ(λ=0.9)": base - 100.0 + rng.normal(0.0, 1.0, (4, 10))})
    verdicts = {"TLHAQL": ["stable"] * 4, "TLHAQ(λ=0.9)": ["unstable"] * 2 + ["stable"] * 2}
    df["stability"] = [verdicts[a][s] for a, s in zip(df["algorithm"], df["session"], strict=True)]
    df["max_abs_q"] = np.where(df["stability"] == "unstable", 4e13, 50.0)
    claim = Claim(
        a="TLHAQ(λ=0.9)", b="TLHAQL", kind="better_up_to", paper_episode=5, figure="Fig. 10b"
    )
    return report.ExperimentReport(
        name="lambda-sweep",
        results=df,
        metric="steps",
        direction="lower",
        baselines=("TLHAQL",),
        claims=(claim,),
        base_seed=2017,
    )


def test_a_claim_from_unstable_sessions_says_so_in_the_summary_and_its_second_reading(tmp_path):
    """The README's verdicts come from summary.md: a verdict drawn from unstable sessions
    carries the qualification the report gives it, beside the second reading."""
    files = report.write_report(tmp_path, [_unstable_sweep()], formats=("png",))
    (r,) = files.claims
    assert r.caveat == "2 of 4 sessions of TLHAQ(λ=0.9) unstable" and r.run_text
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    (c,) = summary["experiments"][0]["claims"]
    assert (c["caveat"], c["second"]) == (r.caveat, r.run_text)
    md = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert md == render_summary(summary)
    row = next(line for line in md.splitlines() if line.startswith("| Fig. 10b |"))
    assert row == (
        f"| Fig. 10b | {r.claim.paper_text} | {r.measured_text} | {r.verdict} — 2 of 4 "
        f"sessions of TLHAQ(λ=0.9) unstable | {r.run_text} |"
    )
    assert "| verdict (per episode: the paper's reading) | second reading (session means) |" in md
    # a record written before the caveat and the second reading were kept renders as it did
    old = {k: v for k, v in c.items() if k not in ("caveat", "second")}
    e = {**summary["experiments"][0], "claims": [old]}
    text = render_summary({"made_by": {}, "experiments": [e]})
    assert "| figure | the paper's claim | here | verdict |" in text
    assert f"| {r.verdict} |" in text and "second reading" not in text
