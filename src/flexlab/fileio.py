"""Writing files safely: atomic replacement, the user's umask, clear messages on failure.

Every file flexlab writes goes through :func:`atomic_write`: the content is written to
a temporary file in the target's folder (``.NAME.XXXXXXXX.part``), flushed to disk and
renamed over the target, so a reader never sees half a file and a failure (a full
disk, a kill) never leaves a truncated file under the real name.  The file gets the
mode an ordinary ``open()`` would give it (``0666`` less the umask), not the private
``0600`` of a temporary file.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> p = atomic_write(folder / "note.txt", lambda f: f.write("hello\\n"))
>>> p.read_text()
'hello\\n'
"""

from __future__ import annotations

import errno
import os
import re
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from flexlab.errors import DataError, OutputError

__all__ = ["TEMP_FILE_PATTERN", "FolderLock", "atomic_write", "current_umask", "describe_os_error",
           "file_mode"]

#: Names of the temporary files :func:`atomic_write` leaves behind only if it is killed.
TEMP_FILE_PATTERN = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.part$")


def current_umask() -> int:
    """The process's umask, read without changing it where the system allows.

    Linux reports it in ``/proc/self/status``; elsewhere it is read by setting and
    restoring it (not thread-safe, but only for an instant).

    Examples
    --------
    >>> 0 <= current_umask() <= 0o777
    True
    """
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode(*, directory: bool = False) -> int:
    """The mode a new file (``0666``) or folder (``0777``) gets under the current umask.

    Examples
    --------
    >>> file_mode() & 0o600 == 0o600
    True
    """
    return (0o777 if directory else 0o666) & ~current_umask()


def describe_os_error(exc: OSError) -> str:
    """A short, stable description of an ``OSError`` (``No space left on device``)."""
    if exc.errno == errno.ENOSPC:
        return "no space left on the disk"
    if exc.errno == errno.EDQUOT:
        return "the disk quota is exhausted"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno == errno.EROFS:
        return "the file system is read-only"
    return exc.strerror or str(exc)


def writable_folder(folder: Path) -> str | None:
    """Why a folder cannot be written into, or None when it can.

    Both the mode bits (so that a folder made read-only is respected even by the
    superuser) and the operating system's answer (a read-only file system) count.
    """
    try:
        st = folder.stat()
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    mode = stat.S_IMODE(st.st_mode)
    if hasattr(os, "geteuid"):
        if st.st_uid == os.geteuid():
            bits = stat.S_IWUSR | stat.S_IXUSR
        elif st.st_gid == os.getegid() or st.st_gid in os.getgroups():
            bits = stat.S_IWGRP | stat.S_IXGRP
        else:
            bits = stat.S_IWOTH | stat.S_IXOTH
        if mode & bits != bits:
            return f"is read-only (mode {mode:04o})"
    if not os.access(folder, os.W_OK | os.X_OK):
        return "is read-only"
    try:
        if hasattr(os, "statvfs") and os.statvfs(folder).f_flag & os.ST_RDONLY:
            return "is on a read-only file system"
    except OSError:
        pass
    return None


def atomic_write(path: str | os.PathLike, writer: Callable[[IO[Any]], Any], *,
                 binary: bool = False) -> Path:
    """Write a file through a temporary file in the same folder, then rename it into place.

    Parameters
    ----------
    path : path-like
        The file to write; its folder must exist.
    writer : callable
        Called with the open temporary file; writes the content.
    binary : bool
        Open the temporary file in binary mode.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        The folder is missing or the file could not be written (full disk,
        permissions); no temporary file is left and an existing ``path`` is unchanged.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"cannot write {path}: the folder {path.parent} does not exist",
                          errno=errno.ENOENT)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {describe_os_error(exc)}",
                          errno=exc.errno) from None
    try:
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, "wb" if binary else "w", newline=None if binary else "",
                       encoding=None if binary else "utf-8") as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"cannot write {path}: {describe_os_error(exc)}",
                          errno=exc.errno) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def file_head(path: str | os.PathLike, n_bytes: int) -> bytes:
    """The first ``n_bytes`` of a file (to recognise its format), or a ``DataError``."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            return f.read(n_bytes)
    except OSError as exc:
        raise DataError(f"cannot read {p.name}: {exc.strerror}") from None


