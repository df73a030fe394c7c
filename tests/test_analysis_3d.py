"""3D analyses (spheres, vertical axis z) on configurations with known answers."""
import json
import math

import numpy as np
import pytest

import btr
from btr.analysis import Contacts, HeapShape, PackingFraction, SurfaceHeight
from btr.analysis import bulk_summary, bulk_window
from btr.analysis.windows import HEAP_CORE_3D
from btr.analysis.geometry import sphere_box_volume, sphere_slab_volume
from btr.analysis.report import analyze, plot_report
from btr.packing import Packing
from lattices import bottom_to_top, fcc, packing, random_unit_spheres, simple_cubic

SIMPLE_CUBIC = math.pi / 6
FCC = math.pi / (3 * math.sqrt(2))


# sphere volumes --------------------------------------------------------------------------

def cap(h, r=1.0):
    return math.pi * h * h * (3 * r - h) / 3


def test_sphere_slab_volume_is_the_cap_formula():
    heights = np.array([0.0, 0.3, -0.8, 5.0])
    radii = np.array([1.0, 1.0, 1.0, 1.0])
    got = sphere_slab_volume(heights, radii, 0.0, 10.0)
    assert got[0] == pytest.approx(2 * math.pi / 3, rel=1e-15)
    assert got[1] == pytest.approx(4 * math.pi / 3 - cap(0.7), rel=1e-14)
    assert got[2] == pytest.approx(cap(0.2), rel=1e-12)
    assert got[3] == pytest.approx(4 * math.pi / 3, rel=1e-15)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("d", [-0.9999, -0.6, -0.25, 0.0, 0.1, 0.45, 0.8, 0.99])
def test_sphere_cut_by_a_vertical_plane_is_a_cap(axis, d):
    # the sphere at the origin, the box keeps x >= d (or y >= d)
    bounds = [-5.0, 5.0, -5.0, 5.0, -0.5, 5.0]
    bounds[2 * axis] = d
    centre = np.array([[0.0, 0.0, 1.5]])  # the z cut at -0.5 misses the sphere
    got = sphere_box_volume(centre, np.ones(1), *bounds)[0]
    assert got == pytest.approx(cap(1.0 - d), rel=3e-8)
    # cut by z as well: the slab part of the cap, against a fine quadrature
    bounds[4:] = [1.2, 2.0]
    fine = sphere_box_volume(centre, np.ones(1), *bounds, nodes=40)[0]
    assert sphere_box_volume(centre, np.ones(1), *bounds)[0] == pytest.approx(fine, abs=1e-7)


def test_sphere_quarters_and_octants_are_exact():
    v = 4.0 * math.pi / 3 * 8.0  # radius 2
    centre = np.array([[1.0, -2.0, 3.0]])
    radius = np.array([2.0])
    big = 10.0
    assert sphere_box_volume(centre, radius, 1, big, -2, big, -big, big)[0] == pytest.approx(
        v / 4, rel=1e-9)
    assert sphere_box_volume(centre, radius, -big, 1, -2, big, 3, big)[0] == pytest.approx(
        v / 8, rel=1e-9)
    assert sphere_box_volume(centre, radius, -big, big, -big, big, -big, big)[0] == \
        pytest.approx(v, rel=1e-14)
    assert sphere_box_volume(centre, radius, 3.0, big, -big, big, -big, big)[0] == 0.0


@pytest.mark.parametrize("box", [(-0.4, 2.0, -3.0, 0.3, -0.7, 1.1),   # an edge and a corner
                                 (-0.6, 0.5, -0.45, 0.55, -0.5, 0.6),  # a box inside the sphere
                                 (0.75, 3.0, 0.6, 3.0, -3.0, 3.0)])    # a corner only
