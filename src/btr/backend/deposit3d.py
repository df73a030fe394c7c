"""The 3D Bottom-To-Top Reconstruction kernel (spheres on a floor).

One sphere at a time falls, rolls over fixed spheres and is fixed where it is
stable. Every motion is a circle or a vertical line, solved in closed form:

* fall: the first contact of a vertical line with the contact spheres
  (radius ``R + r_i``) of the candidates, or the floor;
* roll on one sphere ``a``: the centre moves on the great circle of radius
  ``R + r_a`` in the vertical plane through both centres, downhill, until a
  new contact, a wall, the floor, or the equator of ``a``;
* roll on two supports ``a, b`` (spheres, or a sphere and a wall): the centre
  moves downhill on the circle where the two contact spheres (or the contact
  sphere and the wall's plane) intersect, until a new contact, the lowest
  point of the circle, or the point where one support stops carrying the
  sphere (its Lagrange multiplier reaches zero; the sphere then rolls on the
  other alone).

A circular motion is parametrised as ``C + rc (cos t u1 + sin t u2)`` with
``t`` from 0 (the start) to at most pi; each event is the first root of
``A cos t + B sin t = K``, and a candidate's contact sphere cuts the plane of
the circle in a circle, so its hit is a planar circle-circle intersection
(computed from factored differences, as in 2D). Points are kept as
``(cos t, sin t)`` and ordered by ``tan(t / 2)``: no trigonometric function
is evaluated on the per-event path.

After every motion the *complete* contact set at the new position is
collected (all candidates within a relative gap tolerance, the floor and the
walls, sorted by id so that every choice below is canonical), and the next
motion is the steepest descent under one-sided constraints: among the active
sets of size 0 (fall), 1 and 2 the one whose motion descends fastest while
no other contact is pressed and every active contact pushes (non-negative
multipliers). By Farkas' lemma, when none exists the upward vertical lies in
the cone of the contact normals: the sphere is stable, and three of them (or
the floor) are recorded as its supports. Balanced positions (exactly on the
top of a sphere, or on the crest of a groove) have no first-order descent but
are unstable: the sphere leaves them in a random feasible direction (a
uniform azimuth on a top, either way along a crest), drawn counter-based from
(seed, particle, draw number).

Every search has two passes: the cells' chains are walked with a
branch-free test (within a reach of the motion's bounding box?) that only
buffers ids, and the exact tests run on the few buffered spheres. Ties are
decided by id, never by the order of the chains, so the result does not
depend on how the grid is walked.

Coordinates: floor at z = 0; a box spans [0, width] x [0, depth]; a
periodic box stores x, y in [0, width) x [0, depth).
"""
import math

import numpy as np

from . import codes
from .circles import circle_intersections
from .jit import jit, jit_inline
from .paths import record_path
from .rng import uniform
from .scalar import box_gap, larger, smaller
from .spatial2d import wrap_x
from .spatial3d import box_candidates, column_key, fold, grid_insert, min_image

# relative gap below which two surfaces are in contact
TOL_CONTACT = 1e-9
# tolerance on products of unit vectors (direction tests)
TOL_DIRECTION = 1e-9
# a sphere this close (horizontal part of its normal) to the exact top of
# its support is balanced
TOL_TOP = 1e-9
# a balanced sphere (on a top or a crest) leaves it in any direction that
# rises at most this much at first order (rounding): not uphill by more,
# else a sphere stopped by a neighbour 1e-9 past the top crossed back to the
# wall on the other side, and back again, for ever. Not smaller: normals
# carry the rounding of the coordinates (a level crest 10^4 radii from the
# origin tilts by up to 1e-11, and 1e-12 took it for a slope); a crossing
# needs slopes of about 1e-9 r / (R + r), far above this unless R / r > 50
TOL_LEVEL = 1e-11
# a contact this close to tangent to a motion (|v . n|, rounding of contact
# points within TOL_CONTACT) is decided by the curvature of the motion
TOL_TANGENT = 1e-6
# a sphere contact pressed at most this much (|v . n|) by a circular motion
# that curves away from it fast enough is passed (see _feasible): the
# rounding of contact normals in crystals of equal spheres reaches 1e-6
TOL_PASS = 1e-5
# two contact normals this close to parallel do not define a groove
TOL_PARALLEL = 1e-12
# relative overlap treated as an internal error rather than round-off
OVERLAP_GUARD = 1e-6
# an intersection this close (angle along the circle) to the start point is
# the contact the sphere is leaving, not a new one
TOL_START = 1e-9
START_PROGRESS = 0.5 * TOL_START  # the same, as progress tan(t / 2)
MAX_CONTACTS = 64
# this many consecutive events without displacement stop the run with an error
MAX_STILL_EVENTS = 64
TWO_PI = 2.0 * math.pi

FALL = 0
ROLL1 = 1
ROLL2 = 2
STABLE = 3

# what ends a circular motion
END_ARC = 0      # the end of the arc (equator, lowest point, release)
END_HIT = 1      # a candidate sphere
END_FLOOR = 2
END_WALL = 3


@jit_inline
def _progress(a, b, radius):
    """Progress along a circle of ``radius`` of the point ``(a, b) = radius
    (cos t, sin t)``: ``tan(t / 2)``, increasing on (-pi, pi), +inf at pi.
    Events are ordered by it: no angle (no atan2) is ever computed. Each half
    circle uses the form that is well-conditioned there."""
    if a >= 0.0:
        value = b / (radius + a)
    elif b != 0.0:
        value = (radius - a) / b
    else:
        value = np.inf  # exactly half a turn
    return value


