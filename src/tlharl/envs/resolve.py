"""The one route from an environment id and options to a Gymnasium env (and its kernel, if any).

Every command, spec and runner makes its environment here:

* ``env_id`` is any registered Gymnasium id (tlharl's own ``tlharl/...`` ids
  are registered first), or Gymnasium's ``"module:Id-v0"`` form: the module
  is imported first, so a user's own file that calls ``gymnasium.register``
  makes its env known. An import failure is one line.
* tlharl's own environments carry a compiled kernel (:func:`kernel_of`);
  others must have ``Discrete`` observation and action spaces (a ``Box`` is
  refused in one line) and run through the Python loop.
* two options are tlharl's, not passed to ``gymnasium.make``, for
  environments other than tlharl's own (whose options all go to the domain):
  ``features`` (``"module:function"``, the case features of states,
  :mod:`tlharl.envs.describe`) and ``goal`` (what counts in the ``goals``
  metric, :data:`tlharl.envs.describe.GOAL_RULES`).
"""

from __future__ import annotations

import re
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

from tlharl.envs import describe
from tlharl.envs.base import KernelEnv, KernelSpec
from tlharl.envs.registration import ENVIRONMENTS, register_envs
from tlharl.errors import EnvironmentSpecError, TlharlError
from tlharl.references import import_named
from tlharl.validate import did_you_mean, keyword_options

#: Options tlharl reads itself (not passed to ``gymnasium.make``); envs without a kernel only.
TLHARL_OPTIONS = ("features", "goal", "events")

_ACCEPTED = (
    f"tlharl's own ({', '.join(ENVIRONMENTS)}) or any registered Gymnasium id with Discrete "
    "observation and action spaces (FrozenLake-v1, CliffWalking-v1, Taxi-v4, "
    "'my_module:MyEnv-v0', ...)"
)


@dataclass(frozen=True)
class _Extras:
    """What tlharl knows about an env without a kernel (kept beside the env object)."""

    features: describe.StateFeatures
    goal: describe.GoalRule
    event: describe.GoalRule | None = None


_EXTRAS: weakref.WeakKeyDictionary[gym.Env, _Extras] = weakref.WeakKeyDictionary()


_REFERENCE = re.compile(r"^([A-Za-z_][\w.]*):[A-Za-z_]\w*$")


def _closest_ids(env_id: str, options: dict[str, Any]) -> str:
    """`` (did you mean ...?)``: ``module:Id`` for each module the options already name
    (``features = "keydoor:features"`` suggests ``keydoor:KeyDoor-v0``), else the closest
    registered ids."""
    if ":" not in env_id:
        modules = dict.fromkeys(
            m.group(1)
            for v in options.values()
            if isinstance(v, str)
            for m in [_REFERENCE.match(v)]
            if m
        )
        if modules:
            return " (did you mean " + " or ".join(repr(f"{m}:{env_id}") for m in modules) + "?)"
    return did_you_mean(env_id, tuple(gym.registry))


def _import_prefix(env_id: str) -> None:
    """Import the ``module`` of a ``"module:Id"`` id (one-line error when it fails)."""
    module, sep, _ = env_id.partition(":")
    if not sep:
        return
    try:
        import_named(module)
    except Exception as exc:  # the user's module runs here: any failure is theirs
        raise EnvironmentSpecError(
            f"environment {env_id!r}: module {module!r} cannot be imported "
            f"({type(exc).__name__}: {exc}); the 'module:Id' form needs an importable module "
            "that registers Id with gymnasium.register"
        ) from None


