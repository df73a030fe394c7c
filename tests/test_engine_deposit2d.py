"""The 2D deposition rule: validity in every container, degenerate geometry,
determinism, scale invariance, supports."""
import math

import numpy as np
import pytest

import btr
from btr.backend import codes
from btr.validation import validate

SIZES = {
    "mono": btr.Monodisperse(1.0),
    "bidisperse": btr.Discrete([0.5, 1.0], [0.5, 0.5]),
    "eq1": btr.EqualMassPerRadius(0.5, 1.0),
    "uniform": btr.Uniform(0.3, 1.0),
    "ratio-20": btr.Uniform(0.05, 1.0),
}
CONTAINERS = {
    "open": btr.OpenFloor(),
    "box": btr.Box(40.0),
    "periodic": btr.PeriodicBox(40.0),
}


@pytest.mark.parametrize("sizes", SIZES.values(), ids=SIZES.keys())
@pytest.mark.parametrize("container", CONTAINERS.values(), ids=CONTAINERS.keys())
def test_every_container_and_size_distribution_is_valid(container, sizes):
    packing = btr.Simulation(container, seed=11).deposit(1500, sizes).packing
    report = validate(packing)
    assert report.ok, report.lines()
    assert packing.n == 1500
    if container.kind == "periodic":
        assert np.all((packing.positions[:, 0] >= 0) & (packing.positions[:, 0] < 40.0))


def test_point_source_heap_of_equal_disks_is_a_triangular_crystal(crystal_heap):
    assert validate(crystal_heap).ok
    positions = crystal_heap.positions
    # rows at heights 1 + k*sqrt(3), x on the integer lattice (parity by row)
    rows = (positions[:, 1] - 1.0) / math.sqrt(3.0)
    assert np.allclose(rows, np.round(rows), atol=1e-9)
    parity = (np.round(positions[:, 0]) + np.round(rows)) % 2
    assert np.allclose(positions[:, 0], np.round(positions[:, 0]), atol=1e-9)
    assert np.all(parity == parity[0])
    # no two disks at the same site
    sites = {(round(x), round(r)) for x, r in zip(positions[:, 0], rows)}
    assert len(sites) == crystal_heap.n


def test_exact_ties_are_broken_by_the_seed():
    # the second disk lands exactly on top of the first and rolls left or right
    sides = set()
    for seed in range(12):
        p = btr.Simulation(btr.OpenFloor(), seed=seed).deposit(2, btr.Monodisperse(1.0)).packing
        assert p.positions[1, 1] == pytest.approx(1.0)
        assert abs(p.positions[1, 0]) == pytest.approx(2.0)
        sides.add(np.sign(p.positions[1, 0]))
    assert sides == {-1.0, 1.0}


def test_paper_figure_one_sequence():
    # equal disks through fixed insertion points: rest on the floor, roll off,
    # stable in the notch of two
    source = btr.InsertionPoints([0.0, 0.5, 4.0, 1.8])
    p = btr.Simulation(btr.OpenFloor(), seed=0).deposit(4, btr.Monodisperse(1.0), source).packing
    assert validate(p).ok
    assert np.allclose(p.positions[0], [0.0, 1.0])
    assert np.allclose(p.positions[1], [2.0, 1.0])          # rolled off disk 0 to the floor
    assert np.allclose(p.positions[2], [4.0, 1.0])
    assert np.allclose(p.positions[3], [1.0, 1.0 + math.sqrt(3)])  # in the notch of 0 and 1
    assert tuple(p.supports[3]) == (0, 1)
    assert tuple(p.supports[0]) == (codes.FLOOR, codes.NONE)


def test_small_disk_rolls_off_and_falls_to_the_floor():
    # R2 < R1: the small disk leaves the big one at its equator and falls
    source = btr.InsertionPoints([0.0, 0.3])
    p = btr.Simulation(btr.OpenFloor(), seed=0).deposit(
        2, btr.Explicit([1.0, 0.25]), source).packing
    assert np.allclose(p.positions[1], [1.25, 0.25])
    assert validate(p).ok


