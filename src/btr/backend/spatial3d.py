"""The hashed cell grid of the 3D engine.

Every fixed sphere, buried or not, is in a cell of a regular grid (cell side
``>= 2 Rmax``, so a sphere's contact partners lie in the 27 cells around its
own). The cells are kept as linked lists in a hash table of fixed size:
``head[key]`` is the newest sphere of the key, ``links[particle, 0]`` the
next one and ``links[particle, 1]`` the one after it (-1: none). A walk reads
two spheres per dependent load (it waits on half as many links: a heap of
3·10^5 spheres took 7 % less time than with single links). No grid extent is assumed, so
an open floor needs no growth and a small sphere that passes through the gap
between large ones (beyond the Apollonian ratio) is found at any depth.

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
import numpy as np

from .jit import jit, jit_inline
from .scalar import larger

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
