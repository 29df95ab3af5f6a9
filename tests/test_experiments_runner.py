"""The runner and results store: exact reproducibility, backends, resume after SIGKILL, refusals."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from tlharl.cli import main
from tlharl.envs.gridworld import make_kernel as grid_kernel
from tlharl.envs.resolve import make_env
from tlharl.errors import ConfigError, SpecError
from tlharl.experiments import provider_registry as providers
from tlharl.experiments.results.layout import UNITS_DIR
from tlharl.experiments.results.read import read_results, read_spec
from tlharl.experiments.runner import make_spec_env, run_experiment
from tlharl.experiments.spec import loads_spec
from tlharl.learn import LearnerConfig, run_session
from tlharl.rng import session_seed

SPEC = """
name = "grid-runner"
sessions = {sessions}
episodes = 12
seed = 11
metric = "steps"
better = "lower"
comparisons = [["HAQL", "Q"]]

[env]
id = "tlharl/GridWorld-v0"
options = {{ width = 4, height = 4, slip = 0.1 }}

[learner]
alpha = 0.2
gamma = 0.9
epsilon = 0.15

[[algorithms]]
name = "Q"
algo = "q"

[[algorithms]]
name = "Q(λ)"
algo = "qlambda"
params = {{ lam = 0.6 }}

