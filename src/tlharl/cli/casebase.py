"""``tlharl casebase``: build a case base from a saved Q table, apply one to an env, show one.

::

    tlharl casebase build Q.npz --cases N [--env ENV] [-o KEY=VALUE ...] [--seed S]
                          [--strategy random|visited|all] --out CB.json|CB.npz
    tlharl casebase suggest CB.json --env ENV [-o KEY=VALUE ...] [--mapping MAP.json]
                            [--threshold T] --out S.npz
    tlharl casebase show CB.json [--limit N] [--plot FILE.png]

``Q.npz`` is what ``tlharl learn --save`` writes: an array ``q`` of shape
``(n_states, n_actions)`` (float64) plus metadata (:mod:`tlharl.learn.qfile`);
``build`` takes the environment id and options from that metadata (an
explicit ``--env`` / ``-o`` that disagrees with it is refused). An optional
``q0`` scalar is used for the ``visited`` strategy; ``visits``, the counts of
each (state, action) that ``tlharl learn`` saves, makes best and worst actions
be judged among the tried ones (per-state counts are accepted too).
``suggest`` writes ``S.npz`` with the int64 array ``suggested`` (one action
per state of ENV, −1 for none) that ``tlharl learn ENV --algo haql
--suggestions S.npz`` reads; ``MAP.json`` is a mapping file
(:mod:`tlharl.transfer.generic`). ``suggest`` also follows the suggestions
from the env's starts (reset seeds 0 .. ``--rollout-seeds`` − 1) and prints
where they lead: the goal, a loop (its states), a termination without the
goal, a state without a suggestion, or the step cap
(:mod:`tlharl.transfer.rollout`); the lines are kept in ``meta``. Files are read with
``np.load(allow_pickle=False)`` / JSON, never executed; handlers raise
:mod:`tlharl.errors` exceptions on bad input, which the main command turns
into one line and exit code 2.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from tlharl.cli.options import add_env_options, env_options, output_path
from tlharl.errors import ConfigError
from tlharl.learn.qfile import read_q_arrays, read_q_meta

_PLOT_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def add_parser(subparsers: Any) -> None:
    """Register ``casebase build``, ``suggest`` and ``show`` (handlers in ``handler``)."""
    parser = subparsers.add_parser(
        "casebase",
        help="build a case base from a Q table, apply one to an env, or show one",
        description="Case bases (Bianchi et al. 2017, Algorithm 3, steps 2 and 3).",
    )
    sub = parser.add_subparsers(dest="casebase_command", metavar="{build,suggest,show}")
    sub.required = True

    build = sub.add_parser("build", help="build a case base from a saved Q table")
    build.add_argument("q_file", metavar="Q.npz", help="Q table saved by `tlharl learn --save`")
    build.add_argument(
        "--env",
        default=None,
        help="environment id the Q table was learned on (default: from Q.npz)",
    )
    add_env_options(build)
    build.add_argument("--cases", type=int, default=None, help="number of cases N")
    build.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    build.add_argument(
        "--strategy",
        choices=("random", "visited", "all"),
        default="random",
        help="which states hold cases (default random)",
    )
    build.add_argument("--out", required=True, help="output file, .json or .npz")
    build.set_defaults(handler=run_build)

    suggest = sub.add_parser(
        "suggest", help="apply a case base to an env: the suggestion table of `learn --suggestions`"
    )
    suggest.add_argument("case_base", metavar="CB.json", help="case base file (.json or .npz)")
    suggest.add_argument("--env", required=True, help="target environment id")
    add_env_options(suggest)
    suggest.add_argument(
        "--mapping",
        metavar="MAP.json",
        default=None,
        help="mapping file: state_mapping and action_mapping as JSON (default: identity)",
    )
    suggest.add_argument(
        "--threshold",
        type=float,
        default=0.0,
        help="similarity threshold in [0, 1] (default 0: the nearest case); "
        "a case is reused within distance 1/T - 1 in the case base's feature "
        "units (0.8: 0.25)",
    )
    suggest.add_argument(
        "--categorical",
        action="append",
        default=[],
        metavar="FEATURE",
        help="a case-base feature compared by exact match, not by distance "
        "(repeatable; e.g. Taxi's 'passenger location', 'destination')",
    )
    suggest.add_argument("--out", required=True, metavar="S.npz", help="output file, .npz")
    suggest.add_argument(
        "--rollout-seeds",
        type=int,
        default=5,
        metavar="N",
        help="follow the suggestions from the starts of reset seeds 0..N-1 "
        "and print where they lead (default 5; 0: no rollout)",
    )
    suggest.set_defaults(handler=run_suggest)

    show = sub.add_parser("show", help="print the cases as a table, optionally plot them")
    show.add_argument("case_base", metavar="CB.json", help="case base file (.json or .npz)")
    show.add_argument("--limit", type=int, default=None, help="print at most N cases")
    show.add_argument(
        "--plot", default=None, metavar="FILE.png", help="draw the cases in problem space"
    )
    show.set_defaults(handler=run_show)


# -- helpers ----------------------------------------------------------------------------------
def _optional_scalar(arrays: dict[str, np.ndarray], key: str) -> float | None:
    v = arrays.get(key)
    if v is None or v.shape != () or v.dtype.kind not in "fiu" or not np.isfinite(v):
        return None
    return float(v)


def source_env(
    q_file: str, meta: dict[str, Any], env_id: str | None, options: dict[str, Any] | None
) -> tuple[str, dict[str, Any]]:
    """The env id and options a Q table was learned on: its metadata, or the explicit ones.

    Raises:
        ConfigError: no id anywhere, or an explicit id / options that disagree with the file's.
    """
    stored_id, stored_options = meta.get("env"), meta.get("env_options")
    if env_id is not None and stored_id is not None and env_id != stored_id:
        raise ConfigError(f"--env {env_id} disagrees with {q_file}, learned on {stored_id}")
    if options is not None and isinstance(stored_options, dict) and options != stored_options:
        raise ConfigError(
            f"-o options {options} disagree with {q_file}'s environment options {stored_options}"
        )
    named_id, named_options = env_id is not None, options is not None
    env_id = env_id or stored_id
    if not isinstance(env_id, str):
        raise ConfigError(f"{q_file} does not name its environment; give --env ENV")
    if options is None:
        options = stored_options if isinstance(stored_options, dict) else {}
    # a name read from the file is never imported (docs/security.md): the module of a
    # stored 'module:Id' or features = 'module:function' runs only when the user names it
    features = options.get("features")
    stored_code = [
        (what, ref)
        for what, ref, named in (
            ("environment", env_id, named_id),
            ("features option", features if isinstance(features, str) else "", named_options),
        )
        if ":" in ref and not named
    ]
    if stored_code:
        what, ref = stored_code[0]
        raise ConfigError(
            f"{q_file} names its {what} {ref!r}, which would import the module "
            f"{ref.partition(':')[0]!r}; a name read from a file is never imported: give "
            + ("--env ENV" if what == "environment" else "-o features=module:function")
            + " yourself to run that code"
        )
    return env_id, dict(options)


# -- handlers ---------------------------------------------------------------------------------
def run_build(args: argparse.Namespace) -> int:
    """``casebase build``: Q table + environment → case base file."""
    from tlharl.cbr import build_case_base, save_case_base
    from tlharl.cbr.io import case_base_suffix
    from tlharl.envs.describe import action_names
    from tlharl.envs.resolve import discrete_sizes, kernel_of, make_env, state_features

    out = Path(args.out)
    case_base_suffix(out)  # reject a bad output name before any work
    if args.cases is None and args.strategy != "all":
        raise ConfigError("--cases N is required unless --strategy all")
    meta = read_q_meta(args.q_file)  # the metadata alone: which env, hence which sizes
    env_id, options = source_env(args.q_file, meta, args.env, env_options(args.env_option))
    env = make_env(env_id, **options)
    n_states, n_actions = discrete_sizes(env)
    # q and visits are checked against the env's sizes from the headers, before any read
    arrays = read_q_arrays(args.q_file, n_states, n_actions, context=f"{env_id} needs")
    q = arrays["q"]
    visits = arrays.get("visits")
    tried = None
    if visits is not None and visits.shape == (n_states, n_actions):
        tried, visits = visits, visits.sum(axis=1)  # per (state, action), from tlharl learn
    elif visits is not None and visits.shape != (n_states,):
        visits = None
    q0 = _optional_scalar(arrays, "q0")
    features = state_features(env)
    kernel = kernel_of(env)
    cb = build_case_base(
        q,
        features,
        args.cases,
        seed=args.seed,
        strategy=args.strategy,
        visited=visits,
        tried=tried,
        q0=0.0 if q0 is None else q0,
        feature_names=features.names,
        action_names=kernel.action_names if kernel is not None else action_names(env),
        metadata={
            "source_env": kernel.name if kernel is not None else env_id,
            "source_env_id": env_id,
            "source_env_options": json.dumps(options, sort_keys=True),
            "q_file": Path(args.q_file).name,
        },
    )
    save_case_base(cb, out)
    print(f"wrote {out}: {len(cb)} cases over {cb.dim} features ({', '.join(cb.feature_names)})")
    return 0


def run_suggest(args: argparse.Namespace) -> int:
    """``casebase suggest``: case base + target env (+ mapping) → suggestion table."""
    from tlharl.cbr import Similarity, load_case_base
    from tlharl.envs.resolve import make_env
    from tlharl.files import atomic_file
    from tlharl.transfer.generic import load_mapping, suggest_for_env
    from tlharl.transfer.rollout import report_lines

    target = output_path(args.out, (".npz",))
    if not 0 <= args.rollout_seeds <= 1000:
        raise ConfigError(
            f"--rollout-seeds must be an integer in [0, 1000], got {args.rollout_seeds}"
        )
    cb = load_case_base(args.case_base)
    states, actions = load_mapping(args.mapping) if args.mapping else (None, None)
    options = env_options(args.env_option) or {}
    env = make_env(args.env, **options)
    similarity = Similarity(args.threshold, categorical=_feature_indices(cb, args.categorical))
    found = suggest_for_env(cb, env, states, actions, similarity=similarity)
    meta = {
        "case_base": Path(args.case_base).name,
        "env": args.env,
        "env_options": options,
        "mapping": None if args.mapping is None else Path(args.mapping).name,
        "threshold": args.threshold,
        "coverage": found.coverage,
    }
    if args.categorical:
        meta["categorical"] = list(args.categorical)
    lines = report_lines(env, found.suggested, args.rollout_seeds) if args.rollout_seeds else []
    if lines:
        meta["rollout"] = lines
    with atomic_file(target) as handle:
        np.savez_compressed(
            handle,
            suggested=found.suggested,
            case=found.case,
            similarity=found.similarity,
            meta=np.array(json.dumps(meta)),
        )
    print(
        f"wrote {target}: suggestions for {int(np.count_nonzero(found.suggested >= 0))} of "
        f"{found.suggested.size} states of {args.env} (coverage {found.coverage:.3f})"
    )
    for i, line in enumerate(lines):
        print(("rollout: " if i == 0 else "  ") + line)
    return 0


def _feature_indices(cb: Any, names: list[str]) -> list[int]:
    """The indices of the case base's features ``names`` (one-line error for another)."""
    known = list(cb.feature_names)
    for name in names:
        if name not in known:
            raise ConfigError(
                f"--categorical {name!r} is not a feature of the case base; "
                f"accepted: {', '.join(known)}"
            )
    return [known.index(name) for name in dict.fromkeys(names)]


