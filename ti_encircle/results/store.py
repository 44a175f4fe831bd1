"""A saved run folder read back: :func:`read_run` reads its ``summary.json`` and ``timeseries.npz``.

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
import math
import os
from pathlib import Path

import numpy as np

from ..errors import ResultsFormatError, TiEncircleError
from ..core.messages import show
from .fields import ENSEMBLE_ARRAYS, FORMAT_VERSION, OPTIONAL_ARRAYS, SINGLE_ARRAYS

__all__ = ["read_run", "stats_arrays", "timeseries_bytes", "write_timeseries", "read_timeseries"]

#: Largest summary.json :func:`load` reads (a run's summary is a few KiB; its config may hold p0).
MAX_SUMMARY_BYTES = 64 * 2**20


def stats_arrays(stats: dict) -> dict[str, np.ndarray]:
    """The statistics ``stats`` as ``{"stats.<name>": array}`` entries for ``timeseries.npz``."""
    return {f"stats.{k}": np.asarray(v) for k, v in stats.items()}


def write_timeseries(path: str | os.PathLike, res) -> Path:
    """Write a result's arrays and statistics to one compressed ``.npz``, atomically.

    The layout of ``timeseries.npz`` of a run folder (:meth:`SimulationResult.save`), plus
    ``format_version``; an ensemble's arrays are batch-first. The file is written to a temporary
    name in the same folder and renamed, so a reader never sees half a file.
    """
    from .files import atomic_write_bytes as _atomic_write_bytes

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write_bytes(path, timeseries_bytes(res))
    return path


def timeseries_bytes(res) -> bytes:
    """The bytes of the compressed ``.npz`` :func:`write_timeseries` writes (sent by workers)."""
    import io

    names = ENSEMBLE_ARRAYS if res.agents.ndim == 4 else SINGLE_ARRAYS
    names += tuple(k for k in OPTIONAL_ARRAYS if getattr(res, k, None) is not None)
    buf = io.BytesIO()
    np.savez_compressed(buf, format_version=np.asarray(FORMAT_VERSION),
                        **{k: getattr(res, k) for k in names}, **stats_arrays(res.stats))
    return buf.getvalue()


def read_timeseries(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a file :func:`write_timeseries` wrote (``stats.*`` entries included).

    Bounded (:func:`.npz_check.read_bounded_npz`): an entry that declares more bytes
    than its shape holds, or arrays past the memory limit, are refused unread; a truncated or
    corrupt file is a :class:`ResultsFormatError` naming it and the entry.
    """
    from ..problem.memory import memory_limit
    from .npz_check import read_bounded_npz

    path = Path(path)
    out = read_bounded_npz(path, memory_limit()[0])
    fv = out.pop("format_version", np.asarray(0))
    version = int(fv) if fv.ndim == 0 and fv.dtype.kind in "iu" else FORMAT_VERSION + 1
    if version > FORMAT_VERSION:
        raise ResultsFormatError(f"{path}: results format {show(fv)}; this ti_encircle reads formats "
                                 f"0 to {FORMAT_VERSION}; upgrade ti_encircle")
    return out


def _stats_from_npz(data) -> dict:
    out = {}
    for name in data.files:
        if name.startswith("stats."):
            v = data[name]
            out[name[6:]] = v if v.ndim else v.item()
    return out


def _last_exceed(settle, n_steps: int, dt: float) -> int:
    """Inverse of :func:`.settling.settling_from_last_exceed`."""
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


def _read_summary(run_dir: Path) -> tuple[Path, Path, dict, int]:
    """The paths, the summary and its format number of a run folder, with the file checks."""
    if not run_dir.is_dir():
        raise ResultsFormatError(f"{run_dir}: no such run folder (expected the --out folder of "
                                 "`ti-encircle run`, holding summary.json and timeseries.npz)")
    spath, npath = run_dir / "summary.json", run_dir / "timeseries.npz"
    missing = [p.name for p in (spath, npath) if not p.is_file()]
    if missing:
        raise ResultsFormatError(f"{run_dir}: {' and '.join(missing)} missing; a saved run has both "
                                 "(was it run with `ti-encircle run`, or is this a sweep or compare folder?)")
    try:
        if spath.stat().st_size > MAX_SUMMARY_BYTES:
            raise ResultsFormatError(f"{spath}: {spath.stat().st_size:,} bytes; a run's summary is "
                                     f"at most {MAX_SUMMARY_BYTES // 2**20} MiB")
        summary = json.loads(spath.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        raise ResultsFormatError(f"{spath}: not readable as JSON ({str(exc)[:100]})") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("config"), dict):
        raise ResultsFormatError(f"{spath}: not a run summary (no 'config' mapping)")
    version = summary.get("format_version", 0)
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise ResultsFormatError(f"{spath}: format_version {show(version)} is not a format number")
    if version > FORMAT_VERSION:
        written = summary.get("versions", {}).get("ti_encircle", "a newer version") if isinstance(
            summary.get("versions"), dict) else "a newer version"
        raise ResultsFormatError(
            f"{spath}: results format {version}, written by ti_encircle {show(written)}; this ti_encircle "
            f"reads formats 0 to {FORMAT_VERSION}. Upgrade ti_encircle, or rerun the scenario "
            "(its config is in summary.json) with this one")
    return spath, npath, summary, version


