"""The host loops of the sampled scheme's two launches (docs/sampled.md): the fused kernel in
chunks of steps (:mod:`.sampled`), and three parallel launches a step (:mod:`.sampled_step`).

Both are the engine's loops (:mod:`.engine`) with what the sampled exchange adds between steps:
the slots of a reassigning dropout (``SampledBuffers.apply_slots``) and the proximity graphs
(``SampledBuffers.apply_graph``, :mod:`.sampled_graph`; the fused launch cuts its chunk at each
change and switch step, ``SampledBuffers.chunk_end``). The features' host hooks run as in the
engine's loops.
"""

from __future__ import annotations

import time

import numpy as np

from . import layout as L
from .pipeline import kernel_for

__all__ = ["run_fused", "run_per_step"]

#: Agent-steps per fused launch (the engine's ``FUSED_CHUNK_AGENT_STEPS``).
CHUNK_AGENT_STEPS = 10_000_000


def run_fused(engine, scheme, pb, buf, progress) -> list[int]:
    """Many steps per launch, the chunks cut where the features or the slots need the host.
    Returns, per member, the buffer that holds its state."""
    kernel = scheme.fused_kernel(buf)
    args = scheme.fused_args(buf)
    buf.ctrl[L.CTRL.k_start] = buf.ctrl[L.CTRL.k_end] = 0
    engine.compile_s = engine._compile(f"{scheme.name}-{engine.precision}", scheme, buf,
                                       lambda: kernel(*args))
    chunk = max(1, CHUNK_AGENT_STEPS // (pb.n_agents * pb.batch))
    t0 = time.perf_counter()
    k = 0
    while k <= pb.n_steps:
        k_end = buf.chunk_end(k, min(k + chunk, pb.n_steps + 1))
        for st in buf.stages:
            k_end = st.chunk_end(k, k_end)
        buf.apply_slots(k)
        graph = buf.apply_graph(k, [int(p) for p in buf.stats[:, L.STATS.parity]])
        if any([st.before_chunk(k, buf, buf.stats[:, L.STATS.parity]) for st in buf.stages]) \
                or graph:
            buf.refresh()
            args = scheme.fused_args(buf)
        buf.ctrl[L.CTRL.k_start] = k
        buf.ctrl[L.CTRL.k_end] = k_end
        kernel(*args)
        k = k_end
        if any([st.after_chunk(buf) for st in buf.stages]):
            buf.refresh()
            args = scheme.fused_args(buf)
        if progress is not None:
            progress(min(k, pb.n_steps))
        if np.any(buf.stats[:, L.STATS.fail] != 0.0):
            break
    engine.run_s = time.perf_counter() - t0
    return [int(p) for p in buf.stats[:, L.STATS.parity]]


def run_per_step(engine, scheme, pb, buf, progress) -> list[int]:
    """The per-step launch (:mod:`.sampled_step`): three parallel launches a step, the host
    swapping the buffers; the slots of a reassigning dropout, then the features' host hooks
    ``before_step``, before each step. Returns, per member, the buffer that holds its state
    (as the engine's launches)."""
    lead, send, follow = kernel_for("sampled", buf.key, "per_step")
    st, ctrl = buf.stats, buf.ctrl
    bufs = [(buf.state_a, buf.target_a), (buf.state_b, buf.target_b)]
    cur = 0
    tol2 = pb.settle_tol ** 2

    def step(k: int) -> None:
        (src, tsrc), (dst, tdst) = bufs[cur], bufs[1 - cur]
        buf.apply_slots(k)
        graph = buf.apply_graph(k, [cur] * pb.batch)
        if any([s_.before_step(k, buf, [cur] * pb.batch, src, tsrc) for s_ in buf.stages]) \
                or graph:
            buf.refresh()
        packs = buf.packs() or (buf.scal,)
        ctrl[L.CTRL.k_start] = k
        st[:, L.STATS.max_et2] = st[:, L.STATS.max_el2] = st[:, L.STATS.bad] = 0.0
        lead(src, dst, tsrc, tdst, buf.params, buf.leader_offset, buf.scal, ctrl, st,
             buf.rec_target, buf.rec_agents, buf.rec_u, buf.rec_s, *packs)
        send(src, dst, tsrc, tdst, buf.scal, ctrl, buf.ring, buf.ring_sent, buf.last,
             buf.drop, buf.sctrl, buf.sscal, buf.counts)
        follow(src, dst, tsrc, buf.params, buf.leader_offset, buf.indptr, buf.indices,
               buf.a0, buf.scal, ctrl, st, buf.rec_agents, buf.rec_u, buf.rec_s,
               buf.rec_terr, buf.rec_lerr, buf.held, buf.ring, buf.ring_sent, buf.last, buf.ge,
               buf.drop, buf.members, buf.sctrl, buf.sscal, buf.counts, buf.gmask, buf.lstate,
               *packs)

    done = []
    engine.compile_s = engine._compile(f"sampled-step-{engine.precision}", scheme, buf,
                                       lambda: (step(0), done.append(0)))
    t0 = last = time.perf_counter()
    for k in range(pb.n_steps + 1):
        if not (k == 0 and done):
            step(k)
        st[st[:, L.STATS.max_et2] > tol2, L.STATS.last_t] = k
        st[st[:, L.STATS.max_el2] > tol2, L.STATS.last_l] = k
        if k == pb.n_steps:
            break  # computed for the u it records, not taken
        bad = st[:, L.STATS.bad] != 0.0
        if np.any(bad):
            st[bad, L.STATS.fail] = L.FAIL_NONFINITE
            st[bad, L.STATS.fail_step] = k
            break
        st[:, L.STATS.sub_total] += 1.0
        st[:, L.STATS.sub_max] = 1.0
        cur = 1 - cur
        if progress is not None and time.perf_counter() - last > 0.25:
            progress(k + 1)
            last = time.perf_counter()
    if progress is not None:
        progress(pb.n_steps)
    engine.run_s = time.perf_counter() - t0
    return [cur] * pb.batch
