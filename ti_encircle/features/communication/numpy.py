"""The NumPy reference's imperfect communication (issue 13): broadcast, noise, loss, hold.

The per-step rules of docs/communication.md ("How this plugs into the step") for all members and
links at once, drawn from :mod:`ti_encircle.core.streams` (the same streams the Taichi side draws on the
device, written independently). Link slots and array layouts are those of
:mod:`.links`.
"""

from __future__ import annotations

import numpy as np

from ...core.streams import (CH_BERNOULLI, CH_GE_INITIAL, CH_GE_TRANSITION, CH_LOSS,
                             link_noise, receiver_noise, uniform_pair, uniform_quad)
from .links import BAD, ge_stationary_bad

__all__ = ["broadcast", "bernoulli_lost", "ge_initial_state", "ge_step", "hold", "ring_init",
           "deliver", "ReferenceLinks"]


def broadcast(state: np.ndarray, target: np.ndarray) -> np.ndarray:
    """What every agent sends at one step, (B, N, 12) (module docstring, "Broadcast columns").

    Parameters
    ----------
    state : numpy.ndarray
        (B, N, 20) state in the layout of :mod:`ti_encircle.problem.build`.
    target : numpy.ndarray
        (B, 6) target state x_T.
    """
    out = np.array(state[:, :, 6:18], dtype=np.float64)
    out[:, 0, 0:6] = target
    out[:, 0, 6:12] = state[:, 0, 0:6]
    return out


