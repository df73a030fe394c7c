"""The closed-form pieces of the 3D cluster kernel against brute force: the
first root of A cos t + B sin t = C, the lowest point of a rotation, the
range of an arc, the accessible spheres of a body, and the stability check
on planted cases."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import btr
from btr.backend import cluster3d
from btr.engine.clusters3d import accessible_rows, cluster_is_stable3d

finite = st.floats(-10.0, 10.0, allow_nan=False)


def sampled(a, b, c, t):
    return a * np.cos(t) + b * np.sin(t) - c


@settings(max_examples=300, deadline=None)
@given(finite, finite, finite)
def test_entering_root_is_the_first_crossing(a, b, c):
    t = cluster3d.entering_root(a, b, c)
    grid = np.linspace(0.0, 2.0 * math.pi, 20001)
    values = sampled(a, b, c, grid)
    if a - c < 0.0 and b < 0.0:
        assert t == 0.0  # inside and going deeper
        return
    if t >= cluster3d.NO_EVENT:
        # no crossing from outside to inside anywhere on the circle
        assert not np.any((values[:-1] > 1e-9) & (values[1:] < -1e-9))
        return
    assert 0.0 <= t < 2.0 * math.pi
    scale = math.hypot(a, b) + abs(c) + 1e-300
    assert abs(sampled(a, b, c, t)) <= 1e-9 * scale
    # falling through zero there
    assert -a * math.sin(t) + b * math.cos(t) <= 1e-9 * scale
    # no earlier crossing from outside to inside (sampled)
    before = grid[grid < t - 1e-6]
    v = sampled(a, b, c, before)
    crossing = (v[:-1] > 1e-9 * scale) & (v[1:] < -1e-9 * scale)
    assert not np.any(crossing)


@settings(max_examples=200, deadline=None)
@given(finite, finite)
def test_lowest_root(a, b):
    if math.hypot(a, b) < 1e-6:
        return
    t = cluster3d.lowest_root(a, b)
    assert 0.0 < t <= 2.0 * math.pi
    grid = np.linspace(0.0, 2.0 * math.pi, 10001)
    assert a * math.cos(t) + b * math.sin(t) <= (a * np.cos(grid) + b * np.sin(grid)).min() + 1e-9


@settings(max_examples=200, deadline=None)
@given(finite, finite, finite, st.floats(0.0, 2.0 * math.pi))
def test_arc_range_holds_the_sampled_arc(centre, p, t, bound):
    low, high = cluster3d.arc_range(centre, p, t, bound)
    grid = np.linspace(0.0, bound, 2001)
    values = centre + p * np.cos(grid) + t * np.sin(grid)
    assert low <= values.min() + 1e-9 and high >= values.max() - 1e-9
    # and is tight (up to the sampling)
    step = (abs(p) + abs(t)) * (bound / 2000.0) ** 2 + 1e-9
    assert low >= values.min() - step and high <= values.max() + step


def test_disconnect_is_linear_in_cos_and_sin():
    """The pivot on support o opens the contact with normal n when
    F = (n . d)(e_z . m) - (d . m)(e_z . n) >= 0; under the hinge's rotation
    (about a line through o) F(t) = e_z . R(t) w with w fixed, which is what
    the kernel solves."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        n, m, d = rng.normal(size=(3, 3))
        w = (n @ d) * m - (d @ m) * n
        for t in rng.uniform(0, 2 * np.pi, 5):
            k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
            rot = np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k
            nt, mt, dt = rot @ n, rot @ m, rot @ d
            direct = (nt @ dt) * mt[2] - (dt @ mt) * nt[2]
            assert direct == pytest.approx((rot @ w)[2], abs=1e-12)


def hexapod(r=1.0):
    axes = np.vstack([np.eye(3), -np.eye(3)])
    return np.vstack([np.zeros((1, 3)), 2 * r * axes]), np.full(7, r)


def test_accessible_spheres_of_a_hexapod():
    offsets, radii = hexapod()
    body_start = np.array([0, 7])
    # a probe as large as the spheres cannot reach the centre sphere
    assert accessible_rows(offsets, radii, body_start, 1.0).tolist() == [False] + [True] * 6
    # a small one can (between the arms)
    assert accessible_rows(offsets, radii, body_start, 0.1).all()
    # a sphere alone and the ends of a chain are always accessible
    chain = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0.0]])
    out = accessible_rows(chain, np.ones(3), np.array([0, 3]), 1.0)
    assert out.all()


