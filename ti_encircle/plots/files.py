"""Figures to files: :func:`save_figures` writes PNG, PDF or SVG, each file atomically (matplotlib
is imported where a figure is checked, not at import)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..results.files import atomic_output

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["save_figures", "DPI"]

#: Default resolution of PNG files (dots per inch).
DPI = 150


def save_figures(figs: Mapping[str, Figure], out_dir: str | os.PathLike,
                 formats: Sequence[str] = ("png",), dpi: float | None = None,
                 stage=None) -> list[Path]:
    """Write figures as PNG (and/or PDF, SVG) files, each atomically.

    Each figure is rendered (Agg for PNG) to a temporary file in ``out_dir`` and moved to
    ``out_dir / f"{name}.{fmt}"`` with :func:`os.replace`, so a reader never sees a half-written
    file and an old file is replaced whole or not at all. The bounding box is fitted to the
    drawn artists (``bbox_inches="tight"``), so no title or label is cut off.

    Parameters
    ----------
    figs : mapping of str to matplotlib.figure.Figure
        File stem (no directory part; a trailing ``.png`` is allowed) to figure.
    out_dir : str or os.PathLike
        Directory, created if missing.
    formats : sequence of str, default ("png",)
        Any of ``png``, ``pdf``, ``svg`` (:data:`ti_encircle.plots.style.FORMATS`).
    dpi : float, optional
        Resolution (dots per inch) of PNGs; default ``DPI``.
    stage : ti_encircle.results.files.StagedFiles, optional
        Write into this stage (the files move into place with the others written beside them)
        instead of renaming each one as soon as it is complete.

    Returns
    -------
    list of pathlib.Path
        The written files, figure by figure in the order of ``figs``, formats in the given order.
    """
    from matplotlib.figure import Figure

    from .style import check_dpi, parse_formats

    formats = parse_formats(formats)
    dpi = DPI if dpi is None else check_dpi(dpi)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in figs.items():
        stem = str(name)
        if stem.endswith(".png"):
            stem = stem[:-4]
        if not stem or stem in (".", "..") or "/" in stem or os.sep in stem or (
                os.altsep and os.altsep in stem):
            raise ValueError(f"figure name must be a plain file stem, got {name!r}")
        if not isinstance(fig, Figure):
            raise TypeError(f"figs[{name!r}] is {type(fig).__name__}, not a matplotlib Figure")
        for fmt in formats:
            final = out / f"{stem}.{fmt}"
            if stage is not None:
                with open(stage.path(final.name), "wb") as fh:
                    fig.savefig(fh, format=fmt, dpi=dpi, bbox_inches="tight", pad_inches=0.04)
            else:
                with atomic_output(final) as tmp, open(tmp, "wb") as fh:
                    fig.savefig(fh, format=fmt, dpi=dpi, bbox_inches="tight", pad_inches=0.04)
            written.append(final)
    return written
