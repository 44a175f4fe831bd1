"""A maneuvering target: the bounded input u_T(t) of the target (2) and its exact response.

The target of (2), driven by an input (docs/maneuver.md, section 1), per coordinate c = x, y::

    p_T' = v_T,   v_T' = a_T,   a_T' = -r a_T + r u_T(t)

Every input kind the configuration offers (``target.input``) reduces to one of three array
encodings that both backends can evaluate from plain arrays (the ``Problem`` boundary):

=====================  ===================================================================
``kind`` code          ``u_T,c(t)``
=====================  ===================================================================
``KIND_NONE`` (0)      0 (the paper's unforced target (2))
``KIND_HARMONIC`` (1)  ``bias_c + amp_c sin(omega t + phase_c)``: ``constant``, ``sinusoid``
                       and ``circle``
``KIND_PIECEWISE`` (2) ``u_k`` for ``t_k <= t < t_{k+1}``, 0 before the first knot
=====================  ===================================================================

``coef`` (7,) is ``(bias_x, bias_y, amp_x, amp_y, omega, phase_x, phase_y)`` (m/s^2, m/s^2,
rad/s, rad); ``knots`` (K, 3) rows ``(t_k, ux_k, uy_k)`` (s, m/s^2), K >= 1 (one unused zero row
for the other kinds, so an array of the same rank always exists). :func:`target_trajectory` gives
the exact solution from ``(p0, v0, a0)`` for every encoding. Pure NumPy; no Taichi.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["KIND_NONE", "KIND_HARMONIC", "KIND_PIECEWISE", "KIND_NAMES", "InputEncoding",
           "encode_input", "circle_geometry", "circle_initial_state", "circle_drift_velocity",
           "input_value", "input_sup", "target_trajectory", "free_response", "target_rhs"]

KIND_NONE, KIND_HARMONIC, KIND_PIECEWISE = 0, 1, 2
KIND_NAMES = {KIND_NONE: "none", KIND_HARMONIC: "harmonic", KIND_PIECEWISE: "piecewise"}
#: Columns of ``coef``.
BIAS, AMP, OMEGA, PHASE = 0, 2, 4, 5
N_COEF = 7


@dataclass(frozen=True)
class InputEncoding:
    """A target input as plain arrays (see the module docstring).

    Attributes
    ----------
    kind : int
        ``KIND_NONE``, ``KIND_HARMONIC`` or ``KIND_PIECEWISE``.
    coef : ndarray, shape (7,)
        ``(bias_x, bias_y, amp_x, amp_y, omega, phase_x, phase_y)``; zeros unless harmonic.
    knots : ndarray, shape (K, 3)
        ``(t_k, ux_k, uy_k)``, strictly increasing t_k; one zero row unless piecewise.
    """

    kind: int
    coef: np.ndarray
    knots: np.ndarray

    def __post_init__(self):
        coef = np.ascontiguousarray(self.coef, dtype=np.float64).reshape(N_COEF)
        knots = np.ascontiguousarray(self.knots, dtype=np.float64).reshape(-1, 3)
        if self.kind not in KIND_NAMES:
            raise ValueError(f"unknown input kind code {self.kind!r} (valid: {sorted(KIND_NAMES)})")
        if len(knots) == 0:
            raise ValueError("knots needs at least one row (t, ux, uy)")
        if self.kind == KIND_PIECEWISE and np.any(np.diff(knots[:, 0]) <= 0):
            raise ValueError("piecewise knots must have strictly increasing times")
        if self.kind == KIND_PIECEWISE and knots[0, 0] < 0:
            raise ValueError("piecewise knots start at t >= 0")
        object.__setattr__(self, "coef", coef)
        object.__setattr__(self, "knots", knots)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The encoding as plain arrays for a ``Problem``.

        Returns
        -------
        dict
            ``input_kind`` int32 (1,), ``input_coef`` float64 (7,), ``input_knots`` float64 (K, 3).
        """
        return {"input_kind": np.array([self.kind], dtype=np.int32),
                "input_coef": self.coef.copy(), "input_knots": self.knots.copy()}

    @classmethod
    def from_arrays(cls, input_kind, input_coef, input_knots) -> "InputEncoding":
        """Inverse of :meth:`as_arrays`."""
        return cls(int(np.asarray(input_kind).reshape(-1)[0]), input_coef, input_knots)

    def __eq__(self, other):
        return (isinstance(other, InputEncoding) and self.kind == other.kind
                and np.array_equal(self.coef, other.coef)
                and np.array_equal(self.knots, other.knots))

    __hash__ = None


