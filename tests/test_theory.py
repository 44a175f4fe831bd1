"""Tests of ti_encircle.core.theory: nonlinearities, fixed-time bounds (11)/(17), Hurwitz test, slots."""

import math

import numpy as np
import pytest

from ti_encircle.core import theory
from ti_encircle.topology import topology_from_edges


def ring4_lambda_min() -> float:
    """lambda_min(H) of the ring 1-2-3-4-1 with follower 1 pinned, in closed form.

    Derivation: H = L + e1 e1^T. The reflection fixing followers 1 and 3 splits the space; the
    odd vector (0, 1, 0, -1) has eigenvalue 2. On even vectors (a, b, c, b), H acts as
    [[3, -2, 0], [-1, 2, -1], [0, -2, 2]], whose characteristic polynomial is
    lambda^3 - 7 lambda^2 + 12 lambda - 2. Its smallest root by the trigonometric formula for a cubic
    with three real roots (t = lambda - 7/3, t^3 + p t + q = 0).
    """
    a, b, c = -7.0, 12.0, -2.0
    p = b - a * a / 3
    q = 2 * a**3 / 27 - a * b / 3 + c
    roots = [2 * math.sqrt(-p / 3) * math.cos(math.acos(3 * q / (2 * p) * math.sqrt(-3 / p)) / 3
                                              - 2 * math.pi * k / 3) - a / 3 for k in range(3)]
    return min(roots)


LINE4_LAMBDA_MIN = 2 - 2 * math.cos(math.pi / 9)  # path pinned at one end: 2-2cos((2k-1)pi/(2M+1))


def test_sign_and_sig2():
    x = np.array([-2.0, -0.5, 0.0, 0.5, 3.0])
    np.testing.assert_array_equal(theory.sign(x), [-1, -1, 0, 1, 1])
    np.testing.assert_array_equal(theory.sig2(x), [-4.0, -0.25, 0.0, 0.25, 9.0])
    assert theory.sign(0.0) == 0.0 and theory.sig2(0.0) == 0.0
    assert theory.sig2(np.zeros((3, 2))).shape == (3, 2)


def test_ring4_closed_form_matches_topology():
    lam = ring4_lambda_min()
    assert lam == pytest.approx(0.18639, abs=1e-4)  # docs/model.md: ~0.1864
    top = topology_from_edges(4, [[1, 2], [2, 3], [3, 4], [4, 1]], [1], kind="ring")
    assert top.lambda_min_h == pytest.approx(lam, rel=1e-10)


@pytest.mark.parametrize("lam, t1_notes, t2_notes", [(None, 37.8, 75.6),
                                                      (LINE4_LAMBDA_MIN, 58.4, 116.9)],
                         ids=["ring", "line"])
def test_paper_bounds(lam, t1_notes, t2_notes):
    lam = ring4_lambda_min() if lam is None else lam
    n, m = 5, 4
    alpha = beta = np.tile(np.arange(1.0, m + 1), (3, 1))  # section 5: alpha = beta = i
    gamma = kappa = 0.5 * alpha  # gamma = kappa = 0.5 i
    # (11): three levels, each pi N^(1/4) / (2 lambda sqrt(1 * 1)); (17): sqrt(0.5 * 0.5) = 0.5
    t1_hand = 3 * math.pi * 5**0.25 / (2 * lam)
    t2_hand = 3 * math.pi * 5**0.25 / (2 * lam * 0.5)
    assert theory.t1_max(lam, n, alpha, beta) == pytest.approx(t1_hand, rel=1e-3)
    assert theory.t2_max(lam, n, gamma, kappa) == pytest.approx(t2_hand, rel=1e-3)
    exact = {37.8: (37.8053, 75.6106), 58.4: (58.4229, 116.8458)}[t1_notes]
    assert (t1_hand, t2_hand) == pytest.approx(exact, rel=1e-5)
    # docs/model.md rounds these to 0.1 s (its 116.9 is 2 * 58.42 rounded up; exactly 116.846)
    assert t1_hand == pytest.approx(t1_notes, abs=0.06)
    assert t2_hand == pytest.approx(t2_notes, abs=0.06)


def test_fixed_time_bound_levels_and_errors():
    lam = 0.5
    a = np.array([[1.0, 2.0], [4.0, 8.0], [9.0, 9.0]])  # levels p, v, a
    expected = sum(math.pi * 3**0.25 / (2 * lam * math.sqrt(x)) for x in (1.0, 4.0, 9.0))
    assert theory.fixed_time_bound(lam, 3, a, np.ones((3, 2))) == pytest.approx(expected)
    assert theory.fixed_time_bound(lam, 3, 2.0, 2.0) == pytest.approx(
        3 * math.pi * 3**0.25 / (2 * lam * 2.0))
    with pytest.raises(ValueError, match="Assumption 2.1"):
        theory.fixed_time_bound(0.0, 3, 1.0, 1.0)
    with pytest.raises(ValueError, match="> 0"):
        theory.fixed_time_bound(lam, 3, [1.0, -1.0], 1.0)


def test_hurwitz_accepts_paper_gains():
    assert theory.hurwitz_reason(2, 3, 5) is None
    p = theory.poles(2, 3, 5)
    assert np.all(p.real < 0)
    # docs/model.md: slow pair about -0.29 +- 0.61i
    assert p[-1].real == pytest.approx(-0.29, abs=0.01)
    assert abs(p[-1].imag) == pytest.approx(0.61, abs=0.01)
    for r in p:
        assert abs(r**3 + 5 * r**2 + 3 * r + 2) < 1e-9


@pytest.mark.parametrize("k, needle", [((5, 1, 1), "k2*k3 > k1"), ((-2, 3, 5), "k1 > 0"),
                                       ((2, 3, -5), "k3 > 0"), ((2, -3, 5), "k2*k3 > k1")])
def test_hurwitz_rejects(k, needle):
    reason = theory.hurwitz_reason(*k)
    assert reason is not None and needle in reason and "poles" in reason
    assert np.any(theory.poles(*k).real >= 0)


def test_slots():
    ang = theory.slot_angles(math.pi / 5, 5)
    np.testing.assert_allclose(ang, math.pi / 5 + 2 * math.pi * np.arange(5) / 5)
    off = theory.slot_offsets(2.0, math.pi / 5, 5)
    assert off.shape == (5, 2)
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), 2.0)
    np.testing.assert_allclose(off[0], [2 * math.cos(math.pi / 5), 2 * math.sin(math.pi / 5)])
    np.testing.assert_allclose(off.sum(axis=0), 0.0, atol=1e-12)  # evenly spaced ring
