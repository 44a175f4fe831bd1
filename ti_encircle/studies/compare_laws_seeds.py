"""``ti-encircle compare --laws ... --seeds K``: K seeded members per law, medians with their
95 % intervals (issue 30).

Every law runs the same K members (:func:`build_law_seed_runs`): member s is the configuration
of :func:`~.compare_laws.build_law_runs` with the seeds ``compare --seeds`` redraws offset by s --
the random graph's ``topology.params.seed`` (random kinds), ``followers.init.seed`` and, where
the observers start with a random error, ``observers.init.seed`` -- after ``--set``, so that
``--set`` moves the first seed. A base with explicit ``followers.p0`` (the paper's) has nothing to
redraw: its start becomes the seeded box of ``--followers`` (``followers.init: {distribution:
uniform_box, seed: 0}``, [-5, 5]^2), and the table's title says so.

Each row holds, per metric of :data:`INTERVAL_METRICS`, the median over the K members and its
distribution-free interval (:func:`.intervals.median_interval`, binomial order statistics;
"never" is the largest value), and the success rate with its Wilson interval
(:func:`.intervals.wilson_interval`); then, per metric and pair of laws, whether the intervals
separate (:func:`separations`). Written once every run has succeeded, atomically:
:data:`LAW_SEED_FILES`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from .compare_laws import (LAW_CSV_COLUMNS, LawRun, build_law_runs, parse_law_args,
                           run_law_compare)
from .intervals import NO_INTERVAL, median_interval, separate, wilson_interval
from .rows import NEVER_METRICS
from .tabulate import csv_text as _csv, fmt_time

__all__ = ["INTERVAL_METRICS", "LAW_SEED_FILES", "CONFIDENCE", "LawSeedsResult",
           "build_law_seed_runs", "run_law_seeds", "aggregate_laws", "separations",
           "law_seeds_table", "write_law_seed_outputs", "run_law_seeds_cli"]

CONFIDENCE = 0.95
#: The metrics given a median and its interval: (row name, header, format, printed).
INTERVAL_METRICS = (
    ("settling_time.target_observer", "settle(9)", ".3g", True),
    ("settling_time.leader_observer", "settle(16)", ".3g", True),
    ("settling_time.formation", "settle(f)", ".3g", True),
    ("final.distance_error_max", "dist err", ".2g", True),
    ("final.slot_angle_error_max_deg", "slot err", ".2g", False),
    ("min_inter_agent_distance", "min dist", ".3g", False),
    ("collisions.steps", "coll steps", ".3g", False),
    ("control.peak_u_norm", "peak |u|", ".3g", True),
    ("control.tv_u_max", "TV(u) max", ".3g", True),
    ("control.time_saturated_s", "t sat", ".3g", True),
    ("wall_time.run_s", "run s", ".3g", False),
)
#: The files ``compare --laws --seeds K`` writes.
LAW_SEED_FILES = ("compare_laws.csv", "compare_laws.json", "compare_laws_intervals.csv",
                  "compare_laws.png")
_SUCCESS = ("control.success", "success")


@dataclass
class LawSeedsResult:
    """Every member (law-major in the order of ``--laws``, seeds inner), the per-law rows with
    their intervals, the separations and the setup."""

    runs: list[LawRun]
    table: list[dict]
    separations: list[dict]
    setup: dict

    @property
    def table_text(self) -> str:
        return law_seeds_table(self)

    @property
    def shown(self) -> list[tuple[str, str]]:
        """The (metric, header) pairs of the printed table and the figure, success last."""
        return [(k, h) for k, h, _, p in INTERVAL_METRICS if p] + [_SUCCESS]

    def plot(self) -> dict:
        """The figure, ``{"compare_laws": Figure}`` (medians with their intervals)."""
        from ..plots.compare_laws import plot_law_intervals

        return {"compare_laws": plot_law_intervals(self)}


def _redraw_seeds(cfg) -> dict[str, int]:
    """The seeds member s offsets (``compare --seeds``'s): graph, start, observers' start, the
    draw of every agent's true r (``vehicle.r``: member s flies another fleet), the noise on the
    own state (``vehicle.state_noise``), a random disturbance, and the links' noise, losses and
    random failures (``communication``): every seeded draw of the configuration."""
    from ..topology import RANDOM_KINDS

    out = {}
    if cfg.topology.kind in RANDOM_KINDS:
        out["topology.params.seed"] = int(cfg.topology.resolved_params(cfg.followers.count)["seed"])
    if cfg.followers.init is not None:
        out["followers.init.seed"] = int(cfg.followers.init.seed)
    if not isinstance(cfg.observers.init, str):
        out["observers.init.seed"] = int(cfg.observers.init.seed)
    for key in ("r", "state_noise"):  # another fleet, another noise on the own state
        sec = getattr(cfg.vehicle, key, None) if cfg.vehicle is not None else None
        if sec is not None:
            out[f"vehicle.{key}.seed"] = int(sec.seed)
    dist = getattr(cfg, "disturbance", None)
    if dist is not None and dist.kind == "random":  # another disturbance
        out["disturbance.seed"] = int(dist.seed)
    comm = getattr(cfg, "communication", None)
    for key in ("noise", "loss", "dropout"):  # other link noise, losses, failure times
        sec = getattr(comm, key, None) if comm is not None else None
        if sec is not None and hasattr(sec, "seed"):
            out[f"communication.{key}.seed"] = int(sec.seed)
    return out


def build_law_seed_runs(base, laws, n_seeds: int, n_followers=None, topology=None, pinned=None,
                        sets=()) -> tuple[list[LawRun], str | None, dict]:
    """Validate every law's K members before anything runs.

    Parameters as :func:`~.compare_laws.build_law_runs`, and ``n_seeds`` K (2 to 10,000).

    Returns
    -------
    (list of LawRun, str or None, dict)
        The members, law-major (each with its ``seed`` index), the common scheme (as
        :func:`~.compare_laws.build_law_runs`) and ``{"redrawn": {key: first seed},
        "start_replaced": bool}``.

    Raises
    ------
    ConfigError
        A bad K; every problem of the first member (every law); a later member's, with its seed.
    """
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or not 2 <= n_seeds <= 10_000:
        raise ConfigError([f"--seeds: give a whole number of seeds from 2 to 10,000 (1: one run "
                           f"per law, the default), got {n_seeds!r}"])
    sets = list(sets)
    runs0, scheme = build_law_runs(base, laws, n_followers, topology, pinned, sets)
    extra = []
    if runs0[0].config.followers.init is None:  # explicit positions: nothing to redraw
        extra = ["followers.p0=null", "followers.init={distribution: uniform_box, seed: 0}"]
        runs0, scheme = build_law_runs(base, laws, n_followers, topology, pinned, sets + extra)
    firsts = _redraw_seeds(runs0[0].config)
    members = {0: runs0}
    errs = []
    for s in range(1, n_seeds):
        redraw = [f"{k}={v + s}" for k, v in firsts.items()]
        try:
            members[s], _ = build_law_runs(base, laws, n_followers, topology, pinned,
                                           sets + extra + redraw)
        except ConfigError as exc:
            errs += [f"seed {s}: {e}" for e in exc.errors]
            if len(errs) > 6:
                break
    if errs:
        raise ConfigError(errs)
    runs = []
    for i in range(len(laws)):
        for s in range(n_seeds):
            run = members[s][i]
            run.seed = s
            runs.append(run)
    return runs, scheme, {"redrawn": firsts, "start_replaced": bool(extra)}


def aggregate_laws(runs: list[LawRun], laws) -> list[dict]:
    """One row per law: each metric's :func:`median_interval` over its members (a metric missing
    in a member, other than a settling time's "never": no interval), and ``success``."""
    table = []
    for law in laws:
        group = [r for r in runs if r.law == law]
        row: dict[str, Any] = {"law": law, "n_seeds": len(group)}
        for key, *_ in INTERVAL_METRICS:
            vals = [r.row.get(key) for r in group]
            missing = any(v is None for v in vals) and key not in NEVER_METRICS
            row[key] = dict(NO_INTERVAL) if missing else median_interval(vals, CONFIDENCE)
        row[_SUCCESS[0]] = wilson_interval(sum(bool(r.row.get(_SUCCESS[0])) for r in group),
                                           len(group), CONFIDENCE)
        table.append(row)
    return table


def separations(table: list[dict]) -> list[dict]:
    """Per metric (the success rate last; not the wall time) and pair of laws: ``separate`` (True, False, or None
    where an interval is missing) and, where they separate, the law with the ``lower`` interval."""
    out = []
    keys = [k for k, *_ in INTERVAL_METRICS if k != "wall_time.run_s"] + [_SUCCESS[0]]
    for key in keys:
        never = key in NEVER_METRICS
        for i, a in enumerate(table):
            for b in table[i + 1:]:
                sep = separate(a[key], b[key], never=never)
                lower = None
                if sep:
                    lower = a["law"] if (a[key]["hi"] is not None and (
                        b[key]["lo"] is None or a[key]["hi"] < b[key]["lo"])) else b["law"]
                out.append({"metric": key, "a": a["law"], "b": b["law"], "separate": sep,
                            "lower": lower})
    return out


def run_law_seeds(runs, scheme, meta: dict, log=None, executor=None) -> LawSeedsResult:
    """Run every member (:func:`~.compare_laws.run_law_compare`) and aggregate."""
    res = run_law_compare(runs, scheme, log=log, executor=executor)
    laws = list(dict.fromkeys(r.law for r in runs))
    table = aggregate_laws(runs, laws)
    n = len(runs) // len(laws)
    setup = {**res.setup, "laws": laws, "n_seeds": n, **meta, "confidence": CONFIDENCE,
             "interval_median": "binomial order statistics (distribution-free)",
             "interval_success": "Wilson score", "coverage_median": table[0][
                 INTERVAL_METRICS[0][0]]["coverage"]}
    return LawSeedsResult(runs=runs, table=table, separations=separations(table), setup=setup)


def _cell(iv: dict, fmt: str, key: str) -> str:
    if iv.get("median") is None and iv.get("lo") is None and key not in NEVER_METRICS:
        return "-"

    def f(v):
        return fmt_time(v, fmt, unit="")

    if iv["lo"] == iv["hi"]:
        return f(iv["median"])
    return f"{f(iv['median'])} [{f(iv['lo'])}, {f(iv['hi'])}]"


def _success_cell(w: dict) -> str:
    if w["rate"] is None:
        return "-"
    return f"{w['successes']}/{w['n']} [{w['lo']:.2f}, {w['hi']:.2f}]"


def _sep_lines(result: LawSeedsResult) -> list[str]:
    heads = {k: h for k, h, *_ in INTERVAL_METRICS} | {_SUCCESS[0]: _SUCCESS[1]}
    by_metric: dict[str, list[str]] = {}
    for s in result.separations:
        if s["separate"] is None:
            continue
        if s["separate"]:
            other = s["b"] if s["lower"] == s["a"] else s["a"]
            text = f"{s['lower']} < {other}"
        else:
            text = f"{s['a']} ~ {s['b']}"
        by_metric.setdefault(s["metric"], []).append(text)
    return [f"  {heads[k]}: " + "; ".join(v) for k, v in by_metric.items()]


def law_seeds_table(result: LawSeedsResult) -> str:
    """The printed table: per law, median [interval] of the printed metrics and the success rate
    [Wilson interval]; then the separations ("<": intervals separate, "~": they overlap)."""
    s = result.setup
    cols = [(k, h, f) for k, h, f, shown in INTERVAL_METRICS if shown]
    headers = ["law"] + [h for _, h, _ in cols] + [_SUCCESS[1]]
    body = [[row["law"]] + [_cell(row[k], f, k) for k, _, f in cols]
            + [_success_cell(row[_SUCCESS[0]])] for row in result.table]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(headers)]

    def line(cells):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths)))

    start = (", start: followers.p0 replaced by a seeded box [-5, 5]^2"
             if s.get("start_replaced") else "")
    title = (f"{s['n_followers']} followers + leader, {s['topology']}, pinned {s['pinned']}, "
             f"{s['scheme']} scheme on {s['backend']}, dt = {s['dt']:g} s, t_final = "
             f"{s['t_final']:g} s, {s['n_seeds']} seeds (redrawn: "
             f"{', '.join(s['redrawn']) or 'nothing'}{start})")
    cov = s["coverage_median"]
    out = [title, line(headers), "  ".join("-" * w for w in widths), *(line(b) for b in body)]
    n_warn = {}
    for r in result.runs:
        for w in r.row.get("warnings", []):
            n_warn[(r.law, w)] = n_warn.get((r.law, w), 0) + 1
    out += [f"warning ({law}, {n} of {s['n_seeds']} seeds): {w}" for (law, w), n in n_warn.items()]
    if s.get("common_scheme_set"):
        out.append(f"integration.scheme: auto would pick different schemes for these laws; all "
                   f"ran {s['common_scheme_set']}")
    out.append(f"median [interval] over the seeds: binomial order-statistic interval of the "
               f"median, coverage {100 * cov:.1f} %" + (
                   f" (below {100 * s['confidence']:g} %: fewer than 6 seeds)"
                   if cov is not None and cov < s["confidence"] else "")
               + f"; success: settled/seeds [Wilson {100 * s['confidence']:g} % interval]; "
               f"never: not settled before t_final; settle tolerance {s['settle_tol']:g}; "
               "units as in compare --laws.")
    if len(result.table) > 1:
        out.append("intervals (< : separate, the lower first; ~ : overlap, no finding):")
        out += _sep_lines(result)
    return "\n".join(out)


