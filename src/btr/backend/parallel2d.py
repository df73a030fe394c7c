"""Parallel 2D deposition that gives the sequential result, bit for bit.

The particles are deposited in batches of ``k``:

1. **Speculation** (in parallel, ``numba.prange`` over lanes): each lane
   traces a contiguous run of the batch with
   :func:`btr.backend.deposit2d.trace` and ``fix=False``: every particle's
   complete path (each fall and roll) and its rest, against the packing
   as it stood when the batch started. This step reads the packing only;
   each lane writes its own scratch, recorded path and rests.
2. **Commit** (one thread, in order, :func:`commit`): particle ``j``'s
   rest is accepted unchanged if nothing that changed since the batch
   started comes within contact of its path; otherwise ``j`` is traced
   again against the packing as it is now. Then ``j`` is fixed with
   :func:`btr.backend.deposit2d.register_fixed` (cells, surface columns,
   coverage masks, supports): only the committing thread writes the state.

Why the test is exact. A path is a function of the surface columns (the
hash grid and positions are read only at a drum's entry or for given start
heights, which take the sequential kernel). A commit changes the columns
by the disk it adds and by the disks it buries (they leave the columns).
The path reads a column disk in three ways only: as the disk a fall or a
roll ends on (its contact circle meets the path), as a contact of the
contact set at the end of a motion (within the contact tolerance of an
event point), and as a contact being left (ditto). So a disk that stays
farther from every point of the path than the sum of the radii plus a
margin cannot change it, and neither can its absence. The test therefore
measures the exact distance from each added disk's centre *and each disk
that a commit buried* to every fall segment and roll arc of the path
(:func:`fall_distance`, :func:`arc_distance`), against ``r_c + r_j`` times
``1 +`` :data:`CONFLICT_MARGIN` (plus the margin times the arc's radius: a
roll may meet a contact up to a direction tolerance behind its start).
The margin is a thousand times the contact tolerance, so a distance off by
rounding errs towards a recomputation, which costs time, never the result.
The counter-based tie-breaking draws depend on (seed, particle, draw
number) only, so a path traced in a batch draws what it would draw alone.

The changed disks are found through a per-batch bucket list over the
surface columns: each commit appends its disk and the disks it buried; the
test of ``j`` reads the buckets of the columns within reach of its path.

The batch size adapts to the measured fraction of recomputed paths (the
conflict rate): it doubles while fewer than 1 in 32 paths of a batch are
traced again, and halves when more than 1 in 8 are, between the number of
lanes and the size of the scratch. Where even the smallest batches (one
particle per lane) trace more than 3 in 8 paths again -- a heap, whose
paths all run down the same two flanks -- speculation costs more than it
gives: the next particles are deposited sequentially (a stretch of 256,
doubling while the conflict rate stays high, up to 65536), then a window of
64 particles is speculated again.
"""
import math

import numpy as np
from numba import prange

from . import codes
from .codes import PATH_FALL, PATH_REST, PATH_ROLL
from .deposit2d import register_fixed, trace
from .jit import jit, jit_inline, jit_parallel
from .scalar import larger, smaller
from .spatial2d import column_of, column_span, fold_column, wrap_dx
from .tolerances import CONFLICT_MARGIN, TOL_CONTACT

__all__ = ["CONFLICT_MARGIN", "STAT_BATCHES", "STAT_RECOMPUTED", "STAT_SATURATED",
           "STAT_SEQUENTIAL", "STAT_SPECULATED", "STAT_STAMP", "arc_distance", "commit",
           "deposit_parallel", "fall_distance", "path_distance"]


#: slots of ``stats`` (int64) of :func:`deposit_parallel`
STAT_BATCHES = 0
STAT_SPECULATED = 1
STAT_RECOMPUTED = 2
STAT_STAMP = 3  # the bucket stamp of the last batch (the engine keeps it)
STAT_SATURATED = 4  # batches whose change lists filled up (the rest traced again)
STAT_SEQUENTIAL = 5  # particles deposited in sequential stretches

#: the particles of the smallest batches over which the conflict rate is judged
_WINDOW = 64
#: the first sequential stretch (particles) when speculation does not pay;
#: it doubles each time up to the last
_STRETCH_FIRST = 256
_STRETCH_LAST = 65536



