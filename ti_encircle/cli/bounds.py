"""Bounds of the command line's counts: every repeat-like option has a largest value.

An option that multiplies work (``bench --repeat``, the entries of ``--sizes``, ``--workers``, ``--members``,
``--ensemble``) is refused past its bound in :data:`COUNT_BOUNDS` before anything runs, naming
the option, the value and the range: ``bench --repeat 1000000000`` would otherwise run for years.
The bounds are far past what a study needs (the median of 100 repeats is as good as of 10^9).
Sizes (``--sizes``, ``--ensemble``) are refused by the memory estimate too.
"""

from __future__ import annotations

import math

from ..errors import ConfigError
from ..core.messages import number

__all__ = ["COUNT_BOUNDS", "count_problem", "check_counts"]

#: Option -> (least, most) value.
COUNT_BOUNDS = {
    "--repeat": (1, 100),
    "--sizes (entries)": (1, 64),
    "--topologies (entries)": (1, 32),
    "--agent-steps": (1, 1e13),
    "--numpy-seconds": (0, 3600),
    "--ensemble": (1, 1_000_000),
    "--members": (0, 1_000_000),
    "--threads": (1, 4096),
    "--accuracy-followers": (1, 10_000_000),
    "--workers": (1, 4096),
    "--fps": (0.01, 1000),
    "--every": (1, 10**9),
}


def count_problem(option: str, value, bounds: tuple[float, float] | None = None) -> str | None:
    """The message refusing ``value`` for ``option`` (None: within its bounds; None passes).

    Parameters
    ----------
    option : str
        A key of :data:`COUNT_BOUNDS` (or any name, with ``bounds``).
    value : int, float or None
    bounds : (float, float), optional

    Returns
    -------
    str or None
    """
    if value is None:
        return None
    lo, hi = bounds or COUNT_BOUNDS[option]
    name = option.split(" (")[0]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"{name}: {number(value)} is not a finite number; give {number(lo)} to {number(hi)}"
    if not lo <= value <= hi:
        what = "entries" if "(entries)" in option else "a value"
        return (f"{name}: {number(value)} is out of range; give {what} from {number(lo)} to "
                f"{number(hi)}" + (" (the median of a few repeats is as good as of many)"
                                   if name == "--repeat" else ""))
    return None


def check_counts(**values) -> None:
    """Refuse every value out of its bounds at once: ``check_counts(repeat=args.repeat, ...)``
    (keyword ``x_y`` is option ``--x-y``).

    Raises
    ------
    ConfigError
    """
    errs = [e for k, v in values.items()
            if (e := count_problem(k if k.startswith("--") else "--" + k.replace("_", "-"), v))]
    if errs:
        raise ConfigError(errs)
