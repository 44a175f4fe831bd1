"""Values shown in error messages: short, bounded, plain.

Messages quote what the user gave (keys, paths, values), and a key may hold a newline or a
terminal escape code: :func:`one_line` escapes every control character of one problem line (a
newline in a key cannot forge a second problem), :func:`plain` those of a whole message but its
own line breaks (an escape code never reaches the terminal raw).

A message quotes what the user gave. The value may be a 10^9-element list built by YAML aliases, a
300-digit integer or a NumPy scalar; :func:`show` renders any of them in at most ``width``
characters without ever building the whole ``repr`` first, and :func:`number` writes a number the
way a person reads it (``3.96e+300``, not ``np.float64(3.96e+300)`` or 300 digits).
"""

from __future__ import annotations

import math
import re
import reprlib
from numbers import Integral, Real

__all__ = ["number", "show", "plain", "one_line"]

#: Integers with more digits than this are written in scientific notation.
MAX_INT_DIGITS = 15


def number(x) -> str:
    """A number for a message: a short integer, or ``%.4g``; NumPy scalars as plain numbers.

    Parameters
    ----------
    x : int, float or NumPy scalar

    Returns
    -------
    str
    """
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, Integral):
        x = int(x)
        if abs(x) < 10**MAX_INT_DIGITS:
            return str(x)
        return f"{float(x):.4g}" if x.bit_length() < 1024 else f"~1e+{int(x.bit_length() * 0.30103)}"
    if isinstance(x, Real):
        x = float(x)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return f"{x:.4g}"
    return show(x)


class _Repr(reprlib.Repr):
    def __init__(self):
        super().__init__()
        self.maxlevel = 3
        self.maxlist = self.maxtuple = self.maxdict = self.maxset = 6
        self.maxstring = 50
        self.maxlong = MAX_INT_DIGITS
        self.maxother = 50

    def repr_int(self, x, level):
        return number(x)

    def repr_float(self, x, level):
        return repr(x) if len(repr(x)) <= 12 else number(x)

    def repr1(self, x, level):
        if type(x).__module__ == "numpy" and hasattr(x, "item") and getattr(x, "ndim", 1) == 0:
            x = x.item()  # np.float64(2.5) -> 2.5
        return super().repr1(x, level)


_REPR = _Repr()


def show(v, width: int = 60) -> str:
    """A bounded ``repr`` of ``v`` (containers cut after a few items and levels), <= ``width`` chars.

    Parameters
    ----------
    v : object
    width : int

    Returns
    -------
    str
    """
    s = _REPR.repr(v)
    return s if len(s) <= width else s[: width - 3] + "..."


_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029\u200b-\u200f\u202a-\u202e\u2066-\u2069]")
_CONTROL_BUT_NEWLINE = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u200b-\u200f"
                                  r"\u202a-\u202e\u2066-\u2069]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t", "\x1b": "\\x1b"}


def _escape(m: "re.Match") -> str:
    c = m.group(0)
    if c in _NAMED:
        return _NAMED[c]
    o = ord(c)
    return f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}"


def one_line(text) -> str:
    """``text`` with every control character (newlines, escape codes, bidirectional marks) escaped
    as ``\\n``, ``\\x1b``, ``\\u202e``: one line, printed as it reads.

    Parameters
    ----------
    text : object
        Converted with ``str``.

    Returns
    -------
    str
    """
    return _CONTROL.sub(_escape, str(text))


def plain(text) -> str:
    """``text`` with every control character but its newlines escaped (see :func:`one_line`).

    Parameters
    ----------
    text : object

    Returns
    -------
    str
    """
    return _CONTROL_BUT_NEWLINE.sub(_escape, str(text))
