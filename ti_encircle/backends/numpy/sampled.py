"""The NumPy reference's sampled scheme (``integration.scheme = "sampled"``, docs/sampled.md).

Every agent steps its own observers (9), (16) and controller (20)-(21) with its own sign terms
treated implicitly, as in the implicit scheme (:mod:`.implicit`, whose step this module reuses),
but the observer inclusion of follower i is solved with its neighbours' values **held**: what it
last received over each of its links, not the neighbours' current values. The inclusion then
decouples per follower and has the closed form of :func:`~.inclusion.local_inclusion_solve`
(``c_i = sum_e w_e held_e``, ``d_i = sum_e w_e`` over its live links), O(N) a step.

The exchange (:class:`SampledExchange`), per outer step k:

1. the target and the leader step first (they depend on no follower: steps 1-3 of
   :func:`.implicit.implicit_step`);
2. at an exchange instant (k mod P = 0, P = T_s / dt) every agent whose trigger fires
   (always, without ``communication.trigger``) sends its message: a follower its 12 observer
   values at k, the leader ``ref+ = (x_T, x_0)`` at k+1 (after its step, as the implicit scheme
   orders it); a silent (dropped) agent sends nothing;
3. the message an agent sent at instant e arrives at k = e + D (``communication.delay``,
   D steps) over each of its live links, drawn lost or delivered (``communication.loss``, step
   word e) and noisy (``communication.noise``, step word e); a delivered one replaces what the
   receiver held over that link (the hold rule); before the first arrival a link holds the
   sender's value at t = 0;
4. each follower solves its inclusion against what it holds.

With switching by proximity (``communication.switching: {kind: proximity}``) the follower links
are rebuilt at every switch step from the positions at its start (:meth:`SampledExchange._rewire`):
a link that stays keeps what it holds, one that appears holds nothing (it adds nothing to the
sums until a message is delivered over it; its Gilbert-Elliott chain starts in the stationary law
with the step word of the switch step), one that vanishes is forgotten.

Written independently of the Taichi kernel (:mod:`ti_encircle.backends.taichi.sampled`); both
draw on the streams of :mod:`ti_encircle.core.streams`. Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from ...core.streams import CH_GE_INITIAL, CH_GE_TRANSITION, CH_LOSS, link_noise, uniform_pair
from ...problem.build import INTEGRAL, PHI, Problem
from ..contract import RawRun
from .inclusion import local_inclusion_solve

__all__ = ["SampledExchange", "run_sampled"]

#: ``dropout.NEVER`` without dropout: no agent ever falls silent.
_NEVER = np.iinfo(np.int64).max


def _message(x: np.ndarray, ref_new: np.ndarray) -> np.ndarray:
    """(N, 12) what every agent would send at this step: follower observers at k, the leader's
    ``ref+`` (x_T, x_0) at k+1."""
    msg = np.array(x[:, PHI:INTEGRAL], dtype=np.float64)
    msg[0] = ref_new
    return msg


class SampledExchange:
    """The messages of one (B = 1) sampled run, and each follower's local observer solve.

    It stands in the implicit step for the global observer solver (:meth:`solve`, with the
    interface of :class:`.observer_solve.ObserverSolver`) and is one more NumPy stage of the
    run (``before_step``, ``observer_metrics``, ``raw_fields``: :mod:`.stage`).

    Parameters
    ----------
    problem : Problem
        ``problem.sampled`` set (:class:`~ti_encircle.problem.sampling.SampledSpec`);
        ``problem.comm`` the imperfections, or None (perfect messages).
    co : Coefficients
        The observer gains.
    """

    def __init__(self, problem: Problem, co):
        from ...topology.matrix import link_endpoints

        sp_ = problem.sampled
        self.period = int(sp_.period_steps)
        self.spec = sp_
        self.comm = problem.comm
        self.dt = float(problem.dt)
        self.n_steps = int(problem.n_steps)
        from ...problem.sampling import schedule_links

        m = problem.n_followers
        indptr, indices, mask, self.graph_period, self.n_graphs = schedule_links(problem)
        recv, send = link_endpoints(indptr, indices)
        nnz = len(indices)
        a0 = np.asarray(problem.a0, np.float64)
        weight = np.concatenate([np.ones(nnz), a0])
        live = weight > 0
        self.recv, self.send, self.weight = recv[live], send[live], weight[live]
        # which schedule graphs hold each link (the leader's links: all of them)
        self.mask = np.concatenate([mask, np.full(m, -1, np.int64)])[live]
        self.problem = problem
        self.m, self.a0 = m, a0
        self.rows = sp.csr_matrix((self.weight, (self.recv - 1, np.arange(len(self.recv)))),
                                  shape=(m, len(self.recv)))
        sw = None if problem.comm is None else problem.comm.switching
        self.prox = sw if sw is not None and sw.kind == "proximity" else None
        self.has = None  # proximity: (E,) bool, the link holds a message
        self.h_g1 = problem.dt * np.asarray(co.gain_sig2)
        self.h_g2 = problem.dt * np.asarray(co.gain_sign)
        c = self.comm
        self.delay = 0 if c is None else int(c.delay_steps)
        self.depth = self.delay // self.period + 1
        self.member = 0 if c is None else int(c.members(1)[0])
        n = m + 1
        self.drop = np.full(n, _NEVER, np.int64) if c is None or c.dropout is None else \
            np.asarray(c.drop_steps(1, n)[0], np.int64)
        # dropout with reassign: the (step, cos, sin) slot changes still to apply
        self.slots = [] if c is None or c.dropout is None else \
            list(c.dropout.slot_changes(self.member))
        self.ring = np.zeros((self.depth, n, 12))
        self.ring_sent = np.zeros((self.depth, n), bool)
        self.last = None  # (N, 12) what each agent last sent
        self.held = None  # (E, 12) what each link's receiver holds
        self.ge = None
        self.k = 0
        self.x = None
        self.messages = 0
        self.delivered = 0
        self.carried = 0

    def _alive(self, k: int) -> np.ndarray:
        """(E,) bool: the links of step k's graph whose two ends still talk."""
        g = (k // self.graph_period) % self.n_graphs
        on = ((self.mask >> g) & 1).astype(bool)
        return on & (k < self.drop[self.recv]) & (k < self.drop[self.send])

    # -- the stage's hooks ---------------------------------------------------------------------
    def before_step(self, k: int, x: np.ndarray, target: np.ndarray, co) -> None:
        """Outer step k from the state ``x`` (N, 20): the slots of a reassigning dropout into
        ``co`` (from the step of the dropout on), the followers' messages of step k."""
        while self.slots and self.slots[0][0] <= k:
            _, cs, sn = self.slots.pop(0)
            co.set_slots(cs[1:], sn[1:])
        self.k, self.x = k, x
        if self.prox is not None and k % self.prox.period == 0:
            self._rewire(k, x)
        if self.held is None:  # before anything arrives: the senders' values at t = 0
            from .stages import reference_state

            start = _message(x, reference_state(target, x[0]))
            self.held = start[self.send].copy()
            self.last = start.copy()

    def observer_metrics(self, k: int, terr: np.ndarray, lerr: np.ndarray) -> None:
        """A dropped follower leaves the observer metrics (its errors zeroed in place)."""
        gone = self.drop[1:] <= k
        terr[gone] = 0.0
        lerr[gone] = 0.0

    def raw_fields(self) -> dict:
        """``messages``: the send events over steps 0 .. n_steps - 1, (1,); ``links``: the
        (delivered, carried) packets, (1,) each, with a ``communication`` section; ``switching``:
        the schedule's graph record, (1,) str (None without switching)."""
        from ...problem.sampling import schedule_log

        out = {"messages": np.array([self.messages], np.int64)}
        if self.comm is not None:
            out["links"] = (np.array([self.delivered], np.int64),
                            np.array([self.carried], np.int64))
            drop = None if self.comm.dropout is None else self.drop[None]
            out["switching"] = schedule_log(self.problem, 1, drop) if self.prox is None else \
                self.log.finish()
        return out

    def _rewire(self, k: int, x: np.ndarray) -> None:
        """Switching by proximity at switch step k: the follower links of the pairs closer than
        R_c at the start of step k (this member's own graph, from the dense distances), the
        pinned followers' leader links kept; links that stay keep what they hold and their
        Gilbert-Elliott states, new ones hold nothing."""
        from ...problem.sampling import proximity_log, proximity_pairs

        edges = proximity_pairs(x[1:, 0:2], self.prox.radius)
        if k == 0:
            drop = None if self.comm.dropout is None else self.drop[None]
            self.log = proximity_log(self.problem, 1, drop)
        self.log.switch(k, [edges])
        r = np.concatenate([edges[:, 0], edges[:, 1]])
        s = np.concatenate([edges[:, 1], edges[:, 0]])
        pins = np.flatnonzero(self.a0 > 0) + 1
        recv = np.concatenate([r, pins])
        send = np.concatenate([s, np.zeros(len(pins), np.int64)])
        weight = np.concatenate([np.ones(len(r)), self.a0[pins - 1]])
        c = self.comm
        if k == 0:
            self.has = np.ones(len(recv), bool)
            ge = None
            if c.loss_model == 2:
                u0 = uniform_pair(c.loss_seed, self.member, 0, recv, send, CH_GE_INITIAL)[..., 0]
                ge = u0 < c.loss[1] / (c.loss[1] + c.loss[2])
        else:
            old = {(int(a), int(b)): n for n, (a, b) in enumerate(zip(self.recv, self.send))}
            idx = np.array([old.get((int(a), int(b)), -1) for a, b in zip(recv, send)], np.int64)
            kept = idx >= 0
            held = np.zeros((len(recv), 12))
            held[kept] = self.held[idx[kept]]
            self.held = held
            has = np.zeros(len(recv), bool)
            has[kept] = self.has[idx[kept]]
            self.has = has
            ge = None
            if c.loss_model == 2:
                u0 = uniform_pair(c.loss_seed, self.member, k, recv, send, CH_GE_INITIAL)[..., 0]
                ge = u0 < c.loss[1] / (c.loss[1] + c.loss[2])
                ge[kept] = self.ge[idx[kept]]
        self.ge = ge
        self.recv, self.send, self.weight = recv, send, weight
        self.mask = np.full(len(recv), -1, np.int64)
        self.rows = sp.csr_matrix((weight, (recv - 1, np.arange(len(recv)))),
                                  shape=(self.m, len(recv)))

    # -- the exchange ----------------------------------------------------------------------------
    def _send(self, k: int, msg: np.ndarray) -> None:
        """Step 2: the messages of instant k into the ring (the trigger decides who sends)."""
        alive = k < self.drop
        thr = self.spec.threshold(k * self.dt)
        moved = np.max(np.abs(msg - self.last), axis=1)
        send = alive & ((moved > thr) | (k == 0)) if thr >= 0 else alive
        slot = (k // self.period) % self.depth
        self.ring[slot] = msg
        self.ring_sent[slot] = send
        self.last[send] = msg[send]
        if k < self.n_steps:
            self.messages += int(np.count_nonzero(send))

    def _arrive(self, k: int) -> None:
        """Step 3: the messages sent at e = k - D arrive over the links alive at k."""
        e = k - self.delay
        if e < 0 or e % self.period:
            return
        slot = (e // self.period) % self.depth
        alive = self._alive(k)
        carry = self.ring_sent[slot][self.send] & alive
        c = self.comm
        lost = np.zeros(len(self.recv), bool)
        if c is not None and c.loss_model == 1:
            u = uniform_pair(c.loss_seed, self.member, e, self.recv, self.send, CH_LOSS)[..., 0]
            lost = u < c.loss[0]
        elif c is not None and c.loss_model == 2:
            lost = self._ge_lost(e, carry)
        got = carry & ~lost
        value = self.ring[slot][self.send]
        if c is not None and c.noisy:
            value = value + link_noise(c.noise_seed, self.member, e, self.recv, self.send,
                                       c.noise_std)
        self.held[got] = value[got]
        if self.has is not None:
            self.has[got] = True
        if k < self.n_steps:
            self.carried += int(np.count_nonzero(carry))
            self.delivered += int(np.count_nonzero(got))

    def _ge_lost(self, e: int, carry: np.ndarray) -> np.ndarray:
        """Gilbert-Elliott loss of the packets ``carry`` of instant e; the chain of a link moves
        once per packet it carries (stationary start, step word 0)."""
        c = self.comm
        _, p_gb, p_bg, loss_good, loss_bad = c.loss
        if self.ge is None:
            u0 = uniform_pair(c.loss_seed, self.member, 0, self.recv, self.send,
                              CH_GE_INITIAL)[..., 0]
            self.ge = u0 < p_gb / (p_gb + p_bg)  # the chain's stationary law: P(bad)
        u = uniform_pair(c.loss_seed, self.member, e, self.recv, self.send, CH_LOSS)[..., 0]
        mv = uniform_pair(c.loss_seed, self.member, e, self.recv, self.send,
                          CH_GE_TRANSITION)[..., 0]
        bad = self.ge
        lost = carry & (u < np.where(bad, loss_bad, loss_good))
        self.ge = np.where(carry, np.where(bad, mv >= p_bg, mv < p_gb), bad)
        return lost

    def solve(self, w: np.ndarray, ref_new: np.ndarray):
        """Steps 2-4: exchange, then every follower's inclusion with what it holds.

        Parameters
        ----------
        w : ndarray, shape (M, 12)
            ``o + h drift(o)`` of the followers.
        ref_new : ndarray, shape (12,)
            The leader's message of this step, ``(x_T, x_0)`` at k+1.

        Returns
        -------
        o, sweeps, change, converged
            As :meth:`.observer_solve.ObserverSolver.solve` (0, 0.0, True: closed form).
        """
        k = self.k
        if k % self.period == 0:
            self._send(k, _message(self.x, ref_new))
        self._arrive(k)
        alive = self._alive(k)
        if self.has is not None:  # proximity: a new link adds nothing until it holds a message
            alive = alive & self.has
        rows = self.rows[:, np.flatnonzero(alive)]
        c = rows @ self.held[alive]  # sum_e w_e held_e
        d = np.asarray(rows.sum(axis=1)).reshape(-1, 1)  # H_ii of the remaining graph
        talks = d[:, 0] > 0
        o = np.array(w, dtype=np.float64)  # no link left: z = 0, dead reckoning
        if np.any(talks):
            o[talks], _ = local_inclusion_solve(w[talks], c[talks], d[talks], self.h_g1[talks],
                                                self.h_g2[talks])
        return o, 0, 0.0, True


def run_sampled(problem: Problem, progress: Callable[[int], None] | None = None) -> RawRun:
    """Run the sampled scheme on a single (B = 1) problem; the output as ``run_reference``'s,
    with ``messages`` (and, with a ``communication`` section, ``links``) and no solver
    statistics."""
    from .implicit import run_implicit

    return run_implicit(problem, progress=progress, exchange=SampledExchange)
