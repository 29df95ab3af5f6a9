"""A run's plan — units × episodes × bytes — checked against memory and disk before it starts.

An experiment of ``A`` algorithms, ``S`` sessions and ``E`` episodes has ``A·S``
units and ``A·S·E`` result rows. The runner keeps only the index of each unit
still to compute (its task is built as it is sent to a worker, at most
``4 × workers`` at a time: :class:`~tlharl.experiments.runner.UnitPlan`,
:class:`~tlharl.experiments.backends.PoolMap`), each unit writes its rows to a
Parquet file, and the merge holds every row in memory (the merged table, its
serialised file, and the report's DataFrame later):
this module refuses, in one line and before anything is written, a plan whose
rows would not fit in ``$TLHARL_MEMORY_LIMIT`` (else the available memory)
or on the output folder's disk. The byte counts are upper bounds from the
uncompressed column widths, so a refused plan could not have finished.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from tlharl.errors import MemoryLimitError
from tlharl.experiments.spec import ExperimentSpec
from tlharl.learn.memory import available_bytes, size_text
from tlharl.learn.metrics import ALGO_METRICS, METRICS, OPTIONAL_METRICS

#: Bytes one result row takes uncompressed: algorithm name (offset + up to 56 bytes),
#: session, episode and source (int64), and every metric, optional ones included (8 bytes).
ROW_BYTES = 64 + 8 * 3 + 8 * (len(METRICS) + len(OPTIONAL_METRICS) + len(ALGO_METRICS))
#: Bytes the runner keeps per unit before it runs: its index in the plan (int64). The tasks
#: themselves are built as they are sent (a bounded window of them, whatever the plan's size).
UNIT_BYTES = 8
#: Copies of every row in memory at the merge's peak (table, serialised file, DataFrame).
MERGE_COPIES = 3


def merge_bytes(rows: int) -> int:
    """Memory that ``rows`` result rows take at the merge's peak, and when a report reads them
    (:data:`MERGE_COPIES` copies of :data:`ROW_BYTES` each; an upper bound)."""
    return MERGE_COPIES * rows * ROW_BYTES


def plan_bytes(spec: ExperimentSpec) -> tuple[int, int, int]:
    """(units, memory bytes, disk bytes) of running ``spec`` from scratch (upper bounds)."""
    units = len(spec.algorithms) * spec.sessions
    rows = units * spec.episodes
    return units, units * UNIT_BYTES + merge_bytes(rows), 2 * rows * ROW_BYTES


def _free_disk(directory: Path) -> int | None:
    for folder in (directory, *directory.absolute().parents):
        if folder.exists():
            try:
                return shutil.disk_usage(folder).free
            except OSError:
                return None
    return None


def check_plan(spec: ExperimentSpec, directory: str | Path) -> None:
    """Refuse (MemoryLimitError, one line) a plan that memory or the disk cannot hold.

    Raises:
        MemoryLimitError: the plan needs more memory than :func:`available_bytes` or more
            disk than is free where ``directory`` is (or would be) created.
    """
    units, memory, disk = plan_bytes(spec)
    rows = units * spec.episodes
    what = (
        f"experiment {spec.name!r}: {len(spec.algorithms)} algorithms x {spec.sessions} "
        f"sessions x {spec.episodes} episodes = {rows} result rows"
    )
    limit = available_bytes()
    if limit is not None and memory > limit:
        raise MemoryLimitError(
            f"{what} need about {size_text(memory)} of memory to plan and merge, "
            f"more than the {size_text(limit)} available (TLHARL_MEMORY_LIMIT); "
            "use fewer sessions or episodes"
        )
    free = _free_disk(Path(directory))
    if free is not None and disk > free:
        raise MemoryLimitError(
            f"{what} need up to {size_text(disk)} of disk, more than the "
            f"{size_text(free)} free at {directory}; use fewer sessions or "
            "episodes, or another --out"
        )
