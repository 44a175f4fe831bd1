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
``topology.kind``); otherwise one figure, ``sweep_settling.png``, against the first swept key.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import signal
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import Field, ValidationError

from .config import NonNegInt, ScenarioConfig, StrictModel as _Model, translate_errors as _translate
from .errors import ConfigError, SimulationError
from .messages import number

__all__ = [
    "Experiment",
    "SweepCase",
    "load_experiment",
    "build_cases",
    "case_key",
    "experiment_key",
    "flatten_summary",
    "run_sweep",
    "sweep_figures",
    "add_sweep_arguments",
    "run_sweep_cli",
]

RESULTS_JSON = "results.json"
#: Most cases of one experiment (axes product times seeds).
MAX_CASES = 100_000
RESULTS_CSV = "results.csv"
RESULTS_MD = "results.md"
#: Where ``keep: timeseries`` writes ``<case_key>.npz`` (see :func:`ti_encircle.results_io.write_timeseries`).
TIMESERIES_DIR = "timeseries"
MANIFEST = "sweep.json"
FIGURE_STEMS = ("sweep_settling", "sweep_lambda_min", "sweep_distance_error", "sweep_wall_time")
#: summary.json entries that are not metrics (kept out of the rows).
_NOT_METRICS = ("config", "versions", "bounds_note")
_COUNT_KEY = "followers.count"


# ----------------------------------------------------------------------------- the schema
class BaseSpec(_Model):
    """``base``: the scenario every case starts from."""

    config: str
    overrides: dict[str, Any] = {}


class RepeatSpec(_Model):
    """``repeat``: run every case once per seed, the seed written to each of ``keys``."""

    seeds: list[NonNegInt] = Field(min_length=1)
    keys: list[str] = Field(min_length=1)


class OutputSpec(_Model):
    """``output``: where the results go without ``--out``."""

    dir: Optional[str] = None


class Experiment(_Model):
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


def _show(v) -> str:
    s = json.dumps(v, separators=(",", ":")) if not isinstance(v, str) else v
    return s if len(s) <= 40 else s[:37] + "..."


def _label(n: int, values: Mapping[str, Any], seed) -> str:
    parts = [f"{k}={_show(v)}" for k, v in values.items()]
    if seed is not None:
        parts.append(f"seed={seed}")
    return f"case {n}" + (f" ({', '.join(parts)})" if parts else "")


def load_experiment(path: str | os.PathLike) -> Experiment:
    """Read and check an experiment file (every problem at once, each with its YAML path).

    Raises
    ------
    ConfigError
    """
    from .config import read_yaml as _read_yaml

    src = os.fspath(path)
    raw = _read_yaml(src)
    if not isinstance(raw, dict):
        raise ConfigError([f"<root>: expected a mapping with base and axes or cases, got "
                           f"{type(raw).__name__ if raw is not None else 'an empty file'}"], source=src)
    try:
        exp = Experiment.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(_translate(exc, Experiment), source=src) from None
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


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def case_key(cfg: ScenarioConfig) -> str:
    """Hash of a resolved configuration: SHA-256 of ``to_dict()`` as canonical JSON (16 hex).

    The ``output`` and ``limits`` sections are left out: they say where ``ti-encircle run`` writes
    and how much memory it may plan, not what runs.
    """
    d = cfg.to_dict()
    d.pop("output", None)
    d.pop("limits", None)
    return hashlib.sha256(_canonical(d)).hexdigest()[:16]


def experiment_key(cases: Sequence[SweepCase]) -> str:
    """Hash of an experiment: SHA-256 of its cases' keys in order (16 hex)."""
    return hashlib.sha256(_canonical([c.key for c in cases])).hexdigest()[:16]


