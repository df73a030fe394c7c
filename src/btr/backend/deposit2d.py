"""The 2D Bottom-To-Top Reconstruction kernel (disks on a floor).

One particle at a time falls, rolls over fixed disks and is fixed where it is
stable (paper, Secs. 2-3). Every motion is solved in closed form:

* fall: the first contact of a vertical line with the contact circles
  (radius ``R + r_i``) of the candidates, eq. (2) of the paper, or with the
  floor;
* roll on a partner ``p``: the centre moves on the circle of radius
  ``R + r_p`` around ``p``, downhill, until it meets another contact circle,
  a boundary line (the floor, a wall), or the equator of ``p``, eqs. (3)-(4).

After every motion the *complete* contact set at the new position is
collected (all candidates within a relative gap tolerance, then the
boundaries; :mod:`btr.backend.contacts`), and the next motion is chosen from
it by steepest descent under one-sided constraints: fall if no contact
pushes back, else roll on the partner whose tangent motion is fastest
without pressing into any other contact, else the disk is stable. Exactly
balanced positions (a disk on the very top of another) roll left or right at
random; the draw is counter-based, so it depends only on (seed, particle,
draw number).

The work per particle is two steps:

* the path, from the insertion point to the rest position and its contact
  set: it reads the surface columns and the container only, and writes
  nothing but the scratch arrays and the recorded paths;
* fixing it: the position and supports, then :func:`register_fixed` -- the
  coverage masks, the hash grid and the surface columns.

:func:`trace` does both for a range of particles (or, with ``fix=False``,
only the first for each, against the same packing).

The drum wall (a ``CYLINDER`` row: a circle of radius ``SIZE`` about the
axis at (``OFFSET``, ``HEIGHT``)) holds a disk as a fixed disk of negative
radius would: the centre stays within ``rho = SIZE - R`` of the axis. A disk
enters at the top of the drum above its abscissa (an error if the packing
already reaches the wall there) and falls onto the wall's lower half; a roll
on a disk meets the wall where its circle meets the circle ``rho``; a disk
on the wall rolls along it downhill until it meets a disk or reaches the
lowest point, where alone it is stable (held like on a floor). Each is a
``TYPE`` branch where the kernel reads the table.

The container comes as the boundary table of :mod:`btr.backend.boundaries`
and the periods (:meth:`btr.containers.Container.kernel_table`,
:meth:`~btr.containers.Container.kernel_periods`). Coordinates are the
engine frame: floor at y = 0; a periodic box stores x in [0, period).

The state travels in named bundles: :data:`PackingState`, :data:`Bounds`,
:data:`Scratch` here, :data:`~btr.backend.paths.PathBuffer`, :data:`~btr.backend.spatial2d.Columns`,
:data:`~btr.backend.spatial2d.HashGrid` and
:data:`~btr.backend.coverage2d.Coverage`.
"""
import math
from collections import namedtuple

import numpy as np

from . import codes
from .boundaries import PLANE, TYPE, plane_of
from .table import CYLINDER, HEIGHT, MARKER, OFFSET, SIZE
from .circles import circle_intersections
from .codes import FALL, ROLL, STABLE
from .contacts import collect_boundaries, count_still, in_contact_set
from .coverage2d import FULL, boundary_mask, pair_masks
from .jit import jit, jit_borrowed, jit_inline
from .paths import record_path
from .rng import uniform
from .scalar import larger, smaller
from .spatial2d import (column_insert, column_of, column_remove, column_span, last_at_or_below,
                        fold_column, hash_insert, hash_key, wrap_dx, wrap_x)
from .tolerances import (MAX_CONTACTS, OVERLAP_GUARD, TOL_CONTACT, TOL_DIRECTION, TOL_LEVEL,
                         TOL_START_CHORD)

__all__ = ["PackingState", "Bounds", "Scratch", "make_scratch", "deposit",
           "trace", "register_fixed", "register_existing", "TOL_CONTACT"]

PackingState = namedtuple("PackingState", "positions radii supports")
PackingState.__doc__ = """The particles.

Attributes:
    positions: ``(N, 2)`` float64 centres (engine frame; written when a
        particle is fixed).
    radii: ``(N,)`` float64 radii of all particles, existing and new.
    supports: ``(N, 2)`` int64 (left, right) supports: particle indices or
        markers of :mod:`btr.backend.codes`.
"""

Bounds = namedtuple("Bounds", "table periods")
Bounds.__doc__ = """The container.

Attributes:
    table: ``(K, ROW_LENGTH)`` float64 boundary rows of
        :mod:`btr.backend.boundaries`, the floor first.
    periods: ``(2,)`` float64, the period of x (0: not periodic); the second
        entry is unused in 2D.
"""

Scratch = namedtuple("Scratch", "buf buf_ids c_ids c_n c_s c_slot")
Scratch.__doc__ = """Scratch arrays of one moving particle (:func:`make_scratch`):
the candidate buffer ``buf`` (K, 4) (x, y, 0, radius) with ``buf_ids`` (K,),
and the contact set ``c_ids`` (M,), ``c_n`` (M, 3), ``c_s`` (M,), ``c_slot``
(M,) laid out as in :mod:`btr.backend.contacts`. Allocated by the caller:
arrays allocated in the kernel would be reference-counted on every event."""



def make_scratch(capacity, columns=8):
    """The :data:`Scratch` of :func:`deposit` for surface columns of
    ``capacity`` slots: a fall or a roll on a disk spans at most 8 columns;
    a roll along a drum wall may span more, and asks for a larger buffer
    (:data:`codes.BUFFER_FULL`) when the candidates near the wall fill it."""
    size = columns * capacity + 8
    return Scratch(np.zeros((size, 4)), np.empty(size, dtype=np.int64),
                   np.empty(MAX_CONTACTS, dtype=np.int64), np.zeros((MAX_CONTACTS, 3)),
                   np.zeros(MAX_CONTACTS), np.empty(MAX_CONTACTS, dtype=np.int64))


# -- the motion decision -------------------------------------------------------
@jit_inline
def _roll_is_feasible(k, dirx, c_n, nc):
    """Whether rolling on contact ``k`` in direction ``dirx`` (+1: clockwise,
    to the right) presses into none of the other contacts (normals ``c_n``
    (M, 3))."""
    tx = dirx * c_n[k, 1]  # unit tangent of the roll
    ty = -dirx * c_n[k, 0]
    for j in range(nc):
        if j != k and tx * c_n[j, 0] + ty * c_n[j, 1] < -TOL_DIRECTION:
            return False
    return True


