"""The linear baseline's spec: its gains, frozen, and the kernels' parameter array."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.columns import Columns

__all__ = ["LinearLawSpec", "PRM", "spec_from_config"]

#: The kernels' parameter array (float64): ``lin_prm[PRM.kp]`` in a kernel.
PRM = Columns("linear_law", ("k_target", "k_leader", "kp", "kd", "ka"))


@dataclass(frozen=True)
class LinearLawSpec:
    """The gains of ``controller.linear`` (docs/laws.md): observer gains ``k_target``,
    ``k_leader`` (1/s), PD gains ``kp`` (1/s^2), ``kd`` (1/s), ``ka`` (1)."""

    k_target: float
    k_leader: float
    kp: float
    kd: float
    ka: float

    def params(self) -> np.ndarray:
        """The kernels' parameter array, by :data:`PRM`'s names (float64)."""
        return PRM.pack(k_target=self.k_target, k_leader=self.k_leader, kp=self.kp, kd=self.kd,
                        ka=self.ka)


def spec_from_config(controller) -> LinearLawSpec | None:
    """The spec of a ``controller`` section (None: ``law`` is ``song2022``, the core's own)."""
    if controller is None or getattr(controller, "law", "song2022") != "linear":
        return None
    g = controller.linear
    if g is None:
        from .config import LinearLawConfig

        g = LinearLawConfig()
    return LinearLawSpec(k_target=float(g.observer_gain), k_leader=float(g.leader_observer_gain),
                         kp=float(g.kp), kd=float(g.kd), ka=float(g.ka))
