"""The linear baseline's Taichi stage (``controller.law: linear``, docs/laws.md): the providers
``observer_step`` (linear consensus observers in place of (9), (16)) with its
``observer_stiffness`` (for the sub-step rule) and ``control_law`` (a PD law in place of
(20)-(21)). Its pack: ``lin_prm``, the gains by name (:data:`.spec.PRM`).
Importing this module compiles nothing.
"""

from ...backends.taichi.layout import SCAL, f64_1, ti
from ...backends.taichi.stage import TaichiStage
from ...backends.taichi.stages import func_observer_drift
from ...problem.build import INTEGRAL, PHI
from .spec import PRM

__all__ = ["Stage"]


@ti.func
def func_linear_observer_step(pk: ti.template(), src: ti.template(), dst: ti.template(),
                              params: ti.template(), scal: ti.template(), b, i, z, h):
    """The linear observers of follower i over one (sub-)step: ``drift - k z`` per column
    (k = k_T for the target observer's columns 0..5, k_L for the leader observer's 6..11; z
    the neighbour sums of (9), (16), the drift of (9), (16) unchanged). Writes ``dst``;
    returns the sum of the values written."""
    r = scal[SCAL.r]
    total = 0.0
    for obs in ti.static(range(2)):
        k = pk.lin_prm[PRM.k_target]
        if ti.static(obs == 1):
            k = pk.lin_prm[PRM.k_leader]
        for col6 in ti.static(range(6)):
            col = 6 * obs + col6
            drift = func_observer_drift(src, r, scal[SCAL.r_sign], b, i, col)
            new = src[b, i, PHI + col] + h * (drift - k * z[col])
            dst[b, i, PHI + col] = new
            total += new
    return total


@ti.func
def func_linear_control_law(pk: ti.template(), src: ti.template(), params: ti.template(), b, i,
                            e, c: ti.template(), r, sigma, x_own):
    """Coordinate c of agent i's PD law ``u_c = -(kp e_p + kd e_v + ka e_a)`` on the errors (18)
    or (19), m/s^2. Returns (u_c, s_c, w_c, I_c) as the core's law does: the integral of (20)
    is not used (its rate 0, so it keeps its initial value) and s_c = e_a + I_c is what
    the records show as the surface. ``x_own`` (agent i's own measured state) is not read: the
    errors carry the measurement."""
    u_c = -(pk.lin_prm[PRM.kp] * e[c] + pk.lin_prm[PRM.kd] * e[2 + c]
            + pk.lin_prm[PRM.ka] * e[4 + c])
    integral = src[b, i, INTEGRAL + c]
    return u_c, e[4 + c] + integral, 0.0, integral


@ti.func
def func_linear_observer_stiffness(pk: ti.template(), params: ti.template(), b, i, z):
    """rho of follower i in the explicit sub-step rule, 1/s: the linear observers' rate is
    ``-k z``, so their stiffness is ``max(k_T, k_L)`` (the engine multiplies it by the row-sum
    bound of H), whatever z."""
    return ti.max(pk.lin_prm[PRM.k_target], pk.lin_prm[PRM.k_leader])


class Stage(TaichiStage):
    name = "linear_law"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(lin_prm=f64_1)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.prm = pb.features["linear_law"].params()

    def values(self) -> dict:
        return dict(lin_prm=self.prm)

    observer_step = func_linear_observer_step
    observer_stiffness = func_linear_observer_stiffness
    control_law = func_linear_control_law
