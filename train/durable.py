"""Files that a kill cannot leave half-written, and a lock on a run folder.

``atomic_save(path, write)`` has ``write`` fill a hidden temporary file beside ``path``, then
flushes it to the disk (fsync), renames it over ``path`` (atomic on POSIX file systems) and
flushes the folder. Whenever the process dies, ``path`` holds either its previous content or
the new one, never a mixture. A full disk raises :class:`DiskFull`, which names the file and
leaves the previous one in place.

``RunLock(folder)`` holds an exclusive ``flock`` on ``folder/.lock`` for a training's life. The
kernel releases it when the process ends, however it ends (SIGKILL included), so a lock is
never stale; a second writer is refused with the holder's pid.
"""

from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

#: The suffix of a temporary file that ``atomic_save`` renames when it is complete.
PARTIAL_SUFFIX = ".partial"
#: The lock file of a run folder.
LOCK_NAME = ".lock"
_FULL = (errno.ENOSPC, errno.EDQUOT)


class DiskFull(OSError):
    """No space left while writing a file; the file named keeps its previous content."""


class FolderLocked(RuntimeError):
    """Another process holds the run folder's lock; the message names its pid."""


def partial_path(path: Path) -> Path:
    """The temporary file ``atomic_save`` writes before renaming it to ``path``."""
    return path.with_name(f".{path.name}.{os.getpid()}{PARTIAL_SUFFIX}")


def _fsync_path(path: Path, flags: int = os.O_RDONLY) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_save(path: str | Path, write: Callable[[Path], object]) -> None:
    """Writes ``path`` through ``write(tmp)`` so that it is either replaced whole or untouched.

    ``write`` gets the temporary file's path and must write the file there (it may be a
    library's own ``save``). Raises :class:`DiskFull` when the device is full.
    """
    path = Path(path)
    tmp = partial_path(path)
    try:
        write(tmp)
        _fsync_path(tmp)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        if e.errno in _FULL:
            raise DiskFull(
                e.errno,
                f"{path}: no space left on the device while writing it; its previous "
                "version, if any, is untouched",
            ) from None
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_path(path.parent, os.O_RDONLY | os.O_DIRECTORY)


def atomic_write_text(path: str | Path, text: str) -> None:
    """``Path.write_text`` through :func:`atomic_save`."""
    atomic_save(path, lambda tmp: tmp.write_text(text))


def remove_partials(folder: Path) -> list[Path]:
    """Removes the temporary files a killed writer left under ``folder``; returns them. Call it
    only while holding the folder's :class:`RunLock` (a live writer's files look the same)."""
    stale = [p for p in folder.rglob(f".*{PARTIAL_SUFFIX}*") if p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


class RunLock:
    """An exclusive lock on a run folder, held from ``__enter__`` to ``__exit__`` (or the
    process's end). The lock file holds the holder's pid, for the refusal's message."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise FolderLocked(
                f"{self.folder}: another training is writing this run folder (pid {holder}, "
                f"lock {self.path}); wait for it to end or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None
