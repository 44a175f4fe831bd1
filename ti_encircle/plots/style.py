"""One style for every figure: paper sizes, a colour-blind-safe palette, mathtext labels, file formats.

- Sizes: :data:`ONE_COLUMN_IN` (3.5 in) and :data:`TWO_COLUMN_IN` (7.16 in) wide, the column and
  page widths of the common two-column journal layouts; :func:`figsize` gives (width, height).
- Palette: Okabe & Ito's eight colours (distinguishable under the common colour-vision
  deficiencies), :data:`PALETTE`; the leader vermillion, the target black, followers in the
  others (:func:`follower_colour`); many followers by index on viridis with a colour bar.
- Labels: matplotlib's mathtext (``$\\|e_p\\|$``), no LaTeX installation needed (:func:`label`).
- Files: ``--format png,pdf,svg`` and ``--dpi`` (:func:`add_figure_arguments`,
  :func:`figure_options`) for ``run``, ``sweep`` and ``compare``.
"""

from __future__ import annotations

import math

import contextlib
from collections.abc import Sequence

from ..errors import TiEncircleError

__all__ = ["ONE_COLUMN_IN", "TWO_COLUMN_IN", "PALETTE", "LEADER_COLOUR", "LEADER_RGBA", "TARGET_COLOUR",
           "FORMATS", "DEFAULT_DPI", "figsize", "follower_colour", "label", "rc", "context",
           "FigureOptionError", "parse_formats", "check_dpi", "add_figure_arguments", "figure_options"]

#: Width of one column / of the full text of a two-column paper (in).
ONE_COLUMN_IN = 3.5
TWO_COLUMN_IN = 7.16

#: Okabe-Ito: black, orange, sky blue, bluish green, yellow, blue, vermillion, reddish purple.
PALETTE = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7")
LEADER_COLOUR = "#D55E00"
LEADER_RGBA = (0xD5 / 255, 0x5E / 255, 0.0, 1.0)
TARGET_COLOUR = "#000000"
#: Follower colours in order (orange, near the leader's vermillion, and yellow, faint on white, last).
_FOLLOWERS = ("#0072B2", "#009E73", "#CC79A7", "#56B4E9", "#E69F00", "#F0E442")
#: Reference lines: tolerance, bound, zero.
TOL_COLOUR = "0.15"
BOUND_COLOUR = "0.4"

#: Figure file formats ``--format`` accepts.
FORMATS = ("png", "pdf", "svg")
#: PNG resolution unless ``--dpi`` says otherwise (PDF and SVG are vector; their dpi only
#: rasterises images inside them).
DEFAULT_DPI = 150


def figsize(columns: int = 2, aspect: float = 0.62) -> tuple[float, float]:
    """(width, height) in inches: one column (3.5 in) or two (7.16 in) wide, height = aspect * width."""
    if columns not in (1, 2):
        raise ValueError(f"columns must be 1 or 2, got {columns!r}")
    w = ONE_COLUMN_IN if columns == 1 else TWO_COLUMN_IN
    return (w, round(w * aspect, 3))


def follower_colour(i: int):
    """Colour (RGBA) of the i-th of a few followers (0-based)."""
    from matplotlib.colors import to_rgba

    return to_rgba(_FOLLOWERS[i % len(_FOLLOWERS)])


def label(symbol: str, unit: str | None = None) -> str:
    """An axis label: the symbol in mathtext, the unit in parentheses, e.g. ``$x$ (m)``."""
    text = symbol if symbol.startswith("$") or " " in symbol else f"${symbol}$"
    return f"{text} ({unit})" if unit else text


def rc(columns: int = 2) -> dict:
    """matplotlib rcParams of the house style (smaller type for a one-column figure)."""
    from cycler import cycler

    base = 9.0 if columns == 2 else 8.0
    return {
        "font.size": base,
        "axes.titlesize": base,
        "axes.labelsize": base,
        "legend.fontsize": base - 1.5,
        "xtick.labelsize": base - 1,
        "ytick.labelsize": base - 1,
        "axes.prop_cycle": cycler(color=[_FOLLOWERS[0], _FOLLOWERS[1], _FOLLOWERS[2], LEADER_COLOUR,
                                         _FOLLOWERS[3], _FOLLOWERS[4], "#000000", _FOLLOWERS[5]]),
        "axes.grid": True,
        "grid.alpha": 0.3,
        "lines.linewidth": 1.2,
        "mathtext.fontset": "dejavusans",
        "axes.formatter.use_mathtext": True,
        "savefig.bbox": "tight",
        "savefig.pad_inches": 0.03,
        "pdf.fonttype": 42,  # TrueType in PDFs (editable text, accepted by publishers)
        "svg.fonttype": "none",
    }


@contextlib.contextmanager
def context(columns: int = 2):
    """``with style.context():`` figures built inside take the house style."""
    import matplotlib as mpl

    with mpl.rc_context(rc(columns)):
        yield


class FigureOptionError(TiEncircleError, ValueError):
    """A bad ``--format`` or ``--dpi``."""


