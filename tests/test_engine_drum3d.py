"""Fills of the 3D drum (a cylinder along y, periodic along it): valid
packings (no overlap, nothing through the wall, every sphere supported),
wall contacts at the wall's distance, and the same packing for a seed."""
import math

import numpy as np
import pytest

import btr
from btr.backend import codes
from btr.errors import DepositionError


def _fill(radius, n, sizes, seed, source=None):
    sim = btr.Simulation(btr.Drum(radius), seed=seed, dim=3)
    sim.deposit(n, sizes, source if source is not None else btr.UniformRain())
    return sim.packing


def _wall_gaps(packing, radius):
    """The gaps to the wall of the spheres that name it as a support,
    relative to their radii."""
    on_wall = (packing.supports == codes.DRUM_WALL).any(axis=1)
    positions = packing.positions[on_wall]
    radii = packing.radii[on_wall]
    distance = np.hypot(positions[:, 0], positions[:, 2] - radius)
    return (radius - radii - distance) / radii


# (sizes, drum radius, count): about 80 % of half the drum at a packing
# fraction of 0.58
FILLS = [(btr.Monodisperse(0.5), 6.0, 600), (btr.Uniform(0.5, 1.0), 8.0, 380),
         (btr.EqualMassPerRadius(0.5, 1.0), 8.0, 470)]


@pytest.mark.parametrize(("sizes", "radius", "n"), FILLS, ids=["equal", "uniform", "eq1"])
@pytest.mark.parametrize("seed", [1, 2])
def test_drum_fills_are_valid_and_touch_the_wall_at_its_distance(sizes, radius, n, seed):
    packing = _fill(radius, n, sizes, seed)
    report = btr.validate(packing)
    assert report.ok, report.lines()
    gaps = _wall_gaps(packing, radius)
    assert gaps.size > 20
    assert np.abs(gaps).max() <= 1e-9
    # nothing is beyond the wall at all
    distance = np.hypot(packing.positions[:, 0], packing.positions[:, 2] - radius)
    assert (distance - (radius - packing.radii) <= 1e-12 * radius).all()
    # positions stored in the period along the axis
    assert packing.positions[:, 1].min() >= 0.0
    assert packing.positions[:, 1].max() < 2.0 * radius


def test_the_first_layer_of_equal_spheres_rests_on_the_lowest_line_or_on_the_wall():
    radius = 5.0
    packing = _fill(radius, 40, btr.Monodisperse(0.5), 3)
    assert btr.validate(packing).ok
    first = packing.positions[0]
    assert abs(first[0]) <= 1e-12 and abs(first[2] - 0.5) <= 1e-12
    assert packing.supports[0].tolist() == [codes.DRUM_WALL, codes.NONE, codes.NONE]


def test_spheres_entering_exactly_above_the_lowest_line_stack_validly():
    # a point source on the lowest line: every sphere falls at x = 0
    # exactly, onto the lowest line or onto the top of another sphere
    radius = 5.0
    packing = _fill(radius, 60, btr.Monodisperse(0.5), 4, btr.PointSource(0.0, 3.0))
    report = btr.validate(packing)
    assert report.ok, report.lines()


def test_a_drum_fill_is_the_same_for_the_same_seed_and_depends_on_it():
    a = _fill(5.0, 80, btr.Uniform(0.5, 1.0), 9)
    b = _fill(5.0, 80, btr.Uniform(0.5, 1.0), 9)
    c = _fill(5.0, 80, btr.Uniform(0.5, 1.0), 10)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.supports, b.supports)
    assert not np.array_equal(a.positions, c.positions)


def test_a_second_deposit_continues_the_drum_fill():
    sim = btr.Simulation(btr.Drum(5.0), seed=5, dim=3)
    sim.deposit(60, btr.Uniform(0.5, 1.0), btr.UniformRain())
    sim.deposit(100, btr.Monodisperse(0.5), btr.UniformRain())
    report = btr.validate(sim.packing)
    assert report.ok, report.lines()


def test_an_overfull_drum_refuses_the_sphere_whose_entry_is_blocked():
    # a small drum filled beyond its volume: the top of the drum fills up,
    # and a sphere that cannot enter is an error naming it, never an overlap
    sim = btr.Simulation(btr.Drum(2.5), seed=1, dim=3)
    with pytest.raises(DepositionError, match="cannot enter the drum"):
        sim.deposit(400, btr.Monodisperse(0.5), btr.UniformRain())
    report = btr.validate(sim.packing)
    assert report.ok, report.lines()


def test_a_dense_drum_fill_has_the_bulk_fraction_of_random_packings():
    radius = 7.0
    packing = _fill(radius, 900, btr.Monodisperse(0.5), 6)
    assert btr.validate(packing).ok
    # the fraction in the bottom region (centres below a quarter of the
    # radius, away from the wall's first layer), like the other 3D BTR fills
    pos = packing.positions
    inner = (pos[:, 2] > 1.5) & (pos[:, 2] < 4.0) & (np.abs(pos[:, 0]) < 3.0)
    # volume of the window: a slab |x| < 3, 1.5 < z < 4 over the whole depth
    volume = 6.0 * 2.5 * 2.0 * radius
    fraction = inner.sum() * (4.0 / 3.0) * math.pi * 0.125 / volume
    assert 0.5 < fraction < 0.65
