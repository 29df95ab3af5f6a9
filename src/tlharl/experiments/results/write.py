"""The results store of one experiment: a folder that a run fills and a rerun resumes.

The folder's layout and results columns are named in :mod:`.layout`
(:mod:`.read` reads them back). Every file is written to a temporary name in
its own folder and moved into place with ``os.replace`` (atomic on POSIX,
:mod:`tlharl.files`), so a run killed at any instant leaves only whole
files; stray temporaries are removed when a run starts. An exclusive
``flock`` on ``DIR/.lock`` keeps two runs out of one folder (the kernel
drops it when the process dies, even by SIGKILL).
"""

from __future__ import annotations

import io
import json
import os
import re
import stat
import sys
from collections.abc import Container, Iterator, Mapping
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tlharl.documents import loads_json
from tlharl.errors import FileFormatError, SpecError
from tlharl.experiments.inputs import first_change, input_identity, library_version
from tlharl.experiments.results import swap
from tlharl.experiments.results.layout import (
    HEURISTICS_DIR,
    LOCK_FILE,
    META_FILE,
    ORDER_FILE,
    RESULTS_FILE,
    SOURCE_COLUMN,
    SOURCES_INDEX,
    SPEC_FILE,
    SPEC_TOML,
    UNITS_DIR,
)
from tlharl.experiments.results.ledger import Ledger
from tlharl.experiments.results.read import (
    listed_order,
    load_transfer,
    read_meta,
    read_parquet,
    read_small,
    read_spec,
    transfer_paths,
    transfer_provenance,
)
from tlharl.experiments.spec import ExperimentSpec
from tlharl.files import (
    TMP_PREFIX,
    check_inside,
    check_owned,
    make_folders,
    read_npz,
    record_owned,
    write_bytes,
    write_text,
)
from tlharl.interrupts import deferred_interrupts

try:  # POSIX only; elsewhere runs are simply not locked
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

_TMP_PREFIX = TMP_PREFIX