def parse_formats(text: str | Sequence[str]) -> tuple[str, ...]:
    """``"png,pdf"`` or ``["png", "pdf"]`` -> ``("png", "pdf")``; raises :class:`FigureOptionError`."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out: list[str] = []
    for raw in items:
        f = str(raw).strip().lower().lstrip(".")
        if f not in FORMATS:
            raise FigureOptionError(f"--format {text if isinstance(text, str) else ','.join(items)}: "
                                    f"{raw!r} is not a figure format; choose from {', '.join(FORMATS)} "
                                    "(comma-separated, e.g. --format png,pdf)")
        if f not in out:
            out.append(f)
    if not out:
        raise FigureOptionError("--format: give at least one of " + ", ".join(FORMATS))
    return tuple(out)


def add_figure_arguments(p) -> None:
    """``--format`` and ``--dpi`` on an argparse (sub)parser."""
    p.add_argument("--format", default="png", metavar="FMT[,FMT]",
                   help=f"figure file formats, comma-separated, from {', '.join(FORMATS)} (default png)")
    p.add_argument("--dpi", type=float, default=DEFAULT_DPI,
                   help=f"resolution of PNG figures in dots per inch (default {DEFAULT_DPI})")


def check_dpi(dpi) -> float:
    """``dpi`` as a float between 10 and 2400 dots per inch; raises :class:`FigureOptionError`."""
    try:
        value = float(dpi)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(dpi, bool) or not (10 <= value <= 2400):
        from ..core.messages import show

        raise FigureOptionError(f"--dpi {show(dpi, 30)}: choose a resolution between 10 and 2400 dots per inch")
    return value


def figure_options(args) -> dict:
    """``{"formats": (...), "dpi": float}`` from parsed ``--format``/``--dpi``, checked."""
    return {"formats": parse_formats(args.format), "dpi": check_dpi(args.dpi)}


def styled(fn):
    """Decorator: the figure ``fn`` builds takes the house style (:func:`context`)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with context(kwargs.get("columns", 2) if isinstance(kwargs.get("columns", 2), int) else 2):
            return fn(*args, **kwargs)

    return wrapper


def plain_ticks(axis, values=None) -> None:
    """Tick labels of a (log) axis as plain numbers (``2``, ``0.05``, ``300``), not ``2x10^0``.

    With ``values`` (e.g. the swept values, at most 12 of them), the ticks sit at those values.
    Otherwise minor ticks are labelled (at 2 and 5 of each decade) only when the axis spans less
    than two decades, where the major ticks alone would leave it nearly bare.
    """
    import math

    from matplotlib import ticker

    def fmt(v, _pos=None):
        return f"{v:g}" if v != 0 else "0"

    if values is not None and 0 < len(values) <= 12:
        axis.set_major_locator(ticker.FixedLocator(sorted(values)))
        axis.set_major_formatter(ticker.FuncFormatter(fmt))
        axis.set_minor_formatter(ticker.NullFormatter())
        return
    axis.set_major_formatter(ticker.FuncFormatter(fmt))
    if axis.get_scale() != "log":
        return
    lo, hi = sorted(axis.get_view_interval())
    span = math.log10(hi / lo) if lo > 0 and hi > 0 else 10.0
    if span < 2.0:
        axis.set_minor_locator(ticker.LogLocator(base=10, subs=(2.0, 5.0)))
        axis.set_minor_formatter(ticker.FuncFormatter(fmt))
    else:
        axis.set_minor_formatter(ticker.NullFormatter())


def log_limits(values, floor: float = 1e-16, decades: float = 12.0, extra=()) -> tuple[float, float]:
    """(lo, hi) of a log axis over the data's meaningful range.

    ``hi`` is the largest finite value (and of ``extra``, e.g. a tolerance line), ``lo`` the
    smallest finite value above ``floor`` but at most ``decades`` decades below ``hi``, each
    widened to a round number. Values below ``lo`` (zeros included) are then drawn at ``lo``
    (the axis floor) rather than leaving empty decades down to ``floor``.
    """
    import math

    import numpy as np

    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    ex = [float(e) for e in extra if e is not None and np.isfinite(e) and e > 0]
    pos = v[v > floor]
    cands = ([float(pos.max())] if pos.size else []) + ex
    hi = max(cands) if cands else 1.0
    lo = float(pos.min()) if pos.size else hi * 1e-3
    lo = min([lo, *ex])
    lo = max(lo, hi * 10.0 ** (-decades), floor)
    lo = 10.0 ** math.floor(math.log10(lo) + 1e-9)
    hi = 10.0 ** math.ceil(math.log10(hi) - 1e-9)
    if hi <= lo:  # constant data on a decade: one decade above it
        hi = lo * 10.0
    return lo, hi


def line_colours(n: int) -> list:
    """n colours for lines of different groups: Okabe-Ito up to 7, viridis above."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgba

    seven = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#000000", "#56B4E9", "#E69F00")
    if n <= len(seven):
        return [to_rgba(c) for c in seven[:n]]
    return [colormaps["viridis"](0.95 * i / max(1, n - 1)) for i in range(n)]
