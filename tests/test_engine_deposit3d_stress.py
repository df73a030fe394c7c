"""Regressions from a random stress campaign of the 3D engine (every case
was an invalid packing or an internal overlap error before its fix: an
unsupported sphere, or an overlap or a wall crossing just beyond the
validator's tolerance)."""
import warnings

import numpy as np
import pytest

import btr


def grid(spacing, nx, ny, repeats, count, lo, hi, jitter=None):
    """Insertion points on a square grid, the grid repeated, moved by
    ``jitter`` (count, 2) if given, clipped into a box."""
    points = np.stack(np.meshgrid(lo[0] + spacing * np.arange(nx),
                                  lo[1] + spacing * np.arange(ny), indexing="ij"), -1)
    points = np.tile(points.reshape(-1, 2), (repeats, 1))[:count]
    if jitter is not None:
        points = points + jitter
    return np.clip(points, lo, hi)


def crystal_from_corner():
    # equal spheres from a point source in a box corner grow a crystal whose
    # "horizontal" contacts carry normals tilted by ~1e-7 (rounding)
    sim = btr.Simulation(btr.Box(23.07655885921296, 29.985600637767323), seed=2002120356,
                         dim=3)
    return sim.deposit(1195, btr.Monodisperse(1.1215670835703742), btr.PointSource(0.0, 0.0))


def crystal_in_narrow_box():
    sim = btr.Simulation(btr.Box(9.005329825907257, 1.5), seed=1605330901, dim=3)
    return sim.deposit(248, btr.Monodisperse(0.25),
                       btr.PointSource(9.005329825907257, 1.5))


def lattice_of_insertion_points():
    box = btr.Box(16.61501417689356, 16.885481224942637)
    sim = btr.Simulation(box, seed=248855293, dim=3)
    points = grid(1.0, 16, 16, 4, 979, [0.5, 0.5], [16.11501417689356, 16.385481224942637])
    return sim.deposit(979, btr.Monodisperse(0.5), btr.InsertionPoints(points))


def onto_a_crystal():
    box = btr.Box(4.0, 28.369457455408405)
    first = btr.Simulation(box, seed=1586719478, dim=3)
    first.deposit(874, btr.Monodisperse(1.0), btr.PointSource(4.0, 0.0))
    sim = btr.Simulation(box, seed=1586719479, packing=first.packing)
    return sim.deposit(874, btr.Monodisperse(0.5), btr.PointSource(0.0, 0.0))


def heap_far_from_the_origin():
    # small spheres at x = 10^6: without a frame at the source, contact gaps
    # fall to the resolution of the coordinates
    sim = btr.Simulation(btr.OpenFloor(), seed=256092544, dim=3)
    return sim.deposit(1159, btr.Discrete([0.07936507936507936, 0.5], [0.9, 0.1]),
                       btr.PointSource(1e6, -1e6))


def slot_exactly_two_radii_deep():
    # walls must keep the strict test: spheres pinned between both y walls
    sim = btr.Simulation(btr.Box(25.04273115796508, 0.5), seed=2117955427, dim=3)
    sim.deposit(1211, btr.Discrete([0.125, 0.25], [0.29610584267274104, 0.703894157327259]),
                btr.PointSource(25.04273115796508, 0.0))
    points = grid(0.5, 50, 1, 25, 1211, [0.25, 0.25], [24.79273115796508, 0.25])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", btr.engine.simulation.ApollonianWarning)
        return sim.deposit(1211, btr.Monodisperse(0.03125), btr.InsertionPoints(points))


