"""Closed-form pieces of the theory of Song & Shi (2022): nonlinearities, bounds, Hurwitz test, slots.

Everything here is plain NumPy and independent of Taichi, the engine and the configuration schema,
so the configuration validator, the engine, the NumPy reference and the tests can all share it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "sig2",
    "sign",
    "fixed_time_bound",
    "t1_max",
    "t2_max",
    "poles",
    "hurwitz_reason",
    "slot_angles",
    "slot_offsets",
]


def sign(x):
    """Elementwise sign with ``sign(0) = 0`` (the ``sign`` of (9), (16), (21)).

    Parameters
    ----------
    x : array_like
        Any shape.

    Returns
    -------
    numpy.ndarray
        Same shape as ``x``, entries in {-1, 0, 1}.
    """
    return np.sign(np.asarray(x, dtype=np.float64))


def sig2(x):
    r"""Elementwise :math:`\mathrm{sig}^2(x) = |x|^2 \mathrm{sign}(x) = x|x|` of (9) and (16).

    Parameters
    ----------
    x : array_like
        Any shape; applied to each coordinate separately (docs/model.md, notation).

    Returns
    -------
    numpy.ndarray
        Same shape as ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    return x * np.abs(x)


def _levels(gains, name: str) -> np.ndarray:
    """Gains as a (3, M) array over the levels (p, v, a); 0-d or 1-d input is the same for each."""
    g = np.asarray(gains, dtype=np.float64)
    if g.ndim < 2:
        g = np.broadcast_to(np.atleast_1d(g), (3, np.atleast_1d(g).shape[0]))
    if g.ndim != 2 or g.shape[0] != 3 or g.shape[1] == 0:
        raise ValueError(f"{name}: expected shape (3, M) over the levels p, v, a, got {g.shape}")
    if not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise ValueError(f"{name}: every observer gain must be finite and > 0")
    return g


def fixed_time_bound(lambda_min_h: float, n_agents: int, gains_a, gains_b) -> float:
    r"""Printed fixed-time bound of Theorems 3.1/3.2, (11) and (17), in seconds.

    .. math::
        T^{\max} = \sum_{l \in \{a, v, p\}}
        \frac{\pi N^{1/4}}{2 \lambda_{\min}(H) \sqrt{a_{l,\min} b_{l,\min}}}

    obtained from Lemma 2.3 with :math:`\mu = 2` applied to each level of (14). ``N`` is the number of
    all agents, leader included, exactly as printed (docs/model.md erratum 4), although the observers run
    over the M = N - 1 followers.

    Parameters
    ----------
    lambda_min_h : float
        Smallest eigenvalue of H = L + diag(a_i0), > 0 under Assumption 2.1 (Lemma 2.1).
    n_agents : int
        N, all agents (leader + followers).
    gains_a, gains_b : array_like
        The sig^2 and sign gains (alpha, beta) or (gamma, kappa): shape (3, M) over the levels
        p, v, a, or a scalar / (M,) array used for every level.

    Returns
    -------
    float
        The bound, s.
    """
    if not (np.isfinite(lambda_min_h) and lambda_min_h > 0):
        raise ValueError(
            f"lambda_min(H) = {lambda_min_h} is not > 0: Assumption 2.1 (connected graph, "
            "at least one follower pinned) does not hold"
        )
    if n_agents < 2:
        raise ValueError(f"n_agents = {n_agents}: need the leader and at least one follower")
    a = _levels(gains_a, "gains_a")
    b = _levels(gains_b, "gains_b")
    scale = math.pi * n_agents**0.25 / (2.0 * lambda_min_h)
    # sqrt of each gain apart: the product of two tiny gains (1e-200 each) underflows to 0
    return float(sum(scale / (math.sqrt(a[l].min()) * math.sqrt(b[l].min())) for l in range(3)))


def t1_max(lambda_min_h: float, n_agents: int, alpha, beta) -> float:
    """T1max of Theorem 3.1, (11): bound of the target observer (9), s.

    Parameters
    ----------
    lambda_min_h : float
        Smallest eigenvalue of H.
    n_agents : int
        N, all agents.
    alpha, beta : array_like
        (3, M) gains over the levels p, v, a (or scalar / (M,)); see :func:`fixed_time_bound`.

    Returns
    -------
    float
    """
    return fixed_time_bound(lambda_min_h, n_agents, alpha, beta)


