"""Analyses used by ``btr info``, on configurations with known answers."""
import math

import numpy as np
import pytest

import btr
from btr.analysis import Contacts, PackingFraction, SurfaceHeight
from btr.analysis.geometry import disk_rectangle_area
from btr.packing import Packing


def lattice_packing(kind, rows=20, cols=40):
    if kind == "square":
        x, y = np.meshgrid(np.arange(cols) * 2.0 + 1.0, np.arange(rows) * 2.0 + 1.0)
    else:
        y_index, x_index = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
        x = 2.0 * x_index + 1.0 + (y_index % 2)
        y = 1.0 + math.sqrt(3.0) * y_index
    positions = np.stack([x.ravel(), y.ravel()], axis=1)
    n = positions.shape[0]
    return Packing(positions, np.ones(n), np.full((n, 2), -1),
                   {"container": {"kind": "periodic", "width": 2.0 * cols}})


def test_disk_rectangle_area_cases():
    centre = np.array([[0.0, 0.0]])
    radius = np.array([2.0])
    assert disk_rectangle_area(centre, radius, -5, 5, -5, 5)[0] == pytest.approx(4 * math.pi)
    assert disk_rectangle_area(centre, radius, 0, 5, 0, 5)[0] == pytest.approx(math.pi)
    assert disk_rectangle_area(centre, radius, 3, 5, -5, 5)[0] == 0.0
    # a thin strip through the centre: ~ 2 r * width
    assert disk_rectangle_area(centre, radius, -1e-4, 1e-4, -5, 5)[0] == pytest.approx(
        4.0 * 2e-4, rel=1e-6)
    rng = np.random.default_rng(3)
    points = rng.uniform(-3, 3, (200_000, 2))
    inside = (np.hypot(points[:, 0] - 0.3, points[:, 1] + 0.2) < 1.1) & (points[:, 0] > -0.5) \
        & (points[:, 0] < 2) & (points[:, 1] > 0.1) & (points[:, 1] < 3)
    exact = disk_rectangle_area(np.array([[0.3, -0.2]]), np.array([1.1]), -0.5, 2, 0.1, 3)[0]
    assert exact == pytest.approx(inside.mean() * 36, abs=0.02)


@pytest.mark.parametrize("kind, fraction, contacts", [
    ("square", math.pi / 4, 4), ("triangular", math.pi / (2 * math.sqrt(3)), 6)])
def test_lattices(kind, fraction, contacts):
    packing = lattice_packing(kind)
    window = (0.0, 80.0, 10.0, 30.0) if kind == "square" else (0.0, 80.0, 1.0 + 4 * math.sqrt(3),
                                                                   1.0 + 14 * math.sqrt(3))
    assert PackingFraction(window).compute(packing).fraction == pytest.approx(fraction, rel=1e-9)
    counts = Contacts(window=window).compute(packing)
    assert counts.mean_bulk == pytest.approx(contacts)


def test_surface_height_of_a_single_column():
    positions = np.array([[0.5, 0.5 + k] for k in range(10)])
    packing = Packing(positions, np.full(10, 0.5), np.full((10, 2), -1),
                      {"container": {"kind": "box", "width": 1.0}})
    heights = SurfaceHeight(strip_width=1.0).compute(packing)
    assert heights.heights.tolist() == [10.0]
    assert heights.mean_height == 10.0


def test_rain_has_four_contacts_in_the_bulk():
    packing = btr.Simulation(btr.PeriodicBox(100.0), seed=2).deposit(
        8000, btr.Monodisperse(1.0)).packing
    contacts = Contacts().compute(packing)
    assert contacts.mean_bulk == pytest.approx(4.0, abs=0.05)
    assert contacts.mean_support_links_bulk == pytest.approx(4.0, abs=0.05)
    fraction = PackingFraction().compute(packing).fraction
    assert 0.78 < fraction < 0.85


def test_packing_fraction_profile_of_a_square_lattice():
    packing = lattice_packing("square")
    heights, values = PackingFraction(window=(0.0, 80.0, 10.0, 30.0), slab=2.0).compute(
        packing).profile
    inside = (heights > 1.0) & (heights < 39.0)
    assert np.allclose(values[inside], math.pi / 4, rtol=1e-9)
    assert values[heights > 41.0].max(initial=0.0) == 0.0
