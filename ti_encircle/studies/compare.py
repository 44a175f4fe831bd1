"""``ti-encircle compare``: communication topologies side by side on one scenario.

Every topology (and seed) runs the same scenario -- the base configuration with
``followers.count = M``, ``topology.kind`` and ``topology.params`` replaced, and the pinning rule
of ``--pinned`` -- through :func:`ti_encircle.simulate`. The rows hold the graph (edges, largest
degree, diameter, λmin(H), λmax(H)), the printed bounds T1max (11) and T2max (17), the measured
settling times of the target observer (9) and the leader observer (16), the final distance and
slot errors, the closest approach of two agents, the peak |u|, the input's ``control`` metrics
(issue 30: total variation, time saturated, success) and the wall time.

The table is sorted by the settling time of the leader observer (the slowest stage; "never" last),
then by the target observer's, then by λmin(H), largest first. With ``--seeds K`` every topology
runs K times, with the random graph (``topology.params.seed``) and the random initial states
(``followers.init.seed`` and, where the observers start with a random error,
``observers.init.seed``) drawn from seeds ``s0, s0 + 1, ..., s0 + K - 1`` (``s0`` the seed of the base
with ``--set`` applied, 0 by default); each cell is then the median with the spread (min-max) over the seeds.

Nothing is written until every run has succeeded: then ``compare.csv`` (one row per run),
``compare.json`` (the setup, the sorted table with median/min/max and every run) and two figures
(``compare_observer_errors.png``, ``compare_settling.png``), each written atomically. The metrics carry the names of a sweep's rows (:mod:`ti_encircle.studies.rows`:
``settling_time.leader_observer``, ``final.distance_error_max``, ``topology.n_edges``,
``wall_time.run_s``, ...) in the CSV, the JSON and the table. The runs are validated and run by the
study core (:mod:`ti_encircle.studies`; ``on_failure="abort"``); the options are parsed in
:mod:`ti_encircle.cli.compare`, the per-topology table is :mod:`.compare_table`, the
figures :mod:`ti_encircle.plots.compare`, the default base :func:`ti_encircle.config.scenarios.compare_base`.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..config.scenarios import COMPARE_CHANGES, compare_base
from .cases import case_key, problem_lines, validate_cases
from .compare_table import METRICS, aggregate, format_table  # noqa: F401
from ..features.proximity.report import COLLISION_METRICS
from ..results.control_metrics import CONTROL_METRICS
from .rows import metric_row
from .tabulate import csv_text as _csv, fmt_time
from ..cli.compare import (DEFAULT_TOPOLOGIES, VALID_KINDS, TopologySpec, add_compare_arguments,
                           parse_pinned, parse_topologies)
from ..topology import RANDOM_KINDS

__all__ = [
    "VALID_KINDS",
    "DEFAULT_TOPOLOGIES",
    "TopologySpec",
    "parse_topologies",
    "parse_pinned",
    "paper_base",
    "CompareRun",
    "CompareResult",
    "build_runs",
    "run_compare",
    "format_table",
    "csv_text",
    "json_report",
    "write_outputs",
    "add_compare_arguments",
    "run_compare_cli",
]

#: What the default base changes in the paper scenario (:data:`ti_encircle.config.scenarios.COMPARE_CHANGES`).
BASE_CHANGES = COMPARE_CHANGES

# keys compare sets itself; --set on them would defeat the comparison
_OWN_KEYS = {
    "followers.count": "use --followers M",
    "topology.kind": "use --topologies",
    "topology.params": "give generator parameters in --topologies, e.g. watts_strogatz:k=6,p=0.2",
    "topology.edges": "compare builds the graphs from --topologies",
}


def paper_base() -> dict[str, Any]:
    """The default base scenario (a fresh dict, :func:`ti_encircle.config.scenarios.compare_base`): the
    paper scenario with :data:`BASE_CHANGES`."""
    return compare_base()


# ----------------------------------------------------------------------------- the runs
@dataclass
class CompareRun:
    """One simulation of the comparison: a topology, a seed index and its validated config."""

    spec: TopologySpec
    seed_index: int
    config: Any
    row: dict = field(default_factory=dict)
    t: np.ndarray | None = None
    target_error_max: np.ndarray | None = None  # (R,) max over followers of target_obs_error
    leader_error_max: np.ndarray | None = None  # (R,) max over followers of leader_obs_error


@dataclass
class CompareResult:
    """All runs, the sorted per-topology table and the setup they were run with."""

    runs: list[CompareRun]
    table: list[dict]
    setup: dict

    @property
    def order(self) -> list[str]:
        """Topology labels in table order (fastest leader observer first)."""
        return [r["topology"] for r in self.table]

    @property
    def table_text(self) -> str:
        """The per-topology table as ``ti-encircle compare`` prints it."""
        return format_table(self)

    def to_dataframe(self, per_run: bool = False):
        """The per-topology table (or, with ``per_run``, one row per run) as a
        ``pandas.DataFrame`` (needs the ``tables`` extra)."""
        from ..results.tables import need_extra

        pd = need_extra("pandas")
        return pd.DataFrame.from_records([dict(r.row) for r in self.runs] if per_run else
                                         [dict(r) for r in self.table])

    def plot(self) -> dict:
        """The figures ``ti-encircle compare`` writes, ``{name: matplotlib.figure.Figure}``."""
        from ..plots.compare import plot_observer_errors, plot_settling

        return {"compare_observer_errors": plot_observer_errors(self),
                "compare_settling": plot_settling(self)}

    def __repr__(self) -> str:
        return f"<CompareResult {len(self.runs)} runs on {', '.join(self.order)}>"


def _dig(d: Mapping, dotted: str):
    for k in dotted.split("."):
        if not isinstance(d, Mapping) or k not in d:
            return None
        d = d[k]
    return d


def _check_sets(sets: Sequence[str]) -> list[str]:
    errs = []
    for text in sets:
        key = str(text).partition("=")[0].strip()
        for own, hint in _OWN_KEYS.items():
            if key == own or key.startswith(own + ".") or key.startswith(own + "["):
                errs.append(f"--set {key}: compare sets this itself; {hint}")
    return errs


def _run_raw(base: Mapping, spec: TopologySpec, n_followers: int, pinned, seed_index: int) -> dict:
    """The raw config dict of one run before ``--set``; only the graph's seed is offset here."""
    raw = copy.deepcopy(dict(base))
    fol = raw.setdefault("followers", {})
    fol["count"] = n_followers
    if fol.get("p0") is not None and len(fol["p0"]) != n_followers:
        del fol["p0"]
    if fol.get("p0") is None and fol.get("init") is None:
        fol["init"] = {"distribution": "uniform_box", "seed": 0}
    params = spec.param_dict
    if spec.kind in RANDOM_KINDS:
        s0 = params.get("seed", 0)
        params["seed"] = s0 + seed_index if isinstance(s0, int) and not isinstance(s0, bool) else s0
    top = raw.get("topology") if isinstance(raw.get("topology"), Mapping) else {}
    raw["topology"] = {"kind": spec.kind, "params": params,
                       "pinned": pinned if pinned is not None else top.get("pinned", [1])}
    return raw


