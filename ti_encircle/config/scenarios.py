"""Named base scenarios: each function returns a fresh dict in the YAML's form.

- :func:`paper` -- section 5 of the paper, as ``configs/paper.yaml`` (``tests/test_scenarios.py``
  checks that both validate to the same configuration);
- :func:`paper_line` -- the same on the line 1-2-3-4 (``configs/paper_line.yaml``);
- :func:`compare_base` -- the paper scenario as ``ti-encircle compare`` starts from it
  (:data:`COMPARE_CHANGES`: followers in a seeded box so that M can vary, observers started off
  the truth, uniform gains with kappa above the leader's largest input, the implicit step);
- :func:`random_swarm` -- M followers in a box growing with sqrt(M), uniform gains, sqrt(M)
  followers pinned evenly (``ti-encircle bench``'s large cases);
- :func:`ring_in_disk` -- a ring of M followers in a 5 m disk, observers at 0, uniform gains
  (the implicit-vs-explicit accuracy bench);
- :func:`crowded_start` -- the paper's gains with 60 followers, the leader and the target inside a
  3 m box (the collision-avoidance tests and benchmarks, ``docs/collisions.md``).

Edit the returned dict freely (or pass overrides to :func:`ti_encircle.load_config`): every call
builds a new one.
"""

from __future__ import annotations

import copy
import math
from typing import Any

__all__ = ["paper", "paper_line", "compare_base", "COMPARE_CHANGES", "random_swarm",
           "ring_in_disk", "crowded_start", "with_changes"]

#: What ``ti-encircle compare`` changes in :func:`paper` (dotted key -> value): followers in a
#: seeded uniform box [-5, 5]^2 (so that M can vary), observers started off the truth (seeded, per
#: follower; at the truth the followers would start in consensus and the graph would not matter),
#: uniform observer gains with kappa above the leader's largest input r|u_0| (about 12.3 here), so
#: that every graph's observers settle, and the implicit-scheme step and horizon of the recorded
#: studies.
COMPARE_CHANGES: dict[str, Any] = {
    "followers.init": {"distribution": "uniform_box", "seed": 0},
    "observers.target": {"alpha": 1.0, "beta": 1.0},
    "observers.leader": {"gamma": 1.0, "kappa": 20.0, "printed_plus_r": False},
    "observers.init": {"error": 5.0, "seed": 0},
    "integration.dt": 1e-2,
    "integration.t_final": 40.0,
    "integration.record_interval": 5,
}


def with_changes(raw: dict, changes: dict[str, Any]) -> dict:
    """``raw`` (a scenario dict, changed in place and returned) with dotted keys set; a value of
    None removes the key."""
    for dotted, value in changes.items():
        *path, last = dotted.split(".")
        node = raw
        for k in path:
            node = node.setdefault(k, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = copy.deepcopy(value)
    return raw


def paper() -> dict[str, Any]:
    """The scenario of the paper's section 5 (``configs/paper.yaml``): one leader, four followers on
    the ring 1-2-3-4-1, follower 1 pinned, the paper's gains, dt = 1e-3 s, 30 s."""
    return {
        "model": {"r": 5.6956},  # (1)
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2], "a0": [0.0, 0.0]},
        "leader": {"p0": [-3.0, 2.0], "v0": [0.0, 0.0], "a0": [0.0, 0.0]},
        "followers": {"count": 4, "p0": [[4.0, 1.0], [-2.0, -4.0], [1.0, 4.5], [-4.5, -1.5]],
                      "v0": [0.0, 0.0], "a0": [0.0, 0.0]},
        "topology": {"kind": "ring", "pinned": [1]},
        "observers": {"target": {"alpha": "paper", "beta": "paper"},  # (9): alpha_i = beta_i = i
                      "leader": {"gamma": "paper", "kappa": "paper",  # (16): 0.5 i
                                 "printed_plus_r": False},
                      "init": "zero"},
        "controller": {"l": 2.0, "theta0": math.pi / 5, "k1": 2.0, "k2": 3.0, "k3": 5.0,
                       "sigma": 1.0},  # (18)-(21)
        "integration": {"scheme": "auto", "backend": "taichi", "dt": 1e-3, "t_final": 30.0,
                        "record_interval": 10},
        "metrics": {"settle_tol": 1e-2, "min_dwell": "auto", "formation_distance_tol": 0.05,
                    "formation_angle_tol_deg": 1.0},
        "output": {"dir": "out/paper", "observer_components": True},  # the paper's Figs. 3-4 per level, axis
    }


def paper_line() -> dict[str, Any]:
    """:func:`paper` on the line 1-2-3-4 (``configs/paper_line.yaml``)."""
    return with_changes(paper(), {"topology.kind": "path", "output.dir": "out/paper_line",
                                  "output.observer_components": False})


