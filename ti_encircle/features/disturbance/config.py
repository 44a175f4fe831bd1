"""The ``disturbance`` section: a bounded disturbance on each agent's acceleration input.

Model (1) with a disturbance d_i(t) entering with the input: ``a_i' = -r a_i + r (u_i + d_i)``,
``|d_i(t)| <= bound`` at every t (m/s^2, the units of u). The sliding-mode gain of (21) dominates
it where ``sigma > r (bound + |u_0|)``, the margin the robustness studies map.
"""

from __future__ import annotations

from typing import Literal

from ...config.fields import NonNegFloat, NonNegInt, PosFloat, StrictModel

__all__ = ["DisturbanceConfig", "KINDS"]

#: ``disturbance.kind``: what d_i(t) is (docs/disturbance.md).
KINDS = ("constant", "sinusoid", "random")


class DisturbanceConfig(StrictModel):
    """``disturbance: {kind, bound, seed, omega, period}``.

    Attributes
    ----------
    kind : {"constant", "sinusoid", "random"}
        ``constant``: ``d_i = bound (cos th_i, sin th_i)``, a fixed direction per agent;
        ``sinusoid``: ``d_i(t) = bound (cos(omega t + th_i), sin(omega t + th_i))``, turning at
        ``omega``; ``random``: a new draw, uniform in the disk of radius ``bound``, every
        ``period`` seconds, held in between. The angles th_i and the draws come from the
        counter-based streams (seed, ensemble member, agent), so both launches and both backends
        see the same d_i.
    bound : float
        d̄, m/s^2: the largest |d_i(t)|.
    seed : int
        The streams' seed.
    omega : float
        rad/s, ``sinusoid`` only.
    period : float
        s, ``random`` only: how long a draw is held.
    """

    kind: Literal["constant", "sinusoid", "random"]
    bound: NonNegFloat
    seed: NonNegInt = 0
    omega: NonNegFloat = 1.0
    period: PosFloat = 0.1
