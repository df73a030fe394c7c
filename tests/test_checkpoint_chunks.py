"""Checkpoints in the library: a deposit run in chunks is the deposit in one
piece; a deposit stopped after any chunk and resumed from its checkpoint file
gives bitwise the arrays of the run uninterrupted (2D, 3D, heaps with the
engine frame away from the origin, a second deposit onto a first)."""
import numpy as np
import pytest

import btr
from btr.checkpoint import Chunks, load_checkpoint, resume, simulation_from, write
from btr.engine.operations import Deposit
from btr.errors import ConfigurationError, PackingFileError

ARRAYS = ("positions", "radii", "supports", "surface", "bodies", "body_supports", "ids")
EQ1 = btr.EqualMassPerRadius(0.5, 1.0)


class Killed(Exception):
    """Stands for the process dying right after a checkpoint."""


class KilledAfter(Chunks):
    """Chunks of a fixed size that stop the run after the ``writes``-th checkpoint."""

    def __init__(self, path, chunk, writes):
        super().__init__(path, every=0.0)
        self.fixed_chunk, self.writes = chunk, writes

    def size(self):
        super().size()
        return self.fixed_chunk

    def done(self, engine, first, stop):
        super().done(engine, first, stop)
        if self.written == self.writes:
            raise Killed


def assert_same(expected, actual):
    for name in ARRAYS:
        assert np.array_equal(getattr(expected, name), getattr(actual, name)), name
    assert expected.meta == actual.meta


CASES = [
    pytest.param(btr.Box(30.0), 2, EQ1, None, 2500, 0, id="box2d"),
    pytest.param(btr.OpenFloor(), 2, EQ1, btr.PointSource(3.3), 2000, 0, id="heap2d-shifted"),
    pytest.param(btr.PeriodicBox(25.0), 2, btr.Monodisperse(0.5), None, 2000, 300,
                 id="periodic2d-second-deposit"),
    pytest.param(btr.Box(8.0), 3, EQ1, None, 700, 0, id="box3d"),
    pytest.param(btr.OpenFloor(), 3, EQ1, btr.PointSource(1.7, 0.3), 600, 200,
                 id="heap3d-shifted-second-deposit"),
]


def simulation(container, dim, sizes, source, before):
    sim = btr.Simulation(container, seed=5, dim=dim)
    if before:
        sim.deposit(before, sizes, source)
    return sim


@pytest.mark.parametrize("container, dim, sizes, source, n, before", CASES)
def test_stopped_and_resumed_is_bitwise_the_run_in_one_piece(
        tmp_path, container, dim, sizes, source, n, before):
    expected = simulation(container, dim, sizes, source, before).deposit(n, sizes, source)
    path = tmp_path / "run.ckpt.npz"
    generator = np.random.default_rng(n)
    chunk = 97
    for writes in sorted({1, int(generator.integers(2, n // chunk)), n // chunk - 1}):
        sim = simulation(container, dim, sizes, source, before)
        with pytest.raises(Killed):
            sim.apply(Deposit(n, sizes, source, chunks=KilledAfter(path, chunk, writes)))
        checkpoint, entry = load_checkpoint(path)
        assert entry["done"] == writes * chunk and entry["first"] == before
        assert checkpoint.n == before + writes * chunk
        assert_same(expected.packing, resume(path).packing)


def test_chunks_of_any_size_are_the_run_in_one_piece():
    expected = btr.Simulation(btr.Box(20.0), seed=2).deposit(1500, EQ1).packing
    for chunk in (1, 16, 1499):
        sim = btr.Simulation(btr.Box(20.0), seed=2)
        chunks = KilledAfter(None, chunk, writes=-1)
        sim.apply(Deposit(1500, EQ1, chunks=chunks))
        assert_same(expected, sim.packing)


def test_resumed_run_keeps_writing_checkpoints(tmp_path):
    path = tmp_path / "run.ckpt.npz"
    expected = btr.Simulation(btr.Box(20.0), seed=3).deposit(1200, EQ1).packing
    sim = btr.Simulation(btr.Box(20.0), seed=3)
    with pytest.raises(Killed):
        sim.apply(Deposit(1200, EQ1, chunks=KilledAfter(path, 100, 2)))
    again = resume(path, application={"command": "test"}, every=0.0)
    assert_same(expected, again.packing)
    # the resumed run wrote checkpoints of its own, later than the first
    _, entry = load_checkpoint(path)
    assert entry["done"] > 200 and entry["application"] == {"command": "test"}


def test_checkpoint_between_operations_gives_the_state(tmp_path):
    path = tmp_path / "between.npz"
    sim = btr.Simulation(btr.Box(20.0), seed=3).deposit(500, EQ1)
    write(path, sim)
    again = resume(path)
    assert_same(sim.packing, again.packing)
    # further operations draw what they would have drawn in the first run
    assert_same(sim.deposit(300, EQ1).packing, again.deposit(300, EQ1).packing)


def test_simulation_from_a_drum_packing_continues_bitwise():
    from btr.applications.drum import DrumRotation, RotatingDrum

    drum = RotatingDrum(300, btr.Monodisperse(0.5), fill=0.5, seed=2).run(2)
    again = simulation_from(drum.simulation.packing)
    drum.run(2)
    again.apply(DrumRotation(1, first_step=2)).apply(DrumRotation(1, first_step=3))
    assert_same(drum.simulation.packing, again.packing)


def test_a_plain_packing_or_a_truncated_file_is_not_a_checkpoint(tmp_path):
    plain = tmp_path / "plain.npz"
    btr.Simulation(btr.Box(10.0), seed=1).deposit(50, EQ1).packing.save(plain)
    with pytest.raises(PackingFileError, match="not a btr checkpoint"):
        load_checkpoint(plain)
    path = tmp_path / "run.ckpt.npz"
    with pytest.raises(Killed):
        btr.Simulation(btr.Box(20.0), seed=3).apply(
            Deposit(800, EQ1, chunks=KilledAfter(path, 100, 1)))
    data = path.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(PackingFileError):
        resume(cut)


def test_damaged_progress_is_refused(tmp_path):
    path = tmp_path / "run.ckpt.npz"
    with pytest.raises(Killed):
        btr.Simulation(btr.Box(20.0), seed=3).apply(
            Deposit(800, EQ1, chunks=KilledAfter(path, 100, 2)))
    checkpoint, _ = load_checkpoint(path)
    for change in ({"done": 150}, {"n": 90}, {"frame_origin": [1.0]}):
        meta = checkpoint.meta
        meta["checkpoint"].update(change)
        damaged = tmp_path / "damaged.npz"
        btr.Packing(checkpoint.positions, checkpoint.radii, checkpoint.supports, meta,
                    checkpoint.surface).save(damaged)
        with pytest.raises(ConfigurationError):
            resume(damaged)


def test_clusters_and_recorded_paths_are_refused():
    sim = btr.Simulation(btr.Box(20.0), seed=3)
    with pytest.raises(ConfigurationError, match="checkpoints are not available"):
        sim.apply(Deposit(10, EQ1, record_paths=100, chunks=Chunks(None)))


