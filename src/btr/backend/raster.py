"""Disks drawn to scale into a pixel grid, with the exact area each covers.

The pictures of large 2D packings (:mod:`btr.pictures.render2d`) draw their
disks with :func:`raster_disks` into an RGBA array instead of handing one
patch per disk to matplotlib.  A pixel receives from a disk the colour of
the disk weighted by the exact area of the pixel the disk covers (a closed
form, :func:`_quadrant_area`), so edges are antialiased by coverage and a
disk smaller than a pixel adds its area fraction: the colour sums of a
picture keep the packing's areas.

Coordinates are in pixels: pixel ``(row, col)`` is the unit square
``[col, col + 1] x [row, row + 1]``, row 0 at the bottom (the image is
shown with ``origin="lower"``).
"""
import math

import numpy as np

from .jit import jit, jit_inline

__all__ = ["raster_disks", "disk_rectangle_area", "finish_rgba"]


@jit_inline
def _quadrant_area(x, y, r):
    """Area of the disk of radius ``r`` centred at the origin inside the
    quadrant ``X <= x, Y <= y`` (pixel units squared).

    Integrates, over the columns ``X`` from ``-r`` to ``x``, the length of
    ``[-s, s] ∩ (-inf, y]`` with ``s = sqrt(r**2 - X**2)``: that length is
    ``s + y`` where ``|X| <= a = sqrt(r**2 - y**2)``, and ``2 s`` (``y > 0``)
    or ``0`` (``y < 0``) outside; ``P`` is the antiderivative of ``s``.
    """
    area = 0.0
    if r > 0.0 and x > -r and y > -r:
        r2 = r * r
        xc = min(x, r)
        quarter = 0.25 * math.pi * r2            # -P(-r)
        px = 0.5 * (xc * math.sqrt(max(r2 - xc * xc, 0.0))
                    + r2 * math.asin(max(-1.0, min(1.0, xc / r))))
        half_columns = px + quarter              # integral of s from -r to x
        if y >= r:
            area = 2.0 * half_columns
        else:
            a = math.sqrt(max(r2 - y * y, 0.0))
            # integral of s over [-r, min(x, -a)] and over [a, x]
            left = min(xc, -a)
            outside = 0.5 * (left * math.sqrt(max(r2 - left * left, 0.0))
                             + r2 * math.asin(max(-1.0, min(1.0, left / r)))) + quarter
            if xc > a:
                pa = 0.5 * (a * math.sqrt(max(r2 - a * a, 0.0))
                            + r2 * math.asin(max(-1.0, min(1.0, a / r))))
                outside += px - pa
            inside_length = max(0.0, min(xc, a) + a)
            if y > 0.0:
                area = half_columns + outside + y * inside_length
            else:
                area = half_columns - outside + y * inside_length
    return area


@jit_inline
def _rectangle_area(x0, x1, y0, y1, r):
    """Area of the disk of radius ``r`` at the origin inside
    ``[x0, x1] x [y0, y1]`` (``x0 <= x1``, ``y0 <= y1``)."""
    area = (_quadrant_area(x1, y1, r) - _quadrant_area(x0, y1, r)
            - _quadrant_area(x1, y0, r) + _quadrant_area(x0, y0, r))
    return max(area, 0.0)


@jit
def disk_rectangle_area(cx, cy, r, x0, x1, y0, y1):
    """Exact area of the disk of centre ``(cx, cy)`` and radius ``r``
    inside the rectangle ``[x0, x1] x [y0, y1]`` (any consistent length
    unit; ``x0 <= x1``, ``y0 <= y1``).

    Examples
    --------
    >>> round(disk_rectangle_area(0.0, 0.0, 1.0, 0.0, 5.0, -5.0, 5.0), 12)  # half
    1.570796326795
    """
    return _rectangle_area(x0 - cx, x1 - cx, y0 - cy, y1 - cy, r)


