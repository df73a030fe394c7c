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


@jit_inline
def _pixel_cover(dx0, dy0, r):
    """Fraction of the unit pixel ``[dx0, dx0 + 1] x [dy0, dy0 + 1]``
    (relative to the disk centre) inside the disk of radius ``r``: 0 or 1
    without the closed form when the pixel is clear of the edge."""
    dx1 = dx0 + 1.0
    dy1 = dy0 + 1.0
    near_x = max(dx0, min(0.0, dx1))
    near_y = max(dy0, min(0.0, dy1))
    far_x = max(abs(dx0), abs(dx1))
    far_y = max(abs(dy0), abs(dy1))
    r2 = r * r
    cover = 0.0
    if near_x * near_x + near_y * near_y < r2:
        if far_x * far_x + far_y * far_y <= r2:
            cover = 1.0
        else:
            cover = min(_rectangle_area(dx0, dx1, dy0, dy1, r), 1.0)
    return cover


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
            for row in range(row0, row1 + 1):
                dy0 = row - cy[k]
                for col in range(col0, col1 + 1):
                    dx0 = col - cx[k]
                    cover_inner = _pixel_cover(dx0, dy0, inner) if fill_alpha > 0.0 else 0.0
                    if edge_alpha > 0.0:
                        ring = _pixel_cover(dx0, dy0, outer)
                        if fill_alpha > 0.0:
                            ring -= cover_inner
                        else:
                            ring -= _pixel_cover(dx0, dy0, inner)
                        ring = max(ring, 0.0)
                    else:
                        ring = 0.0
                    weight_fill = fill_alpha * cover_inner
                    weight_edge = edge_alpha * ring
                    if weight_fill > 0.0 or weight_edge > 0.0:
                        for channel in range(3):
                            image[row, col, channel] += (weight_fill * fill[k, channel]
                                                         + weight_edge * edge[k, channel])
                        image[row, col, 3] += weight_fill + weight_edge
    return drawn


def finish_rgba(image):
    """Straight (not premultiplied) RGBA of an image from
    :func:`raster_disks`, alpha clipped to 1 where disks overlap.

    Args:
        image: (H, W, 4) float64 premultiplied RGBA.

    Returns:
        numpy.ndarray of float64, shape (H, W, 4): colours in [0, 1] and
        alpha the covered fraction of each pixel (at most 1).

    Examples
    --------
    >>> image = np.zeros((1, 2, 4))
    >>> image[0, 0] = [0.25, 0.25, 0.25, 0.5]     # half covered, grey 0.5
    >>> finish_rgba(image)[0].tolist()
    [[0.5, 0.5, 0.5, 0.5], [0.0, 0.0, 0.0, 0.0]]
    """
    alpha = image[..., 3]
    out = np.zeros_like(image)
    covered = alpha > 0.0
    out[covered, :3] = image[covered, :3] / alpha[covered, None]
    np.clip(out[..., :3], 0.0, 1.0, out=out[..., :3])
    out[..., 3] = np.minimum(alpha, 1.0)
    return out
