"""What a run reports about imperfect communication (issue 13): the ``communication`` block of
``summary.json`` and its line in the printed summary.

Built from the configuration and the backend's packet counts (``links_delivered``,
``links_sent`` of the run's statistics, over the steps 0 .. n_steps - 1 and every live directed
link: the follower graph's both directions and the pinned followers' leader links).
"""

from __future__ import annotations

import numpy as np

__all__ = ["communication_summary", "summary_lines", "switching_block"]


def communication_summary(config, stats: dict) -> dict:
    """``{"communication": {...}}`` for ``summary.json``, or ``{}`` without the section.

    Parameters
    ----------
    config : ScenarioConfig
    stats : dict
        The run's statistics; ``links_delivered`` and ``links_sent`` are ints (one run) or (B,)
        arrays (an ensemble). Absent for a section whose imperfections are all zero (that run
        takes the perfect graph's path).

    Returns
    -------
    dict
        ``perfect`` (bool), ``noise_std`` ({p, v, a}, m, m/s, m/s^2), ``loss`` (the model and
        its parameters, or None), ``expected_delivered_fraction`` (1 - the stationary loss
        rate), ``delivered_fraction`` (measured; for an ensemble its mean, min and max over the
        members), ``packets`` ({delivered, sent}, summed over the members) and, with dropout,
        ``dropout``: per dropout time the followers that dropped, whether the remaining graph is
        connected and pinned, the followers cut off from the leader and lambda_min(H); per member
        for an ensemble, with the count of members where Assumption 2.1 broke.
    """
    comm = getattr(config, "communication", None)
    if comm is None:
        return {}
    std = comm.noise.levels() if comm.noise is not None else np.zeros(3)
    loss = comm.loss.model_dump(mode="json") if comm.loss is not None else None
    out = {
        "perfect": bool(comm.is_perfect()),
        "noise_std": dict(zip("pva", (float(v) for v in std))),
        "loss": loss,
        "expected_delivered_fraction": 1.0 - (comm.loss.stationary_loss() if comm.loss else 0.0),
    }
    if "links_sent" in stats:
        d = np.atleast_1d(np.asarray(stats["links_delivered"], np.float64))
        s = np.atleast_1d(np.asarray(stats["links_sent"], np.float64))
        frac = np.divide(d, s, out=np.ones_like(d), where=s > 0)
        out["delivered_fraction"] = (float(frac[0]) if frac.size == 1 else
                                     {"mean": float(frac.mean()), "min": float(frac.min()),
                                      "max": float(frac.max())})
        out["packets"] = {"delivered": int(d.sum()), "sent": int(s.sum())}
    else:
        out["delivered_fraction"] = 1.0
    drop = _dropout_block(config, comm, stats)
    if drop is not None:
        out["dropout"] = drop
    sw = switching_block(comm, stats) if "switching_log" in stats else None
    if sw is not None:
        out["switching"] = sw
    held = _assumption_held(out)
    if held is not None:
        out["assumption_2_1_held"] = held
    return {"communication": out}


def _assumption_held(out: dict):
    """``communication.assumption_2_1_held``: whether Assumption 2.1 held throughout (one run:
    a bool; an ensemble: the fraction of members in which it did), from the switching record
    (which includes the dropouts) or else the dropout report; None without either."""
    sw, drop = out.get("switching"), out.get("dropout")
    if sw is not None:
        return sw["assumption_2_1_held"] if "per_member" not in sw else (
            sw["members_assumption_2_1_held"] / sw["members"])
    if drop is not None:
        return drop["assumption_2_1_held"] if "per_member" not in drop else (
            1.0 - drop["members_assumption_2_1_broken"] / drop["members"])
    return None


def _member_switching(rec: dict) -> dict:
    ev = rec["events"]
    broken = next((e for e in ev if not e["connected"] or e["cut_off"]), None)
    n = max(rec["n_steps"], 1)
    out = {"assumption_2_1_held": broken is None,
           "fraction_of_time_held": rec["steps_held"] / n,
           "graph_changes": rec["changes"],
           "first_break": None if broken is None else {
               k: broken[k] for k in ("t", "connected", "components", "cut_off")},
           "events": ev}
    return out