def _interval_rows(result: LawSeedsResult) -> tuple[list[dict], list[str]]:
    rows, cols = [], ["law", "n_seeds"]
    for k, *_ in INTERVAL_METRICS:
        cols += [f"{k}.median", f"{k}.lo", f"{k}.hi"]
    cols += ["median_coverage", "success.rate", "success.lo", "success.hi", "success.successes"]
    for row in result.table:
        flat = {"law": row["law"], "n_seeds": row["n_seeds"],
                "median_coverage": result.setup["coverage_median"]}
        for k, *_ in INTERVAL_METRICS:
            flat.update({f"{k}.{e}": row[k][e] for e in ("median", "lo", "hi")})
        w = row[_SUCCESS[0]]
        flat.update({"success.rate": w["rate"], "success.lo": w["lo"], "success.hi": w["hi"],
                     "success.successes": w["successes"]})
        rows.append(flat)
    return rows, cols


def write_law_seed_outputs(result: LawSeedsResult, out_dir, figures: bool = True,
                           formats=("png",), dpi=None) -> list:
    """Write :data:`LAW_SEED_FILES` into ``out_dir``, all or nothing: ``compare_laws.csv`` one
    row per member (law, seed), ``compare_laws_intervals.csv`` one row per law (median, lo, hi
    per metric; empty: never), ``compare_laws.json`` (setup, table, separations, members)."""
    from ..plots.run import save_figures
    from ..plots.style import check_dpi, parse_formats
    from ..results.fields import package_versions
    from ..results.files import StagedFiles
    from ..results.locks import folder_lock
    from ..results.outpaths import check_output_dir

    formats = parse_formats(formats)
    dpi = None if dpi is None else check_dpi(dpi)
    out = check_output_dir(out_dir, "out_dir", LAW_SEED_FILES)
    members = [{**r.row, "seed": r.seed} for r in result.runs]
    cols = ["law", "seed", *LAW_CSV_COLUMNS[1:]]
    irows, icols = _interval_rows(result)
    report = {**result.setup, "table": result.table, "separations": result.separations,
              "rows": members, "versions": package_versions()}
    with folder_lock(out, "compare", "out_dir"), StagedFiles(out) as stage:
        written = [stage.write_bytes("compare_laws.csv", _csv(members, cols).encode()),
                   stage.write_bytes("compare_laws_intervals.csv", _csv(irows, icols).encode()),
                   stage.write_json("compare_laws.json", report)]
        if figures:
            written += save_figures(result.plot(), out, formats=formats, dpi=dpi, stage=stage)
    return written


def run_law_seeds_cli(args) -> int:
    """``ti-encircle compare --laws ... --seeds K``: validate every member, run, print, write."""
    from ..plots.style import figure_options
    from ..results.locks import folder_lock
    from ..results.outpaths import check_output_dir
    from .executors import executor_from_args

    fig_opts = figure_options(args)
    laws, topology, pinned = parse_law_args(args)
    check_output_dir(args.out, "--out", LAW_SEED_FILES)
    runs, scheme, meta = build_law_seed_runs(args.base, laws, args.seeds, args.followers,
                                             topology, pinned, list(args.set or []))
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    with folder_lock(args.out, "compare"):
        with executor_from_args(args) as executor:
            result = run_law_seeds(runs, scheme, meta, log=log, executor=executor)
        written = write_law_seed_outputs(result, args.out, figures=not args.no_figures, **fig_opts)
    print(law_seeds_table(result))
    print(f"wrote {args.out}/: " + ", ".join(p.name for p in written))
    return 0