def test_wall_counts_as_a_side():
    box = btr.Box(3.5)
    source = btr.InsertionPoints([1.0, 1.8])
    p = btr.Simulation(box, seed=0).deposit(2, btr.Monodisperse(1.0), source).packing
    # the second disk rolls toward the right wall and rests on disk 0 and the wall
    assert p.positions[1, 0] == pytest.approx(2.5)
    assert p.positions[1, 1] == pytest.approx(1.0 + math.sqrt(4.0 - 1.5 ** 2))
    assert sorted(p.supports[1]) == sorted([0, codes.WALL_X_HIGH])
    assert validate(p).ok


def test_same_seed_is_bitwise_identical_and_other_seed_differs():
    def make(seed):
        return btr.Simulation(btr.Box(30.0), seed=seed).deposit(800, SIZES["eq1"]).packing

    a, b, c = make(5), make(5), make(6)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.supports, b.supports)
    assert not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_scaling_all_lengths_gives_the_same_packing(scale):
    base = btr.Simulation(btr.Box(30.0), seed=3).deposit(600, btr.Uniform(0.5, 1.0)).packing
    scaled = btr.Simulation(btr.Box(30.0 * scale), seed=3).deposit(
        600, btr.Uniform(0.5 * scale, 1.0 * scale)).packing
    assert np.allclose(scaled.positions / scale, base.positions, rtol=0, atol=1e-7)
    assert np.array_equal(scaled.supports, base.supports)
    assert validate(scaled).ok


def test_moving_the_source_by_a_million_moves_the_heap():
    sizes = SIZES["bidisperse"]
    near = btr.Simulation(btr.OpenFloor(), seed=4).deposit(1000, sizes, btr.PointSource(0.0))
    far = btr.Simulation(btr.OpenFloor(), seed=4).deposit(1000, sizes, btr.PointSource(1e6))
    shifted = far.packing.positions - [1e6, 0.0]
    assert np.allclose(shifted, near.packing.positions, rtol=0, atol=1e-9)
    assert np.array_equal(far.packing.supports, near.packing.supports)
    assert validate(far.packing).ok


def test_recorded_supports_touch_and_hold_each_disk(small_heap):
    p = small_heap
    for i in range(1, p.n, 37):
        left, right = p.supports[i]
        if left == codes.FLOOR:
            assert p.positions[i, 1] == pytest.approx(p.radii[i])
            continue
        for j in (left, right):
            assert 0 <= j < i
            d = np.linalg.norm(p.positions[i] - p.positions[j])
            assert d == pytest.approx(p.radii[i] + p.radii[j], rel=1e-9)
        assert p.positions[left, 0] <= p.positions[i, 0] + 1e-9 <= p.positions[right, 0] + 2e-9


def test_deposit_onto_an_existing_packing():
    bed = btr.Simulation(btr.Box(30.0), seed=1).deposit(500, btr.Monodisperse(1.0)).packing
    sim = btr.Simulation(btr.Box(30.0), seed=2, packing=bed)
    layer = sim.deposit(400, btr.Monodisperse(0.5)).packing
    assert layer.n == 900
    assert np.array_equal(layer.positions[:500], bed.positions)
    assert validate(layer).ok
    # the second material lies on top of the first
    assert layer.positions[500:, 1].mean() > bed.positions[:, 1].mean()
    with pytest.raises(btr.ConfigurationError):
        btr.Simulation(btr.Box(31.0), packing=bed)


def test_several_deposits_in_one_simulation_continue_the_heap():
    sim = btr.Simulation(btr.OpenFloor(), seed=9)
    sim.deposit(300, btr.Monodisperse(1.0)).deposit(300, btr.Monodisperse(0.5))
    p = sim.packing
    assert p.n == 600 and validate(p).ok
    assert [s["n"] for s in p.meta["steps"]] == [300, 300]


