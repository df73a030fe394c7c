"""The validator and the contact search on synthetic 3D packings (spheres,
vertical axis z): lattices, walls in y, periodic images in y, the exact
cone test of support."""
import math

import numpy as np
import pytest
from scipy.optimize import nnls

import btr
from btr.neighbors import contact_pairs
from lattices import fcc, packing, random_unit_spheres, simple_cubic
from btr.validation import CONE_TOLERANCE, _supported_cone


def counts(report):
    return {k: v for k, v in report.counts.items() if v}


# the cone test ---------------------------------------------------------------------------

def random_normal_sets(rng, n):
    rows, normals = [], []
    for particle in range(n):
        k = int(rng.integers(1, 9))
        v = rng.normal(size=(k, 3))
        v[:, 2] = np.abs(v[:, 2]) * rng.choice([1.0, -0.3], size=k) + rng.uniform(0, 1)
        normals.append(v / np.linalg.norm(v, axis=1)[:, None])
        rows += [particle] * k
    return np.array(rows), np.concatenate(normals)


def test_cone_test_agrees_with_nonnegative_least_squares():
    rng = np.random.default_rng(5)
    n = 3000
    rows, normals = random_normal_sets(rng, n)
    up = np.array([0.0, 0.0, 1.0])
    residual = np.array([nnls(normals[rows == p].T, up)[1] for p in range(n)])
    expected = residual <= CONE_TOLERANCE
    assert 0.2 < expected.mean() < 0.8  # both outcomes are well represented
    got = _supported_cone(n, rows, normals)
    assert np.array_equal(got, expected)
    # the order of the contacts does not matter
    shuffle = rng.permutation(rows.size)
    assert np.array_equal(_supported_cone(n, rows[shuffle], normals[shuffle]), expected)


def rotate_x(vectors, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(vectors) @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


@pytest.mark.parametrize("distance, supported", [(0.0, True), (0.5e-7, True), (2e-7, False)])
def test_cone_tolerance_is_the_distance_from_up(distance, supported):
    tilt = math.asin(distance)
    one = rotate_x([[0.0, 0.0, 1.0]], tilt)
    # a pair whose plane passes `distance` away from up (projection inside the cone)
    pair = rotate_x([[math.sin(0.6), 0.0, math.cos(0.6)],
                     [-math.sin(0.4), 0.0, math.cos(0.4)]], tilt)
    # a pair plus a third normal that cannot help (up on the face of the triple)
    triple = np.vstack([pair, rotate_x([[0.0, -1.0, 0.0]], tilt)])
    for normals in (one, pair, triple):
        rows = np.zeros(len(normals), dtype=int)
        assert _supported_cone(1, rows, normals)[0] == supported
    # up exactly on the edge of a triple's cone: an exact tie
    edge = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8]])
    assert _supported_cone(1, np.zeros(3, dtype=int), edge)[0]


def test_a_single_tilted_contact_or_a_one_sided_set_is_not_a_support():
    lean = np.array([[0.3, 0.0, math.sqrt(1 - 0.09)]])
    assert not _supported_cone(1, np.zeros(1, dtype=int), lean)[0]
    # three normals all leaning to +x: up is outside their cone
    side = np.array([[0.5, 0.3, 0.8], [0.4, -0.4, 0.8], [0.9, 0.0, 0.4]])
    side /= np.linalg.norm(side, axis=1)[:, None]
    assert not _supported_cone(1, np.zeros(3, dtype=int), side)[0]
    side[2] = [-0.6, 0.0, 0.8]  # one from the other side
    assert _supported_cone(1, np.zeros(3, dtype=int), side)[0]


# lattices ------------------------------------------------------------------------------

def test_lattices_are_valid():
    positions, a = fcc((6, 5, 6))
    periodic = packing(positions, 1.0, btr.PeriodicBox(6 * a, 5 * a))
    report = btr.validate(periodic)
    assert report.ok, report.lines()
    assert report.max_overlap < 1e-12
    cubic = simple_cubic(6, 5, 7)
    for container in (btr.Box(12.0, 10.0), btr.PeriodicBox(12.0, 10.0)):
        assert btr.validate(packing(cubic, 1.0, container)).ok


def test_fcc_contacts_need_the_periodic_images_in_x_and_y():
    positions, a = fcc((4, 3, 3))
    n = len(positions)
    layer = 4 * 3 * 2
    ones = np.ones(n)
    # 12 neighbours each, less 4 below the floor layer and 4 above the top layer
    pairs = contact_pairs(positions, ones, btr.PeriodicBox(4 * a, 3 * a), 1e-9)[0]
    assert pairs.size == (12 * n - 8 * layer) // 2
    assert btr.validate(packing(positions, 1.0, btr.PeriodicBox(4 * a, 3 * a))).ok
    # periodic in x only (a box with y walls far away): the pockets at y = 0 are open
    report = btr.validate(packing(positions + [0, 2, 0], 1.0, btr.Box(4 * a + 4, 3 * a + 4)))
    assert report.counts["unsupported"] > 0 and report.counts["overlap"] == 0