@jit_inline
def _antiderivative(x, r):
    """``P(x)``, the integral of ``sqrt(r**2 - X**2)`` from 0 to ``x``
    clamped to ``[-r, r]``: the half-area under the circle's upper arc."""
    xc = max(-r, min(x, r))
    return 0.5 * (xc * math.sqrt(max(r * r - xc * xc, 0.0))
                  + r * r * math.asin(max(-1.0, min(1.0, xc / r))))


@jit_inline
def _quadrant_area_from(x, px, y, a, pa, r):
    """:func:`_quadrant_area` from precomputed ``px = P(x)``, ``a =
    sqrt(r**2 - y**2)`` and ``pa = P(a)``: no square root or arc sine, so a
    row of pixels costs one ``P`` per pixel edge and one per row edge."""
    area = 0.0
    if x > -r and y > -r:
        quarter = 0.25 * math.pi * r * r
        xc = min(x, r)
        half_columns = px + quarter
        if y >= r:
            area = 2.0 * half_columns
        else:
            outside = (px if xc < -a else -pa) + quarter
            if xc > a:
                outside += px - pa
            inside_length = max(0.0, min(xc, a) + a)
            if y > 0.0:
                area = half_columns + outside + y * inside_length
            else:
                area = half_columns - outside + y * inside_length
    return area


@jit
def raster_disks(cx, cy, radii, fill, edge, edge_width, image):
    """Add disks to a premultiplied RGBA image, by exact pixel coverage.

    Each disk ``k`` is filled with ``fill[k]`` out to ``radii[k] -
    edge_width[k] / 2`` and, when ``edge_width[k] > 0``, outlined with
    ``edge[k]`` on the ring from ``radii[k] - edge_width[k] / 2`` to
    ``radii[k] + edge_width[k] / 2`` (a stroke centred on the circle, as
    matplotlib draws one).  A pixel receives ``colour * alpha * area`` in
    its colour channels and ``alpha * area`` in its alpha channel, ``area``
    the exact fraction of the pixel the fill (or the ring) covers; disks
    that do not overlap so add up to their true areas.  Disks crossing the
    image edges are clipped there.

    Pixels clear of a circle are 0 or 1 at once; the others take the closed
    form, its values at pixel edges shared along a row (so the areas of a
    row add up exactly).

    Args:
        cx, cy: (N,) float64, disk centres in pixels (x to the right from
            the left edge, y up from the bottom edge).
        radii: (N,) float64, disk radii in pixels (>= 0).
        fill: (N, 4) float64, fill RGBA in [0, 1] (alpha 0: hollow).
        edge: (N, 4) float64, outline RGBA in [0, 1].
        edge_width: (N,) float64, outline widths in pixels (0: none).
        image: (H, W, 4) float64, premultiplied RGBA accumulated in place
            (row 0 at the bottom).

    Returns:
        The number of disks that touch the image.
    """
    height = image.shape[0]
    width = image.shape[1]
    # coverage of the current row by the fill circle (0) and the outline's
    # outer circle (1)
    cover = np.zeros((2, width))
    drawn = 0
    for k in range(cx.shape[0]):
        # an invisible outline does not shrink the fill
        half = 0.5 * edge_width[k] if edge[k, 3] > 0.0 else 0.0
        inner = max(radii[k] - half, 0.0) if half > 0.0 else radii[k]
        outer = radii[k] + half
        col0 = max(int(math.floor(cx[k] - outer)), 0)
        col1 = min(int(math.floor(cx[k] + outer)), width - 1)
        row0 = max(int(math.floor(cy[k] - outer)), 0)
        row1 = min(int(math.floor(cy[k] + outer)), height - 1)
        if outer > 0.0 and col0 <= col1 and row0 <= row1:
            drawn += 1
            fill_alpha = fill[k, 3]
            edge_alpha = edge[k, 3] if half > 0.0 else 0.0
            passes = 2 if edge_alpha > 0.0 else 1
            for row in range(row0, row1 + 1):
                y0 = row - cy[k]
                y1 = (row + 1) - cy[k]
                for which in range(passes):
                    r = inner if which == 0 else outer
                    r2 = r * r
                    # the row's edges: chord half-widths and their P
                    a0 = math.sqrt(max(r2 - y0 * y0, 0.0))
                    a1 = math.sqrt(max(r2 - y1 * y1, 0.0))
                    pa0 = _antiderivative(a0, r) if r > 0.0 else 0.0
                    pa1 = _antiderivative(a1, r) if r > 0.0 else 0.0
                    near_y = max(y0, min(0.0, y1))
                    far_y = max(abs(y0), abs(y1))
                    have_left = False
                    strip_left = 0.0
                    for col in range(col0, col1 + 1):
                        x0 = col - cx[k]
                        x1 = (col + 1) - cx[k]
                        near_x = max(x0, min(0.0, x1))
                        far_x = max(abs(x0), abs(x1))
                        value = 0.0
                        if r > 0.0 and near_x * near_x + near_y * near_y < r2:
                            if far_x * far_x + far_y * far_y <= r2:
                                value = 1.0
                                have_left = False
                            else:
                                if not have_left:
                                    p_left = _antiderivative(x0, r)
                                    strip_left = (_quadrant_area_from(x0, p_left, y1, a1, pa1, r)
                                                  - _quadrant_area_from(x0, p_left, y0, a0, pa0,
                                                                        r))
                                p_right = _antiderivative(x1, r)
                                strip_right = (_quadrant_area_from(x1, p_right, y1, a1, pa1, r)
                                               - _quadrant_area_from(x1, p_right, y0, a0, pa0, r))
                                value = min(max(strip_right - strip_left, 0.0), 1.0)
                                strip_left = strip_right
                                have_left = True
                        else:
                            have_left = False
                        cover[which, col] = value
                for col in range(col0, col1 + 1):
                    cover_fill = cover[0, col]
                    ring = max(cover[1, col] - cover_fill, 0.0) if passes == 2 else 0.0
                    weight_fill = fill_alpha * cover_fill
                    weight_edge = edge_alpha * ring
                    if weight_fill > 0.0 or weight_edge > 0.0:
                        for channel in range(3):
                            image[row, col, channel] += (weight_fill * fill[k, channel]
                                                         + weight_edge * edge[k, channel])
                        image[row, col, 3] += weight_fill + weight_edge
    return drawn


