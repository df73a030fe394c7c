"""The DEM start files (``btr export --format lammps-data`` and ``text``),
parsed back without LAMMPS: header, box bounds and boundary words, types,
2D layout, streaming and atomic writes. ``test_dem_lammps.py`` reads them
with the real LAMMPS."""
import importlib
import tracemalloc

import numpy as np
import pytest

import btr
from btr.cli import main
from btr.io import export
from btr.io.export import radius_classes
from btr.io.lammps import read_data_notes

export_module = importlib.import_module("btr.io.export")  # the module, not the function


def parse_data(path):
    """(title, notes, counts, bounds, atoms) of a LAMMPS data file, by the
    format's rules: the first line is a title, '#' starts a comment,
    header keywords until the first section."""
    with open(path) as stream:
        lines = stream.read().split("\n")
    title = lines[0]
    notes = [line for line in lines[1:] if line.startswith("#")]
    counts, bounds = {}, {}
    k = 1
    while not lines[k].startswith("Atoms"):
        words = lines[k].split("#")[0].split()
        if not words:
            pass
        elif words[-1] == "atoms":
            counts["atoms"] = int(words[0])
        elif words[-2:] == ["atom", "types"]:
            counts["types"] = int(words[0])
        elif len(words) == 4 and words[2].endswith("lo"):
            bounds[words[2][0]] = (float(words[0]), float(words[1]))
        k += 1
    assert lines[k] == "Atoms" and lines[k + 1] == ""
    rows = [line.split() for line in lines[k + 2:] if line]
    assert all(len(row) == 7 for row in rows)
    atoms = np.array([[float(v) for v in row] for row in rows]).reshape(-1, 7)
    return title, notes, counts, bounds, atoms


def _packing(container, dim, n, sizes, seed=1):
    return btr.Simulation(container, seed=seed, dim=dim).deposit(n, sizes).packing


@pytest.fixture(scope="module")
def box3d():
    return _packing(btr.Box(8.0, 6.0), 3, 200, btr.EqualMassPerRadius(0.5, 1.0))


@pytest.fixture(scope="module")
def periodic3d():
    return _packing(btr.PeriodicBox(8.0), 3, 200, btr.Monodisperse(0.5), seed=2)


@pytest.fixture(scope="module")
def box2d():
    return _packing(btr.Box(20.0), 2, 150, btr.Discrete([0.5, 0.8]), seed=3)


def test_lammps_data_round_trip_3d_box(tmp_path, box3d):
    export(box3d, tmp_path / "b.data", "lammps-data", density=2.5)
    title, notes, counts, bounds, atoms = parse_data(tmp_path / "b.data")
    assert "200 spheres (3D)" in title and "Box(width=8.0, depth=6.0)" in title
    assert counts == {"atoms": 200, "types": 1}
    assert bounds["x"] == (0.0, 8.0) and bounds["y"] == (0.0, 6.0)
    top = float((box3d.positions[:, 2] + box3d.radii).max())
    assert bounds["z"][0] == 0.0 and bounds["z"][1] >= top + 2.0  # room above the bed
    assert np.array_equal(atoms[:, 0], np.arange(1, 201))
    assert np.all(atoms[:, 1] == 1)
    assert np.array_equal(atoms[:, 2], 2.0 * box3d.radii)  # diameters, exact
    assert np.all(atoms[:, 3] == 2.5)
    assert np.array_equal(atoms[:, 4:], box3d.positions)   # %.17g round-trips exactly
    for axis, name in enumerate("xyz"):
        inside = (atoms[:, 4 + axis] >= bounds[name][0]) & (atoms[:, 4 + axis] <= bounds[name][1])
        assert inside.all()
    parsed = read_data_notes(tmp_path / "b.data")
    assert parsed["dimension"] == 3 and parsed["boundary"] == ["f", "f", "fm"]
    assert parsed["gravity"] == [0.0, 0.0, -1.0] and parsed["density"] == 2.5
    assert parsed["walls"] == ["zplane 0 NULL", "xplane 0 8", "yplane 0 6"]
    assert parsed["types"] == [(box3d.radii.min(), box3d.radii.max())]


