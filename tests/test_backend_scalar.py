"""The inlined min/max helpers of the kernels agree with the builtins."""
import math

from hypothesis import given, settings, strategies as st

from btr.backend.scalar import box_gap, larger, smaller

finite = st.floats(allow_nan=False, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_scalar_larger_smaller_match_builtins(a, b):
    # the same value, and the same object on ties (the sign of a zero)
    assert math.copysign(1.0, larger(a, b)) == math.copysign(1.0, max(a, b))
    assert larger(a, b) == max(a, b)
    assert math.copysign(1.0, smaller(a, b)) == math.copysign(1.0, min(a, b))
    assert smaller(a, b) == min(a, b)


def test_scalar_ties_keep_the_first_argument():
    assert math.copysign(1.0, larger(-0.0, 0.0)) == -1.0
    assert math.copysign(1.0, smaller(0.0, -0.0)) == 1.0
    assert larger(3, 7) == 7 and smaller(3, 7) == 3


@settings(max_examples=300, deadline=None)
@given(st.floats(-50, 50), st.floats(0.1, 5), st.floats(-50, 50), st.floats(0, 5))
def test_scalar_box_gap_is_the_interval_distance(edge, size, lo, length):
    hi = lo + length
    expected = max(0.0, edge - hi, lo - (edge + size))
    assert box_gap(edge, edge + size, lo, hi) == expected
    # brute force: the distance between the two intervals
    inside = not (hi < edge or lo > edge + size)
    assert (expected == 0.0) == inside
