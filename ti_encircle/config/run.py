"""Schema of how a scenario runs and is measured: integration, metrics, output, ensemble and
resource limits."""

from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import BeforeValidator, Field
from pydantic_core import PydanticCustomError

from .fields import Num, NonNegInt, PosFloat, PosInt, StrictModel

__all__ = ["IntegrationConfig", "MetricsConfig", "OutputConfig", "EnsemblePerturb",
           "EnsembleConfig", "LimitsConfig"]


class IntegrationConfig(StrictModel):
    dt: PosFloat = 1e-4
    t_final: PosFloat = 30.0
    record_interval: PosInt = 100
    # auto: explicit Euler only where its estimated chattering band is well below
    # metrics.settle_tol, else implicit (ti_encircle.problem.scheme_choice; docs/model.md);
    # sampled: per-agent implicit steps on messages exchanged every communication.period
    # (docs/sampled.md)
    scheme: Literal["auto", "explicit", "implicit", "sampled"] = "auto"
    backend: Literal["taichi", "numpy"] = "taichi"
    substep_limit: Annotated[Num, Field(gt=0, le=2)] = 0.5
    max_substeps: PosInt = 100000
    launch: Literal["auto", "fused_loop", "per_step"] = "auto"
    precision: Literal["f64", "f32"] = "f64"
    arch: Literal["cpu", "cuda", "vulkan", "auto"] = "cpu"
    implicit_tol: PosFloat = 1e-12
    implicit_max_sweeps: PosInt = 1000
    implicit_omega: Union[Literal["auto"], Annotated[Num, Field(gt=0, lt=2)]] = "auto"
    implicit_solver: Literal["newton_cg", "gauss_seidel"] = "newton_cg"


class MetricsConfig(StrictModel):
    """Tolerances of the settling times (docs/model.md, "Metrics")."""

    settle_tol: PosFloat = 1e-2
    # a settling time counts only if the error then stays below its tolerance this long before
    # t_final (s); auto: 10 % of t_final
    min_dwell: Union[Literal["auto"], PosFloat] = "auto"
    formation_distance_tol: PosFloat = 0.05  # m: max_i | |p_i - p_T| - l |
    formation_angle_tol_deg: PosFloat = 1.0  # deg: max_i |slot angle error|

    def dwell(self, t_final: float) -> float:
        """The minimum dwell in seconds for a horizon ``t_final`` (s)."""
        return 0.1 * float(t_final) if self.min_dwell == "auto" else float(self.min_dwell)


class OutputConfig(StrictModel):
    dir: str = "out"
    # also record, per follower, level (p, v, a) and axis (x, y), the observers' errors
    # (timeseries.npz target_obs_components / leader_obs_components; the paper's Figs. 3-4)
    observer_components: bool = False


class EnsemblePerturb(StrictModel):
    """How ensemble members differ (each member draws its own values)."""

    observer_error: Optional[list[PosFloat]] = None  # [lo, hi] m: magnitude drawn log-uniformly
    follower_offset: Optional[Annotated[Num, Field(ge=0)]] = None  # m: uniform disk around p0
    # each member draws the layout followers.init with seed init.seed + b (member b): a member
    # equals the single run with that seed (a collision-free layout stays collision-free)
    follower_layout: bool = False


class EnsembleConfig(StrictModel):
    """A batch of B members sharing the graph and gains, advanced together in one kernel."""

    size: PosInt
    seed: NonNegInt = 0
    perturb: EnsemblePerturb = Field(default_factory=EnsemblePerturb)


def _size(v):
    from ..problem.memory import parse_size

    try:
        return parse_size(v)
    except ValueError as exc:
        raise PydanticCustomError("bad_size", str(exc)) from None


def _hours(v):
    from ..problem.time_limit import parse_hours

    try:
        return parse_hours(v)
    except ValueError as exc:
        raise PydanticCustomError("bad_hours", str(exc)) from None


class LimitsConfig(StrictModel):
    """Resource limits: ``max_memory`` (e.g. ``16GiB``) is the most a run may plan to use
    (default: 90% of the memory available when it is validated); see :mod:`ti_encircle.problem.memory`.
    ``max_hours`` (e.g. ``2``, ``90min``) is the longest a run may be estimated to take (default
    24 h); see :mod:`ti_encircle.problem.estimate`."""

    max_memory: Optional[Annotated[int, BeforeValidator(_size)]] = None
    # the longest a run may be estimated to take, hours (default 24; ti_encircle.problem.estimate)
    max_hours: Optional[Annotated[float, BeforeValidator(_hours)]] = None
