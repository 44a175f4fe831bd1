"""One writer per output folder: an exclusive lock taken before any work, naming its holder.

Two commands writing into one folder (two sweeps started at once into one empty ``--out``, a run
saving where a compare writes) would interleave their files and lose one's results without a
word. :func:`folder_lock` takes an exclusive, non-blocking lock on the folder's lock file
(:data:`LOCK_NAME`, hidden, so a study's "is the folder empty" check ignores it) with
``fcntl.flock`` (``msvcrt.locking`` on Windows) and writes into it who holds it: the command, the
process id, the host and the start time (UTC). A second command finds the lock held and stops
with :class:`FolderBusyError`, which quotes that record, before it has read or written anything.

Stale locks cannot block anyone: the operating system releases the lock when its process ends,
however it ends (a crash, ``kill -9``), so a lock file left behind by a dead process is simply
taken over (the record it holds is reported as :attr:`FolderLock.previous`). The holder removes
the file while it still holds the lock; a process that opened it a moment before and locks it
after finds that the path no longer names its file and starts again on the new one.

The lock is re-entrant within a process: ``ti-encircle run`` locks ``--out`` for the whole run,
and :meth:`SimulationResult.save` inside it takes the same lock again without waiting for itself.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import socket
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..errors import TiEncircleError

__all__ = ["LOCK_NAME", "FolderBusyError", "FolderLock", "folder_lock", "lock_holder"]

#: The lock file in a locked folder.
LOCK_NAME = ".ti-encircle.lock"

#: Folders this process holds: real path -> [file descriptor, depth].
_HELD: dict[str, list[int]] = {}


class FolderBusyError(TiEncircleError, RuntimeError):
    """An output folder another process is writing into."""


@dataclass
class FolderLock:
    """A held lock: the folder, the lock file, whether the folder was created for it, and the
    record a previous (dead) holder left (None if there was none)."""

    folder: Path
    path: Path
    created: bool
    previous: dict | None = None


def lock_holder(folder: str | os.PathLike) -> dict | None:
    """The record in ``folder``'s lock file (``command``, ``pid``, ``host``, ``started``), or None.

    The record says who took the lock last; it holds it only while :func:`folder_lock` in that
    process has not returned (a record of a dead process is stale).
    """
    try:
        text = (Path(folder) / LOCK_NAME).read_text(encoding="utf-8", errors="replace")[:4096]
        data = json.loads(text) if text.strip() else None
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _describe(rec: dict | None) -> str:
    if not rec:
        return "another process (it left no record)"
    from ..core.messages import one_line

    def field(name, width=60):
        return one_line(str(rec.get(name, "?"))[:width])

    here = rec.get("host") == socket.gethostname()
    return (f"`ti-encircle {field('command')}` (pid {field('pid', 12)} on "
            f"{'this host' if here else 'host ' + field('host')}, started {field('started', 40)})")


def _try_lock(fd: int) -> bool:
    """Lock ``fd`` exclusively without waiting; False if another process holds it."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    except OSError as exc:
        import errno

        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            return False
        raise


def _unlock(fd: int) -> None:
    try:
        import fcntl

        fcntl.flock(fd, fcntl.LOCK_UN)
    except ImportError:  # pragma: no cover - Windows
        import msvcrt

        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file open as ``fd``."""
    try:
        a, b = os.fstat(fd), os.stat(path, follow_symlinks=False)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


@contextmanager
def folder_lock(folder: str | os.PathLike, command: str, key: str = "--out") -> Iterator[FolderLock]:
    """Hold an exclusive lock on ``folder`` (created if missing) for the block.

    Parameters
    ----------
    folder : str or os.PathLike
        The output folder; check it first (:func:`.outpaths.check_output_dir`).
    command : str
        What holds it, for the message another process gets (``"sweep e.yaml"``).
    key : str
        What named the folder (``"--out"``, ``"save(out_dir)"``).

    Yields
    ------
    FolderLock

    Raises
    ------
    FolderBusyError
        Another process holds the lock (the message names it: command, pid, host, start time).
    """
    from ..errors import OutputError

    folder = Path(folder)
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{key}: {folder} cannot be created ({exc.strerror or exc}); choose "
                          "another directory") from None
    real = os.path.realpath(folder)
    if real in _HELD:  # this process holds it already (run, then save inside it)
        _HELD[real][1] += 1
        try:
            yield FolderLock(folder, folder / LOCK_NAME, False)
        finally:
            _HELD[real][1] -= 1
        return
    path = folder / LOCK_NAME
    for _ in range(100):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise OutputError(f"{key}: cannot create the lock file {path} ({exc.strerror or exc}); "
                              "choose a directory you can write to") from None
        try:
            locked = _try_lock(fd)
        except OSError as exc:  # a file system without locks (some network mounts): go on, say so
            warnings.warn(f"{folder}: the file system does not support locks ({exc.strerror or exc}); "
                          "make sure no other command writes into this folder meanwhile", stacklevel=3)
            locked = True
        if locked and not _same_file(fd, path):  # the holder removed it meanwhile: take the new one
            os.close(fd)
            continue
        break
    if not locked:
        os.close(fd)
        raise FolderBusyError(
            f"{key}: {folder} is in use by {_describe(lock_holder(folder))}, which is writing "
            "into it; wait for it to finish, or choose another directory (the lock ends with "
            "that process, so a stale lock never needs removing)")
    previous = lock_holder(folder)
    record = {"command": command, "pid": os.getpid(), "host": socket.gethostname(),
              "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
    os.ftruncate(fd, 0)
    os.pwrite(fd, json.dumps(record).encode(), 0)
    _HELD[real] = [fd, 1]
    try:
        yield FolderLock(folder, path, created, previous or None)
    finally:
        del _HELD[real]
        try:  # removed while held: a process that opened it meanwhile finds it gone and retries
            path.unlink()
            if created and not any(folder.iterdir()):
                folder.rmdir()  # nothing was written: leave no folder behind
        except OSError:
            pass
        _unlock(fd)
        os.close(fd)