def test_a_particle_exceeding_the_event_bound_is_named():
    sim = btr.Simulation(btr.OpenFloor(), seed=1)
    with pytest.raises(btr.DepositionError, match=r"particle \d+ did not come to rest within 3"):
        sim.deposit(200, btr.Monodisperse(1.0), max_events=3)


def test_the_surface_set_is_small_and_only_buried_disks_leave_it(small_heap):
    p = small_heap
    assert 0 < p.surface.sum() < 0.2 * p.n
    # every particle some later particle touched was in the surface when touched:
    # the topmost particle of the heap is on the surface
    assert p.surface[np.argmax(p.positions[:, 1])]


def test_open_floor_columns_grow_without_changing_the_result():
    # a wide rain over an open floor forces the engine to grow its columns
    sizes = btr.Monodisperse(1.0)
    wide = btr.UniformRain(span=(-3000.0, 3000.0))
    p = btr.Simulation(btr.OpenFloor(), seed=3).deposit(2000, sizes, wide).packing
    assert validate(p).ok
    again = btr.Simulation(btr.OpenFloor(), seed=3).deposit(2000, sizes, wide).packing
    assert np.array_equal(p.positions, again.positions)


# --- property: any sizes and insertion points give a valid packing ----------
from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(
    radii=st.lists(st.sampled_from([0.25, 0.5, 1.0, 1.0, 1.0]) | st.floats(0.1, 1.0),
                   min_size=1, max_size=60),
    grid=st.booleans(),
    container=st.sampled_from(["open", "box", "periodic"]),
    data=st.data(),
)
def test_random_small_configurations_are_valid(radii, grid, container, data):
    n = len(radii)
    # insertion points on a coarse grid produce exact ties (landing on tops)
    if grid:
        xs = data.draw(st.lists(st.integers(4, 16).map(lambda k: 0.5 * k),
                                min_size=n, max_size=n))
    else:
        xs = data.draw(st.lists(st.floats(2.0, 8.0), min_size=n, max_size=n))
    box = {"open": btr.OpenFloor(), "box": btr.Box(10.0), "periodic": btr.PeriodicBox(10.0)}
    packing = btr.Simulation(box[container], seed=0).deposit(
        n, btr.Explicit(radii), btr.InsertionPoints(xs)).packing
    report = validate(packing)
    assert report.ok, report.lines()


def test_box_exactly_one_diameter_wide_stacks_a_column():
    # regression: both walls touch at once; the disk on top is held by both
    p = btr.Simulation(btr.Box(2.0), seed=0).deposit(20, btr.Monodisperse(1.0)).packing
    assert np.allclose(p.positions[:, 0], 1.0)
    assert np.allclose(p.positions[:, 1], 1.0 + 2.0 * np.arange(20))
    assert validate(p).ok
    assert set(map(int, p.supports[5])) <= {4, codes.WALL_X_LOW, codes.WALL_X_HIGH}


def test_disk_in_a_corner_touches_floor_and_wall():
    p = btr.Simulation(btr.Box(10.0), seed=0).deposit(
        3, btr.Monodisperse(1.0), btr.InsertionPoints([1.0, 1.5, 9.0])).packing
    assert validate(p).ok
    assert np.allclose(p.positions[1], [3.0, 1.0])  # rolled off disk 0 away from the wall


# --- regressions from the review of the engine --------------------------------
@pytest.mark.parametrize("small", [1e-5, 1e-6, 1e-7])
def test_tiny_disk_in_a_crevice_is_recognised_as_a_contact(small):
    # a roll ended a few 1e-9 off the contact circle of a tiny disk and looped
    p = btr.Simulation(btr.Box(4.0), seed=0).deposit(
        4, btr.Explicit([1.0, 1.0, small, small]), btr.InsertionPoints([1.0, 3.0, 2.0, 1.5]))
    assert validate(p.packing).ok