@jit_inline
def _pushes_back(cid, ny):
    """Whether a contact (id ``cid``, normal y ``ny``) stops a vertical fall.
    The drum wall does so up to its equator too: there a fall is tangent to
    the wall, which curves inwards, so the disk slides along the wall."""
    return ny > TOL_DIRECTION or (cid == codes.DRUM_WALL and ny > -TOL_DIRECTION)


@jit_inline
def _can_roll_on(cid, nx, ny, dirx):
    """Whether a disk can roll on the contact (id ``cid``, normal (nx, ny))
    in direction ``dirx``: downhill on a fixed disk's upper half (either way
    on its very top), or downhill along the drum wall's lower half (never at
    its lowest point, where the disk is stable). Planes are not rolled on."""
    downhill = (nx > 0.0) == (dirx > 0)
    if cid >= 0:
        return ny > TOL_DIRECTION and (math.fabs(nx) <= TOL_LEVEL or downhill)
    return cid == codes.DRUM_WALL and ny > -TOL_DIRECTION and math.fabs(nx) > TOL_LEVEL \
        and downhill


@jit_inline
def _decide(c_ids, c_n, nc, seed, particle, draw):
    """Next motion from the contact set: (mode, contact slot, direction, draws used).

    ``c_ids`` (M,) and ``c_n`` (M, 3) are the contact set (z unused).
    Steepest descent under one-sided constraints: fall if no contact pushes
    back; else roll on the contact whose feasible roll is fastest; else stable.
    Ties between equally fast rolls (a disk balanced on a top) are broken by
    a counter-based draw over the choices in canonical order (partner id,
    direction).
    """
    # one return statement: with several, Numba's reference-count pruning
    # leaves an incref/decref pair per array argument on every event
    mode = FALL
    pick_k = -1
    pick_dir = 0
    used = 0
    for k in range(nc):
        if _pushes_back(c_ids[k], c_n[k, 1]):
            mode = STABLE  # a contact pushes back: roll, or stable if no roll is possible
            break
    best = -1.0
    nchoice = 0
    if mode != FALL:
        # the fastest feasible roll, then how many are as fast within tolerance
        # (two passes: the count must not depend on the order of the contacts)
        for count_pass in (False, True):
            for k in range(nc):
                for dirx in (-1, 1):
                    # planes are not rolled on, nor are side contacts
                    if not _can_roll_on(c_ids[k], c_n[k, 0], c_n[k, 1], dirx):
                        continue
                    if not _roll_is_feasible(k, dirx, c_n, nc):
                        continue
                    speed = math.fabs(c_n[k, 0])
                    if not count_pass:
                        best = larger(best, speed)
                    elif speed >= best - TOL_DIRECTION:
                        nchoice += 1
    if nchoice > 0:
        mode = ROLL
        rank = 0
        if nchoice > 1:
            rank = smaller(int(uniform(seed, particle, draw) * nchoice), nchoice - 1)
            used = 1
        # the rank-th (in canonical order) of the choices within tolerance of best
        last_id = -(2 ** 62)
        last_dir = -2
        for _ in range(rank + 1):
            pick_k = -1
            for k in range(nc):
                if math.fabs(c_n[k, 0]) < best - TOL_DIRECTION:
                    continue
                for dirx in (-1, 1):
                    if not _can_roll_on(c_ids[k], c_n[k, 0], c_n[k, 1], dirx):
                        continue
                    after_last = c_ids[k] > last_id or (c_ids[k] == last_id and dirx > last_dir)
                    if not after_last:
                        continue
                    if pick_k >= 0 and (c_ids[k] > c_ids[pick_k] or (
                            c_ids[k] == c_ids[pick_k] and dirx > pick_dir)):
                        continue
                    if not _roll_is_feasible(k, dirx, c_n, nc):
                        continue
                    pick_k = k
                    pick_dir = dirx
            last_id = c_ids[pick_k]
            last_dir = pick_dir
    return mode, pick_k, pick_dir, used


@jit_inline
def _choose_supports(c_ids, c_n, nc):
    """The pair of contacts that holds the disk: (left support, right support)."""
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            return codes.FLOOR, codes.NONE
    best = -np.inf
    left = codes.NONE
    right = codes.NONE
    for a in range(nc):
        if c_n[a, 0] < -TOL_DIRECTION:
            continue  # partner a must be on the left (normal pointing right)
        for b in range(nc):
            if b == a or c_n[b, 0] > TOL_DIRECTION:
                continue
            # vertical component of the cone combination of the two normals
            value = -c_n[b, 0] * c_n[a, 1] + c_n[a, 0] * c_n[b, 1]
            better = value > best + 1e-12
            if not better and value >= best - 1e-12:
                better = (c_ids[a], c_ids[b]) < (left, right)
            if better:
                best = value
                left = c_ids[a]
                right = c_ids[b]
    if left == codes.NONE:
        # alone at the lowest point of the drum wall, held like on a floor
        for k in range(nc):
            if c_ids[k] == codes.DRUM_WALL and math.fabs(c_n[k, 0]) <= TOL_LEVEL:
                left = codes.DRUM_WALL
    return left, right


# -- contact collection ------------------------------------------------------------
# The boundaries and the contact being left come from btr.backend.contacts.
# The particles' contacts have a 2D version of their own: no z, and no test
# for candidates buffered twice (a 2D search visits each surface column,
# and so each candidate, at most once), on the per-event path.
@jit_inline
def _collect_particles(x, y, radius, buf, buf_ids, m, hit, c_ids, c_n, c_s, c_slot):
    """The contacts with the buffered candidates ``0 .. m-1`` at (x, y), as
    :func:`btr.backend.contacts.collect_particles` with z = 0 and without
    its test for candidates buffered twice (a 2D search visits each surface
    column, and so each candidate, at most once). ``hit`` is the buffer slot
    of the candidate the motion ended on: in contact by construction, even
    if rounding of the end point put it beyond the tolerance. Returns
    ``(status, nc, extra)``."""
    status = codes.OK
    extra = 0
    nc = 0
    i = 0
    while i < m and status == codes.OK:
        dx = x - buf[i, 0]
        dy = y - buf[i, 1]
        s = radius + buf[i, 3]
        d2 = dx * dx + dy * dy
        if d2 <= (s * (1.0 + TOL_CONTACT)) ** 2 or i == hit:
            dist = math.sqrt(d2)
            if dist - s < -OVERLAP_GUARD * s:
                status = codes.OVERLAP
                extra = buf_ids[i]
            elif nc == MAX_CONTACTS:
                status = codes.TOO_MANY_CONTACTS
                extra = nc
            else:
                inv = 1.0 / dist
                c_slot[nc] = i
                c_ids[nc] = buf_ids[i]
                c_s[nc] = s
                c_n[nc, 0] = dx * inv
                c_n[nc, 1] = dy * inv
                c_n[nc, 2] = 0.0
                nc += 1
        i += 1
    return status, nc, extra