def test_accessible_spheres_rotation_invariant():
    offsets, radii = hexapod()
    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rotated = offsets @ q.T
    a = accessible_rows(offsets, radii, np.array([0, 7]), 1.0)
    b = accessible_rows(rotated, radii, np.array([0, 7]), 1.0)
    assert a.tolist() == b.tolist()


BOX = btr.PeriodicBox(20.0)


def test_stable_on_the_floor_and_floating_unstable():
    radii = np.full(2, 0.5)
    lying = np.array([[5.0, 5.0, 0.5], [6.0, 5.0, 0.5]])
    assert cluster_is_stable3d(BOX, lying, radii, np.array([0, 1]), 0)
    floating = lying + [0.0, 0.0, 0.1]
    assert not cluster_is_stable3d(BOX, floating, radii, np.array([0, 1]), 0)


def test_dimer_tilted_on_one_sphere_is_unstable():
    # fixed sphere 0 at the floor; a dimer touching its top with one sphere,
    # the other end far off to the side: it pivots
    fixed = np.array([[5.0, 5.0, 0.5]])
    a = np.array([5.0, 5.0, 1.5])
    b = a + [1.0, 0.0, 0.0]
    positions = np.vstack([fixed, a, b])
    radii = np.full(3, 0.5)
    assert not cluster_is_stable3d(BOX, positions, radii, np.array([1, 2]), 1)


def test_dimer_on_a_crest_is_unstable_and_a_sphere_in_a_pocket_is_held():
    # two fixed spheres side by side; a dimer lying across their tops: its
    # centre of mass is above the hinge line (a crest): unstable
    fixed = np.array([[5.0, 5.0, 0.5], [6.0, 5.0, 0.5]])
    radii = np.full(4, 0.5)
    across = np.array([[5.0, 5.0, 1.5], [6.0, 5.0, 1.5]])
    positions = np.vstack([fixed, across])
    assert not cluster_is_stable3d(BOX, positions, radii, np.array([2, 3]), 2)
    # a sphere in the pocket of three touching spheres (a body of one) is held
    s3 = math.sqrt(3.0)
    tri = np.array([[5.0, 5.0, 0.5], [6.0, 5.0, 0.5], [5.5, 5.0 + s3 / 2, 0.5]])
    top = tri.mean(axis=0) + [0.0, 0.0, math.sqrt(2.0 / 3.0)]
    positions = np.vstack([tri, top])
    assert cluster_is_stable3d(BOX, positions, np.full(4, 0.5), np.array([3]), 3)
    # the same sphere raised a little touches nothing: unstable
    positions[3, 2] += 1e-3
    assert not cluster_is_stable3d(BOX, positions, np.full(4, 0.5), np.array([3]), 3)


def test_wall_contact_does_not_hold_and_a_corner_does():
    walls = btr.Box(20.0)
    radii = np.full(2, 0.5)
    # a sphere touching the wall x = 0 and, above its centre, a fixed sphere:
    # the pivot presses into the wall, the wall hinge lowers it
    fixed = np.array([[1.1, 5.0, 0.5]])
    on = np.array([[0.5, 5.3, 0.5 + math.sqrt(1.0 - 0.36 - 0.09)]])
    positions = np.vstack([fixed, on])
    assert not cluster_is_stable3d(walls, positions, radii, np.array([1]), 1)
    # a dimer standing in the corner of two walls on the floor is held
    corner = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 1.5]])
    assert cluster_is_stable3d(walls, corner, radii, np.array([0, 1]), 0)


@pytest.mark.parametrize("probe", [0.5, 1.0])
def test_accessible_spheres_of_a_large_body_use_its_cell_list(probe):
    # a lump of 8^3 lattice sites, 80 % filled: more than 32 spheres, so the
    # body's own cell list is used; each sphere's answer must equal that of
    # the all-pairs test on its 32 nearest spheres (which hold every cap)
    rng = np.random.default_rng(1)
    sites = np.array([[i, j, k] for i in range(8) for j in range(8) for k in range(8)], float)
    centres = 2.0 * sites[rng.random(len(sites)) < 0.8] + rng.normal(scale=0.01, size=(1, 3))
    radii = np.full(len(centres), 0.98)
    whole = accessible_rows(centres, radii, np.array([0, len(centres)]), probe)
    for i in range(len(centres)):
        near = np.argsort(np.linalg.norm(centres - centres[i], axis=1), kind="stable")[:32]
        alone = accessible_rows(centres[near], radii[near], np.array([0, 32]), probe)
        assert alone[0] == whole[i]
    if probe == 1.0:
        assert 0 < whole.sum() < len(centres)  # the inner spheres are buried
