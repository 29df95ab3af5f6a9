"""The paper is cited under its own title and authors everywhere (README, report, docs,
CITATION.cff), never under those of its reference [14]."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
TITLE = (
    "Heuristically Accelerated Reinforcement Learning by Means of Case-Based Reasoning "
    "and Transfer Learning"
)
#: The title and an author of the paper's reference [14] (Celiberto et al. 2016), which an
#: earlier text gave as this paper's; spelled in pieces so this file does not hold them.
WRONG = ("a Case Study " + "with Real Robots", "Matsu" + "ura")


#: Every kind of text file the repository holds (the Kilobot firmware's C sources and the
#: humanoid's MJCF model cite the paper too).
SUFFIXES = (".py", ".md", ".toml", ".txt", ".cff", ".json", ".jsonl", ".html", ".c", ".h")
SUFFIXES += (".xml", ".in", ".cfg", ".yml", ".yaml", ".sh")


def _texts():
    for folder in ("src", "docs", "examples", "tests", ".ci"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and (path.suffix in SUFFIXES or folder == ".ci"):
                yield path
    for name in ("README.md", "CITATION.cff", "pyproject.toml", "Makefile"):
        yield ROOT / name


def test_no_text_cites_the_paper_under_another_title_or_author_list():
    for path in _texts():
        text = " ".join(path.read_text(encoding="utf-8", errors="replace").split())
        for wrong in WRONG:
            assert wrong.lower() not in text.lower(), f"{path.relative_to(ROOT)}: {wrong!r}"
        # the short form names the paper's year, 2017 (its reference [14] is of 2016)
        for year in re.findall(r"Bianchi et al\.?,? \(?(\d{4})", text):
            assert year == "2017", f"{path.relative_to(ROOT)}: Bianchi et al. {year}"


def test_citation_cff_references_the_paper_and_the_report_and_readme_name_it():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    ref = cff["references"][0]
    assert ref["title"] == TITLE and ref["year"] == 2017
    assert str(ref["date-published"]) == "2017-10-30"
    assert [a["family-names"] for a in ref["authors"]] == [
        "Bianchi",
        "Santos",
        "da Silva",
        "Celiberto",
        "López de Mántaras",
    ]
    from tlharl.report.document import PAPER

    assert TITLE in PAPER
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert TITLE in readme and "da Silva" in readme