@jit_inline
def _first_root(a, b, k, lo, hi):
    """The first point with ``a cos t + b sin t = k`` whose progress lies in
    [lo, hi]: ``(progress, cos t, sin t)``, progress inf if there is none."""
    m2 = a * a + b * b
    best = np.inf
    best_c = 1.0
    best_s = 0.0
    if m2 > 0.0 and k * k <= m2:
        inv = 1.0 / m2
        c0 = k * a * inv
        s0 = k * b * inv
        h = math.sqrt(m2 - k * k) * inv
        for sign in (-1.0, 1.0):
            c = c0 - sign * h * b
            s = s0 + sign * h * a
            root_progress = _progress(c, s, 1.0)
            if lo <= root_progress <= hi and root_progress < best:
                best = root_progress
                best_c = c
                best_s = s
    return best, best_c, best_s


@jit_inline
def _plane_root(a, b, k, normal, lo, hi):
    """Where a circular motion reaches a plane it may not cross: the first
    root of ``a cos t + b sin t = k`` with progress in [lo, hi] (see
    :func:`_first_root`), the allowed side being ``(a cos t + b sin t - k) *
    normal >= 0``.

    A start already on the far side, within rounding (the plane is no
    contact, but the circle through the start, rebuilt from its centre and
    radius, may lie 1e-10 beyond it), moving further in, reaches the plane at
    once: its crossing lies behind the start, and the motion would pass
    through the wall or the floor."""
    if lo <= 0.0 and (a - k) * normal < 0.0 and b * normal < 0.0:
        return 0.0, 1.0, 0.0
    return _first_root(a, b, k, lo, hi)


@jit_inline
def _arc_range(centre, a1, a2, rc, c_end, s_end):
    """(min, max) of ``centre + rc (a1 cos t + a2 sin t)`` over the arc from
    t = 0 to the end point ``(c_end, s_end)`` (at most a half circle)."""
    v0 = centre + rc * a1
    v1 = centre + rc * (a1 * c_end + a2 * s_end)
    lo = smaller(v0, v1)
    hi = larger(v0, v1)
    # an interior extremum: the derivative changes sign along the arc
    slope_start = a2
    slope_end = a2 * c_end - a1 * s_end
    if slope_start > 0.0 > slope_end:
        hi = centre + rc * math.sqrt(a1 * a1 + a2 * a2)
    elif slope_start < 0.0 < slope_end:
        lo = centre - rc * math.sqrt(a1 * a1 + a2 * a2)
    return lo, hi


@jit_inline
def _arc_hit(qa, qb, sp, rc, leaving, best, best_a, best_b):
    """First point, ahead of the start (angle 0) and before progress ``best``,
    where the circle of radius ``rc`` around the origin meets the circle of
    radius ``sp`` around ``(qa, qb)`` (planar coordinates of the motion's
    circle). Returns the updated ``(best, point_a, point_b)``."""
    found, a1, b1, a2, b2 = circle_intersections(qa, qb, qa * qa + qb * qb, sp, rc)
    if found:
        for side in range(2):
            pa = a1 if side == 0 else a2
            pb = b1 if side == 0 else b2
            hit_progress = _progress(pa, pb, rc)
            if leaving:
                if hit_progress <= START_PROGRESS:
                    continue
            elif hit_progress < -0.5 * TOL_DIRECTION:
                continue  # behind the start (or past a half circle)
            if hit_progress < best:
                best = hit_progress
                best_a = pa
                best_b = pb
    return best, best_a, best_b


@jit_inline
def _wall_plane(wall, radius, width, depth):
    """Where a sphere of ``radius`` touches ``wall``: ``(axis, coordinate,
    normal)``, the centre's coordinate on ``axis`` (0: x, 1: y) and the sign
    of the wall's normal (into the box)."""
    axis = 0
    coordinate = radius
    normal = 1.0
    if wall == codes.WALL_X_HIGH:
        coordinate = width - radius
        normal = -1.0
    elif wall == codes.WALL_Y_LOW:
        axis = 1
    elif wall == codes.WALL_Y_HIGH:
        axis = 1
        coordinate = depth - radius
        normal = -1.0
    return axis, coordinate, normal


@jit_inline
def _feasible(vx, vy, vz, wx, wy, wz, c_n, c_s, nc, skip1, skip2):
    """Whether the motion with start direction ``v`` on a circle of radius
    vector ``w`` (from its centre to the sphere's; 0 for a fall) presses into
    no contact except ``skip1, skip2``.

    A contact tangent to the motion (``v . n`` zero within tolerance) is
    decided at second order: the circle must curve away from its contact
    sphere (radius ``c_s``; 0 for a wall's plane). A sphere contact is
    passed even when it is pressed at first order, down to ``v . n =
    -TOL_PASS``, if the circle curves away from it fast enough that the
    overlap on the way stays below ``TOL_CONTACT``: in crystals of equal
    spheres the normals of contacts that should be exactly tangent carry
    rounding of 1e-7 to 1e-6, and treating them as pressing declared spheres
    stable that were not (a roll along a row of neighbours). Walls and
    falls, which have no curvature to leave by, keep the strict test.
    """
    ok = True
    ww = wx * wx + wy * wy + wz * wz
    for j in range(nc):
        if j != skip1 and j != skip2:
            slope = vx * c_n[j, 0] + vy * c_n[j, 1] + vz * c_n[j, 2]
            if slope < -TOL_PASS or (slope < -TOL_DIRECTION
                                     and (ww <= 0.0 or c_s[j] <= 0.0)):
                ok = False
                break
            if slope <= TOL_TANGENT and ww > 0.0:
                bend = wx * c_n[j, 0] + wy * c_n[j, 1] + wz * c_n[j, 2]
                if c_s[j] > 0.0:
                    # ww - s bend is ww times the second derivative of |p - K|^2 / 2
                    # along the path: passing a contact pressed at a slope costs
                    # an overlap of slope^2 / (2 (that - slope^2)) of s, at most
                    # TOL_CONTACT
                    curvature = ww - c_s[j] * bend
                    curving_in = curvature < -TOL_DIRECTION * ww
                    if slope < -TOL_DIRECTION:
                        curving_in = curvature < slope * slope * (1.0 + 0.5 / TOL_CONTACT) * ww
                else:
                    curving_in = bend > TOL_DIRECTION * math.sqrt(ww)
                if curving_in:
                    ok = False
                    break
    return ok


