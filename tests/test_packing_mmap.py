"""Packing files for large runs: uncompressed members written in place,
memory-mapped on load, old compressed files still read, cut files refused."""
import json
import zipfile

import numpy as np
import pytest

import btr
from btr.errors import PackingFileError
from btr.io.npz import ALIGNMENT, Member, read_npz, write_npz
from btr.packing import body_supports_from_supports, load, single_body_supports

ARRAYS = ("positions", "radii", "supports", "surface", "bodies", "body_supports")


@pytest.fixture(scope="module")
def packing():
    sim = btr.Simulation(btr.Box(30.0), seed=4)
    sim.deposit(400, btr.EqualMassPerRadius(0.5, 1.0))
    return sim.packing


def _same(a, b):
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    drop = ("format", "format_version")
    assert {k: v for k, v in a.meta.items() if k not in drop} \
        == {k: v for k, v in b.meta.items() if k not in drop}


def test_mapped_load_equals_eager_load(packing, tmp_path):
    path = tmp_path / "p.npz"
    packing.save(path)
    mapped, eager = load(path, mmap=True), load(path, mmap=False)
    _same(mapped, packing)
    _same(eager, packing)
    assert isinstance(mapped.positions.base, np.memmap) or mapped.positions.nbytes < 2 ** 20
    assert not mapped.positions.flags.writeable and not eager.positions.flags.writeable


def test_file_is_plain_uncompressed_npz(packing, tmp_path):
    path = tmp_path / "p.npz"
    packing.save(path)
    with zipfile.ZipFile(path) as archive:
        assert {info.compress_type for info in archive.infolist()} == {zipfile.ZIP_STORED}
    with np.load(path, allow_pickle=False) as data:
        assert np.array_equal(data["positions"], packing.positions)
        # single particles: the body arrays restate the index and the supports
        assert "bodies" not in data.files and "body_supports" not in data.files
        assert json.loads(str(data["meta"][()]))["format_version"] == 3
    again = load(path)
    assert np.array_equal(again.bodies, np.arange(packing.n))
    assert np.array_equal(again.body_supports,
                          body_supports_from_supports(packing.supports, packing.bodies))


def test_members_are_aligned_for_mapping(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / "a.npz"
    arrays = {f"m{k}": rng.random((300_000 + k, 1 + k % 3)) for k in range(5)}
    with open(path, "wb") as stream:
        write_npz(stream, [Member.of(name, value) for name, value in arrays.items()])
    loaded = read_npz(path, mmap=True)
    for name, value in arrays.items():
        assert isinstance(loaded[name], np.memmap)
        assert loaded[name].ctypes.data % ALIGNMENT == 0
        assert np.array_equal(loaded[name], value)


def test_member_from_blocks_equals_whole(tmp_path):
    path = tmp_path / "b.npz"
    blocks = (np.arange(start, min(start + 7, 30)) for start in range(0, 30, 7))
    with open(path, "wb") as stream:
        write_npz(stream, [Member("x", np.int64, (30,), blocks)])
    assert np.array_equal(np.load(path)["x"], np.arange(30))
    with open(tmp_path / "c.npz", "wb") as stream, pytest.raises(ValueError):
        write_npz(stream, [Member("x", np.int64, (31,), [np.arange(30)])])


def test_old_compressed_file_loads(packing, tmp_path):
    path = tmp_path / "old.npz"
    meta = dict(packing.meta, format="btr-packing", format_version=2)
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), positions=packing.positions,
                        radii=packing.radii, supports=packing.supports,
                        surface=packing.surface, bodies=packing.bodies,
                        body_supports=packing.body_supports)
    for mmap in (None, True, False):
        _same(load(path, mmap=mmap), packing)


def test_int32_arrays_in_a_file_load(packing, tmp_path):
    path = tmp_path / "small_ints.npz"
    meta = dict(packing.meta, format="btr-packing", format_version=2)
    np.savez(path, meta=np.array(json.dumps(meta)), positions=packing.positions,
             radii=packing.radii, supports=packing.supports.astype(np.int32),
             surface=packing.surface, bodies=packing.bodies.astype(np.int32),
             body_supports=packing.body_supports.astype(np.int32))
    _same(load(path), packing)


@pytest.mark.parametrize("keep", [0.2, 0.5, 0.9, 0.999])
def test_cut_file_is_one_line_error(packing, tmp_path, keep):
    path = tmp_path / "p.npz"
    packing.save(path)
    raw = path.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(raw[:int(len(raw) * keep)])
    for mmap in (True, False):
        with pytest.raises(PackingFileError) as error:
            load(cut, mmap=mmap)
        assert "\n" not in str(error.value) and str(cut) in str(error.value)


def test_object_member_is_refused(tmp_path):
    path = tmp_path / "obj.npz"
    np.savez(path, meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(PackingFileError):
        load(path)


def test_single_particle_packing_keeps_no_body_arrays(packing, tmp_path):
    path = tmp_path / "p.npz"
    packing.save(path)
    loaded = load(path, mmap=True)
    assert loaded.all_single and loaded._bodies is None and loaded._body_supports is None
    assert loaded.n_bodies == loaded.n
    assert np.array_equal(loaded.body_starts, np.arange(loaded.n + 1))


def test_single_body_supports_equals_general_form():
    rng = np.random.default_rng(3)
    n = 500
    supports = rng.integers(-4, n, size=(n, 3))
    supports[supports == np.arange(n)[:, None]] = -1
    whole = body_supports_from_supports(supports, np.arange(n))
    assert np.array_equal(single_body_supports(supports), whole)
    assert np.array_equal(single_body_supports(supports[100:250], 100), whole[100:250])


def test_packing_with_clusters_round_trips(tmp_path):
    sim = btr.Simulation(btr.Box(20.0), seed=2)
    from btr.clumps import Clump, Clumps

    sim.deposit(30, Clumps(Clump([0.5, 0.5], [[0.0, 0.0], [1.0, 0.0]])))
    packing = sim.packing
    path = tmp_path / "c.npz"
    packing.save(path)
    loaded = load(path, mmap=True)
    assert not loaded.all_single
    _same(loaded, packing)
    with np.load(path) as data:
        assert np.array_equal(data["clusters"], packing.bodies)


def test_streamed_exports_of_a_mapped_packing(packing, tmp_path):
    from btr.io import export

    path = tmp_path / "p.npz"
    packing.save(path)
    for name in ("text", "lammps-data"):
        export(load(path, mmap=True), tmp_path / f"mapped.{name}", name)
        export(load(path, mmap=False), tmp_path / f"eager.{name}", name)
        assert (tmp_path / f"mapped.{name}").read_text() \
            == (tmp_path / f"eager.{name}").read_text()