def _initial_state_seeds(cfg) -> dict[str, int]:
    """``followers.init.seed`` and ``observers.init.seed`` of a config, where they exist."""
    out = {}
    if cfg.followers.init is not None:
        out["followers.init.seed"] = int(cfg.followers.init.seed)
    if not isinstance(cfg.observers.init, str):
        out["observers.init.seed"] = int(cfg.observers.init.seed)
    return out


def build_runs(base: Mapping | str | None, specs: Sequence[TopologySpec], n_followers: int | None = None,
               pinned=None, n_seeds: int = 1, sets: Sequence[str] = ()) -> list[CompareRun]:
    """Validate the configuration of every topology and seed before anything runs.

    Parameters
    ----------
    base : mapping, path or None
        The base scenario (a dict in the YAML's form or a YAML file); None: :func:`paper_base`.
        Its ``topology.kind``, ``params`` and ``edges`` are replaced per topology; its pinning is
        kept unless ``pinned`` is given. Explicit ``followers.p0`` of another length than M is
        replaced by a seeded uniform layout in [-5, 5]^2.
    specs : sequence of TopologySpec
    n_followers : int, optional
        M; default the base's ``followers.count``.
    pinned : list of int or mapping, optional
        ``topology.pinned`` of every run (see :func:`parse_pinned`).
    n_seeds : int
        K >= 1.
    sets : sequence of str
        ``key=value`` overrides applied last to every run.

    Returns
    -------
    list of CompareRun
        In topology order, seeds inner.

    Raises
    ------
    ConfigError
        Every problem of every run at once, each said once, with the topology (and seed) it
        concerns unless it concerns all of them.
    """
    from ..config import load_config

    if base is None:
        raw_base, source = paper_base(), "default base: configs/paper.yaml, followers in a seeded box"
    else:  # the base must be a valid scenario itself; every run edits its raw form
        source = "<dict>" if isinstance(base, Mapping) else str(base)
        load_config(base)  # its own errors, with its own paths
        if isinstance(base, Mapping):
            raw_base = copy.deepcopy(dict(base))
        else:  # valid, so readable YAML without duplicate keys
            from ..config import read_yaml as read_yaml_file

            raw_base = read_yaml_file(source)
    errs: list[str] = []
    if n_seeds < 1 or n_seeds > 10_000:
        errs.append(f"--seeds: must be >= 1 and at most 10,000, got {n_seeds}")
    m = n_followers if n_followers is not None else _dig(raw_base, "followers.count")
    if not isinstance(m, int) or isinstance(m, bool) or m < 2:
        errs.append(f"--followers: need a whole number of followers >= 2, got {m!r}")
    errs += _check_sets(sets)
    if errs:
        raise ConfigError(errs)

    first_seeds: dict[str, int] | None = None  # the initial-state seeds after --set (seed 0)

    def build(spec, s):
        nonlocal first_seeds
        # the initial-state seeds are offset after --set, so --set can move the first seed
        # (even by setting a whole section) but not stop the redraw
        redraw = [f"{k}={v + s}" for k, v in (first_seeds or {}).items()] if s else []
        cfg = load_config(_run_raw(raw_base, spec, m, pinned, s), [*sets, *redraw])
        if first_seeds is None:
            first_seeds = _initial_state_seeds(cfg)
            if s:  # seed 0 of this topology failed: redo this one with the offsets
                cfg = load_config(_run_raw(raw_base, spec, m, pinned, s), [
                    *sets, *(f"{k}={v + s}" for k, v in first_seeds.items())])
        return CompareRun(spec, s, cfg)

    built, problems, n_all = validate_cases(
        (spec.label if n_seeds == 1 else f"{spec.label} seed {s}", lambda spec=spec, s=s: build(spec, s))
        for spec in specs for s in range(n_seeds))
    if problems:
        raise ConfigError(problem_lines(problems, n_all, every="", sep=", ", shown=6), source=source)
    return [run for _, run in built]


