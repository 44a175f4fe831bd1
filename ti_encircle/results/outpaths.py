"""Output paths checked before a run: every command fails before it computes, not after.

:func:`check_output_dir` refuses a directory that cannot be created or written: the path is an
existing file, a path below a file, a broken symbolic link or a loop of them, a name longer than
the file system allows (a component past ``NAME_MAX``, the whole past ``PATH_MAX``), in a folder
without write permission or on a read-only file system (an existing folder is probed by creating
and removing a hidden file, which is true also for root), or one of the files to be written there
is a directory. :func:`check_output_file` does the same for one file (``animate --out``). Neither
leaves anything behind.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import OutputError
from ..core.messages import one_line, show

__all__ = ["check_output_dir", "check_output_file"]


def check_output_dir(path: str | os.PathLike, key: str, files: Iterable[str] = ()) -> Path:
    """Check that ``path`` can be (created and) written, without creating anything.

    Parameters
    ----------
    path : str or os.PathLike
        The output directory.
    key : str
        What named it, for the message: ``"--out"``, ``"output.dir"``, ``"save(out_dir)"``.
    files : iterable of str
        Names of the files that will be written in it.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OutputError
        Naming ``key``, the path and what to do.
    """
    p = Path(path)
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else str(path)
    shown = _shown(text)
    if not text or "\x00" in text:
        raise OutputError(f"{key}: {shown} is not a usable path; give a directory name")
    _check_lengths(p, key, shown)
    _check_links(p, key, shown)
    try:
        exists = p.exists()
    except OSError as exc:
        raise OutputError(f"{key}: {shown} cannot be used ({exc.strerror or exc}); choose "
                          "another directory") from None
    if exists:
        if not p.is_dir():
            raise OutputError(f"{key}: {shown} exists and is a file, not a directory; choose another "
                              "directory (or remove the file)")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{key}: {shown} is not writable; choose a directory you can write to")
        _probe(p, key, shown)
        for name in files:
            q = p / name
            if q.is_dir():
                raise OutputError(f"{key}: {_shown(q)} is a directory, but a file of that name is to be "
                                  "written; remove it or choose another directory")
        return p
    parent = _existing_parent(p, key, shown)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{key}: {shown} cannot be created: {_shown(parent)} is not writable; choose a "
                          "directory you can write to")
    _probe(parent, key, shown)
    return p


def _shown(text: str) -> str:
    """A path for a message: control characters escaped, a very long one cut in the middle."""
    text = str(text)
    return one_line(text if len(text) <= 300 else f"{text[:150]}...{text[-100:]}")


def _existing_parent(p: Path, key: str, shown: str) -> Path:
    parent = p.absolute().parent
    while not os.path.lexists(parent):
        parent = parent.parent
    if parent.is_symlink() and not parent.exists():
        raise OutputError(f"{key}: {shown} lies below {_shown(parent)}, a symbolic link that leads "
                          "nowhere (broken, or a loop of links); fix the link or choose another directory")
    if not parent.is_dir():
        raise OutputError(f"{key}: {shown} lies below {_shown(parent)}, which is a file, not a directory; "
                          "choose another directory")
    return parent


def _check_lengths(p: Path, key: str, shown: str) -> None:
    """Components and the whole path within the file system's NAME_MAX and PATH_MAX."""
    try:
        base = next(q for q in p.absolute().parents if q.exists())
        name_max = os.pathconf(base, "PC_NAME_MAX")
        path_max = os.pathconf(base, "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError, StopIteration):
        name_max, path_max = 255, 4096
    for part in p.parts:
        if len(os.fsencode(part)) > name_max:
            raise OutputError(f"{key}: {shown}: the name {one_line(show(part, 40))} is "
                              f"{len(os.fsencode(part))} bytes long; the file system allows "
                              f"{name_max}; choose a shorter name")
    if len(os.fsencode(str(p.absolute()))) + 64 > path_max:  # room for the file names inside
        raise OutputError(f"{key}: {shown}: the path is {len(os.fsencode(str(p.absolute())))} bytes "
                          f"long; the file system allows {path_max} with the file names inside; "
                          "choose a shorter path")


def _check_links(p: Path, key: str, shown: str) -> None:
    """A symbolic link that leads nowhere, at the path or above it."""
    for q in (p, *p.parents):
        if q.is_symlink():
            try:
                q.resolve(strict=True)
            except (OSError, RuntimeError):
                raise OutputError(f"{key}: {shown}: {_shown(q)} is a symbolic link that leads nowhere "
                                  "(broken, or a loop of links); fix the link or choose another "
                                  "directory") from None


def _probe(folder: Path, key: str, shown: str) -> None:
    """Create and remove a hidden file in ``folder`` (a read-only file system, a full quota)."""
    import tempfile

    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".ti-encircle-probe.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{key}: {shown} cannot be written: nothing can be created in "
                          f"{_shown(folder)} ({exc.strerror or exc}); choose a directory you can "
                          "write to") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path: str | os.PathLike, key: str) -> Path:
    """Check that the file ``path`` can be written (its folder created), creating nothing.

    Parameters
    ----------
    path : str or os.PathLike
    key : str
        What named it (``"--out"``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OutputError
    """
    p = Path(path)
    shown = _shown(os.fspath(path))
    if not os.fspath(path) or "\x00" in os.fspath(path):
        raise OutputError(f"{key}: {shown} is not a usable path; give a file name")
    _check_lengths(p, key, shown)
    try:
        is_dir = p.is_dir()
    except OSError as exc:
        raise OutputError(f"{key}: {shown} cannot be used ({exc.strerror or exc}); choose "
                          "another file") from None
    if is_dir:
        raise OutputError(f"{key}: {shown} is a directory; give a file name")
    if p.is_symlink() and not p.exists():
        raise OutputError(f"{key}: {shown} is a symbolic link that leads nowhere (broken, or a "
                          "loop of links); fix the link or choose another file")
    check_output_dir(p.parent if str(p.parent) else Path("."), key)
    return p