def atomic_write_table(path: Path, table: pa.Table, root: Path | None = None) -> None:
    """Write a Parquet file atomically (never through a link below ``root``)."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    write_bytes(path, sink.getvalue().to_pybytes(), root=root)


def record_experiment_order(out: str | Path, names: list[str]) -> None:
    """Write ``out/experiments.json`` (:data:`.layout.ORDER_FILE`): ``names`` first, in their
    order, then the experiments an earlier call listed (so ``tlharl report OUT`` shows the
    experiments as they were asked for, not in folder order)."""
    path = Path(out) / ORDER_FILE
    check_owned(out, [path], claim=True)  # a file tlharl did not write: refused
    earlier = [n for n in listed_order(path) if n not in names]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(
        path, json.dumps({"experiments": [*names, *earlier]}, indent=2, ensure_ascii=False) + "\n"
    )
    record_owned(out, [path])


def _slug(name: str) -> str:
    slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return slug[:40] or "algorithm"


# --------------------------------------------------------------------------- the store


class ResultStore:
    """One experiment's folder, opened for a run (use :meth:`open` as a context manager).

    Every folder and file the store creates is recorded in its :attr:`ledger`
    (:mod:`.ledger`), so that a run stopped before its first unit removes
    exactly what it made.
    """

    def __init__(
        self,
        directory: Path,
        spec: ExperimentSpec,
        ledger: Ledger | None = None,
        replaces: Path | None = None,
    ) -> None:
        self.spec = spec
        self.ledger = ledger if ledger is not None else Ledger()
        self._digest = spec.digest()
        self._inputs = input_identity(spec)
        self._replaces = replaces
        self._at(directory)

    def _at(self, directory: Path) -> None:
        self.directory = directory
        self.units_dir = directory / UNITS_DIR
        self.heuristics_dir = directory / HEURISTICS_DIR

    def _write_text(self, path: Path, text: str) -> None:
        """Write ``path`` atomically, never through a link below the folder, and record it."""
        self.ledger.created(path, path.exists())  # first: an interrupted write is undone too
        write_text(path, text, root=self.directory)

    def _write_bytes(self, path: Path, data: bytes) -> None:
        self.ledger.created(path, path.exists())
        write_bytes(path, data, root=self.directory)

    # ------------------------------------------------------------ opening

    @classmethod
    @contextmanager
    def open(
        cls,
        directory: str | Path,
        spec: ExperimentSpec,
        *,
        ledger: Ledger | None = None,
        fresh: bool = False,
    ) -> Iterator[ResultStore]:
        """Open (creating or resuming) the folder for ``spec``, holding its lock.

        With ``fresh``, a folder holding results (of this spec or another, from
        other inputs or not) is recomputed: the run fills a hidden sibling
        folder, which replaces the old one when its first unit is written
        (:meth:`write_unit`, :mod:`.swap`); until then the old results are
        untouched. What a fresh run killed mid-swap left is settled first
        (:func:`.swap.recover`).

        Raises:
            SpecError: the folder holds results of a different spec or from other
                inputs (:mod:`tlharl.experiments.inputs`) and ``fresh`` is not
                given, holds files that are not tlharl results, or another run
                holds its lock. Nothing is written in those cases.
        """
        ledger = ledger if ledger is not None else Ledger()
        directory = Path(directory)
        swap.recover(directory)  # what a killed --fresh run left (.swap)
        if directory.exists() and not directory.is_dir():
            raise SpecError(f"{directory} exists and is not a folder")
        if directory.is_dir():
            cls.check_folder(directory, spec, fresh=fresh)
        replaces = directory if fresh and (directory / SPEC_FILE).exists() else None
        with ExitStack() as stack:
            if replaces is not None:  # keep other runs out of the results being replaced
                stack.enter_context(cls._locked(replaces, ledger))
                directory = swap.fresh_folder(directory)
            ledger.mkdir(directory)
            stack.enter_context(cls._locked(directory, ledger))
            if replaces is None and (directory / SPEC_FILE).exists():  # re-check under the lock
                cls.check_folder(directory, spec)
            store = cls(directory, spec, ledger, replaces)
            store._prepare()
            yield store

    @staticmethod
    def check_folder(directory: Path, spec: ExperimentSpec, *, fresh: bool = False) -> None:
        """Refuse (SpecError) a folder that :meth:`open` would refuse; write nothing.

        A missing or empty folder, or one holding results of the same run
        identity computed from the same inputs (:func:`.inputs.input_identity`:
        named files, imported modules, tlharl's version), is accepted; with
        ``fresh``, any folder of tlharl results is.
        """
        directory = Path(directory)
        if not directory.is_dir():
            return
        entries = [p.name for p in directory.iterdir() if not p.name.startswith(_TMP_PREFIX)]
        if SPEC_FILE not in entries:
            foreign = sorted(set(entries) - {LOCK_FILE})
            if foreign:
                raise SpecError(
                    f"{directory} holds files that are not tlharl results ({', '.join(foreign[:3])}"
                    f"{', ...' if len(foreign) > 3 else ''}); choose an empty or new --out folder"
                )
            return
        if fresh:
            return
        stored = read_spec(directory)
        if stored.run_identity() != spec.run_identity():
            diff = _first_difference(stored.run_identity(), spec.run_identity())
            raise SpecError(
                f"{directory} holds results of a different spec ({diff}); nothing was changed. "
                "Rerun with --fresh to recompute them, or use another --out folder"
            )
        meta = read_meta(directory)
        stored_inputs = meta.get("inputs")
        if isinstance(stored_inputs, dict):
            change = first_change(stored_inputs, input_identity(spec))
        else:  # written before inputs were recorded: only the version is known
            version = meta.get("tlharl_version")
            change = (
                None
                if version in (None, library_version())
                else (f"they were computed by tlharl {version}, this is tlharl {library_version()}")
            )
        if change is not None:
            raise SpecError(
                f"{directory} holds results computed from other inputs ({change}); nothing "
                "was changed. Rerun with --fresh to recompute them, or use another --out folder"
            )

    @staticmethod
    @contextmanager
    def _locked(directory: Path, ledger: Ledger) -> Iterator[None]:
        if fcntl is None:  # pragma: no cover
            yield
            return
        path = directory / LOCK_FILE
        check_inside(path)
        ledger.created(path, os.path.lexists(path))  # before it exists: never left behind
        try:  # never through a planted link (O_NOFOLLOW), never a FIFO (O_NONBLOCK)
            fd = os.open(
                path,
                os.O_RDWR
                | os.O_CREAT
                | os.O_NONBLOCK
                | os.O_NOFOLLOW
                | getattr(os, "O_CLOEXEC", 0),
                0o666,
            )
        except OSError as exc:
            raise SpecError(
                f"{path}: cannot open the lock ({exc.strerror or exc}); "
                "refused (a lock is a regular file, never a link)"
            ) from None
        fh = os.fdopen(fd, "r+b")
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise SpecError(
                    f"{path}: not a regular file; refused (a lock is a regular file, never a link)"
                )
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise SpecError(f"{directory} is in use by another tlharl run") from None
            yield
        finally:
            fh.close()

    def _prepare(self) -> None:
        for folder in (self.directory, self.units_dir, self.heuristics_dir):
            check_inside(folder / "x", self.directory)  # a planted link or FIFO: one line
            self.ledger.mkdir(folder)  # recorded, so that an early stop removes it
            make_folders(folder, self.directory)  # and never a link on the way
            for stray in folder.glob(_TMP_PREFIX + "*"):
                with suppress(OSError):
                    stray.unlink()
        # The report-only fields (title, claims, ...) may change between runs; store the latest.
        self._write_text(self.directory / SPEC_FILE, self.spec.to_json())
        self._write_text(self.directory / SPEC_TOML, self.spec.to_toml())
        meta = read_meta(self.directory)
        meta.setdefault("tlharl_version", library_version())
        meta["spec_digest"] = self._digest
        meta["inputs"] = self._inputs
        meta.setdefault("runs", [])
        self.write_meta(meta)

    # ------------------------------------------------------------ metadata

    def write_meta(self, meta: Mapping[str, Any]) -> None:
        self._write_text(self.directory / META_FILE, json.dumps(meta, indent=2) + "\n")

    def record_run(self, record: Mapping[str, Any]) -> None:
        """Append one run record (backend, units computed, seconds, ...) to ``meta.json``."""
        meta = read_meta(self.directory)
        meta.setdefault("runs", []).append(dict(record))
        meta["tlharl_version"] = library_version()
        meta["python"] = sys.version.split()[0]
        meta["numpy"] = np.__version__
        meta["pyarrow"] = pa.__version__
        self.write_meta(meta)

    def record_env(self, action_names: tuple[str, ...], max_steps: int | None) -> None:
        """Store in ``meta.json`` what only the environment's code can tell the report (its
        action names and episode limit), so reading the folder never builds the env."""
        meta = read_meta(self.directory)
        meta["env"] = {
            "action_names": [str(n) for n in action_names],
            "max_steps": int(max_steps) if max_steps else None,
        }
        self.write_meta(meta)

    # ------------------------------------------------------------ heuristics

    def transfer_paths(self, key: str) -> tuple[Path, Path]:
        """(table file, provider workdir) of source ``key`` (:func:`.read.transfer_paths`)."""
        return transfer_paths(self.directory, key)

    def make_workdir(self, key: str) -> Path:
        """The workdir of source ``key``'s provider, created inside this folder: a link (or a
        FIFO, a file) planted for it or for ``heuristics/`` is refused in one line, so what
        the provider writes there never lands outside the folder."""
        _, workdir = self.transfer_paths(key)
        check_inside(workdir / "x", self.directory)
        self.ledger.mkdir(workdir)
        return make_folders(workdir, self.directory)

    @contextmanager
    def provider_workdir(self, key: str) -> Iterator[Path]:
        """The workdir of source ``key``'s provider (created: :meth:`make_workdir`); what the
        provider writes in a workdir this run created is recorded as the run's when the
        block ends."""
        workdir = self.make_workdir(key)
        try:
            yield workdir
        finally:
            self.ledger.adopt(workdir)

    def load_transfer(self, key: str, n_states: int | None = None) -> np.ndarray | None:
        """The stored suggestion table of ``key`` (:func:`.read.load_transfer`)."""
        return load_transfer(self.directory, key, n_states)

    def transfer_provenance(self, key: str) -> dict[str, Any]:
        """The provenance record beside a heuristic table (:func:`.read.transfer_provenance`)."""
        return transfer_provenance(self.directory, key)

    def save_transfer(self, key: str, table: np.ndarray, provenance: Mapping[str, Any]) -> None:
        path, _ = self.transfer_paths(key)
        buf = _npy_bytes(np.ascontiguousarray(table, dtype=np.int64))
        self._write_text(path.with_suffix(".json"), json.dumps(dict(provenance), indent=2) + "\n")
        self._write_bytes(path, buf)

    def save_values(self, key: str, arrays: Mapping[str, np.ndarray]) -> None:
        """The float arrays a transfer gave beside its suggestions (``similarity``, ``q``),
        as ``<key>.values.npz`` (no pickle); nothing is written for none."""
        if not arrays:
            return
        path, _ = self.transfer_paths(key)
        buf = io.BytesIO()
        np.savez(buf, **{k: np.ascontiguousarray(v, dtype=np.float64) for k, v in arrays.items()})
        self._write_bytes(path.with_suffix(".values.npz"), buf.getvalue())

    def load_values(
        self, key: str, n_states: int | None = None, n_actions: int | None = None
    ) -> dict[str, np.ndarray] | None:
        """The arrays of :meth:`save_values` (``{}``: none stored; ``None``: unreadable, or
        of another shape than ``(n_states,)`` / ``(n_states, n_actions)``: recomputed).

        The file's headers are checked before any data is read (a planted file
        claiming a gigantic array is never loaded)."""
        path, _ = self.transfer_paths(key)
        path = path.with_suffix(".values.npz")
        if not path.exists() and not path.is_symlink():
            return {}
        shapes = None
        if n_states is not None and n_actions is not None:
            shapes = {"similarity": [(n_states,)], "q": [(n_states, n_actions)]}
        try:
            return read_npz(path, shapes, context="a stored transfer needs")
        except (OSError, FileFormatError):
            return None

    def write_sources_index(self, action_names: tuple[str, ...] = ()) -> None:
        """Write ``heuristics/sources.json`` (module docstring) from the stored tables."""
        index: dict[str, list[dict[str, Any]]] = {}
        for algorithm in self.spec.algorithms:
            if algorithm.provider is None:
                continue
            records = []
            for source in range(min(algorithm.sources, self.spec.sessions)):
                key = algorithm.transfer_key(source)
                path, workdir = self.transfer_paths(key)
                table = self.load_transfer(key)
                if table is None:
                    continue
                counts = np.bincount(table[table >= 0], minlength=len(action_names) or 1)
                names = action_names or tuple(str(a) for a in range(counts.size))
                diagnostics = None
                with suppress(OSError, FileFormatError):
                    diagnostics = loads_json(
                        read_small(workdir / "diagnostics.json", "none", self.directory),
                        str(workdir / "diagnostics.json"),
                        allow_nan=True,
                    )
                records.append(
                    {
                        "source": source,
                        "seed": self.transfer_provenance(key).get("seed"),
                        "table": path.name,
                        "workdir": workdir.name,
                        "sessions": [
                            s for s in range(self.spec.sessions) if algorithm.uses_source(s, source)
                        ],
                        "states": int(table.size),
                        "suggested_states": int(np.count_nonzero(table >= 0)),
                        "coverage": float(np.mean(table >= 0)) if table.size else 0.0,
                        "action_counts": {n: int(c) for n, c in zip(names, counts, strict=False)},
                        "diagnostics": diagnostics,
                    }
                )
            index[algorithm.name] = records
        self._write_text(
            self.heuristics_dir / SOURCES_INDEX,
            json.dumps({"algorithms": index}, indent=2, ensure_ascii=False) + "\n",
        )

    # ------------------------------------------------------------ units

    def unit_path(self, algorithm_index: int, session: int) -> Path:
        name = self.spec.algorithms[algorithm_index].name
        return self.units_dir / f"{algorithm_index:02d}-{_slug(name)}-s{session:05d}.parquet"

    def unit_names(self) -> frozenset[str]:
        """The names in the units folder, listed once (links and FIFOs included, so that
        :meth:`unit_done` still refuses them); empty when the folder does not exist yet."""
        try:
            with os.scandir(self.units_dir) as entries:
                return frozenset(entry.name for entry in entries)
        except FileNotFoundError:
            return frozenset()

    def unit_done(
        self, algorithm_index: int, session: int, present: Container[str] | None = None
    ) -> bool:
        """Whether the unit's file exists, is readable and belongs to this spec.

        ``present``: the units folder's names (:meth:`unit_names`), so that a resume of
        many units lists the folder once instead of asking for each file."""
        path = self.unit_path(algorithm_index, session)
        if present is not None and path.name not in present:
            return False
        if not path.exists() and not path.is_symlink():
            return False
        check_inside(path, self.directory)  # a planted link or FIFO: refused in one line
        try:
            meta = read_parquet(path, metadata_only=True, root=self.directory)
        except FileFormatError:
            return False
        kv = meta.metadata or {}
        return (
            meta.num_rows == self.spec.episodes
            and kv.get(b"tlharl.spec_digest") == self._digest.encode()
            and kv.get(b"tlharl.unit") == f"{algorithm_index}/{session}".encode()
        )

    def write_unit(
        self, algorithm_index: int, session: int, seed: int, metrics: Mapping[str, np.ndarray]
    ) -> None:
        """Write one finished unit atomically (a fresh run's first one then replaces the old
        results folder: :meth:`open`)."""
        episodes = self.spec.episodes
        name = self.spec.algorithms[algorithm_index].name
        columns: dict[str, pa.Array] = {
            "algorithm": pa.array([name] * episodes, type=pa.string()),
            "session": pa.array(np.full(episodes, session, dtype=np.int64)),
            "episode": pa.array(np.arange(1, episodes + 1, dtype=np.int64)),
            SOURCE_COLUMN: pa.array(
                np.full(
                    episodes,
                    self.spec.algorithms[algorithm_index].source_of(session),
                    dtype=np.int64,
                )
            ),
        }
        for metric, values in metrics.items():
            values = np.asarray(values)
            if values.shape != (episodes,):
                raise ValueError(
                    f"metric {metric!r} has shape {values.shape}, expected ({episodes},)"
                )
            columns[metric] = pa.array(values)
        table = pa.table(columns).replace_schema_metadata(
            {
                "tlharl.spec_digest": self._digest,
                "tlharl.unit": f"{algorithm_index}/{session}",
                "tlharl.seed": str(seed),
                "tlharl.version": library_version(),
            }
        )
        atomic_write_table(self.unit_path(algorithm_index, session), table, self.directory)
        if self._replaces is not None:
            self._replace_old()

    def _replace_old(self) -> None:
        """Move this fresh run's folder over the results it recomputes (then delete those)."""
        target, self._replaces = self._replaces, None
        with deferred_interrupts():  # the folder moved and the store told so, or neither
            swap.swap_in(self.directory, target)
            self._at(target)

    def merge(self) -> Path:
        """Merge every unit into ``results.parquet`` (algorithms in spec order, then sessions)."""
        tables = []
        for a in range(len(self.spec.algorithms)):
            for s in range(self.spec.sessions):
                t = read_parquet(
                    self.unit_path(a, s), root=self.directory, max_rows=self.spec.episodes
                )
                tables.append(t.replace_schema_metadata(None))
        try:
            # units of algorithms without a heuristic (or written by an older tlharl) lack the
            # optional columns: null there
            merged = pa.concat_tables(tables, promote_options="default")
        except pa.ArrowInvalid as exc:
            raise FileFormatError(
                f"{self.units_dir}: unit files disagree on their columns "
                f"({exc}); delete the folder or use another --out"
            ) from None
        merged = merged.replace_schema_metadata(
            {
                "tlharl.spec_digest": self._digest,
                "tlharl.version": library_version(),
                "tlharl.episode_base": "1",
            }
        )
        path = self.directory / RESULTS_FILE
        atomic_write_table(path, merged, self.directory)
        return path


def _npy_bytes(array: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def _first_difference(a: Any, b: Any, path: str = "") -> str:
    """A short description of the first place two canonical dicts differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            if k not in a or k not in b:
                return f"{path}{k}: only in the {'stored' if k in a else 'new'} spec"
            if a[k] != b[k]:
                return _first_difference(a[k], b[k], f"{path}{k}.")
        return path.rstrip(".") or "?"
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x != y:
                return _first_difference(x, y, f"{path.rstrip('.')}[{i}].")
    return f"{path.rstrip('.')}: stored {_short(a)}, new {_short(b)}"


def _short(value: Any) -> str:
    text = json.dumps(value, ensure_ascii=False)
    return text if len(text) <= 60 else text[:57] + "..."
