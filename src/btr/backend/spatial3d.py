"""The hashed cell grid of the 3D engine.

Every fixed sphere, buried or not, is in a cell of a regular grid (cell side
``>= 2 Rmax``, so a sphere's contact partners lie in the 27 cells around its
own). The cells are kept as linked lists in a hash table of fixed size:
``head[key]`` is the newest sphere of the key, ``links[particle, 0]`` the
next one and ``links[particle, 1]`` the one after it (-1: none). A walk reads
two spheres per dependent load: it waits on half as many links, and a heap
of 3·10^5 spheres took 7 % less time than with single links. No grid extent
is assumed, so an open floor needs no growth and a small sphere that passes
through the gap between large ones (beyond the Apollonian ratio) is found
at any depth.

The key of cell ``(ix, iy, iz)`` is ``(column_key(ix, iy) + iz) & mask``: the
cells of one vertical column follow each other in the table, so a fall that
walks down a column reads neighbouring memory. Different cells may share a
key; their chains are then merged, which only costs the distance tests that
reject the foreign particles (a particle can therefore be visited twice in a
scan, and the kernel removes duplicates from its contact set).

``top[column_key(ix, iy) & mask]`` is an upper bound of the highest occupied
cell level of the column (exact unless two columns share the slot): a fall
from above starts there instead of at infinity, and a roll's search skips the
empty cells above a column (on a heap's surface, half the cells of a search
are air).

Periodic axes (``ncx > 0`` or ``ncy > 0`` cells per period) fold the cell
index; positions are stored in [0, period).
"""
import math
from collections import namedtuple

import numpy as np

from .jit import jit, jit_inline
from .scalar import box_gap, larger, smaller

#: the grid as the kernels get it: ``head`` (T,) int32 hash table, ``links``
#: (N, 2) int32, ``top`` (T,) int32 column levels, ``cell`` (3,) cell sides,
#: ``ncx, ncy`` cells per period (0: the axis is not periodic)
Grid = namedtuple("Grid", "head links top cell ncx ncy")

_MIX_X = 73856093
_MIX_Y = 19349663
_SPREAD = 2654435761


@jit_inline
def fold(i, n):
    """Cell index ``i`` folded into [0, n) for a periodic axis (``n > 0``).

    The indices of a search are within a few cells of the range: additions
    instead of an integer division (costly on every cell of every event)."""
    if n > 0:
        while i < 0:
            i += n
        while i >= n:
            i -= n
    return i


@jit_inline
def min_image(dx, period):
    """Minimum-image difference for ``period > 0`` (``dx`` within a few
    periods: additions instead of a division and a floor per candidate)."""
    if period > 0.0:
        half = 0.5 * period
        while dx > half:
            dx -= period
        while dx < -half:
            dx += period
    return dx


@jit_inline
def column_key(ix, iy):
    """A well-spread integer for column ``(ix, iy)`` (int64 arithmetic wraps)."""
    return ((ix * _MIX_X) ^ (iy * _MIX_Y)) * _SPREAD


@jit_inline
def cell_index(value, size, n):
    """Cell index of coordinate ``value`` for cells of ``size`` (folded if n > 0)."""
    return fold(int(np.floor(value / size)), n)


@jit
def grid_insert(particle, positions, head, links, top, cell, ncx, ncy):
    """Add ``particle`` (its position already set) to the grid.

    It goes in front of its cell's chain, so only its own links are set: the
    one after next of every other sphere is unchanged."""
    mask = head.shape[0] - 1
    ix = cell_index(positions[particle, 0], cell[0], ncx)
    iy = cell_index(positions[particle, 1], cell[1], ncy)
    iz = larger(int(np.floor(positions[particle, 2] / cell[2])), 0)
    base = column_key(ix, iy)
    key = (base + iz) & mask
    first = head[key]
    links[particle, 0] = first
    links[particle, 1] = links[first, 0] if first >= 0 else -1
    head[key] = particle
    slot = base & (top.shape[0] - 1)
    if iz > top[slot]:
        top[slot] = iz


@jit
def grid_build(positions, count, head, links, top, cell, ncx, ncy):
    """Grid of particles ``0 .. count-1`` (tables reset first)."""
    head[:] = -1
    top[:] = -1
    for particle in range(count):
        grid_insert(particle, positions, head, links, top, cell, ncx, ncy)


