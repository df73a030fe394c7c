"""The rotating drum: fill, steps, orders, lift, continuation, replay."""
import math

import numpy as np
import pytest

import btr
from btr.applications.drum import (
    DrumRotation,
    RotatingDrum,
    drum_for_fill,
    filled_fraction,
    rotate,
)

EQ1 = btr.EqualMassPerRadius(0.3, 1.0)


def _by_id(packing):
    where = np.argsort(packing.ids)
    return packing.positions[where], packing.radii[where]


def test_applications_drum_sizing_from_the_fill_fraction():
    radii = np.random.default_rng(1).uniform(0.5, 1.0, 1000)
    for dim, depth in ((2, None), (3, None), (3, 30.0)):
        drum = drum_for_fill(radii, 0.4, dim, depth)
        assert math.isclose(filled_fraction(radii, drum, dim), 0.4, rel_tol=1e-12)
    with pytest.raises(btr.ConfigurationError, match="fill fraction"):
        drum_for_fill(radii, 1.5)
    with pytest.raises(btr.ConfigurationError, match="fill fraction"):
        drum_for_fill(radii, 0.0)


def test_applications_drum_rotate_is_a_rotation_about_the_axis():
    points = np.array([[3.0, 10.0], [0.0, 0.0]])
    turned = rotate(points, (0.0, 10.0), math.pi / 2)
    np.testing.assert_allclose(turned, [[0.0, 13.0], [10.0, 10.0]], atol=1e-12)


@pytest.mark.parametrize("sizes", [btr.Monodisperse(0.5), EQ1],
                         ids=["equal", "eq1"])
def test_applications_drum_steps_validate(sizes):
    drum = RotatingDrum(600, sizes, fill=0.5, seed=3)
    assert btr.validate(drum.packing).ok
    drum.run(4)
    packing = drum.packing
    assert drum.step == 4 and math.isclose(drum.angle, 4 * 3.6)
    assert btr.validate(packing).ok
    assert sorted(packing.ids.tolist()) == list(range(600))
    # stored in the order of the last redeposition: supports come first
    rows = np.arange(packing.n)[:, None]
    assert np.all((packing.supports < 0) | (packing.supports < rows))
    assert [record["step"] for record in drum.records] == [1, 2, 3, 4]


@pytest.mark.parametrize("sizes", [btr.Monodisperse(0.5), EQ1], ids=["equal", "eq1"])
def test_applications_drum_support_order_keeps_a_still_drum_still(sizes):
    drum = RotatingDrum(800, sizes, fill=0.5, seed=5, step_angle=0.0, order="supports")
    before, radii = _by_id(drum.packing)
    drum.run(2)
    after, _ = _by_id(drum.packing)
    shift = np.linalg.norm(after - before, axis=1) / radii
    assert shift.max() < 1e-9
    assert all(record["flowing"] == 0 for record in drum.records)


@pytest.mark.parametrize("order, lift", [("height", None), ("supports", 3.0)])
def test_applications_drum_height_order_or_a_lift_creeps_at_rest(order, lift):
    # the paper's order, or a lift, moves particles even when the drum does
    # not turn (side contacts above a particle's centre): measured, not forbidden
    drum = RotatingDrum(3000, btr.EqualMassPerRadius(0.1, 1.0), fill=0.5, seed=1,
                        step_angle=0.0, order=order, lift=lift)
    drum.run(1)
    assert drum.records[0]["flowing"] > 100


@pytest.mark.parametrize("order", ["height", "supports"])
def test_applications_drum_a_larger_lift_gives_the_same_packing(order):
    runs = []
    for lift_in_radii in (0.1, 0.5):   # the paper's lift, and five times more
        drum = RotatingDrum(500, EQ1, fill=0.5, seed=7, order=order)
        drum = RotatingDrum(500, EQ1, fill=0.5, seed=7, order=order,
                            lift=lift_in_radii * drum.drum.radius)
        runs.append(drum.run(3))
    assert all(record["lift_short"] == 0 for run in runs for record in run.records)
    np.testing.assert_array_equal(runs[0].packing.positions, runs[1].packing.positions)
    np.testing.assert_array_equal(runs[0].packing.ids, runs[1].packing.ids)


def test_applications_drum_too_small_a_lift_is_reported():
    # starts in place, in height order: some particles start below a
    # neighbour already back (their side supports above their centres)
    drum = RotatingDrum(500, EQ1, fill=0.5, seed=7, lift=0.0, order="height")
    drum.run(2)
    assert sum(record["lift_short"] for record in drum.records) > 0