@jit_inline
def _clear_box(table, radius):
    """The box ``(x_lo, x_hi, y_lo, y_hi)`` where a disk of ``radius`` is
    beyond the contact tolerance of no plane if ``x - x_lo``, ``x_hi - x``,
    ... all exceed it: the strictest plane of each side. A boundary that is
    not a plane makes the box empty (always ask the table). Once per
    particle, so that most events skip the table."""
    x_lo = -np.inf
    x_hi = np.inf
    y_lo = -np.inf
    y_hi = np.inf
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) != PLANE:
            x_lo = np.inf
            continue
        axis, coordinate, side = plane_of(table, row, radius)
        if axis == 0 and side > 0.0:
            x_lo = larger(x_lo, coordinate)
        elif axis == 0:
            x_hi = smaller(x_hi, coordinate)
        elif side > 0.0:
            y_lo = larger(y_lo, coordinate)
        else:
            y_hi = smaller(y_hi, coordinate)
    return x_lo, x_hi, y_lo, y_hi


@jit_inline
def _fall_floor(table, radius):
    """The highest height at which a disk of ``radius`` rests on a
    horizontal boundary facing up (the floor), or -inf."""
    best = -np.inf
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) != PLANE:
            continue
        axis, coordinate, side = plane_of(table, row, radius)
        if axis == 1 and side > 0.0:
            best = larger(best, coordinate)
    return best


@jit_inline
def _has_curved(table):
    """Whether the table has a boundary other than a plane (a drum wall):
    then a fall's end on the boundaries depends on where the disk falls
    (:func:`_fall_wall`). Once per particle."""
    curved = False
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) != PLANE:
            curved = True
    return curved


@jit_inline
def _entry_height(table, radius, x):
    """Where a disk of ``radius`` entering at ``x`` starts its fall: +inf,
    or the top of a drum wall, ``HEIGHT + sqrt(rho**2 - (x - OFFSET)**2)``
    with ``rho = SIZE - radius`` (the disk enters inside the drum: the limit
    of a large lift, clamped to the wall). Once per particle."""
    top = np.inf
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == CYLINDER:
            rho = table[row, SIZE] - radius
            dx = math.fabs(x - table[row, OFFSET])
            top = smaller(top, table[row, HEIGHT] + math.sqrt(larger((rho - dx) * (rho + dx),
                                                                     0.0)))
    return top


@jit_inline
def _hash_range(lo, hi, cell, ncx):
    """First and last cell (unwrapped) of the hash grid whose band of width
    ``cell`` meets [lo, hi]; with a period of ``ncx`` cells, a range that
    spans the period is cut to one period (each cell once)."""
    c_lo = int(np.floor(lo / cell))
    c_hi = int(np.floor(hi / cell))
    if ncx > 0 and c_hi - c_lo + 1 > ncx:
        c_hi = c_lo + ncx - 1
    return c_lo, c_hi


@jit_inline
def _entry_blocker(x, y, radius, rmax, positions, radii, head, nxt, cell, ncx, period):
    """The fixed disks that a disk of ``radius`` at (x, y) would overlap
    (its centre closer than ``(radius + r_j)(1 - TOL_CONTACT)`` to theirs):
    ``(blocker, exit)``, the last one met (-1: none) and the highest height
    at which the disk, on the vertical of ``x``, rests on one of them,
    ``y_j + sqrt((radius + r_j)**2 - dx**2)`` (-inf: none).

    Reads the hash grid of all fixed disks (a buried disk may be the one):
    only the cells that meet the box of half-width ``radius + rmax`` about
    the point, where an overlapping disk's centre must lie (a small disk
    reads four cells on average instead of nine). Once per particle that
    starts at a given height or enters a drum, and once per rise of
    :func:`_first_clear_above`."""
    blocker = -1
    exit_y = -np.inf
    reach = (radius + rmax) * (1.0 + TOL_CONTACT)  # the margin absorbs the rounding
    kx_lo, kx_hi = _hash_range(x - reach, x + reach, cell, ncx)
    ky_lo = int(np.floor((y - reach) / cell))
    ky_hi = int(np.floor((y + reach) / cell))
    key_mask = head.shape[0] - 1
    for ix in range(kx_lo, kx_hi + 1):
        kx = ix
        if ncx > 0:
            kx = ((ix % ncx) + ncx) % ncx
        for iy in range(ky_lo, ky_hi + 1):
            k = head[hash_key(kx, iy, key_mask)]
            while k >= 0:
                dx = wrap_dx(positions[k, 0] - x, period)
                dy = positions[k, 1] - y
                s = radius + radii[k]
                if dx * dx + dy * dy < (s * (1.0 - TOL_CONTACT)) ** 2:
                    blocker = k
                    exit_y = larger(exit_y, positions[k, 1]
                                    + math.sqrt(larger(s * s - dx * dx, 0.0)))
                k = nxt[k]
    return blocker, exit_y


@jit_inline
def _first_clear_above(x, y, radius, rmax, exit_y, positions, radii, head, nxt, cell, ncx,
                       period):
    """The lowest height >= ``y`` at which a disk of ``radius`` at abscissa
    ``x`` overlaps no fixed disk (it may touch), for a start ``y`` that
    overlaps some (``exit_y``: the highest height at which the disk rests
    on one of those, from :func:`_entry_blocker`): the start rises to it,
    and again while it overlaps others, until it overlaps none. Rising to
    the highest such height of all the overlapping disks at once (not of
    one of them) makes the result independent of the order in which the
    grid lists them. Reads the hash grid of all fixed disks; once per
    particle whose start overlaps."""
    blocker = 0
    while blocker >= 0:
        y = larger(y, exit_y)
        blocker, exit_y = _entry_blocker(x, y, radius, rmax, positions, radii, head, nxt, cell,
                                         ncx, period)
    return y


