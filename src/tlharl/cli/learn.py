"""``tlharl learn ENV --algo ... --save FILE.npz``: one training session on any discrete env.

tlharl's own environments run in the compiled engine; any other Gymnasium
environment with ``Discrete`` spaces runs in the Python loop (same
semantics). The saved ``.npz`` holds ``q`` and the run's metadata
(:mod:`tlharl.learn.qfile`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from tlharl import __version__
from tlharl.cli.options import add_env_options, env_options, output_path
from tlharl.errors import ConfigError, FileFormatError
from tlharl.learn.config import (
    ALGORITHMS,
    PARAMETER_CHOICES,
    LearnerConfig,
    parameter_defaults,
    parameter_help,
)
from tlharl.validate import integer

# Numba, Gymnasium, tqdm and the engine are imported in run(), not here: --help stays quick.

#: LearnerConfig field -> flag type of the numeric parameters (derived from the config's table).
_NUMERIC = {
    name: float if isinstance(default, float) else int
    for name, default in parameter_defaults().items()
    if name not in PARAMETER_CHOICES
}


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "learn",
        help="learn one environment with a tabular learner and save its Q table",
        description="Learn any Gymnasium environment with Discrete spaces (tlharl/* ids run "
        "compiled) and save the Q table as .npz (array q, shape (n_states, n_actions)).",
    )
    p.add_argument("env", metavar="ENV", help="Gymnasium id, e.g. FrozenLake-v1, tlharl/Acrobot-v0")
    p.add_argument(
        "--algo",
        choices=tuple(ALGORITHMS),
        default="q",
        help="learner: "
        + ", ".join(f"{name} ({info.paper_name})" for name, info in ALGORITHMS.items())
        + " (default q)",
    )
    p.add_argument(
        "--episodes", type=int, default=1000, help="episodes, at most 10000000 (default 1000)"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="session seed (default 0); with "
        "--sessions, the base seed: session i uses tlharl.rng.session_seed(seed, i), "
        "as the runner does",
    )
    p.add_argument(
        "--sessions",
        type=int,
        default=None,
        metavar="N",
        help="N independent sessions (at most 100000, and their metrics must fit in "
        "memory); the file then holds each metric per session and episode (shape "
        "(N, episodes)) and session 0's Q table",
    )
    helps, defaults = parameter_help(), parameter_defaults()
    for name, kind in _NUMERIC.items():
        flag = "--" + name.replace("_", "-")
        p.add_argument(
            flag,
            dest=name,
            type=kind,
            default=None,
            help=f"{helps[name]} (default {_shown(defaults[name])})".replace("%", "%%"),
        )
    for name, choices in PARAMETER_CHOICES.items():
        p.add_argument(
            "--" + name.replace("_", "-"),
            dest=name,
            choices=choices,
            default=None,
            help=f"{helps[name]} (default {defaults[name]})".replace("%", "%%"),
        )
    p.add_argument(
        "--suggestions",
        metavar="FILE.npz",
        default=None,
        help="heuristic for haql/haqlambda, reused policy for pi_reuse, past policies for prql: "
        ".npz with int array 'suggested' (one action per state, -1 for none; for prql one row "
        "per past policy, shape (n, states), or one table)",
    )
    add_env_options(p)
    p.add_argument("--save", metavar="FILE.npz", required=True, help="where to write the Q table")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def _shown(default: Any) -> str:
    """A default as the help shows it (``None``: the environment's own)."""
    return "the environment's" if default is None else f"{default:g}"


def _config(args: argparse.Namespace) -> LearnerConfig:
    values = {"algo": args.algo}
    for name in (*_NUMERIC, *PARAMETER_CHOICES):
        value = getattr(args, name)
        if value is not None:
            values[name] = value
    return LearnerConfig(**values)


def _load_suggestions(path: str | None, n_states: int, library: bool = False) -> Any:
    """The suggestion table of ``--suggestions`` (``library``: PRQL's past policies, one table
    or one row per past policy)."""
    from tlharl.files import read_npz

    if path is None:
        return None
    # the shape is checked from the file's header, before any data is read
    shapes = [(n_states,), (None, n_states)] if library else [(n_states,)]
    arrays = read_npz(path, {"suggested": shapes}, context="the environment needs")
    if "suggested" not in arrays:
        raise FileFormatError(f"{path}: no integer array 'suggested'")
    return arrays["suggested"]


def _episode_limit(config: LearnerConfig, options: dict) -> LearnerConfig:
    """The compiled loop meets Gymnasium's TimeLimit (``-o max_episode_steps=N``) as max_steps."""
    limit = options.get("max_episode_steps")
    if limit is None:
        return config
    from tlharl.envs.base import MAX_EPISODE_STEPS

    limit = integer("max_episode_steps", limit, low=1, high=MAX_EPISODE_STEPS)
    if config.max_steps is not None:
        limit = min(limit, config.max_steps)
    return LearnerConfig(**{**config.to_dict(), "max_steps": limit})


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from tlharl.envs.resolve import discrete_sizes, kernel_of, make_env
    from tlharl.experiments.sections import MAX_EPISODES, MAX_SESSIONS
    from tlharl.files import atomic_file
    from tlharl.learn.qfile import save_q
    from tlharl.learn.session import Session
    from tlharl.rng import session_seed

    config = _config(args)
    if not 1 <= args.episodes <= MAX_EPISODES:
        raise ConfigError(f"--episodes must be in [1, {MAX_EPISODES}], got {args.episodes}")
    if args.sessions is not None and not 1 <= args.sessions <= MAX_SESSIONS:
        raise ConfigError(f"--sessions must be in [1, {MAX_SESSIONS}], got {args.sessions}")
    if not 0 <= args.seed < 2**63:
        raise ConfigError(f"--seed must be in [0, 2**63 - 1], got {args.seed}")
    target = output_path(args.save, (".npz",))
    options = env_options(args.env_option) or {}
    limited = _episode_limit(config, options)
    env = make_env(args.env, **options)
    kernel = kernel_of(env)
    if kernel is not None:
        config = limited
    n_states, n_actions = (
        (kernel.n_states, kernel.n_actions) if kernel is not None else discrete_sizes(env)
    )
    suggested = _load_suggestions(args.suggestions, int(n_states), config.algo == "prql")
    if config.uses_heuristic and suggested is None:
        sys.stderr.write(
            f"tlharl: note: {config.algo} without --suggestions runs as plain "
            "ε-greedy (no state has a suggestion)\n"
        )
    if args.sessions is not None:
        _check_sessions_fit(args, config, n_states, n_actions)
    seeds = (
        [args.seed]
        if args.sessions is None
        else [session_seed(args.seed, i) for i in range(args.sessions)]
    )
    compile_s = 0.0
    if kernel is not None:
        # says "compiling..." when the disk cache cannot help; every session reuses the loop
        compile_s = Session(kernel, config, seeds[0], suggested).compile()
    bar = tqdm(
        total=args.episodes * len(seeds), unit="ep", disable=args.no_progress, file=sys.stderr
    )
    start = time.perf_counter()
    with bar:  # session 0 whole (its Q table is saved), the others' metrics only
        result = _one_session(env, kernel, config, seeds[0], args.episodes, suggested, bar)
        per_session = [result.metrics]
        for seed in seeds[1:]:
            per_session.append(
                _one_session(env, kernel, config, seed, args.episodes, suggested, bar).metrics
            )
    seconds = time.perf_counter() - start
    meta = {
        "env": args.env,
        "env_options": options,
        "config": config.to_dict(),
        "episodes": args.episodes,
        "seed": args.seed,
        "engine": "compiled" if kernel is not None else "python",
        "tlharl_version": __version__,
    }
    metrics = result.metrics
    if args.sessions is not None:
        meta.update(sessions=args.sessions, session_seeds=seeds, q_session=0)
        metrics = {k: np.stack([m[k] for m in per_session]) for k in result.metrics}
    with atomic_file(target) as handle:
        save_q(handle, result.q, meta, metrics, visits=result.visits)
    _summary(args, config, metrics, result.q.shape, seconds, target, compile_s)
    return 0


def _check_sessions_fit(
    args: argparse.Namespace, config: LearnerConfig, n_states: int, n_actions: int
) -> None:
    """Refuse (MemoryLimitError, one line) before anything runs ``--sessions`` whose metrics
    (kept for every session and episode, then saved) would not fit in memory
    (:func:`tlharl.learn.memory.session_bytes`; ``$TLHARL_MEMORY_LIMIT``, else available)."""
    from tlharl.errors import MemoryLimitError
    from tlharl.learn.memory import available_bytes, session_bytes, size_text

    need = session_bytes(
        n_states, n_actions, config.uses_traces, True, args.episodes, args.sessions
    )
    limit = available_bytes()
    if limit is not None and need > limit:
        raise MemoryLimitError(
            f"--sessions {args.sessions} x --episodes {args.episodes}: the metrics of every "
            f"session and episode need about {size_text(need)}, more than the "
            f"{size_text(limit)} available (TLHARL_MEMORY_LIMIT); use fewer sessions "
            "or episodes"
        )


def _one_session(
    env: Any, kernel: Any, config: LearnerConfig, seed: int, episodes: int, suggested: Any, bar: Any
) -> Any:
    """One session of ``episodes`` episodes: the compiled loop on a kernel, else the Python
    loop (identical results for the same seed)."""
    import numpy as np

    from tlharl.envs.resolve import event_rule, goal_rule
    from tlharl.learn.python_loop import run_session_gym
    from tlharl.learn.session import Session, SessionResult

    if kernel is None:
        return run_session_gym(
            env,
            config,
            seed,
            episodes,
            suggested,
            progress=bar.update,
            goal=goal_rule(env),
            event=event_rule(env),
        )
    session = Session(kernel, config, seed, suggested)
    block = max(1, episodes // 50)
    parts, done = [], 0
    while done < episodes:
        n = min(block, episodes - done)
        parts.append(session.run(n))
        done += n
        bar.update(n)
    return SessionResult(
        metrics={k: np.concatenate([p[k] for p in parts]) for k in parts[0]},
        q=session.q,
        seed=seed,
        visits=session.visits,
    )


def _summary(
    args, config, metrics, q_shape, seconds: float, target: Path, compile_s: float = 0.0
) -> None:
    tail = max(1, metrics["return"].shape[-1] // 10)
    steps = int(metrics["steps"].sum())
    lines = [
        f"env            {args.env}",
        f"learner        {config.algo} (alpha {config.alpha:g}, gamma {config.gamma:g}, "
        f"epsilon {config.epsilon:g}"
        + (f", lambda {config.lam:g}" if config.uses_traces else "")
        + ")",
        f"episodes       {args.episodes}"
        + (f" x {args.sessions} sessions" if args.sessions is not None else "")
        + f" ({steps} steps in {seconds:.2f} s, "
        f"{steps / max(seconds, 1e-9):,.0f} steps/s"
        + (f"; compiling or loading the loop {compile_s:.2f} s apart" if compile_s else "")
        + ")",
        f"last 10 %      mean return {metrics['return'][..., -tail:].mean():.4g}, "
        f"mean steps {metrics['steps'][..., -tail:].mean():.1f}, "
        f"goals/episode {metrics['goals'][..., -tail:].mean():.3g}"
        + (
            f", events/episode {metrics['events'][..., -tail:].mean():.3g}"
            if "events" in metrics and metrics["events"].any()
            else ""
        )
        + (f" (over {args.sessions} sessions)" if args.sessions is not None else ""),
        f"saved          {target} (q: {q_shape[0]} states x {q_shape[1]} actions)",
    ]
    print("\n".join(lines))
