"""The report's document: blocks (headings, paragraphs, tables, images) and their
Markdown and HTML renderings.

The HTML is generated from the same blocks as the Markdown, uses no network
resource (inline CSS) and refers to the figures by relative paths.
"""

from __future__ import annotations

import math
import os
import platform
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tlharl import plots
from tlharl.claims import KIND_TEXT, ClaimResult
from tlharl.report import sections
from tlharl.report import sources as source_sections
from tlharl.report.experiment import ExperimentReport
from tlharl.report.summary import chance_notes
from tlharl.report.text import html_text, md_cell, md_text
from tlharl.rng import session_seed


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping) and v:
            out.extend(_flatten(v, key))
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            for i, x in enumerate(v):
                label = x.get("name") if isinstance(x.get("name"), str) else str(i)
                out.extend(_flatten(x, f"{key}[{label}]"))
        else:
            out.append((key, _fmt_value(v)))
    return out


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}" if math.isfinite(v) else str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{}" if not v else ", ".join(f"{k} = {_fmt_value(x)}" for k, x in v.items())
    if v is None:
        return "none"
    return str(v)


def _fmt_num(x: float) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"


def _fmt_time(seconds: float | None) -> str:
    if seconds is None:
        return "not recorded"
    if seconds < 120:
        return f"{seconds:.1f} s"
    return f"{seconds / 60:.1f} min ({seconds:.0f} s)"


