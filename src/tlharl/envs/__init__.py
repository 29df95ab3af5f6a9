"""The paper's domains (and small test domains) as compiled kernels with Gymnasium faces."""

from tlharl.envs.base import (
    FLAG_EVENT,
    FLAG_GOAL,
    FLAG_RESTART,
    FLAG_TERMINATED,
    FLAG_TRUNCATED,
    KernelEnv,
    KernelSpec,
)

__all__ = [
    "FLAG_EVENT",
    "FLAG_GOAL",
    "FLAG_RESTART",
    "FLAG_TERMINATED",
    "FLAG_TRUNCATED",
    "KernelEnv",
    "KernelSpec",
]
