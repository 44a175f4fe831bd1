"""Writing a run folder all or nothing: ``timeseries.npz``, ``summary.json`` and the figures.

:func:`save_run` (behind :meth:`SimulationResult.save` and :meth:`EnsembleResult.save`) checks
everything it can before it writes: the figure formats and dpi, the folder (a file in the way, a
broken link, a name too long, no permission) and takes the folder's lock
(:mod:`.locks`). It then renders the summary (non-finite numbers as ``null``, with a
warning: a run whose every follower dropped out has no λmin(H)), the time series and the figures
to temporary names, and only when the last is complete moves them all into place
(:class:`.files.StagedFiles`): a full disk or a failing figure leaves the folder as it was.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["save_run", "run_files"]


def run_files() -> tuple[str, ...]:
    """Every file name a run may write in its output directory: :data:`.fields.OUTPUT_FILES`
    and the features' figures (:func:`ti_encircle.features.registry.figure_names`), as PNG."""
    from ..features.registry import figure_names
    from .fields import OUTPUT_FILES

    return OUTPUT_FILES + tuple(f"{n}.png" for n in figure_names())


def save_run(res, out_dir: str | os.PathLike, figures: bool = True, formats=("png",),
             dpi: float | None = None) -> dict[str, Path]:
    """Write a result's run folder, all files or none.

    Parameters
    ----------
    res : SimulationResult or EnsembleResult
    out_dir : str or os.PathLike
        Created if missing.
    figures : bool
        Also the figures (``res.plot()``).
    formats : sequence of str
        Figure formats (``png``, ``pdf``, ``svg``).
    dpi : float, optional
        Of the PNG figures, 10 to 2400.

    Returns
    -------
    dict of str to pathlib.Path
        ``timeseries``, ``summary`` and each figure (by its stem for PNG, by its file name for
        the other formats).

    Raises
    ------
    FigureOptionError
        A bad format or dpi (nothing computed or written).
    OutputError, FolderBusyError
        The folder cannot be written, or another process writes into it.
    """
    from .files import StagedFiles
    from .locks import folder_lock
    from .outpaths import check_output_dir
    from ..plots.style import check_dpi, parse_formats
    from .store import timeseries_bytes

    formats = parse_formats(formats)  # before anything is computed
    dpi = None if dpi is None else check_dpi(dpi)
    out = check_output_dir(out_dir, "save(out_dir)", run_files())
    with folder_lock(out, "save", "save(out_dir)"):
        summary = res.summary
        data = timeseries_bytes(res)
        figs = res.plot() if figures else {}
        with StagedFiles(out) as stage:
            written = {"timeseries": stage.write_bytes("timeseries.npz", data),
                       "summary": stage.write_json("summary.json", summary)}
            if figs:
                from ..plots import run as plotting

                paths = plotting.save_figures(figs, out, formats=formats, dpi=dpi, stage=stage)
                written.update({p.stem if p.suffix == ".png" else p.name: p for p in paths})
    return written