#: The metrics of a run's row, named as in every study (:mod:`ti_encircle.studies.rows`); the
#: graph's diameter (``topology.diameter``) comes from the run's topology.
ROW_METRICS = ("n_followers", "topology.n_edges", "topology.max_degree", "topology.diameter",
               "topology.n_pinned", "topology.pinned", "lambda_min_H", "lambda_max_H", "T1_max",
               "T2_max", "settling_time.target_observer", "settling_time.leader_observer",
               "settling_time.formation", "scheme", "unsettled", "final.distance_error_max",
               "final.slot_angle_error_max_deg", "min_inter_agent_distance", "peak_abs_u",
               "wall_time.compile_s", "wall_time.run_s",
               "communication.delivered_fraction",  # issue 13 (empty without the section)
               "communication.assumption_2_1_held", "exchange.messages_per_agent_per_second",
               "bounds.T1_max.applies", "bounds.T2_max.applies",  # issue 28: hypotheses checked
               "bounds.T1_max.reason", "bounds.T2_max.reason") + COLLISION_METRICS + CONTROL_METRICS
_ROW_DEFAULTS = {"wall_time.compile_s": 0.0, "wall_time.run_s": 0.0}


def _row(run: CompareRun, res) -> dict:
    cfg = res.config
    summary = {**res.summary, "topology": {**res.summary["topology"], "diameter": res.topology.diameter}}
    return {
        "topology": run.spec.label,
        "kind": run.spec.kind,
        "seed": run.seed_index,
        "params": {k: v for k, v in res.topology.params.items()},
        "follower_init_seed": cfg.followers.init.seed if cfg.followers.init is not None else None,
        **metric_row(summary, ROW_METRICS, _ROW_DEFAULTS),
    }


def run_compare(runs: list[CompareRun], log=None, executor=None) -> CompareResult:
    """Simulate every validated run and build the sorted table.

    Parameters
    ----------
    runs : list of CompareRun
        From :func:`build_runs`.
    log : callable, optional
        Called with one progress line per run.
    executor : Executor, optional
        Runs the simulations (:mod:`.executors`; default: in this process, one after
        another). The table is the same whatever runs them.

    Returns
    -------
    CompareResult

    Raises
    ------
    SimulationError, ConfigError
        The first run that fails, its message prefixed with the topology and seed.
    """
    from ..errors import SimulationError
    from .runner import case_specs, run_cases
    from .tasks import CompareRan

    n_seeds = max(r.seed_index for r in runs) + 1
    by_key = {}
    for run in runs:
        by_key.setdefault(case_key(run.config), []).append(run)  # equal configs run once

    def where(run) -> str:
        return run.spec.label if n_seeds == 1 else f"{run.spec.label} seed {run.seed_index}"

    def abort(out):  # the first failure stops the comparison, naming its topology and seed
        first = by_key[out.key][0]
        if out.error_type == "ConfigError":
            return ConfigError([f"{where(first)}: {e}" for e in out.error_lines], source=None)
        return SimulationError(f"{where(first)}: {out.error}")

    finished = []

    def record(out) -> None:
        for run in by_key[out.key]:
            res = CompareRan(out.value, run.config)
            run.row = _row(run, res)
            run.t = res.t
            run.target_error_max = res.target_error_max
            run.leader_error_max = res.leader_error_max
            finished.append(run)
            if log is not None:
                st = run.row
                log(f"[{len(finished)}/{len(runs)}] {where(run)}: lambda_min(H) = "
                    f"{st['lambda_min_H']:.4g}, settled "
                    f"(9) {fmt_time(st['settling_time.target_observer'])}, "
                    f"(16) {fmt_time(st['settling_time.leader_observer'])}, run {st['wall_time.run_s']:.2f} s")

    run_cases(case_specs(((k, rs[0].config) for k, rs in by_key.items()), "compare_case"), record,
              executor, on_failure="abort", abort=abort)
    cfg = runs[0].config
    integ = cfg.integration
    setup = {
        "n_followers": cfg.followers.count,
        "n_seeds": n_seeds,
        "topologies": [r.spec.label for r in runs if r.seed_index == 0],
        "pinned": cfg.to_dict()["topology"]["pinned"],
        # the scheme the runs used (integration.scheme: auto resolves per graph)
        "scheme": "/".join(sorted({r.row["scheme"] for r in runs})),
        "backend": integ.backend,
        "dt": integ.dt,
        "t_final": integ.t_final,
        "settle_tol": cfg.metrics.settle_tol,
        "config": cfg.to_dict(),
    }
    return CompareResult(runs=runs, table=aggregate(runs), setup=setup)