# -- the distance from a point to a path ---------------------------------------------
@jit_inline
def fall_distance(cx, cy, x, y_low, y_high, period):
    """Distance from (cx, cy) to the vertical segment at abscissa ``x``
    from ``y_low`` up to ``y_high`` (``y_high`` may be +inf: a fall from
    above); ``period`` > 0 takes the nearest image in x (length units)."""
    dx = wrap_dx(x - cx, period)
    dy = 0.0
    if cy < y_low:
        dy = y_low - cy
    elif cy > y_high:
        dy = cy - y_high
    return math.sqrt(dx * dx + dy * dy)


@jit_inline
def _arc_distance_relative(wx, wy, sx, sy, ex, ey):
    """Distance from w to the arc from s to e about the origin, the arc
    less than a half turn (a roll goes downhill on the upper half of its
    partner's circle, at most a quarter turn); all relative to the centre."""
    best = smaller(math.sqrt((wx - sx) ** 2 + (wy - sy) ** 2),
                   math.sqrt((wx - ex) ** 2 + (wy - ey) ** 2))
    turn = sx * ey - sy * ex
    after_start = sx * wy - sy * wx
    before_end = wx * ey - wy * ex
    # w lies in the arc's sector: the nearest point of the circle is on the
    # arc (signs compared, not multiplied: products of tiny crosses underflow)
    if (turn > 0.0 and after_start >= 0.0 and before_end >= 0.0) or (
            turn < 0.0 and after_start <= 0.0 and before_end <= 0.0):
        rho = 0.5 * (math.sqrt(sx * sx + sy * sy) + math.sqrt(ex * ex + ey * ey))
        best = smaller(best, math.fabs(math.sqrt(wx * wx + wy * wy) - rho))
    return best


@jit_inline
def arc_distance(cx, cy, px, py, sx, sy, ex, ey, period):
    """Distance from (cx, cy) to the roll arc about (px, py) from the start
    (sx, sy) to the end (ex, ey) (absolute points; the arc less than a half
    turn). With ``period`` > 0 every image of the point within one period
    counts (a narrow periodic box); the arc's radius is then at most a
    quarter period (a period is at least 8 Rmax, a roll radius at most
    2 Rmax), so its ends' offsets from the centre are minimum images."""
    sdx = wrap_dx(sx - px, period)
    edx = wrap_dx(ex - px, period)
    wx = wrap_dx(cx - px, period)
    wy = cy - py
    best = _arc_distance_relative(wx, wy, sdx, sy - py, edx, ey - py)
    if period > 0.0:
        best = smaller(best, _arc_distance_relative(wx - period, wy, sdx, sy - py, edx,
                                                    ey - py))
        best = smaller(best, _arc_distance_relative(wx + period, wy, sdx, sy - py, edx,
                                                    ey - py))
    return best


@jit
def path_distance(cx, cy, path_xy, path_info, lo, hi, positions, period):
    """Distance from (cx, cy) to a recorded 2D path: entries ``lo .. hi-1``
    of ``path_xy`` (K, 2) and ``path_info`` (K, 3) (a start, falls and
    rolls, a rest; :mod:`btr.engine.paths`), the rolls about the partners'
    ``positions`` (N, 2). For tests and diagnostics (the commit inlines the
    same per-piece distances)."""
    best = np.inf
    for e in range(lo + 1, hi):
        kind = path_info[e, 1]
        if kind == PATH_FALL:
            best = smaller(best, fall_distance(cx, cy, path_xy[e, 0], path_xy[e, 1],
                                               path_xy[e - 1, 1], period))
        elif kind == PATH_ROLL:
            p = path_info[e, 2]
            best = smaller(best, arc_distance(cx, cy, positions[p, 0], positions[p, 1],
                                              path_xy[e - 1, 0], path_xy[e - 1, 1],
                                              path_xy[e, 0], path_xy[e, 1], period))
    return best


