"""The README's Python example runs as written (the README stays true)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs_and_transfer_helps(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "the README has a Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    tl = namespace["tl"]
    assert tl.metrics["steps"].shape == (30, 100)
    from tlharl.learn import LearnerConfig, run_sessions

    plain = run_sessions(namespace["target"], LearnerConfig(algo="q", alpha=0.5, gamma=0.95),
                         sessions=30, episodes=100)
    # the example's claim: the case base shortens the first episodes on the larger grid
    assert np.mean(tl.metrics["steps"][:, :10]) < 0.5 * np.mean(plain.metrics["steps"][:, :10])
    assert "[" in capsys.readouterr().out
