"""``vehicle.state_noise``: each agent's law acts on a noisy measurement of its own state
(docs/laws.md, "Noise on the own state")."""

from __future__ import annotations

from ..base import Feature
from .spec import CH_STATE_NOISE, spec_from_config

__all__ = ["StateNoise"]


class StateNoise(Feature):
    """The provider of ``own_noise``: agent i's errors (18)/(19), hence its surface (20) and
    control (21), and the own-state reads of the ``linear`` and ``aranda2021`` laws, see
    ``x_i + n_i(k)``; the plant (1), the observers (9), (16), the records and the metrics the
    true x_i. In both backends and launches; the explicit scheme only (the implicit and sampled
    steps evaluate the errors in their own code, without the point)."""

    name = "state_noise"
    path = "vehicle.state_noise"
    schemes = ("explicit",)
    cfg_optimization = {"fused_loop": False, "per_step": False}
    remedy = "remove vehicle.state_noise"
    taichi = "ti_encircle.features.state_noise.hooks"
    numpy = "ti_encircle.features.state_noise.numpy"

    @classmethod
    def spec(cls, cfg, problem):
        return spec_from_config(cfg)

    @classmethod
    def _block(cls, config) -> dict | None:
        sp = spec_from_config(config)  # a pure function of the configuration
        if sp is None:
            return None
        p, v, a = sp.std
        return {"vehicle_state_noise": {"std": {"p": p, "v": v, "a": a}, "seed": sp.seed,
                                        "channels": [CH_STATE_NOISE, CH_STATE_NOISE + 2]}}

    @classmethod
    def summary(cls, result) -> dict | None:
        return cls._block(result.config)

    @classmethod
    def ensemble_summary(cls, result) -> dict | None:
        return cls._block(result.config)

    @classmethod
    def report_lines(cls, summary: dict) -> list[str]:
        block = summary.get("vehicle_state_noise")
        if not block:
            return []
        s = block["std"]
        return [f"  own-state noise: std p {s['p']:g} m, v {s['v']:g} m/s, a {s['a']:g} m/s^2 "
                f"(seed {block['seed']}; the law sees it, the plant and metrics do not)"]

    ensemble_report_lines = report_lines
