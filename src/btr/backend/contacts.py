"""The contact set of a moving particle, shared by the 2D and 3D kernels.

After every motion a kernel collects the *complete* set of contacts at the
new position: the buffered candidates within the contact tolerance, then
the container's boundaries (from the table of :mod:`btr.backend.boundaries`).
The set lives in caller-owned scratch arrays of :data:`MAX_CONTACTS` rows:

* ``c_ids`` (M,) int64: the particle index, or a boundary's support marker;
* ``c_n`` (M, 3): the unit normal from the contact to the particle's centre
  (2D uses x and y, z is 0);
* ``c_s`` (M,): the contact distance (sum of radii; 0 for a boundary);
* ``c_slot`` (M,) int64: the candidate's row in the buffer (-1: a boundary).

The candidate buffer ``buf`` (K, 4) holds (x, y, z, radius) of each
candidate with ``buf_ids`` (K,) its index; 2D keeps z = 0.

All helpers are inlined at the Numba IR level into the kernels' event
loops (array writes in an out-of-line callee would cost reference counting
on every event).
"""
import math

from . import codes
from .table import AXIS, CYLINDER, HEIGHT, MARKER, OFFSET, PLANE, SIDE, SIZE, TYPE
from .jit import jit_inline
from .tolerances import MAX_CONTACTS, MAX_STILL_EVENTS, OVERLAP_GUARD, TOL_CONTACT


@jit_inline
def collect_particles(x, y, z, radius, buf, buf_ids, m, hit, c_ids, c_n, c_s, c_slot):
    """The contacts with buffered candidates ``0 .. m-1`` at (x, y, z).

    ``hit`` is the buffer slot of the candidate the motion ended on: it is
    in contact by construction, even if rounding of the end point put it
    beyond the tolerance. A candidate buffered twice (two cells sharing a
    hash key) counts once.

    Returns ``(status, nc, extra)``: :data:`codes.OK` and the number of
    contacts, or :data:`codes.OVERLAP` with the overlapping particle, or
    :data:`codes.TOO_MANY_CONTACTS`.
    """
    # one exit and no break (here and in every helper inlined into an event
    # loop): with an exit inside a loop, Numba keeps a reference-count pair
    # per array argument on every event
    status = codes.OK
    extra = 0
    nc = 0
    i = 0
    while i < m and status == codes.OK:
        dx = x - buf[i, 0]
        dy = y - buf[i, 1]
        dz = z - buf[i, 2]
        s = radius + buf[i, 3]
        d2 = dx * dx + dy * dy + dz * dz
        other = buf_ids[i]
        if (d2 <= (s * (1.0 + TOL_CONTACT)) ** 2 or i == hit) \
                and not in_contact_set(c_ids, nc, other):
            dist = math.sqrt(d2)
            if dist - s < -OVERLAP_GUARD * s:
                status = codes.OVERLAP
                extra = other
            elif nc == MAX_CONTACTS:
                status = codes.TOO_MANY_CONTACTS
                extra = nc
            else:
                inv = 1.0 / dist
                c_slot[nc] = i
                c_ids[nc] = other
                c_s[nc] = s
                c_n[nc, 0] = dx * inv
                c_n[nc, 1] = dy * inv
                c_n[nc, 2] = dz * inv
                nc += 1
        i += 1
    return status, nc, extra


@jit_inline
def collect_boundaries(table, x, y, z, radius, c_ids, c_n, c_s, c_slot, nc):
    """Append the boundaries of ``table`` that the particle at (x, y, z)
    touches (each independently: a particle can touch the floor and a wall,
    or both walls of a box exactly 2R wide), in the table's order.

    Returns ``(status, nc)``.
    """
    status = codes.OK
    tol = TOL_CONTACT * radius
    row = 0
    while row < table.shape[0] and status == codes.OK:
        if int(table[row, TYPE]) == PLANE:
            # the table read in place (see btr.backend.boundaries)
            axis = int(table[row, AXIS])
            side = table[row, SIDE]
            coordinate = table[row, OFFSET] + side * radius
            position = x if axis == 0 else (y if axis == 1 else z)
            if (position - coordinate) * side <= tol:
                if nc == MAX_CONTACTS:
                    status = codes.TOO_MANY_CONTACTS
                else:
                    c_ids[nc] = int(table[row, MARKER])
                    c_s[nc] = 0.0
                    c_n[nc, 0] = 0.0
                    c_n[nc, 1] = 0.0
                    c_n[nc, 2] = 0.0
                    c_n[nc, axis] = side
                    c_slot[nc] = -1
                    nc += 1
        elif int(table[row, TYPE]) == CYLINDER:
            # the drum wall: the centre is at most SIZE - radius from the
            # axis, measured in the plane of x and the vertical (2D: y, AXIS
            # 2; 3D: z, AXIS 1); the normal points from the wall to the axis
            vertical = z if int(table[row, AXIS]) == 1 else y
            dx = table[row, OFFSET] - x
            dv = table[row, HEIGHT] - vertical
            dist = math.sqrt(dx * dx + dv * dv)
            if dist >= table[row, SIZE] - radius - tol and dist > 0.0:
                if nc == MAX_CONTACTS:
                    status = codes.TOO_MANY_CONTACTS
                else:
                    c_ids[nc] = int(table[row, MARKER])
                    c_s[nc] = 0.0
                    c_n[nc, 0] = dx / dist
                    c_n[nc, 1] = 0.0
                    c_n[nc, 2] = 0.0
                    if int(table[row, AXIS]) == 1:
                        c_n[nc, 2] = dv / dist
                    else:
                        c_n[nc, 1] = dv / dist
                    c_slot[nc] = -1
                    nc += 1
        row += 1
    return status, nc


@jit_inline
def sort_contacts(c_ids, c_n, c_s, c_slot, nc):
    """Sort the contact set by id (insertion sort, a handful of entries):
    every choice of a decision is then independent of the scan order."""
    for i in range(1, nc):
        j = i
        while j > 0 and c_ids[j - 1] > c_ids[j]:
            c_ids[j - 1], c_ids[j] = c_ids[j], c_ids[j - 1]
            c_slot[j - 1], c_slot[j] = c_slot[j], c_slot[j - 1]
            c_s[j - 1], c_s[j] = c_s[j], c_s[j - 1]
            for axis in range(3):
                c_n[j - 1, axis], c_n[j, axis] = c_n[j, axis], c_n[j - 1, axis]
            j -= 1


@jit_inline
def in_contact_set(c_ids, nc, other):
    """True if ``other`` is in the contact set (the contact being left)."""
    found = False
    for j in range(nc):
        if c_ids[j] == other:
            found = True
    return found


@jit_inline
def count_still(still, moved, stable):
    """The stall counter after an event: a motion of length zero is
    legitimate now and then (a tie, a contact reached at the start); many in
    a row mean no progress. Returns ``(still, stuck)``."""
    still = 0 if moved else still + 1
    return still, still > MAX_STILL_EVENTS and not stable
