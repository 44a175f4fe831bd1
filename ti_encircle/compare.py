"""``ti-encircle compare``: communication topologies side by side on one scenario.

Every topology (and seed) runs the same scenario -- the base configuration with
``followers.count = M``, ``topology.kind`` and ``topology.params`` replaced, and the pinning rule
of ``--pinned`` -- through :func:`ti_encircle.simulate`. The rows hold the graph (edges, largest
degree, diameter, λmin(H), λmax(H)), the printed bounds T1max (11) and T2max (17), the measured
settling times of the target observer (9) and the leader observer (16), the final distance and
slot errors, the closest approach of two agents, the peak |u| and the wall time.

The table is sorted by the settling time of the leader observer (the slowest stage; "never" last),
then by the target observer's, then by λmin(H), largest first. With ``--seeds K`` every topology
runs K times, with the random graph (``topology.params.seed``) and the random initial states
(``followers.init.seed`` and, where the observers start with a random error,
``observers.init.seed``) drawn from seeds ``s0, s0 + 1, ..., s0 + K - 1`` (``s0`` the seed of the base
with ``--set`` applied, 0 by default); each cell is then the median with the spread (min-max) over the seeds.

Nothing is written until every run has succeeded: then ``compare.csv`` (one row per run),
``compare.json`` (the setup, the sorted table with median/min/max and every run) and two figures
(``compare_observer_errors.png``, ``compare_settling.png``), each written atomically.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import statistics
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .topology import KINDS, RANDOM_KINDS, default_params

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
    "plot_observer_errors",
    "plot_settling",
    "write_outputs",
    "add_compare_arguments",
    "run_compare_cli",
]

#: Topology kinds ``compare`` accepts: every generator of the schema (``edges`` needs a file).
VALID_KINDS = tuple(k for k in KINDS if k != "edges")
DEFAULT_TOPOLOGIES = ("ring", "path", "star", "complete", "grid", "watts_strogatz",
                      "barabasi_albert", "random_geometric")
PIN_RULES = ("first", "evenly_spaced", "highest_degree")

#: The paper scenario (``configs/paper.yaml``) with what a comparison of graphs needs changed
#: (:data:`BASE_CHANGES`): followers in a seeded uniform box [-5, 5]^2 (so that M can vary),
#: observers started off the truth (seeded, per follower; at the truth the followers would start
#: in consensus and the graph would not matter), uniform observer gains with kappa above the
#: leader's largest input r|u_0| (about 12.3 here), so that every graph's observers settle, and the
#: implicit-scheme step and horizon of the recorded studies. ``tests/test_compare.py`` checks it
#: against the YAML.
BASE_CHANGES: dict[str, Any] = {
    "followers.init": {"distribution": "uniform_box", "seed": 0},
    "observers.target": {"alpha": 1.0, "beta": 1.0},
    "observers.leader": {"gamma": 1.0, "kappa": 20.0, "printed_plus_r": False},
    "observers.init": {"error": 5.0, "seed": 0},
    "integration.dt": 1e-2,
    "integration.t_final": 40.0,
    "integration.record_interval": 5,
}
_PAPER_BASE: dict[str, Any] = {
    "model": {"r": 5.6956},
    "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2], "a0": [0.0, 0.0]},
    "leader": {"p0": [-3.0, 2.0], "v0": [0.0, 0.0], "a0": [0.0, 0.0]},
    "followers": {"count": 4, "init": BASE_CHANGES["followers.init"],
                  "v0": [0.0, 0.0], "a0": [0.0, 0.0]},
    "topology": {"kind": "ring", "pinned": [1]},
    "observers": {"target": BASE_CHANGES["observers.target"],
                  "leader": BASE_CHANGES["observers.leader"],
                  "init": BASE_CHANGES["observers.init"]},
    "controller": {"l": 2.0, "theta0": math.pi / 5, "k1": 2.0, "k2": 3.0, "k3": 5.0, "sigma": 1.0},
    "integration": {"scheme": "auto", "backend": "taichi", "dt": 1e-2, "t_final": 40.0,
                    "record_interval": 5},
    "metrics": {"settle_tol": 1e-2, "min_dwell": "auto", "formation_distance_tol": 0.05,
                "formation_angle_tol_deg": 1.0},
    "output": {"dir": "out/compare"},
}

# keys compare sets itself; --set on them would defeat the comparison
_OWN_KEYS = {
    "followers.count": "use --followers M",
    "topology.kind": "use --topologies",
    "topology.params": "give generator parameters in --topologies, e.g. watts_strogatz:k=6,p=0.2",
    "topology.edges": "compare builds the graphs from --topologies",
}


def paper_base() -> dict[str, Any]:
    """The default base scenario (a fresh copy): the paper scenario with :data:`BASE_CHANGES`."""
    return copy.deepcopy(_PAPER_BASE)


# ----------------------------------------------------------------------------- parsing
@dataclass(frozen=True)
class TopologySpec:
    """One ``--topologies`` entry: a kind and the generator parameters given for it."""

    kind: str
    params: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        """``kind`` or ``kind:k=6,p=0.2`` as typed."""
        if not self.params:
            return self.kind
        return self.kind + ":" + ",".join(f"{k}={v}" for k, v in self.params)

    @property
    def param_dict(self) -> dict[str, Any]:
        return dict(self.params)


def _number(text: str):
    """``"6"`` -> 6, ``"0.2"`` -> 0.2; anything else stays a string (the schema rejects it)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    return value