@pytest.mark.parametrize("ratio", [1e4, 1e6])
def test_extreme_size_ratios_in_a_heap(ratio):
    rng = np.random.default_rng(1)
    radii = np.where(rng.random(300) < 0.5, 1.0, 1.0 / ratio)
    p = btr.Simulation(btr.OpenFloor(), seed=2).deposit(300, btr.Explicit(radii)).packing
    assert validate(p).ok


def test_small_disks_far_from_the_first_source():
    # end points rounded to ulp(1e5) used to fall outside the contact tolerance
    sim = btr.Simulation(btr.OpenFloor(), seed=1).deposit(1, btr.Monodisperse(1.0))
    sim.deposit(300, btr.Monodisperse(1e-3), btr.PointSource(1e5))
    assert validate(sim.packing).ok
    radii = np.full(400, 1e-3)
    radii[0] = 1.0
    x = np.full(400, 1.5e5)
    x[0] = 1.0
    p = btr.Simulation(btr.Box(2e5), seed=1).deposit(400, btr.Explicit(radii),
                                                      btr.InsertionPoints(x)).packing
    assert validate(p).ok


def test_existing_particles_do_not_move_by_a_single_ulp():
    bed = btr.Simulation(btr.OpenFloor(), seed=1).deposit(
        300, btr.Uniform(0.5, 1.0), btr.PointSource(12.345)).packing
    more = btr.Simulation(btr.OpenFloor(), seed=2, packing=bed).deposit(
        100, btr.Monodisperse(0.5), btr.PointSource(-3.21)).packing
    assert np.array_equal(more.positions[:300], bed.positions)
    assert validate(more).ok


@pytest.mark.parametrize("seed", range(4))
def test_a_disk_between_two_neighbours_just_past_a_top_comes_to_rest(seed):
    # neighbours 1.2e-9 beyond where a disk on the top of S touches them:
    # balanced (within 1e-9 of the top) at each, it took the way back over
    # the top and crossed from one to the other until the event limit. Now
    # only downhill: it rests on S against one of them
    from btr.packing import Packing

    gap = 1.2e-9
    positions = np.array([[5.0, 2.0], [4.0 - gap, 4.5], [6.0 + gap, 4.5]])
    radii = np.array([2.0, 0.5, 0.5])
    meta = btr.Simulation(btr.OpenFloor()).deposit(1, btr.Monodisperse(2.0)).packing.meta
    bed = Packing(positions, radii, np.full((3, 2), codes.NONE, dtype=np.int64), meta)
    sim = btr.Simulation(btr.OpenFloor(), seed=seed, packing=bed)
    sim.deposit(1, btr.Monodisperse(0.5), btr.InsertionPoints([5.0]), max_events=1000)
    disk = sim.packing.positions[3]
    supports = set(sim.packing.supports[3].tolist())
    assert supports in ({0, 1}, {0, 2})
    for partner in supports:
        distance = np.linalg.norm(disk - positions[partner])
        assert distance == pytest.approx(radii[partner] + 0.5, rel=1e-9)
    assert abs(disk[0] - 5.0) <= 2 * gap
    assert validate(sim.packing).counts["overlap"] == 0


def test_absurd_layouts_get_a_clear_error():
    with pytest.raises(btr.ConfigurationError, match="GiB"):
        btr.Simulation(btr.Box(1e9)).deposit(1, btr.Monodisperse(1.0))
    with pytest.raises(btr.ConfigurationError, match="GiB"):
        btr.Simulation(btr.OpenFloor()).deposit(
            2, btr.Monodisperse(1.0), btr.InsertionPoints([0.0, 1e9]))
    with pytest.raises(btr.ConfigurationError, match="radii must lie"):
        btr.Simulation(btr.Box(1e-150)).deposit(1, btr.Monodisperse(1e-160))
