"""The surface set of 3D packings: exact coverage of the probe spheres."""
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import btr
from btr.containers import Box, OpenFloor, PeriodicBox
from btr.engine.surface3d import touchable

HOLE = math.sqrt(2.0) - 1.0  # radius of the octahedral hole between unit spheres


def fcc_cluster(centre):
    """A unit sphere at ``centre`` and its 12 touching FCC neighbours."""
    offsets = [v for v in itertools.product((-1, 0, 1), repeat=3)
               if sum(abs(c) for c in v) == 2]
    centre = np.asarray(centre, dtype=float)
    return np.array([centre] + [centre + math.sqrt(2.0) * np.array(v, float) for v in offsets])


@pytest.mark.parametrize("probe, exposed", [(HOLE - 1e-6, True), (HOLE + 1e-6, False),
                                            (0.1, True), (1.0, False)])
def test_coverage3d_fcc_octahedral_hole(probe, exposed):
    # a probe fits between the 12 neighbours exactly up to the octahedral hole
    positions = fcc_cluster([0.0, 0.0, 10.0])
    flags = touchable(positions, np.ones(13), OpenFloor(), probe)
    assert flags[0] == exposed
    assert flags[1:].all()  # the outer shell is open to the outside


def test_coverage3d_fcc_hole_in_any_orientation():
    # the tiny usable patch just below the threshold is found wherever the
    # arcs of the sweep happen to start
    rng = np.random.default_rng(7)
    for _ in range(12):
        rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        offsets = fcc_cluster([0.0, 0.0, 0.0]) @ rotation.T
        positions = offsets + [0.0, 0.0, 10.0]
        assert touchable(positions, np.ones(13), OpenFloor(), HOLE - 1e-6)[0]
        assert not touchable(positions, np.ones(13), OpenFloor(), HOLE + 1e-6)[0]


def test_coverage3d_periodic_images_cover():
    # the same cluster across the corner of a periodic cell: same answers
    positions = fcc_cluster([0.2, 0.3, 10.0])
    cell = PeriodicBox(12.0, 11.0)
    for probe, exposed in ((HOLE - 1e-6, True), (HOLE + 1e-6, False)):
        flags = touchable(positions, np.ones(13), cell, probe)
        assert flags[0] == exposed


def test_coverage3d_walls_and_floor_are_caps():
    # a sphere in a box exactly one probe wider than... itself: the probe can
    # only sit straight above it; a second sphere there buries the first
    box = Box(2.0, 2.0)
    alone = touchable(np.array([[1.0, 1.0, 1.0]]), np.ones(1), box, 1.0)
    assert alone.tolist() == [True]
    stacked = touchable(np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 3.0]]), np.ones(2), box, 1.0)
    assert stacked.tolist() == [False, True]
    # without walls the probe passes beside the stack
    open_floor = touchable(np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 3.0]]), np.ones(2),
                           OpenFloor(), 1.0)
    assert open_floor.tolist() == [True, True]


def usable_directions(positions, radii, probe, i, directions, container, margin):
    """Sampled probe centres on sphere i's probe sphere that clear every
    exclusion sphere, the floor and the walls by more than ``margin``."""
    points = positions[i] + (radii[i] + probe) * directions
    ok = points[:, 2] >= probe + margin
    if isinstance(container, Box):
        ok &= (points[:, 0] >= probe + margin) & (points[:, 0] <= container.width - probe - margin)
        ok &= (points[:, 1] >= probe + margin) & (points[:, 1] <= container.depth - probe - margin)
    for j in range(len(radii)):
        if j == i:
            continue
        delta = points - positions[j]
        if isinstance(container, PeriodicBox):
            period = np.array([container.width, container.depth])
            delta[:, :2] -= period * np.round(delta[:, :2] / period)
        ok &= np.linalg.norm(delta, axis=1) > radii[j] + probe + margin
    return ok


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 14),
       probe=st.sampled_from([0.15, 0.3, 0.5, 0.8]),
       kind=st.sampled_from(["open", "box", "periodic"]))
