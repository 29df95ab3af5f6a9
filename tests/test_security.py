"""The security model of docs/security.md, tried as an attacker would.

Every case plants files (a module that writes a marker file when imported, links
pointing out of the folder, FIFOs, inflated archives, hostile strings) and runs
the real command line in a subprocess, asserting the exit code, the one-line
message, that no planted code ran (no marker) and that nothing outside the
folder changed. One test per statement of docs/security.md (named after it).
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

TLHARL = str(Path(sys.executable).with_name("tlharl"))
SRC = str(Path(__file__).resolve().parents[1] / "src")

SPEC = """
name = "grid-sec"
title = "TITLE"
sessions = 2
episodes = 6
seed = 1
metric = "steps"
better = "lower"

[env]
id = "tlharl/GridWorld-v0"
options = { width = 3, height = 3 }

[[algorithms]]
name = "Q"
algo = "q"

[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
provider_options = { episodes = 20 }
"""

#: A module that, when imported, leaves a marker file beside itself.
PLANTED = """
from pathlib import Path
Path(__file__).with_name("MARKER-" + __name__).write_text("ran")
"""


def _env(tmp: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update({"PYTHONPATH": SRC, "TLHARL_CACHE_DIR": str(tmp / "cache"), **extra})
    return env


def _tlharl(
    *args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 600
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [TLHARL, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env or _env(cwd),
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def _learn_with_suggestions(
    folder: Path, suggestions: str | Path, save: str = "q.npz", **env: str
) -> subprocess.CompletedProcess:
    """``tlharl learn`` of HAQL on the lake for three episodes, fed ``suggestions``, run in
    ``folder`` (``env``: extra environment variables)."""
    return _tlharl(
        *("learn", "tlharl/FrozenLake-v0", "--algo", "haql", "--suggestions", str(suggestions)),
        *("--episodes", "3", "--save", save, "--no-progress"),
        cwd=folder,
        env=_env(folder, **env),
    )


def _one_line(proc: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def _markers(*folders: Path) -> list[Path]:
    return [p for f in folders for p in f.rglob("MARKER-*")]


def _snapshot(folder: Path) -> dict[str, bytes | str]:
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        if p.is_symlink():
            out[str(p)] = "link:" + os.readlink(p)
        elif p.is_file():
            out[str(p)] = p.read_bytes()
    return out


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished results folder (2 algorithms x 2 sessions x 6 episodes), made once."""
    root = tmp_path_factory.mktemp("finished")
    (root / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=root,
        env=_env(root),
    )
    assert proc.returncode == 0, proc.stderr
    return root / "out"


@pytest.fixture
def received(finished, tmp_path) -> Path:
    """A copy of the finished folder, as a colleague would send it (no report yet)."""
    folder = tmp_path / "received"
    shutil.copytree(finished, folder)
    for name in ("report.md", "report.html", "summary.json", "summary.md", ".tlharl-written.json"):
        (folder / name).unlink(missing_ok=True)
    shutil.rmtree(folder / "figures", ignore_errors=True)
    return folder


def _plant_env_reference(folder: Path, provider: bool = True) -> None:
    """The received spec names its env (and provider) through a planted module beside it."""
    path = folder / "grid-sec" / "spec.json"
    spec = json.loads(path.read_text())
    spec["env"]["id"] = "rt_planted:tlharl/GridWorld-v0"
    if provider:
        spec["algorithms"][1]["provider"] = "rt_planted:provider"
    path.write_text(json.dumps(spec))
    for where in (folder, folder / "grid-sec"):
        (where / "rt_planted.py").write_text(PLANTED)


# --------------------------------------------------------------------------- reading


@pytest.mark.parametrize("command", ["report", "plot"])
def test_reading_a_results_folder_never_imports_what_it_names(received, tmp_path, command):
    _plant_env_reference(received)
    outside = _snapshot(tmp_path / "finished") if (tmp_path / "finished").exists() else {}
    proc = _tlharl(command, str(received), cwd=received, env=_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert _markers(received) == []
    assert (received / ("report.md" if command == "report" else "figures")).exists()
    assert outside == (_snapshot(tmp_path / "finished") if outside else {})


def test_the_report_shows_action_names_stored_at_run_time(received, tmp_path):
    meta_path = received / "grid-sec" / "meta.json"
    meta = json.loads(meta_path.read_text())
    assert meta["env"] == {"action_names": ["up", "right", "down", "left"], "max_steps": 36}
    _plant_env_reference(received, provider=False)
    proc = _tlharl("report", str(received), cwd=received, env=_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    row = next(
        ln
        for ln in (received / "report.md").read_text().splitlines()
        if ln.startswith("| HAQL | 0 | model-value-iteration")
    )
    assert row.endswith("| up 75.0 %, right 25.0 % |")
    assert _markers(received) == []
    # the names come from meta.json alone: other stored names are shown as stored
    meta["env"]["action_names"] = ["N", "E", "S", "W"]
    meta_path.write_text(json.dumps(meta))
    (received / "report.md").unlink()
    assert _tlharl("report", str(received), cwd=received, env=_env(tmp_path)).returncode == 0
    assert "| N 75.0 %, E 25.0 % |" in (received / "report.md").read_text()


# --------------------------------------------------------------------------- imports


#: Modules tlharl imports lazily, and modules every worker process imports as it starts
#: (multiprocessing's forkserver and resource tracker are ``python -c`` processes, which
#: put their working folder first on ``sys.path``): planted beside a spec, none may run.
SHADOWING = ("json5", "cffi", "ray", "pyarrow", "numpy", "pickle", "socket", "multiprocessing")


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_a_module_beside_a_spec_without_references_never_runs(tmp_path, backend):
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    for name in SHADOWING:
        (tmp_path / f"{name}.py").write_text(PLANTED)
    proc = _tlharl(  # run from the spec's folder, as `cd folder; tlharl reproduce spec` does
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        backend,
        "--workers",
        "2",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    assert _markers(tmp_path) == []


@pytest.mark.ray
def test_ray_workers_never_import_from_the_drivers_working_folder(tmp_path):
    """Ray puts the driver's working folder first on every worker's sys.path: tlharl
    connects from a fresh empty folder instead (a numpy.py beside the spec ran there)."""
    pytest.importorskip("ray")
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    for name in ("numpy", "pyarrow", "pickle"):
        (tmp_path / f"{name}.py").write_text(PLANTED)
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "ray",
        "--workers",
        "2",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    assert _markers(tmp_path) == []
    assert (tmp_path / "out" / "grid-sec" / "results.parquet").exists()


@pytest.mark.parametrize("before", [None, "0"])
def test_workers_start_without_the_working_folder_and_get_the_environment_back(monkeypatch, before):
    """The pool's processes start with PYTHONSAFEPATH=1 (no working folder first on their
    sys.path); each worker then has the user's value again, and so does this process."""
    from tlharl.experiments.backends import PoolMap

    if before is None:
        monkeypatch.delenv("PYTHONSAFEPATH", raising=False)
    else:
        monkeypatch.setenv("PYTHONSAFEPATH", before)
    pool = PoolMap(os.getenv, ["PYTHONSAFEPATH"], 1)
    try:
        assert list(pool) == [(0, before)]
    finally:
        pool.close()
    assert os.environ.get("PYTHONSAFEPATH") == before


#: Modules the command imports before and while it reads a results folder.
STARTUP = ("__future__", "signal", "tomllib", "argparse", "matplotlib", "pandas", "scipy")


@pytest.mark.parametrize(
    "command", [[TLHARL], [sys.executable, "-P", "-m", "tlharl.cli"]], ids=["tlharl", "python-P"]
)
def test_the_command_never_imports_from_its_working_folder(received, tmp_path, command):
    """`cd received; tlharl report .`: nothing in the working folder shadows a module. (Plain
    `python -m tlharl.cli` puts the working folder first on sys.path before tlharl runs a
    line — Python's rule — hence `-P` there: docs/security.md.)"""
    for name in STARTUP:
        (received / f"{name}.py").write_text(PLANTED)
    proc = subprocess.run(
        [*command, "report", "."],
        cwd=received,
        capture_output=True,
        text=True,
        env=_env(tmp_path),
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stderr
    assert _markers(received) == []


def test_a_module_the_spec_names_is_imported_from_its_folder(tmp_path):
    folder = tmp_path / "spec"
    folder.mkdir()
    (folder / "grid.toml").write_text(
        SPEC.replace('"model-value-iteration"', '"my_prov:provider"'), encoding="utf-8"
    )
    (folder / "my_prov.py").write_text(
        PLANTED
        + """
import numpy as np
def provider(env, options, seed, workdir):
    return np.full(env.observation_space.n, -1, dtype=np.int64)
"""
    )
    proc = _tlharl(
        "reproduce",
        "spec/grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in _markers(folder)] == ["MARKER-my_prov"]  # named: it runs


def _q_file(path: Path, env: str, options: dict) -> None:
    """A Q file (as ``tlharl learn --save`` writes) whose metadata names ``env``/``options``."""
    meta = {"env": env, "env_options": options, "config": {"q0": 0.0}}
    np.savez_compressed(path, q=np.zeros((16, 4)), meta=np.array(json.dumps(meta)))


@pytest.mark.parametrize(
    ("env", "options", "named"),
    [
        ("rt_planted:FrozenLake-v1", {}, ["--env", "rt_planted:FrozenLake-v1"]),
        (
            "FrozenLake-v1",
            {"features": "rt_planted:features"},
            ["-o", "features=rt_planted:features"],
        ),
    ],
)
def test_a_q_file_naming_a_module_never_imports_it(tmp_path, env, options, named):
    _q_file(tmp_path / "q.npz", env, options)
    (tmp_path / "rt_planted.py").write_text(PLANTED)
    build = ["casebase", "build", "q.npz", "--strategy", "all", "--out", "cb.json"]
    proc = _tlharl(*build, cwd=tmp_path)
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "rt_planted" in line and "never imported" in line
    assert _markers(tmp_path) == [] and not (tmp_path / "cb.json").exists()
    # named on the command line by the user, the module is imported (and then fails here)
    assert _tlharl(*build, *named, cwd=tmp_path).returncode == 2
    assert [p.name for p in _markers(tmp_path)] == ["MARKER-rt_planted"]


# --------------------------------------------------------------------------- cache


def test_a_cache_folder_writable_by_others_is_refused(tmp_path):
    cache = tmp_path / "shared"
    (cache / "loops").mkdir(parents=True)
    os.chmod(cache / "loops", 0o777)
    proc = _tlharl(
        "learn",
        "tlharl/FrozenLake-v0",
        "--episodes",
        "3",
        "--save",
        "q.npz",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path, TLHARL_CACHE_DIR=str(cache)),
    )
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "writable by others" in line and str(cache / "loops") in line
    assert list((cache / "loops").iterdir()) == []


def test_an_unwritable_cache_falls_back_to_a_fresh_private_folder_said_once(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    shared = Path(os.environ.get("TMPDIR", "/tmp")) / f"tlharl-cache-{os.getuid()}"
    before = _snapshot(shared) if shared.exists() else None
    proc = _tlharl(
        "learn",
        "tlharl/FrozenLake-v0",
        "--episodes",
        "3",
        "--save",
        "q.npz",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path, TLHARL_CACHE_DIR=str(blocker / "x")),
    )
    assert proc.returncode == 0, proc.stderr
    warnings = [ln for ln in proc.stderr.splitlines() if "private temporary folder" in ln]
    assert len(warnings) == 1
    private = Path(warnings[0].split("private temporary folder ")[1].split(" (")[0])
    assert private.name == "loops" and any(private.glob("tlharl_loop_*.py"))
    info = os.lstat(private.parent)
    assert stat.S_IMODE(info.st_mode) == 0o700 and info.st_uid == os.getuid()
    assert (_snapshot(shared) if shared.exists() else None) == before  # the old shared path
    shutil.rmtree(private.parent)


# --------------------------------------------------------------------------- writes


def test_a_planted_lock_link_is_refused_and_its_target_never_created(finished, tmp_path):
    folder = tmp_path / "out"
    shutil.copytree(finished, folder)
    target = tmp_path / "outside" / "created-by-lock"
    target.parent.mkdir()
    (folder / "grid-sec" / ".lock").unlink(missing_ok=True)
    (folder / "grid-sec" / ".lock").symlink_to(target)
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 2
    assert ".lock" in _one_line(proc)
    assert not target.exists()


def test_a_planted_experiment_folder_link_is_refused(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "grid-sec").symlink_to(target)
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 2
    assert "grid-sec: a symbolic link" in _one_line(proc)
    assert list(target.iterdir()) == []


def test_a_planted_unit_link_is_refused(finished, tmp_path):
    folder = tmp_path / "out"
    shutil.copytree(finished, folder)
    unit = next((folder / "grid-sec" / "units").glob("*.parquet"))
    victim = tmp_path / "outside.parquet"
    victim.write_bytes(unit.read_bytes())
    unit.unlink()
    unit.symlink_to(victim)
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    before = victim.read_bytes()
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 2
    assert unit.name in _one_line(proc) and "link" in proc.stderr
    assert victim.read_bytes() == before


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_a_planted_provider_workdir_link_is_refused_and_its_target_unchanged(
    finished, tmp_path, backend
):
    """A resumed folder whose heuristic must be recomputed: its provider's workdir
    (heuristics/<key>/) planted as a link must not send the provider's files outside."""
    folder = tmp_path / "out"
    shutil.copytree(finished, folder)
    heuristics = folder / "grid-sec" / "heuristics"
    workdir = next(p for p in heuristics.iterdir() if p.is_dir())
    for stored in heuristics.glob(workdir.name + ".*"):  # the table and its provenance
        stored.unlink()
    shutil.rmtree(workdir)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "optimal_actions.npy").write_bytes(b"precious")
    workdir.symlink_to(victim)
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        backend,
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 2
    line = _one_line(proc)
    assert workdir.name in line and "symbolic link" in line
    assert _snapshot(victim) == {str(victim / "optimal_actions.npy"): b"precious"}


def test_a_fifo_for_a_results_sub_folder_is_refused_in_one_line(finished, tmp_path):
    folder = tmp_path / "out"
    shutil.copytree(finished, folder)
    shutil.rmtree(folder / "grid-sec" / "units")
    os.mkfifo(folder / "grid-sec" / "units")
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
        timeout=120,
    )
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "units: a FIFO, not a folder" in line


def test_files_of_a_results_folder_are_never_read_through_a_linked_folder(received, tmp_path):
    """heuristics/ planted as a link to a folder elsewhere: the report reads nothing there."""
    heuristics = received / "grid-sec" / "heuristics"
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(heuristics, elsewhere)
    (table,) = elsewhere.glob("*.npy")
    np.save(table, np.full(9, 2, dtype=np.int64))  # "down" everywhere: seen if read
    shutil.rmtree(heuristics)
    heuristics.symlink_to(elsewhere)
    before = _snapshot(elsewhere)
    proc = _tlharl("report", str(received), cwd=tmp_path, env=_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "down 100.0 %" not in (received / "report.md").read_text()
    assert _snapshot(elsewhere) == before
    heuristics.unlink()  # the same files in the folder itself are read
    shutil.copytree(elsewhere, heuristics)
    assert _tlharl("report", str(received), cwd=tmp_path, env=_env(tmp_path)).returncode == 0
    assert "down 100.0 %" in (received / "report.md").read_text()


def test_a_symlinked_figures_folder_is_refused_and_its_target_unchanged(received, tmp_path):
    target = tmp_path / "victim"
    target.mkdir()
    (target / "grid-sec_curves.png").write_bytes(b"precious")
    (received / "figures").symlink_to(target)
    before = _snapshot(target)
    for command in ("report", "plot"):
        proc = _tlharl(command, str(received), cwd=tmp_path, env=_env(tmp_path))
        assert proc.returncode == 2
        assert "figures" in _one_line(proc) and "link" in proc.stderr
        assert _snapshot(target) == before
    assert not (received / "report.md").exists()


@pytest.mark.parametrize(
    "name",
    ["report.md", "report.html", "summary.json", "summary.md", "figures/grid-sec_curves.png"],
)
def test_files_at_the_out_level_tlharl_did_not_write_are_refused(received, tmp_path, name):
    path = received / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(b"mine")
    proc = _tlharl("report", str(received), cwd=tmp_path, env=_env(tmp_path))
    assert proc.returncode == 2
    line = _one_line(proc)
    assert name.split("/")[-1] in line and "not written by tlharl" in line
    assert path.read_bytes() == b"mine"


def test_files_tlharl_wrote_are_rewritten(received, tmp_path):
    for _ in range(2):
        proc = _tlharl("report", str(received), cwd=tmp_path, env=_env(tmp_path))
        assert proc.returncode == 0, proc.stderr


def test_a_file_claimed_before_an_interruption_is_rewritten_and_the_claim_settled(tmp_path):
    """Ctrl-C between drawing a figure and recording it (CI, stop 25): the next run must
    rewrite tlharl's own figure, not refuse it; a foreign file beside it is still refused."""
    from tlharl.errors import FileFormatError
    from tlharl.files import OWNED_FILE, check_owned, record_owned

    ours, other = tmp_path / "figures" / "a.png", tmp_path / "b.png"
    ours.parent.mkdir()
    check_owned(tmp_path, [ours], claim=True)
    ours.write_bytes(b"half a run")  # ... and the run is stopped here, nothing recorded
    check_owned(tmp_path, [ours], claim=True)  # the next run: accepted
    other.write_bytes(b"mine")
    with pytest.raises(FileFormatError, match=r"b\.png exists and was not written by tlharl"):
        check_owned(tmp_path, [ours, other], claim=True)
    record = json.loads((tmp_path / OWNED_FILE).read_text())
    assert record["pending"] == ["figures/a.png"]  # the refused call claimed nothing more
    record_owned(tmp_path, [ours])
    record = json.loads((tmp_path / OWNED_FILE).read_text())
    assert "pending" not in record and list(record["files"]) == ["figures/a.png"]
    ours.write_bytes(b"changed by hand")  # recorded, then changed: refused again
    with pytest.raises(FileFormatError, match=r"a\.png exists"):
        check_owned(tmp_path, [ours])


def test_a_claim_without_a_write_is_settled_with_the_old_digest(tmp_path):
    from tlharl.files import OWNED_FILE, check_owned, record_owned

    path = tmp_path / "report.md"
    check_owned(tmp_path, [path], claim=True)
    path.write_text("x")
    record_owned(tmp_path, [path])
    check_owned(tmp_path, [path], claim=True)
    record_owned(tmp_path, [], settled=[path])  # claimed, then not written after all
    record = json.loads((tmp_path / OWNED_FILE).read_text())
    assert "pending" not in record and "report.md" in record["files"]


# --------------------------------------------------------------------------- bounded reads


def _npz_with_extra(path: Path, n_states: int, extra_bytes: int) -> None:
    buf = io.BytesIO()
    np.save(buf, np.zeros(n_states, dtype=np.int64))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("suggested.npy", buf.getvalue())
        with z.open("padding.npy", "w", force_zip64=True) as member:
            head = io.BytesIO()
            np.lib.format.write_array_header_1_0(
                head, {"descr": "<u1", "fortran_order": False, "shape": (extra_bytes,)}
            )
            member.write(head.getvalue())
            chunk = b"\0" * 2**20
            for _ in range(extra_bytes // len(chunk)):
                member.write(chunk)


def test_an_extra_npz_member_is_refused_from_its_declared_size(tmp_path):
    path = tmp_path / "suggest.npz"
    _npz_with_extra(path, 16, 256 * 2**20)  # 256 MiB of zeros, ~256 KB on disk
    assert path.stat().st_size < 2**20
    proc = _learn_with_suggestions(tmp_path, path, TLHARL_MEMORY_LIMIT="2G")
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "'padding.npy'" in line and "declares" in line


def test_a_member_declaring_more_than_its_shape_is_refused(tmp_path):
    from tlharl.errors import FileFormatError
    from tlharl.files import read_npz

    buf = io.BytesIO()
    np.save(buf, np.zeros(4, dtype=np.int64))
    path = tmp_path / "x.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("suggested.npy", buf.getvalue() + b"\0" * 4096)
    with pytest.raises(FileFormatError, match="more than its shape"):
        read_npz(path, {"suggested": [(4,)]})


def _npz_member(path: Path, name: str, descr: str, shape: tuple, nbytes: int) -> None:
    """An archive whose one member has the header ``descr``/``shape`` and ``nbytes`` zeros."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open(name, "w", force_zip64=True) as member:
            head = io.BytesIO()
            np.lib.format.write_array_header_1_0(
                head, {"descr": descr, "fortran_order": False, "shape": shape}
            )
            member.write(head.getvalue() + b"\0" * nbytes)


def test_a_member_of_the_expected_shape_with_a_wide_dtype_is_refused_before_inflating(tmp_path):
    """'suggested' of the right shape (16,) but of 1 MiB records: 16 MiB that must never be
    inflated (the shape alone bounded nothing; 512 MiB went through before)."""
    path = tmp_path / "suggest.npz"
    _npz_member(path, "suggested.npy", "|V1048576", (16,), 16 * 2**20)
    assert path.stat().st_size < 2**20
    proc = _learn_with_suggestions(tmp_path, path)
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "'suggested.npy' has dtype |V1048576" in line and "no tlharl array" in line
    assert not (tmp_path / "q.npz").exists()


def test_a_text_member_above_its_bound_is_refused_before_inflating(tmp_path, monkeypatch):
    from tlharl import files
    from tlharl.errors import FileFormatError

    monkeypatch.setattr(files, "MAX_TEXT_BYTES", 4096)
    path = tmp_path / "q.npz"
    _npz_member(path, "meta.npy", "<U2000", (), 8000)  # a metadata string of 8000 bytes
    with pytest.raises(FileFormatError, match="8000 bytes of text, more than the 4096"):
        files.read_npz(path, {"meta": [()]}, names=("meta",))
    _npz_member(path, "meta.npy", "<U1000", (), 4000)
    assert files.read_npz(path, {"meta": [()]}, names=("meta",))["meta"].shape == ()
    for descr in ("<f16", "<c16", "<M8[s]", "|V8"):
        _npz_member(path, "q.npy", descr, (2,), 2 * np.dtype(descr).itemsize)
        with pytest.raises(FileFormatError, match="which no tlharl array has"):
            files.read_npz(path, {"q": [(2,)]})


def _replace_results(folder: Path, change) -> Path:
    import pyarrow.parquet as pq

    path = folder / "grid-sec" / "results.parquet"
    table = change(pq.read_table(path))
    pq.write_table(table, path, compression="zstd")
    return path


def _repeat(table, n: int):
    import pyarrow as pa

    return pa.concat_tables([table.slice(0, 1)] * n).combine_chunks()


def _algorithm_text(table, text: str):
    import pyarrow as pa

    i = table.schema.get_field_index("algorithm")
    return table.set_column(i, "algorithm", pa.array([text] * table.num_rows))


def _list_column(table):
    import pyarrow as pa

    return table.append_column("extra", pa.array([[1, 2]] * table.num_rows))


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda t: _repeat(t, 2_000_000), "holds 2000000 rows, more than the 24 its spec makes"),
        (lambda t: _algorithm_text(t, "A" * 2**20), "bytes of data for 24 rows"),
        (lambda t: _algorithm_text(t, "A" * 2000), "a text of 2000 bytes, more than the 1024"),
        (_list_column, "column 'extra' is list<element: int64>, not numbers or text"),
    ],
    ids=["rows", "long-text-footer", "long-text", "list-column"],
)
def test_a_results_table_is_bounded_from_its_footer_before_it_is_read(
    received, tmp_path, change, expected
):
    path = _replace_results(received, change)
    assert path.stat().st_size < 2**20  # 2 million rows or 24 MiB of text: a small file
    for command in ("report", "plot"):
        proc = _tlharl(command, str(received), cwd=tmp_path, env=_env(tmp_path))
        assert proc.returncode == 2
        assert expected in _one_line(proc)
    assert not (received / "report.md").exists() and not (received / "figures").exists()


def test_results_whose_spec_plans_more_than_memory_are_refused_before_reading(received, tmp_path):
    path = received / "grid-sec" / "spec.json"
    spec = json.loads(path.read_text())
    spec.update(sessions=100_000, episodes=10_000_000)
    path.write_text(json.dumps(spec))
    proc = _tlharl(
        "report", str(received), cwd=tmp_path, env=_env(tmp_path, TLHARL_MEMORY_LIMIT="1G")
    )
    assert proc.returncode == 2
    assert "2000000000000 result rows" in _one_line(proc)


@pytest.mark.parametrize("command", ["report", "resume"])
def test_a_fifo_for_a_unit_or_heuristic_file_is_refused_without_blocking(
    finished, tmp_path, command
):
    folder = tmp_path / "out"
    shutil.copytree(finished, folder)
    exp = folder / "grid-sec"
    unit = next((exp / "units").glob("*.parquet"))
    unit.unlink()
    os.mkfifo(unit)
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    if command == "report":
        (exp / "results.parquet").unlink()
        os.mkfifo(exp / "results.parquet")
        proc = _tlharl("report", str(exp), cwd=tmp_path, env=_env(tmp_path), timeout=120)
        name = "results.parquet"
    else:
        proc = _tlharl(
            "reproduce",
            "grid.toml",
            "--out",
            "out",
            "--backend",
            "serial",
            "--no-progress",
            cwd=tmp_path,
            env=_env(tmp_path),
            timeout=120,
        )
        name = unit.name
    assert proc.returncode == 2
    line = _one_line(proc)
    assert name in line and "FIFO" in line


def test_a_fifo_given_as_a_spec_or_case_base_is_refused(tmp_path):
    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)
    proc = _tlharl(
        "reproduce", str(fifo), "--out", "out", "--no-progress", cwd=tmp_path, timeout=120
    )
    assert proc.returncode == 2 and "FIFO" in _one_line(proc)
    cb = tmp_path / "cb.json"
    os.mkfifo(cb)
    proc = _tlharl("casebase", "show", str(cb), cwd=tmp_path, timeout=120)
    assert proc.returncode == 2 and "FIFO" in _one_line(proc)


def test_sessions_above_the_bound_are_refused_before_anything_runs(tmp_path):
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--sessions",
        "10000000",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "100000" in _one_line(proc)
    assert not (tmp_path / "out").exists()


def test_a_plan_beyond_memory_is_refused_before_anything_runs(tmp_path):
    (tmp_path / "grid.toml").write_text(SPEC, encoding="utf-8")
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--sessions",
        "100000",
        "--episodes",
        "10000000",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path, TLHARL_MEMORY_LIMIT="1G"),
        timeout=120,
    )
    assert proc.returncode == 2
    line = _one_line(proc)
    assert "2000000000000 result rows" in line and "memory" in line
    assert not (tmp_path / "out").exists()


def test_a_plan_of_many_sessions_costs_what_one_task_does():
    """Units are generated lazily: the plan of 40 000 units builds one task when asked."""
    import tracemalloc

    from tlharl.experiments.runner import unit_tasks
    from tlharl.experiments.spec import loads_spec

    spec = loads_spec(SPEC.replace("sessions = 2", "sessions = 20000"), source="sec")
    inputs = {(1, 0): {"suggested": np.zeros(9, dtype=np.int64)}}
    tracemalloc.start()
    try:
        plan = unit_tasks(spec, inputs)
        last = plan[len(plan) - 1]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(plan) == 40000 and (last.algorithm_index, last.session) == (1, 19999)
    assert last.suggested is not None and plan[0].suggested is None
    assert peak < 256 * 1024  # every task at once took tens of MB


class _Counted:
    """The integers 0 … n−1 as a sequence, counting how many were drawn."""

    def __init__(self, n: int) -> None:
        self.n, self.drawn = n, 0

    def __len__(self) -> int:
        return self.n

    def __iter__(self):
        for i in range(self.n):
            self.drawn = i + 1
            yield i


@pytest.mark.parametrize(("workers", "window"), [(2, 3), (1, None)])
def test_the_pool_keeps_at_most_its_window_in_flight(workers, window):
    """A real pool over a module-level function: the first window is sent as it starts, then
    one item per result that comes in, never more."""
    import operator

    from tlharl.experiments.backends import WINDOW_PER_WORKER, PoolMap

    items = _Counted(23)
    pool = PoolMap(operator.neg, items, workers, window=window)
    size = WINDOW_PER_WORKER * workers if window is None else window
    try:
        assert items.drawn == size
        seen = []
        for k, (i, result) in enumerate(pool, start=1):
            assert result == -i
            assert items.drawn == min(23, size + k)
            seen.append(i)
    finally:
        pool.close()
    assert sorted(seen) == list(range(23))


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--sessions", "10000000"], "--sessions must be in [1, 100000]"),
        (["--episodes", "10000001"], "--episodes must be in [1, 10000000]"),
        (["--sessions", "100000", "--episodes", "10000000"], "fewer sessions or episodes"),
    ],
)
def test_learn_refuses_sessions_it_cannot_hold_before_anything_runs(tmp_path, extra, expected):
    proc = _tlharl(
        "learn",
        "tlharl/FrozenLake-v0",
        *extra,
        "--save",
        "q.npz",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path, TLHARL_MEMORY_LIMIT="1G"),
        timeout=120,
    )
    assert proc.returncode == 2
    assert expected in _one_line(proc)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even the loop cache
    from tlharl.experiments.sections import MAX_EPISODES, MAX_SESSIONS

    page = _tlharl("learn", "--help", cwd=tmp_path).stdout
    assert f"at most {MAX_SESSIONS}" in page and f"at most {MAX_EPISODES}" in " ".join(page.split())


# --------------------------------------------------------------------------- escaping

HOSTILE_TITLES = [
    "<script>alert(1)</script>",
    '<img src=x onerror="alert(1)">',
    r"$\frac$ and $x^{$",
    "[click](javascript:alert(1)) ![t](http://tracker.example/x.png)",
    "long " * 3000,
]


#: Control characters and a bidirectional override: a terminal escape, NUL, a carriage
#: return, U+202E (text shown right to left).
CONTROL_TITLE = "\x1b[31mred\x1b[0m nul\x00 cr\r rtl\u202edesrever"


def test_hostile_spec_strings_are_escaped_in_every_renderer(tmp_path):
    title = " | ".join([*HOSTILE_TITLES, CONTROL_TITLE])
    (tmp_path / "grid.toml").write_text(
        SPEC.replace('title = "TITLE"', f"title = {json.dumps(title)}").replace(
            'name = "HAQL"', 'name = "<img src=x onerror=alert(2)> $\\\\frac$"'
        ),
        encoding="utf-8",
    )
    proc = _tlharl(
        "reproduce",
        "grid.toml",
        "--out",
        "out",
        "--backend",
        "serial",
        "--no-progress",
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    assert all(ln.startswith("tlharl: compiling") for ln in proc.stderr.splitlines() if ln)
    texts = []
    for name in ("report.md", "summary.md"):  # every Markdown file tlharl writes
        md = (tmp_path / "out" / name).read_text()
        texts.append(md)
        assert "<script" not in md and "<img src=x" not in md and "](javascript" not in md
        assert "&lt;script>" in md and "](http://tracker" not in md
        assert "&lt;img src=x onerror=alert(2)>" in md
    page = (tmp_path / "out" / "report.html").read_text()
    assert "<script" not in page and "<img src=x" not in page
    assert "&lt;script&gt;" in page
    for text in (*texts, page):
        assert not any(c in text for c in "\x1b\x00\r\u202e") and "\ufffd[31mred" in text
    assert any((tmp_path / "out" / "figures").glob("grid-sec_curves.png"))


def test_every_string_of_a_summary_record_is_escaped_in_summary_md():
    """summary.md is also rendered from a stored summary.json (the README's section): each
    of its strings (title, notes, algorithm names, the gains' baseline) is shown as text."""
    from tlharl.report.summary import render_summary

    hostile = "<img src=x onerror=alert(3)> [x](javascript:1) \x1b[31m"
    gain = {"algorithm": hostile, "baseline": hostile, "per_source": [1.0], "mean": 1.0}
    gain.update(low=0.0, high=2.0, pooled=1.0, pooled_low=0.0, pooled_high=2.0)
    record = {
        "experiments": [
            {
                "title": hostile,
                "name": "x",
                "metric": "steps",
                "direction": "lower",
                "episodes": 3,
                "check_first": [hostile],
                "rows": [
                    {"algorithm": hostile, "role": "main", "sessions": 2}
                    | {"first_10pct": 1.0, "last_10pct": 1.0, "episode_1": 1.0}
                ],
                "gains": [gain],
            }
        ]
    }
    md = render_summary(record)
    assert md.count("&lt;img src=x") == 5
    assert "<img" not in md and "](javascript" not in md and "\x1b" not in md


def test_a_lone_surrogate_in_a_stored_spec_is_refused_in_one_line(received, tmp_path):
    path = received / "grid-sec" / "spec.json"
    path.write_text(path.read_text().replace('"title": "TITLE"', '"title": "\\udcff"'))
    proc = _tlharl("report", str(received), cwd=tmp_path, env=_env(tmp_path))
    assert proc.returncode == 2
    assert "surrogate" in _one_line(proc)
    assert not (received / "report.md").exists()


def test_figures_draw_dollar_signs_as_text():
    from matplotlib.text import Text

    from tlharl import plots

    fig = plots.learning_curve_figure(
        {"A $x$": np.zeros((2, 4)), r"$\frac$": np.ones((2, 4))}, metric="steps", title=r"T $\frac$"
    )
    buf = io.BytesIO()
    plots._as_plain_text(fig)
    fig.savefig(buf, format="png")  # mathtext would raise on "$\frac$"
    texts = [t for t in fig.findobj(Text) if "$" in t.get_text()]
    assert texts and all(not t.get_parse_math() for t in texts)


# --------------------------------------------------------------------------- pickles


class _Planted:
    """Unpickling this writes the marker file (what a pickle in a shared file could do)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "ran"))


def test_a_pickle_in_a_q_file_never_runs(tmp_path):
    marker = tmp_path / "MARKER-pickle"
    for name, member in (("q.npz", "q"), ("suggest.npz", "suggested")):
        path = tmp_path / name
        np.savez(path, **{member: np.array([_Planted(marker)], dtype=object)}, allow_pickle=True)
        if member == "q":
            build = ("casebase", "build", name, "--env", "tlharl/FrozenLake-v0")
            proc = _tlharl(*build, "--strategy", "all", "--out", "cb.json", cwd=tmp_path)
        else:
            proc = _learn_with_suggestions(tmp_path, name, save="out.npz")
        assert proc.returncode == 2
        assert "unpickle" in _one_line(proc)
        assert not marker.exists()
        assert not (tmp_path / "cb.json").exists() and not (tmp_path / "out.npz").exists()


# --------------------------------------------------------------------------- the document


def test_every_statement_of_the_security_page_names_a_test_that_exists():
    page = (Path(__file__).resolve().parents[1] / "docs" / "security.md").read_text()
    named = set(re.findall(r"`(test_\w+)`", page))
    here = set(re.findall(r"^def (test_\w+)", Path(__file__).read_text(), re.M))
    assert named and named <= here, sorted(named - here)
    statements = re.findall(r"^- \*\*", page, re.M)
    bullets = page.split("\n- **")[1:]
    assert len(bullets) == len(statements) and all("(`test_" in b for b in bullets)
    # the four parts issue 24 asks for, and the README's link to the page
    for heading in ("Running a spec runs code", "Safe to open from others", "What tlharl never"):
        assert f"\n## {heading}" in page
    assert "\n## Reporting a problem" in page and "Report a vulnerability" in " ".join(page.split())
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert "](docs/security.md)" in readme
