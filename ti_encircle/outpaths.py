"""Output directories checked before a run: every command fails before it computes, not after.

:func:`check_output_dir` refuses a directory that cannot be created or written: the path is an
existing file, a path below a file, in a folder without write permission, or one of the files to
be written there is a directory. It creates nothing.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .errors import OutputError

__all__ = ["check_output_dir"]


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
    text = str(path)
    if not text or "\x00" in text:
        raise OutputError(f"{key}: {text!r} is not a usable path; give a directory name")
    if p.exists():
        if not p.is_dir():
            raise OutputError(f"{key}: {p} exists and is a file, not a directory; choose another "
                              "directory (or remove the file)")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{key}: {p} is not writable; choose a directory you can write to")
        for name in files:
            q = p / name
            if q.is_dir():
                raise OutputError(f"{key}: {q} is a directory, but a file of that name is to be "
                                  "written; remove it or choose another directory")
        return p
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{key}: {p} lies below {parent}, which is a file, not a directory; "
                          "choose another directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{key}: {p} cannot be created: {parent} is not writable; choose a "
                          "directory you can write to")
    return p