def test_applications_drum_rerun_and_continuation_are_bitwise():
    whole = RotatingDrum(400, EQ1, fill=0.5, seed=11).run(5).packing
    assert len(whole.meta["operations"]) == 2   # the fill and one record of 5 steps
    again = btr.rerun(whole)
    np.testing.assert_array_equal(again.positions, whole.positions)
    np.testing.assert_array_equal(again.ids, whole.ids)
    first = RotatingDrum(400, EQ1, fill=0.5, seed=11).run(2).packing
    rest = RotatingDrum(packing=first).run(3).packing
    np.testing.assert_array_equal(rest.positions, whole.positions)
    np.testing.assert_array_equal(rest.ids, whole.ids)
    assert rest.meta["drum"]["steps"] == 5
    replayed = btr.rerun(rest)
    np.testing.assert_array_equal(replayed.positions, whole.positions)


def test_applications_drum_file_round_trip(tmp_path):
    packing = RotatingDrum(300, EQ1, fill=0.5, seed=2).run(2).packing
    packing.save(tmp_path / "drum.npz")
    loaded = btr.load(tmp_path / "drum.npz")
    assert loaded.container == packing.container
    np.testing.assert_array_equal(loaded.ids, packing.ids)
    assert btr.validate(loaded).ok


def test_applications_drum_bad_input():
    with pytest.raises(btr.ConfigurationError, match="order"):
        RotatingDrum(10, EQ1, order="random")
    with pytest.raises(btr.ConfigurationError, match="do not fit"):
        RotatingDrum(5000, EQ1, drum=btr.Drum(10.0))
    with pytest.raises(btr.ConfigurationError, match="smaller than the diameter"):
        RotatingDrum(3, btr.Monodisperse(4.0), drum=btr.Drum(6.0))
    with pytest.raises(btr.ConfigurationError, match="step angle"):
        RotatingDrum(10, EQ1, step_angle=float("nan"))
    with pytest.raises(btr.ConfigurationError, match="needs a drum"):
        btr.Simulation(btr.Box(10.0)).apply(DrumRotation(1))


def test_applications_drum_particles_added_later_get_new_ids():
    packing = RotatingDrum(300, EQ1, fill=0.4, seed=2).run(2).packing
    more = btr.Simulation(packing.container, seed=3, packing=packing)
    more.deposit(20, EQ1, btr.sources.CrossSectionRain())
    ids = more.packing.ids
    np.testing.assert_array_equal(ids[:300], packing.ids)
    assert ids[300:].tolist() == list(range(300, 320))
    assert btr.validate(more.packing).ok


# -- 3D: spheres start where the rotation put them ----------------------------------

SPHERES = [btr.Monodisperse(0.5), btr.Uniform(0.5, 1.0)]


def _moved(before, after):
    """Each particle's displacement between two packings, in its radii."""
    where = np.empty(before.n, dtype=np.int64)
    where[before.ids] = np.arange(before.n)
    return np.linalg.norm(after.positions - before.positions[where[after.ids]],
                          axis=1) / after.radii


@pytest.mark.parametrize("sizes", SPHERES, ids=["equal", "uniform"])
def test_applications_drum_3d_a_still_step_moves_no_sphere(sizes):
    drum = RotatingDrum(3000, sizes, fill=0.5, seed=5, dim=3, step_angle=0.0)
    before = drum.packing
    drum.run(1)
    after = drum.packing
    assert _moved(before, after).max() < 1e-9
    assert drum.records[0]["flowing"] == 0
    assert drum.records[0]["events"] == 3000   # each sphere stable where it starts
    report = btr.validate(after)
    assert report.ok, report.lines()


def test_applications_drum_3d_a_larger_lift_gives_the_same_packing():
    sizes = btr.Uniform(0.5, 1.0)
    radius = RotatingDrum(1000, sizes, fill=0.5, seed=7, dim=3).drum.radius
    for order in ("supports", "height"):
        runs = {}
        for lift_in_radii in (0.0, 0.3, 1.0):   # none, just enough, and far more
            runs[lift_in_radii] = RotatingDrum(1000, sizes, fill=0.5, seed=7, order=order,
                                               dim=3, lift=lift_in_radii * radius).run(2)
        enough, more = runs[0.3], runs[1.0]
        assert all(record["lift_short"] == 0 for run in (enough, more) for record in run.records)
        np.testing.assert_array_equal(enough.packing.positions, more.packing.positions)
        np.testing.assert_array_equal(enough.packing.ids, more.packing.ids)
        if order == "supports":
            # below that the lift matters: starts in place give another packing
            assert not np.array_equal(runs[0.0].packing.positions, enough.packing.positions)


def test_applications_drum_3d_rotating_steps_validate_and_the_drum_then_stays_still():
    drum = RotatingDrum(2000, btr.Uniform(0.5, 1.0), fill=0.5, seed=3, dim=3)
    drum.run(3)
    packing = drum.packing
    report = btr.validate(packing)
    assert report.ok, report.lines()
    assert sorted(packing.ids.tolist()) == list(range(2000))
    rows = np.arange(packing.n)[:, None]
    assert np.all((packing.supports < 0) | (packing.supports < rows))
    # stopped after turning, the drum keeps its bed as it is
    still = RotatingDrum(packing=packing, step_angle=0.0).run(1)
    assert _moved(packing, still.packing).max() < 1e-9
