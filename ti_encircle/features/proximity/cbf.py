"""The safety filter's device code (``safety.method: cbf``, docs/collisions.md "Safety filter (cbf)").

Agent i's filtered input is the solution of the per-agent quadratic programme

    min |u - u_nom,i|^2   s.t.   n_ij . u >= c_ij  (each kept neighbour j, and the target),
                                 |u_x|, |u_y| <= a_max

where u_nom,i is the input of (21) (with the features' terms added) and each row comes from the
third-order barrier h_ij = |p_i - p_j|^2 - d_s^2 of the plant (1) (p' = v, v' = a,
a' = -r a + r u): with Dp, Dv, Da the relative position, velocity and acceleration,

    h = |Dp|^2 - d_s^2,  h' = 2 Dp.Dv,  h'' = 2 (|Dv|^2 + Dp.Da),
    h''' = 2 (3 Dv.Da - r Dp.Da) + 2 r Dp.(u_i - u_j)

and the constraint h''' + c2 h'' + c1 h' + c0 h >= 0 ((s + g1)(s + g2)(s + g3) = s^3 + c2 s^2 +
c1 s + c0, ``safety.rates``) is affine in u. Writing F for all its terms but the input's, agent i
takes half of a neighbour's, n . u_i >= -F / (4 r d) (n = Dp / d, d = |Dp|), and all of the
target's, n . u_i >= -F / (2 r d) (the target's jerk is -r a_T, its model (2)). The rows kept are
the ``max_neighbours`` nearest sensed agents (within ``sensing_radius``; ties: smaller index) plus
the target.

The programme is solved exactly by enumerating the active sets of a 2-D problem: u_nom, its
projection onto each row's line, each pair of rows' intersection; the feasible candidate closest
to u_nom is the optimum (strictly convex objective). Infeasible (neighbours pressing from
opposite sides, or more than the box can give): every row's c is lowered by the least common
shift delta that makes the programme feasible within the box (the least of max_k (c_k - n_k.u)
over the box, found exactly at the vertices of its pieces, :func:`func_least_shift`), and that
programme is solved: the input stays in the box and every constraint is
violated by at most delta (counted: ``infeasible``; the largest delta kept). Importing this
module compiles nothing.
"""

import taichi as ti

from .cbf_config import PRM
from .grid import OUT

__all__ = ["func_cbf_filter", "func_cbf_integral_rate", "ROW", "CNT"]

#: Words per kept row in ``cbf_rows[b, i]``: n_x, n_y, c, d^2.
ROW = 4
#: ``cbf_cnt[b]``: the last time with an infeasible programme and the count of such
#: evaluations, then the largest relaxation delta (m/s^2) and a word unused.
CNT = (0, 1, 2, 3)
#: Relative tolerance of a row's feasibility test.
FEAS_TOL = 1e-9


@ti.func
def func_barrier_row(dpx, dpy, dvx, dvy, dax, day, prm: ti.template(), share, i, j):
    """(n_x, n_y, c) of one barrier row n . u_i >= c (see the module docstring); ``share`` 0.5
    for a neighbour, 1 for the target. Coincident points take n along x (larger index to +x)."""
    r = prm[PRM.r]
    d2 = dpx * dpx + dpy * dpy
    d = ti.sqrt(d2)
    nx = ti.select(i > j, 1.0, -1.0)
    ny = 0.0
    if d2 > 0.0:
        nx = dpx / d
        ny = dpy / d
    ds = prm[PRM.radius]
    h0 = d2 - ds * ds
    h1 = 2.0 * (dpx * dvx + dpy * dvy)
    m = dpx * dax + dpy * day
    h2 = 2.0 * (dvx * dvx + dvy * dvy + m)
    h3 = 2.0 * (3.0 * (dvx * dax + dvy * day) - r * m)  # the drift of h'''
    f = h3 + prm[PRM.c2] * h2 + prm[PRM.c1] * h1 + prm[PRM.c0] * h0
    c = -share * f / (2.0 * r * ti.max(d, 1e-12 * ds))
    return nx, ny, c


