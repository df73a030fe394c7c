"""The independent validator catches planted defects."""
import numpy as np
import pytest

import btr
from btr.packing import Packing


def planted(packing, positions=None, radii=None, container=None):
    meta = packing.meta
    if container is not None:
        meta["container"] = container.to_dict()
    return Packing(packing.positions if positions is None else positions,
                   packing.radii if radii is None else radii, packing.supports, meta)


@pytest.fixture(scope="module")
def bed():
    return btr.Simulation(btr.Box(30.0), seed=3).deposit(600, btr.Uniform(0.5, 1.0)).packing


def test_valid_packings_pass(bed, small_heap, crystal_heap):
    for packing in (bed, small_heap, crystal_heap):
        report = btr.validate(packing)
        assert report.ok, report.lines()
        assert report.max_overlap < 1e-10


def test_overlap_is_caught(bed):
    positions = np.array(bed.positions)
    i = 400
    j = int(np.argmin(np.linalg.norm(positions[:400] - positions[i], axis=1)))
    positions[i] = positions[j] + [0.3, 0.2]
    report = btr.validate(planted(bed, positions))
    assert not report.ok and report.counts["overlap"] >= 1
    assert any(sorted(p["particles"]) == sorted([i, j]) for p in report.problems
               if p["kind"] == "overlap")


def test_lifted_particle_is_unsupported(bed):
    positions = np.array(bed.positions)
    top = int(np.argmax(positions[:, 1]))
    positions[top, 1] += 5.0
    report = btr.validate(planted(bed, positions))
    assert report.counts["unsupported"] >= 1
    assert {"kind": "unsupported", "particle": top} in report.problems


def test_particle_resting_on_one_side_only_is_unsupported():
    # a disk touching a single disk off its top is not stable
    positions = np.array([[0.0, 1.0], [1.2, 1.0 + np.sqrt(4 - 1.2 ** 2)]])
    packing = Packing(positions, np.ones(2), np.full((2, 2), -1), {"container": {"kind": "open"}})
    report = btr.validate(packing)
    assert report.counts["unsupported"] == 1
    # ... but is supported once a disk on the other side holds it
    positions = np.vstack([positions[:1], [[2.4, 1.0]], positions[1:]])
    positions[2] = [1.2, 1.0 + np.sqrt(4 - 1.2 ** 2)]
    ok = Packing(positions, np.ones(3), np.full((3, 2), -1), {"container": {"kind": "open"}})
    assert btr.validate(ok).ok


def test_support_deposited_later_does_not_count(bed):
    # reverse the order: supports would come after the particles they hold
    order = np.argsort(-bed.positions[:, 1])
    report = btr.validate(planted(bed, bed.positions[order], bed.radii[order]))
    assert report.counts["unsupported"] > 100


def test_removed_support_is_caught(bed):
    keep = np.ones(bed.n, dtype=bool)
    holder = int(bed.supports[500][0])
    assert holder >= 0
    keep[holder] = False
    meta = bed.meta
    thinned = Packing(bed.positions[keep], bed.radii[keep], bed.supports[keep], meta)
    assert btr.validate(thinned).counts["unsupported"] >= 1


def test_below_floor_and_through_wall(bed):
    positions = np.array(bed.positions)
    positions[0, 1] = 0.2 * bed.radii[0]
    positions[1, 0] = 29.9
    report = btr.validate(planted(bed, positions))
    assert report.counts["below_floor"] >= 1
    assert report.counts["through_wall"] >= 1


def test_outside_the_periodic_cell():
    p = btr.Simulation(btr.PeriodicBox(20.0), seed=1).deposit(100, btr.Monodisperse(1.0)).packing
    positions = np.array(p.positions)
    positions[5, 0] = 25.0
    report = btr.validate(planted(p, positions))
    assert report.counts["outside_cell"] == 1


def test_periodic_overlap_across_the_boundary():
    positions = np.array([[0.5, 1.0], [19.8, 1.0]])
    packing = Packing(positions, np.ones(2), np.full((2, 2), -1),
                      {"container": {"kind": "periodic", "width": 20.0}})
    assert btr.validate(packing).counts["overlap"] == 1


def test_report_json_and_lines(bed):
    positions = np.array(bed.positions)
    positions[10] = positions[11]
    report = btr.validate(planted(bed, positions))
    data = report.to_dict()
    assert data["ok"] is False and data["counts"]["overlap"] >= 1
    assert report.lines()[0].startswith("INVALID")
