"""The compiled-kernel contract shared by every tlharl environment.

An environment is a pair of Numba-compiled functions plus a description:

``reset(params, state, rng) -> obs``
    Writes a fresh start into ``state`` (float64 array, owned by the caller)
    and returns the discrete observation (an int in ``[0, n_states)``).
``step(params, state, action, rng) -> (obs, reward, flags)``
    Advances ``state`` by one action and returns the next discrete
    observation, the reward and a bit set of the ``FLAG_*`` constants below.

``params`` is a read-only float64 array of the environment's options (built
once by the environment's Python constructor), ``rng`` is the environment's
own xoshiro256** state (:mod:`tlharl.rng`), never the learner's. The engine
calls these functions from its compiled loop; the Gymnasium face
(:class:`KernelEnv`) calls the very same functions, so both give the same
trajectories for the same seed (the environment's generator is stream 1 of
that seed, :meth:`KernelEnv.reset`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from tlharl.envs.options import DomainOptions
from tlharl.errors import ConfigError
from tlharl.rng import new_rng
from tlharl.validate import integer

#: The longest episode any kernel may declare, and so any ``max_steps`` or
#: ``max_episode_steps`` option (the one bound every check imports).
MAX_EPISODE_STEPS = 10**9

#: The transition reached an absorbing state: no bootstrap, the episode ends.
FLAG_TERMINATED = 1
#: The environment's own time limit ended the episode (bootstrap as usual).
FLAG_TRUNCATED = 2
#: The goal was reached on this transition (counted in the ``goals`` metric).
FLAG_GOAL = 4
#: The transition was terminal for learning (no bootstrap) but the environment
#: placed the agent at a new start and the episode goes on; ``obs`` is the new start.
FLAG_RESTART = 8
#: A domain-specific bad event happened (an end stop, a fall, a lost ball ...);
#: counted in the ``events`` metric.
FLAG_EVENT = 16


@dataclass(frozen=True)
class KernelSpec:
    """Everything the compiled engine needs to run an environment.

    Attributes:
        name: a short human name ("FrozenLake 4x4", "Acrobot balance", ...).
        reset: the compiled ``reset(params, state, rng) -> obs``.
        step: the compiled ``step(params, state, action, rng) -> (obs, reward, flags)``.
        params: float64 array of the environment's options, read-only.
        state_size: length of the float64 ``state`` array the kernel uses.
        n_states: number of discrete observations.
        n_actions: number of actions.
        max_steps: the episode step limit the environment stands for (the
            engine truncates there unless the learner asks for fewer).
        action_names: one name per action, for tables and reports.
        features: maps an int array of discrete states to a float array of
            shape ``(n, len(feature_names))``: the problem description a case
            stores (e.g. the bin centres of a discretised state). ``None``
            when the environment offers none.
        feature_names: names of the features, with units where they have one.
        step_words: optionally, the same step with the generator held in four
            words, ``step_words(params, state, action, r0, r1, r2, r3) ->
            (obs, reward, flags, r0, r1, r2, r3)`` (draws through
            :func:`tlharl.rng.uniform_words`): the engine's loop then keeps the
            environment's generator in registers. ``step`` must give exactly
            the same transitions (write it as a wrapper of ``step_words``).
        state_kinds: optionally, what each discrete state is, in a word, for the
            sentences about it ("hole", "goal"; FrozenLake's tiles): one per state,
            or ``()`` when the environment does not say.
    """

    name: str
    reset: Any
    step: Any
    params: np.ndarray
    state_size: int
    n_states: int
    n_actions: int
    max_steps: int
    action_names: tuple[str, ...] = ()
    features: Callable[[np.ndarray], np.ndarray] | None = None
    feature_names: tuple[str, ...] = field(default=())
    step_words: Any = None
    state_kinds: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        params = np.ascontiguousarray(self.params, dtype=np.float64)
        params.setflags(write=False)
        object.__setattr__(self, "params", params)
        if self.n_states < 1 or self.n_actions < 1 or self.state_size < 1 or self.max_steps < 1:
            raise ValueError(f"{self.name}: sizes must be >= 1")
        if self.state_kinds and len(self.state_kinds) != self.n_states:
            raise ValueError(f"{self.name}: state_kinds must name every state or none")
        if self.max_steps > MAX_EPISODE_STEPS:
            raise ConfigError(
                f"{self.name}: max_steps must be at most {MAX_EPISODE_STEPS:,} "
                f"(an episode that long never ends in practice), "
                f"got {self.max_steps:,}"
            )


class KernelEnv(gym.Env):
    """A Gymnasium face over a :class:`KernelSpec`.

    A domain's face names its options and its builder as class attributes
    (immutable: a class and a function)::

        class FrozenLakeKernelEnv(KernelEnv):
            options_class = FrozenLakeOptions
            build_kernel = staticmethod(build_kernel)

    and its constructor is this one: ``Face(max_episode_steps=None, render_mode=None,
    **options)`` checks the options' names (:meth:`DomainOptions.from_options`), keeps them
    as ``self.options`` and builds the kernel. ``max_episode_steps`` (>= 1)
    overrides the kernel's ``max_steps`` for this face only, for every domain;
    ``render_mode`` must be ``None`` (no rendering).
    :meth:`over` puts a face over a kernel built elsewhere.

    Observations are the kernel's discrete states (``Discrete(n_states)``);
    subclasses that want a continuous observation override
    :meth:`_observation` and ``observation_space``. ``info`` carries
    ``goal``, ``restart``, ``event`` (booleans) and ``flags`` (the raw bits).

    ``reset(seed=S)`` seeds the environment's generator with ``new_rng(S, 1)``
    (stream 1: the one the engine gives the environment of a session with seed
    ``S``, the learner's being stream 0); a later ``reset()`` without a seed
    goes on with the same generator, as Gymnasium's own environments do.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's convention
    #: The domain's options (a :class:`DomainOptions` subclass); ``None`` on the base class.
    options_class: ClassVar[type[DomainOptions] | None] = None
    #: ``build_kernel(options) -> KernelSpec`` (a ``staticmethod``); ``None`` on the base class.
    build_kernel: ClassVar[Callable[[Any], KernelSpec] | None] = None

    def __init__(
        self, max_episode_steps: int | None = None, render_mode: str | None = None, **options: Any
    ) -> None:
        options_class, build = type(self).options_class, type(self).build_kernel
        if options_class is None or build is None:
            raise TypeError(
                f"{type(self).__name__} names no options_class and build_kernel; "
                "use KernelEnv.over(kernel) for a face over a ready kernel"
            )
        if render_mode is not None:
            raise ConfigError(f"render_mode must be None (no rendering), got {render_mode!r}")
        self.options = options_class.from_options(**options)
        self._attach(build(self.options), max_episode_steps)

    @classmethod
    def over(cls, kernel: KernelSpec, max_episode_steps: int | None = None) -> KernelEnv:
        """A plain face over a kernel built elsewhere (no options)."""
        env = cls.__new__(cls)
        env.options = None
        env._attach(kernel, max_episode_steps)
        return env

    def _attach(self, spec_: KernelSpec, max_episode_steps: int | None) -> None:
        self.render_mode = None
        if max_episode_steps is not None:
            integer("max_episode_steps", max_episode_steps, low=1, high=MAX_EPISODE_STEPS)
        self.kernel = spec_
        self.action_space = gym.spaces.Discrete(spec_.n_actions)
        self.observation_space = gym.spaces.Discrete(spec_.n_states)
        self._state = np.zeros(spec_.state_size, dtype=np.float64)
        self._rng: np.ndarray | None = None
        self._limit = int(max_episode_steps or spec_.max_steps)
        self._t = 0
        self._obs = 0

    def _observation(self, obs: int) -> Any:
        return int(obs)

    @property
    def physical_state(self) -> np.ndarray:
        """A copy of the kernel's float state (positions, velocities ...)."""
        return self._state.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._rng = new_rng(int(seed), 1)
        elif self._rng is None:
            self._rng = new_rng(int(self.np_random.integers(0, 2**62)), 1)
        self._t = 0
        self._obs = int(self.kernel.reset(self.kernel.params, self._state, self._rng))
        return self._observation(self._obs), {}

    def step(self, action):
        if self._rng is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise gym.error.InvalidAction(
                f"action {action!r} is not in Discrete({self.kernel.n_actions})"
            )
        obs, reward, flags = self.kernel.step(
            self.kernel.params, self._state, int(action), self._rng
        )
        self._t += 1
        self._obs = int(obs)
        terminated = bool(flags & FLAG_TERMINATED)
        truncated = bool(flags & FLAG_TRUNCATED) or (not terminated and self._t >= self._limit)
        info = {
            "goal": bool(flags & FLAG_GOAL),
            "restart": bool(flags & FLAG_RESTART),
            "event": bool(flags & FLAG_EVENT),
            "flags": int(flags),
        }
        return self._observation(self._obs), float(reward), terminated, truncated, info
