"""The 2D Bottom-To-Top Reconstruction kernel (disks on a floor).

One particle at a time falls, rolls over fixed disks and is fixed where it is
stable (paper, Secs. 2-3). Every motion is solved in closed form:

* fall: the first contact of a vertical line with the contact circles
  (radius ``R + r_i``) of the candidates, eq. (2) of the paper;
* roll on a partner ``p``: the centre moves on the circle of radius
  ``R + r_p`` around ``p``, downhill, until it meets another contact circle,
  the floor line, a wall line, or the equator of ``p``, eqs. (3)-(4).

After every motion the *complete* contact set at the new position is
collected (all candidates within a relative gap tolerance, the floor and the
walls), and the next motion is chosen from it by steepest descent under
one-sided constraints: fall if no contact pushes back, else roll on the
partner whose tangent motion is fastest without pressing into any other
contact, else the disk is stable. Exactly balanced positions (a disk on the
very top of another) roll left or right at random; the draw is counter-based,
so it depends only on (seed, particle, draw number).

Coordinates are the engine frame: floor at y = 0; a box spans [0, width];
a periodic box stores x in [0, width).
"""
import math

import numpy as np

from . import codes
from .circles import circle_intersections
from .coverage2d import FULL, boundary_mask, pair_masks
from .jit import jit, jit_inline
from .paths import record_path
from .rng import uniform
from .scalar import larger, smaller
from .spatial2d import (column_insert, column_of, column_remove, column_span,
                        fold_column, hash_cell, hash_insert, hash_key, wrap_dx, wrap_x)

# relative gap below which two surfaces are in contact
TOL_CONTACT = 1e-9
# tolerance on products of unit vectors (direction tests)
TOL_DIRECTION = 1e-9
# a disk this close (relative) to the exact top of its partner is balanced:
# it may roll off either way. Farther, only downhill: with 1e-9 here, a disk
# between two neighbours 2.4e-9 apart across a top took the way back uphill
# at each of them, and crossed from one to the other for ever (the 3D
# kernel's TOL_LEVEL, which says why not smaller)
TOL_TOP = 1e-11
# relative overlap treated as an internal error rather than round-off
OVERLAP_GUARD = 1e-6
# an intersection this close (relative chord) to the start point is the contact
# the particle is leaving, not a new one
TOL_START = 1e-6
MAX_CONTACTS = 64
# this many consecutive events without displacement stop the run with an error
MAX_STILL_EVENTS = 64

FALL = 0
ROLL = 1
STABLE = 2


@jit_inline
def _roll_is_feasible(k, dirx, c_nx, c_ny, nc):
    """Whether rolling on contact ``k`` in direction ``dirx`` (+1: clockwise,
    to the right) presses into none of the other contacts."""
    tx = dirx * c_ny[k]  # unit tangent of the roll
    ty = -dirx * c_nx[k]
    for j in range(nc):
        if j != k and tx * c_nx[j] + ty * c_ny[j] < -TOL_DIRECTION:
            return False
    return True


