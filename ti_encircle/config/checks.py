"""Cross-field checks of a scenario: list lengths against M, Assumption 2.1 (connected graph, a
pinned follower), the Hurwitz condition of Theorem 4.1, whole numbers of steps, precision and
backend, the memory estimate. Each returns ``"yaml.path: message"`` strings; none raises.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import ValidationError

from ..core.messages import number
from ..core.theory import hurwitz_reason
from ..topology import cached_edges, check_pinned, connectivity_error, resolve_params
from ..features.proximity.config import collision_errors, measures_proximity
from .fields import GainLevels
from ..features.target_input.config import knot_errors
from ..features.linear_law.config import law_errors
from .run import EnsembleConfig, IntegrationConfig
from .scenario import ControllerConfig, FollowersConfig, TopologyConfig, params_errors

__all__ = ["MAX_STEPS", "cross_checks", "memory_check"]


def _gain_errors(path: str, gain, m: int) -> list[str]:
    if isinstance(gain, GainLevels):
        return [e for lv in ("p", "v", "a") for e in _gain_errors(f"{path}.{lv}", getattr(gain, lv), m)]
    if isinstance(gain, list) and len(gain) != m:
        return [f"{path}: {len(gain)} values given, need one per follower ({m}) or a single number"]
    return []


def _check_followers(f: FollowersConfig) -> list[str]:
    errs, m = [], f.count
    if f.p0 is not None and f.init is not None:
        errs.append("followers: give either p0 (explicit positions) or init (a random layout), "
                    "not both")
    elif f.p0 is None and f.init is None:
        errs.append("followers: give p0 (one [x, y] per follower) or init (a random layout, "
                    "e.g. {distribution: uniform_box})")
    if f.p0 is not None and len(f.p0) != m:
        errs.append(f"followers.p0: {len(f.p0)} positions given for followers.count = {m}; "
                    "give exactly one [x, y] per follower, or a seeded layout instead: "
                    "followers.p0=null plus followers.init, e.g. --set followers.p0=null --set "
                    "'followers.init={distribution: uniform_disk, radius: 20, seed: 1}'")
    for name in ("v0", "a0"):
        v = getattr(f, name)
        if v and isinstance(v[0], list) and len(v) != m:
            errs.append(f"followers.{name}: {len(v)} vectors given for followers.count = {m}; "
                        "give one [x, y] for all or one per follower")
    if f.init is not None:
        ini, given = f.init, f.init.model_fields_set
        for i, (lo, hi) in enumerate(ini.box):
            if not lo < hi:
                errs.append(f"followers.init.box[{i}]: needs min < max, got [{lo:g}, {hi:g}]")
            elif not math.isfinite(hi - lo):
                errs.append(f"followers.init.box[{i}]: the width max - min of [{lo:g}, {hi:g}] "
                            "overflows; use a box within about +-1e307 m")
        if ini.distribution == "uniform_box" and given & {"radius", "center"}:
            errs.append("followers.init: radius/center are not used by distribution uniform_box "
                        "(it uses box); remove them")
        if ini.distribution != "uniform_box" and "box" in given:
            errs.append(f"followers.init.box: only used by distribution uniform_box (distribution "
                        f"is {ini.distribution}); remove it or use radius and center")
        # values, not keys given: to_dict writes the defaults back
        grid_keys = {k for k in ("spacing", "jitter") if getattr(ini, k) is not None} | (
            {"hole"} if ini.hole > 0 else set())
        if ini.distribution == "jittered_grid":
            if ini.spacing is None:
                errs.append("followers.init.spacing: distribution jittered_grid needs the grid's "
                            "pitch in m, e.g. spacing: 0.6 (no two followers closer than "
                            "spacing - 2 jitter)")
            elif ini.jitter is not None and not 2.0 * ini.jitter < ini.spacing:
                errs.append(f"followers.init.jitter: {ini.jitter:g} m is not below half the "
                            f"spacing ({ini.spacing:g} m): neighbouring followers could start "
                            "together; give jitter < spacing / 2")
            if "radius" in given:
                errs.append("followers.init.radius: not used by distribution jittered_grid (its "
                            "size follows from count and spacing); remove it")
        elif grid_keys:
            errs.append(f"followers.init.{sorted(grid_keys)[0]}: only used by distribution "
                        f"jittered_grid (distribution is {ini.distribution}); remove it")
    return errs


def _check_controller(c: ControllerConfig, n: int) -> list[str]:
    errs = []
    for name in ("k1", "k2", "k3", "sigma"):
        v = getattr(c, name)
        if isinstance(v, list) and len(v) != n:
            errs.append(f"controller.{name}: {len(v)} values given, need one per agent "
                        f"(N = {n}: leader first, then {n - 1} followers) or a single number")
    if errs:
        return errs
    if c.leader_feedforward and c.omega != 0.0:
        return ["controller.leader_feedforward: not available with a rotating ring (controller.omega "
                f"= {c.omega:g}): the followers would need the slot's clock for the leader's errors; "
                "set controller.omega: 0 or controller.leader_feedforward: false"]
    ks = [c.k1, c.k2, c.k3]
    if not any(isinstance(k, list) for k in ks):
        reason = hurwitz_reason(*ks)
        return [f"controller: {reason}"] if reason else []
    rows = [[k[i] if isinstance(k, list) else k for k in ks] for i in range(n)]
    bad = [(i, r) for i, r in ((i, hurwitz_reason(*row)) for i, row in enumerate(rows)) if r]
    errs = [f"controller: agent {i} ({'leader' if i == 0 else f'follower {i}'}): {r}"
            for i, r in bad[:5]]
    if len(bad) > 5:
        errs.append(f"controller: ... and {len(bad) - 5} more agents with non-Hurwitz gains")
    return errs


def _check_topology(t: TopologyConfig, m: int, build: bool = True) -> list[str]:
    """The topology section for M followers: edges, params, pinning and (Assumption 2.1)
    connectivity. ``build=False`` (refused by the memory estimate) builds nothing of M's size.
    ``t`` is not modified; the graph built for the connectivity check stays in
    :func:`ti_encircle.topology.cached_edges` for :func:`~ti_encircle.topology.build_topology`."""
    errs = []
    if t.kind == "edges" and t.edges is None:
        errs.append("topology.edges: required for kind 'edges'; give a list of [i, j] follower "
                    "pairs, e.g. [[1, 2], [2, 3]]")
    if t.kind != "edges" and t.edges is not None:
        errs.append(f"topology.edges: only used by kind 'edges' (kind is {t.kind!r}); remove it or "
                    "set kind: edges")
    for n, (i, j) in enumerate(t.edges or []):
        for x in (i, j):
            if not 1 <= x <= m:
                errs.append(f"topology.edges[{n}]: follower {x} does not exist ({m} followers)")
        if i == j:
            errs.append(f"topology.edges[{n}]: self loop [{i}, {j}]; the follower graph has no "
                        "self loops (a_ii = 0)")
    try:
        given = t.given_params()
    except ValidationError as exc:
        errs += params_errors(exc, t.kind)
        given = None
    if not build:
        return errs
    params: dict = {}
    if given is not None:
        params, bad = resolve_params(t.kind, m, given)
        errs += bad
    errs += check_pinned(t.pinned, m)
    if not errs:  # Assumption 2.1: connected follower graph (pinning checked above)
        edges, _ = cached_edges(t.kind, m, params, t.edges)
        msg = connectivity_error(m, edges, t.kind, params)
        if msg:
            errs.append(msg)
    return errs


#: Most outer steps of a run: t_final / dt must stay below 2^53 (exact in float64).
MAX_STEPS = 2**53


def _check_integration(g: IntegrationConfig) -> list[str]:
    errs = []
    ratio = g.t_final / g.dt
    if g.dt > g.t_final:
        errs.append(f"integration.dt: {g.dt:g} s exceeds t_final = {g.t_final:g} s")
    elif not ratio <= MAX_STEPS:
        errs.append(f"integration.t_final: t_final/dt = {number(ratio)} steps (t_final = "
                    f"{g.t_final:g} s, dt = {g.dt:g} s) is past the limit of {number(MAX_STEPS)} "
                    "steps; use a shorter t_final or a larger dt")
    # a whole number of steps, up to float64 rounding of t_final/dt (a few ulps of the ratio)
    elif abs(ratio - round(ratio)) > max(1e-9, 64 * 2.0**-52 * ratio):
        k = max(1, round(ratio))
        errs.append(f"integration.t_final: {g.t_final:.12g} s is not a whole number of steps of "
                    f"dt = {g.dt:g} s ({ratio:.6f} steps); choose t_final = k*dt, e.g. "
                    f"{k * g.dt:.12g}")
    if g.dt * g.record_interval > g.t_final:
        errs.append(f"integration.record_interval: dt*record_interval = {g.dt * g.record_interval:g}"
                    f" s exceeds t_final = {g.t_final:g} s; nothing would be recorded between the "
                    "first and last step")
    return errs


def _check_precision_arch(g: IntegrationConfig) -> list[str]:
    """``integration.precision`` and ``integration.arch`` against the scheme and backend."""
    errs = []
    if g.precision == "f32" and g.scheme == "sampled":
        errs.append("integration.precision: f32 is available for the explicit scheme only (the "
                    "sampled scheme's kernels are float64); use precision f64, or set "
                    "integration.scheme: explicit")
    elif g.precision == "f32" and g.scheme in ("implicit", "auto"):
        picked = " (scheme auto may pick it)" if g.scheme == "auto" else ""
        errs.append("integration.precision: f32 is available for the explicit scheme only (the "
                    f"implicit solve{picked} stops at changes below implicit_tol = "
                    f"{g.implicit_tol:g}, far below float32's resolution); use precision f64, or "
                    "set integration.scheme: explicit")
    if g.backend == "numpy":
        if g.precision == "f32":
            errs.append("integration.precision: the numpy reference runs in float64 only; use "
                        "precision f64 or backend taichi")
        if g.arch != "cpu":
            errs.append(f"integration.arch: '{g.arch}' applies to the taichi backend; the numpy "
                        "reference runs on the CPU (use arch cpu or backend taichi)")
    return errs


def _check_ensemble(e: EnsembleConfig | None, f: FollowersConfig | None = None) -> list[str]:
    if e is None:
        return []
    errs = []
    if e.perturb.follower_layout and f is not None and f.init is None:
        errs.append("ensemble.perturb.follower_layout: each member redraws followers.init, and "
                    "this scenario lists followers.p0; give followers.init (e.g. {distribution: "
                    "jittered_grid, spacing: 0.6, seed: 1}) or use perturb.follower_offset")
    oe = e.perturb.observer_error
    if oe is not None and (len(oe) != 2 or oe[0] > oe[1]):
        errs.append(f"ensemble.perturb.observer_error: give [lo, hi] with 0 < lo <= hi (m), got {oe}")
    return errs


def memory_check(sec: dict[str, Any]) -> str | None:
    """The memory estimate's refusal (see :mod:`ti_encircle.problem.memory`), before anything is built."""
    from ..problem.memory import estimate_memory, memory_error

    f, t, g = sec.get("followers"), sec.get("topology"), sec.get("integration")
    if f is None or t is None or g is None or not g.t_final / g.dt <= MAX_STEPS:
        return None
    ens, lim = sec.get("ensemble"), sec.get("limits")
    t, where = _largest_graph(sec, f, t)  # a switching schedule builds each of its graphs in turn
    est = estimate_memory(f.count, t.kind, t.params, t.edges, n_steps=round(g.t_final / g.dt),
                          record_interval=g.record_interval,
                          batch=ens.size if ens is not None else 1, backend=g.backend,
                          scheme=g.scheme, solver=g.implicit_solver,
                          observer_components=getattr(sec.get("output"), "observer_components", False),
                          comm_per_member=_comm_bytes(sec, f, t, g),  # issue 13
                          proximity=measures_proximity(sec.get("vehicle"), sec.get("safety")))
    msg = memory_error(est, lim.max_memory if lim is not None else None)
    if msg and where and msg.startswith("topology."):
        msg = where + msg[len("topology"):]
    elif msg and where and msg.startswith("communication.delay:") and not sec["communication"].delay:
        msg = f"{where}.kind" + msg[len("communication.delay"):]  # no delay: the graph's links
    return msg


