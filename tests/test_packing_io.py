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


# bodies, file format 2, initial particles ----------------------------------

def _write_version_1(path, packing):
    """A file as version 1 wrote it: no bodies, no operations, no initial arrays."""
    meta = {key: value for key, value in packing.meta.items() if key != "operations"}
    meta.update(format="btr-packing", format_version=1)
    np.savez_compressed(path, positions=packing.positions, radii=packing.radii,
                        supports=packing.supports, surface=packing.surface,
                        meta=np.array(json.dumps(meta)))


@pytest.fixture(scope="module")
def continued():
    bed = btr.Simulation(btr.Box(20.0), seed=1).deposit(200, btr.Monodisperse(1.0)).packing
    top = btr.Simulation(btr.Box(20.0), seed=5, packing=bed).deposit(
        100, btr.Monodisperse(0.5)).packing
    return bed, top


def test_a_packing_of_single_particles_has_one_body_each(small_heap):
    assert np.array_equal(small_heap.bodies, np.arange(small_heap.n))
    assert small_heap.n_bodies == small_heap.n
    assert np.array_equal(small_heap.body_starts, np.arange(small_heap.n + 1))
    held = small_heap.body_supports
    assert held.shape == (small_heap.n, 2, 2)
    # each body's slots: the particle itself beside each entry of its supports row
    used = held[..., 0] >= 0
    assert np.array_equal(held[..., 0][used], np.nonzero(used)[0])
    for i in (0, 500, 1999):
        entries = [s for s in small_heap.supports[i] if s != -1]
        assert held[i, :len(entries), 1].tolist() == entries


def test_version_1_file_still_loads_and_reruns(tmp_path, small_heap):
    path = tmp_path / "v1.npz"
    _write_version_1(path, small_heap)
    old = btr.load(path)
    assert old.meta["format_version"] == 1 and "operations" not in old.meta
    assert np.array_equal(old.bodies, np.arange(old.n))
    assert np.array_equal(old.body_supports, small_heap.body_supports)
    assert old.initial is None
    again = btr.rerun(old)
    assert np.array_equal(again.positions, small_heap.positions)
    assert np.array_equal(again.supports, small_heap.supports)


def test_version_1_continued_file_reruns_from_its_first_rows(tmp_path, continued):
    _, top = continued
    path = tmp_path / "v1.npz"
    _write_version_1(path, top)
    old = btr.load(path)
    assert old.initial is None and old.meta["initial_count"] == 200
    assert np.array_equal(btr.rerun(old).positions, top.positions)


def test_version_3_leaves_out_the_body_arrays_of_single_particles(tmp_path, continued):
    bed, top = continued
    path = tmp_path / "top.npz"
    top.save(path)
    with np.load(path, allow_pickle=False) as data:
        assert {"initial_positions", "initial_radii", "initial_supports",
                "initial_surface"} <= set(data.files)
        assert not {"bodies", "body_supports", "clusters", "initial_bodies",
                    "initial_body_supports"} & set(data.files)
    again = btr.load(path)
    assert again.meta["format_version"] == 3 and again.all_single
    for key in ("positions", "radii", "supports", "surface", "bodies", "body_supports"):
        assert np.array_equal(getattr(again, key), getattr(top, key)), key
        assert np.array_equal(getattr(again.initial, key), getattr(bed, key)), key
    assert again.meta["operations"] == top.meta["operations"]


