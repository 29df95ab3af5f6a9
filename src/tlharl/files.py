"""Files read and written safely: atomic writes that stay inside their folder, bounded reads.

A file is written to a temporary file in the same folder (named
``.tmp-<name>.<pid>.<random>``, created with ``O_EXCL``), flushed to disk, given
ordinary permissions (0666 less the umask, as ``open`` would) and renamed
over the target with ``os.replace``, which is atomic on POSIX. If writing
fails, or the process is interrupted — at any instant, the temporary's name
being known before it exists — the temporary file is removed and the target
is untouched. A write never follows a symbolic link: the target, its
folder and (given ``root``) every folder between ``root`` and the target
must be real (``lstat``), so a link planted in a results folder cannot send
a write outside it.

Reads accept regular files only (:func:`open_regular`: ``lstat`` first, then
``O_NONBLOCK`` + ``fstat``, so a FIFO, a device or a socket is refused in one
line and never blocks), and ``.npz`` archives are read member by member,
each member's declared size checked against its header before it is inflated.
"""

from __future__ import annotations

import math
import os
import stat
import zipfile
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from secrets import token_hex
from typing import IO

import numpy as np

from tlharl.errors import FileFormatError

#: Prefix of the temporary files (folders that list their own files skip these).
TMP_PREFIX = ".tmp-"


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_MODE = _file_mode()  # a temporary is made 0600 (as mkstemp does); ours are ordinary files
#: How a temporary is created: new (never an existing file or a link), not inherited.
_TMP_FLAGS = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)


#: Folders whose stale temporaries this process has already removed.
_SWEPT: set[str] = set()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # another user's process, or not a pid we can judge: leave its file
    return True


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries (``.tmp-<name>.<pid>.<random>``) of processes that are gone.

    A process killed with SIGKILL cannot remove its temporary file; the next
    write into the same folder does (once per folder and process). Files of a
    live process, and files not named by this module, are left alone.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(TMP_PREFIX):
            continue
        parts = entry.name.rsplit(".", 2)
        if len(parts) != 3 or not parts[1].isdigit() or _alive(int(parts[1])):
            continue
        with suppress(OSError):
            os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


