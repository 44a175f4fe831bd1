"""One follower's observer inclusion solved in closed form, its neighbours held fixed (step 4 of
the implicit observer update): the local solve both the sweeps (:mod:`.observer_solve`) and the
Newton step (:mod:`.observer_newton`) use."""

from __future__ import annotations

import numpy as np


def local_inclusion_solve(w, c, d, h_g1, h_g2):
    """Closed-form solution of one follower's inclusion, its neighbours held fixed.

    Solves ``o + h g1 z|z| + h g2 zeta = w`` with ``z = d o - c`` and ``zeta in Sgn(z)``
    (``zeta = sign(z)`` if ``z != 0``, any value in [-1, 1] if ``z = 0``), elementwise:

    ``q = w - c / d``, ``m = d (|q| - h g2)``; ``z = 0`` if ``m <= 0`` (the dead zone of the sign),
    else ``z = sign(q) 2 m / (1 + sqrt(1 + 4 d h g1 m))`` (the root of
    ``d h g1 z|z| + z = d (q - h g2 sign q)``, written so that ``g1 = 0`` is exact);
    then ``o = (z + c) / d``.

    Parameters
    ----------
    w : ndarray, shape (K, C)
        Explicit part ``o + h drift(o)`` of the observer step.
    c : ndarray, shape (K, C)
        ``sum_{j in nbrs(i)} o_j + a_i0 ref+``.
    d : ndarray, shape (K, 1)
        ``H_ii = deg_i + a_i0`` (> 0).
    h_g1, h_g2 : ndarray, shape (K, C)
        ``h * alpha`` (or gamma) and ``h * beta`` (or kappa) per column.

    Returns
    -------
    o, z : ndarray, shape (K, C)
        The new observer value and its residual ``z = d o - c`` (exactly 0 in the dead zone).
    """
    q = w - c / d
    m = np.maximum(d * (np.abs(q) - h_g2), 0.0)
    z = np.sign(q) * (2.0 * m / (1.0 + np.sqrt(1.0 + 4.0 * d * h_g1 * m)))
    return (z + c) / d, z
