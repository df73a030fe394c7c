"""Spatial containers of the 2D engine.

Two structures, with different jobs:

* **surface columns** hold only the *surface* particles (those a future
  particle can still touch) in vertical columns of width ``>= 2 Rmax``, with
  the coordinates stored inline (``col_data[c, slot] = (x, y, radius)``) so
  that a candidate scan reads contiguous memory. All contact searches of the
  moving particle use them. This is the paper's ``map<double,int> surface``
  (Sec. 3) made cache-friendly: a contiguous x-range of the surface is a few
  adjacent columns.
* a **hash grid of all fixed particles** (cell lists as linked lists,
  ``head[key]`` and ``next[particle]``), used only when a particle is fixed,
  to find the neighbours that decide which particles are buried.

Periodic boxes store x in [0, period) and use the minimum image.

Each structure travels from the engine to the kernel as one named bundle
(:data:`Columns`, :data:`HashGrid`); the kernel unpacks them once per call,
and the helpers here, which run per particle or per event, take the arrays
(taking an array out of a bundle costs an atomic reference count).
"""
from collections import namedtuple

import numpy as np

from .jit import jit, jit_inline

Columns = namedtuple("Columns", "data ids count x0 width clamp")
Columns.__doc__ = """The surface columns.

Attributes:
    data: ``(ncol, capacity, 3)`` float64, ``(x, y, radius)`` of the surface
        particles of each column, sorted by increasing y (the highest last).
    ids: ``(ncol, capacity)`` int64, their particle indices.
    count: ``(ncol,)`` int32, the number of particles in each column.
    x0: abscissa of the left edge of column 0 (length units).
    width: width of one column (length units, ``>= 2 Rmax``).
    clamp: True when the columns cover the container's whole width (walls
        or a period): an abscissa outside is put into the first or last
        column. False on an open floor, where the engine grows the range.
"""

HashGrid = namedtuple("HashGrid", "head next cell ncx")
HashGrid.__doc__ = """The hash grid of all fixed particles (cell lists).

Attributes:
    head: ``(T,)`` int32, T a power of two: the first particle of each slot
        of the hash table, -1 for none.
    next: ``(N,)`` int32: the next particle in the same slot, -1 at the end.
    cell: side of a square cell (length units).
    ncx: the number of cells across a period (x wraps over them), 0 without
        a period.
"""


@jit_inline
def wrap_dx(dx, period):
    """Minimum-image difference for ``period > 0``, else ``dx`` unchanged."""
    if period > 0.0:
        dx -= period * np.floor(dx / period + 0.5)
    return dx


@jit_inline
def wrap_x(x, period):
    """Position folded into [0, period) for ``period > 0``."""
    if period > 0.0:
        x -= period * np.floor(x / period)
        if x >= period:  # round-off of the line above
            x -= period
    return x


@jit_inline
def column_of(x, col_x0, col_w, ncol, clamp):
    """Index of the column of abscissa ``x`` among ``ncol`` columns of width
    ``col_w`` from ``col_x0``; clamped into range when ``clamp``."""
    c = int(np.floor((x - col_x0) / col_w))
    if clamp:
        if c < 0:
            c = 0
        elif c >= ncol:
            c = ncol - 1
    return c


@jit_inline
def fold_column(c, ncol, period):
    """Index in [0, ncol) of column ``c`` of a span (wraps only with a period)."""
    if period > 0.0:
        return ((c % ncol) + ncol) % ncol
    return c


@jit_inline
def column_span(col_x0, col_w, ncol, period, x_lo, x_hi):
    """First and last column (unwrapped) covering [x_lo, x_hi], for
    ``ncol`` columns of width ``col_w`` from ``col_x0``.

    Scalars, not the :data:`Columns` bundle: it runs on every event, and
    taking an array out of a bundle costs a reference count.

    Without a period the span is clipped to the existing columns (it may be
    empty: first > last). With a period, map a column ``c`` of the span to
    ``c mod ncol``; a span longer than the period covers every column once.
    """
    c_lo = int(np.floor((x_lo - col_x0) / col_w))
    c_hi = int(np.floor((x_hi - col_x0) / col_w))
    if period > 0.0:
        if c_hi - c_lo + 1 >= ncol:
            return 0, ncol - 1
        return c_lo, c_hi
    if c_lo < 0:
        c_lo = 0
    if c_hi > ncol - 1:
        c_hi = ncol - 1
    return c_lo, c_hi