def build_cases(exp: Experiment, exp_path: str | os.PathLike) -> list[SweepCase]:
    """Every case of the experiment, each validated; all problems at once, naming the case.

    Cases are in axis order (the first axis outermost) or list order, seeds innermost.

    Raises
    ------
    ConfigError
    """
    from .config import load_config

    exp_path = Path(exp_path)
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
    cases: list[SweepCase] = []
    problems: dict[str, list[str]] = {}
    n = 0
    for values in combos:
        for seed in seeds:
            over = {**exp.base.overrides, **values}
            if seed is not None:
                over.update({k: seed for k in exp.repeat.keys})
            label = _label(n, values, seed)
            try:
                cfg = load_config(base, over)
            except ConfigError as exc:
                for e in exc.errors:
                    problems.setdefault(e, []).append(label)
            else:
                cases.append(SweepCase(n, values, seed, cfg, case_key(cfg), label))
            n += 1
    lines = []
    for e, where in problems.items():
        if len(where) == n and n > 1:
            lines.append(f"every case: {e}")
        else:
            shown = "; ".join(where[:4]) + (f"; ... ({len(where) - 4} more)" if len(where) > 4 else "")
            lines.append(f"{shown}: {e}")
    first: dict[str, str] = {}
    for c in cases:
        if c.key in first:
            lines.append(f"{c.label}: the same resolved configuration as {first[c.key]}")
        first.setdefault(c.key, c.label)
    if lines:
        raise ConfigError(lines, source=str(exp_path))
    return cases


# ----------------------------------------------------------------------------- rows
def _flatten(d: Mapping, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def flatten_summary(summary: Mapping) -> dict[str, Any]:
    """The metrics of ``summary.json`` as dotted names (without the config and versions)."""
    flat = _flatten({k: v for k, v in summary.items() if k not in _NOT_METRICS})
    if "topology.pinned" in flat:
        flat["topology.n_pinned"] = len(flat["topology.pinned"])
    return flat


def _row(case: SweepCase, swept: Sequence[str], summary: Mapping | None, total_s: float,
         error: str | None = None) -> dict:
    row: dict[str, Any] = {"case_index": case.index, "case_key": case.key,
                           "status": "ok" if error is None else "failed"}
    row.update({k: case.values.get(k) for k in swept})  # None: a case of the list leaves it be
    row["seed"] = case.seed
    if summary is not None:
        for k, v in flatten_summary(summary).items():
            row[f"summary.{k}" if k in row else k] = v
    row["wall_time.total_s"] = total_s
    row["error"] = error
    return row


def _columns(rows: Sequence[Mapping]) -> list[str]:
    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    return list(cols)


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(",", ":"))
    return str(v)


def csv_text(rows: Sequence[Mapping]) -> str:
    """``results.csv``: one row per finished run; None (e.g. never settled) is an empty cell."""
    cols = _columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


# ----------------------------------------------------------------------------- the directory
def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _prepare_dir(out: Path, key: str, force: bool) -> tuple[list, dict | None, list[str]]:
    """Check ``out`` for the experiment ``key``; return the rows found, their digests and warnings
    (see :mod:`ti_encircle.sweep_trust`; the rows are checked by the caller).

    Raises ConfigError where ``out`` holds another experiment or other files and not ``force``.
    """
    if not out.exists():
        return [], None, []
    if not out.is_dir():
        raise ConfigError([f"--out: {out} exists and is not a directory"])
    entries = [p for p in out.iterdir() if not p.name.startswith(".")]
    manifest = _read_json(out / MANIFEST) if (out / MANIFEST).exists() else None
    ours = {MANIFEST, RESULTS_JSON, RESULTS_CSV, RESULTS_MD,
            *(f"{s}.{ext}" for s in FIGURE_STEMS for ext in ("png", "pdf", "svg"))}
    if force:
        for p in entries:
            if p.name in ours and p.is_file():
                p.unlink()
        if (out / TIMESERIES_DIR).is_dir():  # the kept time series (keep: timeseries), ours alone
            for p in (out / TIMESERIES_DIR).iterdir():
                if p.is_file() and p.suffix in (".npz", ".tmp"):
                    p.unlink()
        for p in out.iterdir():  # temporary files an interrupted write left behind
            if p.name.startswith(".") and p.name.endswith(".tmp") and p.is_file():
                p.unlink()
        return [], None, []
    if not entries:
        return [], None, []
    if not isinstance(manifest, dict) or "experiment_key" not in manifest:
        raise ConfigError([f"--out: {out} is not empty and holds no sweep manifest ({MANIFEST}); "
                           "choose another directory, or add --force to write there (only the "
                           "sweep's own files are replaced)"])
    if manifest["experiment_key"] != key:
        raise ConfigError([f"--out: {out} holds the results of a different experiment "
                           f"({manifest.get('experiment_file', '?')}, key "
                           f"{manifest['experiment_key']}; this one is {key}); choose another "
                           "directory, or add --force to discard those results and start over"])
    from .sweep_trust import read_results

    return read_results(out / RESULTS_JSON, manifest_found=True)


