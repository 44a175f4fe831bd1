"""The numeric form of a scenario: the arrays every backend consumes.

A :class:`Problem` is built from a validated :class:`~ti_encircle.config.ScenarioConfig` and its
:class:`~ti_encircle.topology.Topology`. It holds only plain NumPy arrays and numbers, so the Taichi
engine and the NumPy reference share their inputs but no step code.

Column layouts
--------------
``state`` (B, N, 20), row 0 the leader, rows 1..M the followers:

=======  ==========================================================================
columns  quantity
=======  ==========================================================================
0..5     agent state x = (p_x, p_y, v_x, v_y, a_x, a_y) of (1), (3), (4)
6..11    target observer (9): (phi_p, phi_v, phi_a), each a 2-vector (followers)
12..17   leader observer (16): (p_hat, v_hat, a_hat), each a 2-vector (followers)
18..19   the integral term of the sliding surface (20)
=======  ==========================================================================

``params`` (B, N, 18): 0..2 alpha (p, v, a), 3..5 beta, 6..8 gamma, 9..11 kappa (zero for the
leader), 12 k1, 13 k2, 14 k3, 15 sigma, 16 cos(2 pi i / N), 17 sin(2 pi i / N) (the rotation of (19)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.gains import LEVELS, observer_gains, per_agent, sor_omega
from ..features.communication.spec import comm_spec
from .sampling import sampled_spec
from .scheme_choice import choose_scheme

STATE_WIDTH = 20
X, PHI, PSI, INTEGRAL = 0, 6, 12, 18
N_PARAMS = 18
ALPHA, BETA, GAMMA, KAPPA = 0, 3, 6, 9
K1, K2, K3, SIGMA, COS, SIN = 12, 13, 14, 15, 16, 17
#: Implicit scheme, ``newton_cg``: sweeps of a step before its first Newton step, and the most
#: Newton steps in one step (the sweeps go on alone after that).
NEWTON_AFTER = 8
NEWTON_MAX = 100

#: Names of the 20 state columns, used in error messages.
STATE_COLUMNS = tuple(
    [f"agent {q}[{c}]" for q in ("p", "v", "a") for c in "xy"]
    + [f"target-observer phi_{q}[{c}]" for q in LEVELS for c in "xy"]
    + [f"leader-observer {q}_hat[{c}]" for q in LEVELS for c in "xy"]
    + [f"sliding-surface integral[{c}]" for c in "xy"]
)


@dataclass
class Problem:
    """All numbers of one scenario, as arrays (see the module docstring for column layouts).

    Attributes
    ----------
    n_followers : int
        M, the number of followers; ``n_agents`` = M + 1.
    batch : int
        B, the number of ensemble members advanced together (1 for a single run).
    r : float
        Actuator constant r of (1), 1/s.
    dt : float
        Outer time step, s.
    n_steps : int
        Number of outer steps, ``round(t_final / dt)``.
    record_steps : ndarray of int64, shape (R,)
        Outer steps at which the state is recorded: 0, rec, 2 rec, ... and always ``n_steps``.
    leader_r_sign : float
        -1 for the corrected leader observer (16) (docs/model.md erratum 2), +1 for the printed ``+r``.
    substep_limit, max_substeps : float, int
        Sub-step rule: ``n_k = max(1, ceil(dt * rho / substep_limit))``, at most ``max_substeps``.
    settle_tol : float
        Observer settling tolerance, m (and m/s, m/s^2).
    scheme : {"explicit", "implicit", "sampled"}
        The discrete scheme (docs/model.md, "The discrete schemes").
    implicit_tol, implicit_max_sweeps : float, int
        Implicit scheme: the observer solve stops when no state changes by more than
        ``implicit_tol`` over a sweep, or after ``implicit_max_sweeps`` sweeps.
    implicit_omega : float
        Over-relaxation factor of the sweeps (the engine lowers it where it cycles).
    implicit_solver : {"newton_cg", "gauss_seidel"}
        Whether a semismooth Newton step (solved by CG) follows each sweep after the first
        :data:`NEWTON_AFTER` sweeps of a step (:mod:`ti_encircle.backends.taichi.observer_solve`).
    indptr, indices : ndarray of int32, shapes (M+1,), (nnz,)
        CSR rows of the follower adjacency a_ij, 0-based follower indices.
    a0 : ndarray of float64, shape (M,)
        Pinning gains a_i0 (1 where follower i hears the leader).
    row_abs_sum_max : float
        max_i sum_j |H_ij| = max_i (2 deg_i + a_i0), the Gershgorin bound of H.
    params : ndarray, shape (B, N, 18)
    leader_offset : ndarray, shape (B, 2)
        l (cos theta0, sin theta0), m: the leader's slot relative to the target (18).
    state0 : ndarray, shape (B, N, 20)
    target0 : ndarray, shape (B, 6)
    proximity : ProximitySpec or None
        :class:`ti_encircle.features.proximity.config.ProximitySpec`: proximity measured every step and,
        with ``proximity.avoid``, the push added to (21) (docs/collisions.md); None: neither.
    input_kind : int
        The target's input u_T(t) of (2) with input (docs/maneuver.md, 1.6): 0 none (the paper),
        1 harmonic, 2 piecewise (:mod:`ti_encircle.features.target_input.model`); shared by the members.
    input_coef : ndarray, shape (7,)
        ``(bias_x, bias_y, amp_x, amp_y, omega, phase_x, phase_y)``, m/s^2, rad/s, rad.
    input_knots : ndarray, shape (K, 3)
        Rows ``(t_k, ux_k, uy_k)`` of a piecewise input (s, m/s^2); one zero row otherwise.
    omega : float
        ``controller.omega``, rad/s: the slots turn, ``theta_i(t) = theta_i + omega t``.
    """

    n_followers: int
    batch: int
    r: float
    dt: float
    n_steps: int
    record_steps: np.ndarray
    leader_r_sign: float
    substep_limit: float
    max_substeps: int
    settle_tol: float
    indptr: np.ndarray
    indices: np.ndarray
    a0: np.ndarray
    row_abs_sum_max: float
    params: np.ndarray
    leader_offset: np.ndarray
    state0: np.ndarray
    target0: np.ndarray
    l: float = 2.0
    theta0: float = math.pi / 5
    scheme: str = "explicit"
    implicit_tol: float = 1e-12
    implicit_max_sweeps: int = 1000
    implicit_omega: float = 1.0
    implicit_solver: str = "newton_cg"
    extra: dict = field(default_factory=dict)
    proximity: object = None  # config.collisions.ProximitySpec; None: not measured (docs/collisions.md)
    input_kind: int = 0
    input_coef: np.ndarray = field(default_factory=lambda: np.zeros(7))
    input_knots: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    omega: float = 0.0
    #: imperfect communication (:class:`ti_encircle.features.communication.spec.CommSpec`); None: the perfect graph
    comm: object = None
    #: the sampled scheme's exchange (:class:`ti_encircle.problem.sampling.SampledSpec`); None:
    #: another scheme
    sampled: object = None
    #: ``output.observer_components``: also record the observers' per-level, per-axis errors.
    observer_components: bool = False
    #: ``controller.leader_feedforward``: the followers' (21) adds ``R_i u_0^`` (issue 28)
    leader_feedforward: bool = False
    #: ``controller.slots.assign``: ``index`` (follower i takes slot i, the paper) or ``bearing``
    #: (:mod:`ti_encircle.problem.slots`)
    slot_assign: str = "index"
    #: with ``bearing``: (B, N) int64, agent i's slot in member b (``params`` holds its rotation);
    #: None: agent i holds slot i
    slot_of: object = None
    #: ``{name: spec}`` of the registered features the configuration turns on
    #: (:func:`ti_encircle.features.registry.specs`); the features older than the registry also
    #: keep the fields above, which they read (:meth:`~ti_encircle.features.base.Feature.spec_of`)
    features: dict = field(default_factory=dict)

    @property
    def n_agents(self) -> int:
        """N = M + 1, leader included."""
        return self.n_followers + 1

    @property
    def t_final(self) -> float:
        """End time of the run, s."""
        return self.n_steps * self.dt


def follower_positions(cfg, seed: int | None = None) -> np.ndarray:
    """Initial follower positions, (M, 2) m: the explicit list or the seeded random layout.

    ``seed``: draw the layout ``followers.init`` with this seed instead of its own (an ensemble's
    ``perturb.follower_layout``: member b draws with ``init.seed + b``)."""
    f = cfg.followers
    if f.p0 is not None:
        return np.asarray(f.p0, dtype=np.float64).reshape(f.count, 2)
    return layout_positions(f.init, f.count, f.init.seed if seed is None else seed)


def layout_positions(init, count: int, seed: int) -> np.ndarray:
    """``count`` positions, (count, 2) m, of the layout ``init`` (a ``followers.init``) drawn
    with ``seed``."""
    rng = np.random.default_rng(seed)
    center = np.asarray(init.center, dtype=np.float64)
    if init.distribution == "uniform_box":
        box = np.asarray(init.box, dtype=np.float64)
        return rng.uniform(box[:, 0], box[:, 1], size=(count, 2))
    if init.distribution == "uniform_disk":
        rad = init.radius * np.sqrt(rng.uniform(size=count))
        ang = rng.uniform(0.0, 2 * math.pi, size=count)
        return center + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    if init.distribution == "jittered_grid":
        return center + _jittered_grid(init, count, rng)
    return center + rng.normal(scale=init.radius, size=(count, 2))


def _jittered_grid(init, count: int, rng) -> np.ndarray:
    """Offsets from the centre, (count, 2) m: the cells of the smallest square grid of pitch
    ``spacing`` with ``count`` cells outside the ``hole``, in a random order, jittered."""
    h = float(init.spacing)
    jitter = 0.25 * h if init.jitter is None else float(init.jitter)
    side = max(1, math.ceil(math.sqrt(count)))
    while True:
        ax = (np.arange(side) - 0.5 * (side - 1)) * h
        cells = np.stack(np.meshgrid(ax, ax, indexing="ij"), axis=-1).reshape(-1, 2)
        cells = cells[np.hypot(cells[:, 0], cells[:, 1]) >= float(init.hole)]
        if len(cells) >= count:
            break
        side += 1
    pick = cells[rng.permutation(len(cells))[:count]]
    return pick + rng.uniform(-jitter, jitter, size=(count, 2))


def _per_follower_vec(value, m: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=np.float64), (m, 2)).copy()


def build_problem(cfg, topology, scheme: str | None = None) -> Problem:
    """Turn a validated configuration and its topology into a :class:`Problem` (B = 1).

    Parameters
    ----------
    cfg : ScenarioConfig
    topology : Topology
    scheme : {"explicit", "implicit", "sampled"}, optional
        The scheme resolved by :func:`ti_encircle.problem.scheme_choice.choose_scheme`; by default
        ``integration.scheme``, with ``auto`` resolved here.

    Returns
    -------
    Problem
    """
    m = cfg.followers.count
    n = m + 1
    integ = cfg.integration
    if scheme is None:
        scheme = str(integ.scheme)
        if scheme == "auto":
            scheme = choose_scheme(cfg, topology).scheme
    n_steps = int(round(integ.t_final / integ.dt))
    rec = integ.record_interval
    record_steps = np.arange(0, n_steps + 1, rec, dtype=np.int64)
    if record_steps[-1] != n_steps:
        record_steps = np.append(record_steps, n_steps)

    params = np.zeros((1, n, N_PARAMS))
    g = observer_gains(cfg)
    for base, name in ((ALPHA, "alpha"), (BETA, "beta"), (GAMMA, "gamma"), (KAPPA, "kappa")):
        params[0, 1:, base : base + 3] = g[name].T
    ctl = cfg.controller
    params[0, :, K1] = per_agent(ctl.k1, n)
    params[0, :, K2] = per_agent(ctl.k2, n)
    params[0, :, K3] = per_agent(ctl.k3, n)
    params[0, :, SIGMA] = per_agent(ctl.sigma, n)
    ang = 2 * math.pi * np.arange(n) / n  # rotation of (19), docs/model.md erratum 5
    params[0, :, COS] = np.cos(ang)
    params[0, :, SIN] = np.sin(ang)

    target0 = np.concatenate([cfg.target.p0, cfg.target.v0, cfg.target.a0]).astype(np.float64)
    leader0 = np.concatenate([cfg.leader.p0, cfg.leader.v0, cfg.leader.a0]).astype(np.float64)
    state0 = np.zeros((1, n, STATE_WIDTH))
    state0[0, 0, 0:6] = leader0
    state0[0, 1:, 0:2] = follower_positions(cfg)
    state0[0, 1:, 2:4] = _per_follower_vec(cfg.followers.v0, m)
    state0[0, 1:, 4:6] = _per_follower_vec(cfg.followers.a0, m)
    init = cfg.observers.init
    if not isinstance(init, str):  # {error: E, seed: S}: truth plus a random offset in a disk
        rng = np.random.default_rng(init.seed)
        draws = 1 if getattr(init, "shared", False) else m  # shared: one offset for everybody
        rad = init.error * np.sqrt(rng.uniform(size=(draws, 2, 3)))
        ang = rng.uniform(0.0, 2 * math.pi, size=(draws, 2, 3))
        offs = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)  # (draws, obs, level, 2)
        offs = np.broadcast_to(offs, (m, 2, 3, 2))  # (M, obs, level, 2)
        state0[0, 1:, PHI:PSI] = target0[None, :] + offs[:, 0].reshape(m, 6)
        state0[0, 1:, PSI:INTEGRAL] = leader0[None, :] + offs[:, 1].reshape(m, 6)

    from ..features.registry import specs
    from ..features.target_input.config import input_encoding

    enc = input_encoding(cfg)
    pb = Problem(
        n_followers=m,
        batch=1,
        r=float(cfg.model.r),
        dt=float(integ.dt),
        n_steps=n_steps,
        record_steps=record_steps,
        leader_r_sign=1.0 if cfg.observers.leader.printed_plus_r else -1.0,
        substep_limit=float(integ.substep_limit),
        max_substeps=int(integ.max_substeps),
        settle_tol=float(cfg.metrics.settle_tol),
        indptr=np.ascontiguousarray(topology.indptr, dtype=np.int32),
        indices=np.ascontiguousarray(topology.indices, dtype=np.int32),
        a0=np.ascontiguousarray(topology.a0, dtype=np.float64),
        row_abs_sum_max=float(topology.max_row_abs_sum),
        params=params,
        leader_offset=np.array([[ctl.l * math.cos(ctl.theta0), ctl.l * math.sin(ctl.theta0)]]),
        state0=state0,
        target0=target0[None, :].copy(),
        l=float(ctl.l),
        theta0=float(ctl.theta0),
        scheme=str(scheme),
        implicit_tol=float(getattr(integ, "implicit_tol", 1e-12)),
        implicit_max_sweeps=int(getattr(integ, "implicit_max_sweeps", 1000)),
        # ``auto`` needs lambda_min(H) (an eigen-solve, a minute at 10^5): the implicit scheme only
        implicit_omega=(1.0 if scheme != "implicit" else sor_omega(topology)
                        if getattr(integ, "implicit_omega", "auto") == "auto"
                        else float(integ.implicit_omega)),
        implicit_solver=str(getattr(integ, "implicit_solver", "newton_cg")),
        proximity=_proximity_spec(cfg),
        input_kind=int(enc.kind),
        input_coef=np.array(enc.coef, dtype=np.float64),
        input_knots=np.array(enc.knots, dtype=np.float64).reshape(-1, 3),
        omega=float(getattr(ctl, "omega", 0.0)),
        comm=comm_spec(cfg, str(scheme)),
        sampled=sampled_spec(cfg, str(scheme)),
        observer_components=bool(getattr(cfg.output, "observer_components", False)),
        leader_feedforward=bool(getattr(ctl, "leader_feedforward", False)),
    )
    slots = getattr(ctl, "slots", None)
    pb.slot_assign = "index" if slots is None else str(slots.assign)
    apply_slots(pb)
    pb.features = specs(cfg, pb)
    ens = getattr(cfg, "ensemble", None)
    if ens is not None and ens.perturb.follower_layout:  # each member draws its own layout
        pb.extra["follower_layout"] = (cfg.followers.init, m)
    return pb


def apply_slots(pb: Problem) -> None:
    """Give every member its slots, in place: with ``slot_assign == "bearing"`` the bearing order
    of the member's own start (:func:`ti_encircle.problem.slots.bearing_slots`) in
    ``pb.slot_of`` and its rotations of (19) in ``params[:, :, COS]``, ``params[:, :, SIN]``;
    ``index`` leaves the problem as it is (follower i takes slot i)."""
    if pb.slot_assign != "bearing":
        return
    from .slots import bearing_slots, slot_rotation

    pb.slot_of = bearing_slots(pb.state0, pb.target0, pb.theta0)
    pb.params = pb.params.copy()
    pb.params[:, :, COS], pb.params[:, :, SIN] = slot_rotation(pb.slot_of, pb.n_agents)


def _proximity_spec(cfg):
    from ..features.proximity.config import proximity_spec  # issue #11: vehicle, safety

    return proximity_spec(cfg)
