"""Per-episode metrics recorded by both loops.

Each is an array over episodes (one session) or ``[session, episode]``.
"""

from __future__ import annotations

import numpy as np

#: name -> dtype of every per-episode metric.
METRICS: dict[str, type] = {
    "steps": np.int64,  # actions taken in the episode
    "return": np.float64,  # undiscounted sum of rewards
    "goals": np.int64,  # transitions flagged as reaching the goal
    "events": np.int64,  # domain events (end stops, falls, ...)
    "terminated": np.bool_,  # the episode ended in an absorbing state
    "max_delta_q": np.float64,  # largest |ΔQ̂| of one update in the episode
}


def empty_metrics(episodes: int) -> dict[str, np.ndarray]:
    """Zeroed metric arrays for ``episodes`` episodes."""
    return {name: np.zeros(episodes, dtype=dtype) for name, dtype in METRICS.items()}