def _persist(out: Path, key: str, rows: list[dict]) -> None:
    from .io import atomic_write_bytes as _atomic_write_bytes, write_json

    rows = sorted(rows, key=lambda r: r["case_index"])
    from .sweep_trust import row_digests

    write_json(out / RESULTS_JSON, {"experiment_key": key, "n_rows": len(rows),
                                    "columns": _columns(rows), "rows": rows,
                                    "row_digests": row_digests(rows)})
    _atomic_write_bytes(out / RESULTS_CSV, csv_text(rows).encode())


def _manifest(exp: Experiment, exp_path, cases: Sequence[SweepCase], key: str) -> dict:
    from .results import package_versions

    return {
        "experiment_key": key,
        "experiment_file": str(exp_path),
        "experiment": exp.model_dump(mode="json", exclude_none=True),
        "n_cases": len(cases),
        "cases": [{"case_index": c.index, "case_key": c.key, "values": c.values, "seed": c.seed}
                  for c in cases],
        "versions": package_versions(),
    }


# ----------------------------------------------------------------------------- running
def _fmt(v, unit=" s") -> str:
    return "never" if v is None else f"{v:.4g}{unit}"


def run_sweep(exp: Experiment, exp_path, cases: Sequence[SweepCase], out_dir: str | os.PathLike,
              force: bool = False, quiet: bool = False, figures: bool = True,
              formats=("png",), dpi: float | None = None, executor=None) -> dict:
    """Run the cases not finished yet in ``out_dir``, persisting after each one.

    ``formats`` and ``dpi``: of the figures (:func:`ti_encircle.plotting.save_figures`).
    ``executor`` (:mod:`ti_encircle.executors`; default in this process) runs the cases; the rows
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
    KeyboardInterrupt
        Passed on after the finished cases are saved.
    """
    from tqdm import tqdm

    from .executors import CaseSpec, InProcessExecutor, estimate_cost
    from .io import write_json

    out = Path(out_dir)
    swept = _swept_keys(exp)
    key = experiment_key(cases)
    found, digests, warns = _prepare_dir(out, key, force)
    from .outpaths import check_output_dir

    check_output_dir(out, "--out")  # a path below a file, no permission: before any run
    known = {c.key: c for c in cases}
    from .sweep_trust import trusted_rows

    kept, untrusted = trusted_rows(found, digests, known, swept)
    warns = warns + untrusted
    for w in warns:  # said even with --quiet: results are being discarded
        print(f"ti-encircle sweep: warning: {w}", file=sys.stderr)
    by_key = {r["case_key"]: r for r in kept}
    # a case is finished when it has an ok row; failed rows are kept until the case reruns
    done = {k for k, r in by_key.items() if r.get("status") == "ok"}
    if exp.keeps_timeseries:  # ... and, with keep: timeseries, its file
        done = {k for k in done if (out / TIMESERIES_DIR / f"{k}.npz").is_file()}
    for k, r in by_key.items():
        r["case_index"] = known[k].index  # row order follows the experiment
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / MANIFEST, _manifest(exp, exp_path, cases, key))
    _persist(out, key, list(by_key.values()))

    todo = [c for c in cases if c.key not in done]
    failed: list[str] = []
    bar = tqdm(total=len(cases), initial=len(cases) - len(todo), unit="case", disable=quiet,
               file=sys.stderr, dynamic_ncols=True, desc="sweep")
    executor = executor if executor is not None else InProcessExecutor()
    specs = [CaseSpec(c.key, "sweep_case", c.config.to_dict(), args=(exp.keeps_timeseries,),
                      cost=estimate_cost(c.config)) for c in todo]
    outcomes = executor.run(specs)
    try:
        for outcome in outcomes:
            case = known[outcome.key]
            if outcome.ok:
                row = _row(case, swept, outcome.value["summary"], outcome.value["total_s"])
                if exp.keeps_timeseries:  # written (atomically) before the row that names it
                    from .io import atomic_write_bytes as _atomic_write_bytes

                    (out / TIMESERIES_DIR).mkdir(exist_ok=True)
                    _atomic_write_bytes(out / TIMESERIES_DIR / f"{case.key}.npz",
                                        outcome.value["timeseries"])
                    row["timeseries"] = f"{TIMESERIES_DIR}/{case.key}.npz"
            else:
                row = _row(case, swept, None, outcome.elapsed_s, error=outcome.error)
                failed.append(case.label)
            by_key[case.key] = row
            _persist(out, key, list(by_key.values()))
            bar.update(1)
            if not quiet:
                if row["status"] == "ok":
                    bar.write(f"[{case.index + 1}/{len(cases)}] {case.label}: lambda_min(H) = "
                              f"{row['lambda_min_H']:.4g}, settled (9) "
                              f"{_fmt(row['settling_time.target_observer'])}, (16) "
                              f"{_fmt(row['settling_time.leader_observer'])}, final distance error "
                              f"{row['final.distance_error_max']:.3g} m, run "
                              f"{row['wall_time.total_s']:.2f} s", file=sys.stderr)
                else:
                    bar.write(f"[{case.index + 1}/{len(cases)}] {case.label}: FAILED: {row['error']}",
                              file=sys.stderr)
    finally:
        outcomes.close()  # cancels what is still running
        bar.close()
    rows = sorted(by_key.values(), key=lambda r: r["case_index"])
    from .io import atomic_write_bytes as _atomic_write_bytes

    _atomic_write_bytes(out / RESULTS_MD, markdown_table(rows, swept).encode())
    written = [out / MANIFEST, out / RESULTS_JSON, out / RESULTS_CSV, out / RESULTS_MD]
    if figures and any(r["status"] == "ok" for r in rows):
        from .plotting import save_figures

        written += save_figures(sweep_figures(rows, swept), out, formats=formats, dpi=dpi)
    return {"rows": rows, "ran": len(todo), "skipped": len(cases) - len(todo), "failed": failed,
            "written": written, "warnings": warns}