@ti.func
def func_share(prm: ti.template(), i, j):
    """Agent i's share of the pair (i, j)'s constraint: 1/2, or all of it where j is the leader
    (row 0) with ``safety.leader_priority`` (the leader is then not filtered)."""
    share = 0.5
    if j == 0 and prm[PRM.lead] > 0.0:
        share = 1.0
    return share


@ti.func
def func_keep(rows: ti.template(), b, i, base, count, kmax, nx, ny, c, d2):
    """Insert a row into agent i's kept agent rows (from row ``base``), sorted by d^2 (a tie
    keeps the earlier, smaller index); at most ``kmax`` kept. Returns the new count."""
    pos = count
    if count == kmax:
        pos = -1
        if d2 < rows[b, i, ROW * (base + kmax - 1) + 3]:
            pos = kmax - 1
    if pos >= 0:
        while pos > 0 and rows[b, i, ROW * (base + pos - 1) + 3] > d2:
            for w in ti.static(range(ROW)):
                rows[b, i, ROW * (base + pos) + w] = rows[b, i, ROW * (base + pos - 1) + w]
            pos -= 1
        rows[b, i, ROW * (base + pos) + 0] = nx
        rows[b, i, ROW * (base + pos) + 1] = ny
        rows[b, i, ROW * (base + pos) + 2] = c
        rows[b, i, ROW * (base + pos) + 3] = d2
    return ti.min(count + 1, kmax)


@ti.func
def func_row(rows: ti.template(), b, i, k, nb, amax, shift):
    """Row k of agent i's programme: the kept rows (k < nb; the target's first), each relaxed by
    ``shift`` (m/s^2), then the box's four rows u_x >= -a, -u_x >= -a, u_y >= -a, -u_y >= -a."""
    ax = 0.0
    ay = 0.0
    c = -amax
    if k < nb:
        ax = rows[b, i, ROW * k]
        ay = rows[b, i, ROW * k + 1]
        c = rows[b, i, ROW * k + 2] - shift
    else:
        kb = k - nb
        if kb < 2:
            ax = ti.select(kb == 0, 1.0, -1.0)
        else:
            ay = ti.select(kb == 2, 1.0, -1.0)
    return ax, ay, c


@ti.func
def func_solve(rows: ti.template(), b, i, nb, amax, shift, u0x, u0y):
    """The exact solution of the programme (module docstring) by its active sets: (found, u_x,
    u_y); the box is in it where ``amax`` > 0 (else the rows alone)."""
    nr = nb + ti.select(amax > 0.0, 4, 0)
    best = ti.math.inf
    fx = u0x
    fy = u0y
    found = 0
    side = nr + 1
    for idx in range(side * side):
        k = idx // side - 1  # -1: u_nom; k == l: row k's projection; k < l: rows k, l
        l = idx % side - 1
        ok = 0
        ux = u0x
        uy = u0y
        if k == -1 and l == -1:
            ok = 1
        elif k >= 0 and k == l:
            ax, ay, c = func_row(rows, b, i, k, nb, amax, shift)
            viol = c - (ax * u0x + ay * u0y)
            if viol > 0.0:
                ok = 1
                ux = u0x + viol * ax / (ax * ax + ay * ay)
                uy = u0y + viol * ay / (ax * ax + ay * ay)
        elif k >= 0 and k < l:
            ax, ay, c = func_row(rows, b, i, k, nb, amax, shift)
            bx, by, e = func_row(rows, b, i, l, nb, amax, shift)
            det = ax * by - ay * bx
            if ti.abs(det) > 1e-12:
                ok = 1
                ux = (c * by - ay * e) / det
                uy = (ax * e - c * bx) / det
        if ok == 1:
            dist = (ux - u0x) * (ux - u0x) + (uy - u0y) * (uy - u0y)
            if dist < best:
                feas = 1
                for q in range(nr):
                    ax, ay, c = func_row(rows, b, i, q, nb, amax, shift)
                    if ax * ux + ay * uy < c - FEAS_TOL * (1.0 + ti.abs(c)):
                        feas = 0
                if feas == 1:
                    best = dist
                    fx = ux
                    fy = uy
                    found = 1
        if found == 1 and idx == 0:
            break  # u_nom itself is feasible
    return found, fx, fy