def hold_space(path: str | os.PathLike, n_bytes: int) -> Path:
    """Write ``n_bytes`` zeros to ``path`` (synced), to be deleted when the space is needed.

    Raises
    ------
    OSError
        The space is not there (the partial file is removed).
    """
    path = Path(path)
    try:
        with open(path, "wb") as f:
            block = bytes(65536)
            for start in range(0, n_bytes, len(block)):
                f.write(block[: min(len(block), n_bytes - start)])
            f.flush()
            os.fsync(f.fileno())
    except OSError:
        path.unlink(missing_ok=True)
        raise
    return path


class FolderLock:
    """An exclusive, non-blocking lock on a folder, held through a lock file inside it.

    The operating system releases the lock when the process ends in any way (a kill
    included), so a lock file left behind by a killed run is recognised as stale: it
    can be taken again, and :attr:`previous` tells who held it.

    Parameters
    ----------
    folder : path-like
        An existing folder.
    name : str
        Name of the lock file inside it.

    Examples
    --------
    >>> import tempfile
    >>> lock = FolderLock(tempfile.mkdtemp())
    >>> lock.acquire() is None  # nobody held it before
    True
    >>> FolderLock(lock.folder).holder() is not None  # seen from elsewhere: held
    True
    >>> lock.release()
    """

    def __init__(self, folder: str | os.PathLike, name: str = ".flexlab-lock") -> None:
        self.folder = Path(folder)
        self.path = self.folder / name
        self._fd: int | None = None
        self.previous: dict | None = None

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._fd is not None

    def holder(self) -> dict | None:
        """Who holds the lock now (``{"pid", "host", "started_utc"}``), or None if free."""
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return None
        try:
            if _try_lock(fd):
                _unlock(fd)
                return None
            return _read_info(fd) or {"pid": None, "host": None, "started_utc": None}
        finally:
            os.close(fd)

    def acquire(self) -> dict | None:
        """Take the lock; returns what a killed earlier holder wrote in it (or None).

        Raises
        ------
        BlockingIOError
            Another live process holds the lock (``exc.holder`` says who).
        """
        import json
        import socket
        from datetime import datetime, timezone

        for _ in range(10):  # the file may be removed between open and lock: retry
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, file_mode())
            if not _try_lock(fd):
                info = _read_info(fd)
                os.close(fd)
                exc = BlockingIOError(errno.EWOULDBLOCK, "lock held")
                exc.holder = info or {"pid": None, "host": None, "started_utc": None}
                raise exc
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                _unlock(fd)
                os.close(fd)
                continue
            self.previous = _read_info(fd)
            info = {"pid": os.getpid(), "host": socket.gethostname(),
                    "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, (json.dumps(info) + "\n").encode())
            self._fd = fd
            return self.previous
        raise BlockingIOError(errno.EWOULDBLOCK, f"cannot lock {self.path}")

    def release(self) -> None:
        """Remove the lock file and release the lock (nothing if not held)."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        _unlock(self._fd)
        os.close(self._fd)
        self._fd = None


def _try_lock(fd: int) -> bool:
    return _lock_op(fd, lock=True)


def _unlock(fd: int) -> None:
    _lock_op(fd, lock=False)


def _lock_op(fd: int, *, lock: bool) -> bool:
    """Take (non-blocking) or release the lock on ``fd``; False if another holds it."""
    try:
        import fcntl
    except ImportError:  # Windows: a byte-range lock on the first byte
        import msvcrt

        mode = msvcrt.LK_NBLCK if lock else msvcrt.LK_UNLCK
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            msvcrt.locking(fd, mode, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, (fcntl.LOCK_EX | fcntl.LOCK_NB) if lock else fcntl.LOCK_UN)
    except OSError:
        return False
    return True


def _read_info(fd: int) -> dict | None:
    import json

    try:
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 4096).decode("utf-8", "replace").strip()
        info = json.loads(text) if text else None
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None