def _number_or_null(summary: dict, key: str, spath: Path, required: bool = True) -> float:
    if key not in summary:
        if required:
            raise ResultsFormatError(f"{spath}: field {key} missing; the summary is incomplete")
        return math.nan
    v = summary[key]
    if v is None:  # not finite when it was written
        return math.nan
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        raise ResultsFormatError(f"{spath}: field {key} is {show(v, 40)}, not a number or null")
    return float(v)


def _check_summary(summary: dict, cfg, spath: Path) -> int:
    """The fields :func:`load` reads, checked against the saved config; returns the step count."""
    steps = int(round(cfg.integration.t_final / cfg.integration.dt))
    n_steps = summary.get("n_steps", steps)
    if not isinstance(n_steps, int) or isinstance(n_steps, bool) or n_steps != steps:
        raise ResultsFormatError(f"{spath}: field n_steps is {show(n_steps, 30)}, but the saved config "
                                 f"gives {steps} steps (t_final / dt)")
    if "n_followers" in summary and summary["n_followers"] != cfg.followers.count:
        raise ResultsFormatError(f"{spath}: field n_followers is {show(summary['n_followers'], 30)}, "
                                 f"but the saved config has {cfg.followers.count} followers")
    size = cfg.ensemble.size if cfg.ensemble is not None else None
    if ("ensemble_size" in summary) != (size is not None) or (
            size is not None and summary["ensemble_size"] != size):
        raise ResultsFormatError(f"{spath}: field ensemble_size is "
                                 f"{show(summary.get('ensemble_size'), 30) if 'ensemble_size' in summary else 'missing'}"
                                 f", but the saved config has {size if size else 'no ensemble'}")
    for key in ("T1_max", "T2_max"):
        _number_or_null(summary, key, spath)
    for key, kind in (("wall_time", dict), ("scheme_choice", (dict, type(None))),
                      ("warnings", list), ("scheme", str)):
        if key in summary and not isinstance(summary[key], kind):
            raise ResultsFormatError(f"{spath}: field {key} is {type(summary[key]).__name__}, not a "
                                     f"{'mapping' if kind is dict else getattr(kind, '__name__', 'mapping or null')}")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
               for v in dict(summary.get("wall_time", {})).values()):
        raise ResultsFormatError(f"{spath}: field wall_time holds a value that is not a number")
    sc = summary.get("scheme_choice")
    if isinstance(sc, dict) and sc.get("scheme") not in ("explicit", "implicit", "sampled"):
        raise ResultsFormatError(f"{spath}: field scheme_choice.scheme is {show(sc.get('scheme'), 30)}, "
                                 "not explicit, implicit or sampled")
    return steps


def _samples(cfg, n_steps: int) -> tuple[int, int]:
    """The least and most recorded samples R a run of ``n_steps`` steps holds."""
    r = n_steps // max(1, int(cfg.integration.record_interval)) + 1
    return r, r + 1


def _read(run_dir: Path, cfg=None) -> tuple[dict, dict[str, np.ndarray], dict]:
    """summary, arrays and npz statistics of a run folder, with every check."""
    from ..config import load_config
    from ..problem.memory import memory_limit
    from .npz_check import check_finite_records, read_checked_npz

    spath, npath, summary, version = _read_summary(run_dir)
    if cfg is None:
        from ..errors import ConfigError

        try:
            cfg = load_config(summary["config"])
        except ConfigError as exc:  # name the file the config came from
            raise ConfigError(exc.errors, source=f"{spath}, field config") from None
    n_steps = _check_summary(summary, cfg, spath)
    batch = cfg.ensemble.size if cfg.ensemble is not None else None
    names = ENSEMBLE_ARRAYS if batch is not None else SINGLE_ARRAYS
    data = read_checked_npz(npath, cfg.followers.count, batch, _samples(cfg, n_steps), names,
                            OPTIONAL_ARRAYS, memory_limit(getattr(cfg.limits, "max_memory", None))[0])
    check_finite_records(data, npath)
    arrays = {k: v for k, v in data.items() if not k.startswith("stats.") and k != "format_version"}
    stats = {k[6:]: (v if v.ndim else v.item()) for k, v in data.items() if k.startswith("stats.")}
    if version >= 1 and not stats:
        raise ResultsFormatError(f"{npath}: no stats.* entries, which format {version} has")
    return summary, arrays, stats, cfg


