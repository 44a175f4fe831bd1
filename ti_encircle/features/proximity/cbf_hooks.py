"""The safety filter's Taichi stage (``safety.method: cbf``, docs/collisions.md).

Its pack holds the filter's parameters (:data:`.cbf_config.PRM`), each agent's kept barrier rows
(scratch, (B, N, 4 (max_neighbours + 1))), the filter's change of each agent's input (B, N, 2),
m/s^2 (the held integral reads it) and the counts and the largest relaxation (B, 4)
(:data:`.cbf.CNT`). Its one device hook
is the fold ``filter_input`` (after the control (21) and its feed-forward terms) and
``integral_rate`` (the integral of (20) held while the filter changes u_i). The neighbours come
from the proximity stage's lists (its pack, ``px_lists`` and ``px_out``), which the proximity
feature keeps for the sensing radius. Importing this module compiles nothing.
"""

import numpy as np

from ...backends.taichi.layout import f64_1, f64_2, f64_3, ti
from ...backends.taichi.stage import TaichiStage, pack_of
from .cbf import CNT, ROW, func_cbf_filter, func_cbf_integral_rate
from .hooks import Stage as ProximityStage

__all__ = ["Stage"]


@ti.func
def func_cbf_filter_input(pk: ti.template(), fp: ti.template(), src: ti.template(),
                          tsrc: ti.template(), b, i, t, u):
    """The filtered 2-vector u of agent i (:func:`.cbf.func_cbf_filter`), m/s^2."""
    return func_cbf_filter(pk.cbf_prm, pk.cbf_rows, pk.cbf_du, pk.cbf_cnt,
                           pack_of(fp, ProximityStage).px_lists,
                           pack_of(fp, ProximityStage).px_out, src, tsrc, b, i, t, u)


class Stage(TaichiStage):
    name = "cbf"
    _MEMBERS = dict(cbf_prm=f64_1, cbf_rows=f64_3, cbf_du=f64_3, cbf_cnt=f64_2)

    @classmethod
    def members(cls, launch: str) -> dict:
        return cls._MEMBERS

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        spec = pb.features["cbf"]
        self.prm = spec.params()
        b, n = pb.batch, pb.n_agents
        self.rows = np.zeros((b, n, ROW * (spec.max_neighbours + 1)))
        self.du = np.zeros((b, n, 2))
        self.cnt = np.zeros((b, len(CNT)))
        self.cnt[:, CNT[0]] = -np.inf

    def values(self) -> dict:
        return dict(cbf_prm=self.prm, cbf_rows=self.rows, cbf_du=self.du, cbf_cnt=self.cnt)

    def raw_fields(self, buf) -> dict:
        return {"safety_filter": self.cnt[:, [CNT[1], CNT[2]]].copy()}

    filter_input = func_cbf_filter_input
    integral_rate = func_cbf_integral_rate
