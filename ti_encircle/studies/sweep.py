"""``ti-encircle sweep``: parameter studies from an experiment file, resumable and safe.

An experiment file (YAML, every key checked, unknown keys rejected)::

    base:
      config: ../configs/paper.yaml      # relative to the experiment file
      overrides: {integration.scheme: implicit, integration.dt: 1.0e-2}
    axes:                                # cartesian product, first axis outermost ...
      topology.kind: [ring, path]
      followers.count: [4, 8, 16]
    # cases: [{followers.count: 4}, {followers.count: 8, topology.kind: path}]   # ... or a list
    repeat:                              # optional: every case once per seed
      seeds: [0, 1, 2]
      keys: [followers.init.seed]        # the keys that receive the seed
    output: {dir: out/scaling}           # optional (--out wins; default out/sweep/<file stem>)
    keep: timeseries                     # optional: each case's arrays in timeseries/<case_key>.npz

Every case's configuration (the base, its overrides, the case's values, then the seed keys) is
validated before anything runs; all problems are reported at once, each with the case it
concerns. Every run appends one row to ``results.json`` and ``results.csv``: the case index and
``case_key`` (a hash of the resolved configuration, :func:`case_key`), the swept values under their
dotted keys, the seed, every metric of ``summary.json`` flattened to dotted names
(``settling_time.target_observer``, ``final.distance_error_max``, ``lambda_min_H``, ``T1_max``,
``wall_time.run_s``, ...; a metric whose name equals a swept key is stored as ``summary.<name>``),
and ``wall_time.total_s`` (the whole ``simulate`` call).

Resuming and safety: both files are rewritten (temporary file + ``os.replace``) after every case,
so an interrupt loses at most the case in flight. A rerun skips the cases whose ``case_key`` is
already among the finished rows of ``results.json`` (matched by resolved configuration, not by
row number). ``sweep.json`` records the experiment's own key (:func:`experiment_key`, a hash of
its cases' keys): a directory that holds another experiment's results, or files that are not a
sweep's, is refused unless ``--force`` (which removes the previous sweep's own files, and only
those, and starts over). A run that fails (:class:`~ti_encircle.errors.SimulationError`) is recorded
as a row with ``status: failed`` and its message, the sweep goes on, the command exits with 2, and a
rerun tries that case again.

``keep: timeseries`` (off by default) writes each finished case's arrays and backend statistics
to ``timeseries/<case_key>.npz`` (compressed, atomic, before the row that names it in the
``timeseries`` column); a rerun counts a case as finished only when its file is there too, and
``--force`` removes those files with the rest. :func:`ti_encircle.studies.load_results` reads the
rows back as a DataFrame, :func:`ti_encircle.studies.load_case_timeseries` a case's arrays.

Figures (PNG, or ``--format png,pdf,svg``, written when every case has run): with ``followers.count`` among the swept keys,
``sweep_settling.png`` (each observer's settling time against M beside its bound T1max (11) /
T2max (17), log axes), ``sweep_lambda_min.png``, ``sweep_distance_error.png`` and
``sweep_wall_time.png``, one line per combination of the other swept values (e.g. per
``topology.kind``); otherwise one figure, ``sweep_settling.png``, against the first swept key
(drawn by :mod:`ti_encircle.plots.sweep`).

The cases are validated, keyed, run and written by the study core (:mod:`ti_encircle.studies`:
``cases``, ``runner``, ``resume``, ``rows``, ``tabulate``); the command line is
:mod:`ti_encircle.cli.sweep`.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import Field, ValidationError

from ..config import NonNegInt, ScenarioConfig
from ..errors import ConfigError
from ..core.messages import number, one_line
from ..config import StrictModel, read_yaml, translate_errors
from ..results.files import atomic_write_bytes, write_json
from .cases import case_key, duplicate_lines, experiment_key as _keys_hash, problem_lines, validate_cases
from .resume import (MANIFEST, RESULTS_CSV, RESULTS_JSON, RESULTS_MD, TIMESERIES_DIR,  # noqa: F401
                             persist_rows, prepare_folder)
from .rows import flatten_summary
from .sweep_records import case_row, manifest_record, markdown_table, progress_line  # noqa: F401
from .tabulate import show

__all__ = [
    "Experiment",
    "swept_keys",
    "SweepCase",
    "load_experiment",
    "build_cases",
    "case_key",
    "experiment_key",
    "flatten_summary",
    "run_sweep",
    "sweep_figures",
]

#: Most cases of one experiment (axes product times seeds).
MAX_CASES = 100_000
FIGURE_STEMS = ("sweep_settling", "sweep_lambda_min", "sweep_distance_error", "sweep_wall_time")


# ----------------------------------------------------------------------------- the schema
class BaseSpec(StrictModel):
    """``base``: the scenario every case starts from."""

    config: str
    overrides: dict[str, Any] = {}


class RepeatSpec(StrictModel):
    """``repeat``: run every case once per seed, the seed written to each of ``keys``."""

    seeds: list[NonNegInt] = Field(min_length=1)
    keys: list[str] = Field(min_length=1)


class OutputSpec(StrictModel):
    """``output``: where the results go without ``--out``."""

    dir: Optional[str] = None


class Experiment(StrictModel):
    """An experiment file: a base scenario and either ``axes`` or ``cases``."""

    description: Optional[str] = None
    base: BaseSpec
    axes: Optional[dict[str, list[Any]]] = None
    cases: Optional[list[dict[str, Any]]] = None
    repeat: Optional[RepeatSpec] = None
    output: OutputSpec = Field(default_factory=OutputSpec)
    # keep: timeseries -- each case's arrays in timeseries/<case_key>.npz (off by default)
    keep: Optional[Literal["timeseries"] | list[Literal["timeseries"]]] = None

    @property
    def keeps_timeseries(self) -> bool:
        """Whether ``keep`` asks for every case's time series."""
        return self.keep is not None and "timeseries" in ([self.keep] if isinstance(self.keep, str) else self.keep)