[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
provider_options = {{ episodes = 40 }}
"""


def _spec(sessions: int = 3, **replace: str):
    text = SPEC.format(sessions=sessions)
    for old, new in replace.items():
        text = text.replace(old, new)
    return loads_spec(text, source="runner-test")


def _snapshot(folder: Path) -> dict[str, tuple[int, bytes]]:
    return {
        str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.read_bytes())
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    """One uninterrupted serial run of the 3 × 3-unit spec: the reference of the other tests."""
    folder = tmp_path_factory.mktemp("serial") / "grid-runner"
    summary = run_experiment(_spec(), folder, backend="serial", progress=False)
    return folder, summary, read_results(folder)


def test_results_layout_and_one_row_per_algorithm_session_episode(serial_run):
    folder, summary, df = serial_run
    assert (summary.units_total, summary.units_computed, summary.units_resumed) == (9, 9, 0)
    assert list(df.columns[:3]) == ["algorithm", "session", "episode"]
    assert {"steps", "return", "goals", "events", "terminated", "max_delta_q"} <= set(df.columns)
    assert len(df) == 3 * 3 * 12 and not df.duplicated(["algorithm", "session", "episode"]).any()
    assert list(df["algorithm"].unique()) == ["Q", "Q(λ)", "HAQL"]
    assert sorted(df["episode"].unique()) == list(range(1, 13))  # 1-based episodes
    assert read_spec(folder) == _spec()
    assert (folder / "spec.toml").is_file() and (folder / "meta.json").is_file()


def test_each_unit_is_run_session_with_the_session_seed(serial_run):
    """Independent recomputation of two units with tlharl.learn directly."""
    _, _, df = serial_run
    spec = _spec()
    kernel = grid_kernel(width=4, height=4, slip=0.1)
    table = np.load(next((serial_run[0] / "heuristics").glob("*.npy")))
    for name, session, suggested in (("Q(λ)", 2, None), ("HAQL", 1, table)):
        algorithm = spec.algorithm(name)
        config = LearnerConfig(algo=algorithm.algo, **algorithm.params)
        ref = run_session(
            kernel, config, seed=session_seed(11, session), episodes=12, suggested=suggested
        )
        rows = df[(df["algorithm"] == name) & (df["session"] == session)]
        for metric, values in ref.metrics.items():
            np.testing.assert_array_equal(rows[metric].to_numpy(), values)


def test_units_store_max_abs_q_and_each_sessions_stability_verdict(serial_run):
    """max_abs_q is a metric column like the others; stability (string) and q_bound repeat
    the session's verdict and bound on each of its rows, as run_session gives them."""
    _, _, df = serial_run
    spec = _spec()
    algorithm = spec.algorithm("Q(λ)")
    config = LearnerConfig(algo=algorithm.algo, **algorithm.params)
    ref = run_session(
        grid_kernel(width=4, height=4, slip=0.1), config, seed=session_seed(11, 1), episodes=12
    )
    rows = df[(df["algorithm"] == "Q(λ)") & (df["session"] == 1)]
    np.testing.assert_array_equal(rows["max_abs_q"].to_numpy(), ref.metrics["max_abs_q"])
    assert set(rows["stability"]) == {ref.stability}
    assert set(rows["q_bound"]) == {ref.q_bound}
    assert set(df["stability"]) <= {"stable", "unstable", "diverged"}
    assert df.groupby(["algorithm", "session"])["stability"].nunique().eq(1).all()


def test_ha_units_record_the_heuristic_diagnostics_and_the_others_leave_them_null(serial_run):
    """h_decided and suggested_steps of HAQL are those of run_session(record=...); the report's
    step shares come from them; Q and Q(λ) rows hold nulls (no suggestion table)."""
    from tlharl.report.diagnostics import step_shares

    folder, _, df = serial_run
    spec = _spec()
    table = np.load(next((folder / "heuristics").glob("*.npy")))
    algorithm = spec.algorithm("HAQL")
    config = LearnerConfig(algo=algorithm.algo, **algorithm.params)
    ref = run_session(
        grid_kernel(width=4, height=4, slip=0.1),
        config,
        seed=session_seed(11, 0),
        episodes=12,
        suggested=table,
        record=("h_decided", "suggested_steps"),
    )
    rows = df[(df["algorithm"] == "HAQL") & (df["session"] == 0)]
    for metric in ("h_decided", "suggested_steps"):
        np.testing.assert_array_equal(rows[metric].to_numpy(), ref.metrics[metric])
        assert df.loc[df["algorithm"] != "HAQL", metric].isna().all()
    ha = df[df["algorithm"] == "HAQL"]
    assert (ha["suggested_steps"] <= ha["steps"]).all() and ha["suggested_steps"].sum() > 0
    shares = step_shares(df, "HAQL", epsilon=0.15)
    assert shares["visit_share"] == pytest.approx(ha["suggested_steps"].sum() / ha["steps"].sum())
    assert shares["decided_share"] == pytest.approx(ha["h_decided"].sum() / ha["steps"].sum())
    assert step_shares(df, "Q")["visit_share"] is None


def test_a_folder_from_before_the_diagnostics_resumes_and_reports_them_not_recorded(
    serial_run, tmp_path
):
    """Old HA unit files lack the two columns: a rerun keeps them (same digests), merges the
    mixed units, and the report's shares say "not recorded" (None)."""
    import shutil

    from tlharl.report.diagnostics import step_shares

    folder = tmp_path / "old"
    shutil.copytree(serial_run[0], folder)
    old = sorted((folder / UNITS_DIR).glob("*haql*.parquet"))
    assert len(old) == 3
    for path in old[:2]:  # two of three units written by an older tlharl, one removed
        t = pq.read_table(path)
        t = t.drop_columns(["h_decided", "suggested_steps"]).replace_schema_metadata(
            t.schema.metadata
        )
        pq.write_table(t, path)
    old[2].unlink()
    (folder / "results.parquet").unlink()
    summary = run_experiment(_spec(), folder, backend="serial", progress=False)
    assert (summary.units_computed, summary.units_resumed) == (1, 8)
    df = read_results(folder)
    ref = serial_run[2]
    pd.testing.assert_frame_equal(
        df.drop(columns=["h_decided", "suggested_steps"]),
        ref.drop(columns=["h_decided", "suggested_steps"]),
    )
    assert step_shares(df, "HAQL")["visit_share"] is None
    assert step_shares(df, "HAQL")["decided_share"] is None


def test_a_second_run_with_the_same_seed_is_identical_and_another_seed_is_not(serial_run, tmp_path):
    _, _, df = serial_run
    run_experiment(_spec(), tmp_path / "again", backend="serial", progress=False)
    pd.testing.assert_frame_equal(read_results(tmp_path / "again"), df)
    assert (tmp_path / "again" / "results.parquet").read_bytes() == (
        serial_run[0] / "results.parquet"
    ).read_bytes()
    run_experiment(
        _spec(**{"seed = 11": "seed = 12"}), tmp_path / "other", backend="serial", progress=False
    )
    assert not read_results(tmp_path / "other")["steps"].equals(df["steps"])


def test_processes_backend_equals_serial(serial_run, tmp_path):
    run_experiment(_spec(), tmp_path / "p", backend="processes", workers=2, progress=False)
    pd.testing.assert_frame_equal(read_results(tmp_path / "p"), serial_run[2])


_KILLED_RUN = textwrap.dedent("""
    import sys, time
    from tlharl.experiments.results import write as store
    from tlharl.experiments.runner import run_experiment
    from tlharl.experiments.spec import loads_spec

    write = store.ResultStore.write_unit
    def slow_write(self, *args, **kwargs):  # time to be killed between units
        write(self, *args, **kwargs)
        time.sleep(0.25)
    store.ResultStore.write_unit = slow_write
    if __name__ == "__main__":
        run_experiment(loads_spec(sys.stdin.read()), sys.argv[1], backend=sys.argv[2], workers=2,
                       progress=False)
""")


def _group_members(pgid: int) -> list[int]:
    """Live processes of a process group (Linux /proc)."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_bytes().rsplit(b")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != b"Z":
            members.append(int(stat.parent.name))
    return members


def _start_and_kill(folder: Path, backend: str, whole_group: bool) -> tuple[dict[str, int], int]:
    """Start a run in a subprocess, SIGKILL it after 3 units.

    Returns the finished units' mtimes and the process group of the run.
    """
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILLED_RUN, str(folder), backend],
        stdin=subprocess.PIPE,
        start_new_session=True,
    )
    proc.stdin.write(SPEC.format(sessions=3).encode())
    proc.stdin.close()
    deadline = time.monotonic() + 60
    units = folder / UNITS_DIR
    while time.monotonic() < deadline and proc.poll() is None:
        if units.is_dir() and len(list(units.glob("*.parquet"))) >= 3:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be killed"
    if whole_group:
        os.killpg(proc.pid, signal.SIGKILL)
    else:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    return {p.name: p.stat().st_mtime_ns for p in units.glob("*.parquet")}, proc.pid


def test_a_run_killed_mid_way_resumes_without_recomputing_and_equals_an_uninterrupted_one(
    serial_run, tmp_path
):
    folder = tmp_path / "killed"
    written, _ = _start_and_kill(folder, "serial", whole_group=True)
    units = folder / UNITS_DIR
    assert 3 <= len(written) < 9
    assert not (folder / "results.parquet").exists()
    summary = run_experiment(_spec(), folder, backend="serial", progress=False)
    assert summary.units_resumed == len(written)
    assert summary.units_computed == 9 - len(written)
    for name, mtime in written.items():  # finished units were not recomputed
        assert (units / name).stat().st_mtime_ns == mtime
    pd.testing.assert_frame_equal(read_results(folder), serial_run[2])


def test_workers_of_a_killed_parent_exit_and_the_run_resumes(serial_run, tmp_path):
    folder = tmp_path / "orphans"
    written, group = _start_and_kill(folder, "processes", whole_group=False)
    deadline = time.monotonic() + 15
    while _group_members(group) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _group_members(group) == [], "worker processes outlived their killed parent"
    assert 3 <= len(written) < 9
    summary = run_experiment(_spec(), folder, backend="serial", progress=False)
    assert summary.units_resumed == len(written)
    pd.testing.assert_frame_equal(read_results(folder), serial_run[2])


def test_stray_temporaries_are_removed_and_damaged_units_recomputed(serial_run, tmp_path):
    folder = tmp_path / "copy"
    run_experiment(_spec(), folder, backend="serial", progress=False)
    victim = sorted((folder / UNITS_DIR).glob("*.parquet"))[4]
    victim.write_bytes(b"not parquet")
    (folder / UNITS_DIR / ".tmp-leftover").write_bytes(b"half a file")
    summary = run_experiment(_spec(), folder, backend="serial", progress=False)
    assert (summary.units_computed, summary.units_resumed) == (1, 8)
    assert not (folder / UNITS_DIR / ".tmp-leftover").exists()
    pd.testing.assert_frame_equal(read_results(folder), serial_run[2])


def test_a_resume_on_processes_computes_exactly_the_missing_units(serial_run, tmp_path):
    folder = tmp_path / "gaps"
    run_experiment(_spec(), folder, backend="serial", progress=False)
    units = sorted((folder / UNITS_DIR).glob("*.parquet"))
    # every algorithm's first session and one later unit: the plan's indices 0, 1, 2 and 4
    gone = {u.name for u in units if u.name.endswith("-s00000.parquet")} | {units[4].name}
    kept = {u.name: u.stat().st_mtime_ns for u in units if u.name not in gone}
    for u in units:
        if u.name in gone:
            u.unlink()
    summary = run_experiment(_spec(), folder, backend="processes", workers=2, progress=False)
    assert (summary.units_total, summary.units_computed, summary.units_resumed) == (9, 4, 5)
    assert {u.name: u.stat().st_mtime_ns for u in units if u.name in kept} == kept
    assert all(u.is_file() for u in units)
    pd.testing.assert_frame_equal(read_results(folder), serial_run[2])


def test_a_folder_of_a_different_spec_is_refused_and_left_untouched(serial_run):
    folder = serial_run[0]
    before = _snapshot(folder)
    for change, fragment in (
        ({"seed = 11": "seed = 13"}, "seed: stored 11, new 13"),
        ({"lam = 0.6": "lam = 0.7"}, "algorithms[1].params.lam"),
        ({"episodes = 12": "episodes = 20"}, "episodes: stored 12, new 20"),
    ):
        with pytest.raises(SpecError, match="holds results of a different spec") as info:
            run_experiment(_spec(**change), folder, backend="serial", progress=False)
        assert fragment in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(SpecError, match="different spec"):
        run_experiment(_spec(sessions=4), folder, backend="serial", progress=False)
    assert _snapshot(folder) == before


def test_report_only_changes_resume_without_recomputing(serial_run, tmp_path):
    folder = tmp_path / "retitled"
    run_experiment(_spec(), folder, backend="serial", progress=False)
    spec = _spec(**{'better = "lower"': 'better = "lower"\ntitle = "Renamed"'})
    summary = run_experiment(spec, folder, backend="serial", progress=False)
    assert (summary.units_computed, summary.units_resumed) == (0, 9)
    assert read_spec(folder).title == "Renamed"


def test_a_folder_with_foreign_files_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(SpecError, match="holds files that are not tlharl results"):
        run_experiment(_spec(), tmp_path, backend="serial", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_bad_backend_address_and_workers_are_one_line_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="backend must be one of serial, processes, ray"):
        run_experiment(_spec(), tmp_path / "x", backend="threads")
    with pytest.raises(ConfigError, match="--address applies only to --backend ray"):
        run_experiment(_spec(), tmp_path / "x", backend="serial", address="127.0.0.1:1")
    with pytest.raises(ConfigError, match="workers must be an integer >= 1"):
        run_experiment(_spec(), tmp_path / "x", backend="serial", workers=0)
    assert not (tmp_path / "x").exists()


def test_an_unreachable_ray_address_fails_fast_with_one_line(tmp_path):
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match=f"cannot reach the Ray cluster at 127.0.0.1:{port}"):
        run_experiment(
            _spec(), tmp_path / "r", backend="ray", address=f"127.0.0.1:{port}", progress=False
        )
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "r").exists()  # refused before the folder was made
    with pytest.raises(ConfigError, match="--address must be HOST:PORT"):
        run_experiment(_spec(), tmp_path / "r", backend="ray", address="nowhere", progress=False)


@pytest.mark.parametrize(
    ("options", "env_id", "message"),
    [
        ("{ widht = 3 }", "tlharl/GridWorld-v0", "bad option for tlharl/GridWorld-v0: .*widht"),
        ("{ width = 1 }", "tlharl/GridWorld-v0", "width must be an integer in \\[2, 1000\\]"),
        (
            "{}",
            "CartPole-v1",
            "observation space Box\\(4,\\) is not accepted; tabular learners accept Discrete",
        ),
        ("{}", "nowhere_module_x:Thing-v0", "module 'nowhere_module_x' cannot be imported"),
        ("{}", "NoSuchEnv-v0", "unknown environment 'NoSuchEnv-v0'"),
        ("{ goal = 'always' }", "CliffWalking-v1", "option goal must be one of auto, info"),
        ("{ features = 'x' }", "tlharl/GridWorld-v0", "bad option for tlharl/GridWorld-v0"),
    ],
)
def test_environment_errors_are_one_line_spec_errors(tmp_path, options, env_id, message):
    text = SPEC.format(sessions=1).replace('"tlharl/GridWorld-v0"', repr(env_id).replace("'", '"'))
    text = text.replace("{ width = 4, height = 4, slip = 0.1 }", options)
    spec = loads_spec(text)
    with pytest.raises(SpecError, match=message) as info:
        make_spec_env(spec)
    assert "\n" not in str(info.value)
    with pytest.raises(SpecError, match=message):
        run_experiment(spec, tmp_path / "r", backend="serial", progress=False)
    assert not (tmp_path / "r").exists()


# --------------------------------------------------------------------------- providers


def test_value_iteration_heuristic_points_along_shortest_paths():
    """On a deterministic grid, every suggestion must step one cell closer to the goal."""
    env = make_env("tlharl/GridWorld-v0", width=5, height=4, start=None)
    table = providers.compute_suggestions(
        "model-value-iteration", env, {"episodes": 300, "gamma": 0.9}, 5, Path("/tmp")
    )
    moves = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}
    goal = (4, 3)
    checked = 0
    for s, a in enumerate(table):
        x, y = s % 5, s // 5
        if (x, y) == goal or a < 0:
            continue
        dx, dy = moves[int(a)]
        nx, ny = min(max(x + dx, 0), 4), min(max(y + dy, 0), 3)
        assert abs(goal[0] - nx) + abs(goal[1] - ny) == abs(goal[0] - x) + abs(goal[1] - y) - 1
        checked += 1
    assert checked >= 15  # random starts reach (nearly) every cell
    assert table[3 * 5 + 4] == -1  # the goal is absorbing: never left, no suggestion


def test_provider_registry(tmp_path):
    env = make_env("tlharl/GridWorld-v0", width=3, height=3)
    with pytest.raises(SpecError, match="provider 'nope' is not registered; registered: "):
        providers.get_provider("nope")
    providers.register_provider("test-lazy", "numpy:zeros")
    providers.register_provider(
        "test-first", lambda e, o, s, w: np.zeros(e.observation_space.n, np.int64)
    )
    providers.register_provider("test-bad", lambda e, o, s, w: np.zeros(2, np.int64))
    providers.register_provider("test-range", lambda e, o, s, w: np.full(9, 4))
    providers.register_provider("test-args", lambda e, o: np.zeros(9, np.int64))
    providers.register_provider("test-missing", "tlharl.nowhere:fn")
    try:
        assert providers.get_provider("test-lazy") is np.zeros
        with pytest.raises(ConfigError, match="already registered"):
            providers.register_provider("test-first", np.ones)
        table = providers.compute_suggestions("test-first", env, {}, 0, tmp_path / "w")
        assert table.dtype == np.int64 and not table.flags.writeable and (tmp_path / "w").is_dir()
        with pytest.raises(SpecError, match="accepted: an integer array of shape \\(9,\\)"):
            providers.compute_suggestions("test-bad", env, {}, 0, tmp_path)
        with pytest.raises(
            SpecError, match="returned action 4; accepted: -1 \\(none\\) or an action in \\[0, 3\\]"
        ):
            providers.compute_suggestions("test-range", env, {}, 0, tmp_path)
        with pytest.raises(SpecError, match="does not take \\(env, options, seed, workdir\\)"):
            providers.compute_suggestions("test-args", env, {}, 0, tmp_path)
        with pytest.raises(SpecError, match=r"'test-missing' .* cannot be imported"):
            providers.get_provider("test-missing")
        with pytest.raises(
            SpecError,
            match=r"model-value-iteration.: unknown option .epochs.; "
            r"accepted: episodes, gamma, max_steps, tol, tie$",
        ):
            providers.compute_suggestions("model-value-iteration", env, {"epochs": 3}, 0, tmp_path)
        with pytest.raises(
            SpecError,
            match=r"unknown option 'episode'; accepted: .*tie "
            r"\(did you mean 'episodes'\?\)$",
        ):
            providers.compute_suggestions("model-value-iteration", env, {"episode": 3}, 0, tmp_path)
    finally:
        for name in (
            "test-lazy",
            "test-first",
            "test-bad",
            "test-missing",
            "test-range",
            "test-args",
        ):
            providers.unregister_provider(name)


def test_kilobot_hand_provider_passes_its_options_and_rejects_others(tmp_path):
    from tlharl.envs.kilobot import make_kernel as kilobot_kernel
    from tlharl.paper.kilobot_hand import hand_heuristic

    kernel = kilobot_kernel()
    env = make_env("tlharl/KilobotArena-v0")
    options = {"threshold_cm": 5.0, "precedence": "ball"}
    table = providers.compute_suggestions("kilobot-hand", env, options, 0, tmp_path)
    np.testing.assert_array_equal(table, hand_heuristic(kernel, **options))
    assert not np.array_equal(table, hand_heuristic(kernel))
    with pytest.raises(SpecError, match=r"kilobot-hand.: unknown option .cm.; accepted"):
        providers.compute_suggestions("kilobot-hand", env, {"cm": 6}, 0, tmp_path)


def test_equal_heuristic_sources_share_one_table(tmp_path):
    spec = _spec(
        **{
            'name = "Q"\nalgo = "q"': 'name = "Q"\nalgo = "haql"\n'
            'provider = "model-value-iteration"\nprovider_options = { episodes = 40 }'
        }
    )
    run_experiment(spec.with_scale(sessions=1), tmp_path / "h", backend="serial", progress=False)
    assert len(list((tmp_path / "h" / "heuristics").glob("*.npy"))) == 1
    assert pq.read_table(tmp_path / "h" / "results.parquet").num_rows == 3 * 12


def test_a_provider_error_leaves_no_folder_behind(tmp_path):
    text = """
name = "badprov"
sessions = 2
episodes = 3
[env]
id = "tlharl/FrozenLake-v0"
[[algorithms]]
name = "Q"
algo = "q"
[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
provider_options = { episodes = "many" }
"""
    out = tmp_path / "badprov"
    with pytest.raises(SpecError, match="episodes"):
        run_experiment(loads_spec(text, "badprov.toml"), out, backend="serial", progress=False)
    assert not out.exists()
    # through the command: the --out folder it would have created is gone too
    (tmp_path / "badprov.toml").write_text(text, encoding="utf-8")
    new_out = tmp_path / "new" / "out"
    assert (
        main(
            [
                "reproduce",
                str(tmp_path / "badprov.toml"),
                "--out",
                str(new_out),
                "--backend",
                "serial",
                "--no-progress",
            ]
        )
        == 2
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["badprov.toml"]
    fixed = loads_spec(text.replace('"many"', "5"), "badprov.toml")
    summary = run_experiment(fixed, out, backend="serial", progress=False)
    assert summary.units_computed == 4


def test_a_resume_lists_the_units_folder_once_and_still_checks_what_it_finds(serial_run, tmp_path):
    """unit_done with the folder's listing: a unit absent from it is not done (no file is
    asked for), one present is checked as before (a damaged file is not done)."""
    from tlharl.experiments.results.write import ResultStore

    folder = tmp_path / "listed"
    run_experiment(_spec(), folder, backend="serial", progress=False)
    store = ResultStore(folder, _spec())
    names = store.unit_names()
    assert names == {p.name for p in (folder / UNITS_DIR).iterdir()} and len(names) == 9
    assert store.unit_done(0, 0, names) and store.unit_done(0, 0)
    assert not store.unit_done(0, 0, frozenset())  # not listed: not done, whatever is there
    store.unit_path(0, 1).write_bytes(b"not parquet")
    assert not store.unit_done(0, 1, store.unit_names())
    assert ResultStore(tmp_path / "nowhere", _spec()).unit_names() == frozenset()
