"""Whether a scenario with vehicles can encircle without collisions at all: the feasibility checks
(docs/collisions.md, "Feasibility checks").

Each check returns warnings in the house form ``"yaml.path: what, where; what to do"``:

* :func:`ring_warnings` (from the configuration alone; :func:`.config.check_collision_config`, so
  ``validate`` and a run's ``summary.json`` list them): neighbouring slots closer than two
  vehicle radii (``controller.l``); slots inside the target's safety disk, ``l <= d_s + rho``
  where the target repels (``safety.avoid_target``), or, without avoidance, slots touching the
  target (``l <= 2 rho``).
* :func:`start_warnings` (where the start is known: ``validate`` builds it from the
  configuration, a run reads its own first record, each ensemble member its own): pairs already
  closer than two vehicle radii at t = 0, counted (a k-d tree: cheap at 10^6 agents).
* :func:`braking_notes` (a note, ``validate`` prints it and ``summary.json``'s ``feasibility``
  keeps it): with avoidance, the braking margin ``d_s - 2 rho`` against the distance a head-on
  pair at the run's peak-speed bound needs to stop (:func:`peak_speed_bound`,
  :func:`braking_distance`).

Units: m, m/s, m/s^2, s. Nothing here imports the problem or the backends (the configuration
reads this module).
"""

from __future__ import annotations

import math

import numpy as np

from ...core.messages import number

__all__ = ["slot_gap_warnings", "ring_warnings", "start_contacts", "decay_gain",
           "peak_speed_bound", "braking_distance", "start_warnings", "braking_notes",
           "start_report"]

#: :func:`start_contacts` lists the pairs in contact up to this many (to find the closest), and
#: queries every agent's nearest neighbour beyond.
MAX_LISTED_PAIRS = 10_000_000
#: The horizon of :func:`decay_gain`, in time constants of the slowest mode of (22).
DECAY_HORIZON = 40.0


def slot_gap_warnings(l_m: float, n_agents: int, rho: float, gap: float) -> list[str]:
    """``controller.l``: neighbouring slots (``gap`` = 2 l sin(pi / N) apart, m) closer than two
    vehicle radii (2 rho): the vehicles cannot all hold their slots without touching."""
    if gap >= 2.0 * rho:
        return []
    need = 2.0 * rho * math.pi / n_agents / math.sin(math.pi / n_agents)
    return [
        f"controller.l: neighbouring slots are {number(gap)} m apart (l = {number(l_m)} m, "
        f"N = {n_agents} agents on the ring), closer than two vehicle radii (2 x "
        f"vehicle.radius = {number(2.0 * rho)} m): the vehicles cannot all hold their slots "
        f"without touching; use controller.l: {{slot_spacing: {number(4.0 * rho)}}} "
        f"(l = {number(n_agents * 4.0 * rho / (2.0 * math.pi))} m), or at least "
        f"{{slot_spacing: {number(need)}}}"]


def ring_warnings(l_m: float, n_agents: int, rho: float, safety) -> list[str]:
    """The ring against the target (the target is an obstacle of radius rho, a vehicle's).

    Parameters
    ----------
    l_m : float
        The ring radius l, m.
    n_agents : int
        N, leader included.
    rho : float
        ``vehicle.radius``, m.
    safety : SafetyConfig or None
        ``safety`` (None: no avoidance).

    Returns
    -------
    list of str
        With ``safety.avoid_target``: ``l <= d_s + rho`` (the target pushes every agent on its slot,
        so the formation is never reached, or, for l well inside d_s, the agents are pushed off
        the ring). Without ``safety``: ``l <= 2 rho`` (an agent on its slot touches the target).
    """
    if safety is not None:
        if not safety.avoid_target:
            return []
        edge = float(safety.radius) + rho
        if l_m > edge:
            return []
        return [
            f"controller.l: the slots lie l = {number(l_m)} m from the target, inside its safety "
            f"disk (safety.radius + vehicle.radius = {number(safety.radius)} + {number(rho)} = "
            f"{number(edge)} m, safety.avoid_target): the target pushes every agent on its slot, "
            f"so the ring cannot be held; use controller.l > {number(edge)} (e.g. controller.l: "
            f"{{slot_spacing: {number(max(1.05 * 2.0 * math.pi * edge / n_agents, 4.0 * rho))}}}"
            f"), a smaller "
            f"safety.radius, or safety.avoid_target: false"]
    if l_m > 2.0 * rho:
        return []
    return [
        f"controller.l: the slots lie l = {number(l_m)} m from the target, within two vehicle "
        f"radii of it ({number(2.0 * rho)} m, the target counted as a vehicle): every agent on "
        f"its slot touches the target; use controller.l > {number(2.0 * rho)}"]