def parse_topologies(values: str | Sequence[str]) -> list[TopologySpec]:
    """Parse ``--topologies`` (one string or several, e.g. from a repeated option).

    Entries are separated by commas; ``kind:key=value`` starts an entry with a generator
    parameter and a bare ``key=value`` adds one to the entry before it, so
    ``"ring,watts_strogatz:k=6,p=0.2,star"`` is ring, watts_strogatz with k = 6 and p = 0.2, and
    star. Values are parsed as numbers (int where they are whole).

    Returns
    -------
    list of TopologySpec

    Raises
    ------
    ConfigError
        Unknown names (the message lists the valid ones), malformed entries, an entry given twice.
        Parameter values are checked later, by the configuration schema.
    """
    if isinstance(values, str):
        values = [values]
    errs: list[str] = []
    specs: list[list] = []  # [kind, [(key, value), ...]]
    valid = ", ".join(VALID_KINDS)
    for text in values:
        for raw in str(text).split(","):
            token = raw.strip()
            if not token:
                continue
            if ":" in token:
                kind, _, first = token.partition(":")
                kind = kind.strip()
                params_text = [first]
            elif "=" in token:
                if not specs:
                    errs.append(f"--topologies: parameter {token!r} comes before any topology; "
                                "write kind:key=value, e.g. watts_strogatz:k=6,p=0.2")
                    continue
                kind, params_text = None, [token]
            else:
                kind, params_text = token, []
            if kind is not None:
                if kind == "edges":
                    errs.append("--topologies: 'edges' needs an explicit edge list; run it with "
                                f"ti-encircle run (valid topologies here: {valid})")
                elif kind not in VALID_KINDS:
                    errs.append(f"--topologies: unknown topology {kind!r} (valid topologies: "
                                f"{valid})")
                specs.append([kind, []])
            for item in params_text:
                key, eq, val = item.partition("=")
                key, val = key.strip(), val.strip()
                if not eq or not key or not val:
                    errs.append(f"--topologies: bad parameter {item.strip()!r} for {specs[-1][0]}; "
                                "write key=value, e.g. watts_strogatz:k=6,p=0.2")
                    continue
                if key in dict(specs[-1][1]):
                    errs.append(f"--topologies: parameter {key!r} given twice for {specs[-1][0]}")
                    continue
                specs[-1][1].append((key, _number(val)))
    if not specs and not errs:
        errs.append(f"--topologies: no topology given (valid topologies: {valid})")
    out = [TopologySpec(kind, tuple(params)) for kind, params in specs]
    seen: set[str] = set()
    for s in out:
        if s.label in seen:
            errs.append(f"--topologies: {s.label!r} is listed twice")
        seen.add(s.label)
    if errs:
        raise ConfigError(errs)
    return out


