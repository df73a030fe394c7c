"""Tests of btr.pictures.render2d: pictures of 2D packings."""
import os
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.patches import Rectangle

import btr
from btr.pictures import render2d as render
from btr.pictures.render2d import disks_in_window

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def bidisperse_heap():
    """Heap from a point source on the open floor, radii 0.5 and 1."""
    return btr.Simulation(btr.OpenFloor(), seed=1).deposit(300, btr.Discrete([0.5, 1.0])).packing


@pytest.fixture(scope="module")
def polydisperse_box():
    """Box of width 20, radii uniform in [0.4, 1] (many distinct radii)."""
    return btr.Simulation(btr.Box(20.0), seed=2).deposit(200, btr.Uniform(0.4, 1.0)).packing


@pytest.fixture(scope="module")
def periodic_bed():
    return btr.Simulation(btr.PeriodicBox(20.0), seed=3).deposit(200, btr.Uniform(0.4, 1.0)).packing


def disk_collections(ax):
    return [c for c in ax.collections if isinstance(c, EllipseCollection)]


def drawn_disk_count(ax):
    return sum(len(c.get_offsets()) for c in disk_collections(ax))


def pixel_size(figure):
    width, height = figure.get_size_inches() * figure.dpi
    return int(round(width)), int(round(height))


# --- files ------------------------------------------------------------------


def test_png_is_written_with_the_requested_width(tmp_path, bidisperse_heap):
    path = tmp_path / "heap.png"
    figure = render(bidisperse_heap, path, width_px=640, dpi=80)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(path)
    width, height = pixel_size(figure)
    assert width == 640
    assert image.shape[:2] == (height, width)
    # not blank: dark disks (the small ones) are drawn
    assert np.min(image[..., :3]) < 0.3
    # only the picture is left in the directory (no temporary file)
    assert os.listdir(tmp_path) == ["heap.png"]


def test_height_follows_the_aspect_ratio_of_the_packing(tmp_path, polydisperse_box):
    wide = render(polydisperse_box, width_px=800, window=(0.0, 20.0, 0.0, 5.0))
    tall = render(polydisperse_box, width_px=800, window=(0.0, 5.0, 0.0, 20.0))
    assert pixel_size(wide)[1] < 400 < pixel_size(tall)[1]


def test_missing_directory_raises_and_leaves_no_file(tmp_path, bidisperse_heap):
    target = tmp_path / "no such directory" / "heap.png"
    with pytest.raises(OSError):
        render(bidisperse_heap, target, width_px=200)
    assert not target.exists()
    assert os.listdir(tmp_path) == []


def test_failed_save_keeps_the_old_file_and_leaves_no_temporary(tmp_path, bidisperse_heap):
    target = tmp_path / "heap.unknownformat"
    target.write_bytes(b"old picture")
    with pytest.raises(ValueError):
        render(bidisperse_heap, target, width_px=200)
    assert target.read_bytes() == b"old picture"
    assert os.listdir(tmp_path) == ["heap.unknownformat"]


def test_other_formats_follow_the_extension(tmp_path, bidisperse_heap):
    path = tmp_path / "heap.svg"
    render(bidisperse_heap, path, width_px=300)
    assert b"<svg" in path.read_bytes()[:1000]


# --- colours ------------------------------------------------------------------


def test_few_radii_are_drawn_as_classes_small_dark_large_light(bidisperse_heap):
    figure = render(bidisperse_heap, width_px=400)
    ax = figure.axes[0]
    (collection,) = disk_collections(ax)
    assert len(collection.get_offsets()) == bidisperse_heap.n
    brightness = collection.get_facecolors()[:, :3].mean(axis=1)
    small = bidisperse_heap.radii == 0.5
    assert np.ptp(brightness[small]) == 0 and np.ptp(brightness[~small]) == 0
    assert brightness[small][0] < 0.5 < brightness[~small][0]
    (legend,) = figure.legends
    assert [text.get_text() for text in legend.get_texts()] == ["r = 0.5", "r = 1"]
    assert len(figure.axes) == 1          # no colorbar


