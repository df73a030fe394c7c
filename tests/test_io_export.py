"""Exports, read back with the real readers (OVITO for XYZ and LAMMPS, VTK for .vtu)."""
import numpy as np
import pytest

import btr
from btr.cli import main
from btr.io import export

ovito_io = pytest.importorskip("ovito.io")
vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

PACKINGS = {
    "periodic": lambda: btr.Simulation(btr.PeriodicBox(40.0), seed=1).deposit(
        400, btr.Discrete([0.5, 1.0])).packing,
    "box": lambda: btr.Simulation(btr.Box(30.0), seed=2).deposit(
        300, btr.EqualMassPerRadius(0.5, 1.0)).packing,
    "heap": lambda: btr.Simulation(btr.OpenFloor(), seed=3).deposit(
        300, btr.Monodisperse(1.0)).packing,
}


@pytest.fixture(scope="module", params=list(PACKINGS))
def packing(request):
    return PACKINGS[request.param]()


@pytest.mark.parametrize("file_format, name", [("xyz", "p.xyz"), ("lammps", "p.dump")])
def test_ovito_reads_counts_radii_positions_and_box(tmp_path, packing, file_format, name):
    export(packing, tmp_path / name, file_format)
    data = ovito_io.import_file(str(tmp_path / name)).compute()
    assert data.particles.count == packing.n
    order = np.argsort(np.asarray(data.particles["Particle Identifier"][...])) \
        if "Particle Identifier" in data.particles else np.arange(packing.n)
    radii = np.asarray(data.particles["Radius"][...])[order]
    assert np.allclose(radii, packing.radii, rtol=1e-6, atol=0)  # OVITO keeps float32 radii
    positions = np.asarray(data.particles.positions[...])[order]
    assert np.allclose(positions[:, :2], packing.positions, rtol=0, atol=1e-12)
    assert np.all(positions[:, 2] == 0.0)  # a 2D packing gets z = 0
    periodic = packing.container.kind == "periodic"
    assert tuple(data.cell.pbc) == (periodic, False, False)
    if packing.container.width is not None:
        assert data.cell[0, 0] == pytest.approx(packing.container.width)
        assert data.cell[0, 3] == pytest.approx(0.0)


def test_vtk_reads_vertices_radii_and_box(tmp_path, packing):
    export(packing, tmp_path / "p.vtu", "vtk")
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(tmp_path / "p.vtu"))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfPoints() == packing.n and grid.GetNumberOfCells() == packing.n
    assert all(grid.GetCellType(i) == vtk.VTK_VERTEX for i in range(0, packing.n, 50))
    assert np.array_equal(vtk_to_numpy(grid.GetPointData().GetArray("radius")), packing.radii)
    points = vtk_to_numpy(grid.GetPoints().GetData())
    assert np.array_equal(points[:, :2], packing.positions)
    periodic = vtk_to_numpy(grid.GetFieldData().GetArray("periodic"))[0]
    assert periodic[0] == (packing.container.kind == "periodic")


def test_radius_classes_become_types(tmp_path):
    p = PACKINGS["periodic"]()
    export(p, tmp_path / "p.dump", "lammps")
    data = ovito_io.import_file(str(tmp_path / "p.dump")).compute()
    types = np.asarray(data.particles["Particle Type"][...])
    assert set(types) == {1, 2}
    assert np.all(np.asarray(data.particles["Radius"][...])[types == 1] == 0.5)


def test_export_command_and_errors(tmp_path, capsys):
    p = PACKINGS["box"]()
    p.save(tmp_path / "box.npz")
    assert main(["export", str(tmp_path / "box.npz"), "--format", "xyz"]) == 0
    assert (tmp_path / "box.xyz").exists()
    assert main(["export", str(tmp_path / "box.npz"), "--format", "vtk", "-o",
                 str(tmp_path / "box.vtp")]) == 2
    assert "vtu" in capsys.readouterr().err
    assert not (tmp_path / "box.vtp").exists()