def test_lammps_data_periodic_sides_and_open_floor(tmp_path, periodic3d):
    export(periodic3d, tmp_path / "p.data", "lammps-data")
    _, _, _, bounds, atoms = parse_data(tmp_path / "p.data")
    notes = read_data_notes(tmp_path / "p.data")
    assert notes["boundary"] == ["p", "p", "fm"] and notes["walls"] == ["zplane 0 NULL"]
    assert bounds["x"] == (0.0, 8.0) and bounds["y"] == (0.0, 8.0)
    assert np.all((atoms[:, 4:6] >= 0.0) & (atoms[:, 4:6] < 8.0))
    heap = _packing(btr.OpenFloor(), 3, 120, btr.Monodisperse(0.5), seed=4)
    export(heap, tmp_path / "h.data", "lammps-data")
    _, _, _, bounds, atoms = parse_data(tmp_path / "h.data")
    notes = read_data_notes(tmp_path / "h.data")
    assert notes["boundary"] == ["m", "m", "fm"] and notes["walls"] == ["zplane 0 NULL"]
    margin = export_module.MARGIN_DIAMETERS * 2.0 * heap.radii.max()
    for axis, name in enumerate("xy"):
        low = (heap.positions[:, axis] - heap.radii).min() - margin
        high = (heap.positions[:, axis] + heap.radii).max() + margin
        assert bounds[name] == pytest.approx((low, high), abs=1e-12)


def test_lammps_data_2d_is_a_lammps_2d_system(tmp_path, box2d):
    export(box2d, tmp_path / "d.data", "lammps-data", types="radius")
    title, notes, counts, bounds, atoms = parse_data(tmp_path / "d.data")
    assert "150 disks (2D)" in title
    parsed = read_data_notes(tmp_path / "d.data")
    assert parsed["dimension"] == 2 and any("fix enforce2d" in line for line in notes)
    assert parsed["boundary"] == ["f", "fm", "p"]  # LAMMPS 2D needs z periodic
    assert parsed["gravity"] == [0.0, -1.0, 0.0]
    assert parsed["walls"] == ["yplane 0 NULL", "xplane 0 20"]
    # z = 0 lies strictly inside the z bounds, as read_data of a 2D run demands
    assert bounds["z"][0] < 0.0 < bounds["z"][1]
    assert np.all(atoms[:, 6] == 0.0)
    assert np.array_equal(atoms[:, 4:6], box2d.positions)
    assert counts["types"] == 2
    assert np.array_equal(atoms[:, 1], np.where(box2d.radii == 0.5, 1, 2))
    assert parsed["types"] == [(0.5, 0.5), (0.8, 0.8)]


def test_radius_types_bin_a_wide_distribution(tmp_path, box3d):
    export(box3d, tmp_path / "t.data", "lammps-data", types="radius", type_bins=4)
    _, _, counts, _, atoms = parse_data(tmp_path / "t.data")
    edges, distinct = radius_classes(box3d.radii, 4)
    assert counts["types"] == 4 and not distinct
    types = atoms[:, 1].astype(int)
    assert types.min() == 1 and types.max() == 4
    lo, hi = edges[types - 1, 0], edges[types - 1, 1]
    assert np.all((box3d.radii >= lo) & (box3d.radii <= hi))
    # the classes are equal-width and ordered by radius
    assert np.allclose(np.diff(edges, axis=1), (box3d.radii.max() - box3d.radii.min()) / 4)
    assert np.all(np.diff(box3d.radii[np.argsort(types, kind="stable")][[0, -1]]) >= 0)
    notes = read_data_notes(tmp_path / "t.data")
    assert notes["types"] == [tuple(edge) for edge in edges.tolist()]


def test_drum_bounds_and_cylinder_wall(tmp_path):
    rng = np.random.default_rng(5)
    n = 50
    angle, rho = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 3.0, n)
    positions = np.stack([rho * np.cos(angle), rng.uniform(0, 8.0, n),
                          4.0 + rho * np.sin(angle)], axis=1)
    drum = btr.Packing(positions, np.full(n, 0.5), np.full((n, 3), -1),
                       {"container": btr.Drum(4.0, 8.0).to_dict()})
    export(drum, tmp_path / "drum.data", "lammps-data")
    _, _, _, bounds, _ = parse_data(tmp_path / "drum.data")
    notes = read_data_notes(tmp_path / "drum.data")
    assert bounds == {"x": (-4.0, 4.0), "y": (0.0, 8.0), "z": (0.0, 8.0)}
    assert notes["boundary"] == ["f", "p", "f"]
    assert notes["walls"] == ["region cylinder y 0 4 4 INF INF side in"]


