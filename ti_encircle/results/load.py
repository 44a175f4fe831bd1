"""A saved run folder loaded back as the result that was saved: :func:`load` (``ti_encircle.load``).

It reads the folder through :func:`~.store.read_run` and builds a
:class:`~.single.SimulationResult` or an
:class:`~.ensemble.EnsembleResult`, whichever the folder holds.
"""

from __future__ import annotations

import os

from .ensemble import EnsembleResult
from .single import SimulationResult
from .store import read_run

_CLASSES = {"single": SimulationResult, "ensemble": EnsembleResult}


def load(run_dir: str | os.PathLike):
    """Load a saved run folder back as the object that was saved.

    Parameters
    ----------
    run_dir : str or os.PathLike
        A folder written by ``ti-encircle run`` / :meth:`SimulationResult.save`.

    Returns
    -------
    SimulationResult or EnsembleResult
        Arrays as saved (bit-identical), ``summary`` the saved ``summary.json``.

    Raises
    ------
    ResultsFormatError
        Files missing or unreadable, or a format newer than :data:`FORMAT_VERSION`.
    ConfigError
        The saved configuration is not valid for this version of ti_encircle.
    """
    return read_run(run_dir, lambda kind, fields: _CLASSES[kind](**fields))