#: Statistics every run's backend records (the implicit and communication ones only some).
SINGLE_STATS = ("last_exceed_target", "last_exceed_leader", "peak_abs_u", "substeps_total",
                "substeps_max")


def _check_stats(stats: dict, names, batch: int | None, npath: Path) -> None:
    """The statistics the metrics read are there (one value, or one per member)."""
    lacking = [k for k in names if k not in stats]
    if lacking:
        raise ResultsFormatError(f"{npath}: statistics {['stats.' + k for k in lacking]} missing; "
                                 "the file is incomplete")


def _scheme_choice(summary: dict, spath: Path):
    """The saved run's :class:`~ti_encircle.problem.scheme_choice.SchemeChoice` (None before it existed)."""
    from ..problem.scheme_choice import SchemeChoice

    sc = summary.get("scheme_choice")
    if not isinstance(sc, dict):
        return None
    band = sc.get("explicit_band_estimate") or {}
    warns = summary.get("warnings") or []
    if not isinstance(band, dict):
        raise ResultsFormatError(f"{spath}: field scheme_choice.explicit_band_estimate is "
                                 f"{type(band).__name__}, not a mapping")
    if not isinstance(warns, list):
        raise ResultsFormatError(f"{spath}: field warnings is {type(warns).__name__}, not a list")
    return SchemeChoice(str(sc.get("requested")), str(sc.get("scheme")), str(sc.get("reason")),
                        dict(band), [str(w) for w in warns])


def read_run(run_dir: str | os.PathLike, make):
    """A saved run folder checked and read, and ``make(kind, fields)`` of its parts.

    ``kind`` is ``"single"`` or ``"ensemble"``; ``fields`` the keyword arguments of the result's
    class (configuration validated again, topology and, for an ensemble, the batched problem
    rebuilt, arrays as saved, statistics); the object ``make`` returns gets the saved summary.
    A field that is not what a saved run holds is a :class:`ResultsFormatError`, not a traceback.
    """
    run_dir = Path(run_dir)
    summary, arrays, stats, cfg = _read(run_dir)
    spath = run_dir / "summary.json"
    try:
        kind, fields = _parts(run_dir, spath, summary, arrays, stats, cfg)
        res = make(kind, fields)
    except TiEncircleError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, OverflowError) as exc:
        # every field load reads is checked above; whatever slipped through is named, not a traceback
        raise ResultsFormatError(f"{spath}: a field is not what a saved run holds "
                                 f"({type(exc).__name__}: {str(exc)[:80]}); rerun the scenario "
                                 "(its config is in summary.json)") from None
    res.__dict__["summary"] = summary  # the saved summary, unchanged (versions, wall time)
    return res


def _parts(run_dir: Path, spath: Path, summary: dict, arrays: dict, stats: dict, cfg):
    """The kind and the fields of the result of a checked run folder."""
    from ..topology import build_topology

    topology = build_topology(cfg)
    n_steps = int(round(cfg.integration.t_final / cfg.integration.dt))
    dt = float(cfg.integration.dt)
    wall = dict(summary.get("wall_time", {}))
    choice = _scheme_choice(summary, spath)
    t1, t2 = _number_or_null(summary, "T1_max", spath), _number_or_null(summary, "T2_max", spath)
    if "ensemble_size" in summary:
        from ..problem.batch import batch_problem
        from ..problem.build import build_problem

        if not stats:
            raise ResultsFormatError(f"{run_dir}: an ensemble saved before format 1 has no per-member "
                                     "statistics; rerun it to load it")
        _check_stats(stats, SINGLE_STATS, cfg.ensemble.size, run_dir / "timeseries.npz")
        scheme = choice.scheme if choice is not None else summary.get("scheme")
        problem = batch_problem(build_problem(cfg, topology, scheme=scheme), cfg.ensemble)
        return "ensemble", dict(config=cfg, topology=topology, problem=problem,
                                **{k: arrays[k] for k in ENSEMBLE_ARRAYS + OPTIONAL_ARRAYS if k in arrays},
                                stats=stats, t1_max=t1, t2_max=t2, wall_time=wall, scheme_choice=choice)
    if not stats:
        try:
            stats = _stats_from_summary(summary, n_steps, dt)
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise ResultsFormatError(f"{spath}: a format-0 summary without the fields its "
                                     f"statistics are rebuilt from ({type(exc).__name__}: "
                                     f"{str(exc)[:60]}); rerun the scenario") from None
    _check_stats(stats, SINGLE_STATS, None, run_dir / "timeseries.npz")
    return "single", dict(config=cfg, topology=topology, n_steps=n_steps, dt=dt,
                          **{k: arrays[k] for k in SINGLE_ARRAYS + OPTIONAL_ARRAYS if k in arrays},
                          stats=stats, t1_max=t1, t2_max=t2, wall_time=wall, scheme_choice=choice)
