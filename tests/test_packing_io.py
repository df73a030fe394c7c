"""Packing files: round trip, refusal of foreign and corrupt files, no pickle."""
import json

import numpy as np
import pytest

import btr


def test_round_trip_keeps_every_array_and_the_metadata(small_heap, tmp_path):
    path = tmp_path / "heap.npz"
    small_heap.save(path)
    again = btr.load(path)
    for key in ("positions", "radii", "supports", "surface"):
        assert np.array_equal(getattr(again, key), getattr(small_heap, key))
    assert again.meta["seed"] == 7
    assert again.meta["format"] == "btr-packing"
    assert again.container == small_heap.container
    assert [p.name for p in tmp_path.iterdir()] == ["heap.npz"]  # no temporary left


def test_arrays_are_read_only(small_heap):
    with pytest.raises(ValueError):
        small_heap.positions[0, 0] = 1.0


def test_file_holds_the_documented_arrays(small_heap, tmp_path):
    path = tmp_path / "p.npz"
    small_heap.save(path)
    with np.load(path, allow_pickle=False) as data:
        assert {"positions", "radii", "supports", "meta"} <= set(data.files)
        meta = json.loads(str(data["meta"][()]))
    assert meta["container"] == {"kind": "open"}
    assert meta["steps"][0]["sizes"] == {"kind": "eq1", "rmin": 0.5, "rmax": 1.0}


@pytest.mark.parametrize("content", [b"", b"hello world", b"PK\x03\x04garbage"])
def test_foreign_or_corrupt_files_are_refused(tmp_path, content):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    with pytest.raises(btr.PackingFileError, match="not a btr packing"):
        btr.load(path)


def test_npz_without_the_btr_tag_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, positions=np.zeros((1, 2)), radii=np.ones(1),
             supports=np.zeros((1, 2), int), meta=np.array("{}"))
    with pytest.raises(btr.PackingFileError, match="format tag"):
        btr.load(path)


def test_object_arrays_are_never_unpickled(tmp_path, small_heap):
    path = tmp_path / "pickled.npz"
    meta = dict(small_heap.meta, format="btr-packing", format_version=1)
    np.savez(path, positions=np.array([object()], dtype=object), radii=np.ones(1),
             supports=np.zeros((1, 2), int), meta=np.array(json.dumps(meta)))
    with pytest.raises(btr.PackingFileError):
        btr.load(path)


def test_truncated_file_is_refused(tmp_path, small_heap):
    path = tmp_path / "p.npz"
    small_heap.save(path)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(btr.PackingFileError):
        btr.load(path)


def test_inconsistent_shapes_are_refused(tmp_path, small_heap):
    path = tmp_path / "p.npz"
    meta = dict(small_heap.meta, format="btr-packing", format_version=1)
    np.savez(path, positions=np.zeros((3, 2)), radii=np.ones(2),
             supports=np.zeros((3, 2), int), meta=np.array(json.dumps(meta)))
    with pytest.raises(btr.PackingFileError, match="shape"):
        btr.load(path)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(btr.PackingFileError, match="cannot read"):
        btr.load(tmp_path / "nothing.npz")


def test_failed_save_leaves_no_file(tmp_path, small_heap):
    with pytest.raises(OSError):
        small_heap.save(tmp_path / "missing-dir" / "p.npz")
    assert list(tmp_path.iterdir()) == []


def test_rerun_regenerates_identical_arrays(tmp_path):
    sim = btr.Simulation(btr.PeriodicBox(30.0), seed=8)
    sim.deposit(300, btr.Discrete([0.5, 1.0], [0.3, 0.7]))
    sim.deposit(200, btr.Uniform(0.4, 0.8), btr.PointSource(10.0))
    packing = sim.packing
    packing.save(tmp_path / "p.npz")
    again = btr.rerun(btr.load(tmp_path / "p.npz"))
    assert np.array_equal(again.positions, packing.positions)
    assert np.array_equal(again.supports, packing.supports)


def test_rerun_of_a_continued_packing_uses_its_initial_particles():
    bed = btr.Simulation(btr.Box(20.0), seed=1).deposit(200, btr.Monodisperse(1.0)).packing
    top = btr.Simulation(btr.Box(20.0), seed=5, packing=bed).deposit(
        100, btr.Monodisperse(0.5)).packing
    assert top.meta["initial_count"] == 200
    again = btr.rerun(top)
    assert np.array_equal(again.positions, top.positions)


def test_rerun_refuses_metadata_of_another_dimension():
    sim = btr.Simulation(btr.PeriodicBox(6.0), seed=2, dim=3).deposit(50, btr.Monodisperse(0.5))
    packing = sim.packing
    meta = dict(packing.meta, dim=2)
    forged = btr.Packing(packing.positions, packing.radii, packing.supports, meta)
    with pytest.raises(btr.ConfigurationError, match="dim"):
        btr.rerun(forged)