def _harmonic(bias=(0.0, 0.0), amp=(0.0, 0.0), omega=0.0, phase=(0.0, 0.0)) -> InputEncoding:
    coef = np.array([*bias, *amp, omega, *phase], dtype=np.float64)
    return InputEncoding(KIND_HARMONIC, coef, np.zeros((1, 3)))


# ----------------------------------------------------------------------------- the circle
def circle_geometry(p0, v0, speed: float, radius: float, direction: str = "ccw"):
    """The circle a ``circle`` input steers the target onto, from its initial position and heading.

    The circle passes through ``p0``, tangent to the heading of ``v0`` (``+x`` if ``v0 = 0``), its
    centre to the left of the heading (``ccw``) or to the right (``cw``). The target's angle about
    the centre is ``psi + Omega t``.

    Parameters
    ----------
    p0, v0 : array_like, shape (2,)
        Initial target position (m) and velocity (m/s).
    speed : float
        V > 0, m/s.
    radius : float
        R > 0, m.
    direction : {"ccw", "cw"}

    Returns
    -------
    center : ndarray, shape (2,)
        m.
    psi : float
        Angle of ``p0 - center``, rad.
    big_omega : float
        Angular rate ``+-V / R``, rad/s (negative for ``cw``).
    """
    p0 = np.asarray(p0, dtype=np.float64)
    v0 = np.asarray(v0, dtype=np.float64)
    heading = math.atan2(v0[1], v0[0]) if np.any(v0 != 0) else 0.0
    sgn = 1.0 if direction == "ccw" else -1.0
    psi = heading - sgn * math.pi / 2  # p0 - c points to the right of the heading for ccw
    center = p0 - radius * np.array([math.cos(psi), math.sin(psi)])
    return center, psi, sgn * speed / radius


def _circle_state(center, psi, big_omega, radius, t):
    """The pure circle ``(p, v, a)`` at times t, shape (T, 6)."""
    th = psi + big_omega * np.asarray(t, dtype=np.float64)
    c, s = np.cos(th), np.sin(th)
    out = np.empty(th.shape + (6,))
    out[..., 0] = center[0] + radius * c
    out[..., 1] = center[1] + radius * s
    out[..., 2] = -radius * big_omega * s
    out[..., 3] = radius * big_omega * c
    out[..., 4] = -radius * big_omega**2 * c
    out[..., 5] = -radius * big_omega**2 * s
    return out


def circle_initial_state(p0, v0, speed: float, radius: float, direction: str = "ccw"):
    """The initial ``(v0, a0)`` that make a ``circle`` input a pure circle from t = 0.

    ``v0 = V`` along the heading, ``a0 = V^2 / R`` towards the centre (docs/maneuver.md, 2.3).

    Returns
    -------
    v0, a0 : ndarray, shape (2,)
        m/s, m/s^2.
    """
    center, psi, big_omega = circle_geometry(p0, v0, speed, radius, direction)
    x = _circle_state(center, psi, big_omega, radius, 0.0)
    return x[2:4].copy(), x[4:6].copy()


