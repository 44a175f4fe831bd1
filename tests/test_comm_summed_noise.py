"""Noise without a loss model: the links' summed noise (docs/communication.md, "Random streams").

A follower uses its links' noise only through ``sum_j a_ij n_ij``; the explicit scheme draws that
sum as one Gaussian per column, ``receiver_noise`` times ``sqrt(sum_j a_ij^2)`` over the live
links. The Taichi kernels (both launches) and the NumPy reference must agree on it, with every
link live (the perfect sums less the draw), with a dropped follower (its links leave the sum)
and with a delay (the ring's packets plus the draw). The paper's scenario, 4 followers on a ring
pinned once, shortened.
"""

import numpy as np
import pytest

from test_comm_run import ARRAYS, _problem, _raw, _same, _taichi
from ti_encircle.backends.numpy.driver import run_reference_raw
from ti_encircle.core.streams import receiver_noise
from ti_encircle.features.communication.numpy import ReferenceLinks

NOISE = {"std": {"p": 0.02, "v": 0.01, "a": 0.005}, "seed": 11}
CASES = {
    "live": {"noise": NOISE},
    "dropout": {"noise": NOISE, "dropout": [{"follower": 2, "t": 0.1}]},
    "delay": {"noise": NOISE, "delay": 0.003},
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_summed_noise_runs_agree_across_launches_and_backends(name):
    """Both launches bit for bit; the reference to 1e-9 (its sums are sparse products, the
    kernels' gathers: rounding, amplified over 0.3 s by the sign terms as in test_comm_run)."""
    pb = _problem(_raw(CASES[name], t_final=0.3))
    fused, per_step = _taichi(pb, "fused_loop"), _taichi(pb, "per_step")
    assert _same(fused, per_step)
    assert np.array_equal(fused.links, per_step.links)
    ref = run_reference_raw(pb)
    for k in ARRAYS:
        assert np.max(np.abs(getattr(fused, k) - getattr(ref, k))) <= 1e-9, k
    assert np.array_equal(fused.links[0], ref.links[0])
    perfect = _taichi(_problem(_raw(CASES[name] | {"noise": {"std": 0.0}}, t_final=0.3)))
    assert not np.array_equal(perfect.final_state, fused.final_state)  # the noise did act


def test_the_summed_noise_has_the_variance_of_the_live_links():
    """sqrt(sum_j a_ij^2) of the live links times the receiver's draw: the ring's 2 neighbours
    plus a_i0^2 for the pinned follower; a dropped follower's links leave its neighbours' sums
    and its own sum is zero."""
    pb = _problem(_raw(CASES["dropout"], t_final=0.3))
    links = ReferenceLinks(pb)
    x, tgt = pb.state0[0], pb.target0[0]
    std = pb.comm.noise_std
    deg = np.diff(pb.indptr).astype(float)
    a0 = np.asarray(pb.a0, float)
    for k, gone in ((0, None), (150, 2)):
        links.step(k, x, tgt, count=False)
        g = receiver_noise(pb.comm.noise_seed, links.member, k, np.arange(1, pb.n_followers + 1),
                           std)
        w2 = deg + a0 * a0
        if gone is not None:  # follower 2 of the ring 1-2-3-4-1 is silent from t = 0.1 s
            w2 = w2.copy()
            w2[gone - 1] = 0.0
            w2[[0, 2]] -= 1.0  # its neighbours 1 and 3 lose one link each
        assert np.allclose(links.summed, g * np.sqrt(w2)[:, None], rtol=1e-15, atol=0.0), k