def t2_max(lambda_min_h: float, n_agents: int, gamma, kappa) -> float:
    """T2max of Theorem 3.2, (17): bound of the leader observer (16), s.

    Parameters
    ----------
    lambda_min_h : float
        Smallest eigenvalue of H.
    n_agents : int
        N, all agents.
    gamma, kappa : array_like
        (3, M) gains over the levels p, v, a (or scalar / (M,)); see :func:`fixed_time_bound`.

    Returns
    -------
    float
    """
    return fixed_time_bound(lambda_min_h, n_agents, gamma, kappa)


def poles(k1: float, k2: float, k3: float) -> np.ndarray:
    """Eigenvalues of C of Theorem 4.1, the roots of ``s^3 + k3 s^2 + k2 s + k1`` (from (22)).

    Parameters
    ----------
    k1, k2, k3 : float
        Sliding-surface gains of (20).

    Returns
    -------
    numpy.ndarray
        (3,) complex, sorted by real part, most negative first (the slowest poles last).
    """
    roots = np.roots([1.0, float(k3), float(k2), float(k1)]).astype(np.complex128)
    return roots[np.lexsort((roots.imag, roots.real))]


def hurwitz_reason(k1: float, k2: float, k3: float) -> str | None:
    """Why C of Theorem 4.1 is not Hurwitz, or ``None`` if it is.

    Routh-Hurwitz for ``s^3 + k3 s^2 + k2 s + k1`` (the characteristic polynomial of C, from (22)):
    all poles in the open left half plane iff ``k1 > 0``, ``k3 > 0`` and ``k2 * k3 > k1``
    (``k2 > 0`` then follows).

    Parameters
    ----------
    k1, k2, k3 : float
        Gains of one agent.

    Returns
    -------
    str or None
        A message naming the failed condition(s) and the poles, e.g.
        ``"C of Theorem 4.1 is not Hurwitz: needs k2*k3 > k1 (here 1*1 = 1 <= 5) ..."``.
    """
    k1, k2, k3 = float(k1), float(k2), float(k3)
    failed = []
    if not k1 > 0:
        failed.append(f"k1 > 0 (here k1 = {k1:g})")
    if not k3 > 0:
        failed.append(f"k3 > 0 (here k3 = {k3:g})")
    if not k2 * k3 > k1:
        failed.append(f"k2*k3 > k1 (here {k2:g}*{k3:g} = {k2 * k3:g} <= {k1:g})")
    if not failed:
        return None
    pls = ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" for p in poles(k1, k2, k3))
    return (
        f"C of Theorem 4.1 is not Hurwitz (s^3 + k3 s^2 + k2 s + k1 with k1={k1:g}, k2={k2:g}, "
        f"k3={k3:g}): needs {' and '.join(failed)}; poles {pls}. "
        "Choose gains with k1 > 0, k3 > 0 and k2*k3 > k1, e.g. the paper's k1=2, k2=3, k3=5"
    )


def slot_angles(theta0: float, n_agents: int) -> np.ndarray:
    """Slot angles of the encirclement, ``theta0 + 2*pi*i/N`` for agent i = 0..N-1, rad.

    Agent 0 (the leader) sits at ``theta0`` (18); follower i at its rotation by ``2*pi*i/N`` (19),
    docs/model.md erratum 5.

    Parameters
    ----------
    theta0 : float
        Leader angle, rad.
    n_agents : int
        N.

    Returns
    -------
    numpy.ndarray
        (N,) float64, rad.
    """
    return float(theta0) + 2.0 * math.pi * np.arange(n_agents, dtype=np.float64) / n_agents


def slot_offsets(l: float, theta0: float, n_agents: int) -> np.ndarray:
    """Desired offsets from the target, ``l * (cos, sin)`` of :func:`slot_angles`, m.

    Parameters
    ----------
    l : float
        Encirclement radius, m.
    theta0 : float
        Leader angle, rad.
    n_agents : int
        N.

    Returns
    -------
    numpy.ndarray
        (N, 2) float64, m.
    """
    ang = slot_angles(theta0, n_agents)
    return float(l) * np.column_stack([np.cos(ang), np.sin(ang)])
