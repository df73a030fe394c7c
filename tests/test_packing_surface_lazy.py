"""3D surface flags are computed when asked for, not on save; the files
store the probe instead, and old files (with flags) load as before."""
import numpy as np
import pytest

import btr
import btr.engine.surface3d as surface3d
from btr.engine.surface3d import touchable


def _box3d(n=300, seed=3):
    return btr.Simulation(btr.PeriodicBox(6.0), seed=seed, dim=3).deposit(
        n, btr.Uniform(0.4, 0.6))


def _forbid_touchable(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("the surface flags were computed")

    monkeypatch.setattr(surface3d, "touchable", forbidden)


def test_a_3d_save_does_not_compute_the_surface(tmp_path, monkeypatch):
    expected = _box3d().packing.surface
    sim = _box3d()
    packing = sim.packing
    _forbid_touchable(monkeypatch)
    packing.save(tmp_path / "b.npz")
    assert not packing.surface_computed
    with np.load(tmp_path / "b.npz") as data:
        assert "surface" not in data.files
        assert float(data["surface_probe"]) == packing.radii.min()
    loaded = btr.load(tmp_path / "b.npz")
    assert not loaded.surface_computed and loaded.surface_probe == packing.radii.min()
    monkeypatch.undo()
    np.testing.assert_array_equal(loaded.surface, expected)
    np.testing.assert_array_equal(packing.surface, expected)
    assert expected.any() and not expected.all()
    np.testing.assert_array_equal(
        expected, touchable(packing.positions, packing.radii, packing.container,
                            packing.radii.min()))


def test_flags_once_computed_are_saved(tmp_path, monkeypatch):
    packing = _box3d().packing
    flags = packing.surface
    packing.save(tmp_path / "b.npz")
    with np.load(tmp_path / "b.npz") as data:
        assert "surface_probe" not in data.files
        np.testing.assert_array_equal(data["surface"], flags)
    _forbid_touchable(monkeypatch)
    np.testing.assert_array_equal(btr.load(tmp_path / "b.npz").surface, flags)


def test_old_3d_files_keep_their_stored_flags(tmp_path, monkeypatch):
    # files from before the 3D flags existed hold all False: kept as stored
    packing = _box3d().packing
    old = btr.Packing(packing.positions, packing.radii, packing.supports, packing.meta,
                      np.zeros(packing.n, dtype=bool))
    old.save(tmp_path / "old.npz")
    _forbid_touchable(monkeypatch)
    loaded = btr.load(tmp_path / "old.npz")
    assert loaded.surface_computed and not loaded.surface.any()
    assert btr.rerun(loaded).positions.tobytes() == packing.positions.tobytes()


def test_a_3d_file_without_flags_or_probe_uses_its_smallest_radius(tmp_path):
    packing = _box3d().packing
    arrays = {"positions": packing.positions, "radii": packing.radii,
              "supports": packing.supports, "bodies": packing.bodies,
              "body_supports": packing.body_supports}
    import json

    meta = dict(packing.meta, format="btr-packing", format_version=2)
    np.savez(tmp_path / "bare.npz", meta=np.array(json.dumps(meta)), **arrays)
    loaded = btr.load(tmp_path / "bare.npz")
    assert loaded.surface_probe == float(packing.radii.min())
    np.testing.assert_array_equal(loaded.surface, packing.surface)


def test_a_bad_probe_is_refused(tmp_path):
    packing = _box3d(n=50).packing
    packing.save(tmp_path / "b.npz")
    with np.load(tmp_path / "b.npz") as data:
        arrays = {key: data[key] for key in data.files}
    for bad in (np.array([0.4, 0.4]), np.array(-1.0), np.array(1)):
        arrays["surface_probe"] = bad
        np.savez(tmp_path / "bad.npz", **arrays)
        with pytest.raises(btr.PackingFileError, match="surface_probe"):
            btr.load(tmp_path / "bad.npz")


def test_a_deposit_onto_a_file_computes_no_flags(tmp_path, monkeypatch):
    _box3d().packing.save(tmp_path / "first.npz")
    _forbid_touchable(monkeypatch)
    base = btr.load(tmp_path / "first.npz")
    sim = btr.Simulation(btr.PeriodicBox(6.0), seed=5, packing=base)
    sim.deposit(100, btr.Monodisperse(0.3))
    sim.packing.save(tmp_path / "second.npz")
    with np.load(tmp_path / "second.npz") as data:
        assert "surface" not in data.files and "initial_surface" not in data.files
        assert float(data["surface_probe"]) == 0.3
        assert float(data["initial_surface_probe"]) == base.radii.min()
    again = btr.load(tmp_path / "second.npz")
    monkeypatch.undo()
    np.testing.assert_array_equal(again.initial.surface, base.surface)
    np.testing.assert_array_equal(again.surface, sim.packing.surface)
    assert again.surface.sum() > 0


def test_2d_files_still_store_their_flags(tmp_path):
    packing = btr.Simulation(btr.Box(20.0), seed=1).deposit(200).packing
    packing.save(tmp_path / "b.npz")
    with np.load(tmp_path / "b.npz") as data:
        assert "surface_probe" not in data.files
        np.testing.assert_array_equal(data["surface"], packing.surface)
