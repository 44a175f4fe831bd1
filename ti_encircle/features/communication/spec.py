"""The numeric form of the ``communication`` section (issue 13): what the backends are given.

:func:`comm_spec` turns a validated :class:`~.config.CommunicationConfig`
into a :class:`CommSpec` of plain numbers, the :attr:`Problem.comm <ti_encircle.problem.build.Problem>`
field both backends read. An absent section, or one whose imperfections are all zero
(:meth:`~.config.CommunicationConfig.is_perfect`), gives ``None``: the
backends then take exactly today's code path (bit-identical results).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...errors import ConfigError

__all__ = ["CommSpec", "comm_spec", "comm_memory_per_member", "LOSS_NONE", "LOSS_BERNOULLI",
           "LOSS_GILBERT_ELLIOTT"]

#: ``CommSpec.loss_model`` codes (also the Taichi kernels').
LOSS_NONE, LOSS_BERNOULLI, LOSS_GILBERT_ELLIOTT = 0, 1, 2


@dataclass(frozen=True)
class CommSpec:
    """Measurement noise, delay and packet loss of every directed link (docs/communication.md).

    Attributes
    ----------
    noise_std : ndarray, shape (3,)
        sigma of the p, v, a levels (m, m/s, m/s^2); all zero: no noise.
    noise_seed, loss_seed : int
        Stream seeds (key word 0 of :mod:`ti_encircle.core.streams`).
    loss_model : int
        :data:`LOSS_NONE`, :data:`LOSS_BERNOULLI` or :data:`LOSS_GILBERT_ELLIOTT`.
    loss : tuple of float
        ``(p, p_gb, p_bg, loss_good, loss_bad)``; the unused ones 0.
    member_offset : int
        Stream key word 1 of member b of the problem is ``member_offset + b`` (an ensemble split
        into chunks keeps every member's streams).
    delay_steps : int
        D = tau / dt: neighbour and leader terms use broadcasts D steps old.
    dropout : DropoutSpec or None
        Follower dropout (:mod:`ti_encircle.features.dropout.spec`); None without it.
    switching : SwitchingSpec or None
        Switching graphs (:mod:`ti_encircle.features.switching.spec`); None without them.
    """

    noise_std: np.ndarray
    noise_seed: int = 0
    loss_model: int = LOSS_NONE
    loss: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)
    loss_seed: int = 0
    member_offset: int = 0
    delay_steps: int = 0
    dropout: object = None
    switching: object = None

    @property
    def noisy(self) -> bool:
        """Whether any level has sigma > 0."""
        return bool(np.any(self.noise_std != 0))

    def members(self, batch: int) -> np.ndarray:
        """(B,) int64 stream member numbers of the problem's B members."""
        return self.member_offset + np.arange(batch, dtype=np.int64)

    def drop_steps(self, batch: int, n_agents: int) -> np.ndarray:
        """(B, N) int64 first silent step of every agent (``dropout.NEVER``: never)."""
        if self.dropout is None:
            from ..dropout.spec import NEVER

            return np.full((batch, n_agents), NEVER, np.int64)
        return self.dropout.drop_steps(self.members(batch))

    def for_members(self, start: int) -> CommSpec:
        """The same spec for a chunk of an ensemble that starts at member ``start``."""
        return replace(self, member_offset=self.member_offset + int(start))


def comm_spec(cfg, scheme: str) -> CommSpec | None:
    """The :class:`CommSpec` of a configuration, or None for the perfect graph.

    Parameters
    ----------
    cfg : ScenarioConfig
    scheme : {"explicit", "implicit"}
        The resolved scheme.

    Raises
    ------
    ConfigError
        Where the implicit scheme is asked to run imperfect communication (noise, delay, loss,
        dropout or switching graphs; not wired yet), switching with its own YAML path.
    """
    comm = getattr(cfg, "communication", None)
    if comm is None or comm.is_perfect():
        return None
    sw = comm.switching
    if scheme == "sampled" and sw is not None and sw.kind == "schedule":
        from ..switching.feature import MAX_SCHEDULE_GRAPHS

        if len(sw.graphs) > MAX_SCHEDULE_GRAPHS:
            raise ConfigError([f"communication.switching.graphs: {len(sw.graphs)} graphs; the "
                               f"sampled scheme takes at most {MAX_SCHEDULE_GRAPHS} (repeat "
                               "fewer graphs, or set integration.scheme: explicit)"])
    elif scheme not in ("explicit", "sampled") and comm.switching is not None:
        raise ConfigError([f"communication.switching: switching graphs run with the explicit "
                           f"scheme only (this run resolved integration.scheme to {scheme}); set "
                           "integration.scheme: explicit, or remove communication.switching"])
    if scheme not in ("explicit", "sampled"):
        raise ConfigError(["communication: noise, delay, packet loss and dropout run with the explicit "
                           "and sampled schemes "
                           f"only (this run resolved integration.scheme to {scheme}); set "
                           "integration.scheme: sampled (or explicit), or remove the section"])
    std = comm.noise.levels() if comm.noise is not None else np.zeros(3)
    loss = comm.loss
    model, params, lseed = LOSS_NONE, (0.0,) * 5, 0
    if loss is not None:
        lseed = int(loss.seed)
        if loss.model == "bernoulli":
            model, params = LOSS_BERNOULLI, (float(loss.p), 0.0, 0.0, 0.0, 0.0)
        else:
            model = LOSS_GILBERT_ELLIOTT
            params = (0.0, float(loss.p_gb), float(loss.p_bg), float(loss.loss_good),
                      float(loss.loss_bad))
    from ..dropout.spec import dropout_spec
    from ..switching.spec import switching_spec
    from .links import delay_steps

    integ = cfg.integration
    return CommSpec(noise_std=np.asarray(std, np.float64),
                    noise_seed=int(comm.noise.seed) if comm.noise is not None else 0,
                    loss_model=model, loss=params, loss_seed=lseed,
                    delay_steps=delay_steps(comm.delay, float(integ.dt)),
                    dropout=dropout_spec(comm, int(cfg.followers.count), float(integ.dt),
                                         float(integ.t_final)),
                    switching=switching_spec(comm, cfg))


def comm_memory_per_member(comm, n_followers: float, n_edges: float, dt: float) -> float:
    """Bytes per ensemble member of the communication arrays (for :mod:`ti_encircle.problem.memory`).

    The engine's per-link arrays (``backends/taichi/comm_buffers.CommBuffers``) with
    ``E = 2 n_edges + M`` link slots: held values and the step's noise (E, 12) float64 each,
    ``deliv`` and the Gilbert-Elliott states (E,) int32 each; the delay ring (D + 1, N, 12)
    float64 with D = tau / dt (none without delay); the drop steps (N,) int64 with dropout.
    0 for an absent or perfect section (the engine then allocates one-element placeholders).

    Parameters
    ----------
    comm : CommunicationConfig or None
    n_followers, n_edges : float
        M and the follower graph's (undirected) edges.
    dt : float
        ``integration.dt``, s.
    """
    if comm is None or comm.is_perfect():
        return 0.0
    m = float(n_followers)
    n = m + 1.0
    e = 2.0 * float(n_edges) + m
    ring = (round(float(comm.delay) / dt) + 1.0) * n * 12 * 8.0 if comm.delay > 0 else 0.0
    drop = n * 8.0 if comm.dropout is not None else 0.0
    return e * (2 * 12 * 8.0 + 2 * 4.0) + ring + drop
