"""Containers as geometry: boundaries with an inside side, periods, the
lateral extent, fitting insertion points, and the kernels' table."""
import numpy as np
import pytest

import btr
from btr.backend import codes, table
from btr.containers import KINDS, Plane, container_from_dict


def test_containers_geometry_box_boundaries_floor_first_with_inside_sides():
    planes = btr.Box(10.0, 4.0).boundaries(3)
    assert [p.marker for p in planes] == [codes.FLOOR, codes.WALL_X_LOW, codes.WALL_X_HIGH,
                                          codes.WALL_Y_LOW, codes.WALL_Y_HIGH]
    assert [(p.axis, p.offset, p.side) for p in planes] == [
        (2, 0.0, 1.0), (0, 0.0, 1.0), (0, 10.0, -1.0), (1, 0.0, 1.0), (1, 4.0, -1.0)]
    inside = np.array([[3.0, 1.0, 2.0]])
    assert all(p.distance(inside)[0] > 0 for p in planes)
    outside = np.array([[11.0, 1.0, 2.0]])
    assert planes[2].distance(outside)[0] == -1.0
    np.testing.assert_array_equal(planes[2].normal(3), [-1.0, 0.0, 0.0])
    assert planes[0].is_floor and not any(p.is_floor for p in planes[1:])
    # 2D: the floor is normal to y, walls only in x
    assert [(p.axis, p.marker) for p in btr.Box(5.0).boundaries(2)] == [
        (1, codes.FLOOR), (0, codes.WALL_X_LOW), (0, codes.WALL_X_HIGH)]


@pytest.mark.parametrize("container, bounded, periodic, walls", [
    (btr.OpenFloor(), False, False, 0),
    (btr.Box(6.0), True, False, 4),
    (btr.PeriodicBox(9.0, 12.0), True, True, 0),
])
def test_containers_geometry_queries(container, bounded, periodic, walls):
    container = container.for_dim(3)
    assert container.bounded is bounded
    assert container.periodic is periodic
    assert len(container.walls(3)) == walls
    periods = container.periods(3)
    assert periods.shape == (2,) and (periods > 0).all() == periodic
    extent = container.lateral_extent(3)
    assert (extent is None) == (not bounded)
    assert container.inset(3) == ((True, True) if walls else (False, False))
    rows = container.kernel_table(3)
    assert rows.shape == (1 + walls, table.ROW_LENGTH)
    assert rows[0, table.MARKER] == codes.FLOOR and (rows[:, table.TYPE] == table.PLANE).all()
    np.testing.assert_array_equal(container.kernel_periods(3), periods)


def test_containers_geometry_fit_clips_to_walls_and_folds_periods():
    radii = np.array([0.5, 1.0, 0.5])
    points = np.array([-3.0, 9.9, 4.0])
    np.testing.assert_array_equal(btr.Box(10.0).fit(points, radii, 2), [0.5, 9.0, 4.0])
    np.testing.assert_array_equal(btr.PeriodicBox(10.0).fit(points, radii, 2), [7.0, 9.9, 4.0])
    np.testing.assert_array_equal(btr.OpenFloor().fit(points, radii, 2), points)
    # np.mod of a tiny negative value rounds up to the period: folded to 0
    assert btr.PeriodicBox(10.0).fit(np.array([-1e-20]), radii[:1], 2)[0] == 0.0
    xy = np.array([[-1.0, 11.0]])
    np.testing.assert_array_equal(btr.Box(10.0, 10.0).fit(xy, radii[:1], 3), [[0.5, 9.5]])
    assert points[0] == -3.0  # the caller's array is left alone
    for container in (btr.Box(10.0), btr.PeriodicBox(10.0), btr.OpenFloor()):
        assert container.fit(np.zeros(0), np.zeros(0), 2).shape == (0,)
        assert container.fit(np.zeros((0, 2)), np.zeros(0), 3).shape == (0, 2)


