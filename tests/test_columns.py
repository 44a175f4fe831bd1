"""Named columns of packed parameter arrays (issue #25, item 4: parameters by name)."""

import numpy as np
import pytest

from ti_encircle.core.columns import Columns


def test_indices_width_and_pack_by_name():
    cols = Columns("safety", ("inv_h", "radius", ("std", 3), "gain"))
    assert (cols.inv_h, cols.radius, cols.std, cols.gain, cols.width) == (0, 1, 2, 5, 6)
    assert cols.fields == ("inv_h", "radius", "std", "gain")
    assert cols.count("std") == 3 and cols.count("gain") == 1
    out = cols.pack(gain=4.0, radius=0.5, inv_h=2.0, std=(1.0, 2.0, 3.0))
    assert out.dtype == np.float64
    assert out.tolist() == [2.0, 0.5, 1.0, 2.0, 3.0, 4.0]


def test_pack_names_missing_and_unknown_columns():
    cols = Columns("safety", ("radius", "gain", "damping"))
    with pytest.raises(ValueError) as exc:
        cols.pack(radius=1.0, gian=2.0)
    msg = str(exc.value)
    assert "safety" in msg and "'gain'" in msg and "'damping'" in msg and "'gian'" in msg
    with pytest.raises(ValueError, match="takes 3"):
        Columns("s", (("std", 3),)).pack(std=(1.0, 2.0))


def test_tail_and_integer_dtype():
    cols = Columns("control", ("on", "delay"), dtype=np.int64, tail="drop_steps")
    assert cols.drop_steps == cols.width == 2
    out = cols.pack(on=1, delay=3, drop_steps=[[5, 6], [7, 8]])
    assert out.dtype == np.int64 and out.tolist() == [1, 3, 5, 6, 7, 8]
    assert cols.pack(on=0, delay=0).tolist() == [0, 0]  # the tail may be empty
    assert cols.zeros(tail=3).shape == (5,) and cols.zeros(4).shape == (4, 2)


def test_view_reads_and_writes_by_name():
    cols = Columns("counts", ("delivered", "sent", ("pair", 2)), tail="rest")
    a = np.zeros((3, cols.width + 2))
    v = cols.view(a)
    v.sent = [1.0, 2.0, 3.0]
    v.pair = 7.0
    v.rest = -1.0
    assert a[:, cols.sent].tolist() == [1.0, 2.0, 3.0]
    assert np.all(a[:, 2:4] == 7.0) and np.all(a[:, 4:] == -1.0)
    assert v.delivered.tolist() == [0.0, 0.0, 0.0]
    assert v.pair.shape == (3, 2)
    with pytest.raises(AttributeError, match="no column 'sentt'"):
        v.sentt
    with pytest.raises(ValueError, match="shape"):
        cols.view(np.zeros((3, 2)))


@pytest.mark.parametrize("fields", [("a", "a"), ("width",), ("_x",), ("a b",), (("a", 0),)])
def test_bad_field_names_are_refused(fields):
    with pytest.raises(ValueError):
        Columns("bad", fields)


def test_feature_columns_are_packed_as_before():
    """The features' layouts by name: the words the kernels read, at the indices they had."""
    from ti_encircle.features.proximity.grid import PRM, pack_params

    prm = pack_params(10, search_radius=0.5, collision_distance=0.2, safety_radius=0.4,
                      gain=3.0, max_accel=5.0, damping=0.7)
    v = PRM.view(prm)
    assert prm.shape == (PRM.width,) == (14,)
    assert (v.radius, v.gain, v.max_accel, v.damping) == (0.4, 3.0, 5.0, 0.7)
    assert v.search2 == 0.25 and v.coll2 == pytest.approx(0.04) and v.target == 1.0
    assert (PRM.inv_h, PRM.radius, PRM.gain, PRM.max_accel, PRM.damping, PRM.move2) == \
        (0, 3, 4, 5, 11, 13)


def test_maneuver_array_by_name():
    """``man``: kind, omega, t, n_knots, the 7 harmonic words (bias, amp, w, phase), the knots."""
    from types import SimpleNamespace

    from ti_encircle.features.target_input.taichi import MAN, maneuver_array

    pb = SimpleNamespace(input_kind=2, omega=0.25, input_coef=np.arange(7.0),
                         input_knots=np.array([[0.0, 1.0, 2.0], [1.5, 3.0, 4.0]]))
    man = maneuver_array(pb)
    assert man.tolist() == [2.0, 0.25, 0.0, 2.0] + list(np.arange(7.0)) + \
        [0.0, 1.0, 2.0, 1.5, 3.0, 4.0]
    v = MAN.view(man)
    assert v.amp.tolist() == [2.0, 3.0] and v.w == 4.0 and v.phase.tolist() == [5.0, 6.0]
    assert v.knots.tolist() == [0.0, 1.0, 2.0, 1.5, 3.0, 4.0] and MAN.knots == MAN.width == 11


def test_communication_columns_keep_their_words():
    from ti_encircle.features.communication.taichi import LINK_COUNT, LINK_CTRL, LINK_SCAL

    assert LINK_CTRL.dtype == np.int64 and LINK_CTRL.width == LINK_CTRL.drop_steps == 9
    assert (LINK_CTRL.on, LINK_CTRL.loss_seed, LINK_CTRL.dropout,
            LINK_CTRL.switching) == (0, 4, 7, 8)
    assert (LINK_SCAL.noise_std, LINK_SCAL.p, LINK_SCAL.loss_bad, LINK_SCAL.pi_bad) == (0, 3, 7, 8)
    assert (LINK_COUNT.delivered, LINK_COUNT.sent, LINK_COUNT.row_sum,
            LINK_COUNT.ring_read) == (0, 1, 2, 3)
