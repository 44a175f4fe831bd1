"""The form of a noise's standard deviation, shared by ``communication.noise.std`` and
``vehicle.state_noise.std``: one number (m, m/s and m/s^2 alike) or one per level; and the seed
of a counter-based stream (a Philox key word, :mod:`ti_encircle.core.streams`)."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from ..core.streams import WORD_MAX
from .fields import Int, NonNegFloat, StrictModel, is_map, is_num, tagged_union, tagger

__all__ = ["NoiseLevels", "NoiseStd", "noise_levels", "StreamSeed"]

#: A stream's seed: key word 0 of its draws, 0 .. 2^32 - 1 (the ensemble member is word 1).
StreamSeed = Annotated[Int, Field(ge=0, le=WORD_MAX)]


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
