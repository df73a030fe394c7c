"""The distance from a point to a speculated path (btr.backend.parallel2d),
against brute force: points sampled densely along fall segments and roll arcs."""
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btr.backend import codes
from btr.backend.parallel2d import CONFLICT_MARGIN, arc_distance, fall_distance, path_distance

SAMPLES = 20001

coordinate = st.floats(-50.0, 50.0, allow_nan=False)
length = st.floats(0.0, 20.0, allow_nan=False)


def _brute(points, cx, cy, period=0.0):
    dx = points[:, 0] - cx
    if period > 0.0:
        dx = dx - period * np.floor(dx / period + 0.5)
    return float(np.min(np.hypot(dx, points[:, 1] - cy)))


@settings(max_examples=200, deadline=None)
@given(coordinate, coordinate, coordinate, length, coordinate)
def test_fall_distance_is_the_nearest_point_of_the_segment(x, y_low, cx, height, cy):
    y_high = y_low + height
    ys = np.linspace(y_low, y_high, SAMPLES)
    brute = _brute(np.column_stack([np.full(SAMPLES, x), ys]), cx, cy)
    exact = fall_distance(cx, cy, x, y_low, y_high, 0.0)
    step = height / (SAMPLES - 1)
    assert exact <= brute + 1e-12
    assert brute <= exact + step + 1e-12


def test_fall_distance_from_above_infinity():
    # a fall from +inf: only the horizontal offset counts above its end
    assert fall_distance(3.0, 100.0, 1.0, 0.0, np.inf, 0.0) == 2.0
    assert fall_distance(1.0, -4.0, 1.0, 0.0, np.inf, 0.0) == 4.0


@settings(max_examples=300, deadline=None)
@given(coordinate, coordinate, st.floats(0.1, 10.0), st.floats(0.0, math.pi),
       st.floats(-math.pi / 2, math.pi / 2), coordinate, coordinate)
def test_arc_distance_is_the_nearest_point_of_the_arc(px, py, rho, start, turn, cx, cy):
    # the roll arcs of the kernel: on the upper half, less than a half turn
    end = start + turn
    angles = np.linspace(start, end, SAMPLES)
    points = np.column_stack([px + rho * np.cos(angles), py + rho * np.sin(angles)])
    sx, sy = points[0]
    ex, ey = points[-1]
    brute = _brute(points, cx, cy)
    exact = arc_distance(cx, cy, px, py, sx, sy, ex, ey, 0.0)
    step = rho * abs(turn) / (SAMPLES - 1)
    tol = 1e-9 * (1.0 + abs(cx) + abs(cy) + abs(px) + abs(py) + rho)
    assert exact <= brute + tol
    assert brute <= exact + step + tol


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 8.0), st.floats(0.0, 5.0), st.floats(0.5, 1.0), st.floats(0.0, math.pi),
       st.floats(-1.5, 1.5), st.floats(0.0, 8.0), st.floats(-2.0, 6.0), st.floats(4.0, 8.0))
def test_arc_distance_in_a_periodic_box_takes_the_nearest_image(px, py, rho, start, turn, cx,
                                                                cy, period):
    # a period is at least 8 Rmax (PeriodicBox.check_radius), a roll radius
    # R + r at most 2 Rmax: the period is at least 4 rho
    end = start + turn
    angles = np.linspace(start, end, SAMPLES)
    points = np.column_stack([px + rho * np.cos(angles), py + rho * np.sin(angles)])
    brute = _brute(points, cx, cy, period)
    # each image of the point, as the kernel sees it
    brute = min(brute, _brute(points, cx + period, cy, period),
                _brute(points, cx - period, cy, period))
    sx, sy = points[0]
    ex, ey = points[-1]
    exact = arc_distance(cx, cy, px, py, sx % period, sy, ex % period, ey, period)
    step = rho * abs(turn) / (SAMPLES - 1)
    assert exact <= brute + 1e-9
    assert brute <= exact + step + 1e-9


@pytest.fixture(scope="module")
def recorded_heap():
    import btr
    from btr.engine.operations import Deposit

    sim = btr.Simulation(btr.OpenFloor(), seed=5)
    sim.apply(Deposit(150, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0),
                      record_paths=100_000, threads=1))
    return sim


def _sampled_path(entries, positions, samples=2001):
    points = []
    for (_, _, x0, y0), (kind, partner, x1, y1) in itertools.pairwise(entries):
        if kind == codes.PATH_FALL:
            top = y0 if np.isfinite(y0) else y1 + 1e3
            points.append(np.column_stack([np.full(samples, x1), np.linspace(y1, top, samples)]))
        elif kind == codes.PATH_ROLL:
            px, py = positions[partner]
            a0 = math.atan2(y0 - py, x0 - px)
            a1 = math.atan2(y1 - py, x1 - px)
            rho = math.hypot(x0 - px, y0 - py)
            angles = np.linspace(a0, a1, samples)
            points.append(np.column_stack([px + rho * np.cos(angles),
                                           py + rho * np.sin(angles)]))
    return np.concatenate(points)


def test_path_distance_of_recorded_paths_against_sampled_points(recorded_heap):
    packing = recorded_heap.packing
    positions = packing.positions
    rng = np.random.default_rng(0)
    checked = 0
    for particle in range(100, 150):
        entries = recorded_heap.paths[particle]
        xy = np.array([[x, y] for _, _, x, y in entries])
        info = np.array([[particle, kind, partner] for kind, partner, _, _ in entries])
        sampled = _sampled_path(entries, positions)
        for other in rng.choice(particle, 5, replace=False):
            cx, cy = positions[other]
            exact = path_distance(cx, cy, xy, info, 0, len(entries), positions, 0.0)
            brute = _brute(sampled, cx, cy)
            # the samples of a fall from above stop 1e3 up: only closer points count
            assert exact <= brute + 1e-9
            assert brute <= exact + 2e-3
            checked += 1
    assert checked == 250


def test_a_disk_the_path_rests_on_is_within_contact(recorded_heap):
    # the partner of every roll touches the path: the conflict test must see it
    packing = recorded_heap.packing
    positions = packing.positions
    radii = packing.radii
    for particle in range(100, 150):
        entries = recorded_heap.paths[particle]
        xy = np.array([[x, y] for _, _, x, y in entries])
        info = np.array([[particle, kind, partner] for kind, partner, _, _ in entries])
        for kind, partner, _, _ in entries:
            if kind == codes.PATH_ROLL:
                d = path_distance(positions[partner, 0], positions[partner, 1], xy, info, 0,
                                  len(entries), positions, 0.0)
                contact = radii[partner] + radii[particle]
                assert abs(d - contact) <= CONFLICT_MARGIN * contact
