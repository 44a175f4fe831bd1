"""The disturbance's Taichi stage: d_i(t) added to what the plant (1) receives (``plant_input``).

Its pack: ``dist_prm`` (kind, bound, omega, period, seed, by name: :data:`.spec.PRM`) and
``dist_members`` (B,) the stream member numbers. The draws are computed where they are used,
from the counter-based streams (:mod:`ti_encircle.backends.taichi.streams`): no state. Importing this module compiles nothing.
"""

import math

from ...backends.taichi.layout import f64_1, i64_1, ti
from ...backends.taichi.stage import TaichiStage
from ...backends.taichi.streams import func_uniform_pair
from .spec import CH_DISTURBANCE, PRM

__all__ = ["Stage"]


@ti.func
def func_disturbance(pk: ti.template(), b, i, t):
    """d_i(t) of agent i of member b, a 2-vector, m/s^2 (docs/disturbance.md)."""
    kind = ti.cast(pk.dist_prm[PRM.kind], ti.i32)
    bound = pk.dist_prm[PRM.bound]
    seed = ti.cast(pk.dist_prm[PRM.seed], ti.i64)
    member = pk.dist_members[b]
    step = ti.cast(0, ti.i64)
    if kind == 2:  # random: the draw of the hold interval holding t
        step = ti.cast(ti.floor(t / pk.dist_prm[PRM.period]), ti.i64)
    u = func_uniform_pair(seed, member, step, i, 0, CH_DISTURBANCE)
    ang = ti.f64(2.0 * math.pi) * u[1]
    mag = bound
    if kind == 1:  # sinusoid: the direction turns at omega
        ang = pk.dist_prm[PRM.omega] * t + ang
    elif kind == 2:  # uniform in the disk
        mag = bound * ti.sqrt(u[0])
    return ti.Vector([mag * ti.cos(ang), mag * ti.sin(ang)])


@ti.func
def func_disturbance_plant_input(pk: ti.template(), b, i, c: ti.template(), t, u):
    """Coordinate c of u_i + d_i(t), m/s^2."""
    return u + func_disturbance(pk, b, i, t)[c]


class Stage(TaichiStage):
    name = "disturbance"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(dist_prm=f64_1, dist_members=i64_1)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        spec = pb.features["disturbance"]
        self.prm = spec.params()
        self.members_ = spec.members(pb.batch)

    def values(self) -> dict:
        return dict(dist_prm=self.prm, dist_members=self.members_)

    plant_input = func_disturbance_plant_input