def test_streamed_in_chunks_and_memory_bounded(tmp_path, box3d, monkeypatch):
    export(box3d, tmp_path / "whole.data", "lammps-data", types="radius")
    export(box3d, tmp_path / "whole.txt", "text")
    monkeypatch.setattr(export_module, "CHUNK_ROWS", 7)
    export(box3d, tmp_path / "chunks.data", "lammps-data", types="radius")
    export(box3d, tmp_path / "chunks.txt", "text")
    assert (tmp_path / "whole.data").read_bytes() == (tmp_path / "chunks.data").read_bytes()
    assert (tmp_path / "whole.txt").read_bytes() == (tmp_path / "chunks.txt").read_bytes()
    monkeypatch.undo()
    # 2·10^5 particles: the writer holds a chunk of text, not the file
    n = 200_000
    rng = np.random.default_rng(0)
    big = btr.Packing(rng.uniform(1, 99, (n, 3)), rng.uniform(0.5, 1.0, n),
                      np.full((n, 3), -1), {"container": btr.Box(100.0).to_dict()})
    tracemalloc.start()
    export(big, tmp_path / "big.data", "lammps-data", types="radius")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    size = (tmp_path / "big.data").stat().st_size
    assert size > 15e6 and peak < 0.6 * size  # a writer holding the text: > size


def test_text_format_is_x_y_z_r(tmp_path, box3d, box2d):
    export(box3d, tmp_path / "b.txt", "text")
    lines = (tmp_path / "b.txt").read_text().split("\n")
    assert lines[0].startswith("# btr") and lines[2] == "# x y z r"
    table = np.loadtxt(tmp_path / "b.txt", comments="#")
    assert table.shape == (box3d.n, 4)
    assert np.array_equal(table[:, :3], box3d.positions)
    assert np.array_equal(table[:, 3], box3d.radii)
    export(box2d, tmp_path / "d.txt", "text")
    table = np.loadtxt(tmp_path / "d.txt", comments="#")
    assert np.array_equal(table[:, :2], box2d.positions) and np.all(table[:, 2] == 0)


def test_bad_options_write_nothing(tmp_path, box3d):
    for options in ({"density": 0.0}, {"density": float("nan")}, {"types": "size"},
                    {"type_bins": 0}):
        with pytest.raises(btr.ConfigurationError):
            export(box3d, tmp_path / "bad.data", "lammps-data", **options)
    with pytest.raises(btr.ConfigurationError, match="takes no option"):
        export(box3d, tmp_path / "bad.xyz", "xyz", density=2.0)
    assert list(tmp_path.iterdir()) == []  # no partial or temporary file


def _code(argv):
    """The exit status of ``btr argv`` (argparse errors exit, the others return)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def test_export_command_lammps_data_and_text(tmp_path, box2d, capsys):
    box2d.save(tmp_path / "p.npz")
    assert main(["export", str(tmp_path / "p.npz"), "--format", "lammps-data",
                 "--types", "radius", "--density", "3"]) == 0
    _, _, counts, _, atoms = parse_data(tmp_path / "p.data")
    assert counts["types"] == 2 and np.all(atoms[:, 3] == 3.0)
    assert main(["export", str(tmp_path / "p.npz"), "--format", "text",
                 "-o", str(tmp_path / "p.xyzr")]) == 0
    assert np.loadtxt(tmp_path / "p.xyzr").shape == (box2d.n, 4)
    assert "wrote" in capsys.readouterr().out
    for bad in (["--density", "-1"], ["--types", "mass"], ["--type-bins", "0"]):
        assert _code(["export", str(tmp_path / "p.npz"), "--format", "lammps-data",
                      "-o", str(tmp_path / "q.data"), *bad]) == 2
    assert main(["export", str(tmp_path / "p.npz"), "--format", "xyz", "--density", "2",
                 "-o", str(tmp_path / "q.xyz")]) == 2
    assert not (tmp_path / "q.data").exists() and not (tmp_path / "q.xyz").exists()