@jit_inline
def _decide(c_ids, c_nx, c_ny, nc, seed, particle, draw):
    """Next motion from the contact set: (mode, contact slot, direction, draws used).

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
        if c_ny[k] > TOL_DIRECTION:
            mode = STABLE  # a contact pushes back: roll, or stable if no roll is possible
            break
    best = -1.0
    nchoice = 0
    if mode != FALL:
        # the fastest feasible roll, then how many are as fast within tolerance
        # (two passes: the count must not depend on the order of the contacts)
        for count_pass in (False, True):
            for k in range(nc):
                if c_ids[k] < 0 or c_ny[k] <= TOL_DIRECTION:
                    continue  # floor and walls are not rolled on; nor are side contacts
                for dirx in (-1, 1):
                    if math.fabs(c_nx[k]) > TOL_TOP and (c_nx[k] > 0.0) != (dirx > 0):
                        continue
                    if not _roll_is_feasible(k, dirx, c_nx, c_ny, nc):
                        continue
                    speed = math.fabs(c_nx[k])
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
                if c_ids[k] < 0 or c_ny[k] <= TOL_DIRECTION:
                    continue
                if math.fabs(c_nx[k]) < best - TOL_DIRECTION:
                    continue
                for dirx in (-1, 1):
                    if math.fabs(c_nx[k]) > TOL_TOP and (c_nx[k] > 0.0) != (dirx > 0):
                        continue
                    after_last = c_ids[k] > last_id or (c_ids[k] == last_id and dirx > last_dir)
                    if not after_last:
                        continue
                    if pick_k >= 0 and (c_ids[k] > c_ids[pick_k] or (
                            c_ids[k] == c_ids[pick_k] and dirx > pick_dir)):
                        continue
                    if not _roll_is_feasible(k, dirx, c_nx, c_ny, nc):
                        continue
                    pick_k = k
                    pick_dir = dirx
            last_id = c_ids[pick_k]
            last_dir = pick_dir
    return mode, pick_k, pick_dir, used


@jit
def _choose_supports(c_ids, c_nx, c_ny, nc):
    """The pair of contacts that holds the disk: (left support, right support)."""
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            return codes.FLOOR, codes.NONE
    best = -np.inf
    left = codes.NONE
    right = codes.NONE
    for a in range(nc):
        if c_nx[a] < -TOL_DIRECTION:
            continue  # partner a must be on the left (normal pointing right)
        for b in range(nc):
            if b == a or c_nx[b] > TOL_DIRECTION:
                continue
            # vertical component of the cone combination of the two normals
            value = -c_nx[b] * c_ny[a] + c_nx[a] * c_ny[b]
            better = value > best + 1e-12
            if not better and value >= best - 1e-12:
                better = (c_ids[a], c_ids[b]) < (left, right)
            if better:
                best = value
                left = c_ids[a]
                right = c_ids[b]
    return left, right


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
        if leaving and chord <= (TOL_START * rho) ** 2:
            continue  # the contact being left at the start
        if chord < best:
            best = chord
            bx = qx
            by = qy
    return best, bx, by


@jit_inline
def _roll_target(x, y, radius, px, py, rho, dirx, partner, col_data, col_ids,
                 col_count, col_x0, col_w, period, rmax, buf_xyr, buf_ids,
                 c_ids, nc, walls, width):
    """End point of a roll on the partner at (px, py): the first new contact
    along the arc, or the partner's equator.

    Scans the surface columns under the arc; the candidates that can touch
    the arc are copied to the buffer (for the contact set at the end point).
    Returns (x, y, number of buffered candidates, buffer slot of the
    candidate the roll ends on or -1).
    """
    sx = x - px
    sy = y - py
    ex = dirx * rho
    ey = 0.0
    best = (ex - sx) ** 2 + (ey - sy) ** 2
    bx = ex
    by = ey
    tol_behind = TOL_DIRECTION * rho * rho
    # candidates that can touch the circle of the roll are moved to the front
    # of the buffer: only they can be in contact at the end point
    kept = 0
    hit = -1  # buffer slot of the candidate the roll ends on
    ncol = col_count.shape[0]
    if dirx > 0:
        c_lo, c_hi = column_span(col_x0, col_w, ncol, period, x - radius - rmax,
                                 px + rho + radius + rmax)
    else:
        c_lo, c_hi = column_span(col_x0, col_w, ncol, period, px - rho - radius - rmax,
                                 x + radius + rmax)
    # columns are sorted by decreasing height: skip above, stop below the arc
    y_top = y + (radius + rmax) * (1.0 + TOL_CONTACT)
    y_bottom = py - (radius + rmax) * (1.0 + TOL_CONTACT)
    for c in range(c_lo, c_hi + 1):
        cc = fold_column(c, ncol, period)
        for slot in range(col_count[cc]):
            cy = col_data[cc, slot, 1]
            if cy > y_top:
                continue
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
            buf_xyr[kept, 0] = px + dx
            buf_xyr[kept, 1] = py + dy
            buf_xyr[kept, 2] = s - radius
            buf_ids[kept] = other
            kept += 1
            if other == partner:
                continue
            leaving = False
            for k in range(nc):
                if c_ids[k] == other:
                    leaving = True
            previous = best
            best, bx, by = _roll_hit(dx, dy, d2, s, rho, sx, sy, dirx, leaving, best, bx, by)
            if best < previous:
                hit = kept - 1
    # floor line y = radius
    fy = radius - py
    if 0.0 <= fy <= sy:
        fx = dirx * math.sqrt(larger(rho * rho - fy * fy, 0.0))
        chord = (fx - sx) ** 2 + (fy - sy) ** 2
        if chord < best:
            best = chord
            bx = fx
            hit = -1
            by = fy
    if walls:
        wx = (radius - px) if dirx < 0 else (width - radius - px)
        if math.fabs(wx) <= rho:
            wy = math.sqrt(larger(rho * rho - wx * wx, 0.0))
            if dirx * (sx * wy - sy * wx) <= tol_behind:
                chord = (wx - sx) ** 2 + (wy - sy) ** 2
                if chord < best:
                    best = chord
                    bx = wx
                    hit = -1
                    by = wy
    return px + bx, py + by, kept, hit


@jit
def register_fixed(n, positions, radii, masks, in_surface, head, nxt, cell, ncx,
                   probe, walls, width, period, col_data, col_ids, col_count,
                   col_x0, col_w, clamp):
    """Bookkeeping for a newly fixed disk ``n``: coverage masks of ``n`` and of
    its neighbours, the hash grid, and the surface columns.

    The caller has checked that ``n``'s column exists and has a free slot.
    """
    x = positions[n, 0]
    y = positions[n, 1]
    radius = radii[n]
    rho = radius + probe
    mask = boundary_mask(x, y, radius, probe, walls, width)
    cx, cy = hash_cell(x, y, cell, ncx)
    table = head.shape[0] - 1
    ncol = col_count.shape[0]
    if ncx > 0 and ncx < 3:
        x_lo = 0
        x_hi = ncx - 1
    else:
        x_lo = cx - 1
        x_hi = cx + 1
    for ix in range(x_lo, x_hi + 1):
        kx = ix
        if ncx > 0:
            kx = ((ix % ncx) + ncx) % ncx
        for iy in range(cy - 1, cy + 2):
            # two of the nine cells may share a slot of the table: their
            # chain is then visited twice, which changes nothing (the masks
            # are or-ed; a buried particle is removed only once)
            k = head[hash_key(kx, iy, table)]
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
def register_existing(positions, radii, n_fixed, masks, in_surface, head, nxt,
                      cell, ncx, probe, walls, width, period, col_data, col_ids,
                      col_count, col_x0, col_w, clamp):
    """Build the engine state from particles 0..n_fixed-1 already in place.

    Returns -1 on success, else the index of a particle whose column is out
    of range or full (the caller grows the columns and calls again).
    """
    ncol = col_count.shape[0]
    head[:] = -1
    col_count[:] = 0
    for n in range(n_fixed):
        c = column_of(positions[n, 0], col_x0, col_w, ncol, clamp)
        if c < 0 or c >= ncol or col_count[c] >= col_ids.shape[1]:
            return n
        register_fixed(n, positions, radii, masks, in_surface, head, nxt, cell,
                       ncx, probe, walls, width, period, col_data, col_ids,
                       col_count, col_x0, col_w, clamp)
    return -1


def scratch_arrays(capacity):
    """Scratch arrays of :func:`deposit` for surface columns of ``capacity``
    slots (a search spans at most 8 columns)."""
    size = 8 * capacity + 8
    return (np.empty((size, 3)), np.empty(size, dtype=np.int64),
            np.empty(MAX_CONTACTS, dtype=np.int64), np.empty(MAX_CONTACTS),
            np.empty(MAX_CONTACTS), np.empty(MAX_CONTACTS, dtype=np.int64))


@jit
def deposit(positions, radii, supports, insert_x, first_new, start, stop,
            masks, in_surface, head, nxt, cell, ncx,
            col_data, col_ids, col_count, col_x0, col_w,
            kind, width, probe, rmax, seed, max_events, counters,
            buf_xyr, buf_ids, c_ids, c_nx, c_ny, c_slot, path_xy, path_info, path_count):
    """Deposit particles ``start .. stop-1`` (radii already set).

    ``insert_x[n - first_new]`` is the abscissa at which particle ``n`` enters.
    ``counters`` accumulates (events, largest event count of one particle,
    candidates kept by the geometric filters). The last six arrays are
    scratch space from :func:`scratch_arrays` (allocated by the caller: arrays
    allocated here would be reference-counted on every event).

    Paths are recorded when ``path_xy`` (K, 2) has rows: every event appends
    (x, y) and (particle, kind, partner) to ``path_info`` (K, 3), see the
    ``PATH_*`` kinds and :mod:`btr.engine.paths`; ``path_count`` (3,) holds
    the number of entries, an overflow flag and the number of entries before
    the current particle.

    Returns ``(status, particle, extra)``: ``status`` is :data:`codes.OK` with
    ``particle == stop``, or a code for the particle that could not be
    finished (see :mod:`btr.backend.codes`).
    """
    walls = kind == codes.BOX
    clamp = kind != codes.OPEN
    period = width if kind == codes.PERIODIC else 0.0
    ncol = col_count.shape[0]
    cap = col_ids.shape[1]
    for n in range(start, stop):
        radius = radii[n]
        x = insert_x[n - first_new]
        y = np.inf
        nc = 0
        mode = FALL
        partner = -1
        px = py = partner_radius = 0.0
        dirx = 0
        draw = 0
        stable = False
        events = 0
        recording = path_xy.shape[0] > 0
        path_count[2] = path_count[0]  # the engine drops this particle's entries on growth
        if recording:
            record_path(path_xy, path_info, path_count, n, codes.PATH_START, -1, -1, x, y,
                        0.0)
        still = 0  # consecutive events that did not move the particle
        while events < max_events:
            events += 1
            x = wrap_x(x, period)
            x_before = x
            y_before = y
            if mode == FALL:
                best = radius  # the floor
                hit = -1  # buffer slot of the candidate the fall ends on
                reach_max = (radius + rmax) * (1.0 + TOL_CONTACT)
                m = 0  # candidates that can touch the vertical line go to the buffer
                c_lo, c_hi = column_span(col_x0, col_w, ncol, period,
                                         x - radius - rmax, x + radius + rmax)
                for c in range(c_lo, c_hi + 1):
                    cc = fold_column(c, ncol, period)
                    for slot in range(col_count[cc]):
                        # sorted by decreasing height: nothing further down can
                        # touch the particle once it is above them by a reach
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
                        buf_xyr[m, 0] = x + dx
                        buf_xyr[m, 1] = cy
                        buf_xyr[m, 2] = s - radius
                        buf_ids[m] = other
                        m += 1
                        if math.fabs(dx) >= s:
                            continue
                        leaving = False
                        for k in range(nc):
                            if c_ids[k] == other:
                                leaving = True
                        if leaving:
                            continue
                        contact_y = cy + math.sqrt(s * s - dx * dx)
                        if contact_y <= y and contact_y > best:
                            best = contact_y
                            hit = m - 1
                counters[2] += m
                y = best
            else:
                rho = radius + partner_radius
                px = x + wrap_dx(px - x, period)  # x may have been folded into the cell
                x, y, m, hit = _roll_target(x, y, radius, px, py, rho, dirx, partner,
                                            col_data, col_ids, col_count, col_x0, col_w,
                                            period, rmax, buf_xyr, buf_ids, c_ids, nc,
                                            walls, width)
                counters[2] += m
            # the complete contact set at the new position (written here, not in
            # a helper: array writes in a callee cost reference counting)
            nc = 0
            for i in range(m):
                dx = x - buf_xyr[i, 0]
                dy = y - buf_xyr[i, 1]
                s = radius + buf_xyr[i, 2]
                d2 = dx * dx + dy * dy
                # the candidate the motion ended on is in contact by construction,
                # even if rounding of the stored end point put it beyond the tolerance
                if d2 > (s * (1.0 + TOL_CONTACT)) ** 2 and i != hit:
                    continue
                dist = math.sqrt(d2)
                if dist - s < -OVERLAP_GUARD * s:
                    return codes.OVERLAP, n, buf_ids[i]
                if nc == MAX_CONTACTS:
                    return codes.TOO_MANY_CONTACTS, n, nc
                inv = 1.0 / dist
                c_slot[nc] = i
                c_ids[nc] = buf_ids[i]
                c_nx[nc] = dx * inv
                c_ny[nc] = dy * inv
                nc += 1
            # the floor and both walls, each independently: a disk can touch
            # the floor and a wall, or both walls of a box exactly 2R wide
            tol = TOL_CONTACT * radius
            on_floor = y - radius <= tol
            on_low = walls and x - radius <= tol
            on_high = walls and (width - radius) - x <= tol
            for boundary in (codes.FLOOR, codes.WALL_X_LOW, codes.WALL_X_HIGH):
                if not (on_floor or on_low or on_high):
                    break  # the common case: no boundary at all
                if not ((boundary == codes.FLOOR and on_floor)
                        or (boundary == codes.WALL_X_LOW and on_low)
                        or (boundary == codes.WALL_X_HIGH and on_high)):
                    continue
                if nc == MAX_CONTACTS:
                    return codes.TOO_MANY_CONTACTS, n, nc
                c_ids[nc] = boundary
                c_nx[nc] = 1.0 if boundary == codes.WALL_X_LOW else (
                    -1.0 if boundary == codes.WALL_X_HIGH else 0.0)
                c_ny[nc] = 1.0 if boundary == codes.FLOOR else 0.0
                c_slot[nc] = -1
                nc += 1
            if recording:
                record_path(path_xy, path_info, path_count, n,
                            codes.PATH_FALL if mode == FALL else codes.PATH_ROLL,
                            -1 if mode == FALL else partner, -1, x, y, 0.0)
            mode, slot, dirx, used = _decide(c_ids, c_nx, c_ny, nc, seed, n, draw)
            draw += used
            # a motion of length zero is legitimate now and then (a tie, a
            # contact reached at the start); many in a row mean no progress
            if x == x_before and y == y_before:
                still += 1
                if still > MAX_STILL_EVENTS and mode != STABLE:
                    return codes.STUCK, n, events
            else:
                still = 0
            if mode == STABLE:
                stable = True
                break
            if mode == ROLL:
                # the partner's data from the buffer, not from positions[]:
                # a random access into a large array on every event is a cache miss
                partner = c_ids[slot]
                px = buf_xyr[c_slot[slot], 0]
                py = buf_xyr[c_slot[slot], 1]
                partner_radius = buf_xyr[c_slot[slot], 2]
        if not stable:
            return codes.MAX_EVENTS, n, events
        x = wrap_x(x, period)
        c = column_of(x, col_x0, col_w, ncol, clamp)
        if c < 0 or c >= ncol or col_count[c] >= cap:
            if c < 0 or c >= ncol:
                return codes.GROW_RANGE, n, c
            return codes.GROW_CAPACITY, n, c
        if recording:
            record_path(path_xy, path_info, path_count, n, codes.PATH_REST, -1, -1, x, y,
                        0.0)
        left, right = _choose_supports(c_ids, c_nx, c_ny, nc)
        positions[n, 0] = x
        positions[n, 1] = y
        supports[n, 0] = left
        supports[n, 1] = right
        register_fixed(n, positions, radii, masks, in_surface, head, nxt, cell,
                       ncx, probe, walls, width, period, col_data, col_ids,
                       col_count, col_x0, col_w, clamp)
        counters[0] += events
        if events > counters[1]:
            counters[1] = events
    return codes.OK, stop, 0
