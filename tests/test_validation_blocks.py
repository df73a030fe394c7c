"""The blockwise validation (cell grid, blocks of rows) gives the report of
the all-at-once one (k-d tree) on packings with planted defects."""
import numpy as np
import pytest

import btr
from btr.neighbors import CellGrid, contact_pairs
from btr.packing import Packing
from btr.validation import _validate_blocks, validate


def _packing(container, dim, n, seed, sizes):
    sim = btr.Simulation(container, seed=seed, dim=dim)
    sim.deposit(n, sizes)
    return sim.packing


def _planted(packing, seed, moves=25):
    """``packing`` with some particles moved by up to a radius (overlaps,
    unsupported particles, some through a wall or out of the cell)."""
    rng = np.random.default_rng(seed)
    positions = np.array(packing.positions)
    chosen = rng.choice(packing.n, size=moves, replace=False)
    positions[chosen] += rng.uniform(-1.0, 1.0, size=(moves, packing.dim)) \
        * packing.radii[chosen, None]
    return Packing(positions, packing.radii, packing.supports, packing.meta)


CASES = [
    (btr.Box(20.0), 2, 600, btr.EqualMassPerRadius(0.5, 1.0)),
    (btr.PeriodicBox(15.0), 2, 500, btr.Monodisperse(0.5)),
    (btr.OpenFloor(), 2, 300, btr.EqualMassPerRadius(0.5, 1.0)),
    (btr.PeriodicBox(6.0), 3, 400, btr.Monodisperse(0.5)),
    (btr.Box(6.0, 5.0), 3, 300, btr.EqualMassPerRadius(0.5, 1.0)),
]


def _report(report):
    out = report.to_dict()
    # overlaps of exactly equal amounts may be listed in another order
    out["problems"] = sorted(out["problems"], key=repr)
    return out


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("seed", [1, 2])
def test_blockwise_report_equals_all_at_once(case, seed):
    container, dim, n, sizes = CASES[case]
    packing = _planted(_packing(container, dim, n, seed, sizes), seed)
    whole = validate(packing, blockwise=False, max_reports=1000)
    assert not whole.ok
    assert _report(validate(packing, max_reports=1000)) == _report(whole)
    # small blocks: the contacts of a row with the rows of earlier blocks
    counts = {"overlap": 0, "below_floor": 0, "through_wall": 0, "outside_cell": 0,
              "unsupported": 0}
    problems = []

    def report(kind, indices, amounts=None):
        counts[kind] += len(indices)
        for position, index in enumerate(indices):
            problem = {"kind": kind, "particle": int(index)}
            if amounts is not None:
                problem["amount"] = float(amounts[position])
            problems.append(problem)

    small = _validate_blocks(packing, 1e-7, 1000, counts, problems, report, block_rows=37)
    assert _report(small) == _report(whole)


@pytest.mark.parametrize("case", range(len(CASES)))
def test_cell_grid_finds_the_k_d_tree_contacts(case):
    container, dim, n, sizes = CASES[case]
    packing = _planted(_packing(container, dim, n, 3, sizes), 3)
    i, j, dist, rsum, normal = contact_pairs(packing.positions, packing.radii,
                                             packing.container, 1e-7)
    order = np.lexsort((i, j))
    grid = CellGrid(packing.positions, packing.radii, packing.container, 1e-7)
    parts = [grid.earlier_contacts(start, min(start + 50, n)) for start in range(0, n, 50)]
    found = [np.concatenate([part[k] for part in parts]) for k in range(5)]
    for mine, theirs in zip(found, (i, j, dist, rsum, normal)):
        assert np.array_equal(mine, theirs[order])


def test_valid_packing_stays_valid_blockwise():
    packing = _packing(btr.Box(30.0), 2, 2000, 5, btr.EqualMassPerRadius(0.5, 1.0))
    assert validate(packing).ok and validate(packing, blockwise=False).ok