@jit_inline
def _axis_x(table):
    """The abscissa of a drum's axis (0 without a drum). Once per particle."""
    axis_x = 0.0
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == CYLINDER:
            axis_x = table[row, OFFSET]
    return axis_x


@jit_inline
def _fall_wall(table, radius, x, y, floor_y):
    """Where a vertical fall at ``x`` from height ``y`` ends on the
    boundaries: ``floor_y`` (:func:`_fall_floor`), or higher on the lower
    half of a drum wall, ``HEIGHT - sqrt(rho**2 - (x - OFFSET)**2)`` with
    ``rho = SIZE - radius`` (the disk is inside the drum, so the fall meets
    the lower half; never above ``y``, which rounding could otherwise give a
    disk that already touches the wall)."""
    best = floor_y
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == CYLINDER:
            rho = table[row, SIZE] - radius
            dx = math.fabs(x - table[row, OFFSET])
            # factored: rho**2 - dx**2 loses the gap near the equator
            h2 = (rho - dx) * (rho + dx)
            wall_y = table[row, HEIGHT] - math.sqrt(larger(h2, 0.0))
            best = larger(best, smaller(wall_y, y))
    return best


@jit_inline
def _fall_target(x, y, radius, floor_y, c_ids, nc, col_data, col_ids, col_count, col_x0,
                 col_w, period, rmax, buf, buf_ids):
    """End of a vertical fall from (x, y): the first contact below.

    Scans the surface columns (the arrays of
    :data:`~btr.backend.spatial2d.Columns`) under the disk; the candidates
    that can touch the vertical line are copied to ``buf`` (K, 4) and
    ``buf_ids`` (K,) (for the contact set at the end point). Candidates in
    the current contact set ``c_ids[:nc]`` (the contacts being left) are not
    hit again. ``floor_y`` is where the boundaries stop the fall
    (:func:`_fall_floor`). Returns (y, number of buffered candidates, buffer
    slot of the candidate the fall ends on or -1 for a boundary).

    Arrays, not bundles, as arguments: this runs on every event, and taking
    an array out of a bundle costs a reference count each time.
    """
    ncol = col_count.shape[0]
    best = floor_y
    hit = -1
    reach_max = (radius + rmax) * (1.0 + TOL_CONTACT)
    m = 0
    c_lo, c_hi = column_span(col_x0, col_w, ncol, period, x - radius - rmax, x + radius + rmax)
    # the column under the centre first: it mostly holds the disk the fall
    # ends on, and once that is found the other columns are read only down
    # to a reach below it. (A column read first with nothing under the
    # vertical is read to its bottom: in a deep bed of a wide size ratio, a
    # thousand surface disks.) The result does not depend on the order.
    c_mid = larger(smaller(int(np.floor((x - col_x0) / col_w)), c_hi), c_lo)
    for i in range(c_hi - c_lo + 1):
        c = c_mid
        if i > 0:
            c = c_lo + i - 1 if c_lo + i - 1 < c_mid else c_lo + i
        cc = fold_column(c, ncol, period)
        # from the top down: what lies a reach above y is above the particle
        # (skipped below anyway), and nothing further down can touch it once
        # it is above them by a reach
        for slot in range(last_at_or_below(col_data, cc, col_count[cc], y + reach_max), -1, -1):
            cy = col_data[cc, slot, 1]
            if cy + reach_max < best:
                break
            s = radius + col_data[cc, slot, 2]
            if cy > y + s:
                continue  # above the particle
            dx = col_data[cc, slot, 0] - x
            if period > 0.0:
                dx = wrap_dx(dx, period)
            if math.fabs(dx) > s * (1.0 + TOL_CONTACT):
                continue
            other = col_ids[cc, slot]
            buf[m, 0] = x + dx
            buf[m, 1] = cy
            buf[m, 3] = s - radius
            buf_ids[m] = other
            m += 1
            if math.fabs(dx) >= s:
                continue
            if in_contact_set(c_ids, nc, other):
                continue
            contact_y = cy + math.sqrt(s * s - dx * dx)
            # a disk already touching it from below (a start height on the
            # disks it rests on, rounded a little above) stops the fall at once
            if contact_y <= y + TOL_CONTACT * s and contact_y > best:
                best = smaller(contact_y, y)
                hit = m - 1
    return best, m, hit


# -- candidate search: the roll ----------------------------------------------------
@jit_inline
def _roll_hit(dx, dy, d2, s, rho, sx, sy, dirx, leaving, best, bx, by):
    """The first intersection, ahead of the start S, of the roll circle
    (radius rho) and a candidate's contact circle (radius s, centre (dx, dy)),
    if it comes before the current best ``(chord**2, bx, by)`` (relative to
    the partner). Returns the updated best. Scalars only: array arguments
    would cost reference counting on every candidate."""
    found, a1, b1, a2, b2 = circle_intersections(dx, dy, d2, s, rho)
    for side in range(2 if found else 0):
        # intersection points relative to the partner
        qx = a1 if side == 0 else a2
        qy = b1 if side == 0 else b2
        if qy < -TOL_DIRECTION * rho:
            continue  # below the equator: not on the arc
        if dirx * (sx * qy - sy * qx) > TOL_DIRECTION * rho * rho:
            continue  # behind the start
        chord = (qx - sx) ** 2 + (qy - sy) ** 2
        if leaving and chord <= (TOL_START_CHORD * rho) ** 2:
            continue  # the contact being left at the start
        if chord < best:
            best = chord
            bx = qx
            by = qy
    return best, bx, by


@jit_inline
def _roll_plane_hit(table, row, radius, px, py, rho, sx, sy, dirx):
    """Where the roll arc (relative to the partner at (px, py); start
    (sx, sy), radius ``rho``, direction ``dirx``) meets the line on which
    the disk touches the plane of ``row``: ``(chord**2, qx, qy)``, chord
    inf if it does not (a wall behind the motion, a line beyond the arc).

    A horizontal line (the floor) crosses the arc between the start's height
    and the equator; a vertical one (a wall) the upper half circle.
    """
    chord = np.inf
    qx = 0.0
    qy = 0.0
    axis, coordinate, side = plane_of(table, row, radius)
    if axis == 1:
        fy = coordinate - py
        if 0.0 <= fy <= sy:
            qx = dirx * math.sqrt(larger(rho * rho - fy * fy, 0.0))
            qy = fy
            chord = (qx - sx) ** 2 + (qy - sy) ** 2
    elif side == -dirx:  # only the wall the disk rolls towards
        wx = coordinate - px
        if math.fabs(wx) <= rho:
            wy = math.sqrt(larger(rho * rho - wx * wx, 0.0))
            if dirx * (sx * wy - sy * wx) <= TOL_DIRECTION * rho * rho:
                qx = wx
                qy = wy
                chord = (wx - sx) ** 2 + (wy - sy) ** 2
    return chord, qx, qy


