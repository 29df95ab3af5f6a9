"""Case features and the goal flag of Gymnasium environments that have no tlharl kernel.

A case (Bianchi et al. 2017, Sect. 3, Eq. 9) stores a problem description:
a vector of features of the state. tlharl's kernels bring their own
``features`` map; for any other env with ``Discrete`` observations the
features of state indices come from, in this order:

1. the env option ``features = "module:function"``: ``function(states)`` or
   ``function(states, env)`` receives an ``int64`` array of state indices
   (and the env, e.g. to read its size) and returns a mapping
   ``{"name [unit]": column, ...}`` of equally long float columns (the
   unit in brackets may be omitted);
2. a built-in decoder: FrozenLake and CliffWalking give ``row [cell]`` and
   ``column [cell]``; Taxi gives its ``decode`` (taxi row and column,
   passenger location, destination);
3. the state index itself, ``state [index]``.

The ``goals`` metric counts, per episode, the transitions the rule named by
the env option ``goal`` accepts (:data:`GOAL_RULES`). The default is
``"auto"`` (``info["goal"]`` when the env reports it, else a termination not
flagged ``info["failure"]``), except FrozenLake (``"positive"``: its holes
terminate with reward 0, its goal with reward 1), CliffWalking and Taxi
(``"terminated"``: they terminate only at the goal / on a delivery).

The ``events`` metric counts the transitions the env option ``events`` names
(:func:`event_rule`): ``"info"`` (default: ``info["event"]`` is true),
``"info:KEY"`` (``info[KEY]`` is true) or ``"reward:R"`` (the reward equals
``R``: Taxi's illegal pick-ups and drop-offs are ``"reward:-10"``,
CliffWalking's falls ``"reward:-100"``).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from tlharl.errors import EnvironmentSpecError
from tlharl.references import import_named

#: ``rule(reward, terminated, info) -> bool``: whether a transition reached the goal.
GoalRule = Callable[[float, bool, dict], bool]


def _auto(reward: float, terminated: bool, info: dict) -> bool:
    if "goal" in info:
        return bool(info["goal"])
    return bool(terminated) and not info.get("failure", False)


#: The values of the ``goal`` option and what each counts as a goal.
GOAL_RULES: dict[str, GoalRule] = {
    "auto": _auto,
    "info": lambda reward, terminated, info: bool(info.get("goal", False)),
    "terminated": lambda reward, terminated, info: bool(terminated),
    "positive": lambda reward, terminated, info: bool(terminated) and reward > 0,
}

#: The forms of the ``events`` option.
EVENT_RULES = ("info", "info:KEY", "reward:R")


def event_rule(option: Any) -> GoalRule:
    """The rule the ``events`` option names (``info["event"]`` for ``None``).

    Raises:
        EnvironmentSpecError: another form, an empty key, or a reward that is not a
            finite number.
    """
    if option is None or option == "info":
        return lambda reward, terminated, info: bool(info.get("event", False))
    kind, sep, arg = option.partition(":") if isinstance(option, str) else ("", "", "")
    if sep and kind == "info" and arg:
        return lambda reward, terminated, info: bool(info.get(arg, False))
    if sep and kind == "reward":
        try:
            value = float(arg)
        except ValueError:
            value = float("nan")
        if np.isfinite(value):
            return lambda reward, terminated, info: reward == value
    raise EnvironmentSpecError(
        f"option events must be one of {', '.join(EVENT_RULES)} (e.g. 'reward:-10'); got {option!r}"
    )


#: Default goal rule by the class name of a Gymnasium toy-text env.
_DEFAULT_GOAL = {
    "FrozenLakeEnv": "positive",
    "CliffWalkingEnv": "terminated",
    "TaxiEnv": "terminated",
}


def goal_rule(env: gym.Env, option: Any) -> GoalRule:
    """The rule the ``goal`` option names (its default for ``None``).

    Raises:
        EnvironmentSpecError: an unknown rule name.
    """
    if option is None:
        option = _DEFAULT_GOAL.get(type(env.unwrapped).__name__, "auto")
    if not isinstance(option, str) or option not in GOAL_RULES:
        raise EnvironmentSpecError(
            f"option goal must be one of {', '.join(GOAL_RULES)}; got {option!r}"
        )
    return GOAL_RULES[option]


@dataclass(frozen=True)
class StateFeatures:
    """Named features of every state: ``values[s]`` is state ``s``'s row."""

    names: tuple[str, ...]
    values: np.ndarray

    def __call__(self, states: np.ndarray) -> np.ndarray:
        """The rows of ``states`` (the ``features(states)`` map of a kernel)."""
        return self.values[np.asarray(states, dtype=np.int64)]