def start_contacts(positions, target, collision_distance: float,
                   include_target: bool = True) -> tuple[int, float, tuple[int, int]]:
    """The pairs closer than ``collision_distance`` at t = 0.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        The agents' start, m (row 0 the leader).
    target : array_like, shape (>= 2,)
        The target's start, m.
    collision_distance : float
        2 rho, m; pairs strictly closer count.
    include_target : bool
        Whether the target counts (as agent index N).

    Returns
    -------
    count : int
        Pairs strictly closer than ``collision_distance`` (agent pairs and, with the target,
        agent-target pairs).
    closest : float
        The closest such pair's distance, m (inf where none).
    pair : (int, int)
        Its agents (j = N: the target); (-1, -1) where none.
    """
    from scipy.spatial import cKDTree

    p = np.asarray(positions, dtype=np.float64)[:, :2]
    n = p.shape[0]
    r = float(np.nextafter(collision_distance, 0.0))  # d <= r  <=>  d < collision_distance
    tree = cKDTree(p, balanced_tree=False, compact_nodes=False)  # a quicker build
    count = int((tree.count_neighbors(tree, r) - n) // 2) if n > 1 else 0
    best, pair = math.inf, (-1, -1)
    if 0 < count <= MAX_LISTED_PAIRS:  # the pairs themselves (memory bounded by the count)
        pairs = tree.query_pairs(r, output_type="ndarray")
        d = np.hypot(*(p[pairs[:, 0]] - p[pairs[:, 1]]).T)
        k = int(np.argmin(d))
        best, pair = float(d[k]), (int(pairs[k].min()), int(pairs[k].max()))
    elif count:  # a start packed too densely to list its pairs: each agent's nearest neighbour
        d, j = tree.query(p, k=2)
        i = int(np.argmin(d[:, 1]))
        best, pair = float(d[i, 1]), (min(i, int(j[i, 1])), max(i, int(j[i, 1])))
    if include_target:
        dt = np.hypot(*(p - np.asarray(target, dtype=np.float64)[None, :2]).T)
        near = dt < collision_distance
        count += int(near.sum())
        if near.any() and float(dt.min()) < best:
            best, pair = float(dt.min()), (int(np.argmin(dt)), n)
    return count, best, pair


def decay_gain(k1: float, k2: float, k3: float) -> float:
    """``max_t |v(t)| / |p(0)|`` of the error dynamics on the sliding surface, (22):
    ``e_a' = -k3 e_a - k2 e_v - k1 e_p`` from ``(e_p, e_v, e_a) = (1, 0, 0)``, 1/s (the largest
    speed error a unit position error drives). Computed on a grid of 4,000 steps over
    :data:`DECAY_HORIZON` time constants of the slowest mode."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k1, -k2, -k3]])
    slow = float(np.min(np.abs(np.linalg.eigvals(a).real)))
    if not slow > 0.0:
        return math.inf
    from scipy.linalg import expm

    step = expm(a * (DECAY_HORIZON / slow / 4000))
    e = np.array([1.0, 0.0, 0.0])
    peak = 0.0
    for _ in range(4000):
        e = step @ e
        peak = max(peak, abs(float(e[1])))
    return peak


def peak_speed_bound(cfg, positions, target, slot_of=None) -> tuple[float, float]:
    """The run's peak-speed bound, m/s, and the largest start-to-slot distance it is taken from, m.

    ``v_bar = |v_T(0)| + |omega| l + g max_i D_i``: the target's initial speed, the ring's own
    speed where it turns, and g (:func:`decay_gain`, the worst over the agents' k1, k2, k3) times
    the largest distance D_i from an agent's start to its slot at t = 0 (the assigned slots:
    ``slot_of``, else slot i). It is the peak of (22) for agents that start on their sliding
    surfaces with exact observers (s_i(0) = 0: at rest, the integral of (20) at 0); the
    observers' transient, the reaching phase and the target's input add to it, so it is an
    estimate, not a guarantee (docs/collisions.md).
    """
    from ...problem.slots import slot_offsets

    ctl = cfg.controller
    p = np.asarray(positions, dtype=np.float64)[:, :2]
    n = p.shape[0]
    tg = np.asarray(target, dtype=np.float64)
    off = (2 * math.pi * np.arange(n) / n if slot_of is None else slot_offsets(slot_of, n))
    ang = float(ctl.theta0) + off
    slots = tg[None, :2] + float(ctl.l) * np.column_stack([np.cos(ang), np.sin(ang)])
    d_max = float(np.max(np.hypot(*(p - slots).T)))
    gains = np.column_stack([np.broadcast_to(np.asarray(getattr(ctl, k), dtype=np.float64), (n,))
                             for k in ("k1", "k2", "k3")])
    g = max(decay_gain(*row) for row in np.unique(gains, axis=0))
    v_t = float(np.hypot(*np.asarray(cfg.target.v0, dtype=np.float64)))
    return v_t + abs(float(getattr(ctl, "omega", 0.0))) * float(ctl.l) + g * d_max, d_max


def braking_distance(v_bar: float, a_max: float, r: float) -> float:
    """The closing distance a head-on pair at ``v_bar`` each (closing at 2 v_bar) covers before it
    stops, m, when both brake at ``a_max`` from the first instant and the actuator (1) follows
    with its lag 1 / r: ``(2 v_bar)^2 / (2 (2 a_max)) + 2 v_bar / r = v_bar^2 / a_max + 2 v_bar / r``.
    A necessary margin: the push reaches ``a_max`` only near contact."""
    return v_bar * v_bar / a_max + 2.0 * v_bar / r


def start_report(cfg, spec, positions, target, slot_of=None,
                 recorded_speed: float | None = None) -> dict | None:
    """The start's feasibility numbers (``summary.json``: ``feasibility``), None where the run
    measures no proximity (``spec`` None: no ``vehicle`` and no ``safety`` section).

    Parameters
    ----------
    cfg : ScenarioConfig
    spec : ProximitySpec or None
        :func:`.config.proximity_spec` of ``cfg``.
    positions : array_like, shape (N, 2)
        The agents' start, m (row 0 the leader).
    target : array_like, shape (>= 2,)
        The target's start, m.
    slot_of : array_like of int, shape (N,), optional
        The agents' slots (``controller.slots: bearing``); default slot i.
    recorded_speed : float, optional
        A run's largest recorded speed relative to the target, m/s: the braking check then takes
        the larger of it and the bound (:func:`peak_speed_bound`).

    Returns
    -------
    dict or None
        ``start_pairs_in_contact`` (int), ``start_closest`` (m, None: none in contact),
        ``peak_speed_bound`` (m/s), ``max_start_to_slot`` (m), for a run
        ``recorded_peak_speed`` (m/s), and with ``safety`` ``braking_margin`` (``d_s - 2 rho``,
        m), ``braking_speed`` (m/s: the bound, or the recorded peak where larger),
        ``braking_distance`` (m, :func:`braking_distance` at ``braking_speed``) and
        ``braking_notes`` (:func:`braking_notes`: [] where the margin holds).
    """
    if spec is None:
        return None
    count, best, _ = start_contacts(positions, target, spec.collision_distance,
                                    spec.include_target)
    v_bar, d_max = peak_speed_bound(cfg, positions, target, slot_of)
    out = {"start_pairs_in_contact": count,
           "start_closest": best if math.isfinite(best) else None,
           "peak_speed_bound": v_bar, "max_start_to_slot": d_max}
    if recorded_speed is not None:  # NaN (a run that blew up): None
        recorded_speed = float(recorded_speed) if math.isfinite(recorded_speed) else None
        out["recorded_peak_speed"] = recorded_speed
    if spec.avoid:
        v = max(v_bar, recorded_speed) if recorded_speed is not None else v_bar
        out["braking_margin"] = spec.safety_radius - spec.collision_distance
        out["braking_speed"] = v
        out["braking_distance"] = braking_distance(v, spec.max_accel, float(cfg.model.r))
        out["braking_notes"] = braking_notes(cfg, spec, out)
    return out


def start_warnings(cfg, spec, positions, target, slot_of=None, where: str = "",
                   report: dict | None = None) -> list[str]:
    """The warnings of a start (:func:`start_report`, or its ``report`` where computed): pairs
    already in contact at t = 0. ``where`` names the start in the message (e.g.
    ``" of member 3"``)."""
    rep = report if report is not None else start_report(cfg, spec, positions, target, slot_of)
    if rep is None:
        return []
    spec_rho = 0.5 * float(spec.collision_distance)
    path = "followers.p0" if cfg.followers.p0 is not None else "followers.init"
    out = []
    count = rep["start_pairs_in_contact"]
    if count:
        out.append(
            f"{path}: the start{where} has {count} {'pair' if count == 1 else 'pairs'} already "
            f"closer than two vehicle radii ({number(2 * spec_rho)} m; closest "
            f"{number(rep['start_closest'])} m), so the run counts collisions from t = 0 whatever "
            f"the control does; start collision-free, e.g. followers.init: {{distribution: "
            f"jittered_grid, spacing: {number(4 * spec_rho)}}} (no two followers closer than "
            f"spacing - 2 jitter), or use a smaller vehicle.radius")
    return out


def braking_notes(cfg, spec, report: dict | None, where: str = "") -> list[str]:
    """The note of a braking margin below the braking distance (:func:`start_report`'s
    ``braking_*``), where the run avoids (``safety``); [] otherwise.

    A note, not a warning: the distance is a head-on pair's at the run's peak speed, a worst case
    that collision-free runs exceed (``configs/avoidance.yaml``: margin 0.3 m against 2.06 m at
    3.8 m/s, and no collision in 60 s: its peak speed is reached while the swarm moves in
    formation, with small closing speeds; docs/collisions.md)."""
    rep = report
    if rep is None or spec is None:
        return []
    spec_rho = 0.5 * float(spec.collision_distance)
    out = []
    if "braking_margin" in rep and rep["braking_distance"] > rep["braking_margin"]:
        margin, need, v_bar = rep["braking_margin"], rep["braking_distance"], rep["braking_speed"]
        a_max, r = float(cfg.safety.cap), float(cfg.model.r)
        fix = (f"safety.max_accel >= {number(v_bar * v_bar / (margin - 2 * v_bar / r))} m/s^2, "
               if margin > 2 * v_bar / r else "")
        speed = (f"peak-speed bound from the start's largest distance to its slot, "
                 f"{number(rep['max_start_to_slot'])} m"
                 if v_bar == rep["peak_speed_bound"] else "run's recorded peak speed")
        slots = getattr(cfg.controller, "slots", None)
        hint = ("" if slots is not None and slots.assign == "bearing"
                else " (controller.slots: {assign: bearing} shortens the paths)")
        out.append(
            f"safety.radius: the braking margin d_s - 2 x vehicle.radius = {number(margin)} m is "
            f"shorter than the {number(need)} m a head-on pair{where} at {number(v_bar)} m/s "
            f"needs to stop at safety.max_accel = {number(a_max)} m/s^2 (v^2 / a_max + 2 v / r; "
            f"v the {speed}, docs/collisions.md): the push cannot stop "
            f"such a pair before contact, where one occurs; for a margin that can, use "
            f"safety.radius >= "
            f"{number(need + 2 * spec_rho)} m, {fix}or start the agents nearer their slots{hint}")
    return out