def _largest_graph(sec: dict[str, Any], f, t):
    """The topology section, or the graph of a ``communication.switching`` schedule with the most
    edges (each is built and checked in full, one after the other, before the run)."""
    from ..problem.memory import estimate_edges
    from ..features.communication.config import ScheduleSwitching

    comm = sec.get("communication")
    sw = getattr(comm, "switching", None)
    if not isinstance(sw, ScheduleSwitching):
        return t, None
    graphs = [t, *sw.graphs]
    i = max(range(len(graphs)), key=lambda i: estimate_edges(graphs[i].kind, f.count,
                                                             graphs[i].params, graphs[i].edges))
    return graphs[i], (None if i == 0 else f"communication.switching.graphs[{i - 1}]")


def _comm_bytes(sec: dict[str, Any], f, t, g) -> float:
    """Bytes per member of the communication arrays (issue 13)."""
    from ..features.communication.spec import comm_memory_per_member
    from ..problem.memory import estimate_edges

    comm = sec.get("communication")
    if comm is None:
        return 0.0
    return comm_memory_per_member(comm, f.count, estimate_edges(t.kind, f.count, t.params, t.edges),
                                  g.dt)


def cross_checks(sec: dict[str, Any], build: bool = True) -> list[str]:
    """Every check across fields and sections, as ``"yaml.path: message"`` strings.

    Parameters
    ----------
    sec : dict
        The sections that passed the schema, by name (a missing section is not checked).
    build : bool
        False where the memory estimate refused the run: nothing of M's size is built.

    Returns
    -------
    list of str
    """
    errs = []
    f = sec.get("followers")
    if f is not None:
        errs += _check_followers(f)
        m = f.count
        if "observers" in sec:
            o = sec["observers"]
            for path, g in (("observers.target.alpha", o.target.alpha),
                            ("observers.target.beta", o.target.beta),
                            ("observers.leader.gamma", o.leader.gamma),
                            ("observers.leader.kappa", o.leader.kappa)):
                errs += _gain_errors(path, g, m)
        if "controller" in sec:
            errs += _check_controller(sec["controller"], m + 1)
            errs += law_errors(sec["controller"], sec.get("model"))  # issue 30
            errs += collision_errors(sec, m + 1)  # vehicle, safety, controller.l (issue #11)
        if "topology" in sec:
            errs += _check_topology(sec["topology"], m, build)
    if "integration" in sec:
        errs += _check_integration(sec["integration"])
        mt = sec.get("metrics")
        if mt is not None and mt.min_dwell != "auto" and mt.min_dwell >= sec["integration"].t_final:
            errs.append(f"metrics.min_dwell: {mt.min_dwell:g} s is not shorter than integration.t_final"
                        f" = {sec['integration'].t_final:g} s, so nothing could count as settled; "
                        "use a shorter dwell (or auto: 10 % of t_final)")
        errs += _check_precision_arch(sec["integration"])
    errs += _check_ensemble(sec.get("ensemble"), sec.get("followers"))
    if sec.get("target") is not None:
        errs += knot_errors(sec["target"])  # target.input.piecewise (docs/maneuver.md)
    if sec.get("communication") is not None and "integration" in sec and f is not None:
        from ..features.communication.config import check_communication  # issue 13

        g = sec["integration"]
        errs += check_communication(sec["communication"], dt=g.dt, t_final=g.t_final,
                                    n_followers=f.count, scheme=g.scheme, build=build)
    errs += _check_slots(sec.get("controller"), sec.get("communication"))
    return errs


def _check_slots(ctl, comm) -> list[str]:
    """``controller.slots: {assign: bearing}`` with a dropout: refused (the dropout's slots and its
    reassignment go by index)."""
    slots = getattr(ctl, "slots", None)
    if slots is None or slots.assign != "bearing" or getattr(comm, "dropout", None) is None:
        return []
    return ["controller.slots.assign: bearing cannot be combined with communication.dropout (a "
            "dropout keeps or reassigns the slots by follower index); use assign: index with a "
            "dropout, or remove communication.dropout"]
