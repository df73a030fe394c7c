"""Helpers of the 2D kernel's trace tests (boxes and drums): an engine over an
existing packing with room for a batch, and one call of ``deposit2d.trace``
on it."""
import numpy as np

from btr.backend import codes, deposit2d
from btr.backend.paths import PathBuffer
from btr.engine.engine2d import Engine2D


def engine_onto(base, radii, container):
    """An Engine2D whose first ``base.n`` particles are ``base``'s, with room
    for the rest of ``radii``."""
    total = radii.shape[0]
    positions = np.zeros((total, 2))
    positions[:base.n] = base.positions
    supports = np.full((total, 2), codes.NONE, dtype=np.int64)
    supports[:base.n] = base.supports
    return Engine2D(container, positions, radii, supports, base.n, float(radii[base.n:].min()),
                    float(radii.max()), np.uint64(3))


def trace(engine, insert_x, fix, rests):
    """``deposit2d.trace`` of the particles after the engine's fixed ones, from
    ``insert_x``; with ``fix=False`` their rests go to ``rests``."""
    state, coverage, grid = engine._state()
    paths = PathBuffer(engine.path_xyz, engine.path_info, engine.path_count)
    first = engine.n_fixed
    return deposit2d.trace(first, first + insert_x.shape[0], fix, insert_x, np.empty(0), first,
                           *state, *coverage, *grid, *engine._columns(), engine.bounds.table,
                           float(engine.bounds.periods[0]), engine.rmax, engine.seed, 100_000,
                           *deposit2d.make_scratch(engine.col_ids.shape[1]), *paths,
                           np.zeros(3, dtype=np.int64), rests)


def rests_without_fixing(base, radii, insert_x, container):
    """Trace a batch onto ``base`` without fixing, and check each rest against
    that particle deposited alone on the unchanged packing (position and
    supports, bitwise). Returns ``(rests (K, 4), the engine after depositing
    the batch in sequence)``."""
    batch = insert_x.shape[0]
    rests = np.zeros((batch, 4))
    engine = engine_onto(base, radii, container)
    status, particle, _ = trace(engine, insert_x, False, rests)
    assert (status, particle) == (codes.OK, base.n + batch)
    assert np.all(engine.positions[base.n:] == 0.0)  # nothing was fixed
    for k in range(batch):
        alone = engine_onto(base, np.concatenate([base.radii, radii[base.n + k:base.n + k + 1]]),
                            container)
        status, _, _ = trace(alone, insert_x[k:k + 1], True, np.zeros((0, 4)))
        assert status == codes.OK
        np.testing.assert_array_equal(rests[k, :2], alone.positions[base.n])
        np.testing.assert_array_equal(rests[k, 2:], alone.supports[base.n])
    # fixing them one after the other is the engine's sequential deposit
    sequential = engine_onto(base, radii, container)
    sequential.run(insert_x, base.n, base.n + batch, 100_000)
    np.testing.assert_array_equal(rests[0, :2], sequential.positions[base.n])
    return rests, sequential