@dataclass
class SweepCase:
    """One run of a sweep: its swept values, seed, validated config and ``case_key``."""

    index: int
    values: dict[str, Any]
    seed: Optional[int]
    config: ScenarioConfig
    key: str = ""
    label: str = field(default="")


def _label(n: int, values: Mapping[str, Any], seed) -> str:
    parts = [f"{k}={show(v)}" for k, v in values.items()]
    if seed is not None:
        parts.append(f"seed={seed}")
    return f"case {n}" + (f" ({', '.join(parts)})" if parts else "")


def load_experiment(path: str | os.PathLike | Mapping[str, Any]) -> Experiment:
    """Read and check an experiment file, or its mapping (every problem at once, each with its
    YAML path).

    Raises
    ------
    ConfigError
    """
    if isinstance(path, Mapping):
        src, raw = "<dict>", dict(path)
    else:
        src = os.fspath(path)
        raw = read_yaml(src)
    if not isinstance(raw, dict):
        raise ConfigError([f"<root>: expected a mapping with base and axes or cases, got "
                           f"{type(raw).__name__ if raw is not None else 'an empty file'}"], source=src)
    try:
        exp = Experiment.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(translate_errors(exc, Experiment), source=src) from None
    errs = []
    if (exp.axes is None) == (exp.cases is None):
        errs.append("<root>: give exactly one of axes (a cartesian product) or cases (an explicit "
                    "list)" + (", not both" if exp.axes is not None else ""))
    for key, vals in (exp.axes or {}).items():
        if not vals:
            errs.append(f"axes.{key}: empty list of values")
    if exp.cases is not None and not exp.cases:
        errs.append("cases: empty list; give at least one case")
    n_cases = (math.prod(len(v) for v in exp.axes.values()) if exp.axes else len(exp.cases or []))
    n_cases *= len(exp.repeat.seeds) if exp.repeat is not None else 1
    if n_cases > MAX_CASES:  # each case is validated before the first runs
        errs.append(f"{'axes' if exp.axes else 'cases'}: {f'{n_cases:,}' if n_cases < 10**15 else number(n_cases)} cases (with the seeds); "
                    f"a sweep runs at most {MAX_CASES:,}: split it into several experiments")
    if exp.repeat is not None:
        seeds = exp.repeat.seeds
        if len(set(seeds)) != len(seeds):
            errs.append(f"repeat.seeds: a seed is listed twice ({seeds})")
        swept = set(exp.axes or {}) | {k for c in exp.cases or [] for k in c}
        for i, key in enumerate(exp.repeat.keys):
            if key in swept:
                errs.append(f"repeat.keys[{i}]: {key} is also swept; sweep it or seed it, not both")
    if errs:
        raise ConfigError(errs, source=src)
    return exp


