"""The run's summary as data and as Markdown: ``summary.json`` and ``summary.md``.

:func:`build_summary` collects, per experiment, the summary table (every algorithm's
mean of the metric over the first 10 % of episodes, the last 10 % and episode 1, over
sessions), the claim verdicts and, where sessions used several heuristic sources, the
run-level gain per source (:mod:`tlharl.report.sources`). :func:`render_summary` turns
that record into Markdown, and is the only function that does: the report folder's
``summary.md``, and the README's results section (:mod:`tlharl.report.readme`) are its
output for a stored ``summary.json``, so the README can be checked against the run.

A claim marked ``supported`` whose second algorithm (B) scores below the experiment's
uniform-random control over the run is said to rest on a baseline below chance. A claim
keeps what the report says of it: the qualification of a reading that uses unstable
sessions (``caveat``, beside its verdict) and the second reading on session means
(``second``), so the README's verdicts are never drawn from unstable sessions unsaid.

Numbers are formatted by :func:`fmt`: one decimal below 100, none from 100 on.
"""

from __future__ import annotations

import math
import platform
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tlharl import stats
from tlharl.claims import ClaimResult
from tlharl.report import sections
from tlharl.report.experiment import ExperimentReport
from tlharl.report.sources import source_gain
from tlharl.report.text import md_cell, md_text

#: Version of the summary record's layout.
SUMMARY_VERSION = 1
#: Experiments with more algorithms than this list only their main ones and controls.
MAX_ROWS = 12


def fmt(x: float | None) -> str:
    """One decimal below 100, none from 100 on ("—" for None / not finite)."""
    if x is None or not math.isfinite(x):
        return "—"
    return f"{x:.1f}" if abs(x) < 100 else f"{x:.0f}"


def _roles(exp: ExperimentReport) -> dict[str, str]:
    out = {}
    for a in exp.parameters.get("algorithms", ()) if isinstance(exp.parameters, Mapping) else ():
        if isinstance(a, Mapping) and isinstance(a.get("name"), str):
            out[a["name"]] = str(a.get("role") or "main")
    for name in exp.controls:
        out[name] = "control"
    return out


def random_control(exp: ExperimentReport) -> str | None:
    """The uniform-random control (a control without a heuristic whose ε is 1)."""
    for a in exp.parameters.get("algorithms", ()) if isinstance(exp.parameters, Mapping) else ():
        if (
            isinstance(a, Mapping)
            and a.get("name") in exp.controls
            and not a.get("provider")
            and float((a.get("params") or {}).get("epsilon", 0.0)) == 1.0
        ):
            return str(a["name"])
    return None


def _claim(
    r: ClaimResult, means: Mapping[str, float], chance: str | None, higher: bool
) -> dict[str, Any]:
    c = r.claim
    note = None
    if r.verdict == "supported" and chance is not None and c.b in means and chance in means:
        below = means[c.b] < means[chance] if higher else means[c.b] > means[chance]
        if below:
            note = (
                f"{c.b} scores below uniform random play ({fmt(means[c.b])} against "
                f"{fmt(means[chance])} {c.metric} per episode): the claim rests on a "
                "baseline below chance"
            )
    return {
        "figure": c.figure or "",
        "claim": c.paper_text,
        "here": r.measured_text,
        "verdict": r.verdict,
        "caveat": r.caveat,
        "second": r.run_text,
        "note": note,
    }


def chance_notes(exp: ExperimentReport, claims: Sequence[ClaimResult]) -> list[str]:
    """For each supported claim of ``exp`` whose B scores below its uniform-random control:
    "Fig. 4b: supported, but …" (empty without such a claim or control)."""
    chance = random_control(exp)
    if chance is None:
        return []
    curves = stats.to_arrays(exp.results, exp.metric)
    means = {n: float(x.mean()) for n, x in curves.items()}
    out = []
    for r in claims:
        note = _claim(r, means, chance, exp.direction == "higher")["note"]
        if note:
            out.append(f"{r.claim.figure or r.claim.paper_text}: supported, but {note}.")
    return out


