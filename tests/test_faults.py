"""Faults of a run: stale inputs, cleanup after a failure, and one line for every fault.

Each case asserts the exit code, the one line on standard error and the files
before and after: a rerun whose inputs changed refuses (or, with ``--fresh``,
recomputes); a run stopped before its first unit removes what it created and
nothing else; a provider that raises, a worker that dies (processes and Ray),
exhausted memory (``RLIMIT_AS``), a name that is not UTF-8 and Ctrl-C at random
moments each end in one line; no Ray process outlives its run.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tlharl
from tlharl.cli import main
from tlharl.experiments.reaper import descendants

SRC = str(Path(tlharl.__file__).parents[1])

SPEC = """\
name = "{name}"
sessions = 2
episodes = 6
seed = 1
metric = "goals"
[env]
id = "tlharl/FrozenLake-v0"
options = {{}}
[[algorithms]]
name = "Q"
algo = "q"
[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "{provider}"
provider_options = {options}
"""

#: A user's provider: one action everywhere, read from the file its option names.
RULE = """\
import numpy as np

def rule(env, options, seed, workdir):
    text = open(options["file"], encoding="utf-8").read().strip()
    if text == "raise":
        raise ZeroDivisionError("the rule divided by zero")
    if text == "interrupt":  # Ctrl-C while the provider runs, before any unit
        raise KeyboardInterrupt
    if text.startswith("allocate "):
        np.ones(int(text.split()[1]), dtype=np.uint8)
    return np.full(env.observation_space.n, int(text), dtype=np.int64)
"""

#: A discrete env whose reset kills its own process anywhere but in the command's own
#: process, the one that imported tlharl.cli (so: in a worker of the processes or Ray
#: backend, which never import it).
DYING_ENV = """\
import os, signal, sys
import gymnasium as gym

class Dying(gym.Env):
    observation_space = gym.spaces.Discrete(3)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if "tlharl.cli" not in sys.modules:
            os.kill(os.getpid(), signal.SIGKILL)
        return 0, {}

    def step(self, action):
        return 1, 1.0, True, False, {}

gym.register("Dying-v0", entry_point=Dying)
"""

RUN = ["--backend", "serial", "--no-progress"]
PROCESSES = ["--backend", "processes", "--workers", "2", "--no-progress"]


def files(folder: Path) -> dict[str, str]:
    """Every file (relative path -> SHA-256) and folder (-> "dir") under ``folder``."""
    out = {}
    for path in sorted(folder.rglob("*")):
        rel = str(path.relative_to(folder))
        out[rel] = "dir" if path.is_dir() else hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def write_spec(
    d: Path,
    name: str = "tiny",
    provider: str = "rule:rule",
    options: str = '{ file = "action.txt" }',
) -> Path:
    (d / "rule.py").write_text(RULE, encoding="utf-8")
    if not (d / "action.txt").exists():
        (d / "action.txt").write_text("1\n", encoding="utf-8")
    path = d / f"{name}.toml"
    path.write_text(SPEC.format(name=name, provider=provider, options=options), encoding="utf-8")
    return path


def run_main(argv: list[str], capsys) -> tuple[int, list[str]]:
    code = main(argv)
    return code, capsys.readouterr().err.strip().splitlines()


def cli(argv: list[str], cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC, **kwargs.pop("env", {})}
    return subprocess.run(
        [sys.executable, "-m", "tlharl.cli", *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


#: The once-per-machine notice that precedes a run's first compile: on a cold loop cache
#: (a fresh CI machine) it comes before the fault's line, and is not part of it.
COMPILE_NOTICE = "tlharl: compiling the learner's loop for "


def one_error(proc: subprocess.CompletedProcess) -> str:
    lines = [s for s in proc.stderr.strip().splitlines() if not s.startswith(COMPILE_NOTICE)]
    assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, proc.stderr[-2000:])
    assert lines[0].startswith("tlharl: error: ")
    return lines[0]


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    from tlharl.experiments import provider_registry

    for name in ("rule", "dying"):
        sys.modules.pop(name, None)
    provider_registry._IMPORTED.pop("rule:rule", None)


# --------------------------------------------------------------------------- inputs


def _finished(here: Path, capsys, spec: Path, out: str = "out") -> dict[str, str]:
    code, err = run_main(["reproduce", str(spec), "--out", out, *RUN], capsys)
    assert code == 0, err
    return files(here / out)


def _refused(here: Path, capsys, spec: Path, before: dict[str, str]) -> str:
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert code == 2 and len(err) == 1, err
    assert files(here / "out") == before  # nothing was changed
    return err[0]


def test_an_edited_provider_option_file_refuses_the_resume_and_fresh_recomputes(here, capsys):
    spec = write_spec(here)
    before = _finished(here, capsys, spec)
    (here / "action.txt").write_text("2\n", encoding="utf-8")
    line = _refused(here, capsys, spec, before)
    assert line == (
        "tlharl: error: out/tiny holds results computed from other inputs (the file action.txt "
        "changed since they were computed); nothing was changed. Rerun with --fresh to "
        "recompute them, or use another --out folder"
    )
    code, err = run_main(["reproduce", str(spec), "--out", "out", "--fresh", *RUN], capsys)
    assert code == 0, err
    after = files(here / "out")
    assert after.keys() == before.keys()  # the same layout, no hidden folder left
    assert after["tiny/results.parquet"] != before["tiny/results.parquet"]
    assert run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)[0] == 0  # resumes


def test_an_edited_case_base_or_mapping_refuses_the_resume(here, capsys):
    case_base = {
        "format": "tlharl.casebase",
        "schema_version": 1,
        "n_actions": 4,
        "feature_names": ["row", "column"],
        "feature_units": ["", ""],
        "problems": [[0.0, 0.5], [1.0, 0.25]],
        "actions": [1, 2],
    }
    (here / "cb.json").write_text(json.dumps(case_base), encoding="utf-8")
    (here / "map.json").write_text("{}\n", encoding="utf-8")  # the identity mapping
    spec = write_spec(
        here, provider="casebase", options='{ file = "cb.json", mapping = "map.json" }'
    )
    before = _finished(here, capsys, spec)
    (here / "map.json").write_text("{ }\n", encoding="utf-8")
    assert "(the file map.json changed since they were computed)" in _refused(
        here, capsys, spec, before
    )
    (here / "map.json").write_text("{}\n", encoding="utf-8")
    assert run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)[0] == 0
    before = files(here / "out")
    case_base["actions"] = [1, 3]  # the case base rebuilt
    (here / "cb.json").write_text(json.dumps(case_base), encoding="utf-8")
    assert "(the file cb.json changed since they were computed)" in _refused(
        here, capsys, spec, before
    )


def test_an_edited_provider_module_refuses_the_resume(here, capsys):
    spec = write_spec(here)
    before = _finished(here, capsys, spec)
    with open(here / "rule.py", "a", encoding="utf-8") as fh:
        fh.write("# edited\n")
    line = _refused(here, capsys, spec, before)
    assert f"(the code of module rule ({here.resolve() / 'rule.py'}) changed since" in line


def test_a_new_tlharl_version_refuses_the_resume(here, capsys, monkeypatch):
    spec = write_spec(here)
    before = _finished(here, capsys, spec)
    monkeypatch.setattr(tlharl, "__version__", "99.0")
    line = _refused(here, capsys, spec, before)
    assert "(they were computed by tlharl 0.1.0, this is tlharl 99.0)" in line


def test_fresh_keeps_the_old_results_until_its_first_unit(here, capsys):
    spec = write_spec(here)
    before = _finished(here, capsys, spec)
    (here / "action.txt").write_text("raise\n", encoding="utf-8")  # fails before any unit
    code, err = run_main(["reproduce", str(spec), "--out", "out", "--fresh", *RUN], capsys)
    assert code == 2 and len(err) == 1, err
    assert files(here / "out") == before


def test_provider_option_paths_resolve_against_the_spec_folder_and_home(here, capsys, monkeypatch):
    sub = here / "specs"
    sub.mkdir()
    spec = write_spec(sub)
    (sub / "action.txt").write_text("3\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(sub))
    assert run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)[0] == 0  # cwd: here
    home = here / "home"
    home.mkdir()
    (home / "a.txt").write_text("2\n", encoding="utf-8")
    monkeypatch.setenv("HOME", str(home))
    spec = write_spec(sub, name="homed", options='{ file = "~/a.txt" }')
    assert run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)[0] == 0
    import numpy as np

    (table,) = (here / "out" / "homed" / "heuristics").glob("*.npy")
    assert set(np.load(table).tolist()) == {2}


# --------------------------------------------------------------------------- cleanup


def test_a_second_run_stopped_before_its_first_unit_keeps_the_first_runs_files(here, capsys):
    first = write_spec(here, name="first")
    before = _finished(here, capsys, first, out="shared")
    (here / "stop.txt").write_text("interrupt\n", encoding="utf-8")
    second = write_spec(here, name="second", options='{ file = "stop.txt" }')
    code, err = run_main(["reproduce", str(second), "--out", "shared", *RUN], capsys)
    assert code == 130
    assert err == [
        "tlharl: interrupted: the finished units are kept; run the same command again to resume"
    ]
    assert files(here / "shared") == before


def test_ctrl_c_keeps_a_new_parent_folder_holding_a_users_file(here, capsys):
    (here / "stop.txt").write_text("interrupt\n", encoding="utf-8")
    spec = write_spec(here, options='{ file = "stop.txt" }')
    notes = here / "new" / "notes.txt"
    (here / "rule.py").write_text(
        RULE.replace(
            '    if text == "interrupt":',
            f'    open({str(notes)!r}, "w").write("mine")  # the user, meanwhile\n'
            '    if text == "interrupt":',
        ),
        encoding="utf-8",
    )
    code, _ = run_main(["reproduce", str(spec), "--out", "new/deeper/out", *RUN], capsys)
    assert code == 130
    assert files(here / "new") == {"notes.txt": hashlib.sha256(b"mine").hexdigest()}


def test_a_users_summary_at_the_out_level_is_refused_before_the_run(here, capsys):
    """Every file the report writes at the top of --out is checked before any unit runs
    (not only once the run is over): a user's summary.md there refuses the run up front."""
    spec = write_spec(here)
    (here / "out").mkdir()
    (here / "out" / "summary.md").write_text("my notes", encoding="utf-8")
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert code == 2 and len(err) == 1 and "summary.md exists and was not written" in err[0]
    assert files(here / "out") == {"summary.md": hashlib.sha256(b"my notes").hexdigest()}


# --------------------------------------------------------------------------- one line


def test_a_provider_that_raises_is_one_line_naming_it(here, capsys, monkeypatch):
    (here / "action.txt").write_text("raise\n", encoding="utf-8")
    spec = write_spec(here)
    before = files(here)
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert (code, err) == (
        2,
        [
            "tlharl: error: experiment 'tiny', algorithm 'HAQL': heuristic provider 'rule:rule' "
            "failed: ZeroDivisionError: the rule divided by zero"
        ],
    )
    assert files(here) == before
    monkeypatch.setenv("TLHARL_DEBUG", "1")
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert code == 2 and err[0] == "Traceback (most recent call last):" and len(err) > 5
    assert any("ZeroDivisionError" in line for line in err[:-1])


def test_names_that_are_not_utf8_are_refused_up_front(here):
    spec = write_spec(here)
    before = files(here)
    bad = os.fsdecode(b"out\xff")
    line = one_error(cli(["reproduce", str(spec), "--out", bad, *RUN], here))
    assert line.startswith("tlharl: error: --out ") and "is not a valid UTF-8 name" in line
    assert files(here) == before
    os.mkdir(os.fsencode(here) + b"/res\xfe")
    line = one_error(cli(["report", os.fsdecode(b"res\xfe")], here))
    assert "results folder" in line and "is not a valid UTF-8 name" in line


def _limit_memory(limit: int):
    def preexec() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return preexec


def test_memory_exhausted_is_one_line_wherever_it_happens(here):
    """Under RLIMIT_AS: a provider's allocation fails (MemoryError), and at lower limits
    whatever fails first (a NumPy array, pyarrow's threads, loading a library) is still
    reported as memory exhausted, leaving nothing behind before the first unit is written
    and the finished units (to resume) after it."""
    (here / "action.txt").write_text(f"allocate {4 << 30}\n", encoding="utf-8")
    spec = write_spec(here)
    before = files(here)
    proc = cli(
        ["reproduce", str(spec), "--out", "out", *RUN], here, preexec_fn=_limit_memory(3 << 30)
    )
    assert one_error(proc).startswith(
        "tlharl: error: experiment 'tiny', algorithm 'HAQL', heuristic provider 'rule:rule': "
        "out of memory (MemoryError: Unable to allocate 4.00 GiB"
    )
    assert files(here) == before
    (here / "action.txt").write_text("1\n", encoding="utf-8")
    for limit in (780 << 20, 800 << 20):  # above what loading NumPy's BLAS needs
        shutil.rmtree(here / "out", ignore_errors=True)  # each limit from a fresh start
        before = files(here)
        proc = cli(
            ["reproduce", str(spec), "--out", "out", *RUN], here, preexec_fn=_limit_memory(limit)
        )
        if proc.returncode == 0:  # enough at this limit
            continue
        line = one_error(proc)
        assert "out of memory" in line
        after = files(here)
        if after != before:  # it ran out after a unit was written: those are kept, to resume
            assert any(k.startswith("out/tiny/units/") for k in after), (line, sorted(after))
            assert "rerun to resume" in line, line


def test_a_dead_process_worker_is_one_line(here):
    (here / "dying.py").write_text(DYING_ENV, encoding="utf-8")
    spec = here / "dying.toml"
    spec.write_text(
        SPEC.format(name="dying", provider="x", options="{}")
        .split("[[algo")[0]
        .replace("tlharl/FrozenLake-v0", "dying:Dying-v0")
        .replace('metric = "goals"', 'metric = "return"')
        + '[[algorithms]]\nname = "Q"\nalgo = "q"\n',
        encoding="utf-8",
    )
    before = files(here)
    line = one_error(
        cli(
            [
                "reproduce",
                str(spec),
                "--out",
                "out",
                "--backend",
                "processes",
                "--workers",
                "2",
                "--no-progress",
            ],
            here,
        )
    )
    assert line.startswith(
        "tlharl: error: experiment 'dying': a worker died; the finished "
        "units are kept; rerun to resume"
    )
    assert files(here) == before


def test_ctrl_c_at_random_moments_is_one_line_and_130(here, capsys):
    """SIGINT to the whole process group (as a terminal's Ctrl-C) with the processes
    backend at a random moment in each half of [0.4, 0.9] × an uninterrupted run's time
    (the pool and its units, the report; not before: the interpreter's own start-up
    precedes any code of tlharl's): exit code 130 and one line each time; what is left
    is either nothing or whole units a rerun resumes to the uninterrupted results. (The
    tests below pin the moments of the disk one by one, and those after the last write.)"""
    spec = write_spec(here)
    argv = [
        "reproduce",
        str(spec),
        "--out",
        "out",
        "--backend",
        "processes",
        "--workers",
        "2",
        "--no-progress",
    ]
    env = {**os.environ, "PYTHONPATH": SRC}
    t0 = time.perf_counter()
    reference = cli([*argv[:3], "ref", *argv[4:]], here)
    span = time.perf_counter() - t0
    assert reference.returncode == 0, reference.stderr
    expected = files(here / "ref")["tiny/results.parquet"]
    rng = random.Random(19)
    said = (
        "tlharl: interrupted",
        "tlharl: interrupted: the finished units are kept; run the same command again to resume",
    )
    for half in range(2):
        proc = subprocess.Popen(
            [sys.executable, "-m", "tlharl.cli", *argv],
            cwd=here,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        time.sleep(span * rng.uniform(0.4 + half / 4, 0.4 + (half + 1) / 4))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0:  # it had finished before the signal
            continue
        assert proc.returncode == 130 and err.strip().splitlines() in ([s] for s in said), err
        left = files(here / "out") if (here / "out").exists() else {}
        units = [k for k in left if k.startswith("tiny/units/") and k.endswith(".parquet")]
        assert not [k for k in left if ".tmp-" in k]
        if not units:  # stopped before its first unit: nothing of it is left
            assert not left or "tiny/results.parquet" in left, left
    code, err = run_main([*argv[:4], *RUN], capsys)  # resumed here (every backend's units agree)
    assert code == 0, err
    assert files(here / "out")["tiny/results.parquet"] == expected


class _CtrlCAfter:
    """A real SIGINT to this process right after its ``at``-th change below ``root`` of one
    of ``kinds`` — ``mkdir``, ``create`` (a file opened with O_CREAT), ``temporary`` (the
    same, of an atomic write's temporary), ``rename``, ``replace`` — as a Ctrl-C at that
    instant would be; counts those changes, and records the place in tlharl's code of each
    (the chain of its calls there)."""

    def __init__(self, monkeypatch, root: Path, at: int | None, kinds: tuple[str, ...]) -> None:
        self.root, self.at, self.kinds, self.count, self.where = str(root), at, kinds, 0, ""
        self.sites: list[tuple[tuple[str, int], ...]] = []
        for call in ("mkdir", "open", "rename", "replace"):
            monkeypatch.setattr(os, call, self._wrap(call, getattr(os, call)))

    def _wrap(self, name: str, call):
        def changed(*args, **kwargs):
            result = call(*args, **kwargs)
            if name == "open" and not args[1] & os.O_CREAT:
                return result
            path = os.path.abspath(
                os.fsdecode(args[1] if name in ("rename", "replace") else args[0])
            )
            kind = name
            if name == "open":
                kind = "temporary" if os.path.basename(path).startswith(".tmp-") else "create"
            if kind in self.kinds and path.startswith(self.root):
                self.count += 1
                self.sites.append(_tlharl_calls())
                if self.count == self.at:
                    self.where = f"{kind} {os.path.relpath(path, self.root)}"
                    signal.raise_signal(signal.SIGINT)
            return result

        return changed


def _tlharl_calls() -> tuple[tuple[str, int], ...]:
    """The frames of tlharl's own code on the stack: (file, line), innermost first."""
    frame, calls = sys._getframe(2), []
    while frame is not None:
        if frame.f_code.co_filename.startswith(SRC):
            calls.append((frame.f_code.co_filename, frame.f_lineno))
        frame = frame.f_back
    return tuple(calls)


def _interrupted_at(
    monkeypatch, capsys, argv: list[str], root: Path, at: int | None, kinds: tuple[str, ...]
) -> tuple[int, list[str], _CtrlCAfter]:
    with monkeypatch.context() as patch:
        moment = _CtrlCAfter(patch, root, at, kinds)
        code = main(argv)
    return code, capsys.readouterr().err.strip().splitlines(), moment


#: What a Ctrl-C during ``tlharl reproduce`` prints.
INTERRUPTED = (
    "tlharl: interrupted: the finished units are kept; run the same command again to resume"
)


def test_ctrl_c_right_after_any_change_to_the_disk_leaves_a_folder_the_rerun_completes(
    here, capsys, monkeypatch
):
    """Ctrl-C right after a folder is made, a file created, renamed or replaced by a run —
    at each place in tlharl's code that does so, in turn (its first time: the first unit,
    the first figure; the temporaries' creation aside: next test): exit code 130 and one
    line; no temporary left; no unit written, nothing left (the run made --out); and the
    same command then finishes with the uninterrupted run's results (never a refusal of
    files tlharl wrote itself)."""
    spec = write_spec(here)
    argv = ["reproduce", str(spec), "--out", "out", *RUN]
    kinds = ("mkdir", "create", "rename", "replace")
    code, _, counted = _interrupted_at(monkeypatch, capsys, argv, here / "out", None, kinds)
    assert code == 0
    expected = files(here / "out")["tiny/results.parquet"]
    moments = [
        at for at, site in enumerate(counted.sites, 1) if site not in counted.sites[: at - 1]
    ]
    assert len(moments) > 20  # the folders and files of the run and of its report
    for at in moments:
        shutil.rmtree(here / "out", ignore_errors=True)
        code, err, moment = _interrupted_at(monkeypatch, capsys, argv, here / "out", at, kinds)
        assert (code, err) == (130, [INTERRUPTED]), (moment.where, code, err)
        if not (here / "out").exists():
            continue  # as before the run: the rerun would be the first run again
        left = files(here / "out")
        assert not [k for k in left if ".tmp-" in k], (moment.where, left)
        units = [k for k in left if k.startswith("tiny/units/") and k.endswith(".parquet")]
        assert units, (moment.where, sorted(left))  # else nothing of the run may be left
        code, err = run_main(argv, capsys)
        assert code == 0, (moment.where, err)
        assert files(here / "out")["tiny/results.parquet"] == expected, moment.where


def test_ctrl_c_right_after_a_temporary_is_created_removes_it(here, capsys, monkeypatch):
    """Ctrl-C just after the temporary file of an atomic write is created (before the
    write knew its name, with mkstemp) removes it; the target is untouched."""
    from tlharl.files import write_text

    target = here / "a.txt"
    target.write_text("before", encoding="utf-8")
    with monkeypatch.context() as patch:
        _CtrlCAfter(patch, here, 1, ("temporary",))
        with pytest.raises(KeyboardInterrupt):
            write_text(target, "after")
    assert files(here).get("a.txt") == hashlib.sha256(b"before").hexdigest()
    assert not [p for p in here.iterdir() if p.name.startswith(".tmp-")]


def test_ctrl_c_during_the_fresh_swap_is_held_until_both_renames(here, capsys, monkeypatch):
    """--fresh's swap (two renames) with Ctrl-C right after the first: the second still
    runs, then the run stops (130, one line) with the new folder in place and no hidden
    folder left; the rerun resumes it to the uninterrupted fresh results."""
    spec = write_spec(here)
    argv = ["reproduce", str(spec), "--out", "out", *RUN]
    (here / "action.txt").write_text("2\n", encoding="utf-8")
    assert run_main([*argv[:3], "ref", *argv[4:]], capsys)[0] == 0
    expected = files(here / "ref")["tiny/results.parquet"]
    (here / "action.txt").write_text("1\n", encoding="utf-8")
    assert run_main(argv, capsys)[0] == 0
    (here / "action.txt").write_text("2\n", encoding="utf-8")
    code, err, moment = _interrupted_at(
        monkeypatch, capsys, [*argv, "--fresh"], here / "out", 1, ("rename",)
    )
    assert moment.where.startswith("rename .tiny.old-")
    assert (code, err) == (130, [INTERRUPTED])
    assert sorted(p.name for p in (here / "out").iterdir() if p.name.startswith(".tiny")) == []
    assert run_main(argv, capsys)[0] == 0  # the new inputs' folder: resumed, not refused
    assert files(here / "out")["tiny/results.parquet"] == expected


# --------------------------------------------------------------------------- Ray


def _ray_processes(proc: subprocess.Popen, until: float) -> dict[int, int]:
    """The processes below ``proc`` once a Ray worker runs (or at ``until``)."""
    seen: dict[int, int] = {}
    while time.monotonic() < until and proc.poll() is None:
        seen.update(descendants({proc.pid, *seen}, 0))
        if any(_cmdline(p).find("default_worker") >= 0 for p in seen):
            time.sleep(1.0)
            seen.update(descendants({proc.pid, *seen}, 0))
            break
        time.sleep(0.2)
    return seen


def _cmdline(pid: int) -> str:
    try:
        return (
            Path(f"/proc/{pid}/cmdline")
            .read_bytes()
            .replace(b"\0", b" ")
            .decode("utf-8", "replace")
        )
    except OSError:
        return ""


def _alive(processes: dict[int, int]) -> list[str]:
    """The command lines of those of ``processes`` still alive (the same processes)."""
    return [_cmdline(p) for p, start in processes.items() if _start(p) == start]


def _start(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_bytes().rsplit(b")", 1)[-1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _gone(processes: dict[int, int], seconds: float = 20.0) -> list[str]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        left = _alive(processes)
        if not left:
            return []
        time.sleep(0.5)
    return _alive(processes)


@pytest.mark.ray
def test_a_dead_ray_worker_is_one_line_and_leaves_no_ray_process(here):
    pytest.importorskip("ray")
    (here / "dying.py").write_text(DYING_ENV, encoding="utf-8")
    spec = here / "dying.toml"
    spec.write_text(
        SPEC.format(name="dying", provider="x", options="{}")
        .split("[[algo")[0]
        .replace("tlharl/FrozenLake-v0", "dying:Dying-v0")
        .replace('metric = "goals"', 'metric = "return"')
        + '[[algorithms]]\nname = "Q"\nalgo = "q"\n',
        encoding="utf-8",
    )
    before = files(here)
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{here}"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tlharl.cli",
            "reproduce",
            str(spec),
            "--out",
            "out",
            "--backend",
            "ray",
            "--workers",
            "1",
            "--no-progress",
        ],
        cwd=here,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    seen = _ray_processes(proc, time.monotonic() + 120)
    out, err = proc.communicate(timeout=180)
    lines = err.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, err[-3000:]
    assert out == ""  # nor Ray's own notice of the dead worker ("(raylet) A worker died")
    assert lines[0].startswith(
        "tlharl: error: experiment 'dying': a worker died; the "
        "finished units are kept; rerun to resume"
    )
    assert files(here) == before
    assert _gone(seen) == []


@pytest.mark.ray
def test_no_ray_process_outlives_a_killed_run(here):
    pytest.importorskip("ray")
    spec = write_spec(here)
    spec.write_text(spec.read_text().replace("episodes = 6", "episodes = 200000"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tlharl.cli",
            "reproduce",
            str(spec),
            "--out",
            "out",
            "--backend",
            "ray",
            "--workers",
            "1",
            "--no-progress",
        ],
        cwd=here,
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    seen = _ray_processes(proc, time.monotonic() + 120)
    assert any("raylet" in _cmdline(p) for p in seen), [_cmdline(p) for p in seen]
    proc.kill()
    proc.wait()
    assert _gone(seen) == []


#: A ``sitecustomize`` that pauses the command's own process at two late moments, each
#: until the test removes the file it created there: the last exit hook (``atexit`` runs
#: hooks last-registered first) and the interpreter's module teardown (a module global's
#: ``__del__``), which comes after the interpreter gave SIGINT its default action back.
#: A thread started at once (as pyarrow's are) accepts SIGINT for the process meanwhile.
PAUSES = """\
import atexit, os, sys, threading, time

def _pause(name, os=os, time=time):  # bound: module teardown may have cleared them
    path = os.path.join(os.environ["TLHARL_TEST_PAUSES"], name)
    os.close(os.open(path, os.O_CREAT | os.O_WRONLY))  # no builtins at teardown
    deadline = time.monotonic() + 60
    while os.path.exists(path) and time.monotonic() < deadline:
        time.sleep(0.01)

class _AtTeardown:
    def __del__(self, _pause=_pause):
        _pause("teardown")

if sys.argv[:2] == ["-m", "reproduce"]:  # the command, not its workers or forkserver
    _at_teardown = _AtTeardown()
    atexit.register(_pause, "last-exit-hook")
    threading.Thread(target=time.sleep, args=(3600,), daemon=True).start()
"""


#: A ``sitecustomize`` that pauses the forkserver of the processes backend as it starts
#: (before it imports tlharl and ignores SIGINT), until the test removes the file it made.
FORKSERVER_PAUSE = """\
import os, time

with open("/proc/self/cmdline", "rb") as fh:
    if b"multiprocessing.forkserver import main" in fh.read():
        path = os.path.join(os.environ["TLHARL_TEST_PAUSES"], "forkserver")
        open(path, "w").close()
        deadline = time.monotonic() + 60
        while os.path.exists(path) and time.monotonic() < deadline:
            time.sleep(0.01)
"""


def _paused_run(here: Path, site_text: str, argv: list[str]) -> tuple[subprocess.Popen, list[str]]:
    """``tlharl argv`` with ``site_text`` as its (and its children's) sitecustomize; at
    each pause it signals, SIGINT goes to the whole process group, and the pause ends."""
    site = here / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(site_text, encoding="utf-8")
    marks = here / "marks"
    marks.mkdir(exist_ok=True)
    env = {
        **os.environ,
        "PYTHONPATH": f"{SRC}{os.pathsep}{site}",
        "TLHARL_TEST_PAUSES": str(marks),
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "tlharl.cli", *argv],
        cwd=here,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    paused = []
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline:
        for mark in list(marks.iterdir()):
            paused.append(mark.name)
            os.killpg(proc.pid, signal.SIGINT)
            time.sleep(0.2)  # delivered, and handled by whatever handles it
            mark.unlink()
        time.sleep(0.01)
    return proc, paused


def test_ctrl_c_while_the_forkserver_starts_is_one_line_and_130(here):
    """SIGINT to the process group while the processes backend's forkserver starts (the
    resource tracker's start-up used to unblock SIGINT first, so the forkserver died of
    it with a traceback while importing tlharl): 130 and the one line, nothing else."""
    spec = write_spec(here)
    proc, paused = _paused_run(
        here,
        FORKSERVER_PAUSE,
        ["reproduce", str(spec), "--out", "out", *PROCESSES],
    )
    _, err = proc.communicate(timeout=60)
    assert paused == ["forkserver"]
    assert (proc.returncode, err.strip().splitlines()) == (130, [INTERRUPTED]), err[-3000:]
    assert not (here / "out").exists()


def test_ctrl_c_after_the_last_write_is_never_death_by_the_signal(here):
    """SIGINT to the process group once the command has written everything — in its last
    exit hook, and (where an interpreter shutdown would be) at module teardown — ends
    with the command's own exit code and nothing on stderr, never death by the signal."""
    spec = write_spec(here)
    proc, paused = _paused_run(here, PAUSES, ["reproduce", str(spec), "--out", "out", *RUN])
    out, err = proc.communicate(timeout=60)
    assert "last-exit-hook" in paused
    assert (proc.returncode, err) == (0, ""), (proc.returncode, paused, err[-2000:])
    assert out.splitlines()[-1].startswith("total: ")
    assert "tiny/results.parquet" in files(here / "out")


def test_deferred_interrupts_hold_a_sigint_until_the_outermost_block_ends():
    from tlharl.interrupts import deferred_interrupts

    before = signal.getsignal(signal.SIGINT)
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupts():
            with deferred_interrupts():
                signal.raise_signal(signal.SIGINT)
                steps.append("inner")
            steps.append("outer")
        steps.append("after")  # never: the held SIGINT is delivered as the block ends
    assert steps == ["inner", "outer"]
    assert signal.getsignal(signal.SIGINT) == before
    with deferred_interrupts():  # nothing held: nothing delivered
        steps.append("quiet")
    assert steps[-1] == "quiet"


def test_ctrl_c_while_the_ledger_adopts_or_undoes_still_covers_everything(tmp_path, monkeypatch):
    """A provider's workdir adopted with Ctrl-C after each folder walked, then undone with
    Ctrl-C after each file removed: everything the run made is gone all the same."""
    from tlharl.experiments.results.ledger import Ledger

    ledger = Ledger()
    work = ledger.mkdir(tmp_path / "run" / "work")
    (work / "a").mkdir()
    (work / "a" / "x.txt").write_text("x", encoding="utf-8")
    (work / "y.txt").write_text("y", encoding="utf-8")
    walk, unlink = os.walk, Path.unlink

    def interrupted_walk(*args, **kwargs):
        for step in walk(*args, **kwargs):
            signal.raise_signal(signal.SIGINT)
            yield step

    def interrupted_unlink(self, *args, **kwargs):
        unlink(self, *args, **kwargs)
        signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(os, "walk", interrupted_walk)
    with pytest.raises(KeyboardInterrupt):
        ledger.adopt(work)
    monkeypatch.setattr(Path, "unlink", interrupted_unlink)
    with pytest.raises(KeyboardInterrupt):
        ledger.undo()
    assert list(tmp_path.iterdir()) == []


def _interrupt_in_record_env(monkeypatch, inside) -> None:
    """Make the run call ``inside`` as it records the env's facts (its first step)."""
    from tlharl.experiments.results.write import ResultStore

    record_env = ResultStore.record_env

    def patched(self, *args, **kwargs):
        inside()
        return record_env(self, *args, **kwargs)

    monkeypatch.setattr(ResultStore, "record_env", patched)


def test_a_ctrl_c_lost_in_a_c_callback_is_raised_again_and_said_once(here, capsys, monkeypatch):
    """Ctrl-C while a C library calls back into Python (the JIT compiler, as Numba
    compiles): the KeyboardInterrupt cannot propagate there, and Python would print
    "Exception ignored on calling ctypes callback function" and go on. It is raised again
    just after, where it stops the run: 130 and the one line."""
    import ctypes

    def inside():
        callback = ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signal.SIGINT))
        callback()  # the interrupt is lost in here
        for _ in range(3000):  # and raised again meanwhile (never: the run would go on)
            time.sleep(0.01)

    _interrupt_in_record_env(monkeypatch, inside)
    spec = write_spec(here)
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert (code, err) == (130, [INTERRUPTED])
    assert not (here / "out").exists()  # stopped before its first unit: nothing left


def test_an_error_a_ctrl_c_caused_is_said_as_the_interrupt(here, capsys, monkeypatch):
    """An import that a Ctrl-C cuts short fails as "ImportError: initialization failed":
    with the SIGINT seen, the command says it was interrupted (130), in one line."""

    def inside():
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    _interrupt_in_record_env(monkeypatch, inside)
    spec = write_spec(here)
    code, err = run_main(["reproduce", str(spec), "--out", "out", *RUN], capsys)
    assert (code, err) == (130, [INTERRUPTED])


def test_the_watchdog_finds_a_worker_orphaned_between_two_looks_by_its_raylet():
    """A worker the raylet started after the watchdog's last look, reparented to init when
    the raylet died (its command line renamed ray::IDLE): found by the raylet its
    environment names, never another raylet's worker, one started before the watchdog, or
    a process without Ray's variable."""
    from tlharl.experiments.reaper import raylet_of, strays

    assert raylet_of(b"PATH=/bin\0RAY_RAYLET_PID=9426\0HOME=/root") == 9426
    assert raylet_of(b"XRAY_RAYLET_PID=9426\0") is None and raylet_of(b"") is None
    env = {
        10: b"RAY_JOB_ID=ffffffff\0RAY_RAYLET_PID=7\0",  # orphaned after the watchdog: ours
        11: b"RAY_RAYLET_PID=8\0",  # another run's raylet
        12: b"RAY_RAYLET_PID=7\0",  # started before the watchdog (start 50 < since 100)
        14: b"EDITOR=vim\0",
    }
    table = {7: (1, 110), 10: (1, 120), 11: (1, 130), 12: (1, 50), 14: (1, 150)}
    assert strays(table, 100, {7}, environ=lambda pid: env.get(pid, b"")) == {10: 120}
    assert strays(table, 100, set(), environ=lambda pid: env.get(pid, b"")) == {}