@ti.func
def func_delta(rows: ti.template(), b, i, nb, ux, uy):
    """max_k (c_k - n_k . u) over agent i's first ``nb`` kept rows at u, m/s^2."""
    m = -ti.math.inf
    for k in range(nb):
        m = ti.max(m, rows[b, i, ROW * k + 2] - (rows[b, i, ROW * k] * ux
                                                + rows[b, i, ROW * k + 1] * uy))
    return m


@ti.func
def func_least_shift(rows: ti.template(), b, i, nb, amax):
    """The least common shift delta = min over the box of max_k (c_k - n_k . u), m/s^2: the
    convex, piecewise linear max is least at a vertex of its pieces in the box, a box corner,
    a point of a box side where two rows' pieces cross, or a point where three cross; each is
    tried (O(nb^3) candidates)."""
    best = ti.math.inf
    for s in range(4):  # the corners
        best = ti.min(best, func_delta(rows, b, i, nb, ti.select(s % 2 == 0, amax, -amax),
                                       ti.select(s < 2, amax, -amax)))
    for k in range(nb):
        for l in range(k + 1, nb):
            ex = rows[b, i, ROW * k] - rows[b, i, ROW * l]  # (n_k - n_l) . u = c_k - c_l
            ey = rows[b, i, ROW * k + 1] - rows[b, i, ROW * l + 1]
            f = rows[b, i, ROW * k + 2] - rows[b, i, ROW * l + 2]
            for s in range(4):  # the sides u_x = +-a, u_y = +-a
                side = ti.select(s % 2 == 0, amax, -amax)
                ux = side
                uy = side
                ok = 0
                if s < 2 and ti.abs(ey) > 1e-12:
                    uy = (f - ex * side) / ey
                    ok = 1
                elif s >= 2 and ti.abs(ex) > 1e-12:
                    ux = (f - ey * side) / ex
                    ok = 1
                if ok == 1 and ti.abs(ux) <= amax and ti.abs(uy) <= amax:
                    best = ti.min(best, func_delta(rows, b, i, nb, ux, uy))
            for m in range(l + 1, nb):
                gx = rows[b, i, ROW * k] - rows[b, i, ROW * m]
                gy = rows[b, i, ROW * k + 1] - rows[b, i, ROW * m + 1]
                e = rows[b, i, ROW * k + 2] - rows[b, i, ROW * m + 2]
                det = ex * gy - ey * gx
                if ti.abs(det) > 1e-12:
                    ux = (f * gy - ey * e) / det
                    uy = (ex * e - f * gx) / det
                    if ti.abs(ux) <= amax and ti.abs(uy) <= amax:
                        best = ti.min(best, func_delta(rows, b, i, nb, ux, uy))
    return ti.max(best, 0.0)