def switching_block(comm, stats: dict) -> dict:
    """``communication.switching`` of ``summary.json`` from the backends' graph records
    (:class:`ti_encircle.features.switching.spec.GraphLogs`, the ``switching_log`` statistic).

    One run: ``kind`` and its parameters, ``assumption_2_1_held`` (throughout),
    ``fraction_of_time_held`` (of the steps 0 .. n - 1), ``graph_changes`` (switch steps at
    which the edge set changed), ``first_break``, ``events`` (each time the graph's state of
    Assumption 2.1 changed: ``t``, ``step``, ``connected``, ``components``, ``cut_off``,
    ``lambda_min_h``) and ``samples`` (at the recorded samples: ``connected``, ``components``,
    ``cut_off`` (count), ``lambda_min_h``). An ensemble: ``per_member`` (the same without
    ``samples``), ``members``, ``members_assumption_2_1_held`` and, per sample, the fraction of
    members whose graph was connected and pinned (``samples.fraction_held``) and the smallest
    lambda_min(H) (``samples.lambda_min_h_min``).
    """
    import json

    sw = comm.switching
    logs = [json.loads(str(v)) for v in np.atleast_1d(np.asarray(stats["switching_log"]))]
    head = {"kind": sw.kind}
    head.update({"radius": sw.radius, "every": sw.every} if sw.kind == "proximity" else
                {"dwell": sw.dwell, "graphs": [g.kind for g in sw.graphs]})
    if len(logs) == 1:
        return {**head, **_member_switching(logs[0]), "samples": logs[0]["samples"]}
    per = [_member_switching(r) for r in logs]
    conn = np.array([r["samples"]["connected"] for r in logs], np.float64)
    cut = np.array([r["samples"]["cut_off"] for r in logs], np.float64)
    lam = np.array([[np.nan if v is None else v for v in r["samples"]["lambda_min_h"]]
                    for r in logs], np.float64)
    ok = (conn > 0) & (cut == 0)
    frac = np.array([p["fraction_of_time_held"] for p in per])
    with np.errstate(all="ignore"):
        lmin = np.nanmin(lam, axis=0) if lam.size else lam
    return {**head, "members": len(logs),
            "members_assumption_2_1_held": int(sum(p["assumption_2_1_held"] for p in per)),
            "fraction_of_time_held": {"mean": float(frac.mean()), "min": float(frac.min()),
                                      "max": float(frac.max())},
            "samples": {"fraction_held": ok.mean(axis=0).tolist(),
                        "lambda_min_h_min": [None if not np.isfinite(v) else float(v)
                                             for v in np.atleast_1d(lmin)]},
            "per_member": per}


def _switching_lines(d: dict) -> list[str]:
    """The printed summary's switching lines."""
    what = (f"proximity R_c = {d['radius']:g} m every {d['every']} steps" if d["kind"] ==
            "proximity" else f"schedule of {len(d['graphs'])} graphs, dwell {d['dwell']:g} s")
    if "per_member" not in d:
        lines = [f"  switching: {what}; {d['graph_changes']} graph changes; Assumption 2.1 "
                 f"{'held throughout' if d['assumption_2_1_held'] else 'BROKEN'} (held "
                 f"{100 * d['fraction_of_time_held']:.1f} % of the time)"]
        for e in d["events"][:12]:
            state = ("connected and pinned" if e["connected"] and not e["cut_off"] else
                     ("DISCONNECTED" if not e["connected"] else "connected")
                     + f", {e['components']} components"
                     + (f"; cut off from the leader: {', '.join(map(str, e['cut_off'][:10]))}"
                        + (" ..." if len(e["cut_off"]) > 10 else "") if e["cut_off"] else ""))
            lines.append(f"    t = {e['t']:g} s: graph {state} (lambda_min(H) = "
                         f"{e['lambda_min_h']:.4g})")
        if len(d["events"]) > 12:
            lines.append(f"    ... {len(d['events']) - 12} more changes (summary.json)")
        return lines
    f = d["fraction_of_time_held"]
    return [f"  switching: {what}; Assumption 2.1 held throughout in "
            f"{d['members_assumption_2_1_held']} of {d['members']} members; held "
            f"{100 * f['mean']:.1f} % of the time on average ({100 * f['min']:.1f} .. "
            f"{100 * f['max']:.1f} %)"]