def test_sphere_box_volume_against_monte_carlo(box):
    rng = np.random.default_rng(11)
    centre = np.array([0.1, -0.05, 0.0])
    radius = 1.05
    n = 1_000_000
    points = rng.uniform(centre - radius, centre + radius, (n, 3))
    x0, x1, y0, y1, z0, z1 = box
    inside = ((np.linalg.norm(points - centre, axis=1) <= radius)
              & (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0)
              & (points[:, 1] <= y1) & (points[:, 2] >= z0) & (points[:, 2] <= z1))
    p = inside.mean()
    cube = (2 * radius) ** 3
    estimate, sigma = p * cube, math.sqrt(p * (1 - p) / n) * cube
    exact = sphere_box_volume(centre[None], np.array([radius]), *box)[0]
    assert abs(exact - estimate) < 4 * sigma
    assert 0.0005 * cube < exact < 0.5 * cube  # a real cut


def test_many_random_cut_spheres_agree_with_a_fine_quadrature():
    rng = np.random.default_rng(3)
    centres = rng.uniform(-1.5, 1.5, (3000, 3))
    radii = rng.uniform(0.3, 1.5, 3000)
    box = (-1.0, 1.0, -0.7, 0.9, -0.5, 1.2)
    fine = sphere_box_volume(centres, radii, *box, nodes=48)
    default = sphere_box_volume(centres, radii, *box)
    assert np.max(np.abs(default - fine) / radii ** 3) < 4e-7
    assert default.sum() == pytest.approx(fine.sum(), rel=1e-9)


# packing fraction --------------------------------------------------------------------------

def test_simple_cubic_in_a_box_has_pi_over_6():
    p = packing(simple_cubic(30, 24, 25), 1.0, btr.Box(60.0, 48.0))
    # a window cutting spheres on all six sides, commensurate with the lattice
    window = (10.3, 50.3, 7.7, 39.7, 10.6, 40.6)
    assert PackingFraction(window).compute(p).fraction == pytest.approx(SIMPLE_CUBIC, rel=1e-8)
    fraction = PackingFraction().compute(p)
    x0, x1, y0, y1, z0, z1 = fraction.used_window
    assert (x0, x1, y0, y1, z0) == (10.0, 50.0, 10.0, 38.0, 10.0)
    assert z1 == pytest.approx(40.0)  # margin below the flat top at 50
    assert fraction.fraction == pytest.approx(SIMPLE_CUBIC, rel=1e-12)
    # the profile: slabs of one diameter, aligned with the layers
    heights, values = PackingFraction(window, slab=2.0).compute(p).profile
    assert np.allclose(values[heights < 49.0], SIMPLE_CUBIC, rtol=1e-8)
    assert values[heights > 51.0].max(initial=0.0) == 0.0


def test_fcc_in_a_periodic_box():
    positions, a = fcc((8, 9, 12), shift=(0.3, 0.7))
    p = packing(positions, 1.0, btr.PeriodicBox(8 * a, 9 * a))
    layer = a / 2  # the density is periodic in z with the layer spacing
    z0 = 1.0 + 4 * layer + 0.37
    full = (0.0, 8 * a, 0.0, 9 * a, z0, z0 + 6 * layer)
    assert PackingFraction(full).compute(p).fraction == pytest.approx(FCC, rel=1e-12)
    # a smaller window (not the full section): quadrature over cut spheres, and images
    part = (0.0, 4 * a, 0.2, 0.2 + 3 * a, z0, z0 + 6 * layer)
    assert PackingFraction(part).compute(p).fraction == pytest.approx(FCC, rel=1e-7)
    bulk = PackingFraction().compute(p)
    assert bulk.used_window[:4] == (0.0, 8 * a, 0.0, 9 * a)
    assert bulk.fraction == pytest.approx(FCC, abs=0.01)  # z range not commensurate
    assert Contacts().compute(p).mean_bulk == pytest.approx(12.0)


@pytest.mark.parametrize("offset, window", [
    (1.5, (0.0, 20.0, 0.0, 16.0, 4.0, 14.0)),     # images of the spheres at 29.5 / 23.5
    (0.5, (10.0, 30.0, 8.0, 24.0, 4.0, 14.0)),    # images of the spheres at 0.5
    (0.5, (0.0, 30.0, 0.0, 16.0, 4.0, 14.0))])    # both
