"""The observer components' Taichi stage: the per-level, per-axis observer errors recorded.

Its pack holds the record array (B, R, max(M, 1), 12) of
:mod:`ti_encircle.features.observer_components.taichi`. Importing this module compiles nothing.
"""

from ...backends.taichi.layout import f64_4, ti
from .taichi import component_buffer, func_record_components, split_components
from ...backends.taichi.stage import TaichiStage

__all__ = ["Stage"]


@ti.func
def func_observer_components_record(pk: ti.template(), src: ti.template(), tsrc: ti.template(),
                                    b, j, i):
    """Follower i's observer errors (9) phi - x_T and (16) hat - x_0 at record j."""
    func_record_components(src, tsrc, pk.rec_comp, b, j, i)


class Stage(TaichiStage):
    name = "observer_components"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(rec_comp=f64_4)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.rec = component_buffer(pb.batch, len(pb.record_steps), pb.n_followers, True)

    def values(self) -> dict:
        return dict(rec_comp=self.rec)

    def raw_fields(self, buf) -> dict:
        t_comp, l_comp = split_components(self.rec, self.pb.n_followers)
        return {"target_obs_components": t_comp, "leader_obs_components": l_comp}

    # device hooks: module-level ti.funcs (Taichi takes a ti.func defined in a class body
    # for a method)
    record = func_observer_components_record