@jit_inline
def last_at_or_below(col_data, c, count, y):
    """The highest slot of column ``c`` (``count`` slots, sorted by increasing
    height) whose centre is at or below ``y``; -1 if none is.

    Searches visit a column from its top down. A bisection finds where to
    start: a search that starts inside a tall column (a start height, a roll
    deep in a bed whose pores keep disks in the surface set) skips what lies
    above it in log time instead of slot by slot.
    """
    lo = 0
    hi = count
    while lo < hi:
        mid = (lo + hi) // 2
        if col_data[c, mid, 1] > y:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


@jit_inline
def column_insert(col_data, col_ids, col_count, c, x, y, radius, particle):
    """Insert a particle into column ``c``, keeping the column sorted by
    increasing height; False when the column is full.

    The order lets searches skip what lies above their range and stop below
    it: particles bordering closed pores never leave the surface set and
    pile up deep in the columns of a large heap (or of a bed of a wide size
    ratio, whose pores fit the smallest disk). The highest is stored last
    because a new particle is mostly the highest of its column: it is
    appended, not shifted past the whole column. Among equal heights the
    newer comes first, so that a search from the top meets the older first.
    """
    k = col_count[c]
    if k >= col_ids.shape[1]:
        return False
    while k > 0 and col_data[c, k - 1, 1] >= y:
        col_data[c, k, 0] = col_data[c, k - 1, 0]
        col_data[c, k, 1] = col_data[c, k - 1, 1]
        col_data[c, k, 2] = col_data[c, k - 1, 2]
        col_ids[c, k] = col_ids[c, k - 1]
        k -= 1
    col_data[c, k, 0] = x
    col_data[c, k, 1] = y
    col_data[c, k, 2] = radius
    col_ids[c, k] = particle
    col_count[c] += 1
    return True


@jit_inline
def column_remove(col_data, col_ids, col_count, c, particle):
    """Remove ``particle`` from column ``c``, keeping the order. The search
    starts at the top: a disk leaves the surface set when the disks above
    it cover it, mostly near the top of its column."""
    k = col_count[c]
    at = k - 1
    while at >= 0 and col_ids[c, at] != particle:
        at -= 1
    if at < 0:
        return False
    for s in range(at + 1, k):
        col_data[c, s - 1, 0] = col_data[c, s, 0]
        col_data[c, s - 1, 1] = col_data[c, s, 1]
        col_data[c, s - 1, 2] = col_data[c, s, 2]
        col_ids[c, s - 1] = col_ids[c, s]
    col_count[c] = k - 1
    return True


@jit
def fill_columns(positions, radii, in_surface, n_fixed, columns):
    """(Re)build the columns from the surface flags of particles < n_fixed.

    ``positions`` (N, 2), ``radii`` (N,), ``in_surface`` (N,) bool.
    Returns -1 on success, else the index of the first particle that did not
    fit (column out of range or full).
    """
    col_data = columns.data
    col_ids = columns.ids
    col_count = columns.count
    ncol = col_count.shape[0]
    col_count[:] = 0
    for i in range(n_fixed):
        if not in_surface[i]:
            continue
        c = column_of(positions[i, 0], columns.x0, columns.width, ncol, columns.clamp)
        if c < 0 or c >= ncol:
            return i
        if not column_insert(col_data, col_ids, col_count, c, positions[i, 0],
                             positions[i, 1], radii[i], i):
            return i
    return -1


@jit_inline
def hash_key(cx, cy, mask):
    """Slot of cell (cx, cy) in a hash table of size ``mask + 1``."""
    return ((cx * 73856093) ^ (cy * 19349663)) & mask


@jit_inline
def hash_cell(x, y, cell, ncx):
    """Cell coordinates of a point; x wraps over ``ncx`` cells when ncx > 0."""
    cx = int(np.floor(x / cell))
    if ncx > 0:
        cx = ((cx % ncx) + ncx) % ncx
    cy = int(np.floor(y / cell))
    return cx, cy


@jit_inline
def hash_insert(head, nxt, particle, x, y, cell, ncx):
    """Insert a particle into the hash grid of all fixed particles (the
    arrays of :data:`HashGrid`)."""
    cx, cy = hash_cell(x, y, cell, ncx)
    key = hash_key(cx, cy, head.shape[0] - 1)
    nxt[particle] = head[key]
    head[key] = particle
