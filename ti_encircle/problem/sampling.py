"""The numbers of the sampled scheme's message exchange (``integration.scheme: sampled``,
docs/sampled.md): the period T_s in steps and the event trigger, for both backends.

:func:`sampled_spec` reads ``communication.period`` and ``communication.trigger`` (absent: one
message every step, periodic) and returns a :class:`SampledSpec` for a run whose resolved
scheme is ``sampled``, None for the others (which refuse the two keys with their YAML paths).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["TRIGGER_NONE", "TRIGGER_THRESHOLD", "SampledSpec", "sampled_spec"]

#: ``SampledSpec.trigger_kind`` codes (also the Taichi kernel's).
TRIGGER_NONE, TRIGGER_THRESHOLD = 0, 1


@dataclass(frozen=True)
class SampledSpec:
    """The exchange of the sampled scheme.

    Attributes
    ----------
    period_steps : int
        P = T_s / dt >= 1: the exchange instants are the steps k with k mod P = 0.
    trigger_kind : int
        :data:`TRIGGER_NONE` (every agent sends at every instant) or :data:`TRIGGER_THRESHOLD`.
    constant, decaying, rate : float
        The threshold ``constant + decaying exp(-rate t)`` on ``max |estimate - last sent|``
        (units of the broadcast values; rate in 1/s).
    """

    period_steps: int = 1
    trigger_kind: int = TRIGGER_NONE
    constant: float = 0.0
    decaying: float = 0.0
    rate: float = 0.0

    def threshold(self, t: float) -> float:
        """The trigger threshold at time ``t`` (s); -1 without a trigger (always send)."""
        if self.trigger_kind == TRIGGER_NONE:
            return -1.0
        return self.constant + self.decaying * float(np.exp(-self.rate * t))

    @property
    def coef(self) -> np.ndarray:
        """(5,) float64 ``(period_steps, trigger_kind, constant, decaying, rate)`` for a kernel."""
        return np.array([self.period_steps, self.trigger_kind, self.constant, self.decaying,
                         self.rate], np.float64)


def sampled_spec(cfg, scheme: str) -> SampledSpec | None:
    """The :class:`SampledSpec` of a configuration whose resolved scheme is ``scheme``.

    Raises
    ------
    ConfigError
        ``communication.period`` or ``communication.trigger`` given while ``scheme`` is not
        ``sampled`` (e.g. ``auto`` resolved otherwise).
    """
    from ..features.communication.config import sampled_only
    from ..features.communication.links import delay_steps

    comm = getattr(cfg, "communication", None)
    if scheme != "sampled":
        if comm is not None:
            errs = [sampled_only(f"communication.{part}", scheme)
                    for part in ("period", "trigger") if getattr(comm, part) is not None]
            if errs:
                raise ConfigError(errs)
        return None
    dt = float(cfg.integration.dt)
    period = 1 if comm is None or comm.period is None else delay_steps(comm.period, dt)
    trig = None if comm is None else comm.trigger
    if trig is None:
        return SampledSpec(period_steps=max(1, period))
    return SampledSpec(period_steps=max(1, period), trigger_kind=TRIGGER_THRESHOLD,
                       constant=float(trig.constant), decaying=float(trig.decaying),
                       rate=float(trig.rate))
