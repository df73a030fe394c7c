"""The powder's per-cycle record computed in chunks (memory): the same
numbers to the last bit as the whole-array computations, and small powder
runs whose packings are pinned by a hash."""
import hashlib
import json
import platform

import numpy as np
import pytest

import btr
from btr.analysis import surface as surface_module
from btr.analysis import packing_fraction as fraction_module
from btr.analysis.geometry import disk_rectangle_area
from btr.analysis.packing_fraction import PackingFraction, window_fraction
from btr.analysis.surface import SurfaceHeight
from btr.analysis.windows import bulk_window
from btr.applications.powder import Powder, cycle_record


@pytest.fixture(scope="module")
def packings():
    flat = btr.Simulation(btr.Box(60.0), seed=3).deposit(900, btr.Uniform(0.9, 1.1)).packing
    periodic = btr.Simulation(btr.PeriodicBox(40.0), seed=4).deposit(
        700, btr.Uniform(0.5, 1.5)).packing
    spheres = btr.Simulation(btr.Box(12.0, 10.0), seed=5, dim=3).deposit(
        400, btr.Uniform(0.8, 1.2)).packing
    return {"box": flat, "periodic": periodic, "box3d": spheres}


def _whole_heights(packing, width):
    """The strip heights of SurfaceHeight as one fmax.at over every particle."""
    top = packing.positions[:, -1] + packing.radii
    extent = packing.container.lateral_extent(packing.dim)
    index = []
    shape = []
    for axis, (lo, hi) in enumerate(extent):
        count = max(1, int(np.ceil((hi - lo) / width)))
        index.append(np.clip(((packing.positions[:, axis] - lo) / width).astype(np.int64),
                             0, count - 1))
        shape.append(count)
    heights = np.full(tuple(shape), np.nan)
    np.fmax.at(heights, tuple(index), top)
    return heights if packing.dim == 3 else heights.ravel()


@pytest.mark.parametrize("name", ["box", "periodic", "box3d"])
@pytest.mark.parametrize("chunk", [7, 64, 1 << 16])
def test_chunked_strip_heights_are_those_of_the_whole_packing(packings, name, chunk,
                                                              monkeypatch):
    packing = packings[name]
    monkeypatch.setattr(surface_module, "_CHUNK", chunk)
    surface = SurfaceHeight().compute(packing)
    expected = _whole_heights(packing, 2.0 * float(packing.radii.max()))
    assert surface.heights.shape == expected.shape
    assert np.array_equal(surface.heights, expected, equal_nan=True)
    assert surface.mean_height == float(np.nanmean(expected))


@pytest.mark.parametrize("name", ["box", "periodic"])
@pytest.mark.parametrize("chunk", [5, 64, 1 << 16])
def test_the_window_fraction_is_the_whole_array_sum_to_the_last_bit(packings, name, chunk,
                                                                    monkeypatch):
    packing = packings[name]
    window = bulk_window(packing, 2.0)
    assert window is not None
    x0, x1, y0, y1 = window
    positions, radii = fraction_module._with_periodic_images(packing)
    expected = float(disk_rectangle_area(positions, radii, x0, x1, y0, y1).sum()
                     / ((x1 - x0) * (y1 - y0)))
    monkeypatch.setattr(fraction_module, "_CHUNK", chunk)
    assert window_fraction(packing, window) == expected
    assert PackingFraction(window=window).compute(packing).fraction == expected


def test_the_window_fraction_in_3d_is_the_packing_fraction(packings):
    packing = packings["box3d"]
    window = (2.0, 10.0, 2.0, 8.0, 2.0, 6.0)
    assert window_fraction(packing, window) == \
        PackingFraction(window=window).compute(packing).fraction


def test_the_cycle_record_is_that_of_the_whole_array_analyses(packings, monkeypatch):
    packing = packings["box"]
    monkeypatch.setattr(surface_module, "_CHUNK", 11)
    monkeypatch.setattr(fraction_module, "_CHUNK", 13)
    record = cycle_record(packing, 4, np.array([3, 3, 5]), 1.5)
    heights = _whole_heights(packing, 2.0 * float(packing.radii.max()))
    assert record["mean_height"] == float(np.nanmean(heights))
    window = bulk_window(packing, 5.0)
    x0, x1, y0, y1 = window
    area = disk_rectangle_area(packing.positions, packing.radii, x0, x1, y0, y1).sum()
    assert record["packing_fraction_bulk"] == float(area / ((x1 - x0) * (y1 - y0)))
    assert record["fragment_sizes"] == {"3": 2, "5": 1}
    assert record["n_fragments"] == 3


