"""btr packings handed to the real LAMMPS (the ``lammps`` package of PyPI,
with GRANULAR): ``read_data`` takes the exported files as they are, and a
short granular settling (Hertz-Mindlin, friction 0.5, gravity) keeps every
atom, the radii, and the packing: the mean displacement of the centres stays
below a quarter radius. Skipped, with the reason, where LAMMPS cannot run
(``pip install "lammps[mpi]"``, or btr's ``dem`` extra)."""
import os

import numpy as np
import pytest

import btr
from btr.io import export
from btr.io.lammps import lammps_available, settle, setup_commands

AVAILABLE, REASON = lammps_available()
pytestmark = pytest.mark.skipif(not AVAILABLE, reason=f"LAMMPS cannot run here: {REASON}")

#: 4000 steps of 5e-4: time 2, in which an unsupported grain falls 2 (4 radii)
STEPS = 4000
EXAMPLE = os.path.join(os.path.dirname(__file__), os.pardir, "examples", "lammps", "settle.in")


def _check_settled(packing, result):
    """No atom lost, radii as in the file, the bed holds."""
    assert result.atoms == packing.n
    assert np.all(np.isfinite(result.final))
    assert np.array_equal(result.radii, packing.radii)  # diameter / 2 is exact
    moved = result.displacement
    assert moved.mean() < 0.25 * packing.radii.mean(), moved.mean()
    return moved


def test_box_with_walls_settles_in_place():
    packing = btr.Simulation(btr.Box(8.0), seed=1, dim=3).deposit(
        500, btr.EqualMassPerRadius(0.5, 1.0)).packing
    result = settle(packing, steps=STEPS, types="radius")
    moved = _check_settled(packing, result)
    # the walls hold: every centre stays a radius (less the Hertz overlap) inside
    for axis in (0, 1):
        assert np.all(result.final[:, axis] >= packing.radii * 0.99)
        assert np.all(result.final[:, axis] <= 8.0 - packing.radii * 0.99)
    assert np.all(result.final[:, 2] >= packing.radii * 0.99)  # the floor too
    assert moved.max() < 4.0  # nothing falls freely for the whole run


def test_periodic_bed_settles_in_place():
    packing = btr.Simulation(btr.PeriodicBox(8.0), seed=2, dim=3).deposit(
        500, btr.Monodisperse(0.5)).packing
    result = settle(packing, steps=STEPS)
    _check_settled(packing, result)


def test_2d_box_settles_in_place():
    packing = btr.Simulation(btr.Box(30.0), seed=3).deposit(
        600, btr.EqualMassPerRadius(0.5, 1.0)).packing
    result = settle(packing, steps=STEPS)
    _check_settled(packing, result)
    assert result.final.shape == (packing.n, 2)


def test_a_lifted_bed_falls_so_the_check_can_fail():
    """The same bed raised by a diameter is not a packing: it falls a diameter
    and the displacement criterion catches it."""
    packing = btr.Simulation(btr.Box(6.0), seed=4, dim=3).deposit(
        150, btr.Monodisperse(0.5)).packing
    lifted = btr.Packing(packing.positions + [0.0, 0.0, 1.0], packing.radii,
                         packing.supports, packing.meta)
    result = settle(lifted, steps=STEPS)
    assert result.atoms == packing.n
    assert result.displacement.mean() > 0.25 * packing.radii.mean() * 3


def test_example_input_reads_a_btr_file(tmp_path):
    """examples/lammps/settle.in runs on an exported file and writes the
    settled packing with every atom."""
    from btr.io.lammps import import_lammps

    lammps = import_lammps()
    packing = btr.Simulation(btr.PeriodicBox(8.0), seed=5, dim=3).deposit(
        300, btr.Monodisperse(0.5)).packing
    export(packing, tmp_path / "bed.data", "lammps-data")
    out = tmp_path / "settled.data"
    instance = lammps.lammps(cmdargs=[
        "-log", "none", "-screen", "none", "-nocite", "-var", "data", str(tmp_path / "bed.data"),
        "-var", "sides", "periodic", "-var", "steps", "2000", "-var", "out", str(out)])
    try:
        instance.file(EXAMPLE)
        assert instance.get_natoms() == packing.n
        mean = instance.extract_compute("mean", 0, 0)
        assert 0.0 < mean < 0.25 * 0.5
    finally:
        instance.close()
    lines = out.read_text().split("\n")
    assert f"{packing.n} atoms" in lines


def test_setup_commands_follow_the_file(tmp_path):
    packing = btr.Simulation(btr.Box(20.0), seed=6).deposit(20, btr.Monodisperse(0.5)).packing
    export(packing, tmp_path / "d.data", "lammps-data")
    commands = setup_commands(str(tmp_path / "d.data"), friction=0.1)
    assert "dimension 2" in commands and "boundary f fm p" in commands
    assert "fix flat all enforce2d" in commands
    assert any(c.startswith("fix wall1 all wall/gran granular hertz/material")
               and c.endswith("xplane 0 20") and " 0.1 damping tsuji" in c for c in commands)


def test_compare_reports_the_settling():
    from btr.io.lammps import compare

    packing = btr.Simulation(btr.Box(10.0), seed=7, dim=3).deposit(
        700, btr.Monodisperse(0.5)).packing
    report = compare(packing, steps=2000, friction=0.1, margin_diameters=1.0)
    assert report["atoms"] == packing.n and report["friction"] == 0.1
    assert 0.0 <= report["movers"] <= 1.0 and report["mean_disp"] < 0.5
    assert report["max_disp"] >= report["median_disp"] >= 0.0
    assert report["window"] is not None
    assert 0.5 < report["fraction_btr"] < 0.65 and 0.5 < report["fraction_dem"] < 0.7
    # BTR's rule gives each bulk sphere at least its three supports and three above
    assert report["contacts_btr"] > 5.0 and report["contacts_dem"] > 3.0


def test_pour_fills_the_box_and_settles():
    from btr.io.lammps import pour

    result = pour(100, 5.0, threshold=1e-3, check_every=500, max_steps=40000)
    assert result.atoms == 100 and result.settled and result.kinetic < 1e-3
    top = float((result.positions[:, 2] + result.radii).max())
    assert 1.5 < top < 6.0  # 100 spheres of diameter 1 on 25 square units: ~2.3 high


def test_drum_wall_holds_the_grains():
    """A drum file: LAMMPS's cylinder region (fix wall/gran/region) holds
    spheres resting at the drum's lowest line; without it they would fall
    out of the box and be lost."""
    n = 4
    positions = np.stack([np.zeros(n), 1.0 + 2.0 * np.arange(n), np.full(n, 0.5)], axis=1)
    drum = btr.Packing(positions, np.full(n, 0.5), np.full((n, 3), -1),
                       {"container": btr.Drum(4.0, 8.0).to_dict()})
    result = settle(drum, steps=2000)
    assert result.atoms == n
    assert np.all(np.abs(result.final - positions) < 0.01)
