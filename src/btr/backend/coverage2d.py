"""Which fixed disks can still be touched: angular coverage masks.

A future disk of radius ``probe`` (the smallest radius still to come) touches
a fixed disk ``j`` only with its centre on the circle ``C_j`` of radius
``radius_j + probe`` around ``j``. A point of ``C_j`` is unusable when it lies
strictly inside the exclusion disk (radius ``radius_k + probe``) of another
particle ``k``, below the floor or beyond a wall. ``C_j`` is split into 64
equal angular bins; bit ``b`` of ``mask[j]`` is set once bin ``b`` lies
entirely inside one such region. A disk whose 64 bits are all set can never
be touched again and leaves the surface.

This test is conservative (a bin covered only by the union of two regions
stays unset), so it never removes a particle that could still be touched; it
may keep a few buried ones, which costs time, not correctness. It is exact
for every probe radius >= ``probe``: a larger disk touching ``j`` contains a
probe-sized disk touching ``j`` at the same point.

The kernel gets the masks as one bundle, :data:`Coverage`.
"""
import math
from collections import namedtuple

import numpy as np

from .boundaries import PLANE, TYPE, plane_of
from .table import CYLINDER, HEIGHT, OFFSET, SIZE
from .jit import jit

Coverage = namedtuple("Coverage", "masks in_surface probe")
Coverage.__doc__ = """The coverage state of the fixed disks.

Attributes:
    masks: ``(N,)`` uint64, the covered bins of each fixed disk's circle.
    in_surface: ``(N,)`` bool, True for a disk a future one can still touch
        (it is then in the surface columns).
    probe: the smallest radius still to come (length units).
"""

NBINS = 64
FULL = np.uint64(0xFFFFFFFFFFFFFFFF)
_ONE = np.uint64(1)
_BIN_WIDTH = 2.0 * math.pi / NBINS
# angular safety margin (rad): a bin must be covered by this much more than its width
MARGIN = 1e-9


@jit
def bin_mask(lo, hi):
    """Bits of the bins lying entirely in the open angular interval (lo, hi) (rad)."""
    b0 = int(math.ceil(lo / _BIN_WIDTH))
    b1 = int(math.floor(hi / _BIN_WIDTH)) - 1
    count = b1 - b0 + 1
    if count <= 0:
        return np.uint64(0)
    if count >= NBINS:
        return FULL
    start = ((b0 % NBINS) + NBINS) % NBINS
    bits = (_ONE << np.uint64(count)) - _ONE
    if start == 0:
        return bits
    return (bits << np.uint64(start)) | (bits >> np.uint64(NBINS - start))


