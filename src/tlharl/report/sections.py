"""The computed sections of an experiment's report, as document blocks.

Each function returns a list of blocks (see :mod:`tlharl.report.document`):
the generated summary, the table of every metric, rliable-style aggregates,
the evidence of each comparison (power, chance, blocks), the heuristic
diagnostics, the robustness over case bases and the modelling choices.
Everything is computed from the results and the spec, never typed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from tlharl import aggregates, evidence, run_level, stats
from tlharl.claims import ClaimResult, claim_window
from tlharl.report import stability, wording
from tlharl.report.diagnostics import HeuristicDiagnostics
from tlharl.report.experiment import ExperimentReport, per_source_curves
from tlharl.transfer.rollout import DEFAULT_SEEDS

Block = tuple


def _num(x: float | None, digits: int = 4) -> str:
    if x is None:
        return "not recorded"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}" if abs(x) < 1e5 else f"{x:.3e}"


def _pct(x: float | None) -> str:
    return "not recorded" if x is None else f"{100 * x:.1f} %"


# ---------------------------------------------------------------- comparisons


def evidence_pairs(exp: ExperimentReport) -> list[tuple[str, str]]:
    """The experiment's comparisons, and each control against the first learner
    without a heuristic."""
    names = set(pd.unique(exp.results["algorithm"]))
    pairs = [p for p in exp.pairs() if p[0] in names and p[1] in names]
    base = next((b for b in exp.baselines if b in names), None)
    for c in exp.controls:
        if base is not None and c in names and (c, base) not in pairs:
            pairs.append((c, base))
    return pairs


def shared_seeds(exp: ExperimentReport, a: str, b: str) -> bool:
    """Whether session i of ``a`` and of ``b`` used the same seed (paired sessions).

    tlharl's runner gives session i of every algorithm ``session_seed(base, i)``;
    the seeds stored with the units confirm it when they are known.
    """
    if exp.seeds:
        if len(exp.seeds) == 1:
            return True
        by = {label.split(" (sessions", 1)[0]: list(v) for label, v in exp.seeds.items()}
        return a in by and by.get(a) == by.get(b)
    return exp.base_seed is not None


def _claim_windows(exp: ExperimentReport, a: str, b: str, n: int) -> tuple[tuple[int, int], ...]:
    spans = []
    for c in exp.resolved_claims():
        if (c.a, c.b) == (a, b):
            span = claim_window(c, n)
            if span is not None and span not in spans:
                spans.append(span)
    return tuple(spans)


def comparison_evidence(exp: ExperimentReport) -> list[evidence.ComparisonEvidence]:
    """The evidence of every comparison (:func:`evidence_pairs`): per episode, per block,
    and on session means over the run and over each claim's window."""
    curves = stats.to_arrays(exp.results, exp.metric)
    strata = exp.session_strata
    out = []
    for a, b in evidence_pairs(exp):
        if curves[a].shape[0] < 2 or curves[b].shape[0] < 2:
            continue
        n = curves[a].shape[1]
        out.append(
            evidence.compare(
                curves[a],
                curves[b],
                name_a=a,
                name_b=b,
                direction=exp.direction,
                alpha=exp.alpha,
                sided=exp.sided,
                window=exp.window,
                windows=_claim_windows(exp, a, b, n),
                paired=shared_seeds(exp, a, b),
                strata_a=strata.get(a),
                strata_b=strata.get(b),
                seed=int(exp.base_seed or 0),
            )
        )
    return out


def constants(exp: ExperimentReport) -> dict[str, float | None]:
    """Each algorithm's one value of the metric when it has no variance at all."""
    return {
        name: wording.constant_value(x)
        for name, x in stats.to_arrays(exp.results, exp.metric).items()
    }


def flags(exp: ExperimentReport) -> list[str]:
    """What to check before reading anything else: unstable or diverged sessions, the
    warnings the units raised during the run, and algorithms with no variance in the
    metric."""
    stab = exp.session_stability
    out = [s.sentence for s in stab.values() if s.flagged]
    for name, by in exp.run_warnings.items():
        first = min(by)
        sessions = stab[name].sessions if name in stab else len(by)
        out.append(
            f"{len(by)} of {sessions} sessions of {name} warned during the run; "
            f"session {first}: {by[first][0] if by[first] else 'no message'}"
        )
    out += [
        wording.no_variance(name, v, exp.metric)
        for name, v in constants(exp).items()
        if v is not None
    ]
    return out