def parse_pinned(text: str) -> list[int] | dict[str, int]:
    """Parse ``--pinned``: ``first:K``, ``evenly_spaced:K``, ``highest_degree:K`` or ``1,5,9``.

    Returns the ``topology.pinned`` value of the schema (a rule mapping or a list of follower
    numbers); whether it fits M is checked by the configuration.
    """
    text = str(text).strip()
    usage = ("give first:K, evenly_spaced:K, highest_degree:K or a list of follower numbers "
             "such as 1,5,9")
    if ":" in text:
        name, _, k = text.partition(":")
        name, k = name.strip(), k.strip()
        if name not in PIN_RULES:
            raise ConfigError([f"--pinned: unknown rule {name!r}; {usage}"])
        try:
            return {name: int(k)}
        except ValueError:
            raise ConfigError([f"--pinned: {name} needs a whole number of followers, got {k!r}"]) from None
    try:
        numbers = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ConfigError([f"--pinned: cannot read {text!r}; {usage}"]) from None
    if not numbers:
        raise ConfigError([f"--pinned: empty; {usage}"])
    return numbers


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
    from .config import load_config

    if base is None:
        raw_base, source = paper_base(), "default base: configs/paper.yaml, followers in a seeded box"
    else:  # the base must be a valid scenario itself; every run edits its raw form
        source = "<dict>" if isinstance(base, Mapping) else str(base)
        load_config(base)  # its own errors, with its own paths
        if isinstance(base, Mapping):
            raw_base = copy.deepcopy(dict(base))
        else:  # valid, so readable YAML without duplicate keys
            from .safe_yaml import read_yaml_file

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

    runs: list[CompareRun] = []
    problems: dict[str, list[str]] = {}
    first_seeds: dict[str, int] | None = None  # the initial-state seeds after --set (seed 0)
    for spec in specs:
        for s in range(n_seeds):
            where = spec.label if n_seeds == 1 else f"{spec.label} seed {s}"
            # the initial-state seeds are offset after --set, so --set can move the first seed
            # (even by setting a whole section) but not stop the redraw
            redraw = [f"{k}={v + s}" for k, v in (first_seeds or {}).items()] if s else []
            try:
                cfg = load_config(_run_raw(raw_base, spec, m, pinned, s), [*sets, *redraw])
                if first_seeds is None:
                    first_seeds = _initial_state_seeds(cfg)
                    if s:  # seed 0 of this topology failed: redo this one with the offsets
                        cfg = load_config(_run_raw(raw_base, spec, m, pinned, s), [
                            *sets, *(f"{k}={v + s}" for k, v in first_seeds.items())])
            except ConfigError as exc:
                for e in exc.errors:
                    problems.setdefault(e, []).append(where)
                continue
            runs.append(CompareRun(spec, s, cfg))
    if problems:
        n_all = len(specs) * n_seeds
        lines = []
        for e, wheres in problems.items():
            if len(wheres) == n_all and n_all > 1:
                lines.append(e)
            else:
                shown = ", ".join(wheres[:6]) + (f", ... ({len(wheres) - 6} more)" if len(wheres) > 6 else "")
                lines.append(f"{shown}: {e}")
        raise ConfigError(lines, source=source)
    return runs


def _row(run: CompareRun, res) -> dict:
    s = res.summary
    topo = res.topology
    cfg = res.config
    st = s["settling_time"]
    return {
        "topology": run.spec.label,
        "kind": run.spec.kind,
        "seed": run.seed_index,
        "params": {k: v for k, v in topo.params.items()},
        "follower_init_seed": cfg.followers.init.seed if cfg.followers.init is not None else None,
        "n_followers": s["n_followers"],
        "n_edges": s["topology"]["n_edges"],
        "max_degree": s["topology"]["max_degree"],
        "diameter": topo.diameter,
        "n_pinned": len(s["topology"]["pinned"]),
        "pinned": s["topology"]["pinned"],
        "lambda_min_H": s["lambda_min_H"],
        "lambda_max_H": s["lambda_max_H"],
        "T1_max": s["T1_max"],
        "T2_max": s["T2_max"],
        "settling_target_observer": st["target_observer"],
        "settling_leader_observer": st["leader_observer"],
        "settling_formation": st.get("formation"),
        "scheme": s["scheme"],
        "unsettled": s.get("unsettled"),
        "distance_error_max": s["final"]["distance_error_max"],
        "slot_angle_error_max_deg": s["final"]["slot_angle_error_max_deg"],
        "min_inter_agent_distance": s["min_inter_agent_distance"],
        "peak_abs_u": s["peak_abs_u"],
        "compile_s": s["wall_time"].get("compile_s", 0.0),
        "run_s": s["wall_time"].get("run_s", 0.0),
    }