# ----------------------------------------------------------------------------- loss
def bernoulli_lost(seed, member, step, receiver, sender, p: float) -> np.ndarray:
    """Whether the packet of each link at ``step`` is lost, independently with probability p.

    Lost iff ``u < p`` with u the 32-bit uniform of the step: word ``step mod 4`` of the block of
    step word ``step // 4``, channel ``CH_BERNOULLI`` (one block serves four steps of a link).
    p = 0 never loses (u > 0) and p = 1 always does (u < 1). Arguments broadcast as in
    :func:`comm_streams.uniform_pair`. Returns a bool array of the broadcast shape.
    """
    step = np.asarray(step, dtype=np.int64)
    u = uniform_quad(seed, member, step // 4, receiver, sender, CH_BERNOULLI)
    word = np.broadcast_to(step % 4, u.shape[:-1])
    return np.take_along_axis(u, word[..., None], axis=-1)[..., 0] < p



def ge_initial_state(seed, member, receiver, sender, p_gb: float, p_bg: float) -> np.ndarray:
    """Initial GE state of each link, drawn from the stationary law (int8, 1 = bad).

    Uniform 0 of channel ``CH_GE_INITIAL`` at step 0: bad iff ``u < p_gb / (p_gb + p_bg)``, so
    the measured loss rate is the stationary one from the first step.
    """
    u = uniform_pair(seed, member, 0, receiver, sender, CH_GE_INITIAL)[..., 0]
    return (u < ge_stationary_bad(p_gb, p_bg)).astype(np.int8)


def ge_step(state, seed, member, step, receiver, sender, p_gb: float, p_bg: float,
            loss_good: float, loss_bad: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of the Gilbert-Elliott loss of each link: (lost, next state).

    The packet of ``step`` is lost with probability ``loss_good`` or ``loss_bad`` of the link's
    current state (uniform 0 of ``CH_LOSS``); then the chain moves good -> bad with probability
    ``p_gb``, bad -> good with ``p_bg`` (uniform 0 of ``CH_GE_TRANSITION``).

    Parameters
    ----------
    state : array_like
        Current states (int, 1 = bad), shape S (e.g. (B, E)).
    seed, member, step, receiver, sender : int or array_like
        Broadcast to S.

    Returns
    -------
    lost : numpy.ndarray
        S bool.
    new_state : numpy.ndarray
        S int8.
    """
    state = np.asarray(state)
    u_loss = uniform_pair(seed, member, step, receiver, sender, CH_LOSS)[..., 0]
    u_move = uniform_pair(seed, member, step, receiver, sender, CH_GE_TRANSITION)[..., 0]
    bad = state == BAD
    lost = u_loss < np.where(bad, loss_bad, loss_good)
    new = np.where(bad, u_move >= p_bg, u_move < p_gb)
    return lost, new.astype(np.int8)


def hold(fresh: np.ndarray, held: np.ndarray, lost: np.ndarray) -> np.ndarray:
    """The hold rule: a lost packet leaves the receiver with the last value it received.

    Parameters
    ----------
    fresh : numpy.ndarray
        (B, E, 12) what each link would deliver this step (after noise and delay).
    held : numpy.ndarray
        (B, E, 12) last received values; **updated in place** where the packet arrived.
    lost : numpy.ndarray
        (B, E) bool.

    Returns
    -------
    numpy.ndarray
        ``held`` (after the update): the values the receivers use this step.
    """
    ok = ~np.asarray(lost, dtype=bool)
    held[ok] = fresh[ok]
    return held



def ring_init(broadcast0: np.ndarray, depth: int) -> np.ndarray:
    """The ring before step 0: every slot the step-0 broadcast (constant history for t < 0).

    Parameters
    ----------
    broadcast0 : numpy.ndarray
        (B, N, 12) broadcast at step 0 (:func:`broadcast`).
    depth : int
        L from :func:`ring_depth` (> 0).

    Returns
    -------
    numpy.ndarray
        (B, L, N, 12) float64.
    """
    return np.repeat(np.asarray(broadcast0, np.float64)[:, None], depth, axis=1)



# ----------------------------------------------------------------------------- one step
def deliver(sent: np.ndarray, receiver, sender, step: int, held: np.ndarray, *, members=None,
            noise_std=None, noise_seed: int = 0, loss=None, loss_seed: int = 0,
            ge_state: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Steps 2-4 of docs/communication.md ("How this plugs into the step") for one outer step.

    Parameters
    ----------
    sent : numpy.ndarray
        (B, N, 12) what each agent's packet of this step carries (step 1: the live broadcast, or
        the ring entry ``step - lag``).
    receiver, sender : array_like
        (E,) link endpoints (:func:`link_endpoints`).
    step : int
        Outer step k (the streams' step word).
    held : numpy.ndarray
        (B, E, 12) last received values; updated in place.
    members : array_like, optional
        (B,) ensemble member numbers (the stream key); default 0..B-1.
    noise_std : array_like, optional
        (3,) sigma of the p, v, a levels; None or all zero: no noise.
    noise_seed, loss_seed : int
        Stream seeds of the noise and of the loss.
    loss : None, float or (p_gb, p_bg, loss_good, loss_bad)
        No loss, Bernoulli with that p, or Gilbert-Elliott with those parameters.
    ge_state : numpy.ndarray, optional
        (B, E) int8 GE states (required for Gilbert-Elliott); advanced in place.

    Returns
    -------
    values : numpy.ndarray
        (B, E, 12) the values the receivers use this step (``held`` itself).
    lost : numpy.ndarray
        (B, E) bool, the packets lost this step (all False without loss).
    """
    recv = np.asarray(receiver, np.int64)
    send = np.asarray(sender, np.int64)
    nb = sent.shape[0]
    mem = np.arange(nb, dtype=np.int64) if members is None else np.asarray(members, np.int64)
    fresh = sent[:, send]
    if noise_std is not None and np.any(np.asarray(noise_std) != 0):
        fresh = fresh + link_noise(noise_seed, mem[:, None], step, recv[None], send[None],
                                   noise_std)
    if loss is None:
        lost = np.zeros((nb, len(recv)), bool)
    elif np.ndim(loss) == 0:
        lost = bernoulli_lost(loss_seed, mem[:, None], step, recv[None], send[None], float(loss))
    else:
        if ge_state is None:
            raise ValueError("Gilbert-Elliott loss needs the links' ge_state (B, E)")
        lost, ge_state[...] = ge_step(ge_state, loss_seed, mem[:, None], step, recv[None],
                                      send[None], *loss)
    return hold(fresh, held, lost), lost


# ----------------------------------------------------------------------------- the reference's links
class ReferenceLinks:
    """The links of one (B = 1) reference run (noise, loss, hold and a delay of D steps): per
    outer step :meth:`step`, per evaluation
    :meth:`residuals` (docs/communication.md, "How this plugs into the step", explicit scheme).

    Link slots are those of :mod:`.links` (the CSR entries, then one leader
    slot per follower), of which only the live ones (CSR entries and the pinned followers'
    leader slots) carry packets. Drawn from :mod:`ti_encircle.core.streams` with the member number
    ``problem.comm.members(1)[0]`` as key word 1.

    Parameters
    ----------
    problem : Problem
        With ``problem.comm`` set (a :class:`.spec.CommSpec`).
    """

    def __init__(self, problem):
        import scipy.sparse as sp

        from .links import link_endpoints

        spec = problem.comm
        self.spec = spec
        self.member = int(spec.members(1)[0])
        recv, send = link_endpoints(problem.indptr, problem.indices)
        m, nnz = problem.n_followers, len(problem.indices)
        live = np.ones(len(recv), bool)
        live[nnz:] = np.asarray(problem.a0) > 0
        self.slot = np.flatnonzero(live)
        self.recv, self.send = recv[live], send[live]
        weight = np.ones(len(self.slot))
        weight[self.slot >= nnz] = np.asarray(problem.a0)[self.slot[self.slot >= nnz] - nnz]
        # z_i = sum over i's live slots of w_e (o_i - o~_e): one sparse sum per evaluation
        self.rows = sp.csr_matrix((weight, (self.recv - 1, np.arange(len(self.slot)))),
                                  shape=(m, len(self.slot)))
        self.weight = weight
        self.held = None
        self.noise = np.zeros((len(self.slot), 12))
        self.summed = np.zeros((m, 12))  # noise without loss: sum_j a_ij n_ij per receiver
        self.lost = np.zeros(len(self.slot), bool)
        self.ge = None
        self.delivered = 0
        self.sent = 0
        self.delay = int(spec.delay_steps)
        self.ring = None  # (L, N, 12), L = D + 1: broadcast of step k in slot k mod L
        # dropout: agent i is silent from step drop[i] on; its links (and pin) leave H
        drop = spec.dropout
        self.drop = None if drop is None else drop.drop_steps([self.member])[0]  # (N,)
        self.slots = [] if drop is None else list(drop.slot_changes(self.member))
        self.alive = np.ones(len(self.slot), bool)
        self._all_rows = self.rows
        self.m = m
        self.a0 = np.asarray(problem.a0, np.float64)
        self._pending = None  # switching: the links of the next graph (:meth:`rewire`)
        self._fresh = None

    def rewire(self, edges) -> None:
        """Switching graphs: the follower graph from the next :meth:`step` on, (E, 2) follower
        numbers 1..M; the pinned followers keep their leader links (pinning is fixed)."""
        e = np.asarray(edges, np.int64).reshape(-1, 2)
        r = np.concatenate([e[:, 0], e[:, 1]])
        s = np.concatenate([e[:, 1], e[:, 0]])
        order = np.lexsort((s, r))
        pins = np.flatnonzero(self.a0 > 0) + 1
        recv = np.concatenate([r[order], pins])
        send = np.concatenate([s[order], np.zeros(len(pins), np.int64)])
        weight = np.concatenate([np.ones(len(r)), self.a0[pins - 1]])
        self._pending = (recv, send, weight)

    def _switch(self, k: int) -> None:
        """Apply a pending :meth:`rewire` at step k: persisting links keep their held values
        and GE states (by their (receiver, sender) pair), new ones are marked fresh."""
        import scipy.sparse as sp

        from .links import carry_link_state

        recv, send, weight = self._pending
        self._pending = None
        n = len(recv)
        if self.held is not None:
            fresh = ~carry_link_state(self.recv, self.send, recv, send,
                                      np.ones((1, len(self.recv)), bool), False)[0]
            self.held = carry_link_state(self.recv, self.send, recv, send, self.held[None],
                                         0.0)[0]
            if self.ge is not None:
                self.ge = carry_link_state(self.recv, self.send, recv, send, self.ge[None], 0)[0]
            self._fresh = fresh
        self.recv, self.send, self.weight = recv, send, weight
        self.rows = sp.csr_matrix((weight, (recv - 1, np.arange(n))), shape=(self.m, n))
        self._all_rows = self.rows
        self.alive = np.ones(n, bool)
        self.noise = np.zeros((n, 12))
        self.lost = np.zeros(n, bool)

    def step(self, k: int, x: np.ndarray, target: np.ndarray, count: bool) -> None:
        """Noise, loss and hold of outer step k from the state ``x`` (N, 20), ``target`` (6,) at
        its start; ``count``: add the step's packets to :attr:`delivered` and :attr:`sent`."""
        sp_ = self.spec
        if self._pending is not None:  # switching graphs
            self._switch(k)
        if self.drop is not None:  # the links whose receiver and sender both still talk
            alive = (k < self.drop[self.recv]) & (k < self.drop[self.send])
            if not np.array_equal(alive, self.alive):
                self.alive = alive
                self.rows = self._all_rows[:, np.flatnonzero(alive)]
        now = broadcast(x[None], target[None])[0]  # (N, 12)
        sent = now[self.send]  # (E', 12)
        if self.delay > 0:  # the broadcast of step k - D (step 0 before that: ring_init)
            depth = self.delay + 1
            if self.ring is None:
                self.ring = ring_init(now[None], depth)[0]
            self.ring[k % depth] = now
            sent = self.ring[(k + 1) % depth][self.send]
        if self.held is None:  # k = 0: every link starts from the sender's value
            self.held = sent.copy()
        elif self._fresh is not None:  # switching: a link that appears starts as at k = 0
            f = self._fresh
            self.held[f] = sent[f]
            if self.ge is not None and f.any():
                u = uniform_pair(sp_.loss_seed, self.member, k, self.recv[f], self.send[f],
                                 CH_GE_INITIAL)[..., 0]
                self.ge[f] = (u < ge_stationary_bad(*sp_.loss[1:3])).astype(np.int8)
            self._fresh = None
        if sp_.noisy and sp_.loss_model == 0:  # only the sums are used: one draw a receiver
            self.summed = self.summed_noise(k)
        elif sp_.noisy:
            self.noise = link_noise(sp_.noise_seed, self.member, k, self.recv, self.send,
                                    sp_.noise_std)
        if sp_.loss_model == 1:
            self.lost = bernoulli_lost(sp_.loss_seed, self.member, k, self.recv, self.send,
                                       sp_.loss[0])
        elif sp_.loss_model == 2:
            if self.ge is None:
                self.ge = ge_initial_state(sp_.loss_seed, self.member, self.recv, self.send,
                                           *sp_.loss[1:3])
            self.lost, self.ge = ge_step(self.ge, sp_.loss_seed, self.member, k, self.recv,
                                         self.send, *sp_.loss[1:])
        hold((sent + self.noise)[None], self.held[None], self.lost[None])  # in place
        if count:
            self.delivered += int(np.count_nonzero(~self.lost & self.alive))
            self.sent += int(np.count_nonzero(self.alive))

    def summed_noise(self, k: int) -> np.ndarray:
        """(M, 12) ``sum_j a_ij n_ij`` over each follower's live links at step k, drawn as one
        Gaussian per column (:func:`receiver_noise` times ``sqrt(sum_j a_ij^2)``: the count of
        live neighbour links plus the live pin's a_i0^2, as the kernels add them)."""
        live = self.alive
        nbr = live & (self.send > 0)
        pin = live & (self.send == 0)
        w2 = np.bincount(self.recv[nbr] - 1, minlength=self.m).astype(np.float64)
        a = np.zeros(self.m)
        a[self.recv[pin] - 1] = self.weight[pin] * self.weight[pin]
        g = receiver_noise(self.spec.noise_seed, self.member, k, np.arange(1, self.m + 1),
                           self.spec.noise_std)
        return g * np.sqrt(w2 + a)[:, None]

    def residuals(self, x: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(M, 12) neighbour sums of (9), (16) with the received values: the live broadcast plus
        the step's noise over a delivered link, the held value over a lost one; without a loss
        model the links' noise enters as their summed noise (:meth:`summed_noise`)."""
        a = np.flatnonzero(self.alive) if self.drop is not None else slice(None)
        if self.delay > 0:  # every link gives its packet, D steps old, fixed over the step
            z = self.rows @ (x[self.recv[a], 6:18] - self.held[a])
        else:
            live = broadcast(x[None], target[None])[0][self.send[a]] + self.noise[a]
            got = np.where(self.lost[a, None], self.held[a], live)
            z = self.rows @ (x[self.recv[a], 6:18] - got)
        if self.spec.noisy and self.spec.loss_model == 0:
            z = z - self.summed
        return z

    def drop_errors(self, k: int, terr: np.ndarray, lerr: np.ndarray) -> None:
        """Zero, in place, the (M,) observer errors of the followers silent at step k: a
        dropped follower is left out of the max-based metrics."""
        if self.drop is not None:
            gone = self.drop[1:] <= k
            terr[gone] = 0.0
            lerr[gone] = 0.0

    def apply_slots(self, k: int, co) -> None:
        """With ``reassign``: give the reference's coefficients ``co`` the followers' slots of
        every dropout step <= k not yet applied (:meth:`Coefficients.set_slots
        <ti_encircle.backends.numpy.stages.Coefficients.set_slots>`: (19) and the stages that
        turn with the slots, e.g. the rotating ones)."""
        while self.slots and self.slots[0][0] <= k:
            _, c, s = self.slots.pop(0)
            co.set_slots(c[1:], s[1:])
