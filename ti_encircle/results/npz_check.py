"""Reading a ``timeseries.npz`` that may be truncated, edited or hostile, with every check first.

:func:`read_checked_npz` opens the archive with :mod:`zipfile` and, before it decompresses a byte of
data, reads every entry's ``.npy`` header and checks it against what the saved configuration
implies: the names expected and no others of unknown kind, each array's dtype (float64 / float32
for the records, numbers for the statistics) and shape (R samples, N agents, M followers, B
members, :func:`expected_shapes`), and each entry's declared size against that shape (so an entry
that decompresses to far more than its shape, a "zip bomb", is refused unread; reading an entry
never yields more than its declared size). The bytes to be read are then compared with the
memory limit of :mod:`ti_encircle.problem.memory`. Every refusal is a
:class:`~ti_encircle.errors.ResultsFormatError` naming the file and the entry; a truncated or
corrupt archive (``BadZipFile``, a CRC error, ``EOFError``, zlib) is one too, never a traceback.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .fields import INTEGER_ARRAYS

__all__ = ["expected_shapes", "read_checked_npz", "read_bounded_npz", "check_finite_records", "HEADER_SLACK",
           "MAX_STATS_ENTRY"]

#: Bytes allowed beyond ``shape x itemsize`` for an entry's ``.npy`` header.
HEADER_SLACK = 64 * 1024
#: Largest declared size of one ``stats.*`` entry (a value per member).
MAX_STATS_ENTRY = 64 * 2**20


def expected_shapes(m: int, batch: int | None, n_samples: int) -> dict[str, tuple[int, ...]]:
    """The shape of every array of a run folder's ``timeseries.npz``.

    Parameters
    ----------
    m : int
        Followers M (N = M + 1 agents).
    batch : int or None
        Ensemble members B (None: a single run).
    n_samples : int
        Recorded samples R.

    Returns
    -------
    dict of str to tuple of int
    """
    n, r = m + 1, n_samples
    one = {"t": (r,), "target": (r, 6), "agents": (r, n, 6), "u": (r, n, 2), "s": (r, n, 2),
           "target_obs_error": (r, m), "leader_obs_error": (r, m), "final_state": (n, 20),
           "final_target": (6,), "target_obs_components": (r, m, 3, 2),
           "leader_obs_components": (r, m, 3, 2), "min_distance": (r,), "colliding_pairs": (r,),
           "slot_of": (n,)}
    if batch is None:
        return one
    out = {k: (batch, *v) for k, v in one.items() if k not in ("t", "final_target")}
    out["t"] = (r,)
    return out


def _fail(path, msg):
    from ..errors import ResultsFormatError

    return ResultsFormatError(f"{path}: {msg}")


def _header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path):
    """(shape, fortran, dtype) of one entry, from its ``.npy`` header alone."""
    fmt = np.lib.format
    with zf.open(info) as fh:
        version = fmt.read_magic(fh)
        if version == (1, 0):
            return fmt.read_array_header_1_0(fh, max_header_size=HEADER_SLACK)
        if version == (2, 0):
            return fmt.read_array_header_2_0(fh, max_header_size=HEADER_SLACK)
        raise ValueError(f"npy format version {version}")


def read_checked_npz(path: str | Path, m: int, batch: int | None, samples: tuple[int, int],
                     required, optional, memory_limit: int | None = None) -> dict[str, np.ndarray]:
    """The arrays of ``path``, each checked against the configuration before it is read.

    Parameters
    ----------
    path : str or Path
    m, batch : int, int or None
        Followers and ensemble members of the saved configuration.
    samples : (int, int)
        The least and most recorded samples R the configuration allows.
    required, optional : sequence of str
        Array names that must be there, and that may be.
    memory_limit : int, optional
        Bytes the arrays may take together (None: no limit).

    Returns
    -------
    dict of str to ndarray
        The arrays, ``format_version`` and the ``stats.*`` entries included.

    Raises
    ------
    ResultsFormatError
        Naming the file and the entry: not an archive, truncated, an unexpected entry, a dtype or
        shape that does not fit the configuration, more data than its shape, over the limit.
    """
    path = Path(path)
    with _open_npz(path, "; the file is truncated or not a saved run's") as zf:
        infos: dict[str, zipfile.ZipInfo] = {}
        for info in zf.infolist():
            name = info.filename
            key = name[:-4] if name.endswith(".npy") else name
            if not name.endswith(".npy") or key in infos:
                raise _fail(path, f"entry {name[:60]!r} is not one array of a saved run "
                                  f"({'listed twice' if key in infos else 'not a .npy'})")
            infos[key] = info
        lacking = [k for k in required if k not in infos]
        if lacking:
            raise _fail(path, f"arrays {lacking} missing (has {sorted(infos)[:20]}); the file is "
                              "incomplete or from another program")
        known = set(required) | set(optional) | {"format_version"}
        extra = [k for k in infos if k not in known and not k.startswith("stats.")]
        if extra:
            raise _fail(path, f"unexpected entries {[e[:40] for e in extra[:5]]}; the file is "
                              "not a saved run's")
        headers = {}
        for key, info in infos.items():
            try:
                headers[key] = _header(zf, info, path)
            except (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile,
                    RuntimeError) as exc:
                raise _fail(path, f"entry {key!r}: unreadable header ({type(exc).__name__}: "
                                  f"{str(exc)[:80]}); the file is truncated or corrupt") from None
        r = headers["t"][0]
        lo, hi = samples
        if len(r) != 1 or not lo <= r[0] <= hi:
            raise _fail(path, f"entry 't': shape {r}, but the saved config records between {lo} and "
                              f"{hi} samples, shape (R,)")
        shapes = expected_shapes(m, batch, r[0])
        total = 0
        for key, (shape, _, dtype) in headers.items():
            info = infos[key]
            if dtype.hasobject or dtype.kind not in "fiub":
                raise _fail(path, f"entry {key!r}: dtype {dtype}, not a number array")
            if key.startswith("stats.") or key == "format_version":
                want_shape = None
                if len(shape) > 1 or (shape and batch is not None and shape != (batch,)) or (
                        shape and batch is None):
                    raise _fail(path, f"entry {key!r}: shape {shape}, the statistics are one value "
                                      f"{'per member, (B,) = ' + str((batch,)) if batch else 'each, ()'}")
                limit = MAX_STATS_ENTRY
            else:
                want_shape = shapes[key]
                if key in INTEGER_ARRAYS:
                    if dtype.kind != "i" or dtype.itemsize != 8:
                        raise _fail(path, f"entry {key!r}: dtype {dtype}, expected int64")
                elif dtype.kind != "f" or dtype.itemsize not in (4, 8):
                    raise _fail(path, f"entry {key!r}: dtype {dtype}, expected float64")
                if tuple(shape) != want_shape:
                    raise _fail(path, f"entry {key!r}: shape {tuple(shape)}, but the saved config "
                                      f"(M = {m} followers{f', B = {batch} members' if batch else ''}, "
                                      f"R = {r[0]} samples) gives {want_shape}")
                limit = math.prod(want_shape) * dtype.itemsize + HEADER_SLACK
            if info.file_size > limit:
                raise _fail(path, f"entry {key!r}: declares {info.file_size:,} bytes, more than its "
                                  f"shape holds ({limit:,}); refused unread")
            total += info.file_size
        return _read_entries(zf, infos, total, memory_limit, path)


def check_finite_records(arrays: Mapping[str, np.ndarray], path) -> None:
    """``t`` finite and non-decreasing (other arrays may hold NaN: a run may blow up)."""
    t = arrays["t"]
    if t.size and (not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0)):
        raise _fail(path, "entry 't': the sample times are not finite and non-decreasing")


def read_bounded_npz(path: str | Path, memory_limit: int | None = None) -> dict[str, np.ndarray]:
    """The arrays of any ``.npz`` of numbers, each entry's declared size checked against its own
    header's shape (no entry decompresses to more than its shape) and the total against
    ``memory_limit``, before a byte of data is read.

    Raises
    ------
    ResultsFormatError
        Naming the file and the entry.
    """
    path = Path(path)
    with _open_npz(path) as zf:
        total, infos = 0, {}
        for info in zf.infolist():
            key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            try:
                shape, _, dtype = _header(zf, info, path)
            except (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile,
                    RuntimeError) as exc:
                raise _fail(path, f"entry {key[:60]!r}: unreadable header ({type(exc).__name__}); "
                                  "the file is truncated or corrupt") from None
            if dtype.hasobject or dtype.kind not in "fiub":
                raise _fail(path, f"entry {key[:60]!r}: dtype {dtype}, not a number array")
            limit = math.prod(shape) * dtype.itemsize + HEADER_SLACK
            if info.file_size > limit:
                raise _fail(path, f"entry {key[:60]!r}: declares {info.file_size:,} bytes, more than "
                                  f"its shape {tuple(shape)} holds; refused unread")
            total += limit
            infos[key] = info
        return _read_entries(zf, infos, total, memory_limit, path)


def _read_entries(zf: zipfile.ZipFile, infos: Mapping, total: int, memory_limit: int | None,
                  path) -> dict[str, np.ndarray]:
    """The checked entries ``{key: ZipInfo}`` read as arrays, once their ``total`` declared bytes
    are within ``memory_limit``."""
    if memory_limit is not None and total > memory_limit:
        from ..problem.memory import format_size

        raise _fail(path, f"the arrays take {format_size(total)}, over the memory limit of "
                          f"{format_size(memory_limit)}; raise it deliberately with "
                          "--max-memory SIZE")
    out = {}
    for key, info in infos.items():
        try:
            with zf.open(info) as fh:
                out[key] = np.lib.format.read_array(fh, allow_pickle=False,
                                                    max_header_size=HEADER_SLACK)
        except (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile,
                RuntimeError) as exc:
            raise _fail(path, f"entry {key[:60]!r}: unreadable ({type(exc).__name__}: "
                              f"{str(exc)[:80]}); the file is truncated or corrupt") from None
    return out


def _open_npz(path: Path, hint: str = "") -> zipfile.ZipFile:
    """``path`` opened as a zip archive, or a :class:`ResultsFormatError` naming it (``hint``
    ends the message)."""
    try:
        return zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile, EOFError, ValueError) as exc:
        raise _fail(path, f"not readable as a NumPy .npz archive ({type(exc).__name__}: "
                          f"{str(exc)[:80]}){hint}") from None
