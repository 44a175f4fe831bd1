"""Where ``integration.precision: f32`` would decide a result: float32's spacing at the scenario's
coordinates against the Euler increment of one step.

f32 stores the followers' and the leader's state (positions, observers, integrals) in float32
between steps. A step adds ``dt x'`` to each stored x and rounds the sum to float32, whose spacing
at |x| is about 1.2e-7 |x|; where that spacing is not small against the increment, part of every
increment is lost or doubled and the states drift. The slowest quantity that must keep moving is
the target's estimate in the observers (9), advancing by ``dt |v_T|`` a step, so the ratio

    q = spacing_f32(X) / (dt V),   X = max |p0| + |v_T0| t_final + l,   V = |v_T0| (else min beta)

decides. Measured on the paper scenario (experiments/precision/): q = 0.035 (dt = 1e-4) kept the
three settling times within 0.05 % of f64; q = 0.35 (dt = 1e-5) left the formation unsettled,
q = 1.1 (every position 1e3 m from the origin) the leader observer and the formation, q = 18
(1e4 m) every observer, with bands of metres. :func:`f32_warnings` warns above
:data:`F32_Q_LIMIT`. Pure NumPy; no Taichi.
"""

import math

import numpy as np

__all__ = ["F32_Q_LIMIT", "coordinate_scale", "f32_increment_ratio", "f32_warnings"]

#: q above which f32 gets a warning (measured: 0.035 harmless, 0.35 decided the formation).
F32_Q_LIMIT = 0.1


def _follower_extent(followers) -> float:
    """The largest |p0| of the followers, m (from ``p0`` or the ``init`` distribution's extent)."""
    if followers.p0 is not None:
        return float(np.max(np.abs(np.asarray(followers.p0, dtype=float)))) if len(followers.p0) else 0.0
    init = followers.init
    if init.distribution == "uniform_box":
        return float(np.max(np.abs(np.asarray(init.box, dtype=float))))
    spread = init.radius if init.distribution == "uniform_disk" else 4.0 * init.radius
    return float(np.max(np.abs(init.center)) + spread)


def coordinate_scale(cfg) -> float:
    """X, m: the largest coordinate a run is expected to reach (initial positions, the target's
    drift over ``t_final`` at its initial speed, and the ring radius l)."""
    p = [float(np.max(np.abs(cfg.target.p0))), float(np.max(np.abs(cfg.leader.p0))),
         _follower_extent(cfg.followers)]
    speed = float(np.hypot(*cfg.target.v0))
    try:
        radius = float(cfg.controller.l)
    except (TypeError, ValueError):
        radius = 0.0
    return max(p) + speed * float(cfg.integration.t_final) + radius


def f32_increment_ratio(cfg) -> float:
    """q of the module docstring: float32's spacing at X over the per-step increment dt V."""
    from ..core.gains import observer_gains

    speed = float(np.hypot(*cfg.target.v0))
    if speed == 0.0:  # a target at rest: the observers' sign steps are what must move
        speed = float(np.min(observer_gains(cfg)["beta"][0]))
    spacing = float(np.spacing(np.float32(coordinate_scale(cfg))))
    step = float(cfg.integration.dt) * speed
    return spacing / step if step > 0.0 else math.inf


def f32_warnings(cfg) -> list[str]:
    """The warning of ``integration.precision: f32`` where float32 would decide the result
    (``q > F32_Q_LIMIT``); empty for f64 or where f32 is safe."""
    if str(cfg.integration.precision) != "f32":
        return []
    q = f32_increment_ratio(cfg)
    if q <= F32_Q_LIMIT:
        return []
    x = coordinate_scale(cfg)
    return [f"integration.precision: f32 stores coordinates up to about {x:.3g} m, where float32's "
            f"spacing is {np.spacing(np.float32(x)):.2g} m: {q:.2g} of a step's increment "
            f"(dt = {float(cfg.integration.dt):g} s), above {F32_Q_LIMIT:g}, so the rounding of "
            "the stored state, not the dynamics, can decide the settling times and the band "
            "(measured: experiments/precision/); use precision f64, a larger dt, or coordinates "
            "nearer the origin"]
