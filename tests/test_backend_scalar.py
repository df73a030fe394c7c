"""The inlined min/max helpers of the kernels agree with the builtins."""
import math

import numba
from hypothesis import given, settings, strategies as st

from btr.backend.scalar import box_gap, larger, smaller

numbers = st.floats(allow_nan=False, allow_infinity=True, width=64)
compiled_max = numba.njit(lambda a, b: max(a, b))
compiled_min = numba.njit(lambda a, b: min(a, b))


def same(x, y):
    """Equal, with the same sign of zero."""
    return x == y and math.copysign(1.0, x) == math.copysign(1.0, y)


@settings(max_examples=300, deadline=None)
@given(numbers, numbers)
def test_scalar_larger_smaller_match_the_builtins(a, b):
    # the value, and on ties the argument (the sign of a zero), of Python's
    # builtins and of Numba's compiled ones, which the kernels used before
    assert same(larger(a, b), max(a, b)) and same(larger(a, b), compiled_max(a, b))
    assert same(smaller(a, b), min(a, b)) and same(smaller(a, b), compiled_min(a, b))


def test_scalar_ties_keep_the_first_argument():
    assert math.copysign(1.0, larger(-0.0, 0.0)) == -1.0
    assert math.copysign(1.0, smaller(0.0, -0.0)) == 1.0
    assert larger(3, 7) == 7 and smaller(3, 7) == 3


@settings(max_examples=300, deadline=None)
@given(st.floats(-50, 50), st.floats(0.1, 5), st.floats(-50, 50), st.floats(0, 5))
def test_scalar_box_gap_is_the_interval_distance(edge, size, lo, length):
    hi = lo + length
    gap = box_gap(edge, edge + size, lo, hi)
    # brute force: the distance between the two intervals
    if hi < edge:
        assert gap == edge - hi
    elif lo > edge + size:
        assert gap == lo - (edge + size)
    else:
        assert gap == 0.0