def _digest(powder):
    packing = powder.simulation.packing
    arrays = hashlib.sha256()
    for array in (packing.positions, packing.radii, packing.supports, packing.bodies,
                  packing.body_supports, packing.surface):
        arrays.update(np.ascontiguousarray(array).tobytes())
    rows = [{key: value for key, value in row.items() if key != "seconds"}
            for row in powder.table]
    table = hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()[:16]
    return arrays.hexdigest()[:16], table


#: (arrays, table) hashes of small powder runs, pinned when one-particle
#: fragments went to the single-particle engines (bit for bit the engines'
#: packings, where the cluster kernels agreed only within 1e-11): the speed
#: and memory work of the powder (chunked record, compact old state) gives
#: the same hashes on that code, so it must not change a bit of them. Pinned
#: on x86-64 (the floating-point results of the kernels and of NumPy's
#: transcendental functions can differ on other processors).
PINNED = {
    "2d chains": ("f4ad3d6064fe3bd8", "26239fffb45ff902"),
    "2d singles": ("5223640667853d9f", "23d6b02bde1c1f98"),
    "3d chains": ("5471d4cc9841d992", "ce20bad9eb6337b5"),
}
RUNS = {
    "2d chains": (dict(n=6000, width=240.0, block=5.0, initial_cluster=3, seed=3), 3),
    "2d singles": (dict(n=4000, width=200.0, block=5.0, initial_cluster=1, seed=4), 3),
    "3d chains": (dict(n=3000, width=40.0, dim=3, block=4.0, initial_cluster=3, seed=5), 2),
}


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"),
                    reason="the pinned hashes are of x86-64 floating point")
@pytest.mark.parametrize("name", sorted(PINNED))
def test_small_powders_are_bit_for_bit_those_of_before(name):
    options, cycles = RUNS[name]
    assert _digest(Powder(**options).run(cycles)) == PINNED[name]


def test_a_failed_cycle_leaves_the_state_as_it_was():
    from btr.applications.powder import PowderCycle
    from btr.errors import DepositionError

    powder = Powder(900, 60.0, block=5.0, initial_cluster=3, seed=6).run(0)
    before = powder.simulation.state
    arrays = {name: np.array(getattr(before, name))
              for name in ("positions", "radii", "supports", "bodies", "body_supports",
                           "surface")}
    with pytest.raises(DepositionError):
        powder.simulation.apply(PowderCycle(powder.block_length, max_events=1))
    after = powder.simulation.state
    assert after.n == 900
    for name, array in arrays.items():
        restored = getattr(after, name)
        assert restored.dtype == array.dtype and np.array_equal(restored, array), name
    assert len(powder.simulation.operations) == 1


def test_a_failed_cycle_without_restore_leaves_the_simulation_empty():
    # what btr powder runs (it stops on the error): no old state is kept
    from btr.applications.powder import PowderCycle
    from btr.errors import DepositionError

    for options in (dict(n=900, width=60.0, block=5.0), dict(n=900, width=20.0, dim=3,
                                                              block=3.0)):
        powder = Powder(initial_cluster=3, seed=6, **options).run(0)
        with pytest.raises(DepositionError):
            powder.simulation.apply(PowderCycle(powder.block_length, max_events=1,
                                                restore=False))
        assert powder.simulation.state.n == 0
        assert len(powder.simulation.operations) == 1


def test_restore_is_not_recorded_and_changes_no_packing():
    runs = [Powder(3000, 40.0, dim=3, block=4.0, initial_cluster=3, seed=5).run(
        2, restore=restore) for restore in (True, False)]
    assert _digest(runs[0]) == _digest(runs[1])
    operations = [op.to_dict() for op in runs[1].simulation.operations]
    assert all("restore" not in op for op in operations)
