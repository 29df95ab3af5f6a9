"""Memory a session needs, estimated before anything is allocated (a one-line refusal, not a crash).

A state space is refused with one line giving the figure and the limit when
its tables would not fit: the Q̂ table, the visit counts, the sparse trace set
(three arrays of ``n_states * n_actions`` entries, Q(λ) learners only) and the
per-episode metric buffers. The limit is ``$TLHARL_MEMORY_LIMIT`` (bytes, or
with a K/M/G/T suffix) when set, else the memory the system reports available.
"""

from __future__ import annotations

import os
import re

from tlharl.errors import ConfigError, MemoryLimitError

#: bytes per episode of the metric buffers (steps, return, discounted_return, goals, events,
#: terminated, max_delta_q, max_abs_q, h_decided, h_tie_broken, suggested_steps, policy).
EPISODE_BYTES = 8 * 11 + 1
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def session_bytes(
    n_states: int,
    n_actions: int,
    traces: bool,
    visits: bool = True,
    episodes: int = 0,
    sessions: int = 1,
) -> int:
    """Bytes one session holds (``sessions`` > 1: that many Q̂ tables kept for the results)."""
    pairs = int(n_states) * int(n_actions)
    per_session = 8 * pairs * (1 + int(visits) + 3 * int(traces)) + 8 * int(n_states)
    return (
        per_session
        + 8 * pairs * (int(sessions) - 1)
        + EPISODE_BYTES * int(episodes) * int(sessions)
    )


def available_bytes() -> int | None:
    """The memory limit: ``$TLHARL_MEMORY_LIMIT``, else MemAvailable, else physical memory."""
    text = os.environ.get("TLHARL_MEMORY_LIMIT", "").strip()
    if text:
        match = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([KMGT]?)i?B?", text, re.I)
        if not match:
            raise ConfigError(
                f"TLHARL_MEMORY_LIMIT must be bytes with an optional K/M/G/T suffix, got {text!r}"
            )
        return int(float(match[1]) * _UNITS[match[2].upper()])
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not a POSIX system
        return None


def size_text(n: float) -> str:
    """A byte count for a message: GiB from one GiB up, else MiB ("1.5 GiB", "24.0 MiB")."""
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.1f} MiB"


def check_memory(
    what: str,
    n_states: int,
    n_actions: int,
    traces: bool,
    visits: bool = True,
    episodes: int = 0,
    sessions: int = 1,
) -> int:
    """Refuse (``MemoryLimitError``) a state space whose tables would not fit; returns the bytes."""
    need = session_bytes(n_states, n_actions, traces, visits, episodes, sessions)
    limit = available_bytes()
    if limit is not None and need > limit:
        raise MemoryLimitError(
            f"{what}: {n_states:,} states x {n_actions} actions need {size_text(need)} "
            f"(Q table{', traces' if traces else ''}{', visit counts' if visits else ''}), "
            f"more than the {size_text(limit)} available; use fewer bins or states"
        )
    return need