@jit_inline
def _roll_target(x, y, radius, px, py, rho, dirx, partner, c_ids, nc, col_data, col_ids,
                 col_count, col_x0, col_w, table, period, rmax, buf, buf_ids):
    """End point of a roll on the partner at (px, py): the first new contact
    along the arc (a candidate or a boundary), or the partner's equator.

    Scans the surface columns under the arc; the candidates that can touch
    the arc are copied to ``buf`` and ``buf_ids`` (for the contact set at
    the end point). Arguments as in :func:`_fall_target`, and the partner
    (index, centre, ``rho`` = R + its radius) and direction ``dirx``.
    Returns (x, y, number of buffered candidates, buffer slot of the
    candidate the roll ends on or -1).
    """
    ncol = col_count.shape[0]
    sx = x - px
    sy = y - py
    ex = dirx * rho
    ey = 0.0
    best = (ex - sx) ** 2 + (ey - sy) ** 2
    bx = ex
    by = ey
    # candidates that can touch the circle of the roll are moved to the front
    # of the buffer: only they can be in contact at the end point
    kept = 0
    hit = -1  # buffer slot of the candidate the roll ends on
    if dirx > 0:
        c_lo, c_hi = column_span(col_x0, col_w, ncol, period, x - radius - rmax,
                                 px + rho + radius + rmax)
    else:
        c_lo, c_hi = column_span(col_x0, col_w, ncol, period, px - rho - radius - rmax,
                                 x + radius + rmax)
    # columns are searched from the top down: skip above, stop below the arc
    y_top = y + (radius + rmax) * (1.0 + TOL_CONTACT)
    y_bottom = py - (radius + rmax) * (1.0 + TOL_CONTACT)
    for c in range(c_lo, c_hi + 1):
        cc = fold_column(c, ncol, period)
        for slot in range(last_at_or_below(col_data, cc, col_count[cc], y_top), -1, -1):
            cy = col_data[cc, slot, 1]
            if cy < y_bottom:
                break
            s = radius + col_data[cc, slot, 2]
            reach = s * (1.0 + TOL_CONTACT)
            # the arc ahead lies in x between S and E and in y between P and S:
            # a candidate that cannot reach that box is neither hit nor touched
            dy = cy - py
            if dy < -reach or dy > sy + reach:
                continue
            dx = col_data[cc, slot, 0] - px
            if period > 0.0:
                dx = wrap_dx(dx, period)
            if dirx > 0:
                if dx < sx - reach or dx > rho + reach:
                    continue
            elif dx > sx + reach or dx < -rho - reach:
                continue
            d2 = dx * dx + dy * dy
            if d2 > (rho + reach) ** 2:
                continue
            other = col_ids[cc, slot]
            buf[kept, 0] = px + dx
            buf[kept, 1] = py + dy
            buf[kept, 3] = s - radius
            buf_ids[kept] = other
            kept += 1
            if other == partner:
                continue
            leaving = in_contact_set(c_ids, nc, other)
            previous = best
            best, bx, by = _roll_hit(dx, dy, d2, s, rho, sx, sy, dirx, leaving, best, bx, by)
            if best < previous:
                hit = kept - 1
    for row in range(table.shape[0]):
        if int(table[row, TYPE]) == PLANE:
            chord, qx, qy = _roll_plane_hit(table, row, radius, px, py, rho, sx, sy, dirx)
            if chord < best:
                best = chord
                bx = qx
                by = qy
                hit = -1
        elif int(table[row, TYPE]) == CYLINDER:
            # the drum wall: where the roll circle meets the circle of radius
            # SIZE - radius about the axis, as a disk of negative radius
            wx = table[row, OFFSET] - px
            wy = table[row, HEIGHT] - py
            leaving = in_contact_set(c_ids, nc, int(table[row, MARKER]))
            previous = best
            best, bx, by = _roll_hit(wx, wy, wx * wx + wy * wy, table[row, SIZE] - radius, rho,
                                     sx, sy, dirx, leaving, best, bx, by)
            if best < previous:
                hit = -1
    return px + bx, py + by, kept, hit


# -- candidate search: the roll along the drum wall ---------------------------------------
@jit_inline
def _wall_hit(dx, dy, d2, s, rho, sx, sy, dirx, leaving, best, bx, by):
    """As :func:`_roll_hit` for a roll along the inside of the drum wall:
    the centre on the circle of radius ``rho`` about the axis, from the
    start S (sx, sy) downhill (``dirx``: the sign of the motion in x) to the
    lowest point (0, -rho); all relative to the axis. The arc ahead is
    counter-clockwise from S when moving right, and ends at the lowest
    point."""
    found, a1, b1, a2, b2 = circle_intersections(dx, dy, d2, s, rho)
    for side in range(2 if found else 0):
        qx = a1 if side == 0 else a2
        qy = b1 if side == 0 else b2
        if dirx * qx > TOL_DIRECTION * rho:
            continue  # past the lowest point
        if dirx * (sx * qy - sy * qx) < -TOL_DIRECTION * rho * rho:
            continue  # behind the start
        chord = (qx - sx) ** 2 + (qy - sy) ** 2
        if leaving and chord <= (TOL_START_CHORD * rho) ** 2:
            continue  # the contact being left at the start
        if chord < best:
            best = chord
            bx = qx
            by = qy
    return best, bx, by


