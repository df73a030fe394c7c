"""What the large runs rely on: insertion points drawn in chunks give the
packing of one draw, a packing of single particles keeps no body arrays,
and saving writes no second copy of the packing."""
import tracemalloc

import numpy as np
import pytest

import btr
from btr.engine import operations


@pytest.mark.parametrize("dim, container", [(2, btr.Box(200.0)), (2, btr.PeriodicBox(80.0)),
                                            (3, btr.PeriodicBox(12.0)), (3, btr.Box(10.0))])
def test_insertion_points_in_chunks_give_the_same_packing(monkeypatch, dim, container):
    def run():
        sim = btr.Simulation(container, seed=7, dim=dim)
        sim.deposit(2500 if dim == 2 else 1200, btr.EqualMassPerRadius(0.5, 1.0))
        sim.deposit(500, btr.Monodisperse(0.5))
        return sim.packing

    whole = run()
    monkeypatch.setattr(operations, "INSERTION_CHUNK", 333)
    chunked = run()
    assert np.array_equal(whole.positions, chunked.positions)
    assert np.array_equal(whole.supports, chunked.supports)


def test_deposit_keeps_no_body_arrays():
    sim = btr.Simulation(btr.Box(50.0), seed=1)
    sim.deposit(1000, btr.Monodisperse(0.5))
    packing = sim.packing
    assert packing.all_single and packing._bodies is None and packing._body_supports is None
    assert np.array_equal(packing.bodies, np.arange(1000)) and packing.n_bodies == 1000


def test_save_allocates_little_beyond_the_packing(tmp_path):
    sim = btr.Simulation(btr.Box(400.0), seed=2)
    sim.deposit(200_000, btr.Monodisperse(0.5))
    packing = sim.packing
    _ = packing.surface
    tracemalloc.start()
    try:
        packing.save(tmp_path / "p.npz")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # the packing itself holds 41 bytes a particle; its derived body arrays
    # (40 bytes a particle) are written in blocks of 65536 rows
    assert peak < 12 * 2 ** 20
    loaded = btr.load(tmp_path / "p.npz", mmap=True)
    assert np.array_equal(loaded.body_supports, packing.body_supports)


@pytest.mark.slow
def test_large_benchmark_runs_small(tmp_path):
    from btr.bench import format_large_table, run_large_benchmark

    lines = []
    result = run_large_benchmark(n2=3000, n3=0, directory=tmp_path, log=lines.append)
    runs = result["runs"]
    assert [run["sizes"] for run in runs] == ["equal", "eq1"]
    for run in runs:
        assert run["n"] == 3000 and run["valid"]
        # the interpreter alone is tens of MB: far more than 80 bytes for 3000 disks
        assert run["peak_bytes"] > 20e6 and not run["meets_target"]
        assert run["file_bytes"] > 3000 * 41 and run["deposit_seconds"] > 0
    table = format_large_table(result)
    assert "2D box, eq. (1) radii" in table and "MISSED" in table
    assert not list(tmp_path.iterdir())  # the packing files are removed
