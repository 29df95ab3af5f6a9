"""Tabular learners (Q-learning, Q(λ), HAQL, HAQ(λ)) and the session engine.

See :class:`LearnerConfig` for the algorithms and parameters,
:func:`run_session` / :func:`run_sessions` for the compiled engine over
tlharl's kernels and :func:`run_session_gym` for any Gymnasium environment.
"""

from tlharl.learn.config import ALGORITHMS, LearnerConfig
from tlharl.learn.metrics import METRICS
from tlharl.learn.python_loop import run_session_gym
from tlharl.learn.session import SessionResult, SessionsResult, run_session, run_sessions

__all__ = [
    "ALGORITHMS",
    "METRICS",
    "LearnerConfig",
    "SessionResult",
    "SessionsResult",
    "run_session",
    "run_session_gym",
    "run_sessions",
]
