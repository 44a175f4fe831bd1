"""Atomic file writes: a reader sees the old file or the new one, never half of one.

Every file the package writes (summaries, time series, tables, sweep records, figures, animations)
goes to a temporary name in the destination's folder first (``.NAME.XXXX.tmp``, hidden, so sweeps
can recognise and remove what an interrupted write left) and is then renamed over the destination
with :func:`os.replace`, which is atomic on POSIX and Windows within one file system. Files get the
ordinary permissions 0644 (``mkstemp`` makes 0600). On any error, the temporary file is removed and
the destination is left as it was.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_output", "atomic_write_bytes", "atomic_write_text", "write_json"]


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


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented JSON (``allow_nan=False``: strict JSON), atomically.

    Parameters
    ----------
    path : str or os.PathLike
    obj : JSON-able object

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If ``obj`` holds NaN or infinity (nothing is written).
    """
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")