def circle_drift_velocity(p0, v0, a0, speed: float, radius: float, r: float,
                          direction: str = "ccw") -> np.ndarray:
    """Velocity at which the circle's centre drifts when the target does not start on it, m/s.

    The mismatch ``(dv, da)`` of the initial state against :func:`circle_initial_state` decays
    through the free response of (2): the path tends to the circle moved by
    ``(dv + da / r) t``; 0 for a pure circle.

    Returns
    -------
    ndarray, shape (2,)
    """
    v_c, a_c = circle_initial_state(p0, v0, speed, radius, direction)
    return (np.asarray(v0, np.float64) - v_c) + (np.asarray(a0, np.float64) - a_c) / r


def _circle_input(center, psi, big_omega, radius, r) -> InputEncoding:
    """``u = a + a' / r`` of the pure circle as ``amp sin(Omega t + phase)`` per axis."""
    amp = radius * big_omega**2 * math.sqrt(1.0 + (big_omega / r) ** 2)
    # u_x = -R W^2 cos(th) + (R W^3 / r) sin(th);  u_y = -R W^2 sin(th) - (R W^3 / r) cos(th)
    ph_x = math.atan2(-1.0, big_omega / r)
    ph_y = math.atan2(-big_omega / r, -1.0)
    return _harmonic(amp=(amp, amp), omega=big_omega, phase=(psi + ph_x, psi + ph_y))


# ----------------------------------------------------------------------------- encoding
def encode_input(spec, r: float, p0=(0.0, 0.0), v0=(0.0, 0.0)) -> InputEncoding:
    """Turn a ``target.input`` specification into its array encoding.

    Parameters
    ----------
    spec : mapping or None
        ``None`` (no input), or exactly one of ``{"constant": [ux, uy]}``,
        ``{"sinusoid": {"amplitude": [ax, ay], "omega": w, "phase": [px, py]}}``,
        ``{"circle": {"speed": V, "radius": R, "direction": "ccw"}}``,
        ``{"piecewise": [{"t": t0, "u": [ux, uy]}, ...]}`` (a validated config's ``model_dump``).
    r : float
        Actuator constant of (1), 1/s (the circle's input depends on it).
    p0, v0 : array_like, shape (2,)
        The target's initial position and velocity (the circle starts from them).

    Returns
    -------
    InputEncoding
    """
    if spec is None:
        return InputEncoding(KIND_NONE, np.zeros(N_COEF), np.zeros((1, 3)))
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise ValueError("a target input is one of {constant: ...}, {sinusoid: ...}, "
                         "{circle: ...}, {piecewise: [...]}")
    (kind, body), = spec.items()
    if kind == "constant":
        return _harmonic(bias=tuple(float(x) for x in body))
    if kind == "sinusoid":
        phase = body.get("phase") or (0.0, 0.0)
        return _harmonic(amp=tuple(body["amplitude"]), omega=float(body["omega"]),
                         phase=tuple(phase))
    if kind == "circle":
        geo = circle_geometry(p0, v0, float(body["speed"]), float(body["radius"]),
                              body.get("direction", "ccw"))
        return _circle_input(*geo, float(body["radius"]), float(r))
    if kind == "piecewise":
        rows = [(float(k["t"]), float(k["u"][0]), float(k["u"][1])) for k in body]
        return InputEncoding(KIND_PIECEWISE, np.zeros(N_COEF), np.array(rows))
    raise ValueError(f"unknown target input kind {kind!r}")


# ----------------------------------------------------------------------------- evaluation
def input_value(enc: InputEncoding, t) -> np.ndarray:
    """u_T(t), m/s^2.

    Parameters
    ----------
    enc : InputEncoding
    t : array_like, shape (T,) or scalar
        s, t >= 0.

    Returns
    -------
    ndarray, shape (T, 2) (or (2,) for a scalar t)
    """
    t = np.asarray(t, dtype=np.float64)
    out = np.zeros(t.shape + (2,))
    if enc.kind == KIND_HARMONIC:
        c = enc.coef
        for ax in range(2):
            out[..., ax] = c[BIAS + ax] + c[AMP + ax] * np.sin(c[OMEGA] * t + c[PHASE + ax])
    elif enc.kind == KIND_PIECEWISE:
        idx = np.searchsorted(enc.knots[:, 0], t, side="right") - 1
        vals = enc.knots[np.maximum(idx, 0), 1:3]
        out[...] = np.where((idx >= 0)[..., None], vals, 0.0)
    return out


