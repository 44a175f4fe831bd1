"""The fixed-time observer gains of a configuration, the bounds T1max (11) and T2max (17) they
give, and the over-relaxation factor of the implicit observer sweeps.

Every layer reads them from here (the problem's arrays, the scheme choice, the f32 limits, the
bound checks, the settling diagnosis, the command line), so none imports the problem builder for
them.
"""

from __future__ import annotations

import math

import numpy as np

from .theory import t1_max, t2_max

#: The observers' levels: position, velocity, acceleration.
LEVELS = ("p", "v", "a")
#: Largest automatic over-relaxation factor of the implicit observer sweeps.
OMEGA_MAX = 1.95


def _gain_matrix(spec, n_followers: int, paper_scale: float) -> np.ndarray:
    """Resolve one observer gain to a (3, M) array over the levels p, v, a.

    ``spec`` is ``"paper"`` (``paper_scale * i`` for follower i, section 5), a number, a list of M
    numbers, or a mapping ``{p:, v:, a:}`` of any of these.
    """
    if isinstance(spec, dict):
        return np.stack([_gain_matrix(spec[q], n_followers, paper_scale)[0] for q in LEVELS])
    if hasattr(spec, "model_dump"):
        return _gain_matrix(spec.model_dump(), n_followers, paper_scale)
    if isinstance(spec, str):  # "paper": validated by the config schema
        row = paper_scale * np.arange(1, n_followers + 1, dtype=np.float64)
    elif np.ndim(spec) == 0:
        row = np.full(n_followers, float(spec))
    else:
        row = np.asarray(spec, dtype=np.float64)
    return np.broadcast_to(row, (3, n_followers)).copy()


def per_agent(value, n_agents: int) -> np.ndarray:
    """A scalar or a list of N values as an (N,) array."""
    return np.broadcast_to(np.asarray(value, dtype=np.float64), (n_agents,)).copy()


def observer_gains(cfg) -> dict[str, np.ndarray]:
    """The four observer gain families of a configuration, each (3, M) over the levels p, v, a.

    Returns
    -------
    dict
        ``alpha``, ``beta`` (target observer (9)), ``gamma``, ``kappa`` (leader observer (16)).
    """
    m = cfg.followers.count
    return {
        "alpha": _gain_matrix(cfg.observers.target.alpha, m, 1.0),
        "beta": _gain_matrix(cfg.observers.target.beta, m, 1.0),
        "gamma": _gain_matrix(cfg.observers.leader.gamma, m, 0.5),
        "kappa": _gain_matrix(cfg.observers.leader.kappa, m, 0.5),
    }


def fixed_time_bounds(cfg, topology) -> tuple[float, float]:
    """T1max (11) and T2max (17) of a configuration, s (N = all agents, docs/model.md erratum 4)."""
    g = observer_gains(cfg)
    n = cfg.followers.count + 1
    lam = topology.lambda_min_h
    t1, t2 = t1_max(lam, n, g["alpha"], g["beta"]), t2_max(lam, n, g["gamma"], g["kappa"])
    for name, keys, t in (("T1max (11)", "observers.target.alpha/beta", t1),
                          ("T2max (17)", "observers.leader.gamma/kappa", t2)):
        if not math.isfinite(t):  # gains so small (1e-320) that 1/sqrt(gain product) overflows
            from ..errors import ConfigError

            raise ConfigError([f"{keys}: the fixed-time bound {name} overflows with these gains "
                               f"(lambda_min(H) = {lam:.3g}); use gains of at least about 1e-150"])
    return t1, t2


def sor_omega(topology) -> float:
    """Over-relaxation factor of the implicit observer sweeps for a topology (``auto``).

    The classical optimum for Gauss-Seidel on an SPD matrix, ``2 / (1 + sqrt(1 - rho^2))``, with
    the Jacobi spectral radius estimated as ``rho = 1 - lambda_min(H) / max_i H_ii``: about 1.46
    for the paper's ring, 1.94 for a ring of 100 followers pinned once (where plain Gauss-Seidel
    needs tens of times more sweeps), capped at :data:`OMEGA_MAX`: on a ring of 500 followers
    pinned once the formula gives 1.99, with which the sweeps took 12 times longer than at 1.95.
    """
    diag = float(np.max(np.diff(topology.indptr) + topology.a0))
    rho = max(0.0, 1.0 - float(topology.lambda_min_h) / diag)
    return min(OMEGA_MAX, 2.0 / (1.0 + math.sqrt(max(0.0, 1.0 - rho * rho))))
