"""The export in the Kilombo simulator, and the same programs in tlharl's own arena.

Kilombo (MIT, github.com/JIC-CSB/kilombo) is a Kilobot simulator nobody on this
project wrote: it compiles kilolib programs for a PC. The tests build it from
the archive in ``../shared/third_party/`` (found in a parent folder of the
checkout; ``TLHARL_KILOMBO=<install prefix>`` uses a built one instead) into a
temporary folder, build each export's ``make kilombo`` target against it and
run it headless. Where Kilombo's source, cmake, gcc or libjansson are absent
they skip and say which.

Cross-check: Q-learning, HAQL (the hand rule) and TLHAQL (the soccer case
base), 5 seeds each, 3,000 steps, in Kilombo and in tlharl's arena
(``tlharl/KilobotArena-v0``'s motion and sensing, the exported C program driven
through the host kilolib double, the experimenter's relocation by the arena's
respawn). Stated tolerance: for each method, Welch's two-sided t-test of equal
mean goals per episode does not reject at the 1 % level, and in both simulators
Q-learning scores more goals than HAQL and than TLHAQL. The table in
docs/kilobot.md is this test's output, verbatim.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from test_export_kilobot import DOCUMENTED, Robot, host_build, run_episode
from tlharl.envs import kilobot as arena
from tlharl.export import KilobotProgram, write_export
from tlharl.export import kilombo as kb
from tlharl.export.heuristic_source import provider_heuristic
from tlharl.learn import LearnerConfig

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "kilobot.md"
SEEDS = (1, 2, 3, 4, 5)
#: The paper's experiment 1 learner (the CLI's defaults).
CONFIG = LearnerConfig(
    algo="haql",
    heuristic="fixed",
    alpha=0.1,
    gamma=0.9,
    epsilon=0.15,
    xi=1.0,
    h_suggested=10.0,
    h_other=-1.0,
    q0=0.0,
)
METHODS = (
    ("Q-learning", None),
    ("HAQL (hand rule)", "kilobot-hand"),
    ("TLHAQL (soccer case base)", "casebase-soccer"),
)


def kilombo_source() -> Path | None:
    for folder in ROOT.parents:
        found = sorted((folder / "shared" / "third_party").glob("kilombo-*.tar.gz"))
        if found:
            return found[-1]
    return None


def _missing_tools() -> str | None:
    for tool in ("cmake", "make", "gcc"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed"
    probe = subprocess.run(
        ["gcc", "-E", "-x", "c", "-"],
        input="#include <jansson.h>\n",
        capture_output=True,
        text=True,
        check=False,
    )
    if probe.returncode != 0:
        return "libjansson's headers are absent (apt-get install libjansson-dev)"
    return None


@pytest.fixture(scope="session")
def kilombo(tmp_path_factory) -> Path:
    """An install prefix of Kilombo's headless library (built here unless given)."""
    given = os.environ.get("TLHARL_KILOMBO")
    if given:
        if not (Path(given) / "lib" / "libheadless.a").is_file():
            pytest.skip(f"TLHARL_KILOMBO={given} holds no lib/libheadless.a")
        return Path(given)
    source = kilombo_source()
    if source is None:
        pytest.skip(
            "Kilombo's source is absent: no shared/third_party/kilombo-*.tar.gz in a "
            "parent folder of the checkout, and TLHARL_KILOMBO is unset"
        )
    missing = _missing_tools()
    if missing:
        pytest.skip(f"Kilombo cannot be built here: {missing}")
    return kb.build_kilombo(source, tmp_path_factory.mktemp("kilombo"))


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """The exports with the CLI's defaults (provider seed 0), each written when first asked."""
    kernel = arena.make_kernel()
    base = tmp_path_factory.mktemp("exports")
    made: dict[str, tuple[KilobotProgram, Path]] = {}

    def export(name: str) -> tuple[KilobotProgram, Path]:
        if name not in made:
            provider = dict(METHODS)[name]
            heuristic = provider_heuristic(provider, kernel, {}, 0)[0] if provider else None
            program = KilobotProgram(kernel, CONFIG, heuristic)
            folder = base / f"m{len(made)}"
            write_export(program, folder, build=False)
            made[name] = (program, folder)
        return made[name]

    return export


def check_record(rec: dict, seed: int) -> None:
    """What every Kilombo run must show (see kilombo_main.c)."""
    assert rec["schema"] == "tlharl.kilombo-run/1" and rec["seed"] == seed
    assert rec["done"] and rec["steps"] == 3000
    assert sum(rec["actions"].values()) == 3000
    assert rec["relocations"] == rec["goals"]  # the experimenter moved it after every goal
    assert rec["relocate_samples_without_relocation_colour"] == 0
    for phase, colours in rec["led"].items():  # only the documented colours of each phase
        assert set(colours) <= DOCUMENTED[phase], (phase, colours)
        assert bool(colours) == bool(rec["phase_samples"][phase])
    assert rec["heard"]["ball"] > 0 and rec["heard"]["opponent"] > 0


