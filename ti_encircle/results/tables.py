"""A run as tables: a long-form ``pandas.DataFrame`` and an ``xarray.Dataset``.

Both need the optional extra ``tables`` (``pip install "ti_encircle[tables]"``: pandas, xarray);
without it they raise an ``ImportError`` that says so. Quantities (R recorded samples, N = M + 1
agents, agent 0 the leader):

========================= ======== =========================================================
quantity                  unit     from
========================= ======== =========================================================
x, y, vx, vy, ax, ay      m, m/s,  ``agents[:, i, :]`` and, for agent ``-1``, ``target``
                          m/s^2
u_x, u_y                  m/s^2    ``u`` the control (21)
s_x, s_y                  --       ``s`` the sliding variable (20)
target_obs_error          m        ``target_obs_error`` (followers only), observer (9)
leader_obs_error          m        ``leader_obs_error`` (followers only), observer (16)
distance_error            m        ``||p_i - p_T|| - l`` (:func:`.metrics.formation_errors`)
slot_angle_error          rad      the slot angle error, wrapped to (-pi, pi]
target_obs_x, ..._ay      m, m/s,  ``target_obs_components`` (followers only): phi - x_T of
                          m/s^2    observer (9) per level and axis
leader_obs_x, ..._ay      m, m/s,  ``leader_obs_components`` (followers only): hat - x_0 of
                          m/s^2    observer (16) per level and axis
min_distance              m        ``min_distance`` (agent :data:`SWARM_AGENT`): the closest
                                   pair at the sample (inf: none within the search radius)
colliding_pairs           --       ``colliding_pairs`` (agent :data:`SWARM_AGENT`): pairs
                                   closer than two vehicle radii
========================= ======== =========================================================

The observer components (:data:`COMPONENT_QUANTITIES`) exist only for runs recorded with
``output.observer_components: true``, the last two rows (:data:`COLLISION_QUANTITIES`) only for
runs that measure proximity (a ``vehicle`` or ``safety`` section; docs/collisions.md,
"Collisions over time").
"""

from __future__ import annotations

import json

import numpy as np

__all__ = ["QUANTITIES", "COMPONENT_QUANTITIES", "COLLISION_QUANTITIES", "TARGET_AGENT",
           "SWARM_AGENT", "to_dataframe", "ensemble_dataframe", "to_xarray"]

#: The agent index the target's rows carry in :func:`to_dataframe`.
TARGET_AGENT = -1
#: The agent index of the rows of a quantity of the whole swarm (:data:`COLLISION_QUANTITIES`).
SWARM_AGENT = -2
#: The collisions over time (runs that measure proximity): the closest pair's distance (m) and the
#: pairs closer than two vehicle radii, per sample.
COLLISION_QUANTITIES = ("min_distance", "colliding_pairs")

_STATE = ("x", "y", "vx", "vy", "ax", "ay")

#: Every quantity :func:`to_dataframe` can give, in its order.
QUANTITIES = (*_STATE, "u_x", "u_y", "s_x", "s_y", "target_obs_error", "leader_obs_error",
              "distance_error", "slot_angle_error")
#: The observers' error components (``output.observer_components``): ``target_obs_x`` ...
#: ``target_obs_ay`` and ``leader_obs_x`` ... ``leader_obs_ay``, columns named as the state's.
COMPONENT_QUANTITIES = tuple(f"{obs}_obs_{c}" for obs in ("target", "leader") for c in _STATE)


def _components(res, obs: str):
    """(R, M, 6) components of observer ``obs`` (``target`` or ``leader``) in the state's column
    order (p_x, p_y, v_x, v_y, a_x, a_y), or None if the run did not record them."""
    arr = getattr(res, f"{obs}_obs_components", None)
    return None if arr is None else np.asarray(arr).reshape(arr.shape[0], arr.shape[1], 6)


def available_quantities(res) -> tuple[str, ...]:
    """The quantities of ``res``: :data:`QUANTITIES`, and :data:`COMPONENT_QUANTITIES` where recorded."""
    have = [q for q in COMPONENT_QUANTITIES if _components(res, q.split("_", 1)[0]) is not None]
    have += [q for q in COLLISION_QUANTITIES if getattr(res, q, None) is not None]
    return QUANTITIES + tuple(have)