#: The metrics of a table row, in column order: (key, table header, format).
METRICS = (
    ("n_edges", "edges", "d"),
    ("max_degree", "max deg", "d"),
    ("diameter", "diam", "d"),
    ("lambda_min_H", "lmin(H)", ".4g"),
    ("lambda_max_H", "lmax(H)", ".4g"),
    ("T1_max", "T1max", ".4g"),
    ("T2_max", "T2max", ".4g"),
    ("settling_target_observer", "settle(9)", ".4g"),
    ("settling_leader_observer", "settle(16)", ".4g"),
    ("settling_formation", "settle(f)", ".4g"),
    ("distance_error_max", "dist err", ".3g"),
    ("slot_angle_error_max_deg", "slot err", ".3g"),
    ("min_inter_agent_distance", "min dist", ".3g"),
    ("peak_abs_u", "peak |u|", ".4g"),
    ("run_s", "run s", ".3g"),
)
_NEVER_KEYS = ("settling_target_observer", "settling_leader_observer", "settling_formation")


def _stats(values: list) -> dict:
    """median, min, max (None = never = +inf for the order; back to None in the output)."""
    xs = [math.inf if v is None else v for v in values]
    if any(isinstance(v, float) and math.isnan(v) for v in xs):
        return {"median": None, "min": None, "max": None}
    back = lambda v: None if v == math.inf else v  # noqa: E731
    med = statistics.median(xs)
    if all(isinstance(v, int) for v in xs) and med != int(med):
        med = float(med)
    return {"median": back(med), "min": back(min(xs)), "max": back(max(xs))}


def _aggregate(runs: list[CompareRun]) -> list[dict]:
    by_label: dict[str, list[CompareRun]] = {}
    for r in runs:
        by_label.setdefault(r.spec.label, []).append(r)
    table = []
    for label, group in by_label.items():
        row = {"topology": label, "kind": group[0].spec.kind, "n_seeds": len(group),
               "params": group[0].row["params"] if len(group) == 1 else
               {k: v for k, v in group[0].row["params"].items() if k != "seed"}}
        for key, _, _ in METRICS:
            vals = [r.row[key] for r in group]
            row[key] = _stats(vals) if not any(v is None and key not in _NEVER_KEYS for v in vals) \
                else {"median": None, "min": None, "max": None}
        row["n_settled_leader_observer"] = sum(r.row["settling_leader_observer"] is not None for r in group)
        row["n_settled_target_observer"] = sum(r.row["settling_target_observer"] is not None for r in group)
        table.append(row)

    def inf(v):
        return math.inf if v is None else v

    table.sort(key=lambda r: (inf(r["settling_leader_observer"]["median"]),
                              inf(r["settling_target_observer"]["median"]),
                              -(r["lambda_min_H"]["median"] or 0.0), r["topology"]))
    for rank, row in enumerate(table, 1):
        row["rank"] = rank
    return table