def experiment_key(cases: Sequence[SweepCase]) -> str:
    """Hash of an experiment: SHA-256 of its cases' keys in order (16 hex)."""
    return _keys_hash([c.key for c in cases])


def build_cases(exp: Experiment, exp_path: str | os.PathLike,
                sets: Sequence[str] | Mapping[str, Any] = ()) -> list[SweepCase]:
    """Every case of the experiment, each validated; all problems at once, naming the case.

    Cases are in axis order (the first axis outermost) or list order, seeds innermost.

    Parameters
    ----------
    exp : Experiment
    exp_path : str or os.PathLike
        The experiment file; ``base.config`` is relative to its folder.
    sets : sequence of str or mapping, optional
        ``--set`` overrides (``"key=value"``), applied to every case after ``base.overrides``, the
        case's values and the seeds. A swept or seeded key cannot be set.

    Raises
    ------
    ConfigError
    """
    from ..config import load_config, parse_overrides

    exp_path = Path(exp_path)
    extra = parse_overrides(sets)
    swept = set(exp.axes or {}) | {k for c in exp.cases or [] for k in c} | set(
        exp.repeat.keys if exp.repeat is not None else ())
    clash = [k for k in extra if k in swept]
    if clash:
        raise ConfigError([f"--set {k}: the experiment sweeps or seeds this key; change its axis, "
                           "cases or repeat in the experiment file instead" for k in clash],
                          source=str(exp_path))
    base = Path(exp.base.config)
    if not base.is_absolute():
        base = exp_path.parent / base
    if not base.is_file():
        raise ConfigError([f"base.config: file not found: {base} (paths are relative to the "
                           "experiment file)"], source=str(exp_path))
    if exp.axes is not None:
        keys = list(exp.axes)
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*exp.axes.values())]
    else:
        combos = [dict(c) for c in exp.cases]
    seeds = list(exp.repeat.seeds) if exp.repeat is not None else [None]

    def builders():
        n = 0
        for values in combos:
            for seed in seeds:
                over = {**exp.base.overrides, **values}
                if seed is not None:
                    over.update({k: seed for k in exp.repeat.keys})
                over.update(extra)
                label = _label(n, values, seed)
                yield label, (lambda n=n, values=values, seed=seed, over=over, label=label:
                              _case(n, values, seed, load_config(base, over), label))
                n += 1

    built, problems, n = validate_cases(builders())
    cases = [c for _, c in built]
    lines = problem_lines(problems, n) + duplicate_lines((c.label, c.key) for c in cases)
    if lines:
        raise ConfigError(lines, source=str(exp_path))
    return cases


def _case(n, values, seed, cfg, label) -> SweepCase:
    return SweepCase(n, values, seed, cfg, case_key(cfg), label)


# ----------------------------------------------------------------------------- the directory
#: The files a sweep writes in its folder (``--force`` removes these, and only these).
OWN_FILES = (MANIFEST, RESULTS_JSON, RESULTS_CSV, RESULTS_MD,
             *(f"{s}.{ext}" for s in FIGURE_STEMS for ext in ("png", "pdf", "svg")))


def _persist(out: Path, key: str, rows: list[dict]) -> None:
    persist_rows(out, key, rows, RESULTS_JSON, RESULTS_CSV)