def need_extra(module: str):
    """Import ``module`` of the optional extra ``tables``, or say how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{module} is needed for tables of results; install the optional extra: "
                          'pip install "ti_encircle[tables]"') from None


def _series(res, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    """(values (R, K), agent indices (K,)) of one quantity."""
    n = res.n_agents
    all_agents = np.arange(n)
    if quantity in _STATE:
        c = _STATE.index(quantity)
        vals = np.concatenate([res.target[:, c:c + 1], res.agents[:, :, c]], axis=1)
        return vals, np.concatenate(([TARGET_AGENT], all_agents))
    if quantity in ("u_x", "u_y", "s_x", "s_y"):
        arr = res.u if quantity[0] == "u" else res.s
        return arr[:, :, 0 if quantity.endswith("x") else 1], all_agents
    if quantity in ("target_obs_error", "leader_obs_error"):
        return getattr(res, quantity), all_agents[1:]
    if quantity in ("distance_error", "slot_angle_error"):
        return res.formation[quantity], all_agents
    if quantity in COMPONENT_QUANTITIES:
        obs, _, col = quantity.split("_", 2)
        comp = _components(res, obs)
        if comp is None:
            raise ValueError(f"{quantity}: the run did not record the observers' components; "
                             "rerun with output.observer_components: true")
        return comp[:, :, _STATE.index(col)], all_agents[1:]
    if quantity in COLLISION_QUANTITIES:
        arr = getattr(res, quantity, None)
        if arr is None:
            raise ValueError(f"{quantity}: the run did not measure proximity; rerun with a vehicle "
                             "section (vehicle: {radius: 0.1}) or a safety section")
        return np.asarray(arr, dtype=np.float64)[:, None], np.array([SWARM_AGENT])
    raise ValueError(f"unknown quantity {quantity!r}; choose from {', '.join(QUANTITIES)}")


def to_dataframe(res, quantities=None):
    """A run in long form: one row per (sample, agent, quantity).

    Parameters
    ----------
    res : SimulationResult
    quantities : sequence of str, optional
        A subset of :data:`QUANTITIES`, (runs with ``output.observer_components``)
        :data:`COMPONENT_QUANTITIES` and (runs measuring proximity) :data:`COLLISION_QUANTITIES`;
        default all the run has. A run of R samples and N agents has about
        ``R * N * len(quantities)`` rows: choose a few for large swarms.

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` (s, float), ``agent`` (int; 0 the leader, 1..M the followers,
        :data:`TARGET_AGENT` = -1 the target, :data:`SWARM_AGENT` = -2 a quantity of the whole
        swarm), ``quantity`` (categorical, in the order of
        :data:`QUANTITIES`) and ``value`` (float, in the unit of the module table). Rows are
        ordered by quantity, then time, then agent.
    """
    pd = need_extra("pandas")
    known = available_quantities(res)
    qs = list(known if quantities is None else quantities)
    bad = [q for q in qs if q not in QUANTITIES + COMPONENT_QUANTITIES + COLLISION_QUANTITIES]
    if bad:
        raise ValueError(f"unknown quantities {bad}; choose from {', '.join(known)}")
    t = np.asarray(res.t, dtype=np.float64)
    cols = {"t": [], "agent": [], "quantity": [], "value": []}
    for qi, q in enumerate(qs):
        vals, agents = _series(res, q)
        r, k = vals.shape
        cols["t"].append(np.repeat(t, k))
        cols["agent"].append(np.tile(agents, r))
        cols["quantity"].append(np.full(r * k, qi, dtype=np.int16))
        cols["value"].append(np.asarray(vals, dtype=np.float64).reshape(-1))
    if not qs:
        return pd.DataFrame({"t": [], "agent": [], "quantity": [], "value": []})
    return pd.DataFrame({
        "t": np.concatenate(cols["t"]),
        "agent": np.concatenate(cols["agent"]).astype(np.int64),
        "quantity": pd.Categorical.from_codes(np.concatenate(cols["quantity"]), categories=qs),
        "value": np.concatenate(cols["value"]),
    })


def ensemble_dataframe(ens, quantities=None):
    """An ensemble's quantities of the whole swarm in long form: one row per (sample, member,
    quantity).

    Parameters
    ----------
    ens : EnsembleResult
    quantities : sequence of str, optional
        A subset of :data:`COLLISION_QUANTITIES` (members that measure proximity); default all
        the ensemble recorded.

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` (s), ``member`` (int, 0..B-1), ``quantity`` (categorical) and ``value``
        (float; ``min_distance`` in m, inf where no pair was within the search radius). Rows are
        ordered by quantity, then time, then member.
    """
    pd = need_extra("pandas")
    have = [q for q in COLLISION_QUANTITIES if getattr(ens, q, None) is not None]
    qs = list(have if quantities is None else quantities)
    bad = [q for q in qs if q not in have]
    if bad:
        raise ValueError(f"quantities {bad}: the ensemble recorded {have or 'none of '}"
                         f"{'' if have else list(COLLISION_QUANTITIES)} (the collisions over time "
                         "need a vehicle or safety section)")
    t = np.asarray(ens.t, dtype=np.float64)
    b = ens.agents.shape[0]
    if not qs:
        return pd.DataFrame({"t": [], "member": [], "quantity": [], "value": []})
    vals = [np.asarray(getattr(ens, q), dtype=np.float64).T.reshape(-1) for q in qs]  # (R, B)
    return pd.DataFrame({
        "t": np.tile(np.repeat(t, b), len(qs)),
        "member": np.tile(np.arange(b, dtype=np.int64), len(t) * len(qs)),
        "quantity": pd.Categorical.from_codes(np.repeat(np.arange(len(qs), dtype=np.int16),
                                                        len(t) * b), categories=qs),
        "value": np.concatenate(vals),
    })


def to_xarray(res):
    """A run as an ``xarray.Dataset`` with dims ``time`` x ``agent`` x ``component``.

    Parameters
    ----------
    res : SimulationResult

    Returns
    -------
    xarray.Dataset
        Coordinates ``time`` (R,) s, ``agent`` (N,) 0..M (0 the leader), ``component``
        ``x, y, vx, vy, ax, ay``, ``axis`` ``x, y``. Variables: ``state`` (time, agent, component);
        ``target`` (time, component); ``u``, ``s`` (time, agent, axis); ``target_obs_error``,
        ``leader_obs_error`` (time, agent; NaN for the leader, which has no observers);
        ``distance_error``, ``slot_angle_error`` (time, agent); where recorded
        (``output.observer_components``), ``target_obs_components``, ``leader_obs_components``
        (time, agent, component; NaN for the leader); where proximity is measured,
        ``min_distance`` (m), ``colliding_pairs`` (time). ``attrs``: ``config`` (the
        resolved configuration as JSON text, since netCDF attributes hold no nested mappings),
        ``scheme``, ``backend``, ``dt``, ``n_followers``, ``topology``, ``T1_max``, ``T2_max``,
        and the settling times (NaN where never settled).
    """
    xr = need_extra("xarray")
    n = res.n_agents
    r = len(res.t)
    nan_col = np.full((r, 1), np.nan)
    f = res.formation
    st = res.settling_time
    integ = res.config.integration
    ds = xr.Dataset(
        data_vars={
            "state": (("time", "agent", "component"), res.agents),
            "target": (("time", "component"), res.target),
            "u": (("time", "agent", "axis"), res.u),
            "s": (("time", "agent", "axis"), res.s),
            "target_obs_error": (("time", "agent"), np.concatenate([nan_col, res.target_obs_error], axis=1)),
            "leader_obs_error": (("time", "agent"), np.concatenate([nan_col, res.leader_obs_error], axis=1)),
            "distance_error": (("time", "agent"), f["distance_error"]),
            "slot_angle_error": (("time", "agent"), f["slot_angle_error"]),
        },
        coords={"time": np.asarray(res.t, dtype=np.float64), "agent": np.arange(n),
                "component": list(_STATE), "axis": ["x", "y"]},
        attrs={
            "config": json.dumps(res.config.to_dict(), sort_keys=True),
            "scheme": res.scheme, "backend": integ.backend, "dt": float(integ.dt),
            "n_followers": int(res.n_followers), "topology": res.topology.kind,
            "T1_max": float(res.t1_max), "T2_max": float(res.t2_max),
            "settling_time_target_observer": np.nan if st["target_observer"] is None else st["target_observer"],
            "settling_time_leader_observer": np.nan if st["leader_observer"] is None else st["leader_observer"],
        },
    )
    for q, unit in zip(COLLISION_QUANTITIES, ("m", "1")):  # runs measuring proximity
        if getattr(res, q, None) is not None:
            ds[q] = (("time",), np.asarray(getattr(res, q)))
            ds[q].attrs["units"] = unit
    for obs in ("target", "leader"):
        comp = _components(res, obs)
        if comp is not None:
            nan_row = np.full((r, 1, 6), np.nan)
            ds[f"{obs}_obs_components"] = (("time", "agent", "component"),
                                           np.concatenate([nan_row, comp], axis=1))
            ds[f"{obs}_obs_components"].attrs["units"] = "m, m/s, m/s^2"
    units = {"state": "m, m/s, m/s^2", "target": "m, m/s, m/s^2", "u": "m/s^2", "s": "1",
             "target_obs_error": "m", "leader_obs_error": "m", "distance_error": "m",
             "slot_angle_error": "rad"}
    for k, v in units.items():
        ds[k].attrs["units"] = v
    ds["time"].attrs["units"] = "s"
    return ds