@jit_inline
def _wall_roll_target(x, y, radius, ax, ay, rho, dirx, c_ids, nc, col_data, col_ids,
                      col_count, col_x0, col_w, period, rmax, buf, buf_ids):
    """End point of a roll along the drum wall (axis at (ax, ay), the centre
    on the circle of radius ``rho`` = SIZE - R about it), downhill in
    direction ``dirx``: the first contact with a candidate along the arc,
    or the wall's lowest point, where the disk is stable.

    On the lower half of the wall x moves monotonically along the arc, so
    the columns are scanned in the direction of motion and the scan stops
    one reach beyond the first hit; in each column only the band of heights
    within a reach of the arc is read. Arguments and result as in
    :func:`_roll_target` (the drum has no planes to meet), and whether the
    candidate buffer filled up (the scan then stops: :data:`codes.BUFFER_FULL`).
    """
    ncol = col_count.shape[0]
    sx = x - ax
    sy = y - ay
    best = sx * sx + (rho + sy) ** 2  # the lowest point (0, -rho)
    bx = 0.0
    by = -rho
    kept = 0
    hit = -1
    full = False
    reach_max = (radius + rmax) * (1.0 + TOL_CONTACT)
    arc_lo = smaller(sx, 0.0)  # the arc's extent in x, relative to the axis
    arc_hi = larger(sx, 0.0)
    c_lo, c_hi = column_span(col_x0, col_w, ncol, period, ax + arc_lo - reach_max,
                             ax + arc_hi + reach_max)
    count = c_hi - c_lo + 1
    i = 0
    while i < count:
        c = c_lo + i if dirx > 0 else c_hi - i
        i += 1
        # the arc within a reach of this column, and the heights it spans there
        q_lo = larger(col_x0 + c * col_w - ax - reach_max, arc_lo)
        q_hi = smaller(col_x0 + (c + 1) * col_w - ax + reach_max, arc_hi)
        if q_lo > q_hi:
            continue
        if dirx * (ax + bx - (col_x0 + (c + 0.5 - 0.5 * dirx) * col_w)) < -reach_max:
            i = count  # the column starts a reach beyond the best hit: nothing earlier
            continue
        q_near = 0.0 if q_lo <= 0.0 <= q_hi else smaller(math.fabs(q_lo), math.fabs(q_hi))
        q_far = larger(math.fabs(q_lo), math.fabs(q_hi))
        y_low = -math.sqrt(larger((rho - q_near) * (rho + q_near), 0.0))
        y_high = smaller(-math.sqrt(larger((rho - q_far) * (rho + q_far), 0.0)), sy)
        y_top = ay + y_high + reach_max
        y_bottom = ay + y_low - reach_max
        cc = fold_column(c, ncol, period)
        for slot in range(last_at_or_below(col_data, cc, col_count[cc], y_top), -1, -1):
            cy = col_data[cc, slot, 1]
            if cy < y_bottom:
                break
            s = radius + col_data[cc, slot, 2]
            reach = s * (1.0 + TOL_CONTACT)
            dx = col_data[cc, slot, 0] - ax
            if period > 0.0:
                dx = wrap_dx(dx, period)
            if dx < arc_lo - reach or dx > arc_hi + reach:
                continue
            dy = cy - ay
            d2 = dx * dx + dy * dy
            if rho > reach and d2 < (rho - reach) ** 2:
                continue  # its contact circle lies inside the arc's circle
            if kept == buf.shape[0]:
                full = True  # the engine retries with a larger buffer
                i = count
                break
            other = col_ids[cc, slot]
            buf[kept, 0] = ax + dx
            buf[kept, 1] = cy
            buf[kept, 3] = s - radius
            buf_ids[kept] = other
            kept += 1
            leaving = in_contact_set(c_ids, nc, other)
            previous = best
            best, bx, by = _wall_hit(dx, dy, d2, s, rho, sx, sy, dirx, leaving, best, bx, by)
            if best < previous:
                hit = kept - 1
    return ax + bx, ay + by, kept, hit, full