def test_containers_geometry_round_trip_and_bad_descriptions():
    for container in (btr.OpenFloor(), btr.Box(3.0), btr.Box(3.0, 2.0), btr.PeriodicBox(8.0),
                      btr.Drum(5.0), btr.Drum(5.0, 12.0)):
        again = container_from_dict(container.to_dict())
        assert again == container and hash(again) == hash(container)
    assert set(KINDS) == {"open", "box", "periodic", "drum"}
    for bad, message in (({"kind": "drum"}, "drum radius must be a number"),
                         ({"kind": "tube"}, "unknown container kind"),
                         ({"kind": ["box"]}, "unknown container kind"),
                         ({}, "unknown container kind"), ([1], "mapping")):
        with pytest.raises(btr.ConfigurationError, match=message):
            container_from_dict(bad)
    assert "wall x = width" in repr(Plane(0, 3.0, -1.0, codes.WALL_X_HIGH, "wall x = width"))


def test_containers_geometry_drum_wall():
    """The drum's wall: distance and inward normal in 2D and 3D, the table row,
    the periods along the axis, and entry points kept inside the circle."""
    from btr.backend import codes, table

    drum = btr.Drum(10.0)
    wall, = drum.boundaries(2)
    assert wall.axis == 2 and drum.boundaries(3)[0].axis == 1
    assert not wall.is_floor and wall.marker == codes.DRUM_WALL
    points = np.array([[0.0, 0.5], [3.0, 10.0], [0.0, 10.0]])
    np.testing.assert_allclose(wall.distance(points), [0.5, 7.0, 10.0])
    np.testing.assert_allclose(wall.normal_at(points), [[0, 1], [-1, 0], [0, 1]], atol=0)
    row, = drum.kernel_table(2)
    assert row[table.AXIS] == 2 and drum.for_dim(3).kernel_table(3)[0, table.AXIS] == 1
    assert row[table.TYPE] == table.CYLINDER and row[table.SIZE] == 10.0
    assert row[table.HEIGHT] == 10.0 and row[table.OFFSET] == 0.0
    deep = drum.for_dim(3)
    assert deep == btr.Drum(10.0, 20.0) and deep.periods(3).tolist() == [0.0, 20.0]
    np.testing.assert_allclose(wall.distance(np.array([[0.0, 7.0, 0.5]])), [0.5])
    assert drum.fit(np.array([-20.0, 0.0, 20.0]), np.ones(3), 2).tolist() == [-9.0, 0.0, 9.0]
    with pytest.raises(btr.ConfigurationError):
        drum.check_radius(6.0)
    with pytest.raises(btr.ConfigurationError):
        btr.Drum(-1.0)


def test_containers_geometry_drum_contact_in_the_kernels():
    """The kernels' contact collection sees the drum wall exactly where the
    centre is ``radius - r`` from the axis, with the normal to the axis, in
    2D (x, y vertical) and 3D (x, z vertical, any y)."""
    from btr.backend.contacts import collect_boundaries

    def contacts(dim, x, y, z, radius):
        table_ = btr.Drum(10.0).for_dim(dim).kernel_table(dim)
        ids, normals = np.zeros(8, dtype=np.int64), np.zeros((8, 3))
        status, nc = collect_boundaries(table_, x, y, z, radius, ids, normals, np.zeros(8),
                                        np.zeros(8, dtype=np.int64), 0)
        assert status == codes.OK
        return ids[:nc].tolist(), normals[:nc]

    s = 9.0 / np.sqrt(2.0)  # 45 degrees below the axis, radius 1: on the wall
    ids, normals = contacts(2, s, 10.0 - s, 0.0, 1.0)
    assert ids == [codes.DRUM_WALL]
    np.testing.assert_allclose(normals[0], [-np.sqrt(0.5), np.sqrt(0.5), 0.0], rtol=1e-12)
    assert contacts(2, s * 0.999, 10.0 - s * 0.999, 0.0, 1.0)[0] == []
    ids, normals = contacts(3, 0.0, 3.7, 1.0, 1.0)  # the lowest line of the cylinder
    assert ids == [codes.DRUM_WALL]
    np.testing.assert_allclose(normals[0], [0.0, 0.0, 1.0], atol=1e-15)
    assert contacts(3, 0.0, 3.7, 1.5, 1.0)[0] == []
