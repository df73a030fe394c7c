"""Size distributions and sources."""
import numpy as np
import pytest

import btr


def test_eq1_spans_the_interval_with_equal_area_per_radius_interval():
    radii = btr.EqualMassPerRadius(0.5, 1.0).sample(400_000, np.random.default_rng(1))
    assert radii.min() >= 0.5 and radii.max() <= 1.0
    # the disk area (2D mass) per radius bin is the same in every bin
    area, _ = np.histogram(radii, bins=10, range=(0.5, 1.0), weights=np.pi * radii ** 2)
    assert np.allclose(area / area.mean(), 1.0, atol=0.02)


def test_discrete_fractions_are_number_fractions():
    sizes = btr.Discrete([0.5, 1.0], [1, 3])
    radii = sizes.sample(100_000, np.random.default_rng(2))
    assert np.mean(radii == 0.5) == pytest.approx(0.25, abs=0.01)
    assert sizes.rmin == 0.5 and sizes.rmax == 1.0


def test_explicit_and_uniform():
    assert np.array_equal(btr.Explicit([1, 2, 3]).sample(3, None), [1.0, 2.0, 3.0])
    with pytest.raises(btr.ConfigurationError):
        btr.Explicit([1, 2]).sample(3, None)
    radii = btr.Uniform(0.2, 0.4).sample(1000, np.random.default_rng(0))
    assert radii.min() >= 0.2 and radii.max() <= 0.4


@pytest.mark.parametrize("make", [
    lambda: btr.Monodisperse(0), lambda: btr.Monodisperse(float("nan")),
    lambda: btr.Monodisperse("x"), lambda: btr.EqualMassPerRadius(1, 0.5),
    lambda: btr.Discrete([1, -1]), lambda: btr.Discrete([1, 2], [1]),
    lambda: btr.Discrete([1, 2], [-1, 2]), lambda: btr.Explicit([]),
    lambda: btr.Box(0), lambda: btr.PeriodicBox(float("inf")),
    lambda: btr.UniformRain(span=(5, 1)), lambda: btr.InsertionPoints([np.nan]),
])
def test_invalid_parameters_raise_configuration_error(make):
    with pytest.raises(btr.ConfigurationError):
        make()


def test_sources_respect_the_container():
    rng = np.random.default_rng(0)
    radii = np.full(1000, 1.0)
    x = btr.UniformRain().sample(radii, btr.Box(10.0), rng)
    assert x.min() >= 1.0 and x.max() <= 9.0
    x = btr.UniformRain().sample(radii, btr.PeriodicBox(10.0), rng)
    assert x.min() >= 0.0 and x.max() < 10.0
    assert np.all(btr.PointSource(0.0).sample(radii, btr.Box(10.0), rng) == 1.0)
    with pytest.raises(btr.ConfigurationError, match="span"):
        btr.UniformRain().sample(radii, btr.OpenFloor(), rng)
    with pytest.raises(btr.ConfigurationError, match="wall"):
        btr.InsertionPoints(np.full(1000, 9.5)).sample(radii, btr.Box(10.0), rng)


def test_descriptions_round_trip():
    from btr.sizes import sizes_from_dict
    from btr.sources import source_from_dict
    from btr.containers import container_from_dict

    for sizes in (btr.Monodisperse(1), btr.Discrete([0.5, 1], [1, 2]),
                  btr.EqualMassPerRadius(0.5, 1), btr.Uniform(0.1, 1), btr.Explicit([1, 2])):
        assert sizes_from_dict(sizes.to_dict()).to_dict() == sizes.to_dict()
    for source in (btr.PointSource(3), btr.UniformRain((0, 5)), btr.InsertionPoints([1, 2])):
        assert source_from_dict(source.to_dict()).to_dict() == source.to_dict()
    for container in (btr.OpenFloor(), btr.Box(3), btr.PeriodicBox(9)):
        assert container_from_dict(container.to_dict()) == container
    with pytest.raises(btr.ConfigurationError):
        sizes_from_dict({"kind": "nope"})


@pytest.mark.parametrize("distribution", [btr.EqualMassPerRadius, btr.Uniform])
def test_sizes_degenerate_interval_stays_inside(distribution):
    # r * r / r may round one ulp above r: a box exactly 2 r wide (or a
    # periodic cell 8 r wide) would then refuse its own spheres
    r = 0.8053511526142858
    radii = distribution(r, r).sample(10_000, np.random.default_rng(0))
    assert (radii == r).all()
    btr.Simulation(btr.PeriodicBox(8 * r), seed=1, dim=3).deposit(10, distribution(r, r))


@pytest.mark.parametrize("dim, points", [
    (2, [1.0, 5.0, 9.0]),
    (3, [[1.0, 2.0], [5.0, 2.0], [9.0, 2.0]]),
])
def test_sources_insertion_points_are_not_changed_by_deposits(dim, points):
    # an open floor works in a frame centred on the source; that shift once
    # moved the caller's array and the source's points in place (2D), so a
    # second deposit from the same source entered 4 units off
    user = np.array(points)
    source = btr.InsertionPoints(user)
    sim = btr.Simulation(btr.OpenFloor(), seed=1, dim=dim)
    sim.deposit(3, btr.Monodisperse(0.5), source)
    np.testing.assert_array_equal(user, points)
    np.testing.assert_array_equal(source.x, points)
    sim.deposit(3, btr.Monodisperse(0.5), source)
    user[:] = 0.0
    np.testing.assert_array_equal(source.x, points)
    first = sim.packing.positions[:3, :dim - 1]
    np.testing.assert_array_equal(first, np.reshape(points, first.shape))
    # the second three entered at the same points: on the first ones' tops
    # (exactly above, then off in a random direction), so within 2 radii
    second = sim.packing.positions[3:, :dim - 1]
    assert np.all(np.linalg.norm(second - first, axis=1) <= 2.0 * 0.5 + 1e-9)