def _as_version_2(path, target, packing):
    """The file ``path`` of ``packing`` rewritten as btr's version 2 wrote it:
    with the body arrays of single particles."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    meta = json.loads(str(arrays["meta"][()]))
    arrays["meta"] = np.array(json.dumps(dict(meta, format_version=2)))
    arrays["bodies"], arrays["body_supports"] = packing.bodies, packing.body_supports
    if packing.initial is not None:
        arrays["initial_bodies"] = packing.initial.bodies
        arrays["initial_body_supports"] = packing.initial.body_supports
    np.savez(target, **arrays)


def test_version_2_files_with_the_body_arrays_still_load(tmp_path, continued):
    bed, top = continued
    top.save(tmp_path / "top.npz")
    _as_version_2(tmp_path / "top.npz", tmp_path / "v2.npz", top)
    old = btr.load(tmp_path / "v2.npz")
    assert old.meta["format_version"] == 2 and old.all_single
    for key in ("positions", "radii", "supports", "surface", "bodies", "body_supports"):
        assert np.array_equal(getattr(old, key), getattr(top, key)), key
        assert np.array_equal(getattr(old.initial, key), getattr(bed, key)), key
    assert np.array_equal(btr.rerun(old).positions, top.positions)


def test_a_packing_started_empty_stores_no_initial_arrays(tmp_path, small_heap):
    small_heap.save(tmp_path / "p.npz")
    with np.load(tmp_path / "p.npz", allow_pickle=False) as data:
        assert not [name for name in data.files if name.startswith("initial_")]
    assert btr.load(tmp_path / "p.npz").initial is None


def test_clusters_round_trip(tmp_path):
    # a floor disk, then a dimer resting on it and on the floor
    positions = np.array([[0.0, 1.0], [1.9, 1.0], [2.5, 2.0]])
    supports = np.array([[-2, -1], [-2, -1], [0, -1]])
    bodies = np.array([0, 1, 1])
    held = np.array([[[0, -2], [-1, -1]], [[1, -2], [2, 0]]])
    packing = btr.Packing(positions, np.ones(3), supports, {"container": {"kind": "open"}},
                          bodies=bodies, body_supports=held)
    assert packing.n_bodies == 2 and packing.body_starts.tolist() == [0, 1, 3]
    packing.save(tmp_path / "c.npz")
    again = btr.load(tmp_path / "c.npz")
    assert np.array_equal(again.bodies, bodies)
    assert np.array_equal(again.body_supports, held)


def test_body_supports_derived_for_clusters_skip_their_own_particles():
    from btr.packing import body_supports_from_supports

    supports = np.array([[-2, -1], [-2, 2], [1, 0], [2, -1]])
    bodies = np.array([0, 1, 1, 2])
    held = body_supports_from_supports(supports, bodies)
    assert held.tolist() == [[[0, -2], [-1, -1]], [[1, -2], [2, 0]], [[3, 2], [-1, -1]]]
    assert body_supports_from_supports(supports, bodies, start=1).tolist() == held[1:].tolist()


@pytest.mark.parametrize("bodies, held, message", [
    ([0, 2], None, "steps of 0 or 1"),
    ([1, 1], None, "start at 0"),
    ([0, 0, 1], None, "shape"),
    ([0, 1], [[[0, -2], [-1, -1]], [[0, -2], [-1, -1]]], "not of its body"),
    ([0, 1], [[[0, -2], [-1, -1]], [[1, 1], [-1, -1]]], "own particles"),
    ([0, 1], [[[0, -2], [-1, -1]], [[1, -1], [-1, -1]]], "fully used"),
    ([0, 1], [[[0, -2]], [[1, -2]]], "shape"),
])
def test_inconsistent_bodies_are_refused(bodies, held, message):
    with pytest.raises(btr.PackingFileError, match=message):
        btr.Packing(np.array([[0.0, 1.0], [0.0, 3.0]]), np.ones(2), np.full((2, 2), -1),
                    {"container": {"kind": "open"}}, bodies=bodies, body_supports=held)


def _rewrite(path, target, **change):
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    for key, value in change.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    np.savez(target, **arrays)


@pytest.mark.parametrize("version, change, message", [
    (2, dict(initial_radii=None), "incomplete initial particles"),
    (2, dict(initial_bodies=np.array([0, 2])), "initial particles: bodies"),
    (2, dict(bodies=None), "lacks bodies"),
    (2, dict(bodies=np.zeros(300)), "wrong type"),
    (2, dict(initial_radii=np.ones(3)), "counts 200 initial particles"),
    # version 3 without the body arrays of single particles: both or none
    (3, dict(initial_bodies=np.arange(200)), "incomplete initial particles"),
    (3, dict(bodies=np.arange(300)), "lacks body_supports"),
    (3, dict(clusters=np.arange(300)), "lacks bodies, body_supports"),
])
def test_inconsistent_files_are_refused_in_one_line(tmp_path, continued, version, change,
                                                    message):
    _, top = continued
    path = tmp_path / "top.npz"
    top.save(path)
    if version == 2:
        _as_version_2(path, tmp_path / "v2.npz", top)
        path = tmp_path / "v2.npz"
    _rewrite(path, tmp_path / "bad.npz", **change)
    with pytest.raises(btr.PackingFileError, match=message) as caught:
        btr.load(tmp_path / "bad.npz")
    assert "\n" not in str(caught.value)


def test_unknown_format_version_is_refused(tmp_path, small_heap):
    small_heap.save(tmp_path / "p.npz")
    meta = dict(small_heap.meta, format="btr-packing", format_version=4)
    _rewrite(tmp_path / "p.npz", tmp_path / "v4.npz", meta=np.array(json.dumps(meta)))
    with pytest.raises(btr.PackingFileError, match="unsupported format version 4"):
        btr.load(tmp_path / "v4.npz")


def test_rerun_starts_from_the_stored_initial_particles_not_the_first_rows(tmp_path, continued):
    bed, top = continued
    # later operations move particles: the first rows of a final packing are
    # then no longer where the run started; here they are shifted on purpose
    moved = np.array(top.positions)
    moved[:200, 1] += 0.25
    shifted = btr.Packing(moved, top.radii, top.supports, top.meta, bodies=top.bodies,
                          initial=top.initial)
    shifted.save(tmp_path / "shifted.npz")
    again = btr.rerun(btr.load(tmp_path / "shifted.npz"))
    assert np.array_equal(again.positions, top.positions)
    assert np.array_equal(again.initial.positions, bed.positions)
    # without the stored initial particles the first rows would be used
    legacy = btr.Packing(moved, top.radii, top.supports, top.meta)
    assert not np.array_equal(btr.rerun(legacy).positions[:200], top.positions[:200])


@pytest.mark.parametrize("ids, ok", [([2, 0, 1], True), ([0, 2, 2], False), ([-5, 7, 10**12], True),
                                     ([10**12, -5, 10**12], False), ([11, 3, 0], True)])
def test_packing_ids_must_be_distinct(ids, ok):
    # small non-negative ids are checked with a table of flags, others by sorting
    positions = np.column_stack([np.arange(3.0), np.full(3, 0.5)])
    supports = np.full((3, 2), -1, dtype=np.int64)
    meta = {"dim": 2, "container": btr.OpenFloor().to_dict()}
    make = lambda: btr.Packing(positions, np.full(3, 0.5), supports, meta,  # noqa: E731
                               ids=np.array(ids))
    if ok:
        assert make().ids.tolist() == ids
    else:
        with pytest.raises(btr.PackingFileError, match="distinct"):
            make()


def test_given_body_supports_of_single_particles_are_kept(tmp_path):
    # single particles whose given body supports are not those their supports
    # imply (the order of the two contacts of disk 1): the file keeps them
    positions = np.array([[0.0, 1.0], [1.0, 1.0 + 3.0 ** 0.5]])
    supports = np.array([[-2, -1], [-2, 0]])
    given = np.array([[[0, -2], [-1, -1]], [[1, 0], [1, -2]]])
    packing = btr.Packing(positions, np.ones(2), supports, {"container": {"kind": "open"}},
                          body_supports=given)
    packing.save(tmp_path / "p.npz")
    with np.load(tmp_path / "p.npz", allow_pickle=False) as data:
        assert {"bodies", "body_supports"} <= set(data.files) and "clusters" not in data.files
    again = btr.load(tmp_path / "p.npz")
    assert again.all_single and np.array_equal(again.body_supports, given)
    # the implied ones are left out
    implied = btr.Packing(positions, np.ones(2), supports, {"container": {"kind": "open"}})
    assert implied.body_supports.tolist() == [[[0, -2], [-1, -1]], [[1, -2], [1, 0]]]
    implied.save(tmp_path / "q.npz")
    with np.load(tmp_path / "q.npz", allow_pickle=False) as data:
        assert "bodies" not in data.files and "body_supports" not in data.files
