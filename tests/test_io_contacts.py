"""The contact network export (``btr export --format contacts``), read back as CSV."""
import numpy as np
import pytest

import btr
from btr.analysis import Contacts
from btr.backend import codes
from btr.cli import main
from btr.io import export

PACKINGS = {
    "3d box": lambda: btr.Simulation(btr.Box(6.0, 5.0), seed=1, dim=3).deposit(
        250, btr.Uniform(0.4, 0.8)).packing,
    "3d periodic": lambda: btr.Simulation(btr.PeriodicBox(8.0), seed=2, dim=3).deposit(
        300, btr.Monodisperse(0.5)).packing,
    "3d heap": lambda: btr.Simulation(btr.OpenFloor(), seed=3, dim=3).deposit(
        300, btr.EqualMassPerRadius(0.5, 1.0)).packing,
    "2d box": lambda: btr.Simulation(btr.Box(20.0), seed=4).deposit(
        300, btr.Discrete([0.5, 1.0])).packing,
}


def _read(path):
    with open(path) as stream:
        header = stream.readline().strip()
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, rows


@pytest.mark.parametrize("case", sorted(PACKINGS))
def test_contacts_export_is_the_contact_network(tmp_path, case):
    packing = PACKINGS[case]()
    export(packing, tmp_path / "c.csv", "contacts")
    header, rows = _read(tmp_path / "c.csv")
    assert header == "i,j,support,distance,radius_sum,nx,ny,nz"
    i, j, support = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2].astype(int)
    distance, radius_sum, normal = rows[:, 3], rows[:, 4], rows[:, 5:8]
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    assert np.all(np.abs(distance - radius_sum) <= 1e-7 * radius_sum)
    pairs = j >= 0
    assert np.all(i[pairs] < j[pairs])
    # the normal points from i to j (minimum image in a periodic box)
    delta = np.zeros((pairs.sum(), 3))
    delta[:, : packing.dim] = packing.positions[j[pairs]] - packing.positions[i[pairs]]
    if packing.container.kind == "periodic":
        periods = np.array([packing.container.width, packing.container.for_dim(3).depth
                            if packing.dim == 3 else np.inf, np.inf])[: packing.dim]
        delta[:, : packing.dim - 1] -= (periods[:-1] * np.round(delta[:, : packing.dim - 1]
                                                                / periods[:-1]))
    assert np.allclose(delta / distance[pairs, None], normal[pairs], atol=1e-9)
    if packing.dim == 2:
        assert np.all(normal[:, 2] == 0.0)
    # every particle's rows are its contacts, boundaries included
    per_particle = np.bincount(i, minlength=packing.n) + np.bincount(j[pairs],
                                                                     minlength=packing.n)
    assert np.array_equal(per_particle, Contacts().compute(packing).counts_with_boundaries)
    # the rows flagged as supports are exactly the recorded supports
    recorded = {(min(p, s), max(p, s)) if s >= 0 else (p, s)
                for p, row in enumerate(packing.supports.tolist()) for s in row
                if s != codes.NONE}
    flagged = set(zip(i[support == 1].tolist(), j[support == 1].tolist()))
    assert flagged == recorded
    assert (j == codes.FLOOR).any()
    if case == "3d box":
        assert {codes.WALL_X_LOW, codes.WALL_X_HIGH, codes.WALL_Y_LOW,
                codes.WALL_Y_HIGH} <= set(j.tolist())


def test_contacts_export_of_an_empty_packing_and_from_the_command_line(tmp_path, capsys):
    empty = btr.Simulation(btr.Box(5.0, 5.0), seed=1, dim=3).packing
    export(empty, tmp_path / "empty.csv", "contacts")
    assert (tmp_path / "empty.csv").read_text() == "i,j,support,distance,radius_sum,nx,ny,nz\n"
    packing = PACKINGS["3d heap"]()
    packing.save(tmp_path / "heap.npz")
    assert main(["export", str(tmp_path / "heap.npz"), "--format", "contacts"]) == 0
    assert "wrote" in capsys.readouterr().out
    header, rows = _read(tmp_path / "heap.csv")
    assert rows.shape[1] == 8 and rows.shape[0] > packing.n  # about 3 contacts per sphere