def test_random_spheres_match_a_brute_force_contact_search():
    rng = np.random.default_rng(2)
    width, depth = 14.0, 11.0
    n = 250
    positions = np.column_stack([rng.uniform(0, width, n), rng.uniform(0, depth, n),
                                 rng.uniform(0.5, 9.0, n)])
    radii = rng.uniform(0.4, 1.0, n)
    for container, periodic in ((btr.PeriodicBox(width, depth), True),
                                (btr.Box(width, depth), False)):
        i, j, _, _, normal = contact_pairs(positions, radii, container, 1e-7)
        delta = positions[None, :, :] - positions[:, None, :]
        if periodic:
            delta[..., 0] -= width * np.round(delta[..., 0] / width)
            delta[..., 1] -= depth * np.round(delta[..., 1] / depth)
        brute = np.linalg.norm(delta, axis=2) <= (radii[:, None] + radii[None, :]) * (1 + 1e-7)
        expected = {(a, b) for a, b in zip(*np.nonzero(np.triu(brute, 1)))}
        assert set(zip(i.tolist(), j.tolist())) == expected
        assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
        report = btr.validate(packing(positions, radii, container))
        assert report.counts["overlap"] == len(expected)


def test_random_non_overlapping_spheres_have_no_overlap_but_are_unsupported():
    kept = random_unit_spheres(150, [1, 1, 3], [19, 19, 20], seed=8)
    report = btr.validate(packing(kept, 1.0, btr.Box(20.0, 20.0)))
    assert counts(report) == {"unsupported": 150}
    assert report.max_overlap == 0.0


# defects --------------------------------------------------------------------------------

def test_overlap_and_lifted_sphere_in_a_lattice_are_caught():
    positions, a = fcc((4, 4, 4))
    container = btr.PeriodicBox(4 * a, 4 * a)
    moved = positions.copy()
    moved[100] += [0.3, -0.2, 0.1]
    report = btr.validate(packing(moved, 1.0, container))
    assert report.counts["overlap"] >= 1
    assert all(100 in p["particles"] for p in report.problems if p["kind"] == "overlap")
    lifted = positions.copy()
    top = len(positions) - 1
    lifted[top, 2] += 0.5
    report = btr.validate(packing(lifted, 1.0, container))
    assert counts(report) == {"unsupported": 1}
    assert {"kind": "unsupported", "particle": top} in report.problems


def test_periodic_images_in_y_for_overlaps():
    depth = 10.0
    positions = [[5.0, 0.3, 1.0], [5.0, depth - 0.5, 1.0]]  # 0.8 apart through y = 0
    report = btr.validate(packing(positions, 1.0, btr.PeriodicBox(12.0, depth)))
    assert report.counts["overlap"] == 1
    assert report.max_overlap == pytest.approx(0.6)
    # in a box the same spheres are far apart, but reach through the y walls
    report = btr.validate(packing(positions, 1.0, btr.Box(12.0, depth)))
    assert counts(report) == {"through_wall": 2}
    assert sorted(p["amount"] for p in report.problems) == pytest.approx([0.5, 0.7])


def test_support_across_the_periodic_y_boundary():
    # three floor spheres around (5, 0): one at y = 1.2, two just below y = depth
    depth, rho = 10.0, 1.2
    top = 1.0 + math.sqrt(4.0 - rho * rho)
    positions = [[5.0, rho, 1.0],
                 [5.0 - rho * math.cos(math.pi / 6), depth - 0.5 * rho, 1.0],
                 [5.0 + rho * math.cos(math.pi / 6), depth - 0.5 * rho, 1.0],
                 [5.0, 0.0, top]]
    report = btr.validate(packing(positions, 1.0, btr.PeriodicBox(12.0, depth)))
    assert report.ok, report.lines()
    # the same spheres with the cell shifted in y by half a period: still fine
    shifted = np.array(positions)
    shifted[:, 1] = np.mod(shifted[:, 1] + 0.5 * depth, depth)
    assert btr.validate(packing(shifted, 1.0, btr.PeriodicBox(12.0, depth))).ok
    # without the images in y the top sphere rests on one sphere only
    assert counts(btr.validate(packing(positions, 1.0, btr.OpenFloor()))) == {"unsupported": 1}


@pytest.mark.parametrize("side", ["low", "high"])
def test_a_y_wall_supports(side):
    depth = 8.0
    # a small sphere on the floor near the wall, a big one wedged between it and the wall
    y_small, y_big = (2.0, 1.0) if side == "low" else (depth - 2.0, depth - 1.0)
    z_big = 0.5 + math.sqrt(1.5 ** 2 - 1.0)
    positions = [[5.0, y_small, 0.5], [5.0, y_big, z_big]]
    radii = [0.5, 1.0]
    report = btr.validate(packing(positions, radii, btr.Box(10.0, depth)))
    assert report.ok, report.lines()
    # the same spheres without the wall: the big one falls
    report = btr.validate(packing(positions, radii, btr.PeriodicBox(10.0, depth)))
    assert counts(report) == {"unsupported": 1}


def test_walls_and_cell_in_y():
    positions = [[5.0, 0.5, 1.0], [3.0, 7.6, 1.0], [8.0, 4.0, 1.0]]
    report = btr.validate(packing(positions, 1.0, btr.Box(10.0, 8.0)))
    assert counts(report) == {"through_wall": 2}
    amounts = sorted(p["amount"] for p in report.problems)
    assert amounts == pytest.approx([0.5, 0.6])
    positions = [[5.0, -0.25, 1.0], [1.0, 8.0, 1.0], [8.0, 4.0, 1.0], [12.5, 3.0, 1.0]]
    report = btr.validate(packing(positions, 1.0, btr.PeriodicBox(12.0, 8.0)))
    assert counts(report) == {"outside_cell": 3}
    assert sorted(p["amount"] for p in report.problems) == pytest.approx([0.0, 0.25, 0.5])
    # a 3D periodic box without a depth is square
    report = btr.validate(packing([[5.0, 11.0, 1.0]], 1.0, btr.PeriodicBox(10.0)))
    assert counts(report) == {"outside_cell": 1}