def markdown_table(rows: Sequence[Mapping], swept: Sequence[str]) -> str:
    """``results.md``: one line per run, the swept values and the headline metrics.

    Columns: the swept keys, the seed (if any), lambda_min(H), T1max (11) and the target
    observer's settling time (9), T2max (17) and the leader observer's (16), the formation's
    (s; ``never``: not settled for ``metrics.min_dwell`` before t_final), the final distance error (m), the implicit solve's unconverged steps
    and the wall time (s).
    """
    seeded = any(r.get("seed") is not None for r in rows)
    head = [*swept, *(["seed"] if seeded else []), "λmin(H)", "T1max (11)", "settled (9)",
            "T2max (17)", "settled (16)", "formation settled", "final distance error",
            "unconverged steps", "wall s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [_compact(r.get(k)) for k in swept] + ([str(r.get("seed"))] if seeded else [])
        if r.get("status") != "ok":
            cells += ["failed: " + str(r.get("error", "")).replace("|", "/").splitlines()[0]]
            cells += [""] * (len(head) - len(cells))
        else:
            unconv = r.get("implicit.unconverged_steps")
            cells += [f"{r['lambda_min_H']:.3g}", f"{r['T1_max']:.3g}",
                      _fmt(r["settling_time.target_observer"], ""), f"{r['T2_max']:.3g}",
                      _fmt(r["settling_time.leader_observer"], ""),
                      # rows recorded before settling_time.formation existed leave it blank
                      _fmt(r["settling_time.formation"], "") if "settling_time.formation" in r else "",
                      f"{r['final.distance_error_max']:.3g}",
                      "" if unconv is None else str(unconv), f"{r['wall_time.total_s']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- figures
def _swept_keys(exp: Experiment) -> list[str]:
    if exp.axes is not None:
        return list(exp.axes)
    return list(dict.fromkeys(k for c in exp.cases for k in c))


def _compact(v) -> str:
    """A swept value for a legend: mappings as their leaves (``kind`` bare), e.g.
    ``{kind: random_geometric, params: {seed: 1}}`` -> ``random_geometric seed=1``."""
    if isinstance(v, Mapping):
        parts = []
        for k, x in v.items():
            if isinstance(x, Mapping):
                parts.append(_compact(x))
            else:
                parts.append(str(x) if k == "kind" else f"{k}={_show(x)}")
        return " ".join(p for p in parts if p)
    return _show(v)


def _group_label(row: Mapping, keys: Sequence[str]) -> str:
    if not keys:
        return str(row.get("topology.kind", row.get("summary.topology.kind", "all")))
    parts = []
    for k in keys:
        v = row.get(k)
        if isinstance(v, Mapping) and (k == "topology" or "kind" in v):
            parts.append(_compact(v))  # a whole section: its leaves say what it is
        else:
            parts.append(f"{k.split('.')[-1] if k != 'topology.kind' else 'kind'}={_compact(v)}")
    return ", ".join(parts)


def _groups(rows, keys):
    out: dict[str, list] = {}
    for r in rows:
        out.setdefault(_group_label(r, keys), []).append(r)
    return out


def _dt(row) -> float:
    return row["final_time"] / max(1, row["n_steps"])


def _settle_shown(row, name):
    v = row[f"settling_time.{name}"]
    return (row["final_time"], True) if v is None else (max(v, _dt(row)), False)


def _median_line(ax, xs, ys, colour, label, marker="o", ls="-", alpha=1.0):
    """The median over repeats at each x, and (with several seeds) every run as a faint dot."""
    import statistics

    by_x: dict = {}
    for x, y in zip(xs, ys):
        by_x.setdefault(x, []).append(y)
    ux = sorted(by_x)
    ax.plot(ux, [statistics.median(by_x[x]) for x in ux], marker=marker, color=colour, lw=1.3,
            ms=4, label=label, ls=ls, alpha=alpha)
    if any(len(set(v)) > 1 for v in by_x.values()):  # runs that differ: each as a faint dot
        ax.plot(xs, ys, ls="none", marker=".", color=colour, alpha=0.35)


def _colours(n):
    from .style import line_colours

    return line_colours(n)


def _settling_figure(rows, x_key, groups, categorical=False):
    from matplotlib.figure import Figure

    ncol = 2 if len(groups) > 4 else max(1, len(groups))
    legend_rows = -(-len(groups) // ncol)
    fig = Figure(figsize=(11.0, 4.8 + 0.22 * legend_rows))
    axes = fig.subplots(1, 2, sharey=True)
    xs_all = sorted({_show(r.get(x_key)) for r in rows}) if categorical else None

    def xv(r):
        return xs_all.index(_show(r.get(x_key))) if categorical else r[x_key]

    for ax, name, bound, title in ((axes[0], "target_observer", "T1_max", "Target observer (9)"),
                                   (axes[1], "leader_observer", "T2_max", "Leader observer (16)")):
        for colour, (label, grp) in zip(_colours(len(groups)), groups.items()):
            grp = sorted(grp, key=xv)
            shown = [_settle_shown(r, name) for r in grp]
            _median_line(ax, [xv(r) for r in grp], [s for s, _ in shown], colour, label)
            never = [(xv(r), s) for r, (s, nv) in zip(grp, shown) if nv]
            if never:
                ax.plot(*zip(*never), ls="none", marker="x", ms=8, color=colour)
            _median_line(ax, [xv(r) for r in grp], [r[bound] for r in grp], colour, "_nolegend_",
                         marker="s", ls="--", alpha=0.6)
        ax.set_yscale("log")
        if categorical:
            ax.set_xticks(range(len(xs_all)), xs_all, rotation=30, fontsize="small")
        else:
            ax.set_xscale("log" if all(r[x_key] > 0 for r in rows) else "linear")
        ax.set_xlabel("followers M" if x_key == _COUNT_KEY else x_key)
        ax.set_title(f"{title}: settling time (solid), {bound.replace('_', '')} "
                     f"({'11' if bound == 'T1_max' else '17'}) (dashed)", fontsize="medium")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("time (s); x: not settled by t_final (drawn there)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize="small", frameon=False)
    fig.suptitle(f"Settling time (< {rows[0]['settle_tol']:g}) against "
                 f"{'M' if x_key == _COUNT_KEY else x_key}", fontsize="medium")
    fig.tight_layout(rect=(0, 0.06 * legend_rows / (1 + 0.05 * legend_rows), 1, 1))
    return fig


def _metric_figure(rows, groups, key, ylabel, title, logy=True):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.8))
    ax = fig.add_subplot()
    floor = 1e-16
    for colour, (label, grp) in zip(_colours(len(groups)), groups.items()):
        grp = sorted(grp, key=lambda r: r[_COUNT_KEY])
        _median_line(ax, [r[_COUNT_KEY] for r in grp],
                     [max(r[key], floor) if logy else r[key] for r in grp], colour, label)
    ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("followers M")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig


def sweep_figures(rows: Sequence[Mapping], swept: Sequence[str]) -> dict:
    """See :func:`_sweep_figures`; built in the house style (:mod:`ti_encircle.style`)."""
    import numpy as np
    from matplotlib.ticker import FixedFormatter

    from .style import context, plain_ticks

    with context():
        figs = _sweep_figures(rows, swept)
    for fig in figs.values():  # tick labels as plain numbers (2, 50, 0.1), not 2x10^0
        for ax in fig.axes:
            plain_ticks(ax.yaxis)
            if not isinstance(ax.xaxis.get_major_formatter(), FixedFormatter):  # not categories
                xs = set()
                for ln in ax.lines:
                    try:
                        xs |= {float(x) for x in np.asarray(ln.get_xdata(), dtype=float) if np.isfinite(x)}
                    except (TypeError, ValueError):  # non-numeric x: leave the axis be
                        xs = set(range(99))
                plain_ticks(ax.xaxis, sorted(xs) if 0 < len(xs) <= 12 else None)
    return figs


def _sweep_figures(rows: Sequence[Mapping], swept: Sequence[str]) -> dict:
    """The sweep's figures (matplotlib ``Figure`` objects) from its finished rows.

    With ``followers.count`` swept: settling times against M with the bounds, λmin(H), the final
    distance error and the wall time against M, one line per combination of the other swept keys
    (the median over seeds; every run a dot). Otherwise the settling times against the first swept
    key.
    """
    rows = [r for r in rows if r.get("status") == "ok"]
    if not rows or not swept:
        return {}
    if _COUNT_KEY in swept:
        others = [k for k in swept if k != _COUNT_KEY]
        groups = _groups(rows, others)
        return {
            "sweep_settling": _settling_figure(rows, _COUNT_KEY, groups),
            "sweep_lambda_min": _metric_figure(rows, groups, "lambda_min_H", "lambda_min(H)",
                                               "Smallest eigenvalue of H against M"),
            "sweep_distance_error": _metric_figure(
                rows, groups, "final.distance_error_max", "max_i | |p_i - p_T| - l | (m)",
                "Final distance error against M"),
            "sweep_wall_time": _metric_figure(rows, groups, "wall_time.total_s", "wall time (s)",
                                              "Wall time of a run (simulate, compile included) against M"),
        }
    x_key = swept[0]
    numeric = all(isinstance(r.get(x_key), (int, float)) and not isinstance(r.get(x_key), bool)
                  for r in rows)
    groups = _groups(rows, swept[1:])
    return {"sweep_settling": _settling_figure(rows, x_key, groups, categorical=not numeric)}


# ----------------------------------------------------------------------------- command line
def add_sweep_arguments(p) -> None:
    """Add the arguments of ``ti-encircle sweep`` to an argparse parser."""
    p.description = ("Run a parameter study from an experiment file (a base scenario and axes or "
                     "cases, optionally repeated over seeds); one row per run in results.csv and "
                     "results.json, figures at the end. Resumable: a rerun skips finished cases.")
    p.add_argument("experiment", help="experiment YAML file")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default: the experiment's output.dir, else "
                        "out/sweep/<file stem>)")
    p.add_argument("--force", action="store_true",
                   help="write into a directory that holds another experiment's results (or "
                        "other files), discarding the previous sweep files and starting over")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no per-case lines")
    from .style import add_figure_arguments

    add_figure_arguments(p)
    from .executors import add_executor_arguments

    add_executor_arguments(p, "cases")


def _sigterm_as_interrupt(signum, frame):  # pragma: no cover - exercised by a real kill
    raise KeyboardInterrupt


def run_sweep_cli(args) -> int:
    """``ti-encircle sweep``: validate every case, run the unfinished ones, write the files."""
    from .style import figure_options

    fig_opts = figure_options(args)
    exp = load_experiment(args.experiment)
    cases = build_cases(exp, args.experiment)
    stem = Path(args.experiment).stem
    out = Path(args.out or exp.output.dir or Path("out/sweep") / stem)
    from .executors import InProcessExecutor, executor_from_args

    executor = executor_from_args(args)
    if not args.quiet and not isinstance(executor, InProcessExecutor):
        print(f"ti-encircle sweep: running the cases on a {executor.description}", file=sys.stderr)
    old = None
    try:  # kill (SIGTERM) ends like Ctrl-C: the finished cases are on disk, temp files removed
        old = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    except ValueError:  # not the main thread
        pass
    try:
        with executor:
            result = run_sweep(exp, args.experiment, cases, out, force=args.force,
                               quiet=args.quiet, figures=not args.no_figures, **fig_opts,
                               executor=executor)
    except KeyboardInterrupt:
        done = _read_json(out / RESULTS_JSON)
        done = done if isinstance(done, dict) else {}
        print(f"ti-encircle sweep: interrupted; {done.get('n_rows', 0)} of {len(cases)} cases are "
              f"saved in {out}/; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    print(f"{len(cases)} cases: ran {result['ran']}, skipped {result['skipped']} (finished before)"
          + (f", {len(result['failed'])} failed" if result["failed"] else ""))
    print(f"wrote {out}/: " + ", ".join(sorted(p.name for p in result["written"])))
    if result["failed"]:
        print("ti-encircle sweep: error: failed runs (recorded with status 'failed'; a rerun tries "
              "them again):\n" + "\n".join(f"  - {f}" for f in result["failed"]), file=sys.stderr)
        return 2
    return 0
