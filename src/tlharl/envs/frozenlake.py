"""FrozenLake as a compiled kernel: Gymnasium's FrozenLake-v1 rules, tlharl's generator.

The same maps, actions (0 left, 1 down, 2 right, 3 up), rewards (1 on
reaching G, else 0), terminal tiles (H and G) and slipperiness (the intended
direction with probability ``success_rate``, each perpendicular direction
with probability (1 − success_rate)/2) as ``gymnasium.envs.toy_text.frozen_lake``.
With ``is_slippery=False`` it is deterministic, so it and Gymnasium's env
give identical trajectories under the same learner: the two-loop check of
the engine. The step limit is Gymnasium's (100 for 4x4, 200 for 8x8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from gymnasium.envs.toy_text.frozen_lake import MAPS
from numba import njit

from tlharl.envs.base import (
    FLAG_GOAL,
    FLAG_TERMINATED,
    MAX_EPISODE_STEPS,
    KernelEnv,
    KernelSpec,
)
from tlharl.envs.options import DomainOptions
from tlharl.errors import ConfigError
from tlharl.rng import uniform_words
from tlharl.validate import choice, option

_TILE = {"S": 0.0, "F": 1.0, "H": 2.0, "G": 3.0}
#: What each tile is, in a word (the sentences about a state: "… at 42 (…; hole)").
TILE_KINDS = {"S": "start", "F": "frozen", "H": "hole", "G": "goal"}
# params: nrow, ncol, slippery, success_rate, the two slip thresholds, the tiles row-major,
# then the next-state table next[s * 4 + direction] (no division in the step)
_HEADER = 6
_LIMITS = {"4x4": 100, "8x8": 200}


@njit(cache=True)
def _start(params):
    ncol = int(params[1])
    n = int(params[0]) * ncol
    for i in range(n):
        if params[_HEADER + i] == 0.0:
            return i
    return 0


@njit(cache=True)
def reset(params, state, rng):
    """Place the agent on the start tile S."""
    s = _start(params)
    state[0] = s
    return s


def _move_py(row: int, col: int, action: int, nrow: int, ncol: int) -> tuple[int, int]:
    """Gymnasium's move: 0 left, 1 down, 2 right, 3 up, walls keep the agent in place."""
    if action == 0:
        col = max(col - 1, 0)
    elif action == 1:
        row = min(row + 1, nrow - 1)
    elif action == 2:
        col = min(col + 1, ncol - 1)
    else:
        row = max(row - 1, 0)
    return row, col


@njit(cache=True, inline="always")
def step_words(params, state, action, r0, r1, r2, r3):
    """One move; on a slippery lake the direction may slide to a perpendicular one.

    With ``u`` uniform: the direction turns left of ``action`` when
    ``u < (1 − success)/2``, right when ``u >= (1 − success)/2 + success``
    (Gymnasium's three outcomes); the move itself is a table look-up. The
    generator is four words (see :class:`tlharl.envs.base.KernelSpec`).
    """
    n = int(params[0]) * int(params[1])
    s = int(state[0])
    direction = action
    if params[2] == 1.0:
        u, r0, r1, r2, r3 = uniform_words(r0, r1, r2, r3)
        if u < params[4]:
            direction = (action + 3) & 3  # (action - 1) mod 4
        elif u >= params[5]:
            direction = (action + 1) & 3
    s_next = int(params[_HEADER + n + 4 * s + direction])
    state[0] = s_next
    tile = params[_HEADER + s_next]
    if tile == 3.0:
        return s_next, 1.0, FLAG_TERMINATED | FLAG_GOAL, r0, r1, r2, r3
    if tile == 2.0:
        return s_next, 0.0, FLAG_TERMINATED, r0, r1, r2, r3
    return s_next, 0.0, 0, r0, r1, r2, r3


@njit(cache=True)
def step(params, state, action, rng):
    """:func:`step_words` on a generator array (the kernel contract's ``step``)."""
    s_next, reward, flags, rng[0], rng[1], rng[2], rng[3] = step_words(
        params, state, action, rng[0], rng[1], rng[2], rng[3]
    )
    return s_next, reward, flags


