"""The 3D engine: exact motions, degenerate geometry, containers, reproducibility."""
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import btr
from btr.backend import codes
from btr.engine.simulation import ApollonianWarning
from btr.neighbors import contact_pairs


def _deposit(container, n, sizes, source=None, seed=1, packing=None):
    sim = btr.Simulation(container, seed=seed, packing=packing, dim=3)
    return sim.deposit(n, sizes, source).packing


def _assert_valid(packing):
    report = btr.validate(packing)
    assert report.ok, report.lines()


def _assert_supports_hold(packing, tol=1e-7):
    """The recorded supports touch each sphere and hold it: the upward
    vertical lies in the cone of their normals (independently of validate)."""
    positions, radii = packing.positions, packing.radii
    container = packing.container
    for n in range(packing.n):
        row = packing.supports[n]
        if row[0] == codes.FLOOR:
            assert abs(positions[n, 2] - radii[n]) <= tol * radii[n]
            continue
        normals = []
        for support in row:
            assert support != codes.NONE, (n, row)
            if support >= 0:
                assert support < n
                delta = positions[n] - positions[support]
                if container.kind == "periodic":
                    delta[:2] -= np.array([container.width, container.depth]) * np.round(
                        delta[:2] / np.array([container.width, container.depth]))
                dist = np.linalg.norm(delta)
                assert abs(dist - radii[n] - radii[support]) <= tol * (radii[n] + radii[support])
                normals.append(delta / dist)
            else:
                normal = {codes.WALL_X_LOW: (1, 0, 0), codes.WALL_X_HIGH: (-1, 0, 0),
                          codes.WALL_Y_LOW: (0, 1, 0), codes.WALL_Y_HIGH: (0, -1, 0)}[support]
                normals.append(np.array(normal, dtype=float))
        weights = np.linalg.lstsq(np.array(normals).T, [0.0, 0.0, 1.0], rcond=None)[0]
        assert np.all(weights >= -1e-7), (n, weights)
        assert np.allclose(np.array(normals).T @ weights, [0, 0, 1], atol=1e-7)


# --- exact motions ---------------------------------------------------------
def test_engine3d_roll_on_one_sphere_follows_the_great_circle():
    base = btr.Packing([[0.0, 0.0, 1.0]], [1.0], [[codes.FLOOR, -1, -1]],
                       {"container": {"kind": "open"}})
    packing = _deposit(btr.OpenFloor(), 1, btr.Monodisperse(1.0),
                       btr.InsertionPoints([[0.5, 0.3]]), packing=base)
    direction = np.array([0.5, 0.3]) / math.hypot(0.5, 0.3)
    # down the vertical plane through both centres to the floor, touching the support
    np.testing.assert_allclose(packing.positions[1], [*(2.0 * direction), 1.0], atol=1e-12)
    assert packing.supports[1, 0] == codes.FLOOR


def test_engine3d_roll_in_a_groove_reaches_the_floor_between_both_supports():
    base = btr.Packing([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]], [1.0, 1.0],
                       [[codes.FLOOR, -1, -1]] * 2, {"container": {"kind": "open"}})
    packing = _deposit(btr.OpenFloor(), 1, btr.Monodisperse(1.0),
                       btr.InsertionPoints([[0.0, 0.3]]), packing=base)
    # the groove is the circle of radius sqrt(3) around (0, 0, 1) in the plane x = 0
    np.testing.assert_allclose(packing.positions[2], [0.0, math.sqrt(3.0), 1.0], atol=1e-12)


def test_engine3d_sphere_dropped_on_the_centroid_of_three_rests_on_all_three():
    side = 2.0
    triangle = np.array([[0.0, 0.0], [side, 0.0], [0.5 * side, 0.5 * math.sqrt(3) * side]])
    base = btr.Packing(np.column_stack([triangle, np.ones(3)]), np.ones(3),
                       [[codes.FLOOR, -1, -1]] * 3, {"container": {"kind": "open"}})
    centroid = triangle.mean(axis=0)
    packing = _deposit(btr.OpenFloor(), 1, btr.Monodisperse(1.0),
                       btr.InsertionPoints([centroid]), packing=base)
    height = 1.0 + math.sqrt(4.0 - (side / math.sqrt(3.0)) ** 2)
    np.testing.assert_allclose(packing.positions[3], [*centroid, height], atol=1e-12)
    assert sorted(packing.supports[3]) == [0, 1, 2]


