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


def read_vtu(path):
    """The unstructured grid in ``path``, read by VTK's own XML reader."""
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def test_vtk_reads_vertices_radii_and_box(tmp_path, packing):
    export(packing, tmp_path / "p.vtu", "vtk")
    grid = read_vtu(tmp_path / "p.vtu")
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


# 3D: hand-made packings, the box is [0, width] x [0, depth] laterally ---------------------
def packing_3d(kind):
    from btr.packing import Packing

    # the particles' extents (0.5 to 9.5 in x, 0.5 to 7.25 in y) are not the box
    positions = np.array([[1.5, 1.5, 1.0], [5.0, 7.0, 0.5], [9.0, 4.0, 0.5],
                          [3.0, 0.75, 2.5], [6.0, 4.0, 2.0], [8.5, 6.0, 1.0]])
    radii = np.array([1.0, 0.25, 0.5, 0.25, 1.0, 1.0])
    container = btr.PeriodicBox(10.0, 8.0) if kind == "periodic" else btr.Box(10.0, 8.0)
    n = len(radii)
    return Packing(positions, radii, np.full((n, 3), -1), {"container": container.to_dict()})


@pytest.mark.parametrize("kind", ["periodic", "box"])
@pytest.mark.parametrize("file_format, name", [("xyz", "p.xyz"), ("lammps", "p.dump")])
def test_ovito_reads_3d_packings_and_their_cell(tmp_path, kind, file_format, name):
    packing = packing_3d(kind)
    export(packing, tmp_path / name, file_format)
    data = ovito_io.import_file(str(tmp_path / name)).compute()
    assert data.particles.count == packing.n
    order = np.argsort(np.asarray(data.particles["Particle Identifier"][...]))
    assert np.allclose(np.asarray(data.particles["Radius"][...])[order], packing.radii,
                       rtol=1e-6, atol=0)
    positions = np.asarray(data.particles.positions[...])[order]
    assert np.allclose(positions, packing.positions, rtol=0, atol=1e-12)
    periodic = kind == "periodic"
    assert tuple(data.cell.pbc) == (periodic, periodic, False)
    cell = np.asarray(data.cell[...])
    top = float((packing.positions[:, 2] + packing.radii).max())
    assert np.allclose(np.diag(cell[:, :3]), [10.0, 8.0, top])
    assert np.allclose(cell[:, 3], 0.0)  # origin: the corner (0, 0) on the floor
    assert np.count_nonzero(cell[:, :3] - np.diag(np.diag(cell[:, :3]))) == 0


@pytest.mark.parametrize("kind", ["periodic", "box"])
def test_vtk_reads_3d_packings_and_their_box(tmp_path, kind):
    packing = packing_3d(kind)
    export(packing, tmp_path / "p.vtu", "vtk")
    grid = read_vtu(tmp_path / "p.vtu")
    assert grid.GetNumberOfPoints() == packing.n and grid.GetNumberOfCells() == packing.n
    assert np.array_equal(vtk_to_numpy(grid.GetPointData().GetArray("radius")), packing.radii)
    assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), packing.positions)
    assert np.array_equal(vtk_to_numpy(grid.GetPointData().GetArray("type")),
                          [3, 1, 2, 1, 3, 3])
    field = grid.GetFieldData()
    lower = vtk_to_numpy(field.GetArray("box_lower"))[0]
    upper = vtk_to_numpy(field.GetArray("box_upper"))[0]
    top = float((packing.positions[:, 2] + packing.radii).max())
    assert np.array_equal(lower, [0.0, 0.0, 0.0])
    assert np.array_equal(upper, [10.0, 8.0, top])
    periodic = kind == "periodic"
    assert vtk_to_numpy(field.GetArray("periodic"))[0].tolist() == [periodic, periodic, 0]


def test_3d_box_without_depth_is_square_and_heap_box_is_the_extent(tmp_path):
    from btr.packing import Packing

    positions = np.array([[1.0, 2.0, 1.0], [-3.0, 0.5, 0.5]])
    radii = np.array([1.0, 0.5])
    for container, lo, hi, pbc in (
            (btr.PeriodicBox(12.0), [0, 0, 0], [12, 12, 2], (True, True, False)),
            (btr.OpenFloor(), [-3.5, 0, 0], [2, 3, 2], (False, False, False))):
        packing = Packing(positions, radii, np.full((2, 3), -1),
                          {"container": container.to_dict()})
        export(packing, tmp_path / "p.dump", "lammps")
        data = ovito_io.import_file(str(tmp_path / "p.dump")).compute()
        cell = np.asarray(data.cell[...])
        assert np.allclose(cell[:, 3], lo) and np.allclose(np.diag(cell[:, :3]),
                                                            np.subtract(hi, lo))
        assert tuple(data.cell.pbc) == pbc
