"""The 2D cluster kernel's closed-form events against brute-force sampling
of the rotation, and its accessible-surface test."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btr.backend import cluster2d


def rotate(v, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3),
       st.floats(0.2, 1.5), st.sampled_from([-1.0, 1.0]))
def test_disk_disk_event_is_the_first_crossing(vx, vy, wx, wy, s, sense):
    """The pivot event with a fixed disk at w (relative to the pivot) is the
    first angle where the rotated disk v comes within s, never earlier."""
    v = np.array([vx, vy])
    w = np.array([wx, wy])
    if np.linalg.norm(v - w) <= s * (1 + 1e-6):
        return  # start outside the contact circle
    c = 0.5 * (v @ v + w @ w - s * s)
    t = cluster2d._crossing(v @ w, sense * (v[0] * w[1] - v[1] * w[0]), c, True)
    samples = np.linspace(0.0, 2 * math.pi, 4001)
    distances = np.array([np.linalg.norm(rotate(v, sense * a) - w) for a in samples])
    inside = np.flatnonzero(distances < s * (1 - 1e-9))
    if t < 0:
        assert inside.size == 0
        return
    assert abs(np.linalg.norm(rotate(v, sense * t) - w) - s) < 1e-9 * max(1.0, s)
    before = samples < t - 1e-6
    assert np.all(distances[before] >= s * (1 - 1e-9))
    # entering: just after t the disks overlap (unless it only grazes)
    if inside.size:
        assert samples[inside[0]] >= t - 2 * math.pi / 4000


@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-2, 2), st.sampled_from([-1.0, 1.0]),
       st.booleans())
def test_line_event_is_the_first_crossing(vx, vy, level, sense, vertical):
    """The floor (a horizontal line, y falls to it) and a wall (x rises to
    it): the first crossing in the sense of the rotation."""
    v = np.array([vx, vy])
    axis = 0 if vertical else 1
    if vertical:
        # a high wall: the disk's x must stay below `level`
        if v[0] >= level:
            return
        t = cluster2d._crossing(v[0], -sense * v[1], level, True)
    else:
        if v[1] <= level:
            return
        t = cluster2d._crossing(v[1], sense * v[0], level, False)
    samples = np.linspace(0.0, 2 * math.pi, 4001)
    coordinate = np.array([rotate(v, sense * a)[axis] for a in samples])
    beyond = coordinate > level + 1e-9 if vertical else coordinate < level - 1e-9
    if t < 0:
        assert not beyond.any()
        return
    assert abs(rotate(v, sense * t)[axis] - level) < 1e-9
    assert not beyond[samples < t - 1e-6].any()


def test_angle_folds_into_one_turn():
    for value in (-1e-300, -7.0, 0.0, 2 * math.pi, 13.0):
        folded = cluster2d._angle(value)
        assert 0.0 <= folded < 2 * math.pi
        assert math.isclose(math.cos(folded), math.cos(value), abs_tol=1e-12)


def lattice(rows, cols):
    x, y = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return x.ravel(), y.ravel()


def test_accessible_disks_of_a_block_are_its_rim():
    """A square block of touching disks: a probe of the same radius reaches
    only the rim (the paper's Fig. 9), inner disks are covered."""
    x, y = lattice(6, 7)
    r = np.full(x.size, 0.5)
    out = np.zeros(x.size, dtype=np.bool_)
    order = np.zeros(x.size, dtype=np.int64)
    count = cluster2d.accessible(x, y, r, 0.5, order, out)
    rim = (x == 0) | (x == 6) | (y == 0) | (y == 5)
    np.testing.assert_array_equal(out, rim)
    assert count == rim.sum()


def test_accessible_small_probe_reaches_between():
    """A square lattice has holes that a small probe can enter (radius
    below sqrt(2)/2 - 1/2): then every disk is accessible."""
    x, y = lattice(5, 5)
    r = np.full(x.size, 0.5)
    out = np.zeros(x.size, dtype=np.bool_)
    order = np.zeros(x.size, dtype=np.int64)
    cluster2d.accessible(x, y, r, 0.2, order, out)
    assert out.all()


@pytest.mark.parametrize("probe", [0.3, 0.5, 1.0])
def test_accessible_is_conservative(probe):
    """Every disk a probe can touch without overlapping the others is
    flagged (checked by placing the probe around each disk)."""
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 6, 60), rng.uniform(0, 6, 60)
    r = rng.uniform(0.3, 0.7, 60)
    out = np.zeros(60, dtype=np.bool_)
    order = np.zeros(60, dtype=np.int64)
    cluster2d.accessible(x, y, r, probe, order, out)
    angles = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    for k in range(60):
        px = x[k] + (r[k] + probe) * np.cos(angles)
        py = y[k] + (r[k] + probe) * np.sin(angles)
        others = np.arange(60) != k
        d = np.hypot(px[:, None] - x[others], py[:, None] - y[others])
        free = np.all(d >= r[others] + probe, axis=1)
        if free.any():
            assert out[k], k