# ----------------------------------------------------------------------------- outputs
CSV_COLUMNS = ("topology", "kind", "seed", "params", "follower_init_seed", *(
    m for m in ROW_METRICS if m not in ("topology.pinned", "scheme", "unsettled")))


def csv_text(result: CompareResult) -> str:
    """``compare.csv``: one row per run (topology x seed), in table order; never = empty cell."""
    rank = {label: n for n, label in enumerate(result.order)}
    rows = []
    for run in sorted(result.runs, key=lambda r: (rank[r.spec.label], r.seed_index)):
        row = dict(run.row)
        row["params"] = ";".join(f"{k}={v}" for k, v in row["params"].items())
        rows.append(row)
    return _csv(rows, CSV_COLUMNS)


def json_report(result: CompareResult) -> dict:
    """``compare.json``: the setup, the sorted table (median/min/max per metric) and every run."""
    from ..results.fields import package_versions

    return {
        **result.setup,
        "order": result.order,
        "table": result.table,
        "runs": [run.row for run in result.runs],
        "versions": package_versions(),
    }


#: The files ``compare`` writes.
COMPARE_FILES = ("compare.csv", "compare.json", "compare_observer_errors.png", "compare_settling.png")


def write_outputs(result: CompareResult, out_dir: str | Path, figures: bool = True,
                  formats=("png",), dpi: float | None = None) -> list[Path]:
    """Write ``compare.csv``, ``compare.json`` and the two figures into ``out_dir`` (created).

    ``formats`` and ``dpi`` as in :func:`ti_encircle.plots.run.save_figures`.

    Every file goes to a temporary name in ``out_dir`` first and is renamed (``os.replace``).
    """
    from ..results.outpaths import check_output_dir
    from ..results.files import StagedFiles
    from ..results.locks import folder_lock
    from ..plots.run import save_figures
    from ..plots.style import check_dpi, parse_formats

    formats = parse_formats(formats)
    dpi = None if dpi is None else check_dpi(dpi)
    out = check_output_dir(out_dir, "out_dir", COMPARE_FILES)
    with folder_lock(out, "compare", "out_dir"), StagedFiles(out) as stage:  # all or nothing
        written = [stage.write_bytes("compare.csv", csv_text(result).encode()),
                   stage.write_json("compare.json", json_report(result))]
        if figures:
            written += save_figures(result.plot(), out, formats=formats, dpi=dpi, stage=stage)
    return written


# ----------------------------------------------------------------------------- command line
def run_compare_cli(args) -> int:
    """``ti-encircle compare``: validate every run, run them, print the table, write the files."""
    from ..plots.style import figure_options

    fig_opts = figure_options(args)
    specs = parse_topologies(args.topologies or [",".join(DEFAULT_TOPOLOGIES)])
    pinned = parse_pinned(args.pinned) if args.pinned is not None else None
    from ..results.outpaths import check_output_dir

    check_output_dir(args.out, "--out", COMPARE_FILES)
    runs = build_runs(args.base, specs, args.followers, pinned, args.seeds, list(args.set or []))
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    from .executors import executor_from_args
    from ..results.locks import folder_lock

    with folder_lock(args.out, "compare"):  # one writer a folder, from before the first run
        with executor_from_args(args) as executor:
            result = run_compare(runs, log=log, executor=executor)
        written = write_outputs(result, args.out, figures=not args.no_figures, **fig_opts)
    print(format_table(result))
    print(f"wrote {args.out}/: " + ", ".join(p.name for p in written))
    return 0
