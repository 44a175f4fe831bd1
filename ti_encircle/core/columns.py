"""Named columns of a packed parameter array: the index of each name, defined once (issue #25).

A feature's constants reach its Taichi kernels as one small 1-d ndarray (a kernel argument costs
a launch slot, a field per constant would cost a compile). :class:`Columns` names its words once,
in the feature's folder, and every user reads them by that name: the host packs by name
(:meth:`Columns.pack`), a kernel reads ``prm[PRM.gain]``, a test views an array by name
(:meth:`Columns.view`). Inside a ``ti.func`` ``PRM.gain`` is a Python int at compile time, so the
compiled kernel is the one a literal index gives (experiments/plugin_probe/probe_columns.py).

A field is a name (one word) or a ``(name, count)`` pair (``count`` consecutive words, the name
being the index of the first); an optional ``tail`` names a run of words of any length after the
fixed ones (``PRM.tail_name == PRM.width``, e.g. a knot table).
"""

from __future__ import annotations

from typing import Iterable, Union

import numpy as np

__all__ = ["Columns"]

Field = Union[str, tuple]
#: Names a column cannot take (the attributes of :class:`Columns` itself).
RESERVED = frozenset({"name", "dtype", "fields", "width", "tail", "count", "pack", "zeros",
                      "view"})


class Columns:
    """Named columns of a packed array of ``dtype`` (default float64).

    Parameters
    ----------
    name : str
        What the array is (for error messages), e.g. ``"safety"``.
    fields : sequence of str or (str, int)
        The columns in order; ``(name, count)`` for ``count`` consecutive words.
    dtype : numpy dtype, optional
        Of the packed array (float64; int64 for a control array).
    tail : str, optional
        Name of a run of words of any length after the fixed columns (index ``width``).

    Attributes
    ----------
    <field> : int
        The index of the field's (first) word; ``<tail>`` is ``width``.
    fields : tuple of str
        The field names, in order.
    width : int
        The number of fixed words.

    Examples
    --------
    >>> PRM = Columns("safety", ("radius", "gain", ("std", 3)))
    >>> PRM.radius, PRM.gain, PRM.std, PRM.width
    (0, 1, 2, 5)
    >>> PRM.pack(radius=0.5, gain=2.0, std=(1, 2, 3)).tolist()
    [0.5, 2.0, 1.0, 2.0, 3.0]
    """

    def __init__(self, name: str, fields: Iterable[Field], *, dtype=np.float64,
                 tail: str | None = None):
        self.name = str(name)
        self.dtype = np.dtype(dtype)
        names, counts, index = [], {}, 0
        for f in fields:
            key, count = (f, 1) if isinstance(f, str) else (f[0], int(f[1]))
            if not (isinstance(key, str) and key.isidentifier()) or key.startswith("_"):
                raise ValueError(f"{self.name}: a column name must be a public identifier, "
                                 f"got {key!r}")
            if key in counts or key == tail or key in RESERVED:
                raise ValueError(f"{self.name}: column name {key!r} is given twice or is "
                                 f"reserved (Columns' own attributes)")
            if count < 1:
                raise ValueError(f"{self.name}: column {key!r} needs at least one word, "
                                 f"got {count}")
            names.append(key)
            counts[key] = count
            setattr(self, key, index)
            index += count
        self.fields = tuple(names)
        self.width = index
        self.tail = tail
        self._counts = counts
        if tail is not None:
            if not tail.isidentifier() or tail.startswith("_") or tail in RESERVED:
                raise ValueError(f"{self.name}: tail name {tail!r} is not a public identifier "
                                 f"or is reserved")
            setattr(self, tail, index)

    def count(self, field: str) -> int:
        """The number of words of ``field``."""
        self._check_name(field)
        return self._counts[field]

    def _check_name(self, field: str) -> None:
        if field not in self._counts:
            raise AttributeError(f"{self.name}: no column {field!r}; the columns are "
                                 f"{list(self.fields)}")

    def pack(self, **values) -> np.ndarray:
        """The packed 1-d array: every field by name (a ``count``-word field takes a sequence
        of ``count`` numbers), then the tail's words where the columns have one.

        Raises
        ------
        ValueError
            Naming the missing and the unknown columns, or a multi-word value of the wrong size.
        """
        tail = values.pop(self.tail, ()) if self.tail is not None else ()
        missing = [f for f in self.fields if f not in values]
        unknown = [k for k in values if k not in self._counts]
        if missing or unknown:
            raise ValueError(f"{self.name}: missing columns {missing}, unknown columns "
                             f"{unknown}; give every one of {list(self.fields)} by name")
        tail = np.asarray(tail, dtype=self.dtype).reshape(-1)
        out = np.zeros(self.width + tail.size, dtype=self.dtype)
        for f in self.fields:
            i, n = getattr(self, f), self._counts[f]
            v = np.asarray(values[f], dtype=self.dtype).reshape(-1)
            if v.size != n:
                raise ValueError(f"{self.name}: column {f!r} takes {n} number(s), got {v.size}")
            out[i:i + n] = v
        out[self.width:] = tail
        return out

    def zeros(self, *lead: int, tail: int = 0) -> np.ndarray:
        """A zero array of shape ``lead + (width + tail,)``."""
        return np.zeros(tuple(int(n) for n in lead) + (self.width + int(tail),), dtype=self.dtype)

    def view(self, array: np.ndarray) -> "ColumnsView":
        """Read and write the columns of ``array`` (shape (..., >= width)) by name: a one-word
        field is ``array[..., i]``, a ``count``-word one (and the tail) a slice of the last axis;
        both are NumPy views, so assignments write ``array``."""
        a = np.asarray(array)
        if a.ndim < 1 or a.shape[-1] < self.width:
            raise ValueError(f"{self.name}: an array of shape (..., >= {self.width}) is needed, "
                             f"got shape {a.shape}")
        return ColumnsView(self, array)

    def __repr__(self) -> str:
        tail = f", tail={self.tail!r}" if self.tail else ""
        return f"Columns({self.name!r}, {self.fields!r}, width={self.width}{tail})"


class ColumnsView:
    """Named access to an array's columns (:meth:`Columns.view`)."""

    __slots__ = ("_columns", "_array")

    def __init__(self, columns: Columns, array: np.ndarray):
        object.__setattr__(self, "_columns", columns)
        object.__setattr__(self, "_array", array)

    def _index(self, key: str):
        cols = self._columns
        if key == cols.tail:
            return slice(cols.width, None)
        cols._check_name(key)
        i, n = getattr(cols, key), cols.count(key)
        return i if n == 1 else slice(i, i + n)

    def __getattr__(self, key: str):
        return self._array[..., self._index(key)]

    def __setattr__(self, key: str, value) -> None:
        self._array[..., self._index(key)] = value
