"""Reading and writing the user's files safely: every file eqapp writes (BVH, recipes, PNG) goes
through :func:`atomic_write_bytes`; every file it reads through :func:`read_regular_file` (or
:func:`open_regular_file`, to stream it).

A save writes a temporary file in the target's folder, flushes it to disk, renames it over the
target and flushes the folder, so at every instant the target holds either the old or the new
complete content, never a truncated one. It keeps the old file's permission bits (a new file
gets the umask's default, as any program's would), writes through a symbolic link to the file
behind it (the link stays a link), and removes temporary files of the same target left by an
earlier save that was killed.

A hard link is replaced, not written through: the target's other names keep the old content,
as with Qt's QSaveFile, git and most editors' default. Writing in place would keep the link,
but a kill or a full disk part-way would leave a truncated file, and not losing the file comes
first.

A target that is not a regular file is never replaced: a character device or a pipe
(``/dev/null``, ``/dev/stdout``) is written to directly; a folder, socket or block device is
refused.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "open_regular_file",
    "read_regular_file",
    "stale_temp_files",
]

_TEMP_SUFFIX = ".eqapp-tmp"


class NotARegularFile(ValueError):
    """A path that names a folder, a FIFO, a device or a file over the size cap; the message
    says which, without the path (the caller's error names it)."""


def open_regular_file(path: str | os.PathLike, max_bytes: int) -> BinaryIO:
    """The regular file at ``path`` opened for reading in binary (a reader that streams it);
    :class:`NotARegularFile` for a folder, FIFO, socket or device, or a file over
    ``max_bytes``, decided before anything is read. OSError as ``open`` raises it. A FIFO is
    opened non-blocking, so nothing waits for a writer."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        _check_regular(os.fstat(fd), max_bytes)
    except BaseException:
        os.close(fd)
        raise
    return open(fd, "rb", closefd=True)


def read_regular_file(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The bytes of the regular file at ``path``, refused as :func:`open_regular_file`
    refuses it; a file that grows past ``max_bytes`` while read too."""
    with open_regular_file(path, max_bytes) as fh:
        info = os.fstat(fh.fileno())
        # Sized by the stat (a buffer of max_bytes would be allocated in full); more than that
        # means the file grows while read, so the rest is read up to the cap.
        data = fh.read(info.st_size + 1)
        if len(data) > info.st_size:
            data += fh.read(max_bytes + 1 - len(data))
    if len(data) > max_bytes:  # grew after the stat
        raise NotARegularFile(f"the file is larger than the {_size(max_bytes)} limit")
    return data


def _check_regular(info: os.stat_result, max_bytes: int) -> None:
    mode = info.st_mode
    if stat.S_ISDIR(mode):
        raise NotARegularFile("this is a folder, not a file")
    if not stat.S_ISREG(mode):
        kind = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a device or socket"
        raise NotARegularFile(f"this is {kind}, not a regular file; refused")
    if info.st_size > max_bytes:
        raise NotARegularFile(
            f"the file is {_size(info.st_size)}, larger than the {_size(max_bytes)} limit"
        )


def _size(n: int) -> str:
    return f"{n / 1024**2:,.0f} MB" if n >= 1024**2 else f"{n:,} bytes"


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` as UTF-8 with "\\n" line ends; see :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike, data: bytes | Iterable[bytes]) -> None:
    """Replace the file at ``path`` with ``data`` (bytes, or an iterable of chunks written in
    turn, so a long file is never one string) atomically (module docstring). Any OSError
    (disk full, no permission, missing folder) is raised naming ``path`` as given, never the
    temporary file."""
    try:
        info = _existing(Path(path))  # os.stat follows /dev/stdout's magic link; realpath not
        if info is not None and not stat.S_ISREG(info.st_mode):
            _write_special(Path(path), info, data)
        else:
            _write(Path(os.path.realpath(path)), info, data)
    except OSError as exc:
        code = exc.errno if exc.errno is not None else errno.EIO
        reason = exc.strerror or str(exc)
        raise OSError(code, f"cannot write the file: {reason}", os.fspath(path)) from None


def _write(target: Path, info: os.stat_result | None, data: bytes | Iterable[bytes]) -> None:
    mode = None if info is None else stat.S_IMODE(info.st_mode)
    for stale in stale_temp_files(target):
        stale.unlink(missing_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}{_TEMP_SUFFIX}")
    # 0o666 lets the umask decide a new file's bits; an existing file's are copied below.
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600 if mode is not None else 0o666)
    try:
        try:
            if mode is not None:
                os.fchmod(fd, mode)
            _write_chunks(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_folder(target.parent)


def _existing(target: Path) -> os.stat_result | None:
    try:
        return os.stat(target)
    except FileNotFoundError:
        return None


def _write_special(target: Path, info: os.stat_result, data: bytes | Iterable[bytes]) -> None:
    """A character device or a pipe (``-o /dev/null``, ``-o /dev/stdout | gzip``) is written
    to, as ``cp`` would; it must never be replaced by a regular file (as root, a rename would
    do that to /dev/null). A folder, socket or block device is refused."""
    if stat.S_ISDIR(info.st_mode):
        raise IsADirectoryError(errno.EISDIR, "Is a folder")
    if not (stat.S_ISCHR(info.st_mode) or stat.S_ISFIFO(info.st_mode)):
        raise OSError(errno.EINVAL, "not a regular file (a socket or block device)")
    fd = os.open(target, os.O_WRONLY)
    try:
        _write_chunks(fd, data)
    finally:
        os.close(fd)


def _write_chunks(fd: int, data: bytes | Iterable[bytes]) -> None:
    for chunk in (data,) if isinstance(data, bytes | bytearray | memoryview) else data:
        _write_all(fd, chunk)


def _write_all(fd: int, data: bytes | bytearray | memoryview) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return  # a folder that cannot be opened (some platforms): the rename still holds
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on a folder; nothing more can be done
    finally:
        os.close(fd)


def stale_temp_files(target: str | os.PathLike) -> list[Path]:
    """Temporary files of ``target`` (a resolved path) left by saves of processes that no
    longer run: a save killed between creating its temporary file and the rename."""
    target = Path(target)
    pattern = re.compile(
        rf"\.{re.escape(target.name)}\.(\d+)\.[0-9a-f]{{8}}{re.escape(_TEMP_SUFFIX)}"
    )
    try:
        names = os.listdir(target.parent)
    except OSError:
        return []
    found = []
    for name in names:
        match = pattern.fullmatch(name)
        if match and not _running(int(match.group(1))):
            found.append(target.parent / name)
    return found


def _running(pid: int) -> bool:
    """Whether a process ``pid`` exists (this one included: its saves may run in threads)."""
    if pid == os.getpid() or os.name == "nt":  # Windows' os.kill would end the process
        return True
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):
        return False
    except PermissionError:
        return True  # another user's process
    return True