def test_periodic_images_in_x_and_y_fill_the_window(offset, window):
    # spheres straddle x = width and y = depth: their images fill the window's sides
    p = packing(simple_cubic(15, 12, 10, offset=(offset, offset)), 1.0,
                btr.PeriodicBox(30.0, 24.0))
    assert np.all(p.positions[:, :2] < [30.0, 24.0])
    assert PackingFraction(window).compute(p).fraction == pytest.approx(SIMPLE_CUBIC, rel=1e-8)
    counts = Contacts(window=window).compute(p)
    assert counts.mean_bulk == pytest.approx(6.0)


def test_random_spheres_fraction_is_the_sum_of_their_volumes():
    kept = random_unit_spheres(200, [1, 1, 1], [19, 15, 12], seed=1)
    p = packing(kept, 1.0, btr.Box(20.0, 16.0))
    everything = (0.0, 20.0, 0.0, 16.0, 0.0, 13.0)
    expected = 200 * 4 * math.pi / 3 / (20 * 16 * 13)
    assert PackingFraction(everything).compute(p).fraction == pytest.approx(expected, rel=1e-13)
    # halves add up
    left = PackingFraction((0.0, 10.0, 0.0, 16.0, 0.0, 13.0)).compute(p).fraction
    right = PackingFraction((10.0, 20.0, 0.0, 16.0, 0.0, 13.0)).compute(p).fraction
    assert 0.5 * (left + right) == pytest.approx(expected, rel=1e-9)


# windows, contacts, surface ----------------------------------------------------------------

def test_bulk_window_3d():
    p = packing(simple_cubic(30, 24, 25), 1.0, btr.PeriodicBox(60.0, 48.0))
    assert bulk_window(p) == pytest.approx((0.0, 60.0, 0.0, 48.0, 10.0, 40.0))
    # a box needs room for the margins on both sides in x and in y
    assert bulk_window(packing(simple_cubic(30, 20, 25), 1.0, btr.Box(60.0, 40.0))) is None
    assert bulk_window(packing(simple_cubic(30, 24, 12), 1.0, btr.Box(60.0, 48.0))) is None
    # a rough top: the lowest 10 % of the columns set the upper bound; here
    # every fifth column is three layers lower (top at 44 instead of 50)
    positions = simple_cubic(30, 24, 25)
    column = ((positions[:, 0] - 1) / 2 + (positions[:, 1] - 1) / 2) % 5 == 0
    lowered = packing(positions[~(column & (positions[:, 2] > 44))], 1.0, btr.Box(60.0, 48.0))
    assert bulk_window(lowered) == pytest.approx((10.0, 50.0, 10.0, 38.0, 10.0, 34.0))


def test_surface_height_columns():
    positions = simple_cubic(5, 4, 3)
    positions = positions[~((positions[:, 0] == 1.0) & (positions[:, 1] == 1.0)
                            & (positions[:, 2] == 5.0))]
    heights = SurfaceHeight(strip_width=2.0).compute(packing(positions, 1.0, btr.Box(10.0, 8.0)))
    assert heights.heights.shape == (5, 4)
    assert heights.x.tolist() == [1, 3, 5, 7, 9] and heights.y.tolist() == [1, 3, 5, 7]
    expected = np.full((5, 4), 6.0)
    expected[0, 0] = 4.0
    assert np.array_equal(heights.heights, expected)
    assert heights.mean_height == pytest.approx((19 * 6 + 4) / 20)


def test_contacts_count_y_walls_and_periodic_images():
    positions = simple_cubic(12, 12, 12)
    in_box = Contacts().compute(packing(positions, 1.0, btr.Box(24.0, 24.0)))
    periodic = Contacts().compute(packing(positions, 1.0, btr.PeriodicBox(24.0, 24.0)))
    n = len(positions)
    # a box: lateral neighbours missing at the four walls; the walls count as contacts
    assert in_box.counts.sum() == 2 * (3 * n - 3 * 144)
    assert np.all(in_box.counts_with_boundaries[positions[:, 2] < 22] == 6)
    # the top layer: nothing above; a wall replaces each missing lateral neighbour
    assert np.all(in_box.counts_with_boundaries[positions[:, 2] > 22] == 5)
    corner = np.flatnonzero((positions[:, 0] == 1) & (positions[:, 1] == 23))
    assert in_box.counts[corner].tolist() == [3] + [4] * 10 + [3]
    assert in_box.counts_with_boundaries[corner].tolist() == [6] * 11 + [5]
    # periodic in x and y: only the top layer misses a neighbour
    assert periodic.counts.sum() == 6 * n - 2 * 144
    window = (0.0, 24.0, 0.0, 24.0, 2.0, 20.0)
    assert Contacts(window=window).compute(
        packing(positions, 1.0, btr.PeriodicBox(24.0, 24.0))).mean_bulk == 6.0


