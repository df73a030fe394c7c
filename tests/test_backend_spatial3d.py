"""The hashed cell grid of the 3D engine, and the independence of the
deposition from the order in which the grid is walked."""
import numpy as np

import btr
from btr.backend import codes
from btr.backend.spatial3d import column_key, grid_build, grid_insert
from btr.engine.engine3d import Engine3D
from btr.validation import validate


def _grid(positions, side=2.0, size=1024):
    head = np.full(size, -1, dtype=np.int32)
    top = np.full(size, -1, dtype=np.int32)
    links = np.full((len(positions), 2), -1, dtype=np.int32)
    cell = np.full(3, side)
    return head, links, top, cell


def _chain(head, links, key):
    """Particles of one key, following the next links only."""
    out = []
    k = head[key]
    while k >= 0:
        out.append(int(k))
        k = links[k, 0]
    return out


def test_spatial3d_every_sphere_is_once_in_its_cells_chain_with_links_after_next():
    rng = np.random.default_rng(4)
    positions = rng.uniform([-9, -9, 0], [9, 9, 12], size=(700, 3))
    head, links, top, cell = _grid(positions)
    grid_build(positions, len(positions), head, links, top, cell, 0, 0)
    mask = head.shape[0] - 1
    seen = []
    for key in range(head.shape[0]):
        chain = _chain(head, links, key)
        seen += chain
        for k in chain:  # each in the chain of its own key
            ix, iy, iz = np.floor(positions[k] / cell).astype(np.int64)
            assert (int(column_key(ix, iy)) + iz) & mask == key
    assert sorted(seen) == list(range(len(positions)))
    for k in range(len(positions)):  # the second link is the next one's next
        following = links[k, 0]
        assert links[k, 1] == (links[following, 0] if following >= 0 else -1)
    for k in range(len(positions)):  # the column top bounds every level
        ix, iy, iz = np.floor(positions[k] / cell).astype(np.int64)
        assert top[int(column_key(ix, iy)) & (top.shape[0] - 1)] >= iz


def test_spatial3d_insertion_in_front_keeps_the_others_links():
    positions = np.array([[0.5, 0.5, 0.5], [0.6, 0.4, 0.7], [0.2, 0.9, 1.1], [1.5, 1.5, 1.5]])
    head, links, top, cell = _grid(positions)
    for k in range(4):
        before = links[:k].copy()
        grid_insert(k, positions, head, links, top, cell, 0, 0)
        assert np.array_equal(links[:k], before)
    key = (int(column_key(0, 0)) + 0) & (head.shape[0] - 1)
    assert _chain(head, links, key) == [3, 2, 1, 0]  # one cell: newest first
    assert links[3].tolist() == [2, 1] and links[1].tolist() == [0, -1]


def test_spatial3d_deposit_does_not_depend_on_the_grid():
    # other cell sides, a tiny hash table (merged chains) and a shuffled
    # filling order change which spheres a search visits and in what order:
    # the searches are supersets and ties go by id, so the bits are the same
    # (equal spheres from a point source: close-packed, many exact contacts)
    sim = btr.Simulation(btr.OpenFloor(), seed=11, dim=3)
    sim.deposit(1500, btr.Monodisperse(0.5))
    old = sim.packing
    new, total = 600, 2100

    def continued(side=None, table=None, order=None):
        positions = np.zeros((total, 3))
        positions[:1500] = old.positions
        supports = np.full((total, 3), codes.NONE, dtype=np.int64)
        supports[:1500] = old.supports
        radii = np.full(total, 0.5)
        engine = Engine3D(btr.OpenFloor(), positions, radii, supports, 1500, 0.5,
                          np.uint64(5))
        if side is not None:
            engine.cell[:] = side
        if table is not None:
            engine.head = np.full(table, -1, dtype=np.int32)
            engine.top = np.full(table, -1, dtype=np.int32)
        engine.head[:] = -1
        engine.top[:] = -1
        for k in (range(1500) if order is None else order):
            grid_insert(k, positions, engine.head, engine.links, engine.top,
                        engine.cell, engine.ncx, engine.ncy)
        engine.run(np.zeros((new, 2)), 1500, total, 10_000)
        return positions, supports, radii

    reference = continued()
    variants = [continued(side=1.7), continued(side=3.1, table=64),
                continued(order=np.random.default_rng(0).permutation(1500))]
    for positions, supports, _ in variants:
        assert np.array_equal(reference[0], positions)
        assert np.array_equal(reference[1], supports)
    packing = btr.Packing(reference[0], reference[2], reference[1], old.meta)
    assert validate(packing).ok