@ti.func
def func_cbf_filter(prm: ti.template(), rows: ti.template(), du: ti.template(),
                    cnt: ti.template(), lists: ti.template(), out: ti.template(),
                    src: ti.template(), tsrc: ti.template(), b, i, t, u):
    """Agent i's filtered input (the 2-vector u of (21) in, m/s^2), from the states in ``src``
    (B, N, 20), ``tsrc`` (B, 6) and the proximity grid's ``lists`` and ``out`` (a member whose
    lists did not fit scans every agent). ``prm``: :data:`.cbf_config.PRM`; ``rows``: the
    scratch of kept rows. Writes the change to ``du[b, i]`` and counts infeasible evaluations
    and the largest relaxation in ``cnt[b]`` (:data:`CNT`)."""
    n = src.shape[1]
    kmax = ti.cast(prm[PRM.kmax], ti.i32)
    p = ti.Vector([ti.cast(src[b, i, 0], ti.f64), ti.cast(src[b, i, 1], ti.f64),
                   ti.cast(src[b, i, 2], ti.f64), ti.cast(src[b, i, 3], ti.f64),
                   ti.cast(src[b, i, 4], ti.f64), ti.cast(src[b, i, 5], ti.f64)])
    valid = out[b, OUT.valid] == 1.0
    q0 = 0
    q1 = n
    if valid:
        q0 = lists[b, i]
        q1 = lists[b, i + 1]
    base = 0  # the target's row first (full responsibility), then the kept agents by distance
    if prm[PRM.target] > 0.0:
        dpx = p[0] - ti.cast(tsrc[b, 0], ti.f64)
        dpy = p[1] - ti.cast(tsrc[b, 1], ti.f64)
        d2 = dpx * dpx + dpy * dpy
        if d2 < prm[PRM.sense2]:
            nx, ny, c = func_barrier_row(
                dpx, dpy, p[2] - ti.cast(tsrc[b, 2], ti.f64), p[3] - ti.cast(tsrc[b, 3], ti.f64),
                p[4] - ti.cast(tsrc[b, 4], ti.f64), p[5] - ti.cast(tsrc[b, 5], ti.f64), prm, 1.0,
                i, n)
            rows[b, i, 0] = nx
            rows[b, i, 1] = ny
            rows[b, i, 2] = c
            rows[b, i, 3] = d2
            base = 1
    count = 0
    for q in range(q0, q1):
        j = q
        if valid:
            j = lists[b, q]
        if j != i:
            dpx = p[0] - ti.cast(src[b, j, 0], ti.f64)
            dpy = p[1] - ti.cast(src[b, j, 1], ti.f64)
            d2 = dpx * dpx + dpy * dpy
            if d2 < prm[PRM.sense2]:
                nx, ny, c = func_barrier_row(
                    dpx, dpy, p[2] - ti.cast(src[b, j, 2], ti.f64),
                    p[3] - ti.cast(src[b, j, 3], ti.f64), p[4] - ti.cast(src[b, j, 4], ti.f64),
                    p[5] - ti.cast(src[b, j, 5], ti.f64), prm, func_share(prm, i, j), i, j)
                count = func_keep(rows, b, i, base, count, kmax, nx, ny, c, d2)
    nb = base + count
    amax = prm[PRM.amax]
    # the programme itself; infeasible: every row relaxed by the least common shift delta that
    # makes it feasible within the box (:func:`func_least_shift`), with a margin for rounding
    found, fx, fy = func_solve(rows, b, i, nb, amax, 0.0, u[0], u[1])
    if i == 0 and prm[PRM.lead] > 0.0:  # the leader's priority: its input (21) unfiltered
        found = 1
        fx = u[0]
        fy = u[1]
    if found == 0:
        if ti.atomic_max(cnt[b, CNT[0]], t) < t:  # once per evaluation
            ti.atomic_add(cnt[b, CNT[1]], 1.0)
        delta = func_least_shift(rows, b, i, nb, amax)
        ti.atomic_max(cnt[b, CNT[2]], delta)  # the largest relaxation, m/s^2
        eps = 1e-12
        while found == 0 and eps < 1e-3:  # the vertex itself may miss by rounding
            found, fx, fy = func_solve(rows, b, i, nb, amax, delta * (1.0 + eps) + 1e-300,
                                       u[0], u[1])
            eps *= 1000.0
    du[b, i, 0] = fx - u[0]
    du[b, i, 1] = fy - u[1]
    return ti.Vector([fx, fy])


@ti.func
def func_cbf_integral_rate(pk: ti.template(), b, i, rate):
    """The rate of the integral of (20): held at 0 while the filter changes agent i's input
    (``safety.hold_integral``)."""
    if pk.cbf_prm[PRM.hold] > 0.0:
        if pk.cbf_du[b, i, 0] != 0.0 or pk.cbf_du[b, i, 1] != 0.0:
            rate = 0.0
    return rate