@jit_inline
def _groove_radius(c_n, c_s, k, j):
    """Radius vector ``w`` (centre of the groove circle of supports k, j to
    the sphere's centre): the part of ``s_k n_k`` across the groove axis."""
    if c_s[j] > 0.0 and c_s[k] > 0.0:
        ex = c_s[k] * c_n[k, 0] - c_s[j] * c_n[j, 0]
        ey = c_s[k] * c_n[k, 1] - c_s[j] * c_n[j, 1]
        ez = c_s[k] * c_n[k, 2] - c_s[j] * c_n[j, 2]
        sphere = k
    elif c_s[k] > 0.0:
        ex = c_n[j, 0]
        ey = c_n[j, 1]
        ez = c_n[j, 2]
        sphere = k
    else:
        ex = c_n[k, 0]
        ey = c_n[k, 1]
        ez = c_n[k, 2]
        sphere = j
    norm = math.sqrt(ex * ex + ey * ey + ez * ez)
    ex /= norm
    ey /= norm
    ez /= norm
    along = c_n[sphere, 0] * ex + c_n[sphere, 1] * ey + c_n[sphere, 2] * ez
    rho = c_s[sphere]
    return (rho * (c_n[sphere, 0] - along * ex), rho * (c_n[sphere, 1] - along * ey),
            rho * (c_n[sphere, 2] - along * ez))


@jit_inline
def _azimuth_arc(c_n, c_s, nc, skip):
    """The arc ``(start, length)`` of horizontal directions off the top of
    contact ``skip`` that press into no other contact and do not climb back
    over the top (length 0: none; 2 pi: all)."""
    start = 0.0
    length = TWO_PI
    rho = c_s[skip]
    for j in range(nc):
        hj = math.hypot(c_n[j, 0], c_n[j, 1])
        if j == skip:
            if hj <= TOL_LEVEL:
                continue  # on the top within rounding: every way leads down
            # a direction d rises at the rate -(d . n) n_z: the half circle
            # away from the top, within rounding
            half = math.acos(larger(-1.0, -TOL_LEVEL / hj))
        elif hj <= TOL_DIRECTION:
            # tangent to every horizontal move: second order (the roll's
            # radius vector is rho * up)
            if c_s[j] > 0.0 and rho * rho - c_s[j] * rho * c_n[j, 2] < -TOL_DIRECTION * rho * rho:
                length = 0.0
                break
            continue
        else:
            half = math.acos(larger(-1.0, -TOL_DIRECTION / hj))
        new_start = math.atan2(c_n[j, 1], c_n[j, 0]) - half
        new_length = 2.0 * half
        if length >= TWO_PI:
            start = new_start
            length = new_length
            continue
        offset = new_start - start
        offset -= TWO_PI * math.floor(offset / TWO_PI)
        # two arcs of at most ~pi meet in at most two pieces: keep the longer
        s1 = larger(0.0, offset)
        e1 = smaller(length, offset + new_length)
        s2 = 0.0
        e2 = smaller(length, offset - TWO_PI + new_length)
        if e2 - s2 > e1 - s1:
            s1 = s2
            e1 = e2
        if e1 - s1 <= TOL_DIRECTION:
            length = 0.0
            break
        start += s1
        length = e1 - s1
    return start, length