def test_engine3d_sphere_landing_on_a_top_rolls_off_in_a_random_azimuth():
    azimuths = set()
    for seed in range(6):
        base = btr.Packing([[0.0, 0.0, 1.0]], [1.0], [[codes.FLOOR, -1, -1]],
                           {"container": {"kind": "open"}})
        packing = _deposit(btr.OpenFloor(), 1, btr.Monodisperse(1.0),
                           btr.InsertionPoints([[0.0, 0.0]]), seed=seed, packing=base)
        x, y, z = packing.positions[1]
        assert z == pytest.approx(1.0, abs=1e-12)
        assert math.hypot(x, y) == pytest.approx(2.0, abs=1e-12)
        azimuths.add(round(math.atan2(y, x), 6))
    assert len(azimuths) == 6


# --- degenerate geometry: the normal case ------------------------------------
def test_engine3d_equal_spheres_from_a_point_source_make_a_valid_heap():
    packing = _deposit(btr.OpenFloor(), 3000, btr.Monodisperse(0.5))
    _assert_valid(packing)
    _assert_supports_hold(packing)
    assert packing.positions[:, 2].max() > 3.0  # a heap, not a monolayer


def test_engine3d_lattice_insertion_points_with_exact_ties_stay_valid():
    grid = np.arange(0.0, 12.0, 1.0)
    xx, yy = np.meshgrid(grid, grid)
    points = np.tile(np.column_stack([xx.ravel(), yy.ravel()]), (8, 1))
    packing = _deposit(btr.PeriodicBox(12.0, 12.0), points.shape[0], btr.Monodisperse(0.5),
                       btr.InsertionPoints(points))
    _assert_valid(packing)
    _assert_supports_hold(packing)


def test_engine3d_column_in_a_box_exactly_one_diameter_wide():
    packing = _deposit(btr.Box(2.0, 2.0), 20, btr.Monodisperse(1.0))
    _assert_valid(packing)
    np.testing.assert_allclose(packing.positions[:, 2], 1.0 + 2.0 * np.arange(20), atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.sampled_from([0.25, 0.5, 0.5, 1.0]), min_size=5, max_size=60),
       st.integers(0, 3), st.integers(0, 2 ** 16))
def test_engine3d_any_sizes_and_gridded_insertion_points_give_valid_packings(
        radii, container_index, seed):
    container = [btr.Box(6.0, 5.0), btr.PeriodicBox(8.0, 8.0), btr.OpenFloor(),
                 btr.Box(2.0, 4.0)][container_index]
    rng = np.random.default_rng(seed)
    # coarse grid: many exact ties (tops, crests, several contacts at once)
    points = rng.integers(0, 5, size=(len(radii), 2)) * 0.5 + 1.0
    if container_index == 3:
        points[:, 0] = 1.0
    packing = _deposit(container, len(radii), btr.Explicit(radii),
                       btr.InsertionPoints(points), seed=seed)
    _assert_valid(packing)
    _assert_supports_hold(packing)


# --- containers, sizes, existing packings --------------------------------------
@pytest.mark.parametrize("container, sizes", [
    (btr.Box(8.0, 6.0), btr.Uniform(0.3, 0.6)),
    (btr.PeriodicBox(8.0, 10.0), btr.Discrete([0.3, 0.5], [0.5, 0.5])),
    (btr.OpenFloor(), btr.EqualMassPerRadius(0.5, 1.0)),
])
def test_engine3d_containers_and_size_distributions(container, sizes):
    packing = _deposit(container, 1500, sizes)
    _assert_valid(packing)
    _assert_supports_hold(packing)
    if container.kind != "open":
        extents = np.array([container.width, container.for_dim(3).depth])
        assert np.all(packing.positions[:, :2] >= 0)
        assert np.all(packing.positions[:, :2] <= extents)
        if container.kind == "box":
            assert np.all(packing.positions[:, :2] - packing.radii[:, None] >= -1e-9)


def test_engine3d_is_bitwise_reproducible_and_rerunnable():
    first = _deposit(btr.PeriodicBox(8.0), 800, btr.Uniform(0.3, 0.5), seed=5)
    second = _deposit(btr.PeriodicBox(8.0), 800, btr.Uniform(0.3, 0.5), seed=5)
    other = _deposit(btr.PeriodicBox(8.0), 800, btr.Uniform(0.3, 0.5), seed=6)
    assert np.array_equal(first.positions, second.positions)
    assert np.array_equal(first.supports, second.supports)
    assert not np.array_equal(first.positions, other.positions)
    again = btr.rerun(first)
    assert np.array_equal(again.positions, first.positions)
    assert again.dim == 3