# -- the path of one particle ----------------------------------------------------------
@jit_borrowed
def trace(start, stop, fix, insert_x, insert_y, first_new, positions, radii, supports, masks,
          in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0, col_w,
          clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s, c_slot,
          path_xy, path_info, path_count, counters, rests):
    """The paths of particles ``start .. stop-1`` from their insertion
    abscissae ``insert_x[n - first_new]`` (height +inf, or the top of a
    drum) to rest; computing a path reads the surface columns and the
    container only (and, where a start may be blocked, the hash grid once
    at the entry).

    ``insert_y`` (K,) gives start heights instead (empty: from above): a
    particle then starts at ``(insert_x, insert_y)`` and moves from there,
    as the drum's redeposition from where the rotation put it. A start
    that overlaps a fixed disk is raised to the first clear height above it
    on the same vertical (:func:`_first_clear_above`).

    With ``fix``, each particle is then fixed (position, supports,
    :func:`register_fixed`) before the next one starts: sequential
    deposition. Without, the rests go to ``rests`` (K, 4): x, y and the two
    supports, and nothing is fixed: the paths of a batch against the same
    packing (the speculation step of a parallel deposit).

    The arguments are the arrays of the bundles of :func:`deposit`, taken
    out once, and the loop over particles is here: a compiled function pays
    an atomic reference-count pair per array argument on every call (and an
    inlined one per array it re-binds), too much per particle. No exit from
    inside the event loop, for the same reason. It is compiled without
    reference counting (:func:`~btr.backend.jit.jit_borrowed`): the deposit
    by strips (:mod:`btr.backend.strips2d`) calls it once per particle, and
    the inlined helpers of the event loop re-bind arrays.

    Returns ``(status, particle, extra)`` as :func:`deposit`.
    """
    recording = path_xy.shape[0] > 0
    ncol = col_count.shape[0]
    capacity = col_ids.shape[1]
    status = codes.OK
    particle = stop
    extra = 0
    n = start
    # the highest fixed disk's top: a disk starting above it by a radius
    # cannot be blocked (the test reads the hash grid otherwise)
    packing_top = -np.inf
    if _has_curved(table) or insert_y.shape[0] > 0:
        for k in range(start):
            packing_top = larger(packing_top, positions[k, 1] + radii[k])
    while n < stop and status == codes.OK:
        radius = radii[n]
        x = insert_x[n - first_new]
        # the same for every event of this particle
        floor_y = _fall_floor(table, radius)
        curved = _has_curved(table)
        x_lo, x_hi, y_lo, y_hi = _clear_box(table, radius)
        tol = TOL_CONTACT * radius  # as in _collect_boundaries
        y = np.inf
        blocker = -1
        exit_y = -np.inf
        top = np.inf
        if curved:
            top = _entry_height(table, radius, x)
            y = top
        if insert_y.shape[0] > 0:
            y = smaller(y, insert_y[n - first_new])
        if (curved or y < np.inf) and y - radius < packing_top:
            blocker, exit_y = _entry_blocker(x, y, radius, rmax, positions, radii, head, nxt,
                                             cell, ncx, period)
        if blocker >= 0 and y < top:
            clear_y = _first_clear_above(x, y, radius, rmax, exit_y, positions, radii, head,
                                         nxt, cell, ncx, period)
            blocker = -1  # nothing overlaps at clear_y
            y = smaller(clear_y, top)
            if y < clear_y:  # cut to the top of the drum: overlaps there?
                blocker, exit_y = _entry_blocker(x, y, radius, rmax, positions, radii, head,
                                                 nxt, cell, ncx, period)
        if curved:
            # where the bed reaches the drum wall above x (near the wall,
            # where a turned bed stands against it), the disk enters at the
            # nearest abscissa towards the axis where it fits, in steps of a
            # quarter radius: it slides off the top of the bed along the wall
            axis_x = _axis_x(table)
            step = 0.25 * radius
            # ends: every step brings x closer to the axis
            while blocker >= 0 and math.fabs(x - axis_x) > step:
                x = x - step if x > axis_x else x + step
                y = _entry_height(table, radius, x)
                blocker, exit_y = _entry_blocker(x, y, radius, rmax, positions, radii, head,
                                                 nxt, cell, ncx, period)
        nc = 0
        mode = FALL
        partner = -1
        on_wall = False  # rolling along the drum wall (partner: its marker)
        px = py = partner_radius = 0.0
        dirx = 0
        draw = 0
        events = 0
        kept = 0
        status = codes.OK
        extra = 0
        stable = False
        finished = False
        path_count[2] = path_count[0]  # the engine drops this particle's entries on growth
        if recording:
            record_path(path_xy, path_info, path_count, n, codes.PATH_START, -1, -1, x, y, 0.0)
        still = 0  # consecutive events that did not move the particle
        if blocker >= 0:
            status = codes.OVERLAP  # the engine names the full drum (Engine2D.run)
            extra = blocker
            finished = True
        while events < max_events and not finished:
            events += 1
            x = wrap_x(x, period)
            x_before = x
            y_before = y
            full = False
            if mode == FALL:
                fall_y = floor_y
                if curved:
                    fall_y = _fall_wall(table, radius, x, y, floor_y)
                y, m, hit = _fall_target(x, y, radius, fall_y, c_ids, nc, col_data, col_ids,
                                         col_count, col_x0, col_w, period, rmax, buf, buf_ids)
            elif on_wall:
                x, y, m, hit, full = _wall_roll_target(
                    x, y, radius, px, py, partner_radius - radius, dirx, c_ids, nc, col_data,
                    col_ids, col_count, col_x0, col_w, period, rmax, buf, buf_ids)
            else:
                rho = radius + partner_radius
                px = x + wrap_dx(px - x, period)  # x may have been folded into the cell
                x, y, m, hit = _roll_target(x, y, radius, px, py, rho, dirx, partner, c_ids, nc,
                                            col_data, col_ids, col_count, col_x0, col_w, table,
                                            period, rmax, buf, buf_ids)
            kept += m
            if full:
                status = codes.BUFFER_FULL
                extra = m
                finished = True
                continue
            # the complete contact set at the new position: the buffered candidates
            # (``hit`` in contact by construction), then the boundaries
            status, nc, extra = _collect_particles(x, y, radius, buf, buf_ids, m, hit, c_ids, c_n,
                                                   c_s, c_slot)
            clear = (x - x_lo > tol and x_hi - x > tol and y - y_lo > tol and y_hi - y > tol)
            if status == codes.OK and not clear:
                status, nc = collect_boundaries(table, x, y, 0.0, radius, c_ids, c_n, c_s, c_slot,
                                                 nc)
                extra = nc
            if status != codes.OK:
                finished = True
                continue
            if recording:
                record_path(path_xy, path_info, path_count, n,
                            codes.PATH_FALL if mode == FALL else codes.PATH_ROLL,
                            -1 if mode == FALL else partner, -1, x, y, 0.0)
            mode, slot, dirx, used = _decide(c_ids, c_n, nc, seed, n, draw)
            draw += used
            still, stuck = count_still(still, x != x_before or y != y_before, mode == STABLE)
            if stuck:
                status = codes.STUCK
                extra = events
                finished = True
            elif mode == STABLE:
                stable = True
                finished = True
            elif mode == ROLL:
                # the partner's data from the buffer, not from positions[]: a
                # random access into a large array on every event is a cache miss
                partner = c_ids[slot]
                row = c_slot[slot]
                on_wall = row < 0
                if on_wall:
                    # the drum wall (the one boundary rolled on): its axis and radius
                    for wall in range(table.shape[0]):
                        if int(table[wall, TYPE]) == CYLINDER \
                                and int(table[wall, MARKER]) == partner:
                            px = table[wall, OFFSET]
                            py = table[wall, HEIGHT]
                            partner_radius = table[wall, SIZE]
                else:
                    px = buf[row, 0]
                    py = buf[row, 1]
                    partner_radius = buf[row, 3]
        if status == codes.OK and not stable:
            status = codes.MAX_EVENTS
            extra = events
        x = wrap_x(x, period)
        counters[2] += kept
        c = column_of(x, col_x0, col_w, ncol, clamp)
        if status == codes.OK and fix and (c < 0 or c >= ncol):
            status = codes.GROW_RANGE
            extra = c
        elif status == codes.OK and fix and col_count[c] >= capacity:
            status = codes.GROW_CAPACITY
            extra = c
        if status != codes.OK:
            particle = n
            continue
        if recording:
            record_path(path_xy, path_info, path_count, n, codes.PATH_REST, -1, -1, x, y, 0.0)
        left, right = _choose_supports(c_ids, c_n, nc)
        if fix:
            positions[n, 0] = x
            positions[n, 1] = y
            supports[n, 0] = left
            supports[n, 1] = right
            packing_top = larger(packing_top, y + radius)
            register_fixed(n, positions, radii, masks, in_surface, probe, head, nxt, cell, ncx,
                           col_data, col_ids, col_count, col_x0, col_w, clamp, table, period)
        else:
            rests[n - start, 0] = x
            rests[n - start, 1] = y
            rests[n - start, 2] = left
            rests[n - start, 3] = right
        counters[0] += events
        if events > counters[1]:
            counters[1] = events
        n += 1
    return status, particle, extra