def _parse_map(map_name: str | None, desc: list[str] | None) -> list[str]:
    if desc is None:
        desc = MAPS[choice("map_name", map_name, tuple(MAPS))]
    rows = [str(r) for r in desc]
    if not rows or any(len(r) != len(rows[0]) for r in rows):
        raise ConfigError("desc must be a non-empty list of equal-length rows")
    text = "".join(rows)
    if set(text) - set(_TILE) or text.count("S") != 1 or "G" not in text:
        raise ConfigError("desc rows use S, F, H, G with exactly one S and at least one G")
    return rows


@dataclass(frozen=True)
class FrozenLakeOptions(DomainOptions):
    """Options of FrozenLake (Gymnasium's names and defaults), each declared once."""

    domain: ClassVar[str] = "FrozenLake"

    map_name: str | None = option(
        "4x4", "Gymnasium's map; ignored when desc is given", choices=tuple(MAPS), optional=True
    )
    desc: Sequence[str] | None = option(
        None, "a custom map, rows of S, F, H, G (exactly one S, at least one G)"
    )
    is_slippery: bool = option(
        True, "the intended direction holds only with probability success_rate"
    )
    success_rate: float = option(
        1.0 / 3.0,
        "probability of the intended direction on a slippery lake (Gymnasium: 1/3)",
        low=0.0,
        high=1.0,
    )
    max_steps: int | None = option(
        None,
        "the episode's step limit; default Gymnasium's (100 for "
        "4x4, 200 for 8x8, 100 for a custom map)",
        kind="integer",
        low=1,
        high=MAX_EPISODE_STEPS,
    )


def make_kernel(*positional: Any, **options: Any) -> KernelSpec:
    """The FrozenLake kernel for a named map (``"4x4"``, ``"8x8"``) or a custom ``desc``.

    Options: :class:`FrozenLakeOptions`'s fields (positionally in their order too).
    """
    return build_kernel(FrozenLakeOptions.from_options(*positional, **options))


def build_kernel(options: FrozenLakeOptions) -> KernelSpec:
    """The FrozenLake kernel of checked options (the map's rows checked here)."""
    map_name, desc = options.map_name, options.desc
    is_slippery, success_rate, max_steps = (
        options.is_slippery,
        options.success_rate,
        options.max_steps,
    )
    rows = _parse_map(map_name if desc is None else None, desc)
    nrow, ncol = len(rows), len(rows[0])
    tiles = [_TILE[c] for c in "".join(rows)]
    success = float(success_rate)
    side = (1.0 - success) / 2.0
    moves = [
        r * ncol + c
        for cell in range(nrow * ncol)
        for d in range(4)
        for r, c in [_move_py(cell // ncol, cell % ncol, d, nrow, ncol)]
    ]
    params = np.array(
        [nrow, ncol, float(bool(is_slippery)), success, side, side + success, *tiles, *moves]
    )
    limit = max_steps or _LIMITS.get(map_name if desc is None else "", 100)
    n = nrow * ncol

    def features(states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64)
        return np.stack([states // ncol / max(nrow - 1, 1), states % ncol / max(ncol - 1, 1)], 1)

    return KernelSpec(
        name=f"FrozenLake {nrow}x{ncol}{' slippery' if is_slippery else ''}",
        reset=reset,
        step=step,
        params=params,
        state_size=1,
        n_states=n,
        n_actions=4,
        max_steps=int(limit),
        action_names=("left", "down", "right", "up"),
        features=features,
        feature_names=("row [fraction of height]", "column [fraction of width]"),
        step_words=step_words,
        state_kinds=tuple(TILE_KINDS[c] for c in "".join(rows)),
    )


class FrozenLakeKernelEnv(KernelEnv):
    """Gymnasium face of the compiled FrozenLake (``tlharl/FrozenLake-v0``).

    ``FrozenLakeKernelEnv(max_episode_steps=None, **options)``; options:
    :class:`FrozenLakeOptions`.
    """

    options_class = FrozenLakeOptions
    build_kernel = staticmethod(build_kernel)