def flying_at_end(config, n_steps: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A single run's agents still flying after ``n_steps`` and their slot offsets
    (:meth:`ti_encircle.features.dropout.spec.DropoutSpec.flying_at`); None without dropout."""
    from ..dropout.spec import dropout_spec

    integ = config.integration
    spec = dropout_spec(getattr(config, "communication", None), int(config.followers.count),
                        float(integ.dt), float(integ.t_final))
    return None if spec is None else spec.flying_at(0, int(n_steps))


def flying_by_sample(config, t, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
    """A single run's agents still flying at each recorded time and their slot offsets then.

    Returns
    -------
    (numpy.ndarray of bool, numpy.ndarray) or None
        ``active`` and ``offsets`` (rad, relative to the leader's slot), shape (R, N) each, from
        :meth:`ti_encircle.features.dropout.spec.DropoutSpec.flying_at`; None without dropout.
    """
    from ..dropout.spec import dropout_spec

    integ = config.integration
    spec = dropout_spec(getattr(config, "communication", None), int(config.followers.count),
                        float(integ.dt), float(integ.t_final))
    if spec is None:
        return None
    steps = np.rint(np.asarray(t, np.float64) / float(dt)).astype(np.int64)  # (R,) sample steps
    drops = spec.drop_steps([0])[0]  # (N,)
    # the agents still flying change only at a dropout: one lookup per stretch of samples
    key = drops[None, :] > steps[:, None]  # (R, N)
    active = np.empty_like(key)
    offsets = np.empty(key.shape, np.float64)
    starts = np.flatnonzero(np.r_[True, np.any(key[1:] != key[:-1], axis=1)])
    for a, b in zip(starts, np.r_[starts[1:], len(steps)]):
        active[a:b], offsets[a:b] = spec.flying_at(0, int(steps[a]))
    return active, offsets


def _dropout_block(config, comm, stats: dict) -> dict | None:
    """``communication.dropout`` of ``summary.json``: the dropouts and what is left of
    Assumption 2.1 after each (:func:`ti_encircle.features.dropout.spec.dropout_report`)."""
    from ..dropout.spec import dropout_report, dropout_spec, graph_edges
    from ...topology.matrix import build_topology

    integ = config.integration
    spec = dropout_spec(comm, int(config.followers.count), float(integ.dt), float(integ.t_final))
    if spec is None:
        return None
    n = np.atleast_1d(np.asarray(stats.get("links_sent", 0))).size
    top = build_topology(config)
    reports = dropout_report(spec, graph_edges(top.indptr, top.indices), top.a0, range(n))
    members = []
    for rep in reports:
        broken = next((e for e in rep if not (e["connected"] and e["pinned"])), None)
        members.append({
            "dropped": sum(len(e["followers"]) for e in rep),
            "assumption_2_1_held": broken is None,
            "first_break": None if broken is None else {
                "t": broken["t"], "connected": broken["connected"],
                "cut_off": broken["cut_off"], "components": broken["components"]},
            "events": rep})
    block = {"slots": "reassigned evenly" if spec.reassign else "kept",
             "form": "random" if spec.rate > 0 else "list"}
    if spec.rate > 0:
        block.update(rate=spec.rate, seed=spec.seed)
    if n == 1:
        block.update(members[0])
    else:
        counts = np.array([m["dropped"] for m in members], np.float64)
        block.update(members=n, dropped={"mean": float(counts.mean()), "min": int(counts.min()),
                                         "max": int(counts.max())},
                     members_assumption_2_1_broken=sum(not m["assumption_2_1_held"]
                                                       for m in members),
                     per_member=members)
    return block


def _dropout_lines(d: dict) -> list[str]:
    """The printed summary's dropout lines."""
    slots = f"the remaining followers' slots {d['slots']}"
    if "per_member" not in d:
        lines = [f"  dropout: {d['dropped']} follower(s) dropped; {slots}"]
        for e in d["events"]:
            who = ", ".join(str(f) for f in e["followers"])
            state = ("graph connected and pinned" if e["connected"] and e["pinned"] else
                     ("graph DISCONNECTED" if not e["connected"] else "graph connected")
                     + (f"; followers cut off from the leader: "
                        f"{', '.join(str(f) for f in e['cut_off'])}" if e["cut_off"] else ""))
            lines.append(f"    t = {e['t']:g} s: follower {who} dropped, {e['remaining']} left, "
                         f"{state} (lambda_min(H) = {e['lambda_min_h']:.4g})")
        return lines
    first = [m["first_break"]["t"] for m in d["per_member"] if m["first_break"] is not None]
    dr = d["dropped"]
    return [f"  dropout: {dr['mean']:g} followers dropped per member ({dr['min']} .. {dr['max']})"
            f"; Assumption 2.1 broken in {d['members_assumption_2_1_broken']} of {d['members']} "
            f"members" + (f" (first at t = {min(first):g} s)" if first else "") + f"; {slots}"]


def summary_lines(summary: dict) -> list[str]:
    """The printed summary's communication line ([] without the section)."""
    c = summary.get("communication")
    if not c:
        return []
    if c["perfect"]:
        return ["  communication: every imperfection zero (the perfect graph)"]
    std = c["noise_std"]
    loss = c["loss"]
    frac = c["delivered_fraction"]
    got = f"{frac:.4f}" if isinstance(frac, float) else (
        f"{frac['mean']:.4f} (members {frac['min']:.4f} .. {frac['max']:.4f})")
    return [f"  communication: noise sigma p/v/a = {std['p']:g}/{std['v']:g}/{std['a']:g}, "
            f"loss {loss['model'] if loss else 'none'}; delivered {got} of the packets "
            f"(expected {c['expected_delivered_fraction']:.4f})"] + (
        _dropout_lines(c["dropout"]) if "dropout" in c else []) + (
        _switching_lines(c["switching"]) if "switching" in c else [])