def format_table(cb: Any, limit: int | None = None) -> str:
    """The cases as a fixed-width text table."""
    names = [
        n + (f" [{u}]" if u else "")
        for n, u in zip(cb.feature_names, cb.feature_units, strict=True)
    ]
    header = ["case", *names, "action"]
    if cb.source_states is not None:
        header.append("source state")
    rows = []
    n = len(cb) if limit is None else min(limit, len(cb))
    for i in range(n):
        row = [str(i), *(f"{v:.6g}" for v in cb.problems[i]), cb.action_label(int(cb.actions[i]))]
        if cb.source_states is not None:
            row.append(str(int(cb.source_states[i])))
        rows.append(row)
    widths = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    if n < len(cb):
        lines.append(f"... {len(cb) - n} more cases")
    return "\n".join(lines)


def map_axes(names: tuple[str, ...]) -> tuple[int, int | None, bool]:
    """Which features a plot puts on its x and y axes, and whether y runs downwards.

    A map's orientation where the names say it: ``column`` across and ``row`` down (row 0
    at the top, as a map is printed), or ``x`` across and ``y`` up; else the first two
    features."""
    bare = [n.lower() for n in names]

    def find(*words: str) -> int | None:
        return next((i for i, n in enumerate(bare) if any(n.endswith(w) for w in words)), None)

    row, column = find("row"), find("column", "col")
    if row is not None and column is not None:
        return column, row, True
    x, y = find("x"), find("y")
    if x is not None and y is not None:
        return x, y, False
    return 0, (1 if len(names) > 1 else None), False


