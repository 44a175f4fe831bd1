"""Atomic file writes: a reader sees the old file or the new one, never half of one.

Every file the package writes (summaries, time series, tables, sweep records, figures, animations)
goes to a temporary name in the destination's folder first (``.NAME.XXXX.tmp``, hidden, so sweeps
can recognise and remove what an interrupted write left) and is then renamed over the destination
with :func:`os.replace`, which is atomic on POSIX and Windows within one file system. Files get the
ordinary permissions 0644 (``mkstemp`` makes 0600). On any error, the temporary file is removed and
the destination is left as it was.

A set of files that belong together (a run's time series, summary and figures) is written with
:class:`StagedFiles`: every file goes to its temporary name, and only when the last one is complete
are they all moved into place, so an error (a full disk, a bad figure) leaves the folder as it was.

JSON is strict (no NaN): :func:`write_json` writes a non-finite number as ``null`` and warns
(:class:`NonFiniteWarning`, naming the entries), since a run whose every follower dropped out has
no λmin(H) and must still save.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_output", "atomic_write_bytes", "atomic_write_text", "write_json", "finite_json",
           "NonFiniteWarning", "StagedFiles"]


@contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[str]:
    """A temporary path to write to; renamed over ``path`` when the block ends without an error.

    Parameters
    ----------
    path : str or os.PathLike
        The destination; its folder must exist.
    suffix : str
        Ending of the temporary name, for writers that choose the format by it (``".npz"``,
        ``".gif"``).

    Yields
    ------
    str
        The temporary file (created empty), in the folder of ``path``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_output`).

    Parameters
    ----------
    path : str or os.PathLike
    data : bytes

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return path


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically, encoded (UTF-8 unless told otherwise).

    Parameters
    ----------
    path : str or os.PathLike
    text : str
    encoding : str

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return atomic_write_bytes(path, text.encode(encoding))


class NonFiniteWarning(UserWarning):
    """A NaN or infinity written to JSON as ``null``."""


def finite_json(obj, _path: str = "", _found: list | None = None):
    """``obj`` with every non-finite float (NaN, inf; NumPy scalars too) replaced by None.

    Parameters
    ----------
    obj : JSON-able object

    Returns
    -------
    clean : object
        A copy where something was replaced (``obj`` itself otherwise).
    found : list of str
        The dotted paths of the replaced entries (``lambda_min_H``, ``rows[2].T1_max``).
    """
    found = [] if _found is None else _found
    if isinstance(obj, float) or (type(obj).__module__ == "numpy" and getattr(obj, "ndim", 1) == 0
                                  and isinstance(getattr(obj, "item", lambda: None)(), float)):
        v = float(obj)
        if not math.isfinite(v):
            found.append(_path or "<value>")
            return (None, found) if _found is None else None
        return (obj, found) if _found is None else obj
    if isinstance(obj, dict):
        out = {k: finite_json(v, f"{_path}.{k}" if _path else str(k), found) for k, v in obj.items()}
    elif isinstance(obj, (list, tuple)):
        out = [finite_json(v, f"{_path}[{i}]", found) for i, v in enumerate(obj)]
    else:
        out = obj
    return (out, found) if _found is None else out


def json_text(obj, where: str = "JSON") -> str:
    """``obj`` as indented strict JSON; non-finite numbers as ``null``, with a warning naming them."""
    clean, found = finite_json(obj)
    if found:
        shown = ", ".join(found[:5]) + (f" and {len(found) - 5} more" if len(found) > 5 else "")
        warnings.warn(f"{where}: {shown} not a finite number (NaN or infinity); written as null",
                      NonFiniteWarning, stacklevel=3)
    return json.dumps(clean, indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented strict JSON, atomically; NaN and infinity as ``null``.

    Parameters
    ----------
    path : str or os.PathLike
    obj : JSON-able object

    Returns
    -------
    pathlib.Path
        ``path``.

    Warns
    -----
    NonFiniteWarning
        Where ``obj`` held NaN or infinity (written as ``null``; the warning names the entries).
    """
    return atomic_write_text(path, json_text(obj, Path(path).name))


class StagedFiles:
    """Files that belong together, moved into place only when every one is complete.

    ``with StagedFiles(folder) as stage:`` then :meth:`path` (a temporary name to write to),
    :meth:`write_bytes` or :meth:`write_json`; when the block ends without an error, every file is
    renamed over its destination, in the order staged. On an error, every temporary file is
    removed and nothing in ``folder`` changed.

    Parameters
    ----------
    folder : str or os.PathLike
        Must exist.
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self._staged: list[tuple[str, Path]] = []

    def path(self, name: str, suffix: str = ".tmp") -> str:
        """A new temporary file (empty) that becomes ``folder / name``."""
        dest = self.folder / name
        fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=suffix)
        os.close(fd)
        self._staged.append((tmp, dest))
        return tmp

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Stage ``data`` as ``folder / name``; returns the destination."""
        tmp = self.path(name)
        with open(tmp, "wb") as fh:
            fh.write(data)
        return self.folder / name

    def write_json(self, name: str, obj) -> Path:
        """Stage ``obj`` as strict JSON (see :func:`write_json`)."""
        return self.write_bytes(name, json_text(obj, name).encode("utf-8"))

    def __enter__(self) -> "StagedFiles":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                for tmp, dest in self._staged:
                    os.chmod(tmp, 0o644)
                for tmp, dest in self._staged:
                    os.replace(tmp, dest)
        finally:
            for tmp, _ in self._staged:
                if os.path.exists(tmp):
                    os.unlink(tmp)