# -- the commit ----------------------------------------------------------------------
@jit_inline
def _conflicts(j, lo, hi, path_xy, path_info, positions, radii, period, rmax, col_x0, col_w,
               ncol, ent_x, ent_y, ent_r, ent_next, bucket_head, bucket_stamp, stamp):
    """Whether a disk changed since the batch started (an entry of the
    buckets) comes within contact of the path of ``j`` (entries ``lo ..
    hi-1`` of its lane's recorded path)."""
    radius = radii[j]
    # the path's extent in x, unwrapped from its first point
    x_ref = path_xy[lo + 1, 0]
    xu = x_ref
    x_min = x_ref
    x_max = x_ref
    for e in range(lo + 2, hi):
        xu = xu + wrap_dx(path_xy[e, 0] - path_xy[e - 1, 0], period)
        x_min = smaller(x_min, xu)
        x_max = larger(x_max, xu)
    reach = (radius + rmax) * (1.0 + 4.0 * CONFLICT_MARGIN)
    c_lo, c_hi = column_span(col_x0, col_w, ncol, period, x_min - reach, x_max + reach)
    found = False
    for c in range(c_lo, c_hi + 1):
        cc = fold_column(c, ncol, period)
        if bucket_stamp[cc] != stamp:
            continue
        q = bucket_head[cc]
        while q >= 0 and not found:
            cx = ent_x[q]
            cy = ent_y[q]
            contact = (ent_r[q] + radius) * (1.0 + CONFLICT_MARGIN)
            for e in range(lo + 1, hi):
                kind = path_info[e, 1]
                if kind == PATH_FALL:
                    d = fall_distance(cx, cy, path_xy[e, 0], path_xy[e, 1], path_xy[e - 1, 1],
                                      period)
                    if d < contact:
                        found = True
                elif kind == PATH_ROLL:
                    p = path_info[e, 2]
                    px = positions[p, 0]
                    py = positions[p, 1]
                    rho = radius + radii[p]
                    limit = contact + CONFLICT_MARGIN * rho
                    # a lower bound first: the distance to the arc's whole circle
                    wx = wrap_dx(cx - px, period)
                    wy = cy - py
                    ring = math.fabs(math.sqrt(wx * wx + wy * wy) - rho)
                    if ring < limit or period > 0.0:
                        d = arc_distance(cx, cy, px, py, path_xy[e - 1, 0], path_xy[e - 1, 1],
                                         path_xy[e, 0], path_xy[e, 1], period)
                        if d < limit:
                            found = True
                if found:
                    break
            q = ent_next[q]
        if found:
            break
    return found


