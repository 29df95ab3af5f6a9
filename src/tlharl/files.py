"""Atomic file writes: every file tlharl writes appears whole or not at all.

A file is written to a temporary file in the same folder (named
``.tmp-<name>.<random>``), flushed to disk, given ordinary permissions
(0666 less the umask, as ``open`` would) and renamed over the target with
``os.replace``, which is atomic on POSIX. If writing fails, or the process
is interrupted, the temporary file is removed and the target is untouched.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO

import numpy as np

from tlharl.errors import FileFormatError

#: Prefix of the temporary files (folders that list their own files skip these).
TMP_PREFIX = ".tmp-"


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_MODE = _file_mode()  # mkstemp makes 0600 files; ours are ordinary files


@contextmanager
def atomic_file(path: str | os.PathLike[str], text: bool = False) -> Iterator[IO]:
    """Open a temporary file to write ``path``; on a clean exit it replaces ``path``.

    ``text=True`` gives a UTF-8 text handle with ``\\n`` line ends, else binary.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{TMP_PREFIX}{path.name}.", dir=path.parent or ".")
    try:
        os.fchmod(fd, _MODE)
        mode = {"mode": "w", "encoding": "utf-8", "newline": "\n"} if text else {"mode": "wb"}
        with os.fdopen(fd, **mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_file(path) as handle:
        handle.write(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_file(path, text=True) as handle:
        handle.write(text)


def read_npz(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, read with ``allow_pickle=False`` (no code runs).

    Raises:
        FileFormatError: a missing, truncated or non-``.npz`` file, or an array that
            would need unpickling (object arrays).
    """
    import zipfile

    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            if not isinstance(archive, np.lib.npyio.NpzFile):
                raise FileFormatError(f"{path}: not an .npz archive")
            return {name: archive[name] for name in archive.files}
    except FileFormatError:
        raise
    except ValueError as exc:  # object arrays (pickles) land here with allow_pickle=False
        raise FileFormatError(f"{path}: unreadable array ({exc})".splitlines()[0]) from None
    except (zipfile.BadZipFile, EOFError, OSError, KeyError) as exc:
        raise FileFormatError(
            f"{path}: truncated or not an .npz archive ({type(exc).__name__})"
        ) from None