# -- fixing a particle -----------------------------------------------------------------
@jit_borrowed
def register_fixed(n, positions, radii, masks, in_surface, probe, head, nxt, cell, ncx,
                   col_data, col_ids, col_count, col_x0, col_w, clamp, table, period):
    """Bookkeeping for a newly fixed disk ``n`` (its position already in
    ``positions``): coverage masks of ``n`` and of its neighbours, the hash
    grid, and the surface columns (the arrays of the bundles
    :data:`~btr.backend.coverage2d.Coverage`,
    :data:`~btr.backend.spatial2d.HashGrid`,
    :data:`~btr.backend.spatial2d.Columns` and :data:`Bounds`; arrays, as it
    runs per particle).

    The caller has checked that ``n``'s column exists and has a free slot.
    """
    x = positions[n, 0]
    y = positions[n, 1]
    radius = radii[n]
    rho = radius + probe
    ncol = col_count.shape[0]
    mask = boundary_mask(table, x, y, radius, probe)
    key_mask = head.shape[0] - 1
    # a neighbour k matters within rho + radii[k] + probe of the centre, and
    # radii[k] <= cell / 2 - probe: only the cells that meet that box (a
    # small disk reads four or six cells, not nine). The result does not
    # depend on the order of the visits: masks are or-ed, and a buried
    # particle leaves its column keeping the order of the others.
    reach_box = (rho + 0.5 * cell) * (1.0 + TOL_CONTACT)
    x_lo, x_hi = _hash_range(x - reach_box, x + reach_box, cell, ncx)
    y_lo = int(np.floor((y - reach_box) / cell))
    y_hi = int(np.floor((y + reach_box) / cell))
    for ix in range(x_lo, x_hi + 1):
        kx = ix
        if ncx > 0:
            kx = ((ix % ncx) + ncx) % ncx
        for iy in range(y_lo, y_hi + 1):
            # two of the cells may share a slot of the table: their chain
            # is then visited twice, which changes nothing (the masks are
            # or-ed; a buried particle is removed only once)
            k = head[hash_key(kx, iy, key_mask)]
            while k >= 0:
                dx = wrap_dx(positions[k, 0] - x, period)
                dy = positions[k, 1] - y
                sigma_k = radii[k] + probe
                reach = rho + sigma_k
                surface_k = in_surface[k]
                # a buried neighbour only adds to n's mask; once that is full,
                # only surface neighbours still need n's arc on their circle
                if dx * dx + dy * dy < reach * reach and (surface_k or mask != FULL):
                    mask_n, mask_k = pair_masks(dx, dy, rho, sigma_k, mask != FULL, surface_k)
                    mask |= mask_n
                    if surface_k:
                        mk = masks[k] | mask_k
                        masks[k] = mk
                        if mk == FULL:
                            in_surface[k] = False
                            ck = column_of(positions[k, 0], col_x0, col_w, ncol, clamp)
                            column_remove(col_data, col_ids, col_count, ck, k)
                k = nxt[k]
    hash_insert(head, nxt, n, x, y, cell, ncx)
    masks[n] = mask
    if mask != FULL:
        in_surface[n] = True
        c = column_of(x, col_x0, col_w, ncol, clamp)
        column_insert(col_data, col_ids, col_count, c, x, y, radius, n)
    else:
        in_surface[n] = False


@jit
def register_existing(state, n_fixed, coverage, grid, columns, bounds):
    """Build the engine state from particles 0..n_fixed-1 already in place
    (the bundles as in :func:`deposit`).

    Returns -1 on success, else the index of a particle whose column is out
    of range or full (the caller grows the columns and calls again).
    """
    positions = state.positions
    col_count = columns.count
    ncol = col_count.shape[0]
    grid.head[:] = -1
    col_count[:] = 0
    for n in range(n_fixed):
        c = column_of(positions[n, 0], columns.x0, columns.width, ncol, columns.clamp)
        if c < 0 or c >= ncol or col_count[c] >= columns.ids.shape[1]:
            return n
        register_fixed(n, positions, state.radii, coverage.masks, coverage.in_surface,
                       coverage.probe, grid.head, grid.next, grid.cell, grid.ncx, columns.data,
                       columns.ids, col_count, columns.x0, columns.width, columns.clamp,
                       bounds.table, bounds.periods[0])
    return -1


# -- the kernel ------------------------------------------------------------------------
@jit
def deposit(state, coverage, grid, columns, bounds, scratch, paths, insert_x, insert_y,
            first_new, start, stop, rmax, seed, max_events, counters):
    """Deposit particles ``start .. stop-1`` (radii already set in ``state``).

    For each particle, :func:`trace` computes the path from the insertion
    point to rest, then (when its column exists and has room) fixes it:
    position and supports (:func:`_choose_supports`), then
    :func:`register_fixed`.

    ``insert_x[n - first_new]`` is the abscissa at which particle ``n``
    enters, ``insert_y`` its start height (empty: from above, see
    :func:`trace`); ``rmax`` the largest radius (length units); ``seed`` (uint64)
    the seed of the tie-breaking draws; ``max_events`` the most events per
    particle. ``counters`` (3,) int64 accumulates (events, largest event
    count of one particle, candidates kept by the geometric filters).
    ``scratch`` comes from :func:`make_scratch`; ``paths`` a :data:`~btr.backend.paths.PathBuffer`
    and :mod:`btr.engine.paths`.

    Returns ``(status, particle, extra)``: ``status`` is :data:`codes.OK` with
    ``particle == stop``, or a code for the particle that could not be
    finished (see :mod:`btr.backend.codes`) and its detail: the overlapping
    particle, the number of contacts, the number of events, or the column
    that is missing or full.
    """
    # the bundles unpacked once per call (see trace)
    positions = state.positions
    radii = state.radii
    supports = state.supports
    masks = coverage.masks
    in_surface = coverage.in_surface
    probe = coverage.probe
    head = grid.head
    nxt = grid.next
    cell = grid.cell
    ncx = grid.ncx
    col_data = columns.data
    col_ids = columns.ids
    col_count = columns.count
    col_x0 = columns.x0
    col_w = columns.width
    clamp = columns.clamp
    table = bounds.table
    period = bounds.periods[0]
    buf = scratch.buf
    buf_ids = scratch.buf_ids
    c_ids = scratch.c_ids
    c_n = scratch.c_n
    c_s = scratch.c_s
    c_slot = scratch.c_slot
    path_xy = paths.xyz
    path_info = paths.info
    path_count = paths.count
    return trace(start, stop, True, insert_x, insert_y, first_new, positions, radii, supports,
                 masks, in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count,
                 col_x0, col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids,
                 c_n, c_s, c_slot, path_xy, path_info, path_count, counters, np.empty((0, 4)))