def _algorithm_cell(exp: ExperimentReport, name: str, stab: dict[str, stability.Stability]) -> str:
    """An algorithm's name in a table: "(control)" for a control, and the count of its
    unstable sessions when it has any ("TLHAQ(λ=0.9) (16 of 30 sessions unstable)")."""
    s = stab.get(name)
    flagged = f" ({s.flagged} of {s.sessions} sessions unstable)" if s and s.flagged else ""
    return name + (" (control)" if name in exp.controls else "") + flagged


def _pair_cell(
    exp: ExperimentReport, e: evidence.ComparisonEvidence, stab: dict[str, stability.Stability]
) -> str:
    """ "A vs B" in a table, with the caveat its summary sentence carries (unstable
    sessions of A or B; without recorded verdicts, the sessions that warned)."""
    caveat = stability.caveat(stab, e.a, e.b, warned=exp.run_warnings)
    return f"{e.a} vs {e.b}" + (f" ({caveat})" if caveat else "")


def _claim_item(r: ClaimResult) -> str:
    text = f"Claim “{r.claim.paper_text}”: per episode (the paper's reading) {r.verdict_text}"
    text += f" ({r.detail if r.verdict == 'not computable' else r.measured_text})"
    if r.run_text:
        text += f"; second reading, {r.run_text}"
    return text + "."


def summary_blocks(
    exp: ExperimentReport, claims: Sequence[ClaimResult], evs: Sequence[evidence.ComparisonEvidence]
) -> list[Block]:
    """ "Summary": what to check first (unstable sessions, no variance), then one generated
    sentence per comparison and the claims' verdicts, each qualified when it uses
    unstable sessions."""
    stab = exp.session_stability
    items = flags(exp)
    if not all(s.recorded for s in stab.values()):
        missing = [s.algorithm for s in stab.values() if not s.recorded]
        items.append(
            "Numerical stability not recorded for "
            + ", ".join(missing)
            + " (results from before it was recorded)."
        )
    note = exp.comparison_note
    if note:
        items.append(note)
    const = constants(exp)
    for ev in evs:
        items.append(
            wording.comparison_sentence(
                ev,
                exp.metric,
                {n: const.get(n) for n in (ev.a, ev.b)},
                stability.caveat(stab, ev.a, ev.b, warned=exp.run_warnings),
            )
        )
    for r in claims:
        items.append(_claim_item(r))
    if not items:
        return []
    return [("h", 3, "Summary"), ("ul", items)]


def _run_row(pair: str, r: run_level.RunEffect) -> list[str]:
    span = f"{r.first}–{r.last}" + (" (whole run)" if r.whole_run else "")
    d = "no variance" if r.d is None else f"{_num(r.d, 2)} {wording.ci_d(r.d_low, r.d_high)}"
    cells = [
        pair,
        span,
        _num(r.diff),
        f"[{_num(r.welch_low)}, {_num(r.welch_high)}]",
        f"[{_num(r.boot_low)}, {_num(r.boot_high)}]",
        d,
        f"{r.welch_p:.2g}",
    ]
    if r.paired:
        dz = (
            "no variance"
            if r.dz is None
            else f"{_num(r.dz, 2)} {wording.ci_d(r.dz_low, r.dz_high)}"
        )
        cells += [
            f"[{_num(r.paired_low)}, {_num(r.paired_high)}]",
            dz,
            f"{r.paired_p:.2g}",
            "—" if r.correlation is None else f"{r.correlation:.2f}",
        ]
    else:
        cells += ["not paired"] * 4
    return cells


