"""Input signals: values, continuity, jumps, segment tables and the stepper staircase.

Every signal is piecewise linear, so the expected values are exact; comparisons allow
one or two roundings of the interpolation arithmetic (1e-15 relative is far above that
and far below anything a scenario could notice).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import (
    Constant,
    Ramp,
    Signal,
    Step,
    Table,
    as_signal,
    interp_inputs,
    segments,
    stepper,
)

ROUND = 1e-15


def test_constant():
    c = Constant(2.5)
    assert c(0.0) == c(1e3) == c.left(7.0) == 2.5
    assert c.knots().size == 0 and c.jumps().size == 0
    with pytest.raises(ParameterError, match="signal value"):
        Constant(math.inf)


def test_step_values_limits_and_jump():
    s = Step(0.4, 1.0, 3.0)
    assert s(0.0) == 1.0 and s(0.39999) == 1.0
    assert s(0.4) == 3.0 and s.right(0.4) == 3.0  # the value at the step is `after`
    assert s.left(0.4) == 1.0  # limit from the left
    assert s(1.0) == 3.0
    assert list(s.jumps()) == [0.4] and list(s.knots()) == [0.4]
    # a step to the same value is continuous: a knot but no jump
    assert Step(0.4, 1.0, 1.0).jumps().size == 0
    with pytest.raises(ParameterError, match="step time"):
        Step(math.nan, 0.0, 1.0)


def test_ramp_values_and_continuity():
    r = Ramp(0.2, 0.6, 1.0, 3.0)
    assert r(0.0) == 1.0 and r(0.2) == 1.0
    assert r(0.4) == pytest.approx(2.0, rel=ROUND)
    assert r(0.6) == 3.0 and r(5.0) == 3.0
    assert r.jumps().size == 0 and list(r.knots()) == [0.2, 0.6]
    for tk in (0.2, 0.6):  # continuous at its knots: left and right limits agree
        assert r.left(tk) == r.right(tk)
        assert r(tk - 1e-12) == pytest.approx(r(tk), abs=1e-11)
    with pytest.raises(ParameterError, match="t1"):
        Ramp(0.5, 0.5, 0.0, 1.0)


def test_table_interpolates_and_holds_outside():
    tb = Table((0.0, 1.0, 2.0), (0.0, 10.0, 4.0))
    assert tb(-1.0) == 0.0 and tb(3.0) == 4.0
    assert tb(0.5) == pytest.approx(5.0, rel=ROUND)
    assert tb(1.5) == pytest.approx(7.0, rel=ROUND)
    assert tb.jumps().size == 0
    with pytest.raises(ParameterError, match="strictly increasing"):
        Table((0.0, 0.0), (1.0, 2.0))
    with pytest.raises(ParameterError, match="same"):
        Table((0.0, 1.0), (1.0,))


def test_as_signal():
    c = Constant(1.0)
    assert as_signal(c) is c
    assert isinstance(as_signal(3), Constant) and as_signal(3)(0.0) == 3.0


def test_segments_cut_at_every_jump_and_tabulate_the_knots():
    sig: list[Signal] = [Ramp(0.2, 0.6, 0.0, 1.0), Step(0.8, 0.0, 2.0), Constant(5.0),
                         Step(0.3, 1.0, -1.0)]
    segs = segments(sig, 1.2)
    assert [(s.t0, s.t1) for s in segs] == [(0.0, 0.3), (0.3, 0.8), (0.8, 1.2)]
    # the ramp's knots 0.2 and 0.6 are inside tables; the jumps are the ends
    assert list(segs[0].T) == [0.0, 0.2, 0.3]
    assert list(segs[1].T) == [0.3, 0.6, 0.8]
    assert list(segs[2].T) == [0.8, 1.2]
    # the ends hold the one-sided limits: no row straddles a jump
    assert segs[0].U[-1, 3] == 1.0 and segs[1].U[0, 3] == -1.0
    assert segs[1].U[-1, 1] == 0.0 and segs[2].U[0, 1] == 2.0
    for s in segs:
        assert s.U.shape == (s.T.size, len(sig))
    # interpolation in each table reproduces every signal inside its segment
    rng = np.random.default_rng(1)
    u = np.empty(len(sig))
    for s in segs:
        for t in rng.uniform(s.t0, s.t1, 20):
            interp_inputs(t, s.T, s.U, u)
            np.testing.assert_allclose(u, [g(t) for g in sig], rtol=ROUND, atol=1e-15)


def test_segments_ignore_jumps_outside_the_window():
    segs = segments([Step(-1.0, 0.0, 1.0), Step(2.0, 0.0, 1.0)], 1.0)
    assert len(segs) == 1 and list(segs[0].T) == [0.0, 1.0]
    assert list(segs[0].U[:, 0]) == [1.0, 1.0] and list(segs[0].U[:, 1]) == [0.0, 0.0]
    later = segments([Step(0.5, 0.0, 1.0)], 2.0, t_start=1.0)
    assert [(s.t0, s.t1) for s in later] == [(1.0, 2.0)]


def test_stepper_staircase():
    # 0.5 -> 0.35 in steps of 0.05 every 0.1 s from t0 = 0.3: three steps, each moving
    # in 10 % of the period, then dwelling
    st = stepper(0.3, 0.5, 0.35, 0.05, 0.1)
    assert st.t == pytest.approx((0.3, 0.31, 0.4, 0.41, 0.5, 0.51), rel=ROUND)
    assert st.v == pytest.approx((0.5, 0.45, 0.45, 0.4, 0.4, 0.35), rel=ROUND)
    assert st(0.0) == 0.5 and st(10.0) == 0.35  # held outside
    assert st(0.305) == pytest.approx(0.475, rel=1e-12)  # halfway through the first move
    assert st.jumps().size == 0  # a real rotor moves continuously
    vals = [st(t) for t in np.linspace(0.0, 1.0, 201)]
    assert np.all(np.diff(vals) <= 0.0)  # monotone toward v1


def test_stepper_last_step_takes_what_is_left_and_turns_either_way():
    up = stepper(0.0, 0.0, 1.0, 0.3, 1.0)  # 0.3, 0.6, 0.9, then 0.1 left
    assert up.v[-1] == 1.0 and up.v[1::2] == pytest.approx((0.3, 0.6, 0.9, 1.0))
    assert stepper(0.0, 1.0, 0.0, 0.25, 1.0).v[-1] == 0.0
    # a whole number of steps stays whole despite rounding (0.9 / 0.06 =
    # 15.000000000000002): fifteen steps, not a sixteenth of zero length
    assert 0.9 / 0.06 > 15.0
    st = stepper(0.0, 0.0, 0.9, 0.06, 1.0)
    assert len(st.v) == 1 + 2 * 15 - 1 and st.v[-1] == 0.9
    # no move: a single-point table, constant
    assert stepper(0.0, 0.5, 0.5, 0.1, 1.0)(3.0) == 0.5


@pytest.mark.parametrize(("args", "named"), [
    ((0.0, 0.0, 1.0, 0.0, 1.0), "step_size"),
    ((0.0, 0.0, 1.0, 0.1, -1.0), "step_period"),
    ((0.0, math.nan, 1.0, 0.1, 1.0), "v0"),
])
def test_stepper_validates_its_arguments(args, named):
    with pytest.raises(ParameterError, match=named):
        stepper(*args)


def test_segments_of_equal_signals_are_kept_and_read_only():
    """The same (equal) signals over the same span give the very same segments, their
    tables read-only, and the tables of freshly built ones to the bit; a zero of either
    sign is +0.0 in the tables (the one pair of equal floats with two bit patterns, so
    equal signals always mean equal bits)."""
    from flowdivider.scenarios.signals import _segments

    sig = [Constant(1e-4), Constant(0.5), Step(0.4, 2e-6, 1.5e-6), Ramp(0.1, 0.3, 0.0, 1.0),
           Table((0.0, 0.6, 0.9), (1.0, 3.0, 2.0))]
    a = segments(sig, 1.2)
    b = segments([Constant(1e-4), Constant(0.5), Step(0.4, 2e-6, 1.5e-6),
                  Ramp(0.1, 0.3, 0.0, 1.0), Table((0.0, 0.6, 0.9), (1.0, 3.0, 2.0))], 1.2)
    assert len(a) == len(b) == 2 and all(x is y for x, y in zip(a, b, strict=True))
    fresh = _segments(sig, 1.2, 0.0)
    for seg, new in zip(a, fresh, strict=True):
        assert not (seg.T.flags.writeable or seg.U.flags.writeable)
        assert seg.T.tobytes() == new.T.tobytes() and seg.U.tobytes() == new.U.tobytes()
    with pytest.raises(ValueError):
        a[0].U[0, 0] = 1.0
    with pytest.raises(ValueError):  # nor can a caller make a kept table writable again
        a[0].U.flags.writeable = True
    assert segments(sig, 1.3)[0] is not a[0]  # another span: other segments
    neg, pos = segments([Constant(-0.0)], 1.0), segments([Constant(0.0)], 1.0)
    assert neg[0].U.tobytes() == pos[0].U.tobytes() == np.zeros((2, 1)).tobytes()


def test_a_users_own_signal_class_is_never_kept():
    """A signal class the library does not know may change between runs: its segments
    are built anew every time (they follow the change)."""

    class Adjustable(Constant):
        pass

    knob = Adjustable(1.0)
    first = segments([knob], 1.0)
    object.__setattr__(knob, "value", 2.0)
    again = segments([knob], 1.0)
    assert first[0].U[0, 0] == 1.0 and again[0].U[0, 0] == 2.0
