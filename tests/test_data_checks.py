"""The declared-range arrays that every stored reward and cost is checked against."""

import numpy as np

from sb3_mpac.mpac.data_checks import checked_ranges


def test_no_declared_range_checks_nothing():
    assert checked_ranges([None, None]) is None


def test_undeclared_heads_are_unbounded_and_bounds_widen_by_a_float32_step():
    low, high, low_checked, high_checked = checked_ranges([(0.0, 1.0), None, (-2.0, 0.5)])
    np.testing.assert_array_equal(low, [0.0, -np.inf, -2.0])
    np.testing.assert_array_equal(high, [1.0, np.inf, 0.5])
    assert low_checked[1] == -np.inf and high_checked[1] == np.inf
    # One float32 step past a bound (a value on it, rounded when stored) passes; 1e-4 past it does not
    f32_step = float(np.finfo(np.float32).eps)
    assert 1.0 + f32_step <= high_checked[0] and -2.0 - 2 * f32_step >= low_checked[2]
    assert 1.0 + 1e-4 > high_checked[0] and -2.0 - 1e-4 < low_checked[2]