@jit
def commit(lo, hi, first_new, insert_x, insert_y, positions, radii, supports, masks,
           in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0,
           col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s,
           c_slot, counters, l_path_xy, l_path_info, rests, path_lo, path_hi, path_lane,
           ent_x, ent_y, ent_r, ent_next, bucket_head, bucket_stamp, stamp, near, one_rest,
           local_counters, no_xy, no_info, no_count, stats):
    """Commit particles ``lo .. hi-1`` of a speculated batch in order.

    Particle ``j`` keeps its speculated rest ``rests[j - lo]`` (x, y, left,
    right) when its path (entries ``path_lo .. path_hi`` of lane
    ``path_lane`` of ``l_path_xy`` (L, P, 2), ``l_path_info`` (L, P, 3);
    ``path_lo`` -1: not speculated) meets none of the disks changed since
    the batch started; else it is traced again
    (:func:`~btr.backend.deposit2d.trace`) against the packing as it is.
    Then it is fixed. The disks changed (the fixed one, and those it
    buried) go to the buckets: entries ``ent_*`` (E,), lists per surface
    column ``bucket_head`` (ncol,) valid where ``bucket_stamp == stamp``.

    The remaining arguments are those of :func:`~btr.backend.deposit2d.trace`
    (the scratch of the committing thread), ``near`` (512,) int64 scratch,
    ``one_rest`` (1, 4), ``local_counters`` (3,), an empty path buffer
    ``no_xy``, ``no_info``, ``no_count`` and ``stats`` (6,) int64 (counts
    added to the ``STAT_*`` slots).

    Returns ``(status, particle, extra)`` as :func:`~btr.backend.deposit2d.trace`:
    ``particle`` is ``hi`` when all are fixed, else the one that is not
    (a column to grow, or an error of its path).
    """
    ncol = col_count.shape[0]
    capacity = col_ids.shape[1]
    n_entries = 0
    saturated = False
    status = codes.OK
    particle = hi
    extra = 0
    j = lo
    while j < hi and status == codes.OK:
        i = j - lo
        lane = path_lane[i]
        accept = path_lo[i] >= 0 and not saturated
        if accept:
            accept = not _conflicts(j, path_lo[i], path_hi[i], l_path_xy[lane],
                                    l_path_info[lane], positions, radii, period, rmax, col_x0,
                                    col_w, ncol, ent_x, ent_y, ent_r, ent_next, bucket_head,
                                    bucket_stamp, stamp)
        events = 0
        kept = 0
        if accept:
            x = rests[i, 0]
            y = rests[i, 1]
            left = int(rests[i, 2])
            right = int(rests[i, 3])
            events = path_hi[i] - path_lo[i] - 2
        else:
            stats[STAT_RECOMPUTED] += 1
            local_counters[:] = 0
            status, particle, extra = trace(
                j, j + 1, False, insert_x, insert_y, first_new, positions, radii, supports,
                masks, in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count,
                col_x0, col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids,
                c_ids, c_n, c_s, c_slot, no_xy, no_info, no_count, local_counters, one_rest)
            if status != codes.OK:
                break
            x = one_rest[0, 0]
            y = one_rest[0, 1]
            left = int(one_rest[0, 2])
            right = int(one_rest[0, 3])
            events = local_counters[0]
            kept = local_counters[2]
        # the checks that trace makes before fixing
        c = column_of(x, col_x0, col_w, ncol, clamp)
        if c < 0 or c >= ncol:
            status = codes.GROW_RANGE
            particle = j
            extra = c
            break
        if col_count[c] >= capacity:
            status = codes.GROW_CAPACITY
            particle = j
            extra = c
            break
        positions[j, 0] = x
        positions[j, 1] = y
        supports[j, 0] = left
        supports[j, 1] = right
        radius = radii[j]
        # the surface disks that this one may bury: within reach of its
        # circle on the coverage masks (see register_fixed)
        n_near = 0
        reach_max = radius + rmax + 2.0 * probe
        k_lo, k_hi = column_span(col_x0, col_w, ncol, period, x - reach_max, x + reach_max)
        for cq in range(k_lo, k_hi + 1):
            cc = fold_column(cq, ncol, period)
            for slot in range(col_count[cc]):
                ky = col_data[cc, slot, 1]
                if ky > y + reach_max:
                    continue
                if ky < y - reach_max:
                    break
                dx = wrap_dx(col_data[cc, slot, 0] - x, period)
                dy = ky - y
                reach = radius + col_data[cc, slot, 2] + 2.0 * probe
                if dx * dx + dy * dy < reach * reach:
                    if n_near < near.shape[0]:
                        near[n_near] = col_ids[cc, slot]
                        n_near += 1
                    else:
                        saturated = True
        register_fixed(j, positions, radii, masks, in_surface, probe, head, nxt, cell, ncx,
                       col_data, col_ids, col_count, col_x0, col_w, clamp, table, period)
        counters[0] += events
        counters[1] = larger(counters[1], events)
        counters[2] += kept
        # the changes for the particles after j in this batch
        for q in range(-1, n_near):
            k = j if q < 0 else near[q]
            if q >= 0 and in_surface[k]:
                continue
            if n_entries == ent_x.shape[0]:
                saturated = True  # the rest of the batch is traced again
                break
            ent_x[n_entries] = positions[k, 0]
            ent_y[n_entries] = positions[k, 1]
            ent_r[n_entries] = radii[k]
            b = column_of(positions[k, 0], col_x0, col_w, ncol, True)
            if bucket_stamp[b] != stamp:
                bucket_stamp[b] = stamp
                bucket_head[b] = -1
            ent_next[n_entries] = bucket_head[b]
            bucket_head[b] = n_entries
            n_entries += 1
        j += 1
    if saturated:
        stats[STAT_SATURATED] += 1
    if status == codes.OK:
        particle = hi
    return status, particle, extra