# ----------------------------------------------------------------------------- running
def run_sweep(exp: Experiment, exp_path, cases: Sequence[SweepCase], out_dir: str | os.PathLike,
              force: bool = False, quiet: bool = False, figures: bool = True,
              formats=("png",), dpi: float | None = None, executor=None) -> dict:
    """Run the cases not finished yet in ``out_dir``, persisting after each one.

    ``formats`` and ``dpi``: of the figures (:func:`ti_encircle.plots.run.save_figures`).
    ``executor`` (:mod:`.executors`; default in this process) runs the cases; the rows
    are written here, one per case as each finishes, whatever runs them.

    Returns
    -------
    dict
        ``rows`` (every row, in case order), ``ran`` and ``skipped`` (counts), ``failed`` (labels),
        ``written`` (paths) and ``warnings`` (rows of ``results.json`` not trusted, rerun).

    Raises
    ------
    ConfigError
        ``out_dir`` holds another experiment (and not ``force``).
    FolderBusyError
        Another process writes into ``out_dir`` (:mod:`ti_encircle.results.locks`).
    KeyboardInterrupt
        Passed on after the finished cases are saved.
    """
    from ..results.locks import folder_lock
    from ..results.outpaths import check_output_dir
    from ..plots.style import check_dpi, parse_formats

    formats = parse_formats(formats)  # before anything is read, run or written
    dpi = None if dpi is None else check_dpi(dpi)
    out = check_output_dir(out_dir, "--out")  # a path below a file, no permission, a broken link
    with folder_lock(out, f"sweep {exp_path}"):  # one sweep a folder: taken before it is read
        return _run_locked(exp, exp_path, cases, out, force, quiet, figures, formats, dpi, executor)


def _run_locked(exp, exp_path, cases, out: Path, force, quiet, figures, formats, dpi, executor) -> dict:
    from tqdm import tqdm

    from .runner import case_specs, run_cases

    swept = swept_keys(exp)
    key = experiment_key(cases)
    estimates = estimate_cases(cases, exp_path)  # a case above the time limit: refused here
    found, digests, warns = prepare_folder(out, key, force, MANIFEST, OWN_FILES, RESULTS_JSON,
                                           own_dir=TIMESERIES_DIR)
    known = {c.key: c for c in cases}
    from .trust import trusted_rows

    kept, untrusted = trusted_rows(found, digests, known, swept, out,
                                   TIMESERIES_DIR if exp.keeps_timeseries else None)
    warns = warns + untrusted
    for w in warns:  # said even with --quiet: results are being discarded
        print(f"ti-encircle sweep: warning: {one_line(w)}", file=sys.stderr)
    by_key = {r["case_key"]: r for r in kept}
    # a case is finished when it has an ok row; failed rows are kept until the case reruns
    # (with keep: timeseries, trusted_rows kept an ok row only with its file intact)
    done = {k for k, r in by_key.items() if r.get("status") == "ok"}
    for k, r in by_key.items():
        r["case_index"] = known[k].index  # row order follows the experiment
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / MANIFEST, manifest_record(exp, exp_path, cases, key))
    _persist(out, key, list(by_key.values()))

    todo = [c for c in cases if c.key not in done]
    from ..problem.estimate import format_duration
    from ..problem.time_limit import ANNOUNCE_AFTER_S

    left = sum(estimates[c.index].total for c in todo)
    if not quiet and left > ANNOUNCE_AFTER_S:
        longest = max(todo, key=lambda c: estimates[c.index].total)
        print(f"ti-encircle sweep: {len(todo)} case{'s' if len(todo) != 1 else ''} to run, "
              f"estimated {format_duration(left)} one after another (the longest, "
              f"{longest.label}, {format_duration(estimates[longest.index].total)})",
              file=sys.stderr)
    from .executors import InProcessExecutor

    inner = not quiet and (executor is None or isinstance(executor, InProcessExecutor))
    bar = tqdm(total=len(cases), initial=len(cases) - len(todo), unit="case", disable=quiet,
               file=sys.stderr, dynamic_ncols=True, desc="sweep")

    def record(outcome) -> None:  # one row per case, on disk before the next case is read
        case = known[outcome.key]
        if outcome.ok:
            row = case_row(case, swept, outcome.value["summary"], outcome.value["total_s"])
            if exp.keeps_timeseries:  # written (atomically) before the row that names it
                (out / TIMESERIES_DIR).mkdir(exist_ok=True)
                data = outcome.value["timeseries"]
                atomic_write_bytes(out / TIMESERIES_DIR / f"{case.key}.npz", data)
                row["timeseries"] = f"{TIMESERIES_DIR}/{case.key}.npz"
                row["timeseries_sha256"] = hashlib.sha256(data).hexdigest()  # checked on resume
        else:
            row = case_row(case, swept, None, outcome.elapsed_s, error=outcome.error)
        by_key[case.key] = row
        _persist(out, key, list(by_key.values()))
        bar.update(1)
        if not quiet:
            bar.write(f"[{case.index + 1}/{len(cases)}] {case.label}: " + progress_line(row), file=sys.stderr)

    try:
        failures = run_cases(case_specs(((c.key, c.config) for c in todo), "sweep_case",
                                        args=(exp.keeps_timeseries, inner)), record, executor,
                             on_failure="continue")
    finally:
        bar.close()
    failed = [known[o.key].label for o in failures]
    rows = sorted(by_key.values(), key=lambda r: r["case_index"])
    atomic_write_bytes(out / RESULTS_MD, markdown_table(rows, swept).encode())
    written = [out / MANIFEST, out / RESULTS_JSON, out / RESULTS_CSV, out / RESULTS_MD]
    if figures and any(r["status"] == "ok" for r in rows):
        from ..plots.run import save_figures

        written += save_figures(sweep_figures(rows, swept), out, formats=formats, dpi=dpi)
    return {"rows": rows, "ran": len(todo), "skipped": len(cases) - len(todo), "failed": failed,
            "written": written, "warnings": warns}