def test_many_radii_get_a_colormap_and_colorbar(polydisperse_box):
    figure = render(polydisperse_box, width_px=400, color_by="radius")
    labels = [ax.get_label() for ax in figure.axes]
    assert "colorbar" in labels
    (collection,) = disk_collections(figure.axes[0])
    colors = collection.get_facecolors()
    assert len(np.unique(colors, axis=0)) > 8
    # the largest disk gets the colormap's top colour, the smallest its bottom
    assert np.allclose(colors[np.argmax(polydisperse_box.radii)], (0.993248, 0.906157, 0.143936, 1),
                       atol=1e-3)
    assert np.allclose(colors[np.argmin(polydisperse_box.radii)], (0.267004, 0.004874, 0.329415, 1),
                       atol=1e-3)


def test_order_colours_follow_deposition_order(bidisperse_heap):
    figure = render(bidisperse_heap, width_px=400, color_by="order")
    assert "colorbar" in [ax.get_label() for ax in figure.axes]
    (collection,) = disk_collections(figure.axes[0])
    colors = collection.get_facecolors()
    first, last = colors[0], colors[-1]
    assert not np.allclose(first, last)
    colorbar_ax = next(ax for ax in figure.axes if ax.get_label() == "colorbar")
    assert colorbar_ax.get_xlim() == pytest.approx((0, bidisperse_heap.n - 1))


def test_color_by_none_is_uniform(bidisperse_heap):
    figure = render(bidisperse_heap, width_px=400, color_by="none")
    (collection,) = disk_collections(figure.axes[0])
    assert len(np.unique(collection.get_facecolors(), axis=0)) == 1
    assert figure.legends == [] and len(figure.axes) == 1


@pytest.mark.parametrize("color_by", ["colour", "Radius", "", None, 3])
def test_unknown_color_by_is_a_configuration_error(bidisperse_heap, color_by):
    with pytest.raises(btr.ConfigurationError, match="color_by"):
        render(bidisperse_heap, color_by=color_by)


# --- surface --------------------------------------------------------------------


def test_highlight_surface_fills_surface_disks_only(tmp_path, bidisperse_heap):
    plain_path, highlighted_path = tmp_path / "plain.png", tmp_path / "surface.png"
    render(bidisperse_heap, plain_path, width_px=400, color_by="none")
    figure = render(bidisperse_heap, highlighted_path, width_px=400, color_by="none",
                    highlight_surface=True)
    surface_count = int(bidisperse_heap.surface.sum())
    assert 0 < surface_count < bidisperse_heap.n
    collections = {c.get_label(): c for c in disk_collections(figure.axes[0])}
    assert len(collections["surface disks"].get_offsets()) == surface_count
    interior = collections["interior disks"]
    assert len(interior.get_offsets()) == bidisperse_heap.n - surface_count
    assert np.all(interior.get_facecolors()[:, 3] == 0)        # hollow
    assert np.all(collections["surface disks"].get_facecolors()[:, :3] < 0.3)   # dark
    assert np.all(np.isin(collections["surface disks"].get_offsets(),
                          bidisperse_heap.positions[bidisperse_heap.surface]))
    # in the picture: the centre of an interior disk (away from every
    # surface disk) is grey in the plain picture and white when hollow; the
    # centre of a surface disk is dark
    plain = imread(plain_path)[..., :3].mean(axis=2)
    highlighted = imread(highlighted_path)[..., :3].mean(axis=2)
    assert plain.shape[1] == highlighted.shape[1]
    positions, radii, surface = (bidisperse_heap.positions, bidisperse_heap.radii,
                                 bidisperse_heap.surface)
    gap_to_surface = np.min(np.hypot(*(positions[:, None, :] - positions[None, surface]).T)
                            - radii[surface][:, None], axis=0)
    interior = np.flatnonzero(~surface & (gap_to_surface > 0.2))
    assert interior.size > 0
    ax = figure.axes[0]
    for index, expected in ((interior[0], "white"), (np.flatnonzero(surface)[0], "dark")):
        column, row = ax.transData.transform(positions[index])
        # rows from the top: the layouts agree above the legend strip
        row, column = int(highlighted.shape[0] - row), int(column)
        assert abs(plain[row, column] - 0.45) < 0.1
        if expected == "white":
            assert highlighted[row, column] > 0.95
        else:
            assert highlighted[row, column] < 0.2
    assert [t.get_text() for t in figure.legends[0].get_texts()] == ["surface",
                                                                     "not on the surface"]


# --- windows and close-ups ----------------------------------------------------------


