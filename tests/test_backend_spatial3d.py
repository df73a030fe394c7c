"""The hashed cell grid of the 3D engine, and the independence of the
deposition from the order in which the grid is walked."""
import numpy as np
import pytest

import btr
from btr.backend import codes
from btr.backend.spatial3d import box_candidates, column_key, grid_build, grid_insert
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


CASES = {
    # equal spheres from a point source: close-packed, many exact contacts
    "heap": (btr.OpenFloor(), btr.Monodisperse(0.5), btr.PointSource(0.0, 0.0)),
    "periodic": (btr.PeriodicBox(6.0, 5.0), btr.Monodisperse(0.5), None),
    "walls": (btr.Box(5.0, 4.0), btr.Discrete([0.3, 0.5], [0.5, 0.5]), None),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_spatial3d_deposit_does_not_depend_on_the_grid(case):
    # other cell sides, a tiny hash table (merged chains), a shuffled filling
    # order and a candidate buffer too small (restarts) change which spheres a
    # search visits and in what order: the searches are supersets and ties go
    # by id, so the bits must be the same
    container, sizes, source = CASES[case]
    sim = btr.Simulation(container, seed=11, dim=3)
    sim.deposit(1200, sizes, source)
    old = sim.packing
    first, total = 1200, 1600
    more = btr.Simulation(container, seed=12, dim=3)
    more.deposit(total, sizes, source)  # radii and insertion points for the new ones
    radii = np.concatenate([old.radii, more.packing.radii[first:]])
    rmax = float(radii.max())
    insert_xy = np.ascontiguousarray(more.packing.positions[first:, :2])

    def continued(side=None, table=None, order=None, buffer=None):
        positions = np.zeros((total, 3))
        positions[:first] = old.positions
        supports = np.full((total, 3), codes.NONE, dtype=np.int64)
        supports[:first] = old.supports
        engine = Engine3D(container, positions, radii, supports, first, rmax, np.uint64(5))
        grid = engine.grid
        cell, ncx, ncy, head, top = grid.cell, grid.ncx, grid.ncy, grid.head, grid.top
        if side is not None:
            cell[:] = side
            if ncx:
                ncx = int(container.width // side)
                ncy = int(container.depth // side)
                cell[0] = container.width / ncx
                cell[1] = container.depth / ncy
        if table is not None:
            head = np.full(table, -1, dtype=np.int32)
            top = np.full(table, -1, dtype=np.int32)
        if buffer is not None:
            engine.buffer_capacity = buffer
        head[:] = -1
        top[:] = -1
        engine.grid = grid._replace(head=head, top=top, cell=cell, ncx=ncx, ncy=ncy)
        for k in (range(first) if order is None else order):
            grid_insert(k, positions, head, grid.links, top, cell, ncx, ncy)
        engine.run(insert_xy, first, total, 10_000)
        return positions, supports, engine

    reference = continued()
    variants = [continued(side=2.5 * rmax), continued(side=3.1 * rmax, table=64),
                continued(order=np.random.default_rng(0).permutation(first)),
                continued(buffer=2)]
    assert variants[-1][2].buffer_capacity > 2  # the small buffer did overflow
    for positions, supports, _ in variants:
        assert np.array_equal(reference[0], positions)
        assert np.array_equal(reference[1], supports)
    packing = btr.Packing(reference[0], radii, reference[1], old.meta)
    assert validate(packing).ok


def _gaps(xyzr, k, radius, box, origin, periods, scale=1.0 + 1e-9):
    """Per-axis distances of sphere k (minimum image) to the box, and its reach."""
    gaps = []
    for axis in range(3):
        q = xyzr[k, axis] - origin[axis]
        if axis < 2 and periods[axis] > 0:
            q -= periods[axis] * round(q / periods[axis])
        centre = 0.5 * (box[axis][0] + box[axis][1]) - origin[axis]
        half = 0.5 * (box[axis][1] - box[axis][0])
        gaps.append(max(0.0, abs(q - centre) - half))
    return np.array(gaps), (radius + xyzr[k, 3]) * scale


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("table", [64, 4096])
def test_spatial3d_box_candidates_hold_every_sphere_within_reach(periodic, table):
    rng = np.random.default_rng(7 + periodic)
    width = 12.0
    n = 900
    rmax = 0.6
    xyzr = np.empty((n, 4))
    xyzr[:, :2] = rng.uniform(0, width, size=(n, 2)) if periodic else \
        rng.uniform(-width / 2, width / 2, size=(n, 2))
    xyzr[:, 2] = rng.uniform(0, 9, size=n)
    xyzr[:, 3] = rng.uniform(0.1, rmax, size=n)
    side = 2 * rmax
    cell = np.full(3, side)
    ncx = ncy = 0
    periods = (0.0, 0.0)
    if periodic:
        ncx = ncy = int(width // side)
        cell[:2] = width / ncx
        periods = (width, width)
    head = np.full(table, -1, dtype=np.int32)
    top = np.full(table, -1, dtype=np.int32)
    links = np.full((n, 2), -1, dtype=np.int32)
    grid_build(xyzr[:, :3], n, head, links, top, cell, ncx, ncy)
    radius = 0.35
    reach_max = (radius + rmax) * (1.0 + 1e-9)
    for trial in range(40):
        lo = rng.uniform(0 if periodic else -width / 2, width / 2, size=3)
        lo[2] = rng.uniform(-1, 9)
        size = rng.uniform(0, 1.5, size=3) * (trial % 4 != 0)  # some boxes are points
        box = [(lo[a], lo[a] + size[a]) for a in range(3)]
        origin = lo + rng.uniform(0, 1, size=3) * size
        buf = np.empty(4 * n + 2, dtype=np.int64)
        m = box_candidates(head, links, top, xyzr, buf, radius, reach_max, 1.0 + 1e-9,
                           box[0][0], box[0][1], box[1][0], box[1][1], box[2][0], box[2][1],
                           origin[0], origin[1], origin[2], cell, ncx, ncy, *periods)
        found = set(buf[:m].tolist())  # merged chains may list a sphere twice
        gaps = [_gaps(xyzr, k, radius, box, origin, periods) for k in range(n)]
        # every sphere within its reach of the box (Euclidean), none beyond
        # its reach on an axis
        assert {k for k, (g, reach) in enumerate(gaps) if np.hypot.reduce(g) <= reach} <= found
        assert found <= {k for k, (g, reach) in enumerate(gaps) if g.max() <= reach}
        if len(buf[:m]) >= 2:  # a buffer that is too small is reported, not overrun
            small = np.empty(1, dtype=np.int64)
            assert box_candidates(head, links, top, xyzr, small, radius, reach_max,
                                  1.0 + 1e-9, box[0][0], box[0][1], box[1][0], box[1][1],
                                  box[2][0], box[2][1], origin[0], origin[1], origin[2],
                                  cell, ncx, ncy, *periods) == -1