@jit_inline
def cell_span(lo, hi, reach, side, ncells):
    """First and last cell (unwrapped) along one axis of cells of ``side``
    that a search over ``[lo - reach, hi + reach]`` reads; with a period of
    ``ncells`` cells (> 0), at most one period of them."""
    first = int(math.floor((lo - reach) / side))
    last = int(math.floor((hi + reach) / side))
    if ncells > 0:
        last = smaller(last, first + ncells - 1)
    return first, last


@jit
def box_candidates(head, links, top, xyzr, buf_ids, radius, reach_max, reach_scale,
                   x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, ox, oy, oz, cell, ncx, ncy,
                   period_x, period_y):
    """Ids of the spheres within their reach of the box ``[x_lo, x_hi] x [y_lo,
    y_hi] x [z_lo, z_hi]``, written to ``buf_ids``; returns their number, or -1
    when ``buf_ids`` may be too small (a step needs two free slots).

    A sphere ``k`` (row ``xyzr[k] = (x, y, z, r)``) is within its reach when
    its distance to the box is at most ``(radius + r) * reach_scale``: every
    such sphere is returned, which includes every sphere a moving sphere of
    ``radius`` can touch anywhere in the box. Some more may be: spheres are
    tested per axis (each coordinate difference within the reach), cells by
    their distance to the box. ``reach_max`` must be at least the reach of
    the largest ``r`` (cells farther away are not read). Periodic
    differences are minimum images taken from ``(ox, oy, oz)``, a point within
    half a period of every candidate (the kernel passes the circle's centre:
    candidates are within ``4 Rmax`` of it, periods at least ``8 Rmax``). The
    cells above a column's highest occupied one are skipped (on a heap's
    surface, half the cells of a search are air).

    A function of its own, not inlined: in the kernel, its loop variables
    would compete for registers with the whole event loop (spilled to the
    stack)."""
    capacity = buf_ids.shape[0]
    mask = head.shape[0] - 1
    top_mask = top.shape[0] - 1
    cx = cell[0]
    cy = cell[1]
    cz = cell[2]
    ix_lo, ix_hi = cell_span(x_lo, x_hi, reach_max, cx, ncx)
    iy_lo, iy_hi = cell_span(y_lo, y_hi, reach_max, cy, ncy)
    iz_lo = larger(int(math.floor((z_lo - reach_max) / cz)), 0)
    iz_hi = int(math.floor((z_hi + reach_max) / cz))
    # the box as centre and half sides, relative to (ox, oy, oz)
    box_x = 0.5 * (x_lo + x_hi) - ox
    box_y = 0.5 * (y_lo + y_hi) - oy
    box_z = 0.5 * (z_lo + z_hi) - oz
    half_x = 0.5 * (x_hi - x_lo)
    half_y = 0.5 * (y_hi - y_lo)
    half_z = 0.5 * (z_hi - z_lo)
    reach2 = reach_max * reach_max
    m = 0
    for ix in range(ix_lo, ix_hi + 1):
        # cells farther than the largest reach from the box hold no candidate
        gap_x = box_gap(ix * cx, (ix + 1) * cx, x_lo, x_hi)
        for iy in range(iy_lo, iy_hi + 1):
            gap_y = box_gap(iy * cy, (iy + 1) * cy, y_lo, y_hi)
            gap_xy = gap_x * gap_x + gap_y * gap_y
            if gap_xy > reach2:
                continue
            base = column_key(fold(ix, ncx), fold(iy, ncy))
            for iz in range(iz_lo, smaller(iz_hi, int(top[base & top_mask])) + 1):
                gap_z = box_gap(iz * cz, (iz + 1) * cz, z_lo, z_hi)
                if gap_xy + gap_z * gap_z > reach2:
                    continue
                k = head[(base + iz) & mask]
                while k >= 0:
                    if m + 2 > capacity:
                        return -1
                    # two spheres per step (the link after next is stored)
                    second = links[k, 0]
                    after = links[k, 1]
                    for step in range(2):
                        if step == 1:
                            if second < 0:
                                break
                            k = second
                        reach = (radius + xyzr[k, 3]) * reach_scale
                        qx = min_image(xyzr[k, 0] - ox, period_x)
                        qy = min_image(xyzr[k, 1] - oy, period_y)
                        qz = xyzr[k, 2] - oz
                        buf_ids[m] = k
                        # branch-free: the outcome is a coin flip for most spheres
                        # of a chain, and with a branch a heap of 3·10^4 spheres
                        # took 19 % longer
                        m += ((math.fabs(qz - box_z) <= half_z + reach)
                              & (math.fabs(qx - box_x) <= half_x + reach)
                              & (math.fabs(qy - box_y) <= half_y + reach))
                    k = after
    return m
