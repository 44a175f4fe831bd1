"""The disturbance's spec: the numbers a run needs, frozen and picklable (it crosses to workers)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...core.columns import Columns
from .config import KINDS

__all__ = ["DisturbanceSpec", "CH_DISTURBANCE", "PRM", "spec_from_config"]

#: The stream channel of the disturbance's draws (word ctr[3] of :mod:`ti_encircle.core.streams`; the
#: communication channels are 0-11).
CH_DISTURBANCE = 16
#: The kernels' parameter array (float64), by the spec's (and the section's) names:
#: ``dist_prm[PRM.bound]`` in a kernel (:meth:`DisturbanceSpec.params`).
PRM = Columns("disturbance", ("kind", "bound", "omega", "period", "seed"))


@dataclass(frozen=True)
class DisturbanceSpec:
    """``kind`` (index into :data:`~.config.KINDS`), ``bound`` m/s^2, ``seed``, ``omega`` rad/s,
    ``period`` s; ``member_offset``: stream member of the problem's member 0 (an ensemble split
    into chunks keeps each member's stream)."""

    kind: int
    bound: float
    seed: int
    omega: float
    period: float
    member_offset: int = 0

    def members(self, batch: int) -> np.ndarray:
        """(B,) int64 stream member numbers of the problem's B members."""
        return self.member_offset + np.arange(batch, dtype=np.int64)

    def for_members(self, start: int) -> "DisturbanceSpec":
        """The same spec for a chunk of an ensemble that starts at member ``start``."""
        return replace(self, member_offset=self.member_offset + int(start))

    def params(self) -> np.ndarray:
        """The kernels' parameter array: kind, bound, omega, period, seed (float64)."""
        return PRM.pack(kind=self.kind, bound=self.bound, omega=self.omega, period=self.period,
                        seed=self.seed)


def spec_from_config(section) -> DisturbanceSpec | None:
    """The spec of a ``disturbance`` section (None: absent, or a zero bound)."""
    if section is None or float(section.bound) == 0.0:
        return None
    return DisturbanceSpec(kind=KINDS.index(section.kind), bound=float(section.bound),
                           seed=int(section.seed), omega=float(section.omega),
                           period=float(section.period))
