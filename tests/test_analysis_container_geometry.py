"""Analyses, contact search, exports and pictures ask a container only for
its geometry (boundaries, periods, lateral extent), so a container they have
never heard of works: a channel with walls in x and periodic in y, and a
box whose walls are not at x = 0."""
import math

import numpy as np
import pytest

from btr.analysis import Contacts, PackingFraction, SurfaceHeight, bulk_window
from btr.analysis.contacts import boundary_contacts
from btr.backend import codes
from btr.containers import Container, Plane
from btr.io import export
from btr.neighbors import contact_pairs
from btr.packing import Packing
from btr.pictures import render


class Channel(Container):
    """Walls at x = 0 and x = width, periodic in y with period depth (3D)."""

    kind = "channel"

    def __init__(self, width, depth):
        self.width, self.depth = float(width), float(depth)

    def to_dict(self):
        return {"kind": self.kind, "width": self.width, "depth": self.depth}

    def boundaries(self, dim):
        return (Plane(dim - 1, 0.0, 1.0, codes.FLOOR, "floor"),
                Plane(0, 0.0, 1.0, codes.WALL_X_LOW, "wall x = 0"),
                Plane(0, self.width, -1.0, codes.WALL_X_HIGH, "wall x = width"))

    def periods(self, dim):
        return np.array([0.0, self.depth][: dim - 1])

    def lateral_extent(self, dim):
        return ((0.0, self.width), (0.0, self.depth))[: dim - 1]


class OffsetBox(Container):
    """2D walls at x = 2 and x = 12."""

    kind = "offset box"

    def boundaries(self, dim):
        return (Plane(dim - 1, 0.0, 1.0, codes.FLOOR, "floor"),
                Plane(0, 2.0, 1.0, codes.WALL_X_LOW, "wall x = 2"),
                Plane(0, 12.0, -1.0, codes.WALL_X_HIGH, "wall x = 12"))

    def lateral_extent(self, dim):
        return ((2.0, 12.0),)


def in_container(positions, container):
    dim = len(positions[0])
    packing = Packing(positions, np.ones(len(positions)),
                      np.full((len(positions), dim), codes.NONE), {"container": {"kind": "open"}})
    packing.container = container
    return packing


@pytest.fixture
def channel_cubic():
    """Simple cubic spheres of radius 1 in a channel 4 wide and 6 deep: three
    rows along y, the last touching the first across the period."""
    x, y, z = np.meshgrid([1.0, 3.0], [1.5, 3.5, 5.5], [1.0, 3.0], indexing="ij")
    return in_container(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1), Channel(4.0, 6.0))


def test_contacts_across_the_period_and_with_the_walls(channel_cubic):
    i, j, distance, _, _ = contact_pairs(channel_cubic.positions, channel_cubic.radii,
                                         channel_cubic.container, 1e-7)
    assert distance == pytest.approx(np.full(i.size, 2.0))
    contacts = Contacts().compute(channel_cubic)
    # one neighbour in x and in z, two in y (one of them through the period)
    assert contacts.counts.tolist() == [4] * 12
    particle, marker, _, normal = boundary_contacts(channel_cubic)
    x = channel_cubic.positions[:, 0]
    walls = {codes.WALL_X_LOW: np.flatnonzero(x == 1.0),
             codes.WALL_X_HIGH: np.flatnonzero(x == 3.0)}
    for wall_marker, expected in walls.items():
        assert sorted(particle[marker == wall_marker]) == expected.tolist()
    assert normal[marker == codes.WALL_X_LOW].tolist() == [[-1.0, 0.0, 0.0]] * 6
    # every sphere touches a wall, the lower ones the floor as well
    on_floor = channel_cubic.positions[:, 2] == 1.0
    assert contacts.counts_with_boundaries.tolist() == (5 + on_floor).tolist()


def test_packing_fraction_counts_the_images_of_the_periodic_axis_only(channel_cubic):
    fraction = PackingFraction(window=(0.0, 4.0, 0.0, 6.0, 0.0, 4.0)).compute(channel_cubic)
    assert fraction.fraction == pytest.approx(math.pi / 6.0, rel=1e-6)


def test_bulk_window_keeps_the_margin_at_walls_only(channel_cubic):
    assert bulk_window(channel_cubic, margin_diameters=0.25) == pytest.approx(
        (0.5, 3.5, 0.0, 6.0, 0.5, 3.5))
    surface = SurfaceHeight(strip_width=2.0).compute(channel_cubic)
    assert surface.x.tolist() == [1.0, 3.0] and surface.y.tolist() == [1.0, 3.0, 5.0]


def test_export_box_and_periodicity_follow_the_container(channel_cubic, tmp_path):
    export(channel_cubic, tmp_path / "c.xyz", "xyz")
    header = (tmp_path / "c.xyz").read_text().splitlines()[1]
    assert 'Lattice="4 0 0 0 6 0 0 0 4"' in header and 'pbc="F T F"' in header
    export(channel_cubic, tmp_path / "c.dump", "lammps")
    assert "ITEM: BOX BOUNDS ff pp ff" in (tmp_path / "c.dump").read_text()


def test_the_3d_picture_draws_walls_and_periodic_edges(channel_cubic):
    view = next(ax for ax in render(channel_cubic, width_px=240, elevation_deg=30.0).axes
                if ax.get_label() == "3d view")
    labels = {patch.get_label() for patch in view.patches}
    assert {"floor", "wall", "periodic edge"} <= labels


def test_walls_away_from_the_origin(tmp_path):
    row = in_container([[3.0 + 2.0 * k, 1.0] for k in range(5)], OffsetBox())
    particle, marker, _, _ = boundary_contacts(row)
    assert particle[marker == codes.WALL_X_LOW].tolist() == [0]
    assert particle[marker == codes.WALL_X_HIGH].tolist() == [4]
    assert SurfaceHeight().compute(row).x.tolist() == [3.0, 5.0, 7.0, 9.0, 11.0]
    export(row, tmp_path / "row.dump", "lammps")
    bounds = (tmp_path / "row.dump").read_text().split("ITEM: BOX BOUNDS ff ff ff\n")[1]
    assert bounds.splitlines()[0] == "2 12"
    overview = render(row, width_px=200).axes[0]
    walls = [line.get_xdata()[0] for line in overview.lines if line.get_label() == "wall"]
    assert sorted(walls) == [2.0, 12.0]
    assert overview.get_xlim()[0] < 2.0 < 12.0 < overview.get_xlim()[1]
