"""The saturation's Taichi stage (``vehicle.max_accel``, docs/laws.md): ``filter_input`` scales
agent i's input onto ``|u| <= u_max``; ``integral_rate`` holds the integral of (20) while it
is saturated. Its pack: ``sat_prm`` (u_max, :data:`.spec.PRM`) and ``sat_on`` (B, N), 1 where
agent i's last input was saturated (written and read by agent i only). Importing this module
compiles nothing.
"""

import numpy as np

from ...backends.taichi.layout import f64_1, f64_2, ti
from ...backends.taichi.stage import TaichiStage
from .spec import PRM

__all__ = ["Stage"]


@ti.func
def func_saturation_filter_input(pk: ti.template(), fp: ti.template(), src: ti.template(),
                                 tsrc: ti.template(), b, i, t, u):
    """Agent i's 2-vector u (m/s^2) scaled by ``u_max / |u|`` where ``|u| > u_max``."""
    u_max = pk.sat_prm[PRM.u_max]
    n2 = u[0] * u[0] + u[1] * u[1]
    out = u
    on = 0.0
    if n2 > u_max * u_max:
        scale = u_max / ti.sqrt(n2)
        out = u * scale
        on = 1.0
    pk.sat_on[b, i] = on
    return out


@ti.func
def func_saturation_integral_rate(pk: ti.template(), b, i, rate):
    """The rate of the integral of (20): 0 while agent i is saturated (anti-windup)."""
    return ti.select(pk.sat_on[b, i] > 0.0, 0.0, rate)


class Stage(TaichiStage):
    name = "saturation"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(sat_prm=f64_1, sat_on=f64_2)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.prm = pb.features["saturation"].params()
        self.on = np.zeros((pb.batch, pb.n_agents))

    def values(self) -> dict:
        return dict(sat_prm=self.prm, sat_on=self.on)

    filter_input = func_saturation_filter_input
    integral_rate = func_saturation_integral_rate