def input_sup(enc: InputEncoding, t_final: float | None = None) -> np.ndarray:
    """``sup_t |u_T,c(t)|`` per axis over ``0 <= t <= t_final`` (all t >= 0 if None), m/s^2.

    Exact: for a harmonic input the endpoints and the interior extrema of the sine; for a
    piecewise input the knots up to ``t_final`` (and 0 before the first knot).

    Returns
    -------
    ndarray, shape (2,)
    """
    if enc.kind == KIND_NONE:
        return np.zeros(2)
    if enc.kind == KIND_PIECEWISE:
        k = enc.knots if t_final is None else enc.knots[enc.knots[:, 0] <= t_final]
        return np.max(np.abs(k[:, 1:3]), axis=0) if len(k) else np.zeros(2)
    c = enc.coef
    w = c[OMEGA]
    out = np.empty(2)
    for ax in range(2):
        b, a, ph = c[BIAS + ax], c[AMP + ax], c[PHASE + ax]
        if w == 0.0:
            out[ax] = abs(b + a * math.sin(ph))
            continue
        if t_final is None or abs(w) * t_final >= 2 * math.pi:
            out[ax] = abs(b) + abs(a)
            continue
        lo, hi = sorted((ph, ph + w * t_final))
        ks = np.arange(math.ceil((lo - math.pi / 2) / math.pi),
                       math.floor((hi - math.pi / 2) / math.pi) + 1)
        args = np.concatenate(([lo, hi], math.pi / 2 + math.pi * ks))
        out[ax] = float(np.max(np.abs(b + a * np.sin(args))))
    return out


def _phi1(x):
    """``1 - exp(-x)``."""
    return -np.expm1(-x)


def _phi2(x):
    """``x - 1 + exp(-x)``, with its series where the difference cancels."""
    x = np.asarray(x, dtype=np.float64)
    small = np.abs(x) < 1e-3
    xs = np.where(small, x, 0.0)
    series = xs**2 / 2 - xs**3 / 6 + xs**4 / 24 - xs**5 / 120 + xs**6 / 720
    return np.where(small, series, x + np.expm1(-x))