# heaps -------------------------------------------------------------------------------------

def cone(angle, height=24.0, centre=(3.0, -2.0)):
    """Spheres of radius 0.5 on a unit grid filling z <= H - r tan(angle)."""
    slope = math.tan(math.radians(angle))
    base = height / slope
    side = np.arange(-math.ceil(base) - 1, math.ceil(base) + 2, 1.0)
    x, y, z = np.meshgrid(side, side, np.arange(0.5, height, 1.0), indexing="ij")
    r = np.hypot(x, y)
    keep = z + 0.5 <= height - r * slope
    positions = np.stack([x[keep] + centre[0], y[keep] + centre[1], z[keep]], axis=1)
    return packing(bottom_to_top(positions), 0.5, btr.OpenFloor()), base


@pytest.mark.parametrize("angle", [30.0, 45.0])
def test_cone_heap_has_its_angle(angle):
    heap, base = cone(angle)
    shape = HeapShape().compute(heap)
    assert shape.heap_axis == pytest.approx((3.0, -2.0), abs=0.5)
    assert shape.angle_deg == pytest.approx(angle, abs=1.5)
    assert shape.height == pytest.approx(24.0, abs=1.0)
    assert shape.base_radius == pytest.approx(base, rel=0.05)
    assert math.isnan(shape.angle_left_deg) and math.isnan(shape.angle_right_deg)
    # an explicit axis gives the same answer
    fixed = HeapShape(axis=(3.0, -2.0)).compute(heap)
    assert fixed.angle_deg == pytest.approx(angle, abs=1.5)
    r, h = fixed.profile
    assert np.all(np.diff(h[(r > 2) & (r < 0.8 * base)]) <= 0.5)  # falls away from the axis


def test_analyze_and_bulk_summary_of_a_3d_heap(tmp_path):
    heap, base = cone(35.0, height=30.0)
    # the bulk of a heap lies below half the surface height over the central region
    x0, x1, y0, y1, z0, z1 = bulk_window(heap, margin_diameters=2.0)
    assert x0 < 3.0 < x1 and y0 < -2.0 < y1 and z0 == 2.0
    core = HEAP_CORE_3D * base  # the square is inscribed in the disk of this radius
    assert x1 - x0 == pytest.approx(core * math.sqrt(2), rel=0.05)
    assert z1 == pytest.approx(0.5 * (30 - core * math.tan(math.radians(35))), abs=1.0)
    window = (x0, x1, y0, y1, z0, z1)
    # the window is not commensurate with the lattice: the spheres cut by its
    # faces make an error of order (spacing / width) ~ 2 / 26 of a layer's share
    assert PackingFraction(window).compute(heap).fraction == pytest.approx(
        SIMPLE_CUBIC, rel=0.02)
    assert Contacts(window=window).compute(heap).mean_bulk == pytest.approx(6.0)
    # with the default margin of ten diameters, 30 diameters are too low for a bulk
    result = analyze(heap)
    assert result["dim"] == 3 and result["container"] == "open"
    assert result["angle_of_repose_deg"] == pytest.approx(35.0, abs=1.5)
    assert result["base_radius"] == pytest.approx(base, rel=0.05)
    for absent in ("stratification", "small_fraction", "angle_of_repose_left_deg"):
        assert absent not in result
    assert result["bulk_window"] is None and result["packing_fraction_bulk"] is None
    assert result["height"] == pytest.approx(30.0, abs=1.0)
    summary = bulk_summary(heap)
    assert summary["bulk_window"] is None and summary["mean_contacts_bulk"] is None
    assert summary["mean_contacts"] == pytest.approx(result["mean_contacts"])
    assert 4.0 < summary["mean_contacts"] < 6.0
    plot_report(heap, tmp_path / "heap.png")
    assert (tmp_path / "heap.png").stat().st_size > 0


