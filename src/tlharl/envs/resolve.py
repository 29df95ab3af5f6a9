"""From an environment id and options to a Gymnasium env (and its compiled kernel, if any)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from tlharl.envs.base import KernelEnv, KernelSpec
from tlharl.envs.registration import ENVIRONMENTS, register_envs
from tlharl.errors import ConfigError, EnvironmentSpecError


def make_env(env_id: str, **options: Any) -> gym.Env:
    """``gymnasium.make(env_id, **options)`` with one-line errors for unknown ids and options."""
    register_envs()
    try:
        return gym.make(env_id, **options)
    except ConfigError:
        raise
    except gym.error.Error as error:
        tlharl_ids = ", ".join(ENVIRONMENTS)
        raise EnvironmentSpecError(
            f"unknown environment {env_id!r} ({error}); tlharl's own: {tlharl_ids}, "
            "or any registered Gymnasium id with Discrete spaces "
            "(FrozenLake-v1, CliffWalking-v1, Taxi-v4, ...)"
        ) from None
    except TypeError as error:
        raise EnvironmentSpecError(f"bad option for {env_id}: {error}") from None


def kernel_of(env: gym.Env) -> KernelSpec | None:
    """The compiled kernel behind a tlharl environment, or ``None`` for other envs."""
    inner = env.unwrapped
    return inner.kernel if isinstance(inner, KernelEnv) else None


def make_kernel(env_id: str, **options: Any) -> KernelSpec:
    """The compiled kernel of a tlharl environment id; a clear error for other ids."""
    kernel = kernel_of(make_env(env_id, **options))
    if kernel is None:
        raise EnvironmentSpecError(
            f"{env_id} has no compiled kernel; tlharl's compiled envs: {', '.join(ENVIRONMENTS)}"
        )
    return kernel