def run_compare(runs: list[CompareRun], log=None, executor=None) -> CompareResult:
    """Simulate every validated run and build the sorted table.

    Parameters
    ----------
    runs : list of CompareRun
        From :func:`build_runs`.
    log : callable, optional
        Called with one progress line per run.
    executor : Executor, optional
        Runs the simulations (:mod:`ti_encircle.executors`; default: in this process, one after
        another). The table is the same whatever runs them.

    Returns
    -------
    CompareResult

    Raises
    ------
    SimulationError, ConfigError
        The first run that fails, its message prefixed with the topology and seed.
    """
    from .errors import SimulationError
    from .executors import CaseSpec, InProcessExecutor, estimate_cost
    from .sweep import case_key
    from .tasks import CompareRan

    n_seeds = max(r.seed_index for r in runs) + 1
    by_key = {}
    for run in runs:
        by_key.setdefault(case_key(run.config), []).append(run)  # equal configs run once
    specs = [CaseSpec(k, "compare_case", rs[0].config.to_dict(), cost=estimate_cost(rs[0].config))
             for k, rs in by_key.items()]
    outcomes = (executor or InProcessExecutor()).run(specs)
    finished = []
    try:
        for out in outcomes:
            for run in by_key[out.key]:
                where = run.spec.label if n_seeds == 1 else f"{run.spec.label} seed {run.seed_index}"
                if out.error_type == "ConfigError":
                    raise ConfigError([f"{where}: {e}" for e in out.error_lines], source=None)
                if not out.ok:
                    raise SimulationError(f"{where}: {out.error}")
                res = CompareRan(out.value, run.config)
                run.row = _row(run, res)
                run.t = res.t
                run.target_error_max = res.target_error_max
                run.leader_error_max = res.leader_error_max
                finished.append(run)
                if log is not None:
                    st = run.row
                    log(f"[{len(finished)}/{len(runs)}] {where}: lambda_min(H) = "
                        f"{st['lambda_min_H']:.4g}, settled "
                        f"(9) {_secs(st['settling_target_observer'])}, "
                        f"(16) {_secs(st['settling_leader_observer'])}, run {st['run_s']:.2f} s")
    finally:
        outcomes.close()  # cancels what is still running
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
    return CompareResult(runs=runs, table=_aggregate(runs), setup=setup)


# ----------------------------------------------------------------------------- the table
def _secs(v) -> str:
    return "never" if v is None else f"{v:.4g} s"


def _cell(v, fmt: str) -> str:
    if v is None:
        return "never"
    if fmt == "d":
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    return format(v, fmt)


def _cell_stats(st: dict, fmt: str, n_seeds: int, key: str) -> str:
    if st["median"] is None and st["min"] is None and key not in _NEVER_KEYS:
        return "-"
    med = _cell(st["median"], fmt)
    if n_seeds == 1 or st["min"] == st["max"]:
        return med
    return f"{med} [{_cell(st['min'], fmt)}-{_cell(st['max'], fmt)}]"