def test_engine3d_deposit_onto_an_existing_packing_keeps_it():
    base = _deposit(btr.Box(6.0, 6.0), 300, btr.Monodisperse(0.5), seed=2)
    more = _deposit(btr.Box(6.0, 6.0), 300, btr.Monodisperse(0.3), seed=3, packing=base)
    assert more.n == 600
    assert np.array_equal(more.positions[:300], base.positions)
    _assert_valid(more)


def test_engine3d_beyond_the_apollonian_ratio_small_spheres_go_deep_and_stay_exact():
    base = _deposit(btr.PeriodicBox(10.0), 250, btr.Monodisperse(1.0), seed=4)
    with pytest.warns(ApollonianWarning, match="Apollonian"):
        packing = _deposit(btr.PeriodicBox(10.0), 600, btr.Monodisperse(0.14), seed=4,
                           packing=base)
    _assert_valid(packing)
    _assert_supports_hold(packing)
    small = packing.positions[250:, 2]
    large_top = base.positions[:, 2].max()
    # small spheres pass through the gaps of the large ones, down into the bed
    assert small.min() < large_top - 3.0


def test_engine3d_no_warning_below_the_apollonian_ratio():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ApollonianWarning)
        _deposit(btr.PeriodicBox(10.0), 100, btr.Uniform(0.2, 1.0))


def test_engine3d_bulk_packing_fraction_and_contacts_of_equal_spheres_rained():
    """Tory et al.'s value for this rule: 0.582, and 6 contacts per sphere,
    measured as ``btr info`` does (away from the floor and the top)."""
    packing = _deposit(btr.PeriodicBox(16.0), 25000, btr.Monodisperse(0.5), seed=11)
    summary = btr.analysis.bulk_summary(packing)
    x0, x1, y0, y1, z0, z1 = summary["bulk_window"]
    assert (x0, x1, y0, y1) == (0.0, 16.0, 0.0, 16.0) and z1 - z0 > 40.0
    assert summary["packing_fraction_bulk"] == pytest.approx(0.582, abs=0.004)
    assert summary["mean_contacts_bulk"] == pytest.approx(6.0, abs=0.05)
    # an independent count: exact cap volumes in a slab and the k-d tree's contacts
    z = packing.positions[:, 2]

    def below(h, radius):  # volume of a sphere below height h from its centre
        h = np.clip(h, -radius, radius)
        return np.pi * (h + radius) ** 2 * (2.0 * radius - h) / 3.0

    volume = (below(z1 - z, 0.5) - below(z0 - z, 0.5)).sum()
    assert volume / (16.0 * 16.0 * (z1 - z0)) == pytest.approx(
        summary["packing_fraction_bulk"], abs=1e-9)
    i, j, *_ = contact_pairs(packing.positions, packing.radii, packing.container, 1e-7)
    degree = np.bincount(i, minlength=packing.n) + np.bincount(j, minlength=packing.n)
    inside = (z >= z0) & (z <= z1)
    assert degree[inside].mean() == pytest.approx(6.0, abs=0.05)


# --- errors --------------------------------------------------------------------
@pytest.mark.parametrize("make", [
    lambda: btr.Simulation(btr.PeriodicBox(10.0, 3.0), dim=3).deposit(5, btr.Monodisperse(0.5)),
    lambda: btr.Simulation(btr.Box(10.0, 0.5), dim=3).deposit(5, btr.Monodisperse(0.5)),
    lambda: btr.Simulation(dim=3).deposit(3, btr.Monodisperse(0.5),
                                          btr.InsertionPoints([0.0, 1.0, 2.0])),
    lambda: btr.Simulation(dim=4),
    lambda: btr.Simulation(btr.Box(4.0, 4.0), dim=3).deposit(
        1, btr.Monodisperse(0.5), btr.InsertionPoints([[0.2, 2.0]])),
])
def test_engine3d_bad_configurations_raise_configuration_errors(make):
    with pytest.raises(btr.ConfigurationError):
        make()


