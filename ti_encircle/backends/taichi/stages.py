"""The stages of a step, one ``ti.func`` per paper equation, shared by both schemes' kernels.

Each is named like its NumPy counterpart in :mod:`ti_encircle.backends.numpy.stages` (``func_x``
here, ``x`` there; docs/equations.md maps them). Arguments are the kernels' ndarrays (``b`` the
ensemble member, ``i`` the agent: 0 the leader, 1..M the followers) in the column layout of
:mod:`ti_encircle.problem.build`. Observer columns ``c`` run 0..11: (phi_p, phi_v, phi_a) of the target
observer (9), then (p_hat, v_hat, a_hat) of the leader observer (16), each (x, y).
"""

import taichi as ti

from ...problem.build import INTEGRAL, K1, K2, K3, PHI, PSI, COS, SIN


@ti.func
def func_sign(x):
    """sign(x) with sign(0) = 0 (docs/model.md notation)."""
    return ti.select(x > 0.0, 1.0, ti.select(x < 0.0, -1.0, 0.0))


@ti.func
def func_reference_state(target: ti.template(), agents: ti.template(), b, c: ti.template()):
    """What observer column ``c`` estimates, (10): the target's state for (9) (c < 6), the
    leader's (agent 0 of ``agents``) for (16). ``c`` is a Python int (a ``ti.static`` loop:
    the entry itself, in the arrays' dtype) or a run-time index (a float64 value)."""
    if ti.static(isinstance(c, int)):
        if ti.static(c < 6):
            return target[b, c]
        else:
            return agents[b, 0, c - 6]
    else:
        ref = 0.0
        if c < 6:
            ref = target[b, c]
        else:
            ref = agents[b, 0, c - 6]
        return ref


@ti.func
def func_observer_residuals(state: ti.template(), target: ti.template(), indptr: ti.template(),
                            indices: ti.template(), a0: ti.template(), b, i):
    """The arguments of sig^2 and sign in (9) and (16) for follower ``i`` (1..M), a 12-vector.

    z_i = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref), summed over the CSR row of follower i
    (docs/model.md erratum 1: the sum runs over the neighbours j), ref from
    :func:`func_reference_state`. A gather: no atomics, deterministic.
    """
    q = i - 1
    z = ti.Vector.zero(ti.f64, 12)
    for e in range(indptr[q], indptr[q + 1]):
        j = indices[e] + 1
        for c in ti.static(range(12)):
            z[c] += state[b, i, PHI + c] - state[b, j, PHI + c]
    pin = a0[q]
    for c in ti.static(range(12)):
        z[c] += pin * (state[b, i, PHI + c] - func_reference_state(target, state, b, c))
    return z


@ti.func
def func_observer_stiffness(params: ti.template(), b, i, z):
    """max over levels and coordinates of 2 g |z| (g = alpha for (9), gamma for (16)); the
    engine multiplies it by max_i sum_j |H_ij| for the sub-step rule."""
    rho = 0.0
    for obs in ti.static(range(2)):
        for lvl in ti.static(range(3)):
            g = params[b, i, 6 * obs + lvl]
            for c in ti.static(range(2)):
                rho = ti.max(rho, 2.0 * g * ti.abs(z[6 * obs + 2 * lvl + c]))
    return rho


@ti.func
def func_observer_drift(src: ti.template(), r, r_sign, b, i, col):
    """The linear cascade term of observer column ``col`` (0..11) of follower i in (9), (16):
    phi_v, phi_a, -r phi_a (the same for the leader observer with r_sign r, docs/model.md
    erratum 2: r_sign is -1 unless the printed +r is asked for). ``col`` may be a run-time index:
    one copy of this code then serves all twelve columns (the implicit kernel's compile time)."""
    drift = 0.0
    if (col % 6) // 2 < 2:
        drift = src[b, i, PHI + col + 2]
    elif col < 6:
        drift = -r * src[b, i, PHI + col]
    else:
        drift = r_sign * r * src[b, i, PHI + col]
    return drift


@ti.func
def func_observer_errors(state: ti.template(), target: ti.template(), b, i):
    """Squared (max_l ||phi_l - x_T,l||, max_l ||hat_l - x_0,l||) of follower ``i``, l = p, v, a
    (the square roots are taken where they are recorded)."""
    et = 0.0
    el = 0.0
    for lvl in ti.static(range(3)):
        dx = state[b, i, PHI + 2 * lvl] - target[b, 2 * lvl]
        dy = state[b, i, PHI + 2 * lvl + 1] - target[b, 2 * lvl + 1]
        et = ti.max(et, dx * dx + dy * dy)
        dx = state[b, i, PSI + 2 * lvl] - state[b, 0, 2 * lvl]
        dy = state[b, i, PSI + 2 * lvl + 1] - state[b, 0, 2 * lvl + 1]
        el = ti.max(el, dx * dx + dy * dy)
    return et, el


@ti.func
def func_leader_errors(src: ti.template(), target: ti.template(), leader_offset: ti.template(), b):
    """The leader's errors (18), (e_p, e_v, e_a) as a 6-vector: its offset from the target less
    its slot l (cos theta0, sin theta0)."""
    e = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(6)):
        e[c] = src[b, 0, c] - target[b, c]
    e[0] -= leader_offset[b, 0]
    e[1] -= leader_offset[b, 1]
    return e


