"""``vehicle.state_noise: {std, seed}``: each agent measures its own position, velocity and
acceleration with zero-mean Gaussian noise, and its law acts on the measurement (issue 30,
docs/laws.md, "Noise on the own state").

Agent i (the leader 0 and the followers 1..M) reads ``x~_i = x_i + n_i(k)`` of its own
(p, v, a), n_i(k) drawn independently per agent, axis and outer step k (held over the step's
sub-steps), with standard deviations ``std`` per level (m, m/s, m/s^2). The errors (18), (19),
the sliding surface (20) and the control (21) (and the own-state reads of the other laws) use
x~_i; the plant (1), the observers (9), (16), the recorded states and every metric the true x_i.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from pydantic import model_validator

from ...config.fields import StrictModel
from ...config.noise import NoiseStd, StreamSeed, noise_levels

__all__ = ["StateNoiseConfig"]



class StateNoiseConfig(StrictModel):
    """``vehicle.state_noise``: the own-state measurement noise, in the form of
    ``communication.noise`` (the same ``std`` type, :mod:`ti_encircle.config.noise`).

    Attributes
    ----------
    std : float or {p, v, a}
        Standard deviations of the measured position (m), velocity (m/s) and acceleration
        (m/s^2); one number sets all three. A level of 0 adds nothing; all three 0 (or no
        ``std``) is refused: the key would do nothing, remove it.
    seed : int
        Key word 0 of the draws (the ensemble member is word 1), 0 .. 2^32 - 1.
    """

    std: Optional[NoiseStd] = None
    seed: StreamSeed = 0

    @model_validator(mode="after")
    def _draws_something(self):
        if self.std is None or not self.levels().any():
            given = "no std" if self.std is None else "std 0 at every level"
            raise ValueError(f"{given}: the noise would change nothing; give std > 0 at some "
                             "level (a number, or {p: m, v: m/s, a: m/s^2}), or remove "
                             "vehicle.state_noise")
        return self

    def levels(self) -> np.ndarray:
        """(3,) float64 standard deviations of the p, v, a levels (m, m/s, m/s^2)."""
        return noise_levels(self.std)
