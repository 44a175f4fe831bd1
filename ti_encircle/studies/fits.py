"""Power-law fits a study may report: only where the data carry them, and always with an interval.

``y = c x^a`` is fitted by least squares on ``log y = log c + a log x``. With fewer than
:data:`MIN_POINTS` points (distinct x) there is no fit: two points always lie on a line and three
leave one degree of freedom, so an exponent from them says nothing about whether the relation is a
power law. :func:`fit_power_law` then raises :class:`TooFewPoints`, and
:func:`power_law_or_table` returns the points and the local slopes between neighbours instead
(what a study should print as a table).

The confidence interval of the exponent is Student's t on n - 2 degrees of freedom times the
least-squares standard error of the slope; that of the prefactor comes from the intercept's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import TiEncircleError

__all__ = ["MIN_POINTS", "TooFewPoints", "PowerLawFit", "fit_power_law", "local_slopes",
           "power_law_or_table"]

#: The fewest points (distinct x) a power law is fitted to.
MIN_POINTS = 5


class TooFewPoints(TiEncircleError, ValueError):
    """Fewer points than a power-law fit needs (:data:`MIN_POINTS`)."""


@dataclass(frozen=True)
class PowerLawFit:
    """``y = prefactor * x ** exponent`` with its confidence intervals.

    Attributes
    ----------
    exponent, prefactor : float
    exponent_ci, prefactor_ci : (float, float)
        The ``confidence`` intervals.
    confidence : float
        e.g. 0.95.
    n_points : int
    residual_std : float
        Standard deviation of the residuals of log y (natural log).
    """

    exponent: float
    exponent_ci: tuple[float, float]
    prefactor: float
    prefactor_ci: tuple[float, float]
    confidence: float
    n_points: int
    residual_std: float

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    def __str__(self) -> str:
        lo, hi = self.exponent_ci
        return (f"y = {self.prefactor:.3g} x^{self.exponent:.3f} (exponent {lo:.3f} to {hi:.3f}, "
                f"{100 * self.confidence:g} % interval, {self.n_points} points)")


def _checked(x, y) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same length; got {x.size} and {y.size}")
    bad = ~(np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0))
    if bad.any():
        raise ValueError(f"a power law needs finite positive x and y; point(s) {np.nonzero(bad)[0].tolist()} "
                         "are not (drop them, or fit something else)")
    return x, y


def fit_power_law(x, y, confidence: float = 0.95, min_points: int = MIN_POINTS) -> PowerLawFit:
    """Least-squares ``y = c x^a`` in log-log with confidence intervals.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positive values; repeated x (e.g. seeds) are allowed, but at least ``min_points``
        distinct x are needed.
    confidence : float
        Of the intervals, in (0, 1).
    min_points : int
        At least :data:`MIN_POINTS`; a caller cannot ask for less.

    Raises
    ------
    TooFewPoints
        Fewer than ``min_points`` distinct x.
    ValueError
        Non-positive or non-finite values, or ``confidence`` outside (0, 1).
    """
    from scipy import stats

    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    min_points = max(int(min_points), MIN_POINTS)
    x, y = _checked(x, y)
    distinct = np.unique(x).size
    if distinct < min_points:
        raise TooFewPoints(f"a power-law fit needs at least {min_points} points with distinct x; got "
                           f"{distinct} ({np.unique(x).tolist()}): report the points as a table "
                           "(power_law_or_table) instead")
    lx, ly = np.log(x), np.log(y)
    n = lx.size
    res = stats.linregress(lx, ly)
    resid = ly - (res.intercept + res.slope * lx)
    dof = n - 2
    q = float(stats.t.ppf(0.5 + confidence / 2.0, dof))
    a_lo, a_hi = res.slope - q * res.stderr, res.slope + q * res.stderr
    c_lo, c_hi = res.intercept - q * res.intercept_stderr, res.intercept + q * res.intercept_stderr
    return PowerLawFit(exponent=float(res.slope), exponent_ci=(float(a_lo), float(a_hi)),
                       prefactor=float(np.exp(res.intercept)),
                       prefactor_ci=(float(np.exp(c_lo)), float(np.exp(c_hi))),
                       confidence=float(confidence), n_points=int(n),
                       residual_std=float(np.sqrt(np.sum(resid ** 2) / dof)))


def local_slopes(x, y) -> list[dict]:
    """d log y / d log x between neighbouring points (sorted by x; repeated x averaged in log)."""
    x, y = _checked(x, y)
    ux = np.unique(x)
    ly = np.array([np.mean(np.log(y[x == v])) for v in ux])
    return [{"x": [float(ux[i]), float(ux[i + 1])],
             "slope": float((ly[i + 1] - ly[i]) / (np.log(ux[i + 1]) - np.log(ux[i])))}
            for i in range(ux.size - 1)]


def power_law_or_table(x, y, confidence: float = 0.95) -> dict:
    """A fit where the data carry one, else the points as a table.

    Returns
    -------
    dict
        ``{"fit": PowerLawFit.to_dict(), "points": [[x, y], ...], "local_slopes": [...]}``, or with
        ``"fit": None`` and ``"reason"`` (why no fit) where there are fewer than
        :data:`MIN_POINTS` distinct x.
    """
    x, y = _checked(x, y)
    out = {"points": [[float(a), float(b)] for a, b in sorted(zip(x, y))],
           "local_slopes": local_slopes(x, y) if np.unique(x).size > 1 else []}
    try:
        out["fit"] = fit_power_law(x, y, confidence).to_dict()
    except TooFewPoints as exc:
        out["fit"] = None
        out["reason"] = str(exc)
    return out