def wedged_beside_a_wall():
    # a sphere lands between a wall and a sphere exactly one diameter from
    # it (jittered grid): the groove of that pair is a circle of radius ~0;
    # the roll along the wall past the neighbour is the motion
    jitter = np.random.default_rng(922750756).uniform(-1.25e-11, 1.25e-11, (73, 2))
    points = grid(2.0, 7, 2, 6, 73, [1.0, 1.0], [13.0, 3.0], jitter)
    sim = btr.Simulation(btr.Box(14.0, 4.0), seed=1107464353, dim=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", btr.engine.simulation.ApollonianWarning)
        return sim.deposit(73, btr.Discrete([0.125, 1.0], [0.1, 0.9]),
                           btr.InsertionPoints(points))


def dropped_on_one_point():
    # the circle of a crest lies inside a sphere's contact sphere within
    # rounding (internally tangent at its start): the roll meets it at once
    sim = btr.Simulation(btr.OpenFloor(), seed=53, dim=3)
    return sim.deposit(5, btr.Discrete([0.5, 1.0]), btr.UniformRain(span=(0.0, 1e-9)))


def squeezed_in_a_tiny_groove():
    # a sphere between a wall and a neighbour one diameter from it: their
    # groove is a circle of radius 5e-5 that passes 6e-7 from the sphere
    jitter = np.random.default_rng(66699917).uniform(-5e-11, 5e-11, (912, 2))
    points = grid(1.0, 22, 12, 8, 912, [0.5, 0.5], [21.990176100959474, 11.541655085849698],
                  jitter)
    sim = btr.Simulation(btr.Box(22.490176100959474, 12.041655085849698), seed=257586472,
                         dim=3)
    return sim.deposit(912, btr.Monodisperse(0.5), btr.InsertionPoints(points))


def rolled_at_a_wall_within_rounding():
    # a groove roll starts 5.06e-10 from a wall (just beyond the contact
    # tolerance of 5e-10) and towards it; the circle rebuilt through the
    # start lay beyond the plane, so its crossing was behind the start and
    # the sphere rolled 0.019 into the wall
    points = [(0.5000000006095657, 0.5), (0.5, 1.4999999993362145), (1.499999999045238, 0.5),
              (1.4999999990705153, 1.5000000002950504), (2.5, 0.5000000006493974), (2.5, 1.5),
              (3.500000000406, 0.5000000000565092), (3.5000000000480673, 1.5000000006166752),
              (4.5, 0.5), (4.5, 1.5), (5.5, 0.5), (5.5, 1.5), (6.5, 0.5), (6.5, 1.5),
              (0.5000000006723191, 0.5), (0.5, 1.5), (1.5, 0.5), (1.5, 1.5), (2.5, 0.5),
              (2.5, 1.5), (0.5000000003475735, 0.5), (0.5, 1.5), (1.5, 0.5), (1.5, 1.5),
              (2.5, 0.5), (0.5, 0.5), (1.5, 0.5000000002763)]
    sim = btr.Simulation(btr.Box(8.0, 2.31), seed=0, dim=3)
    return sim.deposit(len(points), btr.Monodisperse(0.5), btr.InsertionPoints(np.array(points)))


def left_while_curving_back():
    # a groove leaves a third sphere at a slope of 3.6e-5 while curving back
    # into it; in floating point its circle lies inside that sphere's contact
    # sphere, so the return was never found and the sphere rolled into it
    points = grid(1.0, 9, 9, 2, 117, [0.5, 0.5], [8.5, 8.5])
    sim = btr.Simulation(btr.PeriodicBox(9.0, 9.851733061872645), seed=470543320, dim=3)
    return sim.deposit(117, btr.Monodisperse(0.5), btr.InsertionPoints(points))


def between_a_wall_and_a_neighbour_on_a_crest():
    # sphere 80 lands on a horizontal crest 1e-9 from its top, a wall on one
    # side and a neighbour 1.3e-9 away on the other: each of the two rests
    # took the way back over the top (uphill at a slope of 9e-10, within the
    # direction tolerance) and it crossed from one to the other until the
    # event limit
    width, depth = 11.787666778444468, 2.7838585708494406
    jitter = np.random.default_rng(566492068).uniform(-1e-9, 1e-9, (81, 2))
    points = grid(1.0, 11, 2, 4, 81, [0.5, 0.5], [width - 0.5, depth - 0.5], jitter)
    sim = btr.Simulation(btr.Box(width, depth), seed=482917465, dim=3)
    return sim.deposit(81, btr.Monodisperse(0.5), btr.InsertionPoints(points),
                       max_events=10_000)


@pytest.mark.parametrize("build", [between_a_wall_and_a_neighbour_on_a_crest,
                                   left_while_curving_back, rolled_at_a_wall_within_rounding,
                                   squeezed_in_a_tiny_groove, crystal_from_corner,
                                   crystal_in_narrow_box, lattice_of_insertion_points,
                                   onto_a_crystal,
                                   heap_far_from_the_origin, slot_exactly_two_radii_deep,
                                   wedged_beside_a_wall, dropped_on_one_point])
def test_deposit3d_stress_cases_are_valid(build):
    report = btr.validate(build().packing)
    assert report.ok, report.problems[:3]


def test_deposit3d_heap_is_the_same_anywhere_on_the_floor():
    def heap(x, y):
        sim = btr.Simulation(btr.OpenFloor(), seed=4, dim=3)
        return sim.deposit(600, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(x, y)).packing

    here, there = heap(0.0, 0.0), heap(1e6, -1e6)
    np.testing.assert_array_equal(here.supports, there.supports)
    np.testing.assert_allclose(there.positions - [1e6, -1e6, 0.0], here.positions, atol=1e-9)
