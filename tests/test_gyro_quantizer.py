"""Delta-angle quantizer: whole LSBs, no drift of the running sum, split-invariant."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gyro.quantizer import FRACTION_BITS, DeltaAngleQuantizer

angles = st.lists(st.floats(min_value=-50.0, max_value=50.0), min_size=1, max_size=300)


@settings(max_examples=60, deadline=None)
@given(angles, st.integers(min_value=0, max_value=300))
def test_running_sum_stays_within_half_an_lsb_and_splits_do_not_matter(values, cut):
    x = np.array(values)[:, None]
    whole = DeltaAngleQuantizer(1.0)(x)
    assert np.array_equal(whole, np.rint(whole))
    slack = 0.5 + len(x) * 2.0 ** -(FRACTION_BITS + 1) + 1e-9
    assert np.all(np.abs(np.cumsum(whole) - np.cumsum(x[:, 0])) <= slack)
    split = DeltaAngleQuantizer(1.0)
    assert np.array_equal(np.concatenate([split(x[:cut]), split(x[cut:])]), whole)


def test_reset_forgets_the_residual_and_huge_angles_are_refused():
    q = DeltaAngleQuantizer(0.5)
    first = q(np.full((3, 2), 0.3))
    q.reset()
    assert np.array_equal(q(np.full((3, 2), 0.3)), first)
    with pytest.raises(ValueError, match="67108864 LSB"):
        q(np.array([[2.0**26 * 0.5, 0.0]]))