def reference_intersects(x, y, r, window):
    """Disk-rectangle intersection by cases: rectangle widened by r in x or
    in y, or a corner within r."""
    x0, x1, y0, y1 = window
    if x0 - r <= x <= x1 + r and y0 <= y <= y1:
        return True
    if x0 <= x <= x1 and y0 - r <= y <= y1 + r:
        return True
    return any(np.hypot(x - cx, y - cy) <= r for cx in (x0, x1) for cy in (y0, y1))


def test_disks_in_window_by_hand():
    window = (0.0, 10.0, 0.0, 5.0)
    positions = [
        [5.0, 2.0],      # inside
        [-0.5, 2.0],     # centre outside, overlaps the left edge
        [-1.0, 2.0],     # touches the left edge
        [-1.01, 2.0],    # just misses
        [5.0, 6.2],      # overlaps the top edge
        [-0.8, -0.8],    # near the corner, bounding box overlaps, disk misses
        [-0.6, -0.6],    # overlaps the corner
        [30.0, 30.0],    # far away, larger than the window but not overlapping it
    ]
    radii = [1.0, 1.0, 1.0, 1.0, 1.5, 1.0, 1.0, 20.0]
    assert disks_in_window(positions, radii, window).tolist() == [0, 1, 2, 4, 6]
    # a disk containing the whole window intersects it
    assert disks_in_window([[5.0, 2.0]], [100.0], window).tolist() == [0]


def test_disks_in_window_agrees_with_case_analysis(bidisperse_heap):
    window = (-3.0, 1.5, 2.0, 6.5)
    selected = disks_in_window(bidisperse_heap.positions, bidisperse_heap.radii, window)
    expected = [i for i, ((x, y), r) in enumerate(zip(bidisperse_heap.positions,
                                                       bidisperse_heap.radii))
                if reference_intersects(x, y, r, window)]
    assert selected.tolist() == expected
    assert 0 < len(expected) < bidisperse_heap.n


@pytest.mark.parametrize("window", [(1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 2.0, 2.0),
                                    (0.0, 1.0, 0.0), (0.0, np.nan, 0.0, 1.0), "abcd"])
def test_malformed_window_is_a_configuration_error(bidisperse_heap, window):
    with pytest.raises(btr.ConfigurationError):
        render(bidisperse_heap, window=window)


def test_window_draws_only_intersecting_disks(bidisperse_heap):
    window = (-2.0, 2.0, 0.0, 3.0)
    figure = render(bidisperse_heap, width_px=300, window=window)
    ax = figure.axes[0]
    expected = disks_in_window(bidisperse_heap.positions, bidisperse_heap.radii, window)
    assert drawn_disk_count(ax) == len(expected) < bidisperse_heap.n
    offsets = disk_collections(ax)[0].get_offsets()
    assert np.array_equal(offsets, bidisperse_heap.positions[expected])
    assert ax.get_xlim() == (-2.0, 2.0) and ax.get_ylim() == (0.0, 3.0)


def test_closeups_add_one_panel_each_and_outline_regions(tmp_path, bidisperse_heap):
    regions = [(-4.0, 0.0, 0.0, 3.0), (0.0, 4.0, 0.0, 3.0), (-1.0, 1.0, 5.0, 7.0)]
    path = tmp_path / "closeups.png"
    figure = render(bidisperse_heap, path, width_px=600, closeups=regions, title="heap")
    assert len(figure.axes) == 1 + len(regions)
    overview, *panels = figure.axes
    outlines = [p for p in overview.patches if isinstance(p, Rectangle)]
    assert [(r.get_x(), r.get_x() + r.get_width(), r.get_y(), r.get_y() + r.get_height())
            for r in outlines] == regions
    for panel, region in zip(panels, regions):
        assert panel.get_xlim() == region[:2] and panel.get_ylim() == region[2:]
        expected = disks_in_window(bidisperse_heap.positions, bidisperse_heap.radii, region)
        assert drawn_disk_count(panel) == len(expected)
        # the panel is below the overview
        assert panel.get_position().y1 < overview.get_position().y0
    assert imread(path).shape[:2] == pixel_size(figure)[::-1]


def test_closeups_with_continuous_colours_add_a_colorbar(polydisperse_box):
    figure = render(polydisperse_box, width_px=500, closeups=[(0, 5, 0, 5)], color_by="order")
    assert [ax.get_label() for ax in figure.axes] == ["overview", "close-up 1", "colorbar"]