def free_response(delta0, r: float, t) -> np.ndarray:
    """The unforced target (2) from ``delta0 = (p, v, a)`` (each 2-vector), exactly.

    ``a = a0 e^(-rt)``, ``v = v0 + a0 (1 - e^(-rt)) / r``,
    ``p = p0 + v0 t + a0 (rt - 1 + e^(-rt)) / r^2``.

    Parameters
    ----------
    delta0 : array_like, shape (6,)
        ``(p_x, p_y, v_x, v_y, a_x, a_y)`` at t = 0 (m, m/s, m/s^2).
    r : float
        1/s.
    t : array_like, shape (T,)
        s.

    Returns
    -------
    ndarray, shape (T, 6)
    """
    d = np.asarray(delta0, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    x = r * t
    out = np.empty(t.shape[:-1] + (6,))
    out[..., 0:2] = d[0:2] + d[2:4] * t + d[4:6] * _phi2(x) / r**2
    out[..., 2:4] = d[2:4] + d[4:6] * _phi1(x) / r
    out[..., 4:6] = d[4:6] * np.exp(-x)
    return out


def _harmonic_particular(coef, r: float, t) -> np.ndarray:
    """A particular solution of the harmonic input, (T, 6): bias part ``(b t^2/2, b t, b)``,
    sine part ``Im(A G E / (i w)^n)`` with ``G = r / (r + i w)``, ``E = exp(i (w t + phase))``."""
    t = np.asarray(t, dtype=np.float64)
    out = np.zeros(t.shape + (6,))
    w = coef[OMEGA]
    for ax in range(2):
        b, a, ph = coef[BIAS + ax], coef[AMP + ax], coef[PHASE + ax]
        if w == 0.0:  # a constant sine: part of the bias
            b, a = b + a * math.sin(ph), 0.0
        out[..., ax] = b * t**2 / 2
        out[..., 2 + ax] = b * t
        out[..., 4 + ax] = b
        if a != 0.0:
            e = a * (r / (r + 1j * w)) * np.exp(1j * (w * t + ph))
            out[..., 4 + ax] += e.imag
            out[..., 2 + ax] += (e / (1j * w)).imag
            out[..., ax] += (-e / w**2).imag
    return out


def target_trajectory(enc: InputEncoding, r: float, x0, t) -> np.ndarray:
    """Exact target state under the input, from ``x0 = (p0, v0, a0)`` at t = 0.

    Harmonic: a particular solution plus the free response of the mismatch at t = 0.
    Piecewise: the constant-input solution segment by segment, exact at every knot.

    Parameters
    ----------
    enc : InputEncoding
    r : float
        Actuator constant of (1), 1/s.
    x0 : array_like, shape (6,)
        ``(p_x, p_y, v_x, v_y, a_x, a_y)`` at t = 0.
    t : array_like, shape (T,)
        s, t >= 0, any order.

    Returns
    -------
    ndarray, shape (T, 6)
    """
    x0 = np.asarray(x0, dtype=np.float64).reshape(6)
    t = np.asarray(t, dtype=np.float64)
    if enc.kind == KIND_NONE:
        return free_response(x0, r, t)
    if enc.kind == KIND_HARMONIC:
        xp = _harmonic_particular(enc.coef, r, t)
        xp0 = _harmonic_particular(enc.coef, r, np.zeros(1))[0]
        return xp + free_response(x0 - xp0, r, t)
    # piecewise: states at the segment starts [0, t_0, t_1, ...]; u = 0 before t_0
    starts, us = enc.knots[:, 0], enc.knots[:, 1:3]
    if starts[0] > 0.0:
        starts = np.concatenate(([0.0], starts))
        us = np.concatenate(([[0.0, 0.0]], us))
    states = np.empty((len(starts), 6))
    states[0] = x0
    for k in range(1, len(starts)):
        states[k] = _constant_step(states[k - 1], us[k - 1], r, starts[k] - starts[k - 1])
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
    return _constant_step(states[idx], us[idx], r, t - starts[idx])


def _constant_step(x, u, r, tau):
    """Exact solution after ``tau`` s of a constant input u from state x (broadcast over rows)."""
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64)[..., None]
    y = r * tau
    out = np.empty(np.broadcast_shapes(x.shape, tau.shape[:-1] + (6,)))
    da = x[..., 4:6] - u
    out[..., 0:2] = x[..., 0:2] + x[..., 2:4] * tau + u * tau**2 / 2 + da * _phi2(y) / r**2
    out[..., 2:4] = x[..., 2:4] + u * tau + da * _phi1(y) / r
    out[..., 4:6] = u + da * np.exp(-y)
    return out


def target_rhs(x, u, r: float) -> np.ndarray:
    """Right-hand side of the forced target, ``(v, a, -r a + r u)``: (2) plus the input term.

    Written as ``-r a`` plus ``r u`` so that u = 0 gives the unforced derivative bit for bit.

    Parameters
    ----------
    x : ndarray, shape (6,)
    u : ndarray, shape (2,)
    r : float

    Returns
    -------
    ndarray, shape (6,)
    """
    x = np.asarray(x, dtype=np.float64)
    d = np.empty(6)
    d[0:4] = x[2:6]
    d[4:6] = -r * x[4:6] + r * np.asarray(u, dtype=np.float64)
    return d