@jit
def _decide(c_ids, c_n, c_s, nc, seed, particle, draw):
    """Next motion from the (id-sorted) contact set.

    Returns ``(mode, slot a, slot b, tx, ty, tz, draws used)``: the contact
    slots of the supports of a roll and the unit direction of its start.

    A function of its own, not inlined: the event loop then keeps its
    registers for itself (a heap of 3·10^4 spheres took 4 % less time).
    """
    # one return statement: with several, Numba's reference-count pruning
    # leaves an incref/decref pair per array argument on every event
    mode = FALL
    slot_a = -1
    slot_b = -1
    tx = 0.0
    ty = 0.0
    tz = 0.0
    used = 0
    on_floor = False
    pushes = False
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            on_floor = True
        if c_n[k, 2] > TOL_DIRECTION:
            pushes = True
    if on_floor:
        mode = STABLE
    elif pushes:
        mode = STABLE
        best = TOL_DIRECTION  # a first-order motion must descend faster than this
        # on one sphere: the steepest descent in its tangent plane
        for k in range(nc):
            nz = c_n[k, 2]
            if c_ids[k] < 0 or nz <= TOL_DIRECTION:
                continue
            h = math.sqrt(c_n[k, 0] * c_n[k, 0] + c_n[k, 1] * c_n[k, 1])
            if h <= TOL_TOP or h <= best:
                continue
            vx = nz * c_n[k, 0] / h
            vy = nz * c_n[k, 1] / h
            rho = c_s[k]
            if _feasible(vx, vy, -h, rho * c_n[k, 0], rho * c_n[k, 1], rho * c_n[k, 2],
                         c_n, c_s, nc, k, -1):
                best = h
                mode = ROLL1
                slot_a = k
                tx = vx
                ty = vy
                tz = -h
        # on two supports: along their groove, both pushing. A feasible roll
        # on one support is already the steepest descent (the projection is
        # unique): grooves are tried only without one
        for k in range(nc if mode == STABLE else 0):
            for j in range(k + 1, nc):
                if c_ids[k] < 0 and c_ids[j] < 0:
                    continue  # two walls: a vertical line, i.e. a fall
                vx = c_n[k, 1] * c_n[j, 2] - c_n[k, 2] * c_n[j, 1]
                vy = c_n[k, 2] * c_n[j, 0] - c_n[k, 0] * c_n[j, 2]
                vz = c_n[k, 0] * c_n[j, 1] - c_n[k, 1] * c_n[j, 0]
                length = math.sqrt(vx * vx + vy * vy + vz * vz)
                if length <= TOL_PARALLEL:
                    continue
                if vz > 0.0:
                    length = -length
                vx /= length
                vy /= length
                vz /= length
                if -vz <= best:
                    continue
                cosine = c_n[k, 0] * c_n[j, 0] + c_n[k, 1] * c_n[j, 1] + c_n[k, 2] * c_n[j, 2]
                # both must push; a multiplier negative within TOL_TANGENT is
                # accepted too: rolling on the other support alone was refused
                # above, so it curves back into this one (the sphere is held
                # in the groove by curvature)
                if c_n[k, 2] - cosine * c_n[j, 2] < -TOL_TANGENT \
                        or c_n[j, 2] - cosine * c_n[k, 2] < -TOL_TANGENT:
                    continue  # one of them would not push: not this active set
                wx, wy, wz = _groove_radius(c_n, c_s, k, j)
                if _feasible(vx, vy, vz, wx, wy, wz, c_n, c_s, nc, k, j):
                    best = -vz
                    mode = ROLL2
                    slot_a = k
                    slot_b = j
                    tx = vx
                    ty = vy
                    tz = vz
        if mode == STABLE:
            # balanced on a top or a crest: count the feasible ways off it, in
            # canonical order, then take one at random (second pass)
            options = 0
            pick = -1
            for counting in (True, False):
                if not counting:
                    if options == 0:
                        break
                    pick = smaller(int(uniform(seed, particle, draw) * options), options - 1)
                    used = 1
                index = 0
                for k in range(nc):
                    nz = c_n[k, 2]
                    if c_ids[k] < 0 or nz <= TOL_DIRECTION:
                        continue
                    if math.hypot(c_n[k, 0], c_n[k, 1]) > TOL_TOP:
                        continue
                    start, length = _azimuth_arc(c_n, c_s, nc, k)
                    if length <= TOL_DIRECTION:
                        continue
                    if not counting and index == pick:
                        angle = start + length * uniform(seed, particle, draw + 1)
                        used = 2
                        mode = ROLL1
                        slot_a = k
                        tx = math.cos(angle)
                        ty = math.sin(angle)
                        tz = 0.0
                    index += 1
                for k in range(nc):
                    for j in range(k + 1, nc):
                        if c_ids[k] < 0 and c_ids[j] < 0:
                            continue
                        if c_n[k, 2] <= TOL_DIRECTION and c_n[j, 2] <= TOL_DIRECTION:
                            continue
                        vx = c_n[k, 1] * c_n[j, 2] - c_n[k, 2] * c_n[j, 1]
                        vy = c_n[k, 2] * c_n[j, 0] - c_n[k, 0] * c_n[j, 2]
                        vz = c_n[k, 0] * c_n[j, 1] - c_n[k, 1] * c_n[j, 0]
                        length = math.sqrt(vx * vx + vy * vy + vz * vz)
                        if length <= TOL_PARALLEL or math.fabs(vz) > TOL_DIRECTION * length:
                            continue
                        cosine = (c_n[k, 0] * c_n[j, 0] + c_n[k, 1] * c_n[j, 1]
                                  + c_n[k, 2] * c_n[j, 2])
                        if c_n[k, 2] - cosine * c_n[j, 2] < -TOL_DIRECTION \
                                or c_n[j, 2] - cosine * c_n[k, 2] < -TOL_DIRECTION:
                            continue
                        h = math.hypot(vx, vy)
                        wx, wy, wz = _groove_radius(c_n, c_s, k, j)
                        if wz <= 0.0:
                            continue  # the lowest point of the groove, not its crest
                        for sign in (1.0, -1.0):
                            if sign * vz > TOL_LEVEL * length:
                                continue  # before the crest's top that way: uphill
                            ux = sign * vx / h
                            uy = sign * vy / h
                            if not _feasible(ux, uy, 0.0, wx, wy, wz, c_n, c_s, nc, k, j):
                                continue
                            if not counting and index == pick:
                                mode = ROLL2
                                slot_a = k
                                slot_b = j
                                tx = ux
                                ty = uy
                                tz = 0.0
                            index += 1
                if counting:
                    options = index
    return mode, slot_a, slot_b, tx, ty, tz, used


@jit
def _choose_supports(c_ids, c_n, nc, out):
    """Write into ``out`` (3,) the three contacts whose cone holds the upward
    vertical with the largest margin (or the floor)."""
    out[0] = codes.NONE
    out[1] = codes.NONE
    out[2] = codes.NONE
    for k in range(nc):
        if c_ids[k] == codes.FLOOR:
            out[0] = codes.FLOOR
            return
    best = -np.inf
    for a in range(nc):
        for b in range(a + 1, nc):
            for c in range(b + 1, nc):
                # N lambda = e_z by Cramer's rule (z components of cross products)
                nbc_z = c_n[b, 0] * c_n[c, 1] - c_n[b, 1] * c_n[c, 0]
                nca_z = c_n[c, 0] * c_n[a, 1] - c_n[c, 1] * c_n[a, 0]
                nab_z = c_n[a, 0] * c_n[b, 1] - c_n[a, 1] * c_n[b, 0]
                det = (c_n[a, 0] * (c_n[b, 1] * c_n[c, 2] - c_n[b, 2] * c_n[c, 1])
                       + c_n[a, 1] * (c_n[b, 2] * c_n[c, 0] - c_n[b, 0] * c_n[c, 2])
                       + c_n[a, 2] * nbc_z)
                if math.fabs(det) <= 1e-12:
                    continue
                la = nbc_z / det
                lb = nca_z / det
                lc = nab_z / det
                total = la + lb + lc
                if total <= 0.0:
                    continue
                margin = smaller(smaller(la, lb), lc) / total
                if margin > best:
                    best = margin
                    out[0] = c_ids[a]
                    out[1] = c_ids[b]
                    out[2] = c_ids[c]
    if best == -np.inf:
        # fewer than three independent normals (a stack exactly vertical, a
        # crest blocked on both sides): the contacts that push most
        filled = 0
        for k in range(nc):
            if filled < 3 and c_n[k, 2] > TOL_DIRECTION:
                out[filled] = c_ids[k]
                filled += 1


