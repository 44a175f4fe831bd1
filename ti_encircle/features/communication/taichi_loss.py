"""Taichi loss rules of one link (issue 13): Bernoulli outcomes by blocks of four steps, the
Gilbert-Elliott chain's loss and transition.

The Taichi twins of :func:`.numpy.bernoulli_lost` and :func:`.numpy.ge_step` on the streams of
:mod:`ti_encircle.backends.taichi.streams`; :func:`.taichi.func_comm_step` draws the same numbers
from one call site per link (its ``want`` bits), through :func:`func_bernoulli_bits` and
:func:`func_ge_move`.
"""

import taichi as ti

from ...core.streams import CH_BERNOULLI, CH_GE_TRANSITION, CH_LOSS, UNIFORM32_SCALE
from ...backends.taichi.streams import func_philox4x32, func_uniform_pair
from .links import BAD

__all__ = ["func_bernoulli_bits", "func_bernoulli_lost", "func_ge_lost", "func_ge_move",
           "func_ge_next"]


@ti.func
def func_bernoulli_bits(w, p):
    """The four Bernoulli outcomes of one ``CH_BERNOULLI`` block ``w`` (4 u32), as
    :data:`LOST_NEXT`-style bits: bit 1 + t is 1 iff the packet of step 4 g + t is lost."""
    bits = 0
    for t in ti.static(range(4)):
        u = (ti.cast(w[t], ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM32_SCALE)
        bits |= ti.select(u < p, 1, 0) << (1 + t)
    return bits


@ti.func
def func_bernoulli_lost(seed, member, step, receiver, sender, p):
    """Taichi :func:`bernoulli_lost` for one link: True iff its packet of ``step`` is lost."""
    w = func_philox4x32(step // 4, receiver, sender, CH_BERNOULLI, seed, member)
    return (func_bernoulli_bits(w, p) >> (1 + step % 4)) & 1 == 1


@ti.func
def func_ge_lost(seed, member, step, receiver, sender, p):
    """The Gilbert-Elliott loss of one link's packet of ``step`` in a state of loss probability
    p (:func:`ge_step`'s): True iff lost."""
    return func_uniform_pair(seed, member, step, receiver, sender, CH_LOSS)[0] < p


@ti.func
def func_ge_move(st, u, p_gb, p_bg):
    """The Gilbert-Elliott state after one step from state ``st`` with the transition's uniform
    u: good -> bad iff u < p_gb, bad -> good iff u < p_bg (bad stays iff u >= p_bg)."""
    new = ti.select(u < p_gb, 1, 0)
    if st == BAD:
        new = ti.select(u >= p_bg, 1, 0)
    return new


@ti.func
def func_ge_next(st, seed, member, step, receiver, sender, p_gb, p_bg):
    """The Gilbert-Elliott state after ``step`` from state ``st``, Taichi :func:`ge_step` (its
    transition; its loss is :func:`func_ge_lost` with the state's loss probability)."""
    u = func_uniform_pair(seed, member, step, receiver, sender, CH_GE_TRANSITION)[0]
    return func_ge_move(st, u, p_gb, p_bg)
