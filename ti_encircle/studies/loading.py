"""Reading a sweep folder back: its rows as a DataFrame, a case's kept time series as arrays."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import ResultsFormatError
from ..results.store import read_timeseries
from ..core.messages import one_line, show
from .resume import MANIFEST, RESULTS_JSON, TIMESERIES_DIR

__all__ = ["load_results", "load_case_timeseries"]


def _rows(sweep_dir: Path) -> tuple[list[str], list[dict]]:
    if not sweep_dir.is_dir():
        raise ResultsFormatError(f"{sweep_dir}: no such sweep folder (expected the --out folder of "
                                 "`ti-encircle sweep`, holding sweep.json and results.json)")
    path = sweep_dir / RESULTS_JSON
    if not (sweep_dir / MANIFEST).is_file() or not path.is_file():
        raise ResultsFormatError(f"{sweep_dir}: no {MANIFEST} and {RESULTS_JSON}; is this a sweep folder? "
                                 "(a single run's folder loads with ti_encircle.load)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ResultsFormatError(f"{path}: not readable as JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise ResultsFormatError(f"{path}: not a sweep's results (no 'rows' list)")
    rows = [r for r in data["rows"] if isinstance(r, dict)]
    cols = list(data.get("columns") or [])
    for r in rows:
        cols += [c for c in r if c not in cols]
    return cols, rows


def load_results(sweep_dir: str | os.PathLike):
    """A sweep's rows (``results.json``) as a DataFrame, one row per run, in case order.

    Parameters
    ----------
    sweep_dir : str or os.PathLike
        A folder written by ``ti-encircle sweep``.

    Returns
    -------
    pandas.DataFrame
        The columns of ``results.csv``: ``case_index``, ``case_key``, ``status``, the swept keys,
        ``seed``, the flattened ``summary.json`` metrics (``settling_time.target_observer``,
        ``final.distance_error_max``, ...), ``wall_time.total_s``, ``error`` and, with
        ``keep: timeseries``, ``timeseries`` (the case's file, relative to ``sweep_dir``). A run
        that never settled has NaN there; list-valued cells (``topology.pinned``) stay lists.

    Raises
    ------
    ResultsFormatError
        Not a sweep folder, or its ``results.json`` unreadable.
    """
    from ..results.tables import need_extra

    pd = need_extra("pandas")
    cols, rows = _rows(Path(sweep_dir))
    df = pd.DataFrame.from_records(rows, columns=cols)
    if "case_index" in df:
        df = df.sort_values("case_index", kind="stable").reset_index(drop=True)
    for c in df.columns:  # None (never settled) as NaN in numeric columns
        if df[c].dtype == object and df[c].map(lambda v: v is None or isinstance(v, (int, float))
                                               and not isinstance(v, bool)).all() and df[c].notna().any():
            df[c] = pd.to_numeric(df[c])
    return df


def load_case_timeseries(sweep_dir: str | os.PathLike, case) -> dict[str, np.ndarray]:
    """The arrays a sweep with ``keep: timeseries`` kept for one case.

    Parameters
    ----------
    sweep_dir : str or os.PathLike
    case : int or str
        The case's ``case_index`` or ``case_key``.

    Returns
    -------
    dict of str to ndarray
        ``t``, ``target``, ``agents``, ``u``, ``s``, ``target_obs_error``, ``leader_obs_error``,
        ``final_state`` (and ``final_target``) as in ``timeseries.npz`` of a run, and the
        backend statistics as ``stats.<name>``.
    """
    sweep_dir = Path(sweep_dir)
    _, rows = _rows(sweep_dir)
    field = "case_index" if isinstance(case, (int, np.integer)) and not isinstance(case, bool) else "case_key"
    match = [r for r in rows if r.get(field) == case]
    if not match:
        raise ResultsFormatError(f"{sweep_dir}: no finished case with {field} {case!r}")
    row = match[0]
    rel = row.get("timeseries")
    if not rel:
        raise ResultsFormatError(f"{sweep_dir}: case {case!r} has no kept time series; add "
                                 "`keep: timeseries` to the experiment file and run the sweep again "
                                 "(finished cases rerun to write theirs)")
    from .trust import timeseries_problem

    # only the case's own file, inside the folder, intact (a sweep from before the file digests
    # has none to check)
    why = timeseries_problem(row, sweep_dir, TIMESERIES_DIR)
    if why is not None and "has no digest" not in why:
        raise ResultsFormatError(f"{sweep_dir / RESULTS_JSON}: case {one_line(show(case))}: "
                                 f"{one_line(why)}; run the sweep again to rewrite it")
    return read_timeseries(sweep_dir / TIMESERIES_DIR / f"{row['case_key']}.npz")