def estimate_cases(cases: Sequence[SweepCase], exp_path=None) -> dict:
    """Each case's :class:`~ti_encircle.problem.estimate.TimeEstimate` by case index, run one after
    another in one process (a kernel compiles once); ``integration.scheme: auto`` resolved on the
    case's graph.

    Raises
    ------
    ConfigError
        Naming every case estimated above the time limit (``--max-hours``, ``limits.max_hours``).
    """
    from ..problem.estimate import estimate_sweep
    from ..problem.time_limit import config_hours, time_error
    from ..topology import build_topology

    topos = [build_topology(c.config) if c.config.integration.scheme == "auto" else None
             for c in cases]
    _, ests = estimate_sweep([c.config for c in cases], topos)
    errs = [f"{c.label}: {e}" for c, est in zip(cases, ests)
            if (e := time_error(est, config_hours(c.config), what="this case"))]
    if errs:
        raise ConfigError(errs[:10] + ([f"... and {len(errs) - 10} more cases"] if len(errs) > 10 else []),
                          source=str(exp_path) if exp_path is not None else None)
    return {c.index: est for c, est in zip(cases, ests)}


# ----------------------------------------------------------------------------- figures
def swept_keys(exp: Experiment) -> list[str]:
    if exp.axes is not None:
        return list(exp.axes)
    return list(dict.fromkeys(k for c in exp.cases for k in c))


def sweep_figures(rows: Sequence[Mapping], swept: Sequence[str]) -> dict:
    """The sweep's figures from its finished rows (:func:`ti_encircle.plots.sweep.sweep_figures`)."""
    from ..plots.sweep import sweep_figures as figures
    from .rows import NEVER_METRICS
    from .trust import NUMBER_OR_NULL

    blank = [k for k in NUMBER_OR_NULL if k not in NEVER_METRICS]  # null: not finite, drawn as a gap
    return figures([{k: (math.nan if v is None and k in blank else v) for k, v in r.items()}
                    for r in rows], swept)
