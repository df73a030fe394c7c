"""The 2D drum: deposits into a circle, its wall held like a fixed disk of
negative radius (falls onto its lower half, rolls on disks that meet it,
rolls along it downhill, stable alone only at its lowest point)."""
import math

import numpy as np
import pytest

import btr
from btr.backend import codes
from btr.errors import DepositionError
from btr.validation import validate

# a contact with the wall holds within this relative gap (the kernel's TOL_CONTACT)
TOL = 1e-9


def _axis_distance(packing, radius):
    """Distance of each centre from the drum's axis, (N,)."""
    return np.hypot(packing.positions[:, 0], packing.positions[:, 1] - radius)


def _one(radius, r, x, seed=3):
    sim = btr.Simulation(btr.Drum(radius), seed=seed)
    sim.deposit(1, btr.Explicit([r]), btr.InsertionPoints([x]), record_paths=10)
    return sim


FILLS = {
    "equal": (btr.Monodisperse(0.5), 400),
    "eq1": (btr.EqualMassPerRadius(0.1, 1.0), 500),
    "mixture": (btr.Discrete([0.3, 1.0], [0.7, 0.3]), 220),
}


@pytest.mark.parametrize("name", FILLS)
@pytest.mark.parametrize("seed", [1, 2])
def test_drum_fills_are_valid_and_wall_contacts_exact(name, seed):
    sizes, n = FILLS[name]
    radius = 20.0
    sim = btr.Simulation(btr.Drum(radius), seed=seed)
    sim.deposit(n, sizes, btr.UniformRain())
    packing = sim.packing
    report = validate(packing)
    assert report.ok, report.lines()
    gap = (radius - packing.radii - _axis_distance(packing, radius)) / packing.radii
    # nothing through the wall, and the disks on it lie on their circle
    assert gap.min() >= -TOL
    on_wall = np.any(packing.supports == codes.DRUM_WALL, axis=1)
    assert on_wall.sum() > 10
    assert np.all(np.abs(gap[on_wall]) <= TOL)
    # a support marker of the wall only where the disk touches it
    touching = np.abs(gap) <= TOL
    assert np.all(touching[on_wall])
    assert not np.any(packing.supports == codes.FLOOR)


def test_drum_deposit_is_deterministic():
    runs = []
    for _ in range(2):
        sim = btr.Simulation(btr.Drum(15.0), seed=9)
        sim.deposit(400, btr.EqualMassPerRadius(0.1, 1.0), btr.UniformRain())
        runs.append(sim.packing)
    np.testing.assert_array_equal(runs[0].positions, runs[1].positions)
    np.testing.assert_array_equal(runs[0].supports, runs[1].supports)


@pytest.mark.parametrize("r", [0.1, 0.5, 1.0])
@pytest.mark.parametrize("fraction", [0.0, 0.1, -0.33, 0.777, 0.999999, 1.0, -1.0])
def test_a_lone_fall_lands_on_the_lower_wall_and_slides_to_the_lowest_point(r, fraction):
    radius = 10.0
    rho = radius - r
    x = fraction * rho
    sim = _one(radius, r, x)
    path = sim.paths[0]
    kind, partner, land_x, land_y = path[1]
    assert kind == codes.PATH_FALL
    assert land_x == x
    expected = radius - math.sqrt((rho - abs(x)) * (rho + abs(x)))
    assert abs(land_y - expected) <= 1e-14 * radius
    packing = sim.packing
    # stable on its own only at the lowest point, held by the wall like a floor
    assert packing.positions[0, 0] == 0.0
    assert abs(packing.positions[0, 1] - r) <= 1e-14 * radius  # radius - (radius - r)
    assert packing.supports[0].tolist() == [codes.DRUM_WALL, codes.NONE]
    if fraction == 0.0:
        assert len(path) == 3 and sim.last_engine.events == 1  # stable at once
    else:
        assert path[2][:2] == (codes.PATH_ROLL, codes.DRUM_WALL)
    assert validate(packing).ok


def test_entering_at_the_equator_slides_down_the_wall():
    radius, r = 8.0, 0.5
    sim = _one(radius, r, radius - r)
    path = sim.paths[0]
    assert path[1][2:] == (radius - r, radius)  # the fall ends at once, at the equator
    assert path[2][:2] == (codes.PATH_ROLL, codes.DRUM_WALL)
    assert sim.packing.positions[0].tolist() == [0.0, r]


def test_a_roll_along_the_wall_stops_where_its_circle_meets_a_disk():
    # a big disk at the bottom; a small one rolls over it, falls off its
    # equator onto the wall and slides back along the wall into the big one
    radius, big, small = 5.0, 2.5, 0.5
    sim = btr.Simulation(btr.Drum(radius), seed=1)
    sim.deposit(1, btr.Explicit([big]), btr.InsertionPoints([0.0]))
    sim.deposit(1, btr.Explicit([small]), btr.InsertionPoints([0.3]), record_paths=10)
    kinds = [entry[:2] for entry in sim.paths[1]]
    assert (codes.PATH_ROLL, 0) in kinds and (codes.PATH_ROLL, codes.DRUM_WALL) in kinds
    # where |c - (0, 2.5)| = 3 meets |c - (0, 5)| = 4.5: y = 1.5, x = sqrt(8)
    rest = sim.packing.positions[1]
    assert abs(rest[0] - math.sqrt(8.0)) <= 1e-13 * radius
    assert abs(rest[1] - 1.5) <= 1e-13 * radius
    assert sorted(sim.packing.supports[1].tolist()) == sorted([0, codes.DRUM_WALL])
    assert validate(sim.packing).ok