def compare_base() -> dict[str, Any]:
    """:func:`paper` with :data:`COMPARE_CHANGES` (explicit ``followers.p0`` dropped), writing to
    ``out/compare``: the default base of ``ti-encircle compare``."""
    return with_changes(paper(), {"followers.p0": None, **COMPARE_CHANGES,
                                  "output.dir": "out/compare", "output.observer_components": False})


def random_swarm(m: int, kind: str = "random_geometric", seed: int = 0) -> dict[str, Any]:
    """M followers uniform in the box [-2 sqrt(M), 2 sqrt(M)]^2 on the graph ``kind``.

    Uniform gains of 1 and observers started at 0 (the paper's alpha_i = i rule makes large swarms
    stiff; docs/model.md), floor(sqrt(M)) followers pinned evenly, l = max(2, M / 10) m. A random
    geometric graph gets the radius of about 3 ln M expected neighbours (connected with high
    probability); small swarms (M < 16) a radius above the unit square's diagonal (a complete
    graph). No ``integration`` section: the schema's defaults.
    """
    half = 2.0 * math.sqrt(m)
    params: dict[str, Any] = {}
    if kind == "random_geometric":
        radius = math.sqrt(3.0 * math.log(max(m, 2)) / (math.pi * m))
        params = {"radius": 1.5 if m < 16 else min(1.0, radius), "seed": seed}
    return {
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3.0, 2.0]},
        "followers": {"count": m, "init": {"distribution": "uniform_box",
                                           "box": [[-half, half], [-half, half]], "seed": seed}},
        "topology": {"kind": kind, "params": params,
                     "pinned": {"evenly_spaced": max(1, int(math.sqrt(m)))}},
        "observers": {"target": {"alpha": 1.0, "beta": 1.0}, "leader": {"gamma": 1.0, "kappa": 1.0}},
        "controller": {"l": max(2.0, m / 10.0)},
    }


def ring_in_disk(m: int, pinned=None, gains: float | str = 1.0) -> dict[str, Any]:
    """A ring of M followers uniform in a 5 m disk (seed 1), observers at 0, gains ``gains``;
    ``pinned`` default: M / 25 followers evenly spaced (at least one)."""
    return {
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3.0, 2.0]},
        "followers": {"count": m, "init": {"distribution": "uniform_disk", "radius": 5.0, "seed": 1}},
        "topology": {"kind": "ring",
                     "pinned": pinned if pinned is not None else {"evenly_spaced": max(1, m // 25)}},
        "observers": {"target": {"alpha": gains, "beta": gains},
                      "leader": {"gamma": gains, "kappa": gains}},
    }


def crowded_start(count: int = 60, spacing: float = 0.4, t_final: float = 8.0,
                  scheme: str = "implicit", safety: dict | None = None) -> dict[str, Any]:
    """The crowded start: :func:`paper` with its agents packed into a 3 m box.

    8 x 8 lattice points 0.4 m apart in [-1.4, 1.4]^2, jittered by at most 0.05 m (seeded): the
    leader on one, ``count`` (at most 63) followers on others, the target at rest at the centre
    (0.28 m from the nearest points); every pair starts at least 0.3 m apart, so nothing collides
    at t = 0 with ``vehicle.radius`` 0.1 m. A ring pinned at follower 1 with slots ``spacing`` m
    apart (``controller.l: {slot_spacing: spacing}``; 0.4 m gives l = 61 x 0.4 / 2 pi = 3.88 m),
    records every 50 steps.

    Parameters
    ----------
    count : int
        Followers M.
    spacing : float
        Slot spacing on the ring, m.
    t_final : float
        Horizon, s.
    scheme : {"implicit", "explicit", "auto"}
    safety : dict, optional
        The ``safety`` section (avoidance); absent by default.
    """
    import numpy as np

    rng = np.random.default_rng(11)
    g = -1.4 + 0.4 * np.arange(8)
    pts = np.array([[x, y] for y in g for x in g]) + rng.uniform(-0.05, 0.05, size=(64, 2))
    order = rng.permutation(64)
    raw = paper()
    raw["target"] = {"p0": [0.0, 0.0], "v0": [0.0, 0.0], "a0": [0.0, 0.0]}
    raw["leader"] = {"p0": pts[order[0]].tolist()}
    raw["followers"] = {"count": count, "p0": pts[order[1:count + 1]].tolist()}
    raw["topology"] = {"kind": "ring", "pinned": [1]}
    raw["controller"]["l"] = {"slot_spacing": spacing}
    raw["integration"].update(scheme=scheme, t_final=t_final, record_interval=50)
    raw["vehicle"] = {"radius": 0.1}
    if safety is not None:
        raw["safety"] = dict(safety)
    raw.pop("output", None)
    return raw