def test_engine3d_2d_packing_cannot_be_continued_in_3d():
    flat = btr.Simulation(btr.Box(5.0), seed=1).deposit(10, btr.Monodisperse(0.5)).packing
    with pytest.raises(btr.ConfigurationError, match="2D"):
        btr.Simulation(btr.Box(5.0), packing=flat, dim=3)


# --- the decision at degenerate contact sets (regressions) ---------------------
def _decide(ids, normals, sums, seed=1, particle=7):
    from btr.backend.deposit3d import _decide as decide

    ids = np.array(ids, dtype=np.int64)
    normals = np.array(normals, dtype=float)
    return decide(ids, normals, np.array(sums, dtype=float), ids.size, np.uint64(seed),
                  particle, 0)


def test_engine3d_a_groove_held_by_curvature_is_rolled_not_declared_stable():
    # found by a random stress run: the roll on the second support alone
    # leaves the first at a slope of 8e-7 but curves back into it, and the
    # first support's multiplier is -5e-7: the sphere must follow the groove
    from btr.backend.deposit3d import ROLL2

    normals = [[-0.3129885420456149, -0.7206604433379398, 0.6186167617807689],
               [-0.622955226724766, -0.2573923144127821, 0.7386988438988699]]
    mode, slot_a, slot_b, *_ = _decide([11670, 11802], normals,
                                       [1.561024405892108, 1.1211206358105739])
    assert (mode, slot_a, slot_b) == (ROLL2, 0, 1)


def test_engine3d_a_feasible_roll_on_one_support_wins_over_grooves():
    from btr.backend.deposit3d import ROLL1, ROLL2

    # a crest (both supports equally high on either side): either way along it
    a = [0.0, -0.6, 0.8]
    b = [0.0, 0.6, 0.8]
    mode, _, _, tx, ty, tz, used = _decide([3, 5], [a, b], [2.0, 2.0])
    assert mode == ROLL2 and abs(abs(tx) - 1.0) < 1e-12 and tz == 0.0 and used == 1
    # both supports on the same side: rolling off the higher one leaves the
    # other, so that roll is the steepest descent, not the groove
    a = [0.0, -0.2, np.sqrt(1 - 0.04)]
    b = [0.0, -0.6, 0.8]
    mode, slot_a, _, tx, ty, tz, _ = _decide([3, 5], [a, b], [2.0, 2.0])
    assert mode == ROLL1 and slot_a == 0 and ty < 0 and tz < 0


def test_engine3d_near_a_crest_top_no_way_back_uphill():
    # the two rests of an endless crossing (found by a box scan, see
    # test_engine_deposit3d_stress.py): on the crest of spheres 58 and 78
    # within 1e-9 of its top, against the wall y = 0 (first set) or sphere 79
    # (second set); the only way not pressed, along the crest, rises at a
    # slope of 9e-10
    from btr.backend.codes import WALL_Y_LOW
    from btr.backend.deposit3d import ROLL2, STABLE

    at_wall = [[0.0, 1.0, 0.0],
               [-0.29679571065422466, 0.0, 0.9549409961548692],
               [1.0, -2.7587228057512903e-09, 2.3872765986254763e-09]]
    at_neighbour = [[-0.2967957106542248, 1.3340610838241675e-09, 0.9549409961548692],
                    [1.0, -1.424661721927123e-09, 2.3872765986254763e-09],
                    [0.20320428715198258, -0.7838585706080756, 0.5867484631145778]]
    assert _decide([WALL_Y_LOW, 58, 78], at_wall, [0.0, 1.0, 1.0])[0] == STABLE
    assert _decide([58, 78, 79], at_neighbour, [1.0, 1.0, 1.0])[0] == STABLE
    # the same crest exactly level: either way along it, as before
    level = [[-0.29679571065422466, 0.0, 0.9549409961548692], [1.0, 0.0, 0.0]]
    ways = {np.sign(_decide([58, 78], level, [1.0, 1.0], seed=seed)[4]) for seed in range(20)}
    assert _decide([58, 78], level, [1.0, 1.0])[0] == ROLL2 and ways == {-1.0, 1.0}


