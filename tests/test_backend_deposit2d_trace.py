"""The 2D kernel's two steps, as in 3D: a path computed against the packing
as it stands, and fixing the disk; with ``fix=False`` the rests of a batch
against the same packing."""
import numpy as np
from trace2d import engine_onto, trace

import btr
from btr.backend import codes


def test_deposit2d_trace_without_fixing_gives_each_rest_on_the_unchanged_packing():
    container = btr.Box(40.0)
    sim = btr.Simulation(container, seed=5)
    sim.deposit(600, btr.Uniform(0.4, 0.6))
    base = sim.packing
    rng = np.random.default_rng(4)
    batch = 10
    radii = np.concatenate([base.radii, rng.uniform(0.4, 0.6, batch)])
    insert_x = rng.uniform(1.0, 39.0, batch)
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
    assert not np.array_equal(rests[:, :2], sequential.positions[base.n:])