def test_tlhaql_export_runs_in_kilombo_and_shows_the_relocation_colour(kilombo, exports, tmp_path):
    """Done when: one 3,000-step run counts at least one goal and shows the relocation
    colour during every relocation."""
    _, folder = exports("TLHAQL (soccer case base)")
    rec = kb.run(folder, kilombo, 1, tmp_path / "run")
    print({k: rec[k] for k in ("goals", "relocations", "actions", "heard", "led")})
    check_record(rec, 1)
    assert rec["goals"] >= 1 and rec["phase_samples"]["relocate"] > 0
    assert set(rec["led"]["relocate"]) == {"yellow", "dim yellow"}  # it blinks


def test_kilombo_robots_keep_no_state_in_globals(kilombo, exports, tmp_path):
    """Kilombo shares a program's globals between its robots: the robots' code (learner.c,
    tl_learner.c, beacon.c) has no writable global or static data; each robot's state is
    its own user data (mydata)."""
    _, folder = exports("TLHAQL (soccer case base)")
    kb.run(folder, kilombo, 1, tmp_path / "run")  # builds build/kilombo/*.o
    for name in ("learner.o", "tl_learner.o", "beacon.o"):
        symbols = subprocess.run(
            ["nm", str(folder / "build" / "kilombo" / name)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
        data = [ln for ln in symbols if len(ln.split()) == 3 and ln.split()[1] in set("BbDdCcGgSs")]
        assert data == [], (name, data)


def test_kilombo_runs_are_deterministic_and_seeds_differ(kilombo, exports, tmp_path):
    _, folder = exports("Q-learning")
    a, b, c = (kb.run(folder, kilombo, s, tmp_path / f"r{i}") for i, s in enumerate((2, 2, 3)))
    assert a == b and a != c
    with pytest.raises(kb.ConfigError, match="seed must be >= 1"):
        kb.run(folder, kilombo, 0, tmp_path / "r0")


def interval(goals: list[int]) -> tuple[float, float]:
    """Mean and half-width of the 95 % Student t interval."""
    g = np.asarray(goals, dtype=float)
    return float(g.mean()), float(stats.t.ppf(0.975, g.size - 1) * g.std(ddof=1) / np.sqrt(g.size))


def table(rows: dict[str, tuple[list[int], list[int]]]) -> str:
    lines = [
        "| method | Kilombo: goals / episode | tlharl arena: goals / episode | "
        "Kilombo, per seed | tlharl arena, per seed | Welch p |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, (k, t) in rows.items():
        (mk, hk), (mt, ht) = interval(k), interval(t)
        p = stats.ttest_ind(k, t, equal_var=False).pvalue
        lines.append(
            f"| {name} | {mk:.1f} ± {hk:.1f} | {mt:.1f} ± {ht:.1f} | "
            f"{', '.join(map(str, k))} | {', '.join(map(str, t))} | {p:.2f} |"
        )
    return "\n".join(lines)


def test_two_simulators_agree_on_goals_per_episode(kilombo, exports, tmp_path):
    """The table of docs/kilobot.md, recomputed; the tolerance of the module docstring."""
    rows = {}
    for name, provider in METHODS:
        program, folder = exports(name)
        k_goals, t_goals = [], []
        for seed in SEEDS:
            rec = kb.run(folder, kilombo, seed, tmp_path / f"{folder.name}-{seed}")
            check_record(rec, seed)
            k_goals.append(rec["goals"])
            if provider == "casebase-soccer":  # the docs: it stays in most steps
                assert rec["actions"]["stay"] > 1500, rec["actions"]
            build = tmp_path / f"{folder.name}-host-{seed}"
            shutil.copytree(folder, build)
            # a fresh library per run: the program's state starts from zero
            robot = Robot(host_build(build), program, seed)
            run_episode(robot, program, seed, reference=False)
            t_goals.append(int(robot.lib.probe_goals()))
        rows[name] = (k_goals, t_goals)
    text = table(rows)
    print("\n" + text)
    assert text in DOCS.read_text(encoding="utf-8"), "docs/kilobot.md's table is out of date"
    for name, (k, t) in rows.items():
        assert stats.ttest_ind(k, t, equal_var=False).pvalue >= 0.01, name
    q = rows["Q-learning"]
    for other in list(rows)[1:]:
        for side in (0, 1):
            assert np.mean(q[side]) > np.mean(rows[other][side]), (other, side)