_KINDS = (
    (stat.S_ISLNK, "symbolic link"),
    (stat.S_ISFIFO, "FIFO"),
    (stat.S_ISSOCK, "socket"),
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
    (stat.S_ISDIR, "folder"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "special file")


def check_folders(
    path: str | os.PathLike[str], root: str | os.PathLike[str], *, reading: bool = False
) -> None:
    """Refuse (FileFormatError, one line) a ``path`` below ``root`` reached through a link:
    every folder between ``root`` (the folder the user named, which may itself be a link)
    and ``path``'s own folder must be a real folder (``lstat``). A folder that does not
    exist yet ends the check (nothing below it exists either)."""
    path = Path(path)
    try:
        rel = path.parent.relative_to(root)
    except ValueError:
        rel = Path()
    for i in range(len(rel.parts)):
        folder = Path(root).joinpath(*rel.parts[: i + 1])
        try:
            mode = os.lstat(folder).st_mode
        except OSError:
            break
        if not stat.S_ISDIR(mode):
            verb = ("read", "reads") if reading else ("write", "writes")
            raise FileFormatError(
                f"{folder}: a {_kind(mode)}, not a folder; refused to "
                f"{verb[0]} through it ({verb[1]} never follow links)"
            )


def check_inside(path: str | os.PathLike[str], root: str | os.PathLike[str] | None = None) -> None:
    """Refuse (FileFormatError, one line) a write to ``path`` that a link would redirect.

    ``path`` itself, if it exists, must be a regular file (not a symbolic link,
    FIFO, ...); given ``root``, every folder below ``root`` down to ``path``'s
    own must be a real folder (``root`` itself, the folder the user named, may be
    a link).
    """
    path = Path(path)
    if root is not None:
        check_folders(path, root)
    try:
        mode = os.lstat(path).st_mode
    except OSError:
        return
    if not stat.S_ISREG(mode):
        raise FileFormatError(
            f"{path}: a {_kind(mode)}, not a regular file; refused to "
            "overwrite it (writes never follow links)"
        )


def make_folders(folder: str | os.PathLike[str], root: str | os.PathLike[str]) -> Path:
    """``mkdir -p`` of ``folder`` below ``root``, refusing a link or file on the way."""
    folder, root = Path(folder), Path(root)
    check_inside(folder / "x", root)
    folder.mkdir(parents=True, exist_ok=True)
    check_inside(folder / "x", root)  # nothing swapped in while creating
    return folder


@contextmanager
def atomic_file(
    path: str | os.PathLike[str], text: bool = False, root: str | os.PathLike[str] | None = None
) -> Iterator[IO]:
    """Open a temporary file to write ``path``; on a clean exit it replaces ``path``.

    ``text=True`` gives a UTF-8 text handle with ``\\n`` line ends, else binary.
    An ``OSError`` without a file name (a full disk, a quota) is raised again
    naming ``path``. A link at ``path``, at its folder or at any folder below
    ``root`` is refused (:func:`check_inside`) before anything is written.
    """
    path = Path(path)
    check_inside(path, root)
    folder = path.parent or Path(".")
    key = os.path.abspath(folder)
    if key not in _SWEPT:
        remove_stale_temporaries(folder)
        _SWEPT.add(key)
    tmp = None
    try:  # the name is known before the file exists: an interrupt at any moment removes it
        while True:
            tmp = os.path.join(folder, f"{TMP_PREFIX}{path.name}.{os.getpid()}.{token_hex(6)}")
            try:
                fd = os.open(tmp, _TMP_FLAGS, 0o600)
                break
            except FileExistsError:  # a stale one of an earlier process with this pid
                tmp = None
        os.fchmod(fd, _MODE)
        mode = {"mode": "w", "encoding": "utf-8", "newline": "\n"} if text else {"mode": "wb"}
        with os.fdopen(fd, **mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            with suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise


def write_bytes(
    path: str | os.PathLike[str], data: bytes, root: str | os.PathLike[str] | None = None
) -> None:
    """Write ``data`` to ``path`` atomically (never through a link below ``root``)."""
    with atomic_file(path, root=root) as handle:
        handle.write(data)


def write_text(
    path: str | os.PathLike[str], text: str, root: str | os.PathLike[str] | None = None
) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (never through a link below ``root``)."""
    with atomic_file(path, text=True, root=root) as handle:
        handle.write(text)


def open_regular(
    path: str | os.PathLike[str],
    *,
    follow: bool = True,
    root: str | os.PathLike[str] | None = None,
) -> IO[bytes]:
    """``path`` opened for binary reading if it is a regular file (FileFormatError otherwise).

    A FIFO, device or socket is refused from ``lstat``/``stat`` before it is
    opened, and again from ``fstat`` of a descriptor opened with ``O_NONBLOCK``
    (so a file swapped for a FIFO in between cannot block). ``follow=False``
    refuses a symbolic link too (``O_NOFOLLOW``): files inside a results folder.
    ``root`` (the results folder ``path`` lies in; implies ``follow=False``) refuses a
    link at any folder between it and ``path`` too (:func:`check_folders`).

    Raises:
        FileNotFoundError: no such file (callers word their own message).
        FileFormatError: not a regular file, a link when ``follow`` is false, or unreadable.
    """
    path = Path(path)
    if root is not None:
        follow = False
        check_folders(path, root, reading=True)
    try:
        mode = (os.stat if follow else os.lstat)(path).st_mode
        if not stat.S_ISREG(mode):
            raise FileFormatError(f"{path}: a {_kind(mode)}, not a regular file; refused")
        flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
        if not follow:
            flags |= getattr(os, "O_NOFOLLOW", 0)
        fd = os.open(path, flags)
    except (FileNotFoundError, FileFormatError):
        raise
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise FileFormatError(f"{path}: a {_kind(mode)}, not a regular file; refused")
    return os.fdopen(fd, "rb")


def read_regular(
    path: str | os.PathLike[str],
    max_bytes: int,
    *,
    follow: bool = True,
    root: str | os.PathLike[str] | None = None,
) -> bytes:
    """The bytes of the regular file ``path`` (:func:`open_regular`), at most ``max_bytes``.

    Raises:
        FileNotFoundError: no such file.
        FileFormatError: not a regular file, larger than ``max_bytes``, or unreadable.
    """
    with open_regular(path, follow=follow, root=root) as handle:
        size = os.fstat(handle.fileno()).st_size
        if size > max_bytes:
            raise FileFormatError(f"{path}: {size} bytes, more than the {max_bytes} accepted")
        try:
            data = handle.read(max_bytes + 1)
        except OSError as exc:
            raise FileFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise FileFormatError(f"{path}: more than the {max_bytes} bytes accepted")
    return data


#: Largest total of array bytes an ``.npz`` may declare unless the caller allows more.
MAX_NPZ_BYTES = 2 * 1024**3

#: An accepted shape: a tuple of sizes, ``None`` for any size along that axis.
Shape = tuple[int | None, ...]


def _shape_text(shapes: Sequence[Shape]) -> str:
    def one(shape: Shape) -> str:
        if not shape:
            return "a scalar (shape ())"
        if all(n is None for n in shape):
            return f"a {len(shape)}-d array"
        sizes = ", ".join("any" if n is None else str(n) for n in shape)
        return f"({sizes},)" if len(shape) == 1 else f"({sizes})"

    return " or ".join(one(s) for s in shapes)


def _fits(shape: tuple[int, ...], accepted: Sequence[Shape]) -> bool:
    return any(
        len(shape) == len(a) and all(n is None or n == m for n, m in zip(a, shape, strict=True))
        for a in accepted
    )


def npy_header(handle: IO[bytes], where: str) -> tuple[tuple[int, ...], np.dtype, int]:
    """Shape, dtype and data size (bytes) of the ``.npy`` array at ``handle``, from its header.

    Reads only the header, so a file that claims a gigantic shape costs nothing.

    Raises:
        FileFormatError: not an ``.npy`` header, an unsupported version, or an object
            dtype (which would need unpickling).
    """
    fmt = np.lib.format
    try:
        version = fmt.read_magic(handle)
        if version == (1, 0):
            shape, _, dtype = fmt.read_array_header_1_0(handle)
        elif version == (2, 0):
            shape, _, dtype = fmt.read_array_header_2_0(handle)
        else:
            raise FileFormatError(f"{where}: .npy format version {version} is not supported")
    except FileFormatError:
        raise
    except (ValueError, EOFError, OSError) as exc:
        raise FileFormatError(f"{where}: not an .npy array ({str(exc).splitlines()[0]})") from None
    if dtype.hasobject:
        raise FileFormatError(
            f"{where}: unreadable object array (refused: loading it would unpickle)"
        )
    return shape, dtype, math.prod(shape) * dtype.itemsize


def check_npy_file(
    path: str | os.PathLike[str],
    accepted: Sequence[Shape],
    kinds: str = "biuf",
    *,
    follow: bool = True,
    root: str | os.PathLike[str] | None = None,
) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of a plain ``.npy`` file, checked from its header before any read.

    Raises:
        FileFormatError: not a regular file, an unreadable header, a shape not in
            ``accepted``, a dtype kind not in ``kinds``, or less data in the file than
            the header claims.
    """
    path = Path(path)
    try:
        with open_regular(path, follow=follow, root=root) as handle:
            shape, dtype, nbytes = npy_header(handle, str(path))
            held = os.fstat(handle.fileno()).st_size - handle.tell()
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not _fits(shape, accepted):
        raise FileFormatError(f"{path}: claims shape {shape}, expected {_shape_text(accepted)}")
    if dtype.kind not in kinds:
        raise FileFormatError(f"{path}: dtype {dtype} is not accepted here")
    if nbytes > held:
        raise FileFormatError(f"{path}: claims {nbytes} bytes of data, holds {held} (truncated)")
    return shape, dtype


def read_npy(
    path: str | os.PathLike[str],
    accepted: Sequence[Shape],
    kinds: str = "biuf",
    *,
    follow: bool = True,
    root: str | os.PathLike[str] | None = None,
) -> np.ndarray:
    """A plain ``.npy`` array, its header checked (:func:`check_npy_file`) before its data
    is read from the same descriptor (``allow_pickle=False``)."""
    path = Path(path)
    check_npy_file(path, accepted, kinds, follow=follow, root=root)
    try:
        with open_regular(path, follow=follow, root=root) as handle:
            shape, _, _ = npy_header(handle, str(path))
            if not _fits(shape, accepted):  # replaced since the check
                raise FileFormatError(
                    f"{path}: claims shape {shape}, expected {_shape_text(accepted)}"
                )
            handle.seek(0)
            return np.lib.format.read_array(handle, allow_pickle=False)
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise FileFormatError(f"{path}: unreadable array ({exc})".splitlines()[0]) from None


#: An ``.npz`` member tlharl does not read is refused above this declared size (bytes).
MAX_EXTRA_MEMBER_BYTES = 64 * 1024
#: Largest text member (a JSON metadata string, a list of names) read from an ``.npz``.
MAX_TEXT_BYTES = 64 * 2**20


def _check_dtype(dtype: np.dtype, nbytes: int, where: str) -> None:
    """Refuse, before a member is inflated, a dtype no tlharl array has: numbers wider than
    8 bytes, structured or void records, dates; text above :data:`MAX_TEXT_BYTES`. So a
    member of the expected shape cannot hold more than that shape of plain numbers."""
    if dtype.fields is None and dtype.subdtype is None:
        if dtype.kind in "biuf" and dtype.itemsize <= 8:
            return
        if dtype.kind in "US":
            if nbytes <= MAX_TEXT_BYTES:
                return
            raise FileFormatError(
                f"{where} holds {nbytes} bytes of text, more than the {MAX_TEXT_BYTES} accepted"
            )
    raise FileFormatError(
        f"{where} has dtype {dtype.str}, which no tlharl array has (numbers of at most 8 "
        "bytes, or text)"
    )


def _checked_member(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo, where: str
) -> tuple[tuple[int, ...], np.dtype, int]:
    """A member's ``.npy`` header, checked against its zip entry's declared size before any
    data is inflated: ``(shape, dtype, bytes of data)``."""
    with archive.open(info) as member:
        shape, dtype, nbytes = npy_header(member, where)
        header_size = member.tell()
    held = info.file_size - header_size
    if nbytes > held:
        raise FileFormatError(
            f"{where} claims shape {shape} ({nbytes} bytes) but holds {max(held, 0)} bytes"
        )
    if held > nbytes + 64:
        raise FileFormatError(
            f"{where} declares {info.file_size} bytes, more than its shape {shape} needs"
        )
    _check_dtype(dtype, nbytes, where)
    return shape, dtype, nbytes


def _members(
    archive: zipfile.ZipFile,
    path: Path,
    max_bytes: int,
    wanted: Callable[[str], bool],
    skip: Sequence[str],
    shapes: Mapping[str, Sequence[Shape]],
    context: str,
) -> dict[str, tuple[zipfile.ZipInfo, tuple[int, ...], np.dtype]]:
    """The members to read, each checked from its zip entry and ``.npy`` header first."""
    out: dict[str, tuple[zipfile.ZipInfo, tuple[int, ...], np.dtype]] = {}
    total = 0
    for info in archive.infolist():
        name = info.filename
        where = f"{path}: member {name!r}"
        if not name.endswith(".npy"):
            raise FileFormatError(f"{where} is not an .npy array")
        stem = name[:-4]
        if stem in out:
            raise FileFormatError(f"{where} appears twice")
        if any(stem.startswith(prefix) for prefix in skip):
            continue  # known and not needed here: never inflated
        if not wanted(stem):
            if info.file_size > MAX_EXTRA_MEMBER_BYTES:
                raise FileFormatError(
                    f"{where} is not one tlharl reads and declares "
                    f"{info.file_size} bytes (an extra member may hold at "
                    f"most {MAX_EXTRA_MEMBER_BYTES})"
                )
            continue
        shape, dtype, nbytes = _checked_member(archive, info, where)
        if stem in shapes and not _fits(shape, shapes[stem]):
            raise FileFormatError(
                f"{path}: {stem!r} has shape {shape}, {context} {_shape_text(shapes[stem])}"
            )
        total += nbytes
        if total > max_bytes:
            raise FileFormatError(
                f"{where} claims shape {shape}: the arrays would need "
                f"more than the {max_bytes} bytes allowed"
            )
        out[stem] = info, shape, dtype
    return out


@contextmanager
def _archive(path: Path) -> Iterator[zipfile.ZipFile]:
    try:
        handle = open_regular(path)
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    with handle:
        try:
            if not zipfile.is_zipfile(handle):
                handle.seek(0)
                single = handle.read(6) == b"\x93NUMPY"
                raise FileFormatError(
                    f"{path}: truncated or not an .npz archive"
                    + (" (it is a single .npy array)" if single else "")
                )
            handle.seek(0)
            with zipfile.ZipFile(handle) as archive:
                yield archive
        except FileFormatError:
            raise
        except (
            zipfile.BadZipFile,
            zipfile.LargeZipFile,
            EOFError,
            OSError,
            ValueError,
            NotImplementedError,
            RuntimeError,
            zlib.error,
        ) as exc:
            raise FileFormatError(
                f"{path}: truncated or not an .npz archive ({type(exc).__name__})"
            ) from None


def npz_headers(
    path: str | os.PathLike[str], max_bytes: int = MAX_NPZ_BYTES
) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of every array of an ``.npz`` archive, from the headers alone.

    Raises:
        FileFormatError: a missing or non-regular file, a file that is not a zip of
            ``.npy`` arrays (a plain ``np.save`` file, for instance), an object array, a
            member that claims more data than it holds, or arrays that claim more than
            ``max_bytes`` in total.
    """
    path = Path(path)
    with _archive(path) as archive:
        members = _members(archive, path, max_bytes, lambda _: True, (), {}, "expected")
    return {name: (shape, dtype) for name, (_, shape, dtype) in members.items()}


def read_npz(
    path: str | os.PathLike[str],
    shapes: Mapping[str, Sequence[Shape]] | None = None,
    *,
    context: str = "expected",
    max_bytes: int = MAX_NPZ_BYTES,
    names: Sequence[str] | None = None,
    skip: Sequence[str] = (),
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file tlharl reads, with ``allow_pickle=False`` (no code runs).

    The members read are ``names``, else the keys of ``shapes`` and any member
    of at most :data:`MAX_EXTRA_MEMBER_BYTES` (a larger member tlharl does not
    know is refused); members whose name starts with a prefix in ``skip`` are
    known and never read. Before any data is inflated, each member read has its
    ``.npy`` header checked against its zip entry's declared size and, if named
    in ``shapes``, against one of its accepted shapes (``context`` opens the
    message's second half: "tlharl/FrozenLake-v0 needs"); their total is at
    most ``max_bytes``. Each member is then read exactly as its header says.

    Raises:
        FileFormatError: a missing, non-regular, truncated or non-``.npz`` file, an
            object array, a shape that is not accepted, a member declaring more bytes
            than its shape, a dtype no tlharl array has or too much text
            (:func:`_check_dtype`), a large unknown member, or more than ``max_bytes``
            of arrays.
    """
    path = Path(path)
    shapes = dict(shapes or {})
    if names is not None:
        chosen = set(names)
        wanted: Callable[[str], bool] = chosen.__contains__
    elif shapes:
        wanted = shapes.__contains__
    else:
        wanted = lambda _: True  # noqa: E731 - every member is expected
    with _archive(path) as archive:
        members = _members(archive, path, max_bytes, wanted, skip, shapes, context)
        if names is None and shapes:  # small extra members are read (callers refuse them)
            for info in archive.infolist():
                stem = info.filename[:-4]
                if (
                    stem not in members
                    and not any(stem.startswith(p) for p in skip)
                    and info.file_size <= MAX_EXTRA_MEMBER_BYTES
                ):
                    shape, dtype, _ = _checked_member(
                        archive, info, f"{path}: member {info.filename!r}"
                    )
                    members[stem] = info, shape, dtype
        out: dict[str, np.ndarray] = {}
        try:
            for name, (info, _, _) in members.items():
                with archive.open(info) as member:
                    out[name] = np.lib.format.read_array(member, allow_pickle=False)
        except ValueError as exc:  # object arrays (pickles) land here with allow_pickle=False
            raise FileFormatError(f"{path}: unreadable array ({exc})".splitlines()[0]) from None
        except (zipfile.BadZipFile, EOFError, OSError, KeyError, zlib.error) as exc:
            raise FileFormatError(
                f"{path}: truncated or not an .npz archive ({type(exc).__name__})"
            ) from None
    return out


# --------------------------------------------------------------------------- owned files
# At the level of a folder the user names (``tlharl report DIR``, ``--out``), tlharl
# overwrites only files it wrote itself: each write is recorded with its digest in the
# folder's OWNED_FILE, and an existing file that is not recorded, or was changed since, is
# refused in one line instead of being overwritten.

#: The record of the files tlharl wrote at a folder's top level (and in its figures/).
OWNED_FILE = ".tlharl-written.json"
#: Largest owned-files record read (bytes).
MAX_OWNED_BYTES = 4 * 1024 * 1024


def _digest(path: Path) -> str | None:
    import hashlib

    try:
        with open_regular(path, follow=False) as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()
    except (OSError, FileFormatError):
        return None


def _owned(folder: Path) -> tuple[dict[str, str], set[str]]:
    """The folder's record: the digest of each file tlharl wrote, and the files a run
    claimed (:func:`check_owned` with ``claim``) but has not yet recorded."""
    from tlharl.documents import loads_json

    try:
        data = loads_json(
            read_regular(folder / OWNED_FILE, MAX_OWNED_BYTES, follow=False),
            str(folder / OWNED_FILE),
        )
    except (OSError, FileFormatError):
        return {}, set()
    if not isinstance(data, dict):
        return {}, set()
    files, pending = data.get("files"), data.get("pending")
    owned = (
        {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str)}
        if isinstance(files, dict)
        else {}
    )
    claimed = {k for k in pending if isinstance(k, str)} if isinstance(pending, list) else set()
    return owned, claimed


def _write_owned(folder: Path, owned: dict[str, str], claimed: set[str]) -> None:
    import json

    record: dict[str, object] = {"files": dict(sorted(owned.items()))}
    if claimed:
        record["pending"] = sorted(claimed)
    write_text(folder / OWNED_FILE, json.dumps(record, indent=1) + "\n")


def check_owned(
    folder: str | os.PathLike[str], paths: Sequence[str | os.PathLike[str]], *, claim: bool = False
) -> None:
    """Refuse (FileFormatError, one line) to overwrite a file in ``folder`` tlharl did not write.

    Each of ``paths`` (inside ``folder``) that exists must be a regular file, no link,
    recorded in ``folder/OWNED_FILE`` with its current digest, or claimed by an earlier
    run that was stopped between writing it and recording it; the folders between
    ``folder`` and it must be real folders (:func:`check_inside`). With ``claim`` the
    paths, once all accepted, are recorded as claimed before anything is written, so an
    interruption (Ctrl-C between a figure and the record) never leaves a file of
    tlharl's that the next run refuses; :func:`record_owned` settles the claim. (A
    missing ``folder`` holds nothing to refuse, and is not created here.)
    """
    folder = Path(folder)
    owned, claimed = _owned(folder)
    keys = []
    for path in map(Path, paths):
        check_inside(path, folder)
        key = path.relative_to(folder).as_posix()
        keys.append(key)
        if not os.path.lexists(path) or (key in claimed and _digest(path) is not None):
            continue
        if owned.get(key) is None or owned[key] != _digest(path):
            raise FileFormatError(
                f"{path} exists and was not written by tlharl (or was changed since); refused "
                "to overwrite it: move it away, or choose another folder"
            )
    if claim and folder.is_dir() and not claimed.issuperset(keys):
        _write_owned(folder, owned, claimed | set(keys))


def record_owned(
    folder: str | os.PathLike[str],
    paths: Sequence[str | os.PathLike[str]],
    *,
    settled: Sequence[str | os.PathLike[str]] = (),
) -> None:
    """Record ``paths`` (just written inside ``folder``) as tlharl's, with their digests,
    and end the claim on them and on ``settled`` (claimed paths the run chose not to
    write)."""
    folder = Path(folder)
    owned, claimed = _owned(folder)
    for path in dict.fromkeys(map(Path, [*paths, *settled])):  # each file digested once
        key = path.relative_to(folder).as_posix()
        claimed.discard(key)
        digest = _digest(path)
        if digest is not None:
            owned[key] = digest
    _write_owned(folder, owned, claimed)