# an arc whose half-angle has a cosine above this is narrower than a bin
_COS_BIN = math.cos(_BIN_WIDTH)
# tangents of the bin boundaries inside one octant (bins 1..7 of a quadrant)
_OCTANT_TAN = np.tan(np.arange(1, NBINS // 8) * _BIN_WIDTH)


@jit
def _octant_bin(t):
    """Bin (0..7) of an angle in [0, 45 deg) given by its tangent ``t``."""
    k = 0
    for threshold in _OCTANT_TAN:
        if t >= threshold:
            k += 1
    return k


@jit
def bin_of(vx, vy):
    """Angular bin (0..63) of the direction (vx, vy), without trigonometry.

    Exact up to round-off at bin boundaries; callers shrink arcs by
    :data:`MARGIN` first so that this never matters.
    """
    if vx > 0.0 and vy >= 0.0:
        quadrant, along, across = 0, vx, vy
    elif vx <= 0.0 and vy > 0.0:
        quadrant, along, across = 1, vy, -vx
    elif vx < 0.0 and vy <= 0.0:
        quadrant, along, across = 2, -vx, -vy
    else:
        quadrant, along, across = 3, -vy, vx
    if across < along:
        k = _octant_bin(across / along)
    else:
        k = (NBINS // 4 - 1) - _octant_bin(along / across) if across > 0.0 else 0
    return quadrant * (NBINS // 4) + k


@jit
def _bins_between(ax, ay, bx, by):
    """Bins lying entirely on the counter-clockwise arc from direction A to B,
    the arc first shrunk by :data:`MARGIN` at both ends."""
    first = bin_of(ax - MARGIN * ay, ay + MARGIN * ax) + 1
    last = bin_of(bx + MARGIN * by, by - MARGIN * bx)
    count = ((last - first) % NBINS + NBINS) % NBINS
    if count <= 0:
        return np.uint64(0)
    start = first % NBINS
    bits = (_ONE << np.uint64(count)) - _ONE
    if start == 0:
        return bits
    return (bits << np.uint64(start)) | (bits >> np.uint64(NBINS - start))


@jit
def pair_masks(dx, dy, rho_a, rho_b, want_a=True, want_b=True):
    """Mutual coverage of two fixed disks a (at the origin) and b (at (dx, dy)).

    ``rho_a``, ``rho_b`` are the radii of their probe circles (radius +
    probe). Returns (bins of C_a inside b's exclusion disk, bins of C_b
    inside a's); a side not wanted (``want_a``/``want_b`` False) is returned
    as 0 without being computed. Both arcs end at the two intersection points
    of the circles.
    """
    d2 = dx * dx + dy * dy
    reach = rho_a + rho_b
    if d2 >= reach * reach or d2 <= 0.0:
        return np.uint64(0), np.uint64(0)
    d = math.sqrt(d2)
    ux = dx / d
    uy = dy / d
    along = (rho_a * rho_a - rho_b * rho_b + d2) / (2.0 * d)
    h2 = rho_a * rho_a - along * along
    if h2 <= 0.0:
        return np.uint64(0), np.uint64(0)
    h = math.sqrt(h2)
    # intersection points relative to a: along*u -/+ h*u_perp, u_perp = (-uy, ux)
    p1x = along * ux + h * uy
    p1y = along * uy - h * ux
    p2x = along * ux - h * uy
    p2y = along * uy + h * ux
    # an arc narrower than one bin covers no bin (and its shrunk ends would cross)
    mask_a = np.uint64(0)
    if want_a and along < _COS_BIN * rho_a:
        mask_a = _bins_between(p1x, p1y, p2x, p2y)
    # relative to b the same points, counter-clockwise from p2 to p1
    mask_b = np.uint64(0)
    if want_b and d - along < _COS_BIN * rho_b:
        mask_b = _bins_between(p2x - dx, p2y - dy, p1x - dx, p1y - dy)
    return mask_a, mask_b


@jit
def half_plane_mask(direction, distance, rho):
    """Bins of the circle of radius ``rho`` around the origin beyond the line at
    ``distance`` from the origin, in the direction of angle ``direction`` (rad)."""
    if distance >= rho:
        return np.uint64(0)
    if distance <= -rho:
        return FULL
    alpha = math.acos(distance / rho)
    return bin_mask(direction - alpha + MARGIN, direction + alpha - MARGIN)


@jit
def outside_circle_mask(dx, dy, rho, reach):
    """Bins of the circle of radius ``rho`` around the origin lying entirely
    outside the disk of radius ``reach`` around (dx, dy) (the part of a
    probe circle beyond a drum wall, whose axis is at (dx, dy)).

    The arc outside runs counter-clockwise from the second intersection
    point to the first of :func:`pair_masks`' construction (the arc away
    from the disk's centre)."""
    d2 = dx * dx + dy * dy
    if d2 <= 0.0:
        return FULL if rho > reach else np.uint64(0)
    d = math.sqrt(d2)
    if d + rho <= reach:
        return np.uint64(0)  # the whole circle inside
    if d >= rho + reach or rho >= d + reach:
        return FULL  # the whole circle outside (or around the disk)
    ux = dx / d
    uy = dy / d
    # factored: the drum's radius is large, the gap d - reach small
    along = ((d - reach) * (d + reach) + rho * rho) / (2.0 * d)
    h2 = rho * rho - along * along
    if h2 <= 0.0:
        return np.uint64(0)
    # an arc narrower than one bin covers no bin (its shrunk ends would cross)
    if -along >= _COS_BIN * rho:
        return np.uint64(0)
    h = math.sqrt(h2)
    p1x = along * ux + h * uy
    p1y = along * uy - h * ux
    p2x = along * ux - h * uy
    p2y = along * uy + h * ux
    return _bins_between(p2x, p2y, p1x, p1y)


@jit
def boundary_mask(table, x, y, radius, probe):
    """Bins of ``C_j`` (disk ``j`` of ``radius`` at (x, y)) made unusable by
    the boundaries of ``table`` (rows of :mod:`btr.backend.boundaries`):
    the probe's centre must stay ``probe`` inside every plane, and within
    ``SIZE - probe`` of a drum's axis."""
    rho = radius + probe
    mask = np.uint64(0)
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == CYLINDER:
            mask |= outside_circle_mask(table[row, OFFSET] - x, table[row, HEIGHT] - y, rho,
                                        table[row, SIZE] - probe)
            continue
        if int(table[row, TYPE]) != PLANE:
            continue
        axis, coordinate, side = plane_of(table, row, probe)
        # the angle of the plane's outward normal (the side that is covered)
        if axis == 0:
            direction = math.pi if side > 0.0 else 0.0
        else:
            direction = -0.5 * math.pi if side > 0.0 else 0.5 * math.pi
        position = x if axis == 0 else y
        mask |= half_plane_mask(direction, side * (position - coordinate), rho)
    return mask