def _grid(n_cols: int) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    def decode(states: np.ndarray) -> dict[str, np.ndarray]:
        return {"row [cell]": states // n_cols, "column [cell]": states % n_cols}

    return decode


def _taxi(env: gym.Env) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    def decode(states: np.ndarray) -> dict[str, np.ndarray]:
        rows = np.array([list(env.unwrapped.decode(int(s))) for s in states], dtype=np.float64)
        rows = rows.reshape(len(states), 4)
        return {
            "taxi row [cell]": rows[:, 0],
            "taxi column [cell]": rows[:, 1],
            "passenger location [index]": rows[:, 2],
            "destination [index]": rows[:, 3],
        }

    return decode


def _builtin(env: gym.Env) -> Callable[[np.ndarray], dict[str, np.ndarray]] | None:
    inner = env.unwrapped
    kind = type(inner).__name__
    if kind == "FrozenLakeEnv":
        return _grid(int(inner.ncol))
    if kind == "CliffWalkingEnv":
        return _grid(int(inner.shape[1]))
    if kind == "TaxiEnv":
        return _taxi(env)
    return None


def state_kinds(env: gym.Env) -> tuple[str, ...]:
    """What each state of a Gymnasium env is, in a word, where the env says it: the tiles
    of FrozenLake's map ("hole", "goal", …, the words of tlharl's own FrozenLake,
    :data:`tlharl.envs.frozenlake.TILE_KINDS`); ``()`` for any other env."""
    inner = env.unwrapped
    if type(inner).__name__ != "FrozenLakeEnv":
        return ()
    from tlharl.envs.frozenlake import TILE_KINDS  # only for a lake (it compiles kernels)

    tiles = np.asarray(inner.desc).ravel()
    return tuple(TILE_KINDS.get(bytes(t).decode("ascii", "replace"), "") for t in tiles)


#: The action names of Gymnasium's toy-text envs, in their action order (their docs).
_ACTION_NAMES = {
    "FrozenLakeEnv": ("left", "down", "right", "up"),
    "CliffWalkingEnv": ("up", "right", "down", "left"),
    "TaxiEnv": ("south", "north", "east", "west", "pick-up", "drop-off"),
}


def action_names(env: gym.Env) -> tuple[str, ...] | None:
    """The names of an env's actions: its own ``action_names`` attribute (a user's env may
    declare one), else those of Gymnasium's toy-text envs, else ``None``."""
    inner = env.unwrapped
    names = getattr(inner, "action_names", None) or _ACTION_NAMES.get(type(inner).__name__)
    n = getattr(env.action_space, "n", None)
    if names is None or n is None or len(names) != int(n):
        return None
    return tuple(str(a) for a in names)


def _import(reference: str) -> Callable:
    module, sep, attr = reference.partition(":")
    if not sep or not module or not attr.isidentifier():
        raise EnvironmentSpecError(f"option features must be 'module:function', got {reference!r}")
    try:
        fn = getattr(import_named(module), attr)
    except Exception as exc:  # the user's module runs here: any failure is theirs
        raise EnvironmentSpecError(
            f"option features ({reference}) cannot be imported: {type(exc).__name__}: {exc}"
        ) from None
    if not callable(fn):
        raise EnvironmentSpecError(f"option features ({reference}) is not a function")
    return fn


def _takes_env(fn: Callable) -> bool:
    """Whether ``fn`` accepts a second positional argument (the env)."""
    try:
        inspect.signature(fn).bind(None, None)
    except TypeError:
        return False
    except ValueError:  # no signature (a builtin): call it with the states only
        return False
    return True


def _check_name(name: Any, where: str) -> str:
    if (
        not isinstance(name, str)
        or not name.strip()
        or (("[" in name or "]" in name) and not (name.endswith("]") and name.count("[") == 1))
    ):
        raise EnvironmentSpecError(f"{where}: feature names must be 'name [unit]', got {name!r}")
    return name


def state_features(env: gym.Env, n_states: int, option: Any) -> StateFeatures:
    """The features of states ``0 .. n_states - 1`` (see the module docstring for the order).

    Raises:
        EnvironmentSpecError: a ``features`` option that is not an importable
            ``module:function``, or whose function does not return a mapping of
            ``n_states`` finite numbers per named column.
    """
    states = np.arange(n_states, dtype=np.int64)
    if callable(option):  # from Python: the function itself
        fn, where = option, f"features {getattr(option, '__name__', 'function')}"
    elif option is not None:
        if not isinstance(option, str):
            raise EnvironmentSpecError(f"option features must be 'module:function', got {option!r}")
        fn, where = _import(option), f"features {option}"
    else:
        fn, where = _builtin(env), f"features of {type(env.unwrapped).__name__}"
        if fn is None:
            return StateFeatures(("state [index]",), states.astype(np.float64)[:, None])
    try:
        columns = fn(states, env) if _takes_env(fn) else fn(states)
    except Exception as exc:  # a user's function: any failure is theirs
        raise EnvironmentSpecError(f"{where} failed: {type(exc).__name__}: {exc}") from None
    if not isinstance(columns, Mapping) or not columns:
        raise EnvironmentSpecError(
            f"{where} returned {type(columns).__name__}; accepted: a mapping "
            "{'name [unit]': column, ...} with one float per state in each column"
        )
    names = tuple(_check_name(n, where) for n in columns)
    try:
        values = np.column_stack(
            [np.asarray(c, dtype=np.float64).reshape(-1) for c in columns.values()]
        )
    except (TypeError, ValueError) as exc:
        raise EnvironmentSpecError(f"{where}: columns must be numbers ({exc})") from None
    if values.shape != (n_states, len(names)) or not np.all(np.isfinite(values)):
        raise EnvironmentSpecError(
            f"{where} returned columns of shape {values.shape}; accepted: {n_states} finite "
            "numbers per column (one per state)"
        )
    values.setflags(write=False)
    return StateFeatures(names, values)
