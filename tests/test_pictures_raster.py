"""Tests of btr.backend.raster and of the raster path of the 2D pictures:
disks drawn into pixels by exact coverage."""
import importlib
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.collections import EllipseCollection
from matplotlib.image import AxesImage

import btr
from btr.backend.raster import disk_rectangle_area, finish_rgba, raster_disks
from btr.pictures import render, render2d

# the module (the package's attribute of that name is the function)
render2d_module = importlib.import_module("btr.pictures.render2d")

GREY = (0.45, 0.45, 0.45, 1.0)


def rasterize(centres, radii, shape, fill=GREY, edge=(0.0, 0.0, 0.0, 0.0), edge_width=0.0):
    """(premultiplied image (H, W, 4), disks drawn) for disks in pixel units."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    n = len(centres)
    image = np.zeros(shape + (4,))
    drawn = raster_disks(np.ascontiguousarray(centres[:, 0]), np.ascontiguousarray(centres[:, 1]),
                         np.asarray(radii, dtype=float).reshape(n), np.tile(fill, (n, 1)),
                         np.tile(edge, (n, 1)), np.full(n, float(edge_width)), image)
    return image, drawn


def segment_area(r, h):
    """Area of the disk of radius r beyond a chord at distance h from its centre."""
    return r * r * math.acos(h / r) - h * math.sqrt(r * r - h * h)


# --- the closed form ----------------------------------------------------------


@pytest.mark.parametrize("r", [0.01, 0.3, 1.0, 7.5, 1000.0])
def test_rectangle_area_of_whole_half_and_quarter_disks(r):
    big = 3.0 * r
    assert disk_rectangle_area(0.0, 0.0, r, -big, big, -big, big) == pytest.approx(math.pi * r * r)
    assert disk_rectangle_area(0.0, 0.0, r, -big, 0.0, -big, big) == pytest.approx(
        0.5 * math.pi * r * r)
    assert disk_rectangle_area(0.0, 0.0, r, 0.0, big, -big, 0.0) == pytest.approx(
        0.25 * math.pi * r * r)
    # a band between two chords, horizontal and vertical
    band = math.pi * r * r - segment_area(r, 0.5 * r) - segment_area(r, 0.2 * r)
    assert disk_rectangle_area(0.0, 0.0, r, -big, big, -0.2 * r, 0.5 * r) == pytest.approx(band)
    assert disk_rectangle_area(0.0, 0.0, r, -0.2 * r, 0.5 * r, -big, big) == pytest.approx(band)


def test_rectangle_area_of_a_corner_square_by_hand():
    # the unit disk and [0, 1]^2 minus the square's corner outside the disk:
    # a quarter disk; and [0.6, 1] x [0, 0.8] holds the part right of x = 0.6
    # below y = 0.8 (where the circle passes through (0.6, 0.8))
    assert disk_rectangle_area(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0) == pytest.approx(math.pi / 4)
    assert disk_rectangle_area(0.0, 0.0, 1.0, 0.6, 1.0, 0.0, 0.8) == pytest.approx(
        0.5 * segment_area(1.0, 0.6))
    assert disk_rectangle_area(0.0, 0.0, 1.0, 2.0, 3.0, -1.0, 1.0) == 0.0


coordinate = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(cx=coordinate, cy=coordinate, r=st.floats(0.05, 3.0), x0=coordinate, y0=coordinate,
       w=st.floats(0.0, 4.0), h=st.floats(0.0, 4.0), cut=st.floats(0.0, 1.0))
def test_rectangle_area_is_additive_and_bounded(cx, cy, r, x0, y0, w, h, cut):
    area = disk_rectangle_area(cx, cy, r, x0, x0 + w, y0, y0 + h)
    assert -1e-12 <= area <= min(w * h, math.pi * r * r) + 1e-9
    xm = x0 + cut * w
    left = disk_rectangle_area(cx, cy, r, x0, xm, y0, y0 + h)
    right = disk_rectangle_area(cx, cy, r, xm, x0 + w, y0, y0 + h)
    assert left + right == pytest.approx(area, abs=1e-9)
    # the mirror image in x gives the same area
    assert disk_rectangle_area(-cx, cy, r, -x0 - w, -x0, y0, y0 + h) == pytest.approx(
        area, abs=1e-9)


def test_rectangle_area_agrees_with_sampling():
    rng = np.random.default_rng(5)
    cx, cy, r = 0.3, -0.2, 1.3
    x0, x1, y0, y1 = -0.5, 1.5, -1.0, 0.4
    points = rng.uniform((x0, y0), (x1, y1), size=(400_000, 2))
    inside = np.mean(np.hypot(points[:, 0] - cx, points[:, 1] - cy) < r)
    sampled = inside * (x1 - x0) * (y1 - y0)
    assert disk_rectangle_area(cx, cy, r, x0, x1, y0, y1) == pytest.approx(sampled, abs=0.01)


# --- pixels -------------------------------------------------------------------


@pytest.mark.parametrize("r", [0.05, 0.3, 0.5, 1.0, 3.7, 12.25])
def test_a_disk_inside_the_image_covers_pi_r_squared_pixels(r):
    image, drawn = rasterize([(20.37, 19.81)], [r], (40, 41))
    assert drawn == 1
    assert image[..., 3].sum() == pytest.approx(math.pi * r * r, rel=1e-12)
    assert image[..., 3].max() <= 1.0 + 1e-12
    # colour channels carry the same weight times the grey
    assert image[..., 0].sum() == pytest.approx(0.45 * math.pi * r * r, rel=1e-12)


def test_pixels_well_inside_are_full_and_outside_empty():
    image, _ = rasterize([(10.0, 10.0)], [6.0], (20, 20))
    alpha = image[..., 3]
    rows, cols = np.mgrid[0:20, 0:20]
    # pixel centres at (col + 0.5, row + 0.5)
    distance = np.hypot(cols + 0.5 - 10.0, rows + 0.5 - 10.0)
    assert np.all(alpha[distance < 6.0 - 0.71] == 1.0)
    assert np.all(alpha[distance > 6.0 + 0.71] == 0.0)
    partial = (alpha > 0.0) & (alpha < 1.0)
    assert partial.any() and np.all(np.abs(distance[partial] - 6.0) < 0.71)


def test_a_small_disk_at_a_pixel_corner_splits_in_four():
    image, _ = rasterize([(5.0, 7.0)], [0.4], (10, 10))
    alpha = image[..., 3]
    quarter = math.pi * 0.16 / 4
    assert alpha[6:8, 4:6] == pytest.approx(np.full((2, 2), quarter))
    assert alpha.sum() == pytest.approx(4 * quarter)


def test_a_disk_on_a_pixel_boundary_splits_in_two():
    image, _ = rasterize([(3.0, 2.5)], [0.5], (5, 6))
    alpha = image[..., 3]
    assert alpha[2, 2] == pytest.approx(math.pi / 8)
    assert alpha[2, 3] == pytest.approx(math.pi / 8)
    assert np.count_nonzero(alpha) == 2


def test_a_pixel_sized_disk_at_a_pixel_centre_stays_in_it():
    image, _ = rasterize([(2.5, 1.5)], [0.5], (3, 5))
    alpha = image[..., 3]
    assert alpha[1, 2] == pytest.approx(math.pi / 4)
    assert np.count_nonzero(alpha) == 1


def test_disks_crossing_the_image_edges_are_clipped_there():
    height, width = 12, 16
    centres = [(0.3, 6.0), (15.0, 11.5), (8.0, -1.0), (-0.5, -0.5)]
    radii = [2.0, 1.7, 1.5, 1.0]
    for centre, r in zip(centres, radii):
        image, drawn = rasterize([centre], [r], (height, width))
        expected = disk_rectangle_area(centre[0], centre[1], r, 0.0, width, 0.0, height)
        assert drawn == 1
        assert image[..., 3].sum() == pytest.approx(expected, rel=1e-12)
        assert 0.0 < expected < math.pi * r * r


def test_disks_outside_the_image_draw_nothing():
    image, drawn = rasterize([(-3.0, 4.0), (4.0, 12.0), (30.0, 30.0)], [1.0, 1.0, 2.0],
                             (10, 10))
    assert drawn == 0
    assert not image.any()


def test_many_disks_smaller_than_a_pixel_keep_their_total_area():
    # a dense triangular arrangement of disks of diameter 0.3 px
    rng = np.random.default_rng(3)
    xs, ys = np.meshgrid(np.arange(0.2, 30.0, 0.31), np.arange(0.2, 20.0, 0.31 * math.sqrt(3) / 2))
    xs[1::2] += 0.155
    centres = np.column_stack([xs.ravel(), ys.ravel()]) + rng.uniform(-1e-3, 1e-3, (xs.size, 2))
    radii = np.full(len(centres), 0.149)
    image, _ = rasterize(centres, radii, (20, 31))
    inside = np.array([disk_rectangle_area(x, y, r, 0.0, 31.0, 0.0, 20.0)
                       for (x, y), r in zip(centres, radii)])
    assert image[..., 3].sum() == pytest.approx(inside.sum(), rel=1e-10)
    # the coverage of a pixel is the packing fraction there, never above 1
    alpha = image[2:18, 2:28, 3]
    assert alpha.max() <= 1.0
    fraction = math.pi * 0.149 ** 2 / (0.31 * 0.31 * math.sqrt(3) / 2)
    assert alpha.mean() == pytest.approx(fraction, rel=0.02)


def test_outlines_are_a_ring_centred_on_the_circle():
    black = (0.0, 0.0, 0.0, 1.0)
    r, w = 6.0, 1.0
    ring = math.pi * ((r + w / 2) ** 2 - (r - w / 2) ** 2)
    hollow, _ = rasterize([(10.2, 9.9)], [r], (20, 21), fill=(0.0, 0.0, 0.0, 0.0), edge=black,
                          edge_width=w)
    assert hollow[..., 3].sum() == pytest.approx(ring, rel=1e-12)
    assert hollow[10, 10, 3] == 0.0   # the middle stays empty
    filled, _ = rasterize([(10.2, 9.9)], [r], (20, 21), fill=(1.0, 1.0, 1.0, 1.0), edge=black,
                          edge_width=w)
    assert filled[..., 3].sum() == pytest.approx(math.pi * (r + w / 2) ** 2, rel=1e-12)
    # white fill out to r - w/2, black ring: the colour sum is the fill's area
    assert filled[..., 0].sum() == pytest.approx(math.pi * (r - w / 2) ** 2, rel=1e-12)
    # an invisible outline neither draws nor shrinks the fill
    plain, _ = rasterize([(10.2, 9.9)], [r], (20, 21), edge=(0.0, 0.0, 0.0, 0.0), edge_width=w)
    assert plain[..., 3].sum() == pytest.approx(math.pi * r * r, rel=1e-12)


def test_finish_rgba_straightens_colours_and_clips_overlaps():
    image, _ = rasterize([(5.0, 5.0), (5.5, 5.0)], [3.0, 3.0], (10, 10),
                         fill=(0.2, 0.4, 0.6, 1.0))
    assert image[5, 5, 3] == pytest.approx(2.0)   # two disks over one pixel
    rgba = finish_rgba(image)
    assert rgba.dtype == np.uint8
    assert rgba[5, 5].tolist() == [51, 102, 153, 255]
    assert rgba[..., 3].max() == 255
    assert rgba[0, 0].tolist() == [0, 0, 0, 0]
    # a partly covered pixel keeps the disk's colour, its alpha the cover
    edge_pixel = np.argwhere((image[..., 3] > 0.2) & (image[..., 3] < 0.8))[0]
    assert rgba[tuple(edge_pixel)][:3].tolist() == [51, 102, 153]
    assert rgba[tuple(edge_pixel)][3] == round(255 * image[tuple(edge_pixel)][3])


# --- pictures -----------------------------------------------------------------


def canvas_rgb(figure):
    figure.canvas.draw()
    return np.asarray(figure.canvas.buffer_rgba())[..., :3].astype(float) / 255.0


def raster_images(ax):
    return [image for image in ax.get_images() if isinstance(image, AxesImage)]


def test_the_raster_covers_the_disk_area_on_screen():
    # one disk of radius 5 in a box of width 40: on the saved canvas, the
    # darkening summed over the pixels is the disk's area in pixels (its
    # fill of grey 0.45, and its outline of grey 0.1, 1 pixel wide)
    packing = btr.Packing([[20.0, 10.0]], [5.0], np.full((1, 2), -1),
                          {"container": btr.Box(40.0).to_dict()})
    figure = render2d(packing, color_by="none", width_px=800, dpi=100, raster=True)
    ax = figure.axes[0]
    assert len(raster_images(ax)) == 1 and not ax.collections
    rgb = canvas_rgb(figure)
    r_px = 5.0 * ax.bbox.width / np.diff(ax.get_xlim())[0]
    # a box around the disk, clear of walls and ticks
    (left, bottom), (right, top) = ax.transData.transform([(13.0, 2.0), (27.0, 15.2)])
    height = rgb.shape[0]
    crop = rgb[int(height - top):int(height - bottom), int(left):int(right), 0]
    darkening = (1.0 - crop) / (1.0 - 0.45)
    fill = math.pi * (r_px - 0.5) ** 2
    ring = math.pi * ((r_px + 0.5) ** 2 - (r_px - 0.5) ** 2)
    assert darkening.sum() == pytest.approx(fill + ring * 0.9 / 0.55, rel=0.01)
    # and nothing else: the rows below the disk stay white
    below = ax.transData.transform([(20.0, 4.0)])[0]
    assert np.all(rgb[int(height - below[1]):int(height - bottom), int(left):int(right)] == 1.0)


def test_raster_and_patches_look_alike():
    packing = btr.Simulation(btr.Box(30.0), seed=4).deposit(150, btr.Discrete([0.5, 1.0])).packing
    patches = render2d(packing, width_px=600, raster=False)
    raster = render2d(packing, width_px=600, raster=True)
    assert raster_images(raster.axes[0]) and not raster.axes[0].collections
    assert patches.axes[0].collections and not raster_images(patches.axes[0])
    difference = np.abs(canvas_rgb(patches) - canvas_rgb(raster))
    # the outlines of small disks differ by antialiasing, not by place
    assert difference.mean() < 0.02
    assert np.mean(difference > 0.25) < 0.02


def test_surface_highlight_in_the_raster():
    packing = btr.Simulation(btr.OpenFloor(), seed=1).deposit(200, btr.Discrete([0.5, 1.0])).packing
    patches = render2d(packing, highlight_surface=True, width_px=500, raster=False)
    raster = render2d(packing, highlight_surface=True, width_px=500, raster=True)
    difference = np.abs(canvas_rgb(patches) - canvas_rgb(raster))
    assert difference.mean() < 0.02


def test_large_panels_switch_to_the_raster(monkeypatch):
    packing = btr.Simulation(btr.Box(20.0), seed=2).deposit(120, btr.Uniform(0.4, 1.0)).packing
    monkeypatch.setattr(render2d_module, "RASTER_MIN_DISKS", 100)
    figure = render(packing, width_px=400, closeups=[(0.0, 5.0, 0.0, 5.0)])
    overview, closeup = figure.axes[:2]
    assert raster_images(overview) and not any(
        isinstance(c, EllipseCollection) for c in overview.collections)
    # the close-up shows fewer than 100 disks: patches
    assert not raster_images(closeup)
    assert any(isinstance(c, EllipseCollection) for c in closeup.collections)
    assert "colorbar" in [ax.get_label() for ax in figure.axes]


def test_periodic_images_are_rastered_on_both_sides():
    cell = btr.PeriodicBox(20.0)
    packing = btr.Packing([[0.5, 1.0], [10.0, 1.0]], [1.0, 1.0], np.full((2, 2), -1),
                          {"container": cell.to_dict()})
    figure = render2d(packing, color_by="none", width_px=800, raster=True)
    ax = figure.axes[0]
    (image,) = raster_images(ax)
    alpha = image.get_array()[..., 3] / 255.0
    x_left, x_right, _, _ = image.get_extent()
    columns = x_left + (np.arange(alpha.shape[1]) + 0.5) * (x_right - x_left) / alpha.shape[1]
    column_area = alpha.sum(axis=0)
    scale = alpha.shape[1] / (x_right - x_left)
    _, _, y_bottom, y_top = image.get_extent()
    beyond_left = column_area[columns < 0.0].sum() / scale ** 2
    before_right = column_area[(columns > 19.0) & (columns < 20.0)].sum() / scale ** 2
    # the disk at x = 0.5 reaches 0.5 past x = 0 (plus half its outline,
    # min(1, 0.08 diameter) pixels); its image at x = 20.5 as much inside
    # the cell, up to x = 20
    outer = 1.0 + 0.5 * min(1.0, 0.16 * scale) / scale
    expected = segment_area(outer, 0.5)
    assert beyond_left == pytest.approx(expected, rel=0.02)
    assert before_right == pytest.approx(expected, rel=0.02)
    # the image is cut by the right edge of the picture
    image_area = disk_rectangle_area(20.5, 1.0, outer, x_left, x_right, y_bottom, y_top)
    assert image_area < math.pi * outer ** 2
    assert alpha.sum() / scale ** 2 == pytest.approx(2 * math.pi * outer ** 2 + image_area,
                                                     rel=0.01)


def test_raster_is_a_2d_option_only():
    spheres = btr.Packing([[1, 1, 1]], [1.0], np.full((1, 3), -2),
                          {"container": btr.Box(4.0, 4.0).to_dict()})
    with pytest.raises(btr.ConfigurationError, match="raster is for 2D"):
        render(spheres, raster=True)


@settings(max_examples=60, deadline=None)
@given(cx=st.floats(-2.0, 14.0), cy=st.floats(-2.0, 10.0), r=st.floats(0.02, 7.0),
       edge_width=st.sampled_from([0.0, 0.6, 1.0, 3.0]))
def test_every_pixel_gets_its_exact_area(cx, cy, r, edge_width):
    # the row-wise kernel against the closed form evaluated pixel by pixel
    image, _ = rasterize([(cx, cy)], [r], (8, 12), fill=(1.0, 1.0, 1.0, 1.0),
                         edge=(0.0, 0.0, 0.0, 1.0), edge_width=edge_width)
    inner, outer = max(r - edge_width / 2, 0.0), r + edge_width / 2
    for row in range(8):
        for col in range(12):
            fill = disk_rectangle_area(cx, cy, inner, col, col + 1, row, row + 1)
            total = disk_rectangle_area(cx, cy, outer, col, col + 1, row, row + 1)
            assert image[row, col, 0] == pytest.approx(fill, abs=1e-9)
            assert image[row, col, 3] == pytest.approx(total, abs=1e-9)
