"""Start heights of the 3D kernel: a sphere starts at (x, y, z_start),
rises out of what it overlaps to the first clear height on its vertical,
enters at the top of a drum when it would start above it, and stays where
it is when it starts resting on its supports."""
import math

import numpy as np
import pytest

import btr
from btr.backend import codes
from btr.backend.tolerances import TOL_CONTACT
from btr.engine.engine3d import Engine3D
from btr.engine.redeposit import redeposit

MAX_EVENTS = 100_000


def _packing(container, positions, radii, supports):
    meta = {"container": container.to_dict(), "dim": 3, "seed": 0}
    return btr.Packing(positions, radii, supports, meta)


def _run(container, radii, points, heights, seed=3):
    """The engine after depositing ``radii`` from ``points`` (N, 2) at
    ``heights`` (N,), with its recorded paths."""
    n = radii.shape[0]
    positions = np.zeros((n, 3))
    supports = np.full((n, 3), codes.NONE, dtype=np.int64)
    engine = Engine3D(container, positions, radii, supports, 0, float(radii.max()), seed)
    engine.record_paths(200 * n)
    points = np.ascontiguousarray(container.fit(points, radii, 3))
    engine.run(points, 0, n, MAX_EVENTS, np.ascontiguousarray(heights, dtype=np.float64))
    return engine, points


def test_a_start_inside_a_sphere_rises_to_its_top_on_the_vertical_and_rolls_off():
    box = btr.Box(10.0, 10.0)
    radii = np.array([1.0, 1.0])
    engine, _ = _run(box, radii, np.array([[5.0, 5.0], [5.5, 5.0]]), np.array([1.0, 1.0]))
    path = engine.recorded_paths()[1]
    assert path[0][0] == codes.PATH_START
    # exactly where the vertical x = 5.5 leaves the contact sphere of sphere 0
    assert path[0][3:] == (5.5, 5.0, 1.0 + math.sqrt(4.0 - 0.25))
    # then it rolls off sphere 0 onto the floor beside it
    np.testing.assert_allclose(engine.positions[1], [7.0, 5.0, 1.0], atol=1e-12)
    report = btr.validate(_packing(box, engine.positions, radii, engine.supports))
    assert report.ok, report.lines()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_starts_in_a_bed_rise_to_the_first_clear_height_and_the_packing_is_valid(seed):
    # spheres started low in a box, most of them inside those already
    # there: each rises to the lowest height where it overlaps nothing
    rng = np.random.default_rng(seed)
    box = btr.Box(8.0, 8.0)
    n = 400
    radii = rng.uniform(0.5, 1.0, n)
    points = rng.uniform(0.0, 8.0, (n, 2))
    heights = rng.uniform(0.0, 4.0, n)
    engine, points = _run(box, radii, points, heights, seed)
    positions = engine.positions
    report = btr.validate(_packing(box, positions, radii, engine.supports))
    assert report.ok, report.lines()
    paths = engine.recorded_paths()
    raised = 0
    for k in range(n):
        kind, _, _, x, y, z = paths[k][0]
        assert kind == codes.PATH_START and (x, y) == tuple(points[k])
        given = max(heights[k], radii[k])
        s = radii[:k] + radii[k]

        def overlapping(height):
            d = np.linalg.norm(positions[:k] - (x, y, height), axis=1)
            return d < s * (1.0 - TOL_CONTACT)

        assert not overlapping(z).any()  # clear
        assert z >= given
        if z > given:
            raised += 1
            # the first clear height: the top of a sphere it overlapped
            # just below, on its vertical
            d = np.linalg.norm(positions[:k] - (x, y, z - 1e-7 * radii[k]), axis=1)
            below = d < s
            assert below.any()
            d2 = np.sum((positions[:k, :2] - (x, y)) ** 2, axis=1)
            tops = positions[:k, 2] + np.sqrt(np.maximum(s * s - d2, 0.0))
            assert np.min(np.abs(tops[below] - z)) <= 1e-12 * z
    assert raised > n // 2


def test_a_box_packing_restarted_in_place_does_not_move():
    sim = btr.Simulation(btr.Box(12.0, 12.0), seed=4, dim=3)
    sim.deposit(2000, btr.Uniform(0.5, 1.0))
    packing = sim.packing
    # index order: supports first; each sphere starts where it rested
    positions, supports, _, events = redeposit(
        packing.container, packing.radii, packing.positions[:, :2], 5, MAX_EVENTS, 3,
        packing.positions[:, 2])
    assert events == packing.n  # one fall each, of length zero or a rounding
    np.testing.assert_allclose(positions, packing.positions, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(np.sort(supports, axis=1), np.sort(packing.supports, axis=1))


def test_a_start_above_the_top_of_a_drum_enters_there_as_from_above():
    sim = btr.Simulation(btr.Drum(6.0), seed=2, dim=3)
    sim.deposit(200, btr.Uniform(0.5, 1.0), btr.UniformRain())
    packing = sim.packing
    order = np.lexsort((np.arange(packing.n), packing.positions[:, 2]))
    radii = packing.radii[order]
    insert = packing.positions[order, :2]
    from_above = redeposit(packing.container, radii, insert, 9, MAX_EVENTS, 3)
    high = redeposit(packing.container, radii, insert, 9, MAX_EVENTS, 3,
                     np.full(packing.n, 1e3))
    np.testing.assert_array_equal(from_above[0], high[0])
    np.testing.assert_array_equal(from_above[1], high[1])
    in_place = redeposit(packing.container, radii, insert, 9, MAX_EVENTS, 3,
                         packing.positions[order, 2])
    assert not np.array_equal(from_above[0], in_place[0])
    report = btr.validate(_packing(packing.container, in_place[0], radii, in_place[1]))
    assert report.ok, report.lines()


def test_start_heights_must_match_the_particles():
    with pytest.raises(btr.ConfigurationError, match="start heights"):
        redeposit(btr.Box(5.0, 5.0), np.full(3, 0.5), np.full((3, 2), 2.0), 1, MAX_EVENTS, 3,
                  np.zeros(2))
    with pytest.raises(btr.ConfigurationError, match="finite"):
        redeposit(btr.Box(5.0, 5.0), np.full(3, 0.5), np.full((3, 2), 2.0), 1, MAX_EVENTS, 3,
                  np.array([0.0, np.nan, 1.0]))
