"""The 2D kernel's two steps, as in 3D: a path computed against the packing
as it stands, and fixing the disk; with ``fix=False`` the rests of a batch
against the same packing."""
import numpy as np
from trace2d import rests_without_fixing

import btr


def test_deposit2d_trace_without_fixing_gives_each_rest_on_the_unchanged_packing():
    container = btr.Box(40.0)
    sim = btr.Simulation(container, seed=5)
    sim.deposit(600, btr.Uniform(0.4, 0.6))
    base = sim.packing
    rng = np.random.default_rng(4)
    batch = 10
    radii = np.concatenate([base.radii, rng.uniform(0.4, 0.6, batch)])
    insert_x = rng.uniform(1.0, 39.0, batch)
    rests, sequential = rests_without_fixing(base, radii, insert_x, container)
    assert not np.array_equal(rests[:, :2], sequential.positions[base.n:])