def _circle_meet(c1, s1, c2, s2, upper):
    """The meeting point of |p - c1| = s1 and |p - c2| = s2 with the larger
    (``upper``) or smaller x."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d = np.linalg.norm(c2 - c1)
    u = (c2 - c1) / d
    along = (s1 * s1 - s2 * s2 + d * d) / (2.0 * d)
    h = math.sqrt(s1 * s1 - along * along)
    points = [c1 + along * u + h * np.array([-u[1], u[0]]),
              c1 + along * u - h * np.array([-u[1], u[0]])]
    return max(points, key=lambda p: p[0]) if upper else min(points, key=lambda p: p[0])


def test_a_roll_on_a_disk_stops_where_its_circle_meets_the_wall():
    # disk 0 at the bottom, disk 1 on it against the wall; a small disk rolls
    # over disk 1 towards the wall and meets the wall above disk 1's equator
    radius = 5.0
    sim = btr.Simulation(btr.Drum(radius), seed=1)
    sim.deposit(1, btr.Explicit([1.0]), btr.InsertionPoints([0.0]))
    sim.deposit(1, btr.Explicit([1.0]), btr.InsertionPoints([3.5]))
    disk = sim.packing.positions[1]
    expected_disk = _circle_meet((0.0, 1.0), 2.0, (0.0, radius), radius - 1.0, upper=True)
    np.testing.assert_allclose(disk, expected_disk, rtol=0, atol=1e-13 * radius)
    small = 0.2
    sim.deposit(1, btr.Explicit([small]), btr.InsertionPoints([disk[0] + 0.3]),
                record_paths=10)
    assert (codes.PATH_ROLL, 1) in [entry[:2] for entry in sim.paths[2]]
    rest = sim.packing.positions[2]
    expected = _circle_meet(disk, 1.0 + small, (0.0, radius), radius - small, upper=True)
    np.testing.assert_allclose(rest, expected, rtol=0, atol=1e-12 * radius)
    assert sorted(sim.packing.supports[2].tolist()) == sorted([1, codes.DRUM_WALL])
    assert validate(sim.packing).ok


def test_a_fall_that_lands_on_the_wall_and_a_disk_at_once():
    # equal disks: the second falls exactly where the lower wall and the first
    # disk's contact circle meet, touching both on landing
    radius, r = 6.0, 0.5
    rho = radius - r
    point = _circle_meet((0.0, r), 2.0 * r, (0.0, radius), rho, upper=True)
    sim = btr.Simulation(btr.Drum(radius), seed=2)
    sim.deposit(1, btr.Explicit([r]), btr.InsertionPoints([0.0]))
    sim.deposit(1, btr.Explicit([r]), btr.InsertionPoints([point[0]]), record_paths=10)
    path = sim.paths[1]
    assert len(path) == 3  # start, one fall, rest: stable where it landed
    np.testing.assert_allclose(sim.packing.positions[1], point, rtol=0, atol=1e-13 * radius)
    assert sorted(sim.packing.supports[1].tolist()) == sorted([0, codes.DRUM_WALL])
    assert validate(sim.packing).ok


def test_equal_disks_build_a_symmetric_bottom_row():
    # disks entering alternately left and right of the axis make a row along
    # the wall from the lowest point, each on the wall and its predecessor
    radius, r = 10.0, 0.5
    x = [0.0] + [s * 9.0 for _ in range(4) for s in (1.0, -1.0)]
    sim = btr.Simulation(btr.Drum(radius), seed=4)
    sim.deposit(len(x), btr.Monodisperse(r), btr.InsertionPoints(x))
    positions = sim.packing.positions
    for k in range(1, len(x)):
        predecessor = 0 if k <= 2 else k - 2
        assert sorted(sim.packing.supports[k].tolist()) == sorted([predecessor, codes.DRUM_WALL])
        np.testing.assert_allclose(np.linalg.norm(positions[k] - positions[predecessor]), 2 * r,
                                   rtol=1e-12)
    # mirror images, on the wall circle
    np.testing.assert_allclose(positions[1::2, 0], -positions[2::2, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(positions[1::2, 1], positions[2::2, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(positions[:, 0], positions[:, 1] - radius), radius - r,
                               rtol=0, atol=1e-12)
    assert validate(sim.packing).ok


def test_a_disk_alone_at_the_bottom_is_valid():
    sim = _one(4.0, 1.0, 0.0)
    report = validate(sim.packing)
    assert report.ok, report.lines()


def test_a_disk_that_cannot_enter_a_full_drum_is_an_error():
    radius = 3.0
    sim = btr.Simulation(btr.Drum(radius), seed=1)
    with pytest.raises(DepositionError, match="cannot enter the drum"):
        sim.deposit(200, btr.Monodisperse(0.5), btr.UniformRain())