@pytest.mark.parametrize("offset", [5e-10, 5e-12])
def test_engine3d_near_a_top_leaves_downhill_unless_level_within_rounding(offset):
    # a sphere 5e-10 off the top of its support is balanced (within 1e-9) and
    # leaves in a random azimuth, but not back over the top: every direction
    # it takes points away from the support's axis; 5e-12 off, it is level
    from btr.backend.deposit3d import ROLL1

    normal = [[offset * 0.6, offset * 0.8, np.sqrt(1.0 - offset * offset)]]
    dots = []
    for seed in range(40):
        mode, slot_a, _, tx, ty, tz, used = _decide([4], normal, [1.0], seed=seed)
        assert (mode, slot_a, tz, used) == (ROLL1, 0, 0.0, 2)
        dots.append(tx * 0.6 + ty * 0.8)
    if offset > 1e-11:
        # the rule: d . n_h >= -1e-11, n_h of length `offset`
        assert min(dots) * offset >= -1e-11
        assert min(dots) > -0.03  # at 5e-10: within 0.02 of the half circle
    else:
        assert min(dots) < -0.5 and max(dots) > 0.5


def test_engine3d_a_crest_tilted_by_rounding_stays_level():
    # a crest whose normals carry a tilt of 1e-11 (the rounding of coordinates
    # 10^4 radii from the origin): the way -y rises at 6e-12, the way +y is
    # blocked by a wall. That is rounding, and the crest is left the other
    # way, as an exactly level one would be; tilted by 1e-10 it is a slope,
    # and the sphere rests against the wall
    from btr.backend.codes import WALL_Y_HIGH
    from btr.backend.deposit3d import ROLL2, STABLE

    ids, sums = [WALL_Y_HIGH, 3, 5], [0.0, 1.0, 1.0]
    for tilt, expected in ((1e-11, ROLL2), (1e-10, STABLE)):
        normals = [[0.0, -1.0, 0.0], [-0.6, tilt, 0.8], [0.6, 0.0, 0.8]]
        mode, slot_a, slot_b, tx, ty, tz, _ = _decide(ids, normals, sums)
        assert mode == expected
        if mode == ROLL2:
            assert (slot_a, slot_b) == (1, 2) and ty < 0 and tz == 0.0


# --- recorded paths ----------------------------------------------------------
def _touch(point, packing, partner, radius):
    """Whether a sphere of ``radius`` at ``point`` touches ``partner`` (a
    sphere, or a wall of the container) within round-off (minimum image in a
    periodic box)."""
    container = packing.container.for_dim(3)
    if partner >= 0:
        delta = np.asarray(point) - packing.positions[partner]
        if container.kind == "periodic":
            periods = np.array([container.width, container.depth])
            delta[:2] -= periods * np.round(delta[:2] / periods)
        gap = np.linalg.norm(delta)
        return gap == pytest.approx(radius + packing.radii[partner], rel=2e-9)
    x, y = point[0], point[1]
    distance = {codes.WALL_X_LOW: x, codes.WALL_X_HIGH: container.width - x,
                codes.WALL_Y_LOW: y, codes.WALL_Y_HIGH: container.depth - y}[partner]
    return distance == pytest.approx(radius, rel=2e-9)


def _check_paths_follow_the_rule(sim, particles):
    packing = sim.packing
    assert sorted(sim.paths) == list(particles)
    for particle, path in sim.paths.items():
        radius = packing.radii[particle]
        kinds = [entry[0] for entry in path]
        assert kinds[0] == codes.PATH_START and kinds[1] == codes.PATH_FALL
        assert kinds[-1] == codes.PATH_REST and kinds.count(codes.PATH_REST) == 1
        assert path[0][5] == np.inf
        assert np.array_equal(path[-1][3:], packing.positions[particle])
        for before, entry in zip(path, path[1:-1]):
            kind, support_a, support_b, *point = entry
            if kind == codes.PATH_FALL:  # a vertical line, downwards
                assert support_a == support_b == codes.NONE
                assert point[:2] == list(before[3:5]) and point[2] <= before[5]
            elif kind == codes.PATH_ROLL:  # began and ended touching its support
                assert support_b == codes.NONE
                assert _touch(before[3:], packing, support_a, radius)
                assert _touch(point, packing, support_a, radius)
            else:
                assert kind == codes.PATH_GROOVE
                for support in (support_a, support_b):
                    assert _touch(before[3:], packing, support, radius)
                    assert _touch(point, packing, support, radius)
        # the last event ends where the sphere rests
        assert np.array_equal(path[-2][3:], path[-1][3:])


