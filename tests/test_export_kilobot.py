"""``tlharl export kilobot``: the on-board learner against the float64 learner.

The generated C program (learner.c + tl_learner.c) is compiled on the host
with gcc against tests/kilolib_host/kilolib_host.c, a test double of the
kilolib calls, and driven by the Kilobot arena simulator: at every step the
simulator's sensed distances become beacon messages (in whole millimetres, as
estimate_distance gives them) and the reference learner draws its uniforms
(u = r16 / 65536) from the robot's own generator (tlharl.export.robot_rng, the
xorshift32 of tl_learner.c, seeded with the same rand_hard() bytes). The reference
is tlharl.learn's float64 maths: Eq. 2 is :func:`tlharl.learn.updates.q_update`
itself, Eq. 5/7 a transcription of :func:`tlharl.learn.updates.select_action`
that only takes its uniforms from a given stream (checked against the
compiled original below). The test asserts, over a whole 3,000-step episode,
that both pick the same action in the same state at every step and that
max |Q_robot − Q_float64| stays within :attr:`FixedPoint.bound`.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tlharl.cbr.casebase import CaseBase
from tlharl.envs import kilobot as arena
from tlharl.envs.kilobot import kernel as arena_params
from tlharl.envs.soccer import make_kernel as make_soccer
from tlharl.errors import ConfigError
from tlharl.export import CaseHeuristic, KilobotProgram, TableHeuristic, avr, write_export
from tlharl.export.robot_rng import Xorshift32, kilolib_rand_soft
from tlharl.learn import LearnerConfig
from tlharl.learn.config import HP_EPSILON, HP_XI, OPT_HEURISTIC
from tlharl.learn.updates import heuristic_value, q_update, select_action
from tlharl.paper import soccer_kilobot
from tlharl.rng import new_rng, uniform

HOST = Path(__file__).parent / "kilolib_host"
CONFIG = LearnerConfig(
    alpha=0.1, gamma=0.9, epsilon=0.15, xi=1.0, heuristic="fixed", h_suggested=10.0, h_other=-1.0
)
GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed: no host build")
needs_avr = pytest.mark.skipif(
    avr.avr_gcc() is None, reason="avr-gcc/avr-size absent (apt-get install gcc-avr avr-libc)"
)


# -- the float64 reference ---------------------------------------------------------------------
def choose(q, s, suggested, hp, opts, draw) -> int:
    """select_action of tlharl.learn.updates with its uniforms taken from ``draw()``."""
    n = q.shape[1]
    if draw() < hp[HP_EPSILON]:
        return int(n * draw())
    if opts[OPT_HEURISTIC] == 1 and suggested >= 0:
        vals = [
            q[s, a] + hp[HP_XI] * heuristic_value(q, s, a, suggested, hp, opts) for a in range(n)
        ]
    else:
        vals = list(q[s])
    best = max(vals)
    ties = [a for a in range(n) if vals[a] == best]
    return ties[0] if len(ties) == 1 else ties[int(len(ties) * draw())]


def test_reference_choice_is_the_library_choice():
    """With the library's own uniforms the transcription picks what select_action picks."""
    config = LearnerConfig(
        algo="haql", epsilon=0.3, heuristic="fixed", h_suggested=1.0, h_other=0.0
    )
    hp, opts = config.hyper_vector(), config.option_vector()
    gen = np.random.default_rng(0)
    for trial in range(400):
        q = gen.integers(-1, 2, size=(3, 4)).astype(np.float64)  # many ties
        sug = int(gen.integers(-1, 4))
        a_rng, b_rng = new_rng(trial), new_rng(trial)
        lib, _ = select_action(q, 1, sug, hp, opts, a_rng)
        assert choose(q, 1, sug, hp, opts, lambda r=b_rng: uniform(r)) == lib
        assert np.array_equal(a_rng, b_rng)  # same number of draws


# -- building and driving the C program -------------------------------------------------------
def soccer_case_base(n: int = 10, seed: int = 1) -> CaseBase:
    gen = np.random.default_rng(seed)
    source = make_soccer()
    return CaseBase(
        np.column_stack([gen.uniform(0.385, 1.085, n), gen.uniform(0.6, 12.0, n)]),
        gen.integers(0, 3, n),
        3,
        feature_names=[f"{f} [m]" for f in soccer_kilobot.SOURCE_FEATURES],
        action_names=source.action_names,
    )


def case_heuristic(kernel, cb: CaseBase, threshold: float = 0.8) -> CaseHeuristic:
    return CaseHeuristic(
        cb,
        soccer_kilobot.state_mapping(),
        soccer_kilobot.action_mapping(make_soccer(), kernel),
        soccer_kilobot.similarity(threshold),
    )