def scratch_arrays(capacity):
    """Scratch arrays of :func:`deposit`: a candidate buffer of ``capacity``
    entries and the contact set."""
    return (np.empty((capacity, 4)), np.empty(capacity, dtype=np.int64),
            np.empty(MAX_CONTACTS, dtype=np.int64), np.empty((MAX_CONTACTS, 3)),
            np.empty(MAX_CONTACTS), np.empty(MAX_CONTACTS, dtype=np.int64),
            np.empty(3, dtype=np.int64))


@jit
def deposit(positions, radii, supports, xyzr, insert_xy, first_new, start, stop,
            head, links, top, cell, ncx, ncy, kind, width, depth, rmax, seed,
            max_events, counters, buf, buf_ids, c_ids, c_n, c_s, c_slot, chosen,
            path_xyz, path_info, path_count):
    """Deposit spheres ``start .. stop-1`` (radii already set).

    ``insert_xy[n - first_new]`` is where sphere ``n`` enters (x, y).
    ``counters`` accumulates (events, largest event count of one sphere,
    candidates buffered). ``head, links, top`` are the grid of
    :mod:`btr.backend.spatial3d` with cell sides ``cell`` (3,) and ``ncx,
    ncy`` cells per period (0: not periodic). ``buf .. chosen`` are scratch
    space from :func:`scratch_arrays`.

    ``xyzr`` (N, 4) holds the centre and radius of every fixed sphere side by
    side (one cache line per candidate instead of two); the kernel fills it
    for the spheres it fixes.

    Paths are recorded when ``path_xyz`` (K, 3) has rows (see
    :mod:`btr.engine.paths`): every event appends its end point and
    (particle, kind, support a, support b) to ``path_info`` (K, 4).

    Returns ``(status, particle, extra)``: :data:`codes.OK` with ``particle ==
    stop``, or a code for the sphere that could not be finished.
    """
    walls = kind == codes.BOX
    period_x = width if kind == codes.PERIODIC else 0.0
    period_y = depth if kind == codes.PERIODIC else 0.0
    mask = head.shape[0] - 1
    top_mask = top.shape[0] - 1
    capacity = buf_ids.shape[0]
    cx = cell[0]
    cy = cell[1]
    cz = cell[2]
    recording = path_xyz.shape[0] > 0
    for n in range(start, stop):
        radius = radii[n]
        reach_max = (radius + rmax) * (1.0 + TOL_CONTACT)
        x = insert_xy[n - first_new, 0]
        y = insert_xy[n - first_new, 1]
        z = np.inf
        path_count[2] = path_count[0]
        if recording:
            record_path(path_xyz, path_info, path_count, n, codes.PATH_START, codes.NONE,
                        codes.NONE, wrap_x(x, period_x), wrap_x(y, period_y), z)
        nc = 0
        mode = FALL
        events = 0
        draw = 0
        still = 0
        stable = False
        # the current circular motion
        ox = oy = oz = rc = 0.0
        u1x = u1y = u1z = u2x = u2y = u2z = 0.0
        c_end = 1.0  # end of the arc: cos, sin and progress
        s_end = 0.0
        key_end = 0.0
        id_a = id_b = codes.NONE
        while events < max_events:
            events += 1
            x = wrap_x(x, period_x)
            y = wrap_x(y, period_y)
            x_before = x
            y_before = y
            z_before = z
            hit = -1  # buffer slot of the candidate the motion ends on
            m = 0
            if mode == FALL:
                best = radius  # the floor
                ix_lo = int(math.floor((x - reach_max) / cx))
                ix_hi = int(math.floor((x + reach_max) / cx))
                iy_lo = int(math.floor((y - reach_max) / cy))
                iy_hi = int(math.floor((y + reach_max) / cy))
                if ncx > 0:
                    ix_hi = smaller(ix_hi, ix_lo + ncx - 1)
                if ncy > 0:
                    iy_hi = smaller(iy_hi, iy_lo + ncy - 1)
                iz_hi = -1
                for ix in range(ix_lo, ix_hi + 1):
                    for iy in range(iy_lo, iy_hi + 1):
                        level = top[column_key(fold(ix, ncx), fold(iy, ncy)) & top_mask]
                        iz_hi = larger(iz_hi, int(level))
                if z < np.inf:
                    iz_hi = smaller(iz_hi, int(math.floor((z + reach_max) / cz)))
                for iz in range(iz_hi, -1, -1):
                    if (iz + 1) * cz + reach_max < best:
                        break  # nothing lower can be hit or touched
                    # this level's spheres within a reach of the line (branch-free,
                    # as in the rolls), then the exact tests on them
                    level_start = m
                    for ix in range(ix_lo, ix_hi + 1):
                        gap_x = box_gap(ix * cx, (ix + 1) * cx, x, x)
                        for iy in range(iy_lo, iy_hi + 1):
                            gap_y = box_gap(iy * cy, (iy + 1) * cy, y, y)
                            if gap_x * gap_x + gap_y * gap_y > reach_max * reach_max:
                                continue  # a corner column out of reach of the line
                            base = column_key(fold(ix, ncx), fold(iy, ncy))
                            if iz > top[base & top_mask]:
                                continue  # above the column's highest sphere
                            k = head[(base + iz) & mask]
                            while k >= 0:
                                if m == capacity:
                                    return codes.BUFFER_FULL, n, m
                                pz = xyzr[k, 2]
                                reach = (radius + xyzr[k, 3]) * (1.0 + TOL_CONTACT)
                                dx = min_image(xyzr[k, 0] - x, period_x)
                                dy = min_image(xyzr[k, 1] - y, period_y)
                                buf_ids[m] = k
                                m += ((pz <= z + reach) & (pz + reach >= best)
                                      & (dx * dx + dy * dy <= reach * reach))
                                k = links[k, 0]
                    for i in range(level_start, m):
                        k = buf_ids[i]
                        pz = xyzr[k, 2]
                        dx = min_image(xyzr[k, 0] - x, period_x)
                        dy = min_image(xyzr[k, 1] - y, period_y)
                        buf[i, 0] = x + dx
                        buf[i, 1] = y + dy
                        buf[i, 2] = pz
                        buf[i, 3] = xyzr[k, 3]
                        s = radius + xyzr[k, 3]
                        d2 = dx * dx + dy * dy
                        # grazing lines pass beside (see the rolls)
                        if d2 < (s * (1.0 - TOL_CONTACT)) ** 2:
                            leaving = False
                            for j in range(nc):
                                if c_ids[j] == k:
                                    leaving = True
                            if not leaving:
                                top_z = pz + math.sqrt(s * s - d2)
                                if top_z <= z and (top_z > best or (
                                        top_z == best and hit >= 0 and k < buf_ids[hit])):
                                    best = top_z
                                    hit = i
                z = best
            else:
                # the circle C + rc (cos t u1 + sin t u2), t from 0 to the end point
                e3x = u1y * u2z - u1z * u2y
                e3y = u1z * u2x - u1x * u2z
                e3z = u1x * u2y - u1y * u2x
                x_lo, x_hi = _arc_range(ox, u1x, u2x, rc, c_end, s_end)
                y_lo, y_hi = _arc_range(oy, u1y, u2y, rc, c_end, s_end)
                z_lo, z_hi = _arc_range(oz, u1z, u2z, rc, c_end, s_end)
                best_t = key_end
                best_c = c_end
                best_s = s_end
                end = END_ARC
                hit_a = hit_b = 0.0
                # 1. the ids of the spheres within their reach of the arc's box
                m = box_candidates(head, links, top, xyzr, buf_ids, radius, reach_max,
                                   1.0 + TOL_CONTACT, x_lo, x_hi, y_lo, y_hi, z_lo, z_hi,
                                   ox, oy, oz, cell, ncx, ncy, period_x, period_y)
                if m < 0:
                    return codes.BUFFER_FULL, n, capacity
                # 2. the exact tests on the buffered spheres; those that can touch
                # the circle stay in the buffer (moved to the front), the others
                # cannot be in contact at the end of the motion
                kept = 0
                for i in range(m):
                    k = buf_ids[i]
                    qx = min_image(xyzr[k, 0] - ox, period_x)
                    qy = min_image(xyzr[k, 1] - oy, period_y)
                    qz = xyzr[k, 2] - oz
                    s = radius + xyzr[k, 3]
                    support = k == id_a or k == id_b  # in contact all along
                    qa = qb = qe = ring = 0.0
                    if not support:
                        qa = qx * u1x + qy * u1y + qz * u1z
                        qb = qx * u2x + qy * u2y + qz * u2z
                        qe = qx * e3x + qy * e3y + qz * e3z
                        ring = math.sqrt(qa * qa + qb * qb) - rc
                        if ring * ring + qe * qe > (s * (1.0 + TOL_CONTACT)) ** 2:
                            continue  # cannot touch any point of the circle
                    buf[kept, 0] = ox + qx
                    buf[kept, 1] = oy + qy
                    buf[kept, 2] = oz + qz
                    buf[kept, 3] = xyzr[k, 3]
                    buf_ids[kept] = k
                    kept += 1
                    # a contact sphere the whole circle only grazes (within
                    # the tolerance) does not stop the motion: the hit of a
                    # tangent circle is ill-conditioned (sqrt of round-off)
                    if support or ring * ring + qe * qe >= (s * (1.0 - TOL_CONTACT)) ** 2:
                        continue
                    leaving = False
                    for j in range(nc):
                        if c_ids[j] == k:
                            leaving = True
                    span = math.sqrt(s * s - qe * qe)
                    if span > rc and qa * qa + qb * qb <= (span - rc) ** 2:
                        # the circle lies inside k's contact circle in floating
                        # point: internally tangent, at the start, within
                        # rounding, so the circles do not cross
                        reached = np.inf
                        point_a = rc
                        point_b = 0.0
                        if not leaving:
                            # k is no contact: the motion meets it at once
                            reached = 0.0
                        elif qb < 0.0:
                            # leaving k at first order, the circle comes back to
                            # it as far past its point farthest from k (-q) as
                            # the start lies before it
                            norm = math.sqrt(qa * qa + qb * qb)
                            far_a = -qa / norm
                            far_b = -qb / norm
                            point_a = rc * (far_a * far_a - far_b * far_b)
                            point_b = rc * 2.0 * far_a * far_b
                            reached = _progress(point_a, point_b, rc)
                    else:
                        reached, point_a, point_b = _arc_hit(qa, qb, span, rc, leaving, np.inf,
                                                             0.0, 0.0)
                    # exact ties go to the lowest id: the result must
                    # not depend on the order of the hash chains
                    if reached < best_t or (
                            reached == best_t and end == END_HIT and k < buf_ids[hit]):
                        best_t = reached
                        hit_a = point_a
                        hit_b = point_b
                        hit = kept - 1
                        end = END_HIT
                m = kept
                # the floor z = radius (out of reach of most arcs: the margin
                # covers the rounding of the arc's lowest point)
                t_floor = np.inf
                c_floor = s_floor = 0.0
                if z_lo - radius <= 1e-9 * (radius + math.fabs(oz) + rc):
                    t_floor, c_floor, s_floor = _plane_root(rc * u1z, rc * u2z, radius - oz, 1.0,
                                                            0.0, best_t)
                if t_floor < best_t:
                    best_t = t_floor
                    best_c = c_floor
                    best_s = s_floor
                    end = END_FLOOR
                    hit = -1
                wall_hit = codes.NONE
                if walls:
                    for wall in (codes.WALL_X_LOW, codes.WALL_X_HIGH,
                                 codes.WALL_Y_LOW, codes.WALL_Y_HIGH):
                        if wall == id_b:
                            continue  # rolling along it
                        lo = 0.0
                        for j in range(nc):
                            if c_ids[j] == wall:
                                lo = START_PROGRESS  # leaving it: not its start point
                        axis, coordinate, normal = _wall_plane(wall, radius, width, depth)
                        a_wall, b_wall, k_wall = ((rc * u1x, rc * u2x, coordinate - ox)
                                                  if axis == 0 else
                                                  (rc * u1y, rc * u2y, coordinate - oy))
                        t_wall, c_wall, s_wall = _plane_root(a_wall, b_wall, k_wall, normal, lo,
                                                             best_t)
                        if t_wall < best_t:
                            best_t = t_wall
                            best_c = c_wall
                            best_s = s_wall
                            end = END_WALL
                            wall_hit = wall
                            hit = -1
                if end == END_HIT:
                    x = ox + hit_a * u1x + hit_b * u2x
                    y = oy + hit_a * u1y + hit_b * u2y
                    z = oz + hit_a * u1z + hit_b * u2z
                else:
                    ca = rc * best_c
                    sb = rc * best_s
                    x = ox + ca * u1x + sb * u2x
                    y = oy + ca * u1y + sb * u2y
                    z = oz + ca * u1z + sb * u2z
                    if end == END_FLOOR:
                        z = radius
                    elif end == END_WALL:
                        axis, coordinate, _ = _wall_plane(wall_hit, radius, width, depth)
                        if axis == 0:
                            x = coordinate
                        else:
                            y = coordinate
            counters[2] += m
            # the complete contact set at the new position (written here, not
            # in a helper: array writes in a callee cost reference counting)
            nc = 0
            for i in range(m):
                dx = x - buf[i, 0]
                dy = y - buf[i, 1]
                dz = z - buf[i, 2]
                s = radius + buf[i, 3]
                d2 = dx * dx + dy * dy + dz * dz
                # the candidate the motion ended on is in contact by construction,
                # even if rounding of the end point put it beyond the tolerance
                if d2 > (s * (1.0 + TOL_CONTACT)) ** 2 and i != hit:
                    continue
                other = buf_ids[i]
                duplicate = False  # two cells sharing a hash key
                for j in range(nc):
                    if c_ids[j] == other:
                        duplicate = True
                if duplicate:
                    continue
                dist = math.sqrt(d2)
                if dist - s < -OVERLAP_GUARD * s:
                    return codes.OVERLAP, n, other
                if nc == MAX_CONTACTS:
                    return codes.TOO_MANY_CONTACTS, n, nc
                inv = 1.0 / dist
                c_slot[nc] = i
                c_ids[nc] = other
                c_s[nc] = s
                c_n[nc, 0] = dx * inv
                c_n[nc, 1] = dy * inv
                c_n[nc, 2] = dz * inv
                nc += 1
            tol = TOL_CONTACT * radius
            for boundary in (codes.FLOOR, codes.WALL_X_LOW, codes.WALL_X_HIGH,
                             codes.WALL_Y_LOW, codes.WALL_Y_HIGH):
                if boundary != codes.FLOOR and not walls:
                    break
                nx = 0.0
                ny = 0.0
                nz = 0.0
                if boundary == codes.FLOOR:
                    touching = z - radius <= tol
                    nz = 1.0
                else:
                    axis, coordinate, normal = _wall_plane(boundary, radius, width, depth)
                    position = x if axis == 0 else y
                    touching = (position - coordinate) * normal <= tol
                    if axis == 0:
                        nx = normal
                    else:
                        ny = normal
                if not touching:
                    continue
                if nc == MAX_CONTACTS:
                    return codes.TOO_MANY_CONTACTS, n, nc
                c_ids[nc] = boundary
                c_s[nc] = 0.0
                c_n[nc, 0] = nx
                c_n[nc, 1] = ny
                c_n[nc, 2] = nz
                c_slot[nc] = -1
                nc += 1
            # sorted by id (insertion sort, a handful of entries): every
            # choice of the decision is then independent of the scan order
            for i in range(1, nc):
                j = i
                while j > 0 and c_ids[j - 1] > c_ids[j]:
                    c_ids[j - 1], c_ids[j] = c_ids[j], c_ids[j - 1]
                    c_slot[j - 1], c_slot[j] = c_slot[j], c_slot[j - 1]
                    c_s[j - 1], c_s[j] = c_s[j], c_s[j - 1]
                    for axis in range(3):
                        c_n[j - 1, axis], c_n[j, axis] = c_n[j, axis], c_n[j - 1, axis]
                    j -= 1
            if recording:
                kind_done = codes.PATH_FALL
                if mode == ROLL1:
                    kind_done = codes.PATH_ROLL
                elif mode == ROLL2:
                    kind_done = codes.PATH_GROOVE
                record_path(path_xyz, path_info, path_count, n, kind_done,
                            codes.NONE if mode == FALL else id_a,
                            codes.NONE if mode == FALL else id_b,
                            wrap_x(x, period_x), wrap_x(y, period_y), z)
            mode, slot_a, slot_b, tx, ty, tz, used = _decide(c_ids, c_n, c_s, nc, seed, n,
                                                             draw)
            draw += used
            # a motion of length zero is legitimate now and then (a tie, a
            # contact reached at the start); many in a row mean no progress
            if x == x_before and y == y_before and z == z_before:
                still += 1
                if still > MAX_STILL_EVENTS and mode != STABLE:
                    return codes.STUCK, n, events
            else:
                still = 0
            if mode == STABLE:
                stable = True
                break
            if mode == FALL:
                continue
            # set up the circle of the roll from the supports in the buffer
            if c_ids[slot_a] < 0:  # a wall first: the sphere is support a
                slot_a, slot_b = slot_b, slot_a
            i = c_slot[slot_a]
            ax = buf[i, 0]
            ay = buf[i, 1]
            az = buf[i, 2]
            rho_a = radius + buf[i, 3]
            id_a = c_ids[slot_a]
            if mode == ROLL1:
                id_b = codes.NONE
                ox = ax
                oy = ay
                oz = az
                rc = rho_a
                u1x = x - ax
                u1y = y - ay
                u1z = z - az
                ex = ey = ez = 0.0
            else:
                id_b = c_ids[slot_b]
                if id_b >= 0:
                    j = c_slot[slot_b]
                    ex = buf[j, 0] - ax
                    ey = buf[j, 1] - ay
                    ez = buf[j, 2] - az
                    d = math.sqrt(ex * ex + ey * ey + ez * ez)
                    ex /= d
                    ey /= d
                    ez /= d
                    rho_b = radius + buf[j, 3]
                    along = 0.5 * ((rho_a - rho_b) * (rho_a + rho_b) + d * d) / d
                    cosine = 0.5 * ((rho_a * rho_a + rho_b * rho_b) - d * d) / (rho_a * rho_b)
                else:
                    # the plane of the centres touching wall b
                    ex = c_n[slot_b, 0]
                    ey = c_n[slot_b, 1]
                    ez = 0.0
                    _, coordinate, normal = _wall_plane(id_b, radius, width, depth)
                    along = coordinate * normal - (ax * ex + ay * ey)
                    rho_b = 0.0
                    cosine = along / rho_a
                ox = ax + along * ex
                oy = ay + along * ey
                oz = az + along * ez
                rc = math.sqrt(larger((rho_a - along) * (rho_a + along), 0.0))
                u1x = x - ox
                u1y = y - oy
                u1z = z - oz
                radial = u1x * ex + u1y * ey + u1z * ez
                u1x -= radial * ex
                u1y -= radial * ey
                u1z -= radial * ez
            norm = math.sqrt(u1x * u1x + u1y * u1y + u1z * u1z)
            u1x /= norm
            u1y /= norm
            u1z /= norm
            if mode == ROLL2 and math.fabs(norm - rc) > TOL_CONTACT * rho_a:
                # a groove whose supports nearly touch it at one point (a
                # plane or sphere almost tangent to a's contact sphere): its
                # exact circle is tiny and may lie 1e-6 from the start, which
                # touches both only within the tolerance. The circle through
                # the start keeps those gaps and does not jump
                rc = norm
            if mode == ROLL1:
                # the decided direction, made exactly perpendicular to u1
                dot = tx * u1x + ty * u1y + tz * u1z
                u2x = tx - dot * u1x
                u2y = ty - dot * u1y
                u2z = tz - dot * u1z
                norm = math.sqrt(u2x * u2x + u2y * u2y + u2z * u2z)
                u2x /= norm
                u2y /= norm
                u2z /= norm
                # the equator of the support: u1z cos t + u2z sin t = 0
                height = math.sqrt(u1z * u1z + u2z * u2z)
                c_end = 1.0
                s_end = 0.0
                if u1z > 0.0 and height > 0.0:
                    c_end = -u2z / height
                    s_end = u1z / height
                key_end = _progress(c_end, s_end, 1.0)
            else:
                u2x = ey * u1z - ez * u1y
                u2y = ez * u1x - ex * u1z
                u2z = ex * u1y - ey * u1x
                if u2x * tx + u2y * ty + u2z * tz < 0.0:
                    u2x = -u2x
                    u2y = -u2y
                    u2z = -u2z
                # the lowest point of the circle (at most half a turn ahead)
                height = math.sqrt(u1z * u1z + u2z * u2z)
                c_end = -1.0
                s_end = 0.0
                if height > 0.0 and u2z < 0.0:
                    c_end = -u1z / height
                    s_end = -u2z / height
                key_end = _progress(c_end, s_end, 1.0)
                # where a support stops pushing: n_k.z - cos(angle) n_j.z = 0, with
                # n.z linear in the circle's height (constant for a wall)
                alpha_a = (oz - az) / rho_a
                beta_a = rc / rho_a
                alpha_b = 0.0
                beta_b = 0.0
                if id_b >= 0:
                    alpha_b = (oz - buf[c_slot[slot_b], 2]) / rho_b
                    beta_b = rc / rho_b
                for release in range(2):
                    if release == 0:
                        den = beta_a - cosine * beta_b
                        num = cosine * alpha_b - alpha_a
                    else:
                        den = beta_b - cosine * beta_a
                        num = cosine * alpha_a - alpha_b
                    if math.fabs(den) > 1e-15 and rc > 0.0:
                        progress, c_release, s_release = _first_root(
                            u1z, u2z, num / den, START_PROGRESS, key_end)
                        if progress < key_end:
                            key_end = progress
                            c_end = c_release
                            s_end = s_release
        if not stable:
            return codes.MAX_EVENTS, n, events
        x = wrap_x(x, period_x)
        y = wrap_x(y, period_y)
        if recording:
            record_path(path_xyz, path_info, path_count, n, codes.PATH_REST, codes.NONE,
                        codes.NONE, x, y, z)
        _choose_supports(c_ids, c_n, nc, chosen)
        positions[n, 0] = x
        positions[n, 1] = y
        positions[n, 2] = z
        supports[n, 0] = chosen[0]
        supports[n, 1] = chosen[1]
        supports[n, 2] = chosen[2]
        xyzr[n, 0] = x
        xyzr[n, 1] = y
        xyzr[n, 2] = z
        xyzr[n, 3] = radius
        grid_insert(n, positions, head, links, top, cell, ncx, ncy)
        counters[0] += events
        if events > counters[1]:
            counters[1] = events
    return codes.OK, stop, 0
