"""The own-state noise's spec: the numbers a run needs, frozen and picklable (it crosses to
workers), and its stream channel."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...core.columns import Columns

__all__ = ["StateNoiseSpec", "CH_STATE_NOISE", "PRM", "spec_from_config"]

#: The first of the three stream channels of the draws (word ctr[3] of
#: :mod:`ti_encircle.core.streams`: ``normals12`` takes CH_STATE_NOISE .. CH_STATE_NOISE + 2; the
#: communication channels are 0-2, 4, 8-14, the disturbance's 16). Of its 12 Gaussians 0..5 are
#: used, whose ziggurat slow path takes the channels ``ZIG_RETRY + 32 a + 24 + c``, c = 0..5:
#: offsets 24..29 of an attempt's 32, which the link noise (0..11) and the summed receiver
#: noise (12..23) leave free (docs/laws.md, "Noise on the own state").
CH_STATE_NOISE = 24
#: The kernels' parameter array (float64), by name: ``sn_prm[PRM.std_p]`` in a kernel.
PRM = Columns("state_noise", ("seed", "std_p", "std_v", "std_a"))


@dataclass(frozen=True)
class StateNoiseSpec:
    """``std``: the (p, v, a) standard deviations (m, m/s, m/s^2); ``seed``; ``member_offset``:
    the stream member of the problem's member 0 (an ensemble split into chunks keeps each
    member's stream)."""

    std: tuple
    seed: int
    member_offset: int = 0

    def members(self, batch: int) -> np.ndarray:
        """(B,) int64 stream member numbers of the problem's B members."""
        return self.member_offset + np.arange(batch, dtype=np.int64)

    def for_members(self, start: int) -> "StateNoiseSpec":
        """The same spec for a chunk of an ensemble that starts at member ``start``."""
        return replace(self, member_offset=self.member_offset + int(start))

    def column_std(self) -> np.ndarray:
        """(6,) float64: the std of each measured column (p_x, p_y, v_x, v_y, a_x, a_y)."""
        return np.repeat(np.asarray(self.std, dtype=np.float64), 2)

    def params(self) -> np.ndarray:
        """The kernels' parameter array: seed, std_p, std_v, std_a (float64)."""
        p, v, a = self.std
        return PRM.pack(seed=self.seed, std_p=p, std_v=v, std_a=a)


def spec_from_config(cfg) -> StateNoiseSpec | None:
    """The spec of a configuration (None: no ``vehicle.state_noise``)."""
    vehicle = getattr(cfg, "vehicle", None)
    sc = getattr(vehicle, "state_noise", None)
    if sc is None:
        return None
    return StateNoiseSpec(std=tuple(float(v) for v in sc.levels()), seed=int(sc.seed))