def plot_case_base(cb: Any, path: str | Path) -> Path:
    """Draw the cases in problem space (two features, a map's orientation where the names
    say it) coloured by action; atomic write.

    Raises:
        ConfigError: the file name does not end in .png, .svg or .pdf.
    """
    from tlharl.cbr.io import atomic_write

    path = Path(path)
    fmt = _PLOT_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ConfigError(f"--plot file must end in {', '.join(_PLOT_FORMATS)}, got {path.name!r}")
    fig = case_base_figure(cb)
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=100, bbox_inches="tight")
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    data = buf.getvalue()
    atomic_write(path, lambda f: f.write(data), binary=True)
    return path


def case_base_figure(cb: Any) -> Any:
    """The figure of :func:`plot_case_base` (the caller closes it): the cases at their
    features in map orientation (:func:`map_axes`), coloured by their action's name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [
        n + (f" [{u}]" if u else "")
        for n, u in zip(cb.feature_names, cb.feature_units, strict=True)
    ]
    ix, iy, flip = map_axes(cb.feature_names)
    p = cb.problems
    x = p[:, ix]
    y = p[:, iy] if iy is not None else np.zeros(len(cb))
    fig, ax = plt.subplots(figsize=(6, 5))
    cmap = plt.get_cmap("tab10" if cb.n_actions <= 10 else "tab20")
    for a in np.unique(cb.actions).tolist():  # the actions the cases hold, not n_actions
        sel = cb.actions == a
        ax.scatter(x[sel], y[sel], s=30, color=cmap(a % cmap.N), label=cb.action_label(a))
    ax.set_xlabel(labels[ix])
    ax.set_ylabel(labels[iy] if iy is not None else "")
    if flip:  # a map: row 0 at the top
        ax.invert_yaxis()
    title = f"{len(cb)} cases"
    if cb.dim > 2:
        title += f" (2 of {cb.dim} features)"
    ax.set_title(title)
    ax.legend(title="action", fontsize="small")
    return fig


def run_show(args: argparse.Namespace) -> int:
    """``casebase show``: print the cases, optionally plot them."""
    from tlharl.cbr import load_case_base

    if args.limit is not None and args.limit < 0:
        raise ConfigError(f"--limit must be >= 0, got {args.limit}")
    if args.plot is not None and Path(args.plot).suffix.lower() not in _PLOT_FORMATS:
        raise ConfigError(f"--plot file must end in {', '.join(_PLOT_FORMATS)}, got {args.plot!r}")
    cb = load_case_base(args.case_base)
    meta = cb.metadata
    extra = ", ".join(f"{k}={v}" for k, v in sorted(meta.items()))
    print(f"{args.case_base}: {len(cb)} cases, {cb.dim} features, {cb.n_actions} actions")
    if extra:
        print(f"metadata: {extra}")
    print(format_table(cb, args.limit))
    if args.plot is not None:
        plot_case_base(cb, args.plot)
        print(f"wrote {args.plot}")
    return 0