def test_coverage3d_agrees_with_sampling(seed, count, probe, kind):
    """Exposed spheres come with a valid probe centre; buried ones have none
    among 20 000 sampled directions."""
    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.5, 1.0, count)
    container = {"open": OpenFloor(), "box": Box(4.0, 3.5),
                 "periodic": PeriodicBox(8.0, 8.0)}[kind]
    positions = np.column_stack([rng.uniform(1.0, 3.0, count), rng.uniform(1.0, 2.5, count),
                                 radii + rng.uniform(0.0, 2.0, count)])
    flags, points = touchable(positions, radii, container, probe, witness=True)
    directions = np.random.default_rng(1).normal(size=(20_000, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    for i in range(count):
        if flags[i]:
            # the witness touches i and enters nothing (up to round-off)
            point = points[i]
            assert abs(np.linalg.norm(point - positions[i]) - (radii[i] + probe)) < 1e-9
            near = usable_directions(positions, radii, probe, i,
                                     ((point - positions[i]) / (radii[i] + probe))[None, :],
                                     container, -1e-7)
            assert near[0]
        else:
            assert np.isnan(points[i]).all()
            assert not usable_directions(positions, radii, probe, i, directions, container,
                                         1e-9).any()


def test_coverage3d_deposited_bed_surface():
    sim = btr.Simulation(btr.PeriodicBox(8.0), seed=3, dim=3)
    sim.deposit(1500, btr.Monodisperse(0.5))
    packing = sim.packing
    flags = packing.surface
    z = packing.positions[:, 2]
    assert 0 < flags.sum() < 0.2 * packing.n
    # every flag has a probe centre clear of all spheres (a few lie in closed
    # cavities deep in the bed: the criterion is local, as in 2D)
    _, points = touchable(packing.positions, packing.radii, packing.container, 0.5,
                          witness=True)
    for i in np.flatnonzero(flags):
        delta = points[i] - packing.positions
        delta[:, :2] -= 8.0 * np.round(delta[:, :2] / 8.0)
        assert np.linalg.norm(delta, axis=1).min() > 1.0 - 1e-7
    # a sphere higher than every other one within a diameter (horizontally)
    # is touchable from straight above
    delta = packing.positions[:, None, :2] - packing.positions[None, :, :2]
    delta -= 8.0 * np.round(delta / 8.0)
    near = np.hypot(delta[..., 0], delta[..., 1]) < 1.0
    np.fill_diagonal(near, False)
    summits = [i for i in range(packing.n) if (z[near[i]] < z[i]).all()]
    assert len(summits) > 10
    assert flags[summits].all()


def test_coverage3d_flags_follow_the_packing(tmp_path):
    sim = btr.Simulation(btr.OpenFloor(), seed=2, dim=3)
    sim.deposit(800, btr.EqualMassPerRadius(0.5, 1.0))
    packing = sim.packing
    expected = touchable(packing.positions, packing.radii, packing.container,
                         packing.radii.min())
    np.testing.assert_array_equal(packing.surface, expected)
    assert not packing.surface.flags.writeable
    packing.save(tmp_path / "heap.npz")
    np.testing.assert_array_equal(btr.load(tmp_path / "heap.npz").surface, expected)
    # a further deposit of smaller spheres probes with their radius
    sim.deposit(50, btr.Monodisperse(0.3))
    again = sim.packing
    np.testing.assert_array_equal(
        again.surface, touchable(again.positions, again.radii, again.container, 0.3))


@pytest.mark.parametrize("probe", [0.0, -1.0, float("nan"), True])
def test_coverage3d_refuses_bad_probe(probe):
    with pytest.raises(btr.ConfigurationError, match="probe"):
        touchable(np.zeros((1, 3)) + 1.0, np.ones(1), OpenFloor(), probe)


def test_coverage3d_refuses_bad_positions():
    with pytest.raises(btr.ConfigurationError, match="shape"):
        touchable(np.ones((2, 2)), np.ones(2), OpenFloor(), 0.5)