def evidence_blocks(
    exp: ExperimentReport, evs: Sequence[evidence.ComparisonEvidence]
) -> list[Block]:
    if not evs:
        return []
    header = [
        "A vs B",
        "episodes A better",
        "episodes B better",
        "expected by chance per direction / most chance explains per direction",
        f"blocks of {evidence.BLOCK}: A better / B better / blocks",
        f"mean difference, A better by ({exp.metric})",
        "d (per-episode SDs)",
        "detectable at 80 % power: d (≈ units)",
    ]
    stab = exp.session_stability
    rows = []
    for e in evs:
        per_dir = stats.expected_by_chance(e.n_episodes, e.alpha, e.sided, per_direction=True)
        d = "— (no variance)" if e.sd_zero else _num(e.effect_d, 2)
        detectable = _num(e.detectable_d, 2) + (
            "" if e.sd_zero else f" (≈ {_num(e.detectable_units, 3)})"
        )
        rows.append(
            [
                _pair_cell(exp, e, stab),
                wording.item_set(e.better, e.first_better, e.last_better),
                wording.item_set(e.worse, e.first_worse, e.last_worse),
                f"{per_dir:.1f} / {e.bound_direction}",
                f"{e.block_better} / {e.block_worse} / {e.n_blocks} "
                f"(chance ≤ {e.block_bound_direction} per direction)",
                _num(e.mean_difference),
                d,
                detectable,
            ]
        )
    side = "two-sided" if exp.sided == "two" else "one-sided"
    run_header = [
        "A vs B",
        "episodes",
        f"A better by ({exp.metric} per episode)",
        "95 % CI (Welch)",
        "95 % CI (stratified bootstrap)",
        "Cohen's d [95 % CI]",
        "Welch p",
        "paired: 95 % CI",
        "paired: d_z [95 % CI]",
        "paired p",
        "r (A, B session means)",
    ]
    run_rows = [_run_row(_pair_cell(exp, e, stab), r) for e in evs for r in e.runs]
    paired = any(r.paired for e in evs for r in e.runs)
    seeds = (
        "Sessions are paired: session i of every algorithm uses the seed "
        "session_seed(base seed, i) = mix_seed(base seed, i) (SplitMix64; the learner "
        "draws from stream 0 and the environment from stream 1 of that seed), so session "
        "i of A and of B start from the same random state; the paired test compares them "
        "session by session. Welch's test, the paper's, treats them as independent."
        if paired
        else "Sessions are not paired (their seeds differ or are unknown)."
    )
    return [
        ("h", 3, "Comparisons: what the tests show and could show"),
        (
            "p",
            f"Welch's t per episode (Eq. 8, {side}, α = {exp.alpha:g}) and on each session's "
            f"means over blocks of {evidence.BLOCK} episodes. With no difference at all, an "
            "episode comes out significant in one given direction with probability α/2 "
            "(two-sided test; α one-sided); “most chance explains” is the binomial 1 − α "
            "quantile of that count, and a direction is beyond chance only when its own "
            "count passes it. The detectable difference is the smallest standardised "
            "difference one episode's test finds with 80 % power at these sessions "
            "(noncentral t), in the metric's units at the median per-episode standard "
            "deviation.",
        ),
        ("table", header, rows),
        ("h", 3, "Run-level effects: session means"),
        (
            "p",
            "Each session summarised by its mean over the episodes shown (the whole run, "
            "and each claim's window), then A against B: the difference of the means "
            "(positive: A better), a 95 % Welch interval and p-value, a 95 % stratified "
            f"percentile bootstrap ({run_level.N_BOOT:,} resamples within each algorithm and "
            "case base, seeded by the base seed), Cohen's d on the pooled SD with its "
            "noncentral-t interval." + conditional_bootstrap_note(exp) + " " + seeds,
        ),
        ("table", run_header, run_rows),
    ]


# ---------------------------------------------------------------- metrics


