"""The whole scenario's sections put together: :data:`ScenarioSections` (the loaded scenario,
:class:`ti_encircle.config.loading.ScenarioConfig`, adds ``replace``)."""

from __future__ import annotations

from typing import Any, Optional

from pydantic import Field, PrivateAttr, create_model, model_validator

from ..features.proximity.cbf_config import SafetyField
from ..features.proximity.config import VehicleConfig, resolve_ring
from ..features.communication.config import CommunicationConfig
from ..features.registry import sections
from .fields import StrictModel
from .run import EnsembleConfig, IntegrationConfig, LimitsConfig, MetricsConfig, OutputConfig
from .scenario import (ControllerConfig, FollowersConfig, LeaderConfig, ModelSection,
                       ObserversConfig, TargetConfig, TopologyConfig)

__all__ = ["ScenarioSections"]


class _Scenario(StrictModel):
    """The sections written here; :class:`ScenarioConfig` adds the features' own."""

    model: ModelSection = Field(default_factory=ModelSection)
    target: TargetConfig = Field(default_factory=TargetConfig)
    leader: LeaderConfig
    followers: FollowersConfig
    topology: TopologyConfig
    observers: ObserversConfig = Field(default_factory=ObserversConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    integration: IntegrationConfig = Field(default_factory=IntegrationConfig)
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
    ensemble: Optional[EnsembleConfig] = None
    limits: Optional[LimitsConfig] = None
    vehicle: Optional[VehicleConfig] = None  # docs/collisions.md; absent: 0.1 m, not measured
    safety: Optional[SafetyField] = None  # absent: no avoidance; method: potential or cbf
    communication: Optional[CommunicationConfig] = None  # absent: the perfect graph (issue 13)
    _source: Optional[str] = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _ring(self):
        resolve_ring(self.controller, self.followers.count + 1)  # controller.l: {slot_spacing: d}
        return self

    @property
    def n_followers(self) -> int:
        """M."""
        return self.followers.count

    @property
    def n_agents(self) -> int:
        """N = M + 1."""
        return self.followers.count + 1

    @property
    def source(self) -> str | None:
        """Where the configuration was read from (file path or ``"<dict>"``)."""
        return self._source

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict, topology params resolved (the values the graph is built with, see
        :meth:`TopologyConfig.resolved_params`); ``load_config`` accepts it back.

        Returns
        -------
        dict
        """
        out = self.model_dump(mode="json", exclude_none=True)
        out["topology"]["params"] = self.topology.resolved_params(self.followers.count)
        if self.controller.slot_spacing is not None:  # loads back for any follower count
            out["controller"]["l"] = {"slot_spacing": self.controller.slot_spacing}
        init = out.get("followers", {}).get("init")
        if init is not None:  # keep only the fields the distribution uses, so it loads back
            unused = ("radius", "center") if init["distribution"] == "uniform_box" else ("box",)
            for key in unused:
                init.pop(key, None)
        return out


#: The sections of a scenario: those of :class:`_Scenario` and, optional (absent: off), every
#: top-level section a registered feature owns (:func:`ti_encircle.features.registry.sections`).
#: :class:`ti_encircle.config.loading.ScenarioConfig` adds ``replace`` (a changed copy, loaded again).
ScenarioSections = create_model(
    "ScenarioConfig", __base__=_Scenario, __module__=__name__,
    **{name: (Optional[model], None) for name, model in sections().items()})
ScenarioSections.__doc__ = "The sections of a scenario (its own and the registered features')."
