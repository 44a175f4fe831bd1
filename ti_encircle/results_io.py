"""A saved run loaded back: :func:`load` reads ``summary.json`` and ``timeseries.npz`` of a run folder.

:meth:`SimulationResult.save` (and :meth:`EnsembleResult.save`) write the format
:data:`FORMAT_VERSION`: ``summary.json`` carries ``"format_version"`` and ``timeseries.npz`` holds,
beside the named arrays (and, for runs with ``output.observer_components``,
``target_obs_components`` and ``leader_obs_components``, which files without them simply lack),
the backend's per-step statistics as ``stats.<name>`` entries. Folders
written before the format had a number (``summary.json`` without ``format_version``, read as
format 0) load too: their statistics are rebuilt from the summary (the settling times give the last
step above the tolerance exactly, ``last = round(t_settle / dt) - 1``).

The loaded object is the same class as the one that was saved, with its configuration validated
again, its topology rebuilt from it (the graph generators are seeded, so the same graph comes
back) and its ``summary`` the saved one, unchanged; plots, metrics, ``to_dataframe`` and
``animate`` work on it as on a fresh result.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .errors import TiEncircleError

__all__ = ["FORMAT_VERSION", "ResultsFormatError", "load", "stats_arrays", "timeseries_bytes",
           "write_timeseries", "read_timeseries"]

#: The format :meth:`SimulationResult.save` writes. 0: files without a number (ti_encircle 0.1.0).
FORMAT_VERSION = 1

_SINGLE_ARRAYS = ("t", "target", "agents", "u", "s", "target_obs_error", "leader_obs_error",
                  "final_state", "final_target")
_ENSEMBLE_ARRAYS = _SINGLE_ARRAYS[:-1]
#: Arrays written only where the run recorded them (``output.observer_components``); a file
#: without them loads as a run without them (the format number is unchanged).
_OPTIONAL_ARRAYS = ("target_obs_components", "leader_obs_components")


class ResultsFormatError(TiEncircleError, ValueError):
    """A run folder that cannot be loaded: files missing, unreadable or of another format."""


def stats_arrays(stats: dict) -> dict[str, np.ndarray]:
    """The statistics ``stats`` as ``{"stats.<name>": array}`` entries for ``timeseries.npz``."""
    return {f"stats.{k}": np.asarray(v) for k, v in stats.items()}


def write_timeseries(path: str | os.PathLike, res) -> Path:
    """Write a result's arrays and statistics to one compressed ``.npz``, atomically.

    The layout of ``timeseries.npz`` of a run folder (:meth:`SimulationResult.save`), plus
    ``format_version``; an ensemble's arrays are batch-first. The file is written to a temporary
    name in the same folder and renamed, so a reader never sees half a file.
    """
    from .io import atomic_write_bytes as _atomic_write_bytes

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write_bytes(path, timeseries_bytes(res))
    return path


def timeseries_bytes(res) -> bytes:
    """The bytes of the compressed ``.npz`` :func:`write_timeseries` writes (sent by workers)."""
    import io

    names = _ENSEMBLE_ARRAYS if res.agents.ndim == 4 else _SINGLE_ARRAYS
    names += tuple(k for k in _OPTIONAL_ARRAYS if getattr(res, k, None) is not None)
    buf = io.BytesIO()
    np.savez_compressed(buf, format_version=np.asarray(FORMAT_VERSION),
                        **{k: getattr(res, k) for k in names}, **stats_arrays(res.stats))
    return buf.getvalue()


def read_timeseries(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a file :func:`write_timeseries` wrote (``stats.*`` entries included)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise ResultsFormatError(f"{path}: not readable as a NumPy .npz archive ({exc})") from None
    version = int(out.pop("format_version", 0))
    if version > FORMAT_VERSION:
        raise ResultsFormatError(f"{path}: results format {version}; this ti_encircle reads formats 0 to "
                                 f"{FORMAT_VERSION}; upgrade ti_encircle")
    return out


def _stats_from_npz(data) -> dict:
    out = {}
    for name in data.files:
        if name.startswith("stats."):
            v = data[name]
            out[name[6:]] = v if v.ndim else v.item()
    return out


def _last_exceed(settle, n_steps: int, dt: float) -> int:
    """Inverse of :func:`ti_encircle.results.settling_from_last_exceed`."""
    if settle is None:
        return n_steps
    return int(round(float(settle) / dt)) - 1


def _stats_from_summary(summary: dict, n_steps: int, dt: float) -> dict:
    """Format 0: the statistics a summary implies (those it does not hold are left out)."""
    st = summary["settling_time"]
    stats = {
        "last_exceed_target": _last_exceed(st["target_observer"], n_steps, dt),
        "last_exceed_leader": _last_exceed(st["leader_observer"], n_steps, dt),
        "peak_abs_u": float(summary["peak_abs_u"]),
        "substeps_total": int(summary["substeps"]["total"]),
        "substeps_max": int(summary["substeps"]["max"]),
    }
    imp = summary.get("implicit")
    if imp:
        stats.update(sweeps_total=round(float(imp["sweeps_mean"]) * n_steps), sweeps_max=int(imp["sweeps_max"]),
                     unconverged_steps=int(imp["unconverged_steps"]),
                     unconverged_max_change=float(imp["unconverged_max_change"]))
        if "newton_steps_mean" in imp:
            stats.update(newton_total=round(float(imp["newton_steps_mean"]) * n_steps),
                         cg_total=round(float(imp["cg_iterations_mean"]) * n_steps),
                         cg_max=int(imp["cg_iterations_max"]), omega_final=float(imp["omega_final"]),
                         omega_cuts=int(imp["omega_cuts"]))
    return stats


def _read(run_dir: Path) -> tuple[dict, dict[str, np.ndarray], dict]:
    """summary, arrays and npz statistics of a run folder, with every check."""
    if not run_dir.is_dir():
        raise ResultsFormatError(f"{run_dir}: no such run folder (expected the --out folder of "
                                 "`ti-encircle run`, holding summary.json and timeseries.npz)")
    spath, npath = run_dir / "summary.json", run_dir / "timeseries.npz"
    missing = [p.name for p in (spath, npath) if not p.is_file()]
    if missing:
        raise ResultsFormatError(f"{run_dir}: {' and '.join(missing)} missing; a saved run has both "
                                 "(was it run with `ti-encircle run`, or is this a sweep or compare folder?)")
    try:
        summary = json.loads(spath.read_text())
    except (OSError, ValueError) as exc:
        raise ResultsFormatError(f"{spath}: not readable as JSON ({exc})") from None
    if not isinstance(summary, dict) or "config" not in summary:
        raise ResultsFormatError(f"{spath}: not a run summary (no 'config' key)")
    version = summary.get("format_version", 0)
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise ResultsFormatError(f"{spath}: format_version {version!r} is not a format number")
    if version > FORMAT_VERSION:
        written = summary.get("versions", {}).get("ti_encircle", "a newer version")
        raise ResultsFormatError(
            f"{spath}: results format {version}, written by ti_encircle {written}; this ti_encircle "
            f"reads formats 0 to {FORMAT_VERSION}. Upgrade ti_encircle, or rerun the scenario "
            "(its config is in summary.json) with this one")
    try:
        with np.load(npath, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if not k.startswith("stats.")}
            stats = _stats_from_npz(data)
    except (OSError, ValueError) as exc:
        raise ResultsFormatError(f"{npath}: not readable as a NumPy .npz archive ({exc})") from None
    names = _ENSEMBLE_ARRAYS if "ensemble_size" in summary else _SINGLE_ARRAYS
    lacking = [k for k in names if k not in arrays]
    if lacking:
        raise ResultsFormatError(f"{npath}: arrays {lacking} missing (has {sorted(arrays)}); "
                                 "the file is incomplete or from another program")
    if version >= 1 and not stats:
        raise ResultsFormatError(f"{npath}: no stats.* entries, which format {version} has")
    return summary, arrays, stats


def _scheme_choice(summary: dict):
    """The saved run's :class:`~ti_encircle.scheme_choice.SchemeChoice` (None before it existed)."""
    from .scheme_choice import SchemeChoice

    sc = summary.get("scheme_choice")
    if not isinstance(sc, dict):
        return None
    return SchemeChoice(str(sc.get("requested")), str(sc.get("scheme")), str(sc.get("reason")),
                        dict(sc.get("explicit_band_estimate") or {}),
                        list(summary.get("warnings") or []))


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
    from .config import load_config
    from .topology import build_topology

    run_dir = Path(run_dir)
    summary, arrays, stats = _read(run_dir)
    cfg = load_config(summary["config"])
    topology = build_topology(cfg)
    n_steps = int(summary.get("n_steps", int(round(cfg.integration.t_final / cfg.integration.dt))))
    dt = float(cfg.integration.dt)
    wall = dict(summary.get("wall_time", {}))
    choice = _scheme_choice(summary)
    if "ensemble_size" in summary:
        from .ensemble import EnsembleResult, batch_problem
        from .problem import build_problem

        if not stats:
            raise ResultsFormatError(f"{run_dir}: an ensemble saved before format 1 has no per-member "
                                     "statistics; rerun it to load it")
        scheme = choice.scheme if choice is not None else summary.get("scheme")
        problem = batch_problem(build_problem(cfg, topology, scheme=scheme), cfg.ensemble)
        res = EnsembleResult(config=cfg, topology=topology, problem=problem,
                             **{k: arrays[k] for k in _ENSEMBLE_ARRAYS + _OPTIONAL_ARRAYS if k in arrays},
                             stats=stats,
                             t1_max=float(summary["T1_max"]), t2_max=float(summary["T2_max"]),
                             wall_time=wall, scheme_choice=choice)
    else:
        from .results import SimulationResult

        if not stats:
            stats = _stats_from_summary(summary, n_steps, dt)
        res = SimulationResult(config=cfg, topology=topology, n_steps=n_steps, dt=dt,
                               **{k: arrays[k] for k in _SINGLE_ARRAYS + _OPTIONAL_ARRAYS if k in arrays},
                               stats=stats,
                               t1_max=float(summary["T1_max"]), t2_max=float(summary["T2_max"]),
                               wall_time=wall, scheme_choice=choice)
    res.__dict__["summary"] = summary  # the saved summary, unchanged (versions, wall time)
    return res
