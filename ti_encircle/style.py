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

import contextlib
from collections.abc import Sequence

from .errors import TiEncircleError

__all__ = ["ONE_COLUMN_IN", "TWO_COLUMN_IN", "PALETTE", "LEADER_COLOUR", "LEADER_RGBA", "TARGET_COLOUR",
           "FORMATS", "DEFAULT_DPI", "figsize", "follower_colour", "label", "rc", "context",
           "FigureOptionError", "parse_formats", "add_figure_arguments", "figure_options"]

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
TOL_COLOUR = "#009E73"
BOUND_COLOUR = "#CC79A7"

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


def figure_options(args) -> dict:
    """``{"formats": (...), "dpi": float}`` from parsed ``--format``/``--dpi``, checked."""
    formats = parse_formats(args.format)
    dpi = float(args.dpi)
    if not (10 <= dpi <= 2400):
        raise FigureOptionError(f"--dpi {args.dpi:g}: choose a resolution between 10 and 2400 dots per inch")
    return {"formats": formats, "dpi": dpi}