def _cell(x: np.ndarray) -> str:
    k = max(1, x.shape[1] // 10)
    return (
        f"{_num(float(x.mean()))} ({_num(float(x[:, :k].mean()))} → "
        f"{_num(float(x[:, -k:].mean()))})"
    )


def metrics_blocks(exp: ExperimentReport) -> list[Block]:
    """Every metric per algorithm: mean over all episodes (first 10 % → last 10 %)."""
    df = exp.results
    columns = [m for m in ("steps", "return", "goals", "events") if m in df.columns]
    extra = df.copy()
    derived = []
    if "goals" in df.columns:
        extra["success"] = (df["goals"] > 0).astype(np.float64)
        derived.append(("success", "success rate (share of episodes reaching the goal)"))
    shares = []  # per-episode counts of H's steps, as shares of the episode's steps
    for column, share, label in (
        ("h_decided", "h_share", "share of steps where H overrode Q̂"),
        ("h_tie_broken", "h_tie_share", "share of steps where H broke Q̂'s tie"),
    ):
        if column in df.columns and "steps" in df.columns:
            # null for algorithms without a heuristic (and results recorded before the count)
            extra[share] = df[column] / df["steps"].clip(lower=1)
            derived.append((share, label))
            shares.append(share)
    keys = columns + [d for d, _ in derived]
    if not keys:
        return []
    arrays = {m: stats.to_arrays(extra, m) for m in keys if m not in shares}
    for share in shares:
        recorded = extra.groupby("algorithm", sort=False)[share].transform(
            lambda x: bool(x.notna().all())
        )
        arrays[share] = (
            stats.to_arrays(extra[recorded.astype(bool)], share) if recorded.any() else {}
        )
    header = ["algorithm", "sessions", *columns, *(label for _, label in derived)]
    stab = exp.session_stability
    rows = []
    for name, x0 in arrays[keys[0]].items():
        cells = [_algorithm_cell(exp, name, stab), str(x0.shape[0])]
        for m in keys:
            if m in shares and name in exp.baselines:
                cells.append("—")  # no heuristic
            elif m in shares and name not in arrays[m]:  # e.g. π-reuse, or older results
                cells.append("not recorded")
            else:
                cells.append(_cell(arrays[m][name]))
        rows.append(cells)
    return [
        ("h", 3, "Metrics"),
        (
            "p",
            "Mean per episode over all sessions and episodes (in brackets: first 10 % → "
            "last 10 % of the episodes).",
        ),
        ("table", header, rows),
    ]


def aggregate_blocks(exp: ExperimentReport, seed: int = 0) -> list[Block]:
    """rliable-style: IQM and mean of the sessions' areas under the curve, IQM of the final
    10 %, with stratified-bootstrap 95 % intervals (strata: the case bases)."""
    curves = stats.to_arrays(exp.results, exp.metric)
    strata = exp.session_strata
    rng = np.random.default_rng(seed)
    stab = exp.session_stability
    scored = []
    for name, x in curves.items():
        s = strata.get(name)
        auc = aggregates.auc(x)
        cells = [_algorithm_cell(exp, name, stab), str(x.shape[0])]
        found = [
            aggregates.stratified_bootstrap(scores, fn, rng, strata=s, n_boot=1000)
            for scores, fn in (
                (auc, aggregates.iqm),
                (auc, np.mean),
                (aggregates.final(x), aggregates.iqm),
            )
        ]
        cells += [f"{_num(r.value)} [{_num(r.low)}, {_num(r.high)}]" for r in found]
        scored.append((found[0].value, cells))  # ranked by the IQM of the AUC
    # ranked by the IQM of the AUC, best first (the bootstrap draws above keep spec order)
    scored.sort(key=lambda item: item[0], reverse=exp.direction == "higher")
    rows = [[str(rank), *cells] for rank, (_, cells) in enumerate(scored, start=1)]
    by = "the case base each session used" if strata else "one stratum"
    return [
        ("h", 3, "Aggregates over sessions"),
        (
            "p",
            f"In the style of rliable (Agarwal et al. 2021): each session scored by the "
            f"area under its learning curve of {exp.metric} (divided by the episodes) or "
            "its mean over the last 10 % of episodes; the interquartile mean (IQM) is the "
            "mean of the middle 50 % of sessions. Brackets: 95 % stratified-bootstrap "
            f"intervals (1,000 resamples; strata: {by}). Ranked by the IQM of the AUC, "
            f"best ({exp.direction} {exp.metric}) first." + conditional_bootstrap_note(exp),
        ),
        (
            "table",
            ["rank", "algorithm", "sessions", "IQM of AUC", "mean AUC", "IQM of final 10 %"],
            rows,
        ),
    ]


def conditional_bootstrap_note(exp: ExperimentReport) -> str:
    """What a stratified bootstrap over several case bases does and does not cover (``""``
    when no algorithm's sessions use more than one case base)."""
    several = {name: len(np.unique(s)) for name, s in exp.session_strata.items()}
    several = {name: k for name, k in several.items() if k > 1}
    if not several:
        return ""
    which = ", ".join(f"{k} for {name}" for name, k in several.items())
    return (
        f" Where sessions use several case bases ({which}), the bootstrap resamples "
        "sessions within each one: its interval holds those case bases fixed and leaves "
        "out the spread between them, which Welch's interval over the pooled sessions "
        "includes; it says nothing of another draw of case bases."
    )


# ---------------------------------------------------------------- heuristics


def _share_cell(share: float | None, greedy: float | None) -> str:
    text = _pct(share)
    return text if greedy is None else f"{text} (≈ {_pct(greedy)})"


def _oracle_cell(d: HeuristicDiagnostics) -> str:
    if d.oracle is None:
        return "no oracle"
    text = f"{_pct(d.agreement)} / {_pct(d.oracle_match)} ({d.oracle}"
    if d.oracle_set and d.oracle_tied is not None:
        text += f"; several optimal actions in {_pct(d.oracle_tied)} of its states"
    elif not d.oracle_set:
        text += "; its table alone, no optimal set recorded"
    return text + ")"


def diagnostics_blocks(exp: ExperimentReport) -> list[Block]:
    if not exp.diagnostics:
        return []
    header = [
        "algorithm",
        "case base",
        "provider",
        "states with a suggestion",
        "steps in a suggested state",
        "steps where H overrode Q̂ (≈ of greedy steps)",
        "steps where H broke Q̂'s tie (≈ of greedy steps)",
        "suggestions in the oracle's optimal set (states both cover / oracle's states)",
        "suggestions per action",
    ]
    rows = []
    for d in exp.diagnostics:
        actions = ", ".join(
            f"{k} {_pct(v / d.suggested_states) if d.suggested_states else '0'}"
            for k, v in d.action_counts.items()
            if v
        )
        rows.append(
            [
                d.algorithm + (" (control)" if d.algorithm in exp.controls else ""),
                "—" if d.source is None else str(d.source),
                d.provider,
                f"{d.suggested_states:,} of {d.states:,} ({_pct(d.coverage)})",
                _pct(d.visit_share),
                _share_cell(d.decided_share, d.greedy_decided_share),
                _share_cell(d.tie_share, d.greedy_tie_share),
                _oracle_cell(d),
                actions or "none",
            ]
        )
    blocks: list[Block] = [
        ("h", 3, "Heuristic diagnostics"),
        (
            "p",
            "What the suggestions were and what they did: the share of the target's states "
            "with a suggestion (the stored table), of the steps taken in such a state, of "
            "the steps whose action H decided (Eq. 5), split into the steps where ξH "
            "overrode Q̂'s argmax (the metric h_decided) and those where the suggestion was "
            "one of Q̂'s tied argmaxes and H broke the tie (h_tie_broken), the share of the "
            "suggestions in the oracle control's optimal set (ties included: any of the "
            "oracle's equally good actions agrees), and the actions suggested. "
            "“not recorded”: this run's results do not hold that count.",
        ),
        ("table", header, rows),
    ]
    rollouts: dict[tuple, list[str]] = {}
    for d in exp.diagnostics:  # algorithms sharing a table share its rollout: listed once
        if d.rollout:
            rollouts.setdefault((d.source, d.rollout), []).append(d.algorithm)
    if rollouts:
        blocks.append(
            (
                "p",
                "Where the suggestions lead: each table followed greedily, without "
                "learning, from the starts the environment gives for reset seeds "
                f"0–{DEFAULT_SEEDS - 1}; a loop is named only when the state (and "
                "the environment's generator) repeats exactly.",
            )
        )
    several = len({source for source, _ in rollouts}) > 1
    for (source, lines), names in rollouts.items():
        where = f" (case base {source})" if several and source is not None else ""
        blocks.append(("p", f"Suggestion rollout of {', '.join(names)}{where}: {lines[0]}."))
        if len(lines) > 1:
            blocks.append(("ul", list(lines[1:])))
    shared: dict[tuple, list[str]] = {}
    first: dict[tuple, HeuristicDiagnostics] = {}
    for d in exp.diagnostics:  # algorithms sharing a table share its facts: listed once
        key = (d.provider, d.source, tuple(sorted(d.facts.items(), key=lambda kv: kv[0])))
        shared.setdefault(key, []).append(d.algorithm)
        first.setdefault(key, d)
    rows = [
        [
            ", ".join(names),
            "—" if first[key].source is None else str(first[key].source),
            k,
            _num(v) if isinstance(v, float) else ("none" if v is None else str(v)),
        ]
        for key, names in shared.items()
        for k, v in first[key].facts.items()
    ]
    if rows:
        blocks.append(("p", "What the providers recorded about their source runs and tables:"))
        blocks.append(("table", ["algorithms", "case base", "item", "value"], rows))
    return blocks


# ---------------------------------------------------------------- robustness


def robustness_blocks(exp: ExperimentReport) -> list[Block]:
    """Per case base: the sessions that used it against the comparison's B (Welch on the
    sessions' means over the run), and how many of the K are better or worse."""
    per = per_source_curves(exp)
    if not per:
        return []
    curves = stats.to_arrays(exp.results, exp.metric)
    blocks: list[Block] = [
        ("h", 3, "Robustness over case bases"),
        (
            "p",
            "Each case base's sessions against the comparison's second "
            "algorithm, Welch's t on each session's mean over the run "
            f"(α = {exp.alpha:g}, {exp.sided}-sided); the figure shows "
            "every case base's curve and the pooled one.",
        ),
    ]
    sign = 1.0 if exp.direction == "higher" else -1.0
    for a, b in evidence_pairs(exp):
        if a not in per or b not in curves:
            continue
        rb = curves[b].mean(axis=1)
        rows, better, worse = [], 0, 0
        for k, x in per[a].items():
            ra = x.mean(axis=1)
            verdict = "—"
            if ra.size >= 2:
                # oriented so that "higher" means "A better"
                w = (
                    stats.welch(ra[:, None], rb[:, None])
                    if sign > 0
                    else stats.welch(rb[:, None], ra[:, None])
                )
                if stats.significant(w, exp.alpha, exp.sided, "higher")[0]:
                    verdict, better = f"{a} better", better + 1
                elif stats.significant(w, exp.alpha, exp.sided, "lower")[0]:
                    verdict, worse = f"{b} better", worse + 1
                else:
                    verdict = "indistinguishable"
            else:
                verdict = "one session: not testable"
            rows.append(
                [
                    str(k),
                    str(ra.size),
                    _num(float(ra.mean())),
                    _num(sign * float(ra.mean() - rb.mean())),
                    verdict,
                ]
            )
        blocks.append(
            (
                "p",
                f"{a} vs {b}: {better} of {len(per[a])} case bases give {a} a "
                f"significant advantage, {worse} a significant disadvantage.",
            )
        )
        blocks.append(
            (
                "table",
                [
                    "case base",
                    "sessions",
                    f"mean {exp.metric}",
                    f"{a} better by",
                    "Welch's t on run means",
                ],
                rows,
            )
        )
    return blocks


# ---------------------------------------------------------------- choices


def choices_blocks(exp: ExperimentReport) -> list[Block]:
    if not exp.choices:
        return []
    rows = []
    for c in exp.choices:
        paper = c.get("paper") or "silent"
        status = (
            "our deviation from the paper"
            if c.get("deviation")
            else "the paper is silent: our choice"
            if not c.get("paper")
            else "as the paper"
        )
        rows.append([c.get("topic", ""), paper, c.get("here", ""), status, c.get("rationale", "")])
    return [
        ("h", 3, "Modelling choices"),
        (
            "p",
            "What the paper fixes, and what this experiment chose where the paper is "
            "silent or where it departs from it, each with its reason.",
        ),
        ("table", ["topic", "the paper", "this experiment", "status", "why"], rows),
    ]
