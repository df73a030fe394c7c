"""The 3D kernel's two steps: a path computed against the packing as it
stands (reading it only), and fixing the sphere. With ``fix=False`` the
kernel computes the rests of a batch against the same packing: each must be
where that sphere alone would come to rest on it."""
import numpy as np

import btr
from btr.backend import codes, deposit3d
from btr.backend.paths import PathBuffer
from btr.engine.engine3d import Engine3D


def _engine(base, radii, container):
    """An engine over ``base`` with room for the spheres of ``radii``."""
    total = radii.shape[0]
    positions = np.zeros((total, 3))
    positions[:base.n] = base.positions
    supports = np.full((total, 3), codes.NONE, dtype=np.int64)
    supports[:base.n] = base.supports
    return Engine3D(container, positions, radii, supports, base.n, float(radii.max()),
                    np.uint64(11))


def _trace(engine, insert_xy, fix, rests):
    spheres, grid, bounds = engine.spheres, engine.grid, engine.bounds
    scratch = deposit3d.scratch_arrays(4096)
    paths = PathBuffer(np.zeros((0, 3)), np.zeros((0, 4), dtype=np.int64),
                       np.zeros(3, dtype=np.int64))
    first = engine.n_fixed
    return deposit3d.trace(first, first + insert_xy.shape[0], fix, insert_xy, np.empty(0), first,
                           engine.rmax, *spheres, *grid, *bounds, np.uint64(1), 100_000, *scratch,
                           *paths, np.zeros(3, dtype=np.int64), rests)


def test_deposit3d_trace_without_fixing_gives_each_rest_on_the_unchanged_packing():
    container = btr.PeriodicBox(8.0)
    sim = btr.Simulation(container, seed=4, dim=3)
    sim.deposit(400, btr.Uniform(0.4, 0.6))
    base = sim.packing
    rng = np.random.default_rng(2)
    batch = 12
    radii = np.concatenate([base.radii, rng.uniform(0.4, 0.6, batch)])
    insert_xy = rng.uniform(0.0, 8.0, (batch, 2))
    engine = _engine(base, radii, container.for_dim(3))
    rests = np.zeros((batch, 6))
    status, particle, _ = _trace(engine, insert_xy, False, rests)
    assert (status, particle) == (codes.OK, base.n + batch)
    assert engine.spheres.positions[base.n:].max() == 0.0  # nothing was fixed
    for k in range(batch):
        # the same sphere alone onto the same packing, fixed
        alone = _engine(base, np.concatenate([base.radii, radii[base.n + k:base.n + k + 1]]),
                        container.for_dim(3))
        status, _, _ = _trace(alone, insert_xy[k:k + 1], True, np.zeros((0, 6)))
        assert status == codes.OK
        np.testing.assert_array_equal(rests[k, :3], alone.spheres.positions[base.n])
        np.testing.assert_array_equal(rests[k, 3:], alone.spheres.supports[base.n])


def test_deposit3d_trace_with_fixing_is_the_sequential_deposit():
    container = btr.Box(6.0)
    sim = btr.Simulation(container, seed=8, dim=3)
    sim.deposit(300, btr.Monodisperse(0.5))
    base = sim.packing
    rng = np.random.default_rng(3)
    batch = 40
    radii = np.concatenate([base.radii, np.full(batch, 0.5)])
    insert_xy = rng.uniform(0.5, 5.5, (batch, 2))
    sequential = _engine(base, radii, container.for_dim(3))
    sequential.run(insert_xy, base.n, base.n + batch, 100_000)
    traced = _engine(base, radii, container.for_dim(3))
    status, _, _ = _trace(traced, insert_xy, True, np.zeros((0, 6)))
    assert status == codes.OK
    np.testing.assert_array_equal(traced.spheres.positions, sequential.positions)
    np.testing.assert_array_equal(traced.spheres.supports, sequential.supports)
    # the batch without fixing: only its first sphere sees the same packing
    rests = np.zeros((batch, 6))
    _trace(_engine(base, radii, container.for_dim(3)), insert_xy, False, rests)
    np.testing.assert_array_equal(rests[0, :3], sequential.positions[base.n])
    assert not np.array_equal(rests[:, :3], sequential.positions[base.n:])
