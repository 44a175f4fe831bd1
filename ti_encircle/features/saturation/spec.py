"""The saturation's spec: u_max, frozen, and the kernels' parameter array."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.columns import Columns

__all__ = ["SaturationSpec", "PRM", "spec_from_config"]

#: The kernels' parameter array (float64): ``sat_prm[PRM.u_max]`` in a kernel.
PRM = Columns("saturation", ("u_max",))


@dataclass(frozen=True)
class SaturationSpec:
    """``u_max``, m/s^2: the bound on the norm of every agent's input (``vehicle.max_accel``)."""

    u_max: float

    def params(self) -> np.ndarray:
        """The kernels' parameter array (float64)."""
        return PRM.pack(u_max=self.u_max)


def spec_from_config(vehicle) -> SaturationSpec | None:
    """The spec of a ``vehicle`` section (None: absent, or no ``max_accel``)."""
    u_max = getattr(vehicle, "max_accel", None)
    return None if u_max is None else SaturationSpec(u_max=float(u_max))
