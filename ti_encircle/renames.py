"""The names other modules take from ``config`` and ``results`` that are being renamed, in one place.

``config._Model``, ``config._translate``, ``config._read_yaml`` and ``results._atomic_write_bytes``
become ``config.StrictModel``, ``config.translate_errors``, ``config.read_yaml`` and
``io.atomic_write_bytes`` / ``io.write_json``; every study module (sweep, compare, bench, the
ensemble's writer, the CLI) imports them from here, so the switch is this file alone.
"""

from __future__ import annotations

import os
from pathlib import Path

from .config import _Model as StrictModel  # noqa: F401 - the base of the experiment schema
from .config import _read_yaml as read_yaml  # noqa: F401
from .config import _translate as translate_errors  # noqa: F401

__all__ = ["StrictModel", "read_yaml", "translate_errors", "atomic_write_bytes", "write_json"]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in its folder and ``os.replace``."""
    from .results import _atomic_write_bytes

    _atomic_write_bytes(Path(path), data)


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as JSON to ``path``, atomically; returns the path."""
    from .results import write_json as _write

    return _write(path, obj)
