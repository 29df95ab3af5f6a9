"""Case bases built once per experiment folder and reused on resume.

A heuristic provider (``tlharl.experiments.providers``) that learns a source
task and builds a case base (Algorithm 3, steps 1–2) stores the case base,
the mappings and a summary of the source run in the experiment's work
folder. A later run with the same recipe (the options and seed that built
it) loads the stored case base instead of learning the source again; a
different recipe rebuilds it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tlharl.cbr.casebase import CaseBase
from tlharl.cbr.io import load_case_base, save_case_base
from tlharl.errors import FileFormatError
from tlharl.files import write_text


def _canonical(recipe: dict[str, Any]) -> str:
    return json.dumps(recipe, sort_keys=True, default=str)


def cached_case_base(
    workdir: Path, name: str, recipe: dict[str, Any], build: Callable[[], tuple[CaseBase, dict]]
) -> tuple[CaseBase, dict[str, Any]]:
    """The case base ``name`` built by ``build()`` for ``recipe``, from ``workdir`` if stored.

    ``build`` returns the case base and a JSON-able summary of how it was made
    (source episodes, stabilisation episode, ...). Both are written to
    ``workdir/<name>.json`` and ``workdir/<name>.source.json``; the recipe is
    kept in the summary and compared on the next call.
    """
    workdir = Path(workdir)
    cb_path = workdir / f"{name}.json"
    summary_path = workdir / f"{name}.source.json"
    if cb_path.exists() and summary_path.exists():
        try:
            summary = json.loads(summary_path.read_text())
            if summary.get("recipe") == json.loads(_canonical(recipe)):
                return load_case_base(cb_path), summary
        except (json.JSONDecodeError, FileFormatError, OSError):
            pass  # unreadable artefacts are rebuilt
    case_base, summary = build()
    summary = {**summary, "recipe": json.loads(_canonical(recipe))}
    save_case_base(case_base, cb_path)
    text = json.dumps(summary, indent=2, sort_keys=True, default=str)
    write_text(summary_path, text)
    return case_base, summary


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write a JSON record atomically (mappings, coverage ...)."""
    text = json.dumps(data, indent=2, sort_keys=True, default=str)
    write_text(path, text)