# -- the driver ----------------------------------------------------------------------
@jit_parallel
def deposit_parallel(start, stop, lanes, batch, fixed_batch, first_new, insert_x, insert_y,
                     positions, radii, supports, masks, in_surface, probe, head, nxt, cell,
                     ncx, col_data, col_ids, col_count, col_x0, col_w, clamp, table, period,
                     rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s, c_slot, counters,
                     l_buf, l_buf_ids, l_c_ids, l_c_n, l_c_s, l_c_slot, l_path_xy, l_path_info,
                     l_path_count, l_counters, rests, path_lo, path_hi, path_lane, ent_x, ent_y,
                     ent_r, ent_next, bucket_head, bucket_stamp, near, one_rest, local_counters,
                     no_xy, no_info, no_count, stats):
    """Deposit particles ``start .. stop-1`` in speculated batches, with the
    packing of :func:`btr.backend.deposit2d.deposit` (same arrays; see
    there) bit for bit.

    ``lanes`` is the number of runs a batch is split into (each traced by
    one thread, with the lane's scratch: ``l_*`` arrays with a leading
    axis of ``lanes``, laid out as :data:`~btr.backend.deposit2d.Scratch`
    and :data:`~btr.backend.paths.PathBuffer`). ``batch`` is the first
    batch size; with ``fixed_batch`` it stays, else it adapts to the
    conflict rate between ``lanes`` and ``rests.shape[0]``. The remaining
    arrays are the scratch of :func:`commit`. ``stats`` (6,) int64
    accumulates the ``STAT_*`` counts.

    Returns ``(status, particle, extra, batch)``: as
    :func:`~btr.backend.deposit2d.deposit`, and the batch size reached.
    """
    max_batch = rests.shape[0]
    n = start
    status = codes.OK
    particle = stop
    extra = 0
    sequential_left = 0
    stretch = _STRETCH_FIRST
    window_count = 0
    window_recomputed = 0
    while n < stop and status == codes.OK:
        if sequential_left > 0:
            hi = min(n + sequential_left, stop)
            status, particle, extra = trace(
                n, hi, True, insert_x, insert_y, first_new, positions, radii, supports, masks,
                in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0,
                col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n,
                c_s, c_slot, no_xy, no_info, no_count, counters, one_rest)
            stats[STAT_SEQUENTIAL] += particle - n
            sequential_left -= particle - n
            n = particle
            continue
        hi = min(n + batch, stop)
        count = hi - n
        for lane in prange(lanes):
            a = n + (count * lane) // lanes
            b = n + (count * (lane + 1)) // lanes
            for q in range(a - n, b - n):
                path_lo[q] = -1
                path_lane[q] = lane
            if b > a:
                l_path_count[lane, 0] = 0
                l_path_count[lane, 1] = 0
                l_path_count[lane, 2] = 0
                lane_status, lane_particle, _ = trace(
                    a, b, False, insert_x, insert_y, first_new, positions, radii, supports,
                    masks, in_surface, probe, head, nxt, cell, ncx, col_data, col_ids,
                    col_count, col_x0, col_w, clamp, table, period, rmax, seed, max_events,
                    l_buf[lane], l_buf_ids[lane], l_c_ids[lane], l_c_n[lane], l_c_s[lane],
                    l_c_slot[lane], l_path_xy[lane], l_path_info[lane], l_path_count[lane],
                    l_counters[lane], rests[a - n:b - n])
                # index the recorded paths: complete ones (ending at a rest) only
                done = b if lane_status == codes.OK else lane_particle
                total = l_path_count[lane, 0]
                e = 0
                while e < total:
                    p = l_path_info[lane, e, 0]
                    first = e
                    while e < total and l_path_info[lane, e, 0] == p:
                        e += 1
                    if p < done and l_path_info[lane, e - 1, 1] == PATH_REST:
                        path_lo[p - n] = first
                        path_hi[p - n] = e
        stats[STAT_BATCHES] += 1
        stats[STAT_SPECULATED] += count
        stats[STAT_STAMP] += 1
        before = stats[STAT_RECOMPUTED]
        status, particle, extra = commit(
            n, hi, first_new, insert_x, insert_y, positions, radii, supports, masks,
            in_surface, probe, head, nxt, cell, ncx, col_data, col_ids, col_count, col_x0,
            col_w, clamp, table, period, rmax, seed, max_events, buf, buf_ids, c_ids, c_n, c_s,
            c_slot, counters, l_path_xy, l_path_info, rests, path_lo, path_hi, path_lane,
            ent_x, ent_y, ent_r, ent_next, bucket_head, bucket_stamp, stats[STAT_STAMP], near,
            one_rest, local_counters, no_xy, no_info, no_count, stats)
        n = particle
        recomputed = stats[STAT_RECOMPUTED] - before
        if fixed_batch == 0 and status == codes.OK:
            if batch == lanes and lanes > 1:
                window_count += count
                window_recomputed += recomputed
                if window_count >= _WINDOW:
                    if 8 * window_recomputed > 3 * window_count:
                        sequential_left = stretch
                        stretch = min(2 * stretch, _STRETCH_LAST)
                    else:
                        stretch = _STRETCH_FIRST
                    window_count = 0
                    window_recomputed = 0
            if 32 * recomputed < count and count == batch:
                batch = min(2 * batch, max_batch)
                window_count = 0
                window_recomputed = 0
            elif 8 * recomputed > count:
                batch = max(batch // 2, lanes)
    for lane in range(lanes):
        counters[2] += l_counters[lane, 2]
        l_counters[lane, 2] = 0
    return status, particle, extra, batch