def test_info_and_analyze_with_a_smaller_bulk_margin(tmp_path, capsys):
    from btr.cli import main

    heap, _ = cone(35.0, height=30.0)
    path = tmp_path / "cone.npz"
    heap.save(path)
    assert main(["info", str(path), "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert default["bulk_margin_diameters"] == 5.0 and default["bulk_window"] is None
    assert main(["info", str(path), "--json", "--margin", "2"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["bulk_margin_diameters"] == 2.0
    assert info["bulk_window"] == pytest.approx(list(bulk_window(heap, margin_diameters=2.0)))
    assert info["packing_fraction_bulk"] == pytest.approx(SIMPLE_CUBIC, rel=0.02)
    assert info["mean_contacts_bulk"] == pytest.approx(6.0)
    assert main(["analyze", str(path), "--json", "--margin", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["bulk_window"] == info["bulk_window"]
    assert result["packing_fraction_bulk"] == info["packing_fraction_bulk"]
    with pytest.raises(btr.ConfigurationError, match=">= 0"):
        bulk_window(heap, margin_diameters=-1.0)


def test_analyze_a_3d_bed_with_two_sizes(tmp_path):
    positions = simple_cubic(24, 24, 24)
    radii = np.where(np.arange(len(positions)) % 2 == 0, 1.0, 0.9)
    bed = packing(positions, radii, btr.PeriodicBox(48.0, 48.0))
    result = analyze(bed)
    assert "height" not in result  # not a heap
    # the radii alternate along x: vertical stripes, two lattice spacings apart
    assert result["stratification"]["detected"]
    assert result["mean_height"] == pytest.approx(48.0, abs=0.11)
    volume = (4 * math.pi / 3) * 0.5 * (1.0 + 0.9 ** 3) / 8.0
    assert result["packing_fraction_bulk"] == pytest.approx(volume, rel=0.01)
    plot_report(bed, tmp_path / "bed.png")  # a height map instead of a profile
    assert (tmp_path / "bed.png").stat().st_size > 0


def triangular_2d(rows=40, cols=50):
    """Disks of radius 1 on a triangular lattice in a periodic box, each
    resting on the two below it (recorded as supports)."""
    index = np.arange(rows * cols).reshape(rows, cols)
    row, col = np.divmod(index.ravel(), cols)
    x = (2.0 * col + 1.0 + (row % 2)) % (2.0 * cols)
    positions = np.stack([x, 1.0 + math.sqrt(3.0) * row], axis=1)
    supports = np.full((rows * cols, 2), -2)  # the floor
    shift = row % 2  # odd rows sit between col and col + 1 of the row below
    above = row > 0
    supports[above, 0] = index[row[above] - 1, (col[above] - 1 + shift[above]) % cols]
    supports[above, 1] = index[row[above] - 1, (col[above] + shift[above]) % cols]
    return Packing(positions, np.ones(rows * cols), supports,
                   {"container": {"kind": "periodic", "width": 2.0 * cols}})


def test_bulk_summary_is_what_info_reports_in_2d():
    from btr.analysis import info as _info

    p = triangular_2d()
    assert btr.validate(p).ok
    summary = bulk_summary(p)
    info = _info(p)
    assert summary == {k: info[k] for k in summary}
    assert summary["bulk_window"] is not None
    assert summary["packing_fraction_bulk"] == pytest.approx(math.pi / (2 * math.sqrt(3)),
                                                             rel=0.01)
    assert summary["mean_contacts_bulk"] == 6.0 and summary["mean_support_links_bulk"] == 4.0
    empty = packing(np.zeros((0, 3)), np.zeros(0), btr.Box(10.0, 10.0))
    assert set(bulk_summary(empty).values()) == {None}
