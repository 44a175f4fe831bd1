"""The own-state noise's Taichi stage (``vehicle.state_noise``, docs/laws.md): the provider
``own_noise``, n_i(k), what agent i's measurement of its own (p, v, a) adds to the true state.

Its pack: ``sn_prm`` (seed, std_p, std_v, std_a, by name: :data:`.spec.PRM`), ``sn_members``
(B,) the stream member numbers, ``sn_step`` (B,) the outer step k each member is in (written by
the fold ``step_start`` in the fused launch, by the host hook ``before_step`` in the per-step
launch). The draws are computed where they are used, from the counter-based streams
(:mod:`ti_encircle.backends.taichi.streams`), the same at every sub-step of step k: no state.
Importing this module compiles nothing.
"""

import numpy as np

from ...backends.taichi.layout import f64_1, i64_1, ti
from ...backends.taichi.stage import TaichiStage
from ...backends.taichi.streams import func_normals12
from .spec import CH_STATE_NOISE, PRM

__all__ = ["Stage"]


@ti.func
def func_state_noise(pk: ti.template(), b, i):
    """n_i(k) of agent i of member b at its outer step k: a 6-vector (p_x, p_y, v_x, v_y, a_x,
    a_y), m, m/s, m/s^2; Gaussians 0..5 of ``normals12(seed, member, k, i, 0, CH_STATE_NOISE)``
    times the level's std."""
    seed = ti.cast(pk.sn_prm[PRM.seed], ti.i64)
    g = func_normals12(seed, pk.sn_members[b], pk.sn_step[b], i, 0, CH_STATE_NOISE)
    n = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(6)):
        n[c] = pk.sn_prm[PRM.std_p + c // 2] * g[c]
    return n


@ti.func
def func_state_noise_step_start(pk: ti.template(), state: ti.template(), target: ti.template(),
                                indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                                b, k, count):
    """The fused launch: member b is in outer step k."""
    pk.sn_step[b] = ti.cast(k, ti.i64)


class Stage(TaichiStage):
    name = "state_noise"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(sn_prm=f64_1, sn_members=i64_1, sn_step=i64_1)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        spec = pb.features["state_noise"]
        self.prm = spec.params()
        self.members_ = spec.members(pb.batch)
        self.step = np.zeros(pb.batch, dtype=np.int64)

    def values(self) -> dict:
        return dict(sn_prm=self.prm, sn_members=self.members_, sn_step=self.step)

    def before_step(self, k, buf, which, src, tsrc) -> bool:
        if self.launch == "per_step":
            self.step[:] = k  # in place: the pack holds this array
        return False

    own_noise = func_state_noise
    step_start = func_state_noise_step_start