def make_env(env_id: str, **options: Any) -> gym.Env:
    """``gymnasium.make(env_id, **options)`` checked for tlharl's learners.

    >>> env = make_env("tlharl/FrozenLake-v0", map_name="8x8", is_slippery=False)
    >>> env.observation_space, env.action_space
    (Discrete(64), Discrete(4))
    >>> make_env("tlharl/FrozenLake-v0", is_slipery=False)
    Traceback (most recent call last):
    ...
    tlharl.errors.EnvironmentSpecError: bad option for tlharl/FrozenLake-v0: unknown option
    'is_slipery'; accepted: map_name, desc, is_slippery, success_rate, max_steps (did you mean
    'is_slippery'?)

    Raises:
        EnvironmentSpecError: unknown id, a ``module:`` that cannot be imported,
            a non-``Discrete`` space on an env without a kernel, a bad option, or
            ``features`` / ``goal`` on a tlharl kernel env.
        ConfigError: an option a tlharl domain rejects.
    """
    if not isinstance(env_id, str) or not env_id:
        raise EnvironmentSpecError(f"an environment id must be a non-empty string, got {env_id!r}")
    register_envs()
    bare_id = env_id.partition(":")[2] or env_id
    # tlharl's own envs take every option themselves (the grid world has a ``goal`` cell)
    own = (
        {}
        if bare_id in ENVIRONMENTS
        else {k: options.pop(k) for k in TLHARL_OPTIONS if k in options}
    )
    _import_prefix(env_id)
    _check_options(env_id, bare_id, options)
    try:
        env = gym.make(env_id, disable_env_checker=True, **options)
    except TlharlError:
        raise
    except gym.error.Error as error:
        raise EnvironmentSpecError(
            f"unknown environment {env_id!r} ({error}); accepted: {_ACCEPTED}"
            f"{_closest_ids(env_id, {**own, **options})}"
        ) from None
    except TypeError as error:
        raise EnvironmentSpecError(f"bad option for {env_id}: {error}") from None
    except Exception as error:  # a constructor's own exception (KeyError for map_name="9x9")
        given = ", ".join(f"{k}={v!r}" for k, v in options.items()) or "no options"
        raise EnvironmentSpecError(
            f"bad option for {env_id}: its constructor refused {given} "
            f"({type(error).__name__}: {error})"
        ) from None
    kernel = kernel_of(env)
    if kernel is not None:
        if own:
            raise EnvironmentSpecError(
                f"{env_id}: option(s) {', '.join(own)} apply only to environments without a "
                "compiled kernel (a tlharl env has its own features and goal flag)"
            )
        return env
    n_states, _ = discrete_sizes(env, env_id)
    _EXTRAS[env.unwrapped] = _Extras(
        features=describe.state_features(env, n_states, own.get("features")),
        goal=describe.goal_rule(env, own.get("goal")),
        event=describe.event_rule(own.get("events")),
    )
    return env


#: Keywords of ``gymnasium.make`` itself (not passed to the environment's constructor).
_MAKE_KEYWORDS = frozenset({"max_episode_steps"})


def _check_options(env_id: str, bare_id: str, options: dict[str, Any]) -> None:
    """Names and types of the options against the constructor, before it runs.

    Types come from the constructor's annotations or defaults
    (:func:`tlharl.validate.keyword_options`); for tlharl's own faces, from
    their options dataclass's fields (:attr:`KernelEnv.options_class`):
    ``is_slippery=7`` is refused for Gymnasium's FrozenLake as for tlharl's.
    An id Gymnasium does not know is left to ``gymnasium.make`` to report.
    """
    try:
        entry = gym.spec(bare_id).entry_point
        constructor = load_env_creator(entry) if isinstance(entry, str) else entry
    except Exception:  # unknown id or entry point: gymnasium.make says which, below
        return
    given = {k: v for k, v in options.items() if k not in _MAKE_KEYWORDS}
    domain = given
    if isinstance(constructor, type) and issubclass(constructor, KernelEnv):
        # a tlharl face: its options are its dataclass's fields, render_mode is the face's
        domain = {k: v for k, v in given.items() if k != "render_mode"}
    try:
        keyword_options(
            gym.make,
            {k: v for k, v in options.items() if k in _MAKE_KEYWORDS},
            "option",
            error=EnvironmentSpecError,
        )
        keyword_options(_options_class(constructor), domain, "option", error=EnvironmentSpecError)
        modes = getattr(constructor, "metadata", {}).get("render_modes", [])
        if given.get("render_mode") is not None and given["render_mode"] not in modes:
            raise EnvironmentSpecError(
                f"option render_mode must be one of {modes or 'none'} "
                f"or null, got {given['render_mode']!r}"
            )
    except EnvironmentSpecError as error:
        raise EnvironmentSpecError(f"bad option for {env_id}: {error}") from None


def _options_class(constructor: Any) -> Any:
    """What an env's options are checked against: a tlharl face's dataclass, else itself."""
    if isinstance(constructor, type) and issubclass(constructor, KernelEnv):
        return constructor.options_class or constructor
    return constructor


def _describe_space(space: gym.Space) -> str:
    shape = tuple(space.shape) if space.shape else ""
    return f"{type(space).__name__}{shape}"


