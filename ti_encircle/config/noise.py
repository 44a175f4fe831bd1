"""The form of a noise's standard deviation, shared by ``communication.noise.std`` and
``vehicle.state_noise.std``: one number (m, m/s and m/s^2 alike) or one per level."""

from __future__ import annotations

import numpy as np

from .fields import NonNegFloat, StrictModel, is_map, is_num, tagged_union, tagger

__all__ = ["NoiseLevels", "NoiseStd", "noise_levels"]


class NoiseLevels(StrictModel):
    """One noise standard deviation per level: p (m), v (m/s), a (m/s^2)."""

    p: NonNegFloat
    v: NonNegFloat
    a: NonNegFloat


NoiseStd = tagged_union({"scalar": NonNegFloat, "levels": NoiseLevels},
                        tagger(scalar=is_num, levels=is_map),
                        "a number >= 0 (m, m/s and m/s^2 alike) or {p:, v:, a:}")


def noise_levels(std) -> np.ndarray:
    """(3,) float64 standard deviations of the p, v, a levels of a ``NoiseStd`` value (None:
    zeros)."""
    if std is None:
        return np.zeros(3)
    return np.array([std.p, std.v, std.a] if isinstance(std, NoiseLevels) else [std] * 3,
                    np.float64)
