"""The support test of btr.stability on constructed cases (ties included),
and validation per body: an earlier body is what a body rests on."""
import numpy as np
import pytest

import btr
from btr.packing import Packing
from btr.stability import (CONE_TOLERANCE, SLOPE_TOLERANCE, VERTICAL_TOLERANCE,
                           fixed_contacts, is_supported, supported)

S = np.sqrt(0.5)


@pytest.mark.parametrize("normals, expected", [
    ([[0.0, 1.0]], True),                       # exactly on top: balanced
    ([[VERTICAL_TOLERANCE, 1.0]], True),        # the vertical tolerance, reached exactly
    ([[2 * VERTICAL_TOLERANCE, 1.0]], False),   # beyond it: one side only
    ([[S, S]], False),                          # one side only
    ([[S, S], [-S, S]], True),                  # a groove
    ([[S, S], [0.6, 0.8]], False),              # two supports on the same side
    ([[1.0, 0.0], [-1.0, 0.0]], True),          # tie: level slopes sum to exactly 0
    ([[1.0, 0.0], [-1.0, -SLOPE_TOLERANCE]], True),       # tie at the tolerance
    ([[1.0, 0.0], [-1.0, -2 * SLOPE_TOLERANCE]], False),  # just beyond it
    ([[S, -S], [-S, S]], True),                 # tie: slopes -1 and 1 sum to 0
    ([[0.6, -0.8], [-S, S]], False),            # slopes -4/3 and 1
])
def test_2d_cases(normals, expected):
    assert is_supported(np.array(normals)) is expected


def test_the_floor_supports_without_any_contact():
    assert is_supported(np.zeros((0, 2)), on_floor=True)
    assert not is_supported(np.zeros((0, 2)))
    assert is_supported(np.array([[S, S]]), on_floor=True)
    assert is_supported(np.zeros((0, 3)), on_floor=True)


def _tilted(angle, azimuths):
    return np.array([[np.sin(angle) * np.cos(a), np.sin(angle) * np.sin(a), np.cos(angle)]
                     for a in azimuths])


@pytest.mark.parametrize("normals, expected", [
    ([[0.0, 0.0, 1.0]], True),
    ([[CONE_TOLERANCE, 0.0, 1.0]], True),        # the cone tolerance, reached exactly
    ([[2 * CONE_TOLERANCE, 0.0, 1.0]], False),
    (_tilted(0.5, [0.0, 2.1, 4.2]), True),       # a triangle around the vertical
    (_tilted(0.5, [0.0, 2.0, 2.2]), False),      # all on one side
    (_tilted(0.5, [0.0, np.pi]), True),          # a pair in a vertical plane (a crest)
    (_tilted(0.5, [0.0, np.pi - 1e-3]), False),  # a pair off the vertical plane
    (_tilted(np.pi / 2, [0.0, 2.1, 4.2]), False),  # horizontal normals hold nothing
])
def test_3d_cases(normals, expected):
    assert is_supported(np.array(normals)) is expected


def test_many_particles_at_once_and_the_row_of_each_contact():
    normals = np.array([[S, S], [-S, S], [S, S], [0.0, 1.0]])
    rows = np.array([0, 0, 1, 3])
    on_floor = np.array([False, False, True, False])
    assert supported(normals, rows, 4, on_floor).tolist() == [True, False, True, True]
    with pytest.raises(ValueError):
        supported(normals[:, :1], rows, 4)


def _dimer_on_two_disks(lift=0.0, bodies=None):
    """Disks on the floor at x = 0 and x = 4 (bodies 0 and 1) and a rigid
    dimer (1, h), (3, h) resting on them, one particle on each."""
    h = 1.0 + np.sqrt(3.0) + lift
    positions = np.array([[0.0, 1.0], [4.0, 1.0], [1.0, h], [3.0, h]])
    supports = np.array([[-2, -1], [-2, -1], [0, -1], [1, -1]])
    body_supports = None
    if bodies is not None:
        body_supports = np.array([[[0, -2], [-1, -1]], [[1, -2], [-1, -1]],
                                  [[2, 0], [3, 1]]])
    return Packing(positions, np.ones(4), supports, {"container": {"kind": "open"}},
                   bodies=bodies, body_supports=body_supports)


def test_a_rigid_dimer_is_held_by_the_contacts_of_both_its_particles():
    alone = btr.validate(_dimer_on_two_disks())
    # as single particles the left one of the dimer rests on one side only
    assert alone.counts["unsupported"] == 1
    assert {"kind": "unsupported", "particle": 2} in alone.problems
    report = btr.validate(_dimer_on_two_disks(bodies=[0, 1, 2, 2]))
    assert report.ok, report.lines()


def test_a_lifted_dimer_is_reported_as_one_body():
    report = btr.validate(_dimer_on_two_disks(lift=0.5, bodies=[0, 1, 2, 2]))
    assert report.counts["unsupported"] == 1
    assert {"kind": "unsupported", "particle": 2, "body": 2,
            "particles": [2, 3]} in report.problems
    assert "body 2 (particles 2..3) is not supported" in "\n".join(report.lines())


def test_contacts_inside_a_body_do_not_hold_it():
    # a vertical dimer above the floor: its upper particle sits exactly on
    # the lower one (balanced as single particles), but nothing holds the body
    positions = np.array([[0.0, 3.0], [0.0, 5.0]])
    single = Packing(positions, np.ones(2), np.full((2, 2), -1),
                     {"container": {"kind": "open"}})
    assert btr.validate(single).counts["unsupported"] == 1
    body = Packing(positions, np.ones(2), np.full((2, 2), -1),
                   {"container": {"kind": "open"}}, bodies=[0, 0])
    report = btr.validate(body)
    assert report.counts["unsupported"] == 1 and report.problems[0]["body"] == 0


def test_fixed_contacts_orient_normals_towards_the_later_body(small_heap):
    from btr.neighbors import contact_pairs

    positions, radii = small_heap.positions, small_heap.radii
    i, j, _, _, normal = contact_pairs(positions, radii, small_heap.container, 1e-7)
    normals, rows, on_floor = fixed_contacts(positions, radii, small_heap.bodies,
                                             small_heap.container, i, j, normal, 1e-7)
    # the same pairs given the other way round give the same contacts
    swapped, rows_swapped, _ = fixed_contacts(positions, radii, small_heap.bodies,
                                              small_heap.container, j, i, -normal, 1e-7)
    assert np.array_equal(rows, rows_swapped) and np.array_equal(normals, swapped)
    later, earlier = np.maximum(i, j), np.minimum(i, j)
    assert np.array_equal(rows[:i.size], later)
    delta = positions[later] - positions[earlier]
    assert np.allclose(normals[:i.size], delta / np.linalg.norm(delta, axis=1)[:, None])
    assert on_floor.sum() == np.sum(np.abs(positions[:, 1] - radii) <= 1e-7 * radii)
    assert supported(normals, rows, small_heap.n, on_floor).all()


def test_walls_come_from_the_container_geometry():
    # a disk held by the wall x = 0 on its left and a floor disk on its right
    positions = np.array([[2.0, 1.0], [1.0, 1.0 + np.sqrt(3.0)]])
    for container, unsupported in (({"kind": "box", "width": 10.0}, 0),
                                   ({"kind": "open"}, 1),
                                   ({"kind": "periodic", "width": 10.0}, 1)):
        packing = Packing(positions, np.ones(2), np.full((2, 2), -1),
                          {"container": container})
        assert btr.validate(packing).counts["unsupported"] == unsupported, container