#: Where a continuous observation goes instead: the Python loop takes a discretiser.
_DISCRETISE = (
    "; from Python, discretise it: run_session_gym(env, config, seed, episodes, "
    "discretiser=obs -> state index, n_states=N)"
)


def discrete_sizes(env: gym.Env, env_id: str | None = None) -> tuple[int, int]:
    """``(n_states, n_actions)``: the kernel's, else the ``Discrete`` spaces' sizes.

    Raises:
        EnvironmentSpecError: an env without a kernel whose spaces are not both
            ``Discrete`` (starting at 0).
    """
    kernel = kernel_of(env)
    if kernel is not None:
        return int(kernel.n_states), int(kernel.n_actions)
    name = env_id or getattr(getattr(env, "spec", None), "id", None) or type(env).__name__
    for what, space in (("observation", env.observation_space), ("action", env.action_space)):
        if not isinstance(space, gym.spaces.Discrete) or int(space.start) != 0:
            raise EnvironmentSpecError(
                f"{name}: {what} space {_describe_space(space)} is not accepted; tabular "
                "learners accept Discrete(n) observation and action spaces (starting at 0) "
                "or a tlharl kernel env" + (_DISCRETISE if what == "observation" else "")
            )
    return int(env.observation_space.n), int(env.action_space.n)


def kernel_of(env: gym.Env) -> KernelSpec | None:
    """The compiled kernel behind a tlharl environment, or ``None`` for other envs."""
    inner = env.unwrapped
    return inner.kernel if isinstance(inner, KernelEnv) else None


def require_kernel(env: gym.Env, who: str) -> KernelSpec:
    """The compiled kernel behind ``env``, for code (a provider) that needs one.

    Raises:
        EnvironmentSpecError: ``env`` is not a tlharl kernel environment.
    """
    kernel = kernel_of(env)
    if kernel is None:
        env_id = getattr(getattr(env, "spec", None), "id", None) or type(env.unwrapped).__name__
        raise EnvironmentSpecError(
            f"{who} needs a tlharl kernel environment ({', '.join(ENVIRONMENTS)}), got {env_id}"
        )
    return kernel


def make_kernel(env_id: str, **options: Any) -> KernelSpec:
    """The compiled kernel of a tlharl environment id; a clear error for other ids."""
    return require_kernel(make_env(env_id, **options), f"{env_id}: a compiled kernel")


def _extras(env: gym.Env) -> _Extras:
    found = _EXTRAS.get(env.unwrapped)
    if found is None:  # an env made elsewhere (plain gymnasium.make): the defaults
        n_states, _ = discrete_sizes(env)
        found = _Extras(describe.state_features(env, n_states, None), describe.goal_rule(env, None))
        _EXTRAS[env.unwrapped] = found
    return found


def state_features(env: gym.Env) -> describe.StateFeatures:
    """The case features of every state of ``env`` (names ``"name [unit]"``, one row per state).

    A tlharl kernel's own ``features`` map; for other envs the ``features``
    option, a built-in decoder (FrozenLake, CliffWalking, Taxi) or the state
    index (:mod:`tlharl.envs.describe`).
    """
    kernel = kernel_of(env)
    if kernel is None:
        return _extras(env).features
    states = np.arange(kernel.n_states, dtype=np.int64)
    if kernel.features is None:
        return describe.StateFeatures(("state [index]",), states.astype(np.float64)[:, None])
    values = np.asarray(kernel.features(states), dtype=np.float64)
    return describe.StateFeatures(tuple(kernel.feature_names), values)


def state_kinds(env: gym.Env) -> tuple[str, ...]:
    """What each state of ``env`` is, in a word ("hole"), where the env says it: a tlharl
    kernel's ``state_kinds``, Gymnasium's FrozenLake tiles; ``()`` otherwise."""
    kernel = kernel_of(env)
    return tuple(kernel.state_kinds) if kernel is not None else describe.state_kinds(env)


def goal_rule(env: gym.Env) -> Callable[[float, bool, dict], bool] | None:
    """What counts as a goal on an env without a kernel (``None`` for kernels: their flag)."""
    return None if kernel_of(env) is not None else _extras(env).goal


def event_rule(env: gym.Env) -> Callable[[float, bool, dict], bool] | None:
    """What counts as an event on an env without a kernel (the ``events`` option;
    ``None`` for kernels: their flag)."""
    return None if kernel_of(env) is not None else _extras(env).event