@ti.func
def func_follower_errors(src: ti.template(), params: ti.template(), b, i):
    """The errors (19) of follower i, (e_p, e_v, e_a) as a 6-vector: its slot is the leader's
    offset from the target rotated by 2 pi i / N (docs/model.md erratum 5), both taken from the
    follower's own observers: e_l = x_l - phi_l - R_i (hat_l - phi_l)."""
    co = params[b, i, COS]
    si = params[b, i, SIN]
    e = ti.Vector.zero(ti.f64, 6)
    for lvl in ti.static(range(3)):  # in float64 also where the state is stored in float32
        phx = ti.cast(src[b, i, PHI + 2 * lvl], ti.f64)
        phy = ti.cast(src[b, i, PHI + 2 * lvl + 1], ti.f64)
        dx = ti.cast(src[b, i, PSI + 2 * lvl], ti.f64) - phx
        dy = ti.cast(src[b, i, PSI + 2 * lvl + 1], ti.f64) - phy
        e[2 * lvl] = src[b, i, 2 * lvl] - phx - (co * dx - si * dy)
        e[2 * lvl + 1] = src[b, i, 2 * lvl + 1] - phy - (si * dx + co * dy)
    return e


@ti.func
def func_leader_feedforward(src: ti.template(), params: ti.template(), leader_offset: ti.template(),
                            r, b, i):
    """``R_i u^_0`` of follower i (``controller.leader_feedforward``, issue 28), a 2-vector, m/s^2:
    the leader's control (21) without its switching term, ``u^_0 = e^_a0 - (k3_0 e^_a0 + k2_0 e^_v0
    + k1_0 e^_p0) / r``, from the follower's estimates ``e^_p0 = (p^ - phi_p) - l (cos theta0,
    sin theta0)``, ``e^_v0 = v^ - phi_v``, ``e^_a0 = a^ - phi_a``, turned to its slot. The same
    operations as :func:`ti_encircle.features.leader_feedforward.numpy.leader_feedforward`."""
    u0 = ti.Vector.zero(ti.f64, 2)
    for c in ti.static(range(2)):
        ep = (ti.cast(src[b, i, PSI + c], ti.f64) - ti.cast(src[b, i, PHI + c], ti.f64)) - leader_offset[b, c]
        ev = ti.cast(src[b, i, PSI + 2 + c], ti.f64) - ti.cast(src[b, i, PHI + 2 + c], ti.f64)
        ea = ti.cast(src[b, i, PSI + 4 + c], ti.f64) - ti.cast(src[b, i, PHI + 4 + c], ti.f64)
        w = params[b, 0, K3] * ea + params[b, 0, K2] * ev + params[b, 0, K1] * ep
        u0[c] = ea - w / r
    co = params[b, i, COS]
    si = params[b, i, SIN]
    f = ti.Vector.zero(ti.f64, 2)
    f[0] = co * u0[0] - si * u0[1]
    f[1] = si * u0[0] + co * u0[1]
    return f


@ti.func
def func_sliding_surface(src: ti.template(), params: ti.template(), b, i, e, c: ti.template()):
    """Coordinate c of the sliding surface (20) of agent i: (w, I, s) with the integrand
    ``w = k3 e_a + k2 e_v + k1 e_p``, the integral I so far and ``s = e_a + I``."""
    w = params[b, i, K3] * e[4 + c] + params[b, i, K2] * e[2 + c] + params[b, i, K1] * e[c]
    integral = src[b, i, INTEGRAL + c]
    return w, integral, e[4 + c] + integral


@ti.func
def func_control_law(e_a, w, r, sigma, switch):
    """The control (21), ``u = e_a - w / r - (sigma / r) switch``: ``switch = sign(s)`` in the
    explicit scheme, the projection zeta in the implicit one (0 gives its nominal input)."""
    return e_a - w / r - sigma / r * switch


@ti.func
def func_agent_dynamics(src: ti.template(), dst: ti.template(), b, i, c: ti.template(), u, new_i, r, h):
    """Euler step of (1), (3), (4), x' = A x + B u (p' = v, v' = a, a' = -r a + r u), for
    coordinate c of agent i, and the sliding-surface integral's new value ``new_i``; returns the
    sum of the values written (non-finite if any of them is)."""
    p = src[b, i, c]
    v = src[b, i, 2 + c]
    a = src[b, i, 4 + c]
    new_p = p + h * v
    new_v = v + h * a
    new_a = a + h * (-r * a + r * u)
    dst[b, i, c] = new_p
    dst[b, i, 2 + c] = new_v
    dst[b, i, 4 + c] = new_a
    dst[b, i, INTEGRAL + c] = new_i
    return new_p + new_v + new_a + new_i


@ti.func
def func_target_dynamics(src: ti.template(), dst: ti.template(), r, b, h):
    """Euler step of the target (2), which has no input. Returns the sum written."""
    total = 0.0
    for c in ti.static(range(2)):
        p = src[b, c]
        v = src[b, 2 + c]
        a = src[b, 4 + c]
        dst[b, c] = p + h * v
        dst[b, 2 + c] = v + h * a
        dst[b, 4 + c] = a - h * r * a
        total += dst[b, c] + dst[b, 2 + c] + dst[b, 4 + c]
    return total


@ti.func
def func_record_index(k, n_steps, rec_interval):
    """Index of step k in the record arrays, or -1: steps 0, rec, 2 rec, ... and always n_steps
    (the only place this rule is written: both kernels and the per-step launch use it)."""
    j = ti.cast(-1, ti.i64)
    if k % rec_interval == 0:
        j = k // rec_interval
    elif k == n_steps:
        j = k // rec_interval + 1
    return j