def test_engine3d_recorded_paths_follow_the_rule():
    sim = btr.Simulation(btr.OpenFloor(), seed=2, dim=3)
    sim.deposit(300, btr.EqualMassPerRadius(0.5, 1.0), btr.PointSource(0.0, 0.0),
                record_paths=100_000)
    _check_paths_follow_the_rule(sim, range(300))
    kinds = {entry[0] for path in sim.paths.values() for entry in path}
    assert {codes.PATH_ROLL, codes.PATH_GROOVE} <= kinds
    # recording does not change the packing
    plain = _deposit(btr.OpenFloor(), 300, btr.EqualMassPerRadius(0.5, 1.0),
                     btr.PointSource(0.0, 0.0), seed=2)
    assert np.array_equal(plain.positions, sim.packing.positions)


def test_engine3d_recorded_paths_along_walls_and_across_periods():
    box = btr.Simulation(btr.Box(4.0, 3.0), seed=4, dim=3)
    box.deposit(60, btr.Uniform(0.4, 0.7), record_paths=10_000)
    _check_paths_follow_the_rule(box, range(60))
    walls = {support for path in box.paths.values() for entry in path
             for support in entry[1:3] if support <= codes.WALL_X_LOW}
    assert walls  # some rolls ran along a wall
    ring = btr.Simulation(btr.PeriodicBox(5.0), seed=4, dim=3)
    ring.deposit(80, btr.Monodisperse(0.5), record_paths=10_000)
    _check_paths_follow_the_rule(ring, range(80))
    assert all(0.0 <= entry[3] < 5.0 and 0.0 <= entry[4] < 5.0
               for path in ring.paths.values() for entry in path)
    # some rolls touched a support across the period
    positions = ring.packing.positions
    across = [entry for path in ring.paths.values() for entry in path[1:-1]
              if entry[1] >= 0 and np.abs(np.asarray(entry[3:5]) - positions[entry[1], :2]).max()
              > 2.5]
    assert across


def test_engine3d_paths_survive_buffer_restarts(monkeypatch):
    from btr.engine import engine3d

    def recorded():
        sim = btr.Simulation(btr.OpenFloor(), seed=5, dim=3)
        sim.deposit(200, btr.Uniform(0.5, 1.0), btr.PointSource(0.0, 0.0),
                    record_paths=100_000)
        return sim

    reference = recorded()
    monkeypatch.setattr(engine3d, "_INITIAL_BUFFER", 2)
    restarted = recorded()
    assert restarted.last_engine.buffer_capacity > 2  # the buffer did overflow
    assert restarted.paths == reference.paths


def test_engine3d_path_capacity_exceeded_is_an_error():
    sim = btr.Simulation(btr.OpenFloor(), seed=1, dim=3)
    with pytest.raises(btr.DepositionError, match="capacity"):
        sim.deposit(50, btr.Monodisperse(1.0), btr.PointSource(0.0, 0.0), record_paths=20)
    assert sim.n == 0  # the failed deposit left the simulation as it was


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("capacity", [-1, True, 2.5])
def test_bad_path_capacity_is_refused_before_the_run(dim, capacity):
    sim = btr.Simulation(btr.OpenFloor(), seed=1, dim=dim)
    with pytest.raises(btr.ConfigurationError, match="record_paths"):
        sim.deposit(10, btr.Monodisperse(1.0), record_paths=capacity)
    assert sim.n == 0


def test_engine3d_paths_onto_an_existing_packing_and_only_of_the_last_deposit():
    sim = btr.Simulation(btr.OpenFloor(), seed=6, dim=3)
    sim.deposit(30, btr.Monodisperse(0.8), btr.PointSource(0.0, 0.0), record_paths=10_000)
    assert sorted(sim.paths) == list(range(30))
    more = btr.Simulation(btr.OpenFloor(), seed=7, dim=3, packing=sim.packing)
    more.deposit(30, btr.Monodisperse(0.8), btr.PointSource(0.0, 0.0), record_paths=10_000)
    _check_paths_follow_the_rule(more, range(30, 60))
    old_supports = {entry[1] for path in more.paths.values() for entry in path if entry[1] >= 0}
    assert min(old_supports) < 30  # the new spheres rolled over the old ones
    sim.deposit(5, btr.Monodisperse(0.8), btr.PointSource(0.0, 0.0))
    assert sim.paths == {}  # a deposit without recording leaves no stale paths