def host_build(folder: Path, patch: tuple[str, str] | None = None) -> ctypes.CDLL:
    """Compile the exported program with the host kilolib double into a shared library."""
    src = (folder / "tl_learner.c").read_text()
    if patch is not None:
        assert patch[0] in src
        (folder / "tl_learner.c").write_text(src.replace(*patch))
    lib = folder / "host.so"
    cmd = [
        GCC,
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-shared",
        "-fPIC",
        f"-I{folder}",
        f"-I{folder / 'kilolib_api'}",
        "-DTL_LEARNER_MAIN=tl_program_main",
        "-o",
        str(lib),
        str(folder / "learner.c"),
        str(folder / "tl_learner.c"),
        str(HOST / "kilolib_host.c"),
        str(HOST / "learner_probe.c"),
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


#: The LED colours of docs/kilobot.md (kilolib's RGB(): 2 bits each of red, green, blue).
def rgb(r: int, g: int, b: int) -> int:
    return r | g << 2 | b << 4


LED = {
    "white": rgb(1, 1, 1),
    "red": rgb(3, 0, 0),
    "green": rgb(0, 3, 0),
    "blue": rgb(0, 0, 3),
    "yellow": rgb(3, 3, 0),
    "dim yellow": rgb(1, 1, 0),
    "off": rgb(0, 0, 0),
}
PHASES = ("listen", "moving", "relocate", "done")
#: The colours each phase may show (docs/kilobot.md, "What the learner's LED means").
DOCUMENTED = {
    "listen": {"white"},
    "moving": {"red", "green", "blue"},
    "relocate": {"yellow", "dim yellow"},
    "done": {"off"},
}


class Robot:
    """The host build of one export, seen through ctypes; every tick's LED is sampled."""

    def __init__(self, lib: ctypes.CDLL, program: KilobotProgram, seed: int) -> None:
        self.lib, self.program = lib, program
        k = program.kernel
        lib.probe_q.restype = ctypes.POINTER(ctypes.c_int32 * (k.n_states * k.n_actions))
        for name, kind in (
            ("probe_phase", ctypes.c_uint8),
            ("probe_state", ctypes.c_uint16),
            ("probe_action", ctypes.c_uint8),
            ("probe_steps", ctypes.c_uint32),
            ("probe_goals", ctypes.c_uint32),
            ("probe_rng", ctypes.c_uint32),
            ("probe_explorations", ctypes.c_uint32),
        ):
            getattr(lib, name).restype = kind
        lib.probe_explorations.argtypes = [ctypes.c_uint32, ctypes.c_uint32]
        lib.host_set_seed.argtypes = [ctypes.c_uint32]
        lib.host_deliver.argtypes = [ctypes.c_uint8] * 3
        lib.tl_suggest.argtypes = [ctypes.c_uint16]
        lib.tl_suggest.restype = ctypes.c_int8
        lib.host_set_seed(seed)
        lib.host_boot()
        self.seen = {p: set() for p in PHASES}  # LED colours sampled in each phase
        self.relocations: list[set[int]] = []  # colours of each relocation, tick by tick
        self._q = lib.probe_q().contents

    def phase(self) -> int:
        return self.lib.probe_phase()

    def u8(self, name: str) -> int:
        return ctypes.c_uint8.in_dll(self.lib, name).value

    def u32(self, name: str) -> int:
        return ctypes.c_uint32.in_dll(self.lib, name).value

    def q_float(self) -> np.ndarray:
        k = self.program.kernel
        return self.program.fixed.to_float(np.ctypeslib.as_array(self._q)).reshape(
            k.n_states, k.n_actions
        )

    def tick(self) -> None:
        before = self.phase()
        self.lib.host_tick()
        phase, colour = self.phase(), self.u8("host_color")
        self.seen[PHASES[phase]].add(colour)
        if phase == 2:
            if before != 2:
                self.relocations.append(set())
            self.relocations[-1].add(colour)

    def tick_until(self, done, limit: int = 100_000) -> None:
        for _ in range(limit):
            if done():
                return
            self.tick()
        raise AssertionError("the program did not get there")

    def hear(self, readings: tuple[int | None, int | None]) -> None:
        for role, mm in zip((1, 2), readings, strict=True):
            if mm is not None:
                self.lib.host_deliver(role, 0x7A, mm)


def readings_of(state: np.ndarray) -> tuple[int | None, int | None]:
    """The simulator's sensed distances as the robot's whole millimetres (None: unheard)."""
    return tuple(None if d < 0 else math.floor(d * 1000.0) for d in state[6:8])


def bins_of(program: KilobotProgram, readings) -> int:
    """The arena's discretisation, on millimetres."""
    e, nb = program.edges_mm, program.n_bins
    idx = []
    for mm in readings:
        i = nb
        if mm is not None:
            i = 0
            while i < nb - 1 and mm >= e[i + 1]:
                i += 1
        idx.append(i)
    return idx[0] * (nb + 1) + idx[1]


def physics_of(kernel, **options):
    """The same arena whose own (geometric) goal never fires: motion and sensing only.

    The robot can only judge the goal from what it hears (``tl_goal``: both beacons heard,
    distances summing to at most ``goal_sum_mm``); with the simulator's respawn on its
    geometric goal the robot would never hear a goal pose. So the driver plays the
    experimenter: when the robot's rule fires, it relocates the simulated robot.
    """
    physics = arena.make_kernel(goal_tolerance=1e-9, **options)
    same = np.ones(physics.params.size, dtype=bool)
    same[arena_params._GTOL] = False
    assert np.array_equal(physics.params[same], kernel.params[same])
    return physics


def run_episode(
    robot: Robot,
    program: KilobotProgram,
    seed: int,
    options: dict | None = None,
    reference: bool = True,
) -> dict:
    """One episode of the host robot and of the float64 reference on the same inputs.

    ``seed`` seeds the arena and is the robot's rand_hard() seed; the reference draws from
    the same xorshift32. ``reference=False``: the robot alone in the arena (no comparison:
    the two learners may part at a near-tie of Q values, see the fixed-point bound).
    """
    k = physics_of(program.kernel, **(options or {}))
    config = program.config
    hp, opts = config.hyper_vector(), config.option_vector()
    suggested = program.suggested
    q_ref = program.q_init.copy()
    gen = Xorshift32(seed)
    draw = gen.uniform

    env_rng = new_rng(seed, 1)
    state = np.zeros(k.state_size)
    arena.kilobot_reset(k.params, state, env_rng)
    robot.hear(readings_of(state))
    s_ref = bins_of(program, readings_of(state))
    robot.tick_until(lambda: robot.phase() == 1)
    motors = {0: (0, 0), 1: (73, 74), 2: (0, 72), 3: (71, 0)}
    goals, worst, agree = 0, 0.0, 0
    reward_goal, reward_step = program.rewards
    for t in range(k.max_steps):
        s_robot = robot.lib.probe_state()
        assert s_robot == s_ref, f"step {t}: states differ"
        a_robot = robot.lib.probe_action()
        a_ref = (
            choose(q_ref, s_ref, int(suggested[s_ref]), hp, opts, draw) if reference else a_robot
        )
        assert a_robot == a_ref, f"step {t}: robot chose {a_robot}, float64 learner {a_ref}"
        agree += 1
        left = ctypes.c_uint8.in_dll(robot.lib, "host_motor_left").value
        right = ctypes.c_uint8.in_dll(robot.lib, "host_motor_right").value
        assert (left, right) == motors[a_robot]
        obs, _, _ = arena.kilobot_step(k.params, state, a_ref, env_rng)
        heard = readings_of(state)
        s_next = bins_of(program, heard)
        assert s_next == obs, "the robot's discretisation differs from the simulator's"
        robot.hear(heard)
        goal = None not in heard and sum(heard) <= program.goal_sum_mm
        reward = reward_goal if goal else reward_step
        robot.tick_until(lambda t=t: robot.lib.probe_steps() == t + 1)
        if reference:
            q_update(q_ref, s_ref, a_ref, reward, s_next, not goal, hp)
            worst = max(worst, float(np.max(np.abs(robot.q_float() - q_ref))))
        if t == k.max_steps - 1:
            break
        if goal:
            goals += 1
            assert robot.phase() == 2  # relocating
            arena.kilobot_reset(k.params, state, env_rng)  # the experimenter moves it
            robot.tick_until(lambda: robot.phase() == 0)
            robot.hear(readings_of(state))
            s_ref = bins_of(program, readings_of(state))
            robot.tick_until(lambda: robot.phase() == 1)
        else:
            s_ref = s_next
    assert robot.phase() == 3  # the episode is over
    robot.tick()
    assert robot.u32("host_rand_soft_calls") == 0  # the learner's own generator only
    assert robot.u32("host_estimates_in_rx") == 0 < robot.u32("host_estimates")  # in loop()
    assert robot.lib.probe_rng() == gen.state or not reference  # the same number of draws
    return {
        "goals": goals,
        "robot_goals": robot.lib.probe_goals(),
        "max_abs_dq": worst,
        "agree": agree,
        "q_ref": q_ref,
    }


def _program(kernel=None, cb=None, **kw) -> KilobotProgram:
    kernel = kernel or arena.make_kernel()
    heur = case_heuristic(kernel, cb or soccer_case_base())
    kw.setdefault("relocate_s", 1.0)
    return KilobotProgram(kernel, CONFIG, heur, **kw)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    program = _program()
    out = tmp_path_factory.mktemp("kb") / "export"
    write_export(program, out, build=False)
    return program, out


@needs_gcc
def test_onboard_retrieval_is_the_library_retrieval(exported, tmp_path):
    program, out = exported
    folder = tmp_path / "b"
    shutil.copytree(out, folder)
    robot = Robot(host_build(folder), program, 1)
    onboard = [robot.lib.tl_suggest(s) for s in range(program.kernel.n_states)]
    assert onboard == program.suggested.tolist()
    assert 0 < np.mean(program.suggested >= 0) < 1  # some states reuse a case, some not


@needs_gcc
@pytest.mark.parametrize("seed, options", [(3, {}), (11, {"step_reward": -0.05})])
def test_onboard_learner_matches_float64_learner_over_an_episode(tmp_path, seed, options):
    """Same actions at all 3,000 steps, Q within the stated bound (a step cost makes every
    update move Q, the harder case for the fixed point)."""
    program = _program(arena.make_kernel(**options))
    write_export(program, tmp_path / "e", build=False)
    robot = Robot(host_build(tmp_path / "e"), program, seed)
    res = run_episode(robot, program, seed, options)
    print(
        f"seed {seed} {options}: {res['agree']} / {program.kernel.max_steps} actions agree, "
        f"{res['goals']} goals, max |dQ| = {res['max_abs_dq']:.3g} "
        f"(bound {program.fixed.bound:.3g})"
    )
    assert res["agree"] == program.kernel.max_steps
    assert res["robot_goals"] == res["goals"] >= 1
    assert np.count_nonzero(res["q_ref"]) >= (100 if options else 1)  # rewards were learned
    assert res["max_abs_dq"] <= program.fixed.bound


@needs_gcc
@pytest.mark.parametrize(
    "patch, failure",
    [
        (("tl_mul30(TL_ALPHA_FX, target", "tl_mul30(TL_ALPHA_FX + 4000, target"), "max_abs_dq"),
        (("tl_mul30(TL_GAMMA_FX, m)", "tl_mul30(TL_GAMMA_FX + 400000, m)"), "max_abs_dq"),
        (("int32_t target = reward;", "int32_t target = reward + 64;"), "max_abs_dq"),
        (
            (
                "pick = tl_uniform_index(c, count);",
                "pick = count - 1 - tl_uniform_index(c, count);",
            ),
            "chose",
        ),
        (("(uint32_t)tl_rand16(c) < TL_EPS16", "(uint32_t)tl_rand16(c) <= TL_EPS16 + 30"), "chose"),
        (("x ^= x >> 17;", "x ^= x >> 15;"), "chose"),
    ],
)
def test_equivalence_check_catches_a_wrong_update_or_choice(tmp_path, patch, failure):
    """The comparison is sharp: alpha off by 4e-5, gamma by 4e-4, a reward by 8e-6, a mirrored
    tie-break or a shifted epsilon make it fail."""
    options = {"step_reward": -0.05}
    program = _program(arena.make_kernel(**options))
    write_export(program, tmp_path / "e", build=False)
    robot = Robot(host_build(tmp_path / "e", patch), program, 3)
    with pytest.raises(AssertionError, match=failure if failure == "chose" else None):
        res = run_episode(robot, program, 3, options)
        assert res["max_abs_dq"] <= program.fixed.bound, "max_abs_dq"


@needs_gcc
def test_initial_q_table_and_suggestion_table(tmp_path):
    kernel = arena.make_kernel()
    gen = np.random.default_rng(5)
    q0 = gen.normal(0.0, 2.0, size=(kernel.n_states, kernel.n_actions))
    table = gen.integers(-1, 4, kernel.n_states)
    program = KilobotProgram(kernel, CONFIG, TableHeuristic(table), q_init=q0, relocate_s=0.5)
    write_export(program, tmp_path / "e", build=False)
    robot = Robot(host_build(tmp_path / "e"), program, 8)
    assert np.max(np.abs(robot.q_float() - q0)) <= 2.0 ** -(program.fixed.qf + 1)
    assert [robot.lib.tl_suggest(s) for s in range(kernel.n_states)] == table.tolist()
    res = run_episode(robot, program, 8)
    assert res["max_abs_dq"] <= program.fixed.bound


@needs_avr
def test_avr_build_fits_the_kilobot(exported, tmp_path):
    program, _ = exported
    result = write_export(program, tmp_path / "avr")
    s = result.sizes
    print(
        f"ATmega328P, program's own share: .text {s.text} B, .data+.bss {s.ram} B "
        f"(+ kilolib budget {avr.KILOLIB_FLASH_BUDGET} B flash, "
        f"{avr.KILOLIB_SRAM_BUDGET} B SRAM)"
    )
    assert s.measured
    assert 4 * program.kernel.n_states * 4 <= s.bss  # the Q table is in SRAM
    assert s.ram + avr.KILOLIB_SRAM_BUDGET + avr.STACK_RESERVE <= avr.SRAM_BYTES
    assert s.flash + avr.KILOLIB_FLASH_BUDGET <= avr.FLASH_BYTES
    est = avr.estimate(program.kernel.n_states, 4, 0)
    assert est.ram >= s.ram and est.text >= s.text  # the estimate is an upper one
    manifest = json.loads((tmp_path / "avr" / "export.json").read_text())
    assert manifest["sizes"]["measured"] is True
    assert not (tmp_path / "avr" / "build").exists()
    for role in ("TL_ROLE_BALL", "TL_ROLE_OPPONENT"):  # the beacons compile too
        subprocess.run(
            [
                "avr-gcc",
                *avr.AVR_CFLAGS,
                "-I.",
                "-Ikilolib_api",
                f"-DTL_ROLE={role}",
                "-c",
                "-o",
                "/dev/null",
                "beacon.c",
            ],
            cwd=tmp_path / "avr",
            check=True,
        )


def test_fixed_point_bound_matches_its_formula():
    f = _program().fixed
    assert f.qf == 23 and f.eps16 == math.ceil(0.15 * 65536)
    assert f.bound == pytest.approx(f.rho / (0.1 * 0.1))
    assert f.bound < 1e-4


# -- the command line --------------------------------------------------------------------------
def cli(*argv: str) -> int:
    from tlharl.cli import main

    return main(["export", "kilobot", *argv])


def arena_case_base(n: int, seed: int = 0, dim: int = 2) -> CaseBase:
    gen = np.random.default_rng(seed)
    names = ["distance to ball [cm]", "distance to opponent [cm]", "heading [rad]"][:dim]
    return CaseBase(
        gen.uniform(3.3, 10.0, (n, dim)),
        gen.integers(0, 4, n),
        4,
        feature_names=names,
        action_names=arena.ACTION_NAMES,
    )


def test_cli_exports_the_papers_transfer_as_the_experiment_computes_it(tmp_path, capsys):
    from tlharl.envs.resolve import make_env
    from tlharl.experiments.provider_registry import compute_suggestions

    out = tmp_path / "tlhaql"
    opts = ("--provider-option", "source_episodes=200", "--provider-option", "cases=10")
    assert (
        cli("--provider", "casebase-soccer", *opts, "--seed", "4", "--no-build", "--out", str(out))
        == 0
    )
    assert "TLHAQL (10 cases)" in capsys.readouterr().out
    manifest = json.loads((out / "export.json").read_text())
    experiment = compute_suggestions(
        "casebase-soccer",
        make_env("tlharl/KilobotArena-v0"),
        {"source_episodes": 200, "cases": 10},
        4,
        tmp_path / "w",
    )
    assert manifest["heuristic"]["suggested"] == experiment.tolist()
    assert manifest["heuristic"]["cases"] == 10
    assert {p.name for p in out.iterdir()} >= {
        "learner.c",
        "beacon.c",
        "Makefile",
        "tl_config.h",
        "tl_tables.h",
        "tl_learner.c",
        "export.json",
    }


def test_cli_starts_from_a_saved_q_table(tmp_path, capsys):
    from tlharl.files import atomic_file
    from tlharl.learn.qfile import save_q

    kernel = arena.make_kernel()
    q = np.random.default_rng(2).normal(size=(kernel.n_states, 4))
    with atomic_file(tmp_path / "q.npz") as fh:
        save_q(fh, q, {"env": "tlharl/KilobotArena-v0"})
    from tlharl.cbr import save_case_base

    save_case_base(arena_case_base(10), tmp_path / "cb.json")
    assert (
        cli(
            "--casebase",
            str(tmp_path / "cb.json"),
            "--q",
            str(tmp_path / "q.npz"),
            "--threshold",
            "0.5",
            "--no-build",
            "--out",
            str(tmp_path / "e"),
        )
        == 0
    )
    tables = (tmp_path / "e" / "tl_tables.h").read_text()
    assert "tl_q_init" in tables and "tl_case_x" in tables


@pytest.mark.parametrize(
    "make, args, message",
    [
        (lambda p: arena_case_base(10, dim=3), (), "senses only the distances"),
        (lambda p: arena_case_base(3000), (), "flash"),
        (lambda p: soccer_case_base(), ("--action", "pass=jump"), "cannot perform 'jump'"),
        (lambda p: arena_case_base(10), ("--gamma", "1"), "gamma must be < 1"),
        (
            None,
            (
                "-o",
                "bin_edges=[0.033,0.036,0.039,0.042,0.045,0.048,0.051,0.054,"
                "0.057,0.06,0.063,0.066,0.07,0.08,0.1]",
            ),
            "2 KB SRAM",
        ),
        (None, ("--env-option", "bin_edges=[0.033,0.0405,0.1]"), "whole millimetres"),
        (None, ("-o", "step_time=true"), "-o step_time must be a number"),
        (None, ("-o", "step_time=1", "-o", "step_time=2"), "given twice"),
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, make, args, message):
    from tlharl.cbr import save_case_base

    argv = list(args)
    if make is not None:
        save_case_base(make(tmp_path), tmp_path / "cb.json")
        argv += ["--casebase", str(tmp_path / "cb.json")]
    before = set(tmp_path.iterdir())
    assert cli(*argv, "--out", str(tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tlharl: error:") and message in err, err
    assert set(tmp_path.iterdir()) == before  # nothing written, no temporary folder left


@pytest.mark.parametrize("where", ["missing/out", "file", "/proc/tlharl-kilobot"])
def test_cli_unusable_out_is_refused(tmp_path, capsys, where):
    (tmp_path / "file").write_text("x")
    out = where if where.startswith("/") else str(tmp_path / where)
    assert cli("--no-build", "--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tlharl: error:"), err
    assert (tmp_path / "file").read_text() == "x"
    assert not Path(out).is_dir()


@needs_avr
@needs_gcc
@pytest.mark.skipif(
    shutil.which("simavr") is None,
    reason="simavr absent (apt-get install simavr): AVR run not checked",
)
@pytest.mark.parametrize("kind", ["cases+q", "table"])
def test_avr_arithmetic_is_the_host_arithmetic_under_simavr(tmp_path, kind):
    """The ATmega328P build of the learner core computes bit for bit what the host build does."""
    kernel = arena.make_kernel()
    q0 = np.random.default_rng(1).normal(size=(kernel.n_states, 4))
    if kind == "table":
        heur = TableHeuristic(np.random.default_rng(2).integers(-1, 4, kernel.n_states))
        program = KilobotProgram(kernel, CONFIG, heur)
    else:
        program = KilobotProgram(
            kernel, CONFIG, case_heuristic(kernel, soccer_case_base()), q_init=q0
        )
    out = tmp_path / "e"
    write_export(program, out, build=False)
    harness = str(HOST / "avr_harness.c")
    sources = [harness, str(out / "tl_learner.c")]
    subprocess.run([GCC, "-O2", f"-I{out}", "-o", str(tmp_path / "host"), *sources], check=True)
    host = subprocess.run([str(tmp_path / "host")], capture_output=True, text=True, check=True)
    elf = tmp_path / "avr.elf"
    subprocess.run(["avr-gcc", *avr.AVR_CFLAGS, f"-I{out}", "-o", str(elf), *sources], check=True)
    sim = subprocess.run(
        ["simavr", "-m", "atmega328p", "-f", "8000000", str(elf)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    line = [ln for ln in host.stdout.splitlines() if ln.startswith("TLHASH")]
    assert len(line) == 1
    assert line[0] in sim.stdout + sim.stderr, (host.stdout, sim.stdout[-400:], sim.stderr[-400:])


# -- the LED, the generator, the clock, the tick rate, the budgets ------------------------------
@needs_gcc
def test_led_shows_the_documented_colour_in_every_phase_and_blinks_while_relocating(tmp_path):
    """Sampled at every kilo_tick over a whole episode with goals: each phase shows only its
    documented colours, and every relocation blinks bright and dim yellow."""
    options = {"step_reward": -0.05}
    program = _program(arena.make_kernel(**options))
    write_export(program, tmp_path / "e", build=False)
    robot = Robot(host_build(tmp_path / "e"), program, 11)
    res = run_episode(robot, program, 11, options)
    names = {v: k for k, v in LED.items()}
    seen = {p: {names.get(c, f"RGB {c}") for c in cols} for p, cols in robot.seen.items()}
    print("LED per phase:", seen, f"({len(robot.relocations)} relocations)")
    assert seen == DOCUMENTED
    assert len(robot.relocations) == res["goals"] >= 1
    for colours in robot.relocations:  # 1 s = 31 ticks of waiting: both halves of a blink
        assert colours == {LED["yellow"], LED["dim yellow"]}


@needs_gcc
def test_robot_generator_explores_with_probability_epsilon(exported, tmp_path):
    """4,194,304 choices of the learner's own generator explore at a rate within 1e-3 of
    epsilon (standard error 1.7e-4); two bytes of kilolib's rand_soft would not."""
    program, out = exported
    folder = tmp_path / "b"
    shutil.copytree(out, folder)
    robot = Robot(host_build(folder), program, 1)
    n, eps = 1 << 22, program.config.epsilon
    for seed in (1, 0xDEADBEEF, 0):  # 0: the generator's fixed non-zero start
        rate = robot.lib.probe_explorations(seed, n) / n
        assert abs(rate - eps) < 1e-3, (seed, rate)
    soft = kilolib_rand_soft()
    pairs = [(next(soft) << 8) | next(soft) for _ in range(55_552)]  # its whole period
    assert len(set(pairs)) == 15_824
    soft_rate = sum(r < program.fixed.eps16 for r in pairs) / len(pairs)
    assert soft_rate == pytest.approx(0.1524, abs=1e-4) and abs(soft_rate - eps) > 1e-3


@needs_avr
def test_kilo_ticks_is_read_with_interrupts_off(exported, tmp_path):
    """Every load of a kilo_ticks byte in the AVR learner sits between cli and the restore of
    SREG (kilolib's clock interrupt changes the 4 bytes)."""
    _, out = exported
    obj = tmp_path / "learner.o"
    subprocess.run(
        ["avr-gcc", *avr.AVR_CFLAGS, "-I.", "-Ikilolib_api", "-c", "-o", str(obj), "learner.c"],
        cwd=out,
        check=True,
    )
    dump = subprocess.run(
        ["avr-objdump", "-d", "-r", str(obj)], capture_output=True, text=True, check=True
    ).stdout
    masked, loads = False, 0
    for line in dump.splitlines():
        if re.search(r"\tcli\b", line):
            masked = True
        elif re.search(r"\tout\t0x3f|\tsei\b", line) or re.match(r"^[0-9a-f]+ <", line):
            masked = False
        elif "R_AVR_16\tkilo_ticks" in line:
            loads += 1
            assert masked, f"kilo_ticks read with interrupts on: {line.strip()}"
    assert loads >= 8  # at least two 4-byte reads (loop, setup)


@needs_gcc
def test_distance_is_estimated_in_loop_not_in_the_receive_interrupt(exported, tmp_path):
    """kilolib calls the receive callback from an interrupt; estimate_distance (soft floating
    point, 0.2-0.6 ms) runs in loop(), the callback only copies the measurement."""
    program, out = exported
    folder = tmp_path / "b"
    shutil.copytree(out, folder)
    robot = Robot(host_build(folder), program, 1)
    for _ in range(5):
        robot.hear((40, 60))
    assert robot.u32("host_estimates") == 0
    robot.tick_until(lambda: robot.phase() == 1)  # the listening step ends: readings taken
    assert robot.u32("host_estimates") == 2 and robot.u32("host_estimates_in_rx") == 0
    assert robot.lib.probe_state() == bins_of(program, (40, 60))


def test_step_and_turn_ticks_use_kilolibs_clock_rate(tmp_path):
    """8 MHz / 1024 / 256 = 30.52 ticks/s: 1 s is 31 ticks, 2 s is 61 (32/64 at 32 ticks/s)."""
    from tlharl.export.kilobot import TICKS_PER_SECOND

    assert TICKS_PER_SECOND == pytest.approx(30.517578125)
    assert _program().ticks == [31, 31, 31, 31]
    slow = _program(arena.make_kernel(step_time=2.0, turn_speed_deg=22.5))
    assert slow.ticks == [61, 61, 61, 61]
    assert _program(relocate_s=10.0).relocate_ticks == 305
    program = _program()
    write_export(program, tmp_path / "e", build=False)
    manifest = json.loads((tmp_path / "e" / "export.json").read_text())
    assert manifest["arena"]["ticks_per_second"] == 30.517578125
    assert "8 MHz / 1024 / 256" in manifest["arena"]["ticks_per_second_source"]
    sizes = manifest["sizes"]
    assert sizes["kilolib_flash_budget"] == 6800
    assert sizes["kilolib_flash_measured"] == {"-O3": 6800, "-Os": 5566}
    assert "-O3" in sizes["kilolib_flash_budget_build"]
    assert sizes["flash_free"] == avr.FLASH_BYTES - 6800 - (sizes["text"] + sizes["data"])


@needs_avr
@pytest.mark.parametrize("out", ["fw", "sub/fw", "../elsewhere/fw", "ABS"])
def test_relative_and_absolute_out_build_from_any_folder(tmp_path, monkeypatch, capsys, out):
    """With avr-gcc installed, --out relative to the working folder (or absolute) works."""
    (tmp_path / "cwd" / "sub").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    target = str(tmp_path / "abs" / "fw") if out == "ABS" else out
    if out == "ABS":
        (tmp_path / "abs").mkdir()
    assert cli("--out", target) == 0, capsys.readouterr().err
    manifest = json.loads((Path(target) / "export.json").read_text())
    assert manifest["sizes"]["measured"] is True
    assert manifest["sizes"]["data_plus_bss"] <= 1536
    assert not (Path(target) / "build").exists()
    leftovers = [p.name for p in Path(target).parent.iterdir() if p.name.startswith(".tmp")]
    assert leftovers == []


@needs_avr
def test_build_failure_names_the_linker_or_compiler_problem(exported, tmp_path):
    """The first line that names the problem, not gcc's 'ld returned 1 exit status'."""
    _, out = exported
    folder = tmp_path / "b"
    shutil.copytree(out, folder)
    (folder / "build" / "learner_own.elf").mkdir(parents=True)  # ld cannot write there
    with pytest.raises(ConfigError, match=r"cannot open output file build/learner_own\.elf"):
        avr.build_own(folder)
    shutil.rmtree(folder / "build")
    src = folder / "tl_learner.c"
    src.write_text(src.read_text().replace("uint8_t tl_bin(", "uint8_t tl_bin(int zz zz, "))
    with pytest.raises(ConfigError, match=r"tl_learner\.c:\d+:\d+: error: "):
        avr.build_own(folder)


def test_first_problem_skips_summary_lines():
    text = (
        "learner.c: In function 'loop':\n"
        "/usr/bin/avr-ld: cannot open output file x.elf: Is a directory\n"
        "collect2: error: ld returned 1 exit status\n"
    )
    assert avr.first_problem(text).startswith("/usr/bin/avr-ld: cannot open output file x.elf")
    assert avr.first_problem("collect2: error: ld returned 1 exit status\n").startswith("collect2")
    assert avr.first_problem("") == "(no output)"


KILOLIB = os.environ.get("TLHARL_KILOLIB")


@needs_avr
@pytest.mark.skipif(
    not KILOLIB,
    reason="TLHARL_KILOLIB=<a kilolib checkout> is unset: kilolib's share is not re-measured",
)
def test_real_kilolib_links_without_warning_and_fits_its_budget(exported, tmp_path):
    """The export's Makefile against kilolib itself (acornejo/kilolib), built -O3 and -Os."""
    program, out = exported
    own = write_export(program, tmp_path / "own").sizes
    for opt, budget in avr.KILOLIB_FLASH_MEASURED.items():
        lib = tmp_path / f"kilolib{opt}"
        shutil.copytree(KILOLIB, lib, ignore=shutil.ignore_patterns("build", "*.o", ".git"))
        flags = (
            f"-mmcu=atmega328p -Wall -gdwarf-2 {opt} -funsigned-char -funsigned-bitfields "
            "-fpack-struct -fshort-enums -DF_CPU=8000000"
        )
        subprocess.run(
            ["make", "build/kilolib.a", f"CFLAGS={flags}"], cwd=lib, check=True, capture_output=True
        )
        fw = tmp_path / f"fw{opt}"
        shutil.copytree(out, fw)
        made = subprocess.run(
            ["make", f"KILOLIB={lib}"], cwd=fw, capture_output=True, text=True, check=True
        )
        assert "warning" not in made.stderr, made.stderr
        s = avr.read_sizes(fw / "build" / "learner.elf")
        print(
            f"kilolib {opt}: learner {s.flash} B flash, {s.ram} B SRAM; kilolib adds "
            f"{s.flash - own.flash} B flash (budget {budget}), {s.ram - own.ram} B SRAM"
        )
        assert s.flash - own.flash <= budget
        assert s.ram - own.ram <= avr.KILOLIB_SRAM_BUDGET
        assert s.ram + avr.STACK_RESERVE <= avr.SRAM_BYTES