def experiment_summary(exp: ExperimentReport, claims: Sequence[ClaimResult]) -> dict[str, Any]:
    """One experiment's part of the summary record."""
    curves = stats.to_arrays(exp.results, exp.metric)
    roles = _roles(exp)
    names = list(curves)
    if len(names) > MAX_ROWS:
        names = [n for n in names if roles.get(n, "main") != "variant"]
    rows = []
    for name in names:
        x = curves[name]
        k = max(1, x.shape[1] // 10)
        rows.append(
            {
                "algorithm": name,
                "role": roles.get(name, "main"),
                "sessions": int(x.shape[0]),
                "first_10pct": float(x[:, :k].mean()),
                "last_10pct": float(x[:, -k:].mean()),
                "episode_1": float(x[:, 0].mean()),
                "mean": float(x.mean()),
            }
        )
    means = {n: float(curves[n].mean()) for n in curves}
    chance = random_control(exp)
    gains = [
        {
            "algorithm": g.algorithm,
            "baseline": g.baseline,
            "sessions": g.sessions,
            "per_source": [g.per_source[k] for k in sorted(g.per_source)],
            "mean": g.mean,
            "low": g.low,
            "high": g.high,
            "pooled": g.pooled,
            "pooled_low": g.pooled_low,
            "pooled_high": g.pooled_high,
        }
        for g in source_gain(exp)
    ]
    episodes = int(exp.results["episode"].nunique())
    return {
        "name": exp.name,
        "title": exp.title or exp.name,
        "metric": exp.metric,
        "direction": exp.direction,
        "episodes": episodes,
        "episode_steps": exp.episode_steps,
        "random_control": chance,
        "rows": rows,
        "claims": [_claim(r, means, chance, exp.direction == "higher") for r in claims],
        "gains": gains,
        "check_first": sections.flags(exp),
    }


def _commit() -> str | None:
    """The git commit of the source tree tlharl runs from, if it is a checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def build_summary(
    exps: Sequence[ExperimentReport], claims: Mapping[str, Sequence[ClaimResult]]
) -> dict[str, Any]:
    """The summary record of a run (see the module docstring)."""
    import tlharl

    return {
        "version": SUMMARY_VERSION,
        "made_by": {
            "tlharl": tlharl.__version__,
            "commit": _commit(),
            "machine": f"{platform.machine()}, {platform.platform()}, "
            f"Python {platform.python_version()}",
        },
        "experiments": [experiment_summary(e, claims.get(e.name, ())) for e in exps],
    }


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = [
        "| " + " | ".join(md_cell(h) for h in header) + " |",
        "|" + "|".join(" --- " for _ in header) + "|",
    ]
    out += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in rows]
    return out


def _labelled(name: str, role: str) -> str:
    """``name`` with its role in brackets, unless the name already says it."""
    if role in ("control", "variant") and role not in name:
        return f"{name} ({role})"
    return name


def _interval(low: float | None, high: float | None) -> str:
    return "—" if low is None or high is None else f"[{fmt(low)}, {fmt(high)}]"


def _claims_table(claims: Sequence[Mapping[str, Any]]) -> list[str]:
    """The claims' table: the per-episode verdict (the paper's reading) with its caveat and
    note, and the second reading on session means where the record holds one (records
    written before it was kept have neither, and keep their four columns)."""
    second = any("second" in c for c in claims)
    header = ["figure", "the paper's claim", "here", "verdict"]
    if second:
        header = [*header[:3], "verdict (per episode: the paper's reading)"]
        header.append("second reading (session means)")
    rows = []
    for c in claims:
        verdict = c["verdict"]
        for extra in (c.get("caveat"), c.get("note")):
            verdict += f" — {extra}" if extra else ""
        row = [c["figure"], c["claim"], c["here"], verdict]
        if second:
            row.append(c.get("second") or "—")
        rows.append(row)
    return _table(header, rows)


def render_summary(summary: Mapping[str, Any]) -> str:
    """The summary record as Markdown (the report's ``summary.md``, the README section)."""
    made = summary.get("made_by", {})
    lines = [
        f"Generated from the run's `summary.json` (tlharl {made.get('tlharl', '?')}, "
        f"commit {made.get('commit') or 'not recorded'}, {made.get('machine', '?')}"
        + (f"; command: `{made['command']}`" if made.get("command") else "")
        + ").",
        "",
    ]
    for e in summary.get("experiments", ()):
        steps = f", {e['episode_steps']:,}-step cap" if e.get("episode_steps") else ""
        better = "higher" if e["direction"] == "higher" else "lower"
        lines += [
            f"**{md_text(e['title'])}** (`{e['name']}`): {e['metric']} per episode, {better} is "
            f"better; {e['episodes']} episodes{steps}. Means over sessions.",
            "",
        ]
        if e.get("check_first"):  # what needs a look comes before the numbers
            lines += ["Check first:", "", *(f"- {md_text(f)}" for f in e["check_first"]), ""]
        rows = [
            [
                _labelled(r["algorithm"], r["role"]),
                str(r["sessions"]),
                fmt(r["first_10pct"]),
                fmt(r["last_10pct"]),
                fmt(r["episode_1"]),
            ]
            for r in e["rows"]
        ]
        lines += _table(["algorithm", "sessions", "first 10 %", "last 10 %", "episode 1"], rows)
        lines.append("")
        if e.get("gains"):
            lines += [
                f"Run-level gain over {md_text(e['gains'][0]['baseline'])} ({e['metric']} per "
                "episode, positive = better; 95 % intervals: Student's t over the "
                "sources, Welch's over the pooled sessions):",
                "",
            ]
            lines += _table(
                ["algorithm", "gain per source", "mean over sources", "pooled sessions"],
                [
                    [
                        g["algorithm"],
                        ", ".join(fmt(v) for v in g["per_source"]),
                        f"{fmt(g['mean'])} {_interval(g['low'], g['high'])}",
                        f"{fmt(g['pooled'])} {_interval(g['pooled_low'], g['pooled_high'])}",
                    ]
                    for g in e["gains"]
                ],
            )
            lines.append("")
        if e.get("claims"):
            lines += _claims_table(e["claims"])
            lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def summary_json(summary: Mapping[str, Any]) -> str:
    """The summary record as JSON text (sorted keys, finite numbers only)."""
    import json

    def clean(v: Any) -> Any:
        if isinstance(v, float | np.floating):
            return float(v) if math.isfinite(v) else None
        if isinstance(v, Mapping):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(summary), indent=1, sort_keys=True, ensure_ascii=False) + "\n"
