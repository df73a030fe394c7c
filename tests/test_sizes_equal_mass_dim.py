"""EqualMassPerRadius follows the dimension: eq. (1) (number density R^-2)
in 2D, number density R^-3 in 3D; runs record the law they drew, and old 3D
records of eq. (1) replay eq. (1)."""
import numpy as np

import btr
from btr.analysis.summary import info
from btr.sizes import Eq1, EqualVolumePerRadius, describe, sizes_from_dict


def _density_exponent(radii, lo, hi):
    """The slope of log(number density) against log(R)."""
    counts, edges = np.histogram(radii, bins=10, range=(lo, hi))
    middles = 0.5 * (edges[1:] + edges[:-1])
    density = counts / np.diff(edges)
    return np.polyfit(np.log(middles), np.log(density), 1)[0]


def test_3d_draws_have_number_density_r_to_the_minus_3():
    rng = np.random.default_rng(0)
    radii = btr.EqualMassPerRadius(0.5, 1.0).sample_bodies(400_000, rng, 3).radii
    assert abs(_density_exponent(radii, 0.5, 1.0) + 3.0) < 0.05
    mass, _ = np.histogram(radii, bins=5, range=(0.5, 1.0), weights=radii ** 3)
    np.testing.assert_allclose(mass / mass.mean(), 1.0, atol=0.02)
    flat = btr.EqualMassPerRadius(0.5, 1.0).sample_bodies(400_000, np.random.default_rng(0), 2)
    assert abs(_density_exponent(flat.radii, 0.5, 1.0) + 2.0) < 0.05


def test_2d_deposits_are_bitwise_eq1_and_record_it():
    one = btr.Simulation(btr.Box(20.0), seed=4).deposit(300, btr.EqualMassPerRadius(0.5, 1.0))
    two = btr.Simulation(btr.Box(20.0), seed=4).deposit(300, Eq1(0.5, 1.0))
    assert one.packing.positions.tobytes() == two.packing.positions.tobytes()
    record = one.packing.meta["operations"][0]["sizes"]
    assert record == {"kind": "eq1", "rmin": 0.5, "rmax": 1.0}


def test_3d_deposits_record_the_law_they_drew():
    box = btr.PeriodicBox(8.0)
    one = btr.Simulation(box, seed=2, dim=3).deposit(400, btr.EqualMassPerRadius(0.5, 1.0))
    two = btr.Simulation(box, seed=2, dim=3).deposit(400, EqualVolumePerRadius(0.5, 1.0))
    assert one.packing.radii.tobytes() == two.packing.radii.tobytes()
    assert one.packing.positions.tobytes() == two.packing.positions.tobytes()
    assert one.packing.meta["operations"][0]["sizes"]["kind"] == "equal_volume"
    assert "R^-3" in info(one.packing)["sizes"]
    assert btr.rerun(one.packing).positions.tobytes() == one.packing.positions.tobytes()


def test_old_3d_eq1_records_replay_eq1(tmp_path):
    # what EqualMassPerRadius drew in 3D before: eq. (1), recorded as "eq1"
    old = btr.Simulation(btr.PeriodicBox(8.0), seed=2, dim=3).deposit(400, Eq1(0.5, 1.0))
    old.packing.save(tmp_path / "old.npz")
    loaded = btr.load(tmp_path / "old.npz")
    assert loaded.meta["operations"][0]["sizes"]["kind"] == "eq1"
    again = btr.rerun(loaded)
    assert again.positions.tobytes() == loaded.positions.tobytes()
    assert again.radii.tobytes() == loaded.radii.tobytes()
    assert "R^-2" in info(loaded)["sizes"]
    assert isinstance(sizes_from_dict({"kind": "eq1", "rmin": 0.5, "rmax": 1.0}), Eq1)


def test_describe_names_each_law():
    assert "R^-2" in describe({"kind": "eq1", "rmin": 0.5, "rmax": 1.0})
    assert "R^-3" in describe({"kind": "equal_volume", "rmin": 0.5, "rmax": 1.0})
    assert describe({"kind": "mono", "radius": 1.0}) == "mono: radius 1"
    assert describe(None) == "unknown"