def test_a_single_region_is_not_taken_for_closeups(bidisperse_heap):
    with pytest.raises(btr.ConfigurationError, match="list"):
        render(bidisperse_heap, closeups=(0.0, 1.0, 0.0, 1.0))


# --- containers ------------------------------------------------------------------------


def test_box_walls_are_drawn(tmp_path, polydisperse_box):
    path = tmp_path / "box.png"
    figure = render(polydisperse_box, path, width_px=500, color_by="none")
    ax = figure.axes[0]
    walls = [line for line in ax.lines if line.get_label() == "wall"]
    assert sorted(line.get_xdata()[0] for line in walls) == [0.0, 20.0]
    assert all(line.get_xdata()[0] == line.get_xdata()[1] for line in walls)
    floors = [line for line in ax.lines if line.get_label() == "floor"]
    assert len(floors) == 1 and floors[0].get_ydata()[0] == 0
    # in the picture: above the packing, the wall columns are dark and the
    # middle of the box is white
    image = imread(path)[..., :3].mean(axis=2)
    height_px = image.shape[0]
    top = float(np.max(polydisperse_box.positions[:, 1] + polydisperse_box.radii))
    y_above = 0.5 * (top + ax.get_ylim()[1])
    for x in (0.0, 20.0, 10.0):
        column, row = ax.transData.transform((x, y_above))
        row = int(height_px - row)
        pixels = image[row, int(column) - 1:int(column) + 2]
        if x == 10.0:
            assert pixels.min() > 0.95
        else:
            assert pixels.min() < 0.3


def test_open_floor_has_no_walls(bidisperse_heap):
    ax = render(bidisperse_heap, width_px=300).axes[0]
    assert [line.get_label() for line in ax.lines] == ["floor"]


def test_periodic_cell_edges_are_dashed_and_images_drawn(periodic_bed):
    ax = render(periodic_bed, width_px=400).axes[0]
    edges = [line for line in ax.lines if line.get_label() == "periodic edge"]
    assert sorted(line.get_xdata()[0] for line in edges) == [0.0, 20.0]
    assert all(line.get_linestyle() == "--" for line in edges)
    x, r = periodic_bed.positions[:, 0], periodic_bed.radii
    crossing = int(np.sum(x - r < 0) + np.sum(x + r > 20.0))
    assert crossing > 0
    assert drawn_disk_count(ax) == periodic_bed.n + crossing


# --- axes and global state ---------------------------------------------------------------


def test_render_into_given_axes(tmp_path, bidisperse_heap):
    figure = Figure(figsize=(4, 3), dpi=50)
    ax = figure.add_subplot()
    path = tmp_path / "into_axes.png"
    returned = render(bidisperse_heap, path, ax=ax, title="given axes", color_by="none")
    assert returned is figure
    assert drawn_disk_count(ax) == bidisperse_heap.n
    assert ax.get_title() == "given axes"
    assert imread(path).shape[:2] == (150, 200)
    with pytest.raises(btr.ConfigurationError, match="closeups"):
        render(bidisperse_heap, ax=ax, closeups=[(0, 1, 0, 1)])


def test_three_dimensional_packing_is_refused():
    packing = btr.Packing(np.zeros((1, 3)) + [0, 0, 1], [1.0], np.full((1, 3), -1),
                          {"container": {"kind": "open"}})
    with pytest.raises(btr.ConfigurationError, match="2D"):
        render(packing)


def test_empty_packing_draws_floor_only(bidisperse_heap):
    packing = btr.Packing(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2), dtype=int),
                          {"container": {"kind": "box", "width": 10.0}})
    ax = render(packing, width_px=200).axes[0]
    assert drawn_disk_count(ax) == 0
    assert sorted(line.get_label() for line in ax.lines) == ["floor", "wall", "wall"]


def test_pyplot_and_the_backend_are_untouched():
    code = ("import matplotlib, sys; backend = matplotlib.rcParams._get_backend_or_none(); "
            "import btr, btr.pictures; "
            "p = btr.Simulation(btr.Box(5.0), seed=1).deposit(5, btr.Monodisperse(1.0)).packing; "
            "btr.pictures.render(p, width_px=100); "
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'; "
            "assert matplotlib.rcParams._get_backend_or_none() == backend, 'backend changed'; "
            "print('ok')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