def format_table(result: CompareResult) -> str:
    """The aligned text table ``ti-encircle compare`` prints, with a legend below it."""
    setup = result.setup
    headers = ["#", "topology"] + [h for _, h, _ in METRICS]
    body = []
    for row in result.table:
        cells = [str(row["rank"]), row["topology"]]
        for key, _, fmt in METRICS:
            cells.append(_cell_stats(row[key], fmt, row["n_seeds"], key))
        body.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(headers)]

    def line(cells):
        return "  ".join(c.ljust(w) if i == 1 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    k = setup["n_seeds"]
    title = (f"{setup['n_followers']} followers + leader, pinned {setup['pinned']}, "
             f"{setup['scheme']} scheme on {setup['backend']}, dt = {setup['dt']:g} s, "
             f"t_final = {setup['t_final']:g} s" + (f", {k} seeds: median [min-max]" if k > 1 else ""))
    out = [title, line(headers), "  ".join("-" * w for w in widths)]
    out += [line(c) for c in body]
    out.append(f"sorted by settle(16), then settle(9), then lmin(H). settle(9)/settle(16): first time "
               f"after which the target/leader observer error stays < {setup['settle_tol']:g}; "
               "settle(f): the formation's (distance and slot errors within metrics.formation_*_tol); "
               "never: not below it for metrics.min_dwell before t_final; T1max (11), T2max (17) as printed (N = all agents); "
               "dist err (m), slot err (deg): final; min dist (m): closest approach of two agents; "
               "times in s.")
    return "\n".join(out)


# ----------------------------------------------------------------------------- outputs
CSV_COLUMNS = ("topology", "kind", "seed", "params", "follower_init_seed", "n_followers", "n_edges",
               "max_degree", "diameter", "n_pinned", "lambda_min_H", "lambda_max_H", "T1_max",
               "T2_max", "settling_target_observer", "settling_leader_observer", "settling_formation",
               "distance_error_max", "slot_angle_error_max_deg", "min_inter_agent_distance",
               "peak_abs_u", "compile_s", "run_s")


def csv_text(result: CompareResult) -> str:
    """``compare.csv``: one row per run (topology x seed), in table order; never = empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    rank = {label: n for n, label in enumerate(result.order)}
    for run in sorted(result.runs, key=lambda r: (rank[r.spec.label], r.seed_index)):
        row = dict(run.row)
        row["params"] = ";".join(f"{k}={v}" for k, v in row["params"].items())
        w.writerow(["" if row[c] is None else repr(row[c]) if isinstance(row[c], float) else row[c]
                    for c in CSV_COLUMNS])
    return buf.getvalue()


def _curves(result: CompareResult, label: str, which: str):
    group = [r for r in result.runs if r.spec.label == label]
    data = np.stack([getattr(r, which) for r in group])
    return group[0].t, data


def plot_observer_errors(result: CompareResult):
    """Both observers' errors (max over followers), one line per topology, log scale.

    With several seeds the line is the median over seeds and the band their min-max.
    """
    from .plots.style import context

    with context():
        return _plot_observer_errors(result)


def _plot_observer_errors(result: CompareResult):
    from matplotlib.figure import Figure

    from .plots.run import LOG_FLOOR

    labels = result.order
    from .plots.style import line_colours

    colours = line_colours(len(labels))
    fig = Figure(figsize=(9.0, 7.5))
    axes = fig.subplots(2, 1, sharex=True)
    tol = result.setup["settle_tol"]
    k = result.setup["n_seeds"]
    from .plots.style import log_limits

    for ax, which, title in (
            (axes[0], "target_error_max", "Target observer (9)"),
            (axes[1], "leader_error_max", "Leader observer (16)")):
        lo, hi = log_limits(np.concatenate([_curves(result, lb, which)[1].ravel() for lb in labels]),
                            LOG_FLOOR, extra=(tol, tol / 100.0))
        ax.set_ylim(lo, hi)
        for colour, label in zip(colours, labels):
            t, data = _curves(result, label, which)
            data = np.clip(data, lo, None)  # exact zeros drawn on the axis floor
            lmin = next(r for r in result.table if r["topology"] == label)["lambda_min_H"]["median"]
            ax.plot(t, np.median(data, axis=0), color=colour, lw=1.3,
                    label=f"{label} ($\\lambda_{{\\min}}(H)$ = {lmin:.3g})")
            if k > 1:
                ax.fill_between(t, data.min(axis=0), data.max(axis=0), color=colour, alpha=0.15, lw=0)
        ax.axhline(tol, color="black", lw=0.9, ls="-.", label=f"tol = {tol:g}")
        ax.set_yscale("log")
        ax.set_ylabel("max over followers of the error (m)")
        ax.set_title(title + (f", median over {k} seeds (band: min-max)" if k > 1 else ""),
                     fontsize="medium")
        ax.grid(True, which="both", alpha=0.25)
    axes[1].set_xlabel("t (s)")
    axes[0].legend(loc="upper right", fontsize="small", ncol=2 if len(labels) > 4 else 1)
    fig.suptitle(f"Observer errors by topology, {result.setup['n_followers']} followers", fontsize="medium")
    fig.tight_layout()
    return fig


def plot_settling(result: CompareResult):
    """Bar chart per topology: settling time of (9) beside T1max, of (16) beside T2max (log y).

    A settling time of "never" is drawn hatched up to t_final; 0 (never above the tolerance) at
    dt. With several seeds the bar is the median and the whisker the min-max.
    """
    from .plots.style import context, plain_ticks

    with context():
        fig = _plot_settling(result)
    plain_ticks(fig.axes[0].yaxis)
    return fig


def _plot_settling(result: CompareResult):
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    labels = result.order
    t_final, dt = result.setup["t_final"], result.setup["dt"]
    bars = (("settling_target_observer", "settle (9)", "tab:blue", 1.0),
            ("T1_max", "T1max (11)", "tab:blue", 0.35),
            ("settling_leader_observer", "settle (16)", "tab:orange", 1.0),
            ("T2_max", "T2max (17)", "tab:orange", 0.35))
    fig = Figure(figsize=(max(7.0, 1.1 * len(labels) + 2.0), 5.0))
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.2
    for b, (key, name, colour, alpha) in enumerate(bars):
        for i, label in enumerate(labels):
            st = next(r for r in result.table if r["topology"] == label)[key]
            never = st["median"] is None

            def shown(v):
                return t_final if v is None else max(v, dt)

            h = shown(st["median"])
            xi = x[i] + (b - 1.5) * width
            ax.bar(xi, h, width, color=colour, alpha=alpha if not never else 0.15,
                   hatch="//" if never else None, edgecolor=colour, lw=0.8)
            if result.setup["n_seeds"] > 1 and st["min"] != st["max"]:
                lo, hi = shown(st["min"]), shown(st["max"])
                ax.errorbar(xi, h, yerr=[[h - lo], [hi - h]], color="black", lw=0.8, capsize=2)
            if never:
                ax.text(xi, h, "never", rotation=90, ha="center", va="bottom", fontsize="x-small")
    ax.axhline(t_final, color="0.4", lw=0.8, ls=":")
    ax.set_yscale("log")
    lowest = min([max(r[key]["min"], dt) for r in result.table for key, *_ in bars
                  if r[key]["min"] is not None] + [t_final])
    ax.set_ylim(bottom=lowest / 3.0)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=25, ha="right", fontsize="small")
    ax.set_ylabel("time (s)")
    ax.set_title(f"Settling time beside the fixed-time bound, {result.setup['n_followers']} followers "
                 f"(t_final = {t_final:g} s dotted)", fontsize="medium")
    handles = [Patch(color=c, alpha=a, label=n) for _, n, c, a in bars]
    handles.append(Patch(facecolor="white", edgecolor="0.3", hatch="//",
                         label="not settled by t_final (drawn at t_final)"))
    ax.legend(handles=handles, loc="upper left", fontsize="small", ncol=3)
    ax.grid(True, axis="y", which="both", alpha=0.25)
    fig.tight_layout()
    return fig


def json_report(result: CompareResult) -> dict:
    """``compare.json``: the setup, the sorted table (median/min/max per metric) and every run."""
    from .results import package_versions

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

    ``formats`` and ``dpi`` as in :func:`ti_encircle.plotting.save_figures`.

    Every file goes to a temporary name in ``out_dir`` first and is renamed (``os.replace``).
    """
    from .plots.run import save_figures
    from .results import _atomic_write_bytes, write_json

    from .outpaths import check_output_dir

    out = check_output_dir(out_dir, "out_dir", COMPARE_FILES)
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write_bytes(out / "compare.csv", csv_text(result).encode())
    written = [out / "compare.csv", write_json(out / "compare.json", json_report(result))]
    if figures:
        written += save_figures({"compare_observer_errors": plot_observer_errors(result),
                                 "compare_settling": plot_settling(result)}, out,
                                formats=formats, dpi=dpi)
    return written


# ----------------------------------------------------------------------------- command line
def _defaults_text(m: int = 20) -> str:
    ex = {k: default_params(k, m) for k in ("grid", "erdos_renyi", "watts_strogatz",
                                            "barabasi_albert", "random_geometric")}
    shown = "; ".join(f"{k} " + ", ".join(f"{p}={v:.3g}" if isinstance(v, float) else f"{p}={v}"
                                          for p, v in d.items() if p != "seed")
                      for k, d in ex.items())
    return (
        "generator parameters (the configuration's defaults, used where a parameter is not given):\n"
        "  ring, path, star, complete: none\n"
        "  grid: rows, cols (default: the most square factorisation of M)\n"
        "  erdos_renyi: p (default min(1, 2 ln M / M)), seed\n"
        "  watts_strogatz: k (even, 2 <= k < M; default 4, clipped below M), p (default 0.1), seed\n"
        "  barabasi_albert: m (1 <= m < M; default 2), seed\n"
        "  random_geometric: radius in the unit square (default 1.5 sqrt(2 ln M / (pi M)), at most 1.5), seed\n"
        f"  e.g. for M = {m}: {shown}\n"
        "  seed (random kinds, default 0) is the first of the --seeds K seeds.\n\n"
        "default scenario (without --base): the paper scenario (configs/paper.yaml) with the\n"
        "  followers in a seeded uniform box [-5, 5]^2, the observers started off the truth\n"
        "  (observers.init = {error: 5, seed: 0}: up to 5 m per follower, level and observer),\n"
        "  uniform gains alpha = beta = gamma = 1 and kappa = 20 (above the leader's largest input\n"
        "  r|u_0|, about 12.3, so every graph's leader observer settles), integration.scheme auto\n"
        "  (the implicit scheme at this step), dt = 1e-2 s, t_final = 40 s, follower 1 pinned.\n\n"
        "example (every graph settles; complete and Watts-Strogatz well before the ring):\n"
        "  ti-encircle compare --followers 32 --topologies ring,complete,watts_strogatz --seeds 3 \\\n"
        "      --out out/compare32"
    )


def add_compare_arguments(p) -> None:
    """Add the options of ``ti-encircle compare`` to an argparse parser (and its help epilog)."""
    import argparse
    import textwrap

    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.description = textwrap.fill(
        "Run one scenario on several follower topologies and print them side by side, sorted by "
        "the leader observer's settling time (never settled last); with --seeds K, the median "
        "[min-max] over K redraws of the random graphs and initial states. Writes compare.csv, "
        "compare.json and two figures to --out once every run has succeeded.", width=78)
    p.epilog = _defaults_text()
    p.add_argument("--base", metavar="CONFIG",
                   help="base scenario YAML (default: the scenario described below); its topology kind and params are replaced, its pinning kept "
                        "unless --pinned is given, and explicit followers.p0 of another length than "
                        "M becomes the same seeded box")
    p.add_argument("--followers", type=int, metavar="M",
                   help="number of followers M (default: the base's followers.count, 4 for the paper)")
    p.add_argument("--topologies", action="append", metavar="LIST",
                   help="comma-separated topologies, each optionally kind:key=value,key=value "
                        f"(default: {','.join(DEFAULT_TOPOLOGIES)}; valid: {', '.join(VALID_KINDS)})")
    p.add_argument("--pinned", metavar="RULE",
                   help="followers that hear the leader: first:K, evenly_spaced:K, highest_degree:K "
                        "or a list such as 1,5,9 (default: the base's, [1] for the paper)")
    p.add_argument("--seeds", type=int, default=1, metavar="K",
                   help="redraw the random graphs and initial states K times; the table shows the "
                        "median [min-max] (default 1)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a config key of every run, e.g. --set integration.scheme=implicit "
                        "(repeatable; value parsed as YAML)")
    p.add_argument("--out", default="out/compare", metavar="DIR",
                   help="where compare.csv, compare.json and the figures go (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    from .plots.style import add_figure_arguments

    add_figure_arguments(p)
    from .executors import add_executor_arguments

    add_executor_arguments(p, "runs")


def run_compare_cli(args) -> int:
    """``ti-encircle compare``: validate every run, run them, print the table, write the files."""
    from .plots.style import figure_options

    fig_opts = figure_options(args)
    specs = parse_topologies(args.topologies or [",".join(DEFAULT_TOPOLOGIES)])
    pinned = parse_pinned(args.pinned) if args.pinned is not None else None
    from .outpaths import check_output_dir

    check_output_dir(args.out, "--out", COMPARE_FILES)
    runs = build_runs(args.base, specs, args.followers, pinned, args.seeds, list(args.set or []))
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    from .executors import executor_from_args

    with executor_from_args(args) as executor:
        result = run_compare(runs, log=log, executor=executor)
    written = write_outputs(result, args.out, figures=not args.no_figures, **fig_opts)
    print(format_table(result))
    print(f"wrote {args.out}/: " + ", ".join(p.name for p in written))
    return 0