@jit
def _straight_rgba8(image, out):
    """Fill ``out`` (H, W, 4) uint8 with the straight RGBA of ``image``."""
    for row in range(image.shape[0]):
        for col in range(image.shape[1]):
            alpha = image[row, col, 3]
            if alpha > 0.0:
                for channel in range(3):
                    value = image[row, col, channel] / alpha
                    out[row, col, channel] = int(min(max(value, 0.0), 1.0) * 255.0 + 0.5)
                out[row, col, 3] = int(min(alpha, 1.0) * 255.0 + 0.5)
            else:
                for channel in range(4):
                    out[row, col, channel] = 0
    return out


def finish_rgba(image):
    """Straight (not premultiplied) 8-bit RGBA of an image from
    :func:`raster_disks`, alpha clipped to 1 where disks overlap.

    Args:
        image: (H, W, 4) float64 premultiplied RGBA.

    Returns:
        numpy.ndarray of uint8, shape (H, W, 4): colours (0 to 255) and
        alpha the covered fraction of each pixel (255: fully covered).

    Examples
    --------
    >>> image = np.zeros((1, 2, 4))
    >>> image[0, 0] = [0.25, 0.25, 0.25, 0.5]     # half covered, grey 0.5
    >>> finish_rgba(image)[0].tolist()
    [[128, 128, 128, 128], [0, 0, 0, 0]]
    """
    image = np.ascontiguousarray(image, dtype=np.float64)
    return _straight_rgba8(image, np.empty(image.shape, dtype=np.uint8))