def claims_table(results: Sequence[ClaimResult]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the claims table (paper beside this run)."""
    header = [
        "figure",
        "claim",
        "paper",
        "here (per episode)",
        "verdict (per episode: the paper's reading)",
        "second reading (session means)",
        "details",
    ]
    rows = []
    for r in results:
        c = r.claim
        rows.append(
            [
                c.figure or "",
                f"{c.a} better than {c.b} ({c.metric}, {c.direction} is better)",
                KIND_TEXT[c.kind].format(n=c.paper_episode) + (f" — “{c.text}”" if c.text else ""),
                r.measured_text,
                r.verdict_text,
                r.run_text or "—",
                r.detail,
            ]
        )
    return header, rows


def _seed_rows(exp: ExperimentReport) -> tuple[list[str], list[list[str]]] | None:
    if exp.seeds:
        header = ["label", "seeds"]
        return header, [[k, ", ".join(str(int(s)) for s in v)] for k, v in exp.seeds.items()]
    if exp.base_seed is None:
        return None
    sessions = sorted(int(s) for s in pd.unique(exp.results["session"]))
    header = ["session", "seed = session_seed(base, session)"]
    return header, [[str(s), str(session_seed(int(exp.base_seed), s))] for s in sessions]


def _versions() -> list[list[str]]:
    import matplotlib
    import scipy

    import tlharl

    return [
        ["tlharl", tlharl.__version__],
        ["Python", platform.python_version()],
        ["numpy", np.__version__],
        ["scipy", scipy.__version__],
        ["pandas", pd.__version__],
        ["matplotlib", matplotlib.__version__],
        ["platform", platform.platform()],
    ]


#: How tlharl derives the sessions' seeds (said beside the seeds and the paired tests).
SHARED_SEEDS = (
    "Session i of every algorithm uses the same seed, session_seed(base seed, i) = "
    "mix_seed(base seed, i) (a SplitMix64 hash; tlharl.rng), and draws its learner's "
    "random numbers from stream 0 and its environment's from stream 1 of it: the "
    "algorithms' sessions are paired, which the paired run-level tests use."
)

#: The paper this project reproduces (also in CITATION.cff's ``references``).
PAPER = (
    "Bianchi, Santos, da Silva, Celiberto Jr and López de Mántaras, “Heuristically "
    "Accelerated Reinforcement Learning by Means of Case-Based Reasoning and Transfer "
    "Learning” (J. Intell. Robot. Syst., 2017, published online 30 October 2017)"
)


def document_title(exps: Sequence[ExperimentReport]) -> str:
    """The report's title from its experiments: the paper's reproduction only when every
    experiment reproduces a claim of the paper; else the experiment's own title."""
    if exps and all(e.paper_claims for e in exps):
        return "tlharl: reproduction of Bianchi et al. 2017"
    if len(exps) == 1:
        return exps[0].title or exps[0].name
    return "tlharl report: " + ", ".join(e.name for e in exps)


def _framing(exps: Sequence[ExperimentReport]) -> str:
    paper = [e.name for e in exps if e.paper_claims]
    text = "Every number below is computed from the stored results of this run."
    if paper and len(paper) == len(exps):
        return f"Reproduction of {PAPER} with tlharl. " + text
    if paper:
        return (
            f"The experiments {', '.join(paper)} reproduce claims of {PAPER}; the others "
            "are experiments of their own. " + text
        )
    return "An experiment run with tlharl. " + text


#: Topic prefix of the modelling choices that say what was simulated in place of a robot.
SIMULATED_TOPIC = "simulated in place of"


def simulated_blocks(exps: Sequence[ExperimentReport]) -> list[tuple]:
    """What was simulated in place of which real robot, and what is therefore not tested:
    the experiments' ``simulated in place of …`` modelling choices, each listed once."""
    seen: dict[tuple[str, str], list[str]] = {}
    texts: dict[tuple[str, str], str] = {}
    for exp in exps:
        for c in exp.choices:
            if not str(c.get("topic", "")).startswith(SIMULATED_TOPIC):
                continue
            key = (str(c.get("paper", "")), str(c.get("here", "")))
            seen.setdefault(key, []).append(exp.name)
            texts[key] = str(c.get("rationale", ""))
    if not seen:
        return []
    items = [
        f"In place of {paper}: {here} ({', '.join(names)}). {texts[(paper, here)]}"
        for (paper, here), names in seen.items()
    ]
    return [
        (
            "p",
            "The paper's experiments ran on real robots; this reproduction runs them "
            "in simulation:",
        ),
        ("ul", items),
    ]


def _figure_blocks(
    exp: ExperimentReport, figs: Mapping[str, list[Path]], rel_root: Path, keys: Sequence[str]
) -> list[tuple]:
    out = []
    for key, paths in figs.items():
        if not any(key == k or key.startswith(k) for k in keys):
            continue
        png = [p for p in paths if p.suffix == ".png"] or paths
        rel = os.path.relpath(png[0], rel_root).replace(os.sep, "/")
        if key == "curves":
            alt = f"{exp.name}: learning curves of {exp.metric}"
        elif key == "controls":
            alt = f"{exp.name}: controls (not the paper's algorithms), {exp.metric}"
        elif key == "robustness":
            alt = f"{exp.name}: {exp.metric} per case base and pooled"
        else:
            a, b = key[2:].split("|", 1)
            alt = f"{exp.name}: Welch's t, {a} vs {b}"
        out.append(("img", rel, alt))
    return out


def _capped_share(exp: ExperimentReport) -> float | None:
    """Share of episodes that ran to the episode cap (None: no cap known or no steps)."""
    if exp.episode_steps is None or "steps" not in exp.results.columns:
        return None
    return float((exp.results["steps"] >= exp.episode_steps).mean())


def coinciding_curves(exp: ExperimentReport) -> list[tuple[str, ...]]:
    """Groups of algorithms whose mean curves (over sessions, per episode) are equal: drawn,
    the last hides the others."""
    r = exp.results
    if exp.metric not in r.columns or not {"algorithm", "episode"} <= set(r.columns):
        return []
    means = r.groupby(["algorithm", "episode"], sort=False)[exp.metric].mean()
    groups: dict[bytes, list[str]] = {}
    for name in dict.fromkeys(r["algorithm"]):
        curve = means.loc[name].sort_index().to_numpy(dtype=np.float64)
        groups.setdefault(curve.tobytes(), []).append(str(name))
    return [tuple(g) for g in groups.values() if len(g) > 1]


def _coincide_note(exp: ExperimentReport) -> list[tuple]:
    groups = coinciding_curves(exp)
    if not groups:
        return []
    text = "; ".join(
        " and ".join(g) if len(g) == 2 else ", ".join(g[:-1]) + " and " + g[-1] for g in groups
    )
    return [
        (
            "p",
            f"The curves of {text} coincide (equal means at every episode): "
            "in the figure the last drawn hides the others.",
        )
    ]


def _experiment_heading(exp: ExperimentReport, title: str | None) -> str:
    """An experiment's H2: its title and name, or "Results (name)" when the H1 already
    is its title."""
    own = f"{exp.title} ({exp.name})" if exp.title else exp.name
    if title is not None and title in (exp.title, exp.name):
        return f"Results ({exp.name})"
    return own


def _experiment_blocks(
    exp: ExperimentReport,
    figs: Mapping[str, list[Path]],
    claims: Sequence[ClaimResult],
    rel_root: Path,
    title: str | None = None,
) -> list[tuple]:
    doc: list[tuple] = [("h", 2, _experiment_heading(exp, title))]
    if exp.description:
        doc.append(("p", exp.description))
    label = plots.metric_label(exp.metric, exp.episode_steps, _capped_share(exp))
    window = exp.figure_window
    doc.append(
        (
            "p",
            f"Metric: {exp.metric} — {label}; "
            f"{exp.direction} is better. Runtime: {_fmt_time(exp.runtime_s)}. "
            f"Significance level {exp.alpha:g}, "
            f"{'two' if exp.sided == 'two' else 'one'}-sided"
            + (
                f"; tests on a moving average over {exp.window} episodes"
                if exp.window and exp.window > 1
                else "; tests per episode"
            )
            + (f"; figures smoothed over {window} episodes" if window and window > 1 else "")
            + ".",
        )
    )
    evs = sections.comparison_evidence(exp)
    doc += sections.summary_blocks(exp, claims, evs)
    doc += sections.metrics_blocks(exp)
    doc += sections.aggregate_blocks(exp, int(exp.base_seed or 0))
    doc += _figure_blocks(exp, figs, rel_root, ("curves",))
    if "curves" in figs:
        doc += _coincide_note(exp)
    if "controls" in figs:
        doc.append(("h", 3, "Controls"))
        doc.append(
            (
                "p",
                "Controls are not the paper's algorithms: "
                + ", ".join(exp.controls)
                + " feed the same HA learner with "
                "knowledge of known quality (an oracle: the best policy of the target at "
                "hand — value iteration where the target has an exact model, else the "
                "majority vote of long Q-learning runs on it; a wrong heuristic: the "
                "oracle's worst action; a uniform-random learner: chance), to show "
                "what Eq. 5–7 make of good and of bad knowledge. Dashed, beside the "
                "learners without a heuristic.",
            )
        )
        doc += _figure_blocks(exp, figs, rel_root, ("controls",))
    doc += _figure_blocks(exp, figs, rel_root, ("t:",))
    doc += sections.evidence_blocks(exp, evs)
    if claims:
        paper = any(r.claim.from_paper for r in claims)
        doc.append(("h", 3, "The paper's claims" if paper else "Claims of this experiment"))
        header, rows = claims_table(claims)
        doc.append(("table", header, rows))
    doc += sections.diagnostics_blocks(exp)
    if exp.sources:
        doc += sections.robustness_blocks(exp)
        doc += _figure_blocks(exp, figs, rel_root, ("robustness",))
    doc += source_sections.source_blocks(exp)
    doc += sections.choices_blocks(exp)
    if exp.parameters:
        doc.append(("h", 3, "Parameters"))
        doc.append(
            (
                "table",
                ["parameter", "value"],
                [list(kv) for kv in _flatten(exp.parameters) if not kv[0].startswith("choices")],
            )
        )
    seeds = _seed_rows(exp)
    if seeds is not None:
        doc.append(("h", 3, "Seeds"))
        doc.append(
            (
                "p",
                (f"Base seed: {exp.base_seed}. " if exp.base_seed is not None else "")
                + SHARED_SEEDS,
            )
        )
        doc.append(("table", *seeds))
    return doc


def _document(
    title: str | None,
    exps: Sequence[ExperimentReport],
    figures: Mapping[str, Mapping[str, list[Path]]],
    claim_results: Mapping[str, list[ClaimResult]],
    rel_root: Path,
    runtime_s: float | None,
    notes: Sequence[str],
) -> list[tuple]:
    heading = title or document_title(exps)
    doc: list[tuple] = [("h", 1, heading), ("p", _framing(exps))]
    checks = [f"{e.name}: {f}" for e in exps for f in sections.flags(e)]
    if checks:
        doc.append(("h", 2, "Check first"))
        doc.append(
            (
                "p",
                "Numbers that need a look before anything below is read: sessions "
                "whose Q̂ grew beyond 10× the bound the rewards and γ allow (unstable) "
                "or became non-finite (diverged), the warnings the units raised during "
                "the run, and algorithms with no variance.",
            )
        )
        doc.append(("ul", checks))
    for note in notes:
        doc.append(("p", note))
    total = (
        runtime_s
        if runtime_s is not None
        else (
            sum(e.runtime_s for e in exps)
            if exps and all(e.runtime_s is not None for e in exps)
            else None
        )
    )
    # the run's facts and versions come after the results, at the end
    info = [
        ["experiments", ", ".join(e.name for e in exps)],
        ["total runtime", _fmt_time(total)],
        *_versions(),
    ]
    paper_claims = [r for e in exps for r in claim_results.get(e.name, []) if r.claim.from_paper]
    if paper_claims:
        doc.append(("h", 2, "The paper's claims and this run"))
        sided = {r.sided for r in paper_claims}
        doc.append(
            (
                "p",
                "An episode counts as “A better than B” when Welch's T (Eq. 8) in A's "
                "favour exceeds the critical value of Student's t at the "
                "Welch–Satterthwaite degrees of freedom "
                f"({' / '.join(sorted(s + '-sided' for s in sided))} at the "
                "significance shown). “supported”: observed at least as strongly as "
                "the paper states; “weaker”: observed less strongly; “only the first "
                "half”: better up to the episode, but not indistinguishable after it; "
                "“cannot be tested at this scale”: the claim's episode lies beyond the "
                "run (or leaves fewer than 10 episodes after it); episodes are "
                "numbered from 1. “from episode N on” tolerates as many "
                "non-significant episodes after N as chance explains (our reading). "
                "The second reading compares each session's mean over the claim's "
                "episodes (1…N for “up to N”, N to the end for “from N on”) with "
                "Welch's t, and paired by seed.",
            )
        )
        doc += simulated_blocks(exps)
        header, rows = claims_table(paper_claims)
        # the overview leaves out the details column; each experiment's section has it
        doc.append(
            (
                "table",
                ["experiment", *header[:-1]],
                [
                    [r.claim.experiment or "", *row[:-1]]
                    for r, row in zip(paper_claims, rows, strict=True)
                ],
            )
        )
        notes_ = [n for e in exps for n in chance_notes(e, claim_results.get(e.name, []))]
        if notes_:
            doc.append(("ul", notes_))
    for exp in exps:
        doc += _experiment_blocks(
            exp,
            figures.get(exp.name, {}),
            claim_results.get(exp.name, []),
            rel_root,
            heading if len(exps) == 1 else None,
        )
    doc.append(("h", 2, "Run facts and versions"))
    doc.append(("table", ["item", "value"], info))
    return doc


def render_markdown(doc: Sequence[tuple]) -> str:
    """Render a block list as Markdown."""
    out: list[str] = []
    for block in doc:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + md_text(block[2]))
        elif kind == "p":
            if block[1]:
                out.append(md_text(block[1]))
            else:
                continue
        elif kind == "table":
            header, rows = block[1], block[2]
            out.append("| " + " | ".join(md_cell(h) for h in header) + " |")
            out.append("|" + "|".join(" --- " for _ in header) + "|")
            out.extend("| " + " | ".join(md_cell(c) for c in row) + " |" for row in rows)
        elif kind == "img":
            out.append(f"![{md_cell(block[2])}]({block[1]})")
        elif kind == "ul":
            out.extend("- " + md_text(item) for item in block[1])
        out.append("")
    return "\n".join(out)


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
img { max-width: 100%; display: block; margin: 0.8em 0; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
nav ul { list-style: none; padding-left: 0; columns: 2; font-size: 0.9em; }
nav li.l3 { padding-left: 1.2em; }
"""


def heading_ids(doc: Sequence[tuple]) -> list[str]:
    """One unique anchor per heading of ``doc``, in order (``"summary"``, ``"summary-2"`` …)."""
    seen: dict[str, int] = {}
    out = []
    for block in doc:
        if block[0] != "h":
            continue
        base = re.sub(r"[^\w]+", "-", str(block[2]).lower()).strip("-") or "section"
        seen[base] = seen.get(base, 0) + 1
        out.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return out


def render_html(doc: Sequence[tuple]) -> str:
    """Render the same block list as a standalone HTML page (no external resource); every
    heading carries an anchor and, with two or more second-level headings, a list of
    contents after the first heading links to them."""
    esc = html_text
    title = next((b[2] for b in doc if b[0] == "h"), "tlharl report")
    out = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{esc(title)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
    ]
    ids = iter(heading_ids(doc))
    anchors = [(b, next(ids)) if b[0] == "h" else (b, None) for b in doc]
    sections = [(b[1], b[2], anchor) for b, anchor in anchors if b[0] == "h" and b[1] in (2, 3)]
    nav = ""
    if len(sections) > 1:
        nav = (
            "<nav><p>Contents:</p><ul>"
            + "".join(
                f'<li class="l{level}"><a href="#{esc(anchor, quote=True)}">{esc(text)}</a></li>'
                for level, text, anchor in sections
            )
            + "</ul></nav>"
        )
    for block, anchor in anchors:
        kind = block[0]
        if kind == "h":
            out.append(f'<h{block[1]} id="{esc(anchor, quote=True)}">{esc(block[2])}</h{block[1]}>')
            if nav:
                out.append(nav)
                nav = ""
        elif kind == "p":
            if block[1]:
                out.append(f"<p>{esc(block[1])}</p>")
        elif kind == "table":
            out.append("<table>")
            out.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in block[1]) + "</tr>")
            for row in block[2]:
                out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>")
            out.append("</table>")
        elif kind == "img":
            out.append(f'<img src="{esc(block[1], quote=True)}" alt="{esc(block[2], quote=True)}">')
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in block[1]) + "</ul>")
    out += ["</body>", "</html>", ""]
    return "\n".join(out)
