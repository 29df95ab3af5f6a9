"""The read side of an experiment's results folder (its layout: :mod:`.layout`).

:mod:`.write` fills and resumes a folder (atomically, under a lock); this module reads it
back for ``tlharl plot`` / ``tlharl report`` / comparisons: the spec, ``meta.json``, the merged
results, which sub-folders are experiments, the seeds and run time recorded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from tlharl.documents import loads_json
from tlharl.errors import FileFormatError
from tlharl.experiments.results.layout import (
    HEURISTICS_DIR,
    KEY_COLUMNS,
    META_FILE,
    ORDER_FILE,
    RESULTS_FILE,
    SOURCES_INDEX,
    SPEC_FILE,
    STRING_COLUMNS,
    UNITS_DIR,
)
from tlharl.experiments.spec import ExperimentSpec
from tlharl.files import open_regular, read_npy, read_regular


def read_spec(directory: str | Path) -> ExperimentSpec:
    """The spec stored in an experiment folder."""
    path = Path(directory) / SPEC_FILE
    data = loads_json(
        read_small(path, f"no {SPEC_FILE}; not a tlharl results folder"), str(path), allow_nan=True
    )  # to_json keeps infinite floats
    return ExperimentSpec.from_dict(data, source=str(path))


def read_meta(directory: str | Path) -> dict[str, Any]:
    """The ``meta.json`` of an experiment folder (empty dict when absent)."""
    path = Path(directory) / META_FILE
    if not path.exists() and not path.is_symlink():
        return {}
    meta = loads_json(read_small(path, f"no {META_FILE}"), str(path), allow_nan=True)
    if not isinstance(meta, dict) or not isinstance(meta.get("runs", []), list):
        raise FileFormatError(
            f"{path}: not a tlharl meta record (a JSON object with a list "
            "'runs'); delete the folder or use another --out"
        )
    return meta


#: Largest ``spec.json`` / ``meta.json`` read (bytes): each run adds a few hundred bytes.
MAX_RECORD_BYTES = 64 * 1024 * 1024


def read_small(path: Path, missing: str, root: str | Path | None = None) -> bytes:
    """The bytes of a JSON record of a results folder (FileFormatError, one line, if unusable);
    ``root``: the experiment folder, no folder between it and ``path`` may be a link."""
    try:
        return read_regular(path, MAX_RECORD_BYTES, follow=False, root=root)
    except FileNotFoundError:
        raise FileFormatError(f"{path.parent}: {missing}") from None


#: Most columns a results table may have (tlharl writes 17).
MAX_COLUMNS = 64
#: Longest text value of a results table (an algorithm name, a stability label), bytes.
MAX_TEXT_BYTES = 1024
#: Uncompressed bytes per row a results table's footer may declare (numbers and short text).
MAX_ROW_BYTES = MAX_COLUMNS * 8 + 2 * MAX_TEXT_BYTES


def _bounded(path: Path, meta: Any, schema: pa.Schema, max_rows: int) -> list[str]:
    """Refuse (FileFormatError, one line), from the footer alone, a table that would inflate
    beyond its bound: more than ``max_rows`` rows, more than :data:`MAX_COLUMNS` columns, a
    column that is not numbers or text, or more than :data:`MAX_ROW_BYTES` per row of data
    uncompressed. Returns the text columns (read dictionary-encoded, then checked)."""
    if meta.num_rows > max_rows:
        raise FileFormatError(
            f"{path}: holds {meta.num_rows} rows, more than the {max_rows} its spec makes"
        )
    if meta.num_columns > MAX_COLUMNS:
        raise FileFormatError(
            f"{path}: {meta.num_columns} columns, more than the {MAX_COLUMNS} accepted"
        )
    text = []
    for field in schema:
        if pa.types.is_string(field.type) or pa.types.is_large_string(field.type):
            text.append(field.name)
        elif not (
            pa.types.is_integer(field.type)
            or pa.types.is_floating(field.type)
            or pa.types.is_boolean(field.type)
            or pa.types.is_null(field.type)
        ):
            raise FileFormatError(
                f"{path}: column {field.name!r} is {field.type}, not numbers or text"
            )
    data = sum(meta.row_group(i).total_byte_size for i in range(meta.num_row_groups))
    if data > max(meta.num_rows, 1) * MAX_ROW_BYTES:
        raise FileFormatError(
            f"{path}: {data} bytes of data for {meta.num_rows} rows, more than the "
            f"{MAX_ROW_BYTES} per row accepted"
        )
    return text


def _decoded(path: Path, table: pa.Table, text: list[str]) -> pa.Table:
    """``table`` with its dictionary-encoded text columns decoded, each value first checked
    to be at most :data:`MAX_TEXT_BYTES` (so decoding stays within rows x that)."""
    import pyarrow.compute as pc

    for name in text:
        i = table.schema.get_field_index(name)
        column = table.column(i)
        if not pa.types.is_dictionary(column.type):
            continue
        for chunk in column.chunks:
            longest = pc.max(pc.binary_length(chunk.dictionary)).as_py() or 0
            if longest > MAX_TEXT_BYTES:
                raise FileFormatError(
                    f"{path}: column {name!r} holds a text of {longest} bytes, more "
                    f"than the {MAX_TEXT_BYTES} accepted"
                )
        plain = column.type.value_type
        table = table.set_column(i, table.schema.field(i).with_type(plain), column.cast(plain))
    return table


def read_parquet(
    path: Path,
    *,
    metadata_only: bool = False,
    root: str | Path | None = None,
    max_rows: int | None = None,
) -> Any:
    """A Parquet file of a results folder (its metadata alone with ``metadata_only``), read
    from a regular file that is no link (a FIFO or a planted link is refused in one line),
    in this thread: no thread pool (the tables are small, and a pool that cannot start its
    threads — memory exhausted — makes pyarrow wait forever instead of failing).

    With ``max_rows`` (the rows its spec makes), the footer is checked before any data is
    read (:func:`_bounded`): a small file declaring millions of rows, many columns, or
    long text is refused in one line instead of being inflated."""
    try:
        with open_regular(path, follow=False, root=root) as handle:
            if metadata_only:
                return pq.read_metadata(handle)
            text: list[str] = []
            if max_rows is not None:
                with pq.ParquetFile(handle, pre_buffer=False) as parquet:
                    text = _bounded(path, parquet.metadata, parquet.schema_arrow, max_rows)
                handle.seek(0)
            with pq.ParquetFile(handle, pre_buffer=False, read_dictionary=text) as parquet:
                table = parquet.read(use_threads=False)
            return _decoded(path, table, text) if text else table
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except (OSError, pa.ArrowException) as exc:
        raise FileFormatError(f"{path}: unreadable Parquet: {exc}".splitlines()[0]) from None


def _check_memory(directory: str | Path, rows: int) -> None:
    """Refuse (MemoryLimitError, one line) results whose rows cannot be held here (the run's
    plan, :mod:`tlharl.experiments.plan`: its table, its DataFrame and the report's copies)."""
    from tlharl.errors import MemoryLimitError
    from tlharl.experiments.plan import merge_bytes
    from tlharl.learn.memory import available_bytes, size_text

    need = merge_bytes(rows)
    limit = available_bytes()
    if limit is not None and need > limit:
        raise MemoryLimitError(
            f"{directory}: its spec makes {rows} result rows, about {size_text(need)} "
            f"to read, more than the {size_text(limit)} available (TLHARL_MEMORY_LIMIT)"
        )


def read_results(directory: str | Path):
    """The merged results of an experiment folder as a pandas DataFrame."""
    path = Path(directory) / RESULTS_FILE
    if not path.exists():
        raise FileFormatError(
            f"{directory}: no {RESULTS_FILE}; run the experiment first "
            "(an interrupted run resumes when started again)"
        )
    spec = read_spec(directory)
    rows = len(spec.algorithms) * spec.sessions * spec.episodes
    _check_memory(directory, rows)
    table = read_parquet(path, max_rows=rows)
    missing = [c for c in KEY_COLUMNS if c not in table.column_names]
    if missing:
        raise FileFormatError(f"{path}: missing column(s) {', '.join(missing)}")
    frame = table.to_pandas(use_threads=False)
    for name in frame.columns:
        if name not in STRING_COLUMNS and not pd.api.types.is_numeric_dtype(frame[name]):
            raise FileFormatError(f"{path}: column {name!r} is not numeric ({frame[name].dtype})")
    return frame


# --------------------------------------------------------------------------- folders
# What `tlharl plot DIR` and `tlharl report DIR` find on disk: DIR is one
# experiment folder (it holds spec.json) or a folder whose sub-folders are such
# experiment folders (the layout of `tlharl reproduce --out DIR`).


def experiment_dirs(directory: str | Path) -> list[Path]:
    """The experiment folders in ``directory``: itself, or its sub-folders holding results
    (sub-folders of runs that have not finished yet are passed over), in the order they
    were run (:func:`run_order`).

    Raises:
        FileFormatError: ``directory`` is no folder or holds no experiment folder.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise FileFormatError(f"{directory}: no such folder")
    if (directory / SPEC_FILE).is_file():
        return [directory]
    subs = sorted(
        p
        for p in directory.iterdir()  # a linked sub-folder is not read through
        if p.is_dir()
        and not p.is_symlink()
        and (p / SPEC_FILE).is_file()
        and (p / RESULTS_FILE).is_file()
    )  # an unfinished run has no results yet
    if not subs:
        raise FileFormatError(
            f"{directory}: no tlharl results here ({SPEC_FILE} neither in it nor in a sub-folder)"
        )
    return run_order(directory, subs)


def run_order(directory: Path, subs: list[Path]) -> list[Path]:
    """``subs`` (experiment folders in ``directory``) in the order they were run.

    The names listed in ``directory/experiments.json`` (:data:`ORDER_FILE`,
    written by ``tlharl reproduce``: the order its experiments were given)
    come first, in that order; the others follow by the start of their first
    run (``meta.json``), then by name. An unreadable order file or meta
    record only loses its ordering, never the report.
    """
    listed = listed_order(directory / ORDER_FILE)
    rank = {name: i for i, name in enumerate(listed)}

    def key(folder: Path) -> tuple:
        if folder.name in rank:
            return (0, rank[folder.name], 0.0, folder.name)
        started = _first_start(folder)
        return (1, 0, started if started is not None else math.inf, folder.name)

    return sorted(subs, key=key)


def listed_order(path: Path) -> list[str]:
    """The names an order file lists (``[]``: none, or an unreadable file)."""
    try:
        data = loads_json(read_small(path, f"no {ORDER_FILE}"), str(path))
    except FileFormatError:
        return []
    names = data.get("experiments") if isinstance(data, dict) else None
    if not isinstance(names, list):
        return []
    return [n for n in names if isinstance(n, str)]


def _first_start(folder: Path) -> float | None:
    """The POSIX time the first recorded run of an experiment folder started (None: unknown)."""
    from datetime import datetime

    try:
        runs = read_meta(folder).get("runs", [])
    except FileFormatError:
        return None
    times = []
    for run in runs:
        started = run.get("started") if isinstance(run, Mapping) else None
        if isinstance(started, str):
            try:
                times.append(datetime.strptime(started, "%Y-%m-%dT%H:%M:%S%z").timestamp())
            except ValueError:
                continue
    return min(times) if times else None


def stored_seeds(directory: Path, spec: Any) -> dict[str, list[int]] | None:
    """Seeds recorded in the unit files' metadata, per algorithm (None if unreadable)."""
    names = [a.name for a in spec.algorithms]
    found: dict[str, dict[int, int]] = {}
    for path in sorted((directory / UNITS_DIR).glob("*.parquet")):
        try:
            kv = read_parquet(path, metadata_only=True, root=directory).metadata or {}
            a, s = (int(v) for v in kv[b"tlharl.unit"].decode().split("/"))
            seed = int(kv[b"tlharl.seed"].decode())
        except Exception:  # a damaged unit file only loses its seed in the report
            continue
        if 0 <= a < len(names):
            found.setdefault(names[a], {})[s] = seed
    if not found:
        return None
    per_algo = {k: [v[s] for s in sorted(v)] for k, v in found.items()}
    distinct = {tuple(v) for v in per_algo.values()}
    if len(distinct) == 1 and len(per_algo) == len(names):
        return {"every algorithm (sessions 0, 1, …)": list(next(iter(distinct)))}
    return {f"{k} (sessions 0, 1, …)": v for k, v in per_algo.items()}


def stored_runtime(meta: Mapping[str, Any]) -> float | None:
    """The seconds of every run recorded in ``meta.json`` added up (None if none is recorded)."""
    total = 0.0
    seen = False
    for run in meta.get("runs", []) or []:
        if not isinstance(run, Mapping):
            continue
        for key in ("seconds", "runtime_s", "wall_s", "elapsed_s"):
            v = run.get(key)
            if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
                total += float(v)
                seen = True
                break
    return total if seen else None


def transfer_paths(directory: str | Path, key: str) -> tuple[Path, Path]:
    """(table file, provider workdir) of the transfer (a provider's output) of key ``key``."""
    import hashlib

    name = hashlib.sha256(key.encode()).hexdigest()[:16]
    folder = Path(directory) / HEURISTICS_DIR
    return folder / f"{name}.npy", folder / name


def load_transfer(
    directory: str | Path, key: str, n_states: int | None = None
) -> np.ndarray | None:
    """The stored suggestion table of ``key``, or ``None`` when there is none to use.

    The file's header is checked first — integers of shape ``(n_states,)``
    when ``n_states`` is given — so a damaged or planted file that claims a
    gigantic shape is never read; like a damaged unit, it is recomputed.
    """
    path, _ = transfer_paths(directory, key)
    if not path.exists() and not path.is_symlink():
        return None
    try:
        return read_npy(path, [(n_states,)], kinds="iu", root=directory)
    except (OSError, ValueError):  # FileFormatError is a ValueError
        return None  # unreadable, a link or a FIFO: recompute


def transfer_provenance(directory: str | Path, key: str) -> dict[str, Any]:
    """The provenance record stored beside a transfer's table (empty if unreadable)."""
    path, _ = transfer_paths(directory, key)
    try:
        record = loads_json(
            read_small(path.with_suffix(".json"), "no provenance", directory),
            str(path.with_suffix(".json")),
        )
    except FileFormatError:
        return {}
    return record if isinstance(record, dict) else {}


def read_sources_index(directory: str | Path) -> dict[str, list[dict[str, Any]]]:
    """``heuristics/sources.json``: algorithm -> one record per heuristic source (source
    index, seed, coverage, the provider's diagnostics); empty when absent or unreadable."""
    path = Path(directory) / HEURISTICS_DIR / SOURCES_INDEX
    try:
        record = loads_json(
            read_small(path, "no sources index", directory), str(path), allow_nan=True
        )
    except FileFormatError:
        return {}
    algorithms = record.get("algorithms") if isinstance(record, dict) else None
    if not isinstance(algorithms, dict):
        return {}
    return {
        str(k): [r for r in v if isinstance(r, dict)]
        for k, v in algorithms.items()
        if isinstance(v, list)
    }
