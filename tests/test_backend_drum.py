"""The drum's kernels: the support order, the turned starts and the lift check,
against brute force and the rotation."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from btr.applications.drum import rotate
from btr.backend.drum import (lift_shortfall, support_order, turned_heights, turned_horizontal,
                              turned_start_heights)


def _random_dag(rng, n, width):
    supports = np.full((n, width), -2, dtype=np.int64)  # -2: no parent
    for i in range(1, n):
        k = rng.integers(0, width + 1)
        supports[i, :k] = rng.integers(0, i, size=k)
    return supports


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 80), width=st.sampled_from([2, 3]),
       ties=st.booleans())
def test_backend_drum_support_order_is_topological_and_lowest_first(seed, n, width, ties):
    rng = np.random.default_rng(seed)
    supports = _random_dag(rng, n, width)
    heights = rng.integers(0, 4, n).astype(float) if ties else rng.random(n)
    order = support_order(heights, supports)
    assert sorted(order.tolist()) == list(range(n))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    for i in range(n):
        for s in supports[i]:
            if s >= 0:
                assert rank[s] < rank[i]
    # lowest first among the free: replay the rule by brute force
    placed, expected = set(), []
    for _ in range(n):
        free = [i for i in range(n) if i not in placed
                and all(s < 0 or s in placed for s in supports[i])]
        best = min(free, key=lambda i: (heights[i], i))
        placed.add(best)
        expected.append(best)
    assert order.tolist() == expected


def test_backend_drum_support_order_without_supports_is_height_order():
    heights = np.array([2.0, 1.0, 1.0, 0.5, 3.0])
    supports = np.full((5, 2), -1, dtype=np.int64)
    assert support_order(heights, supports).tolist() == [3, 1, 2, 0, 4]


def test_backend_drum_support_order_breaks_a_cycle():
    supports = np.array([[1, -1], [0, -1], [-1, -1]], dtype=np.int64)
    order = support_order(np.array([0.0, 1.0, 2.0]), supports)
    assert sorted(order.tolist()) == [0, 1, 2]


def _shortfall(start, *args):
    """The kernel on starts given as (N, d) rows."""
    return lift_shortfall(np.ascontiguousarray(start[:, :-1]), np.ascontiguousarray(start[:, -1]),
                          *args)


def _shortfall_brute(start, positions, radii, period):
    n = radii.size
    out = np.zeros(n, dtype=bool)
    for k in range(n):
        d = positions[:k, :-1] - start[k, :-1]
        if period > 0:
            d[:, 1] -= period * np.round(d[:, 1] / period)
        d2 = (d ** 2).sum(axis=1)
        s = radii[:k] + radii[k]
        near = d2 < s * s
        out[k] = np.any(positions[:k, -1][near] + np.sqrt(s[near] ** 2 - d2[near])
                        > start[k, -1])
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), case=st.sampled_from([(2, 0.0), (3, 0.0), (3, 9.0)]))
def test_backend_drum_lift_shortfall_matches_brute_force(seed, case):
    dim, period = case
    rng = np.random.default_rng(seed)
    n = 150
    extent = np.array([10.0, 20.0]) if dim == 2 else np.array([10.0, 9.0, 20.0])
    positions = rng.random((n, dim)) * extent
    radii = rng.uniform(0.3, 1.0, n)
    start = positions.copy()
    start[:, -1] += rng.uniform(0.0, 3.0, n)
    start[:, 0] += rng.normal(0.0, 0.5, n)
    out = _shortfall(start, positions, radii, dim - 1, 2.0 * radii.max(), period, 0.0)
    np.testing.assert_array_equal(out, _shortfall_brute(start, positions, radii, period))


def test_backend_drum_lift_shortfall_clear_for_a_column_lifted_above():
    # a column of touching disks, each starting above the one before it
    radii = np.full(5, 0.5)
    positions = np.column_stack([np.zeros(5), 0.5 + np.arange(5.0)])
    start = positions + [0.0, 1.0 + 1e-9]
    assert not _shortfall(start, positions, radii, 1, 1.0, 0.0, 1e-9).any()
    # starting exactly where they rest (touching the disk below) is clear too
    assert not _shortfall(positions, positions, radii, 1, 1.0, 0.0, 1e-9).any()
    # each starts a quarter radius below where it rests: through the disk below
    start = positions - [0.0, 0.25]
    short = _shortfall(start, positions, radii, 1, 1.0, 0.0, 1e-9)
    assert short.tolist() == [False, True, True, True, True]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), dim=st.sampled_from([2, 3]),
       angle=st.floats(-7.0, 7.0), lift=st.sampled_from([0.0, 0.37, 5.0]))
def test_backend_drum_turned_starts_are_the_rotated_centres_bit_for_bit(seed, dim, angle, lift):
    rng = np.random.default_rng(seed)
    n = 200
    positions = rng.normal(0.0, 30.0, (n, dim))
    axis = (rng.normal(), rng.normal())
    sequence = rng.permutation(n)
    turned = rotate(positions, axis, angle)
    cos, sin = math.cos(angle), math.sin(angle)
    heights = turned_heights(positions, axis[0], axis[1], cos, sin)
    assert heights.tobytes() == np.ascontiguousarray(turned[:, -1]).tobytes()
    start = turned.copy()
    start[:, -1] += lift
    assert turned_start_heights(positions, sequence, axis[0], axis[1], cos, sin, lift).tobytes() \
        == np.ascontiguousarray(start[sequence, -1]).tobytes()
    assert turned_horizontal(positions, sequence, axis[0], axis[1], cos, sin).tobytes() \
        == np.ascontiguousarray(turned[sequence, :-1]).tobytes()
